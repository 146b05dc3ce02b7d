"""Named gap patterns for comparing fills on complete takes.

``r10``, ``r20``, ``r30``: random gaps of N(10, 5) frames covering 10, 20 or 30 % of the
marker samples (Section 6.1 of the paper). ``l3``, ``l30``: one gap in mid-take on 3 or 30
randomly chosen markers, 5 s long, or the take's length less 1 s where the take is shorter
than 6 s (so that each side keeps 0.5 s observed).
"""

from __future__ import annotations

import numpy as np

from ..motion import Motion
from ..corruption import long_gap, random_gaps

CASES = ("r10", "r20", "r30", "l3", "l30")


def case_mask(truth: Motion, case: str, seed: int) -> np.ndarray:
    """(frames, points) samples to remove; only observed samples of marker points.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> r10 = case_mask(take, "r10", seed=0)
    >>> r10.shape, round(float(r10.mean()), 2)
    ((60, 41), 0.1)
    >>> int(case_mask(read_motion(sample_path()), "l3", seed=0).any(axis=0).sum())  # one gap on 3 markers
    3
    >>> case_mask(take, "x1", 0)
    Traceback (most recent call last):
    ...
    ValueError: unknown case 'x1'; choose from r10, r20, r30, l3, l30
    """
    rng = np.random.default_rng(seed)
    eligible = ~truth.missing & truth.fillable[None, :]
    if case.startswith("r"):
        return random_gaps(truth.n_frames, truth.n_points, int(case[1:]) / 100, rng, eligible=eligible)
    if case.startswith("l"):
        n_markers = int(case[1:])
        markers = np.flatnonzero(truth.fillable)
        if n_markers > markers.size:
            raise ValueError(f"{case}: take has only {markers.size} markers")
        chosen = rng.choice(markers, size=n_markers, replace=False)
        length = min(int(round(5 * truth.rate)), truth.n_frames - int(round(truth.rate)))
        start = (truth.n_frames - length) // 2
        return long_gap(truth.n_frames, truth.n_points, chosen, start, length) & eligible
    raise ValueError(f"unknown case {case!r}; choose from {', '.join(CASES)}")
