"""One take filled from its file to its output file, as ``mocapfill fill`` does it, whether for
one file on the command line, a batch's worker process or a Dask worker.

The settings are one picklable value (:class:`FillSettings`) so that a batch can send them to
any process; the outcome is one :class:`FileRecord`, whatever happened: a batch records a
file's failure and goes on with the others.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path

from ..ensemble.blend_model import BlendModel
from ..errors import TakeError
from ..fill import FillMethod, FillResult
from ..fill.parallel import thread_limit
from ..io import WRITE_SUFFIXES, MotionFileError, check_labels, find_takes, read_motion, write_motion
from ..io.atomic import check_output_path
from ..io.errors import OutputExists, printable
from ..methods import GAP_NETWORK, METHODS, NETWORKS, get_method
from ..motion import Motion
from ..shipped import BIDIR, shipped


class SettingsError(ValueError):
    """Fill settings that do not go together (the command line reports it as a usage error).

    Examples
    --------
    >>> FillSettings(method="lstm").check()
    Traceback (most recent call last):
    ...
    mocapfill.tasks.fill_file.SettingsError: --method lstm needs --model MODEL (train one with mocapfill train)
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
    similar); ``skeleton``, ``units``: for AMC and BVH inputs.

    Examples
    --------
    >>> settings = FillSettings(method="spline", max_gap=0.5)
    >>> method = settings.build()
    >>> method.name, method.max_gap
    ('spline', 0.5)
    >>> FillSettings(method="linear", corpus=("takes",)).check()
    Traceback (most recent call last):
    ...
    mocapfill.tasks.fill_file.SettingsError: --corpus is searched by the self-similarity fill: use it with --method auto (not --online) or similar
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

    def check(self) -> None:
        """SettingsError if the options do not go together (before any file is read)."""
        if self.jobs is not None and self.jobs < 1:
            raise SettingsError("--jobs must be 1 or more")
        if self.method in NETWORKS:
            if not self.model:
                raise SettingsError(f"--method {self.method} needs --model MODEL (train one with mocapfill train)")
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

    def build(self) -> FillMethod:
        """The fill method these settings name (SettingsError, MotionFileError for a model or
        blend file that cannot be read)."""
        self.check()
        common = {"max_gap": self.max_gap, "edges": self.edges}
        if self.method in NETWORKS:
            method = get_method(self.method, model=self.model, online=self.online, **common)
            if method.model.config.model != self.method:
                raise SettingsError(f"{self.model} is a {method.model.config.model} model, not {self.method}")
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

    def _blend_file(self, use):
        """``use(blend)``, its ValueError about the blend file as MotionFileError naming it."""
        try:
            return use(self.blend)
        except ValueError as exc:
            raise MotionFileError(self.blend, str(exc).removeprefix(f"{self.blend}: ")) from None

    def _network_model(self):
        """``model`` read now: a file that cannot be read stops a batch before its takes."""
        from ..nn.modelfile import load_model

        return load_model(self.model)


@lru_cache(maxsize=1)
def read_corpus(paths: tuple[str, ...]) -> tuple[Motion, ...]:
    """The takes of ``--corpus`` (files, or folders searched as a batch's are), read once per
    process: a batch's worker fills many takes with the same corpus. A file that cannot be read
    stops the fill with its MotionFileError, before any take is filled.

    Examples
    --------
    >>> import tempfile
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


#: what became of a file: filled, skipped (its output existed), failed
STATUSES = ("filled", "skipped", "failed")


def _count(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _counts(v: object) -> bool:
    return isinstance(v, dict) and all(isinstance(k, str) and _count(n) for k, n in v.items())


def _shares(v: object) -> bool:
    return isinstance(v, dict) and all(isinstance(k, str) and _number(x) and 0 <= x <= 1 for k, x in v.items())


#: each field of a record and the check a value read back from a summary must pass
def _number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


_RECORD_FIELDS = {
    "file": lambda v: isinstance(v, str), "output": lambda v: isinstance(v, str),
    "status": lambda v: isinstance(v, str), "frames": _count, "markers": _count, "samples_filled": _count,
    "gaps_filled": _count, "gaps_left": _count, "left_reasons": _counts, "shares": _shares,
    "seconds": lambda v: _number(v) and v >= 0,
    "error": lambda v: isinstance(v, str),
    "notes": lambda v: isinstance(v, list) and all(isinstance(n, str) for n in v),
}


@dataclass
class FileRecord:
    """What became of one input file: ``status`` is ``"filled"``, ``"skipped"`` (its output
    existed: a resumed batch) or ``"failed"`` (``error`` says why, in one line).

    Examples
    --------
    >>> record = FileRecord("walk.c3d", "out/walk.c3d", "filled", frames=60, samples_filled=15)
    >>> FileRecord.from_dict(record.to_dict()) == record
    True
    >>> FileRecord.from_dict({**record.to_dict(), "status": "done"})
    Traceback (most recent call last):
    ...
    ValueError: status 'done' is not one of filled, skipped, failed
    """

    file: str
    output: str
    status: str
    frames: int | None = None
    markers: int | None = None
    samples_filled: int | None = None
    gaps_filled: int | None = None
    gaps_left: int | None = None
    #: why gaps were left, with how many gaps each
    left_reasons: dict[str, int] = field(default_factory=dict)
    #: the methods the filled samples came from, each one's share
    shares: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0
    error: str | None = None
    #: what the output could not keep of the input, and other lines worth reading
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: object) -> "FileRecord":
        """The record a summary holds (:meth:`to_dict`'s), checked field by field: ValueError
        saying what is wrong, for a field this version does not know or a value of the wrong
        kind (a resumed batch reads its earlier summary back through this)."""
        if not isinstance(d, dict):
            raise ValueError("not a record (a JSON object)")
        unknown = sorted(set(d) - set(_RECORD_FIELDS))
        if unknown:
            raise ValueError(f"field {printable(str(unknown[0]))!r} is not one this mocapfill writes")
        for name in ("file", "output", "status"):
            if not isinstance(d.get(name), str):
                raise ValueError(f"{name} is not a string")
        if d["status"] not in STATUSES:
            raise ValueError(f"status {printable(d['status'])!r} is not one of {', '.join(STATUSES)}")
        for name, kind in _RECORD_FIELDS.items():
            value = d.get(name)
            if value is None and name in ("frames", "markers", "samples_filled", "gaps_filled", "gaps_left",
                                          "error"):
                continue
            if name in d and not kind(value):
                raise ValueError(f"{name} holds {type(value).__name__} {printable(repr(value))[:40]}, not what a "
                                 "summary holds there")
        return cls(**d)


def record_of(result: FillResult, source: str, output: str, seconds: float, notes: list[str]) -> FileRecord:
    """The record of a finished fill.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fill import LinearFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = pos[:5, 6] = np.nan
    >>> record = record_of(LinearFill().fit_transform(take.with_positions(pos)), "walk.c3d", "out/walk.c3d", 0.01, [])
    >>> record.status, record.samples_filled, record.gaps_left, record.shares
    ('filled', 15, 1, {'linear': 1.0})
    """
    reasons = Counter(lg.reason for lg in result.left)
    return FileRecord(source, output, "filled", result.motion.n_frames, int(result.motion.fillable.sum()),
                      result.n_filled, result.n_gaps_filled, len(result.left), dict(reasons),
                      {k: round(v, 4) for k, v in (result.shares or {result.method: 1.0}).items()} if result.n_filled else {},
                      round(seconds, 3), None, notes)


def fill_take(source: str | Path, settings: FillSettings = FillSettings(), threads: int | None = None,
              output: str | Path | None = None) -> tuple[Motion, FillResult]:
    """Read the take in ``source`` and fill it: (the take read, the fill's result), nothing
    written, so that a caller can make every output of the fill before it writes any. With
    ``output``, a label its format cannot hold is refused before the work. Every problem
    raises (MotionFileError, SettingsError, TakeError).

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> path = Path(tempfile.mkdtemp()) / "walk.c3d"
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = np.nan
    >>> write_motion(take.with_positions(pos), path)
    []
    >>> motion, result = fill_take(path, FillSettings(method="linear"))
    >>> motion.n_frames, result.n_filled, sorted(p.name for p in path.parent.iterdir())  # nothing written
    (60, 15, ['walk.c3d'])
    """
    motion = read_motion(source, skeleton=settings.skeleton, units=settings.units)
    if output is not None:
        check_labels(motion, output)
    method = settings.build()
    with thread_limit(threads) if threads else nullcontext():
        result = method.fit_transform(motion)
    return motion, result


def write_filled(motion: Motion, result: FillResult, source: str | Path, output: str | Path,
                 force: bool = False) -> list[str]:
    """Write ``result``'s take (a fill of ``motion``, read from ``source``) to ``output``,
    atomically: the notes on what the output could not keep (and the input's own note).

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> folder = Path(tempfile.mkdtemp())
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = np.nan
    >>> write_motion(take.with_positions(pos), folder / "walk.c3d")
    []
    >>> motion, result = fill_take(folder / "walk.c3d", FillSettings(method="linear"))
    >>> write_filled(motion, result, folder / "walk.c3d", folder / "walk.trc")
    ['C3D analog channels, events and parameters have no place in TRC and are not written']
    >>> int(read_motion(folder / "walk.trc").missing.sum())
    0
    """
    notes = write_motion(result.motion, output, force=force, inputs=(source,))
    if "note" in motion.info:
        notes.insert(0, f"input: {motion.info['note']}")
    return notes


def fill_and_write(source: str | Path, output: str | Path, settings: FillSettings = FillSettings(),
                   force: bool = False, threads: int | None = None) -> tuple[Motion, FillResult, list[str]]:
    """Fill the take in ``source`` and write it atomically to ``output``, its folder existing:
    (the take read, the fill's result, notes on what the output could not keep). The output is
    checked before the work; every problem raises (MotionFileError, SettingsError, TakeError).

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> folder = Path(tempfile.mkdtemp())
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = np.nan
    >>> write_motion(take.with_positions(pos), folder / "walk.c3d")
    []
    >>> motion, result, notes = fill_and_write(folder / "walk.c3d", folder / "filled.c3d", FillSettings(method="linear"))
    >>> result.n_filled, notes
    (15, [])
    >>> fill_and_write(folder / "walk.c3d", folder / "walk.c3d", FillSettings(method="linear"), force=True)
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...walk.c3d: output is an input file of this command; choose another output name
    """
    source, output = Path(source), Path(output)
    check_output_path(output, (source,), force, WRITE_SUFFIXES)  # before the work
    motion, result = fill_take(source, settings, threads, output)
    return motion, result, write_filled(motion, result, source, output, force)


def fill_file(source: str | Path, output: str | Path, settings: FillSettings = FillSettings(), force: bool = False,
              threads: int | None = None) -> FileRecord:
    """:func:`fill_and_write`, the output's folder made if missing, as a record. Never raises
    for the file's own problems (unreadable, a take the method cannot fill, an output that
    exists without ``force``, a bug met on this take): they come back as a failed record, so
    that one file never stops a batch. An interrupt or termination does propagate, leaving no
    output behind.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> folder = Path(tempfile.mkdtemp())
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = np.nan
    >>> write_motion(take.with_positions(pos), folder / "walk.c3d")
    []
    >>> record = fill_file(folder / "walk.c3d", folder / "out" / "walk.c3d", FillSettings(method="linear"))
    >>> record.status, record.samples_filled  # the output's folder made
    ('filled', 15)
    >>> again = fill_file(folder / "walk.c3d", folder / "out" / "walk.c3d", FillSettings(method="linear"))
    >>> again.status, again.notes  # its output exists: a resumed batch's file
    ('skipped', ['output exists; pass --force to overwrite it'])
    >>> lost = fill_file(folder / "lost.c3d", folder / "out" / "lost.c3d", FillSettings(method="linear"))
    >>> lost.status, lost.error  # a file's problem comes back as its record, never raised
    ('failed', '...lost.c3d: ...')
    """
    source, output = Path(source), Path(output)
    t0 = time.perf_counter()

    def failed(problem: str) -> FileRecord:
        return FileRecord(str(source), str(output), "failed", seconds=round(time.perf_counter() - t0, 3),
                          error=problem)

    try:
        try:
            output.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # a file where a folder must be, a folder that takes no new entry
            raise MotionFileError(output, f"cannot make its folder {output.parent} "
                                          f"({exc.strerror or type(exc).__name__})") from None
        _, result, notes = fill_and_write(source, output, settings, force, threads)
        return record_of(result, str(source), str(output), time.perf_counter() - t0, list(result.notes) + notes)
    except OutputExists as exc:  # another process (a second batch into the folder) wrote it first
        return FileRecord(str(source), str(output), "skipped", seconds=round(time.perf_counter() - t0, 3),
                          notes=[exc.problem])
    except MotionFileError as exc:
        return failed(str(exc) if exc.path == str(source) else f"{printable(str(source))}: {exc}")
    except (TakeError, SettingsError) as exc:
        return failed(f"{printable(str(source))}: {' '.join(str(exc).split())}")
    except Exception as exc:  # noqa: BLE001 - a bug met on one take must not stop a batch
        return failed(f"{printable(str(source))}: internal error: {type(exc).__name__}: {' '.join(str(exc).split())}")
