"""Interpolation within each marker's own trajectory: the traditional fill."""

from __future__ import annotations

import numpy as np

from .base import FillMethod


class LinearFill(FillMethod):
    """Straight line between the last sample before and the first after each gap.

    Assumes the marker moves little or uniformly during the gap, which holds for short gaps
    (Table 2 of the paper: interpolation beats every model for gaps of ~10 frames) and fails
    for long ones. Uses no other marker. A gap touching the take's start or end has one side
    only, so even with ``edges='fill'`` there is no line to draw and it stays missing.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = np.nan  # a 15-frame gap of LKNE
    >>> pos[:5, 6] = np.nan  # one at the take's start: no line to draw
    >>> result = LinearFill(edges="fill").fit_transform(take.with_positions(pos))
    >>> result.n_filled, [lg.reason for lg in result.left]
    (15, ["at the take's start or end (no observation on one side)"])
    >>> err = np.linalg.norm(result.motion.positions[20:35, 5] - take.positions[20:35, 5], axis=1)
    >>> bool(err.max() < 3.0)  # mm
    True
    """

    name = "linear"
    summary = "straight line across each gap from the marker's own neighbouring samples"

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float) -> np.ndarray:
        out = np.full_like(positions, np.nan)
        observed = np.isfinite(positions).all(axis=2)
        for p in np.flatnonzero(fill_mask.any(axis=0)):
            obs = np.flatnonzero(observed[:, p])
            if obs.size == 0:
                continue
            target = np.flatnonzero(fill_mask[:, p])
            inside = (target > obs[0]) & (target < obs[-1])
            t = target[inside]
            for k in range(3):
                out[t, p, k] = np.interp(t, obs, positions[obs, p, k])
        return out
