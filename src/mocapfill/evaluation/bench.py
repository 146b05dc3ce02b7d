"""What ``mocapfill bench`` measures, step by step: each function takes the settings (a
:class:`Bench`, prepared once) and returns the plain record the command prints and writes to
its JSON file (``docs/bench.md`` describes every field). The networks' shares of the
matrix-multiply limit are measured as ``evaluation.limits`` says: against the network's own
products at the shapes each piece of work runs them, on its thread, in its process.

This module holds the settings, the preparation and what the fills do to a take (the table's
rows, the default fill on every core, on a long take and on real takes, whole batches); the
streams' and the network's steps (latencies, training, the long take the network fills) are
:mod:`mocapfill.evaluation.bench_networks`.
"""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..corruption import apply_mask, long_gap
from ..ensemble.auto import AutoFill
from ..fills.parallel import available_cores
from ..io import read_motion, write_motion
from ..methods import REGISTRY, get_method
from ..nn.inference import TIME_CHUNK, WARMUP, segment_plan
from ..nn.modelfile import load_model
from ..nn.network_fill import NetworkFill
from ..samples import sample_path
from ..shipped import LSTM, shipped
from .limits import Limit, fused_step_products, lstm_products, matmul_gflops, measure_against_limit
from .scaling import batch_throughput
from .speed import Measured, bench_take, measure, set_single_thread

#: The network rows of the fill table, beside ``auto`` and every fill method.
NETWORK_ROWS = ("lstm offline", "lstm offline sequential", "lstm online")
STREAM_FRAMES = 2000  # frames the streaming latencies are measured on
VAL_FRAMES = 500  # frames of the in-process training's validation take
#: The small job (issue #42): a take as short as 02_01 (343 frames) with one gap of half a
#: second on three markers, mid-take: what a fill of a few short gaps costs end to end.
SMALL_FRAMES, SMALL_GAP_S, SMALL_GAP_MARKERS = 343, 0.5, 3
SMALL_RUNS = 5  # each command run this many times after one untimed run, the fastest reported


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
    small_take: str | None = None  # None: the shipped sample's first SMALL_FRAMES frames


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
    small: object = None  # the small job's source take (read before anything is timed); None: the sample

    @classmethod
    def prepare(cls, settings: BenchSettings) -> "Bench":
        """One thread from here on (the table's rows and the networks run on one); ValueError
        names a ``methods`` entry that is no row."""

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
        small = read_motion(settings.small_take) if settings.small_take else None
        return cls(settings, model, model_path, sample, truth, take, jobs, rows, small)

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
    >>> from mocapfill.nn.models import untrained_model
    >>> model = untrained_model(take.names, take.rate, batch_size=2, sequence_length=8)  # tiny, random weights
    >>> products, shape = offline_products(model, 1000)
    >>> shape, sum(p.flops for p in products) > 0
    ('...x ... frames', True)
    >>> offline_products(model, 100, sequential=True)[1]
    '1 x 100 frames'
    """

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
                (products, shape), library = offline_products(model, take.n_frames, sequential), "numpy"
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


def small_job(b: Bench, runs: int = SMALL_RUNS) -> dict:
    """``mocapfill fill`` of a short take with one short gap, end to end in a fresh process (the
    interpreter's start, the imports, reading and writing the C3D file), with the default fill
    and with ``--method linear``, the command line's own floor: each the fastest of ``runs``,
    after one untimed run that writes Python's bytecode cache, as an installed package has it
    (``PYTHONDONTWRITEBYTECODE`` is unset for these runs: with it every run compiles mocapfill's
    modules again, about 0.05 s a user does not pay).
    The take is ``small_take`` (its first SMALL_FRAMES frames) or the shipped sample's; the gap
    is on SMALL_GAP_MARKERS markers drawn with a fixed seed.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> sample = read_motion(sample_path())
    >>> settings = BenchSettings(frames=60, jobs=1)
    >>> b = Bench(settings, None, None, sample, sample, sample, jobs=1, rows=["linear"])
    >>> record = small_job(b, runs=1)
    >>> record["frames"], record["gap_samples"], sorted(record["seconds"])
    (343, 180, ['auto', 'linear'])
    """
    source = b.small if b.small is not None else b.sample
    take = source.frames(0, min(SMALL_FRAMES, source.n_frames))
    length = int(round(SMALL_GAP_S * take.rate))
    points = np.random.default_rng(0).choice(np.flatnonzero(take.fillable), SMALL_GAP_MARKERS, replace=False)
    mask = long_gap(take.n_frames, take.n_points, points, (take.n_frames - length) // 2, length) & ~take.missing
    scratch = Path(tempfile.mkdtemp(prefix="mocapfill-small-"))
    try:
        gappy = scratch / "gappy.c3d"
        write_motion(take.with_positions(apply_mask(take.positions, mask)), gappy)
        seconds = {}
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        for method in ("auto", "linear"):
            command = [sys.executable, "-m", "mocapfill", "fill", str(gappy), "-o", str(scratch / "out.c3d"),
                       "--force", "--method", method]
            times = []
            for run in range(runs + 1):
                t0 = time.perf_counter()
                subprocess.run(command, check=True, capture_output=True, env=env)
                if run:  # the first writes the bytecode cache
                    times.append(time.perf_counter() - t0)
            seconds[method] = round(min(times), 2)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return {"take": Path(b.settings.small_take).name if b.settings.small_take else "shipped sample",
            "frames": take.n_frames, "gap_samples": int(mask.sum()), "seconds": seconds}
