"""Preprocessing as in Section 5.1 of the paper, and its inverse.

1. Hips-centred coordinates: subtract the hip centre, the mean of the pelvis markers LFWT,
   RFWT, LBWT, RBWT (the root joint for skeletal data), from every marker.
2. Subtract the training set's mean pose.
3. Divide by the training set's maximal absolute value, so inputs lie in [-1, 1].
4. Missing samples are set to zero after normalisation.

Frames whose pelvis markers are missing still need a hip centre. The centre is the mean of
the four pelvis markers after those four have been filled with the classical ``kalman``
fill (which models them from the markers of the trunk and thighs); where even that leaves a pelvis marker
missing, the centre comes from the others, and failing all, from the nearest frame that
has one. The network never sees the centre, only positions relative to it, so an error in
it moves the whole reconstructed frame, not its shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..motion import Motion

PELVIS = ("LFWT", "RFWT", "LBWT", "RBWT")
# Markers that move with the pelvis, which the kalman fill of the pelvis learns from (a
# model of the whole body would cost far more and tell little more about the pelvis).
PELVIS_PREDICTORS = ("T10", "RBAC", "STRN", "LTHI", "RTHI", "LKNE", "RKNE", "C7", "CLAV")
ROOT_JOINTS = ("root", "hip", "hips", "Hips")


def hip_centre(motion: Motion) -> np.ndarray:
    """(frames, 3) hip centre in mm, defined for every frame that any point is observed."""
    names = [n.upper() for n in motion.names]
    pelvis = [names.index(p) for p in PELVIS if p in names]
    scale = motion.scale_to_mm()
    if not pelvis:
        roots = [names.index(r.upper()) for r in ROOT_JOINTS if r.upper() in names]
        if not roots:
            raise ValueError("no pelvis markers (LFWT, RFWT, LBWT, RBWT) or root joint to centre on")
        centre = motion.positions[:, roots[0]] * scale
    else:
        pos = motion.positions[:, pelvis] * scale
        if np.isnan(pos).any() and (~np.isnan(pos).any(axis=2)).any():
            from ..fill import get_method

            helpers = [names.index(p) for p in PELVIS_PREDICTORS if p in names]
            local = motion.select(pelvis + helpers)
            filled = get_method("kalman").fit_transform(local).motion
            pos = np.where(np.isnan(pos), filled.positions[:, :len(pelvis)] * scale, pos)
        with np.errstate(invalid="ignore"):
            centre = np.nanmean(pos, axis=1) if np.isfinite(pos).any() else np.full((motion.n_frames, 3), np.nan)
    ok = np.isfinite(centre).all(axis=1)
    if ok.any() and not ok.all():
        idx = np.flatnonzero(ok)
        nearest = idx[np.clip(np.searchsorted(idx, np.arange(len(ok))), 0, len(idx) - 1)]
        prev = idx[np.clip(np.searchsorted(idx, np.arange(len(ok))) - 1, 0, len(idx) - 1)]
        use = np.where(np.abs(prev - np.arange(len(ok))) < np.abs(nearest - np.arange(len(ok))), prev, nearest)
        centre = centre[use]
    return centre


@dataclass(frozen=True)
class Normaliser:
    """Mean pose and scale learned from training takes, in hips-centred mm."""

    mean_pose: np.ndarray  # (points * 3,)
    scale: float
    std: float  # σ(X) of the normalised training data, for the denoising noise

    @classmethod
    def fit(cls, centred: list[np.ndarray]) -> "Normaliser":
        flat = np.concatenate([c.reshape(c.shape[0], -1) for c in centred])
        mean = np.nanmean(flat, axis=0)
        dev = flat - mean
        scale = float(np.nanmax(np.abs(dev)))
        if not np.isfinite(scale) or scale <= 0:
            raise ValueError("training data has no variation")
        return cls(mean, scale, float(np.nanstd(dev / scale)))

    def encode(self, centred: np.ndarray) -> np.ndarray:
        """(frames, points, 3) hips-centred mm with NaN -> (frames, points*3) float32, 0 where missing."""
        x = (centred.reshape(centred.shape[0], -1) - self.mean_pose) / self.scale
        return np.nan_to_num(x, nan=0.0).astype(np.float32)

    def decode(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, dtype=np.float64) * self.scale + self.mean_pose).reshape(x.shape[0], -1, 3)

    def to_dict(self) -> dict:
        return {"mean_pose": self.mean_pose.tolist(), "scale": self.scale, "std": self.std}

    @classmethod
    def from_dict(cls, d: dict) -> "Normaliser":
        return cls(np.asarray(d["mean_pose"], dtype=np.float64), float(d["scale"]), float(d["std"]))


def centred_positions(motion: Motion, indices: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(hips-centred mm positions of ``indices``, hip centre) of a take."""
    centre = hip_centre(motion)
    pos = motion.positions[:, indices] * motion.scale_to_mm() - centre[:, None]
    return pos, centre
