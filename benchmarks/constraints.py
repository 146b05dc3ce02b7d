"""The default fill's distance constraints (``ensemble.constraints``): the blend with and without them.

    .venv/bin/python -m benchmarks.constraints

Every complete take of the six subjects (``harness.takes``, 12 s) on the evaluation cases
(``harness.EVAL_CASES`` x ``EVAL_SEEDS``), and the long validation takes whole
(``harness.LONG_TAKES``) with one 5 s gap on 3 or 30 markers (``evaluation.cases`` l3, l30, seeds
11-13), each filled by the default fill with the blend fitted without its subject
(``docs/results/blend-folds``) and the shipped network (which trained on subjects 85, 135 and
HDM bd). Per case the mean over takes and seeds of the RMSE per coordinate (cm) over the removed
samples, as ``benchmarks.blend_cv`` reports (its figures are the "before" column: the blend's
own), before and after the constraints, per subject and over all; and the seconds the
constraints added. Figures: ``docs/experiments/constraints.md``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.ensemble.auto import AutoFill
from mocapfill.ensemble.blend import blend
from mocapfill.ensemble.blend_model import BlendModel

from .blend_cv import fold_path
from .harness import DATA, EVAL_CASES, EVAL_SEEDS, LONG_TAKES, corrupt, eval_mask, recorded, squared_error, takes

LONG_CASES = ("l3", "l30")
LONG_SEEDS = (11, 12, 13)


def jobs():
    """(subject, take name, case label, complete take, mask)."""
    for take in takes():
        for case in EVAL_CASES:
            for seed in EVAL_SEEDS:
                yield take.subject, take.name, case, take.motion, eval_mask(take.motion, case, seed)
    for rel, subject in LONG_TAKES.items():
        motion = read_motion(DATA / rel)
        for case in LONG_CASES:
            for seed in LONG_SEEDS:
                yield subject, Path(rel).stem, f"long {case}", motion, case_mask(motion, case, seed)


def main() -> None:
    scores: dict[tuple[str, str, str], list[float]] = {}
    seconds = {False: 0.0, True: 0.0}
    for subject, name, case, motion, mask in jobs():
        model = BlendModel.load(fold_path(subject))
        estimates = AutoFill(blend=model).estimate(corrupt(motion, mask))
        for on in (False, True):
            t0 = time.perf_counter()
            filled = blend(estimates, model, edges="fill", constrained=on).motion
            seconds[on] += time.perf_counter() - t0
            sse, n, _ = squared_error(motion, filled, mask)
            for group in (subject, "all"):
                scores.setdefault((group, case, "constrained" if on else "blend"), []).append(np.sqrt(sse / n))
    groups = list(dict.fromkeys(g for g, _, _ in scores))
    cases = list(dict.fromkeys(c for _, c, _ in scores))
    print("Mean RMSE per coordinate (cm) over takes and seeds, the default fill with the blend fitted without "
          "the take's subject: before -> after the distance constraints\n")
    print("| subject | " + " | ".join(cases) + " |\n|---|" + "---|" * len(cases))
    for g in groups:
        cells = []
        for c in cases:
            if (g, c, "blend") in scores:
                a, b = np.mean(scores[(g, c, "blend")]), np.mean(scores[(g, c, "constrained")])
                cells.append(f"{a:.3f} -> {b:.3f}")
            else:
                cells.append("–")
        print(f"| {'**all**' if g == 'all' else g} | " + " | ".join(cells) + " |")
    print(f"\nseconds in the second stage over all fills: {seconds[False]:.1f} without, {seconds[True]:.1f} with "
          "the constraints")


if __name__ == "__main__":
    with recorded("constraints"):
        main()
