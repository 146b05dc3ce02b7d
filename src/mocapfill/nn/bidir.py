"""The offline gap network: a bidirectional GRU that sees both sides of a gap and is told which
markers are missing.

The paper's networks see only the past (the LSTM) or a short window (the window net), and are
given zeros for a missing marker without being told it is missing. Over a seconds-long gap of
most markers the frames after the gap say as much as those before it, and "this marker is not
seen" is different from "this marker is at the origin". So this network reads, at every frame,
each marker's coordinates (0 where missing) and a flag per marker (1 where seen), in both time
directions, and writes every marker's coordinates.

It runs at one internal rate (the model's ``rate``, :data:`RATE` for a new one): a take of any rate is resampled to it and the
output back to the take's frames, so one network serves 30, 120 and 175 Hz takes alike (a 5 s
gap is 150 of its frames), and training draws motion speed as an augmentation. The take is
turned so that the body's up axis (from the markers highest and lowest on the body in the
training motion, stored in the model) is +Z; the network reads each frame's markers about the
frame's body centre (:func:`frame_centres`), divided by ``scale_mm``, and the centre's
velocity: the pose, not where in the room it is, which a walk across the room changes by metres
within a window. Windows of ``window`` frames overlap by half and are blended with a
triangular weight. Training: :mod:`mocapfill.nn.bidir_training`.

Recurrent rather than attention over time: trained alike for the same 1000 batches on this
project's CPU machine, a transformer encoder over the window's frames of about this network's
size did worse on the validation subject (10.50 cm against 7.92) and on every subject and case
of the complete marker takes (``benchmarks.gap_net_arch``, ``docs/experiments/gap_net_arch.md``);
at peak learning rates 2e-4 to 2e-3 (``benchmarks.gap_net_lr``) 11.70 to 9.43 cm, still behind;
a ranking at that budget and one seed, not at full size.

The network's torch module, a new model and writing the file are :mod:`mocapfill.nn.bidir_net`
(what training uses); this module reads the file and runs the network without torch, in its
numpy form (:class:`~mocapfill.nn.arrays.BidirNetArrays`).
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from ..fills.parallel import BATCH_BYTES
from ..io.errors import MotionFileError
from .arrays import BidirNetArrays
from .modelfile import read_payload

FORMAT = "mocapfill-bidir"
#: 2: the file stores the rate, window and scale the network was trained with (version 1 files
#: were all written with the defaults below and are read with them).
VERSION = 2
# A new network's settings (each model file stores its own; what runs it reads the model's):
#: its frame rate (Hz): a 5 s gap is 150 frames, a 10 s window holds one with context;
RATE = 30.0
#: frames per window at that rate (8.5 s; windows overlap by half);
WINDOW = 256
#: and the unit of its coordinates (mm): a body and its travel in a window are a few units.
SCALE_MM = 1000.0
#: Windows run through the network at once (memory, not results: each window is its own sequence;
#: the GRU's gate inputs for a batch are 6 x 256 floats a frame per layer: 64 took the 5-minute
#: bench take's worker to a 614 MB peak, 16 to 525 MB, and ran 36 000 frames in 1.7 s, not 2.1).
BATCH_WINDOWS = 16


@dataclass
class BidirModel:
    """A trained gap network: its markers (in order), the indices of the markers highest and
    lowest on the body (the up axis), each marker's mean offset from the body's centroid (the
    frame centres), its architecture, a card of how it was trained, and the frame rate, window
    and coordinate unit it reads. ``net``: the torch module (``nn.bidir_net.BidirNet``: one
    built to train, or trained) or its numpy form (``nn.arrays.BidirNetArrays``: one read from a
    file); both have ``numpy()``, the numpy form the fill runs, and ``state_dict()``.

    Examples
    --------
    >>> import numpy as np, torch
    >>> from mocapfill.nn.bidir_net import new_model
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(["A", "B", "C"], top=[0], bottom=[2], width=8, depth=1, window=16)
    >>> model.labels, model.rate, model.window, model.hop, model.offsets.shape
    (('A', 'B', 'C'), 30.0, 16, 8, (3, 3))
    """

    labels: tuple[str, ...]
    top: tuple[int, ...]
    bottom: tuple[int, ...]
    offsets: np.ndarray  # (markers, 3) mm: each marker's mean place about the body's centroid, upright
    width: int
    depth: int
    net: object  # BidirNet (torch) or BidirNetArrays (numpy)
    card: dict = field(default_factory=dict)
    rate: float = RATE
    window: int = WINDOW
    scale_mm: float = SCALE_MM

    @property
    def hop(self) -> int:
        """Frames between windows' starts: half a window."""
        return self.window // 2


def load_bidir(path: str | os.PathLike[str]) -> BidirModel:
    """The gap network in the file ``path``, its network in numpy form (read without torch), or
    MotionFileError naming the file: missing, damaged or another kind of file.

    Examples
    --------
    >>> import numpy as np, torch
    >>> from mocapfill.nn.bidir_net import new_model, save_bidir
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(["A", "B", "C"], top=[0], bottom=[2], width=8, depth=1, window=16)
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "gapnet.pt")
    >>> save_bidir(model, path)
    >>> loaded = load_bidir(path)
    >>> weights = loaded.net.state_dict()
    >>> loaded.window, all(np.array_equal(weights[k], v.numpy()) for k, v in model.net.state_dict().items())
    (16, True)
    >>> load_bidir(os.path.join(tempfile.mkdtemp(), "none.pt"))
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...none.pt: no such gap network file
    """
    path = Path(path)
    payload = read_payload(path, FORMAT, VERSION, "gap network")
    try:
        labels = payload["labels"]
        if not isinstance(labels, list) or not labels or not all(isinstance(x, str) for x in labels):
            raise ValueError("labels must be a list of marker names")
        top, bottom = list(payload["top"]), list(payload["bottom"])
        if not top or not bottom or not all(isinstance(i, int) and 0 <= i < len(labels) for i in top + bottom):
            raise ValueError("top and bottom must be marker indices")
        offsets = np.asarray(payload["offsets"], np.float64)
        if offsets.shape != (len(labels), 3) or not np.isfinite(offsets).all():
            raise ValueError(f"offsets do not fit {len(labels)} markers")
        width, depth = int(payload["width"]), int(payload["depth"])
        rate, window, scale_mm = ((RATE, WINDOW, SCALE_MM) if payload.get("version") == 1 else
                                  (payload["rate"], payload["window"], payload["scale_mm"]))
        numbers = (rate, window, scale_mm)
        if any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in numbers) or not isinstance(window, int) \
                or not (math.isfinite(rate) and rate > 0 and 2 <= window <= 100_000
                        and math.isfinite(scale_mm) and scale_mm > 0):
            raise ValueError(f"rate {rate}, window {window}, scale {scale_mm}: not a network's settings")
        net = BidirNetArrays(payload["state_dict"], len(labels), width, depth)  # refuses missing, extra or wrong-shaped weights
        card = payload.get("card", {})
        model = BidirModel(tuple(labels), tuple(top), tuple(bottom), offsets, width, depth, net,
                           card if isinstance(card, dict) else {}, float(rate), window, float(scale_mm))
    except Exception as exc:  # noqa: BLE001 - whatever field is damaged, the user's problem is the same
        problem = str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__
        raise MotionFileError(path, f"damaged mocapfill gap network file ({type(exc).__name__}: {problem})") from None
    return model


def up_rotation(positions: np.ndarray, top, bottom) -> np.ndarray:
    """The rotation (3, 3) taking the take's mean bottom-to-top direction (markers ``bottom`` to
    ``top``, where seen) to +Z by the shortest turn; identity where nothing is seen.

    Examples
    --------
    >>> import numpy as np
    >>> pos = np.array([[[0.0, 1000.0, 0.0], [0.0, 0.0, 0.0]]])  # marker 0 above marker 1 along +Y
    >>> turn = up_rotation(pos, top=[0], bottom=[1])
    >>> np.round(turn @ [0.0, 1.0, 0.0], 6).tolist()
    [0.0, 0.0, 1.0]
    >>> up_rotation(np.full((1, 2, 3), np.nan), [0], [1]).tolist() == np.eye(3).tolist()
    True
    """
    with warnings.catch_warnings():  # frames without any of them are passed over
        warnings.simplefilter("ignore", RuntimeWarning)
        v = np.nanmean(np.nanmean(positions[:, list(top)], axis=1) - np.nanmean(positions[:, list(bottom)], axis=1),
                       axis=0)
    n = np.linalg.norm(v)
    if not np.isfinite(n) or n == 0:
        return np.eye(3)
    u = v / n
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(u, z)
    s, c = np.linalg.norm(axis), float(u @ z)
    if s < 1e-9:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def resample(positions: np.ndarray, rate: float, to_rate: float) -> np.ndarray:
    """(frames, markers, 3) at ``rate`` -> (n, markers, 3) at ``to_rate`` by linear interpolation
    between the two nearest frames; a sample is missing (NaN) where either of them is.

    Examples
    --------
    >>> import numpy as np
    >>> pos = np.arange(5.0)[:, None, None] * np.ones((5, 1, 3))  # 5 frames at 120 Hz
    >>> resample(pos, 120.0, 60.0)[:, 0, 0].tolist(), resample(pos, 120.0, 240.0).shape
    ([0.0, 2.0, 4.0], (9, 1, 3))
    """
    n_in = positions.shape[0]
    n_out = max(1, int(math.floor((n_in - 1) * to_rate / rate + 1e-9)) + 1)
    s = np.arange(n_out) * (rate / to_rate)
    i0 = np.minimum(np.floor(s).astype(int), n_in - 1)
    i1 = np.minimum(i0 + 1, n_in - 1)
    frac = (s - i0)[:, None, None]
    a, b = positions[i0], positions[i1]
    out = (1 - frac) * a + frac * b
    exact = frac[:, 0, 0] < 1e-9
    out[exact] = a[exact]  # on a source frame: that frame alone
    return out


def window_starts(n: int, window: int, hop: int) -> list[int]:
    """First frames of the windows of ``window`` frames, ``hop`` apart, that cover ``n`` frames (the last one ends at the last frame).

    Examples
    --------
    >>> window_starts(10, 4, 2), window_starts(11, 4, 2), window_starts(3, 4, 2)
    ([0, 2, 4, 6], [0, 2, 4, 6, 7], [0])
    """
    if n <= window:
        return [0]
    starts = list(range(0, n - window + 1, hop))
    if starts[-1] != n - window:
        starts.append(n - window)
    return starts


def frame_centres(positions: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """(frames, 3) mm: each frame's body centre from its seen markers, each less its mean offset
    from the centroid (so that which markers are seen moves it little); interpolated over frames
    that see none.

    Examples
    --------
    >>> import numpy as np
    >>> pos = np.array([[[0.0, 0, 0], [2.0, 0, 0]], [[np.nan] * 3, [np.nan] * 3], [[4.0, 0, 0], [6.0, 0, 0]]])
    >>> frame_centres(pos, np.zeros((2, 3)))[:, 0].tolist()  # the middle frame sees nothing: interpolated
    [1.0, 3.0, 5.0]
    """
    seen = np.isfinite(positions).all(axis=2)
    n = seen.sum(axis=1)
    centre = np.full((positions.shape[0], 3), np.nan)
    has = n > 0
    rel = np.where(seen[..., None], positions - offsets[None], 0.0)
    centre[has] = rel[has].sum(axis=1) / n[has, None]
    if not has.any():
        return np.zeros((positions.shape[0], 3))
    frames = np.arange(positions.shape[0])
    for axis in range(3):
        centre[~has, axis] = np.interp(frames[~has], frames[has], centre[has, axis])
    return centre


def encode_window(model: BidirModel, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(frames, markers, 3) mm at the model's rate with NaN -> what the network reads:
    (coordinates about each frame's centre, scaled, 0 where missing; seen flags; the centre's
    velocity, scaled per second; the centres (mm)).

    Examples
    --------
    >>> import numpy as np, torch
    >>> from mocapfill.nn.bidir_net import new_model
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(["A", "B", "C"], top=[0], bottom=[2], width=8, depth=1, window=16)
    >>> pos = np.zeros((16, 3, 3)); pos[:, 1] = 500.0; pos[4:8, 2] = np.nan
    >>> coords, seen, velocity, centres = encode_window(model, pos)
    >>> coords.shape, seen[4].tolist(), float(coords[4, 2].sum()), centres.shape
    ((16, 3, 3), [1.0, 1.0, 0.0], 0.0, (16, 3))
    """
    seen = np.isfinite(positions).all(axis=2)
    centres = frame_centres(positions, model.offsets)
    coords = np.where(seen[..., None], (positions - centres[:, None]) / model.scale_mm, 0.0)
    velocity = np.diff(centres, axis=0, prepend=centres[:1]) * model.rate / model.scale_mm  # m/s at 1000 mm
    return coords.astype(np.float32), seen.astype(np.float32), velocity.astype(np.float32), centres


def reconstruct_at_rate(model: BidirModel, positions: np.ndarray) -> np.ndarray:
    """(n, markers, 3) mm at the model's rate, upright, NaN where missing -> the network's
    estimate of every sample, windows overlapping by half and blended by a triangular weight.

    Examples
    --------
    >>> import numpy as np, torch
    >>> from mocapfill.nn.bidir_net import new_model
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(["A", "B", "C"], top=[0], bottom=[2], width=8, depth=1, window=16)
    >>> est = reconstruct_at_rate(model, np.zeros((40, 3, 3)))  # 40 frames: windows of 16, 8 apart
    >>> est.shape, bool(np.isfinite(est).all())
    ((40, 3, 3), True)
    """
    n = positions.shape[0]
    starts = window_starts(n, model.window, model.hop)
    total = np.zeros(positions.shape)
    weight = np.zeros(n)
    width = min(n, model.window)
    ramp = np.minimum(np.arange(1, width + 1), np.arange(width, 0, -1)).astype(np.float64)
    w = ramp if len(starts) > 1 else np.ones(width)
    net = model.net.numpy()
    for first in range(0, len(starts), BATCH_WINDOWS):  # an hour-long take in bounded memory
        chunk = starts[first:first + BATCH_WINDOWS]
        batch = [encode_window(model, positions[s:s + width]) for s in chunk]
        out = net(*(np.stack([b[i] for b in batch]) for i in range(3))).astype(np.float64)
        for k, s in enumerate(chunk):
            total[s:s + width] += w[:, None, None] * (out[k] * model.scale_mm + batch[k][3][:, None])
            weight[s:s + width] += w
    return total / weight[:, None, None]


def reconstruct(model: BidirModel, positions: np.ndarray, rate: float) -> np.ndarray:
    """The network's estimate of every sample of a take: (frames, markers, 3) mm in the model's
    marker order at ``rate``, NaN where missing -> (frames, markers, 3) mm.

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
    >>> est = reconstruct(model, gappy, take.rate)
    >>> est.shape, bool(np.isfinite(est).all())
    ((60, 41, 3), True)
    """
    low = resample(positions, rate, model.rate)  # all the network sees, at its rate
    turn = up_rotation(low, model.top, model.bottom)
    est = reconstruct_at_rate(model, low @ turn.T)
    if len(est) <= 1:
        return np.broadcast_to(est, positions.shape).copy() @ turn
    # back at the take's frames and turned back, ``BATCH_BYTES`` of frames at a time: the spline's
    # values and their turn were two more copies of the take at once (each frame's own numbers)
    n = positions.shape[0]
    t = np.minimum(np.arange(n) / rate * model.rate, len(est) - 1)
    spline = CubicSpline(np.arange(len(est)), est, axis=0)
    out = np.empty(positions.shape)
    step = max(1, BATCH_BYTES // max(1, out[:1].nbytes))
    for a in range(0, n, step):
        out[a:a + step] = spline(t[a:a + step]) @ turn
    return out
