"""``mocapfill fill IN -o OUT``: fill the gaps of a take and write it."""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from ..fill import METHODS, FillResult, get_method
from ..gaps import runs
from ..errors import TakeError
from ..fill.base import EDGES, check_max_gap
from ..fill.parallel import progress_bars
from ..io import WRITE_SUFFIXES, MotionFileError, read_motion, write_motion
from ..io.atomic import check_output_path
from .errors import UsageError

NETWORKS = ("lstm", "window")


def add_parser(sub) -> None:
    from ..fill.auto import AutoFill
    from ..fill.network import NetworkFill

    methods = f"  {'auto':<8} {AutoFill.summary} (default)\n"
    methods += "\n".join(f"  {name:<8} {cls.summary}" for name, cls in METHODS.items())
    methods += "".join(f"\n  {name:<8} {NetworkFill.summary}" for name in NETWORKS)
    p = sub.add_parser(
        "fill", help="fill the gaps of a take and write the result",
        description="Fill missing samples and write the format OUTPUT's suffix names (.c3d, .trc, .csv). "
                    "Observed samples and everything else in a C3D input are kept as they were.",
        epilog="methods:\n" + methods,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", help="C3D, TRC, CSV, BVH or AMC file")
    p.add_argument("-o", "--output", required=True, help="output file (.c3d, .trc or .csv)")
    p.add_argument("--method", default="auto", choices=["auto"] + list(METHODS) + list(NETWORKS),
                   help="fill method (default auto: the best blend for each gap)")
    p.add_argument("--model", metavar="MODEL",
                   help="trained model file, for --method lstm or window (auto: instead of the shipped one)")
    p.add_argument("--no-network", action="store_true", help="auto: use the classical fills only")
    p.add_argument("--blend", metavar="FILE",
                   help="auto: a blend fitted on your own takes (mocapfill fit-blend) instead of the shipped one")
    p.add_argument("--online", action="store_true",
                   help="use no future frame (frame by frame): the causal fill by default, or a network's online mode")
    p.add_argument("--max-gap", type=seconds_limit, metavar="SECONDS",
                   help="leave gaps longer than this unfilled (seconds: 0.5, 0.5s or 500ms; none for no limit)")
    p.add_argument("--edges", choices=EDGES, default="leave",
                   help="gaps at the take's start or end, with one observed side: leave them (default, as Vicon "
                        "and QTM do), hold the nearest observed sample, or fill them with the method where it can "
                        "(from other markers; linear and spline cannot)")
    p.add_argument("--jobs", type=int, metavar="N",
                   help="auto: processes for its members' fills (default: every core; 1: none)")
    p.add_argument("--force", action="store_true", help="overwrite OUTPUT if it exists")
    p.add_argument("--skeleton", metavar="ASF", help="ASF skeleton for an AMC input")
    p.add_argument("--units", choices=["mm", "cm", "m", "in"], help="length unit of a BVH input (default cm)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(run=run)


def seconds_limit(text: str) -> float | None:
    """--max-gap: seconds (``0.5``, ``0.5s``, ``500ms``), or no limit (``none``, ``off``, ``inf``)."""
    t = text.strip().lower()
    if t in ("none", "off", "unlimited"):
        return None
    number, factor = (t[:-2], 1e-3) if t.endswith("ms") else (t[:-1], 1.0) if t.endswith("s") else (t, 1.0)
    try:
        return check_max_gap(float(number) * factor)  # the one rule every method applies: inf means no limit
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number of seconds (or none for no limit)") \
            from None


def run(args) -> int:
    if args.jobs is not None and args.jobs < 1:
        raise UsageError("--jobs must be 1 or more")
    check_output_path(Path(args.output), (Path(args.input),), args.force, WRITE_SUFFIXES)  # fail before the work
    motion = read_motion(args.input, skeleton=args.skeleton, units=args.units)
    method = build_method(args)
    try:
        with progress_bars(False if args.quiet else None):
            result = method.fit_transform(motion)
    except TakeError as exc:  # a take the method cannot work on (markers, rate)
        raise UsageError(f"{args.input}: {exc}") from None
    notes = write_motion(result.motion, args.output, force=args.force, inputs=(args.input,))
    if "note" in motion.info:
        notes.insert(0, f"input: {motion.info['note']}")
    if not args.quiet:
        print(summarise(result, args.input, args.output))
        for line in result.notes:
            print(f"  {line}")
        for note in notes:
            print(f"  note: {note}")
    return 0


def build_method(args):

    if args.method in NETWORKS:
        from ..fill.network import NetworkFill

        if not args.model:
            raise UsageError(f"--method {args.method} needs --model MODEL (train one with mocapfill train)")
        method = NetworkFill(args.model, max_gap=args.max_gap, edges=args.edges, online=args.online)
        if method.model.config.model != args.method:
            raise UsageError(f"{args.model} is a {method.model.config.model} model, not {args.method}")
        return method
    if args.method == "auto":
        if args.online:  # the causal default: frame by frame from the past only
            if args.model or args.no_network or args.blend:
                raise UsageError("--online fills with the causal fill: --model, --no-network and --blend do not apply")
            return get_method("causal", max_gap=args.max_gap, edges=args.edges)
        from ..fill.auto import AutoFill
        from ..fill.blend import BlendModel

        if args.model and args.no_network:
            raise UsageError("--model and --no-network exclude each other")
        try:
            blend = BlendModel.load(args.blend) if args.blend else None
        except ValueError as exc:
            raise MotionFileError(args.blend, str(exc).removeprefix(f"{args.blend}: ")) from None
        network = None if args.no_network else (args.model or "shipped")
        return AutoFill(max_gap=args.max_gap, edges=args.edges, jobs=args.jobs, network=network, blend=blend)
    if args.model or args.online or args.no_network or args.blend:
        raise UsageError("--model, --online, --no-network and --blend apply to --method auto (--model, --online: "
                         "also lstm or window)")
    return get_method(args.method, max_gap=args.max_gap, edges=args.edges)


def summarise(result: FillResult, source: str, output: str) -> str:
    m = result.motion
    n_gaps_filled = 0
    points = set()
    for p in range(m.n_points):
        r = runs(result.filled[:, p])
        n_gaps_filled += len(r)
        if r:
            points.add(p)
    lines = [f"{source} -> {output}: {result.method} filled {result.n_filled} samples in {n_gaps_filled} gaps "
             f"of {len(points)} points"]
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
