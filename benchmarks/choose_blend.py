"""Choose the default fill's blend factors (``fill.auto.BLEND_WITHIN``, one per crowd bin) and
the scale of the rigid fill's σ on long gaps (``fill.auto.RIGIDITY_SCALE``) on validation takes,
never on the test take 85_02.

    .venv/bin/python benchmarks/choose_blend.py [--model M] [--weights W] [--no-rigidity]

Per crowd bin (share of the other markers missing during the gap: < 10 %, 10-30 %, 30 % or
more), the factor f blends the candidates whose σ is within f of the best one (1: the best
alone; inf: all by 1/σ²). Every combination of factors is scored on the cases r3, r20, r30,
l3 and l30 (evaluation.cases; r3 = random N(10, 5)-frame gaps over 3 % of the samples, the
sparse gaps of a good take) of the validation takes, 4 seeds; the combination with the
lowest mean relative error (each case's RMSE over the best combination's for that case, so
that the long gaps' centimetres do not outweigh the short gaps') wins. The methods'
estimates and σ do not depend on the factors, so each take and gap pattern is filled once and
only the blend is redone per combination.

Besides the network's validation takes (02_01, HDM_dg) and an 8 s crop of HDM_bd, CROPS adds
take-length crops of 85_12 and 135_02 (810 frames, the length of 85_02) for the long-gap cases
only, where one gap covers most of a short take; the network trained on those takes, so they
are filled without it (for a few markers missing it is rarely within reach of the best σ).

Measured (4 seeds; the shipped network and weights, PCA aligned from 41 frames, rigid donors
weighted by steadiness, the take's probes as shipped: copies on the gaps' own markers, long
gaps without room there on another marker counted half, for their source gap's kind; a long
gap's rigidity measure pooled with its kind's σ by the frames it saw): best (2, inf, 2) with
rigid scale 0.75, mean relative error 1.004; mean RMSE r3 0.194, r20 0.502, r30 0.713, l3
1.125, l30 8.043 cm; (2, 3, 2) 1.004 (r30 0.711); scale 0.5: 1.004 (l3 1.121, l30 8.061), 1.0:
1.007 (l3 1.144, l30 8.041); (2, inf, 1.5): 1.005 (l30 8.006). Shipped: (2, inf, 2) with scale
1.0, since benchmarks/take_probes.py's validation takes and cases prefer it (300-frame gaps
0.862 against 0.920 cm, l30 3.70 against 3.75, l3 0.792 against 0.793) by more than these
prefer 0.75. Those runs came before gaps at the take's ends were probed at the other end; with
that (σ of the parts starting from the validation σ, a variant not shipped) the best was
(3, inf, 2) with scale 0.75, 1.004, against 1.008 for (2, inf, 2) with 1.0; not rerun with the
shipped variant (the σ of gaps at an end starting from that of the gaps inside, on the take). Before pooling the rigidity
(the measure alone was the rigid σ) the best was (2, inf, 2) with scale 1.0, 1.003: r3 0.194,
r20 0.504, r30 0.711, l3 1.160, l30 8.040 cm. Before the fallback to another
marker (own markers only) the best was (2, 3, 2): r3 0.192, r20 0.507, r30 0.723, l3 1.148,
l30 7.636. With the earlier probes (the pattern moved to other markers) it was (2, inf, 1.5):
r3 0.192, r20 0.552, r30 0.823, l3 1.164, l30 9.285 (benchmarks/take_probes.py compares the
probes).
Tried and dropped: weighing a long gap's PCA estimate by its error on the gap's nearest donor,
hidden and filled from the other donors over the gap's frames (σ = k x that error, k 0.3-1.2;
the error's log correlates 0.55 with the PCA's actual error's on real l3/l30 gaps): l30 gained
(8.63 against 9.29 cm at k = 0.6) but l3 (1.35 against 1.19) and r20 (0.62 against 0.55) lost.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from mocapfill import read_motion  # noqa: E402
from mocapfill.evaluation.cases import case_mask  # noqa: E402
from mocapfill.corruption import apply_mask, random_gaps, recorded_gaps  # noqa: E402
from mocapfill.fill.auto import BLEND_WITHIN, RIGIDITY_SCALE, AutoFill, Weights  # noqa: E402
from mocapfill.nn.modelfile import load_model  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
TAKES = ["c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d", "c3d/hdm05/HDM_bd_01-02_01_120.c3d"]
CROPS = [("c3d/cmu41/85_12.c3d", start) for start in (0, 1300, 2600)] + \
    [("c3d/cmu41/135_02.c3d", start) for start in (0, 1300, 2600, 3900)]
CROP_FRAMES = 810
FACTORS = (1.0, 1.5, 2.0, 3.0, float("inf"))
SCALES = (0.5, 0.75, 1.0, 1.25, 1.5, 2.0)
CASES = ("r3", "r20", "r30", "l3", "l30")
LONG_CASES = ("l3", "l30")


class _Cached(AutoFill):
    """AutoFill that keeps the estimates and σ of its first transform (same take, same gaps)."""

    def transform(self, motion):
        if not hasattr(self, "_estimates"):
            return super().transform(motion)
        from mocapfill.fill.base import FillMethod

        return FillMethod.transform(self, motion)


RECORDED = "c3d/real-gaps/numediart_03_rolling.c3d"  # 68 markers at 175 Hz, 23 % missing


@functools.lru_cache(maxsize=1)
def recorded_pattern() -> tuple[np.ndarray, float]:
    """The recording's missing samples (frames, markers) and its rate, read once."""
    recording = read_motion(DATA / RECORDED)
    return recording.missing[:, recording.fillable], recording.rate


def mask_for(take, case: str, seed: int) -> np.ndarray:
    """The evaluation cases (``evaluation.cases``), r3 (random N(10, 5)-frame gaps over 3 % of
    the samples) and rec: the gaps of a recording with real occlusions, a window as long as
    the take and a random recorded marker for each of its markers
    (``corruption.recorded_gaps``), a marker missing throughout left whole."""
    elig = ~take.missing & take.fillable[None, :]
    if case == "r3":
        return random_gaps(take.n_frames, take.n_points, 0.03, np.random.default_rng(seed), eligible=elig)
    if case == "rec":
        pattern, rate = recorded_pattern()
        mask = recorded_gaps(pattern, rate, take.n_frames, take.n_points, take.rate, np.random.default_rng(seed),
                             np.flatnonzero(take.fillable))
        mask &= elig
        mask[:, (mask | take.missing).all(axis=0)] = False  # nothing to fill such a marker from
        return mask
    return case_mask(take, case, seed)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default=str(ROOT / "src/mocapfill/data/models/lstm-cmu41.pt"))
    ap.add_argument("--weights", default=str(ROOT / "src/mocapfill/data/models/auto-weights.json"))
    ap.add_argument("--seeds", type=int, default=4, help="gap draws per take and case (seeds 10, 11, ...)")
    ap.add_argument("--no-rigidity", dest="rigidity", action="store_false",
                    help="weigh long gaps' rigid estimates by the σ of their kind of gap, as before RigidFill.rigidity_")
    args = ap.parse_args()
    weights = Weights.from_dict(json.loads(Path(args.weights).read_text()))
    model = load_model(args.model)
    takes = []  # (take, cases, with the network)
    for rel in TAKES:
        t = read_motion(DATA / rel)
        # the long HDM_bd take: an 8 s crop, so the long-gap cases resemble a short take's
        takes.append((t.frames(600, 1560) if t.n_frames > 2000 else t, CASES, True))
    for rel, start in CROPS:
        takes.append((read_motion(DATA / rel).frames(start, start + CROP_FRAMES), LONG_CASES, False))
    combos = list(itertools.product(FACTORS, FACTORS, FACTORS, SCALES if args.rigidity else (1.0,)))
    errors = {c: {case: [] for case in CASES} for c in combos}
    for take, cases, with_network in takes:
        truth = take.in_units("mm").positions
        for case in cases:
            for seed in range(10, 10 + args.seeds):
                mask = mask_for(take, case, seed)
                gappy = take.with_positions(apply_mask(take.positions, mask))
                fill = _Cached(model=model, weights=weights, rigidity=args.rigidity, use_network=with_network, edges="fill")
                for combo in combos:
                    fill.blend_within, fill.rigidity_scale = combo[:3], combo[3]
                    out = fill.transform(gappy).motion.in_units("mm").positions
                    e = (out[mask] - truth[mask]) / 10.0
                    errors[combo][case].append(float(np.sqrt(np.nanmean(e**2))))
        print(f"filled {take.n_frames}-frame take", flush=True)
    mean = {c: {case: float(np.mean(v)) for case, v in d.items()} for c, d in errors.items()}
    best_case = {case: min(m[case] for m in mean.values()) for case in CASES}
    score = {c: float(np.mean([m[case] / best_case[case] for case in CASES])) for c, m in mean.items()}
    ranked = sorted(score, key=score.get)
    now = tuple(BLEND_WITHIN) + (RIGIDITY_SCALE if args.rigidity else 1.0,)
    print(f"{'factors (crowd < 10 %, 10-30 %, >= 30 %), rigid scale':<56}" + "".join(f"{c:>8}" for c in CASES)
          + f"{'rel. err':>10}")
    for c in ranked[:8] + ([now] if now not in ranked[:8] else []):
        print(f"{str(c):<56}" + "".join(f"{mean[c][case]:>8.3f}" for case in CASES) + f"{score[c]:>10.3f}")
    print(f"best on validation: {ranked[0]} (now fill.auto.BLEND_WITHIN, RIGIDITY_SCALE: {now})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
