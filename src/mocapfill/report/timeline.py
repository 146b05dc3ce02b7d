"""The gap timeline as an image (``mocapfill info take.c3d --plot gaps.png``): a row per marker,
a bar per gap, for scripts and papers. The drawing is ``fills.timeline``'s, the one a fill's
result shows in a notebook."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..fills.timeline import MISSING_COLOUR, Layer, timeline_figure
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
    path = Path(path)
    check_output_path(path, (), force, SUFFIXES)
    cols = np.flatnonzero(motion.fillable) if motion.fillable.any() else np.arange(motion.n_points)
    missing = motion.missing[:, cols]
    if not title:
        share = 100 * missing.mean() if cols.size else 0.0
        title = f"{len(gap_arrays(missing)[1])} gaps, {share:.1f} % of samples missing"
    figure = timeline_figure([motion.names[i] for i in cols], motion.rate, [Layer("missing", MISSING_COLOUR, missing)],
                             start=motion.first_frame / motion.rate, title=title)
    with atomic_path(path, overwrite=force) as tmp:
        figure.savefig(tmp, format=path.suffix.lstrip(".").lower())
    return path
