"""The default fill against every other fill, on the classical-fill issue's protocol.

    .venv/bin/python -m benchmarks.default_fill          # writes docs/default-fill.md and .csv

Cases r20, l3, l30 (evaluation.cases) and rec: the gaps of a real recording with occlusions
(c3d/real-gaps/numediart_03_rolling, 68 markers at 175 Hz, 23 % missing; a random window as
long as the take and a random recorded marker for each of the take's markers,
``corruption.recorded_gaps``; a marker the window misses throughout is left whole);
3 seeds. The default fill of a take of one of the blend's six subjects uses the blend fitted
without that subject (``benchmarks.blend_cv --write``: ``docs/results/blend-folds``), so its
figures are cross-validated; the rendered motions (subjects 13 and 14, held out of the
paper's network's training, but not of the gap network's: it trained on 13 and chose its weights
on 14) use the shipped blend, which never saw them. Takes: 85_02, a development
take (its subject's 85_12 trained the network); the MOTEK ballet clip (trc/other, another lab,
41 CMU markers at 30 fps, 100 frames), which the network cannot fill (trained at 120 Hz); the
network's validation takes (02_01, HDM_dg: it early-stopped on them); rendered motions held out
of the paper's network's training. Besides every fill as it ships, the two closest to the published
methods they extend (``AS_PUBLISHED``), and per take the fills ahead of the default one.
"""

from __future__ import annotations

import csv

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.runner import fill_and_score
from mocapfill.methods import get_method
from mocapfill.ensemble.auto import AutoFill
from mocapfill.shipped import LSTM, shipped
from mocapfill.nn.network_fill import NetworkFill
from mocapfill.fills.pca import PCAFill
from mocapfill.fills.rigid import RigidFill
from mocapfill.nn.modelfile import load_model
from mocapfill.synth.corpus import render_corpus

from .blend_cv import fold_path
from .harness import DATA, ROOT, EVAL_CASES as CASES
from .harness import eval_mask as mask_for

#: What saw the rendered motions' subjects: neither the paper's network nor the blend; the gap
#: network (nn.bidir_training) trained on subject 13's motion and chose its weights on 14's.
RENDERED_SEEN_BY = {"13": "the gap network trained on its subject", "14": "the gap network's validation subject"}

METHODS = ("auto", "lstm", "lstm online", "spline", "rigid", "kalman", "pca", "pattern", "similar", "pma", "linear",
           "rigid, ends", "pca, lab frame")
# The two fills closest to the published methods they extend: the rigid fill with the marker's
# place interpolated between the gap's ends (gapfill's rigid body) and PCA in the lab frame
# (Gløersen & Federolf's R2 with its published defaults).
AS_PUBLISHED = {"rigid, ends": lambda: RigidFill(shape_kernel=None), "pca, lab frame": lambda: PCAFill(aligned=False)}
TARGETS = {"r20": 0.85, "l3": 1.6, "l30": 15.0}
BEST_PUBLISHED = {"r20": "0.88 (Tits 2018, observed-marker centre); spline 1.07", "l3": "1.64 (rigid body)",
                  "l30": "31 (Burke)"}


def main() -> int:
    model = load_model(shipped(LSTM))
    # (name, take, the blend's subject: the blend for it was fitted without it; None: never saw it)
    takes = [("85_02 (development take: its subject trained the network)", read_motion(DATA / "c3d/cmu41/85_02.c3d"), "85"),
             ("MOTEK ballet, 30 fps (blend cross-validated)", read_motion(DATA / "trc/other/MOTEK_ballet_reduced.trc"),
              "MOTEK ballet"),
             ("02_01 (network validation; blend cross-validated)", read_motion(DATA / "c3d/cmu41/02_01.c3d"), "02"),
             ("HDM_dg (network validation; blend cross-validated)", read_motion(DATA / "c3d/hdm05/HDM_dg_06-03_03_120.c3d"),
              "HDM dg")]
    takes += [(f"rendered {n.split(':')[1]} ({RENDERED_SEEN_BY[n.split(':')[1][:2]]})", m.frames(0, 1200), None)
              for n, m in render_corpus(DATA) if n in ("daz:13_11", "daz:14_04", "daz:14_37")]
    blend_of = {name: (fold_path(subject) if subject else None) for name, _, subject in takes}
    takes = [(name, take) for name, take, _ in takes]
    take_name = ""

    def make(name):
        if name == "auto":
            return AutoFill(network=model, blend=blend_of[take_name])
        if name.startswith("lstm"):
            return NetworkFill(model, online=name.endswith("online"))
        if name in AS_PUBLISHED:
            return AS_PUBLISHED[name]()
        return get_method(name)

    rows, paired = [], []  # paired: (take, case, method, its RMSE, auto's RMSE) over the samples it filled
    for take_name, truth in takes:
        mm = truth.positions * truth.scale_to_mm()
        for case in CASES:
            outputs = {}  # (method, seed) -> filled positions (mm)
            for name in METHODS:
                if name.startswith("lstm") and abs(truth.rate - model.rate) > 1e-6:
                    rows.append((take_name, case, name, float("nan"), float("nan"), 0.0))
                    continue
                scores = []
                for seed in range(3):
                    score, outputs[(name, seed)] = fill_and_score(make(name), truth, mask_for(truth, case, seed))
                    scores.append(score)
                rows.append((take_name, case, name, float(np.mean([s.rmse_cm for s in scores])),
                             float(np.std([s.rmse_cm for s in scores])), float(np.mean([s.filled for s in scores]))))
                print(f"{take_name:22s} {case:4s} {name:12s} {rows[-1][3]:7.2f} cm  filled {rows[-1][5]:.3f}",
                      flush=True)
            for name in METHODS[1:]:
                if not 0 < next(r for r in rows if r[:3] == (take_name, case, name))[5] < 0.995:
                    continue
                own, auto = [], []
                for seed in range(3):
                    mask = mask_for(truth, case, seed)
                    done = mask & np.isfinite(outputs[(name, seed)]).all(axis=2)
                    if done.any():
                        own.append(np.sqrt(np.mean((outputs[(name, seed)][done] - mm[done]) ** 2)) / 10)
                        auto.append(np.sqrt(np.mean((outputs[("auto", seed)][done] - mm[done]) ** 2)) / 10)
                if own:
                    paired.append((take_name, case, name, float(np.mean(own)), float(np.mean(auto))))
    with open(ROOT / "docs/default-fill.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["take", "case", "method", "rmse_cm_mean", "rmse_cm_sd", "filled"])
        w.writerows([(t, c, m, f"{a:.3f}", f"{b:.3f}", f"{f:.4f}") for t, c, m, a, b, f in rows])
    lines = ["# The default fill against the others", "",
             "Generated by `.venv/bin/python -m benchmarks.default_fill`. Cases of the classical-fill issue "
             "(`evaluation.cases`): r20 random N(10, 5)-frame gaps over 20 % of the samples; l3, l30 one mid-take "
             "gap of 5 s (the take's length less 1 s if shorter) on 3 or 30 markers; rec the gaps of a recording with real occlusions "
             "(numediart_03_rolling, 23 % missing: a window as long as the take, a random recorded marker per marker, "
             "`corruption.recorded_gaps`; one missing throughout left whole). RMSE per coordinate (cm) over "
             "the removed samples, mean ± s.d. of 3 seeds; the share filled where below 100 %; – where the "
             "method cannot fill the take (the network at another frame rate).", ""]
    for take_name, _ in takes:
        lines += [f"## {take_name}", "", "| case | " + " | ".join(METHODS) + " |", "|---|" + "---|" * len(METHODS)]
        for case in CASES:
            cells = []
            for name in METHODS:
                r = next(r for r in rows if r[0] == take_name and r[1] == case and r[2] == name)
                cells.append("–" if not np.isfinite(r[3]) else
                             f"{r[3]:.2f} ± {r[4]:.2f}" + (f" ({100 * r[5]:.0f} %)" if r[5] < 0.995 else ""))
            lines.append(f"| {case} | " + " | ".join(cells) + " |")
        if take_name.startswith("85_02"):
            lines += ["", "Targets on 85_02 (issue 7) and the best published figures (classical-fill issue):", "",
                      "| case | target | best published | default fill |", "|---|---|---|---|"]
            for case in TARGETS:
                r = next(r for r in rows if r[0] == take_name and r[1] == case and r[2] == "auto")
                ok = "met" if r[3] <= TARGETS[case] else "not met"
                lines.append(f"| {case} | ≤ {TARGETS[case]:g} | {BEST_PUBLISHED[case]} | {r[3]:.2f} ({ok}) |")
        pairs = [q for q in paired if q[0] == take_name]
        if pairs:
            lines += ["", "Where a method fills only part of the gaps, its RMSE and the default fill's over the same "
                      "samples (the ones that method filled), mean of the 3 seeds:", "",
                      "| case | method | that method | default fill |", "|---|---|---|---|"]
            lines += [f"| {c} | {m} | {a:.2f} | {b:.2f} |" for _, c, m, a, b in pairs]
        ahead = [(c, m, a, b) for _, c, m, a, b in pairs if a < b]
        for case in CASES:
            auto = next(r for r in rows if r[:3] == (take_name, case, "auto"))[3]
            ahead += [(case, r[2], r[3], auto) for r in rows if r[0] == take_name and r[1] == case and r[2] != "auto"
                      and r[5] >= 0.995 and r[3] < auto]
        lines += ["", "Ahead of the default fill (over the samples each fills): " +
                  ("; ".join(f"{c} {m} {a:.2f} against {b:.2f}" for c, m, a, b in ahead) if ahead else "none") + "."]
        lines.append("")
    (ROOT / "docs/default-fill.md").write_text("\n".join(lines) + "\n")
    print("wrote docs/default-fill.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
