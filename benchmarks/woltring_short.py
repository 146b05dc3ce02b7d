"""Woltring's quintic (``woltring``) beside the package's cubic (``spline``), ``linear`` and the default fill on short gaps.

    PYTHONPATH=src OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.woltring_short [--frames 2400] [--seeds 3]

The complete takes 02_01, 85_12, 135_02 (cmu41) and HDM_bd_01-02_01_120 (hdm05), each cut to
its first ``--frames`` frames; random N(10, 5)-frame gaps over 10 % and 20 % of the samples
(``r10``, ``r20``), seeds 0-2. Prints a markdown table: RMSE per coordinate (cm) over the removed
samples each method filled, pooled over takes and seeds, the share filled (and, pooled, the RMSE
over the samples all four filled: woltring leaves the gaps Nexus's seed rule rejects), and
seconds per fill. The default fill (``auto``) blends with the blend fitted without the take's
subject (``benchmarks.blend_cv``'s folds, ``docs/results/blend-folds``): its figures are the
blend's unseen ones (the paper's network, one of its members, trained on 85, 135 and HDM bd).
Report only: it chooses nothing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks.blend_cv import fold_path
from benchmarks.harness import DATA, SUBJECTS, corrupt, eval_mask, squared_error
from mocapfill import read_motion
from mocapfill.methods import get_method

TAKES = ("c3d/cmu41/02_01.c3d", "c3d/cmu41/85_12.c3d", "c3d/cmu41/135_02.c3d", "c3d/hdm05/HDM_bd_01-02_01_120.c3d")
METHODS = ("linear", "spline", "woltring", "auto")
SUBJECT_OF = {path: subject for subject, paths in SUBJECTS.items() for path in paths}
CASES = ("r10", "r20")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=2400)
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    totals: dict[tuple[str, str], np.ndarray] = {}  # (case, method) -> Σ sq, coords, unfilled, removed, seconds, fills
    per_take: dict[tuple[str, str, str], np.ndarray] = {}
    shared: dict[tuple[str, str], np.ndarray] = {}  # over the removed samples every method filled: Σ sq, coords
    for path in TAKES:
        take = read_motion(DATA / path)
        take = take.frames(0, min(args.frames, take.n_frames))
        for case in CASES:
            for seed in range(args.seeds):
                mask = eval_mask(take, case, seed)
                gappy = corrupt(take, mask)
                results = {}
                for name in METHODS:
                    t0 = time.perf_counter()
                    params = {"blend": fold_path(SUBJECT_OF[path])} if name == "auto" else {}
                    results[name] = get_method(name, **params).fit_transform(gappy)
                    seconds = time.perf_counter() - t0
                    sq, coords, unfilled = squared_error(take, results[name].motion, mask)
                    row = np.array([sq, coords, unfilled, mask.sum(), seconds, 1.0])
                    totals[case, name] = totals.get((case, name), 0) + row
                    per_take[path, case, name] = per_take.get((path, case, name), 0) + row
                common = mask & np.logical_and.reduce([r.filled for r in results.values()])
                for name, result in results.items():
                    sq, coords, _ = squared_error(take, result.motion, common)
                    shared[case, name] = shared.get((case, name), 0) + np.array([sq, coords])

    def cell(row: np.ndarray) -> str:
        return f"{np.sqrt(row[0] / row[1]):.3f} ({100 * (1 - row[2] / row[3]):.1f} %)"

    print("| case | " + " | ".join(METHODS) + " |")
    print("|---|" + "---|" * len(METHODS))
    for case in CASES:
        print(f"| {case}, all takes | " + " | ".join(cell(totals[case, m]) for m in METHODS) + " |")
    for case in CASES:
        print(f"| {case}, all takes, samples all four filled | "
              + " | ".join(f"{np.sqrt(shared[case, m][0] / shared[case, m][1]):.3f}" for m in METHODS) + " |")
    for path in TAKES:
        for case in CASES:
            print(f"| {case}, {path.split('/')[-1][:-4]} | " + " | ".join(cell(per_take[path, case, m]) for m in METHODS) + " |")
    print()
    print("seconds per fill: " + ", ".join(
        f"{m} {sum(totals[c, m][4] for c in CASES) / sum(totals[c, m][5] for c in CASES):.3f}" for m in METHODS))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
