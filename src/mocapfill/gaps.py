"""Gaps: runs of consecutive missing samples of one point, and the report ``info`` prints."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .motion import Motion


@dataclass(frozen=True)
class Gap:
    """Frames [start, stop) of point ``point`` are missing (0-based frame indices)."""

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
    """[start, stop) of every run of True in a 1-D bool array."""
    m = np.asarray(mask, dtype=bool).astype(np.int8)
    if m.size == 0:
        return []
    edges = np.diff(np.concatenate(([0], m, [0])))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1)
    return list(zip(starts.tolist(), stops.tolist()))


def gap_arrays(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points, starts, stops) of every run of True in a (frames, points) mask, ordered by
    point then start: :func:`find_gaps` as arrays, for takes with hundreds of thousands of gaps."""
    n, p = mask.shape
    padded = np.zeros((p, n + 2), np.int8)
    padded[:, 1:-1] = mask.T
    edges = np.diff(padded, axis=1)  # (points, frames + 1)
    points, starts = np.nonzero(edges == 1)
    _, stops = np.nonzero(edges == -1)
    return points, starts, stops


def runs_mask(shape: tuple[int, int], points: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """The (frames, points) mask that is True on the given runs: the inverse of :func:`gap_arrays`
    (runs of one point neither overlap nor touch, as that gives them)."""
    marks = np.zeros((shape[0] + 1, shape[1]), np.int8)
    marks[starts, points] = 1
    marks[stops, points] = -1
    return np.cumsum(marks, axis=0, dtype=np.int8)[:-1] > 0


def run_sums(values: np.ndarray, points: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """Sum of a (frames, points) array over each run."""
    cum = np.zeros((values.shape[0] + 1, values.shape[1]), np.float64)
    np.cumsum(values, axis=0, out=cum[1:])
    return cum[stops, points] - cum[starts, points]


def find_gaps(missing: np.ndarray) -> list[Gap]:
    """Every gap of a (frames, points) missing mask, ordered by point then start."""
    return [Gap(int(p), int(a), int(b)) for p, a, b in zip(*gap_arrays(missing))]


@dataclass(frozen=True)
class PointGapStats:
    label: str
    kind: str
    missing_samples: int
    gaps: int
    longest_gap_frames: int
    longest_gap_seconds: float


@dataclass(frozen=True)
class GapReport:
    """What ``mocapfill info`` tells about a take."""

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
    """Per-point and total missing samples, gap counts and longest gaps of a take."""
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
