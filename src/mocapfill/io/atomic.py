"""Atomic output: a file appears whole under its name or not at all.

Writers produce into a temporary file beside the target and rename it into place, so an
interrupted or failed write leaves neither a partial output nor a changed input.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator

from .errors import MotionFileError


def check_output_path(output: Path, inputs: tuple[Path, ...] = (), force: bool = False) -> None:
    """Refuse to overwrite an input, or an existing output without ``force``."""
    for src in inputs:
        if output.exists() and src.exists() and os.path.samefile(output, src):
            raise MotionFileError(output, "output is the input file; choose another output name")
    if output.exists() and not force:
        raise MotionFileError(output, "output exists; pass --force to overwrite it")
    if output.exists() and output.is_dir():
        raise MotionFileError(output, "output is a directory")
    parent = output.parent if str(output.parent) else Path(".")
    if not parent.is_dir():
        raise MotionFileError(output, f"folder {parent} does not exist")


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; on success rename it onto ``target``.

    On any exception the temporary file is removed and ``target`` is left as it was.
    """
    target = Path(target)
    # The temporary name keeps the target's suffix: ezc3d appends ".c3d" to any other name.
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=f".part{target.suffix}",
                                    dir=target.parent if str(target.parent) else ".")
    os.close(fd)
    tmp = Path(tmp_name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
