"""How much of a long take each gap's PCA should learn from (the pca fill's ``context_s``).

    .venv/bin/python -m benchmarks.pca_context

On the long validation takes (85_12, 135_02, HDM_bd: 24-43 s; never the test take 85_02),
cases r20, l3 and l30 (evaluation.cases), 2 seeds: RMSE (cm) over the removed samples and
the fill's time, for each gap learning from the whole take or from the frames within
10 or 5 s of it.
"""

from __future__ import annotations

import time

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.evaluation.runner import score_fill
from mocapfill.fills.pca import PCAFill

from .harness import DATA, LONG_TAKES, recorded



def main() -> int:
    takes = [read_motion(DATA / rel) for rel in LONG_TAKES]
    print(f"{'context':<12}" + "".join(f"{c:>8}" for c in ("r20", "l3", "l30")) + f"{'seconds':>10}")
    for context in (None, 10.0, 5.0):
        row, seconds = [], 0.0
        for case in ("r20", "l3", "l30"):
            vals = []
            for take in takes:
                for seed in (0, 1):
                    t0 = time.perf_counter()
                    vals.append(score_fill(PCAFill(context_s=context), take, case_mask(take, case, seed)).rmse_cm)
                    seconds += time.perf_counter() - t0
            row.append(np.mean(vals))
        label = "whole take" if context is None else f"{context:g} s"
        print(f"{label:<12}" + "".join(f"{v:>8.3f}" for v in row) + f"{seconds:>10.1f}", flush=True)
    return 0


if __name__ == "__main__":
    with recorded("pca_context"):
        status = main()
    raise SystemExit(status)
