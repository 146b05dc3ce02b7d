"""The offline gap network alone against PCA and the self-similarity fill, on subjects it never saw.

    .venv/bin/python -m benchmarks.bidir_net [--model FILE] [--quick]

The gap network (``nn.bidir_fill``, trained by ``python -m mocapfill.nn.bidir_training``) learns
from rendered CMU skeletal motion only, with subject 02 held out (its card): none of the six
subjects scored here (``harness.SUBJECTS``) is in its training motion, so each figure of it is
unseen, and nothing of it was chosen on these takes. Two protocols:

* the evaluation cases (``harness.EVAL_CASES``, seeds 0-2) on every complete take cut to 12 s,
  as ``benchmarks.blend_cv`` scores the default fill: RMSE per coordinate over the removed
  samples (cm), mean over each subject's takes, then over the six subjects;
* issue #22's long takes, whole (85_12, 135_02, HDM bd), one 5 s gap on 30 or 3 markers,
  seeds 11-13 (``benchmarks.long_takes``).

PCA and the self-similarity fill take their settings from their own benchmarks (chosen on the
long takes: validation figures there, not unseen). The self-similarity fill fills long gaps
only; its figure is over the samples it filled. The network is shown as it is and fine-tuned
on each take's own observed samples before filling it (:data:`FINE_TUNE_STEPS`, on the
long-gap cases), two fixed settings, neither chosen on these takes.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.evaluation.runner import score_fill
from mocapfill.methods import get_method
from mocapfill.nn.bidir_fill import BidirFill

from .harness import DATA, EVAL_CASES, EVAL_SEEDS, LONG_TAKES, eval_mask, recorded, takes

LONG_CASES = ("l30", "l3")
LONG_SEEDS = (11, 12, 13)
#: Fine-tuning on the take itself before filling it (nn.bidir_training.fine_tune): this many
#: steps of 8 windows, a budget of about 20-40 s a fill on this machine; scored on the long-gap
#: cases only, where the network is meant to earn its place (and to keep the run under an hour).
FINE_TUNE_STEPS = 30
FINE_TUNE_CASES = ("l3", "l30")
TUNED = f"gap network, fine-tuned on the take ({FINE_TUNE_STEPS} steps)"


def methods(model) -> dict[str, object]:
    return {"gap network": BidirFill(model=model), TUNED: BidirFill(model=model, fine_tune_steps=FINE_TUNE_STEPS),
            "pca": get_method("pca"), "similar": get_method("similar")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="shipped")
    ap.add_argument("--quick", action="store_true", help="the first seed only")
    args = ap.parse_args()
    fills = methods(args.model)
    names = list(fills)
    seeds = EVAL_SEEDS[:1] if args.quick else EVAL_SEEDS
    # (subject, case, method) -> the subject's takes' RMSEs
    cells: dict[tuple[str, str, str], list[float]] = {}
    seconds = {m: 0.0 for m in names}
    for take in takes():
        for case in EVAL_CASES:
            for seed in seeds:
                mask = eval_mask(take.motion, case, seed)
                for m, method in fills.items():
                    if m == TUNED and case not in FINE_TUNE_CASES:
                        continue
                    t0 = time.perf_counter()
                    score = score_fill(method, take.motion, mask)
                    seconds[m] += time.perf_counter() - t0
                    cells.setdefault((take.subject, case, m), []).append(score.rmse_cm)
    subjects = list(dict.fromkeys(s for s, _, _ in cells))
    print(f"Evaluation cases on the complete takes cut to 12 s, seeds {', '.join(map(str, seeds))}: RMSE per "
          "coordinate (cm) over the removed samples, mean over the subject's takes; best of each row in bold.\n")
    print("| subject | case | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for case in EVAL_CASES:
        for subject in subjects + ["mean of the six"]:
            group = [subject] if subject in subjects else subjects
            vals = [float(np.mean([np.nanmean(cells[(s, case, m)]) for s in group])) if (group[0], case, m) in cells
                    else np.nan for m in names]
            best = int(np.nanargmin(vals))
            text = [f"{v:.3f}" if np.isfinite(v) else "" for v in vals]
            text[best] = f"**{text[best]}**"
            print(f"| {subject} | {case} | " + " | ".join(text) + " |")
    print("\nseconds in all: " + ", ".join(f"{m} {s:.0f}" for m, s in seconds.items()))
    long_seeds = LONG_SEEDS[:1] if args.quick else LONG_SEEDS
    print(f"\nThe long takes, whole, one 5 s gap (seeds {', '.join(map(str, long_seeds))}; mean ± s.d.):\n")
    print("| take | case | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for rel in LONG_TAKES:
        take = read_motion(DATA / rel)
        name = rel.rsplit("/", 1)[1].rsplit(".", 1)[0]
        for case in LONG_CASES:
            vals = {m: [score_fill(fills[m], take, case_mask(take, case, s)).rmse_cm for s in long_seeds] for m in names}
            best = min(names, key=lambda m: np.mean(vals[m]))
            text = [("**{}**" if m == best else "{}").format(f"{np.mean(vals[m]):.2f} ± {np.std(vals[m]):.2f}")
                    for m in names]
            print(f"| {name} | {case} | " + " | ".join(text) + " |")
    return 0


if __name__ == "__main__":
    with recorded("bidir_net"):
        status = main()
    raise SystemExit(status)
