"""The default fill: every method that can fill a gap fills it, and their estimates are
blended with weights measured for that kind of gap, on validation takes and on the take itself.

Why a blend: no single method is best everywhere. Rigid-body fills are the most accurate
where three donors are seen through the gap, splines on short gaps, PCA and the network on
long gaps where many markers are gone; and where two good methods err independently their
inverse-variance average beats both. The weights are 1/σ² with σ the RMSE each method had,
on complete validation takes with simulated gaps, for gaps of that length bin (of the gap's
duration, in frames at the validation takes' 120 Hz) and that share of markers missing during
the gap (``benchmarks/fit_auto.py`` measures them into
``data/models/auto-weights.json``; the test take 85_02 is not among the validation takes).
A method is a candidate for a gap only if its validation error for that kind of gap is
known; the pretrained network only where the take holds the model's markers at its rate.

Validation takes are not the user's take, so each σ is also measured on the take: copies of
its own gaps, shifted in time onto observed samples of the same markers (a gap at one end of
the take: to the other end, its evidence kept apart; a long gap without room: onto another
marker, counted half, and spread over extra probes so that none leaves the frames of a long
occlusion all but bare), are cut into it (``probes`` times), every method fills those probe
gaps, and the take's own squared errors update the validation σ² (which counts as
``prior_samples`` coordinates of evidence). A method that suits this take's motion thus gains
weight on it. Each gap's σ also draws on the copies of that gap alone (``GAP_PRIOR``), a
long gap's rigid σ on how rigid its marker and donors are in the take and its PCA σ on how
well the donors predict the marker there (held out), by as many frames as each measure saw. Where one method's estimate of a long gap strays from the others' far
beyond what their σ allow, its σ is raised to what explains it (``AutoFill._consistent``): a
σ is of a kind of gap, and on one gap a method can fail far beyond it.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from functools import partial
from importlib.resources import files
from pathlib import Path

import numpy as np

from ..errors import MarkerSetMismatch
from ..gaps import runs
from ..motion import Motion
from .base import FillMethod, FillResult
from .parallel import run_all

LENGTH_BINS = (1, 6, 16, 41, 101, 301, 10**9)  # frames at 120 Hz: [1,6), [6,16), ... (to 50 ms, 125 ms, ...)
# The rate the weights were measured at: a gap's length bin is of its duration in frames at
# this rate, so that a 10-frame gap at 30 Hz counts as the 1/3 s it is (benchmarks/rate_kinds.py).
WEIGHTS_RATE = 120.0
CROWD_BINS = (0.0, 0.1, 0.3, 1.01)  # share of the other markers missing during the gap
SEEN_BINS = (0.0, 0.6, 0.9, 1.01)  # share of the take's frames in which the gap's marker is observed
CLASSICAL = ("spline", "pca", "kalman", "rigid", "pattern")
ALL_GAPS = (-1, -1, -1)  # the weights' key for a method's error over all gaps
# Per crowd bin: candidates within this factor of the best σ are blended, the others dropped
# (1: the best method alone; inf: all, by 1/σ²). Chosen jointly on validation takes by
# benchmarks/choose_blend.py; where few other markers are missing, one method is usually
# clearly right for the gap (a rigid body, a spline), where more are, errors average out,
# and where most are, the methods far behind the best only add their bias.
RIGIDITY_FLOOR_CM = 0.05  # a rigid body is never trusted beyond half a millimetre
BLEND_WITHIN = (2.0, float("inf"), 2.0)
# The take's rigidity measure of a long gap's marker and donors, scaled by RIGIDITY_SCALE, is
# pooled with the rigid σ of the gap's kind (AutoFill.rigidity_pooled; the measure sees the
# frames around the gap, not the gap). 0.6 since the rigid fill places a long gap's marker by
# its donors' shape and errs less against the same measure (fill.rigid.placed_by_shape; of
# 0.5-1.25 on six validation sets, benchmarks/blend_stage.py; 1 before).
RIGIDITY_SCALE = 0.6
# Likewise PCA's estimate of a long gap is weighed by how well the gap's donors predict its
# marker in this take (PCAFill.predictability_, held out), scaled by this (None: not used;
# chosen on validation takes, benchmarks/take_probes.py).
PREDICTABILITY_SCALE: float | None = 0.75
# Both measures see the frames around a gap, not the gap: the longer the gap against the frames
# its marker is seen, the more the fill errs against the measure (poses further from any seen;
# a short gap's fill is joined to the samples at its ends). Each is multiplied by
# (gap length / frames seen)^β, β fitted on validation gaps (benchmarks/measure_calibration.py)
# and kept on how the blend fills (benchmarks/take_probes.py, benchmarks/blend_stage.py).
MEASURE_SLOPES: dict[str, float] = {"pca": 0.62, "rigid": 0.46}
# A long gap's estimate that strays from the other methods' blend by more than CONSENSUS times
# the distance their σ allow, and from CONSENSUS_ODDS of them pairwise, has its σ raised to
# explain it (AutoFill._consistent); gaps of length bin CONSENSUS_FROM_BIN (41 frames at 120 Hz)
# or longer. Chosen on validation takes, benchmarks/take_probes.py (also --short-set).
# A method whose σ on the gap rests on the gap's own copies (GAP_PRIOR coordinates or more) is
# not raised: that σ is the gap's, not its kind's, and methods that agree with each other there
# may share a failure (AutoFill(consensus_evidenced=False): the check as before).
CONSENSUS = 2.0
CONSENSUS_ODDS = 2
CONSENSUS_FROM_BIN = 3
# A gap's own copies (same marker, same length) are evidence on that gap's σ alone, against
# the σ of its kind counted as GAP_PRIOR coordinates (AutoFill._gap_sigma; benchmarks/take_probes.py).
GAP_PRIOR = 100.0
# Share of the take's gaps each probe copies (AutoFill.probe_copies); benchmarks/take_probes.py.
PROBE_SHARE = 1.0
# A gap this long (frames) with no room for a copy on its own marker is copied onto another.
OTHER_MARKER_FROM = 41
# Such a copy asks a less similar question than one on the gap's own marker: its squared
# errors count this much per coordinate (benchmarks/take_probes.py, validation).
OTHER_MARKER_WEIGHT = 0.5
# A probe's copies on other markers take at most this share of the markers seen at any frame
# (at least one): placed together, the copies of a long occlusion in a short take land at its
# own frames and leave nothing seen there. The rest go to extra probes, which fill at most
# EXTRA_PROBE_FRAMES frames in all (None: all in one probe, the earlier behaviour).
OTHER_MARKER_SHARE: float | None = 0.1
EXTRA_PROBE_FRAMES = 20_000


#: What a member's fill of the take leaves on it for the blend to read (fill.rigid, fill.pca).
_MEASURE_ATTRIBUTES = ("rigidity_", "rigidity_frames_", "predictability_", "predictability_frames_")


def _member_fill(method: FillMethod, motion: Motion, only: np.ndarray | None, copies):
    """One member's fill (mm): of the whole take, with the measures it took there (a copy, as
    the fill may run in another process), or of a probe's ``copies`` alone, one array each."""
    est = AutoFill._run(method, motion, only)
    if copies is None:
        return est, {a: copy.deepcopy(getattr(method, a)) for a in _MEASURE_ATTRIBUTES if hasattr(method, a)}
    return [est[a:b, p].copy() for p, a, b, *_ in copies]


def _mask_of(shape: tuple[int, int], copies) -> np.ndarray:
    mask = np.zeros(shape, dtype=bool)
    for p, a, b, *_ in copies:
        mask[a:b, p] = True
    return mask


def at_edge(a: int, b: int, n_frames: int) -> bool:
    """Whether the gap [a, b) reaches one end of the take (not both): it is extrapolated, not bridged."""
    return (a == 0) != (b == n_frames)


def length_bin(length: int) -> int:
    return int(np.searchsorted(LENGTH_BINS, length, side="right") - 1)


def crowd_bin(share: float) -> int:
    return int(np.searchsorted(CROWD_BINS, share, side="right") - 1)


def gap_kind(missing: np.ndarray, p: int, a: int, b: int, rate: float = WEIGHTS_RATE) -> tuple[int, int, int]:
    """(length bin, crowd bin, seen bin) of the gap [a, b) of point p in a (frames, points)
    mask of a take at ``rate`` Hz. The last says how much of the take a per-take model (PCA,
    Kalman, pattern) has to learn this marker from: a 5 s gap in a 7 s take is another problem than in a 40 s one."""
    others = np.delete(missing[a:b], p, axis=1)
    share = float(others.mean()) if others.size else 1.0
    seen = 1.0 - float(missing[:, p].mean())
    return (length_bin(max(1, int(round((b - a) * WEIGHTS_RATE / rate)))), crowd_bin(share),
            int(np.searchsorted(SEEN_BINS, seen, side="right") - 1))


@dataclass(frozen=True)
class Weights:
    """σ (cm) per method and gap kind; a missing entry means 'not a candidate there'."""

    sigma: dict[str, dict[tuple[int, ...], float]]
    source: str = ""

    def to_dict(self) -> dict:
        return {"length_bins": list(LENGTH_BINS), "crowd_bins": list(CROWD_BINS), "seen_bins": list(SEEN_BINS),
                "source": self.source,
                "sigma_cm": {m: {",".join(map(str, k)): v for k, v in d.items()} for m, d in self.sigma.items()}}

    @classmethod
    def from_dict(cls, d: dict) -> "Weights":
        if (tuple(d["length_bins"]), tuple(d["crowd_bins"]), tuple(d.get("seen_bins", ()))) != \
                (LENGTH_BINS, CROWD_BINS, SEEN_BINS):
            raise ValueError("weights were measured with other gap bins")
        sigma = {m: {tuple(int(x) for x in k.split(",")): float(v) for k, v in t.items()}
                 for m, t in d["sigma_cm"].items()}
        return cls(sigma, d.get("source", ""))


def shipped_weights() -> Weights | None:
    path = files("mocapfill") / "data" / "models" / "auto-weights.json"
    if not path.is_file():
        return None
    return Weights.from_dict(json.loads(path.read_text()))


def shipped_model_path() -> Path | None:
    path = files("mocapfill") / "data" / "models" / "lstm-cmu41.pt"
    return Path(str(path)) if path.is_file() else None


class AutoFill(FillMethod):
    name = "auto"
    summary = "the default: each gap filled by every method that can, blended by their measured accuracy"

    def __init__(self, max_gap: float | None = None, edges: str = "leave", model=None, weights: Weights | None = None,
                 use_network: bool = True, probes: int = 2, prior_samples: float = 300.0, seed: int = 0,
                 blend_within: float | tuple[float, ...] = BLEND_WITHIN, rigidity: bool = True,
                 rigidity_scale: float = RIGIDITY_SCALE, probe_share: float = PROBE_SHARE,
                 other_marker_from: int | None = OTHER_MARKER_FROM, other_marker_weight: float = OTHER_MARKER_WEIGHT,
                 rigidity_pooled: bool = True, kinds_in_time: bool = True, edge_probes: bool = True,
                 consensus: float | None = CONSENSUS, gap_prior: float | None = GAP_PRIOR,
                 other_marker_share: float | None = OTHER_MARKER_SHARE,
                 extra_probe_frames: int = EXTRA_PROBE_FRAMES, progress: bool = False,
                 predictability: float | None = PREDICTABILITY_SCALE,
                 consensus_evidenced: bool = True, measure_slopes: dict[str, float] | None = None,
                 jobs: int | None = None) -> None:
        super().__init__(max_gap, edges)
        # a long gap's rigid estimate is weighed by how rigid its marker and donors are in
        # this take (RigidFill.rigidity_), not by the σ of rigid fills of that kind of gap
        # elsewhere: whether a marker has a rigid body to ride on is a property of the
        # marker, the same at any gap length (benchmarks/choose_blend.py, validation).
        # Pooled (rigidity_pooled): the measure counts as 3 coordinates of evidence per frame
        # it saw against prior_samples of the kind's σ; in a short take it sees little of
        # the motion and rated a 30-marker occlusion's donors at a few mm where the rigid fill
        # erred by 3 cm (benchmarks/take_probes.py).
        self.rigidity = rigidity
        self.predictability = predictability  # scale of PCA's per-gap measure; None: not used
        self._measures: dict[str, tuple[float, dict, dict]] = {}  # method -> (scale, measure, frames seen)
        self.rigidity_scale = rigidity_scale
        self.blend_within = tuple(blend_within) if isinstance(blend_within, (tuple, list)) else \
            (float(blend_within),) * (len(CROWD_BINS) - 1)
        self.probes = probes
        self.progress = progress  # a progress bar on stderr
        self.probe_share = probe_share
        self.other_marker_from = other_marker_from
        self.other_marker_share = other_marker_share
        self.extra_probe_frames = extra_probe_frames
        self.rigidity_pooled = rigidity_pooled
        # each gap's σ also draws on its own copies: whether a rigid body or PCA suits this
        # marker is a property of the marker, which the kind's σ averages away
        self.gap_prior = gap_prior
        self._gap_evidence: dict[str, dict[tuple[int, int], list[float]]] = {}  # (column, start) -> [Σe², n]
        self.consensus = consensus  # None: every method keeps its σ whatever the others say (_consistent)
        self.consensus_evidenced = consensus_evidenced  # a σ resting on the gap's own copies is not raised
        # method -> β: a long gap's measure times (gap length / frames its marker is seen)^β
        self.measure_slopes = dict(MEASURE_SLOPES if measure_slopes is None else measure_slopes)
        self.edge_probes = edge_probes
        self.kinds_in_time = kinds_in_time  # False: length bins in the take's frames, whatever its rate
        self.other_marker_weight = other_marker_weight
        self.prior_samples = prior_samples
        self.seed = seed
        self.weights = weights or shipped_weights()
        if self.weights is None:
            raise ValueError("no fill weights found (data/models/auto-weights.json); run benchmarks/fit_auto.py")
        self.model_source = model if model is not None else (shipped_model_path() if use_network else None)
        self._model = None
        self.use_network = use_network
        self.jobs = jobs  # processes for the members' fills (None: every core; fill.parallel)
        self.used: dict[str, float] = {}  # method -> share of filled samples it contributed to (by weight)
        self.why: list[str] = []

    def _network(self, motion: Motion):
        """The network fill if the take suits the model (markers, rate), with the reason if not."""
        from .network import NetworkFill

        if not self.use_network or self.model_source is None or "lstm" not in self.weights.sigma:
            return None, "no pretrained network"
        if self._model is None:
            from ..nn.modelfile import TrainedModel, load_model

            src = self.model_source
            self._model = src if isinstance(src, TrainedModel) else load_model(src)
        method = NetworkFill(self._model, edges="fill")
        if abs(motion.rate - self._model.rate) > 1e-6:
            return None, f"the network was trained at {self._model.rate:g} Hz, the take is {motion.rate:g} Hz"
        try:
            from ..nn.training import match_markers

            match_markers(motion, self._model.labels)
        except MarkerSetMismatch as exc:
            return None, f"the network's markers do not match the take ({exc.detail[:120]})"
        return method, "the take holds the network's markers"

    def transform(self, motion: Motion, only: np.ndarray | None = None) -> FillResult:
        from . import get_method

        self.used, self.why = {}, []
        # members fill gaps at the take's ends too: probes copy them, and edges="fill" blends them
        candidates: dict[str, FillMethod] = {m: get_method(m, edges="fill") for m in CLASSICAL if m in self.weights.sigma}
        network, why = self._network(motion)
        self.why.append(f"network: {'used' if network else 'not used'} ({why})")
        if network is not None:
            candidates["lstm"] = network
        probes = [copies for copies in self.probe_copies(motion) if copies]
        from tqdm import tqdm

        # every method fills the take and each probe of it: minutes for a long take
        with tqdm(total=len(candidates) * (1 + len(probes)), desc="filling", unit="fill", leave=False,
                  disable=not self.progress) as bar:
            # every member on the take, then on each probe (only the probe's copies): independent
            # fills, run in worker processes (fill.parallel), in a fixed order so that the
            # result does not depend on how many
            names = list(candidates)
            masks = [_mask_of(motion.missing.shape, copies) for copies in probes]
            corrupted = [motion.with_positions(np.where(mask[..., None], np.nan, motion.positions)) for mask in masks]
            tasks = [partial(_member_fill, candidates[n], motion, None, None) for n in names]
            tasks += [partial(_member_fill, candidates[n], corrupted[k], masks[k], copies)
                      for k, copies in enumerate(probes) for n in names]
            results = run_all(tasks, self.jobs, bar.update)
            self._estimates = {}
            for n, (est, measures) in zip(names, results[:len(names)]):
                self._estimates[n] = est
                for attr, value in measures.items():  # set in the worker that ran the fill
                    setattr(candidates[n], attr, value)
            probe_fills = [dict(zip(names, results[len(names) * (k + 1):len(names) * (k + 2)]))
                           for k in range(len(probes))]
            # per method, a measure of each long gap taken on the take (mm) and the frames it saw,
            # with the scale that makes it a σ: how rigid the marker and its donors are, how
            # well the donors predict the marker (fill.rigid, fill.pca)
            self._measures = {}
            if self.rigidity and "rigid" in candidates:
                rigid = candidates["rigid"]
                self._measures["rigid"] = (self.rigidity_scale, dict(rigid.rigidity_), dict(rigid.rigidity_frames_))
            if self.predictability is not None and "pca" in candidates:
                pca = candidates["pca"]
                self._measures["pca"] = (self.predictability, dict(pca.predictability_), dict(pca.predictability_frames_))
            self._kind_rate = motion.rate if self.kinds_in_time else WEIGHTS_RATE
            self._sigma = self._take_sigma(motion, candidates, probes, masks, probe_fills)
        self._fillable_columns = np.flatnonzero(motion.fillable)
        result = super().transform(motion, only)
        return FillResult(result.motion, result.filled, result.left, self.name)

    @staticmethod
    def _run(method: FillMethod, motion: Motion, only: np.ndarray | None = None) -> np.ndarray:
        return method.fit([motion]).transform(motion, only).motion.in_units("mm").positions

    def probe_masks(self, motion: Motion) -> list[np.ndarray]:
        """The samples each probe cuts (``probe_copies``), as (frames, points) masks."""
        return [_mask_of(motion.missing.shape, copies) for copies in self.probe_copies(motion)]

    def probe_copies(self, motion: Motion) -> list[list[tuple[int, int, int, int, int, int]]]:
        """Per probe, (point, start, stop) of each copy and (point, start, stop) of its source
        gap: copies of the take's own gaps, each on its own marker, shifted in time to samples
        that are observed (a gap at one end of the take: to the other end); where a long gap
        has no room on its marker, on another marker.

        One shift per probe for every gap keeps the pattern's structure: an occlusion of 30
        markers stays one of the same 30 markers, and each copy asks the method to fill the
        same marker, with the same donors, that the real gap does. A copy is kept only whole
        and with an observed frame on either side: one that ran into a real gap would have the
        method fill a longer gap than it is scored for, and would crowd the real gaps around
        it. A long gap (OTHER_MARKER_FROM frames or more) in a short take often has no such
        room on its own marker; it is then copied onto another marker (a random pairing per
        probe), at the shifted frames or its own, which asks a less similar question but keeps
        a method that fails on this take from keeping its validation σ; such copies take at most
        ``other_marker_share`` of the markers seen at any frame, the rest going to extra probes
        (a list of its own each), or the copies of a long occlusion land at its own frames and
        leave next to nothing seen, so that every method that needs other markers looks far
        worse than it is on the real gaps. A gap at one end of the
        take (``edge_probes``) is copied to the other end instead: filling it is extrapolation,
        which a copy inside the take, bridged from both sides, would rate too kindly; its
        evidence is kept apart (``_edge_key``). Copying a random share (``probe_share``) of the
        gaps instead of all was no better (benchmarks/take_probes.py).
        """
        rng = np.random.default_rng(self.seed)
        missing = motion.missing
        n_frames = motion.n_frames
        cols = np.flatnonzero(motion.fillable)
        observed = ~missing & motion.fillable[None, :]
        gaps = [(p, a, b) for p in cols for a, b in runs(missing[:, p])]
        share = self.other_marker_share
        cap = None if share is None else np.maximum(1, np.floor(share * observed.sum(axis=1))).astype(int)
        limit = 1 if cap is None else 1 + self.extra_probe_frames // max(1, self.probes * n_frames)
        out = []
        for _ in range(self.probes):
            shift = int(rng.integers(0, max(1, n_frames)))
            keep = rng.random(len(gaps)) < self.probe_share
            other = dict(zip(cols.tolist(), rng.permutation(cols).tolist()))
            taken = np.zeros_like(missing)
            copies = []

            def fits(q: int, a: int, b: int, taken: np.ndarray = taken) -> bool:
                lo, hi = max(0, a - 1), min(n_frames, b + 1)
                return b <= n_frames and bool(observed[lo:hi, q].all()) and not taken[lo:hi, q].any()

            unplaced = []
            for (p, a, b), kept in zip(gaps, keep):
                a2, b2 = (a + shift, b + shift) if a + shift < n_frames else (a + shift - n_frames, b + shift - n_frames)
                if self.edge_probes and at_edge(a, b, n_frames):  # at the other end: extrapolated too
                    a2, b2 = (n_frames - (b - a), n_frames) if a == 0 else (0, b - a)
                if fits(p, a2, b2):
                    if kept:
                        taken[a2:b2, p] = True
                        copies.append((int(p), a2, b2, int(p), a, b))
                elif kept and self.other_marker_from is not None and b - a >= self.other_marker_from:
                    unplaced.append((p, a, b, a2, b2))
            # no room on its own marker: another marker. A probe's copies on other markers take at
            # most other_marker_share of the markers seen at any frame, the rest going to extra
            # probes; the last one allowed (extra_probe_frames) takes what is left
            rounds = [(copies, taken, np.zeros(n_frames, dtype=int))]  # (copies, cut, other-marker copies per frame)

            def place_elsewhere(q: int, spans, source: tuple[int, int, int]) -> None:
                for r in range(limit):
                    if r == len(rounds):  # a fresh probe, of other-marker copies only
                        rounds.append(([], np.zeros_like(missing), np.zeros(n_frames, dtype=int)))
                    copies_r, taken_r, crowd = rounds[r]
                    for c, d in spans:
                        room = cap is None or r == limit - 1 or bool((crowd[c:d] < cap[c:d]).all())
                        if room and fits(q, c, d, taken_r):
                            taken_r[c:d, q] = True
                            crowd[c:d] += 1
                            copies_r.append((q, c, d) + source)
                            return
                    if r > 0 and not copies_r:  # a fresh probe had no room either: q is not seen there
                        rounds.pop()
                        return

            for p, a, b, a2, b2 in unplaced:
                q = other[int(p)]
                if q != p:
                    place_elsewhere(int(q), ((a2, b2), (a, b)), (int(p), a, b))
            out.extend(r[0] for r in rounds if r[0] or r is rounds[0])
        return out

    @staticmethod
    def _copy_kind(real: np.ndarray, corrupted: np.ndarray, copy: tuple[int, int, int], source: tuple[int, int, int],
                   rate: float = WEIGHTS_RATE):
        """The kind a copy's errors count for: its source gap's, in the take's own gaps. The
        copy's own kind in the probed take is another: its marker is missing for longer, so
        it is seen in less of the take (a 200-frame gap in 810 frames, seen 75 %, has copies
        seen 51 %), and other copies crowd it; counted there, the evidence misses the σ the
        real gap is blended with."""
        return gap_kind(real, *source, rate=rate)

    def _take_sigma(self, motion: Motion, candidates: dict[str, FillMethod], probes: list[list[tuple]],
                    masks: list[np.ndarray], probe_fills: list[dict[str, list[np.ndarray]]]
                    ) -> dict[str, dict[tuple[int, ...], float]]:
        """Each method's σ per kind of gap on this take: the validation σ updated by the
        squared errors of its fills of ``probes`` (``probe_copies``, empty ones left out; ``masks``
        the samples each cuts); ``probe_fills[k][method]`` holds its estimate (mm) of each copy
        of probe k."""
        prior = self.weights.sigma
        acc: dict[str, dict[tuple[int, ...], list[float]]] = {}
        truth = motion.in_units("mm").positions
        cols = np.flatnonzero(motion.fillable)  # kinds count fillable points only, as in _fill
        column = {int(p): j for j, p in enumerate(cols)}
        real = motion.missing[:, cols]
        self._gap_evidence = {}
        for copies, mask, fills in zip(probes, masks, probe_fills):
            cut = (motion.missing | mask)[:, cols]
            kinds = [self._copy_kind(real, cut, (column[p], a, b), (column[p0], a0, b0), self._kind_rate)
                     + self._edge_key(a0, b0, motion.n_frames) for p, a, b, p0, a0, b0 in copies]
            for name in candidates:
                for (p, a, b, p0, a0, _), kind, est in zip(copies, kinds, fills[name]):
                    e = (est - truth[a:b, p]) / 10.0
                    if np.isfinite(e).all():
                        w = 1.0 if p == p0 else self.other_marker_weight
                        for key in (kind, ALL_GAPS):
                            slot = acc.setdefault(name, {}).setdefault(key, [0.0, 0])
                            slot[0] += w * float((e**2).sum())
                            slot[1] += w * e.size
                        if p == p0:  # this gap's own evidence: the same marker, the same length
                            slot = self._gap_evidence.setdefault(name, {}).setdefault((column[p0], a0), [0.0, 0])
                            slot[0] += float((e**2).sum())
                            slot[1] += e.size
        k = self.prior_samples
        sigma: dict[str, dict[tuple[int, ...], float]] = {}
        for name in candidates:
            sigma[name] = {}
            for key, s_val in prior.get(name, {}).items():
                if not self.edge_probes or key == ALL_GAPS:
                    s_sum, n = acc.get(name, {}).get(key, (0.0, 0))
                    sigma[name][key] = float(np.sqrt((s_sum + k * s_val**2) / (n + k)))
                    continue
                # gaps inside the take: the validation σ updated by their copies; gaps at an end:
                # that σ updated by theirs (an end of the take has few gaps, and their copies
                # alone, against the validation σ, are noisy evidence)
                for edge in (0, 1):
                    s_sum, n = acc.get(name, {}).get(key + (edge,), (0.0, 0))
                    s_val = float(np.sqrt((s_sum + k * s_val**2) / (n + k)))
                    sigma[name][key + (edge,)] = s_val
        return sigma

    def _edge_key(self, a: int, b: int, n_frames: int) -> tuple[int, ...]:
        """(1,) for a gap at one end of the take, (0,) inside it, () without edge_probes: the
        take's evidence on extrapolating a marker is kept apart from that on bridging a gap,
        and starts from the σ the latter gives the kind on the take (the validation σ has no
        such split)."""
        return (int(at_edge(a, b, n_frames)),) if self.edge_probes else ()

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float) -> np.ndarray:
        # positions are the fillable points only; the estimates cover every point of the take
        out = np.full_like(positions, np.nan)
        fillable_cols = self._fillable_columns
        missing = ~np.isfinite(positions).all(axis=2)
        frames_seen = np.maximum(1, (~missing).sum(axis=0))  # per point, for the measures' growth
        contribution: dict[str, float] = {}
        for p in np.flatnonzero(fill_mask.any(axis=0)):
            for a, b in runs(fill_mask[:, p]):
                kind = gap_kind(missing, p, a, b, self._kind_rate)
                weights, gaps = {}, {}
                # a kind no validation gap had: each method's overall error
                for key in (kind + self._edge_key(a, b, missing.shape[0]), ALL_GAPS):
                    for name, est in self._estimates.items():
                        sigma = self._sigma.get(name, {}).get(key)
                        scale, values, seen = self._measures.get(name, (1.0, {}, {}))
                        if (p, a) in values and np.isfinite(values[(p, a)]):
                            slope = self.measure_slopes.get(name, 0.0)
                            share = ((b - a) / int(frames_seen[p])) ** slope if slope else 1.0
                            measured = max(scale * share * values[(p, a)] / 10.0, RIGIDITY_FLOOR_CM)
                            if self.rigidity_pooled and sigma is not None:
                                n, k = 3 * seen.get((p, a), 0), self.prior_samples
                                sigma = float(np.sqrt((n * measured**2 + k * sigma**2) / (n + k)))
                            else:
                                sigma = measured
                        if sigma is not None:
                            sigma = self._gap_sigma(name, int(p), int(a), sigma)
                        gap = est[a:b, fillable_cols[p]]
                        if sigma is not None and np.isfinite(gap).all():
                            weights[name], gaps[name] = 1.0 / max(sigma, 1e-3) ** 2, gap
                    if weights:
                        break
                if kind[0] >= CONSENSUS_FROM_BIN:
                    weights = self._consistent(weights, gaps, (int(p), int(a)))
                # Inverse-variance blending assumes unbiased, independent errors; a method far
                # worse than the best one for this kind of gap only adds its bias. Candidates
                # within blend_within x the best σ are blended, the others dropped.
                if weights:
                    best = max(weights.values())
                    factor = self.blend_within[kind[1]]
                    weights = {n: w for n, w in weights.items() if w * factor**2 >= best}
                total = sum(weights.values())
                if total > 0:
                    out[a:b, p] = sum(w * gaps[n] for n, w in weights.items()) / total
                    for name, w in weights.items():
                        contribution[name] = contribution.get(name, 0.0) + (b - a) * w / total
        norm = sum(contribution.values())
        self.used = {k: v / norm for k, v in sorted(contribution.items(), key=lambda kv: -kv[1])} if norm else {}
        return out

    def _gap_sigma(self, name: str, p: int, a: int, sigma: float) -> float:
        """σ of ``name`` on the gap of fillable column p starting at frame a: the σ of its kind
        pooled with the squared errors of the gap's own copies (same marker, same length),
        which count against ``gap_prior`` coordinates of the kind's σ (None: the kind's alone)."""
        if self.gap_prior is None:
            return sigma
        s_sum, n = self._gap_evidence.get(name, {}).get((p, a), (0.0, 0))
        return float(np.sqrt((s_sum + self.gap_prior * sigma**2) / (n + self.gap_prior)))

    def _consistent(self, weights: dict[str, float], gaps: dict[str, np.ndarray],
                    gap: tuple[int, int] = (-1, -1)) -> dict[str, float]:
        """The weights (1/σ², cm⁻²) of one gap's candidates (estimates in mm), with the σ of the
        one method that strays from the others raised to what explains how far it strays.

        The σ are of a kind of gap; on one gap a method can fail far beyond its σ (PCA
        reconstructing a head marker from donors that turn during the gap: 14 cm off where
        its σ said 1.6 cm and the rigid, pattern and network fills agreed within 3 cm). Were
        the estimates unbiased with these σ, a method's mean squared distance from the
        others' blend would be about its σ² plus the blend's. The method furthest beyond
        ``consensus``² times that, if it is also that far (pairwise) from at least
        CONSENSUS_ODDS others, gets as σ² the distance less the blend's σ². Far from one
        other only, it may be the right one of the two (a rigid fill and PCA erring in
        opposite ways average well); one method at most per gap, since methods that share a
        failure (two that follow the same wrong donors) can outvote the right one. For the
        same reason a method whose σ on ``gap`` ((column, start)) rests on the gap's own copies
        is not raised (``consensus_evidenced``): that σ was measured on this marker at this
        length, and on 135_02's wrist PCA, 1.8 cm off, was outvoted by the Kalman and pattern
        fills, 8-10 cm off together (benchmarks/take_probes.py, ``--long-set``).
        """
        if self.consensus is None or len(weights) < 3:
            return weights
        c2 = self.consensus**2
        worst, worst_z, raised = None, 1.0, 0.0
        for m in weights:
            at_odds = sum(float(np.mean((gaps[m] - gaps[n]) ** 2)) / 100.0 > c2 * (1.0 / weights[m] + 1.0 / weights[n])
                          for n in weights if n != m)
            if at_odds < CONSENSUS_ODDS or self._evidenced(m, gap):
                continue
            total = sum(v for n, v in weights.items() if n != m)
            others = sum(v * gaps[n] for n, v in weights.items() if n != m) / total
            d2 = float(np.mean((gaps[m] - others) ** 2)) / 100.0  # mm² -> cm²
            z = d2 / (c2 * (1.0 / weights[m] + 1.0 / total))
            if z > worst_z:
                worst, worst_z, raised = m, z, d2 - 1.0 / total
        if worst is None:
            return weights
        return {**weights, worst: 1.0 / max(raised, 1.0 / weights[worst])}

    def _evidenced(self, name: str, gap: tuple[int, int]) -> bool:
        """Whether ``name``'s σ on ``gap`` rests on the gap's own copies at least as much as on
        its kind's σ (``_gap_sigma``)."""
        if not self.consensus_evidenced or self.gap_prior is None:
            return False
        return self._gap_evidence.get(name, {}).get(gap, (0.0, 0))[1] >= self.gap_prior

    def fit_transform(self, motion: Motion, only: np.ndarray | None = None) -> FillResult:
        return self.transform(motion, only)
