"""TRC (Motion Analysis / OpenSim) marker files.

Layout: a ``PathFileType`` line, a line of header names (DataRate, CameraRate, NumFrames,
NumMarkers, Units, OrigDataRate, OrigDataStartFrame, OrigNumFrames) and their values, a line
of marker labels (each over three columns), a line of X1 Y1 Z1 ..., then one row per frame:
frame number, time, coordinates. Empty cells are missing samples.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..motion import Motion, normalise_units
from .errors import MotionFileError, printable
from .text import CellError, cell_problem, check_whole_samples, ends_with_newline, format_number, format_row, parse_float, read_text_lines


@dataclass(frozen=True)
class TRCSource:
    """What a TRC write-back keeps from the file read: its header values and its frame and time cells.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "take.trc"
    >>> take = Motion(np.ones((2, 1, 3)), ("LSHO",), rate=100.0)
    >>> write_trc(take, path, path)
    []
    >>> src = read_trc(path).source
    >>> src.header["DataRate"], src.frame_numbers, src.times
    ('100', ('1', '2'), ('0', '0.01'))
    """
    header: dict[str, str]
    frame_numbers: tuple[str, ...]
    times: tuple[str, ...]


_HEADER_KEYS = (
    "DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units",
    "OrigDataRate", "OrigDataStartFrame", "OrigNumFrames",
)


def _count(path: Path, header: dict[str, str], key: str) -> int | None:
    """A declared count (NumFrames, NumMarkers): None when absent, a refusal when garbled."""
    text = header.get(key, "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise MotionFileError(path, f"TRC header {key} is {text!r}, not a count") from None
    if not (np.isfinite(value) and value >= 0 and value == int(value)):
        raise MotionFileError(path, f"TRC header {key} is {text!r}, not a count")
    return int(value)


def read_trc(path: str | os.PathLike[str]) -> Motion:
    """Read a TRC file, keeping every value it holds or refusing it.

    The marker count is the widest of what the header declares (NumMarkers), what the label
    line names and what the data rows hold: Motion Analysis writers leave trailing empty
    cells off a row, and some files hold more markers than they declare or name (markers
    without a name are kept as unlabelled points ``*<n>``, and a note says so). A file
    holding fewer frames than NumFrames, or whose last row is cut short, is refused as
    truncated; a cell that is not a number refuses the file rather than becoming a gap.

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "take.trc"
    >>> _ = path.write_text(
    ...     "PathFileType\\t4\\t(X/Y/Z)\\ttake.trc\\n"
    ...     "DataRate\\tCameraRate\\tNumFrames\\tNumMarkers\\tUnits\\n"
    ...     "100\\t100\\t2\\t1\\tmm\\n"
    ...     "Frame#\\tTime\\tLSHO\\n"
    ...     "\\t\\tX1\\tY1\\tZ1\\n"
    ...     "1\\t0\\t1\\t2\\t3\\n"
    ...     "2\\t0.01\\t\\t\\t\\n")
    >>> take = read_trc(path)
    >>> take.labels, take.rate, take.units, take.missing.tolist()
    (('LSHO',), 100.0, 'mm', [[False], [True]])
    """
    path = Path(path)
    lines = read_text_lines(path)
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise MotionFileError(path, "not a TRC file (no PathFileType header line)")
    names = lines[1].rstrip("\r\n").split("\t")
    values = lines[2].rstrip("\r\n").split("\t")
    header = {n.strip(): v.strip() for n, v in zip(names, values) if n.strip()}
    try:
        rate = float(header.get("DataRate") or header.get("CameraRate") or "nan")
    except ValueError:
        rate = float("nan")
    if not np.isfinite(rate) or rate <= 0:
        raise MotionFileError(path, "TRC header gives no valid DataRate")
    declared_markers = _count(path, header, "NumMarkers")
    declared_frames = _count(path, header, "NumFrames")
    label_cells = lines[3].rstrip("\r\n").split("\t")
    if len(label_cells) < 2 or not label_cells[0].strip().lower().startswith("frame"):
        raise MotionFileError(path, "not a TRC file (no Frame#/Time label line)")
    named = [c.strip() for c in label_cells[2::3]]
    while named and not named[-1]:
        named.pop()
    frames: list[str] = []
    times: list[str] = []
    cells_per_row: list[list[str]] = []
    width = 0  # markers the widest row holds (trailing empty cells do not count)
    for line in lines[5:]:
        if not line.strip():
            continue
        cells = line.rstrip("\r\n").split("\t")
        if len(cells) < 2:
            raise MotionFileError(path, f"truncated data row {len(cells_per_row) + 1} (no frame and time cells)")
        coords = cells[2:]
        while coords and not coords[-1].strip():
            coords.pop()
        width = max(width, -(-len(coords) // 3))
        frames.append(cells[0].strip())
        times.append(cells[1].strip())
        cells_per_row.append(coords)
    n = max(width, len(named))  # declared markers that are neither named nor held have no values
    notes = []
    if declared_markers is not None and declared_markers != n:
        notes.append(f"header declares {declared_markers} markers (NumMarkers), the file names "
                     f"{len(named)} and its rows hold {width}; all {n} are read")
    if n > len(named):
        notes.append(f"markers {len(named) + 1}-{n} have no name in the label line and are read as "
                     "unlabelled points")
    if declared_frames is not None and len(frames) < declared_frames:
        raise MotionFileError(path, f"truncated: the file holds {len(frames)} of the {declared_frames} "
                                    "frames its header declares (NumFrames)")
    if declared_frames is not None and len(frames) > declared_frames:
        notes.append(f"header declares {declared_frames} frames (NumFrames), the file holds "
                     f"{len(frames)}; all are read")
    if cells_per_row and not ends_with_newline(path) and len(cells_per_row[-1]) < 3 * width:
        raise MotionFileError(path, f"truncated: the last row (frame {frames[-1] or len(frames)}) "
                                    "is cut short")
    if not cells_per_row and n == 0:
        raise MotionFileError(path, "TRC file holds no markers and no frames")
    pos = np.full((len(cells_per_row), 3 * n), np.nan)
    for r, coords in enumerate(cells_per_row):
        for c, token in enumerate(coords):
            try:
                pos[r, c] = parse_float(token)
            except CellError as exc:
                raise cell_problem(path, f"row {r + 1} (frame {frames[r]}), column {c + 3}", exc.token) from None
    pos = pos.reshape(len(cells_per_row), n, 3)
    labels = named + [f"*{i + 1}" for i in range(len(named), n)]
    check_whole_samples(path, pos, labels, lambda r: f"row {r + 1} (frame {frames[r]})")
    unit_text = header.get("Units", "mm")
    units = normalise_units(unit_text)
    info: dict = {"format": "trc"}
    if units is None:
        notes.append(f"Units {unit_text!r} is not a length unit; assumed mm")
        units = "mm"
    if notes:
        info["note"] = "; ".join(notes)
    try:
        first = int(float(frames[0])) if frames else 1
    except (ValueError, OverflowError):
        first = 1
    return Motion(
        positions=pos, labels=tuple(labels), rate=rate, units=units, first_frame=first,
        source=TRCSource(header, tuple(frames), tuple(times)), info=info,
    )


def write_trc(motion: Motion, target: Path, final: Path) -> list[str]:
    """Write ``motion`` as a TRC file to ``target`` (a temporary path; the caller moves it to ``final``).

    Examples
    --------
    >>> import tempfile
    >>> path = Path(tempfile.mkdtemp()) / "take.trc"
    >>> pos = np.arange(6.0).reshape(2, 1, 3)
    >>> pos[1] = np.nan
    >>> write_trc(Motion(pos, ("LSHO",), rate=100.0), path, path)
    []
    >>> print(path.read_text().splitlines()[-2:])  # a missing sample's cells left empty, each ended by a tab
    ['1\\t0\\t0\\t1\\t2\\t', '2\\t0.01\\t\\t\\t\\t']
    """
    src = motion.source if isinstance(motion.source, TRCSource) else None
    header = {k: "" for k in _HEADER_KEYS}
    if src is not None:
        header.update(src.header)
    rate = format_number(motion.rate)
    header.update({"NumFrames": str(motion.n_frames), "NumMarkers": str(motion.n_points), "Units": motion.units})
    derived = {"DataRate": rate, "CameraRate": rate, "OrigDataRate": rate,
               "OrigDataStartFrame": str(motion.first_frame), "OrigNumFrames": str(motion.n_frames)}
    for key, value in derived.items():  # a value the source left blank too: OpenSim's reader needs all eight
        if src is None or not header[key].strip():
            header[key] = value
    keep_index = src is not None and len(src.frame_numbers) == motion.n_frames
    with open(target, "w", newline="\n", encoding="utf-8") as fh:
        fh.write(f"PathFileType\t4\t(X/Y/Z)\t{printable(final.name)}\n")
        fh.write("\t".join(header) + "\n")
        fh.write("\t".join(header[k] for k in header) + "\n")
        fh.write("Frame#\tTime\t" + "\t".join(f"{lab}\t\t" for lab in motion.labels) + "\n")
        fh.write("\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, motion.n_points + 1)) + "\n")
        fh.write("\n")
        flat = motion.positions.reshape(motion.n_frames, 3 * motion.n_points)
        for f in range(motion.n_frames):
            if keep_index:
                frame, time = src.frame_numbers[f], src.times[f]
            else:
                frame, time = str(motion.first_frame + f), format_number(round(f / motion.rate, 9))
            # every cell ends in a tab, as OpenSim's own writer ends them: its reader drops an empty
            # last cell, so a row whose last marker is missing would read one column short there
            fh.write(frame + "\t" + time + "\t" + "".join(c + "\t" for c in format_row(flat[f])) + "\n")
    return []
