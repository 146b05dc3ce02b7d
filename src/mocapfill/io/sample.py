"""The shipped sample as the examples use it: its first frames as recorded, and the same with
one gap cut in one marker, so that an example shows a fill in a line instead of building the
gap by hand (and every example cuts the same one)."""

from __future__ import annotations

import numpy as np

from ..motion import Motion
from ..samples import sample_path
from . import read_motion


def gappy_sample(frames: int = 60, marker: int = 5, gap: tuple[int, int] = (20, 35)) -> tuple[Motion, Motion]:
    """(the take, the take with ``marker`` missing over frames [``gap``)): the first ``frames``
    of the shipped sample (CMU 85_02, 41 markers, 120 Hz).

    Examples
    --------
    >>> take, gappy = gappy_sample()
    >>> take.n_frames, int(take.missing.sum()), int(gappy.missing.sum())
    (60, 0, 15)
    """
    take = read_motion(sample_path()).frames(0, frames)
    positions = take.positions.copy()
    positions[gap[0]:gap[1], marker] = np.nan
    return take, take.with_positions(positions)
