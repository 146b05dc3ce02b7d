"""Speed and memory of the fills, measured: what ``mocapfill bench`` reports.

Every figure is measured in the run that reports it, on one thread (torch and BLAS): this
module holds the timing and memory primitives (:func:`measure` in a forked process, with its
peaks both ways; :func:`latencies_ms` of a streaming step; one thread for torch and BLAS) and
the bench's take. The matrix-multiply limit a network's rate is set against, and the products
it counts, are :mod:`mocapfill.evaluation.limits`, which runs its work through :func:`measure`.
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
    the environment variables alone are read only when a library loads, too late here).

    Examples
    --------
    >>> import torch
    >>> from threadpoolctl import threadpool_limits
    >>> before = torch.get_num_threads()
    >>> with threadpool_limits(limits=None):  # the BLAS pools' limits restored on leaving
    ...     set_single_thread()
    ...     torch.get_num_threads()
    1
    >>> torch.set_num_threads(before)
    """
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    threadpool_limits(1)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def bench_take(sample: Motion, n_frames: int = 5000, missing: float = 0.2, seed: int = 0) -> tuple[Motion, Motion]:
    """(complete, gappy) takes of ``n_frames``: the sample played forwards and backwards in
    turn (no jumps), with ``missing`` of its marker samples cut in N(10, 5)-frame gaps.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> truth, gappy = bench_take(read_motion(sample_path()), n_frames=1000)
    >>> truth.n_frames, int(truth.missing.sum()), round(float(gappy.missing.mean()), 2)
    (1000, 0, 0.2)
    >>> bool((truth.positions[480] == truth.positions[479]).all())  # played back from the end, no jump
    True
    """
    pos = sample.positions
    loop = np.concatenate([pos, pos[::-1]])
    reps = int(np.ceil(n_frames / len(loop)))
    full = np.concatenate([loop] * reps)[:n_frames]
    truth = Motion(full, sample.labels, sample.rate, sample.units, sample.kinds)
    eligible = ~truth.missing & truth.fillable[None, :]
    mask = random_gaps(truth.n_frames, truth.n_points, missing, np.random.default_rng(seed), eligible=eligible)
    return truth, truth.with_positions(apply_mask(truth.positions, mask))


@dataclass(frozen=True)
class Measured:
    """``peak_rss_mb``: the process's peak resident set plus its largest child's, pages shared
    after a fork counted in both, the two peaks perhaps at different times: an upper bound.
    ``peak_tree_mb``: the largest, over samples taken at the start and every ``TREE_EVERY_S``,
    of the process's resident set plus its descendants' private pages (:func:`tree_memory_mb`):
    the memory the machine held for the step at once (NaN off Linux). It can miss a peak
    shorter than its sampling, which the first cannot.

    Examples
    --------
    >>> m = measure(lambda: 42)
    >>> m.value, m.seconds >= 0, m.peak_rss_mb > 0, m.between
    (42, True, True, ())
    """

    seconds: float
    peak_rss_mb: float
    value: object = None
    peak_tree_mb: float = float("nan")
    between: tuple = ()  # what ``measure``'s ``between`` returned, before the first run and after each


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
    worker imports it itself (``fills.parallel``), and this figure then leaves those pages out.
    NaN where ``pid``'s cannot be read.

    Examples
    --------
    >>> import os
    >>> tree_memory_mb(os.getpid()) > 0
    True
    """
    total = _rollup_mb(pid, ("Rss",))
    for p in _descendants(pid):
        private = _rollup_mb(p, ("Private_Clean", "Private_Dirty"))
        total += 0.0 if np.isnan(private) else private  # a worker that ended meanwhile
    return total


REPEAT_BELOW_S = 5.0  # a step shorter than this runs three times and reports its fastest run


def _child(fn, conn, between) -> None:
    try:
        set_single_thread()
        beside = [between()] if between is not None else []
        t0 = time.perf_counter()
        value = fn()
        seconds = time.perf_counter() - t0
        beside += [between()] if between is not None else []
        if seconds < REPEAT_BELOW_S:  # one short run is at the mercy of first-call costs and the machine
            for _ in range(2):
                t0 = time.perf_counter()
                again = fn()
                took = time.perf_counter() - t0
                if took < seconds:  # the fastest run's value (a run that times itself returns its own)
                    seconds, value = took, again
                beside += [between()] if between is not None else []
        # KiB on Linux; a step that runs worker processes (the default fill's --jobs) counts
        # the largest of them beside its own, as they run at the same time
        peak = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                + resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024.0
        conn.send(("ok", seconds, peak, (value, tuple(beside))))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent
        conn.send(("error", 0.0, 0.0, f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def measure(fn: Callable[[], object], timeout_s: float = 600.0,
            between: Callable[[], object] | None = None) -> Measured:
    """Run ``fn`` in a fresh forked process: its time (the fastest of three runs when one
    takes under ``REPEAT_BELOW_S``), its peak memory both ways :class:`Measured` counts it
    (which includes what the parent had at the fork), and its return value (the fastest
    run's). ``between``, if given, runs in the same process before the first run and after
    each (not timed with them): what it returns is ``Measured.between``, e.g. the limit's
    timings (:func:`time_products`) on the work's thread at the moments around it.

    Examples
    --------
    >>> m = measure(lambda: sum(range(1000)), between=lambda: "timed")
    >>> m.value, m.between  # between: before the first run and after each of the three
    (499500, ('timed', 'timed', 'timed', 'timed'))
    >>> measure(lambda: 1 / 0)
    Traceback (most recent call last):
    ...
    RuntimeError: ZeroDivisionError: division by zero
    """
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(fn, child, between))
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
    value, beside = value
    return Measured(seconds, peak, value, float(tree), beside)


def latencies_ms(step: Callable[[np.ndarray], np.ndarray], frames: np.ndarray,
                 warmup: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame latency (ms, after ``warmup`` frames, or half the frames of a shorter stream)
    of a streaming step, and its outputs.

    Examples
    --------
    >>> import numpy as np
    >>> lat, out = latencies_ms(lambda frame: frame * 2, np.ones((10, 3)), warmup=2)
    >>> lat.shape, out.shape, float(out[0, 0])
    ((8,), (10, 3), 2.0)
    """
    warmup = min(warmup, len(frames) // 2)
    lat = np.empty(len(frames))
    outputs = []
    for i, frame in enumerate(frames):
        t0 = time.perf_counter()
        outputs.append(step(frame))
        lat[i] = (time.perf_counter() - t0) * 1000.0
    return lat[warmup:], np.stack(outputs)
