"""A C3D file's parameter section, read record by record: every :class:`Parameter` as stored
(group, name, type, dimensions, value), parsing stopped with a note at the first record that
does not fit in the file, and the helpers that take numbers and strings out of them.

It stands alone because the parameter section is its own structure in the file, a linked
list of group and parameter records, apart from the header's and the data's fixed layout
(:mod:`.c3d_format`), which reads it first. Everything here is pure: bytes in, values out.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from .c3d_numbers import BLOCK, PROCESSORS, WORD_MAX, C3DFormatError, _int_dtype, decode_floats


_MAX_RECORDS = 20000


@dataclass(frozen=True)
class Parameter:
    """One parameter of a C3D parameter section, as stored: its group, name, type, dimensions and value.

    Examples
    --------
    >>> from mocapfill.io.c3d_build import build_c3d
    >>> from mocapfill.io.c3d_format import read_layout
    >>> blob = build_c3d(np.ones((2, 2, 3)), ["LSHO", "RSHO"], 100.0, "mm")
    >>> read_layout(blob).parameters["POINT", "LABELS"]
    Parameter(group='POINT', name='LABELS', type=-1, dims=(4, 2), value=['LSHO', 'RSHO'])
    """
    group: str
    name: str
    type: int  # -1 char, 1 byte, 2 int16, 4 float
    dims: tuple[int, ...]
    value: object  # str or list[str] for chars, a flat numpy array for numbers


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
    >>> from mocapfill.io.c3d_build import build_c3d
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
    >>> from mocapfill.io.c3d_build import build_c3d
    >>> from mocapfill.io.c3d_format import read_layout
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
    >>> from mocapfill.io.c3d_build import build_c3d
    >>> from mocapfill.io.c3d_format import read_layout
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
