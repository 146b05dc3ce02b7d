"""``mocapfill fit-blend TAKES... -o blend.json``: fit the default fill's blend on a lab's own takes."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..ensemble.auto import AutoFill
from ..ensemble.auto_fit import incomplete
from ..fills.parallel import progress_bars
from ..io import read_motion
from ..io.atomic import check_output_path
from ..io.errors import MotionFileError
from .errors import UsageError


def add_parser(sub) -> None:
    """Add ``fit-blend`` to the subcommands ``sub`` (``argparse``'s ``add_subparsers()``).

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> add_parser(sub)
    >>> args = sub.choices["fit-blend"].parse_args(["walk.c3d", "run.c3d", "-o", "blend.json", "--no-network"])
    >>> args.takes, args.output, args.no_network, args.jobs
    (['walk.c3d', 'run.c3d'], 'blend.json', True, None)
    """
    p = sub.add_parser(
        "fit-blend", help="fit the default fill's blend on your own complete takes",
        description="Cut simulated gaps into complete takes (few or no gaps of their own), have every member of "
                    "the default fill fill them, and fit the model of each member's error that the default fill "
                    "blends by. Use the result with `mocapfill fill --blend FILE`. Give takes of several "
                    "subjects and motions: each take is held out in turn to choose the model's regularisation.")
    p.add_argument("takes", nargs="+", help="complete takes (C3D, TRC, CSV, BVH, AMC), two or more")
    p.add_argument("-o", "--output", required=True, help="blend file to write (.json)")
    p.add_argument("--model", metavar="MODEL", help="the network member's model (default: the shipped one)")
    p.add_argument("--no-network", action="store_true", help="classical members only")
    p.add_argument("--jobs", type=int, metavar="N", help="processes for the members' fills (default: every core)")
    p.add_argument("--force", action="store_true", help="overwrite OUTPUT if it exists")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(run=run)


def run(args) -> int:
    """``mocapfill fit-blend TAKES... -o OUT``: fit the default fill's blend on complete takes and
    write it; 0. Its options are checked before any take is read.

    Examples
    --------
    >>> import contextlib, io
    >>> from mocapfill.cli.main import main
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     code = main(["fit-blend", "walk.c3d", "run.c3d", "-o", "blend.json", "--model", "lstm.pt", "--no-network"])
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill fit-blend: error: --model and --no-network exclude each other
    """
    if len(args.takes) < 2:
        raise UsageError("give two or more takes: each is held out in turn to fit the blend")
    if args.jobs is not None and args.jobs < 1:
        raise UsageError("--jobs must be 1 or more")
    if args.model and args.no_network:
        raise UsageError("--model and --no-network exclude each other")
    output = Path(args.output)
    check_output_path(output, tuple(Path(t) for t in args.takes) + ((Path(args.model),) if args.model else ()),
                      args.force, (".json",))
    network = None if args.no_network else "shipped"
    if args.model:  # read now: a damaged model stops the fit before any take is read or filled
        from ..nn.modelfile import load_model

        network = load_model(args.model)
    takes = []
    for path in args.takes:
        take = read_motion(path)
        problem = incomplete(take)
        if problem:
            raise MotionFileError(path, f"{problem}; fit-blend needs complete takes")
        takes.append(take)
    rates = {t.rate for t in takes}
    try:
        with progress_bars(False if args.quiet else None):
            auto = AutoFill(network=network, jobs=args.jobs,
                            gap_network=None if args.no_network else "shipped").fit_blend(takes)
    except ValueError as exc:  # the takes held no gap a member could fill (fit_blend says so)
        raise UsageError(f"{', '.join(args.takes)}: {exc}") from None
    model = auto.blend_model()
    model = replace(model, card={**model.card, "takes": [str(Path(t).name) for t in args.takes],
                                 "rates_hz": sorted(rates), "fitted_by": "mocapfill fit-blend"})
    model.save(output, overwrite=args.force)
    if not args.quiet:
        print(f"{output}: blend of {', '.join(model.members)} fitted on {len(takes)} takes "
              f"({model.card.get('training_gaps')} simulated gaps), sharpness {model.sharpness:g}")
    return 0
