"""The training takes, held in memory or streamed from their files.

A corpus of hours does not fit in memory many times over (the trainer's float32 copy of a take
is 0.5 kB a frame for 41 markers, and a process per GPU holds one each): takes beyond
``memory_frames`` are read once to learn what the model needs (markers, rate, the normaliser's
sums, each take's length) and then again each epoch, a chunk of them at a time, in an order
drawn for the epoch. A corpus that fits is read once and kept, as before.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np

from ..motion import Motion
from .preprocessing import NormaliserSums, centred_positions

#: frames of training takes kept in memory at once (about 250 MB per process for 41 markers)
MEMORY_FRAMES = 500_000

Take = Motion | str | os.PathLike


@dataclass
class Encoded:
    """A take as the trainer reads it: normalised coordinates (frames, points * 3), 0 where
    missing, and which markers are observed (frames, points).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.nn.markers import match_markers
    >>> corpus = Corpus([take], lambda m: match_markers(m, take.names), read=None)
    >>> encoded = next(corpus.chunks(np.random.default_rng(0)))[0]
    >>> encoded.x.shape, encoded.ok.shape, encoded.x.dtype
    ((60, 123), (60, 41), dtype('float32'))
    """

    x: np.ndarray
    ok: np.ndarray


class Corpus:
    """Training takes (loaded ``Motion`` objects or files), each read through ``read``.

    ``labels`` come from the first take unless given; ``match``: point indices of the labels in
    a take (raising for a take without them); the rates must agree.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.nn.markers import match_markers
    >>> corpus = Corpus([take, take.frames(0, 30)], lambda m: match_markers(m, take.names), read=None)
    >>> corpus.frames, corpus.rate, corpus.in_memory, len(next(corpus.chunks(np.random.default_rng(0))))
    (90, 120.0, True, 2)
    >>> Corpus([], lambda m: [], read=None)
    Traceback (most recent call last):
    ...
    ValueError: training needs at least one training take
    """

    def __init__(self, takes: Sequence[Take], match: Callable[[Motion], list[int]],
                 read: Callable[[Path], Motion], memory_frames: int = MEMORY_FRAMES) -> None:
        if not takes:
            raise ValueError("training needs at least one training take")
        self.takes = list(takes)
        self._match, self._read = match, read
        self.memory_frames = int(memory_frames)
        self.lengths: list[int] = []
        self.names: list[str] = []
        self.rate: float | None = None
        kept: list[np.ndarray] = []
        sums = NormaliserSums()
        for i in range(len(self.takes)):
            motion = self._motion(i)
            if self.rate is None:
                self.rate = motion.rate
            if abs(motion.rate - self.rate) > 1e-6:
                raise ValueError(f"all takes must share one frame rate ({self.rate:g} Hz); one is {motion.rate:g} Hz")
            pos = centred_positions(motion, match(motion))[0]
            sums.add(pos)
            self.lengths.append(len(pos))
            self.names.append(motion.info.get("path", motion.info.get("format", "?")))
            if sum(self.lengths) <= self.memory_frames:
                kept.append(pos.astype(np.float32))
        self.normaliser = sums.normaliser()
        self.in_memory = sum(self.lengths) <= self.memory_frames
        self._kept = [self._encode(p) for p in kept] if self.in_memory else None

    @property
    def frames(self) -> int:
        return int(sum(self.lengths))

    def _motion(self, i: int) -> Motion:
        t = self.takes[i]
        return t if isinstance(t, Motion) else self._read(Path(t))

    def _encode(self, centred: np.ndarray) -> Encoded:
        return Encoded(self.normaliser.encode(centred), ~np.isnan(centred).any(axis=2))

    def chunks(self, rng: np.random.Generator) -> Iterator[list[Encoded]]:
        """The epoch's takes, a chunk of at most ``memory_frames`` frames (or one take) at a
        time, in an order drawn from ``rng``; the whole corpus as one chunk where it fits."""
        if self._kept is not None:
            yield self._kept
            return
        chunk: list[int] = []
        for i in rng.permutation(len(self.takes)).tolist():
            if chunk and sum(self.lengths[j] for j in chunk) + self.lengths[i] > self.memory_frames:
                yield [self._load(j) for j in chunk]
                chunk = []
            chunk.append(i)
        if chunk:
            yield [self._load(j) for j in chunk]

    def _load(self, i: int) -> Encoded:
        motion = self._motion(i)
        return self._encode(centred_positions(motion, self._match(motion))[0])
