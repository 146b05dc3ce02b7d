"""What the shipped blends were fitted on, recomputable: each fitted model's card stores the
features its fit saw on the shipped sample with fixed gaps, so that a test (tests/test_shipped.py)
can tell when a member, a probe or a feature has changed since (and the model must be refitted:
``python -m benchmarks.blend_cv --write``, ``python -m benchmarks.online_blend --write``, which
store these same fingerprints)."""

from __future__ import annotations

import numpy as np

from ..corruption import apply_mask
from ..ensemble.auto import AutoFill
from ..ensemble.online_fit import online_samples
from ..io import read_motion
from ..samples import sample_path
from .cases import case_mask


def _fixed_gaps(take):
    """The shipped sample with the fingerprints' fixed gaps (r10 and l3, seed 0) removed."""
    mask = case_mask(take, "r10", 0) | case_mask(take, "l3", 0)
    return mask, take.with_positions(apply_mask(take.positions, mask))


def _rounded(row) -> list:
    return [None if not np.isfinite(v) else round(float(v), 6) for v in row]


def blend_fingerprint() -> dict[str, list]:
    """The default fill's first stage (``AutoFill.estimate``, one job): each member's features
    on the shipped sample with fixed gaps, to 6 decimals, NaN as None.

    Examples
    --------
    It runs the default fill over the shipped sample (seconds):

    >>> from mocapfill.ensemble.blend_model import FEATURES
    >>> features = blend_fingerprint()
    >>> "spline" in features, len(features["spline"][0]) == len(FEATURES)
    (True, True)
    """
    _, gappy = _fixed_gaps(read_motion(sample_path()))
    estimates = AutoFill(jobs=1).estimate(gappy)
    return {m: [_rounded(row) for row in f] for m, f in estimates.features.items()}


def online_blend_fingerprint() -> list:
    """The online default's stream (``ensemble.online_fit.online_samples``): the features of the first
    100 removed samples of the shipped sample with fixed gaps, to 6 decimals, NaN as None.

    Examples
    --------
    It streams the shipped sample through the online default (seconds):

    >>> from mocapfill.ensemble.online_model import FEATURES
    >>> rows = online_blend_fingerprint()
    >>> len(rows), len(rows[0]) == len(FEATURES)
    (100, True)
    """
    take = read_motion(sample_path())
    mask, _ = _fixed_gaps(take)
    return [_rounded(row) for row in online_samples(take, mask).features[:100]]
