"""Decisions per gap: which of the default fill's estimates a gap keeps, as the report's page
exports them and ``mocapfill fill take.c3d -o out.c3d --decisions choices.json`` applies them.

The file is small JSON::

    {"format": "mocapfill-decisions", "version": 2, "mocapfill": "0.1.0",
     "take": "<Motion.fingerprint() of the take before the fill>", "file": "take.c3d",
     "fill": {"edges": "leave", "max_gap": null, "network": "shipped", "gap_network": "shipped",
              "blend": "shipped", "corpus": [], "models": "<sha256 of the shipped models it used>"},
     "gaps": [{"marker": "Male:LKNE", "point": 5, "first": 121, "last": 135, "choice": "rigid"},
              {"marker": "Male:RTOE", "point": 19, "first": 410, "last": 470, "choice": "unfilled"}]}

A gap's marker is named by its label and its point: its index among the take's points (0 for
the first, as ``Motion.labels`` orders them), so that two markers of one label are told apart
and a file whose label there differs is refused.

``first`` and ``last`` are the gap's first and last frames as the file numbers them (its first
frame and on, as ``fill`` prints them); ``choice`` is ``"blend"`` (the default), a member's name
(that member's own estimate of the gap, the values the blend weighed) or ``"unfilled"`` (the gap
left missing, its reason "left by decision (FILE)"). A gap not named keeps the blend. ``fill``
is what decides the default fill's result beside the take (:func:`fill_identity`): its options
and the shipped models it used.

The file is read as untrusted and refused in one line naming it (:class:`MotionFileError`) if
it is not such a file, was made by another mocapfill version (the members' estimates, and so
what a choice means, may differ), for another take (its fingerprint) or by a fill with other
options or models (:func:`check_fill`), or names a gap the default fill does not fill, a member
that did not fill the gap whole, or a gap twice. Every check is made before anything is
written.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
from collections import Counter
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from ..version import __version__
from ..fills.results import FillResult, LeftGap
from ..gaps import Gap
from ..io.errors import MotionFileError, printable
from ..io.jsonfile import read_json, write_json
from ..motion import Motion
from ..shipped import BIDIR, BLEND as SHIPPED_BLEND, LSTM, shipped
from .uncertainty import sample_sigma, shipped_uncertainty

FORMAT = "mocapfill-decisions"
VERSION = 2
BLEND, UNFILLED = "blend", "unfilled"
KEYS = ("format", "version", "mocapfill", "take", "file", "fill", "gaps")
#: what decides the default fill's result beside the take (:func:`fill_identity`), in the order
#: a refusal names the first that differs
FILL_KEYS = ("edges", "max_gap", "network", "gap_network", "blend", "corpus", "models")
SHIPPED, NONE, IN_MEMORY = "shipped", "none", "in memory"
GAP_KEYS = ("marker", "point", "first", "last", "choice")
FINGERPRINT = re.compile(r"[0-9a-f]{64}")
SHOWN = 40  # characters of a value that a refusal quotes


def left_reason(path: str | os.PathLike[str]) -> str:
    """The reason a gap left by a decision gives (in ``fill``'s summary, the report).

    Examples
    --------
    >>> left_reason("lab/choices.json")
    'left by decision (choices.json)'
    """
    return f"left by decision ({printable(Path(path).name)})"


@lru_cache(maxsize=16)
def _file_sha256(path: str, size: int, mtime: int) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def file_sha256(path: str | os.PathLike[str]) -> str:
    """The SHA-256 of a file's bytes (64 hex digits), once per file and version of it.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "x.bin"
    >>> _ = path.write_bytes(b"abc")
    >>> file_sha256(path)[:16]
    'ba7816bf8f01cfea'
    """
    stat = os.stat(path)
    return _file_sha256(os.path.realpath(path), stat.st_size, stat.st_mtime_ns)


def _source(value: Any, what: str) -> str:
    """A model or blend as a fill identity holds it: "shipped", "none", "sha256:<its file's
    SHA-256>", or for one given loaded in Python "in memory" (a blend: the SHA-256 of its JSON)."""
    if value is None or value is False:
        return NONE
    if isinstance(value, str) and value == SHIPPED:
        return SHIPPED
    if isinstance(value, (str, os.PathLike)):
        try:
            return "sha256:" + file_sha256(value)
        except OSError as exc:
            raise MotionFileError(value, f"cannot read the {what} file ({exc.strerror or type(exc).__name__})") \
                from None
    to_dict = getattr(value, "to_dict", None)
    if what == "blend" and callable(to_dict):
        return "sha256:" + hashlib.sha256(json.dumps(to_dict(), sort_keys=True).encode()).hexdigest()
    return IN_MEMORY


def fill_identity(edges: str = "leave", max_gap: float | None = None, network: Any = SHIPPED,
                  gap_network: Any = SHIPPED, blend: Any = None, corpus: Sequence[Motion] = ()) -> dict:
    """What decides the default fill's result beside the take, as a decisions file records it
    (``AutoFill``'s parameters, ``fill``'s options; ``jobs`` changes nothing): ``edges``,
    ``max_gap`` (seconds, None for no limit), ``network`` and ``gap_network`` ("shipped",
    None, a model file or a loaded model), ``blend`` (None: the shipped one; a blend file or a
    loaded ``BlendModel``), ``corpus`` (the takes, by their fingerprints) and ``models``: a
    SHA-256 of the shipped model files it uses (the blend, the LSTM, the gap network), which
    another mocapfill with other shipped models has other. A dict of :meth:`FillIdentity.of`,
    the one place this is computed (``AutoFill.identity`` and ``FillSettings.identity`` keep it
    as that mapping, which hashes the models only when read).

    Examples
    --------
    >>> identity = fill_identity()  # the default fill as ``fill`` runs it with no option
    >>> [identity[k] for k in FILL_KEYS[:-1]]
    ['leave', None, 'shipped', 'shipped', 'shipped', []]
    >>> fill_identity(network=None, gap_network=None)["models"] == identity["models"]  # the blend alone
    False
    """
    return dict(FillIdentity.of(edges, max_gap, network, gap_network, blend, corpus))


def _shipped_digest(used: tuple[str, ...]) -> str:
    """The ``models`` of a fill identity: one SHA-256 of the shipped model files ``used``."""
    digest = hashlib.sha256(b"mocapfill shipped models v1\0")
    for name in used:
        path = shipped(name)
        digest.update(f"{name}:{file_sha256(path) if path is not None else 'missing'}\n".encode())
    return digest.hexdigest()


class FillIdentity(Mapping[str, Any]):
    """A fill identity (:func:`fill_identity`) as a read-only mapping whose ``models`` digest is
    computed when first read, and then kept (pickled with it): hashing the shipped model files
    (21 MB) cost a short take's fill a fortieth of a second, and a fill that writes no decisions
    file and no report never reads it (issue #42: nothing run that cannot change a gap's fill).
    What a fill's result records (``FillResult.members.fill``); equal to the dict of its items,
    which is what JSON takes (``dict(identity)``).

    Examples
    --------
    >>> import pickle
    >>> identity = FillIdentity.of(edges="fill")
    >>> identity["edges"], list(identity) == list(FILL_KEYS), identity == fill_identity(edges="fill")
    ('fill', True, True)
    >>> pickle.loads(pickle.dumps(identity)) == identity
    True
    """

    def __init__(self, options: Mapping[str, Any], used: tuple[str, ...], models: str | None = None) -> None:
        self._options = dict(options)
        self._used = tuple(used)
        self._models = models

    @classmethod
    def of(cls, edges: str = "leave", max_gap: float | None = None, network: Any = SHIPPED,
           gap_network: Any = SHIPPED, blend: Any = None, corpus: Sequence[Motion] = ()) -> FillIdentity:
        """The identity of the default fill with these options (:func:`fill_identity`'s): the
        options' files hashed now (MotionFileError if one cannot be read), the shipped models when
        ``models`` is first read."""
        max_gap = None if max_gap is None or math.isinf(max_gap) else float(max_gap)
        network, gap_network = _source(network, "network"), _source(gap_network, "gap network")
        blend = SHIPPED if blend is None else _source(blend, "blend")
        used = tuple(name for name, source in ((SHIPPED_BLEND, blend), (LSTM, network), (BIDIR, gap_network))
                     if source == SHIPPED)
        return cls({"edges": str(edges), "max_gap": max_gap, "network": network, "gap_network": gap_network,
                    "blend": blend, "corpus": [take.fingerprint() for take in corpus]}, used)

    def __getitem__(self, key: str) -> Any:
        if key != "models":
            return self._options[key]
        if self._models is None:
            self._models = _shipped_digest(self._used)
        return self._models

    def __iter__(self) -> Iterator[str]:
        return iter([*self._options, "models"])

    def __len__(self) -> int:
        return len(self._options) + 1

    def __repr__(self) -> str:
        return f"FillIdentity({dict(self)!r})"

    def __reduce__(self) -> tuple:
        return FillIdentity, (self._options, self._used, self._models)


def _said(key: str, value: Any) -> str:
    """A fill identity's ``key`` as the options that give it."""
    if key == "edges":
        return f"--edges {printable(str(value))[:SHOWN]}"
    if key == "max_gap":
        return "no --max-gap" if value is None else f"--max-gap {value:g} s" if isinstance(value, (int, float)) \
            else f"--max-gap {_shown(value)}"
    if key == "corpus":
        return "no --corpus" if not value else f"--corpus of {len(value)} takes" if isinstance(value, list) \
            else f"--corpus {_shown(value)}"
    what = {"network": ("the shipped network", "--no-network", "--model"),
            "gap_network": ("the shipped gap network", "no gap network (--no-network)", "a gap network file"),
            "blend": ("the shipped blend", "no blend", "--blend")}[key]
    if value == SHIPPED:
        return what[0]
    if value == NONE:
        return what[1]
    if value == IN_MEMORY:
        return f"a {key.replace('_', ' ')} given in Python"
    if isinstance(value, str) and value.startswith("sha256:"):
        return f"{what[2]} (sha256 {value[7:19]})"
    return f"{key} {_shown(value)}"


def check_fill(decisions: "Decisions", identity: Mapping[str, Any] | None) -> None:
    """MotionFileError naming the file, in one line, unless the fill it was decided on is this
    one (``identity``: :func:`fill_identity` of the fill that honours it): the first option that
    differs, or the shipped models. Cheap: made before the fill.

    Examples
    --------
    >>> d = Decisions("choices.json", "0" * 64, "0.1.0", (), fill_identity(edges="fill"))
    >>> check_fill(d, fill_identity(edges="fill"))  # the same fill: nothing to say
    >>> check_fill(d, fill_identity())
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: choices.json: made with --edges fill; this fill has --edges leave: fill with the options it was made with, or decide again on this fill's report
    >>> check_fill(replace(d, fill={**d.fill, "models": "0" * 64}), fill_identity(edges="fill"))
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: choices.json: made by another mocapfill (its shipped models differ): decide again on this mocapfill's report
    """
    if identity is None:
        raise MotionFileError(decisions.path, "the fill to honour it records not what made it "
                                              "(FillResult.members.fill: AutoFill sets it)")
    for key in FILL_KEYS:
        made, this = decisions.fill.get(key), identity.get(key)
        if made == this:
            continue
        if key == "models":
            raise MotionFileError(decisions.path, "made by another mocapfill (its shipped models differ): decide "
                                                  "again on this mocapfill's report")
        a, b = _said(key, made), _said(key, this)
        if a == b:
            a, b = a + " (others)", b
        raise MotionFileError(decisions.path, f"made with {a}; this fill has {b}: fill with the options it was "
                                              "made with, or decide again on this fill's report")


@dataclass(frozen=True)
class Decision:
    """One gap's choice: its marker's label, its first and last frames as the file numbers
    them, ``"blend"``, a member's name or ``"unfilled"``, and its marker's point (its index
    among the take's points; None: the one marker of that label, which :func:`decisions_dict`
    finds).

    Examples
    --------
    >>> Decision("Male:LKNE", 21, 35, "spline").frames
    '21-35'
    """

    marker: str
    first: int
    last: int
    choice: str
    point: int | None = None

    @property
    def frames(self) -> str:
        return f"{self.first}-{self.last}"


@dataclass(frozen=True)
class Decisions:
    """A decisions file as read (:func:`read_decisions`): where it came from, the take's
    fingerprint, the mocapfill version that made it, the gaps' choices and the fill they were
    made on (:func:`fill_identity`)."""

    path: str
    take: str
    mocapfill: str
    gaps: tuple[Decision, ...]
    fill: dict

    @property
    def name(self) -> str:
        return Path(self.path).name


def decisions_dict(take: Motion, choices: Sequence[Decision], file: str = "", fill: Mapping[str, Any] | None = None) -> dict:
    """The JSON a decisions file holds, for ``take`` (the take before the fill; ``file``: its
    file's name, for the reader) and the fill ``fill`` (:func:`fill_identity`: the result's
    ``members.fill``; None: the default fill with no option): what the report's page exports.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> d = decisions_dict(gappy, [Decision("Male:LKNE", 21, 35, "unfilled")], "walk.c3d")
    >>> d["format"], d["take"] == gappy.fingerprint(), d["gaps"]
    ('mocapfill-decisions', True, [{'marker': 'Male:LKNE', 'point': 5, 'first': 21, 'last': 35, 'choice': 'unfilled'}])

    A decision without its point names the one marker of its label (ValueError if the take has
    none, or several: give ``point``).
    """
    gaps = []
    for d in choices:
        point = d.point
        if point is None:
            points = [p for p, label in enumerate(take.labels) if label == d.marker and take.fillable[p]]
            if len(points) != 1:
                raise ValueError(f"{len(points) or 'no'} markers labelled {d.marker!r}: give the decision's point")
            point = points[0]
        gaps.append({"marker": d.marker, "point": int(point), "first": int(d.first), "last": int(d.last),
                     "choice": d.choice})
    return {"format": FORMAT, "version": VERSION, "mocapfill": __version__, "take": take.fingerprint(),
            "file": file, "fill": dict(fill_identity() if fill is None else fill), "gaps": gaps}


def write_decisions(path: str | os.PathLike[str], take: Motion, choices: Sequence[Decision], file: str = "",
                    overwrite: bool = False, fill: Mapping[str, Any] | None = None) -> Path:
    """Write a decisions file (:func:`decisions_dict`) atomically, as the page's Export does.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()
    >>> choices = [Decision("Male:LKNE", 21, 35, "spline")]
    >>> path = write_decisions(Path(tempfile.mkdtemp()) / "choices.json", gappy, choices)
    >>> read_decisions(path).gaps
    (Decision(marker='Male:LKNE', first=21, last=35, choice='spline', point=5),)
    """
    write_json(path, decisions_dict(take, choices, file, fill), overwrite=overwrite)
    return Path(path)


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= SHOWN else text[:SHOWN] + "..."


def _whole_number(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and abs(value) < 2**53


def read_decisions(path: str | os.PathLike[str]) -> Decisions:
    """Read a decisions file: MotionFileError naming it, in one line, unless it is JSON of this
    format and version, made by this mocapfill version, each gap a marker, whole first and last
    frames and a choice, no other key. Whether it is this take's, and its gaps and members the
    fill's, :func:`check_take` and :func:`apply_decisions` say.

    Examples
    --------
    >>> import json, tempfile
    >>> path = Path(tempfile.mkdtemp()) / "choices.json"
    >>> _ = path.write_text(json.dumps({"format": "mocapfill-decisions", "version": 2, "mocapfill": "0.0.1",
    ...                                 "take": "0" * 64, "gaps": []}))
    >>> read_decisions(path)
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...choices.json: made by mocapfill 0.0.1, not this version (0.1.0): ...
    """
    path = Path(path)
    try:
        data = read_json(path, "decisions file")
    except ValueError as exc:
        raise MotionFileError(path, str(exc).removeprefix(f"{path}: ")) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise MotionFileError(path, "not a mocapfill decisions file (the report's Export writes one)")
    if data.get("version") != VERSION:
        raise MotionFileError(path, f"decisions file version {_shown(data.get('version'))}; "
                                    f"this mocapfill reads version {VERSION}")
    made_by = data.get("mocapfill")
    if made_by != __version__:
        raise MotionFileError(path, f"made by mocapfill {printable(str(made_by))[:SHOWN]}, not this version "
                                    f"({__version__}): its members' estimates may differ; decide again on this "
                                    "version's report")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise MotionFileError(path, f"unknown key {_shown(unknown[0])} (a decisions file has {', '.join(KEYS)})")
    take = data.get("take")
    if not isinstance(take, str) or not FINGERPRINT.fullmatch(take):
        raise MotionFileError(path, "no take fingerprint ('take': 64 hex digits)")
    fill = data.get("fill")
    if not isinstance(fill, dict) or set(fill) != set(FILL_KEYS):
        raise MotionFileError(path, "no record of the fill it was made on ('fill': its "
                                    f"{', '.join(FILL_KEYS)})")
    gaps = data.get("gaps")
    if not isinstance(gaps, list):
        raise MotionFileError(path, "'gaps' is not a list")
    out = []
    for k, g in enumerate(gaps, 1):
        if not isinstance(g, dict):
            raise MotionFileError(path, f"gap {k}: not an object with {', '.join(GAP_KEYS)}")
        missing = [key for key in GAP_KEYS if key not in g]
        extra = sorted(set(g) - set(GAP_KEYS))
        if missing or extra:
            raise MotionFileError(path, f"gap {k}: " + (f"no {missing[0]!r}" if missing else
                                                        f"unknown key {_shown(extra[0])}")
                                  + f" (a gap has {', '.join(GAP_KEYS)})")
        if not isinstance(g["marker"], str) or not g["marker"]:
            raise MotionFileError(path, f"gap {k}: marker {_shown(g['marker'])} is not a label")
        if not _whole_number(g["point"]) or g["point"] < 0:
            raise MotionFileError(path, f"gap {k}: point {_shown(g['point'])} is not a point's index (0 or more)")
        if not (_whole_number(g["first"]) and _whole_number(g["last"])) or g["last"] < g["first"]:
            raise MotionFileError(path, f"gap {k}: frames {_shown(g['first'])} to {_shown(g['last'])} are not "
                                        "whole numbers, first to last")
        if not isinstance(g["choice"], str) or not g["choice"]:
            raise MotionFileError(path, f"gap {k}: choice {_shown(g['choice'])} is not 'blend', a member or "
                                        "'unfilled'")
        out.append(Decision(g["marker"], g["first"], g["last"], g["choice"], g["point"]))
    return Decisions(str(path), take, made_by, tuple(out), fill)


def check_take(decisions: Decisions, take: Motion, take_name: str = "the take") -> None:
    """MotionFileError naming the file unless it was made for ``take`` (the take before the fill,
    called ``take_name``): its fingerprint. Cheap: made before the fill.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()
    >>> path = write_decisions(Path(tempfile.mkdtemp()) / "choices.json", gappy, [])
    >>> check_take(read_decisions(path), gappy)  # its own take: nothing to say
    >>> check_take(read_decisions(path), take, "walk.c3d")  # the take without the gap: another fingerprint
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...choices.json: made for another take, not walk.c3d (its take ...
    """
    if decisions.take != take.fingerprint():
        raise MotionFileError(decisions.path, f"made for another take, not {printable(take_name)} "
                                              "(its take fingerprint differs)")


def _resolve(decisions: Decisions, take: Motion, result: FillResult, take_name: str) -> list[tuple[int, str]]:
    """(gap index into ``result.members``, choice) of each decision that changes the fill,
    every decision checked first."""
    members = result.members
    if members is None:
        raise MotionFileError(decisions.path, "decisions choose among the default fill's members: use it "
                                              "(--method auto, not --online)")
    left = {(lg.gap.point, lg.gap.start): lg.reason for lg in result.left}
    whole = members.whole()
    index = {m: i for i, m in enumerate(members.members)}
    seen: dict[int, int] = {}
    out = []
    for k, d in enumerate(decisions.gaps, 1):
        where = f"gap {k} ({printable(d.marker)[:SHOWN]} frames {d.frames})"
        p = d.point
        if p is None or p >= take.n_points or take.labels[p] != d.marker:
            there = "no such point" if p is None or p >= take.n_points else f"it is {_shown(take.labels[p])}"
            raise MotionFileError(decisions.path, f"{where}: no marker {_shown(d.marker)} at point {p} of "
                                                  f"{printable(take_name)} ({there})")
        if not take.fillable[p]:
            raise MotionFileError(decisions.path, f"{where}: point {p} of {printable(take_name)} is not a marker "
                                                  f"(a {take.kinds[p]} point): nothing to decide")
        a, b = d.first - take.first_frame, d.last - take.first_frame + 1
        g = members.gap(p, a, b)
        if g is None:
            raise MotionFileError(decisions.path, f"{where}: {printable(take_name)} has no such gap (a gap is "
                                                  "named by its first and last missing frames)")
        if not members.blended[g]:
            why = left.get((p, a), "held, not estimated (--edges hold)")
            raise MotionFileError(decisions.path, f"{where}: the default fill does not fill it ({why}); only the "
                                                  "gaps it fills can be decided")
        if g in seen:
            raise MotionFileError(decisions.path, f"{where}: decided twice (gap {seen[g]} too)")
        seen[g] = k
        if d.choice in (BLEND, UNFILLED):
            if d.choice == UNFILLED:
                out.append((g, d.choice))
            continue
        if d.choice not in index:
            raise MotionFileError(decisions.path, f"{where}: choice {_shown(d.choice)} is not 'blend', 'unfilled' "
                                                  "or a member of the fill (its members: "
                                                  f"{', '.join(members.members)})")
        if not whole[index[d.choice], g]:
            raise MotionFileError(decisions.path, f"{where}: {d.choice} did not fill this gap whole; choose another")
        out.append((g, d.choice))
    return out


def apply_decisions(take: Motion, result: FillResult, decisions: Decisions, take_name: str = "the take") -> FillResult:
    """The default fill ``result`` of ``take`` (the take before the fill) with ``decisions``
    honoured: a gap given a member has that member's own estimate (``result.members``: the values
    the blend weighed, to the last bit), its σ the member's by the same error model and its
    source the member; a gap given ``"unfilled"`` is left missing, its reason
    :func:`left_reason` (first among ``left``, which ``fill``'s summary lists); every other sample
    is the fill's as it was. MotionFileError naming the file, before anything changes, for a file
    of another take or fill (``result.members.fill``: :func:`check_fill`) or a decision the fill
    cannot take.

    Examples
    --------
    >>> import tempfile
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.ensemble.auto import AutoFill
    >>> take = read_motion(sample_path()).frames(0, 200)
    >>> pos = take.positions.copy()
    >>> pos[50:70, 4] = pos[100:110, 6] = np.nan
    >>> gappy = take.with_positions(pos)
    >>> result = AutoFill(network=None, gap_network=None, jobs=1).transform(gappy)
    >>> choices = [Decision(take.labels[4], 51, 70, "spline"), Decision(take.labels[6], 101, 110, "unfilled")]
    >>> path = write_decisions(Path(tempfile.mkdtemp()) / "choices.json", gappy, choices, fill=result.members.fill)
    >>> decided = apply_decisions(gappy, result, read_decisions(path))
    >>> spline = result.members.estimate("spline", result.members.gap(4, 50, 70))
    >>> bool(np.array_equal(decided.motion.positions[50:70, 4] * take.scale_to_mm(), spline))
    True
    >>> decided.n_filled, [lg.reason for lg in decided.left]
    (20, ['left by decision (choices.json)'])
    """
    check_take(decisions, take, take_name)
    if result.members is not None:
        check_fill(decisions, result.members.fill)
    chosen = _resolve(decisions, take, result, take_name)
    if not chosen:
        return result
    members = result.members
    pos = result.motion.positions.copy()
    filled = result.filled.copy()
    sigma = None if result.sigma is None else result.sigma.copy()
    source = None if result.source is None else result.source.copy()
    names = list(result.source_names)
    left: list[LeftGap] = []  # the gaps left by decision first: a summary lists the first few left
    scale = result.motion.scale_to_mm()
    uncertainty = shipped_uncertainty()
    n = take.n_frames
    for g, choice in chosen:
        p, a, b = int(members.points[g]), int(members.starts[g]), int(members.stops[g])
        if choice == UNFILLED:
            pos[a:b, p] = np.nan
            filled[a:b, p] = False
            if sigma is not None:
                sigma[a:b, p] = np.nan
            if source is not None:
                source[a:b, p] = -1
            left.append(LeftGap(Gap(p, a, b), left_reason(decisions.path)))
            continue
        pos[a:b, p] = members.estimate(choice, g) / scale
        m = members.members.index(choice)
        if sigma is not None:
            expected = members.expected_mm[m, g:g + 1]
            sigma[a:b, p] = sample_sigma(expected, members.starts[g:g + 1], members.stops[g:g + 1], n,
                                         uncertainty.profile, uncertainty.scale.get(choice, np.nan)) \
                if np.isfinite(expected).all() else np.nan
        if source is not None:
            if choice not in names:
                names.append(choice)
            source[a:b, p] = names.index(choice)
    left += result.left
    shares, notes = _shares_and_notes(result, chosen, decisions)
    decided = np.zeros(len(members), bool)
    decided[[g for g, _ in chosen]] = True
    return replace(result, motion=result.motion.with_positions(pos), filled=filled, left=tuple(left), sigma=sigma,
                   source=source, source_names=tuple(names), shares=shares, notes=notes,
                   members=replace(members, blended=members.blended & ~decided))


def _shares_and_notes(result: FillResult, chosen: list[tuple[int, str]], decisions: Decisions):
    """The filled samples' shares by method once the decisions are in, and the notes: the blend's
    shares line said again, and what the decisions did."""
    members = result.members
    lengths = (members.stops - members.starts).astype(float)
    choice_of = dict(chosen)
    totals: Counter = Counter()
    for g in np.flatnonzero(members.blended):
        c = choice_of.get(int(g))
        if c == UNFILLED:
            continue
        if c is not None:
            totals[c] += lengths[g]
        else:
            for i, m in enumerate(members.members):
                if members.weights[i, g] > 0:
                    totals[m] += members.weights[i, g] * lengths[g]
    norm = sum(totals.values())
    shares = {m: v / norm for m, v in sorted(totals.items(), key=lambda kv: -kv[1]) if v > 0} if norm else {}
    old = "blend: " + ", ".join(f"{m} {100 * v:.0f} %" for m, v in result.shares.items()) if result.shares else None
    notes = [note for note in result.notes if note != old]
    if shares:
        notes.append("filled by: " + ", ".join(f"{m} {100 * v:.0f} %" for m, v in shares.items())
                     + " (the blend's weights, and the decisions)")
    counts = Counter(c for _, c in chosen)
    said = [f"{n} by {c}" for c, n in sorted(counts.items()) if c != UNFILLED]
    if counts[UNFILLED]:
        said.append(f"{counts[UNFILLED]} left unfilled")
    notes.append(f"decisions: {printable(decisions.name)}: {len(decisions.gaps)} gaps decided, "
                 f"{len(chosen)} changed from the blend ({', '.join(said)})")
    return shares, tuple(notes)
