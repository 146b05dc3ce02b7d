"""What ``mocapfill bench`` measures of the networks and the streams, step by step: the online
default's and the causal member's per-frame latency, the network's (its FLOPs, fused step and
batched numpy forward), its training in this process and under torchrun, and a long take it fills offline.
Each function takes the prepared :class:`mocapfill.evaluation.bench.Bench` and returns the
plain record the command prints and writes (``docs/bench.md`` describes every field).

These steps stand apart from :mod:`mocapfill.evaluation.bench` (the settings, the preparation
and what the fills do to a take: the table's rows, the default fill, the batches): they
measure a network or a stream, frame by frame or step by step, and the shares of the limit of
their own products (:mod:`mocapfill.evaluation.limits`).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..ensemble.online import OnlineBlend
from ..fills.causal import CausalFiller
from ..io import write_motion
from ..nn.config import NetworkConfig
from ..nn.inference import BATCH, OnlineFiller, reconstruct
from ..nn.markers import match_markers
from ..nn.network_fill import NetworkFill
from .bench import STREAM_FRAMES, VAL_FRAMES, Bench, _share_fields, offline_products
from .limits import Product, lstm_products, lstm_training_products, measure_against_limit, network_flops_per_frame
from .scaling import training_throughput
from .speed import bench_take, latencies_ms, measure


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
    >>> from mocapfill.evaluation.bench import Bench, BenchSettings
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
    RMSE over the gaps of the first ``STREAM_FRAMES`` frames, fused step and the batched numpy
    forward one frame a call.

    Examples
    --------
    >>> from mocapfill.evaluation.bench import Bench, BenchSettings
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> take = truth
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate, batch_size=2, sequence_length=8)  # tiny, random weights
    >>> b = Bench(settings, model, "tiny.pt", sample, truth, bench_take(sample, 60)[1], jobs=1)
    >>> record = network_record(b)
    >>> record["model"], record["architecture"], sorted(k for k in record if k.startswith("online_fused"))
    ('tiny.pt', 'lstm 8x1', ['online_fused_p50_ms', 'online_fused_p99_ms', 'online_fused_rmse_cm'])
    """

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
    >>> from mocapfill.evaluation.bench import Bench, BenchSettings
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, train_steps=1, jobs=1, auto_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> take = truth
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate, batch_size=2, sequence_length=8)  # tiny, random weights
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
    from ..nn.training import Trainer  # imports torch (2 s): only the training step of the bench needs it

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
    >>> from mocapfill.evaluation.bench import Bench, BenchSettings
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> take = truth
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate, batch_size=2, sequence_length=8)  # tiny, random weights
    >>> b = Bench(settings, model, "tiny.pt", sample, truth, bench_take(sample, 60)[1], jobs=1)
    >>> from unittest import mock
    >>> with mock.patch("mocapfill.evaluation.bench_networks.training_throughput") as run:  # torchrun takes seconds
    ...     run.side_effect = lambda train, val, args, k, steps: {"processes": k}
    ...     training_processes(b)
    [{'processes': 1}, {'processes': 2}]
    >>> run.call_args.args[2]
    ['--model', 'lstm', '--width', '8', '--depth', '1', '--sequence-length', '8', '--batch-size', '2']
    """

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
    >>> from mocapfill.evaluation.bench import Bench, BenchSettings
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path()).frames(0, 60).select(range(8))
    >>> settings = BenchSettings(frames=60, jobs=1, auto_minutes=0.005, long_minutes=0.005, batch_takes=1, batch_frames=60)
    >>> truth, take = bench_take(sample, 60)
    >>> b = Bench(settings, None, None, sample, truth, take, jobs=1, rows=["linear"])
    >>> take = truth
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate, batch_size=2, sequence_length=8)  # tiny, random weights
    >>> b = Bench(settings, model, "tiny.pt", sample, truth, bench_take(sample, 60)[1], jobs=1)
    >>> record = long_take(b)  # 0.005 minutes: a 36-frame take
    >>> record["frames"], record["shape"], record["fill_frames_per_s"] > 0
    (36, '1 x 36 frames', True)
    """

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
        m, fill_lim = measure_against_limit(fill, products, "numpy", timeout_s=3600)
        p, pass_lim = measure_against_limit(network_pass, products, "numpy", timeout_s=3600)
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
