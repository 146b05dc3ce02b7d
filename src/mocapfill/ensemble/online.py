"""The online default (``fill --online``): the members that can run causally, blended sample by
sample with weights fitted to minimise the blend's error.

The members: ``causal`` (:class:`~mocapfill.fill.causal.CausalFiller`: the marker carried from
where it was last seen by the steadiest markers seen then and now), ``pca`` (:class:`~mocapfill.
fill.causal_pca.CausalPCA`: the frame's missing markers from all it sees, by the correlations of
the frames just before it) and ``lstm`` (the shipped network run online,
:class:`~mocapfill.nn.inference.OnlineFiller`, joined to where the marker was last seen; only
where the take holds the network's markers at its rate). They fail in different places:
carrying drifts as an occlusion goes on and joints bend; the recent correlations know only the
last seconds' motion; the network errs by what it does not know of this performer, which it
shows on the markers it can see.

Per missing sample, everything the weights read is known at that frame (:data:`FEATURES`): how
long the marker has been missing, how many others are missing with it, how steady the causal
member's donors' distances to it were, how far the network's reconstruction was from the
marker where it was last seen and, over every frame so far that saw the marker, how far it
usually is (a take the network knows badly shows there), how far it is from the markers seen in
this frame (with most markers gone it can lose the pose entirely, and shows it there too), and
how far the other members' estimates are from the causal one. The samples fall into kinds by
the time missing and the crowd (the gap kinds' bins, ``fill.kinds``); within a kind each other
member's weight is a linear function of the measures, clipped to [0, 1] (scaled down together
where they sum past 1; the causal member has the rest), fitted by least squares on the blend's
own error over simulated gaps in complete takes (stacking, Breiman 1996: the weights that
minimise the blend's squared error, the members' correlation included, rather than a model of
each member's error). A set of members has weights of its own, fitted on every sample all of
them estimated: a sample takes those of the members that have an estimate of it (the network
is absent from takes it does not know, the PCA from a stream's first frames).

Chosen leaving one subject out over the six subjects (cm), in an exploration on the streams
``benchmarks.online_blend`` caches, not kept as a benchmark (the causal member and the network
alone, before the PCA joined): one linear weight over all samples with the features' products
(as the offline blend's design) took the 5 s gaps of 3 markers from 2.70 (the causal member
alone) to 4.25; per kind, 2.66. Each member's log error modelled and the members weighed by
their expected squared error did worse still (r20 1.41 against the causal member's 1.28, l3
4.34; all three fitted on every subject). The network's miss of the markers seen now took 5 s
gaps of 30 markers from 8.49 to 7.94 and the recorded occlusions from 4.79 to 4.47 (l3 2.66 ->
2.68, r20 1.244 -> 1.243). The benchmark itself compares fitting on every subject (shipped) with
fitting only on those the network did not train on. With one member available (a marker the
network does not know, or one never seen, which only the network can place), that member's
estimate is taken as it is.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from importlib.resources import files
from itertools import combinations
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..io.jsonfile import read_json, write_json
from ..motion import Motion
from ..fill.base import FillMethod, Filled, InstanceOf, TakeView
from ..fill.causal import CausalFiller
from ..fill.causal_pca import CausalPCA
from ..fill.kinds import GAP_KINDS
from ..nn.network_fill import network_mismatch
from ..shipped import LSTM, shipped

FORMAT = "mocapfill-online-blend"
#: 2: weights per set of members (the PCA joined); version 1 weighed the network alone.
VERSION = 2
#: Steps the network takes through the stream's first frame before the stream (``OnlineFiller.prime``).
#: From a zero state it placed the markers not yet seen at 20 % random gaps (the six subjects'
#: 12 s takes less the ballet, which it does not know, seeds 0-2, 2026-12-24) 3.88 / 5.04 / 5.82 /
#: 3.95 / 5.72 / 9.83 cm off (02_01, 85_02, 85_12, 135_02, HDM bd, HDM dg; RMSE per coordinate),
#: primed with 30 steps 3.20 / 4.76 / 4.95 / 3.74 / 3.98 / 9.25, and with 120 the same to 0.01 cm:
#: its state has settled by then. 30 steps of the shipped network take about 6 ms, once; the
#: offline pass's warm-up (``nn.inference.WARMUP``, 120 frames) would hold a live stream's first
#: frame about 20 ms, over two 120 Hz frames, for no measured gain.
PRIME_FRAMES = 30
#: The members, the causal one (the base the others' weights are taken from) first.
MEMBERS = ("causal", "pca", "lstm")
#: What the weights read of each missing sample (NaN where it is not known).
FEATURES = (
    "log_seconds",  # log of the time (s) since the marker was last seen (since the stream began: never seen)
    "crowd",  # share of the other markers missing in the frame
    "log_steadiness_mm",  # the causal member's donors' distance spread (CausalFiller.steadiness)
    "log_offset_mm",  # the network's miss where the marker was last seen (what its join corrects)
    "log_history_mm",  # the network's RMS miss of the marker over the frames so far that saw it
    "log_now_mm",  # the network's RMS miss of the markers seen in this frame (how lost it is now)
    "log_disagreement_mm",  # the distance between the network's estimate and the causal member's
    "log_pca_disagreement_mm",  # the distance between the PCA's estimate and the causal member's
)


#: The features that only a member's estimate gives: blanked (NaN, read as 0) for a set of members
#: without it, in fitting as in use, so that a set's weights never lean on a member it lacks.
MEMBER_FEATURES = {"lstm": ("log_offset_mm", "log_history_mm", "log_now_mm", "log_disagreement_mm"),
                   "pca": ("log_pca_disagreement_mm",)}


def for_members(members: Sequence[str], features: np.ndarray) -> np.ndarray:
    """``features`` (samples, FEATURES) as a set of ``members`` sees them: the features of every
    other member NaN."""
    absent = [FEATURES.index(f) for m, names in MEMBER_FEATURES.items() if m not in members for f in names]
    if not absent:
        return features
    out = np.array(features, np.float64)
    out[:, absent] = np.nan
    return out


def kind_index(features: np.ndarray) -> np.ndarray:
    """Each sample's kind (samples,): its time missing in ``GAP_KINDS.length_bins`` (as if the gap
    ended now) by the crowd in ``GAP_KINDS.crowd_bins``, the bins the offline blend's probes use."""
    f = np.asarray(features, np.float64)
    frames = np.maximum(1, np.round(np.exp(f[:, 0]) * GAP_KINDS.reference_rate))
    length = np.clip(np.searchsorted(_LENGTH_BINS, frames, side="right") - 1, 0, N_LENGTHS - 1)
    crowd = np.clip(np.searchsorted(_CROWD_BINS, f[:, 1], side="right") - 1, 0, N_CROWDS - 1)
    return length * N_CROWDS + crowd


def design(features: np.ndarray) -> np.ndarray:
    """The weight's columns within a kind, from (samples, FEATURES): a constant and the measures
    (a measure not known counts as 0, log1p of 0 mm)."""
    z = np.nan_to_num(np.asarray(features, np.float64), nan=0.0)
    return np.column_stack([np.ones(len(z)), z[:, 2:]])


def _log_mm(x) -> np.ndarray:
    """log(1 + x/mm): finite at 0, about log x for the distances that matter."""
    return np.log1p(np.asarray(x, np.float64))


_LENGTH_BINS = np.asarray(GAP_KINDS.length_bins, np.float64)  # as arrays once: a stream bins every frame
_CROWD_BINS = np.asarray(GAP_KINDS.crowd_bins, np.float64)
N_LENGTHS = len(GAP_KINDS.length_bins) - 1
N_CROWDS = len(GAP_KINDS.crowd_bins) - 1
SHAPE = (N_LENGTHS * N_CROWDS, len(FEATURES) - 1)  # the coefficients: per kind, per column of design


def member_set(members) -> str:
    """The key of a set of members: their names in :data:`MEMBERS` order, joined by '+'."""
    return "+".join(m for m in MEMBERS if m in members)


@dataclass(frozen=True, eq=False)
class OnlineBlendModel:
    """Per set of members (:func:`member_set`, the causal one and at least one other), the other
    members' weights per kind of sample (:func:`kind_index`): member k's is ``design(features) @
    coefficients[set][k, kind]``, clipped to [0, 1] and scaled down with the others' where they
    sum past 1; the causal member has the rest. A kind with no training samples has
    coefficients 0: all to the causal member. A set not fitted gives its samples to the causal
    member. A card says what it was fitted on."""

    coefficients: Mapping[str, np.ndarray]  # set -> (others in the set, kinds, design columns)
    card: Mapping = field(default_factory=dict)

    def weights(self, members: Sequence[str], features: np.ndarray) -> np.ndarray:
        """(samples, len(members) - 1): the shares of the members after the causal one, for
        samples of (samples, FEATURES) that all of ``members`` estimated."""
        others = [m for m in MEMBERS if m in members and m != "causal"]
        theta = self.coefficients.get(member_set(["causal", *others]))
        if theta is None:
            return np.zeros((len(features), len(others)))
        kinds, x = kind_index(features), design(for_members(["causal", *others], features))
        w = np.clip(np.einsum("sc,ksc->sk", x, theta[:, kinds]), 0.0, 1.0)
        total = w.sum(axis=1, keepdims=True)
        return np.where(total > 1.0, w / np.maximum(total, 1e-12), w)

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "features": list(FEATURES),
                "length_bins": list(GAP_KINDS.length_bins), "crowd_bins": list(GAP_KINDS.crowd_bins),
                "coefficients": {k: v.tolist() for k, v in self.coefficients.items()}, "card": dict(self.card)}

    @classmethod
    def from_dict(cls, d: Mapping, source: str = "online blend file") -> "OnlineBlendModel":
        if not isinstance(d, Mapping) or d.get("format") != FORMAT:
            raise ValueError(f"{source}: not a mocapfill online blend file")
        if d.get("version") != VERSION or tuple(d.get("features", ())) != FEATURES \
                or tuple(d.get("length_bins", ())) != GAP_KINDS.length_bins \
                or tuple(d.get("crowd_bins", ())) != GAP_KINDS.crowd_bins:
            raise ValueError(f"{source}: an online blend of another version than this mocapfill reads")
        try:
            coefficients = {str(k): np.asarray(v, np.float64) for k, v in d["coefficients"].items()}
        except (AttributeError, KeyError, TypeError, ValueError):
            raise ValueError(f"{source}: damaged online blend file") from None
        if not coefficients or not isinstance(d.get("card", {}), Mapping):
            raise ValueError(f"{source}: damaged online blend file")
        for key, theta in coefficients.items():
            names = key.split("+")
            if key != member_set(names) or names[0] != "causal" or len(names) < 2 \
                    or theta.shape != (len(names) - 1,) + SHAPE or not np.isfinite(theta).all():
                raise ValueError(f"{source}: damaged online blend file")
        return cls(coefficients, dict(d.get("card", {})))

    def save(self, path: str | Path, overwrite: bool = True) -> None:
        write_json(path, self.to_dict(), overwrite)

    @classmethod
    def load(cls, path: str | Path) -> "OnlineBlendModel":
        return cls.from_dict(read_json(path, "online blend file"), str(path))


def shipped_online_blend_path() -> Path:
    return Path(str(files("mocapfill") / "data" / "models" / "online-blend.json"))


def shipped_online_blend() -> OnlineBlendModel:
    return OnlineBlendModel.load(shipped_online_blend_path())


def blend_estimates(model: OnlineBlendModel, values: Mapping[str, np.ndarray], features: np.ndarray
                    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(the blend (samples, 3), each member's weight (samples,)) from the members' estimates
    (samples, 3) (NaN where a member has none) and the samples' (samples, FEATURES): where the
    causal member and others have one, the model's weights for that set; where one member has,
    that one; where none has, NaN."""
    names = [m for m in MEMBERS if m in values]
    n = len(features)
    if not names:
        return np.full((n, 3), np.nan), {}
    stacked = np.stack([values[m] for m in names], axis=1)  # (samples, members, 3)
    has = np.isfinite(stacked).all(axis=2)
    share = np.zeros((n, len(names)))
    alone = has.sum(axis=1) == 1
    share[alone] = has[alone]
    if "causal" in names and n:
        code = has @ (1 << np.arange(len(names)))  # which members estimated each sample
        blended = has[:, 0] & ~alone
        if blended.all() and (code == code[0]).all():  # a stream's usual frame: one set for all
            groups = [(int(code[0]), np.arange(n))]
        else:
            groups = [(c, np.flatnonzero(code == c)) for c in np.unique(code[blended]).tolist()]
        for c, rows in groups:
            cols = [k for k in range(len(names)) if c >> k & 1]
            w = model.weights([names[k] for k in cols], features[rows])
            share[rows, 0] = 1.0 - w.sum(axis=1)
            share[np.ix_(rows, cols[1:])] = w
    # several others without the causal member (not met: the PCA needs the causal fill's history):
    # the last of them in MEMBERS order, the network where it has one
    rest = np.flatnonzero(has.any(axis=1) & (share.sum(axis=1) == 0))
    share[rest, len(names) - 1 - np.argmax(has[rest, ::-1], axis=1)] = 1.0
    out = np.einsum("sk,skj->sj", share, np.where(has[..., None], stacked, 0.0))
    out[~has.any(axis=1)] = np.nan
    return out, {m: share[:, k] for k, m in enumerate(names)}


def online_network(labels: Sequence[str], rate: float, network="shipped"):
    """(model, the stream's point of each of its markers) where ``network`` (``"shipped"``, a
    model file, a ``TrainedModel``, None) suits points ``labels`` at ``rate``, else (None, why)."""
    if network is None:
        return None, "no network"
    if isinstance(network, str) and network == "shipped":
        network = shipped(LSTM)
        if network is None:
            return None, "no shipped network"
    from ..nn.modelfile import TrainedModel, load_model
    from ..nn.training import match_markers

    model = network if isinstance(network, TrainedModel) else load_model(network)
    points = Motion(np.zeros((1, len(labels), 3)), tuple(labels), rate=rate, units="mm")
    why = network_mismatch(model, points)
    if why is not None:
        return None, why
    return (model, match_markers(points, model.labels)), "the take holds the network's markers"


class OnlineBlend:
    """The online default as a stream: ``step(frame)`` takes one frame ((points, 3) mm in the
    order of ``labels``, NaN where a marker is missing) and returns it with the missing markers
    filled from this frame and the frames before it (observed markers unchanged; a marker that no
    member can place yet stays NaN). :class:`OnlineBlendFill` runs it over a take.

    ``network``: the network member (``"shipped"``, a model file, a ``TrainedModel``, or None for
    the causal fill and the PCA alone); it joins only where ``labels`` are its markers at its
    rate (``note`` says). ``model``: the blend (default: the shipped one).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.ensemble.online import OnlineBlend
    >>> rng = np.random.default_rng(0)
    >>> body = rng.normal(size=(5, 3)) * 100
    >>> stream = OnlineBlend(["a", "b", "c", "d", "e"], rate=100)
    >>> stream.note
    'network: not used (the network was trained at 120 Hz, the take is 100 Hz)'
    >>> for t in range(150):
    ...     frame = body + [t, 0.0, 0.0]
    ...     if t >= 120:
    ...         frame[2] = np.nan          # marker 2 occluded
    ...     out = stream.step(frame)
    >>> bool(np.abs(out[2] - (body[2] + [149, 0, 0])).max() < 0.1)   # mm
    True
    """

    def __init__(self, labels: Sequence[str], rate: float, network="shipped",
                 model: OnlineBlendModel | None = None) -> None:
        from ..nn.inference import OnlineFiller

        self.n_points = len(labels)
        self.rate = float(rate)
        self.model = model if model is not None else shipped_online_blend()
        self.causal = CausalFiller(self.n_points, rate)
        self.pca = CausalPCA(self.n_points, rate)
        found, why = online_network(labels, rate, network)
        self.network = None
        if found is not None:
            self.network = OnlineFiller(found[0])
            self.columns = np.asarray(found[1])  # the stream's point of each of the network's markers
        self.note = f"network: {'used' if found is not None else 'not used'} ({why})"
        self.reset()

    @property
    def members(self) -> tuple[str, ...]:
        return MEMBERS if self.network is not None else ("causal", "pca")

    def reset(self) -> None:
        self.causal.reset()
        self.pca.reset()
        if self.network is not None:
            self.network.reset()
        k = self.n_points
        self.missing_for = np.zeros(k, np.int64)  # frames missing, this one included
        self.ever_seen = np.zeros(k, bool)
        self.frames = 0
        self.offset = np.full(k, np.nan)  # the network's miss where the marker was last seen
        self.miss_sum = np.zeros(k)  # Σ the network's squared miss of the marker where seen
        self.miss_count = np.zeros(k)
        self.last_miss2 = np.zeros(k)  # the network's squared miss of each marker seen last frame
        self.weights: dict[str, np.ndarray] = {}

    def estimates(self, frame: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
        """Advance the stream by ``frame``: (the missing markers' indices, each member's estimate
        of them (missing, 3) mm, NaN where it has none, their (missing, FEATURES))."""
        frame = np.asarray(frame, np.float64)
        if frame.shape != (self.n_points, 3):
            raise ValueError(f"a frame of this stream is ({self.n_points}, 3) mm, not {frame.shape}")
        seen = np.isfinite(frame).all(axis=1)
        self.frames += 1
        self.missing_for = np.where(seen, 0, self.missing_for + 1)
        missing = np.flatnonzero(~seen)
        carried = self.causal.step(frame)
        pca = self.pca.estimate(frame)
        # the PCA's history: the frame as seen, else as carried, else its own estimate
        self.pca.add(np.where(np.isfinite(carried), carried, pca))
        values = {"causal": carried[missing], "pca": pca[missing]}
        features = np.full((missing.size, len(FEATURES)), np.nan)
        if self.network is not None:
            if self.frames == 1:
                self.network.prime(frame[self.columns], PRIME_FRAMES)
            full = np.empty((self.n_points, 3))
            full[self.columns] = self.network.step(frame[self.columns])
            own = np.empty((self.n_points, 3))
            own[self.columns] = self.network.reconstruction  # before the join
            miss2 = ((own[seen] - frame[seen]) ** 2).sum(axis=1)
            self.miss_sum[seen] += miss2
            self.miss_count[seen] += 1
            begun = missing[(self.missing_for[missing] == 1) & self.ever_seen[missing]]
            # where it was last seen: the previous frame's miss (the join's offset, one frame faded)
            self.offset[begun] = np.sqrt(self.last_miss2[begun])
            self.last_miss2[:] = 0.0
            self.last_miss2[seen] = miss2
            values["lstm"] = full[missing]
            with np.errstate(invalid="ignore", divide="ignore"):
                features[:, 3] = _log_mm(np.where(self.ever_seen[missing], self.offset[missing], np.nan))
                features[:, 4] = _log_mm(np.sqrt(self.miss_sum[missing] / self.miss_count[missing]))
            features[:, 5] = _log_mm(np.sqrt(miss2.mean())) if miss2.size else np.nan
            features[:, 6] = _log_mm(np.linalg.norm(values["causal"] - values["lstm"], axis=1))
        self.ever_seen |= seen
        elapsed = np.where(self.ever_seen[missing], self.missing_for[missing], self.frames) / self.rate
        features[:, 0] = np.log(elapsed)
        features[:, 1] = (missing.size - 1) / max(self.n_points - 1, 1)
        features[:, 2] = _log_mm([self.causal.steadiness(p) for p in missing.tolist()])
        with np.errstate(invalid="ignore"):
            features[:, 7] = _log_mm(np.linalg.norm(values["causal"] - values["pca"], axis=1))
        return missing, values, features

    def step(self, frame: np.ndarray) -> np.ndarray:
        frame = np.array(frame, np.float64)  # a copy: callers reuse buffers
        missing, values, features = self.estimates(frame)
        self.weights = {}  # each member's share of each missing marker this frame
        if missing.size:
            frame[missing], self.weights = blend_estimates(self.model, values, features)
        return frame


class OnlineBlendFill(FillMethod):
    """The online default over a whole take: :class:`OnlineBlend` frame by frame, what
    ``fill --online`` runs; the same numbers as the stream. Gaps at the take's start are filled
    only with ``edges="fill"`` and only where the network knows the marker."""

    name = "online"
    summary = "frame by frame from the past only: the causal fill, a causal PCA and the online network, blended"
    uses_view = True
    parameter_constraints = {
        **FillMethod.parameter_constraints,
        "network": InstanceOf(str, os.PathLike, "mocapfill.nn.modelfile:TrainedModel",
                              what="'shipped', a TrainedModel or a model file") | None,
        "model": InstanceOf(OnlineBlendModel) | None,
    }

    def __init__(self, max_gap: float | None = None, edges: str = "leave", network="shipped",
                 model: OnlineBlendModel | None = None) -> None:
        super().__init__(max_gap, edges)
        self.network = network
        self.model = model

    def _fill(self, positions, fill_mask, rate, view: TakeView) -> Filled:
        """The stream over the take, with its note on the network and each member's share of the
        weight of the samples asked for (a take with nothing to fill runs no stream: neither)."""
        stream = OnlineBlend(view.labels, rate, self.network, self.model)
        weight = dict.fromkeys(stream.members, 0.0)
        out = np.empty_like(positions)
        for t, frame in enumerate(positions):
            out[t] = stream.step(frame)
            if stream.weights:  # the members' weight over the samples asked for
                asked = fill_mask[t, ~np.isfinite(frame).all(axis=1)]
                for m, w in stream.weights.items():
                    weight[m] += float(w[asked].sum())
        total = sum(weight.values())
        shares = {m: round(v / total, 4) for m, v in weight.items()} if total > 0 else {}
        return Filled(out, notes=(stream.note,) if stream.note else (), shares=shares)


@dataclass(frozen=True)
class OnlineSamples:
    """What fitting the online blend needs of one corrupted take, over its removed samples: their
    (samples, FEATURES) and each member's errors (samples, 3) mm (NaN where it had no estimate),
    as vectors, so that a blend's error, the weighted sum, can be scored."""

    features: np.ndarray
    errors: Mapping[str, np.ndarray]


def online_samples(truth: Motion, mask: np.ndarray, network="shipped") -> OnlineSamples:
    """Stream ``truth`` with ``mask``'s samples removed through :class:`OnlineBlend` (its fillable
    points, mm) and keep, for every removed sample, its features and each member's error."""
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
    """The blend's error (samples, 3) mm on ``d``'s samples (NaN where no member had an estimate)."""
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
    ValueError when every set is."""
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
