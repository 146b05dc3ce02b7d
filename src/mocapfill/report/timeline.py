"""The gap timeline as an image (``mocapfill info take.c3d --plot gaps.png``): a row per marker,
a bar per gap, for scripts and papers."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..gaps import gap_arrays
from ..io.atomic import atomic_path, check_output_path
from ..motion import Motion

SUFFIXES = (".png", ".pdf", ".svg")


def plot_gaps(motion: Motion, path: str | os.PathLike[str], force: bool = False, title: str = "") -> Path:
    """Draw the take's gaps (its fillable markers; every point if none is) against time and
    write the figure to ``path`` (.png, .pdf or .svg, atomically).

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> out = plot_gaps(gappy, Path(tempfile.mkdtemp()) / "gaps.svg", title="walk")
    >>> out.name, out.read_text().lstrip().startswith("<?xml")
    ('gaps.svg', True)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    path = Path(path)
    check_output_path(path, (), force, SUFFIXES)
    cols = np.flatnonzero(motion.fillable) if motion.fillable.any() else np.arange(motion.n_points)
    labels = [motion.labels[i].rsplit(":", 1)[-1] for i in cols]
    points, starts, stops = gap_arrays(motion.missing[:, cols])
    t0 = motion.first_frame / motion.rate
    height = max(2.5, min(0.16 * len(cols) + 1.2, 30.0))
    fig, ax = plt.subplots(figsize=(10, height), dpi=120)
    try:
        a, b = t0 + starts / motion.rate, t0 + stops / motion.rate
        boxes = np.stack([np.stack([a, points - 0.4], 1), np.stack([b, points - 0.4], 1),
                          np.stack([b, points + 0.4], 1), np.stack([a, points + 0.4], 1)], axis=1)
        ax.add_collection(PolyCollection(boxes, facecolors="#d04a3a", edgecolors="none"))
        ax.set_xlim(t0, t0 + motion.n_frames / motion.rate)
        ax.set_ylim(len(cols) - 0.5, -0.5)
        ax.set_yticks(range(len(cols)))
        ax.set_yticklabels(labels, fontsize=max(4, min(8, 400 / max(len(cols), 1))))
        ax.set_xlabel("time (s)")
        share = 100 * motion.missing[:, cols].mean() if cols.size else 0.0
        ax.set_title(title or f"{len(starts)} gaps, {share:.1f} % of samples missing", fontsize=10)
        ax.grid(axis="x", alpha=0.3)
        fig.tight_layout()
        with atomic_path(path, overwrite=force) as tmp:
            fig.savefig(tmp, format=path.suffix.lstrip(".").lower())
    finally:
        plt.close(fig)
    return path
