"""The one interface every fill method has, and the bookkeeping they share.

In the spirit of scikit-learn's imputers: ``fit`` learns from takes (for most classical
methods, the take itself; optionally other takes), ``transform`` fills a take with NaN gaps.
Subclasses implement only :meth:`FillMethod._fill`, on millimetre positions of the take's
fillable points; this class guarantees the invariants users rely on:

* observed samples come back bit for bit, and only requested gaps change;
* a gap is filled whole or left whole, with a reason (longer than ``max_gap``, marker never
  observed, no observation on one side, or the method could not fill it);
* a gap touching the take's first or last frame is treated as ``edges`` says, whatever the
  method: left (the default, as Vicon and QTM do), held at the nearest observed sample, or
  filled by the method like any other gap where it can (what evaluations do, to score every
  removed sample);
* points that are not markers (angles, forces, unlabelled trajectories) are never filled
  and never used as predictors.
"""

from __future__ import annotations

import copy
import math
from abc import ABC
from dataclasses import dataclass, field, replace
from typing import ClassVar, Mapping, Sequence

import numpy as np

from ..gaps import Gap, gap_arrays, run_sums, runs, runs_mask
from ..geometry import pair_distance_stats
from ..motion import Motion

#: Reasons a gap is left unfilled, as the summary prints them.
REASON_TOO_LONG = "longer than --max-gap"
REASON_NEVER_OBSERVED = "marker never observed in the take"
REASON_EDGE = "at the take's start or end (no observation on one side)"
REASON_METHOD = "the method could not fill it"
REASON_NOT_ASKED = "not among the gaps asked for"

#: What a fill does with a gap at the take's first or last frame (one observed side only).
EDGES = ("leave", "hold", "fill")
#: The method a result names for the samples ``edges="hold"`` held (not estimated by any method).
HELD = "hold"


def check_max_gap(max_gap: float | None) -> float | None:
    """``max_gap`` as a limit in seconds (None: no limit); ValueError for anything else."""
    if max_gap is None:
        return None
    try:
        value = float(max_gap)
    except (TypeError, ValueError):
        raise ValueError(f"max_gap must be a number of seconds or None, not {max_gap!r}") from None
    if math.isinf(value) and value > 0:
        return None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"max_gap must be a positive number of seconds or None, not {max_gap!r}")
    return value


def check_edges(edges: str) -> str:
    if edges not in EDGES:
        raise ValueError(f"edges must be one of {', '.join(EDGES)}, not {edges!r}")
    return edges


def fillable_mm(motion: Motion) -> np.ndarray:
    """(frames, fillable points, 3) positions in mm, C order: what ``_fill`` sees. Read only;
    no copy where the take is all markers in mm (an hour-long take), else a C-ordered copy (a
    fancy index over the points leaves another memory layout, which every later step of a
    whole-take method, reshapes and encodings, would copy)."""
    if motion.scale_to_mm() == 1 and motion.fillable.all() and motion.positions.flags.c_contiguous:
        view = motion.positions.view()
        view.flags.writeable = False
        return view
    return np.multiply(motion.positions[:, motion.fillable], motion.scale_to_mm(), order="C")


@dataclass(frozen=True)
class LeftGap:
    gap: Gap
    reason: str


#: What a method measured of a gap while filling it, by (point, start): name -> value.
GapMeasures = Mapping[tuple[int, int], Mapping[str, float]]


@dataclass(frozen=True)
class FillResult:
    """A filled take, which samples were filled, and which gaps were left and why.

    ``measures`` holds what the method measured of each gap on the take while filling it (the
    rigid fill: how rigid the marker and its donors are; PCA: how well the donors predict the
    marker), keyed by the take's (point, start): the default fill weighs estimates by them.
    ``notes`` are lines a user may want to read (which members the default fill used and why).
    ``shares``: the methods the filled samples came from, each one's share of their weight (the
    default fill's members; empty for a single method, whose share is all of it). ``sigma``: the
    uncertainty of every filled sample, where the method knows it.
    """

    motion: Motion
    filled: np.ndarray  # (frames, points) bool
    left: tuple[LeftGap, ...]
    method: str
    measures: GapMeasures = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    shares: dict[str, float] = field(default_factory=dict)
    #: σ of each filled sample's 3D error (mm; NaN elsewhere), where the method models its own
    #: error (the default fill: ``ensemble.uncertainty``); None where it does not
    sigma: np.ndarray | None = None
    #: which method each filled sample came from (frames, points): an index into
    #: ``source_names`` (the default fill: the member of most weight in the sample's gap), -1
    #: elsewhere; None: all from ``method``
    source: np.ndarray | None = None
    source_names: tuple[str, ...] = ()

    @property
    def n_filled(self) -> int:
        return int(self.filled.sum())

    @property
    def n_gaps_filled(self) -> int:
        """Runs of filled samples, counted per point."""
        f = self.filled.astype(np.int8)
        return int((np.diff(f, axis=0, prepend=0) == 1).sum())


#: Pairwise distance statistics learned from takes: their fillable markers' labels, and
#: ``geometry.pair_distance_stats`` over the frames of those takes that have these markers.
Distances = tuple[tuple[str, ...], tuple[np.ndarray, np.ndarray, np.ndarray]]


def learn_distances(motions: Sequence[Motion]) -> Distances | None:
    """The distance statistics ``FillMethod.fit`` learns, over the takes with the first one's
    fillable markers (None without takes)."""
    if not motions:
        return None
    first = motions[0]
    labels = [first.labels[i] for i in np.flatnonzero(first.fillable)]
    same = [m for m in motions if [m.labels[i] for i in np.flatnonzero(m.fillable)] == labels]
    return tuple(labels), pair_distance_stats(np.concatenate([fillable_mm(m) for m in same]))


class FillMethod(ABC):
    """Base class of fill methods. Parameters are constructor arguments; no state but what
    ``fit`` learns, so the same method object gives the same output for the same input."""

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    #: whether the method learns the markers' pairwise distance statistics in ``fit``
    learns_distances: ClassVar[bool] = False

    def __init__(self, max_gap: float | None = None, edges: str = "leave") -> None:
        self.max_gap = check_max_gap(max_gap)  # seconds; None fills gaps of any length
        self.edges = check_edges(edges)
        self.training_: list[Motion] = []

    def with_params(self, **params) -> "FillMethod":
        """A copy with the given shared parameters (``max_gap``, ``edges``) changed, for
        callers that must run a method they were handed under their own rules."""
        checks = {"max_gap": check_max_gap, "edges": check_edges}
        unknown = set(params) - set(checks)
        if unknown:
            raise ValueError(f"with_params takes {', '.join(checks)}, not {', '.join(sorted(unknown))}")
        other = copy.copy(self)
        for key, value in params.items():
            setattr(other, key, checks[key](value))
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

    def _fill(self, positions: np.ndarray, fill_mask: np.ndarray, rate: float, distances=None
              ) -> np.ndarray | tuple[np.ndarray, GapMeasures]:
        """Return positions (frames, points, 3) in mm with values for the samples of
        ``fill_mask`` (frames, points) that the method can fill, NaN where it cannot; or that
        and what it measured of the gaps (keyed by (column of ``positions``, start)).

        ``positions`` holds NaN for every missing sample, including ones not to fill.
        Values outside ``fill_mask`` are ignored. The default fills gap by gap through
        :meth:`_prepare` (once per take) and :meth:`_fill_gap`; methods that model the whole
        take at once override this instead. ``distances`` (methods that ``learns_distances``
        only): the pairwise distance statistics ``fit`` learned, or None.
        """
        return self._fill_gaps(positions, fill_mask, self._prepare(positions, rate, distances))

    def _fill_gaps(self, positions: np.ndarray, fill_mask: np.ndarray, context) -> np.ndarray:
        """Each gap of ``fill_mask`` through :meth:`_fill_gap`, with ``context`` from :meth:`_prepare`."""
        out = np.full_like(positions, np.nan)
        for p in np.flatnonzero(fill_mask.any(axis=0)):
            for a, b in runs(fill_mask[:, p]):
                estimate = self._fill_gap(positions, context, p, a, b)
                if estimate is not None:
                    out[a:b, p] = estimate
        return out

    def _prepare(self, positions: np.ndarray, rate: float, distances=None):
        """What every gap of the take needs (statistics, masks), computed once."""
        return np.isfinite(positions).all(axis=2)

    def _fill_gap(self, positions: np.ndarray, context, p: int, a: int, b: int) -> np.ndarray | None:
        """(b - a, 3) mm for frames [a, b) of point p, or None when this gap cannot be filled."""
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
        # gaps as arrays, not Gap objects: an hour-long take has hundreds of thousands
        fillable = motion.fillable
        idx = np.flatnonzero(fillable)
        missing = motion.missing
        points, starts, stops = gap_arrays(missing)
        keep = fillable[points]
        points, starts, stops = points[keep], starts[keep], stops[keep]
        not_asked: list[LeftGap] = []
        if only is not None:
            asked = run_sums(np.asarray(only, bool), points, starts, stops) > 0
            not_asked = [LeftGap(Gap(int(p), int(a), int(b)), REASON_NOT_ASKED)
                         for p, a, b in zip(points[~asked], starts[~asked], stops[~asked])]
            points, starts, stops = points[asked], starts[asked], stops[asked]
        never = missing.all(axis=0) & (motion.n_frames > 0)
        n_frames = motion.n_frames
        limit = None if self.max_gap is None or self.max_gap * motion.rate >= n_frames else \
            int(np.floor(self.max_gap * motion.rate + 1e-9))
        too_long = (stops - starts > limit) if limit is not None else np.zeros(points.shape, bool)
        wanted = ~never[points] & ~too_long
        left = not_asked + [LeftGap(Gap(int(p), int(a), int(b)), REASON_NEVER_OBSERVED if never[p] else REASON_TOO_LONG)
                            for p, a, b in zip(points[~wanted], starts[~wanted], stops[~wanted])]
        points, starts, stops = points[wanted], starts[wanted], stops[wanted]
        out = motion.positions
        held = np.zeros_like(missing)
        if self.edges != "fill":
            edge = (starts == 0) | (stops == n_frames)
            if self.edges == "leave":
                left += [LeftGap(Gap(int(p), int(a), int(b)), REASON_EDGE)
                         for p, a, b in zip(points[edge], starts[edge], stops[edge])]
            elif edge.any():
                out = out.copy()
                for p, a, b in zip(points[edge], starts[edge], stops[edge]):
                    out[a:b, p] = out[b if a == 0 else a - 1, p]
                held = runs_mask(missing.shape, points[edge], starts[edge], stops[edge])
            points, starts, stops = points[~edge], starts[~edge], stops[~edge]
        want = runs_mask(missing.shape, points, starts, stops)
        filled = held
        measures: GapMeasures = {}
        if points.size:
            scale = motion.scale_to_mm()
            sub = fillable_mm(motion)
            extra = {"distances": self._fitted_distances(motion)} if self.learns_distances else {}
            result = self._fill(sub, want[:, idx], motion.rate, **extra)
            if isinstance(result, tuple):
                result, column_measures = result
                measures = {(int(idx[p]), int(a)): dict(v) for (p, a), v in column_measures.items()}
            result = np.asarray(result, np.float64)
            ok = np.zeros(missing.shape, bool)
            ok[:, idx] = np.isfinite(result).all(axis=2)
            whole = run_sums(~ok, points, starts, stops) == 0  # a gap is filled whole or left whole
            done = runs_mask(missing.shape, points[whole], starts[whole], stops[whole])
            filled = done | held
            values = result / scale if scale != 1 else result
            if idx.size == motion.n_points:
                out = np.where(done[..., None], values, out)
            else:
                out = out.copy() if out is motion.positions else out
                out[:, idx] = np.where(done[:, idx, None], values, out[:, idx])
            left += [LeftGap(Gap(int(p), int(a), int(b)), REASON_EDGE if a == 0 or b == n_frames else REASON_METHOD)
                     for p, a, b in zip(points[~whole], starts[~whole], stops[~whole])]
        left.sort(key=lambda lg: (lg.gap.point, lg.gap.start))
        # out is either the input's own array (copied) or a new one made here (kept)
        filled_motion = motion.with_positions(out) if out is motion.positions else replace(motion, positions=out)
        return FillResult(filled_motion, filled, tuple(left), self.name, measures)

    def fit_transform(self, motion: Motion, only: np.ndarray | None = None) -> FillResult:
        return self.fit([motion]).transform(motion, only)
