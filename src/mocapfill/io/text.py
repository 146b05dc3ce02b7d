"""Helpers shared by the text formats (TRC, CSV, BVH, ASF/AMC): reading lines safely,
reading number cells strictly, writing numbers.

Strict because a cell that cannot be read is not a gap: a garbled number, a decimal comma
read as a separator or an overflowing exponent would otherwise become a missing sample
that a fill then invents. Only an empty cell or an explicit ``NaN`` is missing; anything
else that is not a finite number refuses the file, naming the row and column.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import MotionFileError

_MAX_TEXT_BYTES = 2 << 30
#: Cells that writers use for a missing sample (besides an empty cell).
MISSING_TOKENS = frozenset({"nan", "-nan", "+nan"})


def read_text_lines(path: Path) -> list[str]:
    """The file's lines; a clear error for empty, binary or undecodable files.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "take.trc").write_bytes(b"\\xef\\xbb\\xbfPathFileType\\t4\\r\\nDataRate\\n")
    >>> read_text_lines(folder / "take.trc")  # a byte-order mark dropped, any line end
    ['PathFileType\\t4', 'DataRate']
    >>> _ = (folder / "take.csv").write_bytes(b"\\x00\\x01")
    >>> read_text_lines(folder / "take.csv")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...take.csv: not a text file (binary content)
    """
    size = path.stat().st_size
    if size == 0:
        raise MotionFileError(path, "file is empty")
    if size > _MAX_TEXT_BYTES:
        raise MotionFileError(path, f"file is too large for a text motion file ({size} bytes)")
    data = path.read_bytes()
    if b"\x00" in data:
        raise MotionFileError(path, "not a text file (binary content)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return text.splitlines()


def ends_with_newline(path: Path) -> bool:
    """Whether the file's last byte ends a line: a text file cut short mid-row does not.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "take.csv"
    >>> _ = path.write_text("1,2,3\\n4,5")
    >>> ends_with_newline(path)
    False
    >>> _ = path.write_text("1,2,3\\n4,5,6\\n")
    >>> ends_with_newline(path)
    True
    """
    with open(path, "rb") as fh:
        fh.seek(0, 2)
        if fh.tell() == 0:
            return False
        fh.seek(-1, 2)
        return fh.read(1) in (b"\n", b"\r")


class CellError(ValueError):
    """A cell that is neither empty, ``NaN`` nor a finite number.

    Examples
    --------
    >>> try:
    ...     parse_float("1.2.3")
    ... except CellError as exc:
    ...     exc.token
    '1.2.3'
    """

    def __init__(self, token: str) -> None:
        self.token = token
        super().__init__(token)


def parse_float(token: str, decimal_comma: bool = False) -> float:
    """A number cell: NaN for an empty or ``NaN`` cell (a missing sample), the value for a
    finite number; :class:`CellError` for anything else (text, ``inf``, an overflow).

    Examples
    --------
    >>> parse_float("1.5"), parse_float(""), parse_float("NaN"), parse_float("1,5", decimal_comma=True)
    (1.5, nan, nan, 1.5)
    >>> parse_float("inf")
    Traceback (most recent call last):
    ...
    mocapfill.io.text.CellError: inf
    """
    text = token.strip()
    if not text or text.lower() in MISSING_TOKENS:
        return math.nan
    if decimal_comma:
        text = text.replace(",", ".")
    try:
        value = float(text)
    except ValueError:
        raise CellError(token.strip()) from None
    if not math.isfinite(value):
        raise CellError(token.strip())
    return value


def cell_problem(path: Path, where: str, token: str) -> MotionFileError:
    """The one-line refusal for an unreadable cell.

    Examples
    --------
    >>> print(cell_problem(Path("walk.trc"), "row 12, column 5", "1e999"))
    walk.trc: row 12, column 5 holds '1e999', which is not a finite number (only an empty cell or NaN marks a missing sample)
    """
    shown = token if len(token) <= 40 else token[:37] + "..."
    return MotionFileError(path, f"{where} holds {shown!r}, which is not a finite number "
                                 "(only an empty cell or NaN marks a missing sample)")


def check_whole_samples(path: Path, pos: np.ndarray, labels: list[str], row_name) -> None:
    """Refuse a sample with some coordinates but not all (frames, points, 3): a position
    needs all three, and dropping the others would lose values the file holds.

    Examples
    --------
    >>> pos = np.array([[[1.0, 2.0, 3.0], [4.0, np.nan, 6.0]]])
    >>> check_whole_samples(Path("walk.csv"), pos, ["LSHO", "RSHO"], lambda f: f"row {f + 2}")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: walk.csv: row 2: marker 'RSHO' has 2 of its 3 coordinates (a missing sample leaves all three empty)
    >>> check_whole_samples(Path("walk.csv"), pos[:, :1], ["LSHO"], str)  # whole samples: fine
    """
    finite = np.isfinite(pos)
    partial = finite.any(axis=2) & ~finite.all(axis=2)
    if partial.any():
        f, p = (int(i[0]) for i in np.nonzero(partial))
        raise MotionFileError(path, f"{row_name(f)}: marker {labels[p]!r} has {int(finite[f, p].sum())} of its "
                                    "3 coordinates (a missing sample leaves all three empty)")


def format_number(value: float) -> str:
    """Shortest text that reads back as exactly ``value``; empty for a missing sample.

    Examples
    --------
    >>> format_number(0.1), format_number(120.0), format_number(1e-7), format_number(float("nan"))
    ('0.1', '120', '0.0000001', '')
    >>> float(format_number(1 / 3)) == 1 / 3
    True
    """
    if not math.isfinite(value):
        return ""
    return np.format_float_positional(value, unique=True, trim="-")


def format_row(values: np.ndarray) -> list[str]:
    """The cells of one row of values, each as :func:`format_number` writes it (empty where missing).

    Examples
    --------
    >>> format_row(np.array([1.0, 2.5, np.nan]))
    ['1', '2.5', '']
    """
    return [format_number(v) for v in values.tolist()]
