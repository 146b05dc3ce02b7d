"""The self-similarity fill's settings (``fills.similar``), compared on long validation takes.

    .venv/bin/python -m benchmarks.similar_settings

On the long validation takes (85_12, 135_02, HDM bd: 24-43 s, whole; never the development take
85_02), one 5 s gap on 30 markers (``evaluation.cases`` l30), seeds 11-13: the mean RMSE (cm)
over the removed samples for the shipped settings and each one changed: the visible markers'
Gaussian weight (``weight_scale``, mm), the neighbours averaged, the smoothing's s.d. (s).
"""

from __future__ import annotations

import time

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.evaluation.runner import score_fill
from mocapfill.methods import get_method

from .harness import DATA, LONG_TAKES, recorded

SEEDS = (11, 12, 13)
VARIANTS = {
    "shipped": {},
    "weight_scale 120": {"weight_scale": 120.0},
    "weight_scale 300": {"weight_scale": 300.0},
    "neighbours 4": {"neighbours": 4},
    "neighbours 16": {"neighbours": 16},
    "no smoothing": {"smooth_s": 0.0},
    "smooth_s 0.02": {"smooth_s": 0.02},
    "smooth_s 0.08": {"smooth_s": 0.08},
    "no marker weights": {"weight_scale": 1e9},
}


def main() -> int:
    takes = [read_motion(DATA / rel) for rel in LONG_TAKES]
    names = [rel.rsplit("/", 1)[1].rsplit(".", 1)[0] for rel in LONG_TAKES]
    print("| settings | " + " | ".join(names) + " | mean | s per fill |")
    print("|---|" + "---|" * (len(names) + 2))
    for label, params in VARIANTS.items():
        per_take, t0, n = [], time.perf_counter(), 0
        for take in takes:
            vals = [score_fill(get_method("similar", **params), take, case_mask(take, "l30", s)).rmse_cm for s in SEEDS]
            per_take.append(float(np.mean(vals)))
            n += len(vals)
        print(f"| {label} | " + " | ".join(f"{v:.2f}" for v in per_take)
              + f" | {np.mean(per_take):.2f} | {(time.perf_counter() - t0) / n:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    with recorded("similar_settings"):
        status = main()
    raise SystemExit(status)
