"""``mocapfill evaluate``: the paper's experiments on complete takes, written as tables and figures."""

from __future__ import annotations

import re
from pathlib import Path

from ..evaluation.experiment import Contender, run_protocol
from ..evaluation.protocols import PROTOCOLS
from ..evaluation.report import write_report
from ..io import read_motion
from ..methods import METHODS, REGISTRY, get_method
from ..nn.network_fill import NetworkFill
from .errors import UsageError
from .options import check_device, network_config, non_negative_int


def add_parser(sub) -> None:
    """Add ``evaluate`` to the subcommands ``sub`` (``argparse``'s ``add_subparsers()``).

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> add_parser(sub)
    >>> args = sub.choices["evaluate"].parse_args(["--protocol", "table2", "--takes", "86_02.c3d", "-o", "results"])
    >>> args.protocol, args.takes, args.methods, args.seeds
    ('table2', ['86_02.c3d'], None, None)
    """
    p = sub.add_parser(
        "evaluate", help="run the paper's experiments (Table 2, Figures 4-5, Tables 3-4) on complete takes",
        description="Cut the gaps a protocol prescribes into complete takes, fill them with each method and "
                    "model, and write a markdown table, a CSV of every trial, figures and the versions used "
                    "into DIR. Protocols: table2 (10/20/30 %% missing, gaps N(10,5), 3 repeats), gap-duration "
                    "(5 markers, gap length swept), long-gaps (3 and 30 markers missing 5 s after 1.5 s + 1 s, "
                    "error over time, 5 repeats), generalization (trains models with and without the test "
                    "subject and motion type, 20 %% missing in gaps of 100 frames).")
    p.add_argument("--protocol", required=True, choices=PROTOCOLS)
    p.add_argument("--takes", nargs="+", required=True, metavar="TAKE", help="complete takes to cut gaps into")
    p.add_argument("--methods", nargs="*", default=None, metavar="NAME",
                   help=f"fills: {', '.join(n for n, s in REGISTRY.items() if not s.needs_model)} (default: the "
                        f"classical ones; the networks from files: --models)")
    p.add_argument("--models", nargs="*", default=[], metavar="MODEL", help="trained network models (.pt)")
    p.add_argument("--online", action="store_true", help="also run each model online (causal, frame by frame)")
    p.add_argument("--seeds", type=non_negative_int, nargs="+", metavar="SEED", help="seeds (default: the protocol's repeats)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the report")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group("generalization", "what the generalization protocol trains on")
    g.add_argument("--train", nargs="+", default=[], metavar="TAKE", help="the complete training set")
    g.add_argument("--val", nargs="+", default=[], metavar="TAKE", help="validation takes")
    g.add_argument("--same-motion", nargs="+", default=[], metavar="TAKE",
                   help="training takes of the test take's motion type (left out of 'without the motion')")
    g.add_argument("--network", choices=["lstm", "window"], default="lstm")
    g.add_argument("--epochs", type=int, default=10, help="a shortened schedule on CPU (default 10)")
    g.add_argument("--width", type=int, default=256)
    g.add_argument("--depth", type=int, default=2)
    g.add_argument("--max-batches", type=int, default=0)
    g.add_argument("--device", default="cpu")
    p.set_defaults(run=run)


def subject_of(path: str | Path) -> str:
    """CMU takes are SS_TT (subject SS); HDM05 takes HDM_xx_... (actor xx).

    Examples
    --------
    >>> subject_of("takes/86_02.c3d"), subject_of("HDM_bd_01-01_01_120.c3d"), subject_of("walk.c3d")
    ('86', 'bd', 'walk')
    """
    stem = Path(path).stem
    m = re.match(r"HDM_([a-z]+)_", stem) or re.match(r"(\d+)_\d+", stem)
    return m.group(1) if m else stem


#: what a table says of the shipped models behind a contender
CONTENDER_DETAILS = {
    "auto": "the default fill: the shipped fitted blend (data/models/blend.md), shipped network",
    "online": "the online default (fill --online): the causal fill, a causal PCA and the shipped network online, "
              "blended by data/models/online-blend.md",
    "bidir": "the shipped offline gap network (data/models/bidir-cmu41.md)",
}


def _contenders(args) -> list[Contender]:

    names = list(METHODS) if args.methods is None else args.methods
    usable = [n for n, spec in REGISTRY.items() if not spec.needs_model]  # networks: --models
    unknown = [n for n in names if n not in usable]
    if unknown:
        raise UsageError(f"unknown method {', '.join(unknown)}; choose from {', '.join(usable)}")
    out = []
    for n in names:
        spec = REGISTRY[n]
        label = n if spec.kind == "classical" else f"{n} (default)" if "default" in spec.kind else f"{n} ({spec.kind})"
        out.append(Contender(label, (lambda n=n: get_method(n)), CONTENDER_DETAILS.get(n, "")))
    for path in args.models:
        out += _model_contenders(path, args.online)
    return out


def _model_contenders(path, online: bool, label: str | None = None) -> list[Contender]:
    from ..nn.modelfile import load_model

    model = load_model(path)
    name = label or Path(path).stem
    detail = f"{model.config.model} {model.config.width}x{model.config.depth} from {Path(path).name}"
    out = [Contender(name, (lambda: NetworkFill(model)), detail)]
    if online:
        out.append(Contender(f"{name} online", (lambda: NetworkFill(model, online=True)), detail + ", online"))
    return out


def _generalization_config(args):
    """The settings the generalization protocol trains with (UsageError naming the option)."""
    return network_config(model=args.network, width=args.width, depth=args.depth, epochs=args.epochs,
                          max_batches_per_epoch=args.max_batches)


def _generalization_models(args, test_takes: list[str], out_dir: Path) -> tuple[list[Contender], str]:
    from ..nn.models import save_model
    from ..nn.training import Trainer

    if not args.train or not args.val:
        raise UsageError("--protocol generalization needs --train and --val takes")
    subjects = {subject_of(t) for t in test_takes}
    same_motion = {Path(t).resolve() for t in args.same_motion}
    sets = {
        "complete": list(args.train),
        "without the subject": [t for t in args.train if subject_of(t) not in subjects],
        "without the motion": [t for t in args.train if Path(t).resolve() not in same_motion],
    }
    for name, takes in sets.items():
        if not takes:
            raise UsageError(f"the '{name}' training set is empty")
    val = [read_motion(t) for t in args.val]
    contenders = []
    lines = []
    models_dir = out_dir / "models"
    models_dir.mkdir(parents=True, exist_ok=True)
    for name, takes in sets.items():
        cfg = _generalization_config(args)
        trainer = Trainer(cfg, [read_motion(t) for t in takes], val, device=args.device,
                          log=(lambda s: None), progress=not args.quiet)
        model = trainer.fit()
        path = models_dir / f"{args.network}-{name.replace(' ', '-')}.pt"
        save_model(model, path)
        contenders += _model_contenders(path, False, label=name)
        lines.append(f"- {name}: {', '.join(Path(t).stem for t in takes)}")
    note = (f"Generalization: {args.network} {args.width}x{args.depth} trained for {args.epochs} epochs on CPU "
            f"(a shortened schedule; the paper trained to convergence on hours of data), validated on "
            f"{', '.join(Path(t).stem for t in args.val)}. Test subjects: {', '.join(sorted(subjects))}. "
            "Training sets:\n" + "\n".join(lines))
    return contenders, note


def run(args) -> int:

    """``mocapfill evaluate``: cut a protocol's gaps into complete takes, fill them with each
    contender (training the generalization protocol's models first) and write the report; 0.

    Examples
    --------
    >>> import contextlib, io, tempfile
    >>> from mocapfill.cli.main import main
    >>> root = Path(tempfile.mkdtemp())
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):  # its training settings: refused before any take is read
    ...     code = main(["evaluate", "--protocol", "generalization", "--takes", "86_02.c3d", "-o", str(root / "results"),
    ...                  "--train", "86_01.c3d", "--val", "86_03.c3d", "--epochs", "0"])
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill evaluate: error: --epochs must be an integer >= 1 (got 0)
    """
    out_dir = Path(args.output)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"{out_dir} exists and is not a folder")
    if args.protocol == "generalization":  # its settings before any take is read or model trained
        _generalization_config(args)
        check_device("--device", args.device)
    takes = [(t, read_motion(t)) for t in args.takes]
    for name, truth in takes:
        if args.protocol != "generalization" and truth.missing[:, truth.fillable].mean() > 0.05:
            raise UsageError(f"{name}: {100 * truth.missing[:, truth.fillable].mean():.0f} % of its marker samples "
                             "are missing; evaluation needs complete takes (their samples are the truth)")
    note = ""
    if args.protocol == "generalization":
        contenders, note = _generalization_models(args, args.takes, out_dir)
    else:
        contenders = _contenders(args)
    if not contenders:
        raise UsageError("nothing to evaluate: give --methods or --models")
    try:
        ev = run_protocol(args.protocol, takes, contenders, tuple(args.seeds) if args.seeds else None,
                          progress=not args.quiet)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    ev.meta["note"] = note
    written = write_report(ev, out_dir)
    if not args.quiet:
        print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
