"""Rigid-body fill: the missing marker rides with donors that keep their distance to it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..geometry import best_fit_transform, pair_distance_stats, spans_plane
from ..gaps import runs
from .base import FillMethod
from .parallel import BATCH_BYTES
from .results import Filled, GapEstimate
from .params import Interval
from .continuity import match_gap_ends
from .kernel import kernel_mean
from .kinds import GAP_KINDS

# A donor's weight in the best fit is 1 / (sd² + STEADY_MM²), sd (mm) the spread of its distance
# to the marker over the take: the steadier a donor, the more it says where the marker is; the
# floor keeps an exactly rigid pair from taking all the weight (validation takes,
# benchmarks/rigid_weights.py: 0.1-0.5 mm equally good, larger worse).
STEADY_MM = 0.5
# On a long gap the marker's place among its donors is taken from the frames it is seen in
# whose donor shape is most like the gap frame's (``placed_by_shape``), a Gaussian kernel of
# this width relative to the typical distance between the seen frames' shapes (None: the
# place interpolated in time between the gap's ends, as for short gaps). Validation takes,
# benchmarks/rigid_place.py.
SHAPE_KERNEL: float | None = 0.25
# frames the kernel's width is measured on
SHAPE_SAMPLE = 300


#: bytes a frame of the short gaps' batched best fits holds (RigidFill._fill_gaps): a dozen (4 donors, 3)
#: float64 arrays and the 3 x 3 fits, about 512; the batch is ``fills.parallel.BATCH_BYTES`` of them
CARRY_FRAME_BYTES = 512


@dataclass(frozen=True)
class RigidContext:
    """What every gap of a take needs (``RigidFill._prepare``): which samples are observed, the
    spread and count of every pair's distance, the frames either side of a long gap that its
    measure and placing read, the length from which a gap is long, and per (frame, point) the
    last frame at or before and the first at or after it where the point is seen.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> positions = read_motion(sample_path()).frames(0, 60).positions.copy()
    >>> positions[20:35, 5] = np.nan
    >>> context = RigidFill()._prepare(positions, rate=120.0)
    >>> context.sd.shape, context.long_from, int(context.last_seen[30, 5]), int(context.next_seen[30, 5])
    ((41, 41), 41, 19, 35)
    """

    observed: np.ndarray
    sd: np.ndarray
    count: np.ndarray
    window: int
    long_from: int
    last_seen: np.ndarray
    next_seen: np.ndarray


class RigidFill(FillMethod):
    """Per gap, choose ``n_donors`` (at least 3) markers that are observed throughout the gap
    and whose distance to the missing marker varies least over the take (standard deviation
    at most ``max_distance_sd`` mm); per frame, the best-fit rotation and translation of the
    donors (each weighted by 1 / (sd² + ``steady_mm``²), sd that spread) carries the marker's
    position in the donors' frame, taken at the frames just before and after the gap and
    interpolated linearly between them (so the fill meets both ends). A gap at the take's
    edge uses its one side. On a long gap (``fills.kinds``: 0.34 s or more) that
    position is instead, at each gap frame, the kernel-weighted mean of its positions in the
    donors' frame at the frames within 10 s where it is seen, weighted by how alike the
    donors' shape is there (``shape_kernel``, ``placed_by_shape``), joined to both ends, and
    the result's ``measures`` say how far the marker and its donors are from a rigid body in
    this take (``rigidity_mm``, over the frames within 10 s of the gap, and ``rigidity_frames``,
    how many frames that saw): what the default fill weighs the estimate by.

    Assumes the marker and its donors form a rigid body (one segment); skin motion and joint
    crossings break that, which the distance spread measures. Gaps with fewer than three
    such donors, or collinear ones, are left.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 120)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = np.nan  # short: carried by the donors from both ends
    >>> pos[50:100, 20] = np.nan  # long: placed by the donors' shape, and measured
    >>> result = RigidFill().fit_transform(take.with_positions(pos))
    >>> err = np.linalg.norm(result.motion.positions[20:35, 5] - take.positions[20:35, 5], axis=1)
    >>> result.n_filled, bool(err.max() < 3.0)  # mm
    (65, True)
    >>> sorted(result.measures[(20, 50)])
    ['rigidity_frames', 'rigidity_mm']
    """

    name = "rigid"
    learns_distances = True
    summary = "rigid-body fill from 3+ donor markers at near-constant distance (best-fit rotation per frame)"
    parameter_constraints = {
        **FillMethod.parameter_constraints,
        "n_donors": Interval(int, 3, None),  # a rigid body needs at least 3 donors
        "max_distance_sd": Interval(float, 0, None),
        "steady_mm": Interval(float, 0, None, closed="neither") | None,
        "shape_kernel": Interval(float, 0, None, closed="neither") | None,
    }

    def __init__(self, max_gap: float | None = None, edges: str = "leave", n_donors: int = 4, max_distance_sd: float = 15.0,
                 steady_mm: float | None = STEADY_MM,
                 shape_kernel: float | None = SHAPE_KERNEL) -> None:
        super().__init__(max_gap, edges)
        # Markers ride on skin and cross joints: a wrist marker sits elsewhere among its
        # donors when the wrist bends. Over a long gap the place at its ends says little about
        # the middle, and the frames where the donors were shaped as they are now say more.
        self.shape_kernel = shape_kernel
        self.steady_mm = steady_mm  # None: every donor weighs the same in the best fit
        self.n_donors = n_donors
        self.max_distance_sd = max_distance_sd

    def _prepare(self, positions, rate, distances=None) -> RigidContext:
        _, sd, count = distances or pair_distance_stats(positions)
        observed = np.isfinite(positions).all(axis=2)
        return RigidContext(observed, sd, count, int(round(10 * rate)), GAP_KINDS.long_frames(rate),
                            *_nearest_observed(observed))

    def _fill_gaps(self, positions: np.ndarray, fill_mask: np.ndarray, context: RigidContext) -> Filled:
        """Each gap of ``fill_mask`` from its plan (:meth:`_plan`): a short gap carried by its
        donors from both ends, ``BATCH_BYTES`` of short gaps' best fits at a time
        (:func:`_carried_gaps`: on a 5-minute take of 12 000 short gaps, one batched fit per gap
        was most of the fill's time, in Python's calls); a long one by :meth:`_fill_long`."""
        out = np.full_like(positions, np.nan)
        measures: dict = {}
        short: list[ShortGap] = []  # waiting for their fits
        waiting = 0  # their frames and reference frames

        def carry_waiting() -> None:
            for gap, est in zip(short, _carried_gaps(positions, short)):
                out[gap.start:gap.stop, gap.point] = est
            short.clear()

        for p in np.flatnonzero(fill_mask.any(axis=0)):
            for a, b in runs(fill_mask[:, p]):
                plan = self._plan(positions, context, p, a, b)
                if plan is None:
                    continue
                if b - a < context.long_from:
                    short.append(ShortGap(int(p), int(a), int(b), *plan))
                    waiting += b - a + len(plan[1])
                    if waiting * CARRY_FRAME_BYTES >= BATCH_BYTES:
                        carry_waiting()
                        waiting = 0
                    continue
                estimate = self._fill_long(positions, context, p, a, b, plan)
                measures[(int(p), int(a))] = estimate.measures
                if estimate.values is not None:
                    out[a:b, p] = estimate.values
        carry_waiting()
        return Filled(out, measures)

    def _fill_long(self, positions: np.ndarray, context: RigidContext, p: int, a: int, b: int, plan: tuple
                   ) -> GapEstimate:
        """A long gap: placed by the donors' shape where it can be, and measured."""
        window = context.window
        frames = np.arange(max(0, a - window), min(positions.shape[0], b + window))
        step = max(1, frames.size // 600)  # a few hundred frames tell the spread well enough
        donors, refs, weights = plan
        measures = {"rigidity_mm": rigidity_error(positions, p, donors, refs[0], frames[::step], weights),
                    "rigidity_frames": int(context.observed[frames][:, donors + [p]].all(axis=1).sum())}
        est = None
        if self.shape_kernel is not None:
            est = placed_by_shape(positions, p, donors, refs[0], a, b, weights, window, self.shape_kernel)
        return GapEstimate(est if est is not None else self._estimate(positions, p, a, b, *plan), measures)

    def _plan(self, positions, context: RigidContext, p, a, b):
        """(donors, reference frames, donor weights) for the gap, or None."""
        observed, sd, count = context.observed, context.sd, context.count
        last_seen, next_seen = context.last_seen, context.next_seen
        sd_p, count_p = sd[p], count[p]
        through = observed[a:b].all(axis=0)
        # reference frames: nearest frames on each side where p is observed
        before = last_seen[a - 1, p] if a > 0 else -1
        after = next_seen[b, p] if b < observed.shape[0] else -1
        refs = ([int(before)] if before >= 0 else []) + ([int(after)] if after >= 0 else [])
        if not refs:
            return None
        ok = through & observed[refs].all(axis=0) & (count_p > 10) & (sd_p <= self.max_distance_sd)
        ok[p] = False
        order = [int(j) for j in np.argsort(np.where(ok, sd_p, np.inf)) if ok[j]]
        donors: list[int] = []
        for j in order:
            trial = donors + [j]
            if len(trial) >= 3 and not spans_plane(positions[refs[0], trial]):
                continue
            donors = trial
            if len(donors) == self.n_donors:
                break
        if len(donors) < 3:
            return None
        weights = None if self.steady_mm is None else 1.0 / (sd_p[donors] ** 2 + self.steady_mm**2)
        return donors, refs, weights

    def _estimate(self, positions, p, a, b, donors, refs, weights):
        return _carried_gaps(positions, [ShortGap(p, a, b, donors, refs, weights)])[0]


def _nearest_observed(observed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per (frame, point), the last frame at or before it and the first at or after it where
    the point is observed (-1 where none): a gap's reference frames in constant time, where
    searching the whole column for each gap made long takes' fills quadratic."""
    n = observed.shape[0]
    frames = np.arange(n)[:, None]
    last = np.maximum.accumulate(np.where(observed, frames, -1), axis=0)
    following = np.where(observed, frames, n)[::-1]
    first = np.minimum.accumulate(following, axis=0)[::-1]
    return last, np.where(first < n, first, -1)


class ShortGap(NamedTuple):
    """A short gap of marker ``point`` over [start, stop), as the rigid fill plans it: its donors,
    reference frames (the nearest seen frames before and after it, or the one it has) and the
    donors' weights (None: equal)."""

    point: int
    start: int
    stop: int
    donors: list[int]
    refs: list[int]
    weights: np.ndarray | None


def _carried_gaps(positions: np.ndarray, gaps: list[ShortGap]) -> list[np.ndarray]:
    """Each short gap filled as the rigid fill fills it: the marker carried by its donors'
    best-fit motion from their pose at the first reference frame, from each reference frame
    (:func:`carried`), the two interpolated linearly across the gap. The fits of the gaps with as
    many donors (and weights or none) are made at once, each as it would be alone.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> pos = read_motion(sample_path()).frames(0, 60).positions
    >>> one, two = ShortGap(5, 20, 30, [0, 1, 2], [19, 30], None), ShortGap(6, 40, 45, [0, 1, 2], [39, 45], None)
    >>> a, b = _carried_gaps(pos, [one, two])
    >>> a.shape, b.shape, bool(np.array_equal(a, _carried_gaps(pos, [one])[0]))
    ((10, 3), (5, 3), True)
    """
    out: list = [None] * len(gaps)
    groups: dict[tuple[int, bool], list[int]] = {}
    for i, gap in enumerate(gaps):
        groups.setdefault((len(gap.donors), gap.weights is None), []).append(i)
    for idx in groups.values():
        rows = [np.concatenate([np.arange(gaps[i].start, gaps[i].stop), gaps[i].refs]) for i in idx]
        counts = np.array([r.size for r in rows])
        at = np.concatenate(rows)
        donors = np.repeat(np.array([gaps[i].donors for i in idx]), counts, axis=0)  # (rows, donors)
        shapes = np.repeat(np.stack([positions[gaps[i].refs[0], gaps[i].donors] for i in idx]), counts, axis=0)
        weights = None if gaps[idx[0]].weights is None else np.repeat(np.stack([gaps[i].weights for i in idx]),
                                                                      counts, axis=0)
        r, t = best_fit_transform(shapes, positions[at[:, None], donors], weights)
        first = np.concatenate(([0], np.cumsum(counts)))
        for j, i in enumerate(idx):
            gap = gaps[i]
            fits = slice(first[j], first[j + 1])
            estimates = _from_references(positions, gap.point, gap.refs, r[fits], t[fits])
            if len(estimates) == 1:
                out[i] = estimates[0]
                continue
            lo, hi = gap.refs
            w = ((np.arange(gap.start, gap.stop) - lo) / (hi - lo))[:, None]
            out[i] = (1 - w) * estimates[0] + w * estimates[1]
    return out


def _from_references(positions: np.ndarray, p: int, refs: list[int], r: np.ndarray, t: np.ndarray) -> list[np.ndarray]:
    """Marker p at the frames whose best fits ``r``, ``t`` come first, once for each reference
    frame in ``refs`` (whose fits follow theirs): its place among the donors as seen there,
    carried by the fits."""
    n = len(r) - len(refs)
    out = []
    for k, f in enumerate(refs, start=n):
        local = r[k].T @ (positions[f, p] - t[k])  # the marker in the template's frame
        out.append(np.einsum("fij,j->fi", r[:n], local) + t[:n])
    return out


def carried(positions: np.ndarray, p: int, donors: list[int], template: int, refs: list[int],
            frames: np.ndarray, weights: np.ndarray | None = None) -> list[np.ndarray]:
    """Marker p at ``frames`` (where the donors are observed) carried by the best-fit motion of
    ``donors`` (weighted by ``weights``, equal if None) from their pose at frame ``template``,
    once for each reference frame in ``refs`` (the marker's place among the donors as seen there).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> body = rng.normal(size=(5, 3)) * 100  # five markers of one rigid body
    >>> a = np.linspace(0.0, 1.0, 30)
    >>> c, s, o, i = np.cos(a), np.sin(a), np.zeros(30), np.ones(30)
    >>> turn = np.stack([np.stack([c, -s, o], 1), np.stack([s, c, o], 1), np.stack([o, o, i], 1)], 1)
    >>> positions = np.einsum("fij,pj->fpi", turn, body) + a[:, None, None] * 50  # turning and moving
    >>> [est] = carried(positions, 4, [0, 1, 2, 3], template=0, refs=[9], frames=np.arange(10, 20))
    >>> est.shape, bool(np.allclose(est, positions[10:20, 4]))
    ((10, 3), True)
    """
    shape = positions[template, donors]
    at = np.concatenate([frames, refs])  # the gap's frames and the references: one batched fit
    r, t = best_fit_transform(np.broadcast_to(shape, (at.size,) + shape.shape), positions[at][:, donors], weights)
    return _from_references(positions, p, refs, r, t)


def placed_by_shape(positions: np.ndarray, p: int, donors: list[int], template: int, a: int, b: int,
                    weights: np.ndarray | None, window: int, bandwidth: float) -> np.ndarray | None:
    """Marker p over the gap [a, b), (b - a, 3), carried by its donors' best-fit motion from
    their pose at ``template``, at the place among them (in their frame) it had in the frames
    within ``window`` of the gap where it is seen, each weighted by how alike the donors' shape
    (their deformation from the template pose, in their frame) is to theirs at the gap frame:
    a Gaussian kernel ``bandwidth`` times the median distance between seen frames' shapes
    wide. Joined to the samples at the gap's ends. None with fewer than 10 such frames.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> body = rng.normal(size=(5, 3)) * 100
    >>> a = np.linspace(0.0, 1.0, 40)
    >>> c, s, o, i = np.cos(a), np.sin(a), np.zeros(40), np.ones(40)
    >>> turn = np.stack([np.stack([c, -s, o], 1), np.stack([s, c, o], 1), np.stack([o, o, i], 1)], 1)
    >>> truth = np.einsum("fij,pj->fpi", turn, body)
    >>> positions = truth.copy()
    >>> positions[10:20, 4] = np.nan
    >>> est = placed_by_shape(positions, 4, [0, 1, 2, 3], 0, 10, 20, None, window=40, bandwidth=1.0)
    >>> est.shape, bool(np.allclose(est, truth[10:20, 4]))
    ((10, 3), True)
    >>> positions[:, 4] = np.nan  # never seen near the gap: nothing to place it by
    >>> placed_by_shape(positions, 4, [0, 1, 2, 3], 0, 10, 20, None, window=40, bandwidth=1.0) is None
    True
    """
    n = positions.shape[0]
    frames = np.arange(max(0, a - window), min(n, b + window))
    ok = np.isfinite(positions[frames][:, donors + [p]]).all(axis=(1, 2))
    seen = frames[ok]
    query = np.arange(max(0, a - 1), min(n, b + 1))  # the gap and the frame either side
    if seen.size < 10 or not np.isfinite(positions[query][:, donors]).all():
        return None
    shape = positions[template, donors]

    def in_donor_frame(at: np.ndarray):
        r, t = best_fit_transform(np.broadcast_to(shape, (at.size,) + shape.shape), positions[at][:, donors], weights)
        deformation = np.einsum("fji,fpj->fpi", r, positions[at][:, donors] - t[:, None, :]) - shape
        return r, t, deformation.reshape(at.size, -1)

    r_s, t_s, shape_s = in_donor_frame(seen)
    place = np.einsum("fji,fj->fi", r_s, positions[seen, p] - t_s)  # p among its donors where seen
    sample = shape_s[np.linspace(0, seen.size - 1, min(seen.size, SHAPE_SAMPLE)).astype(int)]
    spread = np.median(((sample[:, None, :] - sample[None, :, :]) ** 2).sum(axis=2))
    h2 = 2.0 * bandwidth**2 * spread + 1e-12
    r_q, t_q, shape_q = in_donor_frame(query)
    local = kernel_mean(shape_q, shape_s, place, h2)
    estimate = np.full((n, 3), np.nan)
    estimate[query] = np.einsum("fij,fj->fi", r_q, local) + t_q
    return match_gap_ends(estimate, positions[:, p], a, b)


def rigidity_error(positions: np.ndarray, p: int, donors: list[int], ref: int, frames: np.ndarray,
                   weights: np.ndarray | None = None) -> float:
    """RMSE per coordinate (mm) of carrying marker p with ``donors`` from frame ``ref`` to
    ``frames`` where all of them are observed: how far p and its donors are from a rigid body
    in this take, which is what a rigid fill of p with them gets wrong.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> body = rng.normal(size=(5, 3)) * 100
    >>> a = np.linspace(0.0, 1.0, 30)
    >>> c, s, o, i = np.cos(a), np.sin(a), np.zeros(30), np.ones(30)
    >>> turn = np.stack([np.stack([c, -s, o], 1), np.stack([s, c, o], 1), np.stack([o, o, i], 1)], 1)
    >>> positions = np.einsum("fij,pj->fpi", turn, body)
    >>> bool(rigidity_error(positions, 4, [0, 1, 2, 3], 0, np.arange(30)) < 1e-9)  # a rigid body
    True
    >>> positions[:, 4] += rng.normal(size=(30, 3)) * 2.0  # the marker wobbles 2 mm per coordinate
    >>> 1.0 < rigidity_error(positions, 4, [0, 1, 2, 3], 0, np.arange(30)) < 4.0
    True
    """
    obs = np.isfinite(positions[frames][:, donors + [p]]).all(axis=(1, 2))
    frames = frames[obs]
    if not frames.size:
        return float("nan")
    est = carried(positions, p, donors, ref, [ref], frames, weights)[0]
    return float(np.sqrt(np.mean((est - positions[frames, p]) ** 2)))
