"""PCA plus Kalman smoothing in the low-dimensional space, after Burke & Lasenby (2016).

Reference: Burke M, Lasenby J (2016) Estimating missing marker positions using low
dimensional Kalman smoothing. J. Biomech. 49(9): 1854-1858. The pose is modelled as
mean + V·z with z of low dimension; z follows a constant-velocity model; every frame's
observed coordinates are a noisy linear view of z; the Rauch-Tung-Striebel smoother gives
z for every frame, and the missing coordinates are read off mean + V·z.

Departures: Burke's code learns the subspace from complete frames only, which collapses
when few frames are complete (every marker with gaps): here it is learned from all frames
by iterative PCA imputation (EM-style: fill, fit PCA, refill, repeat). Process noise comes
from the imputed scores' second differences, observation noise from the PCA residual of
observed samples; the number of components reaches ``min_cum_var`` of the variance (capped
at ``max_components``). The fill is joined to the observed samples at the gap's ends.

Assumes one low-dimensional linear subspace of poses for the whole take and smooth motion
within it; learns from the take plus any takes given to ``fit`` with the same markers.
"""

from __future__ import annotations

import numpy as np

from ..gaps import gap_arrays, runs_mask
from ..geometry import principal_axes
from .base import FillMethod
from .parallel import BATCH_BYTES
from .params import Interval
from .continuity import join_gap_ends


class KalmanFill(FillMethod):
    """PCA of the take's complete frames, and a Kalman smoother in that low-dimensional space filling the frames' missing coordinates; every gap joined to its ends (Burke & Lasenby 2016).

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> result = KalmanFill().fit_transform(gappy)
    >>> err = np.linalg.norm(result.motion.positions[20:35, 5] - take.positions[20:35, 5], axis=1)
    >>> result.method, result.n_filled, bool(err.max() < 3.0)  # mm
    ('kalman', 15, True)
    """
    name = "kalman"
    summary = "PCA + Kalman smoothing in the low-dimensional space (Burke & Lasenby 2016)"
    parameter_constraints = {
        **FillMethod.parameter_constraints,
        "min_cum_var": Interval(float, 0, 1, closed="right"),
        "max_components": Interval(int, 1, None),
        "iterations": Interval(int, 1, None),
        "min_complete_frames": Interval(int, 0, None),
        "window_s": Interval(float, 0, None, closed="neither") | None,
        "margin_s": Interval(float, 0, None),
    }

    def __init__(self, max_gap: float | None = None, edges: str = "leave", min_cum_var: float = 0.995, max_components: int = 30,
                 iterations: int = 15, min_complete_frames: int = 100, window_s: float | None = 60.0,
                 margin_s: float = 5.0) -> None:
        super().__init__(max_gap, edges)
        # Takes longer than 1.5 window_s are filled window by window (each gap in the window
        # where it starts, with margin_s of context either side and the gap's whole length):
        # the smoother keeps a covariance per frame, so memory and the subspace's reach stay
        # those of a minute of motion whatever the take's length (None: the whole take at once).
        self.window_s = window_s
        self.margin_s = margin_s
        self.min_cum_var = min_cum_var
        self.max_components = max_components
        self.iterations = iterations
        self.min_complete_frames = min_complete_frames

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float) -> np.ndarray:
        n = positions.shape[0]
        if self.window_s is None or n <= 1.5 * self.window_s * rate:
            return self._fill_window(positions, fill_mask)
        core, margin = int(round(self.window_s * rate)), int(round(self.margin_s * rate))
        points, starts, stops = gap_arrays(fill_mask)
        out = np.full_like(positions, np.nan)
        for c0 in range(0, n, core):
            here = (starts >= c0) & (starts < c0 + core)
            if not here.any():
                continue
            lo, hi = max(0, c0 - margin), min(n, max(c0 + core, int(stops[here].max())) + margin)
            local = runs_mask((hi - lo, positions.shape[1]), points[here], starts[here] - lo, stops[here] - lo)
            part = self._fill_window(positions[lo:hi], local)
            out[lo:hi][local] = part[local]
        return out

    def _fill_window(self, positions: np.ndarray, fill_mask: np.ndarray) -> np.ndarray:
        n_frames, n_points, _ = positions.shape
        observed = np.isfinite(positions).all(axis=2)
        usable = observed.any(axis=0)
        out = np.full_like(positions, np.nan)
        if n_frames < 3 or usable.sum() == 0:
            return out
        cols = np.flatnonzero(usable)
        root = _translation_reference(positions[:, cols], observed[:, cols])
        x = (positions[:, cols] - root[:, None]).reshape(n_frames, -1)
        obs = np.repeat(observed[:, cols], 3, axis=1)
        mean, basis, scores, noise = self._subspace(x, obs)
        z = _rts_smooth(x, obs, mean, basis, scores, noise)
        out[:, cols] = (mean + z @ basis.T).reshape(n_frames, len(cols), 3) + root[:, None]
        return join_gap_ends(out, positions, fill_mask, in_place=True)

    def _subspace(self, x, obs):
        complete = obs.all(axis=1)
        filled = _interpolate_columns(x, obs)
        if complete.sum() >= self.min_complete_frames:
            # enough complete frames: learn the subspace from them alone, as Burke does,
            # so that imputed values cannot shape it
            filled = x[complete]
            obs_fit = obs[complete]
            x_fit = x[complete]
        else:
            obs_fit, x_fit = obs, x
        for _ in range(self.iterations if not complete.sum() >= self.min_complete_frames else 1):
            mean = filled.mean(axis=0)
            var, v = principal_axes(filled - mean)
            k = int(np.searchsorted(np.cumsum(var) / var.sum(), self.min_cum_var) + 1) if var.sum() > 0 else 1
            k = max(1, min(k, self.max_components, len(var)))
            recon = mean + ((filled - mean) @ v[:, :k]) @ v[:, :k].T
            filled = np.where(obs_fit, x_fit, recon)
        mean = filled.mean(axis=0)
        _, v = principal_axes(filled - mean)
        basis = v[:, :k]  # (dims, k)
        scores = (_interpolate_columns(x, obs) - mean) @ basis
        resid = (x - mean - scores @ basis.T)[obs]
        noise = max(float(np.mean(resid**2)), 1.0)  # mm², floor at 1 mm²
        return mean, basis, scores, noise


def _translation_reference(positions, observed):
    """Per-frame translation removed before the PCA, so that the subspace models pose, not
    where the subject is: the centroid of the markers observed in every frame when there are
    three or more, else the centroid of all markers after linear interpolation."""
    always = observed.all(axis=0)
    if always.sum() >= 3:
        return positions[:, always].mean(axis=1)
    n = positions.shape[0]
    flat = positions.reshape(n, -1)
    filled = _interpolate_columns(flat, np.repeat(observed, 3, axis=1))
    return filled.reshape(positions.shape).mean(axis=1)


def _interpolate_columns(x, obs):
    out = x.copy()
    t = np.arange(x.shape[0])
    for j in range(x.shape[1]):
        o = obs[:, j]
        if o.all():
            continue
        out[~o, j] = np.interp(t[~o], t[o], x[o, j]) if o.any() else 0.0
    return out


def _rts_smooth(x, obs, mean, basis, scores, noise):
    """Constant-velocity Kalman filter and RTS smoother on the PC scores.

    The observation matrix is [basis | 0], so each frame's update only adds BᵀB / noise to
    the position block of the information matrix: the per-frame terms are computed for all
    frames at once, and the loop is left with the recursion itself. The smoother needs only
    the means (its covariances are never read), so each frame keeps its gain and means, not
    three covariance matrices."""
    n, k = scores.shape
    acc = np.diff(scores, n=2, axis=0)
    q = np.maximum(acc.var(axis=0), 1e-6) if len(acc) else np.ones(k)
    f = np.block([[np.eye(k), np.eye(k)], [np.zeros((k, k)), np.eye(k)]])
    qm = np.block([[np.diag(q / 4), np.diag(q / 2)], [np.diag(q / 2), np.diag(q)]])
    seen = obs.any(axis=1)
    # per frame: Bₒᵀ Bₒ / noise and Bₒᵀ yₒ / noise over its observed coordinates
    centred = np.where(obs, x - mean, 0.0)
    info_y = centred @ basis / noise  # (n, k)
    outer = (basis[:, :, None] * basis[:, None, :]).reshape(len(basis), k * k)
    info_b = (obs.astype(np.float64) @ outer).reshape(n, k, k) / noise
    ms = np.empty((n, 2 * k))
    mp = np.empty((n, 2 * k))
    gains = np.empty((max(n - 1, 0), 2 * k, 2 * k))
    m = np.zeros(2 * k)
    m[:k] = scores[0]
    P = np.eye(2 * k) * (scores.var(axis=0).max() + 1.0)
    filtered = P  # P(t-1|t-1), for the smoother's gain
    eye = np.eye(k)
    # the smoother's gain of frame t - 1, P(t-1|t-1) Fᵀ P(t|t-1)⁻¹ (P symmetric), solved for a
    # batch of frames at once from the covariances kept until then (two (2k, 2k) a frame, within
    # BATCH_BYTES): the recursion does not read it, and one solve per frame was a fifth of the
    # fill's time in Python's calls
    batch = max(1, BATCH_BYTES // (2 * (2 * k) ** 2 * 8))
    predicted = np.empty((batch, 2 * k, 2 * k))
    before = np.empty((batch, 2 * k, 2 * k))
    for t in range(n):
        if t > 0:
            m = f @ m
            P = f @ P @ f.T + qm
            j = (t - 1) % batch
            predicted[j], before[j] = P, f @ filtered
            if j == batch - 1 or t == n - 1:
                gains[t - 1 - j:t] = np.linalg.solve(predicted[:j + 1], before[:j + 1]).transpose(0, 2, 1)
        mp[t] = m
        if seen[t]:
            # the information update P⁻¹ + [BᵀB/noise in the position block], by Woodbury on
            # that k x k block: no 2k x 2k inverse
            b = info_b[t]
            pk = P[:, :k]
            P = P - pk @ np.linalg.solve(eye + b @ P[:k, :k], b @ P[:k, :])
            P = (P + P.T) / 2
            m = m + P[:, :k] @ (info_y[t] - b @ m[:k])
        ms[t] = m
        filtered = P
    zs = np.empty((n, k))
    m_s = ms[-1]
    zs[-1] = m_s[:k]
    for t in range(n - 2, -1, -1):
        m_s = ms[t] + gains[t] @ (m_s - mp[t + 1])
        zs[t] = m_s[:k]
    return zs
