"""``mocapfill synth fit|render``: marker layouts from paired takes, marker takes from skeletons."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from .errors import UsageError
from .options import non_negative_int, share


def add_parser(sub) -> None:
    """Add ``synth`` and its subcommands ``fit`` and ``render`` to the subcommands ``sub``
    (``argparse``'s ``add_subparsers()``).

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> add_parser(sub)
    >>> args = sub.choices["synth"].parse_args(["render", "cmu41-asf", "--bvh", "walk.bvh", "-o", "walk.c3d"])
    >>> args.synth_command, args.layout, args.units, args.augment, args.run is run_render
    ('render', 'cmu41-asf', 'cm', False, True)
    """
    p = sub.add_parser("synth", help="fit a marker layout on a paired take; render markers from skeletal motion",
                       description="Turn skeletal motion (ASF/AMC, BVH) into marker takes for training.")
    s = p.add_subparsers(dest="synth_command", metavar="SUBCOMMAND")
    s.required = True
    f = s.add_parser("fit", help="fit a marker layout on a take that exists as markers and as skeleton",
                     description="For each marker, the segment it rides on and its offset there (least squares "
                                 "over the take), with the fit's residual per marker.")
    f.add_argument("--c3d", required=True, metavar="TAKE", help="the marker take (C3D, TRC or CSV)")
    _skeleton_args(f)
    f.add_argument("--skip", type=non_negative_int, default=0, metavar="FRAMES",
                   help="leave the first frames out of the fit (a skeleton release's blend-in from its rest pose)")
    f.add_argument("--first", type=share, default=1.0, metavar="SHARE",
                   help="fit on this first share of the frames and report the error on the rest (default: all)")
    f.add_argument("-o", "--output", required=True, metavar="LAYOUT", help="layout file to write (.json)")
    f.add_argument("--force", action="store_true")
    f.set_defaults(run=run_fit)
    r = s.add_parser("render", help="render a marker take from skeletal motion with a layout",
                     description="Markers with the layout's labels at the motion's frame rate; offsets follow "
                                 "the matching segments and scale with the bone lengths of the new skeleton.")
    r.add_argument("layout", help="layout file (from synth fit, or a shipped one: cmu41-asf, cmu41-daz)")
    _skeleton_args(r)
    r.add_argument("-o", "--output", required=True, metavar="OUT", help="marker take to write (.c3d, .trc, .csv)")
    r.add_argument("--augment", action="store_true", help="rotate, mirror, scale and jitter (see --seed)")
    r.add_argument("--seed", type=non_negative_int, default=0)
    r.add_argument("--force", action="store_true")
    r.set_defaults(run=run_render)


def _skeleton_args(p) -> None:
    p.add_argument("--asf", metavar="SKELETON", help="ASF skeleton (with --amc)")
    p.add_argument("--amc", metavar="MOTION", help="AMC motion")
    p.add_argument("--bvh", metavar="MOTION", help="BVH motion (instead of --asf/--amc)")
    p.add_argument("--units", default="cm", choices=["mm", "cm", "m", "in"], help="BVH length unit (default cm)")


def load_pose(args):
    """The skeletal motion the options name (``--bvh``, or ``--asf`` with ``--amc``); UsageError
    for any other combination.

    Examples
    --------
    >>> import tempfile
    >>> root = Path(tempfile.mkdtemp())
    >>> joints = ["HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0",
    ...           "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    ...           "JOINT Chest", "{", "OFFSET 0 10 0", "CHANNELS 3 Zrotation Xrotation Yrotation",
    ...           "End Site", "{", "OFFSET 0 10 0", "}", "}", "}"]
    >>> frames = ["MOTION", "Frames: 3", "Frame Time: 0.01", "0 0 0 0 0 0 0 0 0",  # a rest-pose frame first
    ...           "0 0 0 0 0 0 90 0 0", "1 0 0 0 0 0 45 0 0"]
    >>> with open(root / "tiny.bvh", "w") as f:
    ...     for line in joints + frames:
    ...         print(line, file=f)
    >>> from types import SimpleNamespace
    >>> pose = load_pose(SimpleNamespace(bvh=str(root / "tiny.bvh"), asf=None, amc=None, units="cm"))
    >>> pose.names, pose.n_frames
    (('Hips', 'Chest'), 2)
    >>> load_pose(SimpleNamespace(bvh=None, asf="walk.asf", amc=None, units="cm"))
    Traceback (most recent call last):
    ...
    mocapfill.cli.errors.UsageError: give --asf SKELETON --amc MOTION, or --bvh MOTION
    """
    from ..io.inputs import check_input_file
    from ..synth.pose import pose_from_amc, pose_from_bvh

    if args.bvh and (args.asf or args.amc):
        raise UsageError("give --bvh or --asf with --amc, not both")
    if args.bvh:
        check_input_file(Path(args.bvh), "BVH file")
        return pose_from_bvh(args.bvh, args.units)
    if not (args.asf and args.amc):
        raise UsageError("give --asf SKELETON --amc MOTION, or --bvh MOTION")
    check_input_file(Path(args.asf), "ASF skeleton")
    check_input_file(Path(args.amc), "AMC file")
    return pose_from_amc(args.asf, args.amc)


def run_fit(args) -> int:
    """``mocapfill synth fit``: fit a marker layout on a take that exists as markers and as
    skeletal motion, write it and print each marker's residual; 0.

    Examples
    --------
    >>> import tempfile
    >>> root = Path(tempfile.mkdtemp())
    >>> joints = ["HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0",
    ...           "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    ...           "JOINT Chest", "{", "OFFSET 0 10 0", "CHANNELS 3 Zrotation Xrotation Yrotation",
    ...           "End Site", "{", "OFFSET 0 10 0", "}", "}", "}"]
    >>> frames = ["MOTION", "Frames: 3", "Frame Time: 0.01", "0 0 0 0 0 0 0 0 0",  # a rest-pose frame first
    ...           "0 0 0 0 0 0 90 0 0", "1 0 0 0 0 0 45 0 0"]
    >>> with open(root / "tiny.bvh", "w") as f:
    ...     for line in joints + frames:
    ...         print(line, file=f)
    >>> import contextlib, io
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> from mocapfill.cli.main import main
    >>> write_motion(read_motion(sample_path()).frames(0, 60), root / "walk.c3d")
    []
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     code = main(["synth", "fit", "--c3d", str(root / "walk.c3d"), "--bvh", str(root / "tiny.bvh"),
    ...                  "-o", str(root / "layout.json")])
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill synth: error: --first and --skip leave fewer than 10 frames to fit on
    """
    from ..io import read_motion
    from ..io.atomic import atomic_path, check_output_path
    from ..synth.layout import fit_layout, save_layout
    from ..synth.render import render

    out = Path(args.output)
    check_output_path(out, (Path(args.c3d),), args.force)
    markers = read_motion(args.c3d)
    pose = load_pose(args)
    n = min(markers.n_frames, pose.n_frames)
    cut = int(round(args.first * n))
    if cut - args.skip < 10:
        raise UsageError("--first and --skip leave fewer than 10 frames to fit on")
    try:
        layout = fit_layout(markers, pose, frames=slice(args.skip, cut))
    except ValueError as exc:
        raise UsageError(f"{args.c3d}: {exc}") from None
    with atomic_path(out, overwrite=args.force) as tmp:
        save_layout(layout, tmp)
    res = layout.residual_mm
    print(f"{out}: {len(layout.labels)} markers on {len(set(layout.segments))} segments; skeleton scale "
          f"{layout.scale:.4f}, frame offset {layout.frame_offset}; fit residual RMS "
          f"{np.sqrt(np.mean(np.square(list(res.values())))):.1f} mm")
    if cut < n:
        rendered = render(layout, pose)
        held = held_out_error(markers, rendered, layout, cut)
        print(f"  held-out frames {cut}-{n - 1}: RMS {held['overall']:.1f} mm")
        for lab in layout.labels:
            print(f"    {lab:<6} on {layout.segments[layout.labels.index(lab)]:<12} fit {res[lab]:6.1f} mm   "
                  f"held out {held[lab]:6.1f} mm")
    else:
        for lab, seg in zip(layout.labels, layout.segments):
            print(f"    {lab:<6} on {seg:<12} {res[lab]:6.1f} mm")
    return 0


def held_out_error(markers, rendered, layout, cut: int) -> dict[str, float]:
    """Per marker and overall RMS distance (mm) between real and rendered markers, frames from ``cut``.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from mocapfill import read_motion, sample_path
    >>> real = read_motion(sample_path()).frames(0, 60)
    >>> knees = real.select(real.index_of(["LKNE", "RKNE"]))
    >>> rendered = knees.with_positions(knees.positions + np.array([3.0, 4.0, 0.0]))  # 5 mm off
    >>> layout = SimpleNamespace(labels=("LKNE", "RKNE"), frame_offset=0)
    >>> held_out_error(real, rendered, layout, cut=30)
    {'LKNE': 5.0, 'RKNE': 5.0, 'overall': 5.0}
    """
    real = markers.in_units("mm")
    cols = [real.names.index(lab) for lab in layout.labels]
    k = layout.frame_offset
    n = min(real.n_frames, rendered.n_frames - k)
    a = real.positions[cut:n, cols]
    b = rendered.positions[cut + k:n + k]
    d = np.linalg.norm(a - b, axis=2)
    out = {lab: float(np.sqrt(np.nanmean(d[:, i] ** 2))) for i, lab in enumerate(layout.labels)}
    out["overall"] = float(np.sqrt(np.nanmean(d**2)))
    return out


def run_render(args) -> int:
    """``mocapfill synth render``: render a marker take from skeletal motion with a layout (a
    file, or a shipped one by name) and write it; 0.

    Examples
    --------
    >>> import tempfile
    >>> root = Path(tempfile.mkdtemp())
    >>> joints = ["HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0",
    ...           "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
    ...           "JOINT Chest", "{", "OFFSET 0 10 0", "CHANNELS 3 Zrotation Xrotation Yrotation",
    ...           "End Site", "{", "OFFSET 0 10 0", "}", "}", "}"]
    >>> frames = ["MOTION", "Frames: 3", "Frame Time: 0.01", "0 0 0 0 0 0 0 0 0",  # a rest-pose frame first
    ...           "0 0 0 0 0 0 90 0 0", "1 0 0 0 0 0 45 0 0"]
    >>> with open(root / "tiny.bvh", "w") as f:
    ...     for line in joints + frames:
    ...         print(line, file=f)
    >>> import contextlib, io
    >>> from mocapfill.cli.main import main
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):  # a two-joint skeleton cannot carry the CMU layout
    ...     code = main(["synth", "render", "cmu41-asf", "--bvh", str(root / "tiny.bvh"), "-o", str(root / "walk.c3d")])
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill synth: error: the skeleton has no segment for lclavicle, ...; it cannot carry this layout
    """
    from ..io import write_motion
    from ..io.atomic import check_output_path
    from ..synth.augment import Augmentation, augment
    from ..synth.layout import load_layout
    from ..synth.render import render

    check_output_path(Path(args.output), (), args.force)
    path = Path(args.layout)
    if not path.is_file():
        from ..shipped import layout as layout_file, shipped

        path = shipped(layout_file(args.layout)) or path
    try:
        layout = load_layout(path)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    pose = load_pose(args)
    try:
        take = render(layout, pose)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.augment:
        take = augment(take, np.random.default_rng(args.seed), Augmentation())
    write_motion(take, args.output, force=args.force)
    print(f"{args.output}: {take.n_frames} frames of {take.n_points} markers at {take.rate:g} Hz "
          f"(layout {path.name}{', augmented' if args.augment else ''})")
    return 0
