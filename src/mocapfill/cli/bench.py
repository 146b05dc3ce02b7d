"""``mocapfill bench``: fill throughput, online latency, training throughput and memory, each
set against the machine's matrix-multiply rate measured in the same run."""

from __future__ import annotations

import json
import platform
import shutil
import tempfile
from pathlib import Path

import numpy as np
from .errors import UsageError
from .options import non_negative_float, non_negative_int, positive_int


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="measure speed and memory of every fill method and network",
                       description="On a take of --frames frames (the shipped sample played back and forth, 41 "
                                   "markers, 20 %% missing), one thread: fill throughput of every method, online "
                                   "latency per frame (p50, p99) of the streaming API, training throughput, peak "
                                   "memory, the matrix-multiply GFLOP/s of this machine and each network's FLOPs per "
                                   "frame and share of that limit; also a --long-minutes take filled by the network.")
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    p.add_argument("--frames", type=positive_int, default=5000)
    p.add_argument("--long-minutes", type=non_negative_float, default=10.0,
                   help="length of the long take the network fills (default 10; 60 for the one-hour check; 0: skip)")
    p.add_argument("--auto-minutes", type=non_negative_float, default=0.0,
                   help="also fill a take this long with the default fill and report its time and peak memory")
    p.add_argument("--model", metavar="MODEL", help="network to measure (default: the shipped one)")
    p.add_argument("--methods", nargs="*", default=None, help="fill methods to time (default all)")
    p.add_argument("--jobs", type=positive_int, default=None, metavar="N",
                   help="processes the default fill uses on the --auto-minutes take and the --takes (default: every "
                        "core; the table's rows run on one thread)")
    p.add_argument("--takes", nargs="*", default=(), metavar="TAKE",
                   help="also time the default fill of these takes as they are (real takes with real gaps, "
                        "e.g. ../shared/data/c3d/real-gaps/*.c3d)")
    p.add_argument("--batch-takes", type=non_negative_int, default=8, metavar="N",
                   help="also time a batch of N takes (--batch-frames each, 20 %% missing) filled with --jobs 1 and "
                        "--jobs 2, and the --takes as one batch likewise (0: skip)")
    p.add_argument("--batch-frames", type=positive_int, default=1200, metavar="N")
    p.add_argument("--train-processes", type=positive_int, nargs="*", default=[1, 2], metavar="N",
                   help="also time training under torchrun with each of these numbers of processes (default 1 2)")
    p.add_argument("--train-steps", type=positive_int, default=8, metavar="N", help="steps of each such training (default 8)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..evaluation.speed import (
        bench_take,
        latencies_ms,
        matmul_gflops,
        measure,
        network_flops_per_frame,
        network_matmul_gflops,
        set_single_thread,
    )
    from ..methods import METHODS, get_method
    from ..ensemble.auto import AutoFill
    from ..nn.network_fill import shipped_model_path
    from ..fill.causal import CausalFiller
    from ..ensemble.online import OnlineBlend
    from ..fill.parallel import available_cores
    from ..nn.network_fill import NetworkFill
    from ..evaluation.scaling import batch_throughput
    from ..io import read_motion, write_motion
    from ..nn.inference import BATCH, OnlineFiller
    from ..nn.modelfile import load_model
    from ..nn.training import match_markers
    from ..samples import sample_path

    set_single_thread()
    model_path = args.model or shipped_model_path()
    model = load_model(model_path) if model_path else None
    sample = read_motion(sample_path())
    truth, take = bench_take(sample, args.frames)
    gflops = matmul_gflops()
    # the limit for the network itself: matrix products of its own shapes at the offline batch
    shape_gflops = network_matmul_gflops(model, BATCH) if model is not None else None
    out: dict = {"machine": f"{platform.machine()} {platform.processor() or ''}".strip(), "threads": 1,
                 "matmul_gflops": round(gflops, 1),
                 "take": {"frames": take.n_frames, "markers": take.n_points, "missing": 0.2, "rate": take.rate},
                 "fill": {}, "networks": {}}
    networks = ["lstm offline", "lstm offline sequential", "lstm online"] if model else []
    names = args.methods if args.methods is not None else ["auto"] + list(METHODS) + networks
    unknown = [n for n in names if n not in ["auto", *METHODS, *networks]]
    if unknown:  # before any row is timed
        raise UsageError(f"--methods: unknown {', '.join(map(repr, unknown))}; choose from auto, "
                         f"{', '.join(METHODS)}" + (f", {', '.join(networks)}" if networks else ""))
    print(f"matrix multiply, 1 thread: {gflops:.1f} GFLOP/s; take: {take.n_frames} frames, {take.n_points} markers, "
          "20 % missing")
    print(f"  {'method':<26}{'frames/s':>12}{'seconds':>10}{'peak RSS':>12}")
    for name in names:
        if name == "auto":
            def make():
                return AutoFill(network=model, jobs=1)  # one thread, as every row of the table
        elif name in METHODS:
            def make(name=name):
                return get_method(name)
        elif name.startswith("lstm") and model is not None:
            def make(name=name):
                return NetworkFill(model, online=name.endswith("online"), sequential=name.endswith("sequential"))
        else:
            raise UsageError(f"unknown method {name!r}")
        m = measure(lambda make=make: make().fit_transform(take).n_filled)
        fps = take.n_frames / m.seconds
        entry = {"frames_per_s": round(fps, 1), "seconds": round(m.seconds, 3), "peak_rss_mb": round(m.peak_rss_mb, 1)}
        if name.startswith("lstm"):
            flops = network_flops_per_frame(model)
            entry["share_of_matmul_limit"] = round(fps * flops / (gflops * 1e9), 3)
            entry["share_of_network_shape_limit"] = round(fps * flops / (shape_gflops * 1e9), 3)
        out["fill"][name] = entry
        print(f"  {name:<26}{fps:>12.0f}{m.seconds:>10.2f}{m.peak_rss_mb:>9.0f} MB"
              + (f"   {100 * entry['share_of_matmul_limit']:.0f} % of the matmul limit, "
                 f"{100 * entry['share_of_network_shape_limit']:.0f} % at the network's shapes"
                 if "share_of_matmul_limit" in entry else ""))
    # the default fill as users run it, before the network's hour-long take: each step runs in a
    # child forked from this process, whose pages count in the child's peak memory
    jobs = args.jobs if args.jobs is not None else available_cores()
    if "auto" in names:  # as a user runs it: on every core unless told
        m = measure(lambda: AutoFill(network=model, jobs=args.jobs).fit_transform(take).n_filled)
        out["auto_all_cores"] = {"frames": take.n_frames, "jobs": jobs, "frames_per_s": round(take.n_frames / m.seconds, 1),
                                 "seconds": round(m.seconds, 2), "peak_rss_mb": round(m.peak_rss_mb, 1),
                                 "peak_tree_mb": _mb(m.peak_tree_mb)}
        print(f"default fill, {take.n_frames}-frame take, {jobs} jobs: {take.n_frames / m.seconds:.0f} frames/s, "
              f"{m.seconds:.2f} s, {_peaks(m)}")
    if args.auto_minutes > 0:
        n_auto = int(args.auto_minutes * 60 * take.rate)
        _, auto_take = bench_take(sample, n_auto, seed=2)
        m = measure(lambda: AutoFill(network=model, jobs=args.jobs).fit_transform(auto_take).n_filled, timeout_s=3600)
        out["auto_long_take"] = {"frames": n_auto, "seconds": round(m.seconds, 1), "peak_rss_mb": round(m.peak_rss_mb, 1),
                                 "peak_tree_mb": _mb(m.peak_tree_mb), "jobs": jobs}
        print(f"default fill, {args.auto_minutes:g} min take ({n_auto} frames, 20 % missing), {jobs} jobs: "
              f"{m.seconds:.0f} s, {_peaks(m)}")
    if args.takes:
        out["real_takes"] = []
        for path in args.takes:
            real = read_motion(path)
            m = measure(lambda real=real: AutoFill(network=model, jobs=args.jobs).fit_transform(real).n_filled,
                        timeout_s=3600)
            row = {"take": Path(path).name, "frames": real.n_frames, "markers": int(real.fillable.sum()),
                   "rate": real.rate, "missing": round(float(real.missing[:, real.fillable].mean()), 4),
                   "seconds": round(m.seconds, 2), "peak_rss_mb": round(m.peak_rss_mb, 1),
                   "peak_tree_mb": _mb(m.peak_tree_mb)}
            out["real_takes"].append(row)
            row["jobs"] = jobs
            print(f"default fill ({jobs} jobs), {row['take']} ({row['frames']} frames, {row['markers']} markers, {row['rate']:g} Hz, "
                  f"{100 * row['missing']:.0f} % missing): {m.seconds:.1f} s, {_peaks(m)}")
    if args.batch_takes > 0:  # whole batches, as `mocapfill fill DIR -o OUT --jobs N` runs them
        scratch = Path(tempfile.mkdtemp(prefix="mocapfill-bench-"))
        try:
            files = []
            for i in range(args.batch_takes):
                _, piece = bench_take(sample, args.batch_frames, seed=10 + i)
                files.append(scratch / f"take{i:02d}.c3d")
                write_motion(piece, files[-1])
            out["batch"] = [batch_throughput(files, j) for j in (1, 2)]
            for b in out["batch"]:
                print(f"batch of {b['takes']} takes ({args.batch_frames} frames, 20 % missing), --jobs {b['jobs']}: "
                      f"{b['takes_per_minute']:.1f} takes/min ({b['seconds']:.1f} s, {b['failed']} failed)")
            if args.takes:
                out["batch_real_takes"] = [batch_throughput([Path(t) for t in args.takes], j) for j in (1, 2)]
                for b in out["batch_real_takes"]:
                    print(f"batch of the {b['takes']} real takes, --jobs {b['jobs']}: {b['takes_per_minute']:.1f} "
                          f"takes/min ({b['seconds']:.1f} s, {b['failed']} failed)")
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
    # the online default (fill --online) and its causal member alone, frame by frame, one thread,
    # on the first 2000 frames
    cols = np.flatnonzero(take.fillable)
    stream_frames = take.positions[:2000, cols] * take.scale_to_mm()
    gaps = np.isnan(stream_frames).any(axis=2)
    online = OnlineBlend(tuple(take.labels[i] for i in cols), take.rate)
    for key, stream, what in (("online_stream", online, f"online stream (fill --online; {online.note})"),
                              ("causal_stream", CausalFiller(cols.size, take.rate), "causal member alone")):
        lat, rec = latencies_ms(stream.step, stream_frames)
        done = gaps & np.isfinite(rec).all(axis=2)
        err = (rec[done] - truth.positions[:2000, cols][done] * truth.scale_to_mm()) / 10.0
        out[key] = {"p50_ms": round(float(np.percentile(lat, 50)), 3), "p99_ms": round(float(np.percentile(lat, 99)), 3),
                    "rmse_cm": round(float(np.sqrt(np.mean(err**2))), 4),
                    "filled": round(float(done.sum() / max(1, gaps.sum())), 4)}
        c = out[key]
        print(f"{what}, per frame: p50 {c['p50_ms']:.2f} ms, p99 {c['p99_ms']:.2f} ms; RMSE over "
              f"the gaps of these frames it filled ({100 * c['filled']:.0f} %): {c['rmse_cm']:.4f} cm")
    if model is not None:
        flops = network_flops_per_frame(model)
        net = {"model": Path(str(model_path)).name, "architecture": f"{model.config.model} {model.config.width}x"
               f"{model.config.depth}", "flops_per_frame": int(flops),
               "matmul_gflops_at_network_shapes": round(shape_gflops, 1), "offline_batch": BATCH}
        print(f"network {net['architecture']}: {flops / 1e6:.2f} MFLOP per frame; matrix multiply at its shapes "
              f"(batch {BATCH}): {shape_gflops:.1f} GFLOP/s")
        idx = match_markers(take, model.labels)
        frames = take.positions[:, idx] * take.scale_to_mm()
        truth_mm = truth.positions[:, idx] * truth.scale_to_mm()
        gaps = np.isnan(frames[:2000]).any(axis=2)
        for fused in (True, False):
            filler = OnlineFiller(model, fused=fused)
            lat, rec = latencies_ms(filler.step, frames[:2000])
            key = "online_fused" if fused else "online_plain"
            net[f"{key}_p50_ms"] = round(float(np.percentile(lat, 50)), 3)
            net[f"{key}_p99_ms"] = round(float(np.percentile(lat, 99)), 3)
            err = (rec[gaps] - truth_mm[:2000][gaps]) / 10.0
            net[f"{key}_rmse_cm"] = round(float(np.sqrt(np.mean(err**2))), 4)
        print(f"online, per frame: fused p50 {net['online_fused_p50_ms']:.2f} ms, p99 {net['online_fused_p99_ms']:.2f} ms"
              f"; nn.LSTM p50 {net['online_plain_p50_ms']:.2f} ms, p99 {net['online_plain_p99_ms']:.2f} ms "
              f"(budget at {take.rate:g} Hz: {1000 / take.rate:.1f} ms); RMSE over the gaps of these frames: fused "
              f"{net['online_fused_rmse_cm']:.4f} cm, nn.LSTM {net['online_plain_rmse_cm']:.4f} cm")
        net["training"] = _training_throughput(model, truth, gflops, measure)
        t = net["training"]
        print(f"training: {t['frames_per_s']:.0f} frames/s ({t['share_of_matmul_limit'] * 100:.0f} % of the matmul "
              f"limit at 3x the forward FLOPs), peak RSS {t['peak_rss_mb']:.0f} MB")
        if args.train_processes:
            # a complete take long enough that every process takes every step (a batch of
            # windows half a sequence apart per step and process)
            c = model.config
            n_train = 2 * max(args.train_processes) * args.train_steps * c.batch_size * c.stride + c.sequence_length
            long_truth, _ = bench_take(sample, max(n_train, 1000), seed=3)
            net["training_processes"] = _distributed_training(model, long_truth, args.train_processes,
                                                              args.train_steps)
            for t in net["training_processes"]:
                print(f"training under torchrun, {t['processes']} process{'es' if t['processes'] > 1 else ''} of one "
                      f"thread: {t['frames_per_s']:.0f} frames/s ({t['steps_per_process'][0]} steps of a batch in "
                      f"each, {t['seconds']:.1f} s)")
        if args.long_minutes > 0:
            n_long = int(args.long_minutes * 60 * take.rate)
            _, long_take = bench_take(sample, n_long, seed=1)
            m = measure(lambda: NetworkFill(model).fit_transform(long_take).n_filled, timeout_s=3600)
            from ..nn.inference import reconstruct

            centred = long_take.positions[:, match_markers(long_take, model.labels)] * long_take.scale_to_mm()
            centred = centred - np.nanmean(centred[:, :4], axis=1, keepdims=True)
            p = measure(lambda: reconstruct(model, centred).shape[0], timeout_s=3600)
            del long_take, centred  # a later step's forked process would count them in its peak memory
            fill_fps, pass_fps = n_long / m.seconds, n_long / p.seconds
            net["long_take"] = {
                "frames": n_long, "fill_frames_per_s": round(fill_fps, 1), "fill_peak_rss_mb": round(m.peak_rss_mb, 1),
                "fill_share_of_matmul_limit": round(fill_fps * flops / (gflops * 1e9), 3),
                "fill_share_of_network_shape_limit": round(fill_fps * flops / (shape_gflops * 1e9), 3),
                "network_pass_frames_per_s": round(pass_fps, 1),
                "network_pass_share_of_matmul_limit": round(pass_fps * flops / (gflops * 1e9), 3),
                "network_pass_share_of_network_shape_limit": round(pass_fps * flops / (shape_gflops * 1e9), 3)}
            lt = net["long_take"]
            print(f"long take ({args.long_minutes:g} min, {n_long} frames), lstm offline: fill {fill_fps:.0f} frames/s = "
                  f"{100 * lt['fill_share_of_matmul_limit']:.0f} % of the square-matmul rate, "
                  f"{100 * lt['fill_share_of_network_shape_limit']:.0f} % of the rate at the network's shapes, "
                  f"peak RSS {m.peak_rss_mb:.0f} MB; the network pass alone {pass_fps:.0f} frames/s = "
                  f"{100 * lt['network_pass_share_of_matmul_limit']:.0f} % of the square-matmul rate, "
                  f"{100 * lt['network_pass_share_of_network_shape_limit']:.0f} % of the rate at the network's shapes")
        out["networks"]["lstm"] = net
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def _mb(value: float) -> float | None:
    """MB to one decimal for the JSON file, None where not measured (JSON has no NaN)."""
    return None if np.isnan(value) else round(value, 1)


def _peaks(m) -> str:
    """A step's memory both ways (``evaluation.speed.Measured``)."""
    return (f"peak RSS {m.peak_rss_mb:.0f} MB (process + largest worker), held at once "
            f"{m.peak_tree_mb:.0f} MB (process + workers' own pages)")


def _distributed_training(model, truth, processes: list[int], steps: int) -> list[dict]:
    """The network's training throughput under torchrun, for each number of processes, on a
    complete take with its first 500 frames to validate on."""
    from ..evaluation.scaling import training_throughput
    from ..io import write_motion

    c = model.config
    model_args = ["--model", c.model, "--width", str(c.width), "--depth", str(c.depth),
                  "--sequence-length", str(c.sequence_length), "--batch-size", str(c.batch_size)]
    scratch = Path(tempfile.mkdtemp(prefix="mocapfill-bench-"))
    try:
        write_motion(truth, scratch / "train.c3d")
        write_motion(truth.frames(0, 500), scratch / "val.c3d")
        return [training_throughput(scratch / "train.c3d", scratch / "val.c3d", model_args, n, steps) for n in processes]
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _training_throughput(model, truth, gflops: float, measure) -> dict:
    from ..nn.config import NetworkConfig
    from ..nn.training import Trainer

    cfg = NetworkConfig.from_dict({**model.config.to_dict(), "epochs": 1, "max_batches_per_epoch": 8})

    def train() -> int:
        Trainer(cfg, [truth], [truth.frames(0, 500)], device="cpu", log=lambda s: None, progress=False).fit()
        return 8 * cfg.batch_size * cfg.sequence_length

    m = measure(train)
    from ..evaluation.speed import network_flops_per_frame

    fps = m.value / m.seconds
    return {"frames_per_s": round(fps, 1), "peak_rss_mb": round(m.peak_rss_mb, 1),
            "share_of_matmul_limit": round(3 * fps * network_flops_per_frame(model) / (gflops * 1e9), 3)}
