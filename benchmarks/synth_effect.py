"""Does training on rendered (and augmented) markers help? The same network trained three
ways, then evaluated on a real take that none of them saw, with simulated gaps.

    .venv/bin/python -m benchmarks.synth_effect            # writes docs/synth.md and docs/synth.csv

Training sets: real = the cmu41/hdm05 takes other than the test and validation takes;
rendered = every AMC (cmu41-asf layout) and Daz BVH (cmu41-daz layout) motion in
../shared/data except the validation take's own motion (02_01); augmented = rendered with
rotation, mirroring, scale and jitter (synth.augment defaults). Every run gets the same
number of gradient steps (--steps), so more data is not more compute. Test: 85_02 (jump turn).
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.evaluation.runner import score_fill
from mocapfill.nn.network_fill import NetworkFill
from mocapfill.nn.config import NetworkConfig
from mocapfill.nn.training import Trainer
from mocapfill.synth import Augmentation, augmented_copies
from mocapfill.synth.corpus import render_corpus

from .harness import DATA, ROOT

REAL_TRAIN = ["c3d/cmu41/85_12.c3d", "c3d/cmu41/135_02.c3d", "c3d/hdm05/HDM_bd_01-02_01_120.c3d"]
VAL = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d"]
TEST = "c3d/cmu41/85_02.c3d"
HELD_OUT_MOTIONS = {"02_01", "HDM_dg_06-03_03_120"}  # the validation takes' own motions
CASES = ("r20", "l3", "l30")


def rendered_takes(log) -> list:
    takes = [m for _, m in render_corpus(DATA, exclude=HELD_OUT_MOTIONS)]
    log(f"rendered {len(takes)} takes, {sum(t.n_frames for t in takes)} frames")
    return takes


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1000, help="gradient steps, the same for every run")
    ap.add_argument("--batches", type=int, default=40, help="at most this many steps an epoch")
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "docs"))
    args = ap.parse_args()
    log = lambda s: print(s, flush=True)  # noqa: E731
    real = [read_motion(DATA / p) for p in REAL_TRAIN]
    val = [read_motion(DATA / p) for p in VAL]
    t0 = time.perf_counter()
    synth = rendered_takes(log)
    log(f"rendering took {time.perf_counter() - t0:.0f} s")
    sets = {
        "real only": real,
        "real + rendered": real + synth,
        "real + rendered + augmented": real + augmented_copies(synth, Augmentation(), seed=0),
    }
    test = read_motion(DATA / TEST)
    rows = []
    for name, takes in sets.items():
        cfg = NetworkConfig(model="lstm", width=args.width, depth=2, epochs=1, patience=10**6,
                            max_batches_per_epoch=args.batches, long_gap_probability=0.5, long_gap_markers=30)
        trainer = Trainer(cfg, takes, val, device="cpu", log=lambda s: None, progress=False)
        per_epoch = min(args.batches, -(-trainer.n_train_windows // cfg.batch_size))
        trainer.config.epochs = -(-args.steps // per_epoch)  # the same number of steps for every set
        t1 = time.perf_counter()
        model = trainer.fit()
        seconds = time.perf_counter() - t1
        best_val = float(model.summary.get("best_val_rmse_cm", float("nan")))
        for case in CASES:
            errs = [score_fill(NetworkFill(model), test, case_mask(test, case, seed)).rmse_cm
                    for seed in range(args.seeds)]
            rows.append((name, case, float(np.mean(errs)), float(np.std(errs)), sum(t.n_frames for t in takes),
                         seconds, best_val))
            log(f"{name:30s} {case}: {np.mean(errs):.2f} ± {np.std(errs):.2f} cm  (trained {seconds:.0f} s)")
    out = Path(args.out)
    with open(out / "synth.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["training set", "case", "rmse_cm_mean", "rmse_cm_sd", "training_frames", "train_seconds",
                    "best_val_rmse_cm"])
        for r in rows:
            w.writerow([r[0], r[1], f"{r[2]:.3f}", f"{r[3]:.3f}", r[4], f"{r[5]:.0f}", f"{r[6]:.3f}"])
    table = ["| training set | frames | " + " | ".join(CASES) + " |", "|---|---|" + "---|" * len(CASES)]
    for name in sets:
        cells = [f"{r[2]:.2f} ± {r[3]:.2f}" for r in rows if r[0] == name]
        frames = next(r[4] for r in rows if r[0] == name)
        table.append(f"| {name} | {frames} | " + " | ".join(cells) + " |")
    (out / "synth-table.md").write_text("\n".join(table) + "\n")
    log("\n".join(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
