"""The C3D format's numbers: its limits (blocks, 16-bit words, bytes), the processors a file
is written for (Intel, DEC, MIPS) and how each stores its floats and integers, and the
:class:`C3DFormatError` every C3D module raises.

It stands alone because every other C3D module builds on it: the parameter section
(:mod:`.c3d_parameters`), the layout and point samples (:mod:`.c3d_format`) and a new file
(:mod:`.c3d_build`). Everything here is pure: bytes in, values out; no file is opened.
"""

from __future__ import annotations

import numpy as np


BLOCK = 512
#: The format's own limits: an unsigned 16-bit word (header frame counts, POINT:FRAMES) and a
#: byte (a parameter's dimensions, the parameter section's block count).
WORD_MAX = 0xFFFF
BYTE_MAX = 0xFF
PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}


class C3DFormatError(ValueError):
    """The bytes are not a C3D file mocapfill can read; the message says why, in one line.

    Examples
    --------
    >>> from mocapfill.io.c3d_format import read_layout
    >>> read_layout(b"not a c3d file")
    Traceback (most recent call last):
    ...
    mocapfill.io.c3d_numbers.C3DFormatError: truncated: 14 bytes, shorter than a C3D header
    """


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
