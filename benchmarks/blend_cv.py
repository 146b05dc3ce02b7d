"""Fit the default fill's blend and cross-validate it, leaving one subject out at a time.

    .venv/bin/python -m benchmarks.blend_cv [--baseline FILE ...] [--write]

Every complete take (``harness``: six subjects) at two lengths, whole and cut to its first 12 s
(a take of 12 s or less is both): the first stage (every candidate member, the two networks
included: ``FIRST_STAGE``) fills the training patterns (``corruption.training_masks``) and the
evaluation cases (``harness.EVAL_CASES`` x EVAL_SEEDS); its output, scored against the truth, is
cached under ``.cache/blend-cv`` (keyed by the package's fill code), once per SUBSETS entry (the
same estimates without the networks, the others' disagreement computed again), and the second
stage is cheap. For each subject, the blend is fitted on the other five subjects' training gaps,
at both lengths (its ridge strength and sharpness chosen by cross-validation among those five),
and scores that subject's evaluation cases: those figures are the cross-validated ones. The
paper's network trained on subjects 85, 135 and HDM bd (its card): its error model never learns
from their gaps. The gap network (``bidir``) trained on rendered CMU motion of none of the six
subjects: its errors are learned from all. ``--write`` fits the shipped blend on all six
subjects (on the members the default fill runs, ``shipped_subset``; on both lengths, each draw
once or each take's lengths weighed alike, whichever scored better on the whole takes,
``shipped_variant``) and writes
``src/mocapfill/data/models/blend.json``, its card ``blend.md`` and ``docs/default-fill-cv.md``.

Blends compared (``--variants``): the fitted ridge model with every feature; the same with a
take's whole draws weighed as its cut (``length_weight``); fitted on the 12 s cuts only; fitted
without the bursts pattern; on a second draw of the random patterns too; without the probes'
features; with them for the members that fill gap by gap only; without the
disagreement features; without the members' own measures; without the gap network, the paper's
network, or both; and a kind table (each member's mean log error per kind of gap in the training
gaps, the hand-set fill's kind of model, with no evidence from the take). Beside them: the best
single member of each row (the lowest RMSE among the members that filled at least
BEST_MEMBER_COVERAGE of its samples), the per-gap oracle (each gap filled by the member whose
error on it, against the truth, is lowest: the ceiling of choosing one member per gap), and each
member alone, over the gaps it filled. ``--baseline FILE`` (from ``benchmarks.score_default``, on
the 12 s cuts) adds an older fill's figures.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import json
import subprocess
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from mocapfill.ensemble.auto import AutoFill
from mocapfill.ensemble.blend_model import FEATURES
from mocapfill.ensemble.config import CONFIG, OPTIONAL
from mocapfill.ensemble.gap_features import without_members
from mocapfill.ensemble.blend_fit import SHARPNESSES, TrainingGaps, blended_sse, fit_blend, training_gaps
from mocapfill.shipped import BLEND, shipped
from mocapfill.fills.kinds import GAP_KINDS
from mocapfill.corruption import PATTERNS, TRAINING_PATTERNS, training_masks

# the fingerprint stored in the card, which tests/test_shipped.py recomputes from the package
from mocapfill.evaluation.fingerprints import blend_fingerprint as fingerprint

from .harness import DOCS, EVAL_CASES, EVAL_SEEDS, ROOT, WINDOW_S, Take, corrupt, eval_mask, takes, whole_takes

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
    errors do not include, the online fills (``fills/causal.py``, ``fills/causal_pca.py``,
    ``ensemble/online.py``) and the
    LSTM's streaming step (``nn/streaming.py``), which the first stage never runs, and the gap
    network's training (``nn/bidir_training.py``, ``nn/bidir_windows.py``): the first stage reads the shipped weights,
    hashed with the paper's network's."""
    h = hashlib.sha256()
    src = ROOT / "src" / "mocapfill"
    paths = [p for p in sorted(src.rglob("*.py")) if p.parent.name in ("fills", "nn") and p.name not in NOT_FIRST_STAGE]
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


#: The members the first stage runs here: every candidate, the networks and the fills that may
#: join (``ensemble.config.OPTIONAL``) included, so that the cross-validation can score the
#: default fill with and without each (SUBSETS).
FIRST_STAGE = AutoFill(network="shipped", gap_network="shipped", candidates=CONFIG.members + OPTIONAL)
#: name -> the members left out: the same first stage blended without them (their estimates
#: dropped and the others' disagreement features computed without them, ``without_members``):
#: what the default fill would have done had they not run. "all": the default fill's members.
#: The networks' ablations leave woltring out too: they were measured before it joined.
SUBSETS = {"all": (), "without woltring": ("woltring",), "without woltring, bidir": ("bidir", "woltring"),
           "without woltring, lstm": ("lstm", "woltring"), "without woltring, networks": ("lstm", "bidir", "woltring")}


def gaps_for(take, label: str, seed: int, mask: np.ndarray, key: str) -> dict[str, TrainingGaps]:
    """Per SUBSETS name, the take's gaps as the first stage estimated them, scored (cached)."""
    stem = f"{take.name}-{take.motion.n_frames}-{label}-{seed}"
    paths = {name: CACHE / key / f"{stem}-{name.replace(' ', '_')}.npz" for name in SUBSETS}
    if all(p.is_file() for p in paths.values()):
        return {name: TrainingGaps.load(p) for name, p in paths.items()}
    estimates = FIRST_STAGE.estimate(corrupt(take.motion, mask))
    out = {name: training_gaps(without_members(estimates, left_out), take.motion, mask)
           for name, left_out in SUBSETS.items()}
    CACHE.joinpath(key).mkdir(parents=True, exist_ok=True)
    for name, data in out.items():
        data.save(paths[name])
    print(f"  estimated {stem}", file=sys.stderr, flush=True)
    return out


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
#: The takes' two lengths: cut to their first 12 s (harness.takes) and whole (harness.whole_takes;
#: a take of 12 s or less is both).
LENGTHS = ("12 s", "whole")
#: The variant fitted on both lengths with a take's whole draws weighed as its cut (``length_weight``).
LENGTHS_ALIKE = "fitted, lengths weighed alike"
#: name -> (features left out, training patterns left out, SUBSETS name, lengths trained on)
VARIANTS = {
    "fitted": ((), SECOND_DRAWS, "all", LENGTHS),
    LENGTHS_ALIKE: ((), SECOND_DRAWS, "all", LENGTHS),
    "trained on 12 s cuts": ((), SECOND_DRAWS, "all", ("12 s",)),
    "without bursts": ((), ("bursts",) + SECOND_DRAWS, "all", LENGTHS),
    "two draws of random gaps": ((), (), "all", LENGTHS),
    "no probes": (PROBE_FEATURES, SECOND_DRAWS, "all", LENGTHS),
    "probes of per-gap members": (tuple(f"{m}:{f}" for m in ("kalman", "pattern", "lstm") for f in PROBE_FEATURES),
                                  SECOND_DRAWS, "all", LENGTHS),
    "no disagreement": (("log_disagreement_cm", "log_spread_cm"), SECOND_DRAWS, "all", LENGTHS),
    "no measures": (("log_measure_cm", "log_length_over_seen"), SECOND_DRAWS, "all", LENGTHS),
    "without woltring": ((), SECOND_DRAWS, "without woltring", LENGTHS),
    "without woltring, trained on 12 s cuts": ((), SECOND_DRAWS, "without woltring", ("12 s",)),
    "without woltring, bidir": ((), SECOND_DRAWS, "without woltring, bidir", LENGTHS),
    "without woltring, lstm": ((), SECOND_DRAWS, "without woltring, lstm", LENGTHS),
    "without woltring, networks": ((), SECOND_DRAWS, "without woltring, networks", LENGTHS),
}


@dataclass(frozen=True)
class Draw:
    """One corrupted take of the experiment: its take, length, pattern or case, seed, and its
    gaps per SUBSETS name."""
    take: Take
    length: str
    label: str
    seed: int
    data: dict


def draws(key: str) -> tuple[list[Draw], list[Draw]]:
    """(training draws, evaluation draws) of every take at both LENGTHS (a take no longer than
    the cut once, labelled with both)."""
    train, evals = [], []
    cut = {t.name: t for t in takes()}
    for whole in whole_takes():
        versions = [(cut[whole.name], "12 s"), (whole, "whole")] if whole.motion.n_frames > cut[whole.name].motion.n_frames \
            else [(whole, "both")]
        for take, length in versions:
            masks = [(0, pattern, mask) for pattern, mask in training_masks(take.motion, patterns=PATTERNS)]
            masks += [(1, pattern, mask) for pattern, mask in training_masks(take.motion, (1,), ("random10", "random60"))]
            for seed, pattern, mask in masks:
                train.append(Draw(take, length, pattern if seed == 0 else f"{pattern}@{seed}", seed,
                                  gaps_for(take, pattern, seed, mask, key)))
            for case in EVAL_CASES:
                for seed in EVAL_SEEDS:
                    evals.append(Draw(take, length, case, seed, gaps_for(take, case, seed, eval_mask(take.motion, case, seed), key)))
    return train, evals


def in_length(draw: Draw, lengths) -> bool:
    return draw.length == "both" or draw.length in lengths


def length_weight(draw: Draw, variant: str) -> float:
    """How much a training draw counts in ``variant``'s fit (``fit_blend``'s weights): 1, but in
    LENGTHS_ALIKE a whole take longer than the cut counts WINDOW_S over its length, every pattern
    alike. For the random and bursts patterns, whose gaps grow with the take, its whole draws then
    weigh as its cut's (the three long takes, 24-43 s, hold 2-3.6 times their cuts' random gaps);
    the long patterns cut one gap whatever the length, so a whole take's long gaps count 0.28-0.5
    of its cut's. A long take still counts about twice a short one (its cut at 1, its whole draws
    at about 1 more); a short take is one draw. What was cross-validated, not a derived ideal.
    Tried beside it on 2026-12-25 and not kept: each whole draw weighed by its cut's gap samples
    over its own, pattern by pattern (the long patterns' whole draws then at 1), pooled whole
    takes r20 0.501, r30 0.865, l3 0.806, l30 4.351, rec 3.334, against this one's 0.501, 0.865,
    0.805, 4.372, 3.263 (worse by ``shipped_variant``'s rule)."""
    if variant != LENGTHS_ALIKE or draw.length != "whole":
        return 1.0
    return min(1.0, WINDOW_S * draw.take.motion.rate / draw.take.motion.n_frames)


def row_key(draw: Draw, length: str) -> tuple[str, str, str, int]:
    return (length, draw.take.name, draw.label, draw.seed)


def oracle_sse(data: TrainingGaps) -> tuple[float, int]:
    """(Σ squared error cm², coordinates) of the per-gap oracle: each gap filled by the member
    whose error on it, against the truth, is lowest (over the gaps some member filled whole)."""
    diag = np.where(data.available.T, np.einsum("gmm->gm", data.gram), np.inf)
    best = diag.min(axis=1)
    ok = np.isfinite(best)
    return float(best[ok].sum()), int(3 * data.lengths[ok].sum())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, action="append", default=[])
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS))
    ap.add_argument("--key", help="the cache's key (default: code_key() of this checkout)")
    args = ap.parse_args()
    key = args.key or code_key()
    train, evals = draws(key)
    subjects = list(dict.fromkeys(d.take.subject for d in train))
    excluded_of = lambda picked: {"lstm": {j for j, d in enumerate(picked) if d.take.subject in NETWORK_SUBJECTS}}
    results: dict[str, dict[tuple, tuple[float, int]]] = {}
    models = {}
    for variant in args.variants:
        names, patterns, subset, lengths = VARIANTS[variant]
        results[variant] = {}
        for subject in subjects:
            picked = [d for d in train if d.take.subject != subject and d.label not in patterns and in_length(d, lengths)]
            model = fit_blend([drop(d.data[subset], names) for d in picked], [d.take.subject for d in picked],
                              excluded=excluded_of(picked), weights=[length_weight(d, variant) for d in picked])
            models[(variant, subject)] = model
            for e in evals:
                if e.take.subject != subject:
                    continue
                d = drop(e.data[subset], names)
                pred = {m: model.expected_log_rms(m, d.features[k]) for k, m in enumerate(d.members) if m in model.coefficients}
                score = blended_sse([d], [pred], model.sharpness)
                for length in LENGTHS:
                    if in_length(e, (length,)):
                        results[variant][row_key(e, length)] = score
        print(variant, {s: round(models[(variant, s)].sharpness, 2) for s in subjects}, flush=True)
    results["kind table"] = {}  # the hand-set fill's kind of model: a member's mean log error per kind of gap
    for subject in subjects:
        picked = [d for d in train if d.take.subject != subject and d.label in TRAINING_PATTERNS]
        table, sharp = kind_table([d.data["all"] for d in picked], excluded_of(picked)["lstm"])
        for e in evals:
            if e.take.subject == subject:
                score = blended_sse([e.data["all"]], [table(e.data["all"])], sharp)
                for length in LENGTHS:
                    if in_length(e, (length,)):
                        results["kind table"][row_key(e, length)] = score
    member_rows, oracle = {}, {}
    for e in evals:
        data = e.data["all"]
        for length in LENGTHS:
            if not in_length(e, (length,)):
                continue
            oracle[row_key(e, length)] = oracle_sse(data)
            for k, m in enumerate(data.members):
                ok = data.available[k]
                member_rows.setdefault(m, {})[row_key(e, length)] = (
                    float(data.gram[ok, k, k].sum()), int(3 * data.lengths[ok].sum()),
                    float(data.lengths[ok].sum() / max(1, data.lengths.sum())))
    baselines = {}
    for path in args.baseline:
        d = json.loads(path.read_text())
        baselines[path.stem] = {(length, r["take"], r["case"], r["seed"]): (r["sse_cm2"], r["n"])
                                for r in d["rows"] for length in ("12 s",)}
    tables = {length: report(length, results, baselines, member_rows, oracle) for length in LENGTHS}
    chosen = shipped_variant(results) if shipped_subset() == "all" else shipped_subset()
    tables["summary"] = summary(results, member_rows, oracle, chosen if chosen in results else args.variants[0])
    for length, table in tables.items():
        print(f"\n{length}\n{table}")
    if args.write:
        subset, lengths = VARIANTS[chosen][2], VARIANTS[chosen][3]
        keep = [d for d in train if d.label in TRAINING_PATTERNS and in_length(d, lengths)]
        model = fit_blend([d.data[subset] for d in keep], [d.take.subject for d in keep], excluded=excluded_of(keep),
                          card=card(subjects, results, baselines, key, chosen),
                          weights=[length_weight(d, chosen) for d in keep])
        model.save(shipped(BLEND))
        (shipped(BLEND).with_suffix(".md")).write_text(model_card(model, tables))
        (DOCS / "default-fill-cv.md").write_text(doc(tables, chosen))
        FOLDS.mkdir(parents=True, exist_ok=True)
        for subject in subjects:  # for benchmarks.default_fill: each subject's take filled without it
            models[(chosen, subject)].save(fold_path(subject))
    return 0


#: The blends the shipped one is chosen from, by their cross-validated figures on the whole takes
#: (``shipped_variant``): both fitted on the takes at both lengths (issue #42: the blend is fitted on
#: takes of several lengths, not only 12 s), each draw counting once or each take's two lengths
#: weighed alike. ``trained on 12 s cuts`` stays beside them in the tables, not a candidate: on
#: 2026-12-25 it was chosen over ``fitted`` (whole takes pooled: rec 3.10 against 3.29 cm, l3 0.80
#: against 0.82, l30 4.41 against 4.39), and left HDM dg's l30 at 1.11 times its best member.
SHIPPED_CANDIDATES = ("fitted", LENGTHS_ALIKE)


def shipped_variant(results: dict) -> str:
    """Of SHIPPED_CANDIDATES, the one whose whole-take RMSE, pooled over the subjects, is lowest
    on average over the cases, each case's RMSE taken relative to the best candidate's (so that
    no case's scale outweighs the others)."""
    names = [n for ns in subject_names("whole").values() for n in ns]
    scores = {v: np.array([rmse(results[v], [("whole", n, c, s) for n in names for s in EVAL_SEEDS])
                           for c in EVAL_CASES]) for v in SHIPPED_CANDIDATES if v in results}
    best = np.min(np.stack(list(scores.values())), axis=0)
    return min(scores, key=lambda v: float(np.mean(scores[v] / best)))


def shipped_subset() -> str:
    """The SUBSETS name of the members the default fill runs (``AutoFill()``): the shipped blend
    is fitted on those."""
    runnable = set(AutoFill().runnable())
    left_out = {m for m in FIRST_STAGE.runnable() if m not in runnable}
    return next(name for name, out in SUBSETS.items() if set(out) == left_out)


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


#: A member counts as "best single member" of a row only where it filled this share of the
#: row's gap samples (the rigid fill fills few long gaps: its RMSE over those is no rival).
BEST_MEMBER_COVERAGE = 0.99


def best_member(member_rows: dict, keys) -> tuple[str, float]:
    """The member with the lowest RMSE (mean over ``keys``) among those that filled nearly every
    gap sample of them."""
    scores = {m: rmse(rows, keys) for m, rows in member_rows.items()
              if all(k in rows and rows[k][2] >= BEST_MEMBER_COVERAGE for k in keys)}
    scores = {m: v for m, v in scores.items() if np.isfinite(v)}
    return min(scores.items(), key=lambda kv: kv[1]) if scores else ("-", float("nan"))


def subject_names(length: str) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for take in (takes() if length == "12 s" else whole_takes()):
        out.setdefault(take.subject, []).append(take.name)
    return out


def report(length: str, results, baselines, member_rows, oracle) -> str:
    """Markdown: per case, mean RMSE (cm) over seeds and takes at ``length``, per subject and over
    all, with the best single member of each row and the per-gap oracle."""
    lines = []
    cols = list(results) + list(baselines) + ["best member", "oracle"] + sorted(member_rows)
    lines += ["| subject | case | " + " | ".join(cols) + " |", "|" + "---|" * (2 + len(cols))]
    by_subject = subject_names(length)
    for subject, names in list(by_subject.items()) + [("all", [n for ns in by_subject.values() for n in ns])]:
        for case in EVAL_CASES:
            keys = [(length, n, case, s) for n in names for s in EVAL_SEEDS]
            cells = [f"{rmse(r, keys):.3f}" for r in results.values()]
            cells += [f"{rmse(r, keys):.3f}" for r in baselines.values()]
            name, value = best_member(member_rows, keys)
            cells += [f"{value:.3f} ({name})", f"{rmse(oracle, keys):.3f}"]
            cells += [f"{rmse(member_rows[m], keys):.3f}" for m in sorted(member_rows)]
            lines.append(f"| {subject} | {case} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary(results, member_rows, oracle, variant: str = "fitted") -> str:
    """Markdown, one row per case pooled over the subjects: the default fill (``variant``), the
    best single member and the oracle, for the whole takes and the 12 s cuts."""
    lines = ["| case | whole: default | best member | oracle | 12 s: default | best member | oracle |",
             "|---|---|---|---|---|---|---|"]
    for case in EVAL_CASES:
        cells = []
        for length in ("whole", "12 s"):
            names = [n for ns in subject_names(length).values() for n in ns]
            keys = [(length, n, case, s) for n in names for s in EVAL_SEEDS]
            name, value = best_member(member_rows, keys)
            cells += [f"{rmse(results[variant], keys):.2f}", f"{value:.2f} ({name})", f"{rmse(oracle, keys):.2f}"]
        lines.append(f"| {case} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def card(subjects, results, baselines, key, variant) -> dict:
    def git(*a):
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout.strip()

    out = {"fitted_by": "python -m benchmarks.blend_cv --write", "commit": git("describe", "--always", "--dirty"),
           "code_key": key, "subjects": subjects, "members_left_out": list(SUBSETS[VARIANTS[variant][2]]),
           "variant": variant, "variant_chosen_from": [v for v in SHIPPED_CANDIDATES if v in results],
           "trained_on_lengths": list(VARIANTS[variant][3]),
           "lengths_weighed_alike": variant == LENGTHS_ALIKE,
           "takes": [f"{t.subject}: {t.name} ({t.motion.n_frames} frames at {t.motion.rate:g} Hz; "
                     f"also its first {WINDOW_S:g} s)" if t.motion.n_frames > WINDOW_S * t.motion.rate
                     else f"{t.subject}: {t.name} ({t.motion.n_frames} frames at {t.motion.rate:g} Hz)"
                     for t in whole_takes()],
           "training_patterns": f"{', '.join(TRAINING_PATTERNS)}: corruption.training_masks, seed 0, on the takes "
                                + (f"whole and cut to {WINDOW_S:g} s" if "whole" in VARIANTS[variant][3]
                                   else f"cut to {WINDOW_S:g} s"),
           "network_not_learned_from": sorted(NETWORK_SUBJECTS), "fingerprint": fingerprint()}
    cv = {}
    for length in LENGTHS:
        names = [n for ns in subject_names(length).values() for n in ns]
        for case in EVAL_CASES:
            keys = [(length, n, case, s) for n in names for s in EVAL_SEEDS]
            cv.setdefault(length, {})[case] = {"fitted_loso": round(rmse(results[variant], keys), 4)} \
                if variant in results else {}
            for name, rows in baselines.items():
                cv[length][case][name] = round(rmse(rows, keys), 4)
    out["cv_rmse_cm_mean_over_takes"] = cv
    return out


def model_card(model, tables: dict[str, str]) -> str:
    c = model.card
    table = "\n\n".join(f"{length}:\n\n{t}" for length, t in tables.items() if length != "summary")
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


def doc(tables: dict[str, str], chosen: str) -> str:
    table = "\n\n".join(f"## {'Whole takes' if length == 'whole' else 'Cut to their first 12 s'}\n\n{tables[length]}"
                         for length in ("whole", "12 s"))
    table = (f"Pooled over the six subjects, the blend as shipped (`{chosen}`: chosen from "
             f"{' and '.join(f'`{v}`' for v in SHIPPED_CANDIDATES)} by the whole takes' figures, "
             f"`shipped_variant`):\n\n{tables['summary']}\n\n{table}")
    return f"""# The default fill, cross-validated across subjects

Generated by `.venv/bin/python -m benchmarks.blend_cv --write` (see its docstring). RMSE per
coordinate (cm) over the removed samples, mean over the subject's takes and seeds 0-2, each
subject's figures from blends fitted without it. Two tables: the takes whole, at their own
length (85_12 37 s, 135_02 43 s, HDM bd 24 s; the others 1.7-6.8 s, the same in both), and cut
to their first 12 s. Cases: r20, r30 random N(10, 5)-frame gaps over 20 or 30 % of the samples;
l3, l30 one 5 s gap mid-take on 3 or 30 markers; rec the gaps of a recording with real
occlusions (numediart_03_rolling, 13 s; a longer take gets it again, window after window, each
with its own draw of markers). Columns: the fitted blend and its ablations (the kind table:
each member's mean log error per kind of gap, the hand-set fill's kind of model); the best
single member of the row (the lowest RMSE among members that filled at least 99 % of its
samples; the rigid fill fills few of the long gaps, so it seldom counts); the oracle, each gap
filled by the member whose error on it is lowest against the truth (the ceiling of choosing one
member per gap; a blend can pass it by averaging); each member alone, over the gaps it filled.

{table}
"""


if __name__ == "__main__":
    raise SystemExit(main())
