"""Running a trained network over a take: offline (whole take) and online (frame by frame).

Offline, LSTM: the take is cut into segments of ``SEGMENT`` frames, each read from
``WARMUP`` frames earlier so that the LSTM's state has built up when its segment starts, and
up to ``BATCH`` segments run side by side as one batch: a pass at batch size one is a chain of
matrix-vector products, a batch makes them matrix products, several times faster per frame
(``mocapfill bench``). Memory is bounded by the batch, whatever the take's length. The
result differs from one pass over the whole take only in the state at segment starts, which
the warm-up makes negligible (tests measure it); ``sequential=True`` gives the single pass,
in chunks with the state carried (the paper's LSTM is unidirectional, so offline and online
differ only there and in the hip centre, which offline may take from future frames).
Offline, window: every window of the take (stride 1) is reconstructed and each frame takes
the mean of the reconstructions of all windows that contain it, so each frame uses up to
a window's length of context on both sides.

Online: :class:`OnlineFiller` takes one frame at a time, uses no future frame, and returns
that frame filled. Its hip centre is the mean of the pelvis markers observed in the frame,
each corrected by its offset from the centre at the last frame where all four were seen;
with none observed, the last centre.
"""

from __future__ import annotations

import numpy as np
import torch

from .modelfile import TrainedModel
from .preprocessing import PELVIS

CHUNK = 4096
SEGMENT = 1024  # frames of a take an LSTM segment reconstructs
WARMUP = 240  # frames before a segment the LSTM reads first, to build up its state (2 s at 120 Hz)
BATCH = 128  # segments run side by side


def _pelvis_columns(model: TrainedModel) -> list[int]:
    upper = [lab.upper() for lab in model.labels]
    return [upper.index(p) for p in PELVIS if p in upper]


@torch.no_grad()
def _lstm_segments(model: TrainedModel, x: np.ndarray, segment: int, warmup: int, batch: int) -> np.ndarray:
    n = x.shape[0]
    out = np.empty_like(x)
    # More segments than a batch holds: as few batches as the segment length allows, all of
    # them full (a batch of a few segments costs as much time per step as a full one).
    if -(-n // segment) > batch:
        groups = -(-n // (batch * segment))
        segment = -(-n // (groups * batch))
    starts = list(range(0, n, segment))
    for k in range(0, len(starts), batch):
        group = starts[k:k + batch]
        length = min(segment, n - group[0]) + warmup
        inp = np.zeros((len(group), length, x.shape[1]), np.float32)  # zero = all missing
        for j, s in enumerate(group):
            lo = max(0, s - warmup)
            hi = min(n, s + segment)
            inp[j, warmup - (s - lo):warmup - (s - lo) + (hi - lo)] = x[lo:hi]
        # the first segment of a take has no history: run it from a zero state, unpadded
        y = model.net(torch.from_numpy(inp))[0].numpy()
        for j, s in enumerate(group):
            hi = min(n, s + segment)
            out[s:hi] = y[j, warmup:warmup + hi - s]
        if group[0] == 0:
            y0 = model.net(torch.from_numpy(x[None, :min(n, segment)]))[0]
            out[:min(n, segment)] = y0[0].numpy()
    return out


@torch.no_grad()
def reconstruct(model: TrainedModel, centred: np.ndarray, chunk: int = CHUNK, sequential: bool = False,
                segment: int = SEGMENT, warmup: int = WARMUP, batch: int = BATCH) -> np.ndarray:
    """Hips-centred mm (frames, markers, 3) with NaN -> reconstruction of every sample."""
    x = model.normaliser.encode(centred)
    n = x.shape[0]
    if model.config.model == "lstm":
        if not sequential:
            return model.normaliser.decode(_lstm_segments(model, x, segment, warmup, batch))
        out = np.empty_like(x)
        state = None
        for a in range(0, n, chunk):
            y, state = model.net(torch.from_numpy(x[None, a:a + chunk]), state)
            out[a:a + chunk] = y[0].numpy()
        return model.normaliser.decode(out)
    T = model.config.sequence_length
    pad = np.zeros((T - 1, x.shape[1]), np.float32)
    xp = np.concatenate([pad, x, pad])  # zero = missing, as the network was trained
    total = np.zeros((xp.shape[0], x.shape[1]), np.float64)
    count = np.zeros(xp.shape[0])
    starts = np.arange(0, xp.shape[0] - T + 1)
    for a in range(0, len(starts), max(1, chunk // T)):
        s = starts[a:a + max(1, chunk // T)]
        windows = np.stack([xp[i:i + T] for i in s])
        y = model.net(torch.from_numpy(windows)).numpy()
        for k, i in enumerate(s):
            total[i:i + T] += y[k]
            count[i:i + T] += 1
    out = (total / count[:, None])[T - 1:T - 1 + n]
    return model.normaliser.decode(out)


class OnlineFiller:
    """Fill a stream of frames as they arrive.

    ``step(frame)`` takes (markers, 3) in mm, in ``model.labels`` order, NaN for missing
    markers, and returns the frame with every marker reconstructed and observed markers
    passed through unchanged. An LSTM steps through :class:`FusedLSTMStep` (``fused=False``:
    through ``nn.LSTM`` itself, the reference the fused step is tested against).
    """

    def __init__(self, model: TrainedModel, fused: bool = True) -> None:
        self.model = model
        self.pelvis = _pelvis_columns(model)
        self.fused = None
        if fused and model.config.model == "lstm":
            from .streaming import FusedLSTMStep

            self.fused = FusedLSTMStep(model.net)
        self.reset()

    def reset(self) -> None:
        self.state = None
        if self.fused is not None:
            self.fused.reset()
        self.window: list[np.ndarray] = []
        self.centre: np.ndarray | None = None
        self.offsets: np.ndarray | None = None  # pelvis marker - centre, last frame all seen

    def _centre(self, frame: np.ndarray) -> np.ndarray:
        pel = frame[self.pelvis]
        seen = np.isfinite(pel).all(axis=1)
        if seen.all():
            c = pel.mean(axis=0)
            self.offsets = pel - c
        elif seen.any():
            if self.offsets is not None:
                c = (pel[seen] - self.offsets[seen]).mean(axis=0)
            else:
                c = pel[seen].mean(axis=0)
        else:
            c = self.centre if self.centre is not None else np.zeros(3)
        self.centre = c
        return c

    @torch.no_grad()
    def step(self, frame: np.ndarray) -> np.ndarray:
        frame = np.asarray(frame, dtype=np.float64)
        c = self._centre(frame)
        x = self.model.normaliser.encode((frame - c)[None])
        if self.fused is not None:
            rec = self.fused.step(torch.from_numpy(x[0])).numpy()[None]
        elif self.model.config.model == "lstm":
            y, self.state = self.model.net(torch.from_numpy(x[None]), self.state)
            rec = y[0].numpy()
        else:
            T = self.model.config.sequence_length
            self.window = (self.window + [x[0]])[-T:]
            win = np.zeros((T, x.shape[1]), np.float32)
            win[T - len(self.window):] = np.stack(self.window)
            rec = self.model.net(torch.from_numpy(win[None])).numpy()[0, -1:]
        out = self.model.normaliser.decode(rec)[0] + c
        missing = ~np.isfinite(frame).all(axis=1)
        return np.where(missing[:, None], out, frame)


def causal_centres(model: TrainedModel, positions: np.ndarray) -> np.ndarray:
    """The hip centres OnlineFiller uses, for a whole take (frames, markers, 3) at once."""
    f = OnlineFiller(model)
    return np.stack([f._centre(frame) for frame in positions])
