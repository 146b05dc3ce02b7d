"""Decisions per gap: which of the default fill's estimates a gap keeps, as the report's page
exports them and ``mocapfill fill take.c3d -o out.c3d --decisions choices.json`` applies them.

The file is small JSON::

    {"format": "mocapfill-decisions", "version": 1, "mocapfill": "0.1.0",
     "take": "<Motion.fingerprint() of the take before the fill>", "file": "take.c3d",
     "gaps": [{"marker": "Male:LKNE", "first": 121, "last": 135, "choice": "rigid"},
              {"marker": "Male:RTOE", "first": 410, "last": 470, "choice": "unfilled"}]}

``first`` and ``last`` are the gap's first and last frames as the file numbers them (its first
frame and on, as ``fill`` prints them); ``choice`` is ``"blend"`` (the default), a member's name
(that member's own estimate of the gap, the values the blend weighed) or ``"unfilled"`` (the gap
left missing, its reason "left by decision (FILE)"). A gap not named keeps the blend.

The file is read as untrusted and refused in one line naming it (:class:`MotionFileError`) if
it is not such a file, was made by another mocapfill version (the members' estimates, and so
what a choice means, may differ) or for another take (its fingerprint), or names a gap the
default fill does not fill, a member that did not fill the gap whole, or a gap twice. Every
check is made before anything is written.
"""

from __future__ import annotations

import os
import re
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..version import __version__
from ..fills.results import FillResult, LeftGap
from ..gaps import Gap
from ..io.errors import MotionFileError, printable
from ..io.jsonfile import read_json, write_json
from ..motion import Motion
from .uncertainty import sample_sigma, shipped_uncertainty

FORMAT = "mocapfill-decisions"
VERSION = 1
BLEND, UNFILLED = "blend", "unfilled"
KEYS = ("format", "version", "mocapfill", "take", "file", "gaps")
GAP_KEYS = ("marker", "first", "last", "choice")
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


@dataclass(frozen=True)
class Decision:
    """One gap's choice: its marker's label, its first and last frames as the file numbers
    them, and ``"blend"``, a member's name or ``"unfilled"``.

    Examples
    --------
    >>> Decision("Male:LKNE", 21, 35, "spline").frames
    '21-35'
    """

    marker: str
    first: int
    last: int
    choice: str

    @property
    def frames(self) -> str:
        return f"{self.first}-{self.last}"


@dataclass(frozen=True)
class Decisions:
    """A decisions file as read (:func:`read_decisions`): where it came from, the take's
    fingerprint, the mocapfill version that made it and the gaps' choices."""

    path: str
    take: str
    mocapfill: str
    gaps: tuple[Decision, ...]

    @property
    def name(self) -> str:
        return Path(self.path).name


def decisions_dict(take: Motion, choices: Sequence[Decision], file: str = "") -> dict:
    """The JSON a decisions file holds, for ``take`` (the take before the fill; ``file``: its
    file's name, for the reader): what the report's page exports.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> d = decisions_dict(gappy, [Decision("Male:LKNE", 21, 35, "unfilled")], "walk.c3d")
    >>> d["format"], d["take"] == gappy.fingerprint(), d["gaps"]
    ('mocapfill-decisions', True, [{'marker': 'Male:LKNE', 'first': 21, 'last': 35, 'choice': 'unfilled'}])
    """
    return {"format": FORMAT, "version": VERSION, "mocapfill": __version__, "take": take.fingerprint(),
            "file": file, "gaps": [{"marker": d.marker, "first": int(d.first), "last": int(d.last),
                                    "choice": d.choice} for d in choices]}


def write_decisions(path: str | os.PathLike[str], take: Motion, choices: Sequence[Decision], file: str = "",
                    overwrite: bool = False) -> Path:
    """Write a decisions file (:func:`decisions_dict`) atomically, as the page's Export does.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()
    >>> choices = [Decision("Male:LKNE", 21, 35, "spline")]
    >>> path = write_decisions(Path(tempfile.mkdtemp()) / "choices.json", gappy, choices)
    >>> read_decisions(path).gaps
    (Decision(marker='Male:LKNE', first=21, last=35, choice='spline'),)
    """
    write_json(path, decisions_dict(take, choices, file), overwrite=overwrite)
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
    >>> _ = path.write_text(json.dumps({"format": "mocapfill-decisions", "version": 1, "mocapfill": "0.0.1",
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
        if not (_whole_number(g["first"]) and _whole_number(g["last"])) or g["last"] < g["first"]:
            raise MotionFileError(path, f"gap {k}: frames {_shown(g['first'])} to {_shown(g['last'])} are not "
                                        "whole numbers, first to last")
        if not isinstance(g["choice"], str) or not g["choice"]:
            raise MotionFileError(path, f"gap {k}: choice {_shown(g['choice'])} is not 'blend', a member or "
                                        "'unfilled'")
        out.append(Decision(g["marker"], g["first"], g["last"], g["choice"]))
    return Decisions(str(path), take, made_by, tuple(out))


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
    points_of: dict[str, list[int]] = {}
    for p, label in enumerate(take.labels):
        points_of.setdefault(label, []).append(p)
    left = {(lg.gap.point, lg.gap.start): lg.reason for lg in result.left}
    whole = members.whole()
    index = {m: i for i, m in enumerate(members.members)}
    seen: dict[int, int] = {}
    out = []
    for k, d in enumerate(decisions.gaps, 1):
        where = f"gap {k} ({printable(d.marker)[:SHOWN]} frames {d.frames})"
        points = [p for p in points_of.get(d.marker, []) if take.fillable[p]]
        if not points:
            raise MotionFileError(decisions.path, f"{where}: no marker {_shown(d.marker)} in {printable(take_name)}")
        if len(points) > 1:
            raise MotionFileError(decisions.path, f"{where}: the label names {len(points)} markers of "
                                                  f"{printable(take_name)}; a decision cannot tell them apart")
        p, a, b = points[0], d.first - take.first_frame, d.last - take.first_frame + 1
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
    of another take or a decision the fill cannot take.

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
    >>> path = write_decisions(Path(tempfile.mkdtemp()) / "choices.json", gappy, choices)
    >>> decided = apply_decisions(gappy, result, read_decisions(path))
    >>> spline = result.members.estimate("spline", result.members.gap(4, 50, 70))
    >>> bool(np.array_equal(decided.motion.positions[50:70, 4] * take.scale_to_mm(), spline))
    True
    >>> decided.n_filled, [lg.reason for lg in decided.left]
    (20, ['left by decision (choices.json)'])
    """
    check_take(decisions, take, take_name)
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
