"""The fitted models' JSON files (blend, online blend, uncertainty): written atomically, read
with one error naming the file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .atomic import atomic_path


def write_json(path: str | Path, data: Any, overwrite: bool = True) -> None:
    with atomic_path(path, overwrite=overwrite) as tmp:
        Path(tmp).write_text(json.dumps(data, indent=1) + "\n")


def read_json(path: str | Path, what: str) -> Any:
    """The file's JSON; ValueError "PATH: cannot read WHAT (the error's kind)" if it cannot be."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read {what} ({exc.__class__.__name__})") from None
