"""The fitted models' JSON files (blend, online blend, uncertainty): written atomically, read
with one error naming the file, and one envelope for all of them (:func:`write_model_json`,
:func:`read_model_json`): the format tag and the version first, then the model's own body,
whose validation stays with the model.

Examples
--------
>>> import tempfile, pathlib
>>> path = pathlib.Path(tempfile.mkdtemp()) / "m.json"
>>> write_model_json(path, "mocapfill-example", 1, {"weights": [0.5, 0.5]})
>>> print(path.read_text(), end="")
{
 "format": "mocapfill-example",
 "version": 1,
 "weights": [
  0.5,
  0.5
 ]
}
>>> read_model_json(path, "mocapfill-example", 1, "example file")
{'weights': [0.5, 0.5]}
>>> read_model_json(path, "mocapfill-example", 2, "example file")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
ValueError: ...m.json: example file version 1; this mocapfill reads version 2
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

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


def model_envelope(kind: str, version: int, body: Mapping) -> dict:
    """A fitted model's JSON: ``{"format": kind, "version": version, **body}``, the envelope
    first (``body`` may not hold either key).

    Examples
    --------
    >>> model_envelope("mocapfill-x", 2, {"weights": [1, 2]})
    {'format': 'mocapfill-x', 'version': 2, 'weights': [1, 2]}
    """
    if "format" in body or "version" in body:
        raise ValueError("a model's body holds neither 'format' nor 'version': the envelope does")
    return {"format": kind, "version": version, **body}


def model_body(data: Any, kind: str, version: int, what: str, source: str) -> dict:
    """The body of a fitted model's JSON ``data`` (the envelope taken off); ValueError naming
    ``source`` unless it is an object of format ``kind`` ("SOURCE: not a mocapfill WHAT") and of
    ``version`` ("SOURCE: WHAT version 1; this mocapfill reads version 2").

    Examples
    --------
    >>> model_body({"format": "mocapfill-x", "version": 1, "a": 1}, "mocapfill-x", 1, "x file", "f.json")
    {'a': 1}
    >>> model_body([1], "mocapfill-x", 1, "x file", "f.json")
    Traceback (most recent call last):
    ...
    ValueError: f.json: not a mocapfill x file
    """
    if not isinstance(data, Mapping) or data.get("format") != kind:
        raise ValueError(f"{source}: not a mocapfill {what}")
    if data.get("version") != version:
        raise ValueError(f"{source}: {what} version {data.get('version')!r}; this mocapfill reads version {version}")
    return {k: v for k, v in data.items() if k not in ("format", "version")}


def write_model_json(path: str | Path, kind: str, version: int, body: Mapping, overwrite: bool = True) -> None:
    """Write a fitted model: its envelope (:func:`model_envelope`) and ``body``, atomically.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "x.json"
    >>> write_model_json(path, "mocapfill-x", 1, {"a": 1})
    >>> read_model_json(path, "mocapfill-x", 1, "x file")
    {'a': 1}
    """
    write_json(path, model_envelope(kind, version, body), overwrite)


def read_model_json(path: str | Path, kind: str, version: int, what: str) -> dict:
    """The body of the fitted model in ``path`` (:func:`model_body`); ValueError naming the file
    if it cannot be read (:func:`read_json`) or is not a ``kind`` file of ``version``. Checking the
    body is the model's own.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "x.json"
    >>> write_model_json(path, "mocapfill-x", 1, {"a": 1})
    >>> read_model_json(path, "mocapfill-x", 2, "x file")
    Traceback (most recent call last):
    ...
    ValueError: ...x.json: x file version 1; this mocapfill reads version 2
    """
    return model_body(read_json(path, what), kind, version, what, str(path))
