"""The self-similarity member with a corpus: other takes of the same marker set searched beside
the take's own frames (``SimilarFill(corpus=...)``, ``mocapfill fill --corpus``).

    .venv/bin/python -m benchmarks.similar_corpus [--quick]

The long validation takes (``harness.LONG_TAKES``: 85_12, 135_02, HDM bd), one 5 s gap on 30 or 3
markers (``evaluation.cases`` l30, l3), seeds 11-13, in two settings:

- **whole take, other performers' takes as the corpus**: the take whole (24-43 s); the corpus
  every complete take of the other five subjects (``harness.SUBJECTS``, whole);
- **12 s of the take, the performer's other moments as the corpus**: the take's first
  ``harness.WINDOW_S`` seconds; the corpus the rest of the same take (as a lab's other takes of
  the same performer and marker set would be).

Rows: the member alone and the default fill (the blend fitted without the subject, the gap
network, which trained on no marker take, and not the paper's LSTM, which trained on these
subjects), each without and with the corpus. RMSE per coordinate over the removed samples (cm,
mean ± s.d. over the seeds), and the seconds per fill. ``--quick``: the first seed only.
Figures: ``docs/experiments/similar_corpus.md``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.evaluation.runner import score_fill
from mocapfill.methods import get_method

from .blend_cv import fold_path
from .harness import DATA, LONG_TAKES, SUBJECTS, WINDOW_S, recorded

CASES = ("l30", "l3")
SEEDS = (11, 12, 13)


def corpus_without(subject: str) -> list:
    return [read_motion(DATA / rel) for s, rels in SUBJECTS.items() if s != subject for rel in rels]


def fills(subject: str, corpus: list) -> dict[str, object]:
    settings = {"network": None, "blend": fold_path(subject)}
    return {
        "similar": get_method("similar"),
        "similar + corpus": get_method("similar", corpus=corpus),
        "default": get_method("auto", **settings),
        "default + corpus": get_method("auto", corpus=corpus, **settings),
    }


def settings():
    """(setting, take name, subject, the take to fill, its corpus)."""
    for rel, subject in LONG_TAKES.items():
        take = read_motion(DATA / rel)
        name = rel.rsplit("/", 1)[1].rsplit(".", 1)[0]
        yield "whole take, other performers' takes as the corpus", name, subject, take, corpus_without(subject)
        n = int(round(WINDOW_S * take.rate))
        yield "12 s, the performer's other moments as the corpus", name, subject, take.frames(0, n), \
            [take.frames(n, take.n_frames)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    seeds = SEEDS[:1] if args.quick else SEEDS
    rows, seconds, labels = {}, {}, []
    for setting, name, subject, take, corpus in settings():
        for case in CASES:
            for label, method in fills(subject, corpus).items():
                t0 = time.perf_counter()
                vals = [score_fill(method, take, case_mask(take, case, seed)).rmse_cm for seed in seeds]
                rows[(setting, name, case, label)] = (float(np.mean(vals)), float(np.std(vals)))
                seconds[(setting, label)] = seconds.get((setting, label), 0.0) + (time.perf_counter() - t0) / len(seeds)
                labels = list(dict.fromkeys(labels + [label]))
    print(f"RMSE (cm per coordinate, mean ± s.d. over seeds {', '.join(map(str, seeds))})")
    for setting in dict.fromkeys(k[0] for k in rows):
        names = list(dict.fromkeys(k[1] for k in rows if k[0] == setting))
        print(f"\n**{setting}**\n\n| take | case | " + " | ".join(labels) + " |\n|---|---|" + "---|" * len(labels))
        for name in names:
            for case in CASES:
                print(f"| {name} | {case} | " + " | ".join(
                    "{:.2f} ± {:.2f}".format(*rows[(setting, name, case, m)]) for m in labels) + " |")
        for case in CASES:
            print(f"\nmean over the takes, {case}: " + ", ".join(
                f"{m} {np.mean([rows[(setting, n, case, m)][0] for n in names]):.3f}" for m in labels))
        print("\nseconds per fill (this machine, 2 cores): " + "; ".join(
            f"{m} {seconds[(setting, m)] / (len(names) * len(CASES)):.1f}" for m in labels))
    return 0


if __name__ == "__main__":
    with recorded("similar_corpus"):
        code = main()
    raise SystemExit(code)
