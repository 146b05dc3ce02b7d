"""``mocapfill report ORIGINAL FILLED -o report.html``: look at a fill in a browser."""

from __future__ import annotations

from pathlib import Path

from ..errors import TakeError
from ..io.errors import printable
from .errors import UsageError


def add_parser(sub) -> None:
    """Add ``report`` to the subcommands ``sub`` (``argparse``'s ``add_subparsers()``).

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> add_parser(sub)
    >>> args = sub.choices["report"].parse_args(["walk.c3d", "filled.c3d", "-o", "report.html"])
    >>> args.original, args.filled, args.output, args.uncertainty
    ('walk.c3d', 'filled.c3d', 'report.html', None)
    """
    p = sub.add_parser("report", help="write a self-contained HTML report of a fill: 3D player, gap timeline",
                       description="Write one HTML file (no network, nothing to install) that plays the filled "
                                   "take in 3D, observed and filled markers told apart, with a timeline of every "
                                   "gap (what filled it, or why it was left); clicking a gap shows that marker's "
                                   "trajectory. With --uncertainty (the file fill --uncertainty wrote), filled "
                                   "markers are coloured by σ and the trajectory has its ±2σ band. "
                                   "fill --report writes the same page as it fills.")
    p.add_argument("original", help="the take before the fill (C3D, TRC, CSV, BVH or AMC)")
    p.add_argument("filled", help="the filled take")
    p.add_argument("-o", "--output", required=True, help="report file (.html)")
    p.add_argument("--uncertainty", metavar="CSV", help="the σ file of the fill (fill --uncertainty)")
    p.add_argument("--force", action="store_true", help="overwrite the report if it exists")
    p.add_argument("--skeleton", metavar="ASF", help="ASF skeleton for AMC inputs")
    p.add_argument("--units", choices=["mm", "cm", "m", "in"], help="length unit of BVH inputs (default cm)")
    p.set_defaults(run=run)


def run(args) -> int:
    """``mocapfill report ORIGINAL FILLED -o OUT``: check that FILLED is a fill of ORIGINAL and
    write the HTML report of it; 0.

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
    >>> main(["fill", "-q", str(root / "walk.c3d"), "-o", str(root / "filled.c3d"), "--method", "linear"])
    0
    >>> main(["report", str(root / "walk.c3d"), str(root / "filled.c3d"), "-o", str(root / "report.html")])
    wrote /.../report.html
    0
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):  # the other way round: not a fill
    ...     code = main(["report", str(root / "filled.c3d"), str(root / "walk.c3d"), "-o", str(root / "other.html")])
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill report: error: /.../walk.c3d is not a fill of /.../filled.c3d: its observed samples differ
    """
    import numpy as np

    from ..io import MotionFileError, read_motion
    from ..io.atomic import check_output_path
    from ..report.sigma_csv import read_sigma_csv
    from ..report import ReportInput, write_report

    out = Path(args.output)
    inputs = (Path(args.original), Path(args.filled)) + ((Path(args.uncertainty),) if args.uncertainty else ()) \
        + ((Path(args.skeleton),) if args.skeleton else ())
    check_output_path(out, inputs, args.force, (".html", ".htm"))
    original = read_motion(args.original, skeleton=args.skeleton, units=args.units)
    filled = read_motion(args.filled, skeleton=args.skeleton, units=args.units)
    if filled.n_frames != original.n_frames or list(filled.labels) != list(original.labels):
        raise UsageError(f"{args.filled} is not a fill of {args.original}: "
                         f"{filled.n_frames} frames and {filled.n_points} points against "
                         f"{original.n_frames} and {original.n_points}")
    seen = ~original.missing
    a = original.positions[seen] * original.scale_to_mm()
    b = filled.positions[seen] * filled.scale_to_mm()
    if not np.allclose(a, b, atol=0.01, rtol=1e-5, equal_nan=True):
        raise UsageError(f"{args.filled} is not a fill of {args.original}: its observed samples differ")
    sigma = source = None
    names: tuple[str, ...] = ()
    if args.uncertainty:
        s = read_sigma_csv(args.uncertainty, original, take_name=args.original)
        sigma, source, names = s.sigma, s.source, s.methods
        if (source >= 0).any() and not (~filled.missing[source >= 0]).all():
            raise MotionFileError(args.uncertainty, f"names samples that {args.filled} does not hold")
    method = names[0] if len(names) == 1 else ("auto" if names else "the fill")
    shares = None
    if names:
        counts = np.bincount(source[source >= 0], minlength=len(names))
        shares = {m: float(c / counts.sum()) for m, c in zip(names, counts) if c}
    try:
        write_report(ReportInput(original, filled, method, sigma, source, names, (), (), shares,
                                 f"{Path(args.filled).name}"), out, force=args.force)
    except TakeError as exc:  # nothing to show (no markers)
        raise UsageError(f"{args.original}: {exc}") from None
    print(f"wrote {printable(str(out))}")
    return 0
