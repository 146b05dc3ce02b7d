"""Measure the default fill's weights: each method's RMSE per kind of gap, on validation takes.

    .venv/bin/python benchmarks/fit_auto.py [--model src/mocapfill/data/models/lstm-cmu41.pt]

Writes src/mocapfill/data/models/auto-weights.json (σ in cm per method and kind of gap) and
docs/auto-weights.md. The classical fills learn nothing, so every complete real take but the
test take scores them (VALIDATION); the network is scored on the real takes it did not train
on (VALIDATION_NETWORK: its early-stopping takes) and on rendered motions held out of its
training (RENDERED). The test take 85_02 is never used. Gap patterns: random gaps of N(10, 5) and N(60, 30) frames
at 10-30 %, and long gaps of 0.5-5 s on 3, 10 or 30 markers.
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
from mocapfill.corruption import apply_mask, long_gap, random_gaps  # noqa: E402
from mocapfill.fill import get_method  # noqa: E402
from mocapfill.fill.auto import (  # noqa: E402
    ALL_GAPS,
    CLASSICAL,
    CROWD_BINS,
    LENGTH_BINS,
    SEEN_BINS,
    Weights,
    gap_kind,
)
from mocapfill.gaps import runs  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
# The network is scored only on takes it neither trained nor stopped early on; the classical
# fills learn nothing, so every complete real take but the test take scores them.
VALIDATION_NETWORK = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d"]
VALIDATION = VALIDATION_NETWORK + ["c3d/hdm05/HDM_bd_01-02_01_120.c3d", "c3d/cmu41/85_12.c3d", "c3d/cmu41/135_02.c3d"]
# Rendered motions the shipped network never saw (scripts/train_shipped_model.py HELD_OUT).
RENDERED = ("13_11", "13_13", "14_04", "14_21", "14_37")
MIN_SAMPLES = 30


def patterns(truth, seed: int):
    rng = np.random.default_rng(seed)
    elig = ~truth.missing & truth.fillable[None, :]
    n, p = truth.missing.shape
    yield "random N(10,5)", random_gaps(n, p, rng.choice([0.1, 0.2, 0.3]), rng, 10, 5, elig)
    yield "random N(60,30)", random_gaps(n, p, 0.2, rng, 60, 30, elig)
    markers = np.flatnonzero(truth.fillable)
    # long gaps in the whole take, and in a crop of 5-8 s (a short take, where a long gap
    # leaves a per-take model little to learn from)
    for k in (3, 10, 30):
        length = int(min(rng.uniform(0.5, 5.0) * truth.rate, n - truth.rate))
        start = int(rng.integers(int(truth.rate // 2), max(int(truth.rate // 2) + 1, n - length - int(truth.rate // 2))))
        chosen = rng.choice(markers, size=k, replace=False)
        yield f"long {k}", long_gap(n, p, chosen, start, length) & elig
    if n > 8 * truth.rate:
        crop_len = int(rng.uniform(5, 8) * truth.rate)
        c0 = int(rng.integers(0, n - crop_len))
        for k in (3, 30):
            length = int(rng.uniform(2.0, crop_len / truth.rate - 1.0) * truth.rate)
            start = c0 + (crop_len - length) // 2
            chosen = rng.choice(markers, size=k, replace=False)
            yield f"crop long {k}", (c0, c0 + crop_len), long_gap(n, p, chosen, start, length) & elig


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default=str(ROOT / "src/mocapfill/data/models/lstm-cmu41.pt"))
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--out", default=str(ROOT / "src/mocapfill/data/models/auto-weights.json"))
    ap.add_argument("--no-docs", dest="docs", action="store_false", help="do not rewrite docs/auto-weights.md")
    ap.add_argument("--only", nargs="+", metavar="METHOD", choices=CLASSICAL + ("lstm",),
                    help="measure these methods only and keep the others' σ from --out as it is")
    args = ap.parse_args()
    from mocapfill.fill.network import NetworkFill
    from mocapfill.nn.modelfile import load_model

    model = load_model(args.model) if Path(args.model).exists() else None
    from mocapfill.synth.corpus import render_corpus

    rendered = {f"rendered daz {name.split(':')[1]}": m for name, m in render_corpus(DATA)
                if name.split(":")[1] in RENDERED and name.startswith("daz")}
    sums: dict[str, dict[tuple[int, ...], list[float]]] = {}
    takes = [(rel, read_motion(DATA / rel)) for rel in VALIDATION] + list(rendered.items())
    for rel, truth in takes:
        truth = truth.select(np.flatnonzero(truth.fillable))
        for seed in range(args.seeds):
            for name, *rest in patterns(truth, seed):
                take = truth
                mask = rest[-1]
                if len(rest) == 2:  # a crop
                    c0, c1 = rest[0]
                    take, mask = truth.frames(c0, c1), mask[c0:c1]
                corrupted = take.with_positions(apply_mask(take.positions, mask))
                methods = {m: get_method(m, edges="fill") for m in CLASSICAL if not args.only or m in args.only}
                if model is not None and (rel in VALIDATION_NETWORK or rel in rendered) and \
                        (not args.only or "lstm" in args.only):
                    methods["lstm"] = NetworkFill(model, edges="fill")
                for m, method in methods.items():
                    est = method.fit([corrupted]).transform(corrupted).motion.positions
                    for p in np.flatnonzero(mask.any(axis=0)):
                        for a, b in runs(mask[:, p]):
                            e = est[a:b, p] - take.positions[a:b, p]
                            if not np.isfinite(e).all():
                                continue
                            for key in (gap_kind(corrupted.missing, p, a, b, corrupted.rate), ALL_GAPS):
                                acc = sums.setdefault(m, {}).setdefault(key, [0.0, 0])
                                acc[0] += float((e**2).sum())
                                acc[1] += e.size
                print(f"{Path(rel).stem} seed {seed} {name}: done", flush=True)
    sigma = {m: {k: float(np.sqrt(s / n)) / 10.0 for k, (s, n) in d.items() if n >= 3 * MIN_SAMPLES}
             for m, d in sums.items()}
    if args.only and Path(args.out).exists():
        kept = Weights.from_dict(json.loads(Path(args.out).read_text())).sigma
        sigma = {m: sigma[m] if m in args.only else kept[m] for m in {**kept, **sigma}}
    source = (f"benchmarks/fit_auto.py, {args.seeds} seeds; classical fills on "
              f"{', '.join(Path(v).stem for v in VALIDATION)} and rendered {', '.join(RENDERED)}; network "
              f"{Path(args.model).name if model is not None else '(none)'} on "
              f"{', '.join(Path(v).stem for v in VALIDATION_NETWORK)} and the rendered ones")
    weights = Weights(sigma, source)
    Path(args.out).write_text(json.dumps(weights.to_dict(), indent=1) + "\n")
    lines = [f"# Default-fill weights\n\n{source}. σ = RMSE per coordinate (cm) over the gaps of each kind "
             "each method filled; the blend weights each candidate by 1/σ².\n"]
    methods = list(sigma)
    lines.append("| gap length (frames) | others missing | marker seen in | " + " | ".join(methods) + " |")
    lines.append("|---|---|---|" + "---|" * len(methods))

    def span(bins, i, pct=False):
        lo, hi = bins[i], bins[i + 1]
        if pct:
            return f"{100 * lo:.0f}-{100 * min(hi, 1):.0f} %"
        return f"{lo}-{hi - 1 if hi < 10**8 else '…'}"

    for key in sorted({k for m in methods for k in sigma[m] if k != ALL_GAPS}):
        li, ci, si = key
        cells = [f"{sigma[m][key]:.2f}" if key in sigma[m] else "" for m in methods]
        lines.append(f"| {span(LENGTH_BINS, li)} | {span(CROWD_BINS, ci, True)} | {span(SEEN_BINS, si, True)} of "
                     "the take | " + " | ".join(cells) + " |")
    lines.append("| all | | | " + " | ".join(f"{sigma[m][ALL_GAPS]:.2f}" if ALL_GAPS in sigma[m] else ""
                                           for m in methods) + " |")
    if args.docs:
        (ROOT / "docs" / "auto-weights.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
