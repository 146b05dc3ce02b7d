"""Fitting the online default's weights: the removed samples of complete takes streamed through
the members (:func:`online_samples`) and the least-squares fit of each set of members' weights
on the blend's error over them (:func:`fit_online_blend`; stacking, Breiman 1996).

Its own module: only ``benchmarks.online_blend`` fits; a fill reads the fitted weights
(:mod:`mocapfill.ensemble.online_model`).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Mapping, Sequence

import numpy as np

from ..motion import Motion
from .online import OnlineBlend
from .online_model import FEATURES, MEMBERS, SHAPE, OnlineBlendModel, blend_estimates, design, for_members, kind_index, member_set


@dataclass(frozen=True)
class OnlineSamples:
    """What fitting the online blend needs of one corrupted take, over its removed samples: their
    (samples, FEATURES) and each member's errors (samples, 3) mm (NaN where it had no estimate),
    as vectors, so that a blend's error, the weighted sum, can be scored.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.ensemble.online_model import FEATURES
    >>> d = OnlineSamples(np.zeros((1, len(FEATURES))), {"causal": np.array([[3.0, 0, 0]]), "pca": np.array([[-1.0, 0, 0]])})
    >>> blended_errors(OnlineBlendModel({}), d).tolist()    # no weights fitted: the causal member's error
    [[3.0, 0.0, 0.0]]
    """

    features: np.ndarray
    errors: Mapping[str, np.ndarray]


def online_samples(truth: Motion, mask: np.ndarray, network="shipped") -> OnlineSamples:
    """Stream ``truth`` with ``mask``'s samples removed through :class:`OnlineBlend` (its fillable
    points, mm) and keep, for every removed sample, its features and each member's error.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> mask = np.zeros(take.missing.shape, bool)
    >>> mask[40:50, 3] = True                              # a twelfth of a second of marker 3
    >>> d = online_samples(take, mask, network=None)
    >>> d.features.shape, sorted(d.errors)
    ((10, 8), ['causal', 'pca'])
    """
    points = np.flatnonzero(truth.fillable)
    true_mm = truth.positions[:, points] * truth.scale_to_mm()
    removed = mask[:, points]
    gappy = np.where(removed[..., None], np.nan, true_mm)
    stream = OnlineBlend(tuple(truth.labels[i] for i in points), truth.rate, network, OnlineBlendModel({}))
    feats: list[np.ndarray] = []
    errors: dict[str, list] = {m: [] for m in stream.members}
    for t, frame in enumerate(gappy):
        missing, values, features = stream.estimates(frame)
        keep = removed[t, missing]
        if keep.any():
            feats.append(features[keep])
            for m in stream.members:
                errors[m].append(values[m][keep] - true_mm[t, missing[keep]])
    return OnlineSamples(np.concatenate(feats) if feats else np.zeros((0, len(FEATURES))),
                         {m: np.concatenate(v) if v else np.zeros((0, 3)) for m, v in errors.items()})


def blended_errors(model: OnlineBlendModel, d: OnlineSamples) -> np.ndarray:
    """The blend's error (samples, 3) mm on ``d``'s samples (NaN where no member had an estimate).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.ensemble.online_model import FEATURES
    >>> d = OnlineSamples(np.zeros((1, len(FEATURES))), {"causal": np.array([[3.0, 0, 0]])})
    >>> blended_errors(OnlineBlendModel({}), d).tolist()
    [[3.0, 0.0, 0.0]]
    """
    truth = {m: e for m, e in d.errors.items()}  # errors are estimates less a truth of 0
    return blend_estimates(model, truth, d.features)[0]


#: The sets of members a blend has weights for: the causal one and one or more others.
MEMBER_SETS = tuple(member_set(("causal",) + others)
                    for k in range(1, len(MEMBERS)) for others in combinations(MEMBERS[1:], k))


def fit_online_blend(data: Sequence[OnlineSamples], card: Mapping | None = None) -> OnlineBlendModel:
    """Each set of members' weights (:data:`MEMBER_SETS`) fitted by least squares on the blend's
    error over the samples of ``data`` (:func:`online_samples` of complete takes) that all its
    members estimated, kind by kind: the error is e_causal + Σ_m w_m (e_m - e_causal) per
    coordinate, linear in the coefficients of w_m = design(features) @ θ_m, the features of
    members outside the set blanked (:func:`for_members`) as they are where the set is used. A set with fewer
    than ten samples per coefficient is left out (its samples go to the causal member);
    ValueError when every set is.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.ensemble.online_model import FEATURES
    >>> d = OnlineSamples(np.zeros((1, len(FEATURES))), {"causal": np.zeros((1, 3)), "pca": np.ones((1, 3))})
    >>> fit_online_blend([d])                              # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: fit_online_blend: too few samples that the causal member and another estimated; ...
    """
    width = SHAPE[1]
    coefficients, counts = {}, {}
    for key in MEMBER_SETS:
        others = key.split("+")[1:]
        q = len(others)
        gram = np.zeros((SHAPE[0], q * width, q * width))
        rhs = np.zeros((SHAPE[0], q * width))
        n = 0
        for d in data:
            if not all(m in d.errors for m in others):
                continue
            ok = np.isfinite(d.errors["causal"]).all(axis=1)
            for m in others:
                ok &= np.isfinite(d.errors[m]).all(axis=1)
            x, kinds = design(for_members(["causal", *others], d.features[ok])), kind_index(d.features[ok])
            base = d.errors["causal"][ok]
            for k in range(3):  # Σ (base + Σ_m (x θ_m) delta_m)² over the coordinates, per kind
                a = np.concatenate([x * (d.errors[m][ok, k:k + 1] - base[:, k:k + 1]) for m in others], axis=1)
                np.add.at(gram, kinds, a[:, :, None] * a[:, None, :])
                np.add.at(rhs, kinds, -a * base[:, k:k + 1])
            n += int(ok.sum())
        if n < 10 * q * width:
            continue
        theta = np.zeros((SHAPE[0], q * width))
        for j in range(SHAPE[0]):
            scale = np.trace(gram[j])
            if scale > 0:  # a vanishing ridge: a kind whose measures never vary is still solvable
                theta[j] = np.linalg.solve(gram[j] + 1e-6 * scale * np.eye(q * width), rhs[j])
        coefficients[key] = theta.reshape(SHAPE[0], q, width).transpose(1, 0, 2).copy()
        counts[key] = n
    if not coefficients:
        raise ValueError("fit_online_blend: too few samples that the causal member and another estimated; "
                         "give complete takes")
    return OnlineBlendModel(coefficients, {**dict(card or {}), "samples": counts})
