"""Preprocessing as in Section 5.1 of the paper, and its inverse.

1. Hips-centred coordinates: subtract the hip centre, the mean of the pelvis markers LFWT,
   RFWT, LBWT, RBWT (the root joint for skeletal data), from every marker.
2. Subtract the training set's mean pose.
3. Divide by the training set's maximal absolute value, so inputs lie in [-1, 1].
4. Missing samples are set to zero after normalisation.

Frames whose pelvis markers are missing still need a hip centre (:func:`hip_centre`): with
three of the four seen, the pelvis is carried as a rigid body from the nearest frames where
all four were seen; with fewer, each seen pelvis marker (or, with none, each seen marker of
the trunk and thighs) gives the centre through its offset from it, interpolated between the
nearest frames where the centre is known; with none of those, the centre is interpolated.
The network never sees the centre, only positions relative to it, so an error in it moves
the whole reconstructed frame, not its shape; the fill joined to the observed samples at
a gap's ends takes most of such an error out again.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from ..errors import TakeError
from ..fills.kalman import KalmanFill
from ..gaps import runs
from ..geometry import best_fit_transform
from ..motion import Motion

PELVIS = ("LFWT", "RFWT", "LBWT", "RBWT")
# Markers that move with the pelvis, which the kalman fill of the pelvis learns from (a
# model of the whole body would cost far more and tell little more about the pelvis).
PELVIS_PREDICTORS = ("T10", "RBAC", "STRN", "LTHI", "RTHI", "LKNE", "RKNE", "C7", "CLAV")
KALMAN_RUN_S = 0.5  # runs without a pelvis marker at least this long get the kalman fill's centre
KALMAN_MARGIN_S = 2.0  # seconds of the take either side of such a run that the fill learns from
ROOT_JOINTS = ("root", "hip", "hips", "Hips")


def hip_centre(motion: Motion) -> np.ndarray:
    """(frames, 3) hip centre in mm, defined for every frame that any point is observed.

    Linear in the take's length and free of a model fit (a Kalman fill of the pelvis did the
    same job at ten times the cost of the network pass); ``docs/bench.md`` has both.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> centre = hip_centre(take)
    >>> centre.shape, bool(np.allclose(centre, take.positions[:, :4].mean(axis=1)))  # LFWT RFWT LBWT RBWT
    ((60, 3), True)
    >>> hip_centre(take.select([10]))
    Traceback (most recent call last):
    ...
    mocapfill.errors.TakeError: no pelvis markers (LFWT, RFWT, LBWT, RBWT) or root joint to centre on
    """
    names = [n.upper() for n in motion.names]
    pelvis = [names.index(p) for p in PELVIS if p in names]
    scale = motion.scale_to_mm()
    if not pelvis:
        roots = [names.index(r.upper()) for r in ROOT_JOINTS if r.upper() in names]
        if not roots:
            raise TakeError("no pelvis markers (LFWT, RFWT, LBWT, RBWT) or root joint to centre on")
        return fill_by_nearest(motion.positions[:, roots[0]] * scale)
    pos = motion.positions[:, pelvis] * scale
    seen = np.isfinite(pos).all(axis=2)
    centre = np.full((motion.n_frames, 3), np.nan)
    full = seen.all(axis=1)
    if not full.any():
        with np.errstate(invalid="ignore"):
            centre = np.nanmean(np.where(seen[..., None], pos, np.nan), axis=1)
        return fill_by_nearest(centre)
    centre[full] = pos[full].mean(axis=1)
    if len(pelvis) == 4:
        _rigid_pelvis(pos, seen, centre)
    helpers = [names.index(p) for p in PELVIS_PREDICTORS if p in names]
    _kalman_pelvis(motion, pelvis, helpers, centre)
    _from_offsets(pos, centre)
    _from_offsets(motion.positions[:, helpers] * scale, centre)
    return fill_by_nearest(_interpolate_rows(centre))


def _kalman_pelvis(motion: Motion, pelvis: list[int], helpers: list[int], centre: np.ndarray) -> None:
    """Centre of runs of at least ``KALMAN_RUN_S`` with no pelvis marker seen, from the
    pelvis filled by the ``kalman`` fill of the pelvis and the markers that move with it, in
    a window of ``KALMAN_MARGIN_S`` around each run: over a long run the offsets of the
    trunk and thighs drift as the body bends, which the fill's model of the pose follows
    (validation takes: centre error 7 mm against 21 mm for 5 s gaps on 30 markers)."""
    unknown = ~np.isfinite(centre).all(axis=1)
    min_run = max(1, int(round(KALMAN_RUN_S * motion.rate)))
    margin = int(round(KALMAN_MARGIN_S * motion.rate))
    windows: list[list[int]] = []
    for a, b in runs(unknown):
        if b - a < min_run:
            continue
        lo, hi = max(0, a - margin), min(motion.n_frames, b + margin)
        if windows and lo <= windows[-1][1]:
            windows[-1][1] = hi
        else:
            windows.append([lo, hi])
    scale = motion.scale_to_mm()
    for lo, hi in windows:
        local = motion.select(pelvis + helpers).frames(lo, hi)
        filled = KalmanFill(edges="fill").fit_transform(local).motion.positions[:, :len(pelvis)] * scale
        with np.errstate(invalid="ignore"):
            est = np.nanmean(filled, axis=1) if np.isfinite(filled).any() else None
        if est is None:
            continue
        part = centre[lo:hi]
        take = unknown[lo:hi] & np.isfinite(est).all(axis=1)
        part[take] = est[take]


def _bounds(known: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest known frame before and after each of ``frames`` (-1 where there is none)."""
    idx = np.flatnonzero(known)
    k = np.searchsorted(idx, frames)
    lo = np.where(k > 0, idx[np.clip(k - 1, 0, len(idx) - 1)], -1)
    hi = np.where(k < len(idx), idx[np.clip(k, 0, len(idx) - 1)], -1)
    return lo, hi


def _blend(lo: np.ndarray, hi: np.ndarray, frames: np.ndarray, at_lo: np.ndarray, at_hi: np.ndarray) -> np.ndarray:
    """Linear interpolation in time between values at the bounds; one side where the other is missing."""
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where((lo >= 0) & (hi >= 0), (frames - lo) / np.maximum(hi - lo, 1), np.where(lo >= 0, 0.0, 1.0))
    w = w.reshape(w.shape + (1,) * (at_lo.ndim - 1))
    return np.where(w == 0, at_lo, np.where(w == 1, at_hi, (1 - w) * at_lo + w * at_hi))


def _rigid_pelvis(pos: np.ndarray, seen: np.ndarray, centre: np.ndarray) -> None:
    """Centre of frames with three pelvis markers seen, from the pelvis as a rigid body."""
    full = seen.all(axis=1)
    for j in range(4):
        frames = np.flatnonzero(~seen[:, j] & (seen.sum(axis=1) == 3))
        if not frames.size:
            continue
        others = [k for k in range(4) if k != j]
        lo, hi = _bounds(full, frames)
        carried = []
        for ref in (lo, hi):
            r = np.where(ref >= 0, ref, np.where(lo >= 0, lo, hi))
            rot, shift = best_fit_transform(pos[r][:, others], pos[frames][:, others])
            carried.append(np.einsum("fij,fj->fi", rot, centre[r]) + shift)
        centre[frames] = _blend(lo, hi, frames, *carried)


def _from_offsets(anchors: np.ndarray, centre: np.ndarray) -> None:
    """Centre of frames still without one, from the anchor markers seen there and at both
    bounding frames with a centre, each minus its offset from the centre interpolated
    between those frames."""
    known = np.isfinite(centre).all(axis=1)
    frames = np.flatnonzero(~known)
    if not frames.size or not anchors.shape[1]:
        return
    lo, hi = _bounds(known, frames)
    seen = np.isfinite(anchors).all(axis=2)
    lo_r, hi_r = np.where(lo >= 0, lo, hi), np.where(hi >= 0, hi, lo)
    usable = seen[frames] & seen[lo_r] & seen[hi_r]
    offsets = _blend(lo, hi, frames, anchors[lo_r] - centre[lo_r][:, None], anchors[hi_r] - centre[hi_r][:, None])
    est = np.where(usable[..., None], anchors[frames] - offsets, 0.0)
    count = usable.sum(axis=1)
    ok = count > 0
    centre[frames[ok]] = est[ok].sum(axis=1) / count[ok, None]


def _interpolate_rows(values: np.ndarray) -> np.ndarray:
    """(frames, 3) with NaN rows: linear interpolation between the finite rows (edges left NaN)."""
    ok = np.isfinite(values).all(axis=1)
    if ok.all() or not ok.any():
        return values
    t = np.arange(len(values))
    out = values.copy()
    inside = ~ok & (t > t[ok][0]) & (t < t[ok][-1])
    for k in range(values.shape[1]):
        out[inside, k] = np.interp(t[inside], t[ok], values[ok, k])
    return out


def fill_by_nearest(centre: np.ndarray) -> np.ndarray:
    """Rows still NaN take the nearest finite row (the take's edges).

    Examples
    --------
    >>> fill_by_nearest(np.array([[np.nan], [1.0], [np.nan], [np.nan], [4.0], [np.nan]])).ravel().tolist()
    [1.0, 1.0, 1.0, 4.0, 4.0, 4.0]
    """
    ok = np.isfinite(centre).all(axis=1)
    if not ok.any() or ok.all():
        return centre
    idx = np.flatnonzero(ok)
    t = np.arange(len(ok))
    k = np.clip(np.searchsorted(idx, t), 0, len(idx) - 1)
    prev = idx[np.clip(np.searchsorted(idx, t) - 1, 0, len(idx) - 1)]
    use = np.where(np.abs(prev - t) < np.abs(idx[k] - t), prev, idx[k])
    return centre[use]


@dataclass(frozen=True)
class Normaliser:
    """Mean pose and scale learned from training takes, in hips-centred mm.

    Examples
    --------
    >>> import numpy as np
    >>> centred = np.array([[[0.0, 0, 0]], [[10.0, 0, 0]], [[np.nan] * 3]])
    >>> norm = Normaliser.fit([centred])
    >>> norm.mean_pose.tolist(), norm.scale
    ([5.0, 0.0, 0.0], 5.0)
    >>> x = norm.encode(centred)
    >>> x.tolist(), norm.decode(x[:2])[:, 0, 0].tolist()
    ([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [0.0, 10.0])
    """

    mean_pose: np.ndarray  # (points * 3,)
    scale: float
    std: float  # σ(X) of the normalised training data, for the denoising noise

    @classmethod
    def fit(cls, centred: Iterable[np.ndarray]) -> "Normaliser":
        """From hips-centred takes (frames, points, 3), NaN where missing: one pass, none kept."""
        sums = NormaliserSums()
        for c in centred:
            sums.add(c)
        return sums.normaliser()

    def encode(self, centred: np.ndarray) -> np.ndarray:
        """(frames, points, 3) hips-centred mm with NaN -> (frames, points*3) float32, 0 where missing."""
        x = np.subtract(centred.reshape(centred.shape[0], -1), self.mean_pose, dtype=np.float32)
        x *= np.float32(1.0 / self.scale)
        x[~np.isfinite(x)] = 0.0
        return x

    def decode(self, x: np.ndarray) -> np.ndarray:
        out = np.multiply(x, self.scale, dtype=np.float64)
        out += self.mean_pose
        return out.reshape(x.shape[0], -1, 3)

    def to_dict(self) -> dict:
        return {"mean_pose": self.mean_pose.tolist(), "scale": self.scale, "std": self.std}

    @classmethod
    def from_dict(cls, d: dict) -> "Normaliser":
        return cls(np.asarray(d["mean_pose"], dtype=np.float64), float(d["scale"]), float(d["std"]))


class NormaliserSums:
    """The normaliser's statistics as running sums over takes, so that a streamed corpus needs
    no take kept (``nn.corpus``): per coordinate the count, sum, sum of squares, least and
    greatest value, in hips-centred mm. The scale is the largest deviation from the mean pose.

    Examples
    --------
    >>> import numpy as np
    >>> sums = NormaliserSums()
    >>> sums.add(np.array([[[0.0, 0, 0]]])); sums.add(np.array([[[10.0, 0, 0]]]))  # two takes, none kept
    >>> norm = sums.normaliser()
    >>> norm.mean_pose.tolist(), norm.scale
    ([5.0, 0.0, 0.0], 5.0)
    >>> empty = NormaliserSums(); empty.add(np.zeros((3, 1, 3))); empty.normaliser()
    Traceback (most recent call last):
    ...
    ValueError: training data has no variation
    """

    def __init__(self) -> None:
        self.n = self.s1 = self.s2 = self.lo = self.hi = None

    def add(self, centred: np.ndarray) -> None:
        flat = centred.reshape(centred.shape[0], -1).astype(np.float64)
        seen = np.isfinite(flat)
        zeroed = np.where(seen, flat, 0.0)
        parts = (seen.sum(axis=0), zeroed.sum(axis=0), (zeroed**2).sum(axis=0),
                 np.where(seen, flat, np.inf).min(axis=0), np.where(seen, flat, -np.inf).max(axis=0))
        if self.n is None:
            self.n, self.s1, self.s2, self.lo, self.hi = parts
        else:
            self.n, self.s1, self.s2 = self.n + parts[0], self.s1 + parts[1], self.s2 + parts[2]
            self.lo, self.hi = np.minimum(self.lo, parts[3]), np.maximum(self.hi, parts[4])

    def normaliser(self) -> Normaliser:
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(self.n > 0, self.s1 / self.n, np.nan)
            dev = np.where(self.n > 0, np.maximum(self.hi - mean, mean - self.lo), np.nan)
        scale = float(np.nanmax(dev)) if np.isfinite(dev).any() else np.nan
        if not np.isfinite(scale) or scale <= 0:
            raise ValueError("training data has no variation")
        ok = self.n > 0
        centred_sq = (self.s2[ok] - self.n[ok] * mean[ok] ** 2).sum()  # Σ (x - mean)² over every sample
        return Normaliser(mean, scale, float(np.sqrt(max(centred_sq, 0.0) / self.n[ok].sum()) / scale))


def centred_positions(motion: Motion, indices: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(hips-centred mm positions of ``indices``, hip centre) of a take.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos, centre = centred_positions(take, [0, 1, 2, 3])
    >>> pos.shape, centre.shape, bool(np.allclose(pos.mean(axis=1), 0.0))
    ((60, 4, 3), (60, 3), True)
    """
    centre = hip_centre(motion)
    pos = motion.positions[:, indices] * motion.scale_to_mm() - centre[:, None]
    return pos, centre
