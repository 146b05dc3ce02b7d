"""The attention network of ``benchmarks.gap_net_arch`` at other peak learning rates, so that its
comparison with the GRU does not rest on one untuned setting.

    .venv/bin/python -m benchmarks.gap_net_lr [--lrs 1e-3 2e-4] [--steps N] [--threads N]

Each rate trains the same network on the same windows in the same order (``gap_net_arch.train``:
same seed, batches, warm-up and cosine schedule, only the peak rate changed) and is scored on the
validation subject's fixed windows (``nn.bidir_windows.validation_set``), which is how
``gap_net_arch`` chooses. Nothing here reads the six subjects' takes: the rate is chosen on
validation alone. The GRU (1e-3) and the attention net at 5e-4 scored 7.92 and 10.50 cm there
(``docs/experiments/gap_net_arch.md``, 1000 batches, 2 threads). Figures:
``docs/experiments/gap_net_lr.md``.
"""

from __future__ import annotations

import argparse

import torch

from .gap_net_arch import train
from .harness import recorded


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lrs", type=float, nargs="+", default=[1e-3, 2e-4])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    for lr in args.lrs:
        _, seconds, score, weights = train("attention", args.steps, lr=lr)
        rows.append((lr, seconds, score, weights))
        print(f"attention, peak lr {lr:g}: {weights} weights, {seconds:.0f} s of training, validation {score:.3f} cm",
              flush=True)
    print(f"\nattention network, {args.steps} batches on {args.threads} CPU thread(s), seed 0; validation RMSE (cm)\n")
    print("| peak lr | training (s) | validation RMSE (cm) |\n|---|---|---|")
    for lr, seconds, score, _ in rows:
        print(f"| {lr:g} | {seconds:.0f} | {score:.3f} |")
    return 0


if __name__ == "__main__":
    with recorded("gap_net_lr"):
        status = main()
    raise SystemExit(status)
