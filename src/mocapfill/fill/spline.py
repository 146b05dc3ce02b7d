"""Cubic-spline interpolation within each marker's own trajectory."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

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

    def __init__(self, max_gap: float | None = None, edges: str = "leave", support: int = 10, min_support: int = 2) -> None:
        super().__init__(max_gap, edges)
        if min_support < 1 or support < min_support:
            raise ValueError("need support >= min_support >= 1")
        self.support = support
        self.min_support = min_support

    def _fill_gap(self, positions, observed, p, a, b):
        n = positions.shape[0]
        if a == 0 or b == n:
            return None
        lo = max(0, a - 4 * self.support)
        before = np.flatnonzero(observed[lo:a, p])[-self.support:] + lo
        after = np.flatnonzero(observed[b:b + 4 * self.support, p])[: self.support] + b
        if before.size < self.min_support or after.size < self.min_support:
            return None
        t = np.concatenate([before, after])
        return CubicSpline(t, positions[t, p], axis=0)(np.arange(a, b))
