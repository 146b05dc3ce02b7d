"""Speed and memory of the fills, measured: what ``mocapfill bench`` reports.

Every figure is measured in the run that reports it, on one thread (torch and BLAS), so
that throughputs can be set against the machine's matrix-multiply rate measured in the
same run: a network's throughput times its FLOPs per frame, over that rate, is the share
of the hardware limit it reaches.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import resource
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..corruption import apply_mask, random_gaps
from ..motion import Motion


def set_single_thread() -> None:
    """One thread for torch and for the BLAS and OpenMP pools already loaded (threadpoolctl:
    the environment variables alone are read only when a library loads, too late here)."""
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    threadpool_limits(1)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def bench_take(sample: Motion, n_frames: int = 5000, missing: float = 0.2, seed: int = 0) -> tuple[Motion, Motion]:
    """(complete, gappy) takes of ``n_frames``: the sample played forwards and backwards in
    turn (no jumps), with ``missing`` of its marker samples cut in N(10, 5)-frame gaps."""
    pos = sample.positions
    loop = np.concatenate([pos, pos[::-1]])
    reps = int(np.ceil(n_frames / len(loop)))
    full = np.concatenate([loop] * reps)[:n_frames]
    truth = Motion(full, sample.labels, sample.rate, sample.units, sample.kinds)
    eligible = ~truth.missing & truth.fillable[None, :]
    mask = random_gaps(truth.n_frames, truth.n_points, missing, np.random.default_rng(seed), eligible=eligible)
    return truth, truth.with_positions(apply_mask(truth.positions, mask))


def matmul_gflops(n: int = 1024, seconds: float = 1.0) -> float:
    """Single-thread float32 matrix-multiply rate (GFLOP/s), best of repeated n x n products."""
    import torch

    a, b = torch.randn(n, n), torch.randn(n, n)
    c = torch.empty(n, n)
    torch.mm(a, b, out=c)
    best = float("inf")
    t_end = time.perf_counter() + seconds
    while time.perf_counter() < t_end:
        t0 = time.perf_counter()
        torch.mm(a, b, out=c)
        best = min(best, time.perf_counter() - t0)
    return 2 * n**3 / best / 1e9


def network_matmul_gflops(model, batch: int, seconds: float = 1.0) -> float:
    """The matrix-multiply rate (GFLOP/s, one thread) at the network's own shapes: for an
    LSTM, per layer (batch x (inputs + width)) @ ((inputs + width) x 4 width), and the
    read-out; for the window net, its layers at that batch. The limit a batched pass of the
    network could reach, were it nothing but its matrix products."""
    import torch

    cfg, d = model.config, model.pose_dim
    if cfg.model == "lstm":
        shapes, n_in = [], d
        for _ in range(cfg.depth):
            shapes.append((n_in + cfg.width, 4 * cfg.width))
            n_in = cfg.width
        shapes.append((cfg.width, d))
    else:
        shapes, n_in = [], d * cfg.sequence_length
        for _ in range(cfg.depth):
            shapes.append((n_in, cfg.width))
            n_in = cfg.width
        shapes.append((n_in, d * cfg.sequence_length))
    mats = [(torch.randn(batch, k), torch.randn(k, m), torch.empty(batch, m)) for k, m in shapes]
    flops = sum(2 * batch * k * m for k, m in shapes)
    best = float("inf")
    t_end = time.perf_counter() + seconds
    while time.perf_counter() < t_end:
        t0 = time.perf_counter()
        for a, b, c in mats:
            torch.mm(a, b, out=c)
        best = min(best, time.perf_counter() - t0)
    return flops / best / 1e9


def network_flops_per_frame(model) -> float:
    """Multiply-adds x 2 of one frame through the network (gate and activation arithmetic,
    a few per unit, left out)."""
    cfg, d = model.config, model.pose_dim
    if cfg.model == "lstm":
        flops, n_in = 0.0, d
        for _ in range(cfg.depth):
            flops += 2 * 4 * cfg.width * (n_in + cfg.width)
            n_in = cfg.width
        return flops + 2 * cfg.width * d
    # window: a window's forward pass, once per frame offline (stride 1)
    flops, n_in = 0.0, d * cfg.sequence_length
    for _ in range(cfg.depth):
        flops += 2 * n_in * cfg.width
        n_in = cfg.width
    return flops + 2 * n_in * d * cfg.sequence_length


@dataclass(frozen=True)
class Measured:
    """``peak_rss_mb``: the process's peak resident set plus its largest child's, pages shared
    after a fork counted in both, the two peaks perhaps at different times: an upper bound.
    ``peak_tree_mb``: the largest, over samples taken at the start and every ``TREE_EVERY_S``,
    of the process's resident set plus its descendants' private pages (:func:`tree_memory_mb`):
    the memory the machine held for the step at once (NaN off Linux). It can miss a peak
    shorter than its sampling, which the first cannot."""

    seconds: float
    peak_rss_mb: float
    value: object = None
    peak_tree_mb: float = float("nan")


#: Seconds between samples of the tree's memory: reading a process's pages takes its memory map's
#: lock, and sampling every 0.05 s (scanning all of /proc for the workers) slowed the default fill
#: of the 5000-frame bench take from 3.5-3.7 s to 4.4-5.6 s; every 0.25 s (the workers from their
#: parent's children lists) it took 3.2 and 3.6 s against 3.2 and 3.2 unsampled (2026-12-20).
TREE_EVERY_S = 0.25


def _descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (Linux's /proc/<pid>/task/<tid>/children; none found
    elsewhere)."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            tasks = os.listdir(f"/proc/{p}/task")
        except OSError:
            continue  # ended meanwhile, or no /proc
        for tid in tasks:
            try:
                with open(f"/proc/{p}/task/{tid}/children") as f:
                    kids = [int(c) for c in f.read().split()]
            except (OSError, ValueError):
                continue
            out += kids
            todo += kids
    return out


def _rollup_mb(pid: int, fields: tuple[str, ...]) -> float:
    """The sum of ``fields`` of /proc/<pid>/smaps_rollup in MB; NaN where it cannot be read."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as f:
            return sum(float(line.split()[1]) for line in f if line.split(":")[0] in fields) / 1024.0
    except (OSError, ValueError, IndexError):
        return float("nan")


def tree_memory_mb(pid: int) -> float:
    """The memory (MB) ``pid`` and its descendants hold now: its resident set, and of each
    descendant the pages no other process maps (what a forked worker shares with ``pid`` is
    in ``pid``'s resident set already; PSS would halve what ``pid`` shares with the process
    that started it, which a user's run holds whole). Pages that workers share with one another
    but not with ``pid`` (a library each loads after the fork) are missed: with its networks the
    default fill's parent has imported torch before its workers start, but without them each
    worker imports it itself (``fill.parallel``), and this figure then leaves those pages out.
    NaN where ``pid``'s cannot be read."""
    total = _rollup_mb(pid, ("Rss",))
    for p in _descendants(pid):
        private = _rollup_mb(p, ("Private_Clean", "Private_Dirty"))
        total += 0.0 if np.isnan(private) else private  # a worker that ended meanwhile
    return total


REPEAT_BELOW_S = 5.0  # a step shorter than this runs three times and reports its fastest run


def _child(fn, conn) -> None:
    try:
        set_single_thread()
        t0 = time.perf_counter()
        value = fn()
        seconds = time.perf_counter() - t0
        if seconds < REPEAT_BELOW_S:  # one short run is at the mercy of first-call costs and the machine
            for _ in range(2):
                t0 = time.perf_counter()
                fn()
                seconds = min(seconds, time.perf_counter() - t0)
        # KiB on Linux; a step that runs worker processes (the default fill's --jobs) counts
        # the largest of them beside its own, as they run at the same time
        peak = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                + resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024.0
        conn.send(("ok", seconds, peak, value))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent
        conn.send(("error", 0.0, 0.0, f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def measure(fn: Callable[[], object], timeout_s: float = 600.0) -> Measured:
    """Run ``fn`` in a fresh forked process: its time (the fastest of three runs when one
    takes under ``REPEAT_BELOW_S``), its peak memory both ways :class:`Measured` counts it
    (which includes what the parent had at the fork), and its return value."""
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(fn, child))
    proc.start()
    child.close()
    deadline = time.monotonic() + timeout_s
    tree = tree_memory_mb(proc.pid)  # a step shorter than the sampling gets this one at least
    while not parent.poll(TREE_EVERY_S):
        if time.monotonic() > deadline:
            proc.kill()
            proc.join()
            raise RuntimeError(f"benchmark step ran past {timeout_s:.0f} s")
        now = tree_memory_mb(proc.pid)
        tree = now if np.isnan(tree) or now > tree else tree
    status, seconds, peak, value = parent.recv()
    proc.join()
    if status != "ok":
        raise RuntimeError(value)
    return Measured(seconds, peak, value, float(tree))


def latencies_ms(step: Callable[[np.ndarray], np.ndarray], frames: np.ndarray,
                 warmup: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame latency (ms, after ``warmup`` frames) of a streaming step, and its outputs."""
    lat = np.empty(len(frames))
    outputs = []
    for i, frame in enumerate(frames):
        t0 = time.perf_counter()
        outputs.append(step(frame))
        lat[i] = (time.perf_counter() - t0) * 1000.0
    return lat[warmup:], np.stack(outputs)
