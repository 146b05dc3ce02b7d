"""Should the PCA fill remove the donors' rotation, and from which gap length on?

    .venv/bin/python -m benchmarks.pca_align [--seeds 2]

``PCAFill()`` learns and fills long gaps (``fills.kinds.GAP_KINDS``: 41 frames at 120 Hz, as long
in time at any rate) in the frame that moves with the donors (their weighted best-fit rotation);
``PCAFill(aligned=False)`` keeps the lab frame, as published. The figures for other thresholds
below came from the threshold as a PCAFill parameter (git history, before the one GapKinds).
Validation takes only (02_01, HDM_dg, 810-frame crops of 85_12, 135_02 and HDM_bd, the length
of the test take 85_02, so that the long gap covers most of the take; the rendered motions held
out of the network's training); never 85_02. Cases l3, l30 (evaluation.cases) and random gaps of
N(60, 30) frames over 10 % of the samples, which mix short and long gaps. RMSE per coordinate
(cm) over the removed samples, mean over seeds, per take; then the mean and median over takes.

Its figures: ``docs/experiments/pca_align.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.fills.pca import PCAFill
from mocapfill.synth.corpus import render_corpus

from .harness import DATA, recorded

RENDERED = ("13_11", "13_13", "14_04", "14_21", "14_37")
CROP = 810  # frames, as 85_02
VARIANTS = {  # PCAFill settings
    "lab frame": dict(aligned=False),
    "aligned from 41": dict(aligned=True),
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
    with recorded("pca_align"):
        status = main()
    raise SystemExit(status)
