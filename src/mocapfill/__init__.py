"""mocapfill: reconstruct missing markers in optical motion capture.

Implements Kucherenko, Beskow and Kjellström (2018), *A Neural Network Approach to Missing
Marker Reconstruction in Human Motion Capture*, beside the classical gap fills.

The names below are loaded on first use, so that importing the package costs nothing: the
command line installs its signal handlers before numpy and the rest are imported, and a
Ctrl-C during start-up is an interrupt like any other (exit 130, one line).

``read`` is ``read_motion`` under the short name a notebook uses (the same function), and
``fill`` fills a take or a file as ``mocapfill fill`` does (``tasks.fill_file.fill_gaps``); the
fill methods themselves are the package ``mocapfill.fills``.

Examples
--------
>>> import mocapfill
>>> mocapfill.read_motion.__module__
'mocapfill.io'
>>> mocapfill.read is mocapfill.read_motion
True
>>> result = mocapfill.fill(mocapfill.read(mocapfill.sample_path()).frames(0, 30), "linear")
>>> result.method, result.motion.n_frames
('linear', 30)
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from .version import __version__

#: public name: the module that defines it
_EXPORTS = {"MotionFileError": "io", "read_motion": "io", "write_motion": "io", "Motion": "motion",
            "marker_name": "motion", "sample_path": "samples", "fill": "tasks.fill_file", "read": "io"}
#: public names that are another name of their module's: ``read`` is ``io.read_motion``, ``fill``
#: is ``tasks.fill_file.fill_gaps``
_ALIASES = {"read": "read_motion", "fill": "fill_gaps"}
__all__ = ["Motion", "MotionFileError", "fill", "marker_name", "read", "read_motion", "sample_path",
           "write_motion", "__version__"]

if TYPE_CHECKING:  # what the names are, for type checkers and documentation tools
    from .io import MotionFileError, read_motion, write_motion
    from .io import read_motion as read
    from .motion import Motion, marker_name
    from .samples import sample_path
    from .tasks.fill_file import fill_gaps as fill


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), _ALIASES.get(name, name))
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mocapfill' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
