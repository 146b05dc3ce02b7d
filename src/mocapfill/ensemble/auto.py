"""The default fill: every method that can fill a gap fills it, and their estimates are blended
by a fitted model of each one's error on that gap.

Why a blend: no single method is best everywhere. Rigid-body fills are the most accurate where
three donors are seen through the gap, splines on short gaps, PCA and the network on long gaps
where many markers are gone; and where two good methods err independently their weighted mean
beats both. Two stages, each public:

1. :meth:`AutoFill.estimate` has every member fill the take, and fill probes of it: copies of
   the take's own gaps cut into its observed samples (:mod:`mocapfill.ensemble.probes`), where the
   truth is known. It returns the members' estimates and, per gap, the features a blend may
   use (:data:`mocapfill.ensemble.blend.FEATURES`).
2. :func:`mocapfill.ensemble.blend.blend` weighs each gap's estimates by the :class:`BlendModel`'s
   prediction of each member's error there, a model fitted on gaps simulated in complete takes
   (:meth:`AutoFill.fit_blend`, ``mocapfill fit-blend``); the package ships one (``data/models/blend.json``,
   its card in ``blend.md``).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Sequence

import numpy as np

from ..corruption import LONG_GAP_MARGIN_S, apply_mask, long_gap_frames, training_masks
from ..gaps import gap_arrays
from ..motion import Motion
from ..fill import METHODS
from ..fill.base import FillMethod, FillResult, learn_distances
from ..fill.params import InstanceOf, Interval
from ..fill.kinds import GAP_KINDS
from ..fill.parallel import one_thread, progress_disabled, run_all
from ..fill.similar import CORPUS, corpus_note
from ..nn.bidir_fill import BidirFill
from ..nn.network_fill import NetworkFill, markers_mismatch, network_mismatch
from ..shipped import BIDIR, LSTM, shipped
from .blend import blend
from .blend_model import FEATURES, LOG_FLOOR_CM, BlendModel, shipped_blend
from .estimates import Estimates, GapTable
from .blend_fit import training_gaps
from .blend_fit import fit_blend as fit_blend_model
from .probes import Copy, ProbeSettings, probe_copies, probe_mask, probe_window

#: The classical members, in the order they run.
CLASSICAL = ("spline", "pca", "kalman", "rigid", "pattern", "similar", "pma")
#: How the default fill builds a classical member, where not as ``--method`` does: the model
#: averaging on the long gaps only (``fill.averaging``: on every gap it was the slowest member).
MEMBER_PARAMS: dict[str, dict] = {"pma": {"long_gaps_only": True}}
#: The members by how long their fill of a take takes (docs/bench.md), the order their fills of
#: the take start in: the order of the results, and so the fill, does not depend on it.
SLOWEST_FIRST = ("pca", "kalman", "pma", "rigid", "similar", "bidir", "lstm", "pattern", "spline")


@dataclass(frozen=True)
class AutoConfig:
    """The default fill's fixed settings, in one place. None of them is tuned: they came with
    the hand-set blend this fitted one replaced, and what they feed is weighed by the fitted
    model (which learns, for example, how much a probe's evidence is worth)."""

    probes: ProbeSettings = field(default_factory=ProbeSettings)
    #: a copy on another marker than its gap's counts this much per coordinate of evidence
    other_marker_weight: float = 0.5
    #: coordinates of probe evidence at which its weight feature is one half: n / (n + this)
    evidence_half: float = 300.0
    #: the members, where they can fill the take (the network also needs its markers and rate)
    members: tuple[str, ...] = CLASSICAL + ("lstm", "bidir")


CONFIG = AutoConfig()


def _member_fill(method: FillMethod, motion: Motion, only: np.ndarray | None, copies: list[Copy] | None = None,
                 truth_mm: np.ndarray | None = None, samples: tuple[np.ndarray, np.ndarray] | None = None):
    """One member's fill (``method`` fitted on the take): of the whole take, its estimate (mm) of
    the gaps' ``samples`` (points, frames) with what it measured there; or of a probe, per copy
    its squared error against ``truth_mm`` (Σ cm², coordinates; NaN where the copy was not filled
    whole). Only these go back from the worker process the fill ran in."""
    result = method.transform(motion, only)
    est = result.motion.in_units("mm").positions
    if copies is None:
        return est[samples[1], samples[0]], result.measures
    scores = np.empty((len(copies), 2))
    for j, c in enumerate(copies):
        e = (est[c.start:c.stop, c.point] - truth_mm[c.start:c.stop, c.point]) / 10.0
        scores[j] = (float((e**2).sum()), e.size) if np.isfinite(e).all() else (np.nan, e.size)
    return scores


class AutoFill(FillMethod):
    """The default fill.

    Parameters
    ----------
    max_gap, edges
        As every fill method (:class:`FillMethod`).
    network
        The paper's network as a member: ``"shipped"`` (the packaged model), a model file, a
        loaded ``TrainedModel``, or None. It joins only where the take holds the model's markers
        at its rate.
    gap_network
        The offline gap network as a member (:class:`~mocapfill.nn.bidir_fill.BidirFill`, on the
        long gaps only): ``"shipped"``, a gap network file, a loaded ``BidirModel``, or None. It
        joins where the take holds its markers, at any rate. With both None the members are the
        classical fills alone.
    blend
        A fitted :class:`BlendModel` or a blend file (``mocapfill fit-blend``); None: the
        shipped one.
    jobs
        Processes for the members' fills (None: every core). The output is the same for any.
    corpus
        Other takes of the same marker set, whose frames the self-similarity member searches
        beside the take's own (:class:`~mocapfill.fill.similar.SimilarFill`).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.ensemble.auto import AutoFill
    >>> take = read_motion(sample_path())
    >>> pos = take.positions.copy()
    >>> pos[200:260, [5, 6]] = np.nan     # half a second of two markers
    >>> auto = AutoFill(network=None, jobs=1)        # the gap network, not the paper's LSTM
    >>> estimates = auto.estimate(take.with_positions(pos))
    >>> estimates.members, len(estimates.gaps)
    (('spline', 'pca', 'kalman', 'rigid', 'pattern', 'similar', 'pma', 'bidir'), 2)
    >>> result = auto.transform(take.with_positions(pos))
    >>> result.n_filled
    120
    """

    name = "auto"
    summary = "the default: each gap filled by every method that can, blended by a fitted model of their errors"
    parameter_constraints = {
        **FillMethod.parameter_constraints,
        "network": InstanceOf(str, os.PathLike, "mocapfill.nn.modelfile:TrainedModel",
                              what="'shipped', a TrainedModel or a model file") | None,
        "blend": InstanceOf(BlendModel, str, os.PathLike, what="a BlendModel or a blend file") | None,
        "jobs": Interval(int, 1, None) | None,
        "corpus": CORPUS,
        "gap_network": InstanceOf(str, os.PathLike, "mocapfill.nn.bidir:BidirModel",
                                  what="'shipped', a BidirModel or a gap network file") | None,
    }
    #: the networks and the blend, read from their files once (by the parameter each comes from)
    cached = {"_model": ("network",), "_gap_model": ("gap_network",), "_loaded": ("blend",)}

    def __init__(self, max_gap: float | None = None, edges: str = "leave", network="shipped",
                 blend: BlendModel | str | Path | None = None, jobs: int | None = None,
                 corpus: Sequence[Motion] = (), gap_network="shipped") -> None:
        super().__init__(max_gap, edges)
        self.corpus = tuple(corpus)
        self.network = network
        self.gap_network = gap_network
        self.blend = blend
        self.jobs = jobs
        self._model = None  # the loaded network, once
        self._gap_model = None  # the loaded gap network, once
        self._loaded: tuple | None = None  # (blend source, the model read from it)
        if isinstance(blend, BlendModel):  # a file is checked as it is read (blend_model)
            self.check_blend(blend)

    # -- the two stages ---------------------------------------------------------------------

    def blend_model(self) -> BlendModel:
        """The blend this fill uses (a file is read, and checked, once per file and fill object)."""
        if isinstance(self.blend, BlendModel):
            return self.blend
        if self._loaded is None or self._loaded[0] != self.blend:
            model = shipped_blend() if self.blend is None else BlendModel.load(self.blend)
            try:
                self.check_blend(model)
            except ValueError as exc:
                raise ValueError(f"{self.blend or 'the shipped blend'}: {exc}") from None
            self._loaded = (self.blend, model)
        return self._loaded[1]

    def runnable(self) -> tuple[str, ...]:
        """The members this fill may run (``CONFIG.members``, less a network it was made
        without); which of them join a take depends on the take."""
        return tuple(m for m in CONFIG.members if not (m == "lstm" and self.network is None)
                     and not (m == "bidir" and self.gap_network is None))

    def check_blend(self, model: BlendModel) -> tuple[str, ...]:
        """The members of ``model`` that this mocapfill does not have (left out of the blend:
        each member's error model is its own, so the others' weights stand without it, and a
        blend fitted by a later version with a member more stays usable); ValueError if it
        names none that this fill may run (:meth:`runnable`): such a blend weighs nothing, and
        the fill filled nothing without a word."""
        runnable = self.runnable()
        if not any(m in runnable for m in model.members):
            raise ValueError(f"the blend names no member this fill uses (it has {', '.join(model.members)}; "
                             f"this fill's are {', '.join(runnable)})")
        return tuple(m for m in model.members if m not in CONFIG.members)

    def members(self, motion: Motion) -> tuple[dict[str, FillMethod], list[str]]:
        """The members that can fill ``motion`` (each filling gaps at the take's ends too: the
        probes copy them), and notes on the network."""
        out: dict[str, FillMethod] = {m: METHODS[m](edges="fill", **MEMBER_PARAMS.get(m, {}),
                                                 **({"corpus": self.corpus} if m == "similar" else {}))
                                      for m in CONFIG.members if m in CLASSICAL}
        network, why = self._network(motion) if "lstm" in CONFIG.members else (None, "not a member")
        if network is not None:
            out["lstm"] = network
        notes = [f"network: {'used' if network is not None else 'not used'} ({why})"]
        unknown = self.check_blend(self.blend_model())
        if unknown:
            notes.append(f"blend: left out {', '.join(unknown)}, members this mocapfill does not have")
        if "bidir" in CONFIG.members:
            gap_network, why = self._gap_network(motion)
            if gap_network is not None:
                out["bidir"] = gap_network
            notes.append(f"gap network: {'used' if gap_network is not None else 'not used'} ({why})")
        if self.corpus and "similar" in out:
            notes.append(corpus_note(self.corpus, motion))
        return out, notes

    def _gap_network(self, motion: Motion):
        """The offline gap network's fill of the long gaps if the take holds its markers (any
        rate), with the reason if not."""
        from ..nn.bidir import BidirModel, load_bidir

        source = shipped(BIDIR) if isinstance(self.gap_network, str) and self.gap_network == "shipped" \
            else self.gap_network
        if source is None or source is False:
            return None, "no gap network"
        if self._gap_model is None:
            self._gap_model = source if isinstance(source, BidirModel) else load_bidir(source)
        why = markers_mismatch(self._gap_model.labels, motion, "gap network")
        if why is not None:
            return None, why
        return BidirFill(model=self._gap_model, edges="fill", long_gaps_only=True), \
            "the take holds the gap network's markers"

    def _network(self, motion: Motion):
        """The network fill if the take suits the model (markers, rate), with the reason if not."""
        source = shipped(LSTM) if isinstance(self.network, str) and self.network == "shipped" else self.network
        if source is None or source is False:
            return None, "no network"
        if self._model is None:
            from ..nn.modelfile import TrainedModel, load_model

            self._model = source if isinstance(source, TrainedModel) else load_model(source)
        why = network_mismatch(self._model, motion)
        if why is not None:
            return None, why
        return NetworkFill(self._model, edges="fill"), "the take holds the network's markers"

    def estimate(self, motion: Motion, only: np.ndarray | None = None) -> Estimates:
        """Stage one: every member's estimate of the take's gaps (where ``only`` is given, of the
        gaps overlapping it; the others' estimates are NaN) and, per gap (every gap of the
        take's fillable markers), the features the blend uses."""
        with one_thread():  # as the members' fills run: the result does not depend on the cores
            return self._estimate(motion, only)

    def _estimate(self, motion: Motion, only: np.ndarray | None) -> Estimates:
        from tqdm import tqdm

        members, notes = self.members(motion)
        distances = learn_distances([motion])
        for method in members.values():  # once, on the take: what it learns serves the probes too
            # (rigid, PCA and pattern choose donors by distance statistics that include the
            # samples a probe cuts: its copies get the donors the real gaps get)
            method.fit([motion], distances)
        gaps = _gap_table(motion)
        lo, hi = probe_window(gaps.starts, gaps.stops, gaps.kinds, motion.n_frames, motion.rate, CONFIG.probes)
        window = motion if (lo, hi) == (0, motion.n_frames) else motion.frames(lo, hi)
        probes = probe_copies(window, CONFIG.probes, (lo == 0, hi == motion.n_frames))
        names = list(members)
        masks = [probe_mask((window.n_frames, window.n_points), copies) for copies in probes]
        # every member on the take, then on each probe (only the probe's copies): independent
        # fills, run in worker processes (fill.parallel), in a fixed order so that the result
        # does not depend on how many
        truth = window.in_units("mm").positions
        pt, fr, _ = gaps.samples((motion.n_frames, motion.n_points))
        tasks = [partial(_member_fill, members[n], motion, only, samples=(pt, fr)) for n in names]
        for mask, copies in zip(masks, probes):  # one probed window, shared by the members
            probed = window.with_positions(apply_mask(window.positions, mask))
            tasks += [partial(_member_fill, members[n], probed, mask, copies, truth) for n in names]
        # the members' fills of the take first, then the probes', each the slowest member first
        rank = {m: i for i, m in enumerate(SLOWEST_FIRST)}
        order = sorted(range(len(tasks)), key=lambda i: (i >= len(names), rank.get(names[i % len(names)], len(rank)), i))
        with tqdm(total=len(tasks), desc="filling", unit="fill", leave=False, disable=progress_disabled()) as bar:
            results = run_all(tasks, self.jobs, bar.update, first=order)
        values = {n: results[i][0] for i, n in enumerate(names)}
        measures = {n: results[i][1] for i, n in enumerate(names)}
        probe_scores = [dict(zip(names, results[len(names) * (k + 1):len(names) * (k + 2)])) for k in range(len(probes))]
        features = _features(motion, gaps, values, measures, probes, probe_scores, lo)
        return Estimates(motion, values, gaps, features, tuple(notes), distances[1] if distances else None)

    def transform(self, motion: Motion, only: np.ndarray | None = None) -> FillResult:
        with one_thread():  # as the members' fills run: the result does not depend on the cores
            return blend(self.estimate(motion, only), self.blend_model(), self.max_gap, self.edges, only,
                         jobs=self.jobs)

    def fit_transform(self, motion: Motion, only: np.ndarray | None = None) -> FillResult:
        """As ``transform``: every member learns from the take it fills as it fills it (``fit``
        has nothing to add); the blend is fitted on complete takes (``fit_blend``)."""
        return self.transform(motion, only)

    def fit_blend(self, motions: Sequence[Motion], groups: Sequence | None = None,
                  seen_by_network: Sequence[bool] = ()) -> "AutoFill":
        """A new default fill, as this one but with its blend fitted on complete takes
        (``motions``: every marker seen, at most ``MAX_MISSING`` of their samples missing;
        ValueError otherwise): gaps are simulated in each (``corruption.training_masks``), every
        member fills them, and each member's error is modelled from the gaps' features
        (``ensemble.blend.fit_blend``); its ``blend_model()`` is the fitted blend. This one is left
        as it is (``fit``, as every method's, learns from takes to fill and changes no
        parameter). ``groups`` labels the takes for the cross-validation that chooses the model's
        regularisation (default: each take its own group; give subjects where a subject has
        several takes). ``seen_by_network[i]``: the network trained on take i (or its subject),
        so its errors there are not learned from.
        """
        for i, take in enumerate(motions):
            problem = incomplete(take)
            if problem:
                raise ValueError(f"fit_blend: take {i} {problem}; the blend is fitted on complete takes")
        data, data_groups, excluded = [], [], set()
        groups = list(range(len(motions))) if groups is None else list(groups)
        if len(groups) != len(motions):
            raise ValueError("fit_blend: one group label per take")
        seen = list(seen_by_network) + [False] * (len(motions) - len(seen_by_network))
        from tqdm import tqdm

        jobs = [(i, pattern, mask) for i, take in enumerate(motions) for pattern, mask in training_masks(take)]
        for i, _, mask in tqdm(jobs, desc="fitting the blend", unit="take", disable=progress_disabled()):
            take = motions[i]
            corrupted = take.with_positions(apply_mask(take.positions, mask))
            if seen[i]:
                excluded.add(len(data))
            data.append(training_gaps(self.estimate(corrupted), take, mask))
            data_groups.append(groups[i])
        model = fit_blend_model(data, data_groups, excluded={"lstm": excluded},
                                card={"takes": len(motions), "simulated_takes": len(data)})
        return self.with_params(blend=model)


#: The most of a take's marker samples that may be missing for it to count as complete (fit_blend).
MAX_MISSING = 0.05


def incomplete(take: Motion) -> str | None:
    """Why ``take`` cannot serve to fit the blend (no markers, a marker never seen, too much
    missing), or None."""
    markers = take.missing[:, take.fillable]
    if markers.size == 0:
        return "has no marker samples"
    if take.n_frames < long_gap_frames(take.rate):  # and its few random gaps are filled from one side or none
        return (f"has {take.n_frames} frames, too short to simulate the fit's gaps in (at least "
                f"{long_gap_frames(take.rate)} at {take.rate:g} Hz: {LONG_GAP_MARGIN_S:g} s each side of a long gap)")
    if markers.all(axis=0).any():
        return "has a marker that is never observed"
    if markers.mean() > MAX_MISSING:
        return f"has {100 * markers.mean():.0f} % of its marker samples missing (at most {100 * MAX_MISSING:.0f} %)"
    return None


def _gap_table(motion: Motion) -> GapTable:
    """The take's gaps that a member may fill: of fillable points seen somewhere in the take."""
    missing = motion.missing
    points, starts, stops = gap_arrays(missing)
    keep = motion.fillable[points] & ~missing.all(axis=0)[points]
    points, starts, stops = points[keep], starts[keep], stops[keep]
    # GapKinds.kind of each gap, vectorised; shares counted over the fillable points
    fill_missing = missing[:, motion.fillable]
    n, k = fill_missing.shape
    row = np.zeros(n + 1)
    np.cumsum(fill_missing.sum(axis=1), out=row[1:])
    length = stops - starts
    others = row[stops] - row[starts] - length  # the point itself is missing throughout its gap
    crowd = others / np.maximum(1, length * (k - 1)) if k > 1 else np.ones(length.shape)
    seen = 1.0 - missing.mean(axis=0)[points] if n else np.zeros(points.shape)
    kinds = GAP_KINDS.kinds(length, motion.rate, crowd, seen, (starts == 0) != (stops == n))
    return GapTable(points, starts, stops, kinds, crowd, seen)


def _log(cm: np.ndarray | float) -> np.ndarray:
    return np.log(np.maximum(cm, LOG_FLOOR_CM))


def _features(motion: Motion, gaps: GapTable, values: dict[str, np.ndarray], measures: dict,
              probes: list[list[Copy]], probe_scores: list[dict[str, np.ndarray]], offset: int = 0
              ) -> dict[str, np.ndarray]:
    """Per member, the (gaps, FEATURES) the blend uses (see ensemble.blend.FEATURES); the probes'
    copies are of the window of the take that starts at frame ``offset``."""
    n = len(gaps)
    names = list(values)
    col = {k: i for i, k in enumerate(FEATURES)}
    f0 = np.full((n, len(FEATURES)), np.nan)
    length = gaps.stops - gaps.starts
    f0[:, col["log_seconds"]] = np.log(length / motion.rate)
    f0[:, col["crowd"]] = gaps.crowd
    f0[:, col["seen"]] = gaps.seen
    f0[:, col["edge"]] = gaps.kinds[:, 3]
    half = CONFIG.evidence_half

    # the probes' evidence, per member: squared errors by the kind of gap each copy copies
    row = {(int(p), int(a)): i for i, (p, a) in enumerate(zip(gaps.points, gaps.starts))}
    kind_ids, kind_of = np.unique(gaps.kinds, axis=0, return_inverse=True) if n else (np.zeros((0, 4)), np.zeros(0, int))
    kind_of = np.asarray(kind_of).reshape(-1)
    source = np.array([row.get((c.source[0], c.source[1] + offset), -1) for copies in probes for c in copies], int)
    own_marker = np.array([c.on_own_marker for copies in probes for c in copies], bool)
    known = source >= 0
    weight = np.where(own_marker, 1.0, CONFIG.other_marker_weight)
    features = {}
    for m in names:
        scores = np.concatenate([ps[m] for ps in probe_scores]) if probes else np.zeros((0, 2))
        ok = known & np.isfinite(scores[:, 0])
        sse, cnt, src = scores[ok, 0] * weight[ok], scores[ok, 1] * weight[ok], source[ok]
        kind_sse = np.bincount(kind_of[src], sse, len(kind_ids))
        kind_cnt = np.bincount(kind_of[src], cnt, len(kind_ids))
        f = f0.copy()
        k_sse, k_cnt = kind_sse[kind_of], kind_cnt[kind_of]
        with np.errstate(divide="ignore", invalid="ignore"):
            overall = np.sqrt(sse.sum() / cnt.sum()) if cnt.sum() > 0 else np.nan
            f[:, col["log_kind_probe_cm"]] = _log(np.where(k_cnt > 0, np.sqrt(k_sse / k_cnt), overall))
            f[:, col["kind_probe_weight"]] = k_cnt / (k_cnt + half)
        key = MEASURES.get(m)
        if key is not None:
            for (p, a), v in measures[m].items():
                g = row.get((p, a))
                if g is not None and np.isfinite(v.get(f"{key}_mm", np.nan)):
                    f[g, col["log_measure_cm"]] = _log(v[f"{key}_mm"] / 10.0)
                    f[g, col["log_length_over_seen"]] = np.log(length[g] / max(1.0, v[f"{key}_frames"]))
        features[m] = f
    if n:
        _agreement(features, values, gaps, names, col)
    return features


#: The member's own measure of a gap that the blend reads (``<name>_mm`` and ``<name>_frames`` in
#: its result's measures): how rigid the marker and its donors are, how well the donors predict it,
#: how near the take comes elsewhere to the gap's visible pose, how well the references' shape
#: predicts the marker's place among them.
MEASURES = {"rigid": "rigidity", "pca": "predictability", "similar": "match", "pma": "fit"}


#: Gap samples the agreement features are computed on at once (a long take's gaps go in blocks
#: of about this many, so that the members' stacked estimates stay tens of megabytes).
AGREEMENT_BLOCK = 1 << 16


def _agreement(features: dict[str, np.ndarray], values: dict[str, np.ndarray], gaps: GapTable,
               names: list[str], col: dict[str, int]) -> None:
    """Into each member's features: how far its estimate of each gap is from the median of the
    others' (RMS, cm; with two others or more), and how far all are from their median. Gap by
    gap, so computed on blocks of whole gaps."""
    length = gaps.stops - gaps.starts
    first = np.concatenate(([0], np.cumsum(length)))  # each gap's first sample, and the end
    g0 = 0
    while g0 < len(length):
        g1 = max(g0 + 1, int(np.searchsorted(first, first[g0] + AGREEMENT_BLOCK, side="right")) - 1)
        g1 = min(g1, len(length))
        block = slice(int(first[g0]), int(first[g1]))
        dis, spread = _agreement_block({m: values[m][block] for m in names}, length[g0:g1], names)
        for i, m in enumerate(names):
            features[m][g0:g1, col["log_disagreement_cm"]] = dis[i]
            features[m][g0:g1, col["log_spread_cm"]] = spread
        g0 = g1


def _agreement_block(values: dict[str, np.ndarray], length: np.ndarray, names: list[str]
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(members, gaps) log disagreement and (gaps,) log spread of consecutive gaps of ``length``."""
    offsets = np.concatenate(([0], np.cumsum(length)[:-1]))
    stack = np.stack([values[m] for m in names]) / 10.0  # (members, samples, 3) cm
    finite = np.isfinite(stack).all(axis=2)
    whole = np.stack([np.minimum.reduceat(finite[i].astype(np.int8), offsets) > 0 for i in range(len(names))])
    masked = np.where(np.repeat(whole, length, axis=1)[..., None], stack, np.nan)  # a member counts on gaps it filled whole
    n_ok = whole.sum(axis=0)
    out = np.full((len(names), len(length)), np.nan)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices: gaps no member filled
        median = _nanmedian_first(masked)
        d2 = np.nanmean(((masked - median[None]) ** 2).sum(axis=2), axis=0)
        spread = np.where(n_ok >= 2, _log(np.sqrt(np.add.reduceat(np.nan_to_num(d2), offsets) / (3 * length))), np.nan)
        for i in range(len(names)):
            others = _nanmedian_first(np.delete(masked, i, axis=0)) if len(names) > 1 else np.full_like(stack[i], np.nan)
            d2 = np.nan_to_num(((stack[i] - others) ** 2).sum(axis=1))
            dis = np.sqrt(np.add.reduceat(d2, offsets) / (3 * length))
            out[i] = np.where((n_ok - whole[i] >= 2) & whole[i], _log(dis), np.nan)
    return out, spread


def _nanmedian_first(values: np.ndarray) -> np.ndarray:
    """``np.nanmedian(values, axis=0)`` (NaN where all are), for the few members of a stack: one
    sort along a contiguous last axis, where nanmedian's masked sort took most of the features'
    time."""
    last = np.moveaxis(values, 0, -1)
    ordered = np.sort(last, axis=-1)  # NaN last
    n = np.isfinite(last).sum(axis=-1)
    lo = np.take_along_axis(ordered, np.maximum((n - 1) // 2, 0)[..., None], axis=-1)[..., 0]
    hi = np.take_along_axis(ordered, np.maximum(n // 2, 0)[..., None], axis=-1)[..., 0]
    return np.where(n > 0, (lo + hi) / 2, np.nan)
