"""The fitted models' JSON files (blend, online blend, uncertainty): written atomically, read
with one error naming the file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .atomic import atomic_path
from .errors import MotionFileError
from .inputs import check_input_file

#: The largest JSON file read (bytes): the shipped blend is 245 kB, most of it its card; a file
#: past this is not a fitted model, and reading it whole would hold it in memory several times.
MAX_JSON_BYTES = 16 * 2**20


def write_json(path: str | Path, data: Any, overwrite: bool = True) -> None:
    """``data`` as indented JSON to ``path``, atomically (a fitted model's file appears whole or not at all).

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "blend.json"
    >>> write_json(path, {"weights": [0.25, 0.75]})
    >>> read_json(path, "blend")
    {'weights': [0.25, 0.75]}
    """
    with atomic_path(path, overwrite=overwrite) as tmp:
        Path(tmp).write_text(json.dumps(data, indent=1) + "\n")


def _int(text: str) -> int | float:
    """A JSON integer; one past 64 bits as the float it stands for (inf past the float range),
    so that every reader's finiteness check sees it, not an OverflowError where it is used."""
    return int(text) if len(text) <= 18 else float(text)


def read_json(path: str | Path, what: str) -> Any:
    """The file's JSON; ValueError "PATH: cannot read WHAT (the problem)" if it cannot be: missing
    or unreadable, past :data:`MAX_JSON_BYTES`, not JSON, nested deeper than Python's parser
    recurses (``[`` * 100000 raised RecursionError), or a number past Python's digit limit.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "blend.json"
    >>> _ = path.write_text('{"weights": [1, 2]}')
    >>> read_json(path, "blend")
    {'weights': [1, 2]}
    >>> _ = path.write_text('{"weights": [1, 2]')
    >>> read_json(path, "blend")
    Traceback (most recent call last):
    ...
    ValueError: ...blend.json: cannot read blend (not JSON: Expecting ',' delimiter at line 1)
    """
    path = Path(path)
    try:
        check_input_file(path, what)  # a FIFO or a device would block or never end
    except MotionFileError as exc:
        raise ValueError(str(exc)) from None
    try:
        size = path.stat().st_size
        if size > MAX_JSON_BYTES:
            raise ValueError(f"{path}: cannot read {what} ({size} bytes; at most {MAX_JSON_BYTES} are read)")
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read {what} ({exc.__class__.__name__})") from None
    try:
        return json.loads(text, parse_int=_int)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: cannot read {what} (not JSON: {exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise ValueError(f"{path}: cannot read {what} (nested too deeply)") from None
    except ValueError:  # e.g. an integer of more digits than Python converts
        raise ValueError(f"{path}: cannot read {what} (a number out of range)") from None
