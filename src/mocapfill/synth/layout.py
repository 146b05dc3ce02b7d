"""A marker layout fitted from a take that exists both as markers and as skeleton.

Each marker rides on one segment at a fixed offset in that segment's frame. With the
skeleton's world mapped onto the markers' world by one similarity transform
``x = s·W·p + t`` (CMU skeletons are Y-up, its C3D files Z-up; the scale s also measures the
skeleton file's length unit), the least-squares offset of a marker on a segment is the mean
of its positions in that segment's frame; each marker takes the segment that explains it
best, and W, s, t are re-solved from all markers (Umeyama) until nothing changes. Because a
poor start can settle in the wrong well, the fit starts from all 24 axis-aligned rotations
and keeps the best; and because the skeleton file may hold an extra frame (the cgspeed
releases' T-pose), small frame offsets between the two files are tried too.
"""

from __future__ import annotations

import itertools
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..motion import Motion
from .pose import SkeletonPose, asf_names


@dataclass(frozen=True)
class MarkerLayout:
    """Where each marker rides on a skeleton, fitted by :func:`fit_layout`; :func:`render` puts it on a pose.

    Examples
    --------
    >>> import numpy as np
    >>> layout = MarkerLayout(("LHIP", "CHST"), ("Hips", "Chest"), np.array([[50.0, 0, 0], [0, 50, 0]]),
    ...                       {"Hips": 100.0, "Chest": 100.0}, 200.0, np.eye(3), 1.0, np.zeros(3), {},
    ...                       "bvh:Hips,Chest", 0)
    >>> MarkerLayout.from_dict(layout.to_dict()).segments
    ('Hips', 'Chest')
    >>> MarkerLayout.from_dict({"format": "something else"})
    Traceback (most recent call last):
    ...
    ValueError: not a mocapfill marker layout
    """
    labels: tuple[str, ...]
    segments: tuple[str, ...]  # the segment each marker rides on
    offsets: np.ndarray  # (markers, 3), mm, in the segment's frame
    segment_lengths: dict[str, float]  # mm, of the fitted skeleton: offsets scale with them
    body_scale: float  # mm, sum of the fitted skeleton's bone lengths
    rotation: np.ndarray  # (3, 3) W: skeleton world -> marker world
    scale: float  # s
    translation: np.ndarray  # (3,) t, mm
    residual_mm: dict[str, float]  # per marker, RMS distance over the fitted frames
    family: str
    frame_offset: int  # marker frame f pairs with skeleton frame f + frame_offset
    source: str = ""

    def to_dict(self) -> dict:
        return {"format": "mocapfill-marker-layout", "version": 1, "labels": list(self.labels),
                "segments": list(self.segments), "offsets_mm": self.offsets.round(4).tolist(),
                "segment_lengths_mm": self.segment_lengths, "body_scale_mm": self.body_scale,
                "rotation": self.rotation.tolist(), "scale": self.scale, "translation_mm": self.translation.tolist(),
                "residual_mm": self.residual_mm, "family": self.family, "frame_offset": self.frame_offset,
                "source": self.source}

    @classmethod
    def from_dict(cls, d: dict) -> "MarkerLayout":
        if d.get("format") != "mocapfill-marker-layout":
            raise ValueError("not a mocapfill marker layout")
        return cls(tuple(d["labels"]), tuple(d["segments"]), np.array(d["offsets_mm"], dtype=float),
                   {k: float(v) for k, v in d["segment_lengths_mm"].items()}, float(d["body_scale_mm"]),
                   np.array(d["rotation"], dtype=float), float(d["scale"]), np.array(d["translation_mm"], dtype=float),
                   {k: float(v) for k, v in d["residual_mm"].items()}, d["family"], int(d["frame_offset"]),
                   d.get("source", ""))


def save_layout(layout: MarkerLayout, path: str | os.PathLike[str]) -> None:
    """Write ``layout`` to ``path`` as JSON (what :func:`load_layout` reads).

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "layout.json")
    >>> from mocapfill.shipped import layout, shipped
    >>> save_layout(load_layout(shipped(layout("cmu41-asf"))), path)
    >>> load_layout(path).labels == load_layout(shipped(layout("cmu41-asf"))).labels
    True
    """
    Path(path).write_text(json.dumps(layout.to_dict(), indent=1) + "\n")


def load_layout(path: str | os.PathLike[str]) -> MarkerLayout:
    """The marker layout in the JSON file ``path``; a file that is not one is a ValueError naming it.

    Examples
    --------
    >>> import os, tempfile
    >>> from mocapfill.shipped import layout, shipped
    >>> load_layout(shipped(layout("cmu41-daz"))).labels[:3]
    ('LBWT', 'RBWT', 'LFWT')
    >>> bad = os.path.join(tempfile.mkdtemp(), "bad.json")
    >>> _ = open(bad, "w").write("{}")
    >>> load_layout(bad)
    Traceback (most recent call last):
    ...
    ValueError: ...bad.json: not a readable marker layout (not a mocapfill marker layout)
    """
    try:
        return MarkerLayout.from_dict(json.loads(Path(path).read_text()))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a readable marker layout ({exc})") from None


def _axis_rotations() -> list[np.ndarray]:
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3))
            for i, (j, s) in enumerate(zip(perm, signs)):
                m[i, j] = s
            if np.linalg.det(m) > 0:
                out.append(m)
    return out


def umeyama(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """R, s, t minimising |s R src + t - dst|² over points (n, 3).

    Examples
    --------
    >>> import numpy as np
    >>> src = np.random.default_rng(0).normal(size=(6, 3))
    >>> rot, scale, t = umeyama(src, 2.0 * src + [1.0, 0.0, 0.0])
    >>> bool(np.allclose(rot, np.eye(3))), round(scale, 6), (np.round(t, 6) + 0.0).tolist()
    (True, 2.0, [1.0, 0.0, 0.0])
    """
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - mu_s, dst - mu_d
    u, sig, vt = np.linalg.svd(b.T @ a / len(src))
    d = np.ones(3)
    d[2] = np.sign(np.linalg.det(u @ vt)) or 1.0
    rot = u @ np.diag(d) @ vt
    var = (a**2).sum() / len(src)
    scale = float((sig * d).sum() / var) if var > 0 else 1.0
    return rot, scale, mu_d - scale * rot @ mu_s


def _local(markers_sk: np.ndarray, pose: SkeletonPose) -> np.ndarray:
    """Markers (F, M, 3) already in skeleton world -> their coordinates in every segment's
    frame (F, M, S, 3)."""
    rel = markers_sk[:, :, None, :] - pose.origins[:, None, :, :]
    return np.einsum("fsji,fmsj->fmsi", pose.rotations, rel)


def _assign(markers_sk: np.ndarray, pose: SkeletonPose) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best segment per marker, its offset and the RMS residual (mm, skeleton units).

    Candidates are the body's main bones (those with a CMU ASF counterpart): fingers, eyes
    and other small end bones of a BVH release are left out, since a marker that seems to
    ride on a finger joint is an artefact of that joint not moving, not anatomy."""
    loc = _local(markers_sk, pose)
    offsets = np.nanmean(loc, axis=0)  # (M, S, 3)
    spread = np.sqrt(np.nanmean(((loc - offsets[None]) ** 2).sum(axis=-1), axis=0))  # (M, S)
    main = set(asf_names(pose.names))
    spread[:, [i for i, n in enumerate(pose.names) if n not in main]] = np.inf
    best = np.nanargmin(spread, axis=1)
    m = np.arange(len(best))
    return best, offsets[m, best], spread[m, best]


def _predict(pose: SkeletonPose, seg: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    return pose.origins[:, seg] + np.einsum("fmij,mj->fmi", pose.rotations[:, seg], offsets)


def _fit_once(x: np.ndarray, pose: SkeletonPose, rot0: np.ndarray, iterations: int = 8):
    ok = np.isfinite(x).all(axis=2)
    root = pose.origins[:, 0]
    centroid = np.nanmean(x, axis=1)
    # start: rot0 and the translation/scale that put the root on the markers' centroid
    scale = 1.0
    t = np.nanmean(centroid - (rot0 @ root.T).T, axis=0)
    rot = rot0
    for _ in range(iterations):
        x_sk = np.einsum("ij,fmj->fmi", rot.T, (x - t) / scale)
        seg, off, _ = _assign(x_sk, pose)
        pred = _predict(pose, seg, off)
        rot, scale, t = umeyama(pred[ok], x[ok])
    x_sk = np.einsum("ij,fmj->fmi", rot.T, (x - t) / scale)
    seg, off, _ = _assign(x_sk, pose)
    pred = scale * np.einsum("ij,fmj->fmi", rot, _predict(pose, seg, off)) + t
    err = np.linalg.norm(pred - x, axis=2)
    per_marker = np.sqrt(np.nanmean(np.where(ok, err, np.nan) ** 2, axis=0))
    return float(np.sqrt(np.nanmean(per_marker**2))), seg, off, rot, scale, t, per_marker


def fit_layout(markers: Motion, pose: SkeletonPose, frames: slice | None = None,
               max_frame_offset: int = 2) -> MarkerLayout:
    """Fit on ``markers`` (its labelled marker points, complete or with gaps) and ``pose``.

    Examples
    --------
    >>> import numpy as np
    >>> pose = SkeletonPose(("Hips", "Chest"), np.tile(np.eye(3), (20, 2, 1, 1)), np.zeros((20, 2, 3)),
    ...                     np.eye(3)[[1, 1]], np.array([100.0, 100.0]), 100.0, "bvh:Hips,Chest")
    >>> rng = np.random.default_rng(0)
    >>> markers = Motion(rng.normal(size=(20, 3, 3)) + [[0, 0, 0], [100, 0, 0], [0, 100, 0]], ("A", "B", "C"), 100.0)
    >>> layout = fit_layout(markers, pose, max_frame_offset=0)
    >>> layout.labels, set(layout.segments) <= {"Hips", "Chest"}, sorted(layout.residual_mm)
    (('A', 'B', 'C'), True, ['A', 'B', 'C'])
    >>> fit_layout(Motion(np.zeros((20, 1, 3)), ("*1",), 100.0), pose)
    Traceback (most recent call last):
    ...
    ValueError: the take has no labelled markers
    """
    cols = [i for i in range(markers.n_points) if markers.kinds[i] == "marker"]
    if not cols:
        raise ValueError("the take has no labelled markers")
    x_all = markers.in_units("mm").positions[:, cols]

    def paired(offset: int):
        lo, hi = max(0, -offset), min(len(x_all), pose.n_frames - offset)
        if hi - lo < 0.8 * min(len(x_all), pose.n_frames):
            return None
        idx = np.arange(lo, hi)
        if frames is not None:
            idx = idx[frames]
        p = SkeletonPose(pose.names, pose.rotations[idx + offset], pose.origins[idx + offset], pose.rest_directions,
                         pose.lengths, pose.rate, pose.family, pose.source)
        return x_all[idx], p

    offsets = [o for o in range(-max_frame_offset, max_frame_offset + 1) if paired(o) is not None]
    if not offsets:
        raise ValueError("the skeleton and the marker take do not overlap in time")
    # 1: the world rotation, from every axis-aligned start, on every 4th frame
    x, p = paired(min(offsets, key=abs))
    sub = slice(None, None, 4)
    p_sub = SkeletonPose(p.names, p.rotations[sub], p.origins[sub], p.rest_directions, p.lengths, p.rate, p.family)
    rot0 = min(_axis_rotations(), key=lambda r: _fit_once(x[sub], p_sub, r, iterations=4)[0])
    # 2: the frame offset, from that start, on all frames
    best = None
    for offset in offsets:
        x, p = paired(offset)
        fit = _fit_once(x, p, rot0)
        if best is None or fit[0] < best[0][0]:
            best = (fit, offset)
    (_, seg, off, rot, scale, t, per_marker), offset = best
    names = [markers.names[i] for i in cols]
    return MarkerLayout(
        labels=tuple(names), segments=tuple(pose.names[s] for s in seg), offsets=off,
        segment_lengths={n: float(v) for n, v in zip(pose.names, pose.lengths)}, body_scale=pose.body_scale(),
        rotation=rot, scale=scale, translation=t,
        residual_mm={n: float(r) for n, r in zip(names, per_marker)}, family=pose.family, frame_offset=offset,
        source=pose.source)
