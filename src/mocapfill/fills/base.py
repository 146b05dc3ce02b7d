"""The one interface every fill method has, and the bookkeeping they share.

In the spirit of scikit-learn's imputers: ``fit`` learns from takes (for most classical
methods, the take itself; optionally other takes), ``transform`` fills a take with NaN gaps.
Subclasses implement only :meth:`FillMethod._fill`, on millimetre positions of the take's
fillable points; this class guarantees the invariants users rely on:

* observed samples come back bit for bit, and only requested gaps change;
* a gap is filled whole or left whole, with a reason (longer than ``max_gap``, marker never
  observed, no observation on one side, or the method could not fill it, or the method's own
  reason: ``Filled.reasons``);
* a gap touching the take's first or last frame is treated as ``edges`` says, whatever the
  method: left (the default, as Vicon and QTM do), held at the nearest observed sample, or
  filled by the method like any other gap where it can (what evaluations do, to score every
  removed sample);
* points that are not markers (angles, forces, unlabelled trajectories) are never filled
  and never used as predictors.

What each method's parameters must be, and the check of them, is :mod:`mocapfill.fills.params`;
the records a fill hands back and passes between its steps (``FillResult``, ``LeftGap`` and the
reasons, ``TakeView``, ``Filled``, ``GapEstimate``) are :mod:`mocapfill.fills.results`.
"""

from __future__ import annotations

import inspect
import math
from abc import ABC
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from ..gaps import Gap, gap_arrays, run_sums, runs, runs_mask
from ..geometry import pair_distance_stats
from ..motion import Motion
from .params import EDGES, Constraint, Interval, OneOf, check_edges, check_max_gap, check_params
from .results import (REASON_EDGE, REASON_METHOD, REASON_NEVER_OBSERVED, REASON_NOT_ASKED, REASON_TOO_LONG,
                      Filled, FillResult, GapEstimate, GapMeasures, LeftGap, TakeView)


def fillable_mm(motion: Motion) -> np.ndarray:
    """(frames, fillable points, 3) positions in mm, C order: what ``_fill`` sees. Read only;
    no copy where the take is all markers in mm (an hour-long take), else a C-ordered copy (a
    fancy index over the points leaves another memory layout, which every later step of a
    whole-take method, reshapes and encodings, would copy).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 10)
    >>> mm = fillable_mm(take.in_units("m"))
    >>> mm.shape, bool(np.allclose(mm, take.positions))
    ((10, 41, 3), True)
    >>> fillable_mm(take).flags.writeable  # a read-only view where no copy is needed
    False
    """
    if motion.scale_to_mm() == 1 and motion.fillable.all() and motion.positions.flags.c_contiguous:
        view = motion.positions.view()
        view.flags.writeable = False
        return view
    return np.multiply(motion.positions[:, motion.fillable], motion.scale_to_mm(), order="C")


#: Pairwise distance statistics learned from takes: their fillable markers' labels, and
#: ``geometry.pair_distance_stats`` over the frames of those takes that have these markers.
Distances = tuple[tuple[str, ...], tuple[np.ndarray, np.ndarray, np.ndarray]]


def learn_distances(motions: Sequence[Motion]) -> Distances | None:
    """The distance statistics ``FillMethod.fit`` learns, over the takes with the first one's
    fillable markers (None without takes).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> labels, (mean, sd, count) = learn_distances([take, take.select([0, 1, 2])])  # the second: another set
    >>> len(labels), mean.shape, int(count[0, 1])  # the frames of the first take only
    (41, (41, 41), 60)
    >>> learn_distances([]) is None
    True
    """
    if not motions:
        return None
    first = motions[0]
    labels = [first.labels[i] for i in np.flatnonzero(first.fillable)]
    same = [m for m in motions if [m.labels[i] for i in np.flatnonzero(m.fillable)] == labels]
    return tuple(labels), pair_distance_stats(np.concatenate([fillable_mm(m) for m in same]))


class FillMethod(ABC):
    """Base class of fill methods. Parameters are constructor arguments, each stored under its
    own name (``get_params``) and each declared in ``parameter_constraints``, which construction
    checks before ``__init__`` runs (ValueError naming the class, the parameter, what it must be
    and what it got); no state but what ``fit`` learns (attributes ending in ``_``) and the
    caches ``cached`` declares, so the same method object gives the same output for the same
    input, and ``transform`` changes neither. What a fill needs of one take travels in a
    :class:`TakeView` and a :class:`Filled`, not on the method.

    Examples
    --------
    >>> class Hold(FillMethod):
    ...     "Holds each marker at its last position before the gap."
    ...     name = "hold-last"
    ...     def _fill_gap(self, positions, context, p, a, b):
    ...         return None if a == 0 else np.repeat(positions[a - 1, p][None], b - a, axis=0)
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = np.nan
    >>> result = Hold().fit_transform(take.with_positions(pos))
    >>> result.n_filled, bool((result.motion.positions[20:35, 5] == pos[19, 5]).all())
    (15, True)
    >>> Hold(max_gap=0.05).fit_transform(take.with_positions(pos)).n_filled  # 15 frames at 120 Hz: too long
    0
    >>> Hold(edges="wrap")
    Traceback (most recent call last):
    ...
    ValueError: Hold: edges must be one of ..., got 'wrap'
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    #: whether the method learns the markers' pairwise distance statistics in ``fit``
    learns_distances: ClassVar[bool] = False
    #: whether ``_fill`` takes the take's :class:`TakeView` (``view=``)
    uses_view: ClassVar[bool] = False
    #: what each constructor parameter must be (subclasses: ``{**FillMethod.parameter_constraints, ...}``)
    parameter_constraints: ClassVar[dict[str, Constraint]] = {
        "max_gap": Interval(float, 0, math.inf, closed="right") | None,
        "edges": OneOf(*EDGES),
    }
    #: attributes that cache what the parameters name (a model read from its file), each with
    #: the parameters it depends on: loaded on first use, the same whatever take is filled
    cached: ClassVar[Mapping[str, tuple[str, ...]]] = {}

    def __new__(cls, *args, **kwargs):
        if args or kwargs:  # not copy or pickle, which build an empty object and fill it
            try:
                bound = inspect.signature(cls.__init__).bind_partial(None, *args, **kwargs)
            except TypeError:
                pass  # __init__ says what is wrong
            else:
                bound.apply_defaults()
                check_params(cls, {k: v for k, v in list(bound.arguments.items())[1:]})
        return super().__new__(cls)

    def __init__(self, max_gap: float | None = None, edges: str = "leave") -> None:
        self.max_gap = check_max_gap(max_gap)  # seconds; None fills gaps of any length
        self.edges = check_edges(edges)
        self.training_: list[Motion] = []

    @classmethod
    def param_names(cls) -> tuple[str, ...]:
        """The constructor's parameters, in order."""
        return tuple(n for n, p in inspect.signature(cls.__init__).parameters.items()
                     if n != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD))

    def get_params(self) -> dict[str, Any]:
        """Every constructor parameter, as the method holds it: ``type(m)(**m.get_params())``
        is the same method."""
        return {n: getattr(self, n) for n in self.param_names()}

    def with_params(self, **changes) -> "FillMethod":
        """A new method, checked as construction checks it, with ``changes`` to the parameters
        and what this one ``fit`` learned (and the caches of parameters not changed): what callers
        that must run a method they were handed under their own rules need (``edges="fill"``)."""
        names = self.param_names()
        unknown = sorted(set(changes) - set(names))
        if unknown:
            raise ValueError(f"{type(self).__name__}: with_params takes {', '.join(names)}, not {', '.join(unknown)}")
        other = type(self)(**{**self.get_params(), **changes})
        for key, value in vars(self).items():
            if key.endswith("_") and not key.startswith("_"):  # learned by fit
                setattr(other, key, value)
        for key, depends in self.cached.items():
            if key in vars(self) and not set(depends) & set(changes):
                setattr(other, key, vars(self)[key])
        return other

    def fit(self, motions: Sequence[Motion] = (), distances: Distances | None = None) -> "FillMethod":
        """Learn from takes: methods that choose donors by how steadily markers keep their
        distance (``learns_distances``) learn those statistics here, over the takes with the
        first one's markers; ``transform`` uses them for a take with those markers, and the
        take's own otherwise. Fitting a take and then filling copies of its gaps cut into it
        (the default fill's probes) thus chooses the donors its real gaps get, once.
        ``distances``: :func:`learn_distances` of these same takes, where the caller fits
        several methods on them (it is the costly part)."""
        self.training_ = list(motions)
        self.distances_ = None
        if self.learns_distances and self.training_:
            self.distances_ = distances if distances is not None else learn_distances(self.training_)
        return self

    def _fitted_distances(self, motion: Motion):
        """The (mean, sd, count) pairwise distance statistics ``fit`` learned for ``motion``'s
        fillable markers, or None (the method then takes them from the take it fills)."""
        fitted = getattr(self, "distances_", None)
        labels = tuple(motion.labels[i] for i in np.flatnonzero(motion.fillable))
        return fitted[1] if fitted is not None and fitted[0] == labels else None

    def _view(self, motion: Motion) -> TakeView:
        """What ``_fill`` needs of ``motion`` beyond its positions (methods that ``uses_view``
        extend it); raised errors (a network's rate or markers) stop the fill before it starts."""
        idx = np.flatnonzero(motion.fillable)
        names = motion.names
        return TakeView(tuple(motion.labels[i] for i in idx), tuple(names[i] for i in idx))

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float, distances=None
              ) -> np.ndarray | Filled:
        """Return positions (frames, points, 3) in mm with values for the samples of
        ``fill_mask`` (frames, points) that the method can fill, NaN where it cannot; or a
        :class:`Filled` of that and what it measured of the gaps (keyed by (column of
        ``positions``, start)), notes, shares and why it left the gaps it left.

        ``positions`` holds NaN for every missing sample, including ones not to fill.
        Values outside ``fill_mask`` are ignored. The default fills gap by gap through
        :meth:`_prepare` (once per take) and :meth:`_fill_gap`; methods that model the whole
        take at once override this instead. ``distances`` (methods that ``learns_distances``
        only): the pairwise distance statistics ``fit`` learned, or None; ``view`` (methods
        that ``uses_view`` only): the take's :class:`TakeView`.
        """
        return self._fill_gaps(positions, fill_mask, self._prepare(positions, rate, distances))

    def _fill_gaps(self, positions: np.ndarray, fill_mask: np.ndarray, context) -> Filled:
        """Each gap of ``fill_mask`` through :meth:`_fill_gap`, with ``context`` from
        :meth:`_prepare`; the gaps' measures (:class:`GapEstimate`) collected by (point, start)."""
        out = np.full_like(positions, np.nan)
        measures: dict[tuple[int, int], Mapping[str, float]] = {}
        for p in np.flatnonzero(fill_mask.any(axis=0)):
            for a, b in runs(fill_mask[:, p]):
                estimate = self._fill_gap(positions, context, p, a, b)
                if isinstance(estimate, GapEstimate):
                    if estimate.measures is not None:
                        measures[(int(p), int(a))] = estimate.measures
                    estimate = estimate.values
                if estimate is not None:
                    out[a:b, p] = estimate
        return Filled(out, measures)

    def _prepare(self, positions: np.ndarray, rate: float, distances=None):
        """What every gap of the take needs (statistics, masks), computed once."""
        return np.isfinite(positions).all(axis=2)

    def _fill_gap(self, positions: np.ndarray, context, p: int, a: int, b: int) -> np.ndarray | GapEstimate | None:
        """(b - a, 3) mm for frames [a, b) of point p, or None when this gap cannot be filled; or
        a :class:`GapEstimate` of that and what the method measured of the gap."""
        raise NotImplementedError

    def transform(self, motion: Motion, only: np.ndarray | None = None) -> FillResult:
        """Fill ``motion``'s gaps: a :class:`FillResult` with the filled take (a copy), which
        samples were filled, and the gaps left with the reason for each.

        ``only`` ((frames, points) bool) asks for the gaps that overlap it alone; the others
        are left as they are (what a caller scoring a few gaps needs: a gap's fill never rests
        on another gap's).

        Examples
        --------
        >>> import numpy as np
        >>> from mocapfill import read_motion, sample_path
        >>> from mocapfill.methods import get_method
        >>> take = read_motion(sample_path())
        >>> pos = take.positions.copy()
        >>> pos[100:110, 3] = np.nan   # a 10-frame gap inside the take
        >>> pos[:5, 4] = np.nan        # one at its start
        >>> result = get_method("spline").fit_transform(take.with_positions(pos))
        >>> result.n_filled, [lg.reason for lg in result.left]
        (10, ["at the take's start or end (no observation on one side)"])
        >>> get_method("spline", edges="hold").fit_transform(take.with_positions(pos)).n_filled
        15
        """
        fill = self._fill_take(motion, only)
        out = fill.out
        if fill.values is not None:
            values = fill.values / fill.scale if fill.scale != 1 else fill.values
            idx = fill.columns
            if idx.size == motion.n_points:
                out = np.where(fill.done[..., None], values, out)
            else:
                out = out.copy() if out is motion.positions else out
                out[:, idx] = np.where(fill.done[:, idx, None], values, out[:, idx])
        left = [LeftGap(Gap(int(p), int(a), int(b)), reason)
                for (points, starts, stops), reasons in fill.left
                for p, a, b, reason in zip(points, starts, stops, reasons)]
        left.sort(key=lambda lg: (lg.gap.point, lg.gap.start))
        # out is either the input's own array (copied) or a new one made here (kept)
        filled_motion = motion.with_positions(out) if out is motion.positions else replace(motion, positions=out)
        return FillResult(filled_motion, fill.done | fill.held, tuple(left), self.name, fill.measures,
                          fill.notes, fill.shares)

    def estimate_at(self, motion: Motion, only: np.ndarray | None, points: np.ndarray, frames: np.ndarray
                    ) -> tuple[np.ndarray, GapMeasures]:
        """As :meth:`transform`, but only the filled take's samples (``points``, ``frames``), in
        mm, with the gaps' measures: what a caller that weighs several methods' estimates of the
        same gaps needs (the default fill's members), without the whole filled take, its copy in
        mm and the left gaps' records, which were most of a long take's memory in each worker.
        The filled samples are ``_fill``'s mm values themselves: for a take in other units they
        can differ from ``transform``'s, converted to the take's units and back, by round-off.
        A subclass whose ``transform`` changes samples (the default fill) overrides this too.

        Examples
        --------
        >>> import numpy as np
        >>> from mocapfill import read_motion, sample_path
        >>> from mocapfill.methods import get_method
        >>> take = read_motion(sample_path())
        >>> pos = take.positions.copy()
        >>> pos[100:110, 3] = np.nan
        >>> gappy, spline = take.with_positions(pos), get_method("spline")
        >>> frames, points = np.arange(98, 112), np.full(14, 3)
        >>> est, _ = spline.estimate_at(gappy, None, points, frames)
        >>> bool((est == spline.transform(gappy).motion.positions[frames, points]).all())
        True
        """
        fill = self._fill_take(motion, only)
        est = fill.out[frames, points] * fill.scale
        if fill.values is not None:
            column = np.full(motion.n_points, -1)
            column[fill.columns] = np.arange(fill.columns.size)
            done = fill.done[frames, points]
            est[done] = fill.values[frames[done], column[points[done]]]
        return est, fill.measures

    def _fill_take(self, motion: Motion, only: np.ndarray | None) -> "_TakeFill":
        """What ``transform`` and ``estimate_at`` share: the gaps asked for, ``_fill`` on them,
        which were filled whole, and the left ones' (points, starts, stops) with their reasons."""
        view = self._view(motion)
        # gaps as arrays, not Gap objects: an hour-long take has hundreds of thousands
        fillable = motion.fillable
        idx = np.flatnonzero(fillable)
        missing = motion.missing
        points, starts, stops = gap_arrays(missing)
        keep = fillable[points]
        points, starts, stops = points[keep], starts[keep], stops[keep]
        left: list[tuple[tuple[np.ndarray, np.ndarray, np.ndarray], Sequence[str]]] = []

        def leave(where: np.ndarray, reasons: Sequence[str] | str) -> None:
            gaps = (points[where], starts[where], stops[where])
            left.append((gaps, [reasons] * gaps[0].size if isinstance(reasons, str) else reasons))

        if only is not None:
            asked = run_sums(np.asarray(only, bool), points, starts, stops) > 0
            leave(~asked, REASON_NOT_ASKED)
            points, starts, stops = points[asked], starts[asked], stops[asked]
        never = missing.all(axis=0) & (motion.n_frames > 0)
        n_frames = motion.n_frames
        limit = None if self.max_gap is None or self.max_gap * motion.rate >= n_frames else \
            int(np.floor(self.max_gap * motion.rate + 1e-9))
        too_long = (stops - starts > limit) if limit is not None else np.zeros(points.shape, bool)
        wanted = ~never[points] & ~too_long
        leave(~wanted, [REASON_NEVER_OBSERVED if never[p] else REASON_TOO_LONG for p in points[~wanted]])
        points, starts, stops = points[wanted], starts[wanted], stops[wanted]
        out = motion.positions
        held = np.zeros_like(missing)
        if self.edges != "fill":
            edge = (starts == 0) | (stops == n_frames)
            if self.edges == "leave":
                leave(edge, REASON_EDGE)
            elif edge.any():
                out = out.copy()
                for p, a, b in zip(points[edge], starts[edge], stops[edge]):
                    out[a:b, p] = out[b if a == 0 else a - 1, p]
                held = runs_mask(missing.shape, points[edge], starts[edge], stops[edge])
            points, starts, stops = points[~edge], starts[~edge], stops[~edge]
        scale = motion.scale_to_mm()
        if not points.size:
            return _TakeFill(out, None, idx, np.zeros_like(missing), held, scale, left, {}, (), {})
        want = runs_mask(missing.shape, points, starts, stops)
        extra = {"distances": self._fitted_distances(motion)} if self.learns_distances else {}
        if self.uses_view:
            extra["view"] = view
        filled_by = self._fill(fillable_mm(motion), want[:, idx], motion.rate, **extra)
        if not isinstance(filled_by, Filled):
            filled_by = Filled(filled_by)
        measures = {(int(idx[p]), int(a)): dict(v) for (p, a), v in filled_by.measures.items()}
        reasons = {(int(idx[p]), int(a)): reason for (p, a), reason in filled_by.reasons.items()}
        result = np.asarray(filled_by.values, np.float64)
        ok = np.zeros(missing.shape, bool)
        ok[:, idx] = np.isfinite(result).all(axis=2)
        whole = run_sums(~ok, points, starts, stops) == 0  # a gap is filled whole or left whole
        done = runs_mask(missing.shape, points[whole], starts[whole], stops[whole])
        leave(~whole, [REASON_EDGE if a == 0 or b == n_frames else reasons.get((int(p), int(a)), REASON_METHOD)
                       for p, a, b in zip(points[~whole], starts[~whole], stops[~whole])])
        return _TakeFill(out, result, idx, done, held, scale, left, measures, tuple(filled_by.notes),
                         dict(filled_by.shares))

    def fit_transform(self, motion: Motion, only: np.ndarray | None = None) -> FillResult:
        return self.fit([motion]).transform(motion, only)


@dataclass(frozen=True)
class _TakeFill:
    """A method's fill of one take before it becomes a :class:`FillResult`: ``out`` the take's
    positions (its own array, or a copy with the held edges), ``values`` ``_fill``'s (frames,
    len(columns), 3) mm estimates of the fillable ``columns`` (None where no gap reached it: none
    asked, or every one left or held),
    ``done`` the samples of the gaps filled whole, ``held`` those held at an edge, ``scale`` the
    take's mm per unit, ``left`` the gaps left as ((points, starts, stops), reasons) groups."""

    out: np.ndarray
    values: np.ndarray | None
    columns: np.ndarray
    done: np.ndarray
    held: np.ndarray
    scale: float
    left: list[tuple[tuple[np.ndarray, np.ndarray, np.ndarray], Sequence[str]]]
    measures: GapMeasures
    notes: tuple[str, ...]
    shares: dict[str, float]
