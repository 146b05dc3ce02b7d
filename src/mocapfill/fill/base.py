"""The one interface every fill method has, and the bookkeeping they share.

In the spirit of scikit-learn's imputers: ``fit`` learns from takes (for most classical
methods, the take itself; optionally other takes), ``transform`` fills a take with NaN gaps.
Subclasses implement only :meth:`FillMethod._fill`, on millimetre positions of the take's
fillable points; this class guarantees the invariants users rely on:

* observed samples come back bit for bit, and only requested gaps change;
* a gap is filled whole or left whole, with a reason (longer than ``max_gap``, marker never
  observed, no observation on one side, or the method could not fill it);
* points that are not markers (angles, forces, unlabelled trajectories) are never filled
  and never used as predictors.
"""

from __future__ import annotations

from abc import ABC
from dataclasses import dataclass
from typing import ClassVar, Sequence

import numpy as np

from ..gaps import Gap, find_gaps, runs
from ..motion import Motion

#: Reasons a gap is left unfilled, as the summary prints them.
REASON_TOO_LONG = "longer than --max-gap"
REASON_NEVER_OBSERVED = "marker never observed in the take"
REASON_EDGE = "at the take's start or end (no observation on one side)"
REASON_METHOD = "the method could not fill it"


@dataclass(frozen=True)
class LeftGap:
    gap: Gap
    reason: str


@dataclass(frozen=True)
class FillResult:
    """A filled take, which samples were filled, and which gaps were left and why."""

    motion: Motion
    filled: np.ndarray  # (frames, points) bool
    left: tuple[LeftGap, ...]
    method: str

    @property
    def n_filled(self) -> int:
        return int(self.filled.sum())


class FillMethod(ABC):
    """Base class of fill methods. Parameters are constructor arguments; no state but what
    ``fit`` learns, so the same method object gives the same output for the same input."""

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""

    def __init__(self, max_gap: float | None = None) -> None:
        self.max_gap = max_gap  # seconds; None fills gaps of any length
        self.training_: list[Motion] = []

    def fit(self, motions: Sequence[Motion] = ()) -> "FillMethod":
        """Remember extra takes to learn from (methods that use them say so)."""
        self.training_ = list(motions)
        return self

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float) -> np.ndarray:
        """Return positions (frames, points, 3) in mm with values for the samples of
        ``fill_mask`` (frames, points) that the method can fill, NaN where it cannot.

        ``positions`` holds NaN for every missing sample, including ones not to fill.
        Values outside ``fill_mask`` are ignored. The default fills gap by gap through
        :meth:`_prepare` (once per take) and :meth:`_fill_gap`; methods that model the whole
        take at once override this instead.
        """
        out = np.full_like(positions, np.nan)
        context = self._prepare(positions)
        for p in np.flatnonzero(fill_mask.any(axis=0)):
            for a, b in runs(fill_mask[:, p]):
                estimate = self._fill_gap(positions, context, p, a, b)
                if estimate is not None:
                    out[a:b, p] = estimate
        return out

    def _prepare(self, positions: np.ndarray):
        """What every gap of the take needs (statistics, masks), computed once."""
        return np.isfinite(positions).all(axis=2)

    def _fill_gap(self, positions: np.ndarray, context, p: int, a: int, b: int) -> np.ndarray | None:
        """(b - a, 3) mm for frames [a, b) of point p, or None when this gap cannot be filled."""
        raise NotImplementedError

    def transform(self, motion: Motion) -> FillResult:
        fillable = motion.fillable
        idx = np.flatnonzero(fillable)
        missing = motion.missing
        gaps = [g for g in find_gaps(missing) if fillable[g.point]]
        never = {p for p in idx if motion.n_frames and missing[:, p].all()}
        left: list[LeftGap] = []
        want = np.zeros_like(missing)
        limit = None if self.max_gap is None else int(np.floor(self.max_gap * motion.rate + 1e-9))
        for g in gaps:
            if g.point in never:
                left.append(LeftGap(g, REASON_NEVER_OBSERVED))
            elif limit is not None and g.length > limit:
                left.append(LeftGap(g, REASON_TOO_LONG))
            else:
                want[g.start:g.stop, g.point] = True
        out = motion.positions.copy()
        filled = np.zeros_like(missing)
        if want.any():
            scale = motion.scale_to_mm()
            sub = motion.positions[:, idx] * scale
            result = self._fill(sub, want[:, idx], motion.rate)
            values = np.full_like(out, np.nan)
            values[:, idx] = np.asarray(result, dtype=np.float64) / scale
            ok = np.isfinite(values).all(axis=2)
            for g in gaps:
                if not want[g.start, g.point]:
                    continue
                if ok[g.start:g.stop, g.point].all():
                    out[g.start:g.stop, g.point] = values[g.start:g.stop, g.point]
                    filled[g.start:g.stop, g.point] = True
                else:
                    reason = REASON_EDGE if g.at_edge(motion.n_frames) else REASON_METHOD
                    left.append(LeftGap(g, reason))
        left.sort(key=lambda lg: (lg.gap.point, lg.gap.start))
        return FillResult(motion.with_positions(out), filled, tuple(left), self.name)

    def fit_transform(self, motion: Motion) -> FillResult:
        return self.fit([motion]).transform(motion)
