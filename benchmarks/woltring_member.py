"""Would Woltring's spline pay as a member of the default fill? The ceiling of what adding it can gain.

Issue #43: ``woltring`` joins the default fill only if cross-validation says it helps. Fitting
and cross-validating a blend with one member more costs a new first stage on every draw of
``benchmarks.blend_cv`` (about half an hour on 2 cores) and a blend refit; before paying for it,
this measures an upper bound of the gain: on the cross-validation's evaluation draws (every
shared take cut to 12 s, the cases r20, r30, l3 whose gaps Woltring's spline can fill; seeds
0-2), each gap is filled by the *best possible blend* of the members' estimates (the convex
weights that minimise that gap's squared error against the truth, from the members' error Gram
matrix: no fitted blend can do better with those members on that gap), once without and once
with ``woltring`` among the members. Pooled over the draws per case, the relative gain of the
second over the first bounds what a fitted blend could gain from the member. The per-gap oracle
(the single best member per gap) and each spline alone are printed beside it.

Decision rule (the bar issue #42 set for the gap network): the member stays out unless the
ceiling improves some case by at least 2 %.

    .venv/bin/python -m benchmarks.woltring_member      # about 15 min on 2 cores; writes docs/experiments/woltring-member.md
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.optimize import minimize

from mocapfill.ensemble.auto import AutoFill
from mocapfill.methods import get_method

from .harness import EVAL_SEEDS, corrupt, eval_mask, recorded, takes

CASES = ("r20", "r30", "l3")
#: the bar a member must clear (issue #42's, for the gap network)
MIN_GAIN = 0.02
FIRST_STAGE = AutoFill(network="shipped", gap_network="shipped")


def best_blend_sse(gram: np.ndarray) -> float:
    """min wᵀGw over convex weights w (Σw = 1, w ≥ 0): the best any blend of these estimates can do.

    >>> round(best_blend_sse(np.array([[1.0, 0.0], [0.0, 1.0]])), 6)   # two independent errors
    0.5
    """
    k = gram.shape[0]
    if k == 1:
        return float(gram[0, 0])
    start = np.full(k, 1.0 / k)
    res = minimize(lambda w: w @ gram @ w, start, jac=lambda w: 2 * gram @ w, method="SLSQP",
                   bounds=[(0.0, 1.0)] * k, constraints=({"type": "eq", "fun": lambda w: w.sum() - 1.0},))
    return float(min(res.fun, gram.diagonal().min()))


def gap_errors(take, case: str, seed: int) -> list[dict[str, np.ndarray]]:
    """Per gap of one draw, each member's error (cm, (samples, 3)) where it filled the whole gap."""
    mask = eval_mask(take.motion, case, seed)
    gappy = corrupt(take.motion, mask)
    estimates = FIRST_STAGE.estimate(gappy)
    woltring = get_method("woltring").transform(gappy).motion.in_units("mm").positions
    truth = take.motion.in_units("mm").positions
    gaps = estimates.gaps
    pt, fr, offsets = gaps.samples((gappy.n_frames, gappy.n_points))
    values = dict(estimates.values)
    values["woltring"] = woltring[fr, pt]
    bounds = list(offsets) + [len(pt)]
    out = []
    for g in range(len(offsets)):
        sl = slice(bounds[g], bounds[g + 1])
        if not mask[fr[sl], pt[sl]].all():  # a gap of the take itself, not of this draw's mask
            continue
        t = truth[fr[sl], pt[sl]]
        errs = {m: (v[sl] - t) / 10.0 for m, v in values.items() if np.isfinite(v[sl]).all()}
        if errs:
            out.append(errs)
    return out


def pooled(gaps: list[dict[str, np.ndarray]], members) -> tuple[float, float]:
    """(best-blend RMSE, per-gap-oracle RMSE) in cm over the gaps any of ``members`` filled."""
    sse_blend = sse_oracle = n = 0.0
    for errs in gaps:
        names = [m for m in members if m in errs]
        if not names:
            continue
        e = np.stack([errs[m].ravel() for m in names])
        gram = e @ e.T
        sse_blend += best_blend_sse(gram)
        sse_oracle += gram.diagonal().min()
        n += e.shape[1]
    return float(np.sqrt(sse_blend / n)), float(np.sqrt(sse_oracle / n))


def alone(gaps, member: str) -> tuple[float, float]:
    """(RMSE over the gaps ``member`` filled, the share of gaps it filled)."""
    got = [errs[member] for errs in gaps if member in errs]
    if not got:
        return float("nan"), 0.0
    e = np.concatenate([g.ravel() for g in got])
    return float(np.sqrt((e ** 2).mean())), len(got) / len(gaps)


def main() -> int:
    members = FIRST_STAGE.runnable()
    print("# Woltring's spline as a member of the default fill: the ceiling of its gain\n")
    print(f"Every shared take cut to 12 s, seeds {', '.join(map(str, EVAL_SEEDS))}; RMSE per coordinate (cm) "
          f"over the draws' gaps. *best blend*: per gap the convex weights of the members' estimates with the lowest "
          f"error against the truth (no fitted blend can beat it); *oracle*: the single best member per gap.\n")
    print("| case | gaps | best blend without | best blend with woltring | ceiling of the gain | oracle without | "
          "oracle with | spline alone | woltring alone (gaps filled) |")
    print("|---|---|---|---|---|---|---|---|---|")
    gains = {}
    for case in CASES:
        gaps = []
        for take in takes():
            for seed in EVAL_SEEDS:
                gaps += gap_errors(take, case, seed)
                print(f"  {case} {take.name} {seed}", file=sys.stderr, flush=True)
        without_blend, without_oracle = pooled(gaps, members)
        with_blend, with_oracle = pooled(gaps, members + ("woltring",))
        gains[case] = 1.0 - with_blend / without_blend
        spline, _ = alone(gaps, "spline")
        wolt, share = alone(gaps, "woltring")
        print(f"| {case} | {len(gaps)} | {without_blend:.3f} | {with_blend:.3f} | {100 * gains[case]:.1f} % | "
              f"{without_oracle:.3f} | {with_oracle:.3f} | {spline:.3f} | {wolt:.3f} ({100 * share:.0f} %) |")
    verdict = "joins" if max(gains.values()) >= MIN_GAIN else "stays out"
    print(f"\nThe largest ceiling of the gain is {100 * max(gains.values()):.1f} % ({max(gains, key=gains.get)}); "
          f"the bar is {100 * MIN_GAIN:.0f} %: `woltring` {verdict} of the default fill.")
    return 0


if __name__ == "__main__":
    with recorded("woltring-member"):
        sys.exit(main())
