"""The default fill's second stage: each gap's member estimates blended by a fitted model of
each member's error on that gap.

The first stage (:meth:`mocapfill.ensemble.auto.AutoFill.estimate`) has every member fill every gap
and describes each gap by features a blend may use (:data:`FEATURES`): its length, how many other
markers are missing with it, how much of the take its marker is seen in, whether it is at an end
of the take; how well the member filled copies of this take's gaps of the same kind (the
probes, where the truth is known); what the member measured of the gap (how rigid
the marker and its donors are, how well the donors predict the marker); and how far the member's
estimate strays from the others'. The :class:`BlendModel` predicts each member's log RMSE on the
gap from these, and :func:`blend` weighs the members by exp(-2 β log σ̂), where σ̂ is the RMS
error to expect (:meth:`BlendModel.expected_log_rms`): β = 1 is the inverse-variance blend,
larger β trusts the best-predicted member more; β is fitted too.

The model is a ridge regression of log RMSE on the features (:func:`design`), one coefficient
vector per member drawn towards one shared by all members (so that a member with few training
gaps, the network, borrows the others' trends), fitted on gaps simulated in complete takes
(:func:`fit_blend`, from :func:`training_gaps`). The ridge strength and β are chosen by
leave-one-group-out cross-validation over the groups the caller gives (subjects, or takes).

A member's errors scatter about the regression's prediction, and more for some members (PCA
now and then fails badly) than for others: the squared error a blend pays is the mean of that
scatter, not its median. With the log RMSE normal about the prediction μ with variance s² (the
member's out-of-fold residual variance), the expected squared error is exp(2μ + 2s²), so the
blend weighs each member by μ + s². On leave-one-subject-out cross-validation
(``benchmarks.blend_cv``) this took r30 from 1.578 to 1.553 cm and rec from 7.229 to 7.052,
the other cases within 0.3 %, where a variance modelled from the gap's features instead of one
per member did worse (r30 1.58-1.60).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..gaps import run_sums, runs_mask
from ..io.jsonfile import read_json, write_json
from ..motion import Motion
from ..fill.base import HELD, FillMethod, FillResult, InstanceOf
from .constraints import constrain
from ..fill.kinds import GAP_KINDS
from .uncertainty import UncertaintyModel, gap_rms_mm, sample_sigma, shipped_uncertainty

FORMAT = "mocapfill-blend"
VERSION = 2

#: What the first stage says of each gap for each member (NaN where it has nothing to say).
FEATURES = (
    "log_seconds",  # log of the gap's duration (s)
    "crowd",  # share of the other markers missing during the gap
    "seen",  # share of the take's frames in which the gap's marker is observed
    "edge",  # 1 for a gap at one end of the take (extrapolated), else 0
    "log_kind_probe_cm",  # log RMSE of the member on the probes' copies of this kind of gap (else of any gap)
    "kind_probe_weight",  # how much evidence that is: n / (n + AutoConfig.evidence_half), n coordinates
    "log_measure_cm",  # the member's own measure of the gap (auto.MEASURES: rigidity, predictability, match)
    "log_length_over_seen",  # log of the gap's length over the frames the measure saw
    "log_disagreement_cm",  # log RMS distance of the estimate from the median of the others'
    "log_spread_cm",  # log RMS distance of all estimates from their median
)
_F = {name: i for i, name in enumerate(FEATURES)}
#: Floor of an RMSE (cm) before its log: a hundredth of a millimetre is exact for any use.
LOG_FLOOR_CM = 1e-3
#: The largest numbers a blend file may hold: a fit of log errors has coefficients about 1 (the
#: shipped blend's at most 1.06), variances of the log error under 1 (at most 0.44) and a
#: sharpness from SHARPNESSES (at most 6). Far past these the weights exp(-2β log σ̂) overflow:
#: a member drops out, or every one, and nothing is filled without a word.
MAX_COEFFICIENT = 1e6
MAX_VARIANCE = 100.0
MAX_SHARPNESS = 1e3


def _kinds() -> dict:
    """The gap kinds (``fill.kinds.GAP_KINDS``) as a blend file states them: the blend's
    features are measured per kind, so a blend is of one set of kinds."""
    return {"reference_rate": GAP_KINDS.reference_rate, "long_from": GAP_KINDS.long_from,
            "length_bins": list(GAP_KINDS.length_bins), "crowd_bins": list(GAP_KINDS.crowd_bins),
            "seen_bins": list(GAP_KINDS.seen_bins)}


def design(features: np.ndarray) -> np.ndarray:
    """The regression's columns from (gaps, FEATURES): a missing feature is 0 with an indicator,
    the probes' RMSE enters in proportion to the evidence behind it, and a few products let a
    feature's weight depend on how crowded and how long the gap is (on leave-one-subject-out
    cross-validation, benchmarks.blend_cv, they took r20 from 0.606 to 0.594 cm, r30 1.611 to
    1.578, l3 0.779 to 0.774, l30 5.898 to 5.881, and rec from 7.148 to 7.229).

    Compared and not kept (2026-12-19): the evidence Tits et al. 2018 weigh their averaged
    members by, how far a member's estimate breaks the take's steady distances to the markers
    seen with it (per sample the mean of (|x - y_j| - d_j)² over the seen markers j, weighted as
    the distance constraints weigh them; RMS over the gap, log cm), as a feature with an
    indicator and its product with crowd. Leaving one subject out, the blend alone went from r20
    0.598, r30 1.489, l3 0.847, l30 5.473, rec 7.027 (these features) to 0.576, 1.417, 0.853,
    5.418, 6.689 beside them, and 0.514, 0.924, 0.808, 5.124, 3.697 in place of the two agreement
    features; but the distance constraints that follow use the same evidence, and after them
    (benchmarks.constraints) the first gave 0.478, 0.762, 0.769, 5.249, 3.094 against 0.484,
    0.780, 0.762, 5.240, 3.258, with the whole long takes' l3 0.916 against 0.902 and l30 4.129
    against 4.096; in place of the agreement features the whole long takes went from 3.89 to 4.37
    cm on 135_02's 30-marker gap and from 1.23 to 1.70 on its 3-marker gap (the self-similarity
    member's estimates are real poses, coherent whether right or not, and it gained the weight)."""
    f = np.asarray(features, np.float64)
    known = np.isfinite(f)
    z = np.where(known, f, 0.0)
    col = lambda name: z[:, _F[name]]  # noqa: E731
    has = lambda name: known[:, _F[name]].astype(np.float64)  # noqa: E731
    s = col("log_seconds")
    return np.column_stack([
        np.ones(len(f)), s, s**2, col("crowd"), col("seen"), col("edge"), s * col("crowd"),
        col("log_kind_probe_cm"), col("log_kind_probe_cm") * col("kind_probe_weight"), has("log_kind_probe_cm"),
        col("log_measure_cm"), col("log_length_over_seen") * has("log_measure_cm"), has("log_measure_cm"),
        col("log_disagreement_cm"), has("log_disagreement_cm"), col("log_spread_cm"),
        col("crowd") ** 2, col("crowd") * col("log_disagreement_cm"), col("crowd") * col("log_kind_probe_cm"),
        s * col("log_disagreement_cm"), s * col("seen"), col("crowd") * col("log_spread_cm"),
    ])


@dataclass(frozen=True)
class GapTable:
    """The gaps of a take that the default fill fills, ordered by point then start: point,
    start, stop, each one's kind (``GapKinds.kind``), the share of the other markers missing
    during it and the share of the take's frames its marker is seen in."""

    points: np.ndarray
    starts: np.ndarray
    stops: np.ndarray
    kinds: np.ndarray  # (gaps, 4) int
    crowd: np.ndarray
    seen: np.ndarray

    def __len__(self) -> int:
        return int(self.points.size)

    def samples(self, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`gap_samples` of these gaps in a take of ``shape`` (frames, points)."""
        return gap_samples(shape, self.points, self.starts, self.stops)


@dataclass(frozen=True)
class Estimates:
    """The first stage's output: every member's estimate of the take's gap samples (mm, (samples,
    3), gap after gap in the order of ``gaps.samples``; NaN where the member could not fill), the
    gaps, and per member its (gaps, FEATURES) features. Only the gaps' samples are kept: a
    member's whole take, six times over, was most of a long take's memory."""

    motion: Motion
    values: Mapping[str, np.ndarray]
    gaps: GapTable
    features: Mapping[str, np.ndarray]
    notes: tuple[str, ...] = ()
    #: the take's ``pair_distance_stats`` over its fillable markers, where the first stage
    #: computed them (the distance constraints need them too; None: computed again)
    distances: tuple | None = None

    @property
    def members(self) -> tuple[str, ...]:
        return tuple(self.values)

    def positions(self, member: str) -> np.ndarray:
        """``member``'s estimate as a take: (frames, points, 3) mm, NaN off the gaps and where it
        could not fill."""
        pt, fr, _ = self.gaps.samples((self.motion.n_frames, self.motion.n_points))
        out = np.full(self.motion.positions.shape, np.nan)
        out[fr, pt] = self.values[member]
        return out


@dataclass(frozen=True, eq=False)
class BlendModel:
    """Per member, coefficients of :func:`design` predicting its log RMSE (cm) on a gap and the
    variance of the log RMSE about that prediction; the blend's sharpness β; and a card saying
    what it was fitted on and how it scored."""

    coefficients: Mapping[str, np.ndarray]
    sharpness: float
    variance: Mapping[str, float]
    card: Mapping = field(default_factory=dict)

    @property
    def members(self) -> tuple[str, ...]:
        return tuple(self.coefficients)

    def predict(self, member: str, features: np.ndarray) -> np.ndarray:
        """Predicted log RMSE (cm) of ``member`` on each gap of (gaps, FEATURES)."""
        return design(features) @ self.coefficients[member]

    def expected_log_rms(self, member: str, features: np.ndarray) -> np.ndarray:
        """The log of the RMS error (cm) to expect of ``member`` on each gap: the log RMSE being
        normal about its prediction μ with the member's variance s², E[σ²] = exp(2μ + 2s²)."""
        return self.predict(member, features) + self.variance[member]

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "features": list(FEATURES), "kinds": _kinds(),
                "sharpness": self.sharpness,
                "coefficients": {m: [float(v) for v in c] for m, c in self.coefficients.items()},
                "variance": {m: float(v) for m, v in self.variance.items()},
                "card": dict(self.card)}

    @classmethod
    def from_dict(cls, d: Mapping, source: str = "blend file") -> "BlendModel":
        """The blend a file's JSON holds; ValueError naming ``source`` if it is not one this
        version can use: another format or version, other features or gap kinds (the features
        are computed per kind: a blend fitted on other kinds reads them wrongly), numbers that
        are not a fit (not finite, or past :data:`MAX_COEFFICIENT` and the like, which overflow
        the weights), or a card that is not an object. Which members it names is for the fill
        that uses it to judge (``ensemble.auto.AutoFill.check_blend``)."""
        if not isinstance(d, Mapping) or d.get("format") != FORMAT:
            raise ValueError(f"{source}: not a mocapfill blend file")
        if d.get("version") != VERSION:
            raise ValueError(f"{source}: blend file version {d.get('version')!r}; this mocapfill reads version {VERSION}")
        if not isinstance(d.get("features"), list) or tuple(d["features"]) != FEATURES:
            raise ValueError(f"{source}: fitted on other gap features than this mocapfill computes")
        if d.get("kinds") != _kinds():
            raise ValueError(f"{source}: fitted on other kinds of gap than this mocapfill tells apart (its 'kinds')")
        card = d.get("card", {})
        if not isinstance(card, Mapping):
            raise ValueError(f"{source}: damaged blend file (its card is not an object)")
        width = design(np.zeros((1, len(FEATURES)))).shape[1]
        try:
            coefficients = {str(m): np.asarray(c, np.float64) for m, c in d["coefficients"].items()}
            variance = {str(m): float(d["variance"][m]) for m in coefficients}
            sharpness = float(d["sharpness"])
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError):
            raise ValueError(f"{source}: damaged blend file (coefficients, variance or sharpness)") from None
        if not coefficients or any(c.shape != (width,) or not (np.abs(c) <= MAX_COEFFICIENT).all()
                                   for c in coefficients.values()) \
                or not all(0 <= v <= MAX_VARIANCE for v in variance.values()) \
                or not 0 < sharpness <= MAX_SHARPNESS:
            raise ValueError(f"{source}: damaged blend file (coefficients, variance or sharpness)")
        return cls(coefficients, sharpness, variance, dict(card))

    def save(self, path: str | Path, overwrite: bool = True) -> None:
        write_json(path, self.to_dict(), overwrite)

    @classmethod
    def load(cls, path: str | Path) -> "BlendModel":
        return cls.from_dict(read_json(path, "blend file"), str(path))


def shipped_blend_path() -> Path:
    return Path(str(files("mocapfill") / "data" / "models" / "blend.json"))


def shipped_blend() -> BlendModel:
    return BlendModel.load(shipped_blend_path())


def member_log_rms(model: BlendModel, estimates: Estimates) -> dict[str, np.ndarray]:
    """Per member that the model knows and that filled a gap whole, the log RMS error (cm, per
    coordinate) to expect on each gap (inf where it has no estimate of the gap)."""
    n = len(estimates.gaps)
    logs = {}
    for m in estimates.members:
        if m not in model.coefficients:
            continue
        ok = _gap_finite(estimates.values[m], estimates.gaps)
        if ok.any():
            mu = np.full(n, np.inf)
            mu[ok] = model.expected_log_rms(m, estimates.features[m][ok])
            logs[m] = mu
    return logs


def member_weights(model: BlendModel, estimates: Estimates,
                   logs: Mapping[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """Per member that the model knows, its weight in each gap's blend (0 where it has no
    estimate of the gap); members the model does not know are left out. ``logs``: the
    members' :func:`member_log_rms`, where the caller has them."""
    logs = member_log_rms(model, estimates) if logs is None else logs
    if not logs:
        return {}
    return dict(zip(logs, _weights(np.stack(list(logs.values())), model.sharpness)))


def sample_sigmas(estimates: Estimates, logs: Mapping[str, np.ndarray], weights: Mapping[str, np.ndarray],
                  uncertainty: UncertaintyModel) -> dict[str, np.ndarray]:
    """Per member and for the blend (``"auto"``), σ (mm) of each of the gaps' samples (in the
    order of ``estimates.values``; NaN where the method has no estimate), from the members'
    :func:`member_log_rms` and blend weights: ``ensemble.uncertainty``."""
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


def _weights(log_sigma: np.ndarray, sharpness: float) -> np.ndarray:
    """(members, gaps) blend weights from predicted log σ (inf where a member has no estimate):
    exp(-2β log σ̂), normalised per gap; all 0 on a gap no member filled."""
    best = log_sigma.min(axis=0)
    ok = np.isfinite(best)
    w = np.where(np.isfinite(log_sigma), np.exp(-2.0 * sharpness * (log_sigma - np.where(ok, best, 0.0))), 0.0)
    total = w.sum(axis=0)
    return np.divide(w, total, out=np.zeros_like(w), where=total > 0)


def gap_samples(shape: tuple[int, int], points: np.ndarray, starts: np.ndarray, stops: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points, frames) of every sample of the gaps, gap after gap (gaps ordered by point, then
    start, as ``gaps.gap_arrays`` gives them), and where each gap's samples begin (empty
    without gaps): for sums per gap with ``np.add.reduceat``."""
    pt, fr = np.nonzero(runs_mask(shape, points, starts, stops).T)
    offsets = np.concatenate(([0], np.cumsum(stops - starts)[:-1])).astype(np.int64) if points.size else \
        np.zeros(0, np.int64)
    return pt, fr, offsets


def _gap_finite(values: np.ndarray, gaps: GapTable) -> np.ndarray:
    """Whether an estimate (of the gaps' samples) covers each gap whole."""
    if not len(gaps):
        return np.zeros(0, bool)
    offsets = np.concatenate(([0], np.cumsum(gaps.stops - gaps.starts)[:-1]))
    return np.add.reduceat((~np.isfinite(values).all(axis=1)).astype(np.int64), offsets) == 0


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
    same result, whatever ``jobs``."""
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
                      sigma=sigma, source=source, source_names=names)



# --- fitting -----------------------------------------------------------------------------


@dataclass(frozen=True)
class TrainingGaps:
    """What fitting needs of one corrupted take's gaps, whose truth is known: per member its
    features, and the Gram matrix of the members' errors per gap (Σ over the gap's samples of
    eᵢ·eⱼ, cm²; a blend's squared error is wᵀGw), with which members had an estimate."""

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
    with every member's errors against ``truth``."""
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
    square root is the one within 2 % of the hand-set blend this one replaced on every case."""
    return np.sqrt(np.asarray(samples, np.float64))


def _rows(data: Sequence[TrainingGaps], members: tuple[str, ...], excluded: Mapping[str, set[int]]):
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
            ws.append(gap_weight(d.lengths[ok]))
            ms.append(np.full(int(ok.sum()), mi))
            gs.append(np.full(int(ok.sum()), gi))
    return (np.concatenate(xs), np.concatenate(ys), np.concatenate(ws), np.concatenate(ms), np.concatenate(gs))


#: Ridge strengths and sharpnesses fit_blend chooses among (by cross-validation).
STRENGTHS = (0.01, 0.1, 1.0, 10.0)
SHARPNESSES = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0)


def blended_sse(data: Sequence[TrainingGaps], predicted: Sequence[Mapping[str, np.ndarray]], sharpness: float
                ) -> tuple[float, int]:
    """(Σ squared error cm², coordinates) of the blend by ``predicted`` log σ (per dataset, member ->
    (gaps,); ``BlendModel.expected_log_rms``) at ``sharpness``, over the gaps some member filled."""
    sse, n = 0.0, 0
    for d, pred in zip(data, predicted):
        mu = np.full((len(d.members), len(d.lengths)), np.inf)
        for k, m in enumerate(d.members):
            if m in pred:
                mu[k] = np.where(d.available[k], pred[m], np.inf)
        w = _weights(mu, sharpness)
        ok = w.sum(axis=0) > 0
        sse += float(np.einsum("mg,gmn,ng->", w[:, ok], d.gram[ok], w[:, ok]))
        n += int(3 * d.lengths[ok].sum())
    return sse, n


def _predict_all(coef: np.ndarray, members: tuple[str, ...], d: TrainingGaps) -> dict[str, np.ndarray]:
    out = {}
    for mi, m in enumerate(members):
        if m in d.members:
            out[m] = design(d.features[d.members.index(m)]) @ coef[mi]
    return out


def fit_blend(data: Sequence[TrainingGaps], groups: Sequence[int], members: Sequence[str] | None = None,
              excluded: Mapping[str, set[int]] | None = None, card: Mapping | None = None) -> BlendModel:
    """Fit the blend on ``data`` (one TrainingGaps per corrupted take), choosing the ridge strength
    and then the sharpness by leave-one-group-out cross-validation over ``groups`` (one label per
    dataset: its subject or take). ``excluded[member]``: datasets whose gaps that member's error
    model must not learn from (the network's own training takes)."""
    if not data:
        raise ValueError("no training gaps to fit the blend on")
    members = tuple(members or sorted({m for d in data for m in d.members}))
    excluded = {m: set(v) for m, v in (excluded or {}).items()}
    groups = np.asarray(groups)
    labels = sorted(set(groups.tolist()))
    if not any(d.available.any() for d in data):
        raise ValueError("no member filled a simulated gap whole: nothing to fit the blend on")
    x, y, w, mem, gi = _rows(data, members, excluded)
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
                        err += float((gap_weight(d.lengths[ok]) * (mu[ok] - lr[j][ok]) ** 2).sum())
        scores[strength] = err
        oof[strength] = preds
    strength = min(STRENGTHS, key=lambda s: scores[s]) if len(labels) > 1 else 1.0
    coef = _ridge(x, y, w, mem, len(members), strength)
    predicted = oof[strength] if len(labels) > 1 else [_predict_all(coef, members, d) for d in data]
    variance = _residual_variance(data, predicted, members, excluded)
    predicted = [{m: mu + variance[m] for m, mu in pred.items()} for pred in predicted]
    sharp_scores = {s: blended_sse(data, predicted, s) for s in SHARPNESSES}
    sharpness = min(SHARPNESSES, key=lambda s: sharp_scores[s][0])
    card = dict(card or {})
    card.update({"ridge_strength": strength, "sharpness_chosen_from": list(SHARPNESSES),
                 "strength_chosen_from": list(STRENGTHS),
                 "cv_rmse_cm_by_sharpness": {str(s): round(float(np.sqrt(v[0] / max(v[1], 1))), 4)
                                             for s, v in sharp_scores.items()},
                 "training_gaps": int(sum(len(d.lengths) for d in data))})
    return BlendModel(dict(zip(members, coef)), float(sharpness), variance, card)


def _residual_variance(data: Sequence[TrainingGaps], predicted: Sequence[Mapping[str, np.ndarray]],
                       members: tuple[str, ...], excluded: Mapping[str, set[int]]) -> dict[str, float]:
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
            sums[m][0] += float((d.lengths[ok] * (mu[ok] - lr[j][ok]) ** 2).sum())
            sums[m][1] += float(d.lengths[ok].sum())
    return {m: s / n if n > 0 else 0.0 for m, (s, n) in sums.items()}
