"""Joining a model's estimate to the observed samples at a gap's ends.

A model-based estimate (PCA, Kalman) misses the true trajectory by a small offset even at
the frames next to a gap, where the marker is observed; left alone that offset is a jump in
the filled trajectory. Adding the offsets at both ends, interpolated linearly across the
gap, makes the fill continuous and removes the model's local bias (a one-sided gap keeps
the offset it has).
"""

from __future__ import annotations

import numpy as np


def match_gap_ends(estimate: np.ndarray, observed: np.ndarray, a: int, b: int) -> np.ndarray:
    """estimate: (frames, 3) model trajectory of one marker over the whole take; observed:
    (frames, 3) with NaN where missing; the gap is [a, b). Returns the corrected gap, (b-a, 3)."""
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
