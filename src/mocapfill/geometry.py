"""Rigid-body geometry shared by fill methods and checks."""

from __future__ import annotations

import numpy as np


def best_fit_transform(source: np.ndarray, target: np.ndarray,
                       weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R and translation t minimising sum w |R @ s + t - q|^2 (Kabsch, no reflection).

    source, target: (..., n, 3) with n >= 3 non-collinear points; batched over leading axes;
    weights: (n,), or (..., n) a set for each fit, or None for equal weights.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.skeleton import axis_rotation
    >>> source = np.random.default_rng(0).normal(size=(5, 3))
    >>> target = source @ axis_rotation("Z", 30.0).T + [1.0, 2.0, 3.0]
    >>> r, t = best_fit_transform(source, target)
    >>> bool(np.allclose(r, axis_rotation("Z", 30.0))), np.round(t, 6).tolist()
    (True, [1.0, 2.0, 3.0])
    >>> w = np.array([[1.0, 1, 1, 1, 1], [5.0, 1, 1, 1, 1]])  # two fits, each with its own weights
    >>> r2, _ = best_fit_transform(np.stack([source, source]), np.stack([target, target]), w)
    >>> bool(np.allclose(r2, axis_rotation("Z", 30.0)))
    True
    """
    w = np.ones(source.shape[-2]) if weights is None else np.asarray(weights, dtype=float)
    w = (w / w.sum(axis=-1, keepdims=True))[..., None]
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
    them is determined.

    Examples
    --------
    >>> import numpy as np
    >>> spans_plane(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float))
    True
    >>> spans_plane(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float))
    False
    """
    s = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return bool(s[1] > 0.05 * s[0])


def pair_distance_stats(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and standard deviation of the distance between every pair of points over the
    frames where both are observed, and how many such frames there are: (points, points) each.
    One pass over the frames per point (sums of d and d², each coordinate contiguous): the
    default fill's members need these for every take they fill.

    Examples
    --------
    >>> import numpy as np
    >>> pos = np.zeros((3, 2, 3)); pos[:, 1, 0] = [1.0, 2.0, np.nan]
    >>> mean, sd, count = pair_distance_stats(pos)
    >>> float(mean[0, 1]), float(sd[0, 1]), int(count[0, 1])
    (1.5, 0.5, 2)
    """
    n = positions.shape[1]
    obs = np.isfinite(positions).all(axis=2)
    count = obs.T.astype(np.int64) @ obs.astype(np.int64)
    filled = np.where(obs[..., None], positions, 0.0)
    axes = [np.ascontiguousarray(filled[:, :, a]) for a in range(3)]
    seen = obs.astype(np.float64)
    s1 = np.zeros((n, n))
    s2 = np.zeros((n, n))
    for i in range(n - 1):  # the pairs (i, j > i); the distance is symmetric, so is each statistic
        d2 = (axes[0][:, i + 1:] - axes[0][:, i:i + 1]) ** 2
        d2 += (axes[1][:, i + 1:] - axes[1][:, i:i + 1]) ** 2
        d2 += (axes[2][:, i + 1:] - axes[2][:, i:i + 1]) ** 2
        d2 *= seen[:, i:i + 1] * seen[:, i + 1:]
        s2[i, i + 1:] = d2.sum(axis=0)
        s1[i, i + 1:] = np.sqrt(d2, out=d2).sum(axis=0)
    s1 += s1.T
    s2 += s2.T
    return (*distance_moments(s1, s2, count), count)


def distance_moments(s1: np.ndarray, s2: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mean, sd) from sums of distances, of their squares and counts (NaN where too few): what
    ``pair_distance_stats`` and the causal fill's running sums both end in.

    Examples
    --------
    >>> import numpy as np
    >>> mean, sd = distance_moments(np.array([3.0]), np.array([5.0]), np.array([2]))
    >>> mean.tolist(), sd.tolist()
    ([1.5], [0.5])
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, s1 / count, np.nan)
        sd = np.where(count > 1, np.sqrt(np.maximum(s2 / count - mean**2, 0.0)), np.nan)
    return mean, sd


def principal_axes(centred: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(variances, axes) of the rows of a centred (n, d) array: the squared singular values in
    decreasing order and the right singular vectors as columns (d, d). From the d x d Gram
    matrix rather than an SVD of the whole array, which also builds the n x d left factor that
    the fills never use: several times faster for the fills' tall arrays (thousands of frames,
    tens to hundreds of coordinates). The smallest variances lose relative precision, which
    the fills, keeping the axes that explain 99 % or more, do not read.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([[2.0, 0.0], [-2.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    >>> var, axes = principal_axes(x)
    >>> var.tolist(), np.abs(axes[:, 0]).tolist()
    ([8.0, 2.0], [1.0, 0.0])
    """
    return gram_axes(centred.T @ centred)


def gram_axes(gram: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`principal_axes` from the Gram matrix XᵀX of the centred rows, where the caller
    has it without the rows; of each of a stack of them, (..., d, d), at once.

    Examples
    --------
    >>> import numpy as np
    >>> var, axes = gram_axes(np.diag([2.0, 8.0]))
    >>> var.tolist(), np.abs(axes[:, 0]).tolist()
    ([8.0, 2.0], [0.0, 1.0])
    >>> gram_axes(np.stack([np.diag([2.0, 8.0]), np.diag([5.0, 1.0])]))[0].tolist()
    [[8.0, 2.0], [5.0, 1.0]]
    """
    var, axes = np.linalg.eigh(gram)
    order = np.argsort(var, axis=-1)[..., ::-1]
    # the axes reordered as columns of a column-major array, as ``axes[:, order]`` gives them: the
    # products the fills make of them round by their layout
    axes = np.take_along_axis(np.swapaxes(axes, -1, -2), order[..., :, None], -2)
    return np.maximum(np.take_along_axis(var, order, -1), 0.0), np.swapaxes(axes, -1, -2)
