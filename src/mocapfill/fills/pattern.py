"""Pattern (donor-trajectory) fill: the gap takes the shape of a correlated marker's motion."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import pair_distance_stats
from .base import FillMethod
from .results import TakeView
from .params import InstanceOf
from .continuity import match_gap_ends


@dataclass(frozen=True)
class DonorView(TakeView):
    """The take as the pattern fill sees it: the column of the donor ``donor`` names, or None.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> view = PatternFill(donor="LTHI")._view(take)
    >>> view.names[view.donor]
    'LTHI'
    >>> PatternFill()._view(take).donor is None  # the steadiest donor, gap by gap
    True
    """

    donor: int | None


@dataclass(frozen=True)
class PatternContext:
    """What every gap of a take needs: which samples are observed, the spread and count of every
    pair's distance, and the named donor's column (None: the steadiest, gap by gap).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.geometry import pair_distance_stats
    >>> positions = np.random.default_rng(0).normal(size=(20, 3, 3))
    >>> _, sd, count = pair_distance_stats(positions)
    >>> context = PatternContext(np.isfinite(positions).all(axis=2), sd, count, donor=None)
    >>> context.observed.shape, context.sd.shape
    ((20, 3), (3, 3))
    """

    observed: np.ndarray
    sd: np.ndarray
    count: np.ndarray
    donor: int | None


class PatternFill(FillMethod):
    """m(t) = d(t) + offset(t) across a gap, d a donor marker observed throughout it; the
    offset m - d is interpolated linearly from the frame before the gap to the frame after.

    Assumes the missing marker and its donor move together up to a slowly changing offset
    (markers on one segment or neighbouring segments). The donor is the candidate with the
    steadiest distance to the missing marker over the take (``donor`` names one instead).
    A gap at the take's edge keeps the one offset it has (the donor's motion is real data,
    so this extrapolates far less than holding a position would). The offsets are joined
    exactly as a model's estimate is (``continuity.match_gap_ends``), the donor's
    trajectory being the estimate.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> result = PatternFill().fit_transform(gappy)
    >>> err = np.linalg.norm(result.motion.positions[20:35, 5] - take.positions[20:35, 5], axis=1)
    >>> result.n_filled, bool(err.max() < 3.0)  # mm
    (15, True)
    >>> PatternFill(donor="LTHI").fit_transform(gappy).n_filled  # a donor named
    15
    """

    name = "pattern"
    learns_distances = True
    summary = "the gap follows a correlated donor marker's trajectory (Vicon's pattern fill)"
    uses_view = True
    parameter_constraints = {**FillMethod.parameter_constraints, "donor": InstanceOf(str, what="a marker name") | None}

    def __init__(self, max_gap: float | None = None, edges: str = "leave", donor: str | None = None) -> None:
        super().__init__(max_gap, edges)
        self.donor = donor

    def _view(self, motion) -> DonorView:
        view = super()._view(motion)
        donor = None
        if self.donor is not None:
            idx = list(np.flatnonzero(motion.fillable))
            donor = idx.index(motion.index_of([self.donor])[0])
        return DonorView(view.labels, view.names, donor)

    def _fill(self, positions, fill_mask, rate, distances=None, view: DonorView | None = None):
        _, sd, count = distances or pair_distance_stats(positions)
        context = PatternContext(np.isfinite(positions).all(axis=2), sd, count, view.donor if view else None)
        return self._fill_gaps(positions, fill_mask, context)

    def _fill_gap(self, positions, context: PatternContext, p, a, b):
        observed, sd, count = context.observed, context.sd, context.count
        n = positions.shape[0]
        lo, hi = a - 1, b  # anchor frames
        if not ((lo >= 0 and observed[lo, p]) or (hi < n and observed[hi, p])):
            return None
        ok = observed[max(lo, 0):min(hi + 1, n)].all(axis=0)
        ok[p] = False
        if context.donor is not None:
            donor = context.donor if ok[context.donor] else None
        else:
            score = np.where(ok & (count[p] > 10), sd[p], np.inf)
            donor = int(np.argmin(score)) if np.isfinite(score).any() else None
        if donor is None:
            return None
        return match_gap_ends(positions[:, donor], positions[:, p], a, b)
