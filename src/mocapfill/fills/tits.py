"""Tits, Tilmanne and Dutoit (2018) as published: five models of each gap, averaged frame by
frame by how well each keeps the marker's distances to its references, recursively, smallest
gaps first.

Reference: Tits M, Tilmanne J, Dutoit T (2018) Robust and automatic motion-capture data recovery
using soft skeleton constraints and model averaging. PLoS ONE 13(7): e0199744. The paper's text was
not among the stored sources this was written from; the method and every setting follow the
authors' public MATLAB code the paper points to (numediart/MocapRecovery, ``mcrecovery.m`` and its
``MoCapToolboxExtension``), read, not ported. The ``pma`` member (``fills.averaging``) is the same
paper with departures; this is the method as the code runs it with its defaults:

* **preparation**: markers present in fewer than ``presence_min`` = 30 % of the frames are left
  out (neither filled nor used); the mean of the markers seen in every frame is taken off every
  marker (a frame moving with the subject); each pair's distance spread (standard deviation) is
  measured over the frames where every marker is seen (all frames if 300 or fewer are), at most
  5000 of them, and orders each marker's candidate references, steadiest first;
* **order (recursive filling)**: markers with more frames seen first (smallest gaps first), ties
  in the take's marker order (the code's stable sort; ``orders`` below departs from it); a marker
  whose gaps are all filled is a reference and a predictor for the markers after it. As
  the code, every missing sample of the take is filled, the gaps asked for (``max_gap``,
  ``edges``, ``transform(only=...)``) then returned: a gap's fill is the same whichever are asked;
* **references**: per gap, the first three of the candidates (in order: the first, second, third
  steadiest, then the next combination) seen at the gap's two border frames and at some frame of
  it; a gap without such three is left (the published code then leaves it unfilled too);
* **the five models**, each of a gap's window (the gap and its border frames):
  (1) *local interpolation*, the marker's place in its three references' frame (origin the
  first, x towards the second, the third in the xy plane) interpolated linearly across the gap;
  (2) *local polynomial regression*, of that place on the references' triangle (the first two's
  distance, the third's two in-plane coordinates) and its second-order products, least squares;
  (3) *local GRNN*, a general regression neural network (Gaussian kernel, weight 1/2 at
  ``smooth`` = 0.3 standard deviations of the triangle's numbers) on the same inputs; (2) and (3)
  learn from at most 1000 frames where the marker and the references are seen, the references
  (and the marker) first smoothed by the filter below (``filter_refs``);
  (4) *global linear regression* of the marker on every marker seen through the gap whose
  distance to it spreads by at most ``weight_threshold_mm`` = 50 mm (all of them where none
  does), least squares on at most 500 frames where the marker itself is seen, gaps that share
  those markers at once; with more than three markers seen only;
  (5) *weighted PCA* (Gløersen and Federolf 2016, R2), learned once on the take as given;
* **time constraint**: each estimate is joined to the marker at the window's borders by a linear
  ramp of the offsets (``continuity.join_gap_ends``), (1)-(3) in the references' frame;
* **model averaging**: each estimate smoothed by the filter, then weighted per frame by the
  product over the three references of the kernel density (Gaussian kernel, the normal-reference
  bandwidth of a median-absolute-deviation spread, as MATLAB's ``ksdensity``) of its distance to
  the reference among the take's distances (500 of them); the weights smoothed by the filter
  (window at most half the gap) and the estimates averaged by them;
* **space constraint**: each frame of the mean moved, up to five rounds, onto the shell of the
  1-99 % quantiles of its distance to the third, the second, then the first reference;
* **final filtering**: the filled take smoothed by the filter; observed samples kept as they were.
  The filter is a median then a mean over a symmetric window of ``window_s`` = 0.07 s, narrowed
  near a take's ends and near missing samples (kept as it is within two frames of one).

Departures, each for a reason:

* **the order of markers that tie** (``orders`` = ``ORDERS`` = 6; 1 is the code's): markers seen in
  as many frames, as the 30 markers of one gap, are filled in the take's order in the code, which
  says nothing about the motion, yet decides which of them are references of the others and moves
  a 5 s gap of 30 markers by several centimetres either way. Here the take is filled in up to
  ``orders`` orders that keep the code's rule and differ only among markers that tie, seen in as
  many frames and missing together over a long gap's length (``fills.kinds``, 41 frames at 120 Hz:
  ``tied_markers``; as often seen but on short gaps apart, as random gaps tie, they stay in the
  take's order: six orders there cost 4.3 times one for the same fill). The take's own order comes
  first, then every other where there are no more, else others at random (``seed``;
  ``recursion_orders``: the three markers of one gap have six orders in all), and each filled
  sample is the median over the orders that filled it, coordinate by coordinate; the final
  filter then smooths that. Markers before the first tie are filled once for all the orders, and
  a take with no tie costs one order. Chosen on seeds 0-5 of gapbench's long protocol on the
  three long takes (``benchmarks.tits_orders``): of 1, 3, 6 and 8 orders, six has the lowest mean
  over the three subjects (l30 and l3: 2.45 cm, against 3.31 in one order), and leaving each
  subject out the other two choose 8 for 85, 6 for 135 and 6 for HDM bd, the subject left out then
  scoring 3.26, 2.16 and 2.07 cm against 3.28, 3.11 and 3.53 in one order. Where markers tie it
  costs an order's fill per order (below);
* determinism: the code draws its training and density frames at random (``randperm``); here they
  are evenly spaced (the same counts). Drawn at random instead (a script outside the package,
  2026-12-25: ``_subsample``'s middle band and the density samples taken by a seeded
  ``permutation``, three seeds of it, six orders), gapbench's l3 on the three long takes moved
  by under 1 % on seeds 0-5 (means 0.868 / 0.735 / 0.423 cm against 0.868 / 0.741 / 0.426 evenly
  spaced) and by at most 0.03 cm on any mask of seeds 11-13. So the draw does not explain the
  two masks where this fill is behind the published code (85_12 seed 11, 4.12-4.15 against its
  4.00; HDM bd seed 13, 0.761-0.765 against 0.721);
* the code's ``filtering`` also smooths the input before the fill, but its next step overwrites
  the smoothed copy with the unsmoothed positions, so no input smoothing reaches any model; none
  is done here either;
* model (5) is the package's ``pca`` fill in the lab frame on the whole take (``PCAFill(aligned=
  False, context_s=None)``), whose own docstring lists how it departs from Gløersen's code: the
  published R2 needs frames where every marker is seen, which a take may lack. Two more: its
  gaps are joined to the samples beside them by that fill's own ramp (the offsets at the border
  frames), where the code ramps the offsets of the gap's first and last estimates from the
  border samples (on gapbench's l30 masks, seeds 0-2 of 135_02 and 85_12, the member alone
  differed by 0.00-0.09 cm; not worth a second PCA); and its distal cutoff is half the mean
  distance over all pairs, the code's half the marker's own mean distance (it only drops
  markers with gaps, seen through the gap: none in a gap shared by every marker with one).
  Numbers as the code's cannot be had here at all: R2's transform (Federolf 2013) pairs the two
  PCAs' axes by rank, so its fill depends on the signs of the eigenvectors, which the code
  leaves to the linear-algebra library (on 135_02's l30 mask of seed 0, an SVD transcription of
  the code filled the 30 markers to 3.80 cm, 3.57 with every other axis of the zeroed PCA
  negated, this one 3.47);
* a frame where one estimate is missing (a model that reached only part of a gap) is the mean
  of the others; in the code the sum is missing there, and the frame waits for the next
  references;
* the marker's own trajectory is smoothed once for its distances to the references; the code
  smooths its already smoothed copy again on each pass with new references (a marker filled
  over several passes: only its later passes' densities and bounds differ);
* a take with no marker seen in every frame has no centre to take off: positions are then used as
  they are (the code would produce NaN everywhere);
* MATLAB's moving median of an even window is off centre; here an even window is narrowed by one
  to stay symmetric (only the weights' filter of gaps under 17 frames at 120 Hz has one);
* the GRNN's weights are taken relative to the nearest training frame's (``kernel.kernel_mean``),
  so that a shape far from every training one gets the nearest ones' places, not 0 / 0;
* a gap at the take's start or end (``edges="fill"`` only) keeps the one offset it has, as the
  code; the code also writes its estimate over the two border frames, which are observed: here
  observed samples are never changed;
* ``long_gaps_only`` (not in the code; off by default): as the default fill's members read it
  (``pma``), only the gaps of ``fills.kinds``' long kind (at least ``GAP_KINDS.long_frames(rate)``
  frames, 41 at 120 Hz) are filled and returned; the short ones are left (the method could not
  fill them). Because the method is recursive, a short gap must not cost its marker its place as a
  reference: the short gaps are first filled by the package's cubic spline (``fills.spline``,
  the marker's own samples either side; those it cannot fill, at an end or without two samples
  on a side, stay missing), and the published method then runs on that take as if its only
  gaps were the long ones (centre, distance spreads, order, references, the five models, the
  densities and the final filter all read the spline's samples as seen). The spline rather than
  the paper's own local interpolation model: that one needs three references per gap, which is
  the per-gap search and the models' cost the option is there to save, while a cubic through
  the marker's own samples is one stacked solve for every gap and, under 0.34 s, as good.
  A take with no long gap then costs nothing.

What it costs: the 5202-frame take 135_02 with one 5 s gap on 30 of its 41 markers (seed 11)
fills in 14.2-16.9 s through the CLI (``OMP_NUM_THREADS=1``), reading and writing included, in the
six orders of the default (the published Octave code: 16.6 s on this kind of machine); 2.7-3.2 s
with 3 markers. In ``fit_transform`` on the three long takes (mean of seeds 0-5, one core, two
fills at once on two cores; two runs), 30 markers that tie: 12.4-13.0 s (one order 2.3-2.5 s, three
6.3-6.9, eight 16.5-17.5); 3 markers (six orders, all there are) 1.4-1.6 s, against 0.4 s in one. Its first 1440 frames (``fit_transform``,
``edges="fill"``, one core, a shared machine, one order): one 5 s gap on 30 markers 2.1 s (2.6 s
before the filter and the densities were computed for a gap's five estimates at once, the same
numbers); 20 % missing in N(10, 5)-frame gaps 6.9 s (16.6 s before), 0.14 s with
``long_gaps_only`` (``pma``'s: 0.04 s), 0.6 s on the whole take (``pma``'s: 0.15 s).

Measured (gapbench long protocol, seeds 11 / 12 / 13, RMSE per coordinate in cm, nothing chosen
on them; ``benchmarks.tits_orders``, and beside ``pma`` in docs/classical-fills.md), six orders
(one order, the code's, in brackets):
l30: HDM_bd_01-02_01_120 5.20 / 2.20 / 2.33 (3.74 / 2.87 / 1.81), 135_02 6.18 / 2.30 / 3.53
(6.74 / 3.79 / 4.92), 85_12 8.25 / 3.08 / 3.95 (8.04 / 4.56 / 4.40); means 3.24, 4.00, 5.09 against
the published code's 3.81, 4.48, 5.26 (per seed 3.73 / 4.33 / 3.38, 6.71 / 2.86 / 3.88, 8.34 /
3.70 / 3.75), and one order's 2.81, 5.15, 5.67: on HDM bd the file's order was a good draw on
these three masks (on seeds 0-5 it was 6.62 against six orders' 3.71).
l3, in either within 0.004: 0.45 / 0.34 / 0.76, 0.71 / 0.63 / 0.46, 4.15 / 0.86 / 0.94 (means 0.52,
0.60, 1.98; published 0.44 / 0.33 / 0.72, 0.72 / 0.63 / 0.46, 4.00 / 0.87 / 0.95, means 0.50, 0.60,
1.94): on these masks the three markers of the l3 gap barely reference each other (on seeds 0-5,
135_02's l3 went from 0.80 to 0.74, the other two takes' by 0.02 at most).
How much the order of tied markers moves one order's fill: the same masks with the markers put in
gapbench's CMU41 order (seeds 0 / 1 / 2) fill 135_02 to 4.00 / 5.38 / 3.90 cm, against 7.18 /
5.70 / 3.62 in the files' order, and 85_12 to 11.43 / 6.75 / 4.95, against 4.27 / 7.32 / 5.42.
A member of the default fill on the long gaps (``ensemble.config.MEMBER_PARAMS``:
``long_gaps_only``, in the code's one order: the blend was fitted and cross-validated on that),
weighed by the fitted blend as every member is.
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.sparse.csgraph import connected_components

from ..gaps import gap_arrays, runs, runs_mask
from ..geometry import pair_distance_stats
from .averaging import local_frames, triangle
from .base import FillMethod
from .continuity import join_gap_ends
from .kernel import BLOCK, kernel_mean
from .kinds import GAP_KINDS
from .params import BOOL, Interval, Satisfies
from .pca import PCAFill
from .results import Filled
from .spline import SplineFill

#: the five individual models, as ``models`` names them
MODELS = ("interpolation", "polynomial", "grnn", "regression", "pca")
#: the code's sample sizes: frames the local regressions, the global one and the densities see,
#: and the frames the distance spreads are measured on
LOCAL_FRAMES, GLOBAL_FRAMES, DENSITY_FRAMES, DISTANCE_FRAMES = 1000, 500, 500, 5000
#: fewer complete frames than this and the distance spreads are measured over every frame
MIN_COMPLETE_FRAMES = 300
#: recursion orders whose fills' median is taken (``recursion_orders``): see the module's docstring
ORDERS = 6
#: rounds of the space constraint's projections per frame
SPACE_ROUNDS = 5


class TitsFill(FillMethod):
    """Tits et al. (2018) as published: five models per gap (local interpolation, polynomial regression and GRNN among three references, global linear regression, weighted PCA) averaged by soft skeleton constraints, recursively, smallest gaps first; markers that tie in that order (as the markers of one gap) are filled in up to ``orders`` orders and each sample's median kept.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> result = TitsFill().fit_transform(gappy)
    >>> err = np.linalg.norm(result.motion.positions[20:35, 5] - take.positions[20:35, 5], axis=1)
    >>> result.method, result.n_filled, bool(err.max() < 5.0)  # mm
    ('tits', 15, True)
    >>> TitsFill(models=("grnn", "spline"))
    Traceback (most recent call last):
    ...
    ValueError: ...models...
    """
    name = "tits"
    summary = ("five models per gap averaged by soft skeleton (distance) constraints, recursively, "
               "smallest gaps first (Tits et al. 2018, as published), the median over orders of "
               "the markers that tie")
    parameter_constraints = {
        **FillMethod.parameter_constraints,
        "models": Satisfies(lambda v: isinstance(v, tuple) and len(v) > 0 and set(v) <= set(MODELS)
                            and len(set(v)) == len(v), f"a tuple of distinct names among {', '.join(MODELS)}",
                            invalid=((), ("spline",))),
        "presence_min": Interval(float, 0, 100, closed="left"),
        "window_s": Interval(float, 0, None, closed="neither"),
        "smooth": Interval(float, 0, None, closed="neither"),
        "weight_threshold_mm": Interval(float, 0, None),
        "space_constraint": BOOL,
        "time_constraint": BOOL,
        "recursive": BOOL,
        "filtering": BOOL,
        "filter_refs": BOOL,
        "long_gaps_only": BOOL,
        "orders": Interval(int, 1, None),
        "seed": Interval(int, 0, None),
    }

    def __init__(self, max_gap: float | None = None, edges: str = "leave", models: tuple[str, ...] = MODELS,
                 presence_min: float = 30.0, window_s: float = 0.07, smooth: float = 0.3,
                 weight_threshold_mm: float = 50.0, space_constraint: bool = True, time_constraint: bool = True,
                 recursive: bool = True, filtering: bool = True, filter_refs: bool = True,
                 long_gaps_only: bool = False, orders: int = ORDERS, seed: int = 0) -> None:
        super().__init__(max_gap, edges)
        self.models = models
        self.presence_min = presence_min
        self.window_s = window_s
        self.smooth = smooth
        self.weight_threshold_mm = weight_threshold_mm
        self.space_constraint = space_constraint
        self.time_constraint = time_constraint
        self.recursive = recursive
        self.filtering = filtering
        self.filter_refs = filter_refs
        self.long_gaps_only = long_gaps_only
        self.orders = orders
        self.seed = seed

    def _fill(self, positions, fill_mask, rate, distances=None):
        n, m = positions.shape[:2]
        observed = np.isfinite(positions).all(axis=2)
        kept = np.flatnonzero(observed.mean(axis=0) * 100 >= self.presence_min) if n else np.arange(0)
        if kept.size < 4 or not fill_mask[:, kept].any():
            return Filled(np.full_like(positions, np.nan),
                          notes=("tits: fewer than four markers seen often enough",) if fill_mask.any() else ())
        x = np.array(positions[:, kept], dtype=np.float64)
        asked = np.asarray(fill_mask[:, kept], bool)
        # every missing sample is filled, as the published code fills the whole take, and those
        # asked for returned: a gap's fill is then the same whichever gaps are asked for
        mask = ~np.isfinite(x).all(axis=2)
        if self.long_gaps_only:
            x, mask, asked = self._prefill_short(x, mask, asked, rate)
            if not asked.any():
                return Filled(np.full_like(positions, np.nan))
        complete = np.isfinite(x).all(axis=(0, 2))
        com = x[:, complete].mean(axis=1) if complete.any() else np.zeros((n, 3))
        x -= com[:, None]
        order_sd = self._spreads(x)
        window = int(np.ceil(self.window_s * rate))
        pca = None
        if "pca" in self.models:
            pca = np.asarray(PCAFill(aligned=False, context_s=None)._fill(x, mask, rate).values, np.float64)
        presence = np.isfinite(x).all(axis=2).sum(axis=0)
        todo = [int(k) for k in np.argsort(-presence, kind="stable") if mask[:, k].any()]
        orders = (recursion_orders(todo, presence[todo], mask, GAP_KINDS.long_frames(rate), self.orders, self.seed)
                  if self.recursive else [todo])
        shared = shared_prefix(orders)
        # x itself becomes the recursion's data (nothing reads it after): a take's copy less
        state = _Recursion(data=x, filled=x.copy(), present=np.isfinite(x).all(axis=2), filtered={})
        del x
        inputs = (mask, order_sd, window, rate, pca)
        self._recurse(state, orders[0][:shared], *inputs)  # the markers every order fills first
        fills = []  # each order's samples of ``mask`` (the rest is the same in every order)
        for i, order in enumerate(orders):
            run = state if i == len(orders) - 1 else state.copy()  # the last one needs no copy
            self._recurse(run, order[shared:], *inputs)
            if len(orders) > 1:
                fills.append(run.filled[mask])
        filled = state.filled
        del state, run, inputs, pca  # the data, its filtered tracks and the PCA model's fill: no longer read
        if fills:
            filled[mask] = _median_of(fills)
            del fills
        left = sum(not np.isfinite(filled[asked[:, k], k]).all() for k in todo)
        filled += com[:, None]
        if self.filtering:  # marker by marker, in place (the filter reads each column alone)
            for k in todo:
                filled[:, k] = symmetric_filter(filled[:, k], window)
        filled[~asked] = np.nan
        out = np.full_like(positions, np.nan)
        out[:, kept] = filled
        notes = (f"tits: {left} marker(s) not completely filled (no three references seen around and during a gap)",) if left else ()
        return Filled(out, notes=notes)

    def _recurse(self, state: _Recursion, order: list[int], mask: np.ndarray, order_sd: np.ndarray,
                 window: int, rate: float, pca: np.ndarray | None) -> _Recursion:
        """``state`` (changed in place, and returned) after filling the markers of ``order`` one
        after the other, each completely filled marker joining the references of those after it
        (``recursive``)."""
        for k in order:
            track = self._fill_marker(state.data, state.present, mask[:, k], k, order_sd, window, rate,
                                      None if pca is None else pca[:, k], state.filtered)
            state.filled[:, k] = track
            if self.recursive and np.isfinite(track[mask[:, k]]).all():
                state.data[:, k] = track
                state.present[:, k] = np.isfinite(track).all(axis=1)
                state.filtered.pop(k, None)
        return state

    @staticmethod
    def _prefill_short(x: np.ndarray, mask: np.ndarray, asked: np.ndarray, rate: float
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``long_gaps_only``: the take with its short gaps (``fills.kinds``) filled by the cubic
        spline where it can (those it cannot, at an end or without two samples each side, stay
        missing), the long gaps as the recursion's gaps, and the long gaps asked for. ``x`` is
        the fill's own copy and is changed in place (a take's copy less at once)."""
        points, starts, stops = gap_arrays(mask)
        is_long = stops - starts >= GAP_KINDS.long_frames(rate)
        long = runs_mask(mask.shape, points[is_long], starts[is_long], stops[is_long])
        short = mask & ~long
        if short.any() and (long & asked).any():
            spline = SplineFill()._fill(x, short, rate)
            np.copyto(x, spline, where=short[..., None] & np.isfinite(spline))  # x is the fill's own copy
        return x, long, asked & long

    @staticmethod
    def _spreads(x: np.ndarray) -> np.ndarray:
        """(markers, markers) standard deviation of each pair's distance, over the frames where
        every marker is seen (every frame where 300 or fewer are), at most 5000 evenly spaced;
        inf on the diagonal and where a pair is never seen together."""
        n = x.shape[0]
        complete = np.flatnonzero(np.isfinite(x).all(axis=(1, 2)))
        frames = complete if complete.size > MIN_COMPLETE_FRAMES else np.arange(n)
        frames = frames[np.linspace(0, frames.size - 1, min(frames.size, DISTANCE_FRAMES)).astype(int)]
        _, sd, count = pair_distance_stats(x[frames])
        sd = np.where((count > 1) & np.isfinite(sd), sd, np.inf)
        np.fill_diagonal(sd, np.inf)
        return sd

    def _fill_marker(self, data, present, want, k, order_sd, window, rate, pca, filtered: dict[int, np.ndarray]):
        """Marker k's trajectory with the gaps of ``want`` filled where the method can (NaN where
        not), from ``data`` (the take as later markers see it; ``present``: its samples seen);
        ``filtered``: the markers' tracks in ``data`` filtered so far, added to (the caller drops
        a track's when it changes)."""
        n = data.shape[0]
        p0 = data[:, k].copy()
        linreg = self._global_regression(data, present, want, k, order_sd) if "regression" in self.models else None
        refs = [int(j) for j in np.argsort(order_sd[k], kind="stable") if np.isfinite(order_sd[k, j])]

        def smoothed(j: int, track: np.ndarray) -> np.ndarray:
            """Marker j's track in ``data``, filtered for the local models' training and densities."""
            if j not in filtered:
                filtered[j] = symmetric_filter(track, window) if self.filter_refs else track.copy()
            return filtered[j]

        local = [name for name in ("interpolation", "polynomial", "grnn") if name in self.models]
        for _ in range(4 * len(refs) + 4):  # each pass fills with one combination of references
            gaps = [(a, b) for a, b in runs(want & ~np.isfinite(p0).all(axis=1))]
            if not gaps:
                break
            lo = np.array([max(a - 1, 0) for a, _ in gaps])
            hi = np.array([min(b, n - 1) for _, b in gaps])

            def usable(seen: np.ndarray) -> np.ndarray:
                return seen[lo] & seen[hi] & np.array([seen[a:b].any() for a, b in gaps])

            refs = [j for j in refs if usable(present[:, j]).any()]
            triple, valid = None, None
            for c1 in range(len(refs)):
                for c2 in range(c1 + 1, len(refs)):
                    for c3 in range(c2 + 1, len(refs)):
                        ok = usable(present[:, [refs[c1], refs[c2], refs[c3]]].all(axis=1))
                        if ok.any():
                            triple, valid = [refs[c1], refs[c2], refs[c3]], ok
                            break
                    if triple is not None:
                        break
                if triple is not None:
                    break
            if triple is None:
                break
            before = np.isfinite(p0).all(axis=1).sum()
            self._fill_with(data, p0, k, triple, [g for g, v in zip(gaps, valid) if v], local, linreg, pca,
                            smoothed, window, rate)
            if np.isfinite(p0).all(axis=1).sum() == before:
                break
        return p0

    def _fill_with(self, data, p0, k, triple, gaps, local, linreg, pca, smoothed, window, rate):
        """Fill ``gaps`` of p0 (marker k, in place) from the references ``triple``: the five
        models, the time constraint, the averaging and the space constraint."""
        n = data.shape[0]
        ref = [data[:, j] for j in triple]
        ref_f = [smoothed(j, data[:, j]) for j in triple]
        p0_f = smoothed(k, data[:, k])
        dists = [np.linalg.norm(r - p0_f, axis=1) for r in ref_f]
        samples = []
        for d in dists:
            d = d[np.isfinite(d)]
            samples.append(d[np.linspace(0, d.size - 1, min(d.size, DENSITY_FRAMES)).astype(int)] if d.size else d)
        bounds = [np.quantile(d[np.isfinite(d)], [0.01, 0.99], method="hazen") for d in dists]
        origin_f, axes_f = local_frames(np.stack(ref_f, axis=1))
        place = np.einsum("fji,fj->fi", axes_f, p0 - origin_f)  # p0 (as filled so far) among the smoothed references
        models = self._local_models(place, triple, np.stack(ref_f, axis=1), origin_f, axes_f, local)
        for a, b in gaps:
            lo, hi = max(a - 1, 0), min(b, n - 1)
            span = np.arange(lo, hi + 1)
            in_gap = ~np.isfinite(p0[span]).all(axis=1)
            refs_w = np.stack([r[span] for r in ref], axis=1)
            origin, axes = local_frames(refs_w)
            estimates = []
            if "interpolation" in local:
                seen = np.einsum("fji,fj->fi", axes, p0[span] - origin)
                est = join_gap_ends(np.zeros((span.size, 1, 3)), seen[:, None], in_gap[:, None])[:, 0]
                est = np.where(in_gap[:, None], est, seen)
                estimates.append(origin + np.einsum("fij,fj->fi", axes, est))
            if models is not None:
                shape = models["x"][span]
                for predict in models["predict"]:
                    est = predict(shape)
                    if self.time_constraint:
                        est = join_gap_ends(est[:, None], np.where(in_gap[:, None], np.nan, place[span])[:, None],
                                            in_gap[:, None], in_place=True)[:, 0]
                        est = np.where(in_gap[:, None], est, place[span])  # the code's ramp reaches the borders
                    estimates.append(origin + np.einsum("fij,fj->fi", axes, est))
            for whole in (linreg, pca):
                if whole is not None and np.isfinite(whole[span][in_gap]).any():
                    estimates.append(np.where(in_gap[:, None], whole[span], p0[span]))
            if not estimates:
                continue
            if len(estimates) == 1:
                mean = estimates[0]
            else:
                gap_len = int(in_gap.sum())
                # every estimate at once (the filter and the densities work column by column,
                # row by row: the same numbers as one estimate at a time)
                e = len(estimates)
                stack = symmetric_filter(np.concatenate(estimates, axis=1), window).reshape(span.size, e, 3)
                stack = stack.transpose(1, 0, 2)
                weights = np.ones((e, span.size))
                for r, s in zip(range(3), samples):
                    weights = weights * normal_kde(s, np.linalg.norm(stack - refs_w[None, :, r], axis=2).ravel()
                                                   ).reshape(e, span.size)
                weights = np.maximum(weights, 1e-200)
                weights = np.where(np.isfinite(stack).all(axis=2), weights, np.nan)
                weights = symmetric_filter(weights.T, min(window, int(np.ceil(gap_len / 2)))).T
                ok = np.isfinite(stack).all(axis=2) & np.isfinite(weights)
                weights = np.where(ok, weights, 0.0)
                total = weights.sum(axis=0)
                with np.errstate(invalid="ignore", divide="ignore"):
                    mean = (weights[..., None] * np.where(ok[..., None], stack, 0.0)).sum(axis=0) / total[:, None]
                mean[total <= 0] = np.nan
            if self.space_constraint:
                mean = space_constrain(mean, refs_w, bounds)
            gap_frames = span[in_gap]
            p0[gap_frames] = mean[in_gap]

    def _local_models(self, place, triple, refs_f, origin_f, axes_f, local):
        """The polynomial regression and the GRNN of the marker's place among its (smoothed)
        references on their triangle, learned on at most 1000 frames where both are seen: the
        triangle over the take (``x``) and the predictors, or None (no model asked, too few frames)."""
        wanted = [name for name in ("polynomial", "grnn") if name in local]
        if not wanted:
            return None
        x = triangle(origin_f, axes_f, refs_f)
        poly = np.column_stack([x, x[:, _PAIRS[0]] * x[:, _PAIRS[1]]])
        lin_z, lin_mu, lin_sd = _normalise(x)
        poly_z, poly_mu, poly_sd = _normalise(poly)
        seen = np.flatnonzero(np.isfinite(place).all(axis=1) & np.isfinite(x).all(axis=1))
        if seen.size < 10:
            return None
        seen = _subsample(seen, LOCAL_FRAMES)
        y = place[seen]
        y_mu, y_sd = y.mean(axis=0), y.std(axis=0, ddof=1)
        y_sd = np.where(y_sd > 0, y_sd, 1.0)
        yz = (y - y_mu) / y_sd
        predict = []
        if "polynomial" in wanted:
            design = np.column_stack([np.ones(seen.size), poly_z[seen]])
            coef = np.linalg.lstsq(design, yz, rcond=None)[0]

            def polynomial(shape: np.ndarray) -> np.ndarray:
                terms = np.column_stack([shape, shape[:, _PAIRS[0]] * shape[:, _PAIRS[1]]])
                z = np.where(poly_sd > 0, (terms - poly_mu) / np.where(poly_sd > 0, poly_sd, 1.0), 0.0)
                return (np.column_stack([np.ones(len(z)), z]) @ coef) * y_sd + y_mu
            predict.append(polynomial)
        if "grnn" in wanted:
            points = lin_z[seen]
            h2 = self.smooth**2 / np.log(2.0)  # MATLAB's radbas: weight 1/2 at the spread

            def grnn(shape: np.ndarray) -> np.ndarray:
                z = np.where(lin_sd > 0, (shape - lin_mu) / np.where(lin_sd > 0, lin_sd, 1.0), 0.0)
                est = np.full((len(z), 3), np.nan)
                ok = np.isfinite(z).all(axis=1)
                est[ok] = kernel_mean(z[ok], points, yz, h2) * y_sd + y_mu
                return est
            predict.append(grnn)
        return {"x": x, "predict": predict}

    def _global_regression(self, data, present, want, k, order_sd):
        """Marker k's trajectory with each gap of ``want`` filled by the linear regression on the
        markers seen through the gap and at its borders (those whose distance to k spreads by at
        most ``weight_threshold_mm``, all where none does), gaps seen by the same markers at once,
        most-seen first, each learned from the frames where k itself is seen; NaN where there are
        three such markers or fewer. ``present``: ``data``'s samples seen."""
        n = data.shape[0]
        track = data[:, k].copy()
        # it learns from the marker's own samples only, as the code (its regressand is the
        # marker as given): a gap filled by an earlier group is an estimate, not a sample
        seen_k = present[:, k]
        # the gaps and the markers seen through each, once: a group's fill changes neither the
        # others' frames nor ``data``
        gaps = runs(want & ~np.isfinite(track).all(axis=1))
        sets = [present[max(a - 1, 0):min(b, n - 1) + 1].all(axis=0) for a, b in gaps]
        counts = [int(s.sum()) for s in sets]
        while gaps:
            best = int(np.argmax(counts))
            if counts[best] <= 3:
                break
            in_group = [np.array_equal(s, sets[best]) for s in sets]
            group = [g for g, member in zip(gaps, in_group) if member]
            donors = np.flatnonzero(sets[best])
            spread = order_sd[k, donors]
            if spread.min() <= self.weight_threshold_mm:
                donors = donors[spread <= self.weight_threshold_mm]
            design = np.column_stack([np.ones(n), data[:, donors].reshape(n, -1)])
            train = np.flatnonzero(seen_k & present[:, donors].all(axis=1))  # the design's finite rows
            if train.size <= design.shape[1]:
                break
            train = _subsample(train, GLOBAL_FRAMES)
            coef = np.linalg.lstsq(design[train], track[train], rcond=None)[0]
            gap_mask = np.zeros(n, bool)
            for a, b in group:
                gap_mask[a:b] = True
            est = design @ coef
            if self.time_constraint:
                est = join_gap_ends(est[:, None], track[:, None], gap_mask[:, None], in_place=True)[:, 0]
            track[gap_mask] = est[gap_mask]
            if not np.isfinite(track[gap_mask]).all():
                break
            gaps, sets, counts = ([v for v, member in zip(values, in_group) if not member]
                                  for values in (gaps, sets, counts))
        return track


@dataclass
class _Recursion:
    """Where the recursion stands: ``data`` is the take as the next marker sees it (completely
    filled markers join it), ``filled`` every marker's fill so far, ``present`` the samples of
    ``data`` seen (kept as it changes: each marker's fill read it anew, a fifth of the method's
    time on a 15-minute take), ``filtered`` the tracks of ``data`` filtered so far for the local
    models (kept while a track stays as it is: on a 5-minute take, filtering every marker's
    references anew was a third of the method's time)."""
    data: np.ndarray
    filled: np.ndarray
    present: np.ndarray
    filtered: dict[int, np.ndarray]

    def copy(self) -> _Recursion:
        """A copy whose arrays can change apart (the filtered tracks are never changed in place)."""
        return _Recursion(self.data.copy(), self.filled.copy(), self.present.copy(), dict(self.filtered))


def recursion_orders(todo: list[int], presence: np.ndarray, missing: np.ndarray, shared_frames: int, count: int,
                     seed: int) -> list[list[int]]:
    """Up to ``count`` distinct orders of the markers ``todo`` (sorted by ``presence``, most seen
    first) that keep the published order's rule, markers seen in more frames first, and differ
    only in how they order markers that tie (``tied_markers``: seen in as many frames and missing
    together over ``shared_frames`` or more), which the published code takes in the take's order,
    which says nothing about the motion. The first is ``todo`` itself; then every other order where
    there are at most ``count`` in all, else orders drawn at random (``seed``). ``missing``: the
    take's (frames, markers) samples to fill.

    >>> missing = np.zeros((10, 5), bool)
    >>> missing[2:7, [0, 2, 4]] = True  # markers 0 and 2 missing together, 4 in more frames
    >>> missing[7:9, 4] = True
    >>> recursion_orders([0, 2, 4], np.array([5, 5, 3]), missing, 4, 6, 0)
    [[0, 2, 4], [2, 0, 4]]
    >>> missing[:, 2] = np.roll(missing[:, 0], 3)  # 2 as often missing as 0, with it 2 frames only
    >>> recursion_orders([0, 2, 4], np.array([5, 5, 3]), missing, 4, 6, 0)
    [[0, 2, 4]]
    >>> len(recursion_orders(list(range(5)), np.zeros(5), np.ones((10, 5), bool), 4, 6, 0))
    6
    """
    todo = list(todo)
    ties = tied_markers(todo, presence, missing, shared_frames)
    possible = math.prod(math.factorial(len(slots)) for slots in ties)

    def placed(values: list) -> list[int]:
        order, at = list(todo), 0
        for slots in ties:
            for slot in slots:
                order[slot], at = int(values[at]), at + 1
        return order

    if possible <= count:
        return [placed([todo[slot] for perm in combo for slot in perm])
                for combo in itertools.product(*(itertools.permutations(slots) for slots in ties))]
    rng = np.random.default_rng(seed)
    orders, seen = [todo], {tuple(todo)}
    while len(orders) < count:
        order = placed([k for slots in ties for k in rng.permutation([todo[slot] for slot in slots])])
        if tuple(order) not in seen:
            seen.add(tuple(order))
            orders.append(order)
    return orders


def tied_markers(todo: list[int], presence: np.ndarray, missing: np.ndarray, shared_frames: int) -> list[list[int]]:
    """The places in ``todo`` of the markers that tie, in sets of two or more: seen in as many
    frames (``presence``, in ``todo``'s order) and missing together over ``shared_frames``
    consecutive frames or more (or linked through one another). There the first filled can be a
    reference of the others over a long stretch of their gap, and which is first moved a 5 s gap of
    30 markers by centimetres. Markers as often seen that share no such stretch stay in the take's
    order: on random short gaps they tie often, and there six orders cost 4.3 times one for the
    same fill (20 % missing in N(10, 5)-frame gaps on the first 12 s of 135_02, 85_12 and HDM bd,
    seed 0: within 0.0003 cm).

    >>> missing = np.zeros((10, 4), bool)
    >>> missing[2:7, [0, 1]] = True; missing[7:9, 2] = True
    >>> tied_markers([0, 1, 2, 3], np.array([5, 5, 8, 10]), missing, 4)
    [[0, 1]]
    """
    out = []
    bounds = np.flatnonzero(np.diff(np.asarray(presence))) + 1
    for lo, hi in zip(map(int, np.r_[0, bounds]), map(int, np.r_[bounds, len(todo)])):
        if hi - lo < 2:
            continue
        points, starts, stops = gap_arrays(missing[:, todo[lo:hi]])
        long = stops - starts >= shared_frames
        linked = np.zeros((hi - lo, hi - lo), bool)
        active: list[int] = []  # the long gaps begun so far that reach shared_frames past this start
        for i in sorted(np.flatnonzero(long), key=lambda i: starts[i]):
            active = [j for j in active if stops[j] >= starts[i] + shared_frames]
            linked[points[i], [points[j] for j in active]] = True
            active.append(i)
        _, label = connected_components(linked, directed=False)
        for group in range(label.max() + 1):
            slots = [lo + int(i) for i in np.flatnonzero(label == group)]
            if len(slots) > 1:
                out.append(slots)
    return sorted(out)


def shared_prefix(orders: list[list[int]]) -> int:
    """How many first markers every order fills in the same order (filled once for all).

    >>> shared_prefix([[4, 0, 2], [4, 2, 0]])
    1
    """
    first = orders[0]
    return next((i for i in range(len(first)) if any(o[i] != first[i] for o in orders[1:])), len(first))


def _median_of(fills: list[np.ndarray]) -> np.ndarray:
    """Each sample's median over the orders that filled it, coordinate by coordinate (``fills``:
    each order's (samples, 3)); a sample no order filled stays missing."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN: no order filled the sample
        return np.nanmedian(np.stack(fills), axis=0)


_PAIRS = np.triu_indices(3)  # the second-order products of the triangle's three numbers


def _normalise(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    mu = np.nanmean(x, axis=0) if np.isfinite(x).any() else np.zeros(x.shape[1])
    sd = np.nanstd(x, axis=0, ddof=1) if np.isfinite(x).sum() > x.shape[1] else np.ones(x.shape[1])
    z = np.where(sd > 0, (x - mu) / np.where(sd > 0, sd, 1.0), 0.0)
    return z, mu, sd


def _subsample(frames: np.ndarray, most: int) -> np.ndarray:
    """At most ``most`` of ``frames``: all, ``most`` evenly spaced (where the code draws them at
    random), or every ``len // most``-th from twice as many on, as the code does."""
    if frames.size < most:
        return frames
    if frames.size < 2 * most:
        return frames[np.linspace(0, frames.size - 1, most).astype(int)]
    return frames[::frames.size // most]


#: Samples (frames x columns) :func:`symmetric_filter` filters at once: memory stays bounded
#: (the windows' gathered samples take 8 x window bytes a sample, 18 MB at 0.07 s and 120 Hz)
FILTER_CELLS = 2**18


def symmetric_filter(x: np.ndarray, window: int) -> np.ndarray:
    """A moving median, then a moving mean, of each column of (frames, columns) ``x`` over a
    symmetric window of ``window`` frames, narrowed near the ends and near NaN so that it stays
    symmetric (no delay) and never reads a missing sample; kept as it is within two frames of one.
    The filter of Tits et al. (2018): it removes glitches and smooths without moving gap borders.

    Examples
    --------
    >>> x = np.array([[0.0], [0.0], [9.0], [0.0], [0.0], [1.0], [2.0], [np.nan], [5.0]])
    >>> symmetric_filter(x, 5)[:, 0].tolist()  # the glitch at frame 2 goes; frames near the NaN and ends stay
    [0.0, 0.0, 0.2, 0.4, 0.8, 1.0, 2.0, nan, 5.0]
    """
    x = np.asarray(x, np.float64)
    half = (int(window) - 1) // 2
    if half < 1 or x.shape[0] == 0:
        return x.copy()
    # a block of columns at a time (each column is filtered alone): the windows' gathered
    # samples are (cells, window) arrays, which for the final filter of a 5-minute take (36 000
    # frames, 93 columns) were, with their frame indices, 1 GB at once
    step = max(1, FILTER_CELLS // x.shape[0])
    if x.shape[1] > step:
        return np.concatenate([_filter_columns(x[:, c:c + step], half) for c in range(0, x.shape[1], step)], axis=1)
    return _filter_columns(x, half)


def _filter_columns(x: np.ndarray, half: int) -> np.ndarray:
    """:func:`symmetric_filter` of (frames, columns) ``x``, ``half`` frames either side at most."""
    n = x.shape[0]
    bad = ~np.isfinite(x)
    # distance from each frame to the nearest missing sample or end, per column; the median
    # leaves the missing samples where they are, so the mean reads the same windows
    idx = np.arange(n)[:, None]
    last = np.maximum.accumulate(np.where(bad, idx, -1), axis=0)
    nxt = np.minimum.accumulate(np.where(bad, idx, n)[::-1], axis=0)[::-1]
    reach = np.minimum(idx - last, nxt - idx) - 1  # the widest symmetric half-window
    h = np.where(reach >= half, half, np.where(reach >= 2, reach, 0))
    h[bad] = 0
    # each window read as a view of its column's contiguous samples (no index array of its frames
    # built and gathered: a third less time), the same samples in the same order as before
    chosen = [(w, *np.nonzero(h.T == w)) for w in range(1, half + 1)]  # (w, columns, frames)
    chosen = [(w, cols, rows) for w, cols, rows in chosen if rows.size]
    samples = np.ascontiguousarray(x.T)
    median = samples.copy()
    for w, cols, rows in chosen:  # an odd window: the median is its middle order statistic
        median[cols, rows] = np.partition(sliding_window_view(samples, 2 * w + 1, axis=1)[cols, rows - w], w, axis=-1)[:, w]
    out = median.copy()
    for w, cols, rows in chosen:
        out[cols, rows] = np.add.reduce(sliding_window_view(median, 2 * w + 1, axis=1)[cols, rows - w], axis=-1) / (2 * w + 1)
    return np.ascontiguousarray(out.T)


def normal_kde(samples: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The Gaussian kernel density of ``samples`` at ``at``, with MATLAB ``ksdensity``'s default
    bandwidth (normal reference, the spread from the median absolute deviation): how plausible a
    distance is among the distances the take shows. NaN where ``at`` is.

    Examples
    --------
    >>> d = np.array([99.0, 100.0, 100.0, 101.0, 100.5, 99.5])
    >>> w = normal_kde(d, np.array([100.0, 110.0, np.nan]))
    >>> bool(w[0] > 100 * w[1]), bool(np.isnan(w[2]))
    (True, True)
    """
    at = np.asarray(at, np.float64)
    if samples.size == 0:
        return np.full(at.shape, np.nan)
    sig = np.median(np.abs(samples - np.median(samples))) / 0.6745
    if sig <= 0:
        sig = float(samples.max() - samples.min())
    bw = sig * (4.0 / (3.0 * samples.size)) ** 0.2 if sig > 0 else 1.0
    flat = at.ravel()
    out = np.empty(flat.shape)
    # BLOCK values of ``at`` at a time: all of them against a long take's distances at once was
    # 1.2 GB on a 5-minute take (a long gap's frames times the take's); each row's sum is the same
    for i in range(0, flat.size, BLOCK):
        u = np.subtract.outer(flat[i:i + BLOCK], samples)  # in place from here: the same operations, one array
        u /= bw
        np.square(u, out=u)
        u *= -0.5
        np.exp(u, out=u)
        out[i:i + BLOCK] = np.add.reduce(u, axis=1)
    return (out / samples.size / (bw * np.sqrt(2 * np.pi))).reshape(at.shape)


def space_constrain(points: np.ndarray, refs: np.ndarray, bounds: list[np.ndarray]) -> np.ndarray:
    """(frames, 3) ``points`` moved, up to five rounds, onto the shell [low, high] of distance
    from each of three references (``refs``: (frames, 3, 3); ``bounds``: three (low, high)),
    the third first and the first last: the soft skeleton constraint of Tits et al. (2018).

    Examples
    --------
    >>> refs = np.array([[[0.0, 0, 0], [100.0, 0, 0], [0.0, 100, 0]]])
    >>> bounds = [np.array([0.0, 50.0]), np.array([0.0, 1e9]), np.array([0.0, 1e9])]
    >>> space_constrain(np.array([[80.0, 0, 0]]), refs, bounds).tolist()  # pulled within 50 of the first
    [[50.0, 0.0, 0.0]]
    """
    out = np.array(points, np.float64)
    for _ in range(SPACE_ROUNDS):
        dist = np.stack([np.linalg.norm(out - refs[:, r], axis=1) for r in range(3)], axis=1)
        inside = np.ones(len(out), bool)
        for r in range(3):
            inside &= (dist[:, r] >= bounds[r][0]) & (dist[:, r] <= bounds[r][1])
        inside |= ~np.isfinite(dist).all(axis=1)
        if inside.all():
            break
        move = ~inside
        for r in (2, 1, 0):
            d = np.linalg.norm(out - refs[:, r], axis=1)
            target = np.clip(d, bounds[r][0], bounds[r][1])
            shift = move & (d != target) & (d > 0)
            scale = np.where(shift, target / np.where(d > 0, d, 1.0), 1.0)
            out = np.where(shift[:, None], refs[:, r] + (out - refs[:, r]) * scale[:, None], out)
    return out
