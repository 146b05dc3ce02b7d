"""Run independent fills in worker processes, each held to its share of the cores.

The default fill runs every member on the take and on each probe of it: dozens of fills that
share nothing but their inputs. Forked workers inherit those inputs (the take, the fitted
methods, the network) without copying them, and send back only what the caller keeps. Each
worker limits the numerical libraries (BLAS, OpenMP, PyTorch) to its share of the cores:
left alone, every worker's libraries start a thread per core, and two fills on two cores then
ran many times slower than one. Results do not depend on ``jobs``: each task runs the same
computation, on one thread, in whichever process (a numerical library's result can differ
in its last bits with its thread count). PyTorch's thread count is set only where torch is
already imported: a fill runs its networks in numpy (``nn.arrays``) and imports no torch, and
one that has not imported it has no torch threads to limit (importing it to set them cost 2 s).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Callable, Iterator, Sequence

from threadpoolctl import threadpool_limits

_TASKS: Sequence[Callable[[], object]] = ()

#: The memory one batch of a fill's vectorised work may hold at once (pca's stacked Gram matrices,
#: rigid's batched best fits, kalman's stacked gains, the agreement features' blocks), each batch's
#: size derived from it by what one of its items holds: 16 MB, well inside a long take's own arrays
#: and large enough that the batches' Python calls stop mattering (fewer, larger batches gained
#: nothing on the 5-minute bench take). No result depends on it: each batch's items are computed
#: as they would be alone.
BATCH_BYTES = 1 << 24


class WorkerDied(RuntimeError):
    """A worker process ended without returning its task's result (killed, out of memory).

    Examples
    --------
    >>> issubclass(WorkerDied, RuntimeError)
    True
    """

_PROGRESS: ContextVar[bool | None] = ContextVar("mocapfill_progress", default=None)


@contextmanager
def progress_bars(enabled: bool | None) -> Iterator[None]:
    """Within the block, the fills' progress bars are shown (True), hidden (False), or shown
    on a terminal only (None, the default): ``mocapfill fill -q`` hides them.

    Examples
    --------
    >>> with progress_bars(False):
    ...     progress_disabled()
    True
    >>> progress_disabled() is None  # outside the block: the default again (a terminal shows them)
    True
    """
    token = _PROGRESS.set(enabled)
    try:
        yield
    finally:
        _PROGRESS.reset(token)


def progress_disabled() -> bool | None:
    """tqdm's ``disable`` for the current setting (None: tqdm hides the bar off a terminal).

    Examples
    --------
    >>> with progress_bars(True):
    ...     progress_disabled()
    False
    """
    enabled = _PROGRESS.get()
    return None if enabled is None else not enabled


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity, where the system tells), at least 1.

    Examples
    --------
    >>> available_cores() >= 1
    True
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _start_worker() -> None:
    # Ctrl-C reaches the whole process group: the parent unwinds and ends the workers, which
    # must not print tracebacks of their own; a termination ends them at once
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    threadpool_limits(1)  # one thread, as in the serial case, so that the result is the same
    torch = sys.modules.get("torch")  # imported by the parent before the fork, or not at all
    if torch is not None:
        torch.set_num_threads(1)


def _indexed(i: int):
    return i, _TASKS[i]()


@contextmanager
def one_thread() -> Iterator[None]:
    """Within the block the numerical libraries (BLAS, OpenMP, PyTorch) run on one thread, as
    each worker does: the default fill's own work between its workers' fills then computes
    what it computes with any number of jobs, and an idle library pool of the parent cannot
    spin on the cores the workers need (on 2 cores that slowed the fill by a third).

    Examples
    --------
    >>> from threadpoolctl import threadpool_info
    >>> with one_thread():
    ...     sorted({pool["num_threads"] for pool in threadpool_info()})
    [1]
    """
    with thread_limit(1):
        yield


@contextmanager
def thread_limit(threads: int) -> Iterator[None]:
    """Within the block the numerical libraries run on at most ``threads`` threads (a batch's
    processes each take their share of the cores: ``tasks.batch``): BLAS and OpenMP, and
    PyTorch's where torch is imported (a fill that trains, ``BidirFill(fine_tune_steps=...)``,
    imports it when it is made, before any block).

    Examples
    --------
    >>> import torch
    >>> with thread_limit(1):
    ...     torch.get_num_threads()
    1
    """
    torch = sys.modules.get("torch")
    before = torch.get_num_threads() if torch is not None else None
    try:
        with threadpool_limits(threads):
            if torch is not None:
                torch.set_num_threads(threads)
            yield
    finally:
        if torch is not None:
            torch.set_num_threads(before)


def run_all(tasks: Sequence[Callable[[], object]], jobs: int | None = None,
            done: Callable[[], None] = lambda: None, first: Sequence[int] = ()) -> list:
    """``[task() for task in tasks]``, in up to ``jobs`` processes (None: every core); ``done``
    is called as each task finishes. Serial where one job is asked for or fork is unavailable.
    ``first``: tasks to start before the others (the longest, so that no worker is left with a
    long task at the end while the others idle); the results keep the tasks' order.

    Examples
    --------
    >>> finished = []
    >>> run_all([lambda: 1 + 1, lambda: 2 * 3], jobs=1, done=lambda: finished.append(1))
    [2, 6]
    >>> len(finished)
    2
    """
    global _TASKS
    jobs = available_cores() if jobs is None else max(1, int(jobs))
    jobs = min(jobs, len(tasks))
    with one_thread():
        if jobs <= 1 or "fork" not in mp.get_all_start_methods():
            out = []
            for task in tasks:
                out.append(task())
                done()
            return out
        _TASKS = tasks
        # a process pool that says when a worker died (killed, out of memory): a pool that
        # replaced it silently would wait for its task for ever
        pool = ProcessPoolExecutor(jobs, mp_context=mp.get_context("fork"), initializer=_start_worker)
        try:
            results: list = [None] * len(tasks)
            order = list(dict.fromkeys([*first, *range(len(tasks))]))
            for future in as_completed([pool.submit(_indexed, i) for i in order]):
                i, value = future.result()
                results[i] = value
                done()
            pool.shutdown(wait=True)
            return results
        except BaseException as exc:
            # interrupted or failed: end the workers now rather than after their current fills
            # (the executor has no public call for it before Python 3.14)
            pool.shutdown(wait=False, cancel_futures=True)
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                if process.is_alive():
                    process.terminate()
            if isinstance(exc, BrokenProcessPool):
                raise WorkerDied("a worker process of the fill ended without its result (killed, or out of "
                                 "memory)") from None
            raise
        finally:
            _TASKS = ()
