"""The online default's weights and their file: what the weights read of each missing sample
(:data:`FEATURES`), the kinds of sample (:func:`kind_index`), :class:`OnlineBlendModel` and the
blend of the members' estimates by it (:func:`blend_estimates`).

Per missing sample, everything the weights read is known at that frame (:data:`FEATURES`): how
long the marker has been missing, how many others are missing with it, how steady the causal
member's donors' distances to it were, how far the network's reconstruction was from the
marker where it was last seen and, over every frame so far that saw the marker, how far it
usually is (a take the network knows badly shows there), how far it is from the markers seen in
this frame (with most markers gone it can lose the pose entirely, and shows it there too), and
how far the other members' estimates are from the causal one. The samples fall into kinds by
the time missing and the crowd (the gap kinds' bins, ``fills.kinds``); within a kind each other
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

Its own module: what a file holds and how a frame's estimates are combined, apart from the
stream that makes the estimates (:mod:`mocapfill.ensemble.online`) and the fit
(:mod:`mocapfill.ensemble.online_fit`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..fills.kinds import GAP_KINDS
from ..io.jsonfile import model_body, model_envelope, read_model_json, write_model_json
from ..shipped import ONLINE_BLEND, shipped_file

FORMAT = "mocapfill-online-blend"
#: 2: weights per set of members (the PCA joined); version 1 weighed the network alone.
VERSION = 2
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
    other member NaN.

    Examples
    --------
    >>> import numpy as np
    >>> for_members(["causal", "pca"], np.ones((1, len(FEATURES))))[0].tolist()  # the network's blanked
    [1.0, 1.0, 1.0, nan, nan, nan, nan, 1.0]
    """
    absent = [FEATURES.index(f) for m, names in MEMBER_FEATURES.items() if m not in members for f in names]
    if not absent:
        return features
    out = np.array(features, np.float64)
    out[:, absent] = np.nan
    return out


def kind_index(features: np.ndarray) -> np.ndarray:
    """Each sample's kind (samples,): its time missing in ``GAP_KINDS.length_bins`` (as if the gap
    ended now) by the crowd in ``GAP_KINDS.crowd_bins``, the bins the offline blend's probes use.

    Examples
    --------
    >>> import numpy as np
    >>> f = np.zeros((2, len(FEATURES)))
    >>> f[:, 0] = np.log([0.05, 10.0])                     # missing for 0.05 s and for 10 s, alone
    >>> kind_index(f).tolist()
    [3, 15]
    """
    f = np.asarray(features, np.float64)
    frames = np.maximum(1, np.round(np.exp(f[:, 0]) * GAP_KINDS.reference_rate))
    length = np.clip(np.searchsorted(_LENGTH_BINS, frames, side="right") - 1, 0, N_LENGTHS - 1)
    crowd = np.clip(np.searchsorted(_CROWD_BINS, f[:, 1], side="right") - 1, 0, N_CROWDS - 1)
    return length * N_CROWDS + crowd


def design(features: np.ndarray) -> np.ndarray:
    """The weight's columns within a kind, from (samples, FEATURES): a constant and the measures
    (a measure not known counts as 0, log1p of 0 mm).

    Examples
    --------
    >>> import numpy as np
    >>> design(np.full((1, len(FEATURES)), np.nan)).tolist()   # the constant, and no measure known
    [[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
    """
    z = np.nan_to_num(np.asarray(features, np.float64), nan=0.0)
    return np.column_stack([np.ones(len(z)), z[:, 2:]])


_LENGTH_BINS = np.asarray(GAP_KINDS.length_bins, np.float64)  # as arrays once: a stream bins every frame
_CROWD_BINS = np.asarray(GAP_KINDS.crowd_bins, np.float64)
N_LENGTHS = len(GAP_KINDS.length_bins) - 1
N_CROWDS = len(GAP_KINDS.crowd_bins) - 1
SHAPE = (N_LENGTHS * N_CROWDS, len(FEATURES) - 1)  # the coefficients: per kind, per column of design


def member_set(members) -> str:
    """The key of a set of members: their names in :data:`MEMBERS` order, joined by '+'.

    Examples
    --------
    >>> member_set(["lstm", "causal"])
    'causal+lstm'
    """
    return "+".join(m for m in MEMBERS if m in members)


@dataclass(frozen=True, eq=False)
class OnlineBlendModel:
    """Per set of members (:func:`member_set`, the causal one and at least one other), the other
    members' weights per kind of sample (:func:`kind_index`): member k's is ``design(features) @
    coefficients[set][k, kind]``, clipped to [0, 1] and scaled down with the others' where they
    sum past 1; the causal member has the rest. A kind with no training samples has
    coefficients 0: all to the causal member. A set not fitted gives its samples to the causal
    member. A card says what it was fitted on.

    Examples
    --------
    >>> import numpy as np
    >>> OnlineBlendModel({}).weights(["causal", "pca"], np.zeros((2, len(FEATURES)))).tolist()  # no set fitted
    [[0.0], [0.0]]
    >>> sorted(shipped_online_blend().coefficients)
    ['causal+lstm', 'causal+pca', 'causal+pca+lstm']
    """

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

    def body(self) -> dict:
        """What an online blend file holds inside its envelope (``io.jsonfile.model_envelope``)."""
        return {"features": list(FEATURES),
                "length_bins": list(GAP_KINDS.length_bins), "crowd_bins": list(GAP_KINDS.crowd_bins),
                "coefficients": {k: v.tolist() for k, v in self.coefficients.items()}, "card": dict(self.card)}

    def to_dict(self) -> dict:
        return model_envelope(FORMAT, VERSION, self.body())

    @classmethod
    def from_dict(cls, d: Mapping, source: str = "online blend file") -> "OnlineBlendModel":
        """The weights a file's JSON holds; ValueError naming ``source`` unless it is of this
        format and version (``io.jsonfile.model_body``) and a body :meth:`from_body` takes."""
        return cls.from_body(model_body(d, FORMAT, VERSION, "online blend file", source), source)

    @classmethod
    def from_body(cls, d: Mapping, source: str = "online blend file") -> "OnlineBlendModel":
        """The weights of a file's body (its envelope checked and taken off); ValueError naming
        ``source`` for other features or bins than this mocapfill computes, or coefficients of the
        wrong shape or not finite.

        Examples
        --------
        >>> from mocapfill.ensemble.online_model import OnlineBlendModel
        >>> OnlineBlendModel.from_body({"features": []}, "o.json")
        Traceback (most recent call last):
        ...
        ValueError: o.json: an online blend of another version than this mocapfill reads
        """
        listed = {k: tuple(v) if isinstance(v, (list, tuple)) else None
                  for k, v in ((k, d.get(k, ())) for k in ("features", "length_bins", "crowd_bins"))}
        if listed["features"] != FEATURES or listed["length_bins"] != GAP_KINDS.length_bins \
                or listed["crowd_bins"] != GAP_KINDS.crowd_bins:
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
        write_model_json(path, FORMAT, VERSION, self.body(), overwrite)

    @classmethod
    def load(cls, path: str | Path) -> "OnlineBlendModel":
        return cls.from_body(read_model_json(path, FORMAT, VERSION, "online blend file"), str(path))


def shipped_online_blend() -> OnlineBlendModel:
    """The weights ``fill --online`` uses unless given others (``data/models/online-blend.json``).

    Examples
    --------
    >>> sorted(shipped_online_blend().coefficients)
    ['causal+lstm', 'causal+pca', 'causal+pca+lstm']
    """
    return OnlineBlendModel.load(shipped_file(ONLINE_BLEND))


def blend_estimates(model: OnlineBlendModel, values: Mapping[str, np.ndarray], features: np.ndarray
                    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(the blend (samples, 3), each member's weight (samples,)) from the members' estimates
    (samples, 3) (NaN where a member has none) and the samples' (samples, FEATURES): where the
    causal member and others have one, the model's weights for that set; where one member has,
    that one; where none has, NaN.

    Examples
    --------
    >>> import numpy as np
    >>> values = {"causal": np.array([[0.0, 0, 0], [1, 1, 1]]), "pca": np.array([[2.0, 2, 2], [np.nan] * 3])}
    >>> out, weights = blend_estimates(OnlineBlendModel({}), values, np.zeros((2, len(FEATURES))))
    >>> out.tolist(), {m: w.tolist() for m, w in weights.items()}
    ([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], {'causal': [1.0, 1.0], 'pca': [0.0, 0.0]})
    """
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
