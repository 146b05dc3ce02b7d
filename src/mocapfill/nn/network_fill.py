"""Fill with one of the paper's trained networks (a model file from ``mocapfill train``).

Reading the model file and running the network need no torch (``modelfile``, ``inference``,
``arrays``): a fill with a network starts without it.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import MarkerSetMismatch, RateMismatch
from ..fills.base import FillMethod
from ..fills.results import ColumnsView
from ..fills.params import BOOL, InstanceOf, Interval, Satisfies
from ..fills.continuity import join_gap_ends
from ..motion import Motion
from .inference import JOIN_TAU_S, OnlineFiller, reconstruct
from .markers import match_markers
from .modelfile import TrainedModel, load_model
from .preprocessing import hip_centre

#: A network model parameter: a loaded ``TrainedModel`` or its file.
MODEL = InstanceOf(str, os.PathLike, "mocapfill.nn.modelfile:TrainedModel", what="a TrainedModel or a model file")


def network_mismatch(model, motion: Motion) -> str | None:
    """Why ``model`` (a ``TrainedModel``) cannot fill ``motion`` (its rate, its markers), or None:
    what the default fill and the online default say when they leave the network out.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel
    >>> from mocapfill.nn.models import build_net
    >>> from mocapfill.nn.preprocessing import Normaliser
    >>> config = NetworkConfig(width=8, depth=1)  # a tiny, untrained LSTM of the take's markers
    >>> _ = torch.manual_seed(0)
    >>> model = TrainedModel(config, take.names, take.rate, Normaliser(np.zeros(3 * take.n_points), 1000.0, 0.1),
    ...                      build_net(config, take.n_points).eval())
    >>> network_mismatch(model, take) is None
    True
    >>> network_mismatch(model, take.every(2))
    'the network was trained at 120 Hz, the take is 60 Hz'
    """
    if abs(motion.rate - model.rate) > 1e-6:
        return f"the network was trained at {model.rate:g} Hz, the take is {motion.rate:g} Hz"
    return markers_mismatch(model.labels, motion, "network")


def markers_mismatch(labels, motion: Motion, what: str) -> str | None:
    """Why a model of ``labels`` cannot fill ``motion`` for want of its markers, or None: the
    default fill's note when it leaves that model (``what``: "network", "gap network") out.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> markers_mismatch(take.names, take, "network") is None
    True
    >>> markers_mismatch(take.names + ("HEAD",), take, "network")
    "the network's markers do not match the take (missing 1 of the network's markers: HEAD)"
    """
    try:
        match_markers(motion, labels, what)
    except MarkerSetMismatch as exc:
        return f"the {what}'s markers do not match the take ({exc.detail[:120]})"
    return None


def _beside(frames: np.ndarray) -> np.ndarray:
    """``frames`` ((frames,) bool) and the frame either side of each run of them: a gap's frames
    and those its ends are joined at (``fills.continuity.join_gap_ends``).

    Examples
    --------
    >>> _beside(np.array([0, 0, 1, 1, 0, 0], bool)).astype(int).tolist()
    [0, 1, 1, 1, 1, 0]
    """
    out = frames.copy()
    out[1:] |= frames[:-1]
    out[:-1] |= frames[1:]
    return out


class NetworkFill(FillMethod):
    """Reconstruct missing markers through a denoising network trained on human motion.

    Assumes the take holds exactly the model's markers (labelled markers; unlabelled points
    and model outputs are ignored) at the model's frame rate, and motion like the training
    data's. ``online=True`` uses no future frame: it runs :class:`OnlineFiller` over the
    take, frame by frame, and gives exactly what that API gives. ``centre``: offline, the
    function that gives the hip centre the network's input is centred on, (frames, 3) mm from
    the take's model markers as a Motion (default ``nn.preprocessing.hip_centre``; other
    centres are for comparing, ``benchmarks/hip_centre.py``). ``whole_pass=False``: offline,
    an LSTM runs only the segments of the take that give a gap's frame, each only as far as its
    last (``nn.inference.reconstruct(frames=...)``), which costs less where the gaps are few
    and early; fewer segments side by side round otherwise in float32, so a gap's fill may
    differ from the whole pass's (and a fill of some gaps from a fill of all) by about 1e-5 mm.
    The default fill scores its probes so (``ensemble.auto``): a score needs no such bits.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate)  # tiny, random weights
    >>> gappy = take.positions.copy(); gappy[10:30, 5] = np.nan
    >>> result = NetworkFill(model).fit_transform(take.with_positions(gappy))
    >>> int(result.motion.missing.sum()), result.motion.positions[:10].tolist() == gappy[:10].tolist()
    (0, True)
    >>> NetworkFill(model).fit_transform(take.every(2))
    Traceback (most recent call last):
    ...
    mocapfill.errors.RateMismatch: take is 60 Hz but the model was trained at 120 Hz; resample the take or train a model at its rate
    """

    summary = "the paper's network (lstm: the shipped one unless --model; window: needs --model; --online for the causal, frame-by-frame mode)"
    uses_view = True
    parameter_constraints = {**FillMethod.parameter_constraints, "model": MODEL, "online": BOOL, "sequential": BOOL,
                             "join_ends": BOOL, "join_tau_s": Interval(float, 0, None, closed="neither") | None,
                             "centre": Satisfies(callable, "a function of a Motion giving (frames, 3) mm", invalid=(3,)) | None,
                             "whole_pass": BOOL}

    def __init__(self, model, max_gap: float | None = None, edges: str = "leave", online: bool = False, sequential: bool = False,
                 join_ends: bool = True, join_tau_s: float | None = None, centre=None, whole_pass: bool = True) -> None:
        super().__init__(max_gap, edges)
        self.model: TrainedModel = model if isinstance(model, TrainedModel) else load_model(model)
        self.name = self.model.config.model
        self.online = online
        self.centre = centre  # None: nn.preprocessing.hip_centre
        self.sequential = sequential  # offline LSTM in one pass instead of batched segments (nn.inference)
        self.join_ends = join_ends
        self.join_tau_s = join_tau_s
        self.whole_pass = whole_pass

    @property
    def joins_offline(self) -> bool:
        """Whether each gap is joined to the observed samples at its ends: the reconstruction
        misses them by a little; joined to them (fills.continuity, as the pca and pattern fills
        are), the fill has no jump at the gap's ends. Offline only: online, the frame after a gap
        is not known yet, and the gap is joined to its start alone, inside OnlineFiller."""
        return self.join_ends and not self.online

    @property
    def online_join_tau_s(self) -> float | None:
        """Online, each gap joined to where its marker was last seen over this time constant
        (``nn.inference.OnlineFiller``; None: not joined)."""
        return (self.join_tau_s if self.join_tau_s is not None else JOIN_TAU_S) if self.join_ends else None

    def _view(self, motion: Motion) -> ColumnsView:
        if abs(motion.rate - self.model.rate) > 1e-6:
            raise RateMismatch(motion.rate, self.model.rate)
        view = super()._view(motion)
        fillable = list(np.flatnonzero(motion.fillable))
        return ColumnsView(view.labels, view.names, tuple(fillable.index(i) for i in match_markers(motion, self.model.labels)))

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float, view: ColumnsView) -> np.ndarray:
        columns = list(view.columns)
        every = columns == list(range(positions.shape[1]))
        pos = positions if every else positions[:, columns]
        if self.online:
            filler = OnlineFiller(self.model, join_tau_s=self.online_join_tau_s)
            rec = np.stack([filler.step(frame) for frame in pos])
        else:
            sub = Motion(pos, tuple(self.model.labels), rate=rate, units="mm")
            centre = (self.centre or hip_centre)(sub)
            # by default the whole pass, not only the segments holding the gaps: fewer segments
            # side by side are other matrix shapes, whose float rounding made a fill of some gaps
            # differ from the same gaps' in a fill of all of them by 1e-5 mm
            # (tests/test_fill_contract.py asks them equal)
            rec = reconstruct(self.model, pos - centre[:, None], sequential=self.sequential,
                              frames=None if self.whole_pass else _beside(fill_mask.any(axis=1)))
            rec += centre[:, None]
        if every:
            out = rec
        else:
            out = np.full_like(positions, np.nan)
            out[:, columns] = rec
        if self.joins_offline:
            out = join_gap_ends(out, positions, fill_mask, in_place=True)
        return out
