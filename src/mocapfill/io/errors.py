"""The one error a reader or writer raises for a file it cannot handle."""

from __future__ import annotations

import os


class MotionFileError(Exception):
    """A motion file could not be read or written; ``str()`` is the one line users see."""

    def __init__(self, path: str | os.PathLike[str], problem: str) -> None:
        self.path = os.fspath(path)
        self.problem = " ".join(str(problem).split())  # one line, whatever the cause said
        super().__init__(f"{self.path}: {self.problem}")
