"""Missing-marker masks for training, drawn afresh for every batch (Sections 3.1, 6.1, 6.3)."""

from __future__ import annotations

import numpy as np

from ..corruption import random_gaps


def training_mask(n_frames: int, n_markers: int, rng: np.random.Generator, missing_rate: float,
                  gap_mean: float, gap_sd: float, long_gap_probability: float = 0.0,
                  long_gap_markers: int = 3) -> np.ndarray:
    """(frames, markers) bool for one training sequence: random gaps at ``missing_rate``
    with N(gap_mean, gap_sd) lengths and, with ``long_gap_probability``, 1 to
    ``long_gap_markers`` markers missing for the whole sequence.

    Examples
    --------
    >>> import numpy as np
    >>> mask = training_mask(64, 10, np.random.default_rng(0), 0.2, 10.0, 5.0)
    >>> mask.shape, round(float(mask.mean()), 2)
    ((64, 10), 0.2)
    >>> lost = training_mask(64, 10, np.random.default_rng(0), 0.0, 10.0, 5.0, long_gap_probability=1.0)
    >>> 1 <= int(lost.all(axis=0).sum()) <= 3  # 1 to 3 markers missing throughout
    True
    """
    mask = random_gaps(n_frames, n_markers, missing_rate, rng, gap_mean, gap_sd)
    if long_gap_probability > 0 and rng.random() < long_gap_probability:
        k = int(rng.integers(1, long_gap_markers + 1))
        mask[:, rng.choice(n_markers, size=min(k, n_markers), replace=False)] = True
    return mask
