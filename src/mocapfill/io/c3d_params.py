"""A small, defensive reader of a C3D parameter section, independent of ezc3d.

ezc3d adjusts some parameters (POINT:FRAMES) to the data it managed to read, so a
truncated file cannot be told from a short one through it; this reader gives the values as
stored. It never reads past the section and stops at the first malformed record.
"""

from __future__ import annotations

import struct

import numpy as np


def _dec_to_ieee(raw: bytes) -> float:
    """DEC (VAX F) float: swap the 16-bit words, read as IEEE, divide by 4."""
    b = raw[2:4] + raw[0:2]
    return struct.unpack("<f", b)[0] / 4.0 if any(raw) else 0.0


def read_parameters(blob: bytes, param_block: int, processor: str) -> dict[tuple[str, str], object]:
    """Parameters {(GROUP, NAME): first value} of integer and float types, as stored."""
    start = (param_block - 1) * 512
    if start + 4 > len(blob):
        return {}
    n_blocks = blob[start + 2]
    end = min(len(blob), start + max(1, n_blocks) * 512)
    pos = start + 4
    groups: dict[int, str] = {}
    params: list[tuple[int, str, object]] = []
    big = processor == "MIPS"
    fmt_h = ">h" if big else "<h"
    for _ in range(100000):
        if pos + 2 > end:
            break
        name_len = abs(struct.unpack("b", blob[pos:pos + 1])[0])
        gid = struct.unpack("b", blob[pos + 1:pos + 2])[0]
        if name_len == 0:
            break
        name = blob[pos + 2:pos + 2 + name_len].decode("latin-1").strip().upper()
        p = pos + 2 + name_len
        if p + 2 > end:
            break
        offset = struct.unpack(fmt_h, blob[p:p + 2])[0]
        if gid < 0:
            groups[-gid] = name
        else:
            q = p + 2
            if q + 2 <= end:
                ptype = struct.unpack("b", blob[q:q + 1])[0]
                ndim = blob[q + 1]
                dims = list(blob[q + 2:q + 2 + ndim])
                d = q + 2 + ndim
                count = int(np.prod(dims)) if dims else 1
                value: object = None
                if ptype == 2 and d + 2 <= end and count >= 1:
                    value = struct.unpack(fmt_h, blob[d:d + 2])[0]
                elif ptype == 4 and d + 4 <= end and count >= 1:
                    raw = blob[d:d + 4]
                    value = _dec_to_ieee(raw) if processor == "DEC" else struct.unpack(">f" if big else "<f", raw)[0]
                if value is not None:
                    params.append((gid, name, value))
        if offset == 0:
            break
        pos = p + offset
        if pos <= start or pos >= end:
            break
    return {(groups.get(g, "?"), n): v for g, n, v in params}
