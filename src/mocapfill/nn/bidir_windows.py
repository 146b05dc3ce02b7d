"""The gap network's training data: the rendered takes (upright, mm, the subjects held out and
the validation subject's apart), the windows drawn from them (resampled at a random speed,
augmented) and the masks cut into each window, and the fixed validation windows.

What the network learns from stands apart from how it learns (:mod:`mocapfill.nn.bidir_training`:
the batches, the loss, the optimiser's step, the training run, fine-tuning on a take and the
command line): the full run, fine-tuning and the architecture comparison
(``benchmarks/gap_net_arch.py``) all draw their windows here.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from ..corruption import random_gaps
from ..motion import Motion
from ..synth.augment import Augmentation, augment
from ..synth.corpus import render_corpus
from .bidir import RATE, WINDOW, BidirModel, resample, up_rotation


#: Subjects never trained on: 02 is scored as a held-out subject (its 02_01 is a marker take).
HELD_OUT = ("02",)
VALIDATION = ("14",)
AUGMENT = Augmentation(copies=1)
#: A take fine-tuned on is learnt as it is: its heading, side and size are the ones to fill.
AS_IT_IS = Augmentation(rotate=False, mirror=0.0, scale=0.0, jitter_mm=0.0)
SPEED = (0.8, 1.25)


def subject_of(name: str) -> str:
    """'amc:02_01' -> '02'.

    Examples
    --------
    >>> subject_of("amc:02_01"), subject_of("daz:85_02")
    ('02', '85')
    """
    return name.split(":")[-1].split("_")[0]


def mask_window(n: int, k: int, rng: np.random.Generator, near: np.ndarray, rate: float = RATE) -> np.ndarray:
    """(n, k) bool: the missing samples of one training window at ``rate`` (``near``: each
    marker's others by mean distance, nearest first).

    Examples
    --------
    >>> import numpy as np
    >>> near = np.argsort(np.abs(np.arange(6)[:, None] - np.arange(6)[None]), axis=1)
    >>> mask = mask_window(150, 6, np.random.default_rng(0), near)
    >>> mask.shape, mask.dtype, bool(mask.any())
    ((150, 6), dtype('bool'), True)
    """
    kind = rng.choice(3, p=[0.3, 0.4, 0.3])
    if kind == 0:
        return random_gaps(n, k, float(rng.uniform(0.05, 0.4)), rng, 2.5, 1.25)
    mask = random_gaps(n, k, float(rng.uniform(0.0, 0.15)), rng, 2.5, 1.25) if kind == 2 else np.zeros((n, k), bool)
    for _ in range(1 if kind == 1 else int(rng.integers(1, 5))):
        count = int(rng.integers(1, k - 2)) if kind == 1 else int(rng.integers(1, 11))
        markers = near[int(rng.integers(k))][:count] if rng.random() < 0.5 else rng.choice(k, count, replace=False)
        length = int(min(rng.uniform(1.0 if kind == 1 else 0.5, 5.0) * rate, 0.8 * n))
        start = int(rng.integers(0, max(1, n - length + 1)))
        mask[start:start + length, markers] = True
    return mask


class Windows:
    """Draws training windows from the rendered takes (upright, mm, the model's marker order).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> windows = Windows([take.frames(0, 60)], AS_IT_IS, rate=30.0, window=16)
    >>> window, mask = windows.draw(np.random.default_rng(0))
    >>> window.shape[1:], mask.shape == window.shape[:2]
    ((41, 3), True)
    """

    def __init__(self, takes: list[Motion], how: Augmentation = AUGMENT, rate: float = RATE,
                 window: int = WINDOW) -> None:
        self.takes, self.how, self.rate, self.window = takes, how, rate, window
        self.lengths = np.array([t.n_frames for t in takes], np.float64)
        pos = np.concatenate([t.positions[::10] for t in takes])
        d = np.nanmean(np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1), axis=0)
        self.near = np.argsort(np.nan_to_num(d, nan=np.inf), axis=1)

    def draw(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(complete window (n, k, 3) mm, its mask (n, k))."""
        take = self.takes[int(rng.choice(len(self.takes), p=self.lengths / self.lengths.sum()))]
        speed = float(np.exp(rng.uniform(np.log(SPEED[0]), np.log(SPEED[1]))))
        step = take.rate * speed / self.rate  # source frames per window frame
        span = int(np.ceil((self.window - 1) * step)) + 2
        start = int(rng.integers(0, take.n_frames - span + 1)) if take.n_frames > span else 0
        piece = take.frames(start, min(take.n_frames, start + span))
        piece = augment(piece, rng, self.how)
        window = resample(piece.positions, take.rate, self.rate / speed)[:self.window]
        return window, mask_window(len(window), window.shape[1], rng, self.near, self.rate)


def upright(take: Motion, top, bottom) -> Motion:
    """A copy of ``take`` turned so that its ``bottom`` to ``top`` markers point up (+Z): :func:`~mocapfill.nn.bidir.up_rotation`.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.motion import Motion
    >>> take = Motion(np.array([[[0.0, 1000.0, 0.0], [0.0, 0.0, 0.0]]]), ("HEAD", "TOE"), 100.0)
    >>> np.round(upright(take, top=[0], bottom=[1]).positions[0, 0], 6).tolist()
    [0.0, 0.0, 1000.0]
    """
    turn = up_rotation(take.positions, top, bottom)
    return Motion(take.positions @ turn.T, take.labels, take.rate, take.units, take.kinds, take.first_frame)


@lru_cache(maxsize=2)  # rendering every motion takes seconds; a process trains on one folder
def rendered_takes(data: Path) -> tuple[list[Motion], list[Motion], tuple[str, ...], list[int], list[int], np.ndarray]:
    """(training takes, validation takes, labels, top, bottom, offsets), upright, in mm.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> rendered_takes(Path(tempfile.mkdtemp()))  # a folder without skeletal motion has nothing to train on
    Traceback (most recent call last):
    ...
    IndexError: list index out of range
    """
    rendered = [(name, m) for name, m in render_corpus(data) if subject_of(name) not in HELD_OUT]
    labels = rendered[0][1].labels
    if any(m.labels != labels for _, m in rendered):
        raise ValueError("the rendered takes do not share one marker set")
    ref = np.concatenate([m.positions for _, m in rendered])
    height = ref[..., 2].mean(axis=0)  # the rendered motion is Z-up
    order = np.argsort(height)
    bottom, top = [int(i) for i in order[:4]], [int(i) for i in order[-4:]]
    train, val = [], []
    for name, motion in rendered:
        (val if subject_of(name) in VALIDATION else train).append(upright(motion.in_units("mm"), top, bottom))
    pos = np.concatenate([t.positions for t in train])
    offsets = (pos - pos.mean(axis=1, keepdims=True)).mean(axis=0)
    offsets[:, :2] = 0.0  # the height alone: the heading is drawn at random, so only it is a body's own
    return train, val, labels, top, bottom, offsets


def validation_set(val: list[Motion], model: BidirModel, count: int = 64, seed: int = 1234):
    """``count`` windows of the validation takes with their masks, drawn from ``seed``: the same every epoch and every run.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.bidir_net import new_model
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(take.names, top=[23, 24], bottom=[8, 15], width=8, depth=1)  # tiny, untrained
    >>> val = validation_set([take], model, count=3)
    >>> len(val), val[0][1].shape == val[0][0].shape[:2]
    (3, True)
    >>> bool((validation_set([take], model, count=3)[0][1] == val[0][1]).all())
    True
    """
    windows = Windows(val, AUGMENT, model.rate, model.window)
    rng = np.random.default_rng(seed)
    return [windows.draw(rng) for _ in range(count)]
