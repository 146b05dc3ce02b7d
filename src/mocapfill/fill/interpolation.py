"""Interpolation within each marker's own trajectory: the traditional fill."""

from __future__ import annotations

import numpy as np

from .base import FillMethod


class LinearFill(FillMethod):
    """Straight line between the last sample before and the first after each gap.

    Assumes the marker moves little or uniformly during the gap, which holds for short gaps
    (Table 2 of the paper: interpolation beats every model for gaps of ~10 frames) and fails
    for long ones. Uses no other marker. Gaps touching the take's start or end have one side
    only: with ``edges='leave'`` (default) they stay missing, as in Vicon and QTM; with
    ``edges='hold'`` they take the nearest observed position.
    """

    name = "linear"
    summary = "straight line across each gap from the marker's own neighbouring samples"

    def __init__(self, max_gap: float | None = None, edges: str = "leave") -> None:
        super().__init__(max_gap)
        if edges not in ("leave", "hold"):
            raise ValueError("edges must be 'leave' or 'hold'")
        self.edges = edges

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float) -> np.ndarray:
        out = np.full_like(positions, np.nan)
        observed = np.isfinite(positions).all(axis=2)
        for p in np.flatnonzero(fill_mask.any(axis=0)):
            obs = np.flatnonzero(observed[:, p])
            if obs.size == 0:
                continue
            target = np.flatnonzero(fill_mask[:, p])
            inside = (target > obs[0]) & (target < obs[-1])
            t = target if self.edges == "hold" else target[inside]
            for k in range(3):
                out[t, p, k] = np.interp(t, obs, positions[obs, p, k])
        return out
