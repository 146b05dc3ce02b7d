"""Soft distance constraints on filled samples, after the soft skeleton constraints of Tits,
Tilmanne and Dutoit (2018, PLoS ONE 13(7): e0199744): markers on one body segment keep their
distances, so a filled marker should sit where its steadiest seen neighbours' distances put it,
as far as the fill's own uncertainty allows.

Each filled sample x of marker p, with the fill's estimate b and its σ (the scale of its 3D
error the blend expects, shaped along the gap as ``ensemble.uncertainty`` shapes it), minimises

    3 |x - b|² / σ²  +  (1/k) Σ_j w_j (|x - y_j| - d_j)²

over the k markers j seen in that frame (positions y_j; d_j the mean of the pair's distance over
the take's frames that see both, w_j = 1 / (sd_j² + STEADY_MM²) as the rigid fill weighs its
donors, so that the markers on the same segment count and the others hardly): the fill as a
prior of variance σ²/3 per coordinate, and the distances as one averaged constraint (they are
not independent: they bend with the same skin and joints, so k of them say about as much as
one). Gauss-Newton from b, a 3x3 solve per sample and iteration. Only seen partners count, so
every sample is its own small problem (no filled marker leans on another filled one) and the
iterations converge.

Part of the default fill's second stage (``ensemble.blend.blend``). Measured leaving one subject
out (``benchmarks.constraints``: the six subjects' takes cut to 12 s, the five cases, seeds
0-2, and the long validation takes whole, l3 and l30, seeds 11-13; each filled by the default
fill with the blend fitted without its subject; mean RMSE per coordinate, cm, before -> after):
r20 0.598 -> 0.484, r30 1.489 -> 0.780, l3 0.847 -> 0.762, l30 5.473 -> 5.240, rec 7.027 ->
3.258; long l3 0.917 -> 0.902, long l30 4.171 -> 4.096. Behind on a few: subject 85's 3-marker
gaps (1.045 -> 1.068), 135_02's long 3-marker gap (1.196 -> 1.229), HDM bd's long 30-marker gap
(3.202 -> 3.278). The form was chosen on the same takes without the network, in an
exploration not kept as a benchmark (and before the halving below): only the 4, 6 or 8
steadiest seen markers as partners gave r20 about 0.415 but rec 8.0-9.1 against 5.1 with all;
a σ flat along the gap instead of the uncertainty model's profile was 1-3 % behind on
every case; constraints to filled markers too (solved jointly) diverged on 30-marker gaps; and
plain Gauss-Newton steps, without halving those that raise the energy, now and then ran off far
from the estimate on recorded occlusions (rec 5.40 instead of 3.26).

Where they cost: a short take whose gap covers most of it, seen only while the performer
stands still (the rendered motions of benchmarks.default_fill start and end at rest: in
13_11, 120 frames see the shin marker beside its heel, with a distance s.d. of 0.5 mm there
and 8.8 mm through the gap), so the steadiness that weighs a partner is measured where it
holds best. Compared on the same leave-one-subject-out benchmark and not kept (the figures as
above, after): each pair's s.d. pooled with its spread along the estimates over the filled
frames (r20 0.541, r30 1.359, rec 6.759: the estimates' own error took the weight of the truly
steady pairs too); a partner only where the pair was seen together for at least as many frames
as the gap lasts (r30 0.817, l3 0.830, l30 5.469, rec 6.538); each pair's s.d. at least its
spread through the gap as the marker's steadiest partner seen throughout the gap shows it
(r20 0.519, r30 0.975, l3 0.773, l30 5.180, rec 6.448: 13_11's 3-marker gaps 0.36 -> 0.17 cm,
but most cases behind); the strength of the distance term fitted per kind of gap (commit
772f6f4, reverted: r20 0.467, r30 0.763, l3 0.784).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from ..geometry import pair_distance_stats
from ..fills.parallel import run_all
from ..fills.rigid import STEADY_MM

#: Gauss-Newton iterations (seed 0 of the six subjects' takes: r30 1.09 cm after 3, 0.87 after 5, 0.79 after
#: 10 and 20; the other cases within 1 % from 3 on)
ITERATIONS = 10
#: samples solved at once: bounds memory at about CHUNK x markers x 3 x 8 bytes per array
CHUNK = 8192
#: times a step that does not lower the energy is halved before it is given up
HALVINGS = 4
#: a sample whose step is shorter than this (mm) has settled and is not iterated again: a
#: micrometre, the precision of float32 about the estimate
SETTLED_MM = 1e-3


def constrain(positions: np.ndarray, frames: np.ndarray, markers: np.ndarray, estimates: np.ndarray,
              sigma: np.ndarray, distances=None, scale: float = 1.0, iterations: int = ITERATIONS,
              jobs: int | None = 1) -> np.ndarray:
    """The filled samples' estimates moved by the distance constraints (see the module's
    docstring).

    ``positions``: the take's (frames, markers, 3), NaN where missing, in units that ``scale``
    takes to mm (passed as it is rather than converted: a long take's copy was a large share of
    the fill's memory); ``frames``, ``markers``: the filled samples' indices (S,); ``estimates``:
    their (S, 3) estimates, mm; ``sigma``: their (S,) σ, mm. A sample without a finite estimate
    or σ, or one observed, is left as it is. ``distances``: the take's ``pair_distance_stats``
    (mm) if already computed; ``jobs``: processes for the samples of a long take (None: every
    core; the result is the same for any). Returns a new (S, 3) array.

    Examples
    --------
    A filled sample 30 mm off, σ 20 mm, is drawn towards where its seen neighbours' distances
    put it:

    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> pos = read_motion(sample_path()).frames(0, 120).positions.copy()
    >>> truth = pos[55, 4].copy()
    >>> pos[50:60, 4] = np.nan
    >>> estimate = truth[None] + [[30.0, 0.0, 0.0]]
    >>> moved = constrain(pos, np.array([55]), np.array([4]), estimate, np.array([20.0]))
    >>> float(np.linalg.norm(moved - truth)) < 30.0
    True
    """
    out = np.array(estimates, np.float64)
    seen = np.isfinite(positions).all(axis=2)
    sigma = np.asarray(sigma, np.float64)
    with np.errstate(invalid="ignore"):
        use = np.flatnonzero(np.isfinite(out).all(axis=1) & ~seen[frames, markers] & np.isfinite(sigma) & (sigma > 0))
    if use.size == 0:
        return out
    if distances is None:
        distances = pair_distance_stats(positions * scale)
    mean_d, sd_d, _ = distances
    weight = 1.0 / (np.where(np.isfinite(sd_d), sd_d, np.inf) ** 2 + STEADY_MM**2)
    weight[~np.isfinite(mean_d)] = 0.0
    np.fill_diagonal(weight, 0.0)
    mean_d = np.nan_to_num(mean_d)

    def chunk(lo: int) -> np.ndarray:
        rows = use[lo:lo + CHUNK]
        tt, pp = frames[rows], markers[rows]
        return _solve(positions[tt] * scale, out[rows], sigma[rows], np.where(seen[tt], weight[pp], 0.0), mean_d[pp],
                      iterations)

    starts = range(0, use.size, CHUNK)
    moved = run_all([partial(chunk, lo) for lo in starts], jobs) if len(starts) > 1 else [chunk(0)]
    out[use] = np.concatenate(moved)
    return out


def _solved_one_by_one(hess: np.ndarray, grad: np.ndarray) -> np.ndarray:
    """Each sample's step ``hess⁻¹ grad`` solved alone, 0 where its system is singular: the steps
    that one stacked solve gives the others (it solves each system apart, and fails whole on one).

    >>> hess = np.stack([np.eye(3), np.ones((3, 3))]).astype(np.float32)
    >>> _solved_one_by_one(hess, np.ones((2, 3), np.float32)).tolist()
    [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]
    """
    step = np.zeros(grad.shape, np.result_type(hess, grad))
    for i in range(len(grad)):
        try:
            step[i] = np.linalg.solve(hess[i:i + 1], grad[i:i + 1, :, None])[0, :, 0]
        except np.linalg.LinAlgError:
            pass
    return step


def _solve(frames: np.ndarray, prior: np.ndarray, sigma: np.ndarray, weight: np.ndarray, target: np.ndarray,
           iterations: int) -> np.ndarray:
    """Samples (S,): their frames (S, markers, 3), estimates (S, 3), σ (S,), each partner's
    weight (S, markers; 0 where not seen) and target distance (S, markers)."""
    count = (weight > 0).sum(axis=1, keepdims=True)
    # in float32 about the estimate: millimetres to a micrometre, half the memory traffic of float64
    weight = (weight / np.maximum(count, 1)).astype(np.float32)
    target = target.astype(np.float32)
    with np.errstate(all="ignore"):
        partner = (np.nan_to_num(frames) - prior[:, None, :]).astype(np.float32)
    far = ~np.isfinite(partner).all(axis=2)  # beyond float32 (a damaged take): not a partner
    partner[far] = 0.0
    weight[far] = 0.0
    # floored so that a σ a damaged take gives stays finite; in float32 the floor can still be lost
    # beside the partners' terms, leaving a system singular (``_solved_one_by_one``)
    precision = np.clip(3.0 / sigma**2, 1e-12, 1e12).astype(np.float32)
    eye = np.eye(3, dtype=np.float32)
    x = np.zeros(prior.shape, np.float32)  # the move from the estimate
    diff = -partner  # x - partner, (S, markers, 3): kept from the step that was taken
    dist = np.sqrt(np.einsum("ski,ski->sk", diff, diff))
    now = np.einsum("sk,sk->s", weight, (dist - target) ** 2)
    # a sample leaves once it stops moving: its next steps would be as small or, where a step
    # found no lower energy, the same step again
    active = np.arange(len(x))
    for _ in range(iterations):
        if not active.size:
            break
        d, r, w_all, prec = diff[active], dist[active], weight[active], precision[active]
        w = np.where(r > 1e-6, w_all, 0.0)
        unit = d / np.maximum(r, 1e-6)[..., None]
        weighted = unit * w[..., None]
        grad = x[active] * prec[:, None] + np.einsum("sk,ski->si", r - target[active], weighted)
        hess = prec[:, None, None] * eye + np.matmul(weighted.transpose(0, 2, 1), unit)
        with np.errstate(all="ignore"):
            try:
                step = np.linalg.solve(hess, grad[..., None])[..., 0]
            except np.linalg.LinAlgError:  # only where a damaged take left a system singular:
                step = _solved_one_by_one(hess, grad)  # the others move as they would alone
        step[~np.isfinite(step)] = 0.0
        # a Gauss-Newton step that does not lower a sample's energy is halved, up to HALVINGS
        # times, then not taken: far from the estimate the distances alone have many minima
        taken = np.zeros(len(active), np.float32)  # the length of the step each sample took
        todo = np.arange(len(active))
        for _ in range(HALVINGS + 1):
            rows = active[todo]
            trial = x[rows] - step[todo]
            trial_diff = trial[:, None, :] - partner[rows]
            trial_dist = np.sqrt(np.einsum("ski,ski->sk", trial_diff, trial_diff))
            lower = precision[rows] * np.einsum("si,si->s", trial, trial) + \
                np.einsum("sk,sk->s", weight[rows], (trial_dist - target[rows]) ** 2)
            better = lower < now[rows]
            go = rows[better]
            x[go], diff[go], dist[go], now[go] = trial[better], trial_diff[better], trial_dist[better], lower[better]
            taken[todo[better]] = np.sqrt(np.einsum("si,si->s", step[todo[better]], step[todo[better]]))
            todo = todo[~better]
            step *= 0.5
            if not todo.size:
                break
        active = active[taken > SETTLED_MM]
    moved = prior + x
    bad = ~np.isfinite(moved).all(axis=1)  # coordinates beyond float32 (a damaged take): the estimate kept
    moved[bad] = prior[bad]
    return moved
