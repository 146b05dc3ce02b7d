"""Pattern (donor-trajectory) fill: the gap takes the shape of a correlated marker's motion."""

from __future__ import annotations

import numpy as np

from ..geometry import pair_distance_stats
from .base import FillMethod
from .continuity import match_gap_ends


class PatternFill(FillMethod):
    """m(t) = d(t) + offset(t) across a gap, d a donor marker observed throughout it; the
    offset m - d is interpolated linearly from the frame before the gap to the frame after.

    Assumes the missing marker and its donor move together up to a slowly changing offset
    (markers on one segment or neighbouring segments). The donor is the candidate with the
    steadiest distance to the missing marker over the take (``donor`` names one instead).
    A gap at the take's edge keeps the one offset it has (the donor's motion is real data,
    so this extrapolates far less than holding a position would). The offsets are joined
    exactly as a model's estimate is (``continuity.match_gap_ends``), the donor's
    trajectory being the estimate.
    """

    name = "pattern"
    learns_distances = True
    summary = "the gap follows a correlated donor marker's trajectory (Vicon's pattern fill)"

    def __init__(self, max_gap: float | None = None, edges: str = "leave", donor: str | None = None) -> None:
        super().__init__(max_gap, edges)
        self.donor = donor
        self._donor_index: int | None = None

    def transform(self, motion, only=None):
        self._donor_index = None
        if self.donor is not None:
            idx = list(np.flatnonzero(motion.fillable))
            self._donor_index = idx.index(motion.index_of([self.donor])[0])
        return super().transform(motion, only)

    def _prepare(self, positions, rate, distances=None):
        _, sd, count = distances or pair_distance_stats(positions)
        return np.isfinite(positions).all(axis=2), sd, count

    def _fill_gap(self, positions, context, p, a, b):
        observed, sd, count = context
        n = positions.shape[0]
        lo, hi = a - 1, b  # anchor frames
        if not ((lo >= 0 and observed[lo, p]) or (hi < n and observed[hi, p])):
            return None
        ok = observed[max(lo, 0):min(hi + 1, n)].all(axis=0)
        ok[p] = False
        if self._donor_index is not None:
            donor = self._donor_index if ok[self._donor_index] else None
        else:
            score = np.where(ok & (count[p] > 10), sd[p], np.inf)
            donor = int(np.argmin(score)) if np.isfinite(score).any() else None
        if donor is None:
            return None
        return match_gap_ends(positions[:, donor], positions[:, p], a, b)
