"""The default fill's distance constraints (``fill.constraints``): their strength per kind of gap
fitted and cross-validated, leaving one subject out.

    .venv/bin/python -m benchmarks.constraints [--write]

Two sets of gaps on the six subjects' complete takes (``harness.takes``, 12 s) and on the long
validation takes whole (``harness.LONG_TAKES``, one 5 s gap on 3 or 30 markers, l3 and l30):

- **fitting gaps**: the evaluation cases at seeds ``FIT_SEEDS`` (long takes: ``LONG_FIT_SEEDS``).
  Each is filled by the default fill with the blend fitted without its subject
  (``docs/results/blend-folds``), once per strength of ``fill.constraints.STRENGTHS``, and the
  squared error is summed per kind of gap (``fill.constraints.SHAPE``) and subject;
- **scored gaps**: the cases every report gives (``harness.EVAL_CASES`` x ``EVAL_SEEDS``; long
  takes seeds 11-13), other gaps than the fitting ones.

For each subject the strengths are fitted on the other five subjects' fitting gaps
(``fill.constraints.fit_constraints``) and score that subject's scored gaps, against the blend
unconstrained and with every strength 1 (the constraints as the previous commit ran them). The
network is the shipped one (trained on subjects 85, 135 and HDM bd). Per case the mean over takes
and seeds of the RMSE per coordinate (cm) over the removed samples. ``--write`` writes the folds
to ``docs/results/constraint-folds`` (for the benchmarks that fill a subject's takes without it)
and the strengths fitted on all six subjects to ``src/mocapfill/data/models/constraints.json``.
Figures: ``docs/experiments/constraints.md``. The fills are cached under ``.cache/constraints``,
keyed by the package's code and the blend folds.
"""

from __future__ import annotations

import argparse
import hashlib
import pickle
import subprocess
import sys
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.fill.auto import AutoFill
from mocapfill.fill.blend import BlendModel, blend
from mocapfill.fill.constraints import (SHAPE, STRENGTHS, ConstraintModel, fit_constraints,
                                        shipped_constraints_path)

from .blend_cv import FOLDS as BLEND_FOLDS
from .blend_cv import fold_path
from .harness import DATA, DOCS, EVAL_CASES, EVAL_SEEDS, ROOT, LONG_TAKES, corrupt, eval_mask, recorded, takes

LONG_CASES = ("l3", "l30")
LONG_SEEDS = (11, 12, 13)
#: seeds of the fitting gaps: other gaps than the scored ones
FIT_SEEDS = (3, 4)
LONG_FIT_SEEDS = (14, 15)
CACHE = ROOT / ".cache" / "constraints"
FOLDS = DOCS / "results" / "constraint-folds"


def constraint_fold_path(subject: str) -> Path:
    """The strengths fitted without ``subject``'s takes."""
    return FOLDS / f"without-{subject.replace(' ', '_')}.json"


def jobs(seeds: tuple[int, ...], long_seeds: tuple[int, ...]):
    """(subject, take name, case label, seed, complete take, mask)."""
    for take in takes():
        for case in EVAL_CASES:
            for seed in seeds:
                yield take.subject, take.name, case, seed, take.motion, eval_mask(take.motion, case, seed)
    for rel, subject in LONG_TAKES.items():
        motion = read_motion(DATA / rel)
        for case in LONG_CASES:
            for seed in long_seeds:
                yield subject, Path(rel).stem, f"long {case}", seed, motion, case_mask(motion, case, seed)


def per_kind_sse(estimates, filled, truth, mask) -> tuple[np.ndarray, np.ndarray]:
    """(*SHAPE) Σ squared error (cm²) of the removed samples by their gap's kind, and the
    coordinates it sums."""
    gaps = estimates.gaps
    kind = np.full(mask.shape, -1)
    pt, fr, _ = gaps.samples(mask.shape)
    cells = gaps.kinds[:, 0] * SHAPE[1] + gaps.kinds[:, 1]
    kind[fr, pt] = np.repeat(cells, gaps.stops - gaps.starts)
    e = (filled.positions[mask] * filled.scale_to_mm() - truth.positions[mask] * truth.scale_to_mm()) / 10.0
    ok = np.isfinite(e).all(axis=1) & (kind[mask] >= 0)
    size = SHAPE[0] * SHAPE[1]
    return (np.bincount(kind[mask][ok], (e[ok] ** 2).sum(axis=1), minlength=size).reshape(SHAPE),
            3 * np.bincount(kind[mask][ok], minlength=size).reshape(SHAPE))


def squared(filled, truth, mask) -> tuple[float, int]:
    e = (filled.positions[mask] * filled.scale_to_mm() - truth.positions[mask] * truth.scale_to_mm()) / 10.0
    ok = np.isfinite(e).all(axis=1)
    return float((e[ok] ** 2).sum()), int(3 * ok.sum())


@lru_cache(maxsize=1)
def cache_key() -> str:
    """The package's code and the blend folds: what the cached fills depend on."""
    h = hashlib.sha256()
    for path in sorted((ROOT / "src" / "mocapfill").rglob("*.py")) + sorted(BLEND_FOLDS.glob("*.json")):
        h.update(path.name.encode() + path.read_bytes())
    h.update((ROOT / "src/mocapfill/data/models/lstm-cmu41.pt").read_bytes())
    return h.hexdigest()[:12]


def cached(name: str, compute):
    path = CACHE / cache_key() / f"{name}.pkl"
    if path.exists():
        return pickle.loads(path.read_bytes())
    value = compute()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(value))
    return value


def fitting_data() -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
    """Per subject and case, (*SHAPE, len(STRENGTHS)) Σ squared error (cm²) of its fitting gaps
    per strength, and (*SHAPE) the coordinates summed."""
    def compute():
        out: dict[str, np.ndarray] = {}
        for subject, name, case, seed, motion, mask in jobs(FIT_SEEDS, LONG_FIT_SEEDS):
            model = BlendModel.load(fold_path(subject))
            estimates = AutoFill(blend=model).estimate(corrupt(motion, mask))
            sse, n = zip(*[per_kind_sse(estimates, blend(estimates, model, edges="fill",
                                                         constraints=ConstraintModel.uniform(s)).motion, motion, mask)
                           for s in STRENGTHS])
            before = out.get((subject, case), (0, 0))
            out[(subject, case)] = (before[0] + np.stack(sse, axis=-1), before[1] + n[0])
            print(f"  fitting gaps: {name} {case} seed {seed}", file=sys.stderr, flush=True)
        return out
    return cached("fitting-by-case", compute)


def scored_estimates():
    """The scored gaps' first-stage estimates, with what scoring needs."""
    def compute():
        out = []
        for subject, name, case, seed, motion, mask in jobs(EVAL_SEEDS, LONG_SEEDS):
            model = BlendModel.load(fold_path(subject))
            out.append((subject, name, case, seed, AutoFill(blend=model).estimate(corrupt(motion, mask)), mask))
            print(f"  scored gaps: {name} {case} seed {seed}", file=sys.stderr, flush=True)
        return out
    return cached("scored", compute)


def groups_without(fitting, subject: str | None) -> np.ndarray:
    """(groups, *SHAPE, len(STRENGTHS)): the fitting gaps' errors per subject and case, less
    ``subject``'s."""
    return np.stack([v[0] for (s, _), v in fitting.items() if s != subject])


def pooled_rule(sse: np.ndarray) -> ConstraintModel:
    """The alternative fit_constraints was chosen against: each kind the strength with the least
    error pooled over the groups (strength 1 for a kind without samples)."""
    total = sse.sum(axis=0)
    best = np.argmin(total, axis=-1)
    best[total.sum(axis=-1) == 0] = STRENGTHS.index(1.0)
    return ConstraintModel(np.asarray(STRENGTHS)[best])


def choose_rule(fitting, subjects) -> None:
    """How fit_constraints' rule was chosen: each rule fitted without a subject, scored on that
    subject's fitting gaps (never the scored ones), per case the geometric mean over subjects of
    the squared error relative to strength 1."""
    one = STRENGTHS.index(1.0)
    cases = list(dict.fromkeys(c for _, c in fitting))
    print("Choosing the fit's rule on the fitting gaps, leaving one subject out: squared error relative to "
          "strength 1, geometric mean over the held-out subjects, per case (and the worst subject and case)\n")
    print("| rule | " + " | ".join(cases) + " | mean | worst |\n|---|" + "---|" * (len(cases) + 2))
    for label, rule in (("each kind's least pooled error", pooled_rule), ("fit_constraints (shipped)", fit_constraints)):
        rel = {}
        for s in subjects:
            chosen = np.searchsorted(STRENGTHS, rule(groups_without(fitting, s)).strength)
            for (subject, case), (sse, _) in fitting.items():
                if subject == s and sse[..., one].sum() > 0:
                    rel[(s, case)] = np.take_along_axis(sse, chosen[..., None], -1).sum() / sse[..., one].sum()
        per_case = [np.exp(np.mean([np.log(r) for (_, c), r in rel.items() if c == case])) for case in cases]
        (ws, wc), worst = max(rel.items(), key=lambda kv: kv[1])
        print(f"| {label} | " + " | ".join(f"{v:.3f}" for v in per_case)
              + f" | {np.exp(np.mean(np.log(per_case))):.3f} | {worst:.3f} ({ws}, {wc}) |")
    print()


def card(fitting: dict[str, np.ndarray], subjects) -> dict:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=ROOT).stdout.strip()
    return {"commit": commit, "fitted_on": sorted(subjects), "cases": list(EVAL_CASES) + [f"long {c}" for c in LONG_CASES],
            "seeds": list(FIT_SEEDS), "long_seeds": list(LONG_FIT_SEEDS), "strengths": list(STRENGTHS),
            "cross_validated": "docs/experiments/constraints.md (leave one subject out)",
            "refit": ".venv/bin/python -m benchmarks.constraints --write"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true", help="write the folds and the shipped strengths")
    args = parser.parse_args()
    fitting = fitting_data()
    subjects = list(dict.fromkeys(s for s, _ in fitting))
    folds = {s: fit_constraints(groups_without(fitting, s)) for s in subjects}
    choose_rule(fitting, subjects)
    scores: dict[tuple[str, str, str], list[float]] = {}
    seconds = dict.fromkeys(("blend", "strength 1", "fitted"), 0.0)
    # the takes cut to 12 s, and the long ones whole (85_12 is both)
    truths = {(t.name, False): t.motion for t in takes()} | {(Path(rel).stem, True): read_motion(DATA / rel)
                                                              for rel in LONG_TAKES}
    for subject, name, case, seed, estimates, mask in scored_estimates():
        model = BlendModel.load(fold_path(subject))
        for label, strengths in (("blend", ConstraintModel.uniform(0.0)), ("strength 1", ConstraintModel.uniform(1.0)),
                                 ("fitted", folds[subject])):
            t0 = time.perf_counter()
            filled = blend(estimates, model, edges="fill", constraints=strengths).motion
            seconds[label] += time.perf_counter() - t0
            sse, n = squared(filled, truths[(name, case.startswith("long"))], mask)
            for group in (subject, "all"):
                scores.setdefault((group, case, label), []).append(np.sqrt(sse / n))
    groups = list(dict.fromkeys(g for g, _, _ in scores))
    cases = list(dict.fromkeys(c for _, c, _ in scores))
    print("Mean RMSE per coordinate (cm) over takes and seeds of the scored gaps, the default fill with the blend "
          "fitted without the take's subject: unconstrained / every strength 1 / the strengths fitted without the "
          "subject\n")
    print("| subject | " + " | ".join(cases) + " |\n|---|" + "---|" * len(cases))
    for g in ["all"] + [g for g in groups if g != "all"]:
        cells = []
        for c in cases:
            if (g, c, "blend") in scores:
                cells.append(" / ".join(f"{np.mean(scores[(g, c, lab)]):.3f}" for lab in ("blend", "strength 1", "fitted")))
            else:
                cells.append("–")
        print(f"| {'**all**' if g == 'all' else g} | " + " | ".join(cells) + " |")
    total = sum(v[0] for v in fitting.values())
    counts = sum(v[1] for v in fitting.values())
    shipped = fit_constraints(groups_without(fitting, None), card(fitting, subjects))
    print("\nThe strengths fitted on all six subjects (rows: gap length bins of fill.kinds.GAP_KINDS, to 50 ms, "
          "125 ms, 0.34 s, 0.84 s, 2.5 s, longer; columns: share of the other markers missing, under 10 %, "
          "10-30 %, over 30 %), with the fitting samples' RMSE (cm) unconstrained -> at the strength chosen:\n")
    print("| length | crowd < 10 % | 10-30 % | > 30 % |\n|---|---|---|---|")
    for i in range(SHAPE[0]):
        row = []
        for j in range(SHAPE[1]):
            sse = total[i, j]
            k = STRENGTHS.index(float(shipped.strength[i, j]))
            row.append(f"{shipped.strength[i, j]:g}" + (f" ({np.sqrt(sse[0] / counts[i, j]):.2f} -> "
                                                         f"{np.sqrt(sse[k] / counts[i, j]):.2f})"
                                                         if counts[i, j] else " (no samples)"))
        print(f"| {i} | " + " | ".join(row) + " |")
    print("\nPer fold (without each subject):\n")
    for s in subjects:
        print(f"- without {s}: " + "; ".join(" ".join(f"{v:g}" for v in r) for r in folds[s].strength))
    print(f"\nseconds in the second stage over the scored fills: {seconds['blend']:.1f} unconstrained, "
          f"{seconds['strength 1']:.1f} at strength 1, {seconds['fitted']:.1f} fitted")
    if args.write:
        FOLDS.mkdir(parents=True, exist_ok=True)
        for s, m in folds.items():
            ConstraintModel(m.strength, {**card(fitting, [x for x in subjects if x != s]), "fold_without": s}
                            ).save(constraint_fold_path(s))
        shipped.save(shipped_constraints_path())
    return 0


if __name__ == "__main__":
    with recorded("constraints"):
        code = main()
    raise SystemExit(code)
