"""Helpers shared by the text formats (TRC, CSV): reading lines safely, writing numbers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import MotionFileError

_MAX_TEXT_BYTES = 2 << 30


def read_text_lines(path: Path) -> list[str]:
    """The file's lines; a clear error for empty, binary or undecodable files."""
    size = path.stat().st_size
    if size == 0:
        raise MotionFileError(path, "file is empty")
    if size > _MAX_TEXT_BYTES:
        raise MotionFileError(path, f"file is too large for a text motion file ({size} bytes)")
    data = path.read_bytes()
    if b"\x00" in data[:65536]:
        raise MotionFileError(path, "not a text file (binary content)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return text.splitlines()


def parse_float(token: str) -> float:
    """A number cell; empty or non-numeric cells are missing (NaN)."""
    token = token.strip()
    if not token:
        return math.nan
    try:
        return float(token)
    except ValueError:
        return math.nan


def format_number(value: float) -> str:
    """Shortest text that reads back as exactly ``value``; empty for a missing sample."""
    if not math.isfinite(value):
        return ""
    return np.format_float_positional(value, unique=True, trim="-")


def format_row(values: np.ndarray) -> list[str]:
    return [format_number(v) for v in values.tolist()]
