"""Acclaim ASF: a skeleton's bones (direction, length, local frame, rotations), their hierarchy
and the root's setup, read and checked whole.

Conventions, as in the CMU database and its viewer: each bone's local frame C comes from its
``axis`` angles applied in the given order about fixed axes; bone vectors are
``direction · length``, in ASF units (``:units length L``: one ASF unit is 1/L inches; CMU:
L = 0.45).

It stands alone because a skeleton is its own file, read before any motion: an AMC take
(:mod:`.amc`) and the synthetic poses (``synth.pose``) are both built on it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import MotionFileError
from .text import read_text_lines

_ROOT_CHANNELS = ("TX", "TY", "TZ", "RX", "RY", "RZ")


@dataclass
class Bone:
    """One bone of an ASF skeleton: its direction and length at rest, its local frame, its rotations.

    Examples
    --------
    >>> bone = Bone("lfemur", np.array([0.0, -1.0, 0.0]), 7.0, np.zeros(3), "XYZ", ["rx", "ry", "rz"])
    >>> bone.parent, bone.direction * bone.length
    ('root', array([ 0., -7.,  0.]))
    """
    name: str
    direction: np.ndarray
    length: float
    axis: np.ndarray
    axis_order: str
    dof: list[str] = field(default_factory=list)
    parent: str = "root"


@dataclass
class Skeleton:
    """An ASF skeleton as :func:`read_asf` gives it: the bones, their order and the root's setup.

    Examples
    --------
    >>> import tempfile
    >>> asf = Path(tempfile.mkdtemp()) / "01.asf"
    >>> _ = asf.write_text('''
    ... :units
    ...   length 0.45
    ...   angle deg
    ... :root
    ...   order TX TY TZ RX RY RZ
    ...   axis XYZ
    ... :bonedata
    ...   begin
    ...     name lfemur
    ...     direction 0 -1 0
    ...     length 9
    ...     axis 0 0 0 XYZ
    ...     dof rx ry rz
    ...   end
    ... :hierarchy
    ...   begin
    ...     root lfemur
    ...   end
    ... ''')
    >>> skel = read_asf(asf)
    >>> isinstance(skel, Skeleton), skel.order, skel.bones["lfemur"].parent
    (True, ['lfemur'], 'root')
    """
    bones: dict[str, Bone]
    order: list[str]  # bones, parents before children
    root_order: list[str]
    root_axis: str
    root_position: np.ndarray
    root_orientation: np.ndarray
    length_unit: float  # ':units length', ASF units per inch inverse
    angle_unit: str


def read_asf(path: str | os.PathLike[str]) -> Skeleton:
    """The skeleton of an Acclaim ASF file, checked whole; a MotionFileError naming the file if not.

    Examples
    --------
    >>> import tempfile
    >>> asf = Path(tempfile.mkdtemp()) / "01.asf"
    >>> _ = asf.write_text('''
    ... :units
    ...   length 0.45
    ...   angle deg
    ... :bonedata
    ...   begin
    ...     name lfemur
    ...     direction 0 -1 0
    ...     length 9
    ...     axis 0 0 0 XYZ
    ...     dof rx ry rz
    ...   end
    ... :hierarchy
    ...   begin
    ...     root lfemur
    ...   end
    ... ''')
    >>> skel = read_asf(asf)
    >>> skel.length_unit, skel.bones["lfemur"].dof
    (0.45, ['rx', 'ry', 'rz'])
    >>> _ = asf.write_text(":bonedata\\n")
    >>> read_asf(asf)
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...01.asf: not an ASF skeleton (no :bonedata)
    """
    path = Path(path)
    lines = read_text_lines(path)
    bones: dict[str, Bone] = {}
    length_unit = 1.0
    angle_unit = "deg"
    root_order = ["TX", "TY", "TZ", "RX", "RY", "RZ"]
    root_axis = "XYZ"
    root_position = np.zeros(3)
    root_orientation = np.zeros(3)
    section = ""
    current: dict | None = None
    hierarchy: list[tuple[str, list[str]]] = []
    seen_header = False
    try:
        for raw in lines:
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            if line.startswith(":"):
                seen_header = True
                parts = line.split()
                section = parts[0][1:].lower()
                continue
            words = line.split()
            key = words[0].lower()
            if section == "units":
                if key == "length":
                    length_unit = float(words[1])
                elif key == "angle":
                    angle_unit = words[1].lower()
            elif section == "root":
                if key == "order":
                    root_order = [w.upper() for w in words[1:]]
                elif key == "axis":
                    root_axis = words[1].upper()
                elif key == "position":
                    root_position = np.array([float(x) for x in words[1:4]])
                elif key == "orientation":
                    root_orientation = np.array([float(x) for x in words[1:4]])
            elif section == "bonedata":
                if key == "begin":
                    current = {"dof": []}
                elif key == "end":
                    if current is None or "name" not in current:
                        raise ValueError("bone without a name")
                    if current["name"] in bones or current["name"] == "root":
                        raise ValueError(f"bone {current['name']!r} defined twice")
                    bones[current["name"]] = Bone(
                        name=current["name"],
                        direction=np.asarray(current.get("direction", np.zeros(3))),
                        length=float(current.get("length", 0.0)),
                        axis=np.asarray(current.get("axis", np.zeros(3))),
                        axis_order=current.get("axis_order", "XYZ"),
                        dof=current["dof"],
                    )
                    current = None
                elif current is not None:
                    if key == "name":
                        current["name"] = words[1]
                    elif key == "direction":
                        current["direction"] = np.array([float(x) for x in words[1:4]])
                    elif key == "length":
                        current["length"] = float(words[1])
                    elif key == "axis":
                        current["axis"] = np.array([float(x) for x in words[1:4]])
                        current["axis_order"] = words[4].upper() if len(words) > 4 else "XYZ"
                    elif key == "dof":
                        current["dof"] = [w.lower() for w in words[1:]]
            elif section == "hierarchy":
                if key in ("begin", "end"):
                    continue
                hierarchy.append((words[0], words[1:]))
    except (ValueError, IndexError) as exc:
        raise MotionFileError(path, f"malformed ASF ({exc})") from None
    if not seen_header or not bones:
        raise MotionFileError(path, "not an ASF skeleton (no :bonedata)")
    if not (np.isfinite(length_unit) and length_unit > 0):
        raise MotionFileError(path, f"ASF :units length {length_unit:g} is not a positive number")
    if not (angle_unit.startswith("deg") or angle_unit.startswith("rad")):
        raise MotionFileError(path, f"ASF :units angle {angle_unit!r} is neither deg nor rad")
    bad_root = [ch for ch in root_order if ch not in _ROOT_CHANNELS]
    if bad_root:
        raise MotionFileError(path, f"ASF root order names {bad_root[0]!r}; mocapfill reads TX TY TZ RX RY RZ")
    for bone in bones.values():
        odd = [d for d in bone.dof if d not in ("rx", "ry", "rz")]
        if odd:
            raise MotionFileError(path, f"ASF bone {bone.name!r} has dof {odd[0]!r}; mocapfill reads rotations "
                                        "(rx ry rz) only, so its values would be lost")
        numbers = np.concatenate([bone.direction, bone.axis, [bone.length]])
        if numbers.shape != (7,) or not np.isfinite(numbers).all():
            raise MotionFileError(path, f"ASF bone {bone.name!r} has a direction, axis or length that is not "
                                        "three finite numbers")
    if not (np.isfinite(root_position).all() and np.isfinite(root_orientation).all()):
        raise MotionFileError(path, "ASF root position or orientation is not finite")
    for parent, children in hierarchy:
        for child in children:
            if child not in bones:
                raise MotionFileError(path, f"ASF hierarchy names unknown bone {child!r}")
            bones[child].parent = parent
    order: list[str] = []
    frontier = ["root"]
    while frontier:
        p = frontier.pop(0)
        kids = [b for b in bones.values() if b.parent == p and b.name not in order]
        for b in kids:
            order.append(b.name)
            frontier.append(b.name)
    missing = [b for b in bones if b not in order]
    if missing:
        raise MotionFileError(path, f"ASF bones not connected to the root: {', '.join(missing)}")
    return Skeleton(bones, order, root_order, root_axis, root_position, root_orientation, length_unit, angle_unit)
