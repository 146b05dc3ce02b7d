"""Training the offline gap network (:mod:`mocapfill.nn.bidir`) on rendered skeletal motion.

    python -m mocapfill.nn.bidir_training --data ../shared/data --out gapnet.pt [--epochs N]

The motion is every skeletal take in the data folder rendered to the 41 CMU markers
(``synth.corpus.render_corpus``) less the subjects held out: subject 02's motions (``02_01`` is
also a complete marker take, one of the six subjects the fills are scored on) and the
validation subject's. Each training window is a stretch of a take resampled at a random speed
(0.8-1.25x) to the network's rate, augmented as ``synth.augment`` does (heading, mirror, body
size, marker placement), with a fresh mask of one of three kinds: random short gaps (5-40 % of
the samples), one 1-5 s occlusion of 1-38 markers (a random set or the markers nearest one,
like a body part turned away), or a few shorter occlusions over random gaps. The loss is the
squared error over the missing samples, and a tenth of it over the seen ones. The network
kept is the one with the least error on the validation subject's windows (fixed, seeded);
a checkpoint after every epoch lets training resume where it stopped.

The takes, the windows and their masks are :mod:`mocapfill.nn.bidir_windows`; this module holds
the batches, the loss, the optimiser's step, the run, fine-tuning on a take, the model card and
the command line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from ..motion import Motion
from .bidir import BidirModel, encode_window, load_bidir, resample, up_rotation
from .bidir_net import new_model, save_bidir, trainable
from .bidir_windows import AS_IT_IS, AUGMENT, HELD_OUT, SPEED, VALIDATION, Windows, rendered_takes, validation_set

SEEN_WEIGHT = 0.1
BATCH = 16


def batch_tensors(windows: list[tuple[np.ndarray, np.ndarray]], model: BidirModel):
    """Padded (coords, seen, velocity, target, weight, lengths) for a list of (window, mask), as
    ``model`` reads them.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.bidir_net import new_model
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(take.names, top=[23, 24], bottom=[8, 15], width=8, depth=1)  # tiny, untrained
    >>> windows = Windows([take], AS_IT_IS, model.rate, model.window)
    >>> rng = np.random.default_rng(0)
    >>> batch = batch_tensors([windows.draw(rng), windows.draw(rng)], model)
    >>> [tuple(t.shape)[:1] for t in batch], tuple(batch[0].shape[2:])
    ([(2,), (2,), (2,), (2,), (2,), (2,)], (41, 3))
    """
    n = max(len(w) for w, _ in windows)
    k = windows[0][0].shape[1]
    coords = np.zeros((len(windows), n, k, 3), np.float32)
    seen = np.zeros((len(windows), n, k), np.float32)
    velocity = np.zeros((len(windows), n, 3), np.float32)
    target = np.zeros((len(windows), n, k, 3), np.float32)
    weight = np.zeros((len(windows), n, k), np.float32)
    for i, (w, m) in enumerate(windows):
        c, s, v, centres = encode_window(model, np.where(m[..., None], np.nan, w))
        coords[i, :len(w)], seen[i, :len(w)], velocity[i, :len(w)] = c, s, v
        known = np.isfinite(w).all(axis=2)  # a take's own gaps (fine-tuning) teach nothing
        target[i, :len(w)] = np.where(known[..., None], (w - centres[:, None]) / model.scale_mm, 0.0)
        weight[i, :len(w)] = np.where(known, np.where(m, 1.0, SEEN_WEIGHT), 0.0)
    lengths = torch.tensor([len(w) for w, _ in windows])
    return tuple(torch.from_numpy(a) for a in (coords, seen, velocity, target, weight)) + (lengths,)


def step_loss(model: BidirModel, batch, device: str = "cpu") -> torch.Tensor:
    """The training loss of ``batch`` (:func:`batch_tensors`): squared error over the missing samples and a tenth of it over the seen ones.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.bidir_net import new_model
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(take.names, top=[23, 24], bottom=[8, 15], width=8, depth=1)  # tiny, untrained
    >>> windows = Windows([take], AS_IT_IS, model.rate, model.window)
    >>> batch = batch_tensors([windows.draw(np.random.default_rng(0))], model)
    >>> loss = step_loss(model, batch)
    >>> loss.shape, float(loss.detach()) >= 0
    (torch.Size([]), True)
    """
    coords, seen, velocity, target, weight, lengths = (t.to(device) if i < 5 else t for i, t in enumerate(batch))
    out = model.net(coords, seen, velocity, lengths)
    return (weight.unsqueeze(-1) * (out - target) ** 2).sum() / (3 * weight.sum())


def optimise_step(model: BidirModel, opt: torch.optim.Optimizer, batch, device: str = "cpu") -> float:
    """One optimiser step on ``batch`` (:func:`batch_tensors`), its loss: the step every training
    of a gap network takes (the full run, fine-tuning on a take, the architecture comparison), so
    that they differ only in what they train on and for how long; gradients clipped to norm 1, as
    the shipped network was trained.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.bidir_net import new_model
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(take.names, top=[23, 24], bottom=[8, 15], width=8, depth=1)  # tiny, untrained
    >>> windows = Windows([take], AS_IT_IS, model.rate, model.window)
    >>> batch = batch_tensors([windows.draw(np.random.default_rng(0))], model)
    >>> opt = torch.optim.Adam(model.net.parameters(), lr=1e-3)
    >>> before = float(step_loss(model, batch).detach())
    >>> optimise_step(model, opt, batch) == before  # the loss before the step
    True
    """
    loss = step_loss(model, batch, device)
    opt.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(model.net.parameters(), 1.0)
    opt.step()
    return float(loss.detach())


def evaluate(model: BidirModel, batches, device: str = "cpu") -> float:
    """RMSE per coordinate (cm) over the missing samples of the validation windows.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.bidir_net import new_model
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(take.names, top=[23, 24], bottom=[8, 15], width=8, depth=1)  # tiny, untrained
    >>> batches = [batch_tensors(validation_set([take], model, count=2), model)]
    >>> score = evaluate(model, batches)
    >>> isinstance(score, float), score > 0
    (True, True)
    """
    model.net.eval()
    sse, n = 0.0, 0
    with torch.no_grad():
        for batch in batches:
            coords, seen, velocity, target, weight = (t.to(device) for t in batch[:5])
            out = model.net(coords, seen, velocity, batch[5])
            missing = (weight == 1.0).unsqueeze(-1).expand_as(out)
            sse += float(((out - target)[missing] ** 2).sum())
            n += int(missing.sum())
    return float(np.sqrt(sse / max(n, 1))) * model.scale_mm / 10.0


def train(data: Path, out: Path, epochs: int = 20, batches_per_epoch: int = 120, seed: int = 0, width: int = 256,
          depth: int = 2, lr: float = 1e-3, threads: int | None = None, log=print, device: str = "cpu"
          ) -> BidirModel:
    """Train a gap network on ``data``'s rendered motion and write the best epoch's to ``out``
    (the defaults are the shipped network's run: 68 minutes on two CPU cores); a checkpoint
    beside ``out`` resumes a stopped run exactly.

    Examples
    --------
    >>> import inspect
    >>> defaults = {k: p.default for k, p in inspect.signature(train).parameters.items() if p.default is not p.empty}
    >>> defaults["epochs"], defaults["batches_per_epoch"], defaults["width"], defaults["depth"]  # the shipped run's
    (20, 120, 256, 2)
    """
    if threads:
        torch.set_num_threads(threads)
    torch.manual_seed(seed)
    train_takes, val_takes, labels, top, bottom, offsets = rendered_takes(data)
    model = new_model(labels, top, bottom, offsets, width, depth)
    val = validation_set(val_takes, model)
    val_batches = [batch_tensors(val[i:i + BATCH], model) for i in range(0, len(val), BATCH)]
    model.net.to(device)
    opt = torch.optim.Adam(model.net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=epochs, eta_min=lr / 20)
    windows = Windows(train_takes, AUGMENT, model.rate, model.window)
    ckpt = out.with_suffix(".checkpoint.pt")
    start, best, history = 0, float("inf"), []
    rng = np.random.default_rng(seed)
    if ckpt.exists():
        state = torch.load(ckpt, weights_only=False, map_location=device)
        model.net.load_state_dict(state["net"])
        opt.load_state_dict(state["opt"])
        sched.load_state_dict(state["sched"])
        start, best, history = state["epoch"], state["best"], state["history"]
        rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"].cpu())
        log(f"resumed at epoch {start} (best validation {best:.3f} cm)")
    frames = sum(t.n_frames for t in train_takes)
    card = {"trained_on": f"{len(train_takes)} rendered takes ({frames} frames at 120 Hz, "
                          f"{frames / 120 / 60:.1f} min) of CMU subjects other than {', '.join(HELD_OUT + VALIDATION)}",
            "validation": f"{len(val_takes)} rendered takes of subject {', '.join(VALIDATION)}",
            "held_out": list(HELD_OUT), "width": width, "depth": depth, "rate": model.rate, "window": model.window,
            "seed": seed, "epochs": epochs, "batches_per_epoch": batches_per_epoch, "batch": BATCH, "lr": lr,
            "torch": str(torch.__version__), "threads": torch.get_num_threads()}
    for epoch in range(start, epochs):
        t0 = time.time()
        model.net.train()
        total = 0.0
        for _ in range(batches_per_epoch):
            total += optimise_step(model, opt, batch_tensors([windows.draw(rng) for _ in range(BATCH)], model), device)
        sched.step()
        score = evaluate(model, val_batches, device)
        history.append({"epoch": epoch + 1, "train_loss": total / batches_per_epoch, "val_rmse_cm": score,
                        "seconds": time.time() - t0})
        if score < best:
            best = score
            model.card = dict(card, best_epoch=epoch + 1, val_rmse_cm=round(score, 4), history=history)
            save_bidir(model, out)
        torch.save({"net": model.net.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
                    "epoch": epoch + 1, "best": best, "history": history, "rng": rng.bit_generator.state,
                    "torch_rng": torch.get_rng_state()}, ckpt)
        log(f"epoch {epoch + 1}/{epochs}: train loss {total / batches_per_epoch:.5f}, validation {score:.3f} cm, "
            f"{time.time() - t0:.0f} s")
    best_model = load_bidir(out)
    best_model.card = dict(best_model.card, history=history)
    save_bidir(best_model, out)
    return best_model


def fine_tune(model: BidirModel, positions: np.ndarray, rate: float, steps: int, seed: int = 0,
              lr: float = 3e-4, batch: int = 8) -> BidirModel:
    """A copy of ``model`` trained further on one take's own observed samples ((frames,
    markers, 3) mm in the model's marker order, NaN where missing), with the training masks cut
    into them: self-supervised, it learns the take's performer, marker placement and motion
    before filling it.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import torch
    >>> from mocapfill.nn.bidir_net import new_model
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(take.names, top=[23, 24], bottom=[8, 15], width=8, depth=1)  # tiny, untrained
    >>> tuned = fine_tune(model, take.positions, take.rate, steps=1, batch=2)
    >>> tuned is not model, tuned.labels == model.labels
    (True, True)
    >>> any(not torch.equal(a, b) for a, b in zip(tuned.net.parameters(), model.net.parameters()))
    True
    """
    tuned = trainable(model)  # a loaded model's network is numpy: training needs the module
    turn = up_rotation(resample(positions, rate, model.rate), model.top, model.bottom)
    take = Motion(positions @ turn.T, model.labels, rate, "mm")
    windows = Windows([take], AS_IT_IS, model.rate, model.window)
    rng = np.random.default_rng(seed)
    generator_state = torch.get_rng_state()
    torch.manual_seed(seed)
    opt = torch.optim.Adam(tuned.net.parameters(), lr=lr)
    tuned.net.train()
    for _ in range(steps):
        tensors = batch_tensors([windows.draw(rng) for _ in range(batch)], tuned)
        if float(tensors[4].sum()) == 0:
            continue
        optimise_step(tuned, opt, tensors)
    tuned.net.eval()
    torch.set_rng_state(generator_state)
    return tuned


def card_text(model: BidirModel, path: Path) -> str:
    """The model card (markdown) for the model file at ``path``.

    Examples
    --------
    >>> import numpy as np, torch
    >>> _ = torch.manual_seed(0)
    >>> model = new_model(["A", "B", "C"], top=[0], bottom=[2], width=8, depth=1, window=16)
    >>> from pathlib import Path
    >>> text = card_text(model, Path("gapnet.pt"))
    >>> text.splitlines()[0], "GRU 8 x 1" in text
    ('# Model card: gapnet.pt', True)
    """
    c = model.card
    params = sum(int(np.prod(v.shape)) for v in model.net.state_dict().values())  # the module or its numpy form
    history = c.get("history", [])
    seconds = sum(h["seconds"] for h in history)
    return f"""# Model card: {path.name}

The offline gap network (`mocapfill.nn.bidir`, `nn.bidir_fill`): a bidirectional GRU that reads
every frame of a window of the take from both ends, with each marker's coordinates about the
frame's body centre and a flag of whether it is seen, and writes every marker. It fills the
gaps of a take with the 41 CMU markers at any frame rate (`mocapfill fill --method bidir`);
each gap is joined to the observed samples at its ends.

- Markers ({len(model.labels)}): {", ".join(model.labels)}.
- Architecture: GRU {model.width} x {model.depth}, both directions, linear read-out; {params} weights
  ({params * 4 / 1e6:.1f} MB, float32); runs at {model.rate:g} Hz in windows of {model.window} frames.
- Training data: {c.get("trained_on")}: the motions of `synth.corpus.render_corpus`, each window
  resampled at a random speed ({SPEED[0]}-{SPEED[1]}x) and augmented (heading, mirror, body size ±5 %,
  5 mm marker placement), with masks of random gaps, one 1-5 s occlusion of 1-38 markers, or a few
  shorter ones.
- Never trained on: subject {", ".join(c.get("held_out", []))}'s motions, nor any marker take (no marker take at all is in
  its training data), so on none of the six
  subjects of the complete marker takes in `../shared/data` (02, 85, 135, HDM bd, HDM dg, MOTEK
  ballet) has it trained: its figures on them are unseen (`benchmarks/bidir_net.py`, `docs/experiments/bidir_net.md`).
- Validation (the epoch kept): {c.get("validation")}, 64 windows with fixed masks.
- Settings: batch {c.get("batch")}, Adam lr {c.get("lr")} on a cosine schedule, {c.get("batches_per_epoch")} batches an
  epoch, seed {c.get("seed")}.
- Schedule: {len(history)} epochs; the weights are epoch {c.get("best_epoch")}'s, validation RMSE
  {c.get("val_rmse_cm")} cm per coordinate over the masked samples; {seconds / 60:.0f} min of training
  on this project's 2-core CPU machine ({c.get("threads")} threads, torch {c.get("torch")}; no GPU was lent).
- Reproduce: `.venv/bin/python -m mocapfill.nn.bidir_training --out {path} --epochs {c.get("epochs")}
  --batches {c.get("batches_per_epoch")} --threads {c.get("threads")}` (seeded; it resumes from its checkpoint
  if stopped; it writes the model and this card).

| epoch | training loss | validation RMSE (cm) | seconds |
|---|---|---|---|
""" + "".join(f"| {h['epoch']} | {h['train_loss']:.5f} | {h['val_rmse_cm']:.3f} | {h['seconds']:.0f} |\n"
              for h in history)


def main(argv=None) -> int:
    """The command line: train a gap network (:func:`train`), write it and its card, print the card's figures.

    Examples
    --------
    >>> main(["--help"])
    Traceback (most recent call last):
    ...
    SystemExit: 0
    >>> main([])  # --out is required
    Traceback (most recent call last):
    ...
    SystemExit: 2
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--epochs", type=int, default=20)
    ap.add_argument("--batches", type=int, default=120, help="batches per epoch")
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--depth", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--device", default="cpu", help="cpu, or cuda where a GPU is (the model file is the same)")
    args = ap.parse_args(argv)
    model = train(args.data, args.out, args.epochs, args.batches, args.seed, args.width, args.depth,
                  threads=args.threads, log=lambda s: print(s, file=sys.stderr, flush=True), device=args.device)
    args.out.with_suffix(".md").write_text(card_text(model, args.out))
    print(json.dumps({k: v for k, v in model.card.items() if k != "history"}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
