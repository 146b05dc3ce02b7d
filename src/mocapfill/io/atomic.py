"""Atomic output: a file appears whole under its name or not at all.

Writers produce into a temporary file beside the target and move it into place, so an
interrupted or failed write leaves neither a partial output nor a changed input. Without
``overwrite`` the move is a hard link, which the file system refuses when the name exists:
of two fills racing for the same new output, one writes it and the other is refused, and
nothing is overwritten that appeared after the first check.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from pathlib import Path
from typing import Iterator

from .errors import MotionFileError, OutputExists, printable


def _folder(output: Path) -> Path:
    return output.parent if str(output.parent) else Path(".")


#: the bytes of a target's name kept in its temporary file's name: with the random part and the
#: ``.part`` suffix, a temporary name stays within the 255 bytes file systems allow a name
STEM_BYTES = 200


def temporary_prefix(target: Path) -> str:
    """The start of the hidden temporary names of ``target``'s atomic write (``.STEM.``, the
    stem cut to :data:`STEM_BYTES` bytes), which :func:`atomic_path` makes and a batch sweeps
    up after a killed fill.

    Examples
    --------
    >>> temporary_prefix(Path("out/walk.c3d"))
    '.walk.'
    >>> len(os.fsencode(temporary_prefix(Path("x" * 250 + ".c3d"))))
    202
    """
    stem = os.fsencode(target.stem)[:STEM_BYTES]
    return "." + os.fsdecode(stem) + "."


def check_output_path(output: Path, inputs: tuple[Path, ...] = (), force: bool = False,
                      suffixes: tuple[str, ...] = ()) -> None:
    """Refuse, before any work, an output that could not be written: an input, an existing
    file without ``force``, a directory, a symbolic link to nothing, a suffix not in
    ``suffixes`` (when given), a name too long for the file system, a folder that is missing
    or that this process cannot create files in.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> check_output_path(folder / "walk.trc")  # a new file in a writable folder: fine
    >>> check_output_path(folder / "walk.bvh", suffixes=(".c3d", ".trc", ".csv"))
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...walk.bvh: cannot write '.bvh' files; mocapfill writes .c3d, .trc, .csv
    >>> _ = (folder / "walk.trc").write_text("")
    >>> check_output_path(folder / "walk.trc")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.OutputExists: ...walk.trc: output exists; pass --force to overwrite it
    >>> check_output_path(folder / "walk.trc", force=True)
    """
    if suffixes and output.suffix.lower() not in suffixes:
        raise MotionFileError(output, f"cannot write {output.suffix or '(no suffix)'!r} files; "
                                      f"mocapfill writes {', '.join(suffixes)}")
    try:
        exists = output.exists()
        for src in inputs:
            if exists and src.exists() and os.path.samefile(output, src):
                raise MotionFileError(output, "output is an input file of this command; choose another output name")
        if exists and output.is_dir():
            raise MotionFileError(output, "output is a directory")
        if not exists and output.is_symlink():
            raise MotionFileError(output, f"output is a symbolic link to {os.readlink(output)}, which does not "
                                          "exist; remove the link or choose another name")
        if exists and not force:
            raise OutputExists(output, "output exists; pass --force to overwrite it")
        parent = _folder(output)
        if not parent.is_dir():
            raise MotionFileError(output, f"folder {printable(str(parent))} does not exist")
        if len(os.fsencode(output.name)) > 255:
            raise OSError(errno.ENAMETOOLONG, os.strerror(errno.ENAMETOOLONG))
    except OSError as exc:
        raise MotionFileError(output, f"cannot be written ({exc.strerror or exc})") from None
    try:  # the one sure test of writability (permissions, read-only mounts, quotas)
        fd, probe = tempfile.mkstemp(prefix=temporary_prefix(output), suffix=f".part{output.suffix}", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise MotionFileError(output, f"cannot write in folder {printable(str(parent))} "
                                      f"({exc.strerror or exc})") from None


def _place(tmp: Path, target: Path, overwrite: bool) -> None:
    if overwrite:
        os.replace(tmp, target)
        return
    try:
        os.link(tmp, target)
    except FileExistsError:
        raise OutputExists(target, "output exists (written meanwhile by another process); "
                                   "pass --force to overwrite it") from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EXDEV, errno.EMLINK):
            raise
        # a file system without hard links: the check and the move are as close as they can be
        if target.exists():
            raise OutputExists(target, "output exists; pass --force to overwrite it") from None
        os.replace(tmp, target)
        return
    os.unlink(tmp)


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str], overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; on success move it onto ``target``
    (refusing, without ``overwrite``, if ``target`` exists by then).

    On any exception, an interrupt or a termination signal included (the command line turns
    SIGTERM into one), the temporary file is removed and ``target`` is left as it was.

    Examples
    --------
    >>> import tempfile
    >>> target = Path(tempfile.mkdtemp()) / "out.txt"
    >>> with atomic_path(target) as tmp:
    ...     _ = tmp.write_text("whole")
    ...     target.exists()  # nothing under the name until the block ends
    False
    >>> target.read_text()
    'whole'
    >>> with atomic_path(target) as tmp:
    ...     _ = tmp.write_text("half")
    ...     raise RuntimeError("the writer failed")  # or an interrupt, a signal
    Traceback (most recent call last):
    ...
    RuntimeError: the writer failed
    >>> target.read_text(), sorted(p.name for p in target.parent.iterdir())
    ('whole', ['out.txt'])
    """
    target = Path(target)
    # The temporary name keeps the target's suffix: some writers append their own otherwise.
    fd, tmp_name = tempfile.mkstemp(prefix=temporary_prefix(target), suffix=f".part{target.suffix}",
                                    dir=_folder(target))
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        _place(tmp, target, overwrite)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def write_text(target: str | os.PathLike[str], text: str, overwrite: bool = True) -> None:
    """``text`` to ``target`` as UTF-8 (a take's labels may be any text), atomically; a
    MotionFileError naming ``target`` if it cannot be written.

    Examples
    --------
    >>> import tempfile
    >>> target = Path(tempfile.mkdtemp()) / "notes.txt"
    >>> write_text(target, "Gemäß LSHO\\n")
    >>> target.read_text(encoding="utf-8")
    'Gemäß LSHO\\n'
    >>> write_text(target, "again", overwrite=False)
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.OutputExists: ...notes.txt: output exists (written meanwhile by another process); pass --force to overwrite it
    """
    try:
        with atomic_path(target, overwrite=overwrite) as tmp:
            tmp.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise MotionFileError(target, f"cannot write ({exc.strerror or exc})") from None


@contextlib.contextmanager
def all_or_none() -> Iterator[list[Path]]:
    """Several outputs of one command as one: the caller makes every output's content first,
    then writes each atomically and adds its path to the yielded list once it is in place. If
    anything fails before the last is written (a write refused, a full disk, an interrupt), the
    ones already in place are removed, so that the command leaves all its outputs or none (one
    that replaced a file, with --force, leaves that file gone rather than half a set).

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> try:
    ...     with all_or_none() as placed:
    ...         write_text(folder / "a.txt", "a")
    ...         placed.append(folder / "a.txt")
    ...         raise OSError("disk full")
    ... except OSError as exc:
    ...     print(exc)
    disk full
    >>> list(folder.iterdir())  # the one written before the failure is gone too
    []
    """
    placed: list[Path] = []
    try:
        yield placed
    except BaseException:
        for path in placed:
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
        raise
