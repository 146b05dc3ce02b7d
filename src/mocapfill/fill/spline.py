"""Cubic-spline interpolation within each marker's own trajectory."""

from __future__ import annotations

import numpy as np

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
        if min_support < 2 or support < min_support:
            raise ValueError("need support >= min_support >= 2 (a cubic spline needs 4 knots)")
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
        return bridge(t.astype(np.float64), positions[t, p], before.size - 1, np.arange(a, b, dtype=np.float64))


def bridge(x: np.ndarray, y: np.ndarray, j: int, query: np.ndarray) -> np.ndarray:
    """The not-a-knot cubic spline through (x, y) (``scipy.interpolate.CubicSpline``'s default,
    4 or more knots, y of shape (knots, 3)) at ``query``, which all lie between knots j and
    j + 1 (a gap between the samples either side). Solved here as CubicSpline does, for the
    knots' slopes, but without its per-call checks: a take has thousands of gaps, and those
    checks were most of the spline fill's time."""
    n = x.size
    dx = np.diff(x)
    slope = np.diff(y, axis=0) / dx[:, None]
    a = np.zeros((n, n))
    rhs = np.empty((n, y.shape[1]))
    i = np.arange(1, n - 1)
    a[i, i - 1] = dx[1:]
    a[i, i] = 2.0 * (dx[:-1] + dx[1:])
    a[i, i + 1] = dx[:-1]
    rhs[1:-1] = 3.0 * (dx[1:, None] * slope[:-1] + dx[:-1, None] * slope[1:])
    d = x[2] - x[0]  # not-a-knot: the third derivative is continuous at the second knot
    a[0, 0], a[0, 1] = dx[1], d
    rhs[0] = ((dx[0] + 2.0 * d) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d
    d = x[-1] - x[-3]  # and at the last but one
    a[-1, -1], a[-1, -2] = dx[-2], d
    rhs[-1] = (dx[-1] ** 2 * slope[-2] + (2.0 * d + dx[-1]) * dx[-2] * slope[-1]) / d
    s = np.linalg.solve(a, rhs)
    # the cubic Hermite piece between knots j and j + 1
    h = dx[j]
    u = ((query - x[j]) / h)[:, None]
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    return h00 * y[j] + h10 * h * s[j] + h01 * y[j + 1] + h11 * h * s[j + 1]
