"""The C3D byte layout, read and patched by mocapfill itself, for Intel, DEC and MIPS files.

Why not only ezc3d: ezc3d 1.7 cannot read MIPS (SGI) files, crashes or churns for minutes on
some malformed parameter sections, reads a truncated data section silently (rewriting
POINT:FRAMES to what it got), and on writing back rewrites the parameter section, adds groups
of its own and stores integer files as floats. Reading the layout here lets mocapfill check
every length against the file before allocating anything, and lets a fill be written back as
the input's own bytes with only the filled samples changed, whatever the processor or storage.

Everything here is pure: bytes in, values out; no file is opened.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, replace

import numpy as np

BLOCK = 512
PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}
_MAX_RECORDS = 20000


class C3DFormatError(ValueError):
    """The bytes are not a C3D file mocapfill can read; the message says why, in one line."""


@dataclass(frozen=True)
class Parameter:
    group: str
    name: str
    type: int  # -1 char, 1 byte, 2 int16, 4 float
    dims: tuple[int, ...]
    value: object  # str or list[str] for chars, a flat numpy array for numbers


@dataclass(frozen=True)
class Layout:
    """Where the point samples lie and how they are encoded."""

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
    layout: Layout
    parameters: dict[tuple[str, str], Parameter]
    notes: tuple[str, ...]


# --- number encodings ---------------------------------------------------------------------

def _float_dtype(processor: str) -> str:
    return ">f4" if processor == "MIPS" else "<f4"


def _int_dtype(processor: str) -> str:
    return ">i2" if processor == "MIPS" else "<i2"


def _dec_to_ieee(words: np.ndarray) -> np.ndarray:
    """DEC (VAX F) floats held as little-endian uint32: swap the 16-bit halves, read as IEEE,
    divide by 4 (VAX's exponent bias is 2 higher and its hidden bit sits one place lower)."""
    swapped = ((words >> 16) | (words << 16)).astype("<u4")
    return swapped.view("<f4") / np.float32(4.0)


def _ieee_to_dec(values: np.ndarray) -> np.ndarray:
    u = (np.asarray(values, dtype="<f4") * np.float32(4.0)).view("<u4")
    return ((u >> 16) | (u << 16)).astype("<u4")


@np.errstate(all="ignore")  # damaged files hold NaN and overflowing patterns; they read as missing
def decode_floats(raw: bytes | np.ndarray, processor: str) -> np.ndarray:
    buf = np.frombuffer(raw, dtype="<u4") if processor == "DEC" else np.frombuffer(raw, dtype=_float_dtype(processor))
    if processor == "DEC":
        return _dec_to_ieee(buf).astype(np.float64)
    return buf.astype(np.float64)


def _scalar_float(raw: bytes, processor: str) -> float:
    return float(decode_floats(raw, processor)[0])


# --- header and parameter section -----------------------------------------------------------

def _processor(blob: bytes) -> tuple[str, int]:
    if len(blob) < BLOCK:
        raise C3DFormatError(f"truncated: {len(blob)} bytes, shorter than a C3D header")
    if blob[1] != 0x50:
        raise C3DFormatError("not a C3D file (no C3D signature in the header)")
    param_block = blob[0]
    start = (param_block - 1) * BLOCK
    if param_block < 2 or start + 4 > len(blob):
        raise C3DFormatError("truncated or corrupt: the parameter section lies past the end of the file")
    code = blob[start + 3]
    if code not in PROCESSORS:
        raise C3DFormatError(f"corrupt parameter section: unknown processor type {code}")
    return PROCESSORS[code], start


def read_parameters(blob: bytes) -> tuple[dict[tuple[str, str], Parameter], str, tuple[str, ...]]:
    """All parameters as stored, the processor, and notes on any damage met.

    Parsing stops at the first record that does not fit in the file (its name, dimensions or
    data run past the end, or its link goes backwards); the parameters before it are kept and
    a note says where it stopped, so that the caller can decide whether enough was read.
    """
    processor, start = _processor(blob)
    i16 = _int_dtype(processor)
    end = len(blob)
    # Some writers undercount the section's blocks (records then run on), so records are
    # followed to the end of the file; damage found past the declared section is not news.
    section_end = start + max(1, blob[start + 2]) * BLOCK
    pos = start + 4
    groups: dict[int, str] = {}
    raw_params: list[tuple[int, str, int, tuple[int, ...], bytes]] = []
    notes: list[str] = []
    for _ in range(_MAX_RECORDS):
        if pos + 2 > end:
            notes.append(f"parameter section runs past the end of the file at byte {pos}")
            break
        name_len = abs(struct.unpack("b", blob[pos:pos + 1])[0])
        gid = struct.unpack("b", blob[pos + 1:pos + 2])[0]
        if name_len == 0 or gid == 0:
            break
        name_bytes = blob[pos + 2:pos + 2 + name_len]
        p = pos + 2 + name_len
        if p + 2 > end:
            notes.append(f"parameter record at byte {pos} runs past the end of the file")
            break
        name = name_bytes.decode("latin-1").strip().upper()
        offset = int(np.frombuffer(blob[p:p + 2], dtype=i16)[0])
        if gid < 0:
            groups[-gid] = name
        else:
            q = p + 2
            if q + 2 > end:
                notes.append(f"parameter {name} at byte {pos} runs past the end of the file")
                break
            ptype = struct.unpack("b", blob[q:q + 1])[0]
            ndim = blob[q + 1]
            if ptype not in (-1, 1, 2, 4):
                notes.append(f"parameter {name} at byte {pos} has unknown type {ptype}")
                break
            dims = tuple(blob[q + 2:q + 2 + ndim])
            d = q + 2 + ndim
            size = abs(ptype) * int(np.prod(dims, dtype=np.int64)) if ndim else abs(ptype)
            if len(dims) != ndim or d + size > end:
                notes.append(f"parameter {name} at byte {pos} runs past the end of the file")
                break
            raw_params.append((gid, name, ptype, dims, blob[d:d + size]))
        if offset == 0:
            break
        if offset < 0:
            notes.append(f"parameter record {name} at byte {pos} links backwards")
            break
        pos = p + offset
    else:
        notes.append(f"parameter section has more than {_MAX_RECORDS} records; the rest were not read")
    if notes and pos >= section_end:
        notes.clear()
    params: dict[tuple[str, str], Parameter] = {}
    for gid, name, ptype, dims, raw in raw_params:
        group = groups.get(gid, f"GROUP{gid}")
        params.setdefault((group, name), Parameter(group, name, ptype, dims, _decode_value(raw, ptype, dims, processor)))
    return params, processor, tuple(notes)


def _decode_value(raw: bytes, ptype: int, dims: tuple[int, ...], processor: str) -> object:
    if ptype == -1:
        text = raw.decode("latin-1")
        if len(dims) <= 1:
            return text.rstrip(" \x00")
        width = dims[0]
        return [text[i:i + width].rstrip(" \x00") for i in range(0, len(text), width)] if width else []
    if ptype == 1:
        return np.frombuffer(raw, dtype=np.int8).astype(np.int64)
    if ptype == 2:
        return np.frombuffer(raw, dtype=_int_dtype(processor)).astype(np.int64)
    return decode_floats(raw, processor)


def first_number(params: dict, group: str, name: str) -> float | None:
    p = params.get((group, name))
    if p is None or isinstance(p.value, (str, list)) or len(p.value) == 0:
        return None
    v = float(p.value[0])
    return v if np.isfinite(v) else None


def strings(params: dict, group: str, name: str) -> list[str]:
    p = params.get((group, name))
    if p is None:
        return []
    return [p.value] if isinstance(p.value, str) else list(p.value) if isinstance(p.value, list) else []


def _frame_count(blob: bytes, params: dict, header_frames: int) -> int:
    """Files over 65 535 frames cannot say so in the 16-bit header: the long forms win."""
    long_frames = first_number(params, "POINT", "LONG_FRAMES")
    if long_frames is not None and long_frames > 0:
        return int(long_frames)
    start_field = params.get(("TRIAL", "ACTUAL_START_FIELD"))
    end_field = params.get(("TRIAL", "ACTUAL_END_FIELD"))
    if start_field is not None and end_field is not None and not isinstance(end_field.value, (str, list)):
        s, e = np.asarray(start_field.value) & 0xFFFF, np.asarray(end_field.value) & 0xFFFF
        if len(s) >= 2 and len(e) >= 2:
            first, last = int(s[0] + (s[1] << 16)), int(e[0] + (e[1] << 16))
            if last >= first > 0 and last - first + 1 > header_frames:
                return last - first + 1
    frames = first_number(params, "POINT", "FRAMES")
    if frames is not None:
        n = int(frames) + 65536 if frames < 0 else int(frames)
        if n > header_frames:
            return n
    return header_frames


def read_layout(blob: bytes) -> C3DContents:
    """Header and parameters checked against each other and against the file's length."""
    params, processor, notes = read_parameters(blob)
    notes = list(notes)
    u16 = ">H" if processor == "MIPS" else "<H"
    h_points, h_analog, h_first, h_last = (struct.unpack(u16, blob[i:i + 2])[0] for i in (2, 4, 6, 8))
    h_scale = _scalar_float(blob[12:16], processor)
    h_data_block = struct.unpack(u16, blob[16:18])[0]
    h_rate = _scalar_float(blob[20:24], processor)

    used = first_number(params, "POINT", "USED")
    n_points = int(used) + 65536 if used is not None and used < 0 else int(used) if used is not None else h_points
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
    """
    words = _point_words(blob, layout)
    if layout.integer:
        values = words.astype(np.float64)
        xyz = values[..., :3] * layout.scale
        fourth = values[..., 3]
    elif layout.processor == "DEC":
        values = _dec_to_ieee(words.reshape(-1)).reshape(words.shape).astype(np.float64)
        xyz, fourth = values[..., :3], values[..., 3]
    else:
        values = words.astype(np.float64)
        xyz, fourth = values[..., :3], values[..., 3]
    missing = ~np.isfinite(fourth) | (fourth < 0) | ~np.isfinite(xyz).all(axis=2) | (xyz == 0).all(axis=2)
    xyz = xyz.copy()
    xyz[missing] = np.nan
    return xyz, missing


def patch_points(blob: bytes, layout: Layout, filled: np.ndarray, positions: np.ndarray,
                 deleted: np.ndarray) -> tuple[bytes, np.ndarray]:
    """The file's bytes with ``filled`` samples set to ``positions`` (residual 0: computed,
    not measured, as the C3D format defines it) and ``deleted`` samples marked missing.

    Returns the new bytes and a mask of filled samples that integer storage cannot hold
    (outside ±32 767 × scale); those are left missing.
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
