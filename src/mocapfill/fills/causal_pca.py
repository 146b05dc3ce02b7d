"""The online default's causal PCA: the missing markers of a frame from the markers it sees,
by the correlations of the frames just before it.

The stream keeps an exponentially weighted mean and covariance of the frames so far (the last
:data:`MEMORY_S` seconds counting most), over every marker's three coordinates, and fills a
frame's missing coordinates x_M with their conditional mean given the seen ones x_O under that
Gaussian: x_M = μ_M + C_MO (C_OO + λI)⁻¹ (x_O - μ_O), λ = :data:`RIDGE` times the mean variance
of the seen coordinates. It is PCA regression over every principal component, each shrunk by
the ridge instead of cut at a count: the pose's few strong patterns carry it and the weak ones
count little. Where the causal fill (``fills.causal``) carries one marker with a few donors,
this reads all the seen markers at once, including how the body has been moving as a whole.

Its history is the frames as seen, each missing marker taken at the causal fill's estimate (or
this model's own, where the causal fill has none): so a frame's estimate depends on what came
before it alone, and not on how the online blend then weighs it (which is fitted from these
estimates). Over a long gap the history holds the causal fill's estimates of the missing
marker, and this member then adds little to it; it earns its weight on short gaps of many
markers.

The settings, on the six subjects' complete takes cut to 12 s with the evaluation's gaps
(``harness.eval_mask``, seeds 0-2), the member alone, mean RMSE per coordinate over the
subjects (cm), the causal fill 1.644 / 1.765 / 7.515 on r20 / l3 / l30 (2026-12-20): memory 1, 2
and 5 s gave r20 1.560, 1.555, 1.579 with ridge 1e-3; ridge 1e-2 and 1e-4 (2 s) 1.715 and
1.598. None of them helped the long gaps (l3 1.82-1.98, l30 7.58-7.66).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dposv

#: Time constant (s) of the history's exponential weights (module docstring: 1-5 s alike).
MEMORY_S = 2.0
#: The ridge added to the seen coordinates' covariance, relative to their mean variance.
RIDGE = 1e-3
#: Frames of history before the model gives estimates (a covariance of fewer says little).
MIN_FRAMES = 30


class CausalPCA:
    """The stream: ``estimate(frame)`` gives the missing markers of ``frame`` ((points, 3) mm, NaN
    where missing) from the frames added so far (NaN where it cannot: too little history, or a
    marker never seen), ``add(frame)`` adds a frame whose every marker is known to the history
    (a marker still NaN, one never seen, adds nothing: its mean stays unset and its variances 0,
    decaying as every entry does; the frame counts towards :data:`MIN_FRAMES` all the same).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.fills.causal_pca import CausalPCA
    >>> rng = np.random.default_rng(0)
    >>> shape = rng.normal(size=(4, 3)) * 100            # a rigid body sliding along x and y
    >>> model = CausalPCA(n_points=4, rate=100)
    >>> for t in range(200):
    ...     model.add(shape + [np.sin(t / 20) * 300, np.cos(t / 30) * 200, 0.0])
    >>> frame = shape + [np.sin(200 / 20) * 300, np.cos(200 / 30) * 200, 0.0]
    >>> truth = frame[1].copy()
    >>> frame[1] = np.nan
    >>> bool(np.abs(model.estimate(frame)[1] - truth).max() < 1.0)   # mm
    True
    """

    def __init__(self, n_points: int, rate: float) -> None:
        self.n_points = n_points
        self.keep = float(np.exp(-1.0 / (MEMORY_S * rate)))  # each frame's weight, one frame later
        self.reset()

    def reset(self) -> None:
        d = 3 * self.n_points
        self.mean = np.full(d, np.nan)
        self.cov = np.zeros((d, d))
        self.frames = 0

    def estimate(self, frame: np.ndarray) -> np.ndarray:
        frame = np.asarray(frame, np.float64)
        seen = np.isfinite(frame).all(axis=1)
        out = np.full(frame.shape, np.nan)
        missing = np.flatnonzero(~seen)
        known = np.isfinite(self.mean[0::3])  # markers seen at least once in the history
        missing = missing[known[missing]]
        observed = np.flatnonzero(seen & known)
        if self.frames < MIN_FRAMES or missing.size == 0 or observed.size == 0:
            return out
        o = (3 * observed[:, None] + np.arange(3)).ravel()
        m = (3 * missing[:, None] + np.arange(3)).ravel()
        c_oo = self.cov.take(o, axis=0).take(o, axis=1)
        ridge = RIDGE * max(float(np.trace(c_oo)) / o.size, 1e-12)
        c_oo.flat[::o.size + 1] += ridge
        # a covariance plus a ridge is positive definite: Cholesky (LAPACK's posv), half an LU's work
        _, coef, info = dposv(c_oo, frame[observed].ravel() - self.mean[o], overwrite_a=True, overwrite_b=True)
        if info != 0:
            return out
        out[missing] = (self.mean[m] + self.cov.take(m, axis=0).take(o, axis=1) @ coef).reshape(-1, 3)
        return out

    def add(self, frame: np.ndarray) -> None:
        x = np.asarray(frame, np.float64).ravel()
        finite = np.isfinite(x)
        new = finite & ~np.isfinite(self.mean)
        self.mean[new] = x[new]  # a coordinate's first sighting starts its mean
        d = np.where(finite, x - self.mean, 0.0)  # a marker not known this frame: no change
        rest = 1.0 - self.keep
        self.mean[finite] += rest * d[finite]
        self.cov *= self.keep
        self.cov += (self.keep * rest) * np.outer(d, d)
        self.frames += 1
