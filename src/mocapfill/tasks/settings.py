"""How to fill, as one picklable value: :class:`FillSettings` (the method and its options, as
``mocapfill fill`` takes them), the :class:`SettingsError` of options that do not go together,
and the ``--corpus`` takes read once per process (:func:`read_corpus`).

It stands alone because every way of filling a file takes it: one file on the command line
(``fill_file``), a batch's worker processes (``batch``) and Dask workers (``cluster``) each
get the settings and build the fill from them, before any file is read.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from functools import lru_cache

from ..ensemble.blend_model import BlendModel
from ..ensemble.decisions import FillIdentity
from ..fills import FillMethod
from ..io import MotionFileError, find_takes, read_motion
from ..methods import GAP_NETWORK, METHODS, NETWORKS, get_method
from ..motion import Motion
from ..nn.modelfile import load_model
from ..shipped import BIDIR, LSTM, shipped


class SettingsError(ValueError):
    """Fill settings that do not go together (the command line reports it as a usage error).

    Examples
    --------
    >>> FillSettings(method="window").check()
    Traceback (most recent call last):
    ...
    mocapfill.tasks.settings.SettingsError: --method window needs --model MODEL: no window model ships with mocapfill (train one: mocapfill train --model window --train TAKES --val TAKES -o MODEL.pt)
    >>> issubclass(SettingsError, ValueError)
    True
    """


@dataclass(frozen=True)
class FillSettings:
    """How to fill: the method and its options, as ``mocapfill fill`` takes them.

    ``method``: ``"auto"`` (the default fill), one of ``fill.METHODS``, a network
    (``"lstm"``, ``"window"``, with ``model``), or ``"bidir"``, the offline gap network (the
    shipped one, or ``model``). ``model``: a trained model file (networks; auto:
    instead of the shipped one); ``network``: auto uses the networks at all; ``blend``: auto's
    blend file; ``online``: no future frame (auto: the online default, ``ensemble.online``; networks:
    their online mode);
    ``jobs``: auto's processes for its members' fills (None: every core); ``corpus``: files or
    folders of other takes of the same marker set, searched by the self-similarity fill (auto,
    similar); ``skeleton``, ``units``: for AMC and BVH inputs; ``decisions``: a decisions file
    the report's page exported (``ensemble.decisions``), honoured by the default fill of the one
    take it was made for.

    Examples
    --------
    >>> settings = FillSettings(method="spline", max_gap=0.5)
    >>> method = settings.build()
    >>> method.name, method.max_gap
    ('spline', 0.5)
    >>> FillSettings(method="linear", corpus=("takes",)).check()
    Traceback (most recent call last):
    ...
    mocapfill.tasks.settings.SettingsError: --corpus is searched by the self-similarity fill: use it with --method auto (not --online) or similar
    """

    method: str = "auto"
    model: str | None = None
    network: bool = True
    blend: str | None = None
    online: bool = False
    max_gap: float | None = None
    edges: str = "leave"
    jobs: int | None = None
    skeleton: str | None = None
    units: str | None = None
    corpus: tuple[str, ...] = ()
    decisions: str | None = None

    def check(self) -> None:
        """SettingsError if the options do not go together (before any file is read)."""
        if self.jobs is not None and self.jobs < 1:
            raise SettingsError("--jobs must be 1 or more")
        if self.method in NETWORKS:
            if not self.model and self.shipped_model() is None:
                raise SettingsError(f"--method {self.method} needs --model MODEL: no {self.method} model ships with "
                                    f"mocapfill (train one: mocapfill train --model {self.method} --train TAKES --val TAKES -o MODEL.pt)")
            if not self.network or self.blend:
                raise SettingsError("--no-network and --blend apply to --method auto")
        elif self.method == "auto":
            if self.online and self.blend:
                raise SettingsError("--blend is the offline default's blend; --online blends by the shipped online blend")
            if self.model and not self.network:
                raise SettingsError("--model and --no-network exclude each other")
        elif self.method == GAP_NETWORK:
            if self.online or not self.network or self.blend:
                raise SettingsError("--method bidir fills offline, from both sides of each gap; --online, "
                                    "--no-network and --blend do not apply")
            if not self.model and shipped(BIDIR) is None:
                raise SettingsError("this mocapfill has no shipped gap network: pass --model MODEL")
        elif self.method in METHODS:
            if self.model or self.online or not self.network or self.blend:
                raise SettingsError("--model, --online, --no-network and --blend apply to --method auto "
                                    "(--model, --online: also lstm or window)")
        else:
            raise SettingsError(f"unknown method {self.method!r}")
        if self.corpus and (self.online or self.method not in ("auto", "similar")):
            raise SettingsError("--corpus is searched by the self-similarity fill: use it with --method auto "
                                "(not --online) or similar")
        if self.decisions and (self.online or self.method != "auto"):
            raise SettingsError("--decisions chooses among the default fill's members per gap: use it with "
                                "--method auto (not --online)")

    def build(self) -> FillMethod:
        """The fill method these settings name (SettingsError, MotionFileError for a model or
        blend file that cannot be read)."""
        self.check()
        common = {"max_gap": self.max_gap, "edges": self.edges}
        if self.method in NETWORKS:
            model = self.model or self.shipped_model()
            method = get_method(self.method, model=model, online=self.online, **common)
            if method.model.config.model != self.method:
                raise SettingsError(f"{model} is a {method.model.config.model} model, not {self.method}")
            return method
        if self.method == GAP_NETWORK:
            return get_method(GAP_NETWORK, model=self.model or "shipped", **common)
        if self.method == "auto" and self.online:  # frame by frame from the past only
            network = (self._network_model() if self.model else "shipped") if self.network else None
            return get_method("online", network=network, **common)
        if self.method == "auto":
            network = "shipped" if self.network else None
            if self.model:
                network = self._network_model()
            blend = self._blend_file(BlendModel.load) if self.blend else None
            corpus = read_corpus(self.corpus)
            return self._blend_file(lambda _: get_method(  # which checks that the blend names a member it runs
                "auto", jobs=self.jobs, network=network, blend=blend, corpus=corpus,
                gap_network="shipped" if self.network else None, **common))
        if self.corpus:  # the self-similarity fill (check allows no other)
            return get_method(self.method, corpus=read_corpus(self.corpus), **common)
        return get_method(self.method, **common)

    def identity(self) -> FillIdentity | None:
        """What decides the default fill's result beside the take, as a decisions file records it
        (``ensemble.decisions.fill_identity``: the model and blend files by their SHA-256, the
        corpus's takes by their fingerprints), as the :class:`FillIdentity` that hashes the shipped
        models only when read; None for another method, which has no decisions.

        Examples
        --------
        >>> from mocapfill.ensemble.decisions import fill_identity
        >>> FillSettings().identity() == fill_identity()
        True
        >>> FillSettings(edges="fill", max_gap=0.5, network=False).identity()["network"]
        'none'
        >>> FillSettings(method="spline").identity() is None
        True
        """
        if self.method != "auto" or self.online:
            return None
        return FillIdentity.of(self.edges, self.max_gap, (self.model or "shipped") if self.network else None,
                               "shipped" if self.network else None, self.blend, read_corpus(self.corpus))

    def shipped_model(self) -> str | None:
        """The model file ``--method`` uses where no ``--model`` is given: the shipped LSTM
        (the paper's network, trained as its card says) for ``lstm``; None where none ships
        (``window``, or a network method this package has no model of).

        Examples
        --------
        >>> from pathlib import Path
        >>> Path(FillSettings(method="lstm").shipped_model()).name, FillSettings(method="window").shipped_model()
        ('lstm-cmu41.pt', None)
        """
        path = shipped(LSTM) if self.method == "lstm" else None
        return str(path) if path is not None else None

    def notes(self) -> list[str]:
        """What these settings chose that the command line did not say: the shipped model for a
        network method given no ``--model``.

        Examples
        --------
        >>> FillSettings(method="lstm").notes()
        ['model: the shipped lstm-cmu41.pt (no --model given; its card: lstm-cmu41.md beside it)']
        >>> FillSettings(method="linear").notes()
        []
        """
        if self.method in NETWORKS and not self.model and self.shipped_model():
            name = Path(self.shipped_model()).name
            return [f"model: the shipped {name} (no --model given; its card: {Path(name).with_suffix('.md')} beside it)"]
        return []

    def _blend_file(self, use):
        """``use(blend)``, its ValueError about the blend file as MotionFileError naming it."""
        try:
            return use(self.blend)
        except ValueError as exc:
            raise MotionFileError(self.blend, str(exc).removeprefix(f"{self.blend}: ")) from None

    def _network_model(self):
        """``model`` read now: a file that cannot be read stops a batch before its takes."""
        return load_model(self.model)


@lru_cache(maxsize=1)
def read_corpus(paths: tuple[str, ...]) -> tuple[Motion, ...]:
    """The takes of ``--corpus`` (files, or folders searched as a batch's are), read once per
    process: a batch's worker fills many takes with the same corpus. A file that cannot be read
    stops the fill with its MotionFileError, before any take is filled.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> folder = Path(tempfile.mkdtemp())
    >>> write_motion(read_motion(sample_path()).frames(0, 30), folder / "walk.c3d")
    []
    >>> [take.n_frames for take in read_corpus((str(folder),))]
    [30]
    >>> (folder / "empty").mkdir()
    >>> read_corpus((str(folder / "empty"),))
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...empty: no takes there for the corpus (.c3d, .trc, .csv, .bvh, .amc)
    """
    takes = []
    for path in paths:
        files = find_takes(path)
        if not files:
            raise MotionFileError(path, "no takes there for the corpus (.c3d, .trc, .csv, .bvh, .amc)")
        takes += [read_motion(f) for f in files]
    return tuple(takes)
