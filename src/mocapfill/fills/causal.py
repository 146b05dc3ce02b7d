"""A causal fill: every missing sample from the frames up to it alone, as a live stream allows.

Per frame of a gap of marker p, the markers seen both there and in the gap's last frame before
it (frame r, where p was seen) carry p from r: the best-fit rotation and translation of the
``n_donors`` steadiest of them (their distance to p varying least in the frames before the gap,
with a prior that grows with the distance, :func:`expected_spread`; weights 1 / (spread² +
``rigid.STEADY_MM``²), as the rigid fill weighs them by their spread), else, with fewer than
three that span a plane, the mean displacement of the nearest ones, else p held where it was
last seen. Unlike the rigid fill no donor is refused for being unsteady: the weights already
say how much each counts, and carrying by the steadiest markers there are beat translating with
the nearest (20 % random gaps, 3 seeds: 02_01 1.65 -> 1.12 cm, the first 12 s of 135_02 2.00
-> 1.14; 5 s gaps of 3 markers 1.54 -> 1.78 and 1.86 -> 1.86, against a 15 mm cap on the
distance's spread). Nothing after the frame
is read: not the gap's other end, not which markers stay seen later in the gap, not distance
statistics of later frames (they are taken from whole seconds before the gap starts).

The prior: a take that starts still (a performer standing before the move, as many do) makes
every pair's distance steady, and by the spread alone a toe was carried by the other foot's
markers, up to a metre off once the legs moved (85_12's first 12 s, a 5 s gap from 3.5 s).
``benchmarks.causal_prior`` (the six subjects' 12 s takes, seeds 0-9, 2026-12-24) chose 0.01 mm
per mm of distance on all six and on five of the six leave-one-out folds (0.03 without subject
85); held out, pooled RMSE per coordinate r20 / l3 / l30 / rec 1.452 / 4.671 / 9.703 / 4.982 ->
1.347 / 1.971 / 9.408 / 4.438 cm.
"""

from __future__ import annotations

import numpy as np

from ..gaps import gap_arrays
from ..geometry import best_fit_transform, distance_moments, pair_distance_stats, spans_plane
from .base import FillMethod
from .params import Interval
from .rigid import STEADY_MM

#: The spread (mm) of a pair's distance expected per mm of distance before the take has shown it
#: (:func:`expected_spread`): chosen leaving one subject out, ``benchmarks.causal_prior``.
SPREAD_PER_MM = 0.01


class CausalFill(FillMethod):
    """Fills each gap frame by frame from the past only (see the module's docstring): what
    ``fill --online`` does. ``n_donors`` (at least 3) as the rigid fill's; ``near`` markers at
    most for the displacement fallback; ``spread_per_mm`` the donors' prior (:func:`expected_spread`).
    Gaps at the take's start have no past and are left.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = np.nan
    >>> pos[:5, 6] = np.nan  # at the start: no past to fill it from
    >>> result = CausalFill().fit_transform(take.with_positions(pos))
    >>> err = np.linalg.norm(result.motion.positions[20:35, 5] - take.positions[20:35, 5], axis=1)
    >>> result.n_filled, len(result.left), bool(err.max() < 5.0)  # mm
    (15, 1, True)
    >>> CausalFill(n_donors=2)
    Traceback (most recent call last):
    ...
    ValueError: ...n_donors...
    """

    name = "causal"
    summary = "frame by frame from the past only: carried by the steadiest seen markers (what --online runs)"
    parameter_constraints = {**FillMethod.parameter_constraints,
                             "n_donors": Interval(int, 3, None),  # a rigid body needs at least 3 donors
                             "near": Interval(int, 1, None), "spread_per_mm": Interval(float, 0, None)}

    def __init__(self, max_gap: float | None = None, edges: str = "leave", n_donors: int = 4, near: int = 3,
                 spread_per_mm: float = SPREAD_PER_MM) -> None:
        super().__init__(max_gap, edges)
        self.n_donors = n_donors
        self.near = near
        self.spread_per_mm = spread_per_mm

    def _fill(self, positions, fill_mask, rate):
        observed = np.isfinite(positions).all(axis=2)
        step = max(1, int(round(rate)))
        stats = _past_distance_stats(positions, step)
        out = np.full_like(positions, np.nan)
        for p, a, b in zip(*gap_arrays(fill_mask)):
            p, a, b = int(p), int(a), int(b)
            if a == 0:
                continue  # nothing seen before it
            r = a - 1
            k = a // step  # whole steps seen before the gap, or the frames before it in the first
            mean_d, sd = stats[k - 1] if k > 0 else pair_distance_stats(positions[:a])[:2]
            spread = expected_spread(mean_d[p], sd[p], self.spread_per_mm)
            seen = observed[a:b] & observed[r][None, :]
            seen[:, p] = False
            # runs of frames that see the same markers: one plan each, the steadiest donors seen
            change = np.flatnonzero((seen[1:] != seen[:-1]).any(axis=1)) + 1
            for lo, hi in zip(np.concatenate(([0], change)), np.concatenate((change, [b - a]))):
                plan = choose_donors(positions[r], seen[lo], mean_d[p], spread, self.n_donors, self.near)
                out[a + lo:a + hi, p] = carry_with(plan, positions[r], positions[a + lo:a + hi], p)
        return out


def expected_spread(mean_p: np.ndarray, sd_p: np.ndarray, per_mm: float = SPREAD_PER_MM) -> np.ndarray:
    """How much (mm) each marker's distance to p can be expected to vary: the spread seen so far
    and a prior of ``per_mm`` (:data:`SPREAD_PER_MM`) per mm of distance, added in quadrature. While the body
    has held still every pair has been steady, a marker on the other foot as much as one on the
    same; the prior then prefers the nearest, the likeliest on p's segment, and once the body has
    moved, the spreads seen across its joints (tens of mm) outweigh it.

    Examples
    --------
    >>> expected_spread(np.array([100.0, 1000.0]), np.array([0.0, 0.0])).tolist()  # a still start: the prior
    [1.0, 10.0]
    >>> expected_spread(np.array([100.0]), np.array([30.0])).round(3).tolist()  # once the body moved
    [30.017]
    """
    return np.sqrt(sd_p**2 + (per_mm * mean_p) ** 2)


def choose_donors(ref: np.ndarray, seen: np.ndarray, mean_p: np.ndarray, spread: np.ndarray, n_donors: int = 4,
                  near: int = 3) -> tuple[str, np.ndarray, np.ndarray | None]:
    """How p is carried with the markers ``seen``, from every marker's mean distance to p and its
    :func:`expected_spread`: ("rigid", the steadiest that span a plane, their weights), ("near",
    the nearest, None) or ("hold", none, None).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> ref = rng.normal(size=(6, 3)) * 100  # the markers' last frame before p's gap; p = 5
    >>> mean_p = np.linalg.norm(ref - ref[5], axis=1)
    >>> spread = expected_spread(mean_p, np.zeros(6))
    >>> seen = np.array([True, True, True, True, True, False])
    >>> how, donors, weights = choose_donors(ref, seen, mean_p, spread, n_donors=4)
    >>> how, len(donors), weights.shape
    ('rigid', 4, (4,))
    >>> seen[2:] = False  # two seen markers cannot carry a rigid body: the nearest translate it
    >>> choose_donors(ref, seen, mean_p, spread)[0]
    'near'
    """
    steady = np.flatnonzero(seen & np.isfinite(spread))
    steady = steady[np.argsort(spread[steady], kind="stable")]
    donors: list[int] = []
    for j in steady.tolist():
        trial = donors + [j]
        if len(trial) >= 3 and not spans_plane(ref[trial]):
            continue
        donors = trial
        if len(donors) == n_donors:
            break
    if len(donors) >= 3:
        return "rigid", np.array(donors), 1.0 / (spread[donors] ** 2 + STEADY_MM**2)
    nearest = np.flatnonzero(seen & np.isfinite(mean_p))
    if nearest.size == 0:
        return "hold", nearest, None
    return "near", nearest[np.argsort(mean_p[nearest], kind="stable")][:near], None


def plan_steadiness(plan: tuple[str, np.ndarray, np.ndarray | None], spread: np.ndarray) -> float:
    """The :func:`expected_spread` (mm) of p's distance to the donors of a :func:`choose_donors`
    plan (``spread``: every marker's), RMS over the donors (a rigid plan: with its weights): the less it varies, the better
    the donors carry p. NaN for a plan that holds p.

    Examples
    --------
    >>> spread = np.array([1.0, 2.0, 3.0, np.nan])
    >>> plan_steadiness(("near", np.array([0, 2]), None), spread)  # RMS of 1 and 3
    2.23606797749979
    >>> plan_steadiness(("hold", np.array([], int), None), spread)
    nan
    """
    how, donors, weights = plan
    if how == "hold":
        return np.nan
    sd2 = spread[donors] ** 2
    return float(np.sqrt(sd2.mean() if weights is None else (weights * sd2).sum() / weights.sum()))


def carry_with(plan: tuple[str, np.ndarray, np.ndarray | None], ref: np.ndarray, frames: np.ndarray, p: int
               ) -> np.ndarray:
    """p at ``frames`` by a :func:`choose_donors` plan: the donors' best-fit motion from ``ref``
    carries p's place among them there (in ``ref``'s own frame, so its place is ref[p]).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> ref = rng.normal(size=(5, 3)) * 100
    >>> frames = ref[None] + np.array([[10.0, 0.0, 0.0], [20.0, 0.0, 0.0]])[:, None]  # all moved along x
    >>> plan = ("rigid", np.array([0, 1, 2, 3]), np.ones(4))
    >>> bool(np.allclose(carry_with(plan, ref, frames, 4), frames[:, 4]))
    True
    >>> carry_with(("hold", np.array([], int), None), ref, frames, 4).tolist() == [ref[4].tolist()] * 2
    True
    """
    how, donors, weights = plan
    if how == "rigid":
        shape = ref[donors]
        rot, t = best_fit_transform(np.broadcast_to(shape, (len(frames),) + shape.shape), frames[:, donors], weights)
        return np.einsum("fij,j->fi", rot, ref[p]) + t
    if how == "near":
        return ref[p] + (frames[:, donors] - ref[donors]).mean(axis=1)
    return np.broadcast_to(ref[p], (len(frames), 3)).copy()


class CausalFiller:
    """The causal fill as a stream: ``step(frame)`` takes one frame ((points, 3) mm, NaN where
    a marker is missing) and returns it with every missing marker that was seen before filled
    (observed markers passed through unchanged; a marker not yet seen stays NaN), as
    :class:`CausalFill` fills a whole take with ``edges="fill"``. Keeps the distance sums of the
    frames so far and, per missing marker, the frame where it was last seen.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.fills.causal import CausalFiller
    >>> rng = np.random.default_rng(0)
    >>> body = rng.normal(size=(5, 3)) * 100
    >>> stream = CausalFiller(n_points=5, rate=100)
    >>> for t in range(150):
    ...     frame = body + [t, 0.0, 0.0]
    ...     if t >= 120:
    ...         frame[2] = np.nan          # marker 2 occluded
    ...     out = stream.step(frame)
    >>> bool(np.allclose(out[2], body[2] + [149, 0, 0]))
    True
    """

    def __init__(self, n_points: int, rate: float, n_donors: int = 4, near: int = 3,
                 spread_per_mm: float = SPREAD_PER_MM) -> None:
        self.n_points = n_points
        self.step_frames = max(1, int(round(rate)))
        self.n_donors = n_donors
        self.near = near
        self.spread_per_mm = spread_per_mm
        self.reset()

    def reset(self) -> None:
        k = self.n_points
        self.frames_seen = 0
        self.sums = [np.zeros((k, k)) for _ in range(3)]  # Σd, Σd², count over the frames so far
        self.at_step = [np.zeros((k, k)) for _ in range(3)]  # the same at the last whole step
        self.previous: np.ndarray | None = None
        self.gaps: dict[int, _Carry] = {}  # per missing marker that was seen before

    def step(self, frame: np.ndarray) -> np.ndarray:
        frame = np.array(frame, np.float64)  # a copy: it is kept as a reference frame, and callers reuse buffers
        if frame.shape != (self.n_points, 3):
            raise ValueError(f"a frame of this stream is ({self.n_points}, 3) mm, not {frame.shape}")
        seen = np.isfinite(frame).all(axis=1)
        out = frame.copy()
        stats = None
        rigid = []  # the gaps carried by a rigid plan this frame: one batched best fit for all
        for p in np.flatnonzero(~seen).tolist():
            gap = self.gaps.get(p)
            if gap is None:
                if self.previous is None or not np.isfinite(self.previous[p]).all():
                    continue  # not seen yet: nothing to carry
                stats = self._stats() if stats is None else stats
                gap = self.gaps[p] = _Carry(self.previous, stats[0][p],
                                            expected_spread(stats[0][p], stats[1][p], self.spread_per_mm))
            both = seen & gap.ref_seen
            both[p] = False
            if gap.before is None or not np.array_equal(gap.before[gap.decides], both[gap.decides]):
                gap.choose(both, p, self.n_donors, self.near)
            gap.before = both
            if gap.terms is not None:
                rigid.append(gap.terms)
            else:
                out[p] = carry_with(gap.plan, gap.ref, frame[None], p)[0]
        if rigid:
            out[[terms[5] for terms in rigid]] = _carry_rigid(frame, rigid)
        for p in [q for q in self.gaps if seen[q]]:
            del self.gaps[p]
        self._add(frame, seen)
        self.previous = frame
        return out

    def steadiness(self, p: int) -> float:
        """How steady (mm) the donors carrying missing marker ``p`` this frame have been
        (:func:`plan_steadiness`); NaN where ``p`` is seen, not yet seen, or held."""
        gap = self.gaps.get(p)
        return np.nan if gap is None else gap.steadiness

    def _stats(self) -> tuple[np.ndarray, np.ndarray]:
        """(mean, sd) of the pairwise distances as the batch fill takes them at a gap's start:
        over the whole steps so far, or over the frames so far within the first step."""
        return distance_moments(*(self.at_step if self.frames_seen >= self.step_frames else self.sums))

    def _add(self, frame: np.ndarray, seen: np.ndarray) -> None:
        filled = np.where(seen[:, None], frame, 0.0)
        d = np.sqrt(((filled[:, None, :] - filled[None, :, :]) ** 2).sum(axis=2))
        both = (seen[:, None] & seen[None, :]).astype(np.float64)
        self.sums[0] += d * both
        self.sums[1] += d * d * both
        self.sums[2] += both
        self.frames_seen += 1
        if self.frames_seen % self.step_frames == 0:
            self.at_step = [s.copy() for s in self.sums]


class _Carry:
    """A missing marker's carry in the stream: its reference frame (where it was last seen), its
    mean distances and their expected spread then, and the plan that carries it with what the
    plan rests on."""

    __slots__ = ("ref", "ref_seen", "mean_p", "spread", "before", "decides", "plan", "terms", "steadiness")

    def __init__(self, ref: np.ndarray, mean_p: np.ndarray, spread: np.ndarray) -> None:
        self.ref, self.mean_p, self.spread = ref, mean_p, spread
        self.ref_seen = np.isfinite(ref).all(axis=1)
        self.before: np.ndarray | None = None  # the markers seen with it when the plan was last checked
        self.decides = np.zeros(len(ref), bool)
        self.plan = None
        self.terms = None  # a rigid plan's fixed terms (_rigid_terms)
        self.steadiness = np.nan

    def choose(self, both: np.ndarray, p: int, n_donors: int, near: int) -> None:
        """A new plan from the markers ``both`` seen now and in the reference frame, and the
        markers whose being seen decides it: a rigid plan of its full count of donors rests only
        on the markers at least as steady as its last donor, so it holds while their being seen
        does not change; another, while nothing does."""
        self.plan = how, donors, _ = choose_donors(self.ref, both, self.mean_p, self.spread, n_donors, near)
        self.terms = _rigid_terms(self.plan, self.ref, p, n_donors) if how == "rigid" else None
        self.steadiness = plan_steadiness(self.plan, self.spread)
        if how == "rigid" and len(donors) == n_donors:
            self.decides = np.isfinite(self.spread) & (self.spread <= self.spread[donors].max())
        else:
            self.decides = np.ones(len(both), bool)


def _rigid_terms(plan, ref: np.ndarray, p: int, width: int):
    """What a rigid plan's best fit needs that does not change while it holds: the donors
    (padded to ``width`` with weight 0), their normalised weights, their weighted centroid in
    ``ref``, the weighted centred shape (3, width), p's place about that centroid, and p."""
    _, donors, weights = plan
    pad = width - len(donors)
    index = np.concatenate([donors, np.repeat(donors[:1], pad)])
    w = np.concatenate([weights, np.zeros(pad)]) / weights.sum()
    shape = ref[index]
    centroid = w @ shape
    return index, w, centroid, ((shape - centroid) * w[:, None]).T, ref[p] - centroid, p


def _carry_rigid(frame: np.ndarray, terms: list) -> np.ndarray:
    """``carry_with`` of rigid plans for one frame, all gaps at once: the weighted Kabsch fit
    (as ``geometry.best_fit_transform``) batched over the gaps, (gaps, 3)."""
    index = np.stack([t[0] for t in terms])
    w = np.stack([t[1] for t in terms])
    target = frame[index]  # (gaps, width, 3)
    centroid = np.einsum("gk,gkj->gj", w, target)
    h = np.stack([t[3] for t in terms]) @ (target - centroid[:, None, :])
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.swapaxes(vt, -1, -2) @ np.swapaxes(u, -1, -2)))
    vt[:, 2, :] *= d[:, None]  # diag(1, 1, d) between them: no reflection
    rot = np.swapaxes(vt, -1, -2) @ np.swapaxes(u, -1, -2)
    return np.einsum("gij,gj->gi", rot, np.stack([t[4] for t in terms])) + centroid


def _past_distance_stats(positions: np.ndarray, step: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(mean, sd) of every pair's distance over frames [0, (k + 1)·step), for k = 0, 1, ...:
    what a stream knows at each whole step."""
    k = positions.shape[1]
    s1 = np.zeros((k, k))
    s2 = np.zeros((k, k))
    count = np.zeros((k, k))
    out = []
    for start in range(0, positions.shape[0], step):
        mean_b, sd_b, count_b = pair_distance_stats(positions[start:start + step])
        c = count_b.astype(np.float64)
        s1 += np.nan_to_num(mean_b) * c
        s2 += (np.nan_to_num(sd_b) ** 2 + np.nan_to_num(mean_b) ** 2) * c
        count += c
        out.append(distance_moments(s1, s2, count))
    return out
