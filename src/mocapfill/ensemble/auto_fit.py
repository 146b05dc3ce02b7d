"""Driving the blend's fit: the complete takes checked (:func:`incomplete`), gaps simulated in
each, the default fill's first stage run on every simulated take, and the model fitted on what
it gets wrong (:func:`fit_auto_blend`, what ``AutoFill.fit_blend`` and ``mocapfill fit-blend``
run).

Its own module: the fit itself is :func:`mocapfill.ensemble.blend_fit.fit_blend`; this is the
loop over takes that feeds it, apart from the fill (:mod:`mocapfill.ensemble.auto`).
"""

from __future__ import annotations

from typing import Sequence

from ..corruption import LONG_GAP_MARGIN_S, apply_mask, long_gap_frames, training_masks
from ..fills.parallel import progress_disabled
from ..motion import Motion
from .blend_fit import fit_blend, training_gaps
from .blend_model import BlendModel

#: The most of a take's marker samples that may be missing for it to count as complete (fit_blend).
MAX_MISSING = 0.05


def incomplete(take: Motion) -> str | None:
    """Why ``take`` cannot serve to fit the blend (no markers, a marker never seen, too much
    missing), or None.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path())
    >>> incomplete(take) is None
    True
    >>> incomplete(take.frames(0, 20))  # doctest: +ELLIPSIS
    "has 20 frames, too short to simulate the fit's gaps in ..."
    """
    markers = take.missing[:, take.fillable]
    if markers.size == 0:
        return "has no marker samples"
    if take.n_frames < long_gap_frames(take.rate):  # and its few random gaps are filled from one side or none
        return (f"has {take.n_frames} frames, too short to simulate the fit's gaps in (at least "
                f"{long_gap_frames(take.rate)} at {take.rate:g} Hz: {LONG_GAP_MARGIN_S:g} s each side of a long gap)")
    if markers.all(axis=0).any():
        return "has a marker that is never observed"
    if markers.mean() > MAX_MISSING:
        return f"has {100 * markers.mean():.0f} % of its marker samples missing (at most {100 * MAX_MISSING:.0f} %)"
    return None


def fit_auto_blend(auto, motions: Sequence[Motion], groups: Sequence | None = None,
                   seen_by_network: Sequence[bool] = ()) -> BlendModel:
    """The blend of ``auto`` (an ``AutoFill``) fitted on complete takes: see
    ``AutoFill.fit_blend``, which returns a fill that uses it.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import Motion
    >>> fit_auto_blend(None, [Motion(np.zeros((10, 2, 3)), ("a", "b"), rate=100)])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: fit_blend: take 0 has 10 frames, too short to simulate the fit's gaps in ...
    """
    for i, take in enumerate(motions):
        problem = incomplete(take)
        if problem:
            raise ValueError(f"fit_blend: take {i} {problem}; the blend is fitted on complete takes")
    data, data_groups, excluded = [], [], set()
    groups = list(range(len(motions))) if groups is None else list(groups)
    if len(groups) != len(motions):
        raise ValueError("fit_blend: one group label per take")
    seen = list(seen_by_network) + [False] * (len(motions) - len(seen_by_network))
    from tqdm import tqdm

    jobs = [(i, pattern, mask) for i, take in enumerate(motions) for pattern, mask in training_masks(take)]
    for i, _, mask in tqdm(jobs, desc="fitting the blend", unit="take", disable=progress_disabled()):
        take = motions[i]
        corrupted = take.with_positions(apply_mask(take.positions, mask))
        if seen[i]:
            excluded.add(len(data))
        data.append(training_gaps(auto.estimate(corrupted), take, mask))
        data_groups.append(groups[i])
    return fit_blend(data, data_groups, excluded={"lstm": excluded},
                     card={"takes": len(motions), "simulated_takes": len(data)})
