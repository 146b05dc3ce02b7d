"""Gaps: runs of consecutive missing samples of one point, and the report ``info`` prints."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .motion import Motion


@dataclass(frozen=True)
class Gap:
    """Frames [start, stop) of point ``point`` are missing (0-based frame indices).

    Examples
    --------
    >>> gap = Gap(point=0, start=0, stop=5)
    >>> gap.length, gap.at_edge(100), Gap(0, 10, 20).at_edge(100)
    (5, True, False)
    """

    point: int
    start: int
    stop: int

    @property
    def length(self) -> int:
        return self.stop - self.start

    def at_edge(self, n_frames: int) -> bool:
        """Whether the gap touches the first or last frame, so one side has no observation."""
        return self.start == 0 or self.stop == n_frames


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of every run of True in a 1-D bool array.

    Examples
    --------
    >>> runs([False, True, True, False, True])
    [(1, 3), (4, 5)]
    """
    m = np.asarray(mask, dtype=bool).astype(np.int8)
    if m.size == 0:
        return []
    edges = np.diff(np.concatenate(([0], m, [0])))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1)
    return list(zip(starts.tolist(), stops.tolist()))


def gap_arrays(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points, starts, stops) of every run of True in a (frames, points) mask, ordered by
    point then start: :func:`find_gaps` as arrays, for takes with hundreds of thousands of gaps.

    Examples
    --------
    >>> import numpy as np
    >>> mask = np.array([[1, 0], [1, 1], [0, 1], [1, 0]], bool)
    >>> [a.tolist() for a in gap_arrays(mask)]
    [[0, 0, 1], [0, 3, 1], [2, 4, 3]]
    """
    n, p = mask.shape
    padded = np.zeros((p, n + 2), np.int8)
    padded[:, 1:-1] = mask.T
    edges = np.diff(padded, axis=1)  # (points, frames + 1)
    points, starts = np.nonzero(edges == 1)
    _, stops = np.nonzero(edges == -1)
    return points, starts, stops


def runs_mask(shape: tuple[int, int], points: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """The (frames, points) mask that is True on the given runs: the inverse of :func:`gap_arrays`
    (runs of one point neither overlap nor touch, as that gives them).

    Examples
    --------
    >>> import numpy as np
    >>> mask = np.array([[1, 0], [1, 1], [0, 1], [1, 0]], bool)
    >>> bool((runs_mask(mask.shape, *gap_arrays(mask)) == mask).all())
    True
    """
    marks = np.zeros((shape[0] + 1, shape[1]), np.int8)
    marks[starts, points] = 1
    marks[stops, points] = -1
    return np.cumsum(marks, axis=0, dtype=np.int8)[:-1] > 0


def run_positions(lengths: np.ndarray) -> np.ndarray:
    """Each sample's place in its run, for runs of ``lengths`` samples laid one after the other
    (a gap's samples, gap after gap): what indexes a run's samples from its first.

    Examples
    --------
    >>> run_positions(np.array([2, 0, 3])).tolist()
    [0, 1, 0, 1, 2]
    """
    lengths = np.asarray(lengths, np.int64)
    return np.arange(int(lengths.sum())) - np.repeat(np.cumsum(lengths) - lengths, lengths)


def run_sums(values: np.ndarray, points: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """Sum of a (frames, points) array over each run.

    Examples
    --------
    >>> import numpy as np
    >>> values = np.arange(8.0).reshape(4, 2)
    >>> mask = np.array([[1, 0], [1, 1], [0, 1], [1, 0]], bool)
    >>> run_sums(values, *gap_arrays(mask)).tolist()
    [2.0, 6.0, 8.0]
    """
    cum = np.zeros((values.shape[0] + 1, values.shape[1]), np.float64)
    np.cumsum(values, axis=0, out=cum[1:])
    return cum[stops, points] - cum[starts, points]


def find_gaps(missing: np.ndarray) -> list[Gap]:
    """Every gap of a (frames, points) missing mask, ordered by point then start.

    Examples
    --------
    >>> import numpy as np
    >>> find_gaps(np.array([[1, 0], [1, 1], [0, 1]], bool))
    [Gap(point=0, start=0, stop=2), Gap(point=1, start=1, stop=3)]
    """
    return [Gap(int(p), int(a), int(b)) for p, a, b in zip(*gap_arrays(missing))]


@dataclass(frozen=True)
class PointGapStats:
    """One point's line of a :class:`GapReport` (``mocapfill info``'s per-marker table).

    Examples
    --------
    >>> import numpy as np
    >>> pos = np.zeros((10, 1, 3)); pos[2:5] = np.nan
    >>> stats = gap_report(Motion(pos, ("LSHO",), 100.0)).per_point[0]
    >>> stats.label, stats.missing_samples, stats.gaps, stats.longest_gap_seconds
    ('LSHO', 3, 1, 0.03)
    """
    label: str
    kind: str
    missing_samples: int
    gaps: int
    longest_gap_frames: int
    longest_gap_seconds: float


@dataclass(frozen=True)
class GapReport:
    """What ``mocapfill info`` tells about a take.

    Examples
    --------
    >>> import numpy as np
    >>> pos = np.zeros((10, 2, 3)); pos[2:5, 0] = np.nan; pos[:, 1] = np.nan
    >>> report = gap_report(Motion(pos, ("A", "B"), 100.0))
    >>> report.gaps, report.missing_fraction, report.never_observed
    (2, 0.65, ('B',))
    >>> sorted(report.to_dict())[:3]
    ['duration_seconds', 'frames', 'gaps']
    """

    frames: int
    rate: float
    duration_seconds: float
    units: str
    points: int
    per_point: tuple[PointGapStats, ...]
    missing_samples: int
    missing_fraction: float
    gaps: int
    longest_gap_frames: int
    longest_gap_seconds: float
    never_observed: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["per_point"] = [asdict(p) for p in self.per_point]
        d["never_observed"] = list(self.never_observed)
        return d


def gap_report(motion: Motion) -> GapReport:
    """Per-point and total missing samples, gap counts and longest gaps of a take.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> report = gap_report(read_motion(sample_path()).frames(0, 60))
    >>> report.frames, report.points, report.rate
    (60, 41, 120.0)
    """
    missing = motion.missing
    per_point = []
    total_gaps = 0
    longest = 0
    for p, label in enumerate(motion.labels):
        lengths = [b - a for a, b in runs(missing[:, p])]
        total_gaps += len(lengths)
        lp = max(lengths, default=0)
        longest = max(longest, lp)
        per_point.append(
            PointGapStats(
                label=label,
                kind=motion.kinds[p],
                missing_samples=int(missing[:, p].sum()),
                gaps=len(lengths),
                longest_gap_frames=lp,
                longest_gap_seconds=lp / motion.rate,
            )
        )
    n_missing = int(missing.sum())
    never = tuple(
        lab for p, lab in enumerate(motion.labels) if motion.n_frames and missing[:, p].all()
    )
    return GapReport(
        frames=motion.n_frames,
        rate=motion.rate,
        duration_seconds=motion.duration,
        units=motion.units,
        points=motion.n_points,
        per_point=tuple(per_point),
        missing_samples=n_missing,
        missing_fraction=n_missing / missing.size if missing.size else 0.0,
        gaps=total_gaps,
        longest_gap_frames=longest,
        longest_gap_seconds=longest / motion.rate,
        never_observed=never,
    )
