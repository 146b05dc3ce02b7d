"""Run one fill on one corrupted take and measure it against the truth."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..fills import FillMethod
from ..motion import Motion
from ..corruption import apply_mask
from .metrics import filled_fraction, rmse_euclidean, rmse_per_coordinate


@dataclass(frozen=True)
class Score:
    """How well a fill did over the removed samples: RMSE per coordinate and 3D (cm), the share filled, seconds.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.methods import get_method
    >>> from mocapfill.corruption import long_gap
    >>> score = score_fill(get_method("linear"), take, long_gap(60, 41, [5], 20, 10))
    >>> sorted(vars(score)), score.filled
    (['filled', 'rmse3d_cm', 'rmse_cm', 'seconds'], 1.0)
    """
    rmse_cm: float  # per coordinate, over removed samples that were filled
    rmse3d_cm: float  # Euclidean
    filled: float  # fraction of removed samples filled
    seconds: float


def fill_and_score(method: FillMethod, truth: Motion, mask: np.ndarray) -> tuple[Score, np.ndarray]:
    """Remove ``mask`` from ``truth``, fill (fitting on the corrupted take itself, as a user
    would), and score; also returns the filled positions in mm.

    Gaps at the take's ends are filled as the method can (``edges="fill"``), whatever the
    method was given: the paper scores every removed sample, and a method must not score
    better by leaving its hardest gaps.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.methods import get_method
    >>> from mocapfill.corruption import long_gap
    >>> mask = long_gap(60, 41, [5, 6], 20, 10)
    >>> score, filled_mm = fill_and_score(get_method("linear"), take, mask)
    >>> filled_mm.shape, score.filled, score.rmse_cm > 0, score.rmse3d_cm >= score.rmse_cm
    ((60, 41, 3), 1.0, True, True)
    """
    method = method.with_params(edges="fill")
    corrupted = truth.with_positions(apply_mask(truth.positions, mask))
    t0 = time.perf_counter()
    result = method.fit_transform(corrupted)
    seconds = time.perf_counter() - t0
    scale = truth.scale_to_mm()
    t_mm, e_mm = truth.positions * scale, result.motion.positions * scale
    score = Score(rmse_per_coordinate(t_mm, e_mm, mask), rmse_euclidean(t_mm, e_mm, mask),
                  filled_fraction(e_mm, mask), seconds)
    return score, e_mm


def score_fill(method: FillMethod, truth: Motion, mask: np.ndarray) -> Score:
    """The :class:`Score` of :func:`fill_and_score`, without the filled positions.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.methods import get_method
    >>> from mocapfill.evaluation.cases import case_mask
    >>> score = score_fill(get_method("spline"), take, case_mask(take, "r10", seed=0))
    >>> 0 < score.filled <= 1, 0 < score.rmse_cm < 5
    (True, True)
    """
    return fill_and_score(method, truth, mask)[0]
