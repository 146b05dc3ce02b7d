"""Choose the default fill's blend_within on validation takes (never on the test take 85_02).

    .venv/bin/python benchmarks/choose_blend.py [--model M] [--weights W]

For each candidate factor (1: take the best method for each kind of gap; larger: blend the
methods within that factor of the best σ; inf: blend all by 1/σ²), the default fill's RMSE
on the cases r20, l3 and l30 (evaluation.cases) of the validation takes, 2 seeds; the
factor with the lowest mean relative error (each case's error over the best factor's for
that case, so that the long gaps' centimetres do not outweigh the short gaps') wins.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from mocapfill import read_motion  # noqa: E402
from mocapfill.evaluation.cases import case_mask  # noqa: E402
from mocapfill.evaluation.runner import score_fill  # noqa: E402
from mocapfill.fill.auto import AutoFill, Weights  # noqa: E402
from mocapfill.nn.modelfile import load_model  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
TAKES = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d", "c3d/hdm05/HDM_bd_01-02_01_120.c3d"]
FACTORS = (1.0, 1.25, 1.5, 2.0, float("inf"))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default=str(ROOT / "src/mocapfill/data/models/lstm-cmu41.pt"))
    ap.add_argument("--weights", default=str(ROOT / "src/mocapfill/data/models/auto-weights.json"))
    args = ap.parse_args()
    weights = Weights.from_dict(json.loads(Path(args.weights).read_text()))
    model = load_model(args.model)
    takes = []
    for rel in TAKES:
        t = read_motion(DATA / rel)
        # the long HDM_bd take: an 8 s crop, so the long-gap cases resemble a short take's
        takes.append((Path(rel).stem, t.frames(600, 1560) if t.n_frames > 2000 else t))
    rows = {}
    for factor in FACTORS:
        errs = {}
        for case in ("r20", "l3", "l30"):
            vals = []
            for name, take in takes:
                for seed in (10, 11):
                    fill = AutoFill(model=model, weights=weights, blend_within=factor)
                    vals.append(score_fill(fill, take, case_mask(take, case, seed)).rmse_cm)
            errs[case] = float(np.mean(vals))
        rows[factor] = errs
        print(f"blend_within {factor:>5}: " + "  ".join(f"{c} {v:.3f}" for c, v in errs.items()), flush=True)
    # scale-free: each case's error over the best factor's error for that case, averaged
    best_per_case = {c: min(r[c] for r in rows.values()) for c in rows[FACTORS[0]]}
    score = {f: float(np.mean([r[c] / best_per_case[c] for c in r])) for f, r in rows.items()}
    for f, v in score.items():
        print(f"blend_within {f:>5}: mean relative error {v:.3f}")
    print(f"best on validation: {min(score, key=score.get)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
