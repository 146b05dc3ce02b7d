"""``mocapfill fill IN -o OUT``: fill the gaps of a take and write it; ``mocapfill fill IN... -o DIR``:
a batch of takes (``tasks.batch``)."""

from __future__ import annotations

import argparse
import os
import sys
from collections import Counter
from dataclasses import asdict
from pathlib import Path

from ..errors import TakeError
from ..fills import FillResult
from ..fills.params import EDGES, check_max_gap
from ..fills.parallel import progress_bars
from ..interrupt import Terminated
from ..io import WRITE_SUFFIXES, find_takes
from ..io.atomic import all_or_none, check_output_path, write_text
from ..io.errors import printable
from ..io.inputs import check_input_file
from ..methods import FILL_METHODS, describe
from ..report.sigma_csv import sigma_csv_text
from ..report import render, report_input
from ..tasks.batch import FORMATS, plan, run_batch
from ..tasks.cluster import parse_scheduler
from ..tasks.fill_file import fill_take, write_filled
from ..tasks.settings import FillSettings, SettingsError
from ..tasks.summary import check_output_folder, earlier_records, write_summary
from .errors import UsageError


def add_parser(sub) -> None:
    """Add ``fill`` to the subcommands ``sub`` (``argparse``'s ``add_subparsers()``).

    Examples
    --------
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> add_parser(sub)
    >>> args = sub.choices["fill"].parse_args(["walk.c3d", "-o", "filled.c3d", "--max-gap", "500ms"])
    >>> args.inputs, args.method, args.max_gap, args.edges, args.run is run
    (['walk.c3d'], 'auto', 0.5, 'leave', True)
    """
    methods = describe()
    p = sub.add_parser(
        "fill", help="fill the gaps of a take, or of whole folders of takes, and write the results",
        description="Fill missing samples and write the format OUTPUT's suffix names (.c3d, .trc, .csv). "
                    "Observed samples and everything else in a C3D input are kept as they were. "
                    "Given several inputs or a folder, OUTPUT is a folder: the tree under each input folder is "
                    "kept there, outputs that exist are skipped (a stopped batch resumes; --force redoes them), "
                    "a file that fails is recorded and the others go on, and mocapfill-summary.csv and .json "
                    "are written beside the outputs; the exit code is 3 if any file failed.",
        epilog="methods:\n" + methods,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="C3D, TRC, CSV, BVH or AMC file, or a folder of them")
    p.add_argument("-o", "--output", required=True,
                   help="output file (.c3d, .trc or .csv), or folder for several inputs or a folder")
    p.add_argument("--method", default="auto", choices=FILL_METHODS,
                   help="fill method (default auto: the best blend for each gap)")
    p.add_argument("--model", metavar="MODEL",
                   help="trained model file, for --method lstm (default: the shipped LSTM) or window (needed: none ships; "
                        "auto: instead of the shipped network; "
                        "bidir: instead of the shipped gap network)")
    p.add_argument("--no-network", action="store_true",
                   help="auto: use the classical fills only; with --online: the causal fill and the causal PCA")
    p.add_argument("--blend", metavar="FILE",
                   help="auto: a blend fitted on your own takes (mocapfill fit-blend) instead of the shipped one")
    p.add_argument("--corpus", action="append", default=[], metavar="PATH",
                   help="auto, similar: other takes of the same marker set (files or folders; repeatable), whose "
                        "poses the self-similarity fill searches beside the take's own, for long gaps in takes that "
                        "do not repeat their motion")
    p.add_argument("--online", action="store_true",
                   help="use no future frame (frame by frame): the online default (the causal fill, a causal PCA "
                        "and the online network, blended by weights fitted to their errors), or a network's online mode")
    p.add_argument("--max-gap", type=seconds_limit, metavar="SECONDS",
                   help="leave gaps longer than this unfilled (seconds: 0.5, 0.5s or 500ms; none for no limit)")
    p.add_argument("--edges", choices=EDGES, default="leave",
                   help="gaps at the take's start or end, with one observed side: leave them (default, as Vicon "
                        "and QTM do), hold the nearest observed sample, or fill them with the method where it can "
                        "(from other markers; linear and spline cannot)")
    p.add_argument("--jobs", type=int, metavar="N",
                   help="one take: processes for auto's members' fills; a batch: takes filled at once, each in "
                        "its own process with its share of the cores (default: every core; 1: one at a time)")
    p.add_argument("--format", choices=FORMATS, help="a batch's output format (default: each input's own)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a batch on a Dask cluster: its scheduler's address (tcp://HOST:PORT); the workers need "
                        "mocapfill and the files at the same paths (checked before any task runs). A scheduler "
                        "that does not answer, or has no worker, fails after Dask's connect timeout "
                        "(distributed.comm.timeouts.connect, 30 s by default)")
    p.add_argument("--report", metavar="HTML", help="also write the fill's report (mocapfill report): a 3D player "
                                                    "and the gap timeline in one self-contained HTML file")
    p.add_argument("--uncertainty", metavar="CSV", help="also write σ, the scale of each filled sample's 3D error "
                                                        "(frame, marker, sigma_mm, method; the default fill)")
    p.add_argument("--decisions", metavar="JSON",
                   help="auto, one take: the choices per gap that the report's page exported (keep the blend, take "
                        "one member's estimate, or leave the gap unfilled), honoured; refused if made for another "
                        "take or by another mocapfill version")
    p.add_argument("--force", action="store_true", help="overwrite OUTPUT (a batch: its outputs) if it exists")
    p.add_argument("--skeleton", metavar="ASF", help="ASF skeleton for an AMC input")
    p.add_argument("--units", choices=["mm", "cm", "m", "in"], help="length unit of a BVH input (default cm)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(run=run)


def seconds_limit(text: str) -> float | None:
    """--max-gap: seconds (``0.5``, ``0.5s``, ``500ms``), or no limit (``none``, ``off``, ``inf``).

    Examples
    --------
    >>> seconds_limit("0.5"), seconds_limit("0.5s"), seconds_limit("500ms"), seconds_limit("none")
    (0.5, 0.5, 0.5, None)
    >>> seconds_limit("-1")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: '-1' is not a positive number of seconds (or none for no limit)
    """
    t = text.strip().lower()
    if t in ("none", "off", "unlimited"):
        return None
    number, factor = (t[:-2], 1e-3) if t.endswith("ms") else (t[:-1], 1.0) if t.endswith("s") else (t, 1.0)
    try:
        return check_max_gap(float(number) * factor)  # the one rule every method applies: inf means no limit
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number of seconds (or none for no limit)") \
            from None


def settings_of(args, batch: bool = False) -> FillSettings:
    """The fill settings the options name (UsageError if they do not go together).

    Examples
    --------
    >>> from mocapfill.cli.main import build_parser
    >>> args = build_parser().parse_args(["fill", "walk.c3d", "-o", "filled.c3d", "--method", "linear", "--max-gap", "1s"])
    >>> settings = settings_of(args)
    >>> settings.method, settings.max_gap, settings.edges
    ('linear', 1.0, 'leave')
    >>> settings_of(build_parser().parse_args(["fill", "walk.c3d", "-o", "filled.c3d", "--method", "linear", "--online"]))
    Traceback (most recent call last):
    ...
    mocapfill.cli.errors.UsageError: --model, --online, --no-network and --blend apply to --method auto ...
    """
    if args.jobs is not None and args.jobs < 1:
        raise UsageError("--jobs must be 1 or more")
    settings = FillSettings(method=args.method, model=args.model, network=not args.no_network, blend=args.blend,
                            online=args.online, max_gap=args.max_gap, edges=args.edges,
                            jobs=None if batch else args.jobs, skeleton=args.skeleton, units=args.units,
                            corpus=tuple(args.corpus), decisions=None if batch else args.decisions)
    try:
        settings.check()
    except SettingsError as exc:
        raise UsageError(str(exc)) from None
    return settings


def named_inputs(args) -> tuple[Path, ...]:
    """The files the options name for reading (a blend, a model, a skeleton, the corpus's
    takes): no output may be one of them, ``--force`` or not.

    Examples
    --------
    >>> from mocapfill.cli.main import build_parser
    >>> args = build_parser().parse_args(["fill", "walk.amc", "-o", "walk.c3d", "--blend", "lab.json", "--skeleton", "walk.asf"])
    >>> [str(p) for p in named_inputs(args)]
    ['lab.json', 'walk.asf']
    """
    named = [Path(p) for p in (args.blend, args.model, args.skeleton, args.decisions) if p]
    for corpus in args.corpus:
        if Path(corpus).exists():
            named += find_takes(corpus)
    return tuple(named)


def check_kind_options(args, inputs: list[Path]) -> None:
    """--skeleton applies to AMC inputs and --units to BVH ones: given without such an input, or
    naming a skeleton that is not there, they are a usage error rather than ignored.

    Examples
    --------
    >>> from mocapfill.cli.main import build_parser
    >>> args = build_parser().parse_args(["fill", "walk.c3d", "-o", "filled.c3d", "--units", "cm"])
    >>> check_kind_options(args, [Path("walk.bvh")])  # a BVH input: --units applies
    >>> check_kind_options(args, [Path("walk.c3d")])
    Traceback (most recent call last):
    ...
    mocapfill.cli.errors.UsageError: --units is the length unit of BVH inputs, and no input is a BVH file
    """
    suffixes = {p.suffix.lower() for p in inputs}
    if args.skeleton is not None:
        if ".amc" not in suffixes:
            raise UsageError("--skeleton names the ASF skeleton of AMC inputs, and no input is an AMC file")
        check_input_file(Path(args.skeleton), "skeleton (ASF) file")
    if args.units is not None and ".bvh" not in suffixes:
        raise UsageError("--units is the length unit of BVH inputs, and no input is a BVH file")


def is_batch(args) -> bool:
    """Several inputs, a folder, or an output folder (one that exists, or a name ending in /).

    Examples
    --------
    >>> from mocapfill.cli.main import build_parser
    >>> parse = build_parser().parse_args
    >>> is_batch(parse(["fill", "walk.c3d", "-o", "filled.c3d"]))
    False
    >>> is_batch(parse(["fill", "walk.c3d", "-o", "filled/"])), is_batch(parse(["fill", "a.c3d", "b.c3d", "-o", "out"]))
    (True, True)
    """
    return len(args.inputs) > 1 or any(os.path.isdir(i) for i in args.inputs) or os.path.isdir(args.output) \
        or args.output.endswith(("/", os.sep))


def run(args) -> int:
    """``mocapfill fill IN -o OUT``: fill one take and write it (and its report, its σ), or a batch
    (:func:`run_batch_command`); the exit code.

    Examples
    --------
    >>> import contextlib, io, tempfile
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> from mocapfill.cli.main import main
    >>> root = Path(tempfile.mkdtemp())
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> write_motion(gappy, root / "walk.c3d")
    []
    >>> main(["fill", str(root / "walk.c3d"), "-o", str(root / "filled.c3d"), "--method", "linear", "--max-gap", "0.1"])
    /.../walk.c3d -> /.../filled.c3d: linear filled 0 samples in 0 gaps of 0 points
      left 1 gaps unfilled: 1 longer than --max-gap
        Male:LKNE: frames 21-35 (15 frames, 0.12 s): longer than --max-gap
    0
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     code = main(["fill", str(root / "walk.c3d"), "-o", str(root / "out.c3d"), "--method", "linear", "--format", "csv"])
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill fill: error: --format and --scheduler apply to a batch (several inputs, a folder, or an output folder)
    """
    if is_batch(args):
        return run_batch_command(args)
    if args.format is not None or args.scheduler is not None:
        raise UsageError("--format and --scheduler apply to a batch (several inputs, a folder, or an output folder)")
    source = args.inputs[0]
    check_kind_options(args, [Path(source)])
    settings = settings_of(args)
    if args.uncertainty and (settings.method != "auto" or settings.online):
        raise UsageError("--uncertainty comes from the default fill's error model: use it with --method auto "
                         "(not --online)")
    # every output checked before the work, and no two of them one file
    outputs = [Path(p) for p in (args.output, args.report, args.uncertainty) if p]
    if len({os.path.realpath(p) for p in outputs}) < len(outputs):
        raise UsageError("-o, --report and --uncertainty must name different files")
    inputs = (Path(source),) + named_inputs(args)
    check_output_path(Path(args.output), inputs, args.force, WRITE_SUFFIXES)
    if args.report:
        check_output_path(Path(args.report), inputs, args.force, (".html", ".htm"))
    if args.uncertainty:
        check_output_path(Path(args.uncertainty), inputs, args.force, (".csv",))
    # every output is made before any is written, and then they are written all or none: a
    # report that cannot be made (a take with no markers) must not leave the filled take behind
    try:
        with progress_bars(False if args.quiet else None):
            motion, result = fill_take(source, settings, output=args.output)
        sigma_text, rows = sigma_csv_text(motion, result) if args.uncertainty else (None, 0)
        page = render(report_input(motion, result, Path(source).name)) if args.report else None
    except SettingsError as exc:
        raise UsageError(str(exc)) from None
    except TakeError as exc:  # a take the method (or the report) cannot work on (markers, rate)
        raise UsageError(f"{printable(source)}: {exc}") from None
    with all_or_none() as placed:
        notes = write_filled(motion, result, source, args.output, args.force)
        placed.append(Path(args.output))
        if sigma_text is not None:
            write_text(args.uncertainty, sigma_text, overwrite=args.force)
            placed.append(Path(args.uncertainty))
            notes.append(f"σ of {rows} filled samples in {printable(args.uncertainty)}")
        if page is not None:
            write_text(args.report, page, overwrite=args.force)
            placed.append(Path(args.report))
            notes.append(f"report in {printable(args.report)}")
    if not args.quiet:
        print(summarise(result, source, args.output))
        for line in result.notes:  # the settings' own notes among them (fill_motion)
            print(f"  {line}")
        for note in notes:
            print(f"  note: {note}")
    return 0


def run_batch_command(args) -> int:
    """A batch: fill every take the inputs name into the output folder, each in its own process,
    and write the summary beside the outputs; 3 if any take failed.

    Examples
    --------
    >>> import contextlib, io, tempfile
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> from mocapfill.cli.main import main
    >>> root = Path(tempfile.mkdtemp())
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> (root / "takes").mkdir()
    >>> write_motion(gappy, root / "takes" / "walk.c3d")
    []
    >>> with contextlib.redirect_stderr(io.StringIO()):  # the progress bar
    ...     code = main(["fill", str(root / "takes"), "-o", str(root / "out"), "--method", "linear", "--jobs", "1"])
    1 takes -> /.../out: 1 filled, 0 skipped (output existed), 0 failed; summary /.../out/mocapfill-summary.csv
    >>> code, sorted(p.name for p in (root / "out").iterdir())
    (0, ['mocapfill-summary.csv', 'mocapfill-summary.json', 'walk.c3d'])
    """
    from tqdm import tqdm

    if args.report or args.uncertainty:
        raise UsageError("--report and --uncertainty apply to one take (mocapfill report makes a batch's reports)")
    if args.decisions:
        raise UsageError("--decisions applies to one take: the take its file was made for")
    outdir = Path(args.output)
    if outdir.exists() and not outdir.is_dir():
        raise UsageError(f"{outdir}: a batch writes into a folder, and this is a file")
    settings = settings_of(args, batch=True)
    try:
        if args.scheduler is not None:
            parse_scheduler(args.scheduler)
        jobs = plan(args.inputs, outdir, args.format)
    except SettingsError as exc:
        raise UsageError(str(exc)) from None
    if not jobs:
        raise UsageError(f"no motion files in {', '.join(map(printable, args.inputs))}")
    check_kind_options(args, [j.source for j in jobs])
    named = {os.path.realpath(p) for p in named_inputs(args)}
    clash = next((j for j in jobs if os.path.realpath(j.output) in named), None)
    if clash is not None:
        raise UsageError(f"{printable(str(clash.output))} is a file an option names for reading (--blend, --model, "
                         "--skeleton, --corpus) and would be overwritten; choose another -o")
    check_output_folder(outdir)  # a folder the batch could not write in, or its summary not: before any work
    earlier_records(outdir)  # an earlier summary that this version cannot resume from: refused before any work
    bar = tqdm(total=len(jobs), desc="takes", unit="take", disable=True if args.quiet else None)
    failed: list[str] = []

    seen: dict[str, object] = {}  # input file: its record, as they come

    def done(record) -> None:
        seen[record.file] = record
        bar.update()
        if record.status == "failed":
            failed.append(record.file)
            bar.write(f"mocapfill fill: failed: {record.error}", file=sys.stderr)

    extra = {"settings": asdict(settings), "jobs": args.jobs, "scheduler": args.scheduler}
    try:
        settings.build()  # a model or blend file that cannot serve: refused before anything is written
        records = run_batch(jobs, settings, args.jobs, args.force, args.scheduler, done, outdir)
    except SettingsError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:  # the cluster could not be reached
        raise UsageError(str(exc)) from None
    except (KeyboardInterrupt, Terminated):  # interrupted: what was done so far, so that a rerun keeps its figures
        write_summary(list(seen.values()), outdir, {**extra, "interrupted": True, "not_done": len(jobs) - len(seen)})
        raise
    finally:
        bar.close()
    csv_path, _ = write_summary(records, outdir, extra)
    if not args.quiet:
        counts = Counter(r.status for r in records)
        print(f"{len(records)} takes -> {printable(str(outdir))}: {counts['filled']} filled, {counts['skipped']} "
              f"skipped (output existed), {counts['failed']} failed; summary {printable(str(csv_path))}")
    return 3 if failed else 0


def summarise(result: FillResult, source: str, output: str) -> str:
    """What a fill did, for the terminal: its first line the counts, then the points it could not
    fill and the gaps it left, each with why (the first 10).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.tasks.fill_file import FillSettings
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = np.nan  # 15 frames: longer than the limit
    >>> pos[10:14, 7] = np.nan
    >>> result = FillSettings(method="linear", max_gap=0.1).build().fit_transform(take.with_positions(pos))
    >>> print(summarise(result, "walk.c3d", "filled.c3d"))
    walk.c3d -> filled.c3d: linear filled 4 samples in 1 gaps of 1 points
      left 1 gaps unfilled: 1 longer than --max-gap
        Male:LKNE: frames 21-35 (15 frames, 0.12 s): longer than --max-gap
    """
    m = result.motion
    lines = [f"{printable(str(source))} -> {printable(str(output))}: {result.method} filled {result.n_filled} samples in {result.n_gaps_filled} gaps "
             f"of {int(result.filled.any(axis=0).sum())} points"]
    skipped = [p for p in range(m.n_points) if not m.fillable[p] and result.motion.missing[:, p].any()]
    if skipped:
        kinds = Counter(m.kinds[p] for p in skipped)
        lines.append(f"  not filled: {len(skipped)} points with gaps that are not markers ("
                     + ", ".join(f"{n} {k}" for k, n in kinds.items()) + ")")
    if result.left:
        by_reason = Counter(lg.reason for lg in result.left)
        lines.append(f"  left {len(result.left)} gaps unfilled: "
                     + "; ".join(f"{n} {reason}" for reason, n in by_reason.items()))
        for lg in result.left[:10]:
            g = lg.gap
            lines.append(f"    {m.labels[g.point]}: frames {m.first_frame + g.start}-{m.first_frame + g.stop - 1} "
                         f"({g.length} frames, {g.length / m.rate:.2f} s): {lg.reason}")
        if len(result.left) > 10:
            lines.append(f"    ... and {len(result.left) - 10} more")
    return "\n".join(lines)
