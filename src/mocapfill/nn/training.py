"""Denoising-autoencoder training of the paper's networks (Sections 3 and 5).

Sliding-window sequences from the training takes (in memory, or streamed from their files a
chunk at a time: ``nn.corpus``), shuffled every epoch; Adam; batch 32;
input noise N(0, σ(X)·α) added before masking; masks drawn afresh for every batch; early
stopping on the validation takes with fixed, seeded masks; a checkpoint after every epoch
from which training resumes exactly; under torchrun, DistributedDataParallel (``nn.distributed``).
"""

from __future__ import annotations

import copy
import os
import platform
import time
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch

from ..io import read_motion
from ..io.atomic import atomic_path
from ..io.errors import MotionFileError
from ..motion import Motion
from .config import ConfigError, NetworkConfig
from .corpus import MEMORY_FRAMES, Corpus
from .distributed import Group
from .masks import training_mask
from .markers import match_markers, model_markers
from .modelfile import TrainedModel, load_torch_file
from .models import build_net
from .preprocessing import centred_positions


#: What a checkpoint says it is (checkpoints written before it was stored are read as well).
CHECKPOINT_FORMAT = "mocapfill-checkpoint"
#: The settings a resumed run may change: the schedule. Any other must be the checkpoint's.
RESCHEDULABLE = ("epochs", "patience")


def _reader(read: Callable[[Path], Motion] | None) -> Callable[[Path], Motion]:
    return read if read is not None else read_motion


def _windows(lengths: list[int], size: int, stride: int) -> list[tuple[int, int]]:
    out = []
    for t, n in enumerate(lengths):
        if n >= size:
            out += [(t, s) for s in range(0, n - size + 1, stride)]
            if (n - size) % stride:
                out.append((t, n - size))
    return out


@dataclass
class EpochLog:
    """One epoch's line of a training run: its number, the training and validation RMSE (cm) and its seconds.

    Examples
    --------
    >>> EpochLog(epoch=1, train_rmse_cm=4.2, val_rmse_cm=5.1, seconds=0.3)
    EpochLog(epoch=1, train_rmse_cm=4.2, val_rmse_cm=5.1, seconds=0.3)
    """
    epoch: int
    train_rmse_cm: float
    val_rmse_cm: float
    seconds: float


class Trainer:
    """Trains one network on ``train`` takes (loaded takes or files, streamed where they exceed
    ``memory_frames``: ``nn.corpus``), early-stopped on ``val``. Under torchrun (``group``:
    ``nn.distributed.start``) each process trains on its share of every epoch's batches in
    DistributedDataParallel; only the main process logs and writes checkpoints.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> config = NetworkConfig(width=8, depth=1, sequence_length=16, epochs=1, max_batches_per_epoch=1)
    >>> trainer = Trainer(config, [take], [take.frames(0, 32)], device="cpu", log=lambda line: None, progress=False)
    >>> model = trainer.fit()  # one epoch of one batch
    >>> model.labels == take.names, model.summary["epochs"], len(trainer.history)
    (True, 1, 1)
    >>> Trainer(config, [take], [], device="cpu")
    Traceback (most recent call last):
    ...
    ValueError: training needs at least one training and one validation take
    """

    def __init__(self, config: NetworkConfig, train: Sequence[Motion | str | os.PathLike], val: Sequence[Motion],
                 device: str | None = None, log: Callable[[str], None] = print, progress: bool = True,
                 group: Group = Group(), memory_frames: int = MEMORY_FRAMES,
                 read: Callable[[Path], Motion] | None = None) -> None:
        if not train or not val:
            raise ValueError("training needs at least one training and one validation take")
        self.config = config
        self.group = group
        first = train[0] if isinstance(train[0], Motion) else _reader(read)(Path(train[0]))
        self.labels = tuple(model_markers(first))
        if config.long_gap_markers > len(self.labels):
            raise ConfigError("long_gap_markers", config.long_gap_markers,
                              f"at most the {len(self.labels)} markers of the training takes")
        self.corpus = Corpus(train, lambda m: match_markers(m, self.labels, "first training take"), _reader(read),
                             memory_frames)
        self.rate = self.corpus.rate
        for m in val:
            if abs(m.rate - self.rate) > 1e-6:
                raise ValueError(f"all takes must share one frame rate ({self.rate:g} Hz); one is {m.rate:g} Hz")
        self.normaliser = self.corpus.normaliser
        val_pos = [centred_positions(m, match_markers(m, self.labels, "first training take"))[0] for m in val]
        self.val_x = [self.normaliser.encode(p) for p in val_pos]
        self.val_ok = [~np.isnan(p).any(axis=2) for p in val_pos]
        self.device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
        self.log = log if group.is_main else (lambda line: None)
        self.progress = progress and group.is_main
        torch.manual_seed(config.seed)
        self.net = build_net(config, len(self.labels)).to(self.device)
        self.trained_net = self.net  # what the training steps run: the net, or its DDP wrapper
        if group.world > 1:
            from torch.nn.parallel import DistributedDataParallel

            self.trained_net = DistributedDataParallel(
                self.net, device_ids=[self.device.index] if self.device.type == "cuda" else None)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=config.learning_rate)
        self.epoch = 0
        self.best = float("inf")
        self.best_state = copy.deepcopy(self.net.state_dict())
        self.stale = 0
        self.history: list[EpochLog] = []
        self.seconds = 0.0
        self.steps = 0  # training steps this process has taken
        self.summary_takes = {
            "train": self.corpus.names,
            "val": [m.info.get("path", m.info.get("format", "?")) for m in val],
            "train_frames": self.corpus.frames,
            "val_frames": int(sum(len(p) for p in val_pos)),
        }
        T = config.sequence_length
        self.n_train_windows = len(_windows(self.corpus.lengths, T, config.stride))
        self.val_windows = _windows([len(x) for x in self.val_x], T, T)
        if not self.n_train_windows or not self.val_windows:
            raise ValueError(f"takes are shorter than the sequence length ({T} frames)")
        rng = np.random.default_rng(10_000 + config.seed)
        self.val_masks = [self._mask(rng) for _ in self.val_windows]

    # --- batches --------------------------------------------------------------------
    def _mask(self, rng: np.random.Generator) -> np.ndarray:
        c = self.config
        return training_mask(c.sequence_length, len(self.labels), rng, c.missing_rate, c.gap_mean, c.gap_sd,
                             c.long_gap_probability, c.long_gap_markers)

    def _batch(self, xs, oks, windows, masks, noise_rng=None):
        T = self.config.sequence_length
        truth = np.stack([xs[t][s:s + T] for t, s in windows])
        ok = np.stack([oks[t][s:s + T] for t, s in windows])
        mask = np.stack(masks) | ~ok
        inp = truth.copy()
        if noise_rng is not None and self.config.noise > 0:
            inp = inp + noise_rng.normal(0.0, self.normaliser.std * self.config.noise, inp.shape).astype(np.float32)
        inp[np.repeat(mask, 3, axis=2)] = 0.0
        weight = np.repeat(ok, 3, axis=2).astype(np.float32)  # learn only from observed truth
        scored = np.repeat(np.stack(masks) & ok, 3, axis=2)
        to = lambda a: torch.from_numpy(np.ascontiguousarray(a)).to(self.device)  # noqa: E731
        return to(inp.astype(np.float32)), to(truth), to(weight), to(scored)

    @staticmethod
    def _forward(net, inp):
        out = net(inp)
        return out[0] if isinstance(out, tuple) else out

    def _rmse_cm(self, sq_err_sum: float, n: int) -> float:
        return float(np.sqrt(sq_err_sum / max(n, 1)) * self.normaliser.scale / 10.0)

    def batches_per_epoch(self) -> int:
        """Training steps of an epoch in each process (a step: one batch in each process), for
        the progress bar: a streamed corpus's chunks may each round up once more."""
        c = self.config
        n = -(-self.n_train_windows // (c.batch_size * self.group.world))
        return max(1, min(n, c.max_batches_per_epoch) if c.max_batches_per_epoch else n)

    # --- epochs ---------------------------------------------------------------------
    def run_epoch(self) -> EpochLog:
        """One pass over the training windows, each chunk of the corpus in an order drawn for
        the epoch; batch b of a chunk is trained by process b mod N, with masks and noise drawn
        from a generator of its own (seed, epoch, chunk, batch), so that which process trains a
        batch does not change it."""
        from tqdm import tqdm

        c, g = self.config, self.group
        t0 = time.perf_counter()
        rng = np.random.default_rng([c.seed, self.epoch])
        torch.manual_seed(c.seed * 100_003 + self.epoch + 7_919 * g.rank)  # dropout
        self.net.train()
        sq, cnt, steps = 0.0, 0, 0
        limit = c.max_batches_per_epoch or float("inf")  # every window, unless told
        bar = tqdm(total=self.batches_per_epoch(), desc=f"epoch {self.epoch + 1}", unit="batch", leave=False,
                   disable=not self.progress)
        for k, chunk in enumerate(self.corpus.chunks(rng)):
            xs, oks = [e.x for e in chunk], [e.ok for e in chunk]
            windows = _windows([len(x) for x in xs], c.sequence_length, c.stride)
            order = rng.permutation(len(windows))
            n_batches = -(-len(order) // c.batch_size)
            for s in range(-(-n_batches // g.world)):
                if steps >= limit:
                    break
                # the last step of a chunk that does not split evenly: a process left without a
                # batch takes one from the chunk's start again (every process must step)
                b = (s * g.world + g.rank) % n_batches
                batch_rng = np.random.default_rng([c.seed, self.epoch, k, b])
                picked = [windows[i] for i in order[b * c.batch_size:(b + 1) * c.batch_size]]
                masks = [self._mask(batch_rng) for _ in picked]
                inp, truth, weight, scored = self._batch(xs, oks, picked, masks, batch_rng)
                pred = self._forward(self.trained_net, inp)
                loss = ((pred - truth) ** 2 * weight).sum() / weight.sum().clamp(min=1)
                self.opt.zero_grad()
                loss.backward()
                self.opt.step()
                with torch.no_grad():
                    sq += float((((pred - truth) ** 2) * scored).sum())
                    cnt += int(scored.sum())
                steps += 1
                bar.update()
            if steps >= limit:  # before the next chunk is read
                break
        bar.close()
        self.steps += steps
        sq, cnt = g.sum(sq, cnt)
        val = self.validate()
        self.epoch += 1
        seconds = time.perf_counter() - t0
        self.seconds += seconds
        entry = EpochLog(self.epoch, self._rmse_cm(sq, int(cnt)), val, seconds)
        self.history.append(entry)
        if val < self.best:
            self.best, self.stale = val, 0
            self.best_state = copy.deepcopy(self.net.state_dict())
        else:
            self.stale += 1
        return entry

    @torch.no_grad()
    def validate(self) -> float:
        """RMSE per coordinate (cm) over the masked, observed samples of the validation takes
        (each process its share of the batches, the sums shared)."""
        self.net.eval()
        sq, cnt = 0.0, 0
        bs = 64
        g = self.group
        for b in range(g.rank * bs, len(self.val_windows), bs * g.world):
            windows = self.val_windows[b:b + bs]
            inp, truth, _, scored = self._batch(self.val_x, self.val_ok, windows, self.val_masks[b:b + bs])
            pred = self._forward(self.net, inp)
            sq += float((((pred - truth) ** 2) * scored).sum())
            cnt += int(scored.sum())
        sq, cnt = g.sum(sq, cnt)
        return self._rmse_cm(sq, int(cnt))

    def fit(self, checkpoint: str | os.PathLike[str] | None = None) -> TrainedModel:
        while self.epoch < self.config.epochs and self.stale < self.config.patience:
            e = self.run_epoch()
            self.log(f"epoch {e.epoch:3d}  train RMSE {e.train_rmse_cm:6.2f} cm  val RMSE {e.val_rmse_cm:6.2f} cm"
                     f"  ({e.seconds:.1f} s){'  *' if self.stale == 0 else ''}")
            if checkpoint:
                self.save_checkpoint(checkpoint)
        if self.stale >= self.config.patience:
            self.log(f"early stop: no validation improvement for {self.config.patience} epochs")
        return self.trained_model()

    def trained_model(self) -> TrainedModel:
        net = build_net(self.config, len(self.labels))
        net.load_state_dict({k: v.cpu() for k, v in self.best_state.items()})
        net.eval()
        summary = dict(self.summary_takes)
        summary.update({
            "epochs": self.epoch,
            "best_val_rmse_cm": self.best,
            "history": [e.__dict__ for e in self.history],
            "training_seconds": round(self.seconds, 1),
            "processes": self.group.world,
            "steps_per_process": [int(n) for n in self.group.gather(self.steps)],
            "device": str(self.device) + (f" ({torch.cuda.get_device_name(0)})" if self.device.type == "cuda" else
                                          f" ({platform.processor() or platform.machine()}, {torch.get_num_threads()} threads)"),
            "torch": str(torch.__version__),
        })
        return TrainedModel(self.config, self.labels, self.rate, self.normaliser, net, summary)

    # --- checkpoints ----------------------------------------------------------------
    def save_checkpoint(self, path: str | os.PathLike[str]) -> None:
        """Written by the main process (the others wait for it), atomically."""
        if not self.group.is_main:
            self.group.barrier()
            return
        state = {"format": CHECKPOINT_FORMAT, "epoch": self.epoch, "best": self.best, "stale": self.stale, "seconds": self.seconds,
                 "steps": self.steps,
                 "net": self.net.state_dict(), "opt": self.opt.state_dict(), "best_state": self.best_state,
                 "history": [e.__dict__ for e in self.history], "config": self.config.to_dict(),
                 "labels": list(self.labels)}
        with atomic_path(Path(path)) as tmp:
            torch.save(state, tmp)
        self.group.barrier()

    def load_checkpoint(self, path: str | os.PathLike[str]) -> None:
        """Continue from a checkpoint of this run's settings (the schedule, :data:`RESCHEDULABLE`,
        may change) and markers. MotionFileError naming the file, before the trainer changes,
        if it is damaged (truncated, not a checkpoint, a crafted pickle: read weights only) or
        was made with other settings or markers: each part is tried on copies first."""
        path = Path(path)
        state = load_torch_file(path, "checkpoint", partial(torch.load, map_location=self.device, weights_only=True))
        if not isinstance(state, dict) or state.get("format", CHECKPOINT_FORMAT) != CHECKPOINT_FORMAT:
            found = state.get("format") if isinstance(state, dict) else None
            raise MotionFileError(path, f"a {found} file, not a checkpoint" if isinstance(found, str)
                                  else "damaged checkpoint (not one mocapfill train wrote)")
        try:
            theirs, labels = state["config"], state["labels"]
            if not isinstance(theirs, dict) or not isinstance(labels, (list, tuple)):
                raise TypeError("config or labels")
            ours = self.config.to_dict()
            for key in ours:
                if key not in RESCHEDULABLE and theirs.get(key) != ours[key]:
                    raise MotionFileError(path, f"checkpoint made with other settings: {key} {theirs.get(key)!r} "
                                                f"against {ours[key]!r} in this run")
            if tuple(labels) != self.labels:
                differ = next((f"{a} against {b}" for a, b in zip(labels, self.labels) if a != b),
                              f"{len(labels)} markers against {len(self.labels)}")
                raise MotionFileError(path, f"checkpoint made with other markers: {differ} in this run")
            counts = [state["epoch"], state["stale"], int(state.get("steps", 0))]
            if any(isinstance(n, bool) or not isinstance(n, int) or n < 0 for n in counts):
                raise ValueError("epoch counts")
            best, seconds = float(state["best"]), float(state["seconds"])
            history = [EpochLog(**e) for e in state["history"]]
            net = copy.deepcopy(self.net)  # tried on copies: a damaged part changes nothing
            net.load_state_dict(state["best_state"])  # refuses missing, extra or wrong-shaped weights
            net.load_state_dict(state["net"])
            opt = torch.optim.Adam(net.parameters(), lr=self.config.learning_rate)
            opt.load_state_dict(state["opt"])
            for p in net.parameters():  # Adam's moments are checked only at its next step
                if any(torch.is_tensor(v) and v.dim() and v.shape != p.shape for v in opt.state[p].values()):
                    raise ValueError("optimiser state does not fit the network")
        except MotionFileError:
            raise
        except Exception as exc:  # noqa: BLE001 - whichever part is damaged, the user's problem is the same
            raise MotionFileError(path, f"damaged checkpoint ({type(exc).__name__})") from None
        self.epoch, self.best, self.stale, self.seconds, self.steps = counts[0], best, counts[1], seconds, counts[2]
        self.net.load_state_dict(state["net"])
        self.opt.load_state_dict(state["opt"])
        self.best_state = state["best_state"]
        self.history = history
