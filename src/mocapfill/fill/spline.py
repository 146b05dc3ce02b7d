"""Cubic-spline interpolation within each marker's own trajectory."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from ..gaps import runs
from .base import FillMethod


class SplineFill(FillMethod):
    """Cubic spline through the observed samples around each gap.

    Assumes smooth motion of the marker itself: a cubic follows the curvature that a line
    cuts (Table 2-style short gaps), but overshoots on long gaps, where it is worse than a
    line. Like Vicon's Woltring fill it needs ``min_support`` observed frames on each side
    (taken from the ``support`` frames nearest the gap); gaps without them, and gaps at the
    take's edges, are left. Uses no other marker.
    """

    name = "spline"
    summary = "cubic spline through the marker's own samples around each gap (needs 2+ frames each side)"

    def __init__(self, max_gap: float | None = None, support: int = 10, min_support: int = 2) -> None:
        super().__init__(max_gap)
        if min_support < 1 or support < min_support:
            raise ValueError("need support >= min_support >= 1")
        self.support = support
        self.min_support = min_support

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float) -> np.ndarray:
        out = np.full_like(positions, np.nan)
        observed = np.isfinite(positions).all(axis=2)
        n = positions.shape[0]
        for p in np.flatnonzero(fill_mask.any(axis=0)):
            obs = observed[:, p]
            for a, b in runs(fill_mask[:, p]):
                if a == 0 or b == n:
                    continue
                before = np.flatnonzero(obs[max(0, a - 4 * self.support):a])[-self.support:] + max(0, a - 4 * self.support)
                after = np.flatnonzero(obs[b:b + 4 * self.support])[: self.support] + b
                if before.size < self.min_support or after.size < self.min_support:
                    continue
                t = np.concatenate([before, after])
                spline = CubicSpline(t, positions[t, p], axis=0)
                out[a:b, p] = spline(np.arange(a, b))
        return out
