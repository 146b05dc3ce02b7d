"""The default fill's first stage, as data: the gaps it fills (:class:`GapTable`) and every
member's estimate of them with the features a blend reads (:class:`Estimates`).

A module of its own because both stages and the fit of the blend speak these types: the first
stage (:meth:`mocapfill.ensemble.auto.AutoFill.estimate`) makes them, :func:`mocapfill.ensemble.blend.blend`
combines them, :func:`mocapfill.ensemble.blend_fit.training_gaps` scores them against the truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..gaps import runs_mask
from ..motion import Motion


@dataclass(frozen=True)
class GapTable:
    """The gaps of a take that the default fill fills, ordered by point then start: point,
    start, stop, each one's kind (``GapKinds.kind``), the share of the other markers missing
    during it and the share of the take's frames its marker is seen in.

    Examples
    --------
    >>> import numpy as np
    >>> gaps = GapTable(np.array([0, 1]), np.array([2, 0]), np.array([4, 3]), np.zeros((2, 4), int),
    ...                 np.zeros(2), np.ones(2))
    >>> len(gaps), [a.tolist() for a in gaps.samples((5, 2))]   # (points, frames, where each gap begins)
    (2, [[0, 0, 1, 1, 1], [2, 3, 0, 1, 2], [0, 2]])
    """

    points: np.ndarray
    starts: np.ndarray
    stops: np.ndarray
    kinds: np.ndarray  # (gaps, 4) int
    crowd: np.ndarray
    seen: np.ndarray

    def __len__(self) -> int:
        return int(self.points.size)

    def samples(self, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`gap_samples` of these gaps in a take of ``shape`` (frames, points)."""
        return gap_samples(shape, self.points, self.starts, self.stops)


@dataclass(frozen=True)
class Estimates:
    """The first stage's output: every member's estimate of the take's gap samples (mm, (samples,
    3), gap after gap in the order of ``gaps.samples``; NaN where the member could not fill), the
    gaps, and per member its (gaps, FEATURES) features. Only the gaps' samples are kept: a
    member's whole take, six times over, was most of a long take's memory.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import Motion
    >>> take = Motion(np.zeros((5, 2, 3)), ("a", "b"), rate=100, units="mm")
    >>> gaps = GapTable(np.array([1]), np.array([0]), np.array([3]), np.zeros((1, 4), int), np.zeros(1), np.ones(1))
    >>> est = Estimates(take, {"spline": np.ones((3, 3))}, gaps, {"spline": np.zeros((1, 10))})
    >>> est.members, est.positions("spline")[:, 1, 0].tolist()
    (('spline',), [1.0, 1.0, 1.0, nan, nan])
    """

    motion: Motion
    values: Mapping[str, np.ndarray]
    gaps: GapTable
    features: Mapping[str, np.ndarray]
    notes: tuple[str, ...] = ()
    #: the take's ``pair_distance_stats`` over its fillable markers, where the first stage
    #: computed them (the distance constraints need them too; None: computed again)
    distances: tuple | None = None

    @property
    def members(self) -> tuple[str, ...]:
        return tuple(self.values)

    def positions(self, member: str) -> np.ndarray:
        """``member``'s estimate as a take: (frames, points, 3) mm, NaN off the gaps and where it
        could not fill."""
        pt, fr, _ = self.gaps.samples((self.motion.n_frames, self.motion.n_points))
        out = np.full(self.motion.positions.shape, np.nan)
        out[fr, pt] = self.values[member]
        return out


def gap_samples(shape: tuple[int, int], points: np.ndarray, starts: np.ndarray, stops: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points, frames) of every sample of the gaps, gap after gap (gaps ordered by point, then
    start, as ``gaps.gap_arrays`` gives them), and where each gap's samples begin (empty
    without gaps): for sums per gap with ``np.add.reduceat``.

    Examples
    --------
    >>> import numpy as np
    >>> pt, fr, offsets = gap_samples((5, 2), np.array([0, 1]), np.array([2, 0]), np.array([4, 3]))
    >>> pt.tolist(), fr.tolist(), offsets.tolist()
    ([0, 0, 1, 1, 1], [2, 3, 0, 1, 2], [0, 2])
    """
    pt, fr = np.nonzero(runs_mask(shape, points, starts, stops).T)
    offsets = np.concatenate(([0], np.cumsum(stops - starts)[:-1])).astype(np.int64) if points.size else \
        np.zeros(0, np.int64)
    return pt, fr, offsets


def gap_finite(values: np.ndarray, gaps: GapTable) -> np.ndarray:
    """Whether an estimate (of the gaps' samples) covers each gap whole.

    Examples
    --------
    >>> import numpy as np
    >>> gaps = GapTable(np.array([0, 1]), np.array([2, 0]), np.array([4, 3]), np.zeros((2, 4), int),
    ...                 np.zeros(2), np.ones(2))
    >>> values = np.ones((5, 3)); values[2] = np.nan       # the second gap's first sample unfilled
    >>> gap_finite(values, gaps).tolist()
    [True, False]
    """
    if not len(gaps):
        return np.zeros(0, bool)
    offsets = np.concatenate(([0], np.cumsum(gaps.stops - gaps.starts)[:-1]))
    return np.add.reduceat((~np.isfinite(values).all(axis=1)).astype(np.int64), offsets) == 0
