"""Speed and memory of the fills, measured: what ``mocapfill bench`` reports.

Every figure is measured in the run that reports it, on one thread (torch and BLAS). A
network's share of the matrix-multiply limit is set against a limit measured the way the work
runs: in the same forked process, on the same thread, through the same library (torch for
``nn.LSTM`` and training, numpy's BLAS for the fused online step), at the same shapes (the
network's own gate products at the batch, time chunk and sequence length the work uses:
:func:`lstm_products`, :func:`lstm_training_products`, :func:`fused_step_products`), timed
before the work and after each of its runs (:func:`measure` with ``between``). The limit is
the time those products alone take at the best rate measured for each shape (:func:`limit`);
the work does all of them and more, so it cannot be faster, and where a timing of the products
missed the machine's fastest moment the work's own rate is the better measurement of what
they can do, and is the limit: the share is at most 1 by construction, and ``beaten`` says
when the products' timing was the slower one.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import resource
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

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


def matmul_gflops(n: int = 1024, seconds: float = 1.0) -> float:
    """Single-thread float32 matrix-multiply rate (GFLOP/s), best of repeated n x n products.

    Examples
    --------
    >>> rate = matmul_gflops(n=64, seconds=0.01)
    >>> isinstance(rate, float), rate > 0
    (True, True)
    """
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


def network_flops_per_frame(model) -> float:
    """Multiply-adds x 2 of one frame through the network (gate and activation arithmetic,
    a few per unit, left out).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel, build_net
    >>> from mocapfill.nn.preprocessing import Normaliser
    >>> config = NetworkConfig(width=8, depth=1, batch_size=2, sequence_length=8)  # tiny, untrained
    >>> model = TrainedModel(config, take.names, take.rate, Normaliser(np.zeros(3 * take.n_points), 1000.0, 0.1),
    ...                      build_net(config, take.n_points).eval())
    >>> network_flops_per_frame(model)  # 2 x 4 x 8 x (123 + 8) + 2 x 8 x 123
    10352.0
    """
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
class Product:
    """``count`` matrix products (m x k) @ (k x n) of one shape, 2 m k n FLOPs each; n = 1 is a
    matrix-vector product (the fused online step's).

    Examples
    --------
    >>> p = Product(32, 128, 512, count=10)
    >>> p.shape, p.flops
    ((32, 128, 512), 41943040.0)
    """

    m: int
    k: int
    n: int
    count: int = 1

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.m, self.k, self.n)

    @property
    def flops(self) -> float:
        return 2.0 * self.m * self.k * self.n * self.count


def _merged(products: Iterable[Product]) -> list[Product]:
    counts: dict[tuple[int, int, int], int] = {}
    for p in products:
        if p.count:
            counts[p.shape] = counts.get(p.shape, 0) + p.count
    return [Product(*shape, count) for shape, count in counts.items()]


def lstm_products(model, batch: int, steps: int, chunk: int | None = None) -> list[Product]:
    """The products of ``batch`` sequences of ``steps`` frames through the LSTM network (its
    forward pass), fed ``chunk`` frames a call (None: all at once), as torch's CPU LSTM does
    them: per call and layer, the input weights of every frame of the call at once, (batch x
    chunk, inputs) @ (inputs, 4 width), then per frame the recurrent weights, (batch, width) @
    (width, 4 width); the read-out of the call at once, (batch x chunk, width) @ (width, pose).
    Their FLOPs sum to ``batch x steps x network_flops_per_frame(model)`` exactly.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel, build_net
    >>> from mocapfill.nn.preprocessing import Normaliser
    >>> config = NetworkConfig(width=8, depth=1, batch_size=2, sequence_length=8)  # tiny, untrained
    >>> model = TrainedModel(config, take.names, take.rate, Normaliser(np.zeros(3 * take.n_points), 1000.0, 0.1),
    ...                      build_net(config, take.n_points).eval())
    >>> products = lstm_products(model, batch=4, steps=100, chunk=32)
    >>> sum(p.flops for p in products) == 4 * 100 * network_flops_per_frame(model)
    True
    """
    cfg, d, w = model.config, model.pose_dim, model.config.width
    chunk = min(chunk or steps, steps)
    full, rest = divmod(steps, chunk)
    out = []
    for t, calls in ((chunk, full), (rest, 1 if rest else 0)):
        n_in = d
        for _ in range(cfg.depth):
            out += [Product(batch * t, n_in, 4 * w, calls), Product(batch, w, 4 * w, calls * t)]
            n_in = w
        out.append(Product(batch * t, w, d, calls))
    return _merged(out)


def lstm_training_products(model, batch: int, steps: int) -> list[Product]:
    """The products of one training step of ``batch`` sequences of ``steps`` frames: the
    forward pass (:func:`lstm_products`, one call) and its backward, which for each forward
    product C = A B needs dB = A^T dC (the weights' gradient) and dA = dC B^T (the gradient
    passed back), each as many FLOPs as the product; the recurrent weights' gradient summed over
    the sequence in one product, (width, batch x steps) @ (batch x steps, 4 width); the first
    layer's input takes no gradient. Their FLOPs: ``batch x steps x (3 F - 2 x 4 width x pose)``
    with F = ``network_flops_per_frame(model)`` (the step's elementwise arithmetic and Adam's
    update left out).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel, build_net
    >>> from mocapfill.nn.preprocessing import Normaliser
    >>> config = NetworkConfig(width=8, depth=1, batch_size=2, sequence_length=8)  # tiny, untrained
    >>> model = TrainedModel(config, take.names, take.rate, Normaliser(np.zeros(3 * take.n_points), 1000.0, 0.1),
    ...                      build_net(config, take.n_points).eval())
    >>> products = lstm_training_products(model, batch=2, steps=8)
    >>> f = network_flops_per_frame(model)
    >>> sum(p.flops for p in products) == 2 * 8 * (3 * f - 2 * 4 * 8 * model.pose_dim)
    True
    """
    cfg, d, w = model.config, model.pose_dim, model.config.width
    rows = batch * steps
    out = lstm_products(model, batch, steps)
    n_in = d
    for layer in range(cfg.depth):
        out += [Product(n_in, rows, 4 * w)]  # input weights' gradient
        if layer:
            out += [Product(rows, 4 * w, n_in)]  # to the layer below
        out += [Product(w, rows, 4 * w), Product(batch, 4 * w, w, steps)]  # recurrent: weights, state
        n_in = w
    out += [Product(w, rows, d), Product(rows, d, w)]  # the read-out's weights and input
    return _merged(out)


def fused_step_products(model, frames: int) -> list[Product]:
    """The products of ``frames`` steps of the fused online step (``nn.streaming``): per frame
    and layer one matrix-vector product (4 width, inputs + width) @ (inputs + width), then the
    read-out's (pose, width) @ (width); FLOPs ``frames x network_flops_per_frame(model)``.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel, build_net
    >>> from mocapfill.nn.preprocessing import Normaliser
    >>> config = NetworkConfig(width=8, depth=1, batch_size=2, sequence_length=8)  # tiny, untrained
    >>> model = TrainedModel(config, take.names, take.rate, Normaliser(np.zeros(3 * take.n_points), 1000.0, 0.1),
    ...                      build_net(config, take.n_points).eval())
    >>> products = fused_step_products(model, frames=10)
    >>> [p.shape for p in products], sum(p.flops for p in products) == 10 * network_flops_per_frame(model)
    ([(32, 131, 1), (123, 8, 1)], True)
    """
    cfg, d, w = model.config, model.pose_dim, model.config.width
    out, n_in = [], d
    for _ in range(cfg.depth):
        out.append(Product(4 * w, n_in + w, 1, frames))
        n_in = w
    out.append(Product(d, w, 1, frames))
    return _merged(out)


def time_products(products: Sequence[Product], library: str = "torch", seconds: float = 0.05,
                  repeats: int = 2) -> dict[tuple[int, int, int], float]:
    """The fastest time (s) of one product of each shape in ``products`` (float32, random
    operands, into a preallocated result), through ``library`` ("torch": ``torch.mm``;
    "numpy": ``np.dot``, numpy's BLAS) on this process's threads: each shape called again and
    again for ``seconds``, at least ``repeats`` times (the first call counted).

    Examples
    --------
    >>> best = time_products([Product(8, 8, 8), Product(8, 8, 1)], "numpy", seconds=0.001)
    >>> sorted(best), all(s > 0 for s in best.values())
    ([(8, 8, 1), (8, 8, 8)], True)
    >>> time_products([Product(8, 8, 8)], "jax")
    Traceback (most recent call last):
    ...
    ValueError: library must be torch or numpy, not 'jax'
    """
    import torch

    rng = np.random.default_rng(0)
    best = {}
    for shape in dict.fromkeys(p.shape for p in products):
        m, k, n = shape
        a = rng.standard_normal((m, k), dtype=np.float32)
        b = rng.standard_normal((k, n) if n > 1 else (k,), dtype=np.float32)
        c = np.empty((m, n) if n > 1 else (m,), np.float32)
        if library == "torch":
            ta, tb, tc = torch.from_numpy(a), torch.from_numpy(b), torch.from_numpy(c)
            if n == 1:
                def call(ta=ta, tb=tb, tc=tc):
                    torch.mv(ta, tb, out=tc)
            else:
                def call(ta=ta, tb=tb, tc=tc):
                    torch.mm(ta, tb, out=tc)
        elif library == "numpy":
            def call(a=a, b=b, c=c):
                np.dot(a, b, out=c)
        else:
            raise ValueError(f"library must be torch or numpy, not {library!r}")
        t_end, fastest, calls = time.perf_counter() + seconds, float("inf"), 0
        while calls < repeats or time.perf_counter() < t_end:
            t0 = time.perf_counter()
            call()
            fastest = min(fastest, time.perf_counter() - t0)
            calls += 1
        best[shape] = fastest
    return best


@dataclass(frozen=True)
class Limit:
    """A piece of work's rate against the limit of its own products (see the module's note).

    ``flops``: the work's products' FLOPs (:class:`Product`, counted exactly; what it computes
    besides them, gates and copies, left out); ``work_gflops``: those over the work's time;
    ``products_gflops``: those over the time the products take at the fastest rate measured
    for each shape; ``gflops``: the limit, the larger of the two; ``share``: work over limit,
    at most 1; ``beaten``: the work was faster than the products' timings (the machine's
    speed changed between them: the limit is then the work's own rate).

    Examples
    --------
    >>> lim = limit([Product(10, 10, 10, count=100)], [{(10, 10, 10): 1e-6}], work_seconds=2e-4)
    >>> round(lim.work_gflops, 3), round(lim.products_gflops, 3), round(lim.share, 6), lim.beaten
    (1.0, 2.0, 0.5, False)
    """

    flops: float
    work_gflops: float
    products_gflops: float
    gflops: float
    share: float
    beaten: bool


def limit(products: Sequence[Product], timings: Iterable[dict], work_seconds: float) -> Limit:
    """The :class:`Limit` of work that did ``products`` in ``work_seconds``, from timings of
    its shapes (:func:`time_products`, as many as were taken: the fastest of each counts).

    Examples
    --------
    >>> products = [Product(10, 10, 10, count=100)]  # 200 000 FLOPs
    >>> lim = limit(products, [{(10, 10, 10): 2e-6}, {(10, 10, 10): 1e-6}], work_seconds=1e-4)  # the fastest counts
    >>> round(lim.products_gflops, 3), round(lim.gflops, 3), round(lim.share, 6), lim.beaten
    (2.0, 2.0, 1.0, False)
    >>> limit(products, [{(10, 10, 10): 1e-6}], work_seconds=5e-5).beaten  # faster than its products' timing
    True
    """
    best: dict = {}
    for t in timings:
        for shape, s in t.items():
            best[shape] = min(s, best.get(shape, float("inf")))
    flops = sum(p.flops for p in products)
    products_s = sum(p.count * best[p.shape] for p in products)
    work, products_rate = flops / work_seconds / 1e9, flops / products_s / 1e9
    top = max(work, products_rate)
    return Limit(flops, work, products_rate, top, work / top, work > products_rate)


def measure_against_limit(fn: Callable[[], object], products: Sequence[Product], library: str = "torch",
                          timeout_s: float = 600.0, work_seconds: Callable[[Measured], float] | None = None,
                          seconds: float = 0.05) -> tuple[Measured, Limit]:
    """:func:`measure` ``fn``, the products' shapes timed in the same process before its first
    run and after each (:func:`time_products`), and the work's :class:`Limit`; the work's time
    is ``Measured.seconds`` unless ``work_seconds`` says otherwise (from the measurement, e.g.
    a training epoch's own record).

    Examples
    --------
    >>> import numpy as np
    >>> a = np.ones((64, 64), np.float32)
    >>> m, lim = measure_against_limit(lambda: float((a @ a).sum()), [Product(64, 64, 64)], "numpy", seconds=0.001)
    >>> m.value, len(m.between), 0 < lim.share <= 1
    (262144.0, 4, True)
    """
    m = measure(fn, timeout_s, between=lambda: time_products(products, library, seconds))
    return m, limit(products, m.between, work_seconds(m) if work_seconds else m.seconds)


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
    worker imports it itself (``fill.parallel``), and this figure then leaves those pages out.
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
