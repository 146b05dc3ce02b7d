"""Fill with the offline gap network (:mod:`mocapfill.nn.bidir`): a bidirectional GRU that sees
both sides of each gap and is told which markers are missing, at any frame rate.

Reading the model file and running the network need no torch (``bidir``, ``arrays``); only
fine-tuning it on the take (``fine_tune_steps``, ``bidir_training``) trains, in torch.
"""

from __future__ import annotations

import os

import numpy as np

from ..fills.base import FillMethod
from ..fills.results import ColumnsView
from ..fills.params import BOOL, InstanceOf, Interval
from ..fills.continuity import join_gap_ends
from ..fills.kinds import GAP_KINDS
from ..gaps import gap_arrays, runs_mask
from ..motion import Motion
from ..shipped import BIDIR, shipped
from .bidir import BidirModel, load_bidir, reconstruct
from .markers import match_markers


class BidirFill(FillMethod):
    """Reconstructs missing markers with the offline gap network and joins each gap to the
    observed samples at its ends (``continuity``). Assumes the take holds the network's markers
    (the CMU 41-marker set for the shipped one; other points are ignored) and human motion like
    the rendered CMU motion it trained on; any frame rate. ``fine_tune_steps`` > 0 first trains
    a copy of the network that many steps on the take's own observed samples
    (``nn.bidir_training.fine_tune``): on 5 s gaps of 30 markers it took the unseen mean over six
    subjects from 7.94 to 6.52 cm at 30 steps, about 15 s a fill on two cores
    (``benchmarks.bidir_net``). ``long_gaps_only``: leave the gaps shorter than
    ``fills.kinds``' long ones unfilled, as the default fill's member does (over a short gap its
    ends say more than the network).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.bidir_net import new_model
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(take.names, top=[23, 24], bottom=[8, 15], width=8, depth=1)  # tiny, untrained
    >>> gappy = take.positions.copy(); gappy[10:30, 5] = np.nan
    >>> result = BidirFill(model=model).fit_transform(take.with_positions(gappy))
    >>> int(result.motion.missing.sum()), result.motion.positions[:10].tolist() == gappy[:10].tolist()
    (0, True)
    """

    name = "bidir"
    summary = "the offline gap network: a bidirectional GRU that sees both sides of a gap (41 CMU markers)"
    uses_view = True
    parameter_constraints = {
        **FillMethod.parameter_constraints,
        "model": InstanceOf(str, os.PathLike, "mocapfill.nn.bidir:BidirModel", what="'shipped', a BidirModel or a gap network file"),
        "fine_tune_steps": Interval(int, 0, None),
        "long_gaps_only": BOOL,
    }

    def __init__(self, max_gap: float | None = None, edges: str = "leave", model="shipped",
                 fine_tune_steps: int = 0, long_gaps_only: bool = False) -> None:
        super().__init__(max_gap, edges)
        self.fine_tune_steps = fine_tune_steps
        self.long_gaps_only = long_gaps_only
        if fine_tune_steps > 0:
            # training imports torch: here, where the fill is made, so that the thread limits of
            # fill.parallel (which set torch's where it is imported) hold for the fine-tuning too
            from . import bidir_training  # noqa: F401
        if isinstance(model, str) and model == "shipped":
            model = shipped(BIDIR)
            if model is None:
                raise FileNotFoundError("this mocapfill has no shipped gap network (data/models/bidir-cmu41.pt)")
        self.model: BidirModel = model if isinstance(model, BidirModel) else load_bidir(model)

    def _view(self, motion: Motion) -> ColumnsView:
        view = super()._view(motion)
        fillable = list(np.flatnonzero(motion.fillable))
        return ColumnsView(view.labels, view.names,
                           tuple(fillable.index(i) for i in match_markers(motion, self.model.labels, "gap network")))

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float, view: ColumnsView) -> np.ndarray:
        short = None
        if self.long_gaps_only:  # and where there is no long gap, nothing for the network to do
            points, starts, stops = gap_arrays(fill_mask)
            is_short = stops - starts < GAP_KINDS.long_frames(rate)
            if is_short.all():
                return np.full(positions.shape, np.nan)
            short = runs_mask(fill_mask.shape, points[is_short], starts[is_short], stops[is_short])
        columns = list(view.columns)
        pos = positions[:, columns]
        model = self.model
        if self.fine_tune_steps > 0:
            from .bidir_training import fine_tune  # imported with the fill (above): torch, for this fill alone

            model = fine_tune(model, pos, rate, self.fine_tune_steps)
        rec = reconstruct(model, pos, rate)
        del pos  # the fill's output made after the network's, the markers' copy gone: fewer at once
        out = np.full(positions.shape, np.nan)
        out[:, columns] = rec
        del rec
        out = join_gap_ends(out, positions, fill_mask, in_place=True)
        if short is not None:
            out[short] = np.nan
        return out
