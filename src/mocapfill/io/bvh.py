"""BVH skeletal motion, read as one 3D point per joint through forward kinematics.

Each joint's position is the translation of its global transform; End Sites are not joints
and give no point. Position channels add to the joint's OFFSET. BVH carries no length unit:
the CMU releases in use are in centimetres, which is the default (``units=`` overrides).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..motion import Motion, normalise_units
from ..skeleton import euler_matrix
from .errors import MotionFileError
from .text import cell_problem, read_text_lines


@dataclass
class BVHJoint:
    """One joint of a BVH HIERARCHY: its parent's index (-1 for the root), offset and channels.

    Examples
    --------
    >>> joint = BVHJoint("Hips", -1, np.zeros(3), ["Xposition", "Yposition", "Zposition"])
    >>> joint.parent, joint.channels[0], joint.end_offset is None
    (-1, 'Xposition', True)
    """
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)
    end_offset: np.ndarray | None = None  # the End Site's offset, for joints that end a chain


def _tokens(path: Path, lines: list[str], start: int, stop: int) -> list[str]:
    out: list[str] = []
    for line in lines[start:stop]:
        out.extend(line.replace("{", " { ").replace("}", " } ").split())
    return out


def parse_hierarchy(path: Path, tokens: list[str]) -> list[BVHJoint]:
    """The joints of a BVH HIERARCHY's tokens, parents first; a MotionFileError naming ``path`` if malformed.

    Examples
    --------
    >>> tokens = '''ROOT Hips { OFFSET 0 90 0 CHANNELS 3 Xposition Yposition Zposition
    ...   JOINT Knee { OFFSET 0 -45 0 CHANNELS 1 Xrotation End Site { OFFSET 0 -40 0 } } }'''
    >>> joints = parse_hierarchy(Path("walk.bvh"), tokens.replace("{", " { ").replace("}", " } ").split())
    >>> [(j.name, j.parent, j.channels) for j in joints]
    [('Hips', -1, ['Xposition', 'Yposition', 'Zposition']), ('Knee', 0, ['Xrotation'])]
    >>> joints[1].end_offset.tolist()
    [0.0, -40.0, 0.0]
    >>> parse_hierarchy(Path("walk.bvh"), ["ROOT", "Hips", "{"])
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: walk.bvh: malformed BVH HIERARCHY (unbalanced braces)
    """
    joints: list[BVHJoint] = []
    stack: list[int] = []
    i = 0
    try:
        while i < len(tokens):
            t = tokens[i]
            if t in ("ROOT", "JOINT"):
                parent = stack[-1] if stack else -1
                joints.append(BVHJoint(tokens[i + 1], parent, np.zeros(3)))
                i += 2
                if tokens[i] != "{":
                    raise ValueError("expected {")
                stack.append(len(joints) - 1)
                i += 1
            elif t == "End":
                i += 2  # "End Site"
                if tokens[i] != "{":
                    raise ValueError("expected {")
                stack.append(-2)
                i += 1
            elif t == "OFFSET":
                vals = np.array([float(x) for x in tokens[i + 1 : i + 4]])
                if len(vals) != 3:
                    raise ValueError("short OFFSET")
                if not np.isfinite(vals).all():
                    raise ValueError("OFFSET is not finite")
                if stack and stack[-1] >= 0:
                    joints[stack[-1]].offset = vals
                elif len(stack) >= 2 and stack[-1] == -2 and stack[-2] >= 0:
                    joints[stack[-2]].end_offset = vals
                i += 4
            elif t == "CHANNELS":
                n = int(tokens[i + 1])
                chans = tokens[i + 2 : i + 2 + n]
                if len(chans) != n:
                    raise ValueError("short CHANNELS")
                for c in chans:
                    if c.lower() not in ("xposition", "yposition", "zposition", "xrotation", "yrotation", "zrotation"):
                        raise ValueError(f"unknown channel {c}")
                joints[stack[-1]].channels = chans
                i += 2 + n
            elif t == "}":
                stack.pop()
                i += 1
            else:
                raise ValueError(f"unexpected {t!r}")
    except (IndexError, ValueError) as exc:
        raise MotionFileError(path, f"malformed BVH HIERARCHY ({exc})") from None
    if stack:
        raise MotionFileError(path, "malformed BVH HIERARCHY (unbalanced braces)")
    if not joints:
        raise MotionFileError(path, "BVH HIERARCHY defines no joint")
    return joints


def forward_kinematics(joints: list[BVHJoint], values: np.ndarray) -> np.ndarray:
    """Joint positions (frames, joints, 3) from channel values (frames, channels).

    Examples
    --------
    >>> hips = BVHJoint("Hips", -1, np.array([0.0, 90.0, 0.0]), ["Xposition", "Yposition", "Zposition"])
    >>> knee = BVHJoint("Knee", 0, np.array([0.0, -45.0, 0.0]), ["Xrotation"])
    >>> values = np.array([[0.0, 0.0, 0.0, 0.0], [10.0, 0.0, 0.0, 90.0]])  # frames, channels
    >>> positions = forward_kinematics([hips, knee], values)
    >>> positions.shape, positions[1, 1].tolist()  # the knee follows the hips' translation
    ((2, 2, 3), [10.0, 45.0, 0.0])
    """
    return global_transforms(joints, values)[1]


def global_transforms(joints: list[BVHJoint], values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each joint's global rotation (frames, joints, 3, 3) and position (frames, joints, 3).

    Examples
    --------
    >>> hips = BVHJoint("Hips", -1, np.zeros(3), ["Zrotation"])
    >>> knee = BVHJoint("Knee", 0, np.array([0.0, -45.0, 0.0]))
    >>> rot, pos = global_transforms([hips, knee], np.array([[90.0]]))
    >>> rot.shape, np.round(pos[0, 1], 6).tolist()  # the hips turned 90° about Z swing the knee
    ((1, 2, 3, 3), [45.0, -0.0, 0.0])
    """
    n_frames = values.shape[0]
    rot = np.empty((len(joints), n_frames, 3, 3))
    pos = np.empty((len(joints), n_frames, 3))
    col = 0
    for j, joint in enumerate(joints):
        trans = np.broadcast_to(joint.offset, (n_frames, 3)).copy()
        rot_axes = ""
        rot_cols = []
        for c in joint.channels:
            axis = c[0].upper()
            if c.lower().endswith("position"):
                trans[:, "XYZ".index(axis)] += values[:, col]
            else:
                rot_axes += axis
                rot_cols.append(col)
            col += 1
        local = euler_matrix(values[:, rot_cols], rot_axes) if rot_axes else np.broadcast_to(np.eye(3), (n_frames, 3, 3))
        if joint.parent < 0:
            rot[j] = local
            pos[j] = trans
        else:
            p = joint.parent
            rot[j] = rot[p] @ local
            pos[j] = pos[p] + np.einsum("fij,fj->fi", rot[p], trans)
    return np.transpose(rot, (1, 0, 2, 3)), np.transpose(pos, (1, 0, 2))


def _rate_from_frame_time(frame_time: float) -> float:
    """BVH stores 1/120 as 0.0083333: give 120, not 120.0005."""
    rate = 1.0 / frame_time
    return float(round(rate)) if abs(rate - round(rate)) < 0.01 else rate


def read_bvh_channels(path: Path) -> tuple[list[BVHJoint], np.ndarray, float, tuple[str, ...]]:
    """The hierarchy, channel values (frames, channels), frame rate and notes of a BVH file.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "walk.bvh"
    >>> _ = path.write_text('''HIERARCHY
    ... ROOT Hips
    ... {
    ...   OFFSET 0 90 0
    ...   CHANNELS 3 Xposition Yposition Zposition
    ... }
    ... MOTION
    ... Frames: 2
    ... Frame Time: 0.0083333
    ... 0 0 0
    ... 1 0 0
    ... ''')
    >>> joints, values, rate, notes = read_bvh_channels(path)
    >>> [j.name for j in joints], values.shape, rate, notes
    (['Hips'], (2, 3), 120.0, ())
    """
    lines = read_text_lines(path)
    if not lines or lines[0].strip() != "HIERARCHY":
        raise MotionFileError(path, "not a BVH file (no HIERARCHY line)")
    try:
        motion_at = next(i for i, line in enumerate(lines) if line.strip() == "MOTION")
    except StopIteration:
        raise MotionFileError(path, "truncated BVH: no MOTION section") from None
    joints = parse_hierarchy(path, _tokens(path, lines, 1, motion_at))
    try:
        n_frames = int(lines[motion_at + 1].split(":")[1])
        frame_time = float(lines[motion_at + 2].split(":")[1])
    except (IndexError, ValueError):
        raise MotionFileError(path, "malformed BVH MOTION header (Frames / Frame Time)") from None
    if not np.isfinite(frame_time) or frame_time <= 0:
        raise MotionFileError(path, f"BVH Frame Time {frame_time} is not positive")
    if n_frames < 0:
        raise MotionFileError(path, f"BVH Frames {n_frames} is negative")
    n_channels = sum(len(j.channels) for j in joints)
    rows = [line.split() for line in lines[motion_at + 3 :] if line.strip()]
    if len(rows) < n_frames:
        raise MotionFileError(path, f"truncated BVH: {len(rows)} of {n_frames} frames present")
    notes = []
    if len(rows) > n_frames:
        notes.append(f"BVH declares {n_frames} frames and holds {len(rows)}; all are read")
    for f, row in enumerate(rows):
        if len(row) != n_channels:
            where = "the last frame is cut short" if f == len(rows) - 1 and len(row) < n_channels else \
                f"frame {f + 1} holds {len(row)} values"
            raise MotionFileError(path, f"BVH frames hold {n_channels} channel values each; {where}")
    try:
        values = np.array(rows, dtype=np.float64).reshape(len(rows), n_channels)
    except ValueError:
        values = None
    if values is None or not np.isfinite(values).all():
        f, c = _first_bad_cell(rows)
        raise cell_problem(path, f"BVH frame {f + 1}, channel {c + 1}", rows[f][c])
    return joints, values, _rate_from_frame_time(frame_time), tuple(notes)


def _first_bad_cell(rows: list[list[str]]) -> tuple[int, int]:
    for f, row in enumerate(rows):
        for c, token in enumerate(row):
            try:
                if np.isfinite(float(token)):
                    continue
            except ValueError:
                pass
            return f, c
    raise AssertionError("no bad cell")  # only called when one exists


def read_bvh(path: str | os.PathLike[str], units: str = "cm") -> Motion:
    """A BVH file as one point per joint (End Sites give none), in ``units`` (BVH names none).

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "walk.bvh"
    >>> _ = path.write_text('''HIERARCHY
    ... ROOT Hips
    ... {
    ...   OFFSET 0 90 0
    ...   CHANNELS 3 Xposition Yposition Zposition
    ...   JOINT Knee
    ...   {
    ...     OFFSET 0 -45 0
    ...     CHANNELS 1 Xrotation
    ...     End Site
    ...     {
    ...       OFFSET 0 -40 0
    ...     }
    ...   }
    ... }
    ... MOTION
    ... Frames: 2
    ... Frame Time: 0.01
    ... 0 0 0 0
    ... 2 0 0 0
    ... ''')
    >>> take = read_bvh(path)
    >>> take.labels, take.positions.shape, take.units, take.rate
    (('Hips', 'Knee'), (2, 2, 3), 'cm', 100.0)
    >>> take.positions[1, 1].tolist()
    [2.0, 45.0, 0.0]
    >>> read_bvh(path, units="mm").units
    'mm'
    """
    path = Path(path)
    joints, values, rate, notes = read_bvh_channels(path)
    with np.errstate(all="ignore"):
        positions = forward_kinematics(joints, values)
    if not np.isfinite(positions).all():
        raise MotionFileError(path, "BVH offsets or channel values are so large that joint positions overflow")
    u = normalise_units(units)
    if u is None:
        raise MotionFileError(path, f"unknown units {units!r}")
    return Motion(
        positions=positions,
        labels=tuple(j.name for j in joints),
        rate=rate,
        units=u,
        kinds=("joint",) * len(joints),
        info={"format": "bvh", "note": "; ".join((f"BVH has no length unit; read as {u}",) + notes)},
    )
