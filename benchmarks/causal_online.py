"""The causal fill (``fill --online``) against the network's online mode, and its latency as a stream.

    .venv/bin/python -m benchmarks.causal_online

Per complete take of the six subjects (``harness.takes``: cut to 12 s) and case r20, l3, rec
(``harness.eval_mask``, seeds 0-2): RMSE per coordinate (cm) over the removed samples the fill
filled, and the share filled, of ``CausalFill(edges="fill")`` and of the shipped LSTM run
online (``NetworkFill(online=True)``, where the take holds its markers at its rate). Then the
stream: ``CausalFiller.step`` frame by frame on 85_02 with r20 gaps on one thread, its per-frame
latency (p50, p99 over the three seeds' frames) and the largest difference from the batch fill.
Subject 85 trained the network and 85_02 is a development take; the causal fill learns
nothing but the take's own past. Its figures: ``docs/experiments/causal_online.md``.
"""

from __future__ import annotations

import time

import numpy as np

from mocapfill.fill.auto import shipped_model_path
from mocapfill.fill.causal import CausalFill, CausalFiller
from mocapfill.fill.network import NetworkFill
from mocapfill.nn.modelfile import load_model

from .harness import corrupt, eval_mask, recorded, squared_error, takes

CASES = ("r20", "l3", "rec")
SEEDS = (0, 1, 2)


def main() -> None:
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    model = load_model(shipped_model_path())
    print("| take | case | causal | lstm online |\n|---|---|---|---|")
    for take in takes():
        for case in CASES:
            cells = []
            for name in ("causal", "lstm online"):
                sse = n = left = total = 0
                for seed in SEEDS:
                    mask = eval_mask(take.motion, case, seed)
                    gappy = corrupt(take.motion, mask)
                    try:
                        method = CausalFill(edges="fill") if name == "causal" else \
                            NetworkFill(model, edges="fill", online=True)
                        filled = method.fit_transform(gappy).motion
                    except Exception:  # noqa: BLE001 - the network refuses another rate or marker set
                        break
                    s, c, u = squared_error(take.motion, filled, mask)
                    sse, n, left, total = sse + s, n + c, left + u, total + int(mask.sum())
                cells.append(f"{np.sqrt(sse / n):.2f} ({100 * (1 - left / total):.0f} %)" if n else "–")
            print(f"| {take.name} | {case} | {cells[0]} | {cells[1]} |", flush=True)
    take = next(t for t in takes() if t.name == "85_02").motion
    latencies, worst = [], 0.0
    for seed in SEEDS:
        gappy = corrupt(take, eval_mask(take, "r20", seed))
        batch = CausalFill(edges="fill").fit_transform(gappy).motion.positions * take.scale_to_mm()
        stream = CausalFiller(take.n_points, take.rate)
        for t, frame in enumerate(gappy.positions * take.scale_to_mm()):
            t0 = time.perf_counter()
            out = stream.step(frame)
            latencies.append(time.perf_counter() - t0)
            both = np.isfinite(out).all(axis=1) & np.isfinite(batch[t]).all(axis=1)
            worst = max(worst, float(np.abs(out[both] - batch[t][both]).max(initial=0.0)))
    ms = 1e3 * np.array(latencies)
    print(f"\nstream on 85_02, r20, one thread: per frame p50 {np.percentile(ms, 50):.2f} ms, "
          f"p99 {np.percentile(ms, 99):.2f} ms (a 120 Hz frame lasts 8.3 ms); "
          f"largest difference from the batch fill {worst:.1e} mm")


if __name__ == "__main__":
    with recorded("causal_online"):
        main()
