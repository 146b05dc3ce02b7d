"""Should the PCA fill remove the donors' rotation, and from which gap length on?

    .venv/bin/python benchmarks/pca_align.py [--seeds 2]

``PCAFill(align_from=T)`` learns and fills gaps of T frames or more in the frame that moves
with the donors (their weighted best-fit rotation); None keeps the lab frame, as published.
Validation takes only (02_01, HDM_dg, 810-frame crops of 85_12, 135_02 and HDM_bd, the length
of the test take 85_02, so that the long gap covers most of the take; the rendered motions held
out of the network's training); never 85_02. Cases l3, l30 (evaluation.cases) and random gaps of
N(60, 30) frames over 10 % of the samples, which mix short and long gaps. RMSE per coordinate
(cm) over the removed samples, mean over seeds, per take; then the mean and median over takes.

Measured (2 seeds): mean over 16 takes, lab frame / aligned from 16 / 41 / 101 frames:
l3 2.63 / 1.59 / 1.59 / 1.60; l30 9.27 / 7.16 / 7.16 / 7.26; N(60,30) 1.02 / 0.90 / 0.91 / 1.02
(better than the lab frame on 10-13 of the 16 takes; worst loss the straight walk 02_01, l3 0.60
-> 1.16). PCAFill aligns from 41 frames (the long-gap bins of the default fill), which keeps
the short gaps, where the rotation of non-rigid donors adds only noise, in the lab frame.
Tried and dropped: regressing the marker on its donors in their frame (ridge, penalty by
generalised cross-validation) instead of reading it off the principal components, from 4 donors
on: the PCA alone got better (l3 1.46, N(60,30) 0.89, l30 7.21) but the default fill,
re-weighted and re-chosen with it (benchmarks/fit_auto.py, choose_blend.py), got worse on the
validation l3 (1.30 against 1.19 cm; l30 9.30 against 9.29); choosing the frame per gap by
which one better predicts the nearest donor during the gap (l3 1.68, l30 7.01, N(60,30) 0.90:
no better than always aligning, and it still aligns on 02_01); the frame of all markers seen
through the gap instead of the donors' (N(60,30) 0.86, but l3 1.90, l30 7.81); the frame of the
4 donors whose distance to the marker varies least, as the rigid fill's (l3 1.41, but its
median 1.19 against 1.11, better on only 4 of the 11 real takes; l30 7.21, N(60,30) 0.916).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from mocapfill import read_motion  # noqa: E402
from mocapfill.evaluation.cases import case_mask  # noqa: E402
from mocapfill.corruption import apply_mask, random_gaps  # noqa: E402
from mocapfill.fill.pca import PCAFill  # noqa: E402
from mocapfill.synth.corpus import render_corpus  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
RENDERED = ("13_11", "13_13", "14_04", "14_21", "14_37")
CROP = 810  # frames, as 85_02
VARIANTS = {  # PCAFill settings
    "lab frame": dict(align_from=None),
    "aligned from 16": dict(align_from=16),
    "aligned from 41": dict(align_from=41),
    "aligned from 101": dict(align_from=101),
}


def validation_takes():
    yield "02_01", read_motion(DATA / "c3d/cmu41/02_01.c3d")
    yield "HDM_dg", read_motion(DATA / "c3d/hdm05/HDM_dg_06-03_03_120.c3d")
    for rel in ("c3d/cmu41/85_12.c3d", "c3d/cmu41/135_02.c3d", "c3d/hdm05/HDM_bd_01-02_01_120.c3d"):
        take = read_motion(DATA / rel)
        for start in range(0, take.n_frames - CROP, 1300):
            yield f"{Path(rel).stem}@{start}", take.frames(start, start + CROP)
    for name, take in render_corpus(DATA):
        if name.startswith("daz") and name.split(":")[1] in RENDERED:
            yield name, take


def mask_for(take, case: str, seed: int) -> np.ndarray:
    if case == "N(60,30)":
        eligible = ~take.missing & take.fillable[None, :]
        return random_gaps(take.n_frames, take.n_points, 0.1, np.random.default_rng(seed), 60, 30, eligible)
    return case_mask(take, case, seed)


def rmse_over_filled(method, take, case: str, seed: int) -> float:
    """RMSE per coordinate (cm) of ``method`` over the samples of the case's gaps it filled
    (NaN if none)."""
    mask = mask_for(take, case, seed)
    gappy = take.with_positions(apply_mask(take.positions, mask))
    est = method.fit_transform(gappy).motion.in_units("mm").positions
    done = mask & np.isfinite(est).all(axis=2)
    truth = take.in_units("mm").positions
    return float(np.sqrt(np.mean((est[done] - truth[done]) ** 2))) / 10.0 if done.any() else float("nan")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2)
    args = ap.parse_args()
    cases = ("l3", "l30", "N(60,30)")
    scores: dict[tuple[str, str], list[float]] = {}
    print(f"{'take':<26}" + "".join(f"{c + ' ' + v:>24}" for c in cases for v in VARIANTS))
    for name, take in validation_takes():
        line = f"{name:<26}"
        for case in cases:
            for variant, settings in VARIANTS.items():
                errors = [rmse_over_filled(PCAFill(**settings), take, case, seed) for seed in range(args.seeds)]
                scores.setdefault((case, variant), []).append(float(np.mean(errors)))
                line += f"{np.mean(errors):>24.2f}"
        print(line, flush=True)
    print()
    print(f"{'case':<10}{'variant':<20}{'mean':>8}{'median':>8}{'takes better than lab':>24}")
    for case in cases:
        lab = np.array(scores[(case, "lab frame")])
        for variant in VARIANTS:
            v = np.array(scores[(case, variant)])
            print(f"{case:<10}{variant:<20}{v.mean():>8.2f}{np.median(v):>8.2f}{f'{(v < lab).sum()} of {v.size}':>24}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
