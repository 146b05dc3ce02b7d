"""Markers rendered from skeletal motion with a fitted layout.

Within the layout's skeleton family, each marker follows its segment and its offset scales
with that segment's length in the new skeleton (the root's markers, and markers on bones of
no length, scale with the whole body). Across families (an ASF layout on a BVH release)
segments are matched through the CMU bone names (``pose.asf_names``); a bone the other
skeleton lacks (the Daz release has no toes, no upper back, no upper neck) is carried by its
nearest ancestor that it has. Both families' rest pose is the T-pose with Y up, so offsets
are used as they are; a cross-family render is rougher than a same-family one (measured in
docs/synth.md), which is why the shipped layouts are fitted per family.
"""

from __future__ import annotations

import numpy as np

from ..motion import Motion
from .layout import MarkerLayout
from .pose import SkeletonPose, asf_names

# CMU ASF bones and the ancestor that carries them where a skeleton lacks them.
_ASF_FALLBACK = {"ltoes": "lfoot", "rtoes": "rfoot", "upperback": "lowerback", "thorax": "upperback",
                 "upperneck": "lowerneck", "head": "upperneck", "lhand": "lwrist", "rhand": "rwrist",
                 "lfingers": "lhand", "rfingers": "rhand", "lthumb": "lhand", "rthumb": "rhand",
                 "lhipjoint": "root", "rhipjoint": "root", "lowerback": "root", "lowerneck": "thorax"}


def segment_map(layout: MarkerLayout, pose: SkeletonPose) -> dict[str, int]:
    """Layout segment name -> segment index in ``pose``.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.synth.layout import MarkerLayout
    >>> from mocapfill.synth.pose import SkeletonPose
    >>> layout = MarkerLayout(("LHIP", "CHST"), ("Hips", "Chest"), np.array([[50.0, 0, 0], [0, 50, 0]]),
    ...                       {"Hips": 100.0, "Chest": 100.0}, 200.0, np.eye(3), 1.0, np.zeros(3), {},
    ...                       "bvh:Hips,Chest", 0)
    >>> pose = SkeletonPose(("Hips", "Chest"), np.tile(np.eye(3), (3, 2, 1, 1)), np.zeros((3, 2, 3)),
    ...                     np.eye(3)[[1, 1]], np.array([100.0, 100.0]), 100.0, "bvh:Hips,Chest")
    >>> segment_map(layout, pose)
    {'Hips': 0, 'Chest': 1}
    >>> daz = SkeletonPose(("hip", "lThigh", "lFoot"), np.zeros((1, 3, 3, 3)), np.zeros((1, 3, 3)), np.zeros((3, 3)),
    ...                    np.zeros(3), 30.0, "bvh:daz")
    >>> asf = MarkerLayout(("LTOE",), ("ltoes",), np.zeros((1, 3)), {"root": 0.0, "ltoes": 50.0}, 1.0, np.eye(3), 1.0,
    ...                    np.zeros(3), {}, "asf", 0)
    >>> segment_map(asf, daz)  # the Daz release has no toes: the foot carries them
    {'root': 0, 'ltoes': 2}
    """
    if layout.family == pose.family or set(layout.segment_lengths) <= set(pose.names):
        return {n: i for i, n in enumerate(pose.names)}
    to_asf = asf_names(pose.names)
    from_asf: dict[str, int] = {}
    for i, n in enumerate(pose.names):
        from_asf.setdefault(to_asf.get(n, n), i)
    layout_to_asf = asf_names(tuple(layout.segment_lengths))
    out = {}
    for n in layout.segment_lengths:
        bone = layout_to_asf.get(n, n)
        while bone not in from_asf and bone in _ASF_FALLBACK:
            bone = _ASF_FALLBACK[bone]
        if bone in from_asf:
            out[n] = from_asf[bone]
    return out


def render(layout: MarkerLayout, pose: SkeletonPose, labels_prefix: str = "") -> Motion:
    """A marker take with the layout's labels at the pose's frame rate, in the markers' world (mm).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.synth.layout import MarkerLayout
    >>> layout = MarkerLayout(("LHIP", "CHST"), ("Hips", "Chest"), np.array([[50.0, 0, 0], [0, 50, 0]]),
    ...                       {"Hips": 100.0, "Chest": 100.0}, 200.0, np.eye(3), 1.0, np.zeros(3), {},
    ...                       "bvh:Hips,Chest", 0)
    >>> pose = SkeletonPose(("Hips", "Chest"), np.tile(np.eye(3), (3, 2, 1, 1)), np.zeros((3, 2, 3)),
    ...                     np.eye(3)[[1, 1]], np.array([100.0, 100.0]), 100.0, "bvh:Hips,Chest")
    >>> take = render(layout, pose, labels_prefix="Sub:")
    >>> take.labels, take.rate, take.positions.shape, take.positions[0].tolist()
    (('Sub:LHIP', 'Sub:CHST'), 100.0, (3, 2, 3), [[50.0, 0.0, 0.0], [0.0, 50.0, 0.0]])
    """
    index = segment_map(layout, pose)
    missing = sorted({s for s in layout.segments if s not in index})
    if missing:
        raise ValueError(f"the skeleton has no segment for {', '.join(missing)}; it cannot carry this layout")
    body = pose.body_scale() / layout.body_scale if layout.body_scale > 0 else 1.0
    same_family = layout.family == pose.family
    seg = np.array([index[s] for s in layout.segments])
    offsets = np.empty_like(layout.offsets)
    for m, s in enumerate(layout.segments):
        old, new = layout.segment_lengths.get(s, 0.0), float(pose.lengths[index[s]])
        ratio = new / old if same_family and old > 1e-6 and new > 1e-6 else body
        offsets[m] = layout.offsets[m] * ratio
    local = pose.origins[:, seg] + np.einsum("fmij,mj->fmi", pose.rotations[:, seg], offsets)
    world = layout.scale * np.einsum("ij,fmj->fmi", layout.rotation, local) + layout.translation
    return Motion(world, tuple(labels_prefix + lab for lab in layout.labels), rate=pose.rate, units="mm",
                  info={"format": "synth", "note": f"rendered from {pose.source or 'skeletal motion'}"})
