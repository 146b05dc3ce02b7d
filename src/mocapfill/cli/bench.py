"""``mocapfill bench``: fill throughput, online latency, training throughput and memory; each
network's share of the limit of its own matrix products, measured the way it runs them. The
measuring is ``evaluation.bench``'s and ``evaluation.bench_networks``'; this parses, calls, prints and writes."""

from __future__ import annotations

import json
from pathlib import Path

from .errors import UsageError
from .options import non_negative_float, non_negative_int, positive_int


def add_parser(sub) -> None:
    """Add ``bench`` to the subcommands ``sub`` (``argparse``'s ``add_subparsers()``).

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> add_parser(sub)
    >>> args = sub.choices["bench"].parse_args(["--frames", "600", "--long-minutes", "0"])
    >>> args.frames, args.long_minutes, args.methods, args.train_processes
    (600, 0.0, None, [1, 2])
    """
    p = sub.add_parser("bench", help="measure speed and memory of every fill method and network",
                       description="On a take of --frames frames (the shipped sample played back and forth, 41 "
                                   "markers, 20 %% missing), one thread: fill throughput of every method, online "
                                   "latency per frame (p50, p99) of the streaming API, training throughput, peak "
                                   "memory, the square matrix-multiply GFLOP/s of this machine, and each network's "
                                   "FLOPs per frame and share of the limit of its own products (timed at the shapes, "
                                   "thread and library it runs them with); also a --long-minutes take filled by the "
                                   "network.")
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
    p.add_argument("--small-take", metavar="TAKE", default=None,
                   help="the small job's take: its first 343 frames, one 0.5 s gap cut on 3 markers, filled end to end "
                        "by `mocapfill fill` (default: the shipped sample; e.g. ../shared/data/c3d/cmu41/02_01.c3d)")
    p.set_defaults(run=run)


def run(args) -> int:
    """Parse, call ``evaluation.bench`` and ``evaluation.bench_networks`` step by step, print each
    record as it comes, write them.

    Examples
    --------
    >>> import contextlib, io
    >>> from mocapfill.cli.main import main
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):  # refused before anything is timed
    ...     code = main(["bench", "--frames", "60", "--methods", "nosuch"])
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill bench: error: --methods: unknown 'nosuch'; choose from auto, linear, ...
    """
    from ..evaluation import bench as B
    from ..evaluation import bench_networks as N

    settings = B.BenchSettings(
        frames=args.frames, long_minutes=args.long_minutes, auto_minutes=args.auto_minutes, model=args.model,
        methods=tuple(args.methods) if args.methods is not None else None, jobs=args.jobs, takes=tuple(args.takes),
        batch_takes=args.batch_takes, batch_frames=args.batch_frames, train_processes=tuple(args.train_processes),
        train_steps=args.train_steps, small_take=args.small_take)
    try:
        b = B.Bench.prepare(settings)
    except ValueError as exc:
        raise UsageError(f"--methods: {exc}") from None
    take, model = b.take, b.model
    out = B.header(b)
    print(f"matrix multiply (1024 x 1024), 1 thread: {out['matmul_gflops']:.1f} GFLOP/s; take: {take.n_frames} "
          f"frames, {take.n_points} markers, 20 % missing")
    print(f"  {'method':<26}{'frames/s':>12}{'seconds':>10}{'peak RSS':>12}")
    for name in b.rows:
        row = out["fill"][name] = B.fill_row(b, name)
        print(f"  {name:<26}{row['frames_per_s']:>12.0f}{row['seconds']:>10.2f}{row['peak_rss_mb']:>9.0f} MB"
              + (f"   {_share(row)} ({row['shape']})" if "share_of_matmul_limit" in row else ""))
    # the default fill as users run it, before the network's hour-long take: each step runs in a
    # child forked from this process, whose pages count in the child's peak memory
    if "auto" in b.rows:  # as a user runs it: on every core unless told
        out["auto_all_cores"], m = B.auto_all_cores(b)
        print(f"default fill, {take.n_frames}-frame take, {b.jobs} jobs: {out['auto_all_cores']['frames_per_s']:.0f} "
              f"frames/s, {m.seconds:.2f} s, {_peaks(m)}")
    if args.auto_minutes > 0:
        out["auto_long_take"], m = B.auto_long_take(b)
        print(f"default fill, {args.auto_minutes:g} min take ({out['auto_long_take']['frames']} frames, 20 % missing), "
              f"{b.jobs} jobs: {m.seconds:.0f} s, {_peaks(m)}")
    if args.takes:
        out["real_takes"] = []
        for path in args.takes:
            row, m = B.real_take(b, path)
            out["real_takes"].append(row)
            print(f"default fill ({b.jobs} jobs), {row['take']} ({row['frames']} frames, {row['markers']} markers, "
                  f"{row['rate']:g} Hz, {100 * row['missing']:.0f} % missing): {m.seconds:.1f} s, {_peaks(m)}")
    if "auto" in b.rows:  # the small job: a short take with one short gap, by the command line
        sj = out["small_job"] = B.small_job(b)
        print(f"small job ({sj['take']}, {sj['frames']} frames, one {B.SMALL_GAP_S:g} s gap on {B.SMALL_GAP_MARKERS} "
              f"markers), `mocapfill fill` end to end: default {sj['seconds']['auto']:.2f} s, --method linear "
              f"{sj['seconds']['linear']:.2f} s")
    if args.batch_takes > 0:  # whole batches, as `mocapfill fill DIR -o OUT --jobs N` runs them
        made, real = B.batches(b)
        out["batch"] = made
        for r in made:
            print(f"batch of {r['takes']} takes ({args.batch_frames} frames, 20 % missing), --jobs {r['jobs']}: "
                  f"{r['takes_per_minute']:.1f} takes/min ({r['seconds']:.1f} s, {r['failed']} failed)")
        if real is not None:
            out["batch_real_takes"] = real
            for r in real:
                print(f"batch of the {r['takes']} real takes, --jobs {r['jobs']}: {r['takes_per_minute']:.1f} "
                      f"takes/min ({r['seconds']:.1f} s, {r['failed']} failed)")
    for key, (what, c) in N.streams(b).items():
        out[key] = c
        print(f"{what}, per frame: p50 {c['p50_ms']:.2f} ms, p99 {c['p99_ms']:.2f} ms; RMSE over "
              f"the gaps of these frames it filled ({100 * c['filled']:.0f} %): {c['rmse_cm']:.4f} cm")
    if model is not None:
        net = N.network_record(b)
        print(f"network {net['architecture']}: {net['flops_per_frame'] / 1e6:.2f} MFLOP per frame")
        print(f"online, per frame: fused p50 {net['online_fused_p50_ms']:.2f} ms, p99 {net['online_fused_p99_ms']:.2f} ms"
              f"; batched forward p50 {net['online_plain_p50_ms']:.2f} ms, p99 {net['online_plain_p99_ms']:.2f} ms "
              f"(budget at {take.rate:g} Hz: {1000 / take.rate:.1f} ms); RMSE over the gaps of these frames: fused "
              f"{net['online_fused_rmse_cm']:.4f} cm, batched forward {net['online_plain_rmse_cm']:.4f} cm")
        t = net["training"] = N.training_in_process(b)
        print(f"training: {t['frames_per_s']:.0f} frames/s"
              + (f" ({_share(t)}; {t['shape']})" if "share_of_matmul_limit" in t else "")
              + f", peak RSS {t['peak_rss_mb']:.0f} MB")
        if args.train_processes:
            net["training_processes"] = N.training_processes(b)
            for t in net["training_processes"]:
                print(f"training under torchrun, {t['processes']} process{'es' if t['processes'] > 1 else ''} of one "
                      f"thread: {t['frames_per_s']:.0f} frames/s ({t['steps_per_process'][0]} steps of a batch in "
                      f"each, {t['seconds']:.1f} s)")
        if args.long_minutes > 0:
            lt = net["long_take"] = N.long_take(b)
            print(f"long take ({args.long_minutes:g} min, {lt['frames']} frames), lstm offline: fill "
                  f"{lt['fill_frames_per_s']:.0f} frames/s" + (f" ({_share(lt, 'fill_')})" if "shape" in lt else "")
                  + f", peak RSS {lt['fill_peak_rss_mb']:.0f} MB; the network pass alone "
                  f"{lt['network_pass_frames_per_s']:.0f} frames/s"
                  + (f" ({_share(lt, 'network_pass_')}; {lt['shape']})" if "shape" in lt else ""))
        out["networks"]["lstm"] = net
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def _share(row: dict, prefix: str = "") -> str:
    """A network's share of the limit of its own products (``evaluation.limits.Limit``)."""
    beaten = " (the products' timings beaten: the limit is this rate)" if row[f"{prefix}limit_beaten"] else ""
    return (f"{100 * row[f'{prefix}share_of_matmul_limit']:.0f} % of the limit at its shapes, "
            f"{row[f'{prefix}limit_gflops']:.1f} GFLOP/s{beaten}")


def _peaks(m) -> str:
    """A step's memory both ways (``evaluation.speed.Measured``)."""
    return (f"peak RSS {m.peak_rss_mb:.0f} MB (process + largest worker), held at once "
            f"{m.peak_tree_mb:.0f} MB (process + workers' own pages)")
