"""Distance-weighted PCA fill after Gløersen & Federolf (2016), "PredictMissingMarkers".

Reference: Gløersen Ø, Federolf P (2016) Predicting Missing Marker Trajectories in Human
Motion Data Using Marker Intercorrelations. PLoS ONE 11(3): e0152616. Strategy R2: each
marker with gaps is reconstructed on its own; every coordinate (less the translation) is
normalised to unit variance over the frames learned from, then weighted by exp(-d²/(2σ²)) of
the marker's distance to the missing one (σ = ``weight_scale`` = 200 mm), weight
``mm_weight`` = 0.02 on the missing marker itself; the PCA of that data and the PCA of the
same with the missing marker's coordinates zeroed are linked as in Federolf (2013) to carry
the other markers' scores to the missing marker; the PCs kept reach ``min_cum_sv`` = 0.99 of
the summed singular values. Markers farther than ``distal_threshold`` = 0.5 times the average
distance are left out only where they have gaps; a marker missing over the same frames is
never used (the published handling of several markers missing at once).

Departures, each so that the method works where the published code fills nothing:
* the published code needs frames where every marker is present (at least one marker
  without gaps); here the PCA of each gap is learned from the frames where the missing
  marker and that gap's donors are all observed, and donors are the markers observed
  throughout the gap, near ones and distal ones seen throughout the frames learned from
  (dropping those seen least if too few training frames remain);
* when fewer than three donors qualify, the three nearest seen throughout the gap are used;
* translation is removed with the donors' centroid per frame (the published code removes
  the mean of the markers without gaps), each gap learns from the frames within
  ``context_s`` of it, and the fill is joined to the observed samples at the gap's ends
  (``continuity.match_gap_ends``);
* the PCs kept are at most one per FRAMES_PER_AXIS frames learned from, so that a short
  take's normalised PCA does not fit its noise.

One departure for accuracy: for long gaps (``fills.kinds``: 0.34 s or more) the donors' weighted
best-fit rotation is removed too, so that a turn during a long gap is not asked of a linear
model learned from frames that face other ways. Such a gap also gets a measure of how well its
donors predict the marker in the take, held out (the result's ``measures``:
``predictability_mm`` and the frames it saw, ``predictability_frames``), which the default
fill weighs PCA's estimate by.

Figures (RMSE per coordinate, cm, mean over HDM_bd_01-02_01_120, 135_02, 85_12 and seeds 0, 1, 2
of gapbench's masks; the published R2 re-implemented outside the project, matching the bench
README's per-seed R2 figures to 0.1 cm): one 5 s gap on 30 markers (l30) 6.89 before this
version, R2 5.51, this version 4.72 (lab frame, ``aligned=False``: 5.59); on 3 markers (l3)
0.50, 0.55, 0.40; random gaps over 20 % of the samples (r20) 1.05 before, 0.98 now. Each
mask and score, per take T and seed S:
``python ../shared/bench/gapbench.py corrupt T.c3d G.c3d --protocol long --markers 30 --seconds 5 --seed S``
(``--protocol random --rate 0.2`` for r20), ``mocapfill fill G.c3d -o F.c3d --method pca``,
``python ../shared/bench/gapbench.py score T.c3d G.c3d F.c3d``. The earlier model's alignment
gains (benchmarks/pca_align.py: l3 2.63 -> 1.59 cm, l30 9.27 -> 7.16) were measured before
the normalisation and distal donors.

The axes kept are counted on both PCAs, and never outnumber what the PCA with the marker zeroed
spans (its numerical rank: the eigenvalues of its Gram matrix above the largest times its size
times eps, numpy's ``matrix_rank(..., hermitian=True)`` rule; read on the singular values, their
square roots, the rule would keep null directions whose eigenvalue's round-off came out
positive, about 1e-8 of the largest singular value): three donors less their centroid span six
dimensions, the PCA with the marker nine, and axes past that rank would be any basis of a null
space, the fill resting on round-off (a 1e-9 mm change of the data moved it by up to 28 mm;
on the shipped sample's probe copies, 7 of 139 gap models, whose fills moved by up to 7 cm with
OpenBLAS's kernel). classical_fills' random gaps (seeds 0-2, six takes) with the cap against
without: as good or better in 17 of 18 take-and-case means (HDM bd r10 0.59 -> 0.24 cm, 85_12 r30
2.07 -> 1.86; 02_01 r20 0.67 -> 0.76), l3 and l30 the same. Alone on the six subjects
(benchmarks.blend_cv, whole takes, seeds 0-2): r20 1.298 -> 1.282, r30 3.434 -> 3.390, l30
7.193 -> 7.208; on 85_02 (``scripts/results``, docs/results.md): 20 % missing 1.84 -> 1.71, one
5 s gap on 30 markers 19.20 -> 22.10, on 3 markers 3.21 -> 3.41.

Assumes the take's markers move in a few correlated patterns, so that a marker is a linear
function of its neighbours; learns only from the take itself plus any takes given to
``fit`` with the same markers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..geometry import best_fit_transform, gram_axes, pair_distance_stats, spans_plane
from ..gaps import runs
from .base import FillMethod
from .parallel import BATCH_BYTES
from .results import Filled
from .params import BOOL, Interval
from .continuity import match_gap_ends
from .kinds import GAP_KINDS

FRAMES_PER_AXIS = 10  # frames learned from per principal axis kept, at least (_fit): chosen on the walk 02_01's
# 143 frames about a 200-frame gap (tests/test_fill_methods.py's predictability test), where the normalised PCA kept
# enough axes to fit 5 mm of noise (34 mm fill error, 10 mm held out; 11 and 6.4 with the cap); takes of 1000+
# frames about a gap never reach it
UNIT_NOISE_DECIMALS = 6  # decimals of a millimetre the fill reads (_fill): far below any marker's noise
HELD_OUT_BLOCKS = 4  # runs of a long gap's training frames, each predicted from the others (_held_out)


@dataclass(frozen=True)
class PCAContext:
    """What every gap of a take needs (``PCAFill._prepare``): which samples are observed, the
    markers' mean distances, the distal cutoff (mm), the frames of context either side of a gap,
    the gap length from which gaps are filled in the donors' frame (None: never), and the count of
    each marker's unseen samples before each frame (whether a marker is seen throughout a span,
    without reading the span).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> positions = read_motion(sample_path()).frames(0, 60).positions
    >>> context = PCAFill()._prepare(positions, rate=120.0)
    >>> context.observed.shape, context.mean_d.shape, context.align_from  # gaps of 41+ frames aligned
    ((60, 41), (41, 41), 41)
    """

    observed: np.ndarray
    mean_d: np.ndarray
    cutoff: float
    context_frames: int
    align_from: int | None
    unseen_before: np.ndarray  # (frames + 1, markers): each marker's unseen samples before each frame


class PCAFill(FillMethod):
    """Distance-weighted PCA of the markers' correlations (Gløersen & Federolf 2016, R2): each gap reconstructed from the donors seen with it, normalised, near markers weighing most; long gaps in the donors' moving frame.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> result = PCAFill().fit_transform(gappy)
    >>> err = np.linalg.norm(result.motion.positions[20:35, 5] - take.positions[20:35, 5], axis=1)
    >>> result.n_filled, bool(err.max() < 3.0)  # mm
    (15, True)
    >>> PCAFill(min_cum_sv=1.5)
    Traceback (most recent call last):
    ...
    ValueError: ...min_cum_sv...
    """
    name = "pca"
    learns_distances = True
    summary = "distance-weighted PCA of inter-marker correlations (Gløersen & Federolf 2016, R2)"
    parameter_constraints = {
        **FillMethod.parameter_constraints,
        "weight_scale": Interval(float, 0, None, closed="neither"),
        "mm_weight": Interval(float, 0, None),
        "distal_threshold": Interval(float, 0, None),
        "min_cum_sv": Interval(float, 0, 1, closed="right"),
        "min_train_frames": Interval(int, 1, None),
        "context_s": Interval(float, 0, None, closed="neither") | None,
        "aligned": BOOL,
    }

    def __init__(self, max_gap: float | None = None, edges: str = "leave", weight_scale: float = 200.0, mm_weight: float = 0.02,
                 distal_threshold: float = 0.5, min_cum_sv: float = 0.99, min_train_frames: int = 30,
                 context_s: float | None = 10.0, aligned: bool = True) -> None:
        super().__init__(max_gap, edges)
        # Long gaps are learned and filled in the frame that moves with the donors (aligned),
        # so that the PCA models the body's shape, not where it faces: a long gap may span a
        # turn that the frames around it, facing other ways, cannot express as a linear mix
        # (benchmarks/pca_align.py, validation takes). False: every gap in the lab frame, as
        # published (the evaluation's "pca, lab frame").
        self.aligned = aligned
        self.weight_scale = weight_scale
        self.mm_weight = mm_weight
        self.distal_threshold = distal_threshold
        self.min_cum_sv = min_cum_sv
        self.min_train_frames = min_train_frames
        # Each gap's PCA learns from the frames within context_s of it (None: the whole
        # take): poses far away in a long take tell little about this gap, and learning from
        # all of them made the fill's time grow with the square of the take's length.
        self.context_s = context_s

    def _prepare(self, positions, rate, distances=None) -> PCAContext:
        mean_d, _, _ = distances or pair_distance_stats(positions)
        off_diagonal = mean_d[~np.eye(len(mean_d), dtype=bool)]
        avg = np.nanmean(off_diagonal) if np.isfinite(off_diagonal).any() else np.nan
        context = positions.shape[0] if self.context_s is None else int(round(self.context_s * rate))
        align_from = GAP_KINDS.long_frames(rate) if self.aligned else None
        observed = np.isfinite(positions).all(axis=2)
        unseen_before = np.zeros((observed.shape[0] + 1, observed.shape[1]), np.int32)
        np.cumsum(~observed, axis=0, out=unseen_before[1:])
        return PCAContext(observed, mean_d, self.distal_threshold * avg, context, align_from, unseen_before)

    def _fill(self, positions, fill_mask, rate, distances=None):
        # read to a millionth of a millimetre: the normalised PCA's axes can swing with the float
        # noise of a unit's conversion (the same take in m, cm and mm filled up to 8 mm apart on
        # the walk 02_01), and the take's units must not change its fill. Once per take: rounding
        # each gap's window of it was a quarter of the fill's time on a 5-minute take.
        return super()._fill(np.round(positions, UNIT_NOISE_DECIMALS), fill_mask, rate, distances)

    def _fill_gaps(self, positions: np.ndarray, fill_mask: np.ndarray, context: PCAContext) -> Filled:
        """Each gap of ``fill_mask`` from its donors and the frames around it; the lab-frame gaps'
        eigendecompositions some thousands at a time (:meth:`_solve`, ``fills.parallel.BATCH_BYTES`` of Gram matrices): on a 5-minute take of 26 000
        gaps, each gap's two small ones in turn were a third of the fill's time, spent in
        Python's calls rather than in LAPACK."""
        out = np.full_like(positions, np.nan)
        measures: dict[tuple[int, int], dict[str, float]] = {}
        lab: list = []  # (p, a, b, donors, the model's moments), waiting for their eigendecompositions
        cells = 0  # the waiting Gram matrices' entries

        def solve_waiting() -> None:
            for (q, s, e, donors, _), model in zip(lab, self._solve([gap[-1] for gap in lab])):
                out[s:e, q] = self._lab_estimate(positions, donors, model, q, s, e)
            lab.clear()

        for p in np.flatnonzero(fill_mask.any(axis=0)):
            for a, b in runs(fill_mask[:, p]):
                lo, window, plan = self._plan(positions, context, int(p), int(a), int(b))
                if plan is None:
                    continue
                donors, frames, aligned = plan
                if not aligned:
                    lab.append((p, a, b, donors, self._moments(window, donors, frames, context.mean_d[p], p)))
                    cells += lab[-1][-1][2].size
                    if cells * 8 >= BATCH_BYTES:  # float64 entries (a gap of 40 donors has 123 x 123)
                        solve_waiting()
                        cells = 0
                    continue
                out[a:b, p], measured = self._aligned_estimate(window, donors, frames, context.mean_d[p], p, a - lo, b - lo)
                if measured is not None:
                    measures[(int(p), int(a))] = {"predictability_mm": measured[0], "predictability_frames": measured[1]}
        solve_waiting()
        return Filled(out, measures)

    def _plan(self, positions: np.ndarray, context: PCAContext, p: int, a: int, b: int
              ) -> tuple[int, np.ndarray, tuple[list[int], np.ndarray, bool] | None]:
        """(the window's first frame, the window about the gap, (donors, the frames learned from,
        whether in the donors' frame) or None where the gap cannot be filled)."""
        frames = context.context_frames
        lo, hi = max(0, a - frames), min(positions.shape[0], b + frames)
        window = positions[lo:hi]
        count = context.unseen_before
        donors, train = self._donors(context.observed[lo:hi], count[b] == count[a], count[hi] == count[lo],
                                     context.mean_d[p], context.cutoff, p)
        if donors is None:
            return lo, window, None
        train = np.flatnonzero(train)
        aligned = context.align_from is not None and b - a >= context.align_from and len(donors) >= 3 \
            and spans_plane(window[train[0], donors])
        return lo, window, (donors, train, aligned)

    def _donors(self, observed, through, always, dist_p, cutoff, p):
        """(donors, the window's frames where p and they are seen) or (None, None): ``observed``,
        the window's samples seen; ``through``, ``always``: the markers seen throughout the gap,
        and throughout the window."""
        through = through & np.isfinite(dist_p)
        through[p] = False
        cand = np.argsort(np.where(through, dist_p, np.inf))[:int(through.sum())]
        # as published, a distal marker is left out only if it has gaps (here: in the frames
        # learned from); one seen throughout stays in, its weight made small by its distance
        near = cand[(dist_p[cand] <= cutoff) | always[cand]]
        donors = (near if len(near) >= 3 else cand[:3]).tolist()
        if len(donors) < 1:
            return None, None
        # drop the donors seen least until enough frames show all of them with p
        while True:
            train = observed[:, p] & observed[:, donors].all(axis=1)
            if train.sum() >= self.min_train_frames or len(donors) <= 1:
                break
            seen = observed[:, donors][observed[:, p]].sum(axis=0)
            donors = [d for k, d in enumerate(donors) if k != int(np.argmin(seen))]
        if train.sum() < 3:
            return None, None
        return donors, train

    def _aligned_estimate(self, positions: np.ndarray, donors: list[int], frames: np.ndarray, dist_p: np.ndarray,
                          p: int, a: int, b: int) -> tuple[np.ndarray, tuple[float, int] | None]:
        """Marker p over the gap [a, b) from ``donors``, learned on ``frames``, in the donors'
        own frame; with the predictability measured there."""
        weights = self._weights(donors, dist_p)
        local, back = _donor_frame(positions, donors, [p], frames[np.argmin(np.abs(frames - a))], weights[:-1])
        measured = self._held_out(local, donors, frames, dist_p, p)
        lo, hi = max(0, a - 1), min(positions.shape[0], b + 1)
        whole = np.full((positions.shape[0], 3), np.nan)
        whole[lo:hi] = self._predict(local, donors, self._fit(local, donors, frames, dist_p, p), np.arange(lo, hi))
        return match_gap_ends(back(whole)[lo:hi], positions[lo:hi, p], a - lo, b - lo), measured

    def _lab_estimate(self, positions: np.ndarray, donors: list[int], model: tuple, p: int, a: int, b: int
                      ) -> np.ndarray:
        """Marker p over the gap [a, b) by ``model`` in the lab frame, joined to its ends: the
        gap and the frame either side predicted."""
        lo, hi = max(0, a - 1), min(positions.shape[0], b + 1)
        est = self._predict(positions, donors, model, np.arange(lo, hi))
        return match_gap_ends(est, positions[lo:hi, p], a - lo, b - lo)

    def _weights(self, donors, dist_p):
        weights = np.append(np.exp(-dist_p[donors] ** 2 / (2 * self.weight_scale**2)), self.mm_weight)
        return np.maximum(weights, 1e-6)

    def _fit(self, positions, donors, frames, dist_p, p):
        """(the donors' per-coordinate scales, mean, map) of R2's model of p learned on ``frames``:
        each coordinate (less the donors' centroid) normalised to unit variance and weighted, the
        PCA of the donors and p and that of the donors with p's coordinates zeroed, and the map of
        the donors' normalised coordinates to p's through both (Federolf 2013)."""
        return self._solve([self._moments(positions, donors, frames, dist_p, p)])[0]

    def _moments(self, positions: np.ndarray, donors: list[int], frames: np.ndarray, dist_p: np.ndarray, p: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """What :meth:`_fit` learns from the frames, before its eigendecompositions: (scales,
        mean, the normalised and weighted Gram matrix, the most axes the frames may keep)."""
        w = np.repeat(self._weights(donors, dist_p), 3)
        raw = _gather(positions, frames, donors + [p])  # only what is used
        raw_mean = raw.mean(axis=0)
        raw -= raw_mean
        # x = raw @ centre (each marker less the donors' centroid, a linear map), so the Gram
        # matrix of x about its mean is that of raw mapped: one product of the gathered frames,
        # the rest on matrices of the donors' size
        centre = _centring(len(donors))
        mu = raw_mean @ centre
        gram = centre.T @ (raw.T @ raw) @ centre
        sd = np.sqrt(np.maximum(np.diag(gram), 0.0) / len(frames))
        scale = w / np.where(sd > 0, sd, 1.0)
        return scale, mu, gram * np.outer(scale, scale), min(3 * len(donors), max(1, len(frames) // FRAMES_PER_AXIS))

    def _solve(self, moments: list[tuple[np.ndarray, np.ndarray, np.ndarray, int]]
               ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """:meth:`_fit`'s models from their :meth:`_moments`, the eigendecompositions of the
        models of one size at once."""
        models: list = [None] * len(moments)
        by_size: dict[int, list[int]] = {}
        for i, m in enumerate(moments):
            by_size.setdefault(m[2].shape[0], []).append(i)
        for idx in by_size.values():
            gram = np.stack([moments[i][2] for i in idx])
            var_full, v_full = gram_axes(gram)
            gram[:, -3:], gram[:, :, -3:] = 0.0, 0.0  # p's coordinates zeroed, in place
            var_zeroed, v_zeroed = gram_axes(gram)
            cap = np.array([moments[i][3] for i in idx])
            ks = np.minimum(np.maximum(_n_axes(var_full, self.min_cum_sv), _n_axes(var_zeroed, self.min_cum_sv)), cap)
            # the rank on the eigenvalues themselves: their round-off is about eps times the largest
            rank = (var_zeroed > var_zeroed[:, :1] * var_zeroed.shape[1] * np.finfo(float).eps).sum(axis=1)
            ks = np.minimum(ks, np.maximum(rank, 1))
            for j, i in enumerate(idx):
                scale, mu, _, _ = moments[i]
                k = int(ks[j])
                pn, pz = v_full[j, :, :k], v_zeroed[j, :, :k]
                # scores in the PCA without p (its coordinates zeroed), carried to the PCA with it
                link = pz[:-3] @ (pn.T @ pz) @ pn[-3:].T
                models[i] = (scale[:-3], mu, link / scale[-3:])
        return models

    @staticmethod
    def _predict(positions, donors, model, rows):
        """p at ``rows`` from the donors there."""
        scale, mu, link = model
        at = positions[rows][:, donors]
        c = at.mean(axis=1, keepdims=True)
        xd = ((at - c).reshape(len(rows), -1) - mu[:-3]) * scale
        return xd @ link + mu[-3:] + c[:, 0]

    def _held_out(self, positions, donors, frames, dist_p, p):
        """How well the donors predict p in this take (mm, RMS about the mean error, and the
        frames it saw): the training frames cut into HELD_OUT_BLOCKS runs in time, each
        predicted by the PCA learned on the others. PCA fills frame by frame, so this asks at
        the frames p is seen what the fill asks over the gap (the constant part of the error
        is what joining the fill to the gap's ends removes; on validation takes' long gaps its
        log correlates 0.90 with that of PCA's error there, measured before the fitted blend).
        The default fill's blend has it among PCA's features (ensemble.blend_model.FEATURES)."""
        errors = []
        blocks = np.array_split(frames, HELD_OUT_BLOCKS)
        for i, test in enumerate(blocks):
            fit = np.concatenate([block for j, block in enumerate(blocks) if j != i])
            if len(fit) >= self.min_train_frames and len(test) >= 5:
                model = self._fit(positions, donors, fit, dist_p, p)
                errors.append(self._predict(positions, donors, model, test) - positions[test, p])
        if not errors:
            return None
        d = np.concatenate(errors)
        return float(np.sqrt(np.mean((d - d.mean(axis=0)) ** 2))), len(d)


def _n_axes(var: np.ndarray, share: float) -> int | np.ndarray:
    """How many principal axes, of variances ``var`` (descending along the last axis; a stack of
    them gives one count each), it takes for their singular values (square roots) to reach
    ``share`` of the singular values' sum, as published.

    Examples
    --------
    >>> _n_axes(np.array([81.0, 1.0, 0.0]), 0.9), _n_axes(np.array([81.0, 1.0, 0.0]), 0.95)
    (1, 2)
    >>> _n_axes(np.zeros(3), 0.99)
    0
    >>> _n_axes(np.array([[81.0, 1.0, 0.0], [0.0, 0.0, 0.0]]), 0.95).tolist()
    [2, 0]
    """
    s = np.sqrt(np.maximum(var, 0.0))
    total = s.sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        # rounded, so that the float noise of the take's units (the same take in m, cm or mm)
        # cannot move a share across ``share`` and change the axes kept
        shares = np.round(np.cumsum(s, axis=-1) / total, 9)
    n = np.where(total[..., 0] <= 0, 0, (shares < share).sum(axis=-1) + 1)  # NaN variances: one axis, as before
    return int(n) if n.ndim == 0 else n


def _gather(positions: np.ndarray, frames: np.ndarray, points: list[int]) -> np.ndarray:
    """positions[frames][:, points] as (frames, 3 * points), (point, axis) flattened: the rows
    then the columns of the flattened rows (a third of the time of one fancy index of both),
    or the columns first where the rows are many and the points few (a whole take's PCA, as
    Tits et al.'s model 5 learns it: 36 000 frames, 6 of 41 points, 2.9 ms against 6.6).

    Examples
    --------
    >>> positions = np.arange(24.0).reshape(4, 2, 3)
    >>> _gather(positions, np.array([1, 3]), [1]).tolist()
    [[9.0, 10.0, 11.0], [21.0, 22.0, 23.0]]
    """
    flat = positions.reshape(positions.shape[0], -1)
    cols = (np.asarray(points)[:, None] * 3 + np.arange(3)).ravel()
    if 2 * flat.shape[0] * cols.size < frames.size * flat.shape[1]:
        # in the layout the other order gives (column-major), which the Gram product's rounding
        # depends on: the fill is the same to the bit whichever order gathered it
        return np.asfortranarray(flat[:, cols][frames])
    return flat[frames][:, cols]


@lru_cache(maxsize=256)
def _centring(n_donors: int) -> np.ndarray:
    """The (3(n + 1), 3(n + 1)) map from n donors' and the marker's coordinates, (marker, axis)
    flattened, to the same less the donors' centroid (row vectors: x = raw @ map)."""
    donor = np.append(np.ones(n_donors), 0.0)
    m = np.eye(n_donors + 1) - np.outer(donor, np.ones(n_donors + 1)) / n_donors
    out = np.kron(m, np.eye(3))
    out.flags.writeable = False
    return out


def _donor_frame(positions: np.ndarray, donors: list[int], others: list[int], template: int, weights: np.ndarray):
    """The positions of ``donors`` and ``others`` in the frame that moves with the donors (their
    weighted best-fit rotation and translation from their pose at ``template``; every other
    point NaN: transforming the whole take's points for each gap was most of PCA's time), and
    the map of a (frames, 3) trajectory back to the lab frame."""
    shape = positions[template, donors]
    seen = np.isfinite(positions[:, donors]).all(axis=(1, 2))
    target = positions[seen][:, donors]
    r = np.full((positions.shape[0], 3, 3), np.nan)
    t = np.full((positions.shape[0], 3), np.nan)
    r[seen], t[seen] = best_fit_transform(np.broadcast_to(shape, target.shape), target, weights)
    cols = list(donors) + list(others)
    local = np.full(positions.shape, np.nan)
    local[:, cols] = np.einsum("fji,fpj->fpi", r, positions[:, cols] - t[:, None, :])

    def back(traj: np.ndarray) -> np.ndarray:
        return np.einsum("fij,fj->fi", r, traj) + t

    return local, back
