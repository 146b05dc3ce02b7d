"""``mocapfill demo``: the main job on the shipped sample, end to end.

Cuts simulated gaps (seeded) into the shipped sample take, whose truth is known, fills
them, writes the filled C3D and a figure of one filled trajectory against the truth and
against linear interpolation, and prints the error of each.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..corruption import apply_mask, long_gap, random_gaps
from ..report import report_input, write_report
from ..evaluation.metrics import filled_fraction, rmse_per_coordinate
from ..methods import REGISTRY, get_method
from ..io import read_motion, write_motion
from ..samples import sample_path
from .errors import UsageError
from .options import non_negative_int

LONG_GAP_MARKERS = ("RELB", "RWRA", "RWRB")



def add_parser(sub) -> None:
    """Add ``demo`` to the subcommands ``sub`` (``argparse``'s ``add_subparsers()``).

    Examples
    --------
    >>> import argparse
    >>> sub = argparse.ArgumentParser().add_subparsers()
    >>> add_parser(sub)
    >>> args = sub.choices["demo"].parse_args([])
    >>> args.output_dir, args.method, args.seed
    ('mocapfill-demo', 'auto', 0)
    """
    p = sub.add_parser("demo", help="fill simulated gaps in the shipped sample and show the error",
                       description="Cut simulated gaps into the shipped sample take (CMU 85_02, jump turn), "
                                   "fill them, write the filled C3D and a figure, print the errors.")
    p.add_argument("-o", "--output-dir", default="mocapfill-demo", help="folder for the outputs (default mocapfill-demo)")
    p.add_argument("--method", default="auto", choices=[n for n, spec in REGISTRY.items() if spec.kind in ("default", "classical")],
                   help="fill method to show (default auto, the default of mocapfill fill)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="seed of the simulated gaps")
    p.set_defaults(run=run)


def run(args) -> int:
    """``mocapfill demo``: cut the demo's gaps into the shipped sample, fill them, write the filled
    take, a figure and a report into ``--output-dir`` and print the errors; 0.

    Examples
    --------
    >>> import contextlib, io, tempfile
    >>> from mocapfill.cli.main import main
    >>> root = Path(tempfile.mkdtemp())
    >>> _ = (root / "notes.txt").write_text("")
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):  # refused before any fill
    ...     code = main(["demo", "-o", str(root / "notes.txt"), "--method", "linear"])
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill demo: error: --output-dir /.../notes.txt: a file, not a folder
    """
    out_dir = Path(args.output_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--output-dir {out_dir}: a file, not a folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    truth = read_motion(sample_path())
    corrupted, mask, long_mask = demo_gaps(truth, args.seed)
    long_idx = truth.index_of(LONG_GAP_MARKERS)

    method = get_method(args.method)
    result = method.fit_transform(corrupted)
    baseline = get_method("linear").fit_transform(corrupted)
    filled_path = out_dir / "filled.c3d"
    write_motion(result.motion, filled_path, force=True, inputs=(sample_path(),))
    report_path = out_dir / "report.html"
    write_report(report_input(corrupted, result, f"{sample_path().name} with the demo's gaps"), report_path,
                 force=True)

    scale = truth.scale_to_mm()
    t_mm, f_mm, b_mm = truth.positions * scale, result.motion.positions * scale, baseline.motion.positions * scale
    short_mask = mask & ~long_mask
    figure = out_dir / "trajectory.png"
    plot_trajectory(truth, corrupted, result.motion, baseline.motion, long_idx[-1], figure, args.method)

    print(f"sample: {sample_path().name} ({truth.n_frames} frames, {truth.n_points} markers, {truth.rate:g} Hz)")
    print(f"simulated gaps (seed {args.seed}): {int(mask.sum())} samples removed = "
          f"{100 * mask.sum() / (~truth.missing & truth.fillable[None, :]).sum():.1f} %: random N(10, 5)-frame gaps over 10 % of samples, "
          f"plus 1 s of {', '.join(LONG_GAP_MARKERS)}")
    print(f"{'':24}{'short gaps':>14}{'1 s gap':>12}{'all':>10}   filled")
    for name, est in ((args.method, f_mm), ("linear interpolation", b_mm)):
        print(f"  {name:<22}{rmse_per_coordinate(t_mm, est, short_mask):>11.2f} cm"
              f"{rmse_per_coordinate(t_mm, est, long_mask):>9.2f} cm{rmse_per_coordinate(t_mm, est, mask):>7.2f} cm"
              f"   {100 * filled_fraction(est, mask):5.1f} %")
    print("  (RMSE per coordinate over the removed samples that were filled)")
    for line in result.notes:
        print(f"  {line}")
    print(f"wrote {filled_path}, {figure} and {report_path} (open it in a browser)")
    return 0


def demo_gaps(truth, seed: int = 0):
    """(the take with the demo's gaps, the samples cut, those of its 1 s gap): random N(10, 5)-frame
    gaps over 10 % of the samples and 1 s of LONG_GAP_MARKERS, seeded.

    Examples
    --------
    >>> truth = read_motion(sample_path())
    >>> corrupted, mask, long_mask = demo_gaps(truth, seed=0)
    >>> int(long_mask.sum()) == 3 * int(truth.rate)  # 1 s of three markers
    True
    >>> bool((corrupted.missing == mask).all()), bool((long_mask <= mask).all())
    (True, True)
    """
    rng = np.random.default_rng(seed)
    eligible = ~truth.missing & truth.fillable[None, :]
    mask = random_gaps(truth.n_frames, truth.n_points, 0.10, rng, eligible=eligible)
    start = truth.n_frames // 2 - int(truth.rate // 2)
    long_mask = long_gap(truth.n_frames, truth.n_points, truth.index_of(LONG_GAP_MARKERS), start,
                         int(truth.rate)) & eligible
    mask |= long_mask
    return truth.with_positions(apply_mask(truth.positions, mask)), mask, long_mask


def plot_trajectory(truth, corrupted, filled, baseline, point: int, path: Path, method: str) -> None:
    """Draw ``point``'s three coordinates over time: the truth, the observed samples, the fill and
    linear interpolation, into the image ``path``.

    Examples
    --------
    >>> import tempfile
    >>> truth = read_motion(sample_path()).frames(0, 60)
    >>> pos = truth.positions.copy()
    >>> pos[20:35, 5] = np.nan
    >>> corrupted = truth.with_positions(pos)
    >>> filled = get_method("linear").fit_transform(corrupted).motion
    >>> path = Path(tempfile.mkdtemp()) / "trajectory.png"
    >>> plot_trajectory(truth, corrupted, filled, filled, 5, path, "linear")
    >>> path.read_bytes()[1:4]
    b'PNG'
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(truth.n_frames) / truth.rate
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for k, ax in enumerate(axes):
        ax.plot(t, truth.positions[:, point, k], color="0.6", lw=3, label="truth")
        ax.plot(t, baseline.positions[:, point, k], color="tab:orange", lw=1.2, ls="--", label="linear interpolation")
        ax.plot(t, filled.positions[:, point, k], color="tab:blue", lw=1.2, label=f"{method} fill")
        ax.plot(t, corrupted.positions[:, point, k], color="k", lw=1.2, label="observed")
        ax.set_ylabel(f"{'XYZ'[k]} ({truth.units})")
    axes[0].legend(loc="upper right", fontsize=8, ncol=4)
    axes[0].set_title(f"{truth.labels[point]}: gaps filled by {method} vs linear interpolation")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
