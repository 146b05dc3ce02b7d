"""The causal fill's donor prior (``fills.causal.SPREAD_PER_MM``): how much a pair's distance is
expected to vary per mm of distance before the take has shown it, chosen leaving one subject out.

    .venv/bin/python -m benchmarks.causal_prior

The causal fill carries a missing marker by the seen markers whose distance to it varied least
so far. Where a take starts still, every pair has been steady and the spread alone cannot tell
the marker's own segment from the other foot; the prior (``fills.causal.expected_spread``: the
spread seen and ``per_mm`` times the distance, in quadrature) then prefers the nearest. Each
value is run as ``CausalFill(spread_per_mm=...)`` (the online default's causal member is the
same code as a stream) on the six subjects' complete takes cut to 12 s (``harness.takes``) with
the evaluation's gaps r20, l3, l30 and rec (``harness.eval_mask``), seeds 0-9 (a 3-marker case
is three gaps a seed: ten seeds, not three). For each subject the value is the one with the
least sum over the cases of log RMSE pooled over the other five subjects, and the subject is
scored with it: RMSE per coordinate (cm) over the removed samples the fill fills, pooled over
the subject's takes and seeds. Figures: ``docs/experiments/causal_prior.md``.
"""

from __future__ import annotations

import numpy as np

from mocapfill.fills.causal import SPREAD_PER_MM, CausalFill

from .harness import corrupt, eval_mask, recorded, squared_error, takes

VALUES = (0.0, 0.003, 0.01, 0.03)
CASES = ("r20", "l3", "l30", "rec")
SEEDS = tuple(range(10))


def rmse(total: np.ndarray) -> float:
    return float(np.sqrt(total[0] / total[1]))


def main() -> int:
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    sums: dict[tuple[str, str, float], np.ndarray] = {}
    for take in takes():
        for case in CASES:
            for seed in SEEDS:
                mask = eval_mask(take.motion, case, seed)
                gappy = corrupt(take.motion, mask)
                for value in VALUES:
                    filled = CausalFill(spread_per_mm=value).transform(gappy).motion
                    sq, coords, _ = squared_error(take.motion, filled, mask)
                    sums.setdefault((take.subject, case, value), np.zeros(2))[:] += (sq, coords)
        print(f"{take.name}: done", flush=True)
    subjects = list(dict.fromkeys(t.subject for t in takes()))

    def pooled(case: str, value: float, among) -> np.ndarray:
        return sum(sums[(s, case, value)] for s in among)

    print(f"\nRMSE per coordinate (cm), each value on every subject (pooled over takes and seeds {SEEDS[0]}-{SEEDS[-1]})\n")
    print(f"| subject | case | {' | '.join(f'{v:g}' for v in VALUES)} |\n|---|---|{'---|' * len(VALUES)}")
    for s in subjects:
        for case in CASES:
            print(f"| {s} | {case} | {' | '.join(f'{rmse(sums[(s, case, v)]):.3f}' for v in VALUES)} |")
    print("\nLeave one subject out: the value chosen on the other five (least Σ over the cases of log pooled RMSE), "
          "the subject scored with it, against no prior\n")
    print(f"| subject | chosen | {' | '.join(f'{c} (none -> chosen)' for c in CASES)} |\n|---|---|{'---|' * len(CASES)}")
    held = {case: np.zeros(2) for case in CASES}
    none = {case: np.zeros(2) for case in CASES}
    for s in subjects:
        others = [o for o in subjects if o != s]
        chosen = min(VALUES, key=lambda v: sum(np.log(rmse(pooled(c, v, others))) for c in CASES))
        for case in CASES:
            held[case] += sums[(s, case, chosen)]
            none[case] += sums[(s, case, 0.0)]
        print(f"| {s} | {chosen:g} | "
              + " | ".join(f"{rmse(sums[(s, c, 0.0)]):.3f} -> {rmse(sums[(s, c, chosen)]):.3f}" for c in CASES) + " |")
    print(f"| **pooled** | | {' | '.join(f'{rmse(none[c]):.3f} -> {rmse(held[c]):.3f}' for c in CASES)} |")
    best = min(VALUES, key=lambda v: sum(np.log(rmse(pooled(c, v, subjects))) for c in CASES))
    print(f"\non all six the choice is {best:g}; shipped (fills.causal.SPREAD_PER_MM): {SPREAD_PER_MM:g}")
    return 0


if __name__ == "__main__":
    with recorded("causal_prior"):
        status = main()
    raise SystemExit(status)
