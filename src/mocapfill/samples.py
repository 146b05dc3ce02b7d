"""The sample take that ships in the package, for the demo, examples and first tries."""

from __future__ import annotations

from pathlib import Path

from .shipped import SAMPLE, shipped_file


def sample_path() -> Path:
    """The shipped sample C3D file (a development take: the fill was tuned on its subject).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path())
    >>> take.n_frames, take.n_points, take.rate
    (480, 41, 120.0)
    """
    return shipped_file(SAMPLE)
