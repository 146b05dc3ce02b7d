"""The default fill: every method that can fill a gap fills it, and their estimates are blended
by a fitted model of each one's error on that gap.

Why a blend: no single method is best everywhere. Rigid-body fills are the most accurate where
three donors are seen through the gap, splines on short gaps, PCA and the network on long gaps
where many markers are gone; and where two good methods err independently their weighted mean
beats both. Two stages, each public:

1. :meth:`AutoFill.estimate` has every member fill the take, and fill probes of it: copies of
   the take's own gaps cut into its observed samples (:mod:`mocapfill.ensemble.probes`), where the
   truth is known. It returns the members' estimates and, per gap, the features a blend may
   use (:data:`mocapfill.ensemble.blend_model.FEATURES`).
2. :func:`mocapfill.ensemble.blend.blend` weighs each gap's estimates by the :class:`BlendModel`'s
   prediction of each member's error there, a model fitted on gaps simulated in complete takes
   (:meth:`AutoFill.fit_blend`, ``mocapfill fit-blend``); the package ships one (``data/models/blend.json``,
   its card in ``blend.md``).

This module runs the members (:class:`AutoFill`); its settings are :mod:`mocapfill.ensemble.config`,
the features it computes from the members' fills :mod:`mocapfill.ensemble.gap_features`, and the
loop that fits its blend on complete takes :mod:`mocapfill.ensemble.auto_fit`.
"""

from __future__ import annotations

import os
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Sequence

import numpy as np

from ..corruption import apply_mask
from ..fills import METHODS
from ..fills.base import FillMethod, learn_distances
from ..fills.results import FillResult, GapMeasures
from ..fills.params import InstanceOf, Interval, Satisfies
from ..fills.parallel import available_cores, one_thread, progress_disabled, run_all
from ..fills.similar import CORPUS, corpus_note
from ..gaps import run_positions, run_sums, runs_mask
from ..motion import Motion
from ..nn.bidir import BidirModel, load_bidir
from ..nn.bidir_fill import BidirFill
from ..nn.modelfile import TrainedModel, load_model
from ..nn.network_fill import NetworkFill, markers_mismatch, network_mismatch
from ..shipped import BIDIR, LSTM, shipped
from .auto_fit import fit_auto_blend
from .blend import blend
from .blend_model import BlendModel, shipped_blend
from .decisions import FillIdentity
from .config import CLASSICAL, CONFIG, MEMBER_PARAMS, OPTIONAL, SLOWEST_FIRST, SPLIT
from .estimates import Estimates, GapTable
from .gap_features import gap_features, gap_table, without_members
from .probes import Copy, probe_copies, probe_mask, probe_window


def _member_fill(method: FillMethod, motion: Motion, only: np.ndarray | None, copies: list[Copy] | None = None,
                 truth_mm: np.ndarray | None = None, samples: tuple[np.ndarray, np.ndarray] | None = None):
    """One member's fill (``method`` fitted on the take): of the whole take, its estimate (mm) of
    the gaps' ``samples`` (points, frames) with what it measured there; or of a probe, per copy
    its squared error against ``truth_mm`` (Σ cm², coordinates; NaN where the copy was not filled
    whole). Only these go back from the worker process the fill ran in, and only these samples
    are gathered there (``FillMethod.estimate_at``), not the whole filled take."""
    if copies is None:
        return method.estimate_at(motion, only, *samples)
    if not copies:
        return np.empty((0, 2))
    lengths = np.array([c.stop - c.start for c in copies])
    points = np.repeat([c.point for c in copies], lengths)
    frames = np.repeat([c.start for c in copies], lengths) + run_positions(lengths)
    est, _ = method.estimate_at(motion, only, points, frames)
    error = (est - truth_mm[frames, points]) / 10.0
    scores = np.empty((len(copies), 2))
    for j, e in enumerate(np.split(error, np.cumsum(lengths)[:-1])):
        scores[j] = (float((e**2).sum()), e.size) if np.isfinite(e).all() else (np.nan, e.size)
    return scores


def _gap_parts(gaps: GapTable, only: np.ndarray | None, parts: int) -> list[np.ndarray]:
    """The indices of the gaps the members fill (all, or those overlapping ``only``), cut by time
    into at most ``parts`` runs of about as many samples each: a member of ``config.SPLIT`` fills
    each run as a task of its own.

    Examples
    --------
    >>> gaps = GapTable(np.array([0, 0, 1, 1]), np.array([0, 50, 10, 80]), np.array([10, 60, 20, 90]),
    ...                 np.zeros((4, 4), int), np.zeros(4), np.ones(4))
    >>> [g.tolist() for g in _gap_parts(gaps, None, 2)], [g.tolist() for g in _gap_parts(gaps, None, 1)]
    ([[0, 2], [1, 3]], [[0, 1, 2, 3]])
    """
    asked = np.arange(len(gaps)) if only is None else \
        np.flatnonzero(run_sums(np.asarray(only, bool), gaps.points, gaps.starts, gaps.stops) > 0)
    if parts <= 1 or asked.size < 2:
        return [asked]
    order = asked[np.argsort(gaps.starts[asked], kind="stable")]
    total = np.cumsum((gaps.stops - gaps.starts)[order])
    cuts = np.searchsorted(total, total[-1] * np.arange(1, parts) / parts, side="right")
    return [np.sort(part) for part in np.split(order, cuts) if part.size]


def _scorer(method: FillMethod) -> FillMethod:
    """The member as it fills a probe, whose fill is only scored: the paper's LSTM runs only the
    segments that give a copy's frames (``NetworkFill(whole_pass=False)``: its estimates differ
    from the whole pass's in float32 round-off, ~1e-5 mm; on the small job of docs/bench.md its
    probe fill took 0.05 s against 0.19); every other member as it fills the take.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.nn.models import untrained_model
    >>> take = read_motion(sample_path())
    >>> network, spline = NetworkFill(untrained_model(take.names, take.rate)), METHODS["spline"]()
    >>> network.whole_pass, _scorer(network).whole_pass, _scorer(spline) is spline
    (True, False, True)
    """
    return method.with_params(whole_pass=False) if isinstance(method, NetworkFill) and not method.online else method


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
        beside the take's own (:class:`~mocapfill.fills.similar.SimilarFill`).
    candidates
        The members it may run, a subset of ``CONFIG.members`` and the fills that may join
        (``ensemble.config.OPTIONAL``); None: ``CONFIG.members``. For experiments that weigh a
        member (``benchmarks.blend_cv``); the blend weighs only the members it was fitted with.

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
    (('spline', 'pca', 'kalman', 'rigid', 'pattern', 'similar', 'pma', 'tits', 'woltring', 'bidir'), 2)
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
        "candidates": Satisfies(lambda names: isinstance(names, tuple) and len(names) > 0
                                and set(names) <= set(CONFIG.members + OPTIONAL),
                                f"a non-empty tuple of {', '.join(CONFIG.members + OPTIONAL)}",
                                invalid=((), ("linear",))) | None,
    }
    #: the networks and the blend, read from their files once (by the parameter each comes from)
    cached = {"_model": ("network",), "_gap_model": ("gap_network",), "_loaded": ("blend",)}

    def __init__(self, max_gap: float | None = None, edges: str = "leave", network="shipped",
                 blend: BlendModel | str | Path | None = None, jobs: int | None = None,
                 corpus: Sequence[Motion] = (), gap_network="shipped", candidates: tuple[str, ...] | None = None) -> None:
        super().__init__(max_gap, edges)
        self.candidates = candidates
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
        """The members this fill may run (``candidates`` or ``CONFIG.members``, less a network it
        was made without); which of them join a take depends on the take."""
        return tuple(m for m in self.candidates or CONFIG.members if not (m == "lstm" and self.network is None)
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
        return tuple(m for m in model.members if m not in CONFIG.members + OPTIONAL)

    def members(self, motion: Motion) -> tuple[dict[str, FillMethod], list[str]]:
        """The members that can fill ``motion`` (each filling gaps at the take's ends too: the
        probes copy them), and notes on the network."""
        names = self.runnable()
        out: dict[str, FillMethod] = {m: METHODS[m](edges="fill", **MEMBER_PARAMS.get(m, {}),
                                                 **({"corpus": self.corpus} if m == "similar" else {}))
                                      for m in names if m in CLASSICAL + OPTIONAL}
        candidates = self.candidates or CONFIG.members  # a network switched off still says why
        network, why = self._network(motion) if "lstm" in candidates else (None, "not a member")
        if network is not None:
            out["lstm"] = network
        notes = [f"network: {'used' if network is not None else 'not used'} ({why})"]
        unknown = self.check_blend(self.blend_model())
        if unknown:
            notes.append(f"blend: left out {', '.join(unknown)}, members this mocapfill does not have")
        if "bidir" in candidates:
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
        gaps = gap_table(motion)
        lo, hi = probe_window(gaps.starts, gaps.stops, gaps.kinds, motion.n_frames, motion.rate, CONFIG.probes)
        window = motion if (lo, hi) == (0, motion.n_frames) else motion.frames(lo, hi)
        probes = probe_copies(window, CONFIG.probes, (lo == 0, hi == motion.n_frames))
        names = list(members)
        masks = [probe_mask((window.n_frames, window.n_points), copies) for copies in probes]
        # every member on the take, then on each probe (only the probe's copies): independent
        # fills, run in worker processes (fills.parallel), in a fixed order so that the result
        # does not depend on how many
        truth = window.in_units("mm").positions
        shape = (motion.n_frames, motion.n_points)
        pt, fr, first = gaps.samples(shape)
        length = gaps.stops - gaps.starts
        parts = _gap_parts(gaps, only, available_cores() if self.jobs is None else self.jobs)
        # each part's gaps as an ``only`` mask, and their samples' rows among all the gaps' samples
        # (gap g's are first[g] onwards), once for all the members that fill it
        cut = [] if len(parts) < 2 else [
            (runs_mask(shape, gaps.points[part], gaps.starts[part], gaps.stops[part]),
             np.repeat(first[part], length[part]) + run_positions(length[part])) for part in parts]
        tasks, owners = [], []  # the take's fills: (member, its gaps' sample rows, or None for all)
        for n in names:
            if n not in SPLIT or not cut:
                tasks.append(partial(_member_fill, members[n], motion, only, samples=(pt, fr)))
                owners.append((n, None))
                continue
            for mask, rows in cut:
                tasks.append(partial(_member_fill, members[n], motion, mask, samples=(pt[rows], fr[rows])))
                owners.append((n, rows))
        on_take = len(tasks)
        scorers = {n: _scorer(m) for n, m in members.items()}
        for mask, copies in zip(masks, probes):  # one probed window, shared by the members
            probed = window.with_positions(apply_mask(window.positions, mask))
            tasks += [partial(_member_fill, scorers[n], probed, mask, copies, truth) for n in names]
        # the members' fills of the take first, then the probes', each the slowest member first
        rank = {m: i for i, m in enumerate(SLOWEST_FIRST)}
        member = [o[0] for o in owners] + names * len(probes)
        order = sorted(range(len(tasks)), key=lambda i: (i >= on_take, rank.get(member[i], len(rank)), i))
        with tqdm(total=len(tasks), desc="filling", unit="fill", leave=False, disable=progress_disabled()) as bar:
            results = run_all(tasks, self.jobs, bar.update, first=order)
        values: dict[str, np.ndarray] = {}
        measures: dict[str, dict] = {}
        for i, (n, rows) in enumerate(owners):
            (est, measured), results[i] = results[i], None  # a part's samples not held twice
            if rows is None:
                values[n], measures[n] = est, measured
            else:  # a part of a member's gaps: its samples into the member's, its measures beside the others'
                if n not in values:
                    values[n], measures[n] = np.full((pt.size, 3), np.nan), {}
                values[n][rows] = est
                measures[n].update(measured)
        probe_scores = [dict(zip(names, results[on_take + len(names) * k:on_take + len(names) * (k + 1)]))
                        for k in range(len(probes))]
        features = gap_features(motion, gaps, values, measures, probes, probe_scores, lo, self.jobs)
        return Estimates(motion, values, gaps, features, tuple(notes), distances[1] if distances else None)

    def identity(self) -> FillIdentity:
        """What decides this fill's result beside the take (``ensemble.decisions.fill_identity``):
        its options and the shipped models it uses (hashed when read); ``members.fill`` of its results."""
        return FillIdentity.of(self.edges, self.max_gap, self.network, self.gap_network, self.blend, self.corpus)

    def transform(self, motion: Motion, only: np.ndarray | None = None) -> FillResult:
        model = self.blend_model()
        with one_thread():  # as the members' fills run: the result does not depend on the cores
            estimates = self.estimate(motion, only)
            # a candidate the blend was not fitted with is left out, and the others' disagreement
            # computed without it: the blend sees the features it was fitted on
            extra = tuple(m for m in estimates.members if m not in model.members)
            result = blend(without_members(estimates, extra) if extra else estimates, model, self.max_gap,
                           self.edges, only, jobs=self.jobs)
        if result.members is None:
            return result
        return replace(result, members=replace(result.members, fill=self.identity()))

    def estimate_at(self, motion: Motion, only: np.ndarray | None, points: np.ndarray, frames: np.ndarray
                    ) -> tuple[np.ndarray, GapMeasures]:
        """As every method's (``FillMethod.estimate_at``): the blend's samples, in mm, from its
        filled take (the default fill is not one ``_fill``)."""
        result = self.transform(motion, only)
        return result.motion.positions[frames, points] * motion.scale_to_mm(), result.measures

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
        (``ensemble.blend_fit.fit_blend``); its ``blend_model()`` is the fitted blend. This one is left
        as it is (``fit``, as every method's, learns from takes to fill and changes no
        parameter). ``groups`` labels the takes for the cross-validation that chooses the model's
        regularisation (default: each take its own group; give subjects where a subject has
        several takes). ``seen_by_network[i]``: the network trained on take i (or its subject),
        so its errors there are not learned from.
        """
        return self.with_params(blend=fit_auto_blend(self, motions, groups, seen_by_network))
