"""How far do the per-gap measures (PCA's predictability, the rigidity) under- or overrate
the fills' errors on long gaps, as the gap grows against the frames its marker is seen?

    .venv/bin/python benchmarks/measure_calibration.py [--json rows.json]

The default fill weighs PCA's and the rigid fill's estimate of a long gap by a measure taken
on the take (``PCAFill.predictability_``: the marker predicted from the gap's donors at the
frames it is seen, held out; ``RigidFill.rigidity_``: how rigid the marker and its donors
are there). Both see the frames around the gap, not the gap: the longer the gap against
those frames, the further its poses are from any they saw, and the less a short gap's fill,
joined to the samples at its ends, errs. This script fills validation takes' long gaps (41
frames or more) with PCA and the rigid fill alone and fits, per method, over the cases with
few markers missing (l3, g100, g200, g300; take_probes.py's first and long sets, 2 seeds):

    log(actual RMSE / measure) = c + β log(gap length / frames the marker is seen)

``fill.auto.MEASURE_SLOPES`` holds the β (the c stay with the measures' scales, which were
chosen on how the blend fills, not on this fit). l30 is printed apart: there most donors are
missing with the marker, and the rigid fill's ratio does not grow with the gap (β ≈ 0).

Measured (1334 gaps, 430 and 394 with a measure and an estimate in the few-marker cases),
with the rigid fill that places the marker by its donors' shape on long gaps
(``fill.rigid.placed_by_shape``); before it, the rigid rows were c -0.13, β 0.45 (0.40, 0.44)
and on l30 c 0.51, β -0.03:

| method | cases | gaps | c | β | β first set | β long set |
|---|---|---|---|---|---|---|
| pca | l3, g100-g300 | 430 | 0.36 | 0.62 | 0.63 | 0.48 |
| rigid | l3, g100-g300 | 394 | -0.47 | 0.46 | 0.48 | 0.43 |
| pca | l30 | 794 | 0.02 | 0.45 | 0.67 | 0.12 |
| rigid | l30 | 339 | -0.05 | 0.29 | 0.34 | 0.03 |

The shape-placed rigid fill errs less against the same rigidity measure (c -0.13 -> -0.47, a
factor of 0.71), at the same growth with the gap.

Validation takes only (take_probes.py's ``takes`` and ``long_takes``), never 85_02.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from take_probes import case_mask, long_takes, takes  # noqa: E402

from mocapfill.corruption import apply_mask  # noqa: E402
from mocapfill.fill.pca import PCAFill  # noqa: E402
from mocapfill.fill.rigid import RigidFill  # noqa: E402
from mocapfill.gaps import runs  # noqa: E402

CASES = ("l3", "g100", "g200", "g300", "l30")
FEW_MARKERS = ("l3", "g100", "g200", "g300")
MEASURES = {"pca": (PCAFill, "predictability_"), "rigid": (RigidFill, "rigidity_")}


def gap_rows(set_name: str, take_list, seeds=(0, 1)) -> list[dict]:
    """One row per long gap: its length, the frames its marker is seen, and per method the
    measure and the fill's RMSE over the gap (mm; None where there is none)."""
    rows = []
    for take_name, take, _ in take_list():
        truth = take.in_units("mm").positions
        for case in CASES:
            for seed in seeds:
                mask = case_mask(take, case, seed)
                if mask is None:
                    continue
                gappy = take.with_positions(apply_mask(take.positions, mask)).in_units("mm")
                fitted = {}
                for name, (cls, _) in MEASURES.items():
                    method = cls(edges="fill")
                    fitted[name] = (method, method.fit([gappy]).transform(gappy).motion.positions)
                for p in range(take.n_points):
                    for a, b in runs(mask[:, p]):
                        if b - a < 41:
                            continue
                        row = dict(set=set_name, take=take_name, case=case, seed=seed, length=b - a,
                                   seen=int((~gappy.missing[:, p]).sum()))
                        for name, (method, est) in fitted.items():
                            value = getattr(method, MEASURES[name][1]).get((p, a))
                            row[name] = None if value is None or not np.isfinite(value) or value <= 0 else float(value)
                            gap = est[a:b, p]
                            row[name + "_rmse"] = (float(np.sqrt(np.mean((gap - truth[a:b, p]) ** 2)))
                                                   if np.isfinite(gap).all() else None)
                        rows.append(row)
        print(f"filled {take_name}", flush=True)
    return rows


def fit(rows: list[dict], name: str) -> tuple[float, float, int]:
    """(c, β, gaps) of log(RMSE / measure) = c + β log(length / seen), least squares."""
    usable = [r for r in rows if r[name] and r[name + "_rmse"] and r["seen"] > 0]
    if len(usable) < 3:
        return float("nan"), float("nan"), len(usable)
    y = np.log([r[name + "_rmse"] / r[name] for r in usable])
    x = np.log([r["length"] / r["seen"] for r in usable])
    (c, beta), *_ = np.linalg.lstsq(np.column_stack([np.ones_like(x), x]), y, rcond=None)
    return float(c), float(beta), len(usable)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", type=Path, help="also write the per-gap rows here")
    args = ap.parse_args()
    rows = gap_rows("first", takes) + gap_rows("long", long_takes)
    if args.json:
        args.json.write_text(json.dumps(rows))
    print(f"\n{len(rows)} gaps\n\n| method | cases | gaps | c | β | β first set | β long set |\n|---|---|---|---|---|---|---|")
    for cases, label in ((FEW_MARKERS, "l3, g100-g300"), (("l30",), "l30")):
        for name in MEASURES:
            chosen = [r for r in rows if r["case"] in cases]
            c, beta, n = fit(chosen, name)
            per_set = [fit([r for r in chosen if r["set"] == s], name)[1] for s in ("first", "long")]
            print(f"| {name} | {label} | {n} | {c:.2f} | {beta:.2f} | {per_set[0]:.2f} | {per_set[1]:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
