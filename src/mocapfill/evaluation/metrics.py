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

    Examples
    --------
    >>> import numpy as np
    >>> truth = np.zeros((2, 1, 3)); estimate = truth.copy(); estimate[1, 0] = [30.0, 0.0, 0.0]
    >>> mask = np.array([[False], [True]])
    >>> rmse_per_coordinate(truth, estimate, mask)  # 3 cm on one of three coordinates
    1.7320508075688772
    """
    sel = mask & np.isfinite(estimate_mm).all(axis=2)
    if not sel.any():
        return float("nan")
    d = (estimate_mm[sel] - truth_mm[sel]) / 10.0
    return float(np.sqrt(np.mean(d**2)))


def rmse_euclidean(truth_mm: np.ndarray, estimate_mm: np.ndarray, mask: np.ndarray) -> float:
    """sqrt(mean over removed samples of the squared 3D distance), in cm.

    Examples
    --------
    >>> import numpy as np
    >>> truth = np.zeros((2, 1, 3)); estimate = truth.copy(); estimate[1, 0] = [30.0, 40.0, 0.0]
    >>> rmse_euclidean(truth, estimate, np.array([[False], [True]]))  # 5 cm away
    5.0
    """
    sel = mask & np.isfinite(estimate_mm).all(axis=2)
    if not sel.any():
        return float("nan")
    d = (estimate_mm[sel] - truth_mm[sel]) / 10.0
    return float(np.sqrt(np.mean(np.sum(d**2, axis=1))))


def filled_fraction(estimate: np.ndarray, mask: np.ndarray) -> float:
    """The share of the removed samples (``mask``) that ``estimate`` filled (NaN where none were removed).

    Examples
    --------
    >>> import numpy as np
    >>> estimate = np.zeros((4, 1, 3)); estimate[3] = np.nan
    >>> filled_fraction(estimate, np.array([[False], [True], [True], [True]]))
    0.6666666666666666
    """
    n = int(mask.sum())
    return float((mask & np.isfinite(estimate).all(axis=2)).sum() / n) if n else float("nan")
