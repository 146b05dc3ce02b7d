"""A new C3D file (Intel, float storage) built from a take: the header, a parameter section of
mocapfill's own records (POINT, ANALOG, and TRIAL past 65 535 frames) and the point words.

It stands alone because it writes where the rest reads: a take from TRC, CSV, BVH or AMC
has no C3D bytes to patch, so its file is made whole here, by the conventions the readers
(:mod:`.c3d_format`, ezc3d) read back. Everything here is pure: values in, bytes out.
"""

from __future__ import annotations

import struct

import numpy as np

from .c3d_numbers import BLOCK, BYTE_MAX, WORD_MAX, C3DFormatError


# --- a new file ------------------------------------------------------------------------------


def _group_record(gid: int, name: str) -> bytes:
    nb = name.encode("ascii")
    return struct.pack("<bb", len(nb), -gid) + nb + struct.pack("<h", 3) + b"\x00"


def _parameter_record(gid: int, name: str, ptype: int, dims: tuple[int, ...], data: bytes) -> bytes:
    nb = name.encode("ascii")
    body = struct.pack("<bB", ptype, len(dims)) + bytes(dims) + data + b"\x00"  # no description
    return struct.pack("<bb", len(nb), gid) + nb + struct.pack("<h", 2 + len(body)) + body


def _number_parameter(gid: int, name: str, values, ptype: int) -> bytes:
    arr = np.atleast_1d(np.asarray(values))
    data = arr.astype("<i2").tobytes() if ptype == 2 else arr.astype("<f4").tobytes()
    dims = () if arr.size == 1 and np.ndim(values) == 0 else (arr.size,)
    return _parameter_record(gid, name, ptype, dims, data)


def _string_parameters(gid: int, name: str, texts: list[bytes]) -> list[bytes]:
    """``name``, ``name2``, ``name3``... of at most 255 strings each, as other writers split
    POINT:LABELS past 255 points; always at least ``name`` itself."""
    width = max([1] + [len(t) for t in texts])
    # the record's link to the next is a signed 16-bit offset over its type, dims, data and description
    per = max(1, min(BYTE_MAX, (np.iinfo(np.int16).max - 8) // width))
    records = []
    for k, start in enumerate(range(0, max(len(texts), 1), per)):
        chunk = texts[start:start + per]
        data = b"".join(t.ljust(width, b" ") for t in chunk)
        records.append(_parameter_record(gid, name if k == 0 else f"{name}{k + 1}", -1, (width, len(chunk)), data))
    return records


def _as_words(n: int) -> np.ndarray:
    """A 32-bit count as two 16-bit words, least significant first, in signed storage."""
    return np.array([n & WORD_MAX, n >> 16], np.uint16).view(np.int16)


def build_c3d(positions: np.ndarray, labels: list[str], rate: float, units: str, first_frame: int = 1) -> bytes:
    """A new C3D file (Intel, float storage) holding ``positions`` (frames, points, 3) in
    ``units``, NaN where missing (written as residual -1, all coordinates 0).

    Takes of more than 65 535 frames follow the conventions the C3D.ORG documentation gives
    for them: the header and POINT:FRAMES say 65 535 (an integer POINT:FRAMES of 65 535 tells
    readers to look further; a float one, the documentation's other choice, makes ezc3d 1.7
    refuse the file), POINT:LONG_FRAMES holds the count as a float, and
    TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD hold the first and last frame as two 16-bit
    words each (what Vicon writes). More than 255 points spill POINT:LABELS into LABELS2,
    LABELS3, ... (and DESCRIPTIONS likewise).

    Examples
    --------
    >>> from mocapfill.io.c3d_format import read_layout
    >>> blob = build_c3d(np.ones((4, 2, 3)), ["LSHO", "RSHO"], 100.0, "mm")
    >>> blob[1] == 0x50, read_layout(blob).layout.n_frames  # the C3D signature; the frames read back
    (True, 4)
    >>> build_c3d(np.ones((0, 2, 3)), ["LSHO", "RSHO"], 100.0, "mm")
    Traceback (most recent call last):
    ...
    mocapfill.io.c3d_numbers.C3DFormatError: a C3D file needs at least one frame; this take has none
    """
    n_frames, n_points = positions.shape[:2]
    if n_frames < 1:
        raise C3DFormatError("a C3D file needs at least one frame; this take has none")
    if n_points > 32767:
        raise C3DFormatError(f"a C3D file holds at most 32 767 points; this take has {n_points}")
    texts = [lab.encode("utf-8") for lab in labels]
    long_label = next((lab for lab, t in zip(labels, texts) if len(t) > BYTE_MAX), None)
    if long_label is not None:
        raise C3DFormatError(f"label {long_label[:20]!r}... is longer than the 255 bytes a C3D label can hold")
    first_frame = int(min(max(first_frame, 1), WORD_MAX))
    last_frame = first_frame + n_frames - 1
    long_take = last_frame > WORD_MAX
    point, analog, trial = 1, 2, 3
    records = [_group_record(point, "POINT")]
    records.append(_number_parameter(point, "USED", n_points, 2))
    # An unsigned 16-bit count in a signed word, as every writer stores it; 65 535 says "more".
    frames_word = np.array(min(n_frames, WORD_MAX), np.uint16).view(np.int16)
    records.append(_number_parameter(point, "FRAMES", frames_word, 2))
    if long_take:
        records.append(_number_parameter(point, "LONG_FRAMES", float(n_frames), 4))
    data_start_at = sum(len(r) for r in records)
    records.append(_number_parameter(point, "DATA_START", 0, 2))  # patched below
    records.append(_number_parameter(point, "SCALE", -1.0, 4))
    records.append(_number_parameter(point, "RATE", float(rate), 4))
    records += _string_parameters(point, "UNITS", [units.encode("ascii")])
    records += _string_parameters(point, "LABELS", texts)
    records += _string_parameters(point, "DESCRIPTIONS", [b""] * n_points)
    records.append(_group_record(analog, "ANALOG"))
    records.append(_number_parameter(analog, "USED", 0, 2))
    records.append(_number_parameter(analog, "RATE", float(rate), 4))
    if long_take:
        records.append(_group_record(trial, "TRIAL"))
        records.append(_number_parameter(trial, "ACTUAL_START_FIELD", _as_words(first_frame), 2))
        records.append(_number_parameter(trial, "ACTUAL_END_FIELD", _as_words(last_frame), 2))
    last = bytearray(records[-1])
    name_len = last[0]
    last[2 + name_len:4 + name_len] = struct.pack("<h", 0)  # the last record links nowhere
    records[-1] = bytes(last)
    section = b"".join(records)
    n_blocks = -(-(4 + len(section)) // BLOCK)
    if n_blocks > BYTE_MAX:
        raise C3DFormatError("the labels do not fit in a C3D parameter section")
    data_block = 2 + n_blocks  # 1-based: the header is block 1, the parameters follow from block 2
    section = bytearray(section)
    start = data_start_at + 2 + len("DATA_START") + 2 + 2  # name length, id, name, link, type and ndims
    section[start:start + 2] = struct.pack("<h", data_block)
    params = (struct.pack("<BBBB", 1, 0x50, n_blocks, 84) + bytes(section)).ljust(n_blocks * BLOCK, b"\x00")

    header = bytearray(BLOCK)
    struct.pack_into("<BBHHHHHf", header, 0, 2, 0x50, n_points, 0, first_frame,
                     min(last_frame, WORD_MAX), 0, -1.0)
    struct.pack_into("<HHf", header, 16, data_block, 0, float(rate))

    missing = np.isnan(positions).any(axis=2)
    biggest = float(np.abs(positions[~missing]).max()) if (~missing).any() else 0.0
    if biggest >= np.finfo(np.float32).max:
        raise C3DFormatError(f"a coordinate of {biggest:.3g} is too large for a C3D file (float storage)")
    words = np.zeros((n_frames, n_points, 4), dtype="<f4")
    words[..., :3] = np.where(missing[..., None], 0.0, positions)
    words[..., 3] = np.where(missing, -1.0, 0.0)
    return bytes(header) + params + words.tobytes()
