"""Throughput of the parts that scale out, for ``mocapfill bench``: a batch of takes filled
with ``--jobs N`` (takes per minute), and training in one or more torchrun processes (frames
per second), each run as users run them."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

from ..tasks.batch import plan, run_batch
from ..tasks.settings import FillSettings


def batch_throughput(takes: Sequence[Path], jobs: int, settings: FillSettings = FillSettings()) -> dict:
    """Fill ``takes`` as one batch into a fresh folder with ``jobs`` processes: wall seconds,
    takes per minute, and how many failed.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> import os, tempfile
    >>> from pathlib import Path
    >>> from mocapfill import write_motion
    >>> from mocapfill.corruption import apply_mask, long_gap
    >>> path = Path(tempfile.mkdtemp()) / "take.c3d"
    >>> _ = write_motion(take.with_positions(apply_mask(take.positions, long_gap(60, 41, [5], 20, 10))), path)
    >>> record = batch_throughput([path], jobs=1, settings=FillSettings(method="linear"))
    >>> record["takes"], record["jobs"], record["failed"], sorted(record)
    (1, 1, 0, ['failed', 'jobs', 'seconds', 'takes', 'takes_per_minute'])
    """
    with tempfile.TemporaryDirectory() as out:
        batch = plan(list(takes), Path(out) / "filled")
        t0 = time.perf_counter()
        records = run_batch(batch, settings, n_jobs=jobs)
        seconds = time.perf_counter() - t0
    return {"takes": len(batch), "jobs": jobs, "seconds": round(seconds, 2),
            "takes_per_minute": round(60.0 * len(batch) / seconds, 1),
            "failed": sum(r.status == "failed" for r in records)}


def training_throughput(train: Path, val: Path, model_args: Sequence[str], processes: int,
                        steps: int = 8, timeout_s: float = 1200.0) -> dict:
    """``mocapfill train`` for one epoch of ``steps`` steps under ``torchrun`` with ``processes``
    processes of one thread each: frames trained per second over the epoch (each step trains a
    batch in every process), from the model's own record of its training time.

    Examples
    --------
    >>> import subprocess, tempfile
    >>> from pathlib import Path
    >>> folder = Path(tempfile.mkdtemp())
    >>> try:  # a real run takes seconds at least: here it is stopped at once
    ...     training_throughput(folder / "train.c3d", folder / "val.c3d", ["--model", "lstm"], 1, timeout_s=0.01)
    ... except subprocess.TimeoutExpired as exc:
    ...     exc.cmd[1:3]
    ['--standalone', '--nproc-per-node=1']
    """
    bin_dir = Path(sys.executable).parent
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "model.pt"
        command = [str(bin_dir / "torchrun"), "--standalone", f"--nproc-per-node={processes}",
                   str(bin_dir / "mocapfill"), "train", *model_args, "--train", str(train), "--val", str(val),
                   "-o", str(out), "--epochs", "1", "--max-batches", str(steps)]
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s,
                              env={**os.environ, "OMP_NUM_THREADS": "1"})
        if done.returncode != 0:
            raise RuntimeError(f"training under torchrun failed: {done.stderr.strip().splitlines()[-1:]}")
        from ..nn.modelfile import load_model

        model = load_model(out)
    summary = model.summary
    frames = sum(summary["steps_per_process"]) * model.config.batch_size * model.config.sequence_length
    seconds = float(summary["history"][0]["seconds"])
    return {"processes": processes, "steps_per_process": summary["steps_per_process"],
            "frames": int(frames), "seconds": round(seconds, 2), "frames_per_s": round(frames / seconds, 1)}
