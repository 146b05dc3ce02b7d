"""What ``mocapfill bench`` measures, step by step: each function takes the settings (a
:class:`Bench`, prepared once) and returns the plain record the command prints and writes to
its JSON file (``docs/bench.md`` describes every field). The networks' shares of the
matrix-multiply limit are measured as ``evaluation.limits`` says: against the network's own
products at the shapes each piece of work runs them, on its thread, in its process.
"""

from __future__ import annotations

import platform
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .limits import (
    Limit,
    Product,
    fused_step_products,
    lstm_products,
    lstm_training_products,
    matmul_gflops,
    measure_against_limit,
    network_flops_per_frame,
)
from .speed import Measured, bench_take, latencies_ms, measure, set_single_thread

#: The network rows of the fill table, beside ``auto`` and every fill method.
NETWORK_ROWS = ("lstm offline", "lstm offline sequential", "lstm online")
STREAM_FRAMES = 2000  # frames the streaming latencies are measured on
VAL_FRAMES = 500  # frames of the in-process training's validation take


@dataclass(frozen=True)
class BenchSettings:
    """``mocapfill bench``'s options (its ``--help`` says what each is).

    Examples
    --------
    >>> settings = BenchSettings(frames=600, methods=("linear", "spline"))
    >>> settings.frames, settings.methods, settings.jobs, settings.train_processes
    (600, ('linear', 'spline'), None, (1, 2))
    """

    frames: int = 5000
    long_minutes: float = 10.0
    auto_minutes: float = 0.0
    model: str | None = None  # None: the shipped network
    methods: tuple[str, ...] | None = None  # None: every row
    jobs: int | None = None  # None: every core
    takes: tuple[str, ...] = ()
    batch_takes: int = 8
    batch_frames: int = 1200
    train_processes: tuple[int, ...] = (1, 2)
    train_steps: int = 8


@dataclass
class Bench:
    """What every step needs: the settings, the network (None without one), the shipped
    sample, and the bench take (complete and with 20 % of its samples removed).

    Examples
    --------
    >>> from unittest import mock
    >>> with mock.patch("mocapfill.evaluation.bench.set_single_thread"):  # leave this process's threads alone
    ...     Bench.prepare(BenchSettings(frames=60, methods=("linear", "nope")))
    Traceback (most recent call last):
    ...
    ValueError: unknown 'nope'; choose from auto, ...
    """

    settings: BenchSettings
    model: object
    model_path: object
    sample: object
    truth: object
    take: object
    jobs: int
    rows: list[str] = field(default_factory=list)

    @classmethod
    def prepare(cls, settings: BenchSettings) -> "Bench":
        """One thread from here on (the table's rows and the networks run on one); ValueError
        names a ``methods`` entry that is no row."""
        from ..methods import REGISTRY
        from ..shipped import LSTM, shipped
        from ..fill.parallel import available_cores
        from ..io import read_motion
        from ..nn.modelfile import load_model
        from ..samples import sample_path

        set_single_thread()
        model_path = settings.model or shipped(LSTM)
        model = load_model(model_path) if model_path else None
        networks = list(NETWORK_ROWS) if model is not None else []
        every = [*(n for n, spec in REGISTRY.items() if spec.kind in ("default", "classical")), *networks]
        rows = list(settings.methods) if settings.methods is not None else every
        unknown = [n for n in rows if n not in every]
        if unknown:  # before any row is timed
            raise ValueError(f"unknown {', '.join(map(repr, unknown))}; choose from {', '.join(every)}")
        sample = read_motion(sample_path())
        truth, take = bench_take(sample, settings.frames)
        jobs = settings.jobs if settings.jobs is not None else available_cores()
        return cls(settings, model, model_path, sample, truth, take, jobs, rows)

    @property
    def is_lstm(self) -> bool:
        return self.model is not None and self.model.config.model == "lstm"


def header(b: Bench) -> dict:
    """The machine, its square-matmul rate (a reference for comparing runs, not a limit of any
    work here: the shares are set against the work's own shapes) and the take.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> from unittest import mock
    >>> with mock.patch("mocapfill.evaluation.bench.matmul_gflops", return_value=50.0):  # a 1 s measurement, stubbed
    ...     record = header(b)
    >>> record["take"], record["matmul_gflops"]
    ({'frames': 60, 'markers': 8, 'missing': 0.2, 'rate': 120.0}, 50.0)
    """
    t = b.take
    return {"machine": f"{platform.machine()} {platform.processor() or ''}".strip(), "threads": 1,
            "matmul_gflops": round(matmul_gflops(), 1),
            "take": {"frames": t.n_frames, "markers": t.n_points, "missing": 0.2, "rate": t.rate},
            "fill": {}, "networks": {}}


def offline_products(model, n_frames: int, sequential: bool = False):
    """The LSTM's products over an ``n_frames`` take filled offline (``nn.inference``): its
    segments side by side as one batch, each of its frames plus the warm-up, in calls of
    ``TIME_CHUNK`` frames; with ``sequential``, one segment. The warm-up frames and those a
    segment reads past the take's end are computed, and counted.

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
    >>> products, shape = offline_products(model, 1000)
    >>> shape, sum(p.flops for p in products) > 0
    ('...x ... frames', True)
    >>> offline_products(model, 100, sequential=True)[1]
    '1 x 100 frames'
    """
    from ..nn.inference import TIME_CHUNK, WARMUP, segment_plan

    segments, seg = (1, n_frames) if sequential else segment_plan(n_frames)
    length = n_frames if segments == 1 else seg + WARMUP
    return lstm_products(model, segments, length, TIME_CHUNK), f"{segments} x {length} frames"


def _share_fields(lim: Limit, prefix: str = "") -> dict:
    return {f"{prefix}share_of_matmul_limit": round(lim.share, 3), f"{prefix}limit_gflops": round(lim.gflops, 1),
            f"{prefix}products_gflops": round(lim.products_gflops, 1), f"{prefix}limit_beaten": lim.beaten}


def fill_row(b: Bench, name: str) -> dict:
    """One row of the table: ``name`` (``auto``, a fill method or a network row) on the bench
    take, one thread: frames per second, seconds, peak RSS; a network row also its share of
    the limit of its products (``shape``: the batch and frames they run at).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> row = fill_row(b, "linear")
    >>> sorted(row), row["frames_per_s"] > 0
    (['frames_per_s', 'peak_rss_mb', 'seconds'], True)
    """
    from ..methods import get_method
    from ..ensemble.auto import AutoFill
    from ..nn.network_fill import NetworkFill

    take, model = b.take, b.model
    products = library = shape = None
    if name == "auto":
        def make():
            return AutoFill(network=model, jobs=1)  # one thread, as every row of the table
    elif name in NETWORK_ROWS:
        online, sequential = name.endswith("online"), name.endswith("sequential")

        def make():
            return NetworkFill(model, online=online, sequential=sequential)
        if b.is_lstm:
            if online:
                products, library, shape = fused_step_products(model, take.n_frames), "numpy", "1 frame a step"
            else:
                (products, shape), library = offline_products(model, take.n_frames, sequential), "torch"
    else:
        def make():
            return get_method(name)

    def work():
        return make().fit_transform(take).n_filled

    if products is None:
        m = measure(work)
        lim = None
    else:
        m, lim = measure_against_limit(work, products, library)
    fps = take.n_frames / m.seconds
    row = {"frames_per_s": round(fps, 1), "seconds": round(m.seconds, 3), "peak_rss_mb": round(m.peak_rss_mb, 1)}
    if lim is not None:
        row.update(_share_fields(lim))
        row["shape"] = shape
    return row


def _memory(m: Measured) -> dict:
    return {"peak_rss_mb": round(m.peak_rss_mb, 1), "peak_tree_mb": mb_or_none(m.peak_tree_mb)}


def mb_or_none(value: float) -> float | None:
    """MB to one decimal for the JSON file, None where not measured (JSON has no NaN).

    Examples
    --------
    >>> mb_or_none(123.456), mb_or_none(float("nan"))
    (123.5, None)
    """
    return None if np.isnan(value) else round(value, 1)


def auto_all_cores(b: Bench) -> tuple[dict, Measured]:
    """The default fill of the bench take as a user runs it: on ``jobs`` processes.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> record, measured = auto_all_cores(b)
    >>> sorted(record), record["frames"]
    (['frames', 'frames_per_s', 'jobs', 'peak_rss_mb', 'peak_tree_mb', 'seconds'], 60)
    """
    from ..ensemble.auto import AutoFill

    take = b.take
    m = measure(lambda: AutoFill(network=b.model, jobs=b.settings.jobs).fit_transform(take).n_filled)
    return {"frames": take.n_frames, "jobs": b.jobs, "frames_per_s": round(take.n_frames / m.seconds, 1),
            "seconds": round(m.seconds, 2), **_memory(m)}, m


def auto_long_take(b: Bench) -> tuple[dict, Measured]:
    """The default fill of an ``auto_minutes`` take (20 % missing) on ``jobs`` processes.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> record, measured = auto_long_take(b)  # 0.005 minutes: 36 frames
    >>> record["frames"], sorted(record)
    (36, ['frames', 'jobs', 'peak_rss_mb', 'peak_tree_mb', 'seconds'])
    """
    from ..ensemble.auto import AutoFill

    n = int(b.settings.auto_minutes * 60 * b.take.rate)
    _, take = bench_take(b.sample, n, seed=2)
    m = measure(lambda: AutoFill(network=b.model, jobs=b.settings.jobs).fit_transform(take).n_filled, timeout_s=3600)
    return {"frames": n, "seconds": round(m.seconds, 1), **_memory(m), "jobs": b.jobs}, m


def real_take(b: Bench, path) -> tuple[dict, Measured]:
    """The default fill of a take as it is (its own gaps) on ``jobs`` processes.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> import os, tempfile
    >>> from mocapfill import write_motion
    >>> path = os.path.join(tempfile.mkdtemp(), "gappy.c3d")
    >>> _ = write_motion(take, path)
    >>> record, measured = real_take(b, path)
    >>> record["take"], record["frames"], record["markers"], record["missing"]
    ('gappy.c3d', 60, 8, 0.2)
    """
    from ..ensemble.auto import AutoFill
    from ..io import read_motion

    real = read_motion(path)
    m = measure(lambda: AutoFill(network=b.model, jobs=b.settings.jobs).fit_transform(real).n_filled,
                timeout_s=3600)
    return {"take": Path(path).name, "frames": real.n_frames, "markers": int(real.fillable.sum()),
            "rate": real.rate, "missing": round(float(real.missing[:, real.fillable].mean()), 4),
            "seconds": round(m.seconds, 2), **_memory(m), "jobs": b.jobs}, m


def batches(b: Bench) -> tuple[list[dict], list[dict] | None]:
    """Whole batches as ``mocapfill fill DIR -o OUT --jobs N`` runs them, N = 1 and 2:
    ``batch_takes`` takes of ``batch_frames`` frames (20 % missing), and the real ``takes``.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> made, real = batches(b)  # one take of 60 frames, with --jobs 1 and 2
    >>> [(r["takes"], r["jobs"], r["failed"]) for r in made], real
    ([(1, 1, 0), (1, 2, 0)], None)
    """
    from ..io import write_motion
    from .scaling import batch_throughput

    s = b.settings
    scratch = Path(tempfile.mkdtemp(prefix="mocapfill-bench-"))
    try:
        files = []
        for i in range(s.batch_takes):
            _, piece = bench_take(b.sample, s.batch_frames, seed=10 + i)
            files.append(scratch / f"take{i:02d}.c3d")
            write_motion(piece, files[-1])
        made = [batch_throughput(files, j) for j in (1, 2)]
        real = [batch_throughput([Path(t) for t in s.takes], j) for j in (1, 2)] if s.takes else None
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return made, real


def _stream_record(lat: np.ndarray, rec: np.ndarray, truth_mm: np.ndarray, gaps: np.ndarray) -> dict:
    done = gaps & np.isfinite(rec).all(axis=2)
    err = (rec[done] - truth_mm[done]) / 10.0
    return {"p50_ms": round(float(np.percentile(lat, 50)), 3), "p99_ms": round(float(np.percentile(lat, 99)), 3),
            "rmse_cm": round(float(np.sqrt(np.mean(err**2))), 4),
            "filled": round(float(done.sum() / max(1, gaps.sum())), 4)}


def streams(b: Bench) -> dict[str, tuple[str, dict]]:
    """The online default (``fill --online``) and its causal member alone, frame by frame,
    one thread, on the first ``STREAM_FRAMES`` frames: {key: (what, record)}.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> records = streams(b)
    >>> sorted(records), sorted(records["causal_stream"][1])
    (['causal_stream', 'online_stream'], ['filled', 'p50_ms', 'p99_ms', 'rmse_cm'])
    """
    from ..fill.causal import CausalFiller
    from ..ensemble.online import OnlineBlend

    take, truth = b.take, b.truth
    cols = np.flatnonzero(take.fillable)
    frames = take.positions[:STREAM_FRAMES, cols] * take.scale_to_mm()
    truth_mm = truth.positions[:STREAM_FRAMES, cols] * truth.scale_to_mm()
    gaps = np.isnan(frames).any(axis=2)
    online = OnlineBlend(tuple(take.labels[i] for i in cols), take.rate)
    out = {}
    for key, stream, what in (("online_stream", online, f"online stream (fill --online; {online.note})"),
                              ("causal_stream", CausalFiller(cols.size, take.rate), "causal member alone")):
        lat, rec = latencies_ms(stream.step, frames)
        out[key] = (what, _stream_record(lat, rec, truth_mm, gaps))
    return out


def network_record(b: Bench) -> dict:
    """The network, its FLOPs per frame, and its online latency per frame (p50, p99) and
    RMSE over the gaps of the first ``STREAM_FRAMES`` frames, fused step and ``nn.LSTM``.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> take = truth
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel, build_net
    >>> from mocapfill.nn.preprocessing import Normaliser
    >>> config = NetworkConfig(width=8, depth=1, batch_size=2, sequence_length=8)  # tiny, untrained
    >>> model = TrainedModel(config, take.names, take.rate, Normaliser(np.zeros(3 * take.n_points), 1000.0, 0.1),
    ...                      build_net(config, take.n_points).eval())
    >>> b = Bench(settings, model, "tiny.pt", sample, truth, bench_take(sample, 60)[1], jobs=1)
    >>> record = network_record(b)
    >>> record["model"], record["architecture"], sorted(k for k in record if k.startswith("online_fused"))
    ('tiny.pt', 'lstm 8x1', ['online_fused_p50_ms', 'online_fused_p99_ms', 'online_fused_rmse_cm'])
    """
    from ..nn.inference import BATCH, OnlineFiller
    from ..nn.training import match_markers

    model, take, truth = b.model, b.take, b.truth
    c = model.config
    net = {"model": Path(str(b.model_path)).name, "architecture": f"{c.model} {c.width}x{c.depth}",
           "flops_per_frame": int(network_flops_per_frame(model)), "offline_batch": BATCH}
    idx = match_markers(take, model.labels)
    frames = take.positions[:STREAM_FRAMES, idx] * take.scale_to_mm()
    truth_mm = truth.positions[:STREAM_FRAMES, idx] * truth.scale_to_mm()
    gaps = np.isnan(frames).any(axis=2)
    for fused in (True, False):
        lat, rec = latencies_ms(OnlineFiller(model, fused=fused).step, frames)
        key = "online_fused" if fused else "online_plain"
        net[f"{key}_p50_ms"] = round(float(np.percentile(lat, 50)), 3)
        net[f"{key}_p99_ms"] = round(float(np.percentile(lat, 99)), 3)
        err = (rec[gaps] - truth_mm[gaps]) / 10.0
        net[f"{key}_rmse_cm"] = round(float(np.sqrt(np.mean(err**2))), 4)
    return net


def _windows(n: int, size: int, stride: int) -> int:
    """How many training windows an ``n``-frame take gives (``nn.training``: every ``stride``
    frames, and one ending at the take's end)."""
    return 0 if n < size else (n - size) // stride + 1 + (1 if (n - size) % stride else 0)


def training_in_process(b: Bench) -> dict:
    """One epoch of ``train_steps`` steps of ``nn.training.Trainer`` in this process, one
    thread, on a complete take long enough for that many full batches, validated on its first
    ``VAL_FRAMES`` frames: frames trained per second over the epoch (its own record of its
    time, which includes the validation pass), peak RSS, and (LSTM) the epoch's share of the
    limit of its products: each step's forward and backward (:func:`lstm_training_products`)
    and the validation's forward passes.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, train_steps=1, jobs=1, auto_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> take = truth
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel, build_net
    >>> from mocapfill.nn.preprocessing import Normaliser
    >>> config = NetworkConfig(width=8, depth=1, batch_size=2, sequence_length=8)  # tiny, untrained
    >>> model = TrainedModel(config, take.names, take.rate, Normaliser(np.zeros(3 * take.n_points), 1000.0, 0.1),
    ...                      build_net(config, take.n_points).eval())
    >>> b = Bench(settings, model, "tiny.pt", sample, truth, bench_take(sample, 60)[1], jobs=1)
    >>> from unittest import mock
    >>> from mocapfill.evaluation import limits
    >>> quick = lambda products, library, seconds, timer=limits.time_products: timer(products, library, 0.0, 1)
    >>> with mock.patch("mocapfill.evaluation.limits.time_products", quick):  # each shape timed once, not for 0.05 s
    ...     record = training_in_process(b)
    >>> sorted(record)
    ['frames_per_s', 'limit_beaten', 'limit_gflops', 'peak_rss_mb', 'products_gflops', 'shape', 'share_of_matmul_limit']
    >>> record["shape"], 0 < record["share_of_matmul_limit"] <= 1
    ('1 steps of 2 x 8 frames, validation 63 x 8', True)
    """
    from ..nn.config import NetworkConfig
    from ..nn.training import Trainer

    model, steps = b.model, b.settings.train_steps
    cfg = NetworkConfig.from_dict({**model.config.to_dict(), "epochs": 1, "max_batches_per_epoch": steps})
    T, bs = cfg.sequence_length, cfg.batch_size
    truth, _ = bench_take(b.sample, steps * bs * cfg.stride + T, seed=3)
    val = truth.frames(0, VAL_FRAMES)
    trained = steps * bs * T

    def train() -> float:
        trainer = Trainer(cfg, [truth], [val], device="cpu", log=lambda s: None, progress=False)
        trainer.fit()
        frames = min(trainer.steps * bs, trainer.n_train_windows) * T
        if frames != trained:
            raise RuntimeError(f"training trained {frames} frames, not {trained}")
        return trainer.history[0].seconds

    if not b.is_lstm:
        m = measure(train)
        return {"frames_per_s": round(trained / m.value, 1), "peak_rss_mb": round(m.peak_rss_mb, 1)}
    products = [Product(p.m, p.k, p.n, p.count * steps) for p in lstm_training_products(model, bs, T)]
    n_val = _windows(VAL_FRAMES, T, T)
    for first in range(0, n_val, 64):  # Trainer.validate's batches
        products += lstm_products(model, min(64, n_val - first), T)
    m, lim = measure_against_limit(train, products, "torch", work_seconds=lambda m: m.value)
    return {"frames_per_s": round(trained / m.value, 1), "peak_rss_mb": round(m.peak_rss_mb, 1),
            **_share_fields(lim), "shape": f"{steps} steps of {bs} x {T} frames, validation {n_val} x {T}"}


def training_processes(b: Bench) -> list[dict]:
    """The network's training throughput under torchrun, for each of ``train_processes``, on
    a complete take long enough that every process takes every step (a batch of windows half
    a sequence apart per step and process), its first 500 frames to validate on.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> take = truth
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel, build_net
    >>> from mocapfill.nn.preprocessing import Normaliser
    >>> config = NetworkConfig(width=8, depth=1, batch_size=2, sequence_length=8)  # tiny, untrained
    >>> model = TrainedModel(config, take.names, take.rate, Normaliser(np.zeros(3 * take.n_points), 1000.0, 0.1),
    ...                      build_net(config, take.n_points).eval())
    >>> b = Bench(settings, model, "tiny.pt", sample, truth, bench_take(sample, 60)[1], jobs=1)
    >>> from unittest import mock
    >>> with mock.patch("mocapfill.evaluation.scaling.training_throughput") as run:  # torchrun takes seconds
    ...     run.side_effect = lambda train, val, args, k, steps: {"processes": k}
    ...     training_processes(b)
    [{'processes': 1}, {'processes': 2}]
    >>> run.call_args.args[2]
    ['--model', 'lstm', '--width', '8', '--depth', '1', '--sequence-length', '8', '--batch-size', '2']
    """
    from ..io import write_motion
    from .scaling import training_throughput

    s, c = b.settings, b.model.config
    n = 2 * max(s.train_processes) * s.train_steps * c.batch_size * c.stride + c.sequence_length
    truth, _ = bench_take(b.sample, max(n, 1000), seed=3)
    model_args = ["--model", c.model, "--width", str(c.width), "--depth", str(c.depth),
                  "--sequence-length", str(c.sequence_length), "--batch-size", str(c.batch_size)]
    scratch = Path(tempfile.mkdtemp(prefix="mocapfill-bench-"))
    try:
        write_motion(truth, scratch / "train.c3d")
        write_motion(truth.frames(0, 500), scratch / "val.c3d")
        return [training_throughput(scratch / "train.c3d", scratch / "val.c3d", model_args, k, s.train_steps)
                for k in s.train_processes]
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def long_take(b: Bench) -> dict:
    """A ``long_minutes`` take (20 % missing) filled offline by the network (``NetworkFill``),
    and the network's pass alone (``nn.inference.reconstruct`` of the hips-centred take): frames
    per second, peak RSS, and each one's share of the limit of its products.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> take = truth
    >>> from mocapfill.nn.config import NetworkConfig
    >>> from mocapfill.nn.modelfile import TrainedModel, build_net
    >>> from mocapfill.nn.preprocessing import Normaliser
    >>> config = NetworkConfig(width=8, depth=1, batch_size=2, sequence_length=8)  # tiny, untrained
    >>> model = TrainedModel(config, take.names, take.rate, Normaliser(np.zeros(3 * take.n_points), 1000.0, 0.1),
    ...                      build_net(config, take.n_points).eval())
    >>> b = Bench(settings, model, "tiny.pt", sample, truth, bench_take(sample, 60)[1], jobs=1)
    >>> record = long_take(b)  # 0.005 minutes: a 36-frame take
    >>> record["frames"], record["shape"], record["fill_frames_per_s"] > 0
    (36, '1 x 36 frames', True)
    """
    from ..nn.network_fill import NetworkFill
    from ..nn.inference import reconstruct
    from ..nn.training import match_markers

    model = b.model
    n = int(b.settings.long_minutes * 60 * b.take.rate)
    _, take = bench_take(b.sample, n, seed=1)
    centred = take.positions[:, match_markers(take, model.labels)] * take.scale_to_mm()
    # held here only: a later step's forked process would count them in its peak memory
    held = {"take": take, "centred": centred - np.nanmean(centred[:, :4], axis=1, keepdims=True)}
    del take, centred

    def fill():
        return NetworkFill(model).fit_transform(held["take"]).n_filled

    def network_pass():
        return reconstruct(model, held["centred"]).shape[0]

    if b.is_lstm:
        products, shape = offline_products(model, n)
        m, fill_lim = measure_against_limit(fill, products, timeout_s=3600)
        p, pass_lim = measure_against_limit(network_pass, products, timeout_s=3600)
    else:
        m, p, fill_lim, pass_lim, shape = measure(fill, 3600), measure(network_pass, 3600), None, None, None
    held.clear()
    out = {"frames": n, "fill_frames_per_s": round(n / m.seconds, 1), "fill_peak_rss_mb": round(m.peak_rss_mb, 1),
           "network_pass_frames_per_s": round(n / p.seconds, 1)}
    if fill_lim is not None:
        out.update(_share_fields(fill_lim, "fill_"))
        out.update(_share_fields(pass_lim, "network_pass_"))
        out["shape"] = shape
    return out
