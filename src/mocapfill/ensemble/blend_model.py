"""The blend model and its file: what the first stage says of each gap (:data:`FEATURES`), the
regression's columns (:func:`design`) and :class:`BlendModel`, which predicts each member's log
RMSE on a gap from them; the weights it gives (:func:`blend_weights`).

The model is a ridge regression of log RMSE on the features, one coefficient vector per member
drawn towards one shared by all members (so that a member with few training gaps, the network,
borrows the others' trends), fitted on gaps simulated in complete takes
(:func:`mocapfill.ensemble.blend_fit.fit_blend`). A member's errors scatter about the
regression's prediction, and more for some members (PCA now and then fails badly) than for
others: the squared error a blend pays is the mean of that scatter, not its median. With the log
RMSE normal about the prediction μ with variance s² (the member's out-of-fold residual
variance), the expected squared error is exp(2μ + 2s²), so the blend weighs each member by
μ + s². On leave-one-subject-out cross-validation (``benchmarks.blend_cv``) this took r30 from
1.578 to 1.553 cm and rec from 7.229 to 7.052, the other cases within 0.3 %, where a variance
modelled from the gap's features instead of one per member did worse (r30 1.58-1.60).

Its own module: what a blend file holds, read and checked, apart from how a blend is applied
(:mod:`mocapfill.ensemble.blend`) and fitted (:mod:`mocapfill.ensemble.blend_fit`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from ..fills.kinds import GAP_KINDS
from ..io.jsonfile import model_body, model_envelope, read_model_json, write_model_json
from ..shipped import BLEND, shipped_file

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
    """The gap kinds (``fills.kinds.GAP_KINDS``) as a blend file states them: the blend's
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
    member's estimates are real poses, coherent whether right or not, and it gained the weight).

    Examples
    --------
    >>> import numpy as np
    >>> x = design(np.full((3, len(FEATURES)), np.nan))    # nothing known: the constant alone
    >>> x.shape, x[:, 0].tolist(), float(abs(x[:, 1:]).sum())
    ((3, 22), [1.0, 1.0, 1.0], 0.0)
    """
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


@dataclass(frozen=True, eq=False)
class BlendModel:
    """Per member, coefficients of :func:`design` predicting its log RMSE (cm) on a gap and the
    variance of the log RMSE about that prediction; the blend's sharpness β; and a card saying
    what it was fitted on and how it scored.

    Examples
    --------
    >>> import numpy as np
    >>> model = shipped_blend()
    >>> f = np.full((1, len(FEATURES)), np.nan)
    >>> f[0, FEATURES.index("log_seconds")] = np.log(0.5)  # a half-second gap, nothing else known
    >>> mu = model.expected_log_rms("spline", f)
    >>> mu.shape, bool(np.isfinite(mu).all())
    ((1,), True)
    >>> BlendModel.from_dict(model.to_dict(), "copy").variance == model.variance
    True
    """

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

    def body(self) -> dict:
        """What a blend file holds inside its envelope (``io.jsonfile.model_envelope``)."""
        return {"features": list(FEATURES), "kinds": _kinds(), "sharpness": self.sharpness,
                "coefficients": {m: [float(v) for v in c] for m, c in self.coefficients.items()},
                "variance": {m: float(v) for m, v in self.variance.items()},
                "card": dict(self.card)}

    def to_dict(self) -> dict:
        return model_envelope(FORMAT, VERSION, self.body())

    @classmethod
    def from_dict(cls, d: Mapping, source: str = "blend file") -> "BlendModel":
        """The blend a file's JSON holds; ValueError naming ``source`` if it is not one this
        version can use: another format or version (``io.jsonfile.model_body``), or a body
        :meth:`from_body` refuses."""
        return cls.from_body(model_body(d, FORMAT, VERSION, "blend file", source), source)

    @classmethod
    def from_body(cls, d: Mapping, source: str = "blend file") -> "BlendModel":
        """The blend of a file's body (its envelope checked and taken off); ValueError naming
        ``source`` if it is not one this version can use: other features or gap kinds (the features
        are computed per kind: a blend fitted on other kinds reads them wrongly), numbers that
        are not a fit (not finite, or past :data:`MAX_COEFFICIENT` and the like, which overflow
        the weights), or a card that is not an object. Which members it names is for the fill
        that uses it to judge (``ensemble.auto.AutoFill.check_blend``)."""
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
        write_model_json(path, FORMAT, VERSION, self.body(), overwrite)

    @classmethod
    def load(cls, path: str | Path) -> "BlendModel":
        return cls.from_body(read_model_json(path, FORMAT, VERSION, "blend file"), str(path))


def shipped_blend() -> BlendModel:
    """The blend the default fill uses unless given another (``data/models/blend.json``).

    Examples
    --------
    >>> model = shipped_blend()
    >>> "rigid" in model.members, model.sharpness > 0
    (True, True)
    """
    return BlendModel.load(shipped_file(BLEND))


def blend_weights(log_sigma: np.ndarray, sharpness: float) -> np.ndarray:
    """(members, gaps) blend weights from predicted log σ (inf where a member has no estimate):
    exp(-2β log σ̂), normalised per gap; all 0 on a gap no member filled.

    Examples
    --------
    >>> import numpy as np
    >>> log_sigma = np.log([[1.0, 2.0, np.inf], [2.0, 2.0, np.inf]])  # two members, three gaps
    >>> blend_weights(log_sigma, 1.0).round(2).tolist()               # β = 1: inverse variance
    [[0.8, 0.5, 0.0], [0.2, 0.5, 0.0]]
    """
    best = log_sigma.min(axis=0)
    ok = np.isfinite(best)
    w = np.where(np.isfinite(log_sigma), np.exp(-2.0 * sharpness * (log_sigma - np.where(ok, best, 0.0))), 0.0)
    total = w.sum(axis=0)
    return np.divide(w, total, out=np.zeros_like(w), where=total > 0)
