"""Running a trained network over a take: offline (whole take) and online (frame by frame).

Offline, LSTM: the take is cut into ``S`` segments that run side by side as one batch: a
pass at batch size one is a chain of matrix-vector products, a batch makes them matrix
products, several times faster per frame (``mocapfill bench``). The first segment starts
at the take's first frame from the LSTM's zero state, exactly as one pass over the take
would; every later one reads ``WARMUP`` frames before the frames it gives, so that its
state has built up when they start (tests measure how close that comes to one pass). The
batch runs through time in chunks of ``TIME_CHUNK`` frames with the state carried, so
memory is bounded by the batch, whatever the take's length. ``S`` minimises the estimated
time: more segments make each step a larger (more efficient) matrix product but add
warm-up frames (:func:`segment_plan`). ``sequential=True`` gives the single pass (the paper's
LSTM is unidirectional, so offline and online differ only in the hip centre, which offline
may take from future frames).
Offline, window: every window of the take (stride 1) is reconstructed and each frame takes
the mean of the reconstructions of all windows that contain it, so each frame uses up to
a window's length of context on both sides.

Online: :class:`OnlineFiller` takes one frame at a time, uses no future frame, and returns
that frame filled. A missing marker's reconstruction is joined to where the marker was last
seen: the offset between its last observed position and the network's reconstruction there
is added, fading with time constant ``join_tau_s`` (the causal half of the offline join to
a gap's ends; the frame after the gap is not known yet). Its hip centre is the mean of the pelvis markers observed in the frame,
each corrected by its offset from the centre at the last frame where all four were seen;
with none observed, the last centre.

Every pass runs the network's numpy form (``model.net.numpy()``, :mod:`mocapfill.nn.arrays`),
whether the model holds it (read from a file) or the torch module (built to train): no torch.
"""

from __future__ import annotations

import numpy as np

from .modelfile import TrainedModel
from .preprocessing import PELVIS
from .streaming import FusedLSTMStep

CHUNK = 4096  # frames per call of the window net
WARMUP = 120  # frames a later LSTM segment reads before its own, to build up its state (1 s at 120 Hz)
BATCH = 128  # at most this many LSTM segments side by side
TIME_CHUNK = 128  # frames of the batch per call, the state carried between calls
# One step of a batch of B rows costs about as much as B + STEP_OVERHEAD_ROWS rows would at
# full efficiency (one thread, 512x2 LSTM: 67 % of the matmul rate at B = 16, 87 % at 64).
STEP_OVERHEAD_ROWS = 8
JOIN_TAU_S = 1.0  # s, the online join's fading time constant (chosen on validation: benchmarks/online_join.py)


def _pelvis_columns(model: TrainedModel) -> list[int]:
    upper = [lab.upper() for lab in model.labels]
    return [upper.index(p) for p in PELVIS if p in upper]


def segment_plan(n: int, warmup: int = WARMUP, max_batch: int = BATCH) -> tuple[int, int]:
    """(segments, frames each later segment gives) for an ``n``-frame take: the cheapest by
    the cost model above (steps x (rows + overhead)); one segment is the single pass.

    Examples
    --------
    >>> segment_plan(100)  # shorter than the warm-up: one pass
    (1, 100)
    >>> segments, seg = segment_plan(36_000)
    >>> segments > 1, segments * seg >= 36_000 - WARMUP
    (True, True)
    """
    best, plan = n * (1 + STEP_OVERHEAD_ROWS), (1, n)
    for s in range(2, max_batch + 1):
        seg = -(-(n - warmup) // s)
        if seg < 1:
            break
        cost = (seg + warmup) * (s + STEP_OVERHEAD_ROWS)
        if cost < best:
            best, plan = cost, (s, seg)
    return plan


def _lstm_segments(model: TrainedModel, x: np.ndarray, warmup: int, segments: int, seg: int,
                   wanted: np.ndarray | None = None) -> np.ndarray:
    net = model.net.numpy()
    n, d = x.shape
    if segments == 1:
        length, warmup = n, 0
    else:
        length = seg + warmup
    # segment s reads frames [s seg, s seg + length): the first gives all of them, later ones
    # all but their first ``warmup``; past the take's end the batch reads zeros (all missing),
    # which only frames after the take could feel, the LSTM being causal
    first = np.arange(segments) * seg
    gives = np.stack([np.where(first == 0, 0, first + warmup), np.minimum(n, first + length)], axis=1)
    run, steps = np.arange(segments), length
    if wanted is not None:
        # only the segments that give a wanted frame, each as far as its last one (causal: the
        # frames it gives before are what the whole pass gives)
        frames = np.flatnonzero(wanted)
        last = np.searchsorted(frames, gives[:, 1]) - 1  # each segment's last wanted frame's index
        has = (last >= 0) & (frames[np.maximum(last, 0)] >= gives[:, 0]) if frames.size else np.zeros(segments, bool)
        run = np.flatnonzero(has)
        steps = int((frames[last[run]] - first[run]).max()) + 1 if run.size else 0
    result = np.full((n, d), np.nan, np.float32)
    reads = first[run][:, None]
    state = None
    for t0 in range(0, steps, TIME_CHUNK):
        t1 = min(steps, t0 + TIME_CHUNK)
        frames = reads + np.arange(t0, t1)[None, :]
        chunk = x[np.minimum(frames, n - 1)]
        chunk[frames >= n] = 0.0
        y, state = net(chunk, state)
        # each segment's frames after its warm-up (all of the first's) go straight to the result
        for k, s in enumerate(run):
            lo = t0 if s == 0 else max(t0, warmup)
            a, b = s * seg + lo, min(n, s * seg + t1)
            if a < b:
                result[a:b] = y[k, lo - t0:lo - t0 + b - a]
    return result


def reconstruct(model: TrainedModel, centred: np.ndarray, chunk: int = CHUNK, sequential: bool = False,
                warmup: int = WARMUP, batch: int = BATCH, frames: np.ndarray | None = None) -> np.ndarray:
    """Hips-centred mm (frames, markers, 3) with NaN -> reconstruction of every sample.

    ``frames``: the frames whose reconstruction is wanted ((frames,) bool; None: all). An LSTM
    then runs only the segments that give one, each only as far as its last (the others' frames
    are NaN); the segments are the whole take's, so a wanted frame gets what the pass over the
    whole take gives it (to float32 round-off: the batch is smaller). What a fill needs: its
    gaps and the frames beside them (``NetworkFill``).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate)  # tiny, random weights
    >>> from mocapfill.nn.preprocessing import centred_positions
    >>> centred, centre = centred_positions(take, list(range(take.n_points)))
    >>> rec = reconstruct(model, centred)
    >>> rec.shape, bool(np.allclose(rec, reconstruct(model, centred, sequential=True), atol=1e-4))
    ((60, 41, 3), True)
    >>> wanted = np.zeros(60, bool); wanted[20:30] = True
    >>> part = reconstruct(model, centred, sequential=True, frames=wanted)
    >>> bool(np.isnan(part[30:]).all()), bool(np.allclose(part[20:30], rec[20:30], atol=1e-4))
    (True, True)
    """
    x = model.normaliser.encode(centred)
    n = x.shape[0]
    if model.config.model == "lstm":
        segments, seg = (1, n) if sequential else segment_plan(n, warmup, batch)
        return model.normaliser.decode(_lstm_segments(model, x, warmup, segments, seg, frames))
    net = model.net.numpy()
    T = model.config.sequence_length
    pad = np.zeros((T - 1, x.shape[1]), np.float32)
    xp = np.concatenate([pad, x, pad])  # zero = missing, as the network was trained
    total = np.zeros((xp.shape[0], x.shape[1]), np.float64)
    count = np.zeros(xp.shape[0])
    starts = np.arange(0, xp.shape[0] - T + 1)
    for a in range(0, len(starts), max(1, chunk // T)):
        s = starts[a:a + max(1, chunk // T)]
        windows = np.stack([xp[i:i + T] for i in s])
        y = net(windows)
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

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate)  # tiny, random weights
    >>> filler = OnlineFiller(model)
    >>> frame = take.positions[0].copy(); frame[5] = np.nan
    >>> out = filler.step(frame)
    >>> out.shape, bool(np.isfinite(out).all()), out[0].tolist() == frame[0].tolist()
    ((41, 3), True, True)
    """

    def __init__(self, model: TrainedModel, fused: bool = True, join_tau_s: float | None = JOIN_TAU_S) -> None:
        self.model = model
        # per frame, the offset's fading factor (None: no join, the raw reconstruction)
        self.fade = None if join_tau_s is None else (
            1.0 if np.isinf(join_tau_s) else float(np.exp(-1.0 / (join_tau_s * model.rate))))
        self.pelvis = _pelvis_columns(model)
        self.net = model.net.numpy()
        self.fused = None
        if fused and model.config.model == "lstm":
            self.fused = FusedLSTMStep(self.net)
        self.reset()

    def reset(self) -> None:
        self.state = None
        if self.fused is not None:
            self.fused.reset()
        self.window: list[np.ndarray] = []
        self.centre: np.ndarray | None = None
        self.offsets: np.ndarray | None = None  # pelvis marker - centre, last frame all seen
        self.join: np.ndarray | None = None  # per marker: observed - reconstruction, faded since seen

    def prime(self, frame: np.ndarray, steps: int) -> None:
        """Step through ``frame`` held still ``steps`` times before the stream's first frame, so
        that the network starts from the state of a body that stood there rather than from zero
        (a cold state places the markers it has never seen far off: ``ensemble.online``)."""
        for _ in range(steps):
            self.step(frame)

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

    def step(self, frame: np.ndarray) -> np.ndarray:
        frame = np.asarray(frame, dtype=np.float64)
        c = self._centre(frame)
        x = self.model.normaliser.encode((frame - c)[None])
        if self.fused is not None:
            rec = self.fused.step(x[0])[None]
        else:
            rec = self._net_step(x)
        out = self.model.normaliser.decode(rec)[0] + c
        missing = ~np.isfinite(frame).all(axis=1)
        self.reconstruction = out  # the network's own, before the join
        if self.fade is not None:
            if self.join is None:
                self.join = np.zeros_like(out)
            self.join *= self.fade
            self.join[~missing] = frame[~missing] - out[~missing]
            out = out + self.join
        return np.where(missing[:, None], out, frame)

    def _net_step(self, x: np.ndarray) -> np.ndarray:
        """The network's reconstruction of encoded frame x (1, pose) through its batched forward."""
        if self.model.config.model == "lstm":
            y, self.state = self.net(x[None].astype(np.float32), self.state)
            return y[0]
        T = self.model.config.sequence_length
        self.window = (self.window + [x[0]])[-T:]
        win = np.zeros((T, x.shape[1]), np.float32)
        win[T - len(self.window):] = np.stack(self.window)
        return self.net(win[None])[0, -1:]


def causal_centres(model: TrainedModel, positions: np.ndarray) -> np.ndarray:
    """The hip centres OnlineFiller uses, for a whole take (frames, markers, 3) at once.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate)  # tiny, random weights
    >>> centres = causal_centres(model, take.positions)
    >>> centres.shape, bool(np.allclose(centres[0], take.positions[0, :4].mean(axis=0)))
    ((60, 3), True)
    """
    f = OnlineFiller(model)
    return np.stack([f._centre(frame) for frame in positions])
