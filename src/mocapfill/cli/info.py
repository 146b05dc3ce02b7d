"""``mocapfill info FILE``: what a take holds and where its gaps are."""

from __future__ import annotations

import json
from pathlib import Path

from ..gaps import gap_report
from ..io import read_motion


def add_parser(sub) -> None:
    """Add ``info`` to the subcommands ``sub`` (``argparse``'s ``add_subparsers()``).

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> add_parser(sub)
    >>> args = sub.choices["info"].parse_args(["walk.c3d", "--json"])
    >>> args.file, args.json, args.plot, args.run is run
    ('walk.c3d', True, None, True)
    """
    p = sub.add_parser("info", help="frames, rate, units, points and gaps of a motion file",
                       description="Report frames, rate, duration, units and, per point, missing "
                                   "samples, gaps and the longest gap.")
    p.add_argument("file", help="C3D, TRC, CSV, BVH or AMC file")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--skeleton", metavar="ASF", help="ASF skeleton for an AMC file (default: found beside it)")
    p.add_argument("--units", choices=["mm", "cm", "m", "in"], help="length unit of a BVH file (default cm)")
    p.add_argument("--plot", metavar="IMAGE", help="also draw the gap timeline (a row per marker) to IMAGE "
                                                   "(.png, .pdf or .svg)")
    p.add_argument("--force", action="store_true", help="overwrite IMAGE if it exists")
    p.set_defaults(run=run)


def run(args) -> int:
    """``mocapfill info FILE``: print the take's frames, rate and units and each point's gaps (or
    their JSON), and draw the gap timeline with ``--plot``; 0.

    Examples
    --------
    >>> import contextlib, io, tempfile
    >>> from mocapfill import sample_path, write_motion
    >>> from mocapfill.cli.main import main
    >>> root = Path(tempfile.mkdtemp())
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> write_motion(gappy, root / "walk.c3d")
    []
    >>> out = io.StringIO()
    >>> with contextlib.redirect_stdout(out):  # a line for each of the 41 markers
    ...     code = main(["info", str(root / "walk.c3d")])
    >>> code
    0
    >>> print(out.getvalue().splitlines()[1])
      frames 60, 120 Hz, 0.50 s, units mm, 41 points
    >>> print(out.getvalue().splitlines()[-1])
      missing 0.61 % of samples
    """
    if args.plot:
        from ..io.atomic import check_output_path
        from ..report.timeline import SUFFIXES

        check_output_path(Path(args.plot), (Path(args.file),), args.force, SUFFIXES)  # before the work
    motion = read_motion(args.file, skeleton=args.skeleton, units=args.units)
    report = gap_report(motion)
    if args.plot:
        from ..report.timeline import plot_gaps

        plot_gaps(motion, args.plot, force=args.force, title=Path(args.file).name)
    if args.json:
        d = report.to_dict()
        d["file"] = args.file
        d["notes"] = [motion.info["note"]] if "note" in motion.info else []
        print(json.dumps(d, indent=2))
        return 0
    print(f"{args.file}")
    print(f"  frames {report.frames}, {report.rate:g} Hz, {report.duration_seconds:.2f} s, units {report.units}, "
          f"{report.points} points")
    if "note" in motion.info:
        print(f"  note: {motion.info['note']}")
    width = max([len(p.label) for p in report.per_point] + [5])
    print(f"  {'point':<{width}}  {'kind':<10} {'missing':>8} {'gaps':>5} {'longest':>8} {'(s)':>7}")
    for p in report.per_point:
        print(f"  {p.label:<{width}}  {p.kind:<10} {p.missing_samples:>8} {p.gaps:>5} {p.longest_gap_frames:>8} "
              f"{p.longest_gap_seconds:>7.3f}")
    print(f"  {'total':<{width}}  {'':<10} {report.missing_samples:>8} {report.gaps:>5} "
          f"{report.longest_gap_frames:>8} {report.longest_gap_seconds:>7.3f}")
    print(f"  missing {100 * report.missing_fraction:.2f} % of samples"
          + (f"; never observed: {', '.join(report.never_observed)}" if report.never_observed else ""))
    return 0
