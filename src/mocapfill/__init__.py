"""mocapfill: reconstruct missing markers in optical motion capture.

Implements Kucherenko, Beskow and Kjellström (2018), *A Neural Network Approach to Missing
Marker Reconstruction in Human Motion Capture*, beside the classical gap fills.

The names below are loaded on first use, so that importing the package costs nothing: the
command line installs its signal handlers before numpy and the rest are imported, and a
Ctrl-C during start-up is an interrupt like any other (exit 130, one line).

Examples
--------
>>> import mocapfill
>>> mocapfill.read_motion.__module__
'mocapfill.io'
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from .version import __version__

#: public name: the module that defines it
_EXPORTS = {"MotionFileError": "io", "read_motion": "io", "write_motion": "io", "Motion": "motion",
            "marker_name": "motion", "sample_path": "samples"}
__all__ = ["Motion", "MotionFileError", "marker_name", "read_motion", "sample_path", "write_motion", "__version__"]

if TYPE_CHECKING:  # what the names are, for type checkers and documentation tools
    from .io import MotionFileError, read_motion, write_motion
    from .motion import Motion, marker_name
    from .samples import sample_path


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mocapfill' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
