"""The matrix-multiply limit a network's speed is set against: the products a piece of work
does (:class:`Product`, counted from the network's own shapes), their timing and the work's
:class:`Limit`.

This is the arithmetic of the limit, apart from the timing and memory primitives it rests on
(:mod:`mocapfill.evaluation.speed`: ``measure``, which :func:`measure_against_limit` runs the
work through). A network's share of the limit is set against a limit measured the way the work
runs: in the same forked process, on the same thread, through the same library (numpy's BLAS
for the networks' passes, offline and online, ``nn.arrays``; torch for training), at the same shapes (the
network's own gate products at the batch, time chunk and sequence length the work uses:
:func:`lstm_products`, :func:`lstm_training_products`, :func:`fused_step_products`), timed
before the work and after each of its runs (``measure`` with ``between``). The limit is
the time those products alone take at the best rate measured for each shape (:func:`limit`);
the work does all of them and more, so it cannot be faster, and where a timing of the products
missed the machine's fastest moment the work's own rate is the better measurement of what
they can do, and is the limit: the share is at most 1 by construction, and ``beaten`` says
when the products' timing was the slower one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

import numpy as np

from .speed import Measured, measure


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
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate, batch_size=2, sequence_length=8)  # tiny, random weights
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
    forward pass), fed ``chunk`` frames a call (None: all at once), as the numpy forward
    (``nn.arrays``) and torch's CPU LSTM do them: per call and layer, the input weights of every frame of the call at once, (batch x
    chunk, inputs) @ (inputs, 4 width), then per frame the recurrent weights, (batch, width) @
    (width, 4 width); the read-out of the call at once, (batch x chunk, width) @ (width, pose).
    Their FLOPs sum to ``batch x steps x network_flops_per_frame(model)`` exactly.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate, batch_size=2, sequence_length=8)  # tiny, random weights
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
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate, batch_size=2, sequence_length=8)  # tiny, random weights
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
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate, batch_size=2, sequence_length=8)  # tiny, random weights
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
