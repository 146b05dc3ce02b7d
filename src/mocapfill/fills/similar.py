"""Self-similarity fill: a long gap's missing markers from the moments of the take whose visible
pose matches the gap's frames best.

After Aristidou, Cohen-Or, Hodgins and Shamir (2018), *Self-similarity analysis for motion
capture cleaning* (Computer Graphics Forum 37(2)): people repeat themselves, so a take holds,
away from the gap, stretches where the markers seen through the gap moved as they move now;
those stretches show where the missing marker was. Per gap of marker p:

* the pose is that of the markers seen throughout the gap (the visible markers), in the frame
  that moves with them: each frame's weighted best-fit rotation and translation onto their
  shape at the gap's first frame is removed, so that where the body stands and faces does not
  count; each visible marker weighs exp(-d²/(2σ²)), d its mean distance to p (σ = 200 mm, as
  PCA's), in that fit and in the pose, since the near markers say most of where p is;
* each gap frame takes the ``neighbours`` frames of the take nearest in that pose (among the
  frames where p and the visible markers are seen, at most ``max_candidates`` of them spread
  evenly over the take, so that an hour-long take costs what a few minutes do; the pose reduced
  to its ``components`` principal components for a k-d tree), and p's place among the visible
  markers there, weighted by a Gaussian kernel of the distance, back in the lab frame;
* the estimate is smoothed over ``smooth_s`` (the neighbours change from frame to frame) and
  joined to the observed samples at the gap's ends (``continuity.match_gap_ends``).

Only long gaps (``fills.kinds``) are filled: over a short gap the gap's ends say more than any
other moment of the take. Nor is a gap filled where the take holds fewer frames to match
against than the gap lasts (a 2 s gap in a 3 s take): there the blend trusted the poor matches
too far (leave-one-subject-out with the rule against without it, benchmarks.blend_cv: l3 0.847
against 0.868 cm, r20 0.598 against 0.600, r30 1.489 against 1.491, but l30 5.473 against 5.367
and rec 7.027 against 6.962; the 2.9 s walk's 3-marker gap 26 % behind the rigid fill alone,
tests/test_auto.py). The result's ``measures`` hold how far the gap's poses are from their
nearest matches (``match_mm``, mm per unit of marker weight, and ``match_frames``, the frames
searched): a gap whose motion the take never repeats is filled from poor matches, and the default
fill weighs the estimate by it. (A held-out measure instead, how well the take's other moments
more than half the gap's length away give the marker where it is seen, tracked the fill's error
more closely gap by gap but did worse in the blend: leave-one-subject-out r30 1.500 against
1.491 cm, l3 0.881 against 0.868, rec 7.060 against 6.962; on the whole long takes' 30-marker gaps
3.45 / 4.46 / 5.24 against 3.30 / 4.13 / 5.25.)

Assumes the take repeats its motions (gait, cycles, a routine); a motion done once has no match,
and the fill then is the mean of the nearest, unlike, poses. A ``corpus`` of other takes with
the same markers (a lab's earlier takes of the same marker set) adds their frames to the ones
searched: the gap's poses may be found there when the take never repeats them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial import cKDTree

from ..geometry import best_fit_transform, gram_axes, pair_distance_stats, spans_plane
from ..motion import Motion
from .base import FillMethod
from .results import GapEstimate, TakeView
from .params import Interval, Satisfies
from .continuity import match_gap_ends
from .kinds import GAP_KINDS

# Chosen on the long validation takes (85_12, 135_02, HDM bd; 5 s gaps of 30 markers, seeds 11-13,
# benchmarks/similar_settings.py), never the development take 85_02: the Gaussian weight of a
# visible marker by its mean distance to the missing one (mm; PCA's 200 mm as published for R2;
# 120 or 300 worse, no weights far worse), the neighbours averaged (4-16 alike), and the
# smoothing's s.d. (s; none to 0.08 s compared). An exploratory version that described a frame
# by the pose 0.05-0.5 s before and after it too (the motion, not only the posture) did worse
# at every span (mean over the three takes 4.70 cm at 0.05 s to 5.79 at 0.5 s, against 4.48).
SIMILAR_WEIGHT_MM = 200.0
SIMILAR_NEIGHBOURS = 8
SIMILAR_SMOOTH_S = 0.05
#: Frames of a take, evenly spaced, that a whole-take search or fit reads at most: an hour-long
#: take costs what a few minutes do (this fill's candidates, the model averaging's training pool).
MAX_TAKE_FRAMES = 20000


@dataclass(frozen=True)
class CorpusView(TakeView):
    """The take as the self-similarity fill sees it: the corpus's frames on its fillable markers
    ((frames, markers, 3) mm; none without a corpus).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> full = read_motion(sample_path())
    >>> view = SimilarFill(corpus=[full.frames(60, 180)])._view(full.frames(0, 60))
    >>> view.corpus.shape  # the corpus's frames on the take's 41 markers
    (120, 41, 3)
    """

    corpus: np.ndarray


@dataclass(frozen=True)
class SimilarContext:
    """What every gap of a take needs: which samples are observed, the markers' mean distances,
    the length from which a gap is long, the smoothing's s.d. (frames), and the frames searched
    (the take's, then the corpus's) with which of their samples are observed.

    Examples
    --------
    >>> from mocapfill.geometry import pair_distance_stats
    >>> positions = np.random.default_rng(0).normal(size=(200, 4, 3)) * 100
    >>> observed = np.isfinite(positions).all(axis=2)
    >>> context = SimilarContext(observed, pair_distance_stats(positions)[0], GAP_KINDS.long_frames(120.0),
    ...                          0.05 * 120.0, positions, observed)
    >>> context.long_from, context.smooth, context.pool.shape
    (41, 6.0, (200, 4, 3))
    """

    observed: np.ndarray
    mean_d: np.ndarray
    long_from: int
    smooth: float
    pool: np.ndarray
    pool_observed: np.ndarray


def are_takes(value) -> bool:
    """Whether ``value`` is a collection of takes (not an iterator, which checking would use up).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 10)
    >>> are_takes([take, take]), are_takes(()), are_takes(take), are_takes("takes.c3d"), are_takes(iter([take]))
    (True, True, False, False, False)
    """
    return not isinstance(value, (str, bytes, Motion)) and iter(value) is not value and \
        all(isinstance(t, Motion) for t in value)


#: A corpus parameter (the self-similarity fill's, the default fill's).
CORPUS = Satisfies(are_takes, "a collection of takes (Motion)", invalid=("takes.c3d", 3))


class SimilarFill(FillMethod):
    """Fills long gaps from the take's other moments of the same visible pose (the module's
    docstring says how); the default fill's member for long gaps of many markers in takes that
    repeat their motion. Short gaps, and gaps in takes too short to match against, are left.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> full = read_motion(sample_path())
    >>> take = full.frames(0, 120)
    >>> pos = take.positions.copy()
    >>> pos[40:100, 5] = np.nan  # a long gap (0.5 s) of LKNE
    >>> pos[10:20, 6] = np.nan  # a short one: left to the other fills
    >>> result = SimilarFill(corpus=[full.frames(120, 480)]).fit_transform(take.with_positions(pos))
    >>> result.n_filled, [lg.reason for lg in result.left]
    (60, ['the method could not fill it'])
    >>> result.notes
    ('corpus: 1 of 1 takes searched (360 frames)',)
    >>> sorted(result.measures[(5, 40)])
    ['match_frames', 'match_mm']
    """

    name = "similar"
    learns_distances = True
    summary = "long gaps from the moments of the take whose visible pose matches best (self-similarity)"
    uses_view = True
    parameter_constraints = {
        **FillMethod.parameter_constraints,
        "neighbours": Interval(int, 1, None),
        "weight_scale": Interval(float, 0, None, closed="neither"),
        "smooth_s": Interval(float, 0, None),
        "components": Interval(int, 1, None),
        "max_candidates": Interval(int, 1, None),
        "min_candidates": Interval(int, 1, None),
        "corpus": CORPUS,
    }

    def __init__(self, max_gap: float | None = None, edges: str = "leave", neighbours: int = SIMILAR_NEIGHBOURS,
                 weight_scale: float = SIMILAR_WEIGHT_MM, smooth_s: float = SIMILAR_SMOOTH_S,
                 components: int = 16, max_candidates: int = MAX_TAKE_FRAMES, min_candidates: int = 60,
                 corpus: Sequence[Motion] = ()) -> None:
        super().__init__(max_gap, edges)
        self.corpus = tuple(corpus)
        self.neighbours = neighbours
        self.weight_scale = weight_scale
        self.smooth_s = smooth_s
        self.components = components
        self.max_candidates = max_candidates
        self.min_candidates = min_candidates

    def fit(self, motions=(), distances=None) -> "SimilarFill":
        """As every method's ``fit``, and the corpus's frames on the first take's markers: the take
        and its probes (the default fill's) share them."""
        super().fit(motions, distances)
        self.corpus_on_ = None
        if self.corpus and self.training_:
            view = super()._view(self.training_[0])
            self.corpus_on_ = (self.corpus, view.names, corpus_frames(self.corpus, view.names))
        return self

    def _view(self, motion: Motion) -> CorpusView:
        view = super()._view(motion)
        fitted = getattr(self, "corpus_on_", None)
        if not self.corpus:
            frames = np.zeros((0, 0, 3))
        elif fitted is not None and fitted[0] is self.corpus and fitted[1] == view.names:
            frames = fitted[2]
        else:
            frames = corpus_frames(self.corpus, view.names)
        return CorpusView(view.labels, view.names, frames)

    def transform(self, motion: Motion, only: np.ndarray | None = None):
        result = super().transform(motion, only)
        if not self.corpus:
            return result
        return replace(result, notes=result.notes + (corpus_note(self.corpus, motion),))

    def _fill(self, positions, fill_mask, rate, distances=None, view: CorpusView | None = None):
        observed = np.isfinite(positions).all(axis=2)
        mean_d = (distances or pair_distance_stats(positions))[0]
        # the frames searched: the take's, then the corpus's (the gap's own rows keep their index)
        extra = view.corpus if view is not None else np.zeros((0, 0, 3))
        pool = np.concatenate([positions, extra]) if len(extra) else positions
        pool_observed = np.isfinite(pool).all(axis=2) if len(extra) else observed
        context = SimilarContext(observed, mean_d, GAP_KINDS.long_frames(rate), self.smooth_s * rate, pool, pool_observed)
        return self._fill_gaps(positions, fill_mask, context)

    def _fill_gap(self, positions, context: SimilarContext, p, a, b):
        observed, mean_d, long_from, smooth = context.observed, context.mean_d, context.long_from, context.smooth
        pool, pool_observed = context.pool, context.pool_observed
        if b - a < long_from:
            return None
        visible = np.flatnonzero(observed[a:b].all(axis=0))
        visible = visible[visible != p]
        if len(visible) < 3:
            return None
        # the near markers say most of where p is: in the alignment and in the pose's description
        d = np.nan_to_num(mean_d[p, visible], nan=np.nanmax(mean_d))
        weights = np.maximum(np.exp(-d**2 / (2 * self.weight_scale**2)), 1e-3)
        found = self._match(pool, pool_observed, visible, weights, p, a, b)
        if found is None:
            return None
        est, match_mm, frames = found
        if smooth > 0 and b - a > 3:
            est = gaussian_filter1d(est, smooth, axis=0, mode="nearest")
        whole = np.full((positions.shape[0], 3), np.nan)
        whole[a:b] = est
        return GapEstimate(match_gap_ends(whole, positions[:, p], a, b), {"match_mm": match_mm, "match_frames": float(frames)})

    def _enough_seen(self, observed, visible, weights, p):
        """The visible markers (and their weights) less those most often unseen for their weight,
        dropped one at a time until at least half the frames that see p see all of them too (a
        take with scattered gaps rarely sees every marker at once); (None, None) if three remain
        with fewer than ``min_candidates`` such frames."""
        at_p = observed[observed[:, p]][:, visible]
        keep = np.ones(len(visible), bool)
        while True:
            n_both = int(at_p[:, keep].all(axis=1).sum())
            if n_both >= max(self.min_candidates, 0.5 * len(at_p)) or keep.sum() <= 3:
                break
            # the marker missing most where p is seen for the weight it carries: far markers
            # first, which say least of where p is
            cost = np.where(keep, (~at_p).sum(axis=0) / weights, -np.inf)
            keep[int(np.argmax(cost))] = False
        if n_both < self.min_candidates:
            return None, None
        return visible[keep], weights[keep]

    def _match(self, positions, observed, visible, weights, p, a, b):
        """p over the gap [a, b) as the kernel-weighted mean of its place among ``visible`` at
        each gap frame's nearest frames in pose, the mean distance (mm per unit of marker weight)
        of the gap's poses from their nearest match, and the frames searched; None without
        enough candidates."""
        visible, weights = self._enough_seen(observed, visible, weights, p)
        if visible is None:
            return None
        shape = positions[a, visible]
        candidates = np.flatnonzero(observed[:, visible].all(axis=1) & observed[:, p])
        if len(candidates) < b - a:  # the take must hold more of other moments than the gap lasts
            return None
        if len(candidates) > self.max_candidates:  # evenly over the take: bounded cost
            candidates = candidates[np.linspace(0, len(candidates) - 1, self.max_candidates).round().astype(int)]
        if not spans_plane(shape):
            return None
        rows = np.concatenate([candidates, np.arange(a, b)])
        target = positions[rows][:, visible]
        r, t = best_fit_transform(np.broadcast_to(shape, target.shape), target, weights)
        # each frame in the visible markers' own frame, weighted: where the body stands and
        # faces does not count, and the markers near p count most
        pose = np.einsum("fji,fpj->fpi", r, target - t[:, None, :]) * np.sqrt(weights)[None, :, None]
        pose = pose.reshape(len(rows), -1)
        m = len(candidates)
        pool = pose[:m]
        mean = pool.mean(axis=0)
        _, axes = gram_axes((pool - mean).T @ (pool - mean))
        basis = axes[:, :min(self.components, axes.shape[1])]
        k = min(self.neighbours, m)
        dist, idx = cKDTree((pool - mean) @ basis).query((pose[m:] - mean) @ basis, k=k)
        dist, idx = dist.reshape(b - a, k), idx.reshape(b - a, k)
        # a Gaussian kernel as wide as each frame's mean neighbour distance: the nearest weigh most
        kernel = np.exp(-0.5 * (dist / np.maximum(dist.mean(axis=1, keepdims=True), 1e-6)) ** 2)
        local = np.einsum("fji,fj->fi", r[:m], positions[candidates, p] - t[:m])  # p among them
        mean_local = (local[idx] * kernel[..., None]).sum(axis=1) / kernel.sum(axis=1, keepdims=True)
        est = np.einsum("gij,gj->gi", r[m:], mean_local) + t[m:]
        return est, float(dist[:, 0].mean() / np.sqrt(weights.sum())), m


def _columns(take: Motion, names: Sequence[str]) -> list[int] | None:
    """``take``'s column of each of the markers ``names`` (``Motion.names``: labels without a
    subject's prefix, any case), or None if it lacks one."""
    index = {n.upper(): i for i, n in enumerate(take.names)}
    want = [n.upper() for n in names]
    return [index[n] for n in want] if all(n in index for n in want) else None


def corpus_frames(corpus: Sequence[Motion], names: Sequence[str]) -> np.ndarray:
    """(frames, len(names), 3) mm: the frames of every take of ``corpus`` that holds all the
    markers ``names``, one take after another (NaN where a take misses a sample); takes of
    another marker set are passed over. (Each take scaled to the size of the take being filled,
    by the median ratio of their markers' mean distances, was compared on
    benchmarks.similar_corpus's whole takes with other performers' takes as the corpus: the
    member's 5 s gaps of 30 markers 4.535 cm against 4.549 unscaled, 4.477 without the corpus;
    not kept.)

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 10)
    >>> corpus_frames([take, take], ["LFWT", "rfwt"]).shape  # names without the subject, any case
    (20, 2, 3)
    >>> corpus_frames([take], ["NOSUCH"]).shape  # a take without the markers passed over
    (0, 1, 3)
    """
    parts = [take.positions[:, cols] * take.scale_to_mm() for take in corpus
             if (cols := _columns(take, names)) is not None]
    return np.concatenate(parts) if parts else np.zeros((0, len(names), 3))


def corpus_note(corpus: Sequence[Motion], motion: Motion) -> str:
    """What a fill says of its corpus: how many of its takes hold ``motion``'s markers and so
    are searched (a take of another marker set is passed over without an error).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 10)
    >>> other = take.select([0, 1, 2])  # another marker set
    >>> corpus_note([take, other], take)
    "corpus: 1 of 2 takes searched (10 frames); 1 without this take's markers passed over"
    """
    names = [motion.names[i] for i in np.flatnonzero(motion.fillable)]
    used = [t for t in corpus if _columns(t, names) is not None]
    left = len(corpus) - len(used)
    return (f"corpus: {len(used)} of {len(corpus)} takes searched ({sum(t.n_frames for t in used)} frames)"
            + (f"; {left} without this take's markers passed over" if left else ""))
