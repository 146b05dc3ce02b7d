"""Marker takes rendered from skeletal motion (BVH, ASF/AMC) with a fitted marker layout,
and augmentation, to train the networks on more than the few real takes there are."""

from .augment import Augmentation, augment, augmented_copies, mirror
from .layout import MarkerLayout, fit_layout, load_layout, save_layout
from .pose import SkeletonPose, pose_from_amc, pose_from_bvh
from .render import render

__all__ = ["Augmentation", "MarkerLayout", "SkeletonPose", "augment", "augmented_copies", "fit_layout",
           "load_layout", "mirror", "pose_from_amc", "pose_from_bvh", "render", "save_layout"]
