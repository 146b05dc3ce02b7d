"""Does the take's own rigidity of a marker and its donors predict the rigid fill's error?

    .venv/bin/python benchmarks/rigidity.py

The default fill weighs a long gap's rigid estimate by ``fill.rigid.rigidity_error`` (the
marker carried with its donors from the gap's reference frame to the frames within 10 s
where all are seen). On validation takes (02_01, HDM_dg, 85_12, 135_02, an 8 s crop of
HDM_bd, the rendered motions held out of the network's training; never 85_02), case l3
(evaluation.cases), 4 seeds: per gap, the rigid fill's actual RMSE against that measure.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from mocapfill import read_motion  # noqa: E402
from mocapfill.evaluation.cases import case_mask  # noqa: E402
from mocapfill.corruption import apply_mask  # noqa: E402
from mocapfill.fill.rigid import RigidFill  # noqa: E402
from mocapfill.gaps import runs  # noqa: E402
from mocapfill.synth.corpus import render_corpus  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
REAL = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d", "c3d/cmu41/85_12.c3d", "c3d/cmu41/135_02.c3d"]
RENDERED = ("13_11", "13_13", "14_04", "14_21", "14_37")


def main() -> int:
    takes = [read_motion(DATA / rel) for rel in REAL]
    takes.append(read_motion(DATA / "c3d/hdm05/HDM_bd_01-02_01_120.c3d").frames(600, 1560))
    takes += [m for name, m in render_corpus(DATA) if name.startswith("daz") and name.split(":")[1] in RENDERED]
    pairs = []
    for take in takes:
        truth = take.in_units("mm").positions
        for seed in range(4):
            mask = case_mask(take, "l3", seed)
            fill = RigidFill()
            out = fill.fit_transform(take.with_positions(apply_mask(take.positions, mask))).motion
            est = out.in_units("mm").positions
            for p in np.flatnonzero(mask.any(axis=0)):
                for a, b in runs(mask[:, p]):
                    measure = fill.rigidity_.get((int(p), int(a)))
                    if measure is not None and np.isfinite(est[a:b, p]).all():
                        pairs.append((float(np.sqrt(np.mean((est[a:b, p] - truth[a:b, p]) ** 2))), measure))
    pairs = np.array(pairs)
    real = pairs[(pairs > 0.1).all(axis=1)]  # rendered rigid bodies are exact: both ~0
    print(f"{len(pairs)} long gaps the rigid fill filled; {len(real)} with both above 0.1 mm")
    print(f"median actual / rigidity: {np.median(real[:, 0] / real[:, 1]):.2f}; "
          f"correlation of logs: {np.corrcoef(np.log(real[:, 0]), np.log(real[:, 1]))[0, 1]:.2f}")
    for lo, hi in ((0.1, 2), (2, 5), (5, 10), (10, 1e9)):
        sel = (real[:, 1] >= lo) & (real[:, 1] < hi)
        if sel.any():
            print(f"rigidity {lo:g}-{hi:g} mm: {sel.sum()} gaps, actual RMSE median {np.median(real[sel, 0]):.1f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
