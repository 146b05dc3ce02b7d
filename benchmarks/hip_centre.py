"""How the network's hip centre is found for frames whose pelvis markers are missing.

    .venv/bin/python -m benchmarks.hip_centre

Compares ``nn.preprocessing.hip_centre`` (rigid pelvis, offsets, a windowed Kalman fill
only for runs of 0.5 s or more without a pelvis marker) with what it replaced: the
``kalman`` fill of the four pelvis markers and the trunk and thigh markers over the whole
take. On validation takes only (02_01, HDM_dg and the rendered motions held out of the
shipped network's training), gap patterns r20 and l30 (evaluation.cases) and random gaps
of N(60, 30) frames over 20 % of the samples, 3 seeds: the centre's error (mm) over frames
with a pelvis marker missing, the shipped network's fill RMSE (cm) over the removed samples,
and the centre's time; then the time of each on a 72 000-frame take (bench_take, 20 % missing).
"""

from __future__ import annotations

import time

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.methods import get_method
from mocapfill.shipped import LSTM, shipped
from mocapfill.nn.network_fill import NetworkFill
from mocapfill.motion import Motion
from mocapfill.nn import preprocessing
from mocapfill.nn.modelfile import load_model
from mocapfill.synth.corpus import render_corpus

from .harness import DATA, recorded

VALIDATION = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d"]
RENDERED = ("13_11", "13_13", "14_04", "14_21", "14_37")
CURRENT = preprocessing.hip_centre
fill_by_nearest = preprocessing.fill_by_nearest


def kalman_centre(motion: Motion) -> np.ndarray:
    """The earlier centre: the kalman fill of pelvis and helpers over the whole take."""
    names = [n.upper() for n in motion.names]
    pelvis = [names.index(p) for p in preprocessing.PELVIS]
    helpers = [names.index(p) for p in preprocessing.PELVIS_PREDICTORS if p in names]
    filled = get_method("kalman").fit_transform(motion.select(pelvis + helpers)).motion
    pos = np.where(motion.missing[:, pelvis, None], filled.positions[:, :4], motion.positions[:, pelvis])
    with np.errstate(invalid="ignore"):
        centre = np.nanmean(pos * motion.scale_to_mm(), axis=1)
    return fill_by_nearest(centre)


def mask_for(truth: Motion, pattern: str, seed: int) -> np.ndarray:
    if pattern == "g60":
        return random_gaps(truth.n_frames, truth.n_points, 0.2, np.random.default_rng(seed), 60, 30, ~truth.missing)
    return case_mask(truth, pattern, seed)


def main() -> int:
    model = load_model(shipped(LSTM))
    takes = [read_motion(DATA / rel) for rel in VALIDATION]
    takes += [m for name, m in render_corpus(DATA) if name.startswith("daz") and name.split(":")[1] in RENDERED]
    methods = {"rigid + offsets (now)": CURRENT, "kalman of the pelvis (before)": kalman_centre}
    print(f"{'pattern':<8}{'centre':<32}{'centre err mm':>14}{'p95':>8}{'fill RMSE cm':>14}{'seconds':>9}")
    for pattern in ("r20", "g60", "l30"):
        for label, fn in methods.items():
            errs, rmses, seconds = [], [], 0.0
            for truth in takes:
                truth = truth.select(np.flatnonzero(truth.fillable))
                true_centre = CURRENT(truth)
                for seed in range(3):
                    mask = mask_for(truth, pattern, seed)
                    take = truth.with_positions(apply_mask(truth.positions, mask))
                    t0 = time.perf_counter()
                    centre = fn(take)
                    seconds += time.perf_counter() - t0
                    hit = take.missing[:, :4].any(axis=1)
                    errs.append(np.linalg.norm(centre - true_centre, axis=1)[hit])
                    filled = NetworkFill(model, centre=fn).fit_transform(take).motion.positions
                    err = (filled[mask] - truth.positions[mask]) * truth.scale_to_mm() / 10
                    rmses.append(np.sqrt(np.mean(err**2)))
            e = np.concatenate(errs)
            print(f"{pattern:<8}{label:<32}{e.mean():>14.2f}{np.percentile(e, 95):>8.2f}{np.mean(rmses):>14.3f}"
                  f"{seconds:>9.2f}")
    from mocapfill import sample_path
    from mocapfill.evaluation.speed import bench_take

    _, long_take = bench_take(read_motion(sample_path()), 72000, seed=1)
    for label, fn in methods.items():
        t0 = time.perf_counter()
        fn(long_take)
        print(f"72 000-frame take, {label}: {time.perf_counter() - t0:.2f} s")
    return 0


if __name__ == "__main__":
    with recorded("hip_centre"):
        status = main()
    raise SystemExit(status)
