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
#: The format's own limits: an unsigned 16-bit word (header frame counts, POINT:FRAMES) and a
#: byte (a parameter's dimensions, the parameter section's block count).
WORD_MAX = 0xFFFF
BYTE_MAX = 0xFF
PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}
_MAX_RECORDS = 20000


class C3DFormatError(ValueError):
    """The bytes are not a C3D file mocapfill can read; the message says why, in one line.

    Examples
    --------
    >>> read_layout(b"not a c3d file")
    Traceback (most recent call last):
    ...
    mocapfill.io.c3d_format.C3DFormatError: truncated: 14 bytes, shorter than a C3D header
    """


@dataclass(frozen=True)
class Parameter:
    """One parameter of a C3D parameter section, as stored: its group, name, type, dimensions and value.

    Examples
    --------
    >>> blob = build_c3d(np.ones((2, 2, 3)), ["LSHO", "RSHO"], 100.0, "mm")
    >>> read_layout(blob).parameters["POINT", "LABELS"]
    Parameter(group='POINT', name='LABELS', type=-1, dims=(4, 2), value=['LSHO', 'RSHO'])
    """
    group: str
    name: str
    type: int  # -1 char, 1 byte, 2 int16, 4 float
    dims: tuple[int, ...]
    value: object  # str or list[str] for chars, a flat numpy array for numbers


@dataclass(frozen=True)
class Layout:
    """Where the point samples lie and how they are encoded.

    Examples
    --------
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
    >>> contents = read_layout(build_c3d(np.ones((2, 1, 3)), ["LSHO"], 100.0, "mm"))
    >>> contents.layout.n_points, ("POINT", "RATE") in contents.parameters, contents.notes
    (1, True, ())
    """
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
    """A C3D file's 32-bit floats as float64, for its processor (Intel and MIPS are IEEE; DEC is VAX F).

    Examples
    --------
    >>> import struct
    >>> decode_floats(struct.pack("<2f", 1.5, -2.0), "Intel").tolist()
    [1.5, -2.0]
    >>> decode_floats(struct.pack(">f", 1.5), "MIPS").tolist()  # big-endian
    [1.5]
    """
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

    Examples
    --------
    >>> blob = build_c3d(np.ones((2, 1, 3)), ["LSHO"], 100.0, "mm")
    >>> params, processor, notes = read_parameters(blob)
    >>> processor, notes, params["POINT", "UNITS"].value
    ('Intel', (), ['mm'])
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


def _text(raw: bytes) -> str:
    """UTF-8 where the bytes are (mocapfill writes labels so), else Latin-1 (older writers)."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _decode_value(raw: bytes, ptype: int, dims: tuple[int, ...], processor: str) -> object:
    if ptype == -1:
        if len(dims) <= 1:
            return _text(raw).rstrip(" \x00")
        width = dims[0]
        return [_text(raw[i:i + width]).rstrip(" \x00") for i in range(0, len(raw), width)] if width else []
    if ptype == 1:
        return np.frombuffer(raw, dtype=np.int8).astype(np.int64)
    if ptype == 2:
        return np.frombuffer(raw, dtype=_int_dtype(processor)).astype(np.int64)
    return decode_floats(raw, processor)


def first_number(params: dict, group: str, name: str) -> float | None:
    """The first value of a numeric parameter, or None where it is absent, text, empty or not finite.

    Examples
    --------
    >>> params = read_layout(build_c3d(np.ones((2, 1, 3)), ["LSHO"], 100.0, "mm")).parameters
    >>> first_number(params, "POINT", "RATE"), first_number(params, "POINT", "UNITS"), first_number(params, "NO", "SUCH")
    (100.0, None, None)
    """
    p = params.get((group, name))
    if p is None or isinstance(p.value, (str, list)) or len(p.value) == 0:
        return None
    v = float(p.value[0])
    return v if np.isfinite(v) else None


def strings(params: dict, group: str, name: str) -> list[str]:
    """A text parameter's strings as a list (one string for a 1-D one); empty where it is absent or numeric.

    Examples
    --------
    >>> params = read_layout(build_c3d(np.ones((2, 2, 3)), ["LSHO", "RSHO"], 100.0, "mm")).parameters
    >>> strings(params, "POINT", "LABELS"), strings(params, "POINT", "UNITS"), strings(params, "POINT", "RATE")
    (['LSHO', 'RSHO'], ['mm'], [])
    """
    p = params.get((group, name))
    if p is None:
        return []
    return [p.value] if isinstance(p.value, str) else list(p.value) if isinstance(p.value, list) else []


def _words(param: Parameter | None) -> np.ndarray | None:
    """A parameter's numbers as unsigned 16-bit words, whatever type its writer stored them
    in (Vicon: integers; ezc3d's Python writer: floats), or None when it holds no numbers."""
    if param is None or isinstance(param.value, (str, list)):
        return None
    values = np.asarray(param.value, dtype=np.float64)
    if not np.isfinite(values).all():
        return None
    return np.round(values).astype(np.int64) & WORD_MAX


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
    >>> contents = read_layout(build_c3d(np.ones((3, 2, 3)), ["LSHO", "RSHO"], 120.0, "mm", first_frame=10))
    >>> contents.layout.n_frames, contents.layout.first_frame, contents.layout.rate
    (3, 10, 120.0)
    >>> read_layout(b"\\x00" * 512)
    Traceback (most recent call last):
    ...
    mocapfill.io.c3d_format.C3DFormatError: not a C3D file (no C3D signature in the header)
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
    >>> pos = np.arange(1.0, 13.0).reshape(2, 2, 3)
    >>> pos[1, 0] = np.nan
    >>> blob = build_c3d(pos, ["LSHO", "RSHO"], 100.0, "mm")
    >>> xyz, missing = read_points(blob, read_layout(blob).layout)
    >>> missing.tolist()
    [[False, False], [True, False]]
    >>> xyz[1, 1].tolist()
    [10.0, 11.0, 12.0]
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

    Examples
    --------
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
    >>> blob = build_c3d(np.ones((4, 2, 3)), ["LSHO", "RSHO"], 100.0, "mm")
    >>> blob[1] == 0x50, read_layout(blob).layout.n_frames  # the C3D signature; the frames read back
    (True, 4)
    >>> build_c3d(np.ones((0, 2, 3)), ["LSHO", "RSHO"], 100.0, "mm")
    Traceback (most recent call last):
    ...
    mocapfill.io.c3d_format.C3DFormatError: a C3D file needs at least one frame; this take has none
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
