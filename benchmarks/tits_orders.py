"""How many recursion orders ``tits`` takes the median of (``fills.tits.ORDERS``), chosen leaving
each subject out, then reported on the published peers' masks.

    PYTHONPATH=src OMP_NUM_THREADS=1 .venv/bin/python -m benchmarks.tits_orders [--seeds N]

Why: the published method fills the markers with the most frames seen first, and markers seen in as
many frames (the 30 of an l30 gap) in the take's order, which says nothing about the motion. A
marker filled early is a reference of those after it, so that order moves an l30 mask by several
centimetres either way (``fills.tits``'s docstring). ``orders=R`` fills the take in up to R such
orders (the file's first, then every other where there are no more than R, as the three markers of
an l3 gap, else others at random, seed 0) and keeps each sample's median over them.

Protocol: the three long complete takes (85_12, 135_02, HDM bd; one subject each), whole; the
long protocol of ``../shared/bench/gapbench.py`` (one 5 s gap on 30 or 3 markers), seeds 0 to
N - 1 (default 6), never 11-13. For each subject left out, the R of ``CANDIDATES`` with the lowest
mean RMSE over the other two subjects' masks (l30 and l3 together) is scored on the subject's own.
The shipped R is the one with the lowest mean over all three subjects' masks (what a fold
would choose with every subject to learn from); the folds' own choices say how firm it is. Then seeds 11-13, the masks of the published figures
(reported, nothing chosen on them), for R = 1 (the published order) and the shipped R, beside the
published code's figures (``../shared/bench/README.md``). RMSE per coordinate (cm) over the removed
samples; one core per fill, two fills at once; seconds per fill on this machine.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from tqdm import tqdm

from mocapfill import read_motion
from mocapfill.evaluation.published import LONG_TAKE_PEERS
from mocapfill.evaluation.runner import score_fill
from mocapfill.fills.tits import ORDERS
from mocapfill.methods import get_method

from .harness import DATA, LONG_TAKES, peer_mask, recorded

CANDIDATES = (1, 3, 6, 8)
CASES = ("l30", "l3")
REPORT_SEEDS = (11, 12, 13)


def score(rel: str, case: str, seed: int, orders: int) -> tuple[float, float]:
    """(RMSE in cm, seconds) of ``tits`` with ``orders`` on one peer mask of the take ``rel``."""
    take = read_motion(DATA / rel)
    mask = peer_mask(DATA / rel, case, seed)
    t0 = time.perf_counter()
    rmse = score_fill(get_method("tits", orders=orders), take, mask).rmse_cm
    return rmse, time.perf_counter() - t0


def run(jobs: list[tuple[str, str, int, int]], desc: str) -> dict[tuple[str, str, int, int], tuple[float, float]]:
    with ProcessPoolExecutor(2) as pool:
        futures = {job: pool.submit(score, *job) for job in jobs}
        return {job: f.result() for job, f in tqdm(futures.items(), desc=desc, unit="fill")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=6)
    args = ap.parse_args()
    seeds = range(args.seeds)
    jobs = [(rel, case, seed, r) for rel in LONG_TAKES for case in CASES for seed in seeds for r in CANDIDATES]
    found = run(jobs, "choosing")

    def mean(rels, r, case=None):
        return float(np.mean([found[(rel, c, s, r)][0] for rel in rels for c in CASES if case in (None, c)
                              for s in seeds]))

    print(f"Seeds 0-{args.seeds - 1}, mean RMSE (cm) by R, each subject's takes:\n")
    print("| take | case | " + " | ".join(f"R = {r}" for r in CANDIDATES) + " |")
    print("|---|---|" + "---|" * len(CANDIDATES))
    for rel in LONG_TAKES:
        for case in CASES:
            print(f"| {rel.rsplit('/', 1)[1][:-4]} | {case} | " + " | ".join(f"{mean([rel], r, case):.2f}" for r in CANDIDATES) + " |")
    print("\nLeaving each subject out (R chosen on the other two, l30 and l3 together):\n")
    print("| subject left out | R chosen | its RMSE, R = 1 | its RMSE, R chosen |")
    print("|---|---|---|---|")
    chosen = []
    for rel, subject in LONG_TAKES.items():
        others = [o for o in LONG_TAKES if o != rel]
        r = min(CANDIDATES, key=lambda c: mean(others, c))
        chosen.append(r)
        print(f"| {subject} | {r} | {mean([rel], 1):.2f} | {mean([rel], r):.2f} |")
    pooled = min(CANDIDATES, key=lambda c: mean(list(LONG_TAKES), c))
    print(f"\nChosen by the folds: {', '.join(map(str, chosen))}; on all three subjects: {pooled}; "
          f"shipped: fills.tits.ORDERS = {ORDERS}")
    for case in CASES:
        cost = {r: float(np.mean([found[(rel, case, s, r)][1] for rel in LONG_TAKES for s in seeds])) for r in CANDIDATES}
        print(f"Seconds per {case} fill (mean, one core, two fills at once): "
              + ", ".join(f"R = {r} {cost[r]:.1f}" for r in CANDIDATES))

    report = run([(rel, case, seed, r) for rel in LONG_TAKES for case in CASES for seed in REPORT_SEEDS
                  for r in sorted({1, ORDERS})], "reporting")
    print(f"\nThe published peers' masks (seeds {', '.join(map(str, REPORT_SEEDS))}: each seed, then the mean):\n")
    print(f"| take | case | tits, R = 1 | tits, R = {ORDERS} | Tits et al. 2018 (their code) |")
    print("|---|---|---|---|---|")
    for rel in LONG_TAKES:
        name = rel.rsplit("/", 1)[1][:-4]
        for case in CASES:
            cells = []
            for r in (1, ORDERS):
                vals = [report[(rel, case, s, r)][0] for s in REPORT_SEEDS]
                cells.append(" / ".join(f"{v:.3f}" for v in vals) + f" ({np.mean(vals):.2f})")
            peer = LONG_TAKE_PEERS["Tits 2018"][name][case][0]
            print(f"| {name} | {case} | " + " | ".join(cells) + f" | {peer:.2f} |")
    return 0


if __name__ == "__main__":
    with recorded("tits_orders"):
        status = main()
    raise SystemExit(status)
