"""The online default (``fill --online``, ``ensemble.online``): its blend fitted and scored leaving
one subject out, against its members alone, against the blend without the causal PCA and the
shipped blend as it runs where the network does not join; ``--write`` refits the shipped blend on
all six.

    .venv/bin/python -m benchmarks.online_blend [--write]

Training: every complete take of the six subjects (``harness.takes``, cut to 12 s) with the
blend's training gaps (``corruption.training_masks``, seed 0), streamed through
``ensemble.online.OnlineBlend``. Two ways to fit are compared: on every subject, and only on the
subjects the network did not train on (``blend_cv.NETWORK_SUBJECTS`` left out, as the offline
blend leaves out the network's errors there; the stacked weights need both members' errors, so
those subjects' samples go entirely). Scoring: for each subject, the blend fitted without it on
the subject's evaluation cases r20, l3, l30 and rec (``harness.eval_mask``, seeds 0-2): RMSE per
coordinate (cm) over the removed samples the causal member fills (so that every column scores
the same samples) and, for the blend, also over all it fills. Then the stream's latency on the
development take 85_02 (r20, one thread). The streams are cached in
``.cache/online-blend/<code>``. Figures: ``docs/experiments/online_blend.md``.
"""

from __future__ import annotations

import argparse
import hashlib
import pickle
import subprocess
import time

import numpy as np

from mocapfill.corruption import training_masks
from mocapfill.ensemble.online import OnlineBlend
from mocapfill.ensemble.online_fit import OnlineSamples, blended_errors, fit_online_blend, online_samples
from mocapfill.ensemble.online_model import for_members
from mocapfill.shipped import ONLINE_BLEND, shipped

# the fingerprint stored in the card, which tests/test_shipped.py recomputes from the package
from mocapfill.evaluation.fingerprints import online_blend_fingerprint as fingerprint

from .blend_cv import NETWORK_SUBJECTS
from .harness import ROOT, corrupt, eval_mask, recorded, takes

CASES = ("r20", "l3", "l30", "rec")
SEEDS = (0, 1, 2)
CACHE = ROOT / ".cache" / "online-blend"
#: which subjects' samples a fold may learn from, by the subject it leaves out
VARIANTS = {"every subject": lambda subject: True,
            "not the network's": lambda subject: subject not in NETWORK_SUBJECTS}


def code_key() -> str:
    """What the cached streams came from: the code that streams a take and measures its samples
    (not the weights) and the network."""
    import inspect

    from mocapfill.fills import online

    h = hashlib.sha256()
    for part in (online.OnlineBlend.__init__, online.OnlineBlend.reset, online.OnlineBlend.estimates,
                 online.online_network, online.online_samples):
        h.update(inspect.getsource(part).encode())
    h.update(repr(online.FEATURES).encode())
    src = ROOT / "src" / "mocapfill"
    for name in ("fills/causal.py", "fills/causal_pca.py", "fills/rigid.py", "nn/inference.py", "nn/streaming.py", "nn/preprocessing.py",
                 "geometry.py", "corruption.py", "data/models/lstm-cmu41.pt"):
        h.update((src / name).read_bytes())
    return h.hexdigest()[:12]


NO_PCA = "every subject, without the causal PCA"
#: the shipped blend where the network does not join (fill --online --no-network, another marker set)
NO_NETWORK = "every subject, run without the network"


def without(d: OnlineSamples, member: str) -> OnlineSamples:
    """``d`` as if ``member`` had not been in the stream: its estimates and the features only it
    gives gone."""
    kept = [m for m in d.errors if m != member]
    return OnlineSamples(for_members(kept, d.features), {m: d.errors[m] for m in kept})


def streamed(name: str, make) -> OnlineSamples:
    path = CACHE / code_key() / f"{name}.pkl"
    if path.exists():
        return pickle.loads(path.read_bytes())
    out = make()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(pickle.dumps(out))
    return out


def write_card(model, table: list[str]) -> None:
    """The shipped online blend's card, beside it: what it is, what it was fitted on, how it scored."""
    c = model.card
    shipped(ONLINE_BLEND).with_suffix(".md").write_text(f"""# Card: online-blend.json

The online default's weights (`mocapfill fill --online`, `ensemble.online`): per set of members that
estimated a sample (the causal fill with the causal PCA, the shipped network, or both) and per kind
of missing sample (time missing by crowd, the gap kinds' bins), each member's share beside the
causal fill's as a linear function of what is known at that frame (the causal member's donors'
steadiness, the network's miss where the marker was last seen, over the frames that saw it and
of the markers seen now, the members' disagreement with the causal fill), fitted by least
squares on the blend's own error (stacking).

Fitted by `{c['fitted_by']}` at commit {c['commit']} on {len(c['takes'])} complete takes of six subjects
({', '.join(c['takes'])}), cut to 12 s, with the training gaps of `{c['patterns']}`:
removed samples per set of members that estimated them: {', '.join(f'{k} {v}' for k, v in c['samples'].items())}. The subjects the network trained on
(85, 135, HDM bd) are among them: leaving them out was behind on every case (below).

Leave-one-subject-out (each subject scored by weights fitted on the five others; RMSE per
coordinate, cm, over the removed samples the causal member fills; seeds 0-2; "all it fills" adds
the samples only the network can place, markers never seen yet):

{chr(10).join(table)}

The development take 85_02 is in these figures (subject 85); nothing was chosen on it. Reproduce
and refit: `.venv/bin/python -m benchmarks.online_blend --write` (figures in
`docs/experiments/online_blend.md`).
""")


def training_data() -> tuple[list[OnlineSamples], list[str]]:
    data, groups = [], []
    for take in takes():
        for pattern, mask in training_masks(take.motion):
            data.append(streamed(f"train-{take.name}-{pattern}", lambda: online_samples(take.motion, mask)))
            groups.append(take.subject)
    return data, groups


def sums(error: np.ndarray, where: np.ndarray) -> np.ndarray:
    """(Σ squared error cm², coordinates, samples) of ``error`` (samples, 3) mm over ``where``."""
    ok = where & np.isfinite(error).all(axis=1)
    return np.array([float(((error[ok] / 10) ** 2).sum()), 3 * int(ok.sum()), int(where.sum())])


def cell(total: np.ndarray) -> str:
    return f"{np.sqrt(total[0] / total[1]):.2f} ({100 * total[1] / 3 / total[2]:.0f} %)" if total[1] else "–"


def main() -> None:
    from threadpoolctl import threadpool_limits

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="refit the shipped online blend on all six subjects")
    args = parser.parse_args()
    threadpool_limits(1)
    data, groups = training_data()
    evaluation = {(t.name, case, seed): streamed(f"eval-{t.name}-{case}-{seed}",
                                                 lambda: online_samples(t.motion, eval_mask(t.motion, case, seed)))
                  for t in takes() for case in CASES for seed in SEEDS}
    subjects = list(dict.fromkeys(t.subject for t in takes()))
    folds = {(v, s): fit_online_blend([d for d, g in zip(data, groups) if g != s and use(g)])
             for v, use in VARIANTS.items() for s in subjects}
    # the blend as it was before the causal PCA joined: its members' samples alone
    folds.update({(NO_PCA, s): fit_online_blend([without(d, "pca") for d, g in zip(data, groups) if g != s])
                  for s in subjects})
    folds.update({(NO_NETWORK, s): folds[(next(iter(VARIANTS)), s)] for s in subjects})
    blends = (*VARIANTS, NO_PCA, NO_NETWORK)
    ablated = {NO_PCA: "pca", NO_NETWORK: "lstm"}
    columns = ("causal", "pca", "lstm", *blends)
    pooled = {(case, c): np.zeros(3) for case in CASES for c in (*columns, "all")}
    print("Leave one subject out: the blend fitted without the take's subject. RMSE per coordinate (cm) over the "
          "removed samples the causal member fills (share of the removed samples)\n")
    print(f"| take | case | causal | causal PCA | lstm online | {' | '.join(f'blend, fitted on {v}' for v in blends)} "
          f"| blend ({next(iter(VARIANTS))}), all it fills |\n|---|---|---|---|---|{'---|' * len(blends)}---|")
    for take in takes():
        for case in CASES:
            totals = {c: np.zeros(3) for c in (*columns, "all")}
            for seed in SEEDS:
                d = evaluation[(take.name, case, seed)]
                scored = np.isfinite(d.errors["causal"]).all(axis=1)
                for m in ("causal", "pca", "lstm"):
                    totals[m] += sums(d.errors[m], scored) if m in d.errors else np.array([0, 0, scored.sum()])
                for v in blends:
                    error = blended_errors(folds[(v, take.subject)], without(d, ablated[v]) if v in ablated else d)
                    totals[v] += sums(error, scored)
                    if v == next(iter(VARIANTS)):
                        totals["all"] += sums(error, np.ones(len(error), bool))
            for c, t in totals.items():
                pooled[(case, c)] += t
            print(f"| {take.name} | {case} | {' | '.join(cell(totals[c]) for c in (*columns, 'all'))} |", flush=True)
    print("\nPooled over the six subjects (RMSE, cm; the lstm column over the samples it can fill, the causal "
          "PCA's over those it can, from its 30th frame):\n")
    table = [f"| case | causal | causal PCA | lstm online | {' | '.join(f'fitted on {v}' for v in blends)} | all it fills |",
             f"|---|---|---|---|{'---|' * len(blends)}---|"]
    for case in CASES:
        table.append(f"| {case} | {' | '.join(f'{np.sqrt(pooled[(case, c)][0] / pooled[(case, c)][1]):.3f}' for c in (*columns, 'all'))} |")
    print("\n".join(table))

    choice = next(iter(VARIANTS))
    commit = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    model = fit_online_blend([d for d, g in zip(data, groups) if VARIANTS[choice](g)],
                             {"fitted_by": "python -m benchmarks.online_blend --write", "fitted_on": choice,
                              "commit": commit, "code_key": code_key(), "takes": [t.name for t in takes()],
                              "subjects": subjects, "patterns": "corruption.training_masks, seed 0",
                              "fingerprint": fingerprint()})
    if args.write:
        model.save(shipped(ONLINE_BLEND))
        write_card(model, table)
        print(f"\nwrote {shipped(ONLINE_BLEND).relative_to(ROOT)} (fitted on {choice})")

    take = next(t for t in takes() if t.name == "85_02").motion
    latencies = []
    for seed in SEEDS:
        gappy = corrupt(take, eval_mask(take, "r20", seed))
        stream = OnlineBlend(take.labels, take.rate, model=model)
        for frame in gappy.positions * take.scale_to_mm():
            t0 = time.perf_counter()
            stream.step(frame)
            latencies.append(time.perf_counter() - t0)
    ms = 1e3 * np.array(latencies)
    print(f"\nstream on 85_02 (development take), r20, one thread, {stream.note}: per frame "
          f"p50 {np.percentile(ms, 50):.2f} ms, p99 {np.percentile(ms, 99):.2f} ms (a 120 Hz frame lasts 8.3 ms)")


if __name__ == "__main__":
    with recorded("online_blend"):
        main()
