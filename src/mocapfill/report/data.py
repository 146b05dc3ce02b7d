"""What a report shows, packed for the page: the take's markers frame by frame (decimated so that
an hour-long take stays a file of a few tens of MB at most), each sample's state (observed,
filled, left missing) and σ, the gaps with what filled them or why they were left, and the
segments to draw.

Positions travel as 16-bit integers in steps of at most 1 mm about the take's own box (the
player draws at screen resolution; the file's own values are untouched), σ in 0.1 mm steps,
all base64 in one JSON object.
"""

from __future__ import annotations

import base64
from collections import Counter
from dataclasses import dataclass

import numpy as np

from ..version import __version__
from ..errors import TakeError
from ..ensemble.estimates import gap_samples
from ..fills.results import MemberEstimates
from ..gaps import gap_arrays
from ..io.errors import printable
from ..motion import Motion
from .segments import segments

#: the packed arrays' budget (bytes; base64 makes it 16 MB in the page): decimation keeps a take within it
MAX_BYTES = 12_000_000
#: the share of the budget the members' part may take (past the per-gap numbers, which every
#: decidable gap gets: its members' tracks, the longest gaps' first)
DECIDE_SHARE = 1 / 3
NONE16 = 65535  # a uint16 number not known
OBSERVED, FILLED, MISSING = 0, 1, 2
OFFSET = 32767  # a stored position is origin + (value + OFFSET) * quantum


def positions_of(packed: dict) -> np.ndarray:
    """The (shown frames, markers, 3) mm positions a packed report holds (NaN where missing):
    what the page's script decodes.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> packed = pack(ReportInput(take, take, "linear"))
    >>> shown = positions_of(packed)
    >>> shown.shape, bool(np.nanmax(np.abs(shown - take.positions)) < 0.05)  # quantised to the page's 16 bits
    ((60, 41, 3), True)
    """
    q = np.frombuffer(base64.b64decode(packed["positions"]), np.int16).reshape(packed["shown"], -1, 3)
    out = np.asarray(packed["origin"]) + (q.astype(float) + OFFSET) * packed["quantum"]
    return np.where((q == -32768).all(axis=2, keepdims=True), np.nan, out)


@dataclass(frozen=True)
class ReportInput:
    """A take before and after its fill, and what the fill says of it. ``sigma`` (frames,
    points) mm, NaN where unknown; ``source`` (frames, points) index into ``source_names``, -1
    where not filled (None: every filled sample by ``method``); ``left``: (point, start, stop,
    reason) of the gaps left; ``notes``: lines of the fill's own summary.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> report = ReportInput(gappy, take, "linear", title="walk")
    >>> pack(report)["summary"]["filled_samples"]
    15
    """

    original: Motion
    filled: Motion
    method: str
    sigma: np.ndarray | None = None
    source: np.ndarray | None = None
    source_names: tuple[str, ...] = ()
    left: tuple[tuple[int, int, int, str], ...] = ()
    notes: tuple[str, ...] = ()
    shares: dict | None = None
    title: str = ""
    #: the default fill's members' own estimates of each gap (``FillResult.members``): the page
    #: then lets the user decide per gap and export the choices (``fill --decisions``)
    members: MemberEstimates | None = None


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def up_axis(motion: Motion, positions_mm: np.ndarray) -> int:
    """The vertical axis: y for skeletal formats (BVH, ASF/AMC are y-up), else z (as C3D and TRC
    takes from Vicon, Qualisys and CMU are) unless y spans the body clearly more within frames.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 10)
    >>> up_axis(take, take.positions)  # a Vicon C3D: z up
    2
    >>> up_axis(take, take.positions[..., [0, 2, 1]])  # the body spans y: y up
    1
    """
    if motion.info.get("format") in ("bvh", "amc"):
        return 1
    with np.errstate(invalid="ignore"):
        extent = np.nanmedian(np.nanmax(positions_mm, axis=1) - np.nanmin(positions_mm, axis=1), axis=0)
    return 1 if np.isfinite(extent).all() and extent[1] > 1.5 * extent[2] else 2


def pack(report: ReportInput, max_bytes: int = MAX_BYTES) -> dict:
    """The page's data object. TakeError for a take with no markers (only unlabelled points, or
    a model's outputs): the page shows markers and their gaps, and would be empty.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> data = pack(ReportInput(gappy, take, "linear"))
    >>> data["frames"], data["shown"], data["summary"]["gaps"], data["summary"]["marker_set"]
    (60, 60, 1, 'CMU 41')
    >>> pack(ReportInput(take.select([]), take.select([]), "linear"))
    Traceback (most recent call last):
    ...
    mocapfill.errors.TakeError: no markers to report on: its points are none
    """
    original, filled = report.original, report.filled
    cols = np.flatnonzero(original.fillable)
    if not cols.size:
        kinds = Counter(original.kinds)
        raise TakeError("no markers to report on: its points are " +
                        (", ".join(f"{n} {k}" for k, n in kinds.items()) or "none"))
    labels = [original.labels[i] for i in cols]
    n, p = original.n_frames, cols.size
    pos = filled.positions[:, cols] * filled.scale_to_mm()
    missing0 = original.missing[:, cols]
    missing1 = filled.missing[:, cols]
    state = np.where(~missing0, OBSERVED, np.where(missing1, MISSING, FILLED)).astype(np.uint8)
    # the gaps, at full resolution: point, start, stop, what filled it (-1: left, with a reason)
    points, starts, stops = gap_arrays(missing0)
    filled_gap = ~missing1[starts, points] if points.size else np.zeros(0, bool)
    reasons = {(int(np.searchsorted(cols, pt)), int(a)): reason for pt, a, b, reason in report.left
               if pt in set(cols.tolist())}
    reason_names = sorted(set(reasons.values()) | {"not filled"})
    reason_of = np.array([reason_names.index(reasons.get((int(k), int(a)), "not filled"))
                          for k, a, ok in zip(points, starts, filled_gap) if not ok], dtype=np.uint8)
    g_reason = np.zeros(points.size, np.uint8)
    g_reason[~filled_gap] = reason_of
    if report.source is None:
        g_method = np.where(filled_gap, 0, -1).astype(np.int8)
    else:
        g_method = np.where(filled_gap, report.source[:, cols][starts, points], -1).astype(np.int8)
    sigma = np.full((n, p), np.nan) if report.sigma is None else report.sigma[:, cols]
    if points.size:
        pt_s, fr_s, offsets = gap_samples((n, p), points, starts, stops)
        with np.errstate(invalid="ignore"):
            g_sigma = np.fmax.reduceat(sigma[fr_s, pt_s], offsets)
    else:
        g_sigma = np.zeros(0)
    g_sigma = np.where(np.isfinite(g_sigma), np.clip(np.round(g_sigma * 10.0), 0, 65534), 65535).astype(np.uint16)
    # the frames, and the members' estimates of the gaps a user may decide: decimated alike, to
    # the budget the gaps leave (the tracks of the longest gaps first, within their share)
    per_frame = p * (3 * 2 + 1 + 2)
    rows = _decidable(report.members, cols, points, starts, stops)
    n_members = len(report.members.members) if report.members is not None else 0
    # per decidable gap its numbers (expected error, strays: uint16, weight, filled whole: uint8,
    # per member; the blend's expected error), always sent; per gap with its members' tracks one
    # shown frame of rounding per member, and 3 int16 per member and shown frame inside the gap
    per_numbers, per_row, per_sample = 6 * n_members + 2, 6 * n_members, 6 * n_members
    lengths = (stops - starts)[rows >= 0] if points.size else np.zeros(0, int)
    numbers = per_numbers * lengths.size
    avail, share = max_bytes - 15 * points.size - numbers, max(0.0, DECIDE_SHARE * max_bytes - numbers)

    def tracks_bytes(step: int) -> float:  # the members' tracks at a step, within what their share leaves
        return min(share, per_row * lengths.size + per_sample * float(lengths.sum()) / step)

    step = max(1, int(np.ceil(n * per_frame / max(max_bytes // 4, avail))))  # the frames' own step
    while n * per_frame / step > max(max_bytes // 4, avail - tracks_bytes(step)):
        step += 1
    cost = per_row + per_sample * lengths / step
    kept = np.ones(lengths.size, bool)
    if cost.sum() > share:  # the longest gaps' tracks that fit the share
        order = np.argsort(-lengths, kind="stable")
        kept[:] = False
        kept[order[np.cumsum(cost[order]) <= share]] = True
    shown = np.arange(0, n, step)
    finite = np.isfinite(pos)
    lo = np.nanmin(np.where(finite, pos, np.nan), axis=(0, 1)) if finite.any() else np.zeros(3)
    hi = np.nanmax(np.where(finite, pos, np.nan), axis=(0, 1)) if finite.any() else np.ones(3)
    quantum = float(max(0.05, np.max(hi - lo) / 65000.0))
    # 0 ... 65 000 steps about the box, stored from -32 767 (-32 768 marks a missing sample)
    q = np.where(np.isfinite(pos[shown]), np.round((pos[shown] - lo) / quantum) - OFFSET, -32768).astype(np.int16)
    sig_q = np.where(np.isfinite(sigma[shown]), np.clip(np.round(sigma[shown] * 10.0), 0, 65534), 65535)
    up = up_axis(original, pos[shown])
    lines_of, pairs = segments(labels, pos[shown])
    names = list(report.source_names) if report.source is not None else [report.method]
    decide = None if report.members is None else \
        _decide_data(report, cols, rows, kept, starts, stops, step, lo, quantum, int(lengths[kept].min()) if
                     (~kept).any() and kept.any() else None)
    left_counts = Counter(reason_names[i] for i in g_reason[g_method < 0].tolist())
    return {
        "title": printable(report.title), "labels": labels, "rate": original.rate, "frames": n, "first_frame": original.first_frame,
        "step": step, "shown": int(shown.size), "origin": lo.tolist(), "quantum": quantum, "offset": OFFSET, "up": up,
        "positions": _b64(q), "state": _b64(state[shown]), "sigma": _b64(sig_q.astype(np.uint16)),
        "segments": pairs, "segments_from": lines_of, "methods": names, "reasons": reason_names,
        "gaps": {"point": _b64(points.astype(np.uint16)), "start": _b64(starts.astype(np.int32)),
                 "stop": _b64(stops.astype(np.int32)), "method": _b64(g_method), "reason": _b64(g_reason),
                 "sigma": _b64(g_sigma), "count": int(points.size)},
        "decide": decide,
        "summary": {
            "method": report.method,
            "shares": report.shares or ({report.method: 1.0} if (state == FILLED).any() else {}),
            "filled_samples": int((state == FILLED).sum()), "missing_samples": int(missing0.sum()),
            "gaps": int(points.size), "gaps_left": int((g_method < 0).sum()), "left_reasons": dict(left_counts),
            "markers": p, "marker_set": lines_of, "notes": list(report.notes),
            "sigma_median_mm": round(float(np.nanmedian(sigma)), 2) if np.isfinite(sigma).any() else None,
            "decimated": step > 1,
        },
    }


def _decidable(members: MemberEstimates | None, cols: np.ndarray, points: np.ndarray, starts: np.ndarray,
               stops: np.ndarray) -> np.ndarray:
    """Per gap of the page (``points`` index ``cols``), its index among ``members``' gaps if the
    fill's blend filled it (a user may decide it), else -1."""
    out = np.full(points.size, -1, np.int64)
    if members is None or not points.size:
        return out
    index = {(int(p), int(a)): i for i, (p, a) in enumerate(zip(members.points, members.starts))}
    for k, (c, a, b) in enumerate(zip(cols[points], starts, stops)):
        i = index.get((int(c), int(a)))
        if i is not None and members.stops[i] == b and members.blended[i]:
            out[k] = i
    return out


def _u16(values: np.ndarray) -> np.ndarray:
    """mm as uint16 steps of 0.1 mm (NONE16 where not known)."""
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(values), np.clip(np.round(values * 10.0), 0, NONE16 - 1), NONE16).astype(np.uint16)


def _decide_data(report: ReportInput, cols: np.ndarray, rows: np.ndarray, kept: np.ndarray, starts: np.ndarray, stops: np.ndarray,
                 step: int, lo: np.ndarray, quantum: float, min_length: int | None) -> dict:
    """What the page's per-gap decisions need: the take's fingerprint, this version and the
    fill's identity (its options and shipped models: the exported file names them), the page's
    markers' points in the take (``cols``: a decision names its marker by label and point), the
    members, per page gap whether it can be decided (0: no, 1: yes, its members' tracks not drawn, to keep
    the page small, 2: yes, its members' tracks here too) and, per decidable gap, each member's
    expected error, how far it strays from the others, its weight and whether it filled the gap
    whole, and the blend's expected error; per gap with its tracks (``kept`` of the decidable
    ones, the longest first where the budget is short), each member's estimate at the shown
    frames inside the gap (as the frames are decimated and quantised; clipped to the take's box)."""
    members = report.members
    m = len(members.members)
    decidable = np.zeros(rows.size, np.uint8)
    decidable[rows >= 0] = 1
    with_tracks = np.flatnonzero(rows >= 0)[kept]
    decidable[with_tracks] = 2
    g = rows[rows >= 0]  # every decidable gap's numbers
    whole = members.whole()[:, g].T if g.size else np.zeros((0, m), bool)
    offsets = members.offsets()
    tracks = []
    for k, i in zip(with_tracks, rows[with_tracks]):
        f = np.arange(-(-int(starts[k]) // step), -(-int(stops[k]) // step)) * step  # shown frames inside the gap
        rel = f - int(starts[k]) + int(offsets[i])
        for name in members.members:
            v = members.values[name][rel]  # mm, as the frames' positions
            q = np.where(np.isfinite(v), np.clip(np.round((v - lo) / quantum) - OFFSET, -32767, 32767), -32768)
            tracks.append(q.astype(np.int16).ravel())
    packed_tracks = np.concatenate(tracks) if tracks else np.zeros(0, np.int16)
    return {
        "fingerprint": report.original.fingerprint(), "mocapfill": __version__, "file": printable(report.title),
        "fill": None if members.fill is None else dict(members.fill),
        "points": [int(c) for c in cols],
        "members": list(members.members), "decidable": _b64(decidable),
        "expected": _b64(_u16(members.expected_mm[:, g].T)), "strays": _b64(_u16(members.strays_mm[:, g].T)),
        "weights": _b64(np.clip(np.round(members.weights[:, g].T * 200), 0, 200).astype(np.uint8)),
        "whole": _b64(whole.astype(np.uint8)), "blend": _b64(_u16(members.blend_mm[g])),
        "tracks": _b64(packed_tracks), "rows": int(g.size), "drawn": int(with_tracks.size),
        "decidable_count": int((rows >= 0).sum()),
        "min_length": min_length,
    }
