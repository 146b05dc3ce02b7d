"""Long gaps on whole long takes, beside the published methods that learn from the whole take.

    .venv/bin/python -m benchmarks.long_takes [--quick]

Issue #22's protocol: each long complete take of ../shared/data (85_12, 135_02, HDM bd: 24-43 s),
whole, not cut to the blend's 12 s windows; one 5 s gap in mid-take on 30 or 3 markers, seeds
11-13, the very masks of the peers' figures (``harness.peer_mask``: ``../shared/bench/gapbench.py``
cuts them; until 2026-12-24 ``evaluation.cases`` l30 and l3 did, other draws of the same protocol); RMSE per coordinate over the removed samples (cm,
mean ± s.d. over the seeds). Beside them the peers' figures from the issue
(``evaluation.published.LONG_TAKE_PEERS``, their published code).

mocapfill's rows: the members PCA, self-similarity, model averaging (``fills.averaging``,
after Tits et al.) and Tits et al. as published (``fills.tits``) alone, and the default fill with the blend fitted without the take's subject
(``docs/results/blend-folds``, from ``benchmarks.blend_cv --write``), once with the gap network
(``nn.bidir_fill``, trained on none of these subjects) and not the paper's network, and once with
both, the paper's network having trained on these three subjects (its card). Neither row is
unseen: the self-similarity member's settings were chosen on these three takes
(``benchmarks.similar_settings``), PCA's context on them too (``benchmarks.pca_context``), and
the model averaging's plain mean in place of the paper's likelihood weights
(``fills.averaging``); they are validation figures. ``--quick``: the first seed only.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.published import LONG_TAKE_PEERS
from mocapfill.evaluation.runner import score_fill
from mocapfill.methods import get_method

from .blend_cv import fold_path
from .harness import DATA, LONG_TAKES, peer_mask, recorded

CASES = ("l30", "l3")
SEEDS = (11, 12, 13)


def fills(subject: str) -> dict[str, object]:
    blend = fold_path(subject)
    return {
        "pca": get_method("pca"),
        "similar": get_method("similar"),
        "pma": get_method("pma"),
        "tits": get_method("tits"),
        UNSEEN: get_method("auto", network=None, blend=blend),
        "default (the paper's network saw the subject)": get_method("auto", blend=blend),
    }


#: The default fill that saw nothing of the take's subject but in choosing settings: the blend
#: fitted without it and the gap network (trained on none of these subjects), without the
#: paper's network.
UNSEEN = "default, blend without the subject, gap network, no LSTM"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    seeds = SEEDS[:1] if args.quick else SEEDS
    rows, seconds = {}, {}
    for rel, subject in LONG_TAKES.items():
        take = read_motion(DATA / rel)
        name = rel.rsplit("/", 1)[1].rsplit(".", 1)[0]
        for case in CASES:
            for label, method in fills(subject).items():
                t0 = time.perf_counter()
                vals = [score_fill(method, take, peer_mask(DATA / rel, case, seed)).rmse_cm for seed in seeds]
                rows[(name, case, label)] = (float(np.mean(vals)), float(np.std(vals)))
                seconds[(name, case, label)] = (time.perf_counter() - t0) / len(seeds)
    names = [rel.rsplit("/", 1)[1].rsplit(".", 1)[0] for rel in LONG_TAKES]
    labels = list(LONG_TAKE_PEERS) + list(fills("85"))
    print(f"RMSE (cm per coordinate, mean ± s.d. over seeds {', '.join(map(str, seeds))}); best of each row in bold.\n")
    print("| take (frames) | case | " + " | ".join(labels) + " |")
    print("|---|---|" + "---|" * len(labels))
    for name in names:
        for case in CASES:
            cells = [LONG_TAKE_PEERS[p][name][case] for p in LONG_TAKE_PEERS] + [rows[(name, case, m)] for m in labels[2:]]
            best = int(np.argmin([c[0] for c in cells]))
            text = [f"{m:.2f} ± {s:.2f}" for m, s in cells]
            text[best] = f"**{text[best]}**"
            print(f"| {name} | {case} | " + " | ".join(text) + " |")
    print("\nmocapfill's seconds per fill (this machine, 2 cores):")
    for name in names:
        for case in CASES:
            print(f"  {name} {case}: " + ", ".join(f"{m} {seconds[(name, case, m)]:.1f}" for m in labels[2:]))
    print(f"\nratio of the {UNSEEN} to the best published figure, l30: "
          + ", ".join(f"{name} {rows[(name, 'l30', UNSEEN)][0] / min(LONG_TAKE_PEERS[p][name]['l30'][0] for p in LONG_TAKE_PEERS):.2f}"
                      for name in names))
    return 0


if __name__ == "__main__":
    with recorded("long_takes"):
        status = main()
    raise SystemExit(status)
