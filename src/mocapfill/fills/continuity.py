"""Joining a model's estimate to the observed samples at a gap's ends.

A model-based estimate (PCA, Kalman) misses the true trajectory by a small offset even at
the frames next to a gap, where the marker is observed; left alone that offset is a jump in
the filled trajectory. Adding the offsets at both ends, interpolated linearly across the
gap, makes the fill continuous and removes the model's local bias (a one-sided gap keeps
the offset it has).
"""

from __future__ import annotations

import numpy as np

from ..gaps import gap_arrays


def match_gap_ends(estimate: np.ndarray, observed: np.ndarray, a: int, b: int) -> np.ndarray:
    """estimate: (frames, 3) model trajectory of one marker over the whole take; observed:
    (frames, 3) with NaN where missing; the gap is [a, b). Returns the corrected gap, (b-a, 3).

    Examples
    --------
    >>> observed = np.zeros((6, 3))
    >>> observed[2:4] = np.nan  # the gap [2, 4)
    >>> estimate = np.ones((6, 3))  # a model 1 mm off at both ends
    >>> bool(np.allclose(match_gap_ends(estimate, observed, 2, 4), 0.0))
    True
    >>> estimate = np.arange(6.0)[:, None] * np.ones(3)  # off by 1 before the gap, by 4 after it
    >>> bool(np.allclose(match_gap_ends(estimate, observed, 2, 4), 0.0))  # the offset ramps across
    True
    >>> observed[4:] = np.nan  # a gap at the end keeps the one offset it has
    >>> match_gap_ends(estimate, observed, 2, 6)[:, 0].tolist()
    [1.0, 2.0, 3.0, 4.0]
    """
    n = observed.shape[0]
    lo, hi = a - 1, b
    off_lo = observed[lo] - estimate[lo] if lo >= 0 and np.isfinite(observed[lo]).all() and np.isfinite(estimate[lo]).all() else None
    off_hi = observed[hi] - estimate[hi] if hi < n and np.isfinite(observed[hi]).all() and np.isfinite(estimate[hi]).all() else None
    gap = estimate[a:b]
    if off_lo is None and off_hi is None:
        return gap.copy()
    if off_lo is None or off_hi is None:
        return gap + (off_lo if off_lo is not None else off_hi)
    w = ((np.arange(a, b) - lo) / (hi - lo))[:, None]
    return gap + (1 - w) * off_lo + w * off_hi


def join_gap_ends(estimate: np.ndarray, observed: np.ndarray, fill_mask: np.ndarray,
                  in_place: bool = False) -> np.ndarray:
    """:func:`match_gap_ends` for every gap of ``fill_mask`` (frames, points) at once.

    estimate, observed: (frames, points, 3), observed NaN where missing. Returns the estimate
    with every gap joined to the observed samples at its ends (a copy, or the float64
    estimate itself with ``in_place``: an hour-long take is 0.4 GB); samples outside the gaps
    are the estimate's. Vectorised: a whole-take model (network, Kalman) of an hour-long take
    has hundreds of thousands of gaps.

    Examples
    --------
    >>> observed = np.zeros((6, 2, 3))
    >>> mask = np.zeros((6, 2), bool)
    >>> mask[2:4, 0] = mask[4:, 1] = True  # a gap inside the take and one at its end
    >>> observed[mask] = np.nan
    >>> estimate = np.ones((6, 2, 3))
    >>> joined = join_gap_ends(estimate, observed, mask)
    >>> joined[2:4, 0, 0].tolist(), joined[4:, 1, 0].tolist()  # both joined to the samples beside them
    ([0.0, 0.0], [0.0, 0.0])
    >>> float(joined[0, 0, 0]), joined is estimate  # outside the gaps: the estimate, copied
    (1.0, False)
    """
    n = observed.shape[0]
    out = estimate if in_place and estimate.dtype == np.float64 else np.array(estimate, dtype=np.float64, copy=True)
    points, starts, stops = gap_arrays(fill_mask)
    if not points.size:
        return out

    def end_offset(frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        inside = (frames >= 0) & (frames < n)
        f = np.clip(frames, 0, n - 1)
        off = observed[f, points] - estimate[f, points]
        ok = inside & np.isfinite(off).all(axis=1)
        return np.where(ok[:, None], off, 0.0), ok

    off_lo, ok_lo = end_offset(starts - 1)
    off_hi, ok_hi = end_offset(stops)
    lengths = stops - starts
    gap = np.repeat(np.arange(points.size), lengths)
    frames = np.arange(gap.size) - np.repeat(np.cumsum(lengths) - lengths, lengths) + starts[gap]
    span = (stops - starts + 1).astype(np.float64)
    w = ((frames - (starts[gap] - 1)) / span[gap])[:, None]
    both = (ok_lo & ok_hi)[gap, None]
    shift = np.where(both, (1 - w) * off_lo[gap] + w * off_hi[gap], off_lo[gap] + off_hi[gap])
    out[frames, points[gap]] += shift
    return out
