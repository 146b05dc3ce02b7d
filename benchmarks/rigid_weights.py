"""Should the rigid fill weigh its donors by how steady their distance to the marker is?

    .venv/bin/python -m benchmarks.rigid_weights [--seeds 2]

``RigidFill(steady_mm=e)`` weighs each donor in the best-fit rotation by 1 / (sd² + e²), sd (mm)
the spread of its distance to the marker over the take; None weighs them equally, as before.
Validation takes of benchmarks/pca_align.py (02_01, HDM_dg, 810-frame crops of 85_12, 135_02,
HDM_bd, the held-out rendered motions; never 85_02); cases l3, l30, r20 (evaluation.cases) and
random N(60, 30)-frame gaps over 10 %. RMSE per coordinate (cm) over the removed samples the
rigid fill filled (the weights do not change which ones), mean over seeds, per take; then the
mean, the median, and on how many takes each setting beats equal weights.

Its figures: ``docs/experiments/rigid_weights.md``.
"""

from __future__ import annotations

import argparse

import numpy as np

from mocapfill.fills.rigid import RigidFill

from .pca_align import rmse_over_filled, validation_takes
from .harness import recorded

VARIANTS = {"equal": None, "0.1 mm": 0.1, "0.5 mm": 0.5, "1 mm": 1.0, "2 mm": 2.0}
CASES = ("l3", "l30", "r20", "N(60,30)")


def compare(variants: dict, make, cases, seeds: int, label: str) -> None:
    """Per validation take, the rigid fill ``make(setting)`` for each variant (name -> setting)
    on each case; then per case the mean, the median and on how many takes each variant beats
    or loses to the first one."""
    scores: dict[tuple[str, str], list[float]] = {}
    for name, take in validation_takes():
        line = f"{name:<26}"
        for case in cases:
            for variant, setting in variants.items():
                errors = [rmse_over_filled(make(setting), take, case, seed) for seed in range(seeds)]
                scores.setdefault((case, variant), []).append(float(np.nanmean(errors)) if np.isfinite(errors).any()
                                                             else np.nan)
                line += f" {case} {variant} {scores[(case, variant)][-1]:.2f}"
        print(line, flush=True)
    print()
    print(f"{'case':<10}{label:<14}{'mean':>8}{'median':>8}{'better':>8}{'worse':>8}")
    first = next(iter(variants))
    for case in cases:
        before = np.array(scores[(case, first)])
        for variant in variants:
            v = np.array(scores[(case, variant)])
            print(f"{case:<10}{variant:<14}{np.nanmean(v):>8.3f}{np.nanmedian(v):>8.3f}"
                  f"{int((v < before - 1e-9).sum()):>8}{int((v > before + 1e-9).sum()):>8}")


def run(variants: dict, make, cases, label: str) -> int:
    """The command line of a rigid-fill comparison (``--seeds``), then ``compare``."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2)
    compare(variants, make, cases, ap.parse_args().seeds, label)
    return 0


def main() -> int:
    return run(VARIANTS, lambda steady: RigidFill(steady_mm=steady), CASES, "weights")


if __name__ == "__main__":
    with recorded("rigid_weights"):
        status = main()
    raise SystemExit(status)
