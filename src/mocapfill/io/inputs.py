"""What every file mocapfill reads must be before it is opened: a regular file.

A FIFO blocks its reader until something writes to it, and a device such as ``/dev/zero``
never ends: named as a take, a blend, a model, a σ file or a summary, either would hang the
command or exhaust its memory. They are refused, in one line, before they are opened.

Examples
--------
>>> check_input_file(Path("/dev/zero"), "take")
Traceback (most recent call last):
...
mocapfill.io.errors.MotionFileError: /dev/zero: is a character device, not a regular file (take expected)
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import MotionFileError

_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def check_input_file(path: str | os.PathLike[str], what: str = "file") -> None:
    """MotionFileError naming ``path`` unless it is a regular file (links followed): missing, a
    folder, a FIFO, a device or a socket; ``what`` names what the file was to be.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "blend.json").write_text("{}")
    >>> check_input_file(folder / "blend.json", "blend")  # a regular file: fine
    >>> check_input_file(folder, "blend")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...: is a directory (blend expected)
    >>> check_input_file(folder / "none.json")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...none.json: no such file
    """
    path = Path(path)
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise MotionFileError(path, "no such file") from None
    except OSError as exc:
        raise MotionFileError(path, f"cannot read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(mode):
        raise MotionFileError(path, f"is a directory ({what} expected)")
    if not stat.S_ISREG(mode):
        kind = next((name for test, name in _KINDS if test(mode)), "not a file")
        raise MotionFileError(path, f"is {kind}, not a regular file ({what} expected)")
