"""Fill with one of the paper's trained networks (a model file from ``mocapfill train``).

The modules that run the network (``inference``, ``modelfile``, ``training``) import torch:
they are imported when a fill is made or runs, not with this module, so that a command that
fills without a network starts without torch.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

import numpy as np

from ..errors import MarkerSetMismatch, RateMismatch
from ..fill.base import FillMethod
from ..fill.continuity import join_gap_ends
from ..motion import Motion
from .preprocessing import hip_centre


def shipped_model_path() -> Path | None:
    """The shipped LSTM (``data/models/lstm-cmu41.pt``), or None where this mocapfill has none."""
    path = files("mocapfill") / "data" / "models" / "lstm-cmu41.pt"
    return Path(str(path)) if path.is_file() else None


def network_mismatch(model, motion: Motion) -> str | None:
    """Why ``model`` (a ``TrainedModel``) cannot fill ``motion`` (its rate, its markers), or None:
    what the default fill and the online default say when they leave the network out."""
    if abs(motion.rate - model.rate) > 1e-6:
        return f"the network was trained at {model.rate:g} Hz, the take is {motion.rate:g} Hz"
    return markers_mismatch(model.labels, motion, "network")


def markers_mismatch(labels, motion: Motion, what: str) -> str | None:
    """Why a model of ``labels`` cannot fill ``motion`` for want of its markers, or None: the
    default fill's note when it leaves that model (``what``: "network", "gap network") out."""
    from .training import match_markers

    try:
        match_markers(motion, labels, what)
    except MarkerSetMismatch as exc:
        return f"the {what}'s markers do not match the take ({exc.detail[:120]})"
    return None


class NetworkFill(FillMethod):
    """Reconstruct missing markers through a denoising network trained on human motion.

    Assumes the take holds exactly the model's markers (labelled markers; unlabelled points
    and model outputs are ignored) at the model's frame rate, and motion like the training
    data's. ``online=True`` uses no future frame: it runs :class:`OnlineFiller` over the
    take, frame by frame, and gives exactly what that API gives. ``centre``: offline, the
    function that gives the hip centre the network's input is centred on, (frames, 3) mm from
    the take's model markers as a Motion (default ``nn.preprocessing.hip_centre``; other
    centres are for comparing, ``benchmarks/hip_centre.py``).
    """

    summary = "the paper's network (needs --model; --online for the causal, frame-by-frame mode)"

    def __init__(self, model, max_gap: float | None = None, edges: str = "leave", online: bool = False, sequential: bool = False,
                 join_ends: bool = True, join_tau_s: float | None = None, centre=None) -> None:
        super().__init__(max_gap, edges)
        from .modelfile import TrainedModel, load_model

        self.model: TrainedModel = model if isinstance(model, TrainedModel) else load_model(model)
        self.name = self.model.config.model
        self.online = online
        self.centre = centre  # None: nn.preprocessing.hip_centre
        self.sequential = sequential  # offline LSTM in one pass instead of batched segments (nn.inference)
        # The reconstruction misses the observed samples next to a gap by a little; joined to
        # them (fill.continuity, as the pca and pattern fills are), the fill has no jump at
        # the gap's ends. Offline only: online, the frame after a gap is not known yet, and the
        # gap is joined to its start alone, inside OnlineFiller.
        self.join_ends = join_ends and not online
        # online, each gap joined to where its marker was last seen (nn.inference.OnlineFiller)
        from .inference import JOIN_TAU_S

        self.join_tau_s = (join_tau_s if join_tau_s is not None else JOIN_TAU_S) if join_ends else None
        self._columns: list[int] = []
        self._labels: tuple[str, ...] = ()

    def transform(self, motion: Motion, only: np.ndarray | None = None):
        from .training import match_markers

        if abs(motion.rate - self.model.rate) > 1e-6:
            raise RateMismatch(motion.rate, self.model.rate)
        fillable = list(np.flatnonzero(motion.fillable))
        idx = match_markers(motion, self.model.labels)
        self._columns = [fillable.index(i) for i in idx]
        self._labels = tuple(motion.labels[i] for i in fillable)
        return super().transform(motion, only)

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float) -> np.ndarray:
        from .inference import OnlineFiller, reconstruct

        every = self._columns == list(range(positions.shape[1]))
        pos = positions if every else positions[:, self._columns]
        if self.online:
            filler = OnlineFiller(self.model, join_tau_s=self.join_tau_s)
            rec = np.stack([filler.step(frame) for frame in pos])
        else:
            sub = Motion(pos, tuple(self.model.labels), rate=rate, units="mm")
            centre = (self.centre or hip_centre)(sub)
            rec = reconstruct(self.model, pos - centre[:, None], sequential=self.sequential)
            rec += centre[:, None]
        if every:
            out = rec
        else:
            out = np.full_like(positions, np.nan)
            out[:, self._columns] = rec
        if self.join_ends:
            out = join_gap_ends(out, positions, fill_mask, in_place=True)
        return out
