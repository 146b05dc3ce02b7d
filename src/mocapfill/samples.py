"""The sample take that ships in the package, for the demo, examples and first tries."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: Frames 120-599 of CMU 85_02 (jump turn), 41 markers at 120 Hz (mocap.cs.cmu.edu).
SAMPLE = "sample_jumpturn.c3d"


def sample_path() -> Path:
    """The shipped sample C3D file (a development take: the fill was tuned on its subject).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path())
    >>> take.n_frames, take.n_points, take.rate
    (480, 41, 120.0)
    """
    return Path(str(resources.files("mocapfill") / "data" / SAMPLE))
