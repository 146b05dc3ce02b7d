"""Augmentation of marker takes for training: rotation about the vertical, left-right
mirroring with the labels swapped, small changes of scale, per-marker jitter.

Pure functions of a take and a ``numpy.random.Generator``; ``vertical`` is the up axis of the
marker world (2: Z, as in the CMU and HDM05 C3D files).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..motion import Motion
from ..skeleton import axis_rotation


@dataclass(frozen=True)
class Augmentation:
    """How :func:`augment` changes a take; every field has a default, so ``Augmentation()`` is the usual one.

    Examples
    --------
    >>> how = Augmentation(copies=3, mirror=0.0)
    >>> how.rotate, how.scale, how.jitter_mm, how.copies
    (True, 0.05, 5.0, 3)
    """
    rotate: bool = True  # a uniform random heading
    mirror: float = 0.5  # probability of a mirrored copy
    scale: float = 0.05  # body size drawn from U(1 - scale, 1 + scale)
    jitter_mm: float = 5.0  # per-marker placement offset, N(0, jitter) per axis, fixed over the take
    copies: int = 1  # augmented copies of each take
    vertical: int = 2


def mirrored_label(label: str) -> str:
    """LFHD <-> RFHD (a subject prefix ``Name:`` is kept); labels without a side stay.

    Examples
    --------
    >>> mirrored_label("LFHD"), mirrored_label("Sub:RKNE"), mirrored_label("CLAV")
    ('RFHD', 'Sub:LKNE', 'CLAV')
    """
    prefix, _, name = label.rpartition(":")
    if len(name) > 1 and name[0] in "LR" and name[1].isupper():
        name = ("R" if name[0] == "L" else "L") + name[1:]
    return f"{prefix}:{name}" if prefix else name


def mirror(motion: Motion, lateral: int = 0) -> Motion:
    """Reflect across the plane normal to ``lateral`` and swap left and right labels, so the
    result is a body (of the other handedness) with the same marker set in the same order.

    Examples
    --------
    >>> import numpy as np
    >>> take = Motion(np.array([[[100.0, 0, 0], [-100.0, 0, 0], [10.0, 0, 50.0]]]), ("LSHO", "RSHO", "CLAV"), 100.0)
    >>> flipped = mirror(take)
    >>> flipped.labels, flipped.positions[0].tolist()
    (('LSHO', 'RSHO', 'CLAV'), [[100.0, 0.0, 0.0], [-100.0, 0.0, 0.0], [-10.0, 0.0, 50.0]])
    >>> mirror(take, lateral=2).positions[0, 2].tolist()
    [10.0, 0.0, -50.0]
    """
    pos = motion.positions.copy()
    pos[..., lateral] *= -1
    swapped = [mirrored_label(lab) for lab in motion.labels]
    index = {lab: i for i, lab in enumerate(swapped)}
    order = [index.get(lab, i) for i, lab in enumerate(motion.labels)]
    return Motion(pos[:, order], motion.labels, motion.rate, motion.units, motion.kinds, motion.first_frame,
                  info=dict(motion.info))


def augment(motion: Motion, rng: np.random.Generator, how: Augmentation = Augmentation()) -> Motion:
    """One augmented copy of ``motion`` (in mm): turned, scaled, jittered and perhaps mirrored as ``how`` says.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> out = augment(take, np.random.default_rng(0))
    >>> out.units, out.labels == take.labels, out.positions.shape
    ('mm', True, (60, 41, 3))
    >>> still = augment(take, np.random.default_rng(0), Augmentation(rotate=False, mirror=0.0, scale=0.0, jitter_mm=0.0))
    >>> bool(np.allclose(still.positions, take.in_units("mm").positions, equal_nan=True))
    True
    """
    pos = motion.in_units("mm").positions
    centre = np.nanmean(pos, axis=(0, 1))
    centre[how.vertical] = 0.0  # scale about the floor, so feet stay on it
    pos = pos - centre
    if how.rotate:
        axis = "XYZ"[how.vertical]
        pos = pos @ axis_rotation(axis, rng.uniform(0, 360)).T
    if how.scale > 0:
        pos = pos * rng.uniform(1 - how.scale, 1 + how.scale)
    if how.jitter_mm > 0:
        pos = pos + rng.normal(0, how.jitter_mm, size=(1, motion.n_points, 3))
    out = Motion(pos + centre, motion.labels, motion.rate, "mm", motion.kinds, motion.first_frame,
                 info=dict(motion.info))
    if how.mirror > 0 and rng.random() < how.mirror:
        out = mirror(out, lateral=(how.vertical + 1) % 3)
    return out


def augmented_copies(takes: list[Motion], how: Augmentation, seed: int = 0) -> list[Motion]:
    """``how.copies`` augmented copies of each take, in order, from one generator seeded with ``seed``.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> copies = augmented_copies([take], Augmentation(copies=2), seed=1)
    >>> len(copies), copies[0].n_frames
    (2, 60)
    """
    rng = np.random.default_rng(seed)
    return [augment(t, rng, how) for t in takes for _ in range(how.copies)]
