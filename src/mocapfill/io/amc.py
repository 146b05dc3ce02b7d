"""Acclaim AMC (motion), read as one 3D point per joint with its ASF skeleton (:mod:`.asf`).

Points: ``root`` and, for every bone, the bone's distal end (``lfemur`` is the knee), which
is where the next bone starts. Conventions, as in the CMU database and its viewer:
each bone's local frame C comes from its ``axis`` angles applied in the given order about
fixed axes; per frame, a bone's rotation is C · Rz·Ry·Rx(dof angles) · C⁻¹, composed
down the hierarchy; bone vectors are ``direction · length``. Lengths and the root
translation are in ASF units; ``:units length L`` means one ASF unit is 1/L inches (CMU:
L = 0.45), so points are returned in millimetres.

It stands alone because the motion is a file of its own, per frame values of the skeleton's
channels: read, checked against the skeleton and turned into joint positions here.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..motion import Motion
from ..skeleton import euler_matrix
from .asf import Skeleton, read_asf
from .errors import MotionFileError
from .text import read_text_lines

CMU_RATE = 120.0


def _acclaim_matrix(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """Rotation about fixed axes, the first of ``order`` applied first."""
    return euler_matrix(angles_deg[..., ::-1], order[::-1])


def read_amc_frames(path: Path, skeleton: Skeleton) -> dict[str, np.ndarray]:
    """An AMC file's values per bone (frames, that bone's channels), checked against the skeleton.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "01.asf").write_text('''
    ... :bonedata
    ...   begin
    ...     name lfemur
    ...     direction 0 -1 0
    ...     length 9
    ...     axis 0 0 0 XYZ
    ...     dof rx
    ...   end
    ... :hierarchy
    ...   begin
    ...     root lfemur
    ...   end
    ... ''')
    >>> _ = (folder / "01_01.amc").write_text('''
    ... :DEGREES
    ... 1
    ... root 0 0 0 0 0 0
    ... lfemur 0
    ... 2
    ... root 1 0 0 0 0 0
    ... lfemur 90
    ... ''')
    >>> data = read_amc_frames(folder / "01_01.amc", read_asf(folder / "01.asf"))
    >>> data["root"].shape, data["lfemur"].ravel().tolist()
    ((2, 6), [0.0, 90.0])
    """
    lines = read_text_lines(path)
    frames: list[dict[str, list[float]]] = []
    current: dict[str, list[float]] | None = None
    for raw in lines:
        line = raw.strip()
        if not line or line.startswith("#") or line.startswith(":"):
            continue
        words = line.split()
        if len(words) == 1 and words[0].isdigit():
            current = {}
            frames.append(current)
            continue
        if current is None:
            raise MotionFileError(path, "not an AMC file (data before the first frame number)")
        name = words[0]
        if name != "root" and name not in skeleton.bones:
            raise MotionFileError(path, f"AMC frame {len(frames)} names bone {name!r}, which the ASF skeleton lacks")
        if name in current:
            raise MotionFileError(path, f"AMC frame {len(frames)} gives bone {name!r} twice")
        try:
            vals = [float(x) for x in words[1:]]
        except ValueError:
            vals = [float("nan")]
        if not np.isfinite(vals).all():
            raise MotionFileError(path, f"AMC frame {len(frames)}: {name!r} holds a value that is not a finite number")
        current[name] = vals
    if not frames:
        raise MotionFileError(path, "AMC file holds no frames")
    out: dict[str, np.ndarray] = {}
    names = ["root"] + skeleton.order
    for name in names:
        want = len(skeleton.root_order) if name == "root" else len(skeleton.bones[name].dof)
        if want == 0:
            continue
        arr = np.full((len(frames), want), np.nan)
        for f, fr in enumerate(frames):
            vals = fr.get(name)
            if vals is None:
                if f == len(frames) - 1:
                    raise MotionFileError(path, f"truncated AMC: last frame lacks {name!r}")
                raise MotionFileError(path, f"AMC frame {f + 1} lacks bone {name!r}")
            if len(vals) != want:
                raise MotionFileError(path, f"AMC frame {f + 1}: {name!r} has {len(vals)} values, ASF says {want}")
            arr[f] = vals
        out[name] = arr
    return out


def find_asf(amc: Path) -> Path | None:
    """The skeleton for an AMC file: ``<subject>.asf`` for ``<subject>_<trial>.amc``, or the
    only ASF in the folder.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "02.asf").write_text("")
    >>> find_asf(folder / "02_01.amc").name
    '02.asf'
    >>> _ = (folder / "03.asf").write_text("")
    >>> find_asf(folder / "walk.amc") is None  # two skeletons, neither named for the take
    True
    """
    folder = amc.parent
    stem = amc.stem
    for cand in (stem.split("_")[0], stem.rsplit("_", 1)[0], "_".join(stem.split("_")[:2])):
        p = folder / f"{cand}.asf"
        if p.exists():
            return p
    asfs = sorted(folder.glob("*.asf"))
    return asfs[0] if len(asfs) == 1 else None


def amc_transforms(skel: Skeleton, data: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Per bone, the global rotation (frames, 3, 3) and the distal end (frames, 3) in mm;
    ``root`` gives the root's rotation and position. A bone starts at its parent's end.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "01.asf").write_text('''
    ... :units
    ...   length 0.45
    ... :bonedata
    ...   begin
    ...     name lfemur
    ...     direction 0 -1 0
    ...     length 9
    ...     axis 0 0 0 XYZ
    ...     dof rx
    ...   end
    ... :hierarchy
    ...   begin
    ...     root lfemur
    ...   end
    ... ''')
    >>> skel = read_asf(folder / "01.asf")
    >>> data = {"root": np.zeros((2, 6)), "lfemur": np.array([[0.0], [90.0]])}
    >>> rot, pos = amc_transforms(skel, data)
    >>> (np.round(pos["lfemur"]) + 0.0).tolist()  # 9 units of 1/0.45 inch below the root, then swung
    [[0.0, -508.0, 0.0], [0.0, 0.0, -508.0]]
    >>> rot["lfemur"].shape
    (2, 3, 3)
    """
    to_mm = 25.4 / skel.length_unit
    n_frames = next(iter(data.values())).shape[0]
    deg = skel.angle_unit.startswith("deg")

    def angles(v: np.ndarray) -> np.ndarray:
        return v if deg else np.rad2deg(v)

    root_vals = data.get("root", np.zeros((n_frames, 6)))
    trans = np.zeros((n_frames, 3))
    rot = np.zeros((n_frames, 3))
    for k, ch in enumerate(skel.root_order):
        axis = "XYZ".index(ch[1])
        if ch.startswith("T"):
            trans[:, axis] = root_vals[:, k]
        else:
            rot[:, axis] = root_vals[:, k]
    root_c = _acclaim_matrix(skel.root_orientation, skel.root_axis)
    root_rot_order = "".join(ch[1] for ch in skel.root_order if ch.startswith("R")) or "XYZ"
    root_m = _acclaim_matrix(angles(np.stack([rot[:, "XYZ".index(a)] for a in root_rot_order], axis=1)), root_rot_order)
    global_rot = {"root": root_c @ root_m @ root_c.T}
    global_pos = {"root": (trans + skel.root_position) * to_mm}
    for name in skel.order:
        bone = skel.bones[name]
        c = _acclaim_matrix(bone.axis, bone.axis_order)
        dof_angles = np.zeros((n_frames, 3))
        if bone.dof:
            vals = angles(data[name])
            for k, d in enumerate(bone.dof):
                if d in ("rx", "ry", "rz"):
                    dof_angles[:, "xyz".index(d[1])] = vals[:, k]
        m = _acclaim_matrix(dof_angles, "XYZ")
        parent_rot = global_rot[bone.parent]
        global_rot[name] = parent_rot @ c @ m @ c.T
        vec = bone.direction * bone.length * to_mm
        global_pos[name] = global_pos[bone.parent] + np.einsum("fij,j->fi", global_rot[name], vec)
    return global_rot, global_pos


def read_amc(path: str | os.PathLike[str], skeleton: str | os.PathLike[str] | None = None, rate: float = CMU_RATE) -> Motion:
    """An AMC file read as one point per joint (mm), with its ASF skeleton (found beside it if not named).

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "01.asf").write_text('''
    ... :bonedata
    ...   begin
    ...     name lfemur
    ...     direction 0 -1 0
    ...     length 9
    ...     axis 0 0 0 XYZ
    ...     dof rx
    ...   end
    ... :hierarchy
    ...   begin
    ...     root lfemur
    ...   end
    ... ''')
    >>> _ = (folder / "01_01.amc").write_text("1\\nroot 0 0 0 0 0 0\\nlfemur 0\\n2\\nroot 1 0 0 0 0 0\\nlfemur 0\\n")
    >>> take = read_amc(folder / "01_01.amc")
    >>> take.labels, take.positions.shape, take.rate, take.kinds
    (('root', 'lfemur'), (2, 2, 3), 120.0, ('joint', 'joint'))
    >>> float(take.positions[1, 0, 0])  # the root moved 1 unit: 1 inch, at :units length 1
    25.4
    """
    path = Path(path)
    if skeleton is None:
        found = find_asf(path)
        if found is None:
            raise MotionFileError(path, "no ASF skeleton found beside the AMC file; pass one")
        skeleton = found
    skel = read_asf(skeleton)
    data = read_amc_frames(path, skel)
    with np.errstate(all="ignore"):
        _, global_pos = amc_transforms(skel, data)
    names = ["root"] + skel.order
    positions = np.stack([global_pos[n] for n in names], axis=1)
    if not np.isfinite(positions).all():
        raise MotionFileError(path, "AMC values or ASF lengths are so large that joint positions overflow")
    return Motion(
        positions=positions,
        labels=tuple(names),
        rate=rate,
        units="mm",
        kinds=("joint",) * len(names),
        info={"format": "amc", "skeleton": str(skeleton), "note": f"AMC has no frame rate; {rate:g} Hz assumed (CMU)"},
    )
