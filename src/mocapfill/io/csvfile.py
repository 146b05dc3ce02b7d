"""CSV marker tables.

Read: an optional ``# units=mm rate=120`` comment line; a header row whose coordinate
columns are named ``<label>_X``, ``<label>_Y``, ``<label>_Z`` (also ``:X`` or `` X``), with
optional ``frame`` and ``time`` columns; or no header at all, 3·n numeric columns (labels
M1..Mn). Empty or ``NaN`` cells are missing; any other cell that is not a finite number
refuses the file. The frame rate comes from the
comment, else from the time column, else is assumed to be 120 Hz (CMU's rate) and reported
as assumed. Write: the comment line, ``frame,time,<label>_X,...`` and one row per frame
(a point without a label is written as ``*<index>``).
"""

from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path

import numpy as np

from ..motion import Motion, normalise_units
from .errors import MotionFileError
from .text import MISSING_TOKENS, CellError, cell_problem, check_whole_samples, format_number, format_row, parse_float, read_text_lines

DEFAULT_RATE = 120.0
_AXIS = re.compile(r"^(?P<label>.*?)[ _:.\-]?(?P<axis>[XYZxyz])$")


def _parse_comment(line: str) -> dict[str, str]:
    return dict(re.findall(r"(\w+)\s*=\s*([^\s,;]+)", line))


def read_csv(path: str | os.PathLike[str]) -> Motion:
    """Read a CSV marker table, keeping every value it holds or refusing it.

    Refused: a header naming a column twice (which copy is the marker?), a row with cells
    beyond the header's columns, a headerless table whose widest row is not 3 cells per
    marker, and a cell that is neither empty, ``NaN`` nor a finite number. A ``;``-separated
    table may use decimal commas (``1,5``), as spreadsheets in many locales write them.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "take.csv"
    >>> _ = path.write_text("frame,time,LSHO_X,LSHO_Y,LSHO_Z\\n1,0,1,2,3\\n2,0.01,,,\\n")
    >>> take = read_csv(path)
    >>> take.labels, take.rate, take.positions[:, 0].tolist()  # empty cells: a missing sample
    (('LSHO',), 100.0, [[1.0, 2.0, 3.0], [nan, nan, nan]])
    >>> _ = path.write_text("frame,time,LSHO_X,LSHO_Y,LSHO_Z\\n1,0,1,2,x\\n")
    >>> read_csv(path)
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...take.csv: ...'x', which is not a finite number (only an empty cell or NaN marks a missing sample)
    """
    path = Path(path)
    lines = read_text_lines(path)
    meta: dict[str, str] = {}
    body = []
    for line in lines:
        if line.lstrip().startswith("#"):
            meta.update(_parse_comment(line.lstrip()[1:]))
        elif line.strip():
            body.append(line)
    if not body:
        raise MotionFileError(path, "CSV file holds no rows")
    delimiter = ";" if body[0].count(";") > body[0].count(",") else ","
    decimal_comma = delimiter == ";"
    rows = list(csv.reader(io.StringIO("\n".join(body)), delimiter=delimiter))
    first = [c.strip() for c in rows[0]]
    numeric_header = all(c == "" or _is_number(c, decimal_comma) for c in first)
    if numeric_header:
        n_cols = max(_width(row) for row in rows)
        if n_cols == 0 or n_cols % 3:
            raise MotionFileError(path, f"headerless CSV needs 3 columns per marker, its widest row has {n_cols}")
        labels = [f"M{i + 1}" for i in range(n_cols // 3)]
        coord_cols = list(range(n_cols))
        time_col = None
        data_rows = rows
        first_row = 1
    else:
        while first and first[-1] == "":
            first.pop()
        labels, coord_cols, time_col = _columns_from_header(path, first)
        data_rows = rows[1:]
        first_row = 2
        for r, row in enumerate(data_rows):
            if _width(row) > len(first):
                raise MotionFileError(path, f"row {r + first_row} has {_width(row)} cells, the header names "
                                            f"{len(first)} columns")
    n = len(labels)
    values = np.full((len(data_rows), 3 * n), np.nan)
    times = []
    for r, row in enumerate(data_rows):
        try:
            for j, c in enumerate(coord_cols):
                if c < len(row):
                    values[r, j] = parse_float(row[c], decimal_comma)
            if time_col is not None and time_col < len(row):
                c = time_col
                times.append(parse_float(row[time_col], decimal_comma))
        except CellError as exc:
            raise cell_problem(path, f"row {r + first_row}, column {c + 1}", exc.token) from None
    pos = values.reshape(len(data_rows), n, 3)
    check_whole_samples(path, pos, labels, lambda r: f"row {r + first_row}")
    notes = []
    rate = _rate(meta, times)
    if rate is None:
        rate = DEFAULT_RATE
        notes.append(f"no frame rate in the file; assumed {DEFAULT_RATE:g} Hz")
    units = normalise_units(meta.get("units", "mm"))
    if units is None:
        notes.append(f"units {meta.get('units')!r} unknown; assumed mm")
        units = "mm"
    info: dict = {"format": "csv", **({"note": "; ".join(notes)} if notes else {})}
    return Motion(positions=pos, labels=tuple(labels), rate=rate, units=units, info=info)


def _width(row: list[str]) -> int:
    """Cells up to the last non-empty one: trailing empty cells hold no value."""
    n = len(row)
    while n and not row[n - 1].strip():
        n -= 1
    return n


def _is_number(text: str, decimal_comma: bool = False) -> bool:
    try:
        float(text.replace(",", ".") if decimal_comma else text)
        return True
    except ValueError:
        return text.lower() in MISSING_TOKENS


def _columns_from_header(path: Path, header: list[str]) -> tuple[list[str], list[int], int | None]:
    labels: list[str] = []
    cols: list[int] = []
    time_col = None
    pending: dict[str, dict[str, int]] = {}
    order: list[str] = []
    for j, name in enumerate(header):
        low = name.lower()
        if low in ("frame", "frame#", "frames", "index", ""):
            continue
        if low in ("time", "t", "time (s)", "time_s", "seconds"):
            if time_col is not None:
                raise MotionFileError(path, f"CSV header names a time column twice (columns {time_col + 1} and {j + 1})")
            time_col = j
            continue
        m = _AXIS.match(name)
        if not m or not m.group("label"):
            raise MotionFileError(path, f"CSV column {name!r} is not <label>_X/_Y/_Z, frame or time")
        lab = m.group("label")
        if lab not in pending:
            pending[lab] = {}
            order.append(lab)
        axis = m.group("axis").upper()
        if axis in pending[lab]:
            raise MotionFileError(path, f"CSV header names {lab!r} {axis} twice (columns {pending[lab][axis] + 1} "
                                        f"and {j + 1}); which one is the marker is not known")
        pending[lab][axis] = j
    for lab in order:
        axes = pending[lab]
        if set(axes) != {"X", "Y", "Z"}:
            raise MotionFileError(path, f"CSV marker {lab!r} lacks a coordinate column ({''.join(sorted(axes))} only)")
        labels.append(lab)
        cols.extend(axes[a] for a in "XYZ")
    if not labels:
        raise MotionFileError(path, "CSV header names no marker coordinate columns")
    return labels, cols, time_col


def _rate(meta: dict[str, str], times: list[float]) -> float | None:
    if "rate" in meta:
        try:
            r = float(meta["rate"])
            if np.isfinite(r) and r > 0:
                return r
        except ValueError:
            pass
    t = np.asarray(times, dtype=float)
    t = t[np.isfinite(t)]
    if t.size >= 2:
        step = np.median(np.diff(t))
        if step > 0:
            return float(round(1.0 / step, 6))
    return None


def write_csv(motion: Motion, target: Path, final: Path) -> list[str]:
    """Write ``motion`` as a CSV table to ``target`` (a temporary path; the caller moves it to ``final``).

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill.motion import Motion
    >>> take = Motion(np.arange(6.0).reshape(2, 1, 3), ("LSHO",), rate=100.0)
    >>> out = Path(tempfile.mkdtemp()) / "take.csv"
    >>> write_csv(take, out, out)
    []
    >>> print(out.read_text())
    # units=mm rate=100
    frame,time,LSHO_X,LSHO_Y,LSHO_Z
    1,0,0,1,2
    2,0.01,3,4,5
    >>> read_csv(out).positions.tolist() == take.positions.tolist()
    True
    """
    with open(target, "w", newline="", encoding="utf-8") as fh:
        fh.write(f"# units={motion.units} rate={format_number(motion.rate)}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["frame", "time"] + [f"{lab or f'*{i}'}_{a}" for i, lab in enumerate(motion.labels) for a in "XYZ"])
        flat = motion.positions.reshape(motion.n_frames, 3 * motion.n_points)
        for f in range(motion.n_frames):
            w.writerow([motion.first_frame + f, format_number(round(f / motion.rate, 9))] + format_row(flat[f]))
    return []
