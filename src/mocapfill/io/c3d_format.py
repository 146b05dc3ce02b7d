"""The C3D byte layout, read and patched by mocapfill itself, for Intel, DEC and MIPS files.

Why not only ezc3d: ezc3d 1.7 cannot read MIPS (SGI) files, crashes or churns for minutes on
some malformed parameter sections, reads a truncated data section silently (rewriting
POINT:FRAMES to what it got), and on writing back rewrites the parameter section, adds groups
of its own and stores integer files as floats. Reading the layout here lets mocapfill check
every length against the file before allocating anything, and lets a fill be written back as
the input's own bytes with only the filled samples changed, whatever the processor or storage.

This module holds the layout (the header and the parameters checked against each other and
the file's length: :func:`read_layout`) and the point samples read and patched in place; the
numbers' encodings are in :mod:`.c3d_numbers`, the parameter section in
:mod:`.c3d_parameters`, a new file in :mod:`.c3d_build`.

Everything here is pure: bytes in, values out; no file is opened.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, replace

import numpy as np

from .c3d_numbers import (
    BLOCK,
    BYTE_MAX,
    WORD_MAX,
    C3DFormatError,
    _dec_to_ieee,
    _float_dtype,
    _ieee_to_dec,
    _int_dtype,
    _scalar_float,
)
from .c3d_parameters import Parameter, _words, first_number, read_parameters


@dataclass(frozen=True)
class Layout:
    """Where the point samples lie and how they are encoded.

    Examples
    --------
    >>> from mocapfill.io.c3d_build import build_c3d
    >>> layout = read_layout(build_c3d(np.ones((5, 2, 3)), ["LSHO", "RSHO"], 100.0, "mm")).layout
    >>> layout.processor, layout.integer, layout.n_frames, layout.n_points, layout.rate
    ('Intel', False, 5, 2, 100.0)
    >>> layout.frame_bytes, layout.end - layout.data_offset  # 4 float words per point and frame
    (32, 160)
    """

    processor: str
    integer: bool
    scale: float
    data_offset: int  # byte offset of frame 0
    n_points: int
    analog_per_frame: int  # analog words after the points in each frame
    n_frames: int
    first_frame: int
    rate: float

    @property
    def word(self) -> int:
        return 2 if self.integer else 4

    @property
    def frame_bytes(self) -> int:
        return self.word * (4 * self.n_points + self.analog_per_frame)

    @property
    def end(self) -> int:
        return self.data_offset + self.n_frames * self.frame_bytes


@dataclass(frozen=True)
class C3DContents:
    """What :func:`read_layout` finds in a C3D file: the point layout, every parameter, and notes on damage.

    Examples
    --------
    >>> from mocapfill.io.c3d_build import build_c3d
    >>> contents = read_layout(build_c3d(np.ones((2, 1, 3)), ["LSHO"], 100.0, "mm"))
    >>> contents.layout.n_points, ("POINT", "RATE") in contents.parameters, contents.notes
    (1, True, ())
    """
    layout: Layout
    parameters: dict[tuple[str, str], Parameter]
    notes: tuple[str, ...]


def _frame_count(blob: bytes, params: dict, header_frames: int) -> int:
    """Files over 65 535 frames cannot say so in the 16-bit header: the long forms win."""
    long_frames = first_number(params, "POINT", "LONG_FRAMES")
    if long_frames is not None and long_frames > 0:
        return int(long_frames)
    start_field = params.get(("TRIAL", "ACTUAL_START_FIELD"))
    end_field = params.get(("TRIAL", "ACTUAL_END_FIELD"))
    s, e = _words(start_field), _words(end_field)
    if s is not None and e is not None:
        if len(s) >= 2 and len(e) >= 2:
            first, last = int(s[0] + (s[1] << 16)), int(e[0] + (e[1] << 16))
            if last >= first > 0 and last - first + 1 > header_frames:
                return last - first + 1
    frames = first_number(params, "POINT", "FRAMES")
    if frames is not None:
        n = int(frames) + WORD_MAX + 1 if frames < 0 else int(frames)
        if n > header_frames:
            return n
    return header_frames


def read_layout(blob: bytes) -> C3DContents:
    """Header and parameters checked against each other and against the file's length.

    Examples
    --------
    >>> from mocapfill.io.c3d_build import build_c3d
    >>> contents = read_layout(build_c3d(np.ones((3, 2, 3)), ["LSHO", "RSHO"], 120.0, "mm", first_frame=10))
    >>> contents.layout.n_frames, contents.layout.first_frame, contents.layout.rate
    (3, 10, 120.0)
    >>> read_layout(b"\\x00" * 512)
    Traceback (most recent call last):
    ...
    mocapfill.io.c3d_numbers.C3DFormatError: not a C3D file (no C3D signature in the header)
    """
    params, processor, notes = read_parameters(blob)
    notes = list(notes)
    u16 = ">H" if processor == "MIPS" else "<H"
    h_points, h_analog, h_first, h_last = (struct.unpack(u16, blob[i:i + 2])[0] for i in (2, 4, 6, 8))
    h_scale = _scalar_float(blob[12:16], processor)
    h_data_block = struct.unpack(u16, blob[16:18])[0]
    h_rate = _scalar_float(blob[20:24], processor)

    used = first_number(params, "POINT", "USED")
    if used is not None and used < 0:  # a count past the signed range of the word (or byte) it is in
        used += (BYTE_MAX if params[("POINT", "USED")].type == 1 else WORD_MAX) + 1
    n_points = int(used) if used is not None else h_points
    if notes and ("POINT", "USED") not in params:
        raise C3DFormatError(f"corrupt parameter section ({notes[0]})")
    scale = first_number(params, "POINT", "SCALE")
    scale = h_scale if scale is None or scale == 0 else scale
    if not np.isfinite(scale) or scale == 0:
        raise C3DFormatError("corrupt header: no usable POINT:SCALE")
    data_block = first_number(params, "POINT", "DATA_START")
    data_block = int(data_block) if data_block is not None and data_block >= 2 else h_data_block
    if data_block < 2 or data_block <= blob[0]:
        raise C3DFormatError(f"corrupt file: data section starts at block {data_block}, inside the header or parameters")
    rate = first_number(params, "POINT", "RATE")
    if rate is None or rate <= 0:
        rate = h_rate
    header_frames = h_last - h_first + 1 if h_last >= h_first else 0
    n_frames = _frame_count(blob, params, header_frames)
    base = Layout(processor, scale > 0, scale, (data_block - 1) * BLOCK, n_points, h_analog, n_frames,
                  h_first, float(rate) if np.isfinite(rate) else 0.0)
    layout = _choose_analog_words(blob, base, params)
    if layout.end > len(blob):
        held = max(0, (len(blob) - layout.data_offset) // layout.frame_bytes) if layout.frame_bytes else 0
        if n_frames > header_frames and held == header_frames and header_frames > 0:
            # The header and the data agree; a longer count elsewhere is the odd one out.
            notes.append(f"parameters announce {n_frames} frames, the header and the data hold {header_frames}")
            layout = replace(layout, n_frames=header_frames)
        else:
            raise C3DFormatError(f"truncated: the file holds {held} of the {n_frames} frames it announces "
                                 f"({len(blob)} bytes of {layout.end})")
    return C3DContents(layout, params, tuple(notes))


def _choose_analog_words(blob: bytes, layout: Layout, params: dict) -> Layout:
    """Header word 3 should be the analog samples per point frame, but some writers put the
    channel count there (ANALOG:USED x ANALOG:RATE / POINT:RATE is the other reading). The
    reading whose frames fill the data section most exactly wins."""
    used, analog_rate = first_number(params, "ANALOG", "USED"), first_number(params, "ANALOG", "RATE")
    if not used or not analog_rate or layout.rate <= 0 or used < 0:
        return layout
    derived = int(used) * max(1, int(round(analog_rate / layout.rate)))
    if derived == layout.analog_per_frame:
        return layout
    candidates = [layout, replace(layout, analog_per_frame=derived)]
    fitting = [c for c in candidates if c.end <= len(blob)]
    if not fitting:
        return layout
    return min(fitting, key=lambda c: len(blob) - c.end)


# --- point samples -----------------------------------------------------------------------

def _point_words(buf, layout: Layout) -> np.ndarray:
    """(frames, points, 4) view of the stored point words (undecoded for DEC floats)."""
    if layout.integer:
        dtype = _int_dtype(layout.processor)
    else:
        dtype = "<u4" if layout.processor == "DEC" else _float_dtype(layout.processor)
    words_per_frame = 4 * layout.n_points + layout.analog_per_frame
    frames = np.frombuffer(buf, dtype=dtype, count=layout.n_frames * words_per_frame, offset=layout.data_offset)
    frames = frames.reshape(layout.n_frames, words_per_frame)
    return frames[:, :4 * layout.n_points].reshape(layout.n_frames, layout.n_points, 4)


@np.errstate(all="ignore")
def read_points(blob: bytes, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Positions (frames, points, 3) in file units with NaN where missing, and the mask.

    A sample is missing when its fourth word (residual and camera mask) is negative or not
    finite, a coordinate is not finite, or all three coordinates are exactly zero.

    Examples
    --------
    >>> from mocapfill.io.c3d_build import build_c3d
    >>> pos = np.arange(1.0, 13.0).reshape(2, 2, 3)
    >>> pos[1, 0] = np.nan
    >>> blob = build_c3d(pos, ["LSHO", "RSHO"], 100.0, "mm")
    >>> xyz, missing = read_points(blob, read_layout(blob).layout)
    >>> missing.tolist()
    [[False, False], [True, False]]
    >>> xyz[1, 1].tolist()
    [10.0, 11.0, 12.0]
    """
    xyz, fourth = _decoded(blob, layout)
    missing = ~np.isfinite(fourth) | (fourth < 0) | ~np.isfinite(xyz).all(axis=2) | (xyz == 0).all(axis=2)
    xyz = xyz.copy()
    xyz[missing] = np.nan
    return xyz, missing


def _decoded(blob: bytes, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """The stored point words as numbers: coordinates (frames, points, 3) in file units, and
    the fourth word (frames, points)."""
    words = _point_words(blob, layout)
    if layout.integer:
        values = words.astype(np.float64)
        return values[..., :3] * layout.scale, values[..., 3]
    if layout.processor == "DEC":
        values = _dec_to_ieee(words.reshape(-1)).reshape(words.shape).astype(np.float64)
    else:
        values = words.astype(np.float64)
    return values[..., :3], values[..., 3]


@np.errstate(all="ignore")
def marked_missing(blob: bytes, layout: Layout) -> np.ndarray:
    """(frames, points) bool: the samples that every reader sees as missing, those with a
    negative fourth word (the C3D mark) or a coordinate that is not a number.

    :func:`read_points` reads more as missing: all three coordinates zero, or a fourth word
    that is not finite, as some writers store a gap. ezc3d, and Kinetics Toolkit and pyomeca
    that read through it, take those for points (at the origin).

    Examples
    --------
    >>> from mocapfill.io.c3d_build import build_c3d
    >>> pos = np.ones((2, 2, 3))
    >>> pos[1, 0] = np.nan  # written with residual -1
    >>> pos[0, 1] = 0.0  # all zero, residual 0: missing to read_points only
    >>> blob = build_c3d(pos, ["LSHO", "RSHO"], 100.0, "mm")
    >>> layout = read_layout(blob).layout
    >>> read_points(blob, layout)[1].tolist(), marked_missing(blob, layout).tolist()
    ([[False, True], [True, False]], [[False, False], [True, False]])
    """
    xyz, fourth = _decoded(blob, layout)
    return (fourth < 0) | ~np.isfinite(xyz).all(axis=2)


def patch_points(blob: bytes, layout: Layout, filled: np.ndarray, positions: np.ndarray,
                 deleted: np.ndarray) -> tuple[bytes, np.ndarray]:
    """The file's bytes with ``filled`` samples set to ``positions`` (residual 0: computed,
    not measured, as the C3D format defines it) and ``deleted`` samples marked missing.

    Returns the new bytes and a mask of filled samples that integer storage cannot hold
    (outside ±32 767 × scale); those are left missing.

    Examples
    --------
    >>> from mocapfill.io.c3d_build import build_c3d
    >>> pos = np.ones((2, 2, 3))
    >>> pos[1, 0] = np.nan
    >>> blob = build_c3d(pos, ["LSHO", "RSHO"], 100.0, "mm")
    >>> layout = read_layout(blob).layout
    >>> filled = np.array([[False, False], [True, False]])
    >>> deleted = np.array([[False, True], [False, False]])
    >>> patched, unrepresentable = patch_points(blob, layout, filled, np.full((2, 2, 3), 5.0), deleted)
    >>> xyz, missing = read_points(patched, layout)
    >>> xyz[1, 0].tolist(), missing.tolist(), bool(unrepresentable.any()), len(patched) == len(blob)
    ([5.0, 5.0, 5.0], [[False, True], [False, False]], False, True)
    """
    buf = bytearray(blob)
    words = _point_words(buf, layout)
    f_idx, p_idx = np.nonzero(filled)
    values = positions[f_idx, p_idx]
    unrepresentable = np.zeros(filled.shape, dtype=bool)
    if layout.integer:
        scaled = np.round(values / layout.scale)
        ok = (np.abs(scaled) <= 32767).all(axis=1)
        unrepresentable[f_idx[~ok], p_idx[~ok]] = True
        f_idx, p_idx, scaled = f_idx[ok], p_idx[ok], scaled[ok]
        words[f_idx, p_idx, :3] = scaled.astype(np.int16)
        words[f_idx, p_idx, 3] = 0
        d_f, d_p = np.nonzero(deleted | unrepresentable)
        words[d_f, d_p, :3] = 0
        words[d_f, d_p, 3] = -1
    else:
        encode = _ieee_to_dec if layout.processor == "DEC" else (lambda v: np.asarray(v, dtype=np.float32))
        words[f_idx, p_idx, :3] = encode(values)
        words[f_idx, p_idx, 3] = encode(np.zeros(len(f_idx)))
        d_f, d_p = np.nonzero(deleted)
        words[d_f, d_p, :3] = encode(np.zeros((len(d_f), 3)))
        words[d_f, d_p, 3] = encode(-np.ones(len(d_f)))
    return bytes(buf), unrepresentable
