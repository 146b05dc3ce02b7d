"""Cubic-spline interpolation within each marker's own trajectory."""

from __future__ import annotations

import numpy as np

from ..gaps import gap_arrays
from .base import FillMethod
from .parallel import BATCH_BYTES
from .params import Interval


class SplineFill(FillMethod):
    """Cubic spline through the observed samples around each gap.

    Assumes smooth motion of the marker itself: a cubic follows the curvature that a line
    cuts (Table 2-style short gaps), but overshoots on long gaps, where it is worse than a
    line. Like Vicon's Woltring fill it needs ``min_support`` observed frames on each side
    (taken from the ``support`` frames nearest the gap); gaps without them, and gaps at the
    take's edges, are left. Uses no other marker.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> result = SplineFill().fit_transform(gappy)
    >>> err = np.linalg.norm(result.motion.positions[20:35, 5] - take.positions[20:35, 5], axis=1)
    >>> result.n_filled, bool(err.max() < 3.0)  # mm
    (15, True)
    >>> SplineFill(support=2, min_support=3)
    Traceback (most recent call last):
    ...
    ValueError: ...support must be at least min_support (3), got 2
    """

    name = "spline"
    summary = "cubic spline through the marker's own samples around each gap (needs 2+ frames each side)"
    # a cubic spline needs 4 knots: min_support >= 2 each side, and support >= min_support
    parameter_constraints = {**FillMethod.parameter_constraints, "support": Interval(int, 2, None),
                             "min_support": Interval(int, 2, None)}

    @staticmethod
    def _check_together(params) -> str | None:
        if params.get("support", 10) < params.get("min_support", 2):
            return f"support must be at least min_support ({params.get('min_support')}), got {params.get('support')}"
        return None

    def __init__(self, max_gap: float | None = None, edges: str = "leave", support: int = 10, min_support: int = 2) -> None:
        super().__init__(max_gap, edges)
        self.support = support
        self.min_support = min_support

    def _knots(self, observed: np.ndarray, p: int, a: int, b: int) -> np.ndarray | None:
        """The frames of the samples the spline of gap [a, b) of point p passes through, or None."""
        if a == 0 or b == observed.shape[0]:
            return None
        lo = max(0, a - 4 * self.support)
        before = np.flatnonzero(observed[lo:a, p])[-self.support:] + lo
        after = np.flatnonzero(observed[b:b + 4 * self.support, p])[: self.support] + b
        if before.size < self.min_support or after.size < self.min_support:
            return None
        return np.concatenate([before, after])

    def _fill(self, positions, fill_mask, rate):
        """Every gap's spline at once: gaps whose splines have as many knots, with as many
        before the gap, are solved as one stack (thousands of small solves were most of the
        fill's time), ``fills.parallel.BATCH_BYTES`` of their systems and samples at a time
        (a 15-minute take's one stack held 0.4 GB)."""
        observed = np.isfinite(positions).all(axis=2)
        out = np.full_like(positions, np.nan)
        groups: dict[tuple[int, int], list] = {}
        for p, a, b in zip(*gap_arrays(fill_mask)):
            t = self._knots(observed, int(p), int(a), int(b))
            if t is not None:
                groups.setdefault((t.size, int(np.searchsorted(t, a)) - 1), []).append((int(p), int(a), int(b), t))
        for (n, j), gaps in groups.items():
            # a gap's (n, n) system and (n, 3) sides, and per sample its piece's two knots,
            # values and slopes, the query and the weights: float64s
            cost = np.cumsum([8 * n * (n + 9) + 8 * 20 * (b - a) for _, a, b, _ in gaps])
            cuts = np.searchsorted(cost, np.arange(BATCH_BYTES, cost[-1], BATCH_BYTES), side="right")
            for batch in np.split(np.arange(len(gaps)), cuts):
                if batch.size:
                    self._fill_batch(positions, out, [gaps[i] for i in batch], j)
        return out

    @staticmethod
    def _fill_batch(positions: np.ndarray, out: np.ndarray, gaps: list[tuple[int, int, int, np.ndarray]], j: int) -> None:
        """The splines of ``gaps`` ((point, start, stop, knot frames), as many knots each, the
        gap after knot ``j``) into ``out``."""
        x = np.stack([g[3] for g in gaps]).astype(np.float64)
        y = np.stack([positions[g[3], g[0]] for g in gaps])
        slopes = knot_slopes(x, y)
        lengths = np.array([b - a for _, a, b, _ in gaps])
        row = np.repeat(np.arange(len(gaps)), lengths)
        frames = np.concatenate([np.arange(a, b) for _, a, b, _ in gaps])
        points = np.repeat([g[0] for g in gaps], lengths)
        ends = [j, j + 1]  # each query needs only its piece's two knots
        out[frames, points] = _hermite(x[:, ends][row], y[:, ends][row], slopes[:, ends][row],
                                       frames.astype(np.float64))


def knot_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(splines, knots, 3) slopes at the knots of not-a-knot cubic splines through (x, y), x
    (splines, knots) increasing, 4 or more knots, y (splines, knots, 3): solved as
    ``scipy.interpolate.CubicSpline`` does, stacked and without its per-call checks.

    Examples
    --------
    >>> x = np.array([[0.0, 1.0, 2.0, 5.0, 6.0]])
    >>> y = np.stack([x**2, x, 0 * x], axis=2)  # a parabola, a line and zero
    >>> (knot_slopes(x, y)[0].round(9) + 0.0).tolist()  # a not-a-knot cubic is exact on them: 2x, 1, 0
    [[0.0, 1.0, 0.0], [2.0, 1.0, 0.0], [4.0, 1.0, 0.0], [10.0, 1.0, 0.0], [12.0, 1.0, 0.0]]
    """
    g, n = x.shape
    dx = np.diff(x, axis=1)
    slope = np.diff(y, axis=1) / dx[..., None]
    a = np.zeros((g, n, n))
    rhs = np.empty((g, n, y.shape[2]))
    i = np.arange(1, n - 1)
    a[:, i, i - 1] = dx[:, 1:]
    a[:, i, i] = 2.0 * (dx[:, :-1] + dx[:, 1:])
    a[:, i, i + 1] = dx[:, :-1]
    rhs[:, 1:-1] = 3.0 * (dx[:, 1:, None] * slope[:, :-1] + dx[:, :-1, None] * slope[:, 1:])
    d = x[:, 2] - x[:, 0]  # not-a-knot: the third derivative is continuous at the second knot
    a[:, 0, 0], a[:, 0, 1] = dx[:, 1], d
    rhs[:, 0] = ((dx[:, 0] + 2.0 * d)[:, None] * dx[:, 1, None] * slope[:, 0]
                 + (dx[:, 0] ** 2)[:, None] * slope[:, 1]) / d[:, None]
    d = x[:, -1] - x[:, -3]  # and at the last but one
    a[:, -1, -1], a[:, -1, -2] = dx[:, -2], d
    rhs[:, -1] = ((dx[:, -1] ** 2)[:, None] * slope[:, -2]
                  + (2.0 * d + dx[:, -1])[:, None] * dx[:, -2, None] * slope[:, -1]) / d[:, None]
    return np.linalg.solve(a, rhs)


def _hermite(x: np.ndarray, y: np.ndarray, slopes: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Per row, the cubic Hermite piece between two knots (x (rows, 2), y and slopes (rows, 2,
    3)) at ``query`` (one per row)."""
    h = x[:, 1] - x[:, 0]
    u = ((query - x[:, 0]) / h)[:, None]
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    return h00 * y[:, 0] + h10 * h[:, None] * slopes[:, 0] + h01 * y[:, 1] + h11 * h[:, None] * slopes[:, 1]


def bridge(x: np.ndarray, y: np.ndarray, j: int, query: np.ndarray) -> np.ndarray:
    """The not-a-knot cubic spline through (x, y) (``scipy.interpolate.CubicSpline``'s default,
    4 or more knots, y of shape (knots, 3)) at ``query``, which all lie between knots j and
    j + 1 (a gap between the samples either side): :func:`knot_slopes` for one spline.

    Examples
    --------
    >>> x = np.array([0.0, 1.0, 2.0, 5.0, 6.0, 7.0])  # samples either side of the gap (2, 5)
    >>> y = np.stack([x**2, x, 0 * x], axis=1)
    >>> (bridge(x, y, 2, np.array([3.0, 4.0])).round(9) + 0.0).tolist()
    [[9.0, 3.0, 0.0], [16.0, 4.0, 0.0]]
    """
    slopes = knot_slopes(x[None], y[None])[0]
    k, ends = len(query), [j, j + 1]
    return _hermite(np.repeat(x[None, ends], k, 0), np.repeat(y[None, ends], k, 0), np.repeat(slopes[None, ends], k, 0),
                    query)
