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
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from mocapfill import read_motion  # noqa: E402
from mocapfill.evaluation.cases import case_mask  # noqa: E402
from mocapfill.evaluation.corruption import apply_mask  # noqa: E402
from mocapfill.fill import get_method  # noqa: E402
from mocapfill.fill.auto import AutoFill  # noqa: E402
from mocapfill.motion import Motion  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
TAKES = ("c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_bd_01-02_01_120.c3d", "c3d/cmu41/85_12.c3d", "c3d/cmu41/135_02.c3d")
CASES = ("r20", "l3", "l30")
PEERS = ("spline", "rigid", "kalman", "pca", "pattern")
VARIANTS = {"length in frames": False, "duration (ships)": True}


def subsampled(take: Motion, step: int) -> Motion:
    return dataclasses.replace(take, positions=take.positions[::step].copy(), rate=take.rate / step)


def rmse(est: np.ndarray, truth: np.ndarray, where: np.ndarray) -> float:
    return float(np.sqrt(np.mean((est[where] - truth[where]) ** 2))) / 10.0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2)
    args = ap.parse_args()
    overall = {v: {c: [] for c in CASES} for v in VARIANTS}
    paired: dict[tuple, list[tuple[float, float]]] = {}
    for rel in TAKES:
        for step in (2, 4):
            take = subsampled(read_motion(DATA / rel), step)
            name = f"{Path(rel).stem}@{take.rate:g}Hz"
            truth = take.in_units("mm").positions
            for case in CASES:
                for seed in range(args.seeds):
                    mask = case_mask(take, case, seed)
                    gappy = take.with_positions(apply_mask(take.positions, mask))
                    peers = {p: get_method(p).fit([gappy]).transform(gappy).motion.in_units("mm").positions
                             for p in PEERS}
                    for variant, in_time in VARIANTS.items():
                        est = AutoFill(use_network=False, kinds_in_time=in_time).transform(gappy).motion
                        est = est.in_units("mm").positions
                        overall[variant][case].append(rmse(est, truth, mask))
                        for peer, peer_est in peers.items():
                            done = mask & np.isfinite(peer_est).all(axis=2)
                            if done.any():
                                paired.setdefault((variant, name, case, peer), []).append(
                                    (rmse(peer_est, truth, done), rmse(est, truth, done)))
            print(f"filled {name} ({take.n_frames} frames)", flush=True)
    print(f"\n{'length bins':<20}" + "".join(f"{c:>8}" for c in CASES) + "  peers ahead")
    for variant in VARIANTS:
        ahead = [(t, c, p, float(np.mean([x[1] for x in v])), float(np.mean([x[0] for x in v])))
                 for (vv, t, c, p), v in paired.items() if vv == variant]
        losses = [a for a in ahead if a[4] < a[3]]
        print(f"{variant:<20}" + "".join(f"{np.mean(overall[variant][c]):>8.3f}" for c in CASES)
              + f"  {len(losses)} of {len(ahead)}")
        print("    " + ", ".join(f"{t} {c} {p} {mine:.2f} vs {theirs:.2f}" for t, c, p, mine, theirs in losses))
    return 0


if __name__ == "__main__":
    sys.exit(main())
