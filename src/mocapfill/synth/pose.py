"""Skeletal motion as posed segments: what a marker layout rides on.

A segment is a bone (ASF) or a joint's outgoing bone (BVH): per frame a global rotation and
an origin (its proximal end), plus its rest direction and length. In both formats the global
rotation is the identity in the rest pose, so offsets expressed in segment frames are
comparable between subjects of the same skeleton family (same rest posture, other bone
lengths).

Conventions handled here: ASF lengths are in ``1/length`` inches (CMU: 0.45) and AMC angles
in degrees unless the ASF says radians; BVH has no unit, so the caller names it (``units=``;
a layout fit measures the scale between a skeleton and real markers), and the cgspeed BVH
releases open with one rest-pose (T-pose) frame that is not part of the take,
which ``drop_rest_frames`` removes.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..io.amc import amc_transforms, read_amc_frames
from ..io.asf import read_asf
from ..io.bvh import global_transforms, read_bvh_channels
from ..motion import MM_PER_UNIT

# The CMU ASF bone each BVH joint's outgoing bone plays, per CMU BVH release in
# ../shared/data; used only to carry a layout from one skeleton family to another.
_MOTIONBUILDER = {
    "Hips": "root", "LHipJoint": "lhipjoint", "LeftUpLeg": "lfemur", "LeftLeg": "ltibia", "LeftFoot": "lfoot",
    "LeftToeBase": "ltoes", "RHipJoint": "rhipjoint", "RightUpLeg": "rfemur", "RightLeg": "rtibia",
    "RightFoot": "rfoot", "RightToeBase": "rtoes", "LowerBack": "lowerback", "Spine": "upperback",
    "Spine1": "thorax", "Neck": "lowerneck", "Neck1": "upperneck", "Head": "head", "LeftShoulder": "lclavicle",
    "LeftArm": "lhumerus", "LeftForeArm": "lradius", "LeftHand": "lwrist", "LeftFingerBase": "lhand",
    "RightShoulder": "rclavicle", "RightArm": "rhumerus", "RightForeArm": "rradius", "RightHand": "rwrist",
    "RightFingerBase": "rhand",
}
_DAZ = {
    "hip": "root", "abdomen": "lowerback", "chest": "thorax", "neck": "lowerneck", "head": "head",
    "lCollar": "lclavicle", "lShldr": "lhumerus", "lForeArm": "lradius", "lHand": "lwrist",
    "rCollar": "rclavicle", "rShldr": "rhumerus", "rForeArm": "rradius", "rHand": "rwrist",
    "lButtock": "lhipjoint", "lThigh": "lfemur", "lShin": "ltibia", "lFoot": "lfoot",
    "rButtock": "rhipjoint", "rThigh": "rfemur", "rShin": "rtibia", "rFoot": "rfoot",
}
_3DSMAX = {
    "Hips": "root", "LHipJoint": "lhipjoint", "LeftHip": "lfemur", "LeftKnee": "ltibia", "LeftAnkle": "lfoot",
    "LeftToe": "ltoes", "RHipJoint": "rhipjoint", "RightHip": "rfemur", "RightKnee": "rtibia",
    "RightAnkle": "rfoot", "RightToe": "rtoes", "lowerback": "lowerback", "Chest": "upperback", "Chest2": "thorax",
    "lowerneck": "lowerneck", "Neck": "upperneck", "Head": "head", "LeftCollar": "lclavicle",
    "LeftShoulder": "lhumerus", "LeftElbow": "lradius", "LeftWrist": "lwrist", "lhand": "lhand",
    "RightCollar": "rclavicle", "RightShoulder": "rhumerus", "RightElbow": "rradius", "RightWrist": "rwrist",
    "rhand": "rhand",
}


def asf_names(names: tuple[str, ...]) -> dict[str, str]:
    """{segment name: CMU ASF bone name} for a BVH release's joints (identity for ASF).

    Examples
    --------
    >>> asf_names(("hip", "lThigh", "lShin", "tail"))  # a Daz release: its CMU counterparts only
    {'hip': 'root', 'lThigh': 'lfemur', 'lShin': 'ltibia'}
    >>> asf_names(("root", "lfemur"))
    {'root': 'root', 'lfemur': 'lfemur'}
    """
    for table, marker in ((_DAZ, "lThigh"), (_3DSMAX, "LeftHip"), (_MOTIONBUILDER, "LeftUpLeg")):
        if marker in names:
            return {n: table[n] for n in names if n in table}
    return {n: n for n in names}


@dataclass(frozen=True)
class SkeletonPose:
    """Posed segments over time: per frame a global rotation and an origin, plus rest directions and lengths.

    Examples
    --------
    >>> import numpy as np
    >>> pose = SkeletonPose(("Hips", "Chest"), np.tile(np.eye(3), (3, 2, 1, 1)), np.zeros((3, 2, 3)),
    ...                     np.eye(3)[[1, 1]], np.array([100.0, 100.0]), 100.0, "bvh:Hips,Chest")
    >>> pose.n_frames, pose.body_scale(), pose.index("Chest"), pose.frames(1, 3).n_frames
    (3, 200.0, 1, 2)
    """
    names: tuple[str, ...]
    rotations: np.ndarray  # (frames, segments, 3, 3), identity at rest
    origins: np.ndarray  # (frames, segments, 3), mm, the segment's proximal end
    rest_directions: np.ndarray  # (segments, 3), unit vectors (zero for a segment with no bone)
    lengths: np.ndarray  # (segments,), mm
    rate: float
    family: str  # "asf", "bvh:<joint names digest>": layouts carry over within a family
    source: str = ""

    @property
    def n_frames(self) -> int:
        return int(self.origins.shape[0])

    def frames(self, start: int, stop: int) -> "SkeletonPose":
        return replace(self, rotations=self.rotations[start:stop], origins=self.origins[start:stop])

    def index(self, name: str) -> int | None:
        return self.names.index(name) if name in self.names else None

    def body_scale(self) -> float:
        """Sum of bone lengths, mm: the ratio between two subjects' sizes."""
        return float(self.lengths.sum())


def pose_from_amc(asf: str | os.PathLike[str], amc: str | os.PathLike[str], rate: float = 120.0) -> SkeletonPose:
    r"""The posed bones of an ASF skeleton through the frames of an AMC motion (``rate``: AMC stores none), in mm.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "tiny.asf").write_text("\n".join([
    ...     ":version 1.10", ":name tiny", ":units", "length 0.45", "angle deg", ":root", "order TX TY TZ RX RY RZ",
    ...     "axis XYZ", "position 0 0 0", "orientation 0 0 0", ":bonedata", "begin", "id 1", "name lfemur",
    ...     "direction 0 -1 0", "length 10", "axis 0 0 0 XYZ", "dof rx", "end", ":hierarchy", "begin", "root lfemur",
    ...     "end"]) + "\n")
    >>> _ = (folder / "tiny.amc").write_text("\n".join([
    ...     ":FULLY-SPECIFIED", ":DEGREES", "1", "root 0 0 0 0 0 0", "lfemur 0", "2", "root 1 0 0 0 0 0", "lfemur 90"]) + "\n")
    >>> pose = pose_from_amc(folder / "tiny.asf", folder / "tiny.amc")
    >>> pose.names, pose.n_frames, pose.family, round(float(pose.lengths[1]), 1)  # 10 units of 1/0.45 inch
    (('root', 'lfemur'), 2, 'asf', 564.4)
    """
    skel = read_asf(asf)
    data = read_amc_frames(Path(amc), skel)
    rot, end = amc_transforms(skel, data)
    to_mm = 25.4 / skel.length_unit
    names = ["root"] + skel.order
    rotations = np.stack([rot[n] for n in names], axis=1)
    origins = np.stack([end["root"]] + [end[skel.bones[n].parent] for n in skel.order], axis=1)
    rest = np.stack([np.zeros(3)] + [skel.bones[n].direction / max(np.linalg.norm(skel.bones[n].direction), 1e-12)
                                     for n in skel.order])
    lengths = np.array([0.0] + [skel.bones[n].length * to_mm for n in skel.order])
    return SkeletonPose(tuple(names), rotations, origins, rest, lengths, rate, "asf", str(amc))


def _rest_frames(values: np.ndarray, joints) -> int:
    """Leading frames whose rotations are all under 1° (the cgspeed releases' T-pose)."""
    rot_cols = []
    col = 0
    for j in joints:
        for c in j.channels:
            if c.lower().endswith("rotation"):
                rot_cols.append(col)
            col += 1
    n = 0
    while n < len(values) and np.all(np.abs(values[n, rot_cols]) < 1.0):  # degrees
        n += 1
    return n


def pose_from_bvh(path: str | os.PathLike[str], units: str = "cm", drop_rest_frames: bool = True) -> SkeletonPose:
    r"""The posed joints of a BVH file in mm (BVH has no unit: ``units`` names it), its rest-pose frames dropped.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> path = Path(tempfile.mkdtemp()) / "tiny.bvh"
    >>> joints = ["HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0",
    ...           "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    ...           "JOINT Chest", "{", "OFFSET 0 10 0", "CHANNELS 3 Zrotation Xrotation Yrotation",
    ...           "End Site", "{", "OFFSET 0 10 0", "}", "}", "}"]
    >>> frames = ["MOTION", "Frames: 3", "Frame Time: 0.01", "0 0 0 0 0 0 0 0 0",  # a rest-pose frame first
    ...           "0 0 0 0 0 0 90 0 0", "1 0 0 0 0 0 45 0 0"]
    >>> _ = path.write_text("\n".join(joints + frames) + "\n")
    >>> pose = pose_from_bvh(path, "cm")
    >>> pose.names, pose.n_frames, pose.rate, pose.lengths.tolist()
    (('Hips', 'Chest'), 2, 100.0, [100.0, 100.0])
    >>> pose_from_bvh(path, "cm", drop_rest_frames=False).n_frames
    3
    """
    joints, values, rate, _ = read_bvh_channels(Path(path))
    if drop_rest_frames:
        values = values[_rest_frames(values, joints):]
    rot, pos = global_transforms(joints, values)
    to_mm = MM_PER_UNIT[units]
    children: dict[int, list[int]] = {}
    for j, joint in enumerate(joints):
        children.setdefault(joint.parent, []).append(j)
    rest, lengths = [], []
    for j, joint in enumerate(joints):
        kids = children.get(j, [])
        vec = joints[kids[0]].offset if kids else (joint.end_offset if joint.end_offset is not None else np.zeros(3))
        if len(kids) > 1:  # a branching joint (hips, chest): the child along the chain's spine
            vec = max((joints[k].offset for k in kids), key=lambda v: abs(v[1]))
        n = np.linalg.norm(vec)
        rest.append(vec / n if n > 0 else np.zeros(3))
        lengths.append(n * to_mm)
    family = "bvh:" + ",".join(j.name for j in joints)
    return SkeletonPose(tuple(j.name for j in joints), rot, pos * to_mm, np.array(rest), np.array(lengths), rate,
                        family, str(path))
