"""Pattern (donor-trajectory) fill: the gap takes the shape of a correlated marker's motion."""

from __future__ import annotations

import numpy as np

from ..gaps import runs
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
    summary = "the gap follows a correlated donor marker's trajectory (Vicon's pattern fill)"

    def __init__(self, max_gap: float | None = None, donor: str | None = None) -> None:
        super().__init__(max_gap)
        self.donor = donor
        self._donor_index: int | None = None

    def transform(self, motion):
        self._donor_index = None
        if self.donor is not None:
            idx = list(np.flatnonzero(motion.fillable))
            self._donor_index = idx.index(motion.index_of([self.donor])[0])
        return super().transform(motion)

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float) -> np.ndarray:
        from ..geometry import pair_distance_stats

        out = np.full_like(positions, np.nan)
        observed = np.isfinite(positions).all(axis=2)
        n = positions.shape[0]
        _, sd, count = pair_distance_stats(positions)
        for p in np.flatnonzero(fill_mask.any(axis=0)):
            for a, b in runs(fill_mask[:, p]):
                lo, hi = a - 1, b  # anchor frames
                has_lo, has_hi = lo >= 0 and observed[lo, p], hi < n and observed[hi, p]
                if not (has_lo or has_hi):
                    continue
                need = slice(max(lo, 0), min(hi + 1, n))
                ok = observed[need].all(axis=0)
                ok[p] = False
                if self._donor_index is not None:
                    cands = [self._donor_index] if ok[self._donor_index] else []
                else:
                    score = np.where(ok & (count[p] > 10), sd[p], np.inf)
                    cands = [int(np.argmin(score))] if np.isfinite(score).any() else []
                if not cands:
                    continue
                out[a:b, p] = match_gap_ends(positions[:, cands[0]], positions[:, p], a, b)
        return out
