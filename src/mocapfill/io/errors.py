"""The one error a reader or writer raises for a file it cannot handle, and the one way a file
name is shown in a line of text."""

from __future__ import annotations

import os
import unicodedata


def printable(text: str) -> str:
    """``text`` as one line of valid text: control characters, line separators and the bytes of
    a file name that are not UTF-8 (Python's surrogate escapes) shown as backslash escapes, so
    that a name holding a newline cannot split a message, a summary row or a file's header.

    Examples
    --------
    >>> printable("take\\n01.c3d")
    'take\\\\n01.c3d'
    >>> printable(os.fsdecode(b"caf\\xe9.c3d"))
    'caf\\\\xe9.c3d'
    >>> printable("Café.c3d")
    'Café.c3d'
    """
    out = []
    for c in text:
        if 0xDC80 <= ord(c) <= 0xDCFF:  # a byte that is not UTF-8, as os.fsdecode keeps it
            out.append(f"\\x{ord(c) - 0xDC00:02x}")
        elif unicodedata.category(c) in ("Cc", "Zl", "Zp", "Cs"):
            out.append(repr(c)[1:-1] if ord(c) < 0x100 else f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return "".join(out)


class MotionFileError(Exception):
    """A motion file could not be read or written; ``str()`` is the one line users see.

    Examples
    --------
    >>> err = MotionFileError("takes/walk.c3d", "truncated:\\n  the data section ends early")
    >>> str(err), err.path, err.problem
    ('takes/walk.c3d: truncated: the data section ends early', 'takes/walk.c3d', 'truncated: the data section ends early')
    """

    def __init__(self, path: str | os.PathLike[str], problem: str) -> None:
        self.path = os.fspath(path)
        self.problem = " ".join(str(problem).split())  # one line, whatever the cause said
        super().__init__(f"{printable(self.path)}: {self.problem}")


class OutputExists(MotionFileError):
    """The output file exists (and ``--force`` was not given), or appeared while it was being
    written (another process wrote it): a batch counts such a file as skipped, not failed.

    Examples
    --------
    >>> err = OutputExists("out/walk.c3d", "output exists; pass --force to overwrite it")
    >>> isinstance(err, MotionFileError), str(err)
    (True, 'out/walk.c3d: output exists; pass --force to overwrite it')
    """
