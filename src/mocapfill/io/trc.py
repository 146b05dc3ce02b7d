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
from .errors import MotionFileError
from .text import format_number, format_row, parse_float, read_text_lines


@dataclass(frozen=True)
class TRCSource:
    header: dict[str, str]
    frame_numbers: tuple[str, ...]
    times: tuple[str, ...]


_HEADER_KEYS = (
    "DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units",
    "OrigDataRate", "OrigDataStartFrame", "OrigNumFrames",
)


def read_trc(path: str | os.PathLike[str]) -> Motion:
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
    try:
        n_markers = int(float(header.get("NumMarkers", "0")))
    except ValueError:
        raise MotionFileError(path, "TRC header has no valid NumMarkers") from None
    label_cells = lines[3].rstrip("\r\n").split("\t")
    if len(label_cells) < 2 or not label_cells[0].strip().lower().startswith("frame"):
        raise MotionFileError(path, "not a TRC file (no Frame#/Time label line)")
    labels = [c.strip() for c in label_cells[2::3]]
    labels = [lab for lab in labels if lab] if n_markers == 0 else labels[:n_markers]
    if n_markers and len(labels) < n_markers:
        labels += [f"*{i}" for i in range(len(labels), n_markers)]
    n = len(labels)
    rows: list[list[float]] = []
    frames: list[str] = []
    times: list[str] = []
    for line in lines[5:]:
        if not line.strip():
            continue
        cells = line.rstrip("\r\n").split("\t")
        if len(cells) < 2:
            raise MotionFileError(path, f"truncated data row {len(rows) + 1}")
        frames.append(cells[0].strip())
        times.append(cells[1].strip())
        coords = [parse_float(c) for c in cells[2 : 2 + 3 * n]]
        coords += [float("nan")] * (3 * n - len(coords))
        rows.append(coords)
    if not rows and n == 0:
        raise MotionFileError(path, "TRC file holds no markers and no frames")
    pos = np.array(rows, dtype=np.float64).reshape(len(rows), n, 3) if rows else np.zeros((0, n, 3))
    pos[~np.isfinite(pos).all(axis=2)] = np.nan
    unit_text = header.get("Units", "mm")
    units = normalise_units(unit_text)
    info: dict = {"format": "trc"}
    if units is None:
        info["note"] = f"Units {unit_text!r} is not a length unit; assumed mm"
        units = "mm"
    try:
        first = int(float(frames[0])) if frames else 1
    except ValueError:
        first = 1
    return Motion(
        positions=pos, labels=tuple(labels), rate=rate, units=units, first_frame=first,
        source=TRCSource(header, tuple(frames), tuple(times)), info=info,
    )


def write_trc(motion: Motion, target: Path, final: Path) -> list[str]:
    src = motion.source if isinstance(motion.source, TRCSource) else None
    header = {k: "" for k in _HEADER_KEYS}
    if src is not None:
        header.update(src.header)
    rate = format_number(motion.rate)
    header.update({"NumFrames": str(motion.n_frames), "NumMarkers": str(motion.n_points), "Units": motion.units})
    if src is None:
        header.update({"DataRate": rate, "CameraRate": rate, "OrigDataRate": rate,
                       "OrigDataStartFrame": str(motion.first_frame), "OrigNumFrames": str(motion.n_frames)})
    keep_index = src is not None and len(src.frame_numbers) == motion.n_frames
    with open(target, "w", newline="\n", encoding="utf-8") as fh:
        fh.write(f"PathFileType\t4\t(X/Y/Z)\t{final.name}\n")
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
            fh.write(frame + "\t" + time + "\t" + "\t".join(format_row(flat[f])) + "\n")
    return []
