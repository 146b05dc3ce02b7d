"""``mocapfill train``: train one of the paper's networks on complete takes."""

from __future__ import annotations

from pathlib import Path

from ..io import find_takes, read_motion
from ..nn.config import ConfigError
from ..nn.corpus import MEMORY_FRAMES
from .errors import UsageError
from .options import check_device, network_config, option_error, positive_int


def add_parser(sub) -> None:
    """Add ``train`` to the subcommands ``sub`` (``argparse``'s ``add_subparsers()``).

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> add_parser(sub)
    >>> args = sub.choices["train"].parse_args(["--model", "lstm", "--train", "takes/", "--val", "val/", "-o", "lstm.pt"])
    >>> args.epochs, args.batch_size, args.width, args.noise
    (100, 32, None, 0.3)
    """
    p = sub.add_parser("train", help="train the paper's LSTM or window network",
                       description="Train a denoising network on takes (files or folders of them) with the same "
                                   "markers. Defaults are the paper's (Table 1). A checkpoint MODEL.ckpt is "
                                   "written after every epoch; --resume continues from it. Under torchrun (torchrun --nproc-per-node N "
                                   "$(which mocapfill) train ...) the processes train one model together "
                                   "(DistributedDataParallel: gloo on CPUs, NCCL on GPUs).")
    p.add_argument("--model", choices=["lstm", "window"], required=True)
    p.add_argument("--train", nargs="+", required=True, metavar="PATH", help="training takes or folders")
    p.add_argument("--val", nargs="+", required=True, metavar="PATH", help="validation takes or folders")
    p.add_argument("-o", "--output", required=True, metavar="MODEL", help="model file to write (.pt)")
    p.add_argument("--epochs", type=int, default=100)
    p.add_argument("--width", type=int, help="units per layer (Table 1: lstm 1024, window 512)")
    p.add_argument("--depth", type=int, help="layers (Table 1: 2)")
    p.add_argument("--dropout", type=float, help="dropout (Table 1: 0.1, keep probability 0.9)")
    p.add_argument("--lr", type=float, help="learning rate (Table 1: lstm 0.0002, window 0.0001)")
    p.add_argument("--sequence-length", type=int, help="LSTM sequence or window length (Table 1: 64, 20)")
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--noise", type=float, default=0.3, help="denoising noise α (default 0.3)")
    p.add_argument("--missing-rate", type=float, default=0.2, help="share of marker samples masked (default 0.2)")
    p.add_argument("--gap-mean", type=float, default=10.0, help="mean gap length in frames (default 10)")
    p.add_argument("--gap-sd", type=float, default=5.0, help="s.d. of gap length in frames (default 5)")
    p.add_argument("--long-gap-markers", type=int, default=3,
                   help="a long gap takes 1 to this many markers (default 3)")
    p.add_argument("--long-gap-probability", type=float, default=0.0,
                   help="share of sequences that also lose chosen markers throughout (Section 6.3)")
    p.add_argument("--patience", type=int, default=10, help="early stopping patience in epochs")
    p.add_argument("--max-batches", type=int, default=0, help="batches per epoch (0: all windows)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", help="cpu or cuda (default: cuda when available)")
    p.add_argument("--memory-frames", type=positive_int, default=MEMORY_FRAMES, metavar="N",
                   help=f"frames of training takes held in memory at once; a larger corpus is streamed from its "
                        f"files, a chunk at a time (default {MEMORY_FRAMES})")
    p.add_argument("--resume", action="store_true", help="continue from MODEL.ckpt")
    p.add_argument("--force", action="store_true", help="overwrite MODEL if it exists")
    p.set_defaults(run=run)


def expand(paths: list[str]) -> list[Path]:
    """The takes of ``paths``: each file as it is, each folder's takes (``io.find_takes``).

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> root = Path(tempfile.mkdtemp())
    >>> write_motion(read_motion(sample_path()).frames(0, 60), root / "walk.c3d")
    []
    >>> [p.name for p in expand([str(root)])]
    ['walk.c3d']
    """
    return [f for p in paths for f in find_takes(p)]


def run(args) -> int:
    """``mocapfill train``: train a network on the takes and write its model file (a checkpoint
    after every epoch); 0. The settings are checked before anything is read.

    Examples
    --------
    >>> import contextlib, io
    >>> from mocapfill.cli.main import main
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     code = main(["train", "--model", "lstm", "--train", "takes", "--val", "val", "-o", "lstm.pt", "--epochs", "0"])
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill train: error: --epochs must be an integer >= 1 (got 0)
    """
    from ..io.atomic import check_output_path
    from ..nn import distributed
    from ..nn.models import save_model
    from ..nn.training import Trainer

    out = Path(args.output)
    # the settings first, before any process group, file or checkpoint (None: Table 1's value)
    config = network_config(
        model=args.model, width=args.width, depth=args.depth, dropout=args.dropout, learning_rate=args.lr,
        sequence_length=args.sequence_length, batch_size=args.batch_size, noise=args.noise,
        missing_rate=args.missing_rate, gap_mean=args.gap_mean, gap_sd=args.gap_sd,
        long_gap_probability=args.long_gap_probability,
        long_gap_markers=args.long_gap_markers, epochs=args.epochs, patience=args.patience,
        max_batches_per_epoch=args.max_batches, seed=args.seed,
    )
    if args.device is not None:
        check_device("--device", args.device)
    group, device = distributed.start(args.device)  # one process, or this one's place under torchrun
    try:
        train_files, val_files = expand(args.train), expand(args.val)
        # on every rank: none may go on alone; the model's file and its checkpoint, neither an input
        check_output_path(out, tuple(train_files + val_files), args.force, (".pt",))
        if not train_files or not val_files:
            raise UsageError("no takes found in --train or --val")
        val = [read_motion(f) for f in val_files]  # the training takes are read as the corpus streams them
        try:
            trainer = Trainer(config, train_files, val, device=device, group=group, read=read_motion,
                              memory_frames=args.memory_frames)
        except ConfigError as exc:
            raise option_error(exc) from None
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        except (MemoryError, RuntimeError) as exc:  # torch's allocator says so in a RuntimeError
            if not isinstance(exc, MemoryError) and "allocate" not in str(exc):
                raise
            raise UsageError(f"the network does not fit in memory (--width {config.width}, --depth {config.depth})") \
                from None
        ckpt = out.with_name(out.name + ".ckpt")
        say = print if group.is_main else (lambda *a: None)
        if args.resume:
            if not ckpt.exists():
                raise UsageError(f"--resume: no checkpoint {ckpt}")
            trainer.load_checkpoint(ckpt)
            say(f"resumed from {ckpt} after epoch {trainer.epoch}")
        corpus = trainer.corpus
        say(f"training {config.model} ({config.width}x{config.depth}) on {len(train_files)} takes "
            f"({corpus.frames} frames, {'in memory' if corpus.in_memory else 'streamed'}), validating on "
            f"{len(val)} ({trainer.summary_takes['val_frames']} frames), {len(trainer.labels)} markers, "
            f"device {trainer.device}" + (f", {group.world} processes" if group.world > 1 else ""))
        model = trainer.fit(checkpoint=ckpt)
        if group.is_main:
            save_model(model, out, overwrite=args.force)
            say(f"wrote {out}: best validation RMSE {model.summary['best_val_rmse_cm']:.2f} cm after "
                f"{model.summary['epochs']} epochs")
        group.barrier()
    finally:
        distributed.stop()
    return 0
