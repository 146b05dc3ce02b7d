"""Fit the default fill's blend and cross-validate it, leaving one subject out at a time.

    .venv/bin/python -m benchmarks.blend_cv [--baseline FILE ...] [--write]

Per complete take (``harness.takes``: six subjects), the members fill the training patterns
(``corruption.training_masks``) and the evaluation cases (``harness.EVAL_CASES`` x EVAL_SEEDS);
the first stage's output is cached under ``.cache/blend-cv`` (keyed by the package's fill
code), the second stage is cheap. For each subject, the blend is fitted on the other five
subjects' training gaps (its ridge strength and sharpness chosen by cross-validation among
those five) and scores that subject's evaluation cases: those figures are the cross-validated
ones. The paper's network trained on subjects 85, 135 and HDM bd (its card): its error model
never learns from their gaps. The gap network (``bidir``) trained on rendered CMU motion of none
of the six subjects: its errors are learned from all. ``--write`` fits the shipped blend on all six subjects and writes
``src/mocapfill/data/models/blend.json``, its card ``blend.md`` and ``docs/default-fill-cv.md``.

``--baseline FILE`` (from ``benchmarks.score_default``, e.g. an older version of the fill run
on the same gaps) adds that fill's figures for comparison. Blends compared (``--variants``):
the fitted ridge model with every feature; fitted without the bursts pattern; on a second draw
of the random patterns too; without the probes' features; with them for the members that fill
gap by gap only (spline, PCA, rigid: the others' probes are whole fills of the take); without
the disagreement features; without the members' own measures; and a kind table (each member's mean
log error per kind of gap in the training gaps, the hand-set fill's kind of model, with no
evidence from the take). Each member alone is shown too, over the gaps it filled.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from mocapfill.ensemble.auto import AutoFill
from mocapfill.ensemble.blend_model import FEATURES
from mocapfill.ensemble.blend_fit import SHARPNESSES, TrainingGaps, blended_sse, fit_blend, training_gaps
from mocapfill.shipped import BLEND, shipped
from mocapfill.fill.kinds import GAP_KINDS
from mocapfill.corruption import PATTERNS, TRAINING_PATTERNS, training_masks

# the fingerprint stored in the card, which tests/test_shipped.py recomputes from the package
from mocapfill.evaluation.fingerprints import blend_fingerprint as fingerprint

from .harness import DOCS, EVAL_CASES, EVAL_SEEDS, ROOT, corrupt, eval_mask, takes

CACHE = ROOT / ".cache" / "blend-cv"
#: The blends fitted without each subject (written by --write)
FOLDS = DOCS / "results" / "blend-folds"


def fold_path(subject: str) -> Path:
    return FOLDS / f"without-{subject.replace(' ', '_')}.json"
#: Subjects whose takes trained the shipped network (its model card): the network's error
#: model learns nothing from their gaps, and their figures with the network are not unseen.
NETWORK_SUBJECTS = {"85", "135", "HDM bd"}


NOT_FIRST_STAGE = ("blend.py", "constraints.py", "causal.py", "causal_pca.py", "online.py", "streaming.py",
                   "bidir_training.py", "bidir_windows.py")


def code_key() -> str:
    """A hash of the first stage's code (the members, the probes, the features) and the network:
    what the cached estimates came from. ``ensemble/blend.py`` is left out, so that refitting
    the second stage reuses them (clear the cache after changing its ``training_gaps``), with
    the second stage's distance constraints (``ensemble/constraints.py``), which the fitted gaps'
    errors do not include, the online fills (``fill/causal.py``, ``fill/causal_pca.py``,
    ``ensemble/online.py``) and the
    LSTM's streaming step (``nn/streaming.py``), which the first stage never runs, and the gap
    network's training (``nn/bidir_training.py``, ``nn/bidir_windows.py``): the first stage reads the shipped weights,
    hashed with the paper's network's."""
    h = hashlib.sha256()
    src = ROOT / "src" / "mocapfill"
    paths = [p for p in sorted(src.rglob("*.py")) if p.parent.name in ("fill", "nn") and p.name not in NOT_FIRST_STAGE]
    paths += [src / name for name in ("corruption.py", "geometry.py", "gaps.py", "motion.py")]
    for path in paths:  # the code, not its comments and docstrings
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            body = getattr(node, "body", None)
            if isinstance(body, list) and body and isinstance(body[0], ast.Expr) \
                    and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
                node.body = body[1:] or [ast.Pass()]
        h.update(ast.dump(tree).encode())
    for model in ("lstm-cmu41.pt", "bidir-cmu41.pt"):
        h.update((ROOT / "src/mocapfill/data/models" / model).read_bytes())
    return h.hexdigest()[:12]


def gaps_for(take, label: str, seed: int, mask: np.ndarray, key: str) -> TrainingGaps:
    path = CACHE / key / f"{take.name}-{label}-{seed}.npz"
    if path.is_file():
        return TrainingGaps.load(path)
    estimates = AutoFill().estimate(corrupt(take.motion, mask))
    data = training_gaps(estimates, take.motion, mask)
    path.parent.mkdir(parents=True, exist_ok=True)
    data.save(path)
    print(f"  estimated {take.name} {label} {seed}", file=sys.stderr, flush=True)
    return data


def drop(data: TrainingGaps, names: tuple[str, ...]) -> TrainingGaps:
    """The same gaps with the named features unknown (NaN), for the ablations; ``member:feature``
    for one member's only."""
    f = data.features.copy()
    for name in names:
        member, _, feature = name.rpartition(":")
        rows = [k for k, m in enumerate(data.members) if not member or m == member]
        f[rows, :, FEATURES.index(feature)] = np.nan
    return replace(data, features=f)


PROBE_FEATURES = ("log_kind_probe_cm", "kind_probe_weight")
SECOND_DRAWS = ("random10@1", "random60@1")
#: name -> (features left out, training patterns left out)
VARIANTS = {
    "fitted": ((), SECOND_DRAWS),
    "without bursts": ((), ("bursts",) + SECOND_DRAWS),
    "two draws of random gaps": ((), ()),
    "no probes": (PROBE_FEATURES, SECOND_DRAWS),
    "probes of per-gap members": (tuple(f"{m}:{f}" for m in ("kalman", "pattern", "lstm") for f in PROBE_FEATURES),
                                  SECOND_DRAWS),
    "no disagreement": (("log_disagreement_cm", "log_spread_cm"), SECOND_DRAWS),
    "no measures": (("log_measure_cm", "log_length_over_seen"), SECOND_DRAWS),
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, action="append", default=[])
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS))
    ap.add_argument("--key", help="the cache's key (default: code_key() of this checkout)")
    args = ap.parse_args()
    key = args.key or code_key()
    all_takes = takes()
    train, train_groups, train_patterns, train_excluded = [], [], [], set()
    evals = []  # (take, case, seed, data)
    for take in all_takes:
        draws = [(0, pattern, mask) for pattern, mask in training_masks(take.motion, patterns=PATTERNS)]
        draws += [(1, pattern, mask) for pattern, mask in training_masks(take.motion, (1,), ("random10", "random60"))]
        for seed, pattern, mask in draws:
            if take.subject in NETWORK_SUBJECTS:
                train_excluded.add(len(train))
            train.append(gaps_for(take, pattern, seed, mask, key))
            train_groups.append(take.subject)
            train_patterns.append(pattern if seed == 0 else f"{pattern}@{seed}")
        for case in EVAL_CASES:
            for seed in EVAL_SEEDS:
                evals.append((take, case, seed, gaps_for(take, case, seed, eval_mask(take.motion, case, seed), key)))
    subjects = sorted(set(train_groups), key=train_groups.index)
    results: dict[str, dict[tuple[str, str, int], tuple[float, int]]] = {}
    models = {}
    for variant in args.variants:
        names, patterns = VARIANTS[variant]
        tr = [drop(d, names) for d in train]
        results[variant] = {}
        for subject in subjects:
            idx = [i for i, g in enumerate(train_groups) if g != subject and train_patterns[i] not in patterns]
            model = fit_blend([tr[i] for i in idx], [train_groups[i] for i in idx],
                              excluded={"lstm": {j for j, i in enumerate(idx) if i in train_excluded}})
            models[(variant, subject)] = model
            for take, case, seed, data in evals:
                if take.subject != subject:
                    continue
                d = drop(data, names)
                pred = {m: model.expected_log_rms(m, d.features[k]) for k, m in enumerate(d.members) if m in model.coefficients}
                results[variant][(take.name, case, seed)] = blended_sse([d], [pred], model.sharpness)
        print(variant, {s: round(models[(variant, s)].sharpness, 2) for s in subjects}, flush=True)
    results["kind table"] = {}  # the hand-set fill's kind of model: a member's mean log error per kind of gap
    for subject in subjects:
        idx = [i for i, g in enumerate(train_groups) if g != subject and train_patterns[i] in TRAINING_PATTERNS]
        table, sharp = kind_table([train[i] for i in idx], {j for j, i in enumerate(idx) if i in train_excluded})
        for take, case, seed, data in evals:
            if take.subject == subject:
                results["kind table"][(take.name, case, seed)] = blended_sse([data], [table(data)], sharp)
    # members alone: the oracle best member per case (a bound no blend is held to) is not shown;
    # each member's own RMSE is
    member_rows = {}
    for take, case, seed, data in evals:
        for k, m in enumerate(data.members):
            ok = data.available[k]
            member_rows.setdefault(m, {})[(take.name, case, seed)] = (float(data.gram[ok, k, k].sum()),
                                                                      int(3 * data.lengths[ok].sum()), float(ok.mean()))
    baselines = {}
    for path in args.baseline:
        d = json.loads(path.read_text())
        baselines[path.stem] = {(r["take"], r["case"], r["seed"]): (r["sse_cm2"], r["n"]) for r in d["rows"]}
    table = report(all_takes, results, baselines, member_rows)
    print(table)
    if args.write:
        keep = [i for i, p in enumerate(train_patterns) if p in TRAINING_PATTERNS]
        model = fit_blend([train[i] for i in keep], [train_groups[i] for i in keep],
                          excluded={"lstm": {j for j, i in enumerate(keep) if i in train_excluded}},
                          card=card(all_takes, subjects, results, baselines, key))
        model.save(shipped(BLEND))
        (shipped(BLEND).with_suffix(".md")).write_text(model_card(model, table))
        (DOCS / "default-fill-cv.md").write_text(doc(table))
        FOLDS.mkdir(parents=True, exist_ok=True)
        for subject in subjects:  # for benchmarks.default_fill: each subject's take filled without it
            models[("fitted", subject)].save(fold_path(subject))
    return 0


def kinds_of(data: TrainingGaps) -> np.ndarray:
    """(gaps, 4) GapKinds.kind of each gap, from its features."""
    f = data.features[0]
    seconds = np.exp(f[:, FEATURES.index("log_seconds")])
    return GAP_KINDS.kinds(seconds * GAP_KINDS.reference_rate, GAP_KINDS.reference_rate, f[:, FEATURES.index("crowd")],
                           f[:, FEATURES.index("seen")], f[:, FEATURES.index("edge")] > 0)


def kind_table(train: list[TrainingGaps], excluded: set[int]):
    """A member's weighted mean log RMSE per kind of gap (else over all its gaps) on ``train``,
    and the sharpness that blends ``train`` best with it."""
    sums: dict = {}
    for i, d in enumerate(train):
        y = d.log_rmse
        for k, m in enumerate(d.members):
            if m == "lstm" and i in excluded:
                continue
            for kind, v, w, ok in zip(map(tuple, kinds_of(d)), y[k], d.lengths, d.available[k]):
                if ok:
                    for key in ((m, kind), (m, None)):
                        slot = sums.setdefault(key, [0.0, 0.0])
                        slot[0] += w * v
                        slot[1] += w

    def predict(d: TrainingGaps) -> dict[str, np.ndarray]:
        kinds = [tuple(k) for k in kinds_of(d)]
        out = {}
        for m in d.members:
            if (m, None) in sums:
                out[m] = np.array([(lambda s: s[0] / s[1])(sums.get((m, k), sums[(m, None)])) for k in kinds])
        return out

    preds = [predict(d) for d in train]
    sharp = min(SHARPNESSES, key=lambda s: blended_sse(train, preds, s)[0])
    return predict, sharp


def rmse(rows: dict, keys) -> float:
    vals = [np.sqrt(rows[k][0] / rows[k][1]) for k in keys if k in rows and rows[k][1] > 0]
    return float(np.mean(vals)) if vals else float("nan")


def report(all_takes, results, baselines, member_rows) -> str:
    """Markdown: per case, mean RMSE (cm) over seeds and takes, per subject and over all."""
    lines = []
    cols = list(results) + list(baselines) + sorted(member_rows)
    head = "| subject | case | " + " | ".join(cols) + " |"
    lines += [head, "|" + "---|" * (2 + len(cols))]
    by_subject: dict[str, list[str]] = {}
    for take in all_takes:
        by_subject.setdefault(take.subject, []).append(take.name)
    for subject, names in list(by_subject.items()) + [("all", [t.name for t in all_takes])]:
        for case in EVAL_CASES:
            keys = [(n, case, s) for n in names for s in EVAL_SEEDS]
            cells = [f"{rmse(r, keys):.3f}" for r in results.values()]
            cells += [f"{rmse(r, keys):.3f}" for r in baselines.values()]
            cells += [f"{rmse(member_rows[m], keys):.3f}" for m in sorted(member_rows)]
            lines.append(f"| {subject} | {case} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def card(all_takes, subjects, results, baselines, key) -> dict:
    def git(*a):
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout.strip()

    out = {"fitted_by": "python -m benchmarks.blend_cv --write", "commit": git("describe", "--always", "--dirty"),
           "code_key": key, "subjects": subjects,
           "takes": [f"{t.subject}: {t.name} ({t.motion.n_frames} frames at {t.motion.rate:g} Hz)" for t in all_takes],
           "training_patterns": f"{', '.join(TRAINING_PATTERNS)}: corruption.training_masks, seed 0",
           "network_not_learned_from": sorted(NETWORK_SUBJECTS), "fingerprint": fingerprint()}
    cv = {}
    for case in EVAL_CASES:
        keys = [(t.name, case, s) for t in all_takes for s in EVAL_SEEDS]
        cv[case] = {"fitted_loso": round(rmse(results["fitted"], keys), 4)} if "fitted" in results else {}
        for name, rows in baselines.items():
            cv[case][name] = round(rmse(rows, keys), 4)
    out["cv_rmse_cm_mean_over_takes"] = cv
    return out


def model_card(model, table: str) -> str:
    c = model.card
    return f"""# The default fill's blend (`blend.json`)

Fitted by `{c.get('fitted_by')}` at commit {c.get('commit')} (fill code {c.get('code_key')}).

- **What it is.** Per member of the default fill, a ridge regression of its log RMSE (cm) on a
  gap from the gap's features (`mocapfill.ensemble.blend_model.FEATURES`, columns `design`), the variance
  s² of its log RMSE about that prediction (out of fold: {', '.join(f'{m} {v:.2f}' for m, v in model.variance.items())}),
  and the blend's sharpness β = {model.sharpness:g} (weights ∝ exp(-2β (μ + s²)), μ + s² the
  log of the RMS error to expect); ridge strength
  {c.get('ridge_strength')} (chosen from {c.get('strength_chosen_from')} by leave-one-subject-out
  cross-validation, as β from {c.get('sharpness_chosen_from')}).
- **Data.** Gaps simulated ({c.get('training_patterns')}) in the complete takes of six subjects:
  {'; '.join(c.get('takes', []))}. {c.get('training_gaps')} gaps. The network's error model
  learns nothing from subjects {', '.join(c.get('network_not_learned_from', []))}, on which it
  was trained.
- **Version.** Blend file format {model.to_dict()['version']}; features as listed in the file.
- **Scores.** Leave-one-subject-out: each subject's evaluation cases blended by a model fitted
  on the other five (RMSE per coordinate, cm, mean over takes and seeds 0-2):

{table}

Subject 85 (85_02, 85_12) and, with the network, 135 and HDM bd are not unseen by the
network: it trained on 85_12, 135_02 and HDM_bd. 85_02 is a development take.

Refit on a lab's own complete takes: `mocapfill fit-blend TAKES... -o blend.json`, then
`mocapfill fill --blend blend.json`.
"""


def doc(table: str) -> str:
    return f"""# The default fill, cross-validated across subjects

Generated by `.venv/bin/python -m benchmarks.blend_cv --write` (see its docstring). RMSE per
coordinate (cm) over the removed samples, mean over the subject's takes (cut to their first
12 s) and seeds 0-2. Cases: r20, r30 random N(10, 5)-frame gaps over 20 or 30 % of the samples; l3, l30 one
5 s gap mid-take on 3 or 30 markers; rec the gaps of a recording with real occlusions
(numediart_03_rolling). Columns: the fitted blend and its ablations, each fitted without the
subject it scores (the kind table: each member's mean log error per kind of gap, the hand-set
fill's kind of model); baselines from `benchmarks.score_default` where given
(`default-fill-a18cae8`, `docs/results/default-fill-a18cae8.json`: the hand-set default fill this
one replaced, commit a18cae8, on the same
gaps; its σ tables and settings were chosen on these takes, so its figures are not
cross-validated); each member alone, over the gaps it filled (the rigid fill fills few of the
long gaps: its column is not comparable).

{table}
"""


if __name__ == "__main__":
    raise SystemExit(main())
