"""C3D in and out through ezc3d, keeping everything but the filled samples as it was.

A sample is missing when its residual is negative, a coordinate is not finite, or all three
coordinates are exactly zero (some writers store zeros for missing samples).

Writing back over a C3D source re-reads the source file and changes only the samples whose
value differs from it: filled samples get the new position and residual 0, so analog
channels, events, parameters, unlabelled points, point order and labels stay as they were.
"""

from __future__ import annotations

import hashlib
import os
import signal
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..motion import Motion, normalise_units
from .errors import MotionFileError

_HEADER_BYTES = 512
_PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}


@dataclass(frozen=True)
class C3DSource:
    """What a write-back needs: the file to copy everything else from, and how it was."""

    path: str
    sha256: str
    missing: np.ndarray  # (frames, points) bool, as read
    integer_storage: bool


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _check_header(path: Path) -> str:
    """Refuse files that are plainly not C3D before handing them to the C++ reader."""
    size = path.stat().st_size
    if size == 0:
        raise MotionFileError(path, "file is empty")
    if size < _HEADER_BYTES:
        raise MotionFileError(path, f"truncated: {size} bytes, shorter than a C3D header")
    with open(path, "rb") as fh:
        head = fh.read(_HEADER_BYTES)
        if head[1] != 0x50:
            raise MotionFileError(path, "not a C3D file (no C3D signature in the header)")
        param_block = head[0]
        if param_block < 2 or (param_block - 1) * _HEADER_BYTES + 4 > size:
            raise MotionFileError(path, "truncated or corrupt: parameter section lies past the end")
        fh.seek((param_block - 1) * _HEADER_BYTES)
        param_head = fh.read(4)
    processor = param_head[3] if len(param_head) == 4 else 0
    if processor == 86:
        raise MotionFileError(path, "MIPS (SGI) C3D files are not supported by the C3D reader (ezc3d)")
    return _PROCESSORS.get(processor, "unknown")


def _probe_in_child(path: Path, timeout_s: float) -> None:
    """Open the file with ezc3d in a forked child first, so that a reader crash or hang on a
    malformed file becomes an error message instead of taking this process down."""
    if not hasattr(os, "fork"):
        return
    import ezc3d  # noqa: F401  (imported before fork so the child need not)

    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child
        os.close(r)
        code = 0
        msg = b""
        try:
            import faulthandler

            import ezc3d as _e

            faulthandler.disable()  # a crash here is expected news for the parent, not a report

            with open(os.devnull, "w") as devnull:
                os.dup2(devnull.fileno(), 1)
                os.dup2(devnull.fileno(), 2)
            _e.c3d(str(path))
        except BaseException as exc:  # noqa: BLE001 - reported to the parent
            code = 3
            msg = str(exc).encode("utf-8", "replace")[:500]
        os.write(w, msg)
        os.close(w)
        os._exit(code)
    os.close(w)
    import select
    import time

    deadline = time.monotonic() + timeout_s
    chunks = []
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            os.close(r)
            raise MotionFileError(path, f"C3D reader did not finish within {timeout_s:.0f} s (corrupt file?)")
        ready, _, _ = select.select([r], [], [], min(left, 1.0))
        if ready:
            data = os.read(r, 4096)
            if not data:
                break
            chunks.append(data)
    os.close(r)
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        raise MotionFileError(path, f"corrupt C3D file: the C3D reader crashed on it (signal {os.WTERMSIG(status)})")
    if os.WEXITSTATUS(status) != 0:
        detail = b"".join(chunks).decode("utf-8", "replace").strip() or "unknown error"
        raise MotionFileError(path, f"not a readable C3D file ({detail})")


def _open(path: Path):
    import ezc3d

    try:
        return ezc3d.c3d(str(path))
    except Exception as exc:  # ezc3d raises RuntimeError, OSError, ValueError...
        raise MotionFileError(path, f"not a readable C3D file ({exc})") from None


def _check_complete(path: Path, blob: bytes, processor: str) -> None:
    """ezc3d reads a truncated data section without complaint (and adjusts POINT:FRAMES to
    what it got): compare the file's size with what its stored parameters say it needs."""
    from .c3d_params import read_parameters

    stored = read_parameters(blob, blob[0], processor)
    start = stored.get(("POINT", "DATA_START"))
    if not isinstance(start, int) or start < 2:
        return
    # Header words (16-bit, little-endian on Intel and DEC): 2 points, 3 analog samples per
    # frame, 4 first frame, 5 last frame, 7-8 the scale factor, negative for float storage;
    # its sign bit is the top bit of byte 15 for Intel floats and of byte 13 for DEC floats.
    n_points, analog_per_frame, first, last = struct.unpack("<4H", blob[2:10])
    sign_byte = blob[13] if processor == "DEC" else blob[15]
    word = 4 if sign_byte & 0x80 else 2
    frames = stored.get(("POINT", "FRAMES"))
    if isinstance(frames, (int, float)) and frames != 0:  # wins over the 16-bit header
        n_frames = int(frames) + 65536 if frames < 0 else int(frames)
    else:
        n_frames = last - first + 1 if last >= first else 0
    need = (start - 1) * _HEADER_BYTES + word * n_frames * (4 * n_points + analog_per_frame)
    if len(blob) < need:
        raise MotionFileError(path, f"truncated: {len(blob)} bytes, its parameters need {need}")


def _param(c, group: str, name: str, default=None):
    try:
        return c["parameters"][group][name]["value"]
    except (KeyError, TypeError):
        return default


def _point_labels(c, n_points: int) -> list[str]:
    labels: list[str] = []
    for key in ["LABELS"] + [f"LABELS{i}" for i in range(2, 100)]:
        value = _param(c, "POINT", key)
        if value is None:
            if key != "LABELS":
                break
            continue
        labels.extend(str(v).strip() for v in value)
    labels = labels[:n_points]
    labels += [f"*{i}" for i in range(len(labels), n_points)]
    return labels


def _point_kinds(c, labels: list[str]) -> tuple[str, ...]:
    special = {}
    for group_param, kind in (("ANGLES", "angle"), ("FORCES", "force"), ("MOMENTS", "moment"), ("POWERS", "power")):
        for lab in _param(c, "POINT", group_param, []) or []:
            special.setdefault(str(lab).strip(), kind)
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
    path = Path(path)
    processor = _check_header(path)
    _probe_in_child(path, timeout_s=60.0 + path.stat().st_size / 2e6)
    c = _open(path)
    blob = path.read_bytes()
    _check_complete(path, blob, processor)
    raw = np.asarray(c["data"]["points"], dtype=np.float64)
    if raw.ndim != 3 or raw.shape[0] < 3:
        raise MotionFileError(path, "C3D point data has an unexpected shape")
    xyz = np.transpose(raw[:3], (2, 1, 0)).copy()  # (frames, points, 3)
    n_frames, n_points = xyz.shape[:2]
    residuals = c["data"]["meta_points"]["residuals"]
    res = np.asarray(residuals, dtype=np.float64)[0].T if np.size(residuals) else np.zeros((n_frames, n_points))
    missing = (res < 0) | ~np.isfinite(xyz).all(axis=2) | (xyz == 0).all(axis=2)
    xyz[missing] = np.nan

    rate = float(c["header"]["points"]["frame_rate"] or 0.0)
    point_rate = _param(c, "POINT", "RATE")
    if point_rate is not None and len(point_rate) and float(point_rate[0]) > 0:
        rate = float(point_rate[0])
    if not np.isfinite(rate) or rate <= 0:
        raise MotionFileError(path, "C3D file gives no point frame rate")

    unit_values = _param(c, "POINT", "UNITS", [])
    unit_text = str(unit_values[0]) if len(unit_values) else ""
    units = normalise_units(unit_text)
    info: dict = {"format": "c3d"}
    if units is None:
        info["note"] = f"POINT:UNITS {unit_text!r} is not a length unit; assumed mm"
        units = "mm"
    scale = _param(c, "POINT", "SCALE", [-1.0])
    integer_storage = bool(len(scale) and float(scale[0]) > 0)
    info["processor"] = processor
    info["storage"] = "integer" if integer_storage else "float"
    labels = _point_labels(c, n_points)
    source = C3DSource(str(path.resolve()), hashlib.sha256(blob).hexdigest(), missing.copy(), integer_storage)
    return Motion(
        positions=xyz,
        labels=tuple(labels),
        rate=rate,
        units=units,
        kinds=_point_kinds(c, labels),
        first_frame=int(c["header"]["points"]["first_frame"]) + 1,
        source=source,
        info=info,
    )


def _new_c3d(motion: Motion):
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [float(motion.rate)]
    c["parameters"]["POINT"]["LABELS"]["value"] = list(motion.labels)
    c.add_parameter("POINT", "UNITS", [motion.units])
    return c


def write_c3d(motion: Motion, target: Path, final: Path) -> list[str]:
    """Write ``motion`` to ``target`` (a temporary path; the caller renames it into place).

    Returns warnings about anything that could not be written back exactly.
    """
    notes: list[str] = []
    src = motion.source if isinstance(motion.source, C3DSource) else None
    if src is not None:
        src_path = Path(src.path)
        if not src_path.exists() or _sha256(src_path) != src.sha256:
            raise MotionFileError(src_path, "the input file changed since it was read; read it again")
        c = _open(src_path)
        points = c["data"]["points"]
        residuals = c["data"]["meta_points"]["residuals"]
        if points.shape[1:] != (motion.n_points, motion.n_frames):
            raise MotionFileError(target, "the motion no longer matches its source C3D (points or frames changed)")
        old = np.transpose(np.asarray(points[:3], dtype=np.float64), (2, 1, 0))
        new = motion.positions
        new_missing = np.isnan(new).any(axis=2)
        old_obs = ~src.missing
        same = old_obs & ~new_missing & (old == new).all(axis=2)
        changed = ~new_missing & ~same
        deleted = new_missing & old_obs
        f_idx, p_idx = np.nonzero(changed)
        points[:3, p_idx, f_idx] = new[f_idx, p_idx].T
        residuals[0, p_idx, f_idx] = 0.0
        f_idx, p_idx = np.nonzero(deleted)
        points[:3, p_idx, f_idx] = np.nan
        residuals[0, p_idx, f_idx] = -1.0
        if src.integer_storage:
            notes.append(
                "the input stores points as integers; ezc3d writes floats, so observed samples "
                "are kept to float32 precision, not bit for bit"
            )
    else:
        c = _new_c3d(motion)
        pts = np.ones((4, motion.n_points, motion.n_frames))
        pts[:3] = np.transpose(motion.positions, (2, 1, 0))
        c["data"]["points"] = pts
        miss = motion.missing.T
        c["data"]["meta_points"]["residuals"] = np.where(miss, -1.0, 0.0)[None]
        c["data"]["meta_points"]["camera_masks"] = np.zeros((7, motion.n_points, motion.n_frames), dtype=bool)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c.write(str(target))
    except Exception as exc:
        raise MotionFileError(target, f"C3D writer (ezc3d) cannot write this file back: {exc}") from None
    return notes
