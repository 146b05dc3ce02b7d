"""Motion files in and out: one reader per format, chosen by the file's suffix.

``read_motion`` and ``write_motion`` are the only entry points the rest of mocapfill uses.
Every failure is a :class:`MotionFileError` naming the file and the problem in one line.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import Callable

from ..motion import Motion
from .atomic import atomic_path, check_output_path
from .errors import MotionFileError
from .inputs import check_input_file
from .labels import check_labels

READ_SUFFIXES = (".c3d", ".trc", ".csv", ".bvh", ".amc")
WRITE_SUFFIXES = (".c3d", ".trc", ".csv")


def _reader(suffix: str) -> Callable[..., Motion]:
    if suffix == ".c3d":
        from .c3d import read_c3d as reader
    elif suffix == ".trc":
        from .trc import read_trc as reader
    elif suffix == ".csv":
        from .csvfile import read_csv as reader
    elif suffix == ".bvh":
        from .bvh import read_bvh as reader
    elif suffix == ".amc":
        from .amc import read_amc as reader
    else:
        raise KeyError(suffix)
    return reader


def _writer(suffix: str):
    if suffix == ".c3d":
        from .c3d import write_c3d as writer
    elif suffix == ".trc":
        from .trc import write_trc as writer
    elif suffix == ".csv":
        from .csvfile import write_csv as writer
    else:
        raise KeyError(suffix)
    return writer


def find_takes(path: str | os.PathLike[str]) -> list[Path]:
    """The motion files a path names: itself if it is a file, else every file under the folder
    whose suffix mocapfill reads (``READ_SUFFIXES``, any case), in sorted order, hidden files
    (an atomic write's temporary ``.name.part`` among them) left out.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> for name in ("b.trc", "a.C3D", "notes.txt", ".a.part.c3d"):
    ...     _ = (folder / name).write_text("")
    >>> [p.name for p in find_takes(folder)]
    ['a.C3D', 'b.trc']
    >>> find_takes(folder / "b.trc") == [folder / "b.trc"]
    True
    """
    path = Path(path)
    if not path.is_dir():
        return [path]
    return sorted(f for f in path.rglob("*") if f.suffix.lower() in READ_SUFFIXES and f.is_file()
                  and not any(part.startswith(".") for part in f.relative_to(path).parts))


def read_motion(path: str | os.PathLike[str], **options) -> Motion:
    """Read a C3D, TRC, CSV, BVH or AMC file (``skeleton=`` names an AMC's ASF file).

    Options a format does not take are ignored, so callers can pass the same ones to all.
    Every value the file holds is kept, or the file is refused with a :class:`MotionFileError`
    whose one line names the file and the problem. The take's ``info["path"]`` is the path
    it was read from, as given (a fill's summary names the take by it).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path())
    >>> take.labels[:3], take.units, Path(take.info["path"]).name
    (('Male:LFWT', 'Male:RFWT', 'Male:LBWT'), 'mm', 'sample_jumpturn.c3d')
    >>> read_motion("no-such-take.c3d")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: no-such-take.c3d: no such file
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in READ_SUFFIXES:
        raise MotionFileError(path, f"unknown file type {path.suffix or '(no suffix)'!r}; "
                                    f"mocapfill reads {', '.join(READ_SUFFIXES)}")
    check_input_file(path, "motion file")
    accepted = {".bvh": ("units",), ".amc": ("skeleton", "rate")}.get(suffix, ())
    kwargs = {k: v for k, v in options.items() if k in accepted and v is not None}
    try:
        motion = _reader(suffix)(path, **kwargs)
    except MotionFileError:
        raise
    except (OSError, ValueError, IndexError, KeyError, TypeError, OverflowError, MemoryError) as exc:
        raise MotionFileError(path, f"cannot read {suffix[1:].upper()} file ({type(exc).__name__}: {exc})") from None
    return replace(motion, info={**motion.info, "path": str(path)})


def write_motion(motion: Motion, path: str | os.PathLike[str], force: bool = False,
                 inputs: tuple[str | os.PathLike[str], ...] = ()) -> list[str]:
    """Write ``motion`` atomically in the format ``path``'s suffix names.

    Refuses to overwrite an existing file without ``force`` (also one that appears while
    writing) and never writes over an input.
    Returns notes about anything that could not be kept exactly (empty when all was kept).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> take = read_motion(sample_path())
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "take.trc"
    >>> write_motion(take, out)
    ['C3D analog channels, events and parameters have no place in TRC and are not written']
    >>> read_motion(out).n_frames
    480
    >>> write_motion(take, out)
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.OutputExists: ...take.trc: output exists; pass --force to overwrite it
    """
    path = Path(path)
    suffix = path.suffix.lower()
    check_output_path(path, tuple(Path(p) for p in inputs), force, WRITE_SUFFIXES)
    check_labels(motion, path)
    notes: list[str] = []
    if motion.source is not None and suffix != f".{motion.info.get('format', '')}":
        fmt = motion.info.get("format", "?").upper()
        if fmt == "C3D":
            notes.append("C3D analog channels, events and parameters have no place in "
                         f"{suffix[1:].upper()} and are not written")
    try:
        with atomic_path(path, overwrite=force) as tmp:
            notes += _writer(suffix)(motion, tmp, path)
    except MotionFileError as exc:
        if exc.path == str(path) or Path(exc.path).parent != path.parent:
            raise
        raise MotionFileError(path, exc.problem) from None  # name the output, not its temporary file
    except OSError as exc:
        raise MotionFileError(path, f"cannot write ({exc.strerror or exc})") from None
    return notes


__all__ = ["MotionFileError", "check_labels", "find_takes", "read_motion", "write_motion", "READ_SUFFIXES", "WRITE_SUFFIXES"]
