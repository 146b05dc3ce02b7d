"""The online default (``fill --online``): the members that can run causally, blended sample by
sample with weights fitted to minimise the blend's error.

The members: ``causal`` (:class:`~mocapfill.fills.causal.CausalFiller`: the marker carried from
where it was last seen by the steadiest markers seen then and now), ``pca`` (:class:`~mocapfill.
fills.causal_pca.CausalPCA`: the frame's missing markers from all it sees, by the correlations of
the frames just before it) and ``lstm`` (the shipped network run online,
:class:`~mocapfill.nn.inference.OnlineFiller`, joined to where the marker was last seen; only
where the take holds the network's markers at its rate). They fail in different places:
carrying drifts as an occlusion goes on and joints bend; the recent correlations know only the
last seconds' motion; the network errs by what it does not know of this performer, which it
shows on the markers it can see.

This module is the stream (:class:`OnlineBlend`) and the fill that runs it over a take
(:class:`OnlineBlendFill`); the weights and their file are :mod:`mocapfill.ensemble.online_model`,
their fit :mod:`mocapfill.ensemble.online_fit`.
"""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np

from ..fills.base import FillMethod
from ..fills.results import Filled, TakeView
from ..fills.causal import CausalFiller
from ..fills.causal_pca import CausalPCA
from ..fills.params import InstanceOf
from ..motion import Motion
from ..nn.inference import OnlineFiller
from ..nn.markers import match_markers
from ..nn.modelfile import TrainedModel, load_model
from ..nn.network_fill import network_mismatch
from ..shipped import LSTM, shipped
from .online_model import FEATURES, MEMBERS, OnlineBlendModel, blend_estimates, shipped_online_blend

#: Steps the network takes through the stream's first frame before the stream (``OnlineFiller.prime``).
#: From a zero state it placed the markers not yet seen at 20 % random gaps (the six subjects'
#: 12 s takes less the ballet, which it does not know, seeds 0-2, 2026-12-24) 3.88 / 5.04 / 5.82 /
#: 3.95 / 5.72 / 9.83 cm off (02_01, 85_02, 85_12, 135_02, HDM bd, HDM dg; RMSE per coordinate),
#: primed with 30 steps 3.20 / 4.76 / 4.95 / 3.74 / 3.98 / 9.25, and with 120 the same to 0.01 cm:
#: its state has settled by then. 30 steps of the shipped network take about 6 ms, once; the
#: offline pass's warm-up (``nn.inference.WARMUP``, 120 frames) would hold a live stream's first
#: frame about 20 ms, over two 120 Hz frames, for no measured gain.
PRIME_FRAMES = 30


def _log_mm(x) -> np.ndarray:
    """log(1 + x/mm): finite at 0, about log x for the distances that matter."""
    return np.log1p(np.asarray(x, np.float64))


def online_network(labels: Sequence[str], rate: float, network="shipped"):
    """(model, the stream's point of each of its markers) where ``network`` (``"shipped"``, a
    model file, a ``TrainedModel``, None) suits points ``labels`` at ``rate``, else (None, why).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path())
    >>> (model, points), why = online_network(take.labels, take.rate)
    >>> why, len(points)
    ("the take holds the network's markers", 41)
    >>> online_network(take.labels, 60.0)[1]
    'the network was trained at 120 Hz, the take is 60 Hz'
    """
    if network is None:
        return None, "no network"
    if isinstance(network, str) and network == "shipped":
        network = shipped(LSTM)
        if network is None:
            return None, "no shipped network"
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
    only with ``edges="fill"`` and only where the network knows the marker.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 120)
    >>> pos = take.positions.copy()
    >>> pos[50:60, 4] = np.nan
    >>> result = OnlineBlendFill(network=None).fit_transform(take.with_positions(pos))  # the causal fill and PCA
    >>> result.n_filled, result.method
    (10, 'online')
    """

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
