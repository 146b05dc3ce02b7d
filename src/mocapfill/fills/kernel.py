"""Kernel-weighted means (Nadaraya-Watson): the estimate at a query is the mean of the values seen
at points like it, each weighted by a Gaussian of its distance. The rigid fill places a marker
among its donors this way, and the model averaging's kernel regression is one."""

from __future__ import annotations

import numpy as np

#: query rows weighed at once: a block's weights are (block, points), so memory stays bounded
BLOCK = 512


def kernel_mean(query: np.ndarray, points: np.ndarray, values: np.ndarray, h2: float) -> np.ndarray:
    """(queries, k): the mean of ``values`` (points, k) weighted by exp(-|q - p|² / h2) for each
    row q of ``query`` (queries, d) over the rows p of ``points`` (points, d). The weights are
    taken relative to the nearest point's, so that a query far from every point still gets the
    nearest ones' values rather than 0 / 0.

    Examples
    --------
    >>> points = np.array([[0.0], [10.0]])
    >>> values = np.array([[1.0], [2.0]])
    >>> kernel_mean(np.array([[0.0], [5.0], [100.0]]), points, values, h2=1.0).ravel().tolist()
    [1.0, 1.5, 2.0]
    """
    norms = (points**2).sum(axis=1)
    out = np.empty((len(query), values.shape[1]))
    for i in range(0, len(query), BLOCK):
        q = query[i:i + BLOCK]
        d2 = np.maximum((q**2).sum(axis=1)[:, None] + norms[None, :] - 2.0 * q @ points.T, 0.0)
        k = np.exp(-(d2 - d2.min(axis=1, keepdims=True)) / h2)
        out[i:i + BLOCK] = (k @ values) / k.sum(axis=1, keepdims=True)
    return out
