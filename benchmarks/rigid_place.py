"""On a long gap, where among its donors should the rigid fill put the marker?

    .venv/bin/python -m benchmarks.rigid_place [--seeds 2]

Before, the rigid fill carried the marker's place in its donors' frame from the frames just
before and after the gap, interpolated in time. Markers ride on skin and sit across joints, so
that place moves with the pose, and over a 5 s gap the ends say little about the middle.
``RigidFill(shape_kernel=w)`` takes it, at each frame of a gap of 41 frames or more (at
120 Hz), from the frames within 10 s where the marker is seen, each weighted by how alike
the donors' shape is (their deformation from the template pose, in their frame; a Gaussian
kernel w times the median distance between seen frames' shapes wide), and joins the result
to the gap's ends (``fills.rigid.placed_by_shape``). None: the interpolated place.

Validation takes of benchmarks/pca_align.py (02_01, HDM_dg, 810-frame crops of 85_12, 135_02,
HDM_bd, the held-out rendered motions; never 85_02); cases l3, l30 (evaluation.cases) and
random N(60, 30)-frame gaps over 10 %. RMSE per coordinate (cm) over the removed samples the
rigid fill filled (the kernel does not change which), mean over seeds, per take; then the
mean, the median, and on how many takes each setting beats the interpolated place.

Its figures: ``docs/experiments/rigid_place.md``.
"""

from __future__ import annotations

from mocapfill.fills.rigid import RigidFill

from .harness import recorded
from .rigid_weights import run

VARIANTS = {"interpolated": None, "0.1": 0.1, "0.15": 0.15, "0.25": 0.25, "0.35": 0.35, "0.5": 0.5, "0.75": 0.75,
            "1": 1.0}
CASES = ("l3", "l30", "N(60,30)")


def main() -> int:
    return run(VARIANTS, lambda width: RigidFill(shape_kernel=width), CASES, "place")


if __name__ == "__main__":
    with recorded("rigid_place"):
        status = main()
    raise SystemExit(status)
