"""C3D in and out, keeping everything but the filled samples as it was.

Reading uses mocapfill's own parser of the C3D layout (:mod:`.c3d_format`): it checks every
length against the file before allocating and reads Intel, DEC and MIPS files alike, where
ezc3d crashes, churns or misreads (see that module). Writing back over a C3D source copies the
source file's bytes and changes only the point samples whose value differs: filled samples get
the new position and residual 0 (and a gap left that the source stored as zeros with a residual
of 0 or more gets residual -1, so that ezc3d and the readers built on it read it missing, not a
point at the origin), so the parameter section, analog channels, events, unlabelled points,
point order and labels stay byte for byte as they were. A C3D made from
another format is built here too (:func:`.c3d_build.build_c3d`): ezc3d 1.7 writes a take of
more than 65 535 frames with a frame count that it and other readers take as 65 535.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..motion import Motion, normalise_units
from .c3d_build import build_c3d
from .c3d_format import Layout, marked_missing, patch_points, read_layout, read_points
from .c3d_numbers import C3DFormatError
from .c3d_parameters import first_number, strings
from .errors import MotionFileError


@dataclass(frozen=True)
class C3DSource:
    """What a write-back needs: the file to copy everything else from, and how it was.

    Examples
    --------
    >>> from mocapfill import sample_path
    >>> take = read_c3d(sample_path())
    >>> src = take.source
    >>> isinstance(src, C3DSource), src.units, src.missing.shape, len(src.sha256)
    (True, 'mm', (480, 41), 64)
    """

    path: str
    sha256: str
    missing: np.ndarray  # (frames, points) bool, as read
    layout: Layout
    units: str  # the file's unit: a motion converted since is converted back on writing


def _contents(path: Path, blob: bytes):
    if not blob:
        raise MotionFileError(path, "file is empty")
    try:
        contents = read_layout(blob)
        xyz, missing = read_points(blob, contents.layout)
    except C3DFormatError as exc:
        raise MotionFileError(path, str(exc)) from None
    return contents, xyz, missing


def _point_labels(params: dict, n_points: int) -> list[str]:
    labels: list[str] = []
    for key in ["LABELS"] + [f"LABELS{i}" for i in range(2, 100)]:
        if ("POINT", key) not in params and key != "LABELS":
            break
        labels.extend(s.strip() for s in strings(params, "POINT", key))
    labels = labels[:n_points]
    labels += [f"*{i}" for i in range(len(labels), n_points)]
    return labels


def _point_kinds(params: dict, labels: list[str]) -> tuple[str, ...]:
    special = {}
    for group_param, kind in (("ANGLES", "angle"), ("FORCES", "force"), ("MOMENTS", "moment"), ("POWERS", "power")):
        for lab in strings(params, "POINT", group_param):
            special.setdefault(lab.strip(), kind)
    kinds = []
    for lab in labels:
        if lab in special:
            kinds.append(special[lab])
        elif lab.rsplit(":", 1)[-1].strip() == "" or lab.rsplit(":", 1)[-1].startswith("*"):
            kinds.append("unlabelled")
        else:
            kinds.append("marker")
    return tuple(kinds)


def read_c3d(path: str | os.PathLike[str]) -> Motion:
    """A C3D file (Intel, DEC or MIPS; float or integer storage) as a Motion that can be written back.

    Examples
    --------
    >>> from mocapfill import sample_path
    >>> take = read_c3d(sample_path())
    >>> take.positions.shape, take.rate, take.units, take.labels[0]
    ((480, 41, 3), 120.0, 'mm', 'Male:LFWT')
    >>> take.info["processor"], take.info["storage"]
    ('Intel', 'float')
    """
    path = Path(path)
    blob = path.read_bytes()
    contents, xyz, missing = _contents(path, blob)
    layout, params = contents.layout, contents.parameters
    if layout.rate <= 0:
        raise MotionFileError(path, "C3D file gives no point frame rate (POINT:RATE and the header rate are 0)")
    unit_values = strings(params, "POINT", "UNITS")
    unit_text = unit_values[0] if unit_values else ""
    units = normalise_units(unit_text)
    notes = list(contents.notes)
    if units is None:
        notes.append(f"POINT:UNITS {unit_text!r} is not a length unit; assumed mm")
        units = "mm"
    info: dict = {"format": "c3d", "processor": layout.processor,
                  "storage": "integer" if layout.integer else "float",
                  "analog_channels": int(first_number(params, "ANALOG", "USED") or 0)}
    if notes:
        info["note"] = "; ".join(notes)
    labels = _point_labels(params, layout.n_points)
    source = C3DSource(str(path.resolve()), hashlib.sha256(blob).hexdigest(), missing.copy(), layout, units)
    return Motion(
        positions=xyz,
        labels=tuple(labels),
        rate=layout.rate,
        units=units,
        kinds=_point_kinds(params, labels),
        first_frame=layout.first_frame,
        source=source,
        info=info,
    )


def write_c3d(motion: Motion, target: Path, final: Path) -> list[str]:
    """Write ``motion`` to ``target`` (a temporary path; the caller renames it into place).

    Returns warnings about anything that could not be written back exactly.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill import sample_path
    >>> take = read_c3d(sample_path())
    >>> pos = take.positions.copy()
    >>> pos[10, 0] += 1.0  # one changed sample
    >>> out = Path(tempfile.mkdtemp()) / "out.c3d"
    >>> write_c3d(take.with_positions(pos), out, out)
    []
    >>> before, after = Path(sample_path()).read_bytes(), out.read_bytes()
    >>> len(before) == len(after), sum(a != b for a, b in zip(before, after)) <= 8  # only that sample's words
    (True, True)
    >>> float(read_c3d(out).positions[10, 0, 0] - take.positions[10, 0, 0])
    1.0
    """
    src = motion.source if isinstance(motion.source, C3DSource) else None
    if src is not None:
        return _write_back(motion, src, target)
    try:
        blob = build_c3d(motion.positions, list(motion.labels), motion.rate, motion.units, motion.first_frame)
    except C3DFormatError as exc:
        raise MotionFileError(final, str(exc)) from None
    target.write_bytes(blob)
    return []


def _write_back(motion: Motion, src: C3DSource, target: Path) -> list[str]:
    src_path = Path(src.path)
    blob = src_path.read_bytes() if src_path.exists() else b""
    if hashlib.sha256(blob).hexdigest() != src.sha256:
        raise MotionFileError(src_path, "the input file changed since it was read; read it again")
    layout = src.layout
    if (motion.n_frames, motion.n_points) != (layout.n_frames, layout.n_points):
        raise MotionFileError(target, "the motion no longer matches its source C3D (points or frames changed)")
    old, _ = read_points(blob, layout)
    new = motion.in_units(src.units).positions
    new_missing = np.isnan(new).any(axis=2)
    # Equal up to the round-off of a unit conversion there and back: kept byte for byte.
    with np.errstate(invalid="ignore"):
        same = ~src.missing & ~new_missing & np.isclose(old, new, rtol=1e-9, atol=0).all(axis=2)
    changed = ~new_missing & ~same
    # A gap left that the source stored as zeros with a residual of 0 or more is marked missing
    # (residual -1): ezc3d and the readers built on it would read a point at the origin there.
    unmarked = src.missing & ~marked_missing(blob, layout)
    deleted = new_missing & (~src.missing | unmarked)
    patched, unrepresentable = patch_points(blob, layout, changed, new, deleted)
    target.write_bytes(patched)
    notes = []
    if unrepresentable.any():
        notes.append(f"{int(unrepresentable.sum())} filled samples lie outside the range this integer-storage "
                     "C3D can hold and were left missing")
    return notes
