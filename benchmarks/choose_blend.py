"""Choose the default fill's blend factors (``fill.auto.BLEND_WITHIN``, one per crowd bin) on
validation takes, never on the test take 85_02.

    .venv/bin/python benchmarks/choose_blend.py [--model M] [--weights W] [--no-rigidity]

Per crowd bin (share of the other markers missing during the gap: < 10 %, 10-30 %, 30 % or
more), the factor f blends the candidates whose σ is within f of the best one (1: the best
alone; inf: all by 1/σ²). Every combination of factors is scored on the cases r3, r20, r30,
l3 and l30 (evaluation.cases; r3 = random N(10, 5)-frame gaps over 3 % of the samples, the
sparse gaps of a good take) of the validation takes, 2 seeds; the combination with the
lowest mean relative error (each case's RMSE over the best combination's for that case, so
that the long gaps' centimetres do not outweigh the short gaps') wins. The methods'
estimates and σ do not depend on the factors, so each take and gap pattern is filled once and
only the blend is redone per combination.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from mocapfill import read_motion  # noqa: E402
from mocapfill.evaluation.cases import case_mask  # noqa: E402
from mocapfill.evaluation.corruption import apply_mask, random_gaps  # noqa: E402
from mocapfill.fill.auto import BLEND_WITHIN, AutoFill, Weights  # noqa: E402
from mocapfill.nn.modelfile import load_model  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
TAKES = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d", "c3d/hdm05/HDM_bd_01-02_01_120.c3d"]
FACTORS = (1.0, 1.5, 2.0, 3.0, float("inf"))
CASES = ("r3", "r20", "r30", "l3", "l30")


class _Cached(AutoFill):
    """AutoFill that keeps the estimates and σ of its first transform (same take, same gaps)."""

    def transform(self, motion):
        if not hasattr(self, "_estimates"):
            return super().transform(motion)
        from mocapfill.fill.base import FillMethod

        return FillMethod.transform(self, motion)


def mask_for(take, case: str, seed: int) -> np.ndarray:
    if case == "r3":
        elig = ~take.missing & take.fillable[None, :]
        return random_gaps(take.n_frames, take.n_points, 0.03, np.random.default_rng(seed), eligible=elig)
    return case_mask(take, case, seed)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default=str(ROOT / "src/mocapfill/data/models/lstm-cmu41.pt"))
    ap.add_argument("--weights", default=str(ROOT / "src/mocapfill/data/models/auto-weights.json"))
    ap.add_argument("--no-rigidity", dest="rigidity", action="store_false",
                    help="weigh long gaps' rigid estimates by the σ of their kind of gap, as before RigidFill.rigidity_")
    args = ap.parse_args()
    weights = Weights.from_dict(json.loads(Path(args.weights).read_text()))
    model = load_model(args.model)
    takes = []
    for rel in TAKES:
        t = read_motion(DATA / rel)
        # the long HDM_bd take: an 8 s crop, so the long-gap cases resemble a short take's
        takes.append(t.frames(600, 1560) if t.n_frames > 2000 else t)
    combos = list(itertools.product(FACTORS, repeat=3))
    errors = {c: {case: [] for case in CASES} for c in combos}
    for take in takes:
        truth = take.in_units("mm").positions
        for case in CASES:
            for seed in (10, 11):
                mask = mask_for(take, case, seed)
                gappy = take.with_positions(apply_mask(take.positions, mask))
                fill = _Cached(model=model, weights=weights, rigidity=args.rigidity)
                for combo in combos:
                    fill.blend_within = combo
                    out = fill.transform(gappy).motion.in_units("mm").positions
                    e = (out[mask] - truth[mask]) / 10.0
                    errors[combo][case].append(float(np.sqrt(np.nanmean(e**2))))
        print(f"filled {take.n_frames}-frame take", flush=True)
    mean = {c: {case: float(np.mean(v)) for case, v in d.items()} for c, d in errors.items()}
    best_case = {case: min(m[case] for m in mean.values()) for case in CASES}
    score = {c: float(np.mean([m[case] / best_case[case] for case in CASES])) for c, m in mean.items()}
    ranked = sorted(score, key=score.get)
    print(f"{'factors (crowd < 10 %, 10-30 %, >= 30 %)':<44}" + "".join(f"{c:>8}" for c in CASES) + f"{'rel. err':>10}")
    for c in ranked[:8] + [tuple(BLEND_WITHIN)] if tuple(BLEND_WITHIN) not in ranked[:8] else ranked[:8]:
        print(f"{str(c):<44}" + "".join(f"{mean[c][case]:>8.3f}" for case in CASES) + f"{score[c]:>10.3f}")
    print(f"best on validation: {ranked[0]} (now in fill.auto.BLEND_WITHIN: {tuple(BLEND_WITHIN)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
