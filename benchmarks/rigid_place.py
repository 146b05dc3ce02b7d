"""On a long gap, where among its donors should the rigid fill put the marker?

    .venv/bin/python benchmarks/rigid_place.py [--seeds 2]

Before, the rigid fill carried the marker's place in its donors' frame from the frames just
before and after the gap, interpolated in time. Markers ride on skin and sit across joints, so
that place moves with the pose, and over a 5 s gap the ends say little about the middle.
``RigidFill(shape_kernel=w)`` takes it, at each frame of a gap of 41 frames or more (at
120 Hz), from the frames within 10 s where the marker is seen, each weighted by how alike
the donors' shape is (their deformation from the template pose, in their frame; a Gaussian
kernel w times the median distance between seen frames' shapes wide), and joins the result
to the gap's ends (``fill.rigid.placed_by_shape``). None: the interpolated place.

Validation takes of benchmarks/pca_align.py (02_01, HDM_dg, 810-frame crops of 85_12, 135_02,
HDM_bd, the held-out rendered motions; never 85_02); cases l3, l30 (evaluation.cases) and
random N(60, 30)-frame gaps over 10 %. RMSE per coordinate (cm) over the removed samples the
rigid fill filled (the kernel does not change which), mean over seeds, per take; then the
mean, the median, and on how many takes each setting beats the interpolated place.

Measured (2 seeds), mean over the 16 takes (median; better / worse than the interpolated place
on how many takes):

| place | l3 | l30 | N(60,30) | mean ratio |
|---|---|---|---|---|
| interpolated (before) | 1.713 (1.407) | 3.117 (2.907) | 0.934 (0.900) | 1 |
| 0.1 | 1.232 (1.025; 15 / 1) | 2.470 (2.221; 14 / 2) | 0.698 (0.742; 13 / 3) | 0.753 |
| 0.15 | 1.227 (1.012; 15 / 1) | 2.444 (2.216; 15 / 1) | 0.681 (0.708; 14 / 2) | 0.743 |
| **0.25** | 1.259 (1.028; 14 / 2) | 2.413 (2.193; 15 / 1) | 0.670 (0.707; 14 / 2) | **0.742** |
| 0.35 | 1.280 (1.028; 13 / 3) | 2.407 (2.176; 15 / 1) | 0.668 (0.699; 14 / 2) | 0.745 |
| 0.5 | 1.304 (0.982; 13 / 3) | 2.423 (2.152; 15 / 1) | 0.670 (0.694; 14 / 2) | 0.752 |
| 0.75 | 1.372 (0.993; 13 / 3) | 2.486 (2.129; 15 / 1) | 0.686 (0.717; 14 / 2) | 0.774 |
| 1 | 1.434 (1.080; 13 / 3) | 2.581 (2.208; 15 / 1) | 0.717 (0.749; 15 / 1) | 0.805 |

``SHAPE_KERNEL`` = 0.25, the lowest mean ratio to the interpolated place over the three cases
(0.15-0.35 are within 0.5 % of it). Its losses: 85_12@1300 l3 1.24 -> 1.25, daz:14_04 l3
0.96 -> 0.97 and N(60,30) 0.12 -> 0.16, 135_02@3900 l30 1.95 -> 1.97, daz:13_13 N(60,30) 1.01 ->
1.21; its biggest gains where the marker's place among its donors moves most (135_02@1300 l3
1.88 -> 0.77, 135_02@2600 l3 2.89 -> 1.34, HDM_dg l30 3.61 -> 1.18).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from rigid_weights import run  # noqa: E402

from mocapfill.fill.rigid import RigidFill  # noqa: E402

VARIANTS = {"interpolated": None, "0.1": 0.1, "0.15": 0.15, "0.25": 0.25, "0.35": 0.35, "0.5": 0.5, "0.75": 0.75,
            "1": 1.0}
CASES = ("l3", "l30", "N(60,30)")


def main() -> int:
    return run(VARIANTS, lambda width: RigidFill(shape_kernel=width), CASES, "place")


if __name__ == "__main__":
    raise SystemExit(main())
