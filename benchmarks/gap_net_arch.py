"""Which architecture for the offline gap network: the shipped bidirectional GRU against
attention over time, trained alike on the same budget and scored on subjects neither saw.

    .venv/bin/python -m benchmarks.gap_net_arch [--steps N] [--threads N]

Issue #22 asks the second network to see both sides of a gap, "bidirectional recurrent, or
attention over time and markers: choose on validation and say what you compared". Both read
what ``nn.bidir`` encodes (each marker about its frame's body centre, 0 where missing, a seen
flag per marker, the centre's velocity; 30 Hz windows of 256 frames) and write every marker:

* ``gru``: the shipped ``nn.bidir_net.BidirNet`` (GRU 256 x 2, both directions; 1.9 M weights);
* ``attention``: :class:`AttentionNet`, a transformer encoder over the window's frames (each
  frame one token: its markers and flags projected to 192, sinusoidal time positions, 4 layers
  of 4-head self-attention, feed-forward 768, pre-norm; 1.8 M weights), so every frame reads
  every other frame of the window at once instead of through a recurrent state. Attention
  over markers as well (a token per marker and frame) would cost 41 times the tokens, too much
  for this machine's budget.

Each is trained by ``nn.bidir_training``'s own pieces (``nn.bidir_windows``' windows, augmentation,
masks, and its loss; the same seed, so the same windows in the same order) for ``--steps`` batches of 16, Adam
with a cosine schedule (lr 1e-3 for the GRU as shipped; 5e-4 with 50 steps of warm-up for the
attention net, the usual setting for a transformer, which diverges more easily), then scored:
RMSE per coordinate (cm) over the masked samples of the validation subject's 64 fixed windows
(``nn.bidir_windows.validation_set``), and on the six subjects' complete marker takes cut to
12 s (``harness.takes``; in neither network's training), cases r20, l3 and l30, seed 0, through
``nn.bidir_fill.BidirFill``. The budget is far below the shipped network's (2400 steps): it
compares the architectures at equal cost on this machine, not their ceilings, and the
transformer's settings (warm-up, dropout 0.1 in every sub-layer) one choice; its peak
learning rate is swept in ``benchmarks.gap_net_lr`` (validation 11.70 / 10.50 / 9.96 / 9.43 cm
at 2e-4 / 5e-4 / 1e-3 / 2e-3, still behind the GRU's 7.92); one seed, the final weights scored.
Figures: ``docs/experiments/gap_net_arch.md``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import torch

from mocapfill.evaluation.runner import score_fill
from mocapfill.nn.bidir_fill import BidirFill
from mocapfill.nn.bidir_net import new_model
from mocapfill.nn.bidir_training import BATCH, batch_tensors, evaluate, optimise_step
from mocapfill.nn.bidir_windows import AUGMENT, Windows, rendered_takes, validation_set

from .harness import DATA, eval_mask, recorded, takes

CASES = ("r20", "l3", "l30")
SEED = 0
#: The peak learning rates of the comparison (the GRU's as shipped) and the warm-up steps.
LEARNING_RATES = {"gru": 1e-3, "attention": 5e-4}
WARMUP_STEPS = {"gru": 0, "attention": 50}


class AttentionNet(torch.nn.Module):
    """``nn.bidir_net.BidirNet``'s inputs and outputs, through self-attention over the frames."""

    def __init__(self, n_markers: int, width: int = 192, depth: int = 4, heads: int = 4, dropout: float = 0.1) -> None:
        super().__init__()
        self.n_markers = n_markers
        self.width = width
        self.inp = torch.nn.Linear(4 * n_markers + 3, width)
        layer = torch.nn.TransformerEncoderLayer(width, heads, 4 * width, dropout, batch_first=True, norm_first=True)
        self.encoder = torch.nn.TransformerEncoder(layer, depth, enable_nested_tensor=False)
        self.norm = torch.nn.LayerNorm(width)
        self.out = torch.nn.Linear(width, 3 * n_markers)

    def positions(self, t: int, device) -> torch.Tensor:
        pos = torch.arange(t, device=device, dtype=torch.float32)[:, None]
        freq = torch.exp(torch.arange(0, self.width, 2, device=device, dtype=torch.float32)
                         * (-math.log(10000.0) / self.width))
        pe = torch.zeros(t, self.width, device=device)
        pe[:, 0::2], pe[:, 1::2] = torch.sin(pos * freq), torch.cos(pos * freq)
        return pe

    def forward(self, coords, seen, velocity, lengths=None):
        b, t, k, _ = coords.shape
        x = torch.cat([coords.reshape(b, t, 3 * k), seen.reshape(b, t, k), velocity], dim=-1)
        h = self.inp(x) + self.positions(t, x.device)
        pad = None
        if lengths is not None and int(lengths.min()) < t:
            pad = torch.arange(t, device=x.device)[None, :] >= lengths.to(x.device)[:, None]
        h = self.norm(self.encoder(h, src_key_padding_mask=pad))
        return self.out(h).reshape(b, t, k, 3)

    def numpy(self):
        """What the gap fill runs (``nn.bidir.reconstruct_at_rate``): numpy arrays in and out, here
        through this module in torch (the shipped GRU's numpy form is ``nn.arrays``)."""
        def run(coords, seen, velocity):
            with torch.no_grad():
                return self(*(torch.from_numpy(a) for a in (coords, seen, velocity))).numpy()
        return run


def build(arch: str, labels, top, bottom, offsets):
    model = new_model(labels, top, bottom, offsets)
    if arch == "attention":
        model.net = AttentionNet(len(labels))
    return model


def train(arch: str, steps: int, log=print, lr: float | None = None):
    """The network ``arch`` after ``steps`` batches (``lr``: the peak learning rate, default
    :data:`LEARNING_RATES`'s), its seconds of training, validation RMSE and weights."""
    torch.manual_seed(SEED)
    train_takes, val_takes, labels, top, bottom, offsets = rendered_takes(DATA)
    model = build(arch, labels, top, bottom, offsets)
    val = validation_set(val_takes, model)
    val_batches = [batch_tensors(val[i:i + BATCH], model) for i in range(0, len(val), BATCH)]
    lr = LEARNING_RATES[arch] if lr is None else lr
    warmup = WARMUP_STEPS[arch]
    opt = torch.optim.Adam(model.net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: min(1.0, (s + 1) / warmup) if s < warmup else
        0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * (s - warmup) / max(1, steps - warmup))))
    windows = Windows(train_takes, AUGMENT, model.rate, model.window)
    rng = np.random.default_rng(SEED)
    t0 = time.time()
    model.net.train()
    for step in range(steps):
        loss = optimise_step(model, opt, batch_tensors([windows.draw(rng) for _ in range(BATCH)], model))
        sched.step()
        if (step + 1) % 100 == 0:
            log(f"  {arch} step {step + 1}/{steps}: loss {loss:.5f}, {time.time() - t0:.0f} s")
    seconds = time.time() - t0
    score = evaluate(model, val_batches)
    model.net.eval()
    return model, seconds, score, sum(p.numel() for p in model.net.parameters())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rows, info = {}, {}
    subjects = sorted({t.subject for t in takes()}, key=[t.subject for t in takes()].index)
    for arch in ("gru", "attention"):
        model, seconds, score, weights = train(arch, args.steps)
        info[arch] = (seconds, score, weights)
        print(f"{arch}: {weights} weights, {seconds:.0f} s of training, validation {score:.3f} cm", flush=True)
        fill = BidirFill(model=model)
        for case in CASES:
            per = {}
            for t in takes():
                per.setdefault(t.subject, []).append(score_fill(fill, t.motion, eval_mask(t.motion, case, SEED)).rmse_cm)
            rows[(arch, case)] = {s: float(np.mean(v)) for s, v in per.items()}
            print(f"  {case}: " + ", ".join(f"{s} {v:.2f}" for s, v in rows[(arch, case)].items()), flush=True)
    lines = [f"Both trained for {args.steps} batches of {BATCH} windows on {args.threads} CPU threads (seed {SEED}).", "",
             "| network | weights | training (s) | validation RMSE (cm) |", "|---|---|---|---|"]
    for arch, (seconds, score, weights) in info.items():
        lines.append(f"| {arch} | {weights} | {seconds:.0f} | {score:.3f} |")
    lines += ["", "Subjects' complete takes cut to 12 s, seed 0: RMSE per coordinate (cm) over the removed samples, "
              "mean over the subject's takes; best of each row in bold.", "",
              "| case | subject | gru | attention |", "|---|---|---|---|"]
    for case in CASES:
        for s in subjects + ["mean of the six"]:
            vals = {a: (np.mean(list(rows[(a, case)].values())) if s == "mean of the six" else rows[(a, case)][s])
                    for a in info}
            best = min(vals.values())
            cells = [f"**{v:.2f}**" if v == best else f"{v:.2f}" for v in vals.values()]
            lines.append(f"| {case} | {s} | " + " | ".join(cells) + " |")
    print("\n" + "\n".join(lines))
    return 0


if __name__ == "__main__":
    with recorded("gap_net_arch"):
        status = main()
    raise SystemExit(status)
