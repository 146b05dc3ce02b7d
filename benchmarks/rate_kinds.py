"""Should the default fill bin a gap by its length in frames or by its duration?

    .venv/bin/python benchmarks/rate_kinds.py [--seeds 2]

The blend weights (``data/models/auto-weights.json``) were measured on 120 Hz takes, per bin of
gap length. At another rate a gap of n frames lasts 120 n / rate frames at 120 Hz; whether a
spline, a rigid body or PCA suits it depends on how far the body moves meanwhile, which is
the duration. ``AutoFill(kinds_in_time=True)`` (shipped) bins the duration, ``False`` the
frames.

Validation takes only, subsampled to 60 and 30 Hz (every 2nd or 4th frame): 02_01, HDM_bd,
85_12 and 135_02 (the network does not fill them at these rates, so only the classical fills
blend). Cases r20, l3, l30 (evaluation.cases: r20's gaps are N(10, 5) frames at any rate),
seeds 0, 1. Never 85_02, nor the 30 fps MOTEK ballet take (docs/default-fill.md's unseen
take at another rate).

Printed per variant: the mean RMSE per case (cm, over takes and seeds) and the peers that
beat the default fill on the samples they filled (take, case, method).

Measured (2 seeds, 8 subsampled takes; before gaps at the take's ends were probed at the other
end, fill.auto ``edge_probes``):

| length bins | r20 | l3 | l30 | peers ahead |
|---|---|---|---|---|
| length in frames | 1.686 | 0.926 | 6.042 | 9 of 120 |
| duration (ships) | 1.677 | 0.896 | 6.020 | 14 |

The duration is better on every case's mean; more peers edge ahead of it, mostly by under
0.05 cm (PCA on the l3 gaps of 85_12 and 135_02: 0.87 against 0.84, 1.37 against 1.37), while
Kalman stays ahead on HDM_bd's l30 either way.

Later, with the straying check and each gap's own copies shipped (fill.auto): the rigid fill's
rigidity measure taken for gaps of 41 frames at 120 Hz or as long in time (``RigidFill.check_from``,
before: 41 frames at the take's rate, 1.4 s at 30 Hz): duration r20 1.526 -> 1.511, l3 0.820 and
l30 5.868 unchanged, peers ahead 7 -> 6 of 120 (length in frames 1.633 -> 1.614); on
``take_probes.py --short-set`` r20 1.684 -> 1.663, rec 3.082 -> 3.103, l3 and l30 unchanged,
peers ahead 25 -> 23 of 200. Shipped.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from take_probes import report, score  # noqa: E402  (the comparison with the peers)

from mocapfill import read_motion  # noqa: E402
from mocapfill.evaluation.cases import case_mask  # noqa: E402
from mocapfill.fill.auto import AutoFill  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
TAKES = ("c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_bd_01-02_01_120.c3d", "c3d/cmu41/85_12.c3d", "c3d/cmu41/135_02.c3d")
CASES = ("r20", "l3", "l30")
VARIANTS = {"length in frames": False, "duration (ships)": True}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2)
    args = ap.parse_args()
    overall: dict[str, dict[str, list[float]]] = {}
    paired: dict[tuple, list[tuple[float, float]]] = {}
    for rel in TAKES:
        for step in (2, 4):
            take = read_motion(DATA / rel).every(step)
            name = f"{Path(rel).stem}@{take.rate:g}Hz"
            fills = {v: (lambda m, t=in_time: AutoFill(use_network=False, kinds_in_time=t, edges="fill").transform(m))
                     for v, in_time in VARIANTS.items()}
            for case in CASES:
                for seed in range(args.seeds):
                    score(fills, take, case_mask(take, case, seed), name, case, overall, paired)
            print(f"filled {name} ({take.n_frames} frames)", flush=True)
    report("length bins", CASES, overall, paired)
    return 0


if __name__ == "__main__":
    sys.exit(main())
