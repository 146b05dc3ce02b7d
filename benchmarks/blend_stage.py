"""Are the default fill's blend-stage settings the best the validation takes support, on gap
draws they were not chosen on?

    .venv/bin/python benchmarks/blend_stage.py                       # take_probes.py's first set, seeds 0-1
    .venv/bin/python benchmarks/blend_stage.py --set long --cases l3 g100 g200 l30
    .venv/bin/python benchmarks/blend_stage.py --set first --seeds 2:8 --cases l3 g200 g300

``AutoFill`` spends nearly all its time filling the take and its probes with every method;
the blend stage after that (``AutoFill._fill``: the measures' scales and growth, each gap's
own copies, the straying check, the blend factors) only reweighs those estimates. So each
trial is filled once with the shipped settings and every variant re-blends the same
estimates (``FillMethod.transform`` on a copy of the fitted fill with the variant's
settings): the variants differ in the blend stage alone, and dozens of them cost one fill.
The peers are the candidates' own fills of the trial, which are the estimates the blend uses.

Sets (``take_probes.py``): ``first`` (its validation takes), ``long`` (810-frame crops of the
long CMU takes, without the network), ``short`` (100-frame crops at 30 Hz). ``--seeds A:B``
draws other gaps: l3 chooses its 3 markers by the seed alone, so seeds 0-1 test the same 6
markers on every take, and seeds 2-7 (``--cases l3 g200 g300`` or ``l3 g100 g200``, 3-9 on the short set) draw
18 others (21 on the short set). Printed as take_probes.py prints, plus each variant's mean ratio to the shipped
settings over the printed case means.

Run all six sets, then ``--combine`` their ``--json`` files; the seeds as above:

    for s in "first 0:2" "long 0:2" "short 0:3"; do set -- $s
      .venv/bin/python benchmarks/blend_stage.py --set $1 --seeds $2 --json $1.json; done
    .venv/bin/python benchmarks/blend_stage.py --set first --seeds 2:8 --cases l3 g200 g300 --json firstx.json
    .venv/bin/python benchmarks/blend_stage.py --set long --seeds 2:8 --cases l3 g100 g200 --json longx.json
    .venv/bin/python benchmarks/blend_stage.py --set short --seeds 3:10 --cases l3 --json shortx.json
    .venv/bin/python benchmarks/blend_stage.py --combine {first,long,short,firstx,longx,shortx}.json

The rule: a variant replaces the shipped settings only if its 95 % interval (1000 resamples
of each case's trials, the same for every variant) lies below 1; of several, the lowest mean
ratio, one setting at a time. Validation takes only, never 85_02.

Measured with the rigid fill that places a long gap's marker by its donors' shape
(``fill.rigid.placed_by_shape``) and the rigid σ refitted for it, the rigid scale then at 1
(mean ratio over the six sets, interval, and per set in the order above):

| variant | mean ratio | 95 % interval | per set |
|---|---|---|---|
| rigid scale 0.5 | 0.985 | 0.972-1.002 | 0.984 / 0.951 / 1.001 / 0.975 / 0.964 / 1.033 |
| **rigid scale 0.6** | **0.980** | **0.970-0.993** | 0.955 / 0.960 / 1.000 / 0.973 / 0.967 / 1.023 |
| rigid scale 0.71 | 0.982 | 0.974-0.994 | 0.951 / 0.972 / 1.000 / 0.984 / 0.972 / 1.011 |
| rigid scale 0.85 | 0.993 | 0.989-0.997 | 0.992 / 0.984 / 1.001 / 0.995 / 0.983 / 1.005 |
| rigid scale 1.25 | 1.011 | 1.004-1.020 | |
| PCA scale 1 (0.75 ships) | 0.993 | 0.988-0.997 | 0.995 / 0.985 / 0.996 / 0.992 / 0.987 / 1.000 |
| PCA scale 0.5 / 1.25 / 1.5 / 2 | 1.015 / 0.996 / 1.005 / 1.018 | | |
| rigid scale 0.6 and PCA scale 1 | 0.977 | 0.968-0.991 | 0.958 / 0.949 / 0.996 / 0.971 / 0.966 / 1.023 |
| slopes (0.62, 0.2) / (0.8, 0.45) / (0.62, 0) / none | 0.998 / 0.997 / 0.994 / 1.001 | intervals reach 1 | |
| straying factor 1.5 / 3 / 4 (2 ships) | 0.985 / 1.008 / 1.014 | 0.970-1.002 for 1.5 | |
| the straying check sparing no σ | 1.024 | 1.003-1.056 | |
| each gap's own copies against 30 / 300 coordinates (100 ships) | 1.006 / 1.001 | | |
| blend factors (2, 1.5, 2) / (2, 3, 2) / (2, 2, 2) (2, inf, 2 ship) | 0.999 / 1.000 / 1.001 | | |

The rigid scale went to 0.6 (``fill.auto.RIGIDITY_SCALE``): the calibration says the new fill
errs 0.71 times as much against the same measure (``benchmarks/measure_calibration.py``), and
0.6-0.71 are equally good here. Against rigid scale 0.6, PCA's scale 1 is 0.997 (0.994-1.000),
rigid scale 0.5 1.005 and 0.71 1.002, so the rest stays. With the rigid fill before it (ends
interpolated), no variant had cleared the rule: PCA scale 1 was the best at 0.994 (the per-set
ratios 1.005 / 0.991 / 0.999 / 0.978 / 0.994 / 1.000; 0.987-1.001 from the same resampling on
an offline replica of this blend stage, which reproduced the default fill's estimates to 1e-4 mm).
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from take_probes import PEERS, case_mask, long_takes, record, report, short_takes, takes  # noqa: E402

from mocapfill.corruption import apply_mask  # noqa: E402
from mocapfill.fill.auto import AutoFill, shipped_model_path  # noqa: E402
from mocapfill.fill.base import FillMethod  # noqa: E402
from mocapfill.nn.modelfile import load_model  # noqa: E402

SETS = {"first": (takes, ("r20", "l3", "l30", "g200", "g300", "rec")), "long": (long_takes, ("l3", "g100", "g200", "l30")),
        "short": (short_takes, ("r20", "l3", "l30", "rec"))}


def _scaled(name: str, scale: float):
    def apply(fill: AutoFill) -> None:
        if name in fill._measures:
            _, values, seen = fill._measures[name]
            fill._measures[name] = (scale, values, seen)
    return apply


def _set(**settings):
    def apply(fill: AutoFill) -> None:
        for key, value in settings.items():
            setattr(fill, key, value)
    return apply


def _both(*changes):
    def apply(fill: AutoFill) -> None:
        for change in changes:
            change(fill)
    return apply


VARIANTS = {  # name -> change to a fitted AutoFill's blend stage
    "shipped": _set(),
    **{f"PCA scale {s:g}": _scaled("pca", s) for s in (0.5, 1.0, 1.25, 1.5, 2.0)},
    **{f"rigid scale {s:g}": _scaled("rigid", s) for s in (0.5, 0.6, 0.71, 0.85, 1.25)},
    **{f"rigid scale {r:g}, PCA scale 1": _both(_scaled("rigid", r), _scaled("pca", 1.0)) for r in (0.6, 0.71)},
    **{f"slopes {p:g}, {r:g}": _set(measure_slopes={"pca": p, "rigid": r}) for p, r in ((0.62, 0.2), (0.8, 0.45), (0.62, 0.0))},
    "no slopes": _set(measure_slopes={}),
    **{f"straying factor {c:g}": _set(consensus=c) for c in (1.5, 3.0, 4.0)},
    "straying spares no σ": _set(consensus_evidenced=False),
    **{f"own copies against {g:g}": _set(gap_prior=g) for g in (30.0, 300.0)},
    **{f"blend factors {f}": _set(blend_within=f) for f in ((2.0, 1.5, 2.0), (2.0, 3.0, 2.0), (2.0, 2.0, 2.0))},
}


def reblend(fill: AutoFill, gappy, change) -> np.ndarray:
    """The take re-blended (mm) from ``fill``'s estimates with ``change`` applied to a copy."""
    variant = copy.copy(fill)
    variant._measures = dict(fill._measures)
    change(variant)
    return FillMethod.transform(variant, gappy).motion.in_units("mm").positions


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--set", choices=sorted(SETS), default="first")
    ap.add_argument("--seeds", default="0:2", help="A:B, seeds A to B-1")
    ap.add_argument("--cases", nargs="+", help="default: the set's cases")
    ap.add_argument("--json", type=Path, help="also write each variant's per-trial RMSE here (for --combine)")
    ap.add_argument("--combine", nargs="+", type=Path, metavar="JSON",
                    help="instead: the mean ratio over the sets these runs wrote, with a bootstrap interval")
    args = ap.parse_args()
    if args.combine:
        return combine([json.loads(p.read_text()) for p in args.combine])
    take_list, cases = SETS[args.set]
    cases = tuple(args.cases or cases)
    lo, hi = map(int, args.seeds.split(":"))
    model = load_model(shipped_model_path())
    overall: dict[str, dict[str, list[float]]] = {}
    paired: dict[tuple, list[tuple[float, float]]] = {}
    for take_name, take, with_network in take_list():
        truth = take.in_units("mm").positions
        for case in cases:
            for seed in range(lo, hi):
                mask = case_mask(take, case, seed)
                if mask is None:
                    continue
                gappy = take.with_positions(apply_mask(take.positions, mask))
                fill = AutoFill(model=model, use_network=with_network, edges="fill")
                fill.transform(gappy)
                peers = {p: fill._estimates[p] for p in PEERS if p in fill._estimates}
                for variant, change in VARIANTS.items():
                    record(variant, reblend(fill, gappy, change), peers, truth, mask, take_name, case, overall, paired)
        print(f"filled {take_name}", flush=True)
    report(f"{args.set} {lo}:{hi}", cases, overall, paired)
    base = {c: np.mean(v) for c, v in overall["shipped"].items()}
    print("\nmean ratio to the shipped settings over the case means")
    for variant, by_case in overall.items():
        print(f"  {variant:<32}{np.mean([np.mean(v) / base[c] for c, v in by_case.items()]):.3f}")
    if args.json:
        args.json.write_text(json.dumps({"set": args.set, "seeds": args.seeds, "overall": overall}))
    return 0


def mean_ratio(runs: list[dict], variant: str, draw=None) -> float:
    """Mean over runs of the mean over cases of (variant's mean RMSE / shipped's); ``draw``
    (run index, case) -> trial indices resamples the trials."""
    per_run = []
    for i, run in enumerate(runs):
        ratios = []
        for case, shipped in run["overall"]["shipped"].items():
            idx = np.arange(len(shipped)) if draw is None else draw(i, case, len(shipped))
            ratios.append(np.mean(np.asarray(run["overall"][variant][case])[idx]) / np.mean(np.asarray(shipped)[idx]))
        per_run.append(np.mean(ratios))
    return float(np.mean(per_run))


def combine(runs: list[dict], resamples: int = 1000) -> int:
    """Per variant: the mean ratio over the runs' sets, and a 95 % interval from resampling
    each case's trials (seeded; the same draws for every variant, so the variants are paired)."""
    print(f"{'variant':<32}{'mean ratio':>12}{'95 % interval':>20}   " + " / ".join(f"{r['set']} {r['seeds']}" for r in runs))
    draws = []
    for b in range(resamples):
        rng = np.random.default_rng(b)
        cache: dict[tuple[int, str], np.ndarray] = {}

        def draw(i, case, n, rng=rng, cache=cache):
            return cache.setdefault((i, case), rng.integers(0, n, n))
        draws.append(draw)
    for variant in runs[0]["overall"]:
        boots = np.sort([mean_ratio(runs, variant, d) for d in draws])
        per_set = " / ".join(f"{mean_ratio([r], variant):.3f}" for r in runs)
        lo, hi = boots[int(0.025 * resamples)], boots[int(0.975 * resamples) - 1]
        print(f"{variant:<32}{mean_ratio(runs, variant):>12.3f}{f'[{lo:.3f}, {hi:.3f}]':>20}   {per_set}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
