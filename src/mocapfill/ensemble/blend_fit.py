"""Fitting the blend: the gaps simulated in complete takes, scored against the truth
(:class:`TrainingGaps`, :func:`training_gaps`), and the ridge regression of each member's log
RMSE on them (:func:`fit_blend`).

One coefficient vector per member is drawn towards one shared by all members (so that a member
with few training gaps, the network, borrows the others' trends). The ridge strength and the
blend's sharpness β are chosen by leave-one-group-out cross-validation over the groups the
caller gives (subjects, or takes). Its own module: only ``mocapfill fit-blend`` and the
benchmarks fit; a fill reads the fitted model (:mod:`mocapfill.ensemble.blend_model`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..gaps import run_sums
from ..motion import Motion
from .blend_model import LOG_FLOOR_CM, BlendModel, blend_weights, design
from .estimates import Estimates, gap_samples


@dataclass(frozen=True)
class TrainingGaps:
    """What fitting needs of one corrupted take's gaps, whose truth is known: per member its
    features, and the Gram matrix of the members' errors per gap (Σ over the gap's samples of
    eᵢ·eⱼ, cm²; a blend's squared error is wᵀGw), with which members had an estimate.

    Examples
    --------
    >>> import numpy as np
    >>> gram = np.array([[[12.0, 0.0], [0.0, 48.0]]])      # one gap of 4 samples, two members (cm²)
    >>> d = TrainingGaps(("a", "b"), np.zeros((2, 1, 10)), np.ones((2, 1), bool), gram, np.array([4]))
    >>> np.exp(d.log_rmse).round(6).tolist()             # RMSE per coordinate: √(12 / (3·4)) = 1 cm
    [[1.0], [2.0]]
    """

    members: tuple[str, ...]
    features: np.ndarray  # (members, gaps, FEATURES)
    available: np.ndarray  # (members, gaps) bool
    gram: np.ndarray  # (gaps, members, members)
    lengths: np.ndarray  # (gaps,) samples

    @property
    def log_rmse(self) -> np.ndarray:
        """(members, gaps) log RMSE per coordinate (cm), NaN where not available."""
        diag = np.einsum("gmm->mg", self.gram)
        rmse = np.sqrt(np.maximum(diag, 0.0) / (3.0 * self.lengths))
        return np.where(self.available, np.log(np.maximum(rmse, LOG_FLOOR_CM)), np.nan)

    def save(self, path: Path) -> None:
        np.savez_compressed(path, members=np.array(self.members), features=self.features,
                            available=self.available, gram=self.gram, lengths=self.lengths)

    @classmethod
    def load(cls, path: Path) -> "TrainingGaps":
        d = np.load(path)
        return cls(tuple(str(m) for m in d["members"]), d["features"], d["available"], d["gram"], d["lengths"])


def training_gaps(estimates: Estimates, truth: Motion, mask: np.ndarray | None = None) -> TrainingGaps:
    """The gaps of ``estimates`` (of ``truth`` corrupted) that overlap ``mask`` (None: all),
    with every member's errors against ``truth``.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import Motion
    >>> from mocapfill.ensemble.estimates import Estimates, GapTable
    >>> truth = Motion(np.zeros((5, 2, 3)), ("a", "b"), rate=100, units="mm")
    >>> gaps = GapTable(np.array([1]), np.array([1]), np.array([3]), np.zeros((1, 4), int), np.zeros(1), np.ones(1))
    >>> est = Estimates(truth, {"x": np.full((2, 3), 10.0)}, gaps, {"x": np.zeros((1, 10))})  # 1 cm off
    >>> d = training_gaps(est, truth)
    >>> d.gram.tolist(), np.exp(d.log_rmse).round(6).tolist()
    ([[[6.0]]], [[1.0]])
    """
    gaps = estimates.gaps
    keep = np.ones(len(gaps), bool) if mask is None else run_sums(mask, gaps.points, gaps.starts, gaps.stops) > 0
    points, starts, stops = gaps.points[keep], gaps.starts[keep], gaps.stops[keep]
    members = estimates.members
    truth_mm = truth.positions * truth.scale_to_mm()
    pt, fr, offsets = gap_samples((truth.n_frames, truth.n_points), points, starts, stops)
    kept = np.repeat(keep, gaps.stops - gaps.starts)  # the kept gaps' samples, in the estimates' order
    errors = np.stack([(estimates.values[m][kept] - truth_mm[fr, pt]) / 10.0 for m in members])  # (M, S, 3)
    finite = np.isfinite(errors).all(axis=2)
    lengths = (stops - starts).astype(np.int64)
    n_bad = np.add.reduceat((~finite).astype(np.int64), offsets, axis=1) if offsets.size else \
        np.zeros((len(members), 0), int)
    available = n_bad == 0
    e = np.where(finite[..., None], errors, 0.0)
    gram = np.zeros((len(lengths), len(members), len(members)))
    if offsets.size:
        for i in range(len(members)):
            for j in range(i, len(members)):
                g = np.add.reduceat((e[i] * e[j]).sum(axis=1), offsets)
                gram[:, i, j] = gram[:, j, i] = g
    features = np.stack([estimates.features[m][keep] for m in members])
    return TrainingGaps(members, features, available, gram, lengths)


def _ridge(x: np.ndarray, y: np.ndarray, w: np.ndarray, member: np.ndarray, n_members: int, strength: float
           ) -> np.ndarray:
    """(members, columns) coefficients: shared + per member, the per-member part penalised by
    ``strength`` (times the weighted row count), the shared part barely."""
    n, k = x.shape
    big = np.zeros((n, k * (1 + n_members)))
    big[:, :k] = x
    for m in range(n_members):
        rows = member == m
        big[rows, k * (1 + m):k * (2 + m)] = x[rows]
    sw = np.sqrt(w)
    scale = w.sum()
    penalty = np.full(big.shape[1], strength * scale)
    penalty[:k] = 1e-6 * scale
    a = (big * sw[:, None]).T @ (big * sw[:, None]) + np.diag(penalty)
    b = (big * sw[:, None]).T @ (y * sw)
    beta = np.linalg.solve(a, b)
    return np.stack([beta[:k] + beta[k * (1 + m):k * (2 + m)] for m in range(n_members)])


def gap_weight(samples: np.ndarray) -> np.ndarray:
    """How much a training gap of ``samples`` counts in the error model: the square root of its
    samples, between one vote per gap (short gaps, thousands of them, then drown the long
    ones) and one per sample (a single 5 s gap of 30 markers then outweighs a take's random
    gaps). On leave-one-subject-out cross-validation (benchmarks.blend_cv, of 2026-12-17) per
    sample gave r20 0.594, r30 1.554, l3 0.774, l30 5.884, rec 7.054 cm; the square root
    0.592, 1.536, 0.797, 5.906, 7.134; one per gap 0.602, 1.514, 0.924, 5.922, 7.122: the
    square root is the one within 2 % of the hand-set blend this one replaced on every case.

    Examples
    --------
    >>> gap_weight([1, 4, 100]).tolist()
    [1.0, 2.0, 10.0]
    """
    return np.sqrt(np.asarray(samples, np.float64))


def _rows(data: Sequence[TrainingGaps], members: tuple[str, ...], excluded: Mapping[str, set[int]],
          weights: np.ndarray):
    xs, ys, ws, ms, gs = [], [], [], [], []
    for gi, d in enumerate(data):
        y = d.log_rmse
        for mi, m in enumerate(members):
            if m not in d.members or gi in excluded.get(m, set()):
                continue
            k = d.members.index(m)
            ok = d.available[k]
            xs.append(design(d.features[k][ok]))
            ys.append(y[k][ok])
            ws.append(weights[gi] * gap_weight(d.lengths[ok]))
            ms.append(np.full(int(ok.sum()), mi))
            gs.append(np.full(int(ok.sum()), gi))
    return (np.concatenate(xs), np.concatenate(ys), np.concatenate(ws), np.concatenate(ms), np.concatenate(gs))


#: Ridge strengths and sharpnesses fit_blend chooses among (by cross-validation).
STRENGTHS = (0.01, 0.1, 1.0, 10.0)
SHARPNESSES = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)


def blended_sse(data: Sequence[TrainingGaps], predicted: Sequence[Mapping[str, np.ndarray]], sharpness: float,
                weights: Sequence[float] | None = None) -> tuple[float, float]:
    """(Σ squared error cm², coordinates) of the blend by ``predicted`` log σ (per dataset, member ->
    (gaps,); ``BlendModel.expected_log_rms``) at ``sharpness``, over the gaps some member filled;
    each dataset's sums times its ``weights`` entry where given (``fit_blend``'s).

    Examples
    --------
    >>> import numpy as np
    >>> gram = np.array([[[12.0, 0.0], [0.0, 48.0]]])      # one gap of 4 samples, two members (cm²)
    >>> d = TrainingGaps(("a", "b"), np.zeros((2, 1, 10)), np.ones((2, 1), bool), gram, np.array([4]))
    >>> sse, n = blended_sse([d], [{"a": np.array([0.0]), "b": np.array([np.log(2.0)])}], 1.0)
    >>> round(sse, 6), n                                   # weights 0.8, 0.2: 0.64·12 + 0.04·48
    (9.6, 12.0)
    """
    sse, n = 0.0, 0
    for d, pred, weight in zip(data, predicted, [1.0] * len(data) if weights is None else map(float, weights)):
        mu = np.full((len(d.members), len(d.lengths)), np.inf)
        for k, m in enumerate(d.members):
            if m in pred:
                mu[k] = np.where(d.available[k], pred[m], np.inf)
        w = blend_weights(mu, sharpness)
        ok = w.sum(axis=0) > 0
        sse += weight * float(np.einsum("mg,gmn,ng->", w[:, ok], d.gram[ok], w[:, ok]))
        n += weight * int(3 * d.lengths[ok].sum())
    return sse, n


def _predict_all(coef: np.ndarray, members: tuple[str, ...], d: TrainingGaps) -> dict[str, np.ndarray]:
    out = {}
    for mi, m in enumerate(members):
        if m in d.members:
            out[m] = design(d.features[d.members.index(m)]) @ coef[mi]
    return out


def fit_blend(data: Sequence[TrainingGaps], groups: Sequence[int], members: Sequence[str] | None = None,
              excluded: Mapping[str, set[int]] | None = None, card: Mapping | None = None,
              weights: Sequence[float] | None = None) -> BlendModel:
    """Fit the blend on ``data`` (one TrainingGaps per corrupted take), choosing the ridge strength
    and then the sharpness by leave-one-group-out cross-validation over ``groups`` (one label per
    dataset: its subject or take). ``excluded[member]``: datasets whose gaps that member's error
    model must not learn from (the network's own training takes). ``weights``: how much each
    dataset counts (default 1 each), multiplying its gaps' weight in every sum of the fit (the
    regression, the strength's and the sharpness's cross-validated errors, the residual
    variance): a weight of 2 is the dataset given twice, so that, for example, a long take's draws
    at its own length can be made to weigh as its short cut's.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.ensemble.blend_model import FEATURES
    >>> rng = np.random.default_rng(0)
    >>> def take(n):    # n gaps; member b errs 1.6 times as much as a
    ...     f = np.full((2, n, len(FEATURES)), np.nan)
    ...     f[:, :, 0] = rng.normal(size=n)
    ...     rmse = np.exp(f[:, :, 0] + [[0.0], [0.5]])
    ...     gram = np.zeros((n, 2, 2))
    ...     gram[:, 0, 0], gram[:, 1, 1] = 12 * rmse[0] ** 2, 12 * rmse[1] ** 2
    ...     return TrainingGaps(("a", "b"), f, np.ones((2, n), bool), gram, np.full(n, 4))
    >>> model = fit_blend([take(40), take(40)], groups=[0, 1])
    >>> model.members, model.sharpness in SHARPNESSES
    (('a', 'b'), True)
    """
    if not data:
        raise ValueError("no training gaps to fit the blend on")
    members = tuple(members or sorted({m for d in data for m in d.members}))
    excluded = {m: set(v) for m, v in (excluded or {}).items()}
    groups = np.asarray(groups)
    weights = np.ones(len(data)) if weights is None else np.asarray(weights, np.float64)
    if weights.shape != (len(data),) or not (np.isfinite(weights).all() and (weights > 0).all()):
        raise ValueError(f"weights: one positive finite number per dataset ({len(data)} of them), "
                         f"got {weights.size}" + ("" if weights.shape != (len(data),) else f", min {weights.min():g}"))
    labels = sorted(set(groups.tolist()))
    if not any(d.available.any() for d in data):
        raise ValueError("no member filled a simulated gap whole: nothing to fit the blend on")
    x, y, w, mem, gi = _rows(data, members, excluded, weights)
    row_group = groups[gi]
    scores = {}
    oof: dict[float, list[dict[str, np.ndarray]]] = {}
    for strength in STRENGTHS:
        err, preds = 0.0, [dict() for _ in data]
        for label in labels if len(labels) > 1 else ():
            train = row_group != label
            if not train.any():  # the other groups' gaps all unfilled: nothing to predict this one from
                continue
            coef = _ridge(x[train], y[train], w[train], mem[train], len(members), strength)
            for k in np.flatnonzero(groups == label):
                preds[k] = _predict_all(coef, members, data[k])
        if len(labels) > 1:
            # weighted squared error of the held-out log σ predictions
            for k, d in enumerate(data):
                lr = d.log_rmse
                for m, mu in preds[k].items():
                    j = d.members.index(m)
                    ok = d.available[j]
                    if k not in excluded.get(m, set()):
                        err += weights[k] * float((gap_weight(d.lengths[ok]) * (mu[ok] - lr[j][ok]) ** 2).sum())
        scores[strength] = err
        oof[strength] = preds
    strength = min(STRENGTHS, key=lambda s: scores[s]) if len(labels) > 1 else 1.0
    coef = _ridge(x, y, w, mem, len(members), strength)
    predicted = oof[strength] if len(labels) > 1 else [_predict_all(coef, members, d) for d in data]
    variance = _residual_variance(data, predicted, members, excluded, weights)
    predicted = [{m: mu + variance[m] for m, mu in pred.items()} for pred in predicted]
    sharp_scores = {s: blended_sse(data, predicted, s, weights) for s in SHARPNESSES}
    sharpness = min(SHARPNESSES, key=lambda s: sharp_scores[s][0])
    card = dict(card or {})
    card.update({"ridge_strength": strength, "sharpness_chosen_from": list(SHARPNESSES),
                 "strength_chosen_from": list(STRENGTHS),
                 "cv_rmse_cm_by_sharpness": {str(s): round(float(np.sqrt(v[0] / max(v[1], 1))), 4)
                                             for s, v in sharp_scores.items()},
                 "training_gaps": int(sum(len(d.lengths) for d in data))})
    return BlendModel(dict(zip(members, coef)), float(sharpness), variance, card)


def _residual_variance(data: Sequence[TrainingGaps], predicted: Sequence[Mapping[str, np.ndarray]],
                       members: tuple[str, ...], excluded: Mapping[str, set[int]], weights: np.ndarray
                       ) -> dict[str, float]:
    """Per member, the variance of its log RMSE about the predictions (out of fold where there
    are groups), per sample (each gap weighted by its samples): the squared error a blend pays
    is summed over samples. (Weighted as the regression is, by :func:`gap_weight`, it took r30
    from 1.536 to 1.563 cm on leave-one-subject-out cross-validation.)"""
    sums = {m: [0.0, 0.0] for m in members}
    for k, (d, pred) in enumerate(zip(data, predicted)):
        lr = d.log_rmse
        for m, mu in pred.items():
            if k in excluded.get(m, set()):
                continue
            j = d.members.index(m)
            ok = d.available[j]
            sums[m][0] += weights[k] * float((d.lengths[ok] * (mu[ok] - lr[j][ok]) ** 2).sum())
            sums[m][1] += weights[k] * float(d.lengths[ok].sum())
    return {m: s / n if n > 0 else 0.0 for m, (s, n) in sums.items()}
