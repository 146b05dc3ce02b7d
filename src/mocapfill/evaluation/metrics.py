"""Reconstruction error over the removed samples only.

The paper reports RMSE per coordinate in cm over the missing markers. Its code kept only
errors above 1e-9 (``error[error > 1e-9]``), which drops exact reconstructions and so
inflates the figure; mocapfill keeps every removed sample that was filled.
"""

from __future__ import annotations

import numpy as np


def rmse_per_coordinate(truth_mm: np.ndarray, estimate_mm: np.ndarray, mask: np.ndarray) -> float:
    """sqrt(mean over removed samples and x, y, z of squared error), in cm.

    ``mask`` (frames, points) selects the removed samples; samples the method left missing
    are excluded (report the fraction filled beside this figure).
    """
    sel = mask & np.isfinite(estimate_mm).all(axis=2)
    if not sel.any():
        return float("nan")
    d = (estimate_mm[sel] - truth_mm[sel]) / 10.0
    return float(np.sqrt(np.mean(d**2)))


def rmse_euclidean(truth_mm: np.ndarray, estimate_mm: np.ndarray, mask: np.ndarray) -> float:
    """sqrt(mean over removed samples of the squared 3D distance), in cm."""
    sel = mask & np.isfinite(estimate_mm).all(axis=2)
    if not sel.any():
        return float("nan")
    d = (estimate_mm[sel] - truth_mm[sel]) / 10.0
    return float(np.sqrt(np.mean(np.sum(d**2, axis=1))))


def filled_fraction(estimate: np.ndarray, mask: np.ndarray) -> float:
    n = int(mask.sum())
    return float((mask & np.isfinite(estimate).all(axis=2)).sum() / n) if n else float("nan")
