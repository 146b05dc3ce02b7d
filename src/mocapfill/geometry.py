"""Rigid-body geometry shared by fill methods and checks."""

from __future__ import annotations

import numpy as np


def best_fit_transform(source: np.ndarray, target: np.ndarray,
                       weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R and translation t minimising sum w |R @ s + t - q|^2 (Kabsch, no reflection).

    source, target: (..., n, 3) with n >= 3 non-collinear points; batched over leading axes;
    weights: (n,) or None for equal weights.
    """
    w = np.ones(source.shape[-2]) if weights is None else np.asarray(weights, dtype=float)
    w = (w / w.sum())[:, None]
    sc = (source * w).sum(axis=-2, keepdims=True)
    tc = (target * w).sum(axis=-2, keepdims=True)
    h = np.swapaxes((source - sc) * w, -1, -2) @ (target - tc)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.swapaxes(vt, -1, -2) @ np.swapaxes(u, -1, -2)))
    fix = np.broadcast_to(np.eye(3), d.shape + (3, 3)).copy()
    fix[..., 2, 2] = d
    r = np.swapaxes(vt, -1, -2) @ fix @ np.swapaxes(u, -1, -2)
    t = tc[..., 0, :] - np.einsum("...ij,...j->...i", r, sc[..., 0, :])
    return r, t


def spans_plane(points: np.ndarray) -> bool:
    """Whether (n, 3) points span a plane (are not collinear), so that a rotation fitted to
    them is determined."""
    s = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return bool(s[1] > 0.05 * s[0])


def pair_distance_stats(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and standard deviation of the distance between every pair of points over the
    frames where both are observed, and how many such frames there are: (points, points) each."""
    n = positions.shape[1]
    obs = np.isfinite(positions).all(axis=2)
    mean = np.full((n, n), np.nan)
    sd = np.full((n, n), np.nan)
    count = obs.T.astype(np.int64) @ obs.astype(np.int64)
    filled = np.where(obs[..., None], positions, 0.0)
    for i in range(n):  # the pairs (i, j >= i); the distance is symmetric, so is each statistic
        d = np.linalg.norm(filled[:, i:i + 1] - filled[:, i:], axis=2)  # (frames, n - i)
        both = obs[:, i:i + 1] & obs[:, i:]
        c = both.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            m = np.where(both, d, 0).sum(axis=0) / c
            v = np.where(both, (d - m) ** 2, 0).sum(axis=0) / c
        mean[i, i:] = mean[i:, i] = np.where(c > 0, m, np.nan)
        sd[i, i:] = sd[i:, i] = np.where(c > 1, np.sqrt(v), np.nan)
    return mean, sd, count


def principal_axes(centred: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(variances, axes) of the rows of a centred (n, d) array: the squared singular values in
    decreasing order and the right singular vectors as columns (d, d). From the d x d Gram
    matrix rather than an SVD of the whole array, which also builds the n x d left factor that
    the fills never use: several times faster for the fills' tall arrays (thousands of frames,
    tens to hundreds of coordinates). The smallest variances lose relative precision, which
    the fills, keeping the axes that explain 99 % or more, do not read."""
    gram = centred.T @ centred
    var, axes = np.linalg.eigh(gram)
    order = np.argsort(var)[::-1]
    return np.maximum(var[order], 0.0), axes[:, order]
