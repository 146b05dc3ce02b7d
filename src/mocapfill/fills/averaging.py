"""Model averaging after Tits, Tilmanne and Dutoit (2018): several fills of a gap, each learned
from the whole take, averaged.

Reference: Tits M, Tilmanne J, Dutoit T (2018) Robust and automatic motion-capture data recovery
using soft skeleton constraints and model averaging. PLoS ONE 13(7): e0199744. Written from the
method summary of the authors' repository (numediart/MocapRecovery: its block diagram and text)
and the settings its entry point documents, not ported from their code. Per gap of marker p:

* **references**: the three markers whose distance to p varies least over the take (the
  steadiest first), observed through the gap and at its ends, and not collinear; they define a
  frame that moves with the body part (origin the first, x towards the second, the third in the
  xy plane);
* **individual models**, each of p's place in that frame, learned from every frame of the take
  where p and its references are seen (at most ``train_frames`` of them, evenly spaced), with the
  shape of the references' triangle (the first two's distance, the third's x and y) as input:
  a linear regression, a quadratic one, and a kernel regression (a Gaussian kernel, weight one
  half at ``kernel_width`` standard deviations of the inputs: a general regression neural
  network); a local interpolation, p's place at the gap's ends interpolated across it; and, on a
  long gap (``fills.kinds``), one global model, a ridge regression of p on the markers seen
  through the gap whose distance to it varies by at most ``steady_mm`` (all of them if fewer than
  three do), all relative to their centroid, learned on at most ``global_frames`` frames;
* each estimate is joined to the observed samples at the gap's ends (``continuity.join_gap_ends``,
  the paper's linear ramp), and the fill is their mean.

The result's ``measures`` hold, per gap, how far the marker's place strays from what its
references' shape predicts over the take (``fit_mm``, RMSE per coordinate of the linear model,
and ``fit_frames``, the frames it learned from): references on other body parts than the marker's
say little, which the default fill weighs the estimate by (leaving one subject out,
``benchmarks.blend_cv``, the blend alone: r20 0.522 -> 0.504 cm, r30 1.123 -> 1.084, l3 0.741 ->
0.744, l30 4.884 -> 4.898, rec 5.201 -> 5.260 with the measure, the member then filling every
gap; kept for the random gaps).

Departures, each measured on the three long validation takes (``benchmarks.long_takes``' protocol,
seeds 11-13, cm; 135_02 l3 / 85_12 l30 / HDM bd l3 / 135_02 l30):

* the paper weighs the estimates, frame by frame, by the product over the references of the
  kernel density of the estimate's distance to each among the take's distances; here that gave
  1.43 / 7.32 / 0.59 / 4.23 against the plain mean's 1.07 / 6.73 / 0.55 / 3.68, and flatter
  densities did better the flatter they were (a normal density of the distances' own spread:
  1.39 / 7.16 / 0.56 / 3.91; three times that: 1.15 / 6.90 / 0.54 / 3.69). The local
  interpolation and the kernel regression keep the distances whether right or not, and gained
  the weight (as the distance evidence did as a blend feature, ``ensemble.blend_model.design``). The default
  fill weighs this mean against its other members by their fitted expected errors instead.
* the paper also filters the input and applies a space constraint after averaging; here the
  input is used as it is (every fill of the package sees the same samples), and the distance
  constraint is the default fill's own last step (``ensemble.constraints``);
* Gløersen and Federolf's PCA, which the paper averages too, is the package's ``pca`` member,
  weighed beside this one by the default fill;
* the global model is left out on short gaps: it is one regression per gap (the markers seen
  through each differ), most of the cost of a take with many short gaps, where the gap's ends
  say more (not measured for accuracy).

Gaps without three usable references are left. The quadratic regression reads the references'
shape within the range of the shapes it learned from (each coordinate clipped to it): where a
marker's references are far from it and the gap's shapes lie outside those the take shows
elsewhere, it had extrapolated far (85_02, one 5 s gap of 30 markers over most of its 810
frames, seed 0: per marker 5-584 cm off where the kernel regression was 1-17 cm; this member
alone 86.3 cm, mean of seeds 0-2, and 4.69 on 3-marker gaps), and now does not (9.65 and 2.28;
the long validation takes' 5 s gaps of 3 and 30 markers within 0.03 cm; ``evaluation.cases``
masks, this member alone, seeds 0-2 on 85_02, 11-13 on the long takes). Clipping the linear
regression's input as well moved these by under 0.1 cm either way (9.60 / 2.19; 02_01's 3-marker
gaps, seeds 5-7, 0.430 against 0.417): a linear model's extrapolation grows only as far as the shape strays, so it is left
to extrapolate.
``long_gaps_only``: leave the gaps shorter than
``fills.kinds``' long ones unfilled, as the default fill's member does. Its models are learned per
marker and set of references, and short gaps, many and each with other references missing, made
it the default fill's slowest member (a 5000-frame take with 20 % missing in short gaps: 3.3 s
alone; the default fill 3.5 -> 6.0 s on two jobs, where its target is 5 s). Leaving one subject
out (``benchmarks.constraints``), before the quadratic regression was bounded, the member on
every gap (with the global model on short gaps too) against on the long gaps only: r20 0.428
against 0.477 cm, r30 0.711 / 0.738, l3 0.724 / 0.737, l30 4.815 / 4.823, rec 2.820 / 2.820
(without the member: 0.480, 0.762, 0.766, 5.131, 2.981); bounded, on the long gaps only, 0.474,
0.737, 0.745, 4.752, 2.802. The settings are the paper's code's defaults (1000 training frames, kernel spread 0.3,
500 frames and 50 mm for the global model); none was tuned here.
"""

from __future__ import annotations

import numpy as np

from ..gaps import runs
from ..geometry import pair_distance_stats, spans_plane
from .base import FillMethod
from .results import Filled
from .params import BOOL, Interval
from .continuity import join_gap_ends
from .kernel import kernel_mean
from .kinds import GAP_KINDS
from .similar import MAX_TAKE_FRAMES

#: a ridge on the regressions' normal equations, relative to their mean diagonal: keeps a
#: quadratic fit on a few hundred frames of nearly constant inputs solvable (not tuned)
RIDGE = 1e-6


class ModelAveragingFill(FillMethod):
    """Probabilistic model averaging (Tits et al. 2018): the mean of regressions of the missing marker on three reference markers' local frame and on the steady markers, learned from the take's complete frames.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> result = ModelAveragingFill().fit_transform(gappy)
    >>> err = np.linalg.norm(result.motion.positions[20:35, 5] - take.positions[20:35, 5], axis=1)
    >>> result.method, result.n_filled, bool(err.max() < 3.0)  # mm
    ('pma', 15, True)
    """
    name = "pma"
    learns_distances = True
    summary = "the mean of regressions on three reference markers and on the steady markers, learned from the whole take (Tits et al. 2018)"
    parameter_constraints = {
        **FillMethod.parameter_constraints,
        "train_frames": Interval(int, 1, None),
        "kernel_width": Interval(float, 0, None, closed="neither"),
        "steady_mm": Interval(float, 0, None),
        "global_frames": Interval(int, 1, None),
        "long_gaps_only": BOOL,
    }

    def __init__(self, max_gap: float | None = None, edges: str = "leave", train_frames: int = 1000,
                 kernel_width: float = 0.3, steady_mm: float = 50.0, global_frames: int = 500,
                 long_gaps_only: bool = False) -> None:
        super().__init__(max_gap, edges)
        self.long_gaps_only = long_gaps_only
        self.train_frames = train_frames
        self.kernel_width = kernel_width
        self.steady_mm = steady_mm
        self.global_frames = global_frames

    def _fill(self, positions, fill_mask, rate, distances=None):
        context = self._prepare(positions, rate, distances)
        n = positions.shape[0]
        groups: dict[tuple[int, ...], list[tuple[int, int]]] = {}
        shortest = context["long"] if self.long_gaps_only else 1
        for p in np.flatnonzero(fill_mask.any(axis=0)):
            for a, b in runs(fill_mask[:, p]):
                if b - a < shortest:
                    continue
                refs = self._references(positions, context, int(p), max(0, a - 1), min(n, b + 1))
                if refs is not None:
                    groups.setdefault((int(p), *refs), []).append((int(a), int(b)))
        out = np.full_like(positions, np.nan)
        for key, gaps in groups.items():  # the gaps that share a marker and references, at once
            self._fill_group(positions, context, key[0], list(key[1:]), gaps, out)
        return Filled(out, context["measures"])

    def _prepare(self, positions, rate, distances=None):
        _, sd, count = distances or pair_distance_stats(positions)
        n = positions.shape[0]
        observed = np.isfinite(positions).all(axis=2)
        usable = np.where((count > 10) & np.isfinite(sd), sd, np.inf)
        np.fill_diagonal(usable, np.inf)
        pool = np.linspace(0, n - 1, min(n, MAX_TAKE_FRAMES)).astype(int)
        return {"observed": observed, "sd": usable, "order": np.argsort(usable, axis=1, kind="stable"),
                "pool": pool, "pool_observed": np.asfortranarray(observed[pool]), "long": GAP_KINDS.long_frames(rate),
                "local": {}, "measures": {}}

    def _references(self, positions, context, p, lo, hi):
        """The three steadiest markers seen over [lo, hi) that are not collinear there, or None."""
        through = context["observed"][lo:hi].all(axis=0)
        chosen: list[int] = []
        for j in context["order"][p]:
            if not np.isfinite(context["sd"][p, j]):
                break
            if not through[j]:
                continue
            if len(chosen) == 2 and not spans_plane(positions[lo, chosen + [int(j)]]):
                continue
            chosen.append(int(j))
            if len(chosen) == 3:
                return chosen
        return None

    def _fill_group(self, positions, context, p, refs, gaps, out):
        """Fill ``gaps`` of marker p, which share ``refs``: each gap's window (the gap and the
        observed frame either side) laid one after another with a NaN row between, so that every
        model predicts them in one pass and ``join_gap_ends`` joins them all at once."""
        n = positions.shape[0]
        frames = np.concatenate([np.append(np.arange(max(0, a - 1), min(n, b + 1)), -1) for a, b in gaps])
        real = frames >= 0
        at = frames[real]
        in_gap = np.zeros(frames.size, bool)
        start = 0
        for a, b in gaps:
            lo, hi = max(0, a - 1), min(n, b + 1)
            in_gap[start + a - lo:start + b - lo] = True
            start += hi - lo + 1
        ref_pos = positions[at[:, None], refs]
        origin, axes = local_frames(ref_pos)
        observed = np.full((frames.size, 3), np.nan)
        observed[real] = positions[at, p]
        place = np.full((frames.size, 3), np.nan)  # p among its references, where seen
        place[real] = np.einsum("fji,fj->fi", axes, positions[at, p] - origin)
        # the place interpolated across each gap (the place itself at its ends)
        across = join_gap_ends(np.zeros((frames.size, 1, 3)), place[:, None], in_gap[:, None], in_place=True)[:, 0]
        local = [np.where(in_gap[:, None], across, place)]
        models = self._local_models(positions, context, p, refs)
        if models is not None:
            shape = triangle(origin, axes, ref_pos)
            for predict in models:
                est = np.full((frames.size, 3), np.nan)
                est[real] = predict(shape)
                local.append(est)
        world = np.full((frames.size, len(local) + 1, 3), np.nan)  # the last column: the global model
        for k, est in enumerate(local):
            world[real, k] = origin + np.einsum("fij,fj->fi", axes, est[real])
        start = 0
        for a, b in gaps:  # the global model on the long gaps only: one regression per gap
            lo, hi = max(0, a - 1), min(n, b + 1)
            if b - a >= context["long"]:
                glob = self._global(positions, context, p, lo, hi)
                if glob is not None:
                    world[start:start + hi - lo, -1] = glob
            start += hi - lo + 1
        joined = join_gap_ends(world, np.repeat(observed[:, None], world.shape[1], axis=1),
                               np.repeat(in_gap[:, None], world.shape[1], axis=1), in_place=True)
        out[frames[in_gap], p] = np.nanmean(joined[in_gap], axis=1)
        fit = context["local"].get(("fit", p, *refs))
        if fit is not None:
            for a, _ in gaps:
                context["measures"][(p, a)] = {"fit_mm": fit[0], "fit_frames": fit[1]}

    def _local_models(self, positions, context, p, refs):
        """The regressions of p's place among ``refs`` on their triangle's shape, learned once per
        (marker, references) from the frames of the take where they are all seen (among
        ``similar.MAX_TAKE_FRAMES`` evenly spaced, ``train_frames`` of them): predictors of (frames, 3)
        shapes, or None with too few frames."""
        key = (p, *refs)
        if key in context["local"]:
            return context["local"][key]
        seen = context["pool"][context["pool_observed"][:, [p] + refs].all(axis=1)]
        models = None
        if seen.size >= 20:
            seen = seen[np.linspace(0, seen.size - 1, min(seen.size, self.train_frames)).astype(int)]
            ref_pos = positions[seen[:, None], refs]
            origin, axes = local_frames(ref_pos)
            x = triangle(origin, axes, ref_pos)
            y = np.einsum("fji,fj->fi", axes, positions[seen, p] - origin)
            mu, sigma = x.mean(axis=0), x.std(axis=0) + 1e-9
            z = (x - mu) / sigma
            lin = _ridge(_linear_terms(z), y)
            # how far p's place strays from what the references' shape says (RMSE per coordinate):
            # references on other body parts than p say little, which the default fill weighs
            context["local"][("fit", *key)] = (float(np.sqrt(np.mean((_linear_terms(z) @ lin - y) ** 2))), int(seen.size))
            quad = _ridge(_quadratic_terms(z), y)
            h2 = self.kernel_width**2 / np.log(2.0)  # exp(-d²/h2) is 1/2 at d = kernel_width

            def kernel(shape):
                return kernel_mean((shape - mu) / sigma, z, y, h2)

            z_min, z_max = z.min(axis=0), z.max(axis=0)  # squares say nothing beyond the shapes seen

            models = (lambda s: _linear_terms((s - mu) / sigma) @ lin,
                      lambda s: _quadratic_terms(np.clip((s - mu) / sigma, z_min, z_max)) @ quad, kernel)
        context["local"][key] = models
        return models

    def _global(self, positions, context, p, lo, hi):
        """p over [lo, hi) from the steady markers seen there, all relative to their centroid, by
        a ridge regression learned on the take's frames where p and they are seen (among the
        pool); None if none fit."""
        observed = context["observed"]
        donors = np.flatnonzero(observed[lo:hi].all(axis=0) & np.isfinite(context["sd"][p]))
        steady = donors[context["sd"][p, donors] <= self.steady_mm]
        donors = steady if steady.size >= 3 else donors
        if donors.size < 3:
            return None
        seen = context["pool"][context["pool_observed"][:, np.append(donors, p)].all(axis=1)]
        if seen.size < 3 * donors.size + 1:
            return None
        seen = seen[np.linspace(0, seen.size - 1, min(seen.size, max(self.global_frames, 3 * donors.size + 1))).astype(int)]

        def relative(frames):
            d = positions[frames[:, None], donors]
            c = d.mean(axis=1)
            return (d - c[:, None, :]).reshape(frames.size, -1), c

        x, c = relative(seen)
        coef = _ridge(np.column_stack([np.ones(seen.size), x]), positions[seen, p] - c)
        xq, cq = relative(np.arange(lo, hi))
        return np.column_stack([np.ones(hi - lo), xq]) @ coef + cq


def local_frames(refs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame of (frames, 3, 3) reference positions, the origin (the first) and the axes as
    columns: x towards the second, y towards the third within their plane, z their normal.

    Examples
    --------
    >>> refs = np.array([[[1.0, 1.0, 0.0], [3.0, 1.0, 0.0], [2.0, 5.0, 0.0]]])  # (frames, 3, 3)
    >>> origin, axes = local_frames(refs)
    >>> origin.tolist(), axes[0].T.tolist()  # rows: x, y, z
    ([[1.0, 1.0, 0.0]], [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    """
    origin = refs[:, 0]
    x = refs[:, 1] - origin
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    v = refs[:, 2] - origin
    y = v - (v * x).sum(axis=1, keepdims=True) * x
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    z = np.stack([x[:, 1] * y[:, 2] - x[:, 2] * y[:, 1], x[:, 2] * y[:, 0] - x[:, 0] * y[:, 2],
                  x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]], axis=1)  # x × y
    return origin, np.stack([x, y, z], axis=2)


def triangle(origin: np.ndarray, axes: np.ndarray, refs: np.ndarray) -> np.ndarray:
    """The references' shape in their own frame: the first two's distance and the third's x, y.

    Examples
    --------
    >>> refs = np.array([[[1.0, 1.0, 0.0], [3.0, 1.0, 0.0], [2.0, 5.0, 0.0]]])
    >>> triangle(*local_frames(refs), refs).tolist()  # the side's length, the third's x and y
    [[2.0, 1.0, 4.0]]
    """
    third = np.einsum("fji,fj->fi", axes, refs[:, 2] - origin)
    return np.column_stack([np.linalg.norm(refs[:, 1] - origin, axis=1), third[:, 0], third[:, 1]])


def _linear_terms(z: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ones(len(z)), z])


_PAIRS = np.triu_indices(3)  # the quadratic terms of the triangle's three numbers


def _quadratic_terms(z: np.ndarray) -> np.ndarray:
    return np.column_stack([np.ones(len(z)), z, z[:, _PAIRS[0]] * z[:, _PAIRS[1]]])


def _ridge(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    gram = x.T @ x
    gram[np.diag_indices_from(gram)] += RIDGE * np.trace(gram) / len(gram)
    return np.linalg.solve(gram, x.T @ y)
