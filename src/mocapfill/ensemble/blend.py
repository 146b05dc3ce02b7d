"""The default fill's second stage: each gap's member estimates blended by a fitted model of
each member's error on that gap.

The first stage (:meth:`mocapfill.ensemble.auto.AutoFill.estimate`) has every member fill every gap
and describes each gap by features a blend may use (:data:`~mocapfill.ensemble.blend_model.FEATURES`):
its length, how many other markers are missing with it, how much of the take its marker is seen
in, whether it is at an end of the take; how well the member filled copies of this take's gaps
of the same kind (the probes, where the truth is known); what the member measured of the gap
(how rigid the marker and its donors are, how well the donors predict the marker); and how far
the member's estimate strays from the others'. The :class:`~mocapfill.ensemble.blend_model.BlendModel`
predicts each member's log RMSE on the gap from these, and :func:`blend` weighs the members by
exp(-2 β log σ̂), where σ̂ is the RMS error to expect (``BlendModel.expected_log_rms``): β = 1 is
the inverse-variance blend, larger β trusts the best-predicted member more; β is fitted too.

This module applies a blend; the model and its file are :mod:`mocapfill.ensemble.blend_model`
(``BlendModel`` is importable from here too, as the guide shows), its fit
:mod:`mocapfill.ensemble.blend_fit`, the first stage's types :mod:`mocapfill.ensemble.estimates`.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ..fills.base import FillMethod
from ..fills.results import HELD, FillResult, MemberEstimates
from ..fills.params import InstanceOf
from ..gaps import run_sums, runs_mask
from .blend_model import FEATURES, BlendModel, blend_weights
from .constraints import constrain
from .estimates import Estimates, gap_finite, gap_samples
from .uncertainty import UncertaintyModel, gap_rms_mm, sample_sigma, shipped_uncertainty

__all__ = ["BlendModel", "blend", "member_log_rms", "member_weights", "sample_sigmas"]


def member_log_rms(model: BlendModel, estimates: Estimates) -> dict[str, np.ndarray]:
    """Per member that the model knows and that filled a gap whole, the log RMS error (cm, per
    coordinate) to expect on each gap (inf where it has no estimate of the gap).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.ensemble.auto import AutoFill
    >>> from mocapfill.ensemble.blend_model import shipped_blend
    >>> take = read_motion(sample_path()).frames(0, 120)
    >>> pos = take.positions.copy()
    >>> pos[50:60, 4] = np.nan  # one gap of 10 frames
    >>> estimates = AutoFill(network=None, gap_network=None, jobs=1).estimate(take.with_positions(pos))
    >>> logs = member_log_rms(shipped_blend(), estimates)
    >>> sorted(logs), logs["spline"].shape  # the classical members, one expected error per gap
    (['kalman', 'pattern', 'pca', 'rigid', 'spline', 'woltring'], (1,))
    """
    n = len(estimates.gaps)
    logs = {}
    for m in estimates.members:
        if m not in model.coefficients:
            continue
        ok = gap_finite(estimates.values[m], estimates.gaps)
        if ok.any():
            mu = np.full(n, np.inf)
            mu[ok] = model.expected_log_rms(m, estimates.features[m][ok])
            logs[m] = mu
    return logs


def member_weights(model: BlendModel, estimates: Estimates,
                   logs: Mapping[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """Per member that the model knows, its weight in each gap's blend (0 where it has no
    estimate of the gap); members the model does not know are left out. ``logs``: the
    members' :func:`member_log_rms`, where the caller has them.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.ensemble.auto import AutoFill
    >>> from mocapfill.ensemble.blend_model import shipped_blend
    >>> take = read_motion(sample_path()).frames(0, 120)
    >>> pos = take.positions.copy()
    >>> pos[50:60, 4] = np.nan  # one gap of 10 frames
    >>> estimates = AutoFill(network=None, gap_network=None, jobs=1).estimate(take.with_positions(pos))
    >>> weights = member_weights(shipped_blend(), estimates)
    >>> round(float(sum(w[0] for w in weights.values())), 6), max(weights, key=lambda m: weights[m][0])
    (1.0, 'woltring')
    """
    logs = member_log_rms(model, estimates) if logs is None else logs
    if not logs:
        return {}
    return dict(zip(logs, blend_weights(np.stack(list(logs.values())), model.sharpness)))


def sample_sigmas(estimates: Estimates, logs: Mapping[str, np.ndarray], weights: Mapping[str, np.ndarray],
                  uncertainty: UncertaintyModel) -> dict[str, np.ndarray]:
    """Per member and for the blend (``"auto"``), σ (mm) of each of the gaps' samples (in the
    order of ``estimates.values``; NaN where the method has no estimate), from the members'
    :func:`member_log_rms` and blend weights: ``ensemble.uncertainty``.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.ensemble.auto import AutoFill
    >>> from mocapfill.ensemble.blend_model import shipped_blend
    >>> take = read_motion(sample_path()).frames(0, 120)
    >>> pos = take.positions.copy()
    >>> pos[50:60, 4] = np.nan  # one gap of 10 frames
    >>> estimates = AutoFill(network=None, gap_network=None, jobs=1).estimate(take.with_positions(pos))
    >>> from mocapfill.ensemble.uncertainty import shipped_uncertainty
    >>> model = shipped_blend()
    >>> logs = member_log_rms(model, estimates)
    >>> sigmas = sample_sigmas(estimates, logs, member_weights(model, estimates, logs), shipped_uncertainty())
    >>> sigmas["auto"].shape, bool(np.isfinite(sigmas["auto"]).all())  # a σ per sample of the gap
    ((10,), True)
    """
    gaps = estimates.gaps
    per_gap = gap_rms_mm(logs, weights) if logs else {}
    n = estimates.motion.n_frames
    return {m: sample_sigma(g, gaps.starts, gaps.stops, n, uncertainty.profile, uncertainty.scale.get(m, np.nan))
            for m, g in per_gap.items()}


def _prior_sigma(estimates: Estimates, logs: Mapping[str, np.ndarray], weights: Mapping[str, np.ndarray],
                 shipped: UncertaintyModel | None = None) -> np.ndarray:
    """σ (mm) of the blend's estimate of each of the gaps' samples (in the order of
    ``estimates.values``; NaN where none) as the distance constraints take it
    (``ensemble.constraints``): the blend's expected RMS error per gap, shaped along the gap by the
    shipped uncertainty model's profile, not scaled by its calibration, which is fitted on the
    constrained fill's errors (``benchmarks.uncertainty_cv``); ``shipped``: that model, where the
    caller has read it."""
    shape = UncertaintyModel({"auto": 1.0}, (shipped or shipped_uncertainty()).profile)
    per_sample = sample_sigmas(estimates, logs, weights, shape).get("auto")
    gaps = estimates.gaps
    return per_sample if per_sample is not None else np.full(int((gaps.stops - gaps.starts).sum()), np.nan)


class _Blended(FillMethod):
    """Hands precomputed blended positions to FillMethod.transform, which applies max_gap and
    edges and keeps every observed sample as it is."""

    name = "auto"

    parameter_constraints = {**FillMethod.parameter_constraints, "values_mm": InstanceOf(np.ndarray)}

    def __init__(self, values_mm: np.ndarray, max_gap, edges) -> None:
        super().__init__(max_gap, edges)
        self.values_mm = values_mm

    def _fill(self, positions, fill_mask, rate):
        return self.values_mm  # the fillable points' columns, as transform asks


def blend(estimates: Estimates, model: BlendModel, max_gap: float | None = None, edges: str = "leave",
          only: np.ndarray | None = None, uncertainty: UncertaintyModel | None = None,
          constrained: bool = True, jobs: int | None = 1) -> FillResult:
    """The filled take: each gap the weighted mean of its members' estimates (weights from
    ``model``), moved towards where the seen markers' distances put it (``ensemble.constraints``;
    ``constrained=False``: not, for benchmarks.constraints), with ``max_gap``, ``edges`` and
    ``only`` as every fill method applies them, and the σ of every filled sample
    (``FillResult.sigma``; ``uncertainty``: the calibration, None: the shipped one; NaN for
    samples held by ``edges="hold"``, which no member estimated). ``jobs``: processes for the
    constraints of a long take (None: every core). Pure: the same estimates and models give the
    same result, whatever ``jobs``.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.ensemble.auto import AutoFill
    >>> from mocapfill.ensemble.blend_model import shipped_blend
    >>> take = read_motion(sample_path()).frames(0, 120)
    >>> pos = take.positions.copy()
    >>> pos[50:60, 4] = np.nan  # one gap of 10 frames
    >>> estimates = AutoFill(network=None, gap_network=None, jobs=1).estimate(take.with_positions(pos))
    >>> result = blend(estimates, shipped_blend())
    >>> result.n_filled, bool(np.isfinite(result.sigma[result.filled]).all())
    (10, True)
    """
    motion = estimates.motion
    logs = member_log_rms(model, estimates)
    weights = member_weights(model, estimates, logs)
    gaps = estimates.gaps
    # the shipped uncertainty model, read once: the constraints' prior and, by default, σ
    shipped = shipped_uncertainty() if len(gaps) else None
    shape = (motion.n_frames, motion.n_points)  # the take's (frames, points): no missing mask needed for it
    pt, fr, _ = gap_samples(shape, gaps.points, gaps.starts, gaps.stops)
    lengths = gaps.stops - gaps.starts
    total = np.zeros(pt.size)
    summed = np.zeros((pt.size, 3))
    for m, w in weights.items():
        w_samples = np.repeat(w, lengths)  # each gap's samples get its weight
        use = w_samples > 0
        summed[use] += w_samples[use, None] * estimates.values[m][use]
        total += w_samples
    ok = total > 0
    summed[ok] /= total[ok, None]
    summed[~ok] = np.nan
    cols = np.flatnonzero(motion.fillable)
    col = np.searchsorted(cols, pt)  # each sample's column among the fillable markers
    if len(gaps) and constrained:  # moved towards where the seen markers' distances put each sample
        on_fillable = motion.positions if cols.size == motion.n_points else motion.positions[:, cols]
        summed = constrain(on_fillable, fr, col, summed, _prior_sigma(estimates, logs, weights, shipped), estimates.distances,
                           motion.scale_to_mm(), jobs=jobs)
    values = np.full((motion.n_frames, cols.size, 3), np.nan)
    values[fr[ok], col[ok]] = summed[ok]
    result = _Blended(values, max_gap, edges).transform(motion, only)
    # which members the filled samples' weight came from
    filled = run_sums(result.filled, gaps.points, gaps.starts, gaps.stops) > 0
    held_gaps = ((gaps.starts == 0) | (gaps.stops == motion.n_frames)) & filled if edges == "hold" else \
        np.zeros(len(gaps), bool)  # held by edges="hold", not blended
    shares = {m: float((w * lengths)[filled & ~held_gaps].sum()) for m, w in weights.items()}
    norm = sum(shares.values())
    notes = list(estimates.notes)
    shares = {m: v / norm for m, v in sorted(shares.items(), key=lambda kv: -kv[1]) if v > 0} if norm else {}
    if shares:
        notes.append("blend: " + ", ".join(f"{m} {100 * v:.0f} %" for m, v in shares.items()))
    sigma = np.full(shape, np.nan)
    if len(gaps):
        per_sample = sample_sigmas(estimates, logs, weights, uncertainty or shipped).get("auto")
        if per_sample is not None:
            sigma[fr, pt] = per_sample
    held = runs_mask(shape, gaps.points[held_gaps], gaps.starts[held_gaps], gaps.stops[held_gaps])
    sigma[held] = np.nan  # held, not estimated: the members' error model says nothing of them
    sigma[~result.filled] = np.nan
    names = tuple(weights) + ((HELD,) if held.any() else ())
    source = np.full(shape, -1, dtype=np.int8)
    if weights and len(gaps):
        top = np.stack([weights[m] for m in weights]).argmax(axis=0).astype(np.int8)
        source[fr, pt] = np.repeat(top, lengths)
    source[held] = len(names) - 1
    source[~result.filled] = -1
    return FillResult(result.motion, result.filled, result.left, "auto", notes=tuple(notes), shares=shares,
                      sigma=sigma, source=source, source_names=names,
                      members=member_estimates(estimates, logs, weights, filled & ~held_gaps))


def member_estimates(estimates: Estimates, logs: Mapping[str, np.ndarray], weights: Mapping[str, np.ndarray],
                     blended: np.ndarray) -> MemberEstimates:
    """What the fill hands on of its members beside the blend (``FillResult.members``): each
    member's own estimate of each gap (the first stage's values, not copied), the error the
    blend's model expects of it there, how far it strays from the others (its disagreement
    feature, as 3D RMS mm) and its weight; ``blended``: the gaps the blend filled."""
    gaps = estimates.gaps
    n, names = len(gaps), estimates.members
    rms = gap_rms_mm(logs, weights) if logs else {"auto": np.full(n, np.nan)}
    col = FEATURES.index("log_disagreement_cm")
    nan = np.full(n, np.nan)
    with np.errstate(over="ignore", invalid="ignore"):
        strays = np.stack([10.0 * np.sqrt(3.0) * np.exp(np.asarray(estimates.features[m])[:, col]) if n else nan
                           for m in names]) if names else np.zeros((0, n))
    expected = np.stack([rms.get(m, nan) for m in names]) if names else np.zeros((0, n))
    w = np.stack([weights.get(m, np.zeros(n)) for m in names]) if names else np.zeros((0, n))
    return MemberEstimates(gaps.points, gaps.starts, gaps.stops, names, dict(estimates.values), expected, strays, w,
                           rms["auto"], np.asarray(blended, bool))
