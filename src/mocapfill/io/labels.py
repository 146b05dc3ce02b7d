"""Which marker labels a format can hold so that they read back as they were written.

A label travels through a text format as a cell: TRC separates cells by tabs and rows by
line ends, CSV rows by line ends (a C3D label is a counted string), and every reader (C3D's fixed-width, space-padded labels
among them) strips the blanks about a cell. A label holding a control character or a line
separator, or starting or ending with a blank, would come back as another label, as several,
or break the file; CSV cannot tell two columns of one name apart; a C3D label holds at most
255 bytes. Such a take is refused before any work, naming the label, rather than written
into a file that does not read back.

Examples
--------
>>> label_problem("Male:LSHO", ".trc") is None
True
>>> label_problem("L\\tSHO", ".trc")
"label 'L\\\\tSHO' holds a control character ('\\\\t'), which TRC cannot store"
>>> label_problem(" LSHO", ".csv")
"label ' LSHO' starts or ends with a blank, which CSV readers strip"
"""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

from ..motion import Motion
from .c3d_numbers import BYTE_MAX
from .errors import MotionFileError

_FORMAT = {".c3d": "C3D", ".trc": "TRC", ".csv": "CSV"}
#: what ends a line for the text readers (``str.splitlines``), and NUL, which marks a binary file
_LINE_BREAKS = frozenset("\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029\x00")


def label_problem(label: str, suffix: str) -> str | None:
    """Why ``label`` cannot be written to a file of ``suffix`` (``.c3d``, ``.trc``, ``.csv``) and
    read back the same, or None where it can.

    Examples
    --------
    >>> label_problem("Male:LSHO", ".c3d") is None
    True
    >>> label_problem("", ".csv")
    'a marker has no label, which CSV cannot store (its reader names such a column *N)'
    >>> label_problem("L\\tSHO", ".c3d") is None  # a C3D label is a counted string: any character
    True
    """
    fmt = _FORMAT.get(suffix.lower(), suffix.lstrip(".").upper())
    breaks = _LINE_BREAKS | ({"\t"} if suffix.lower() == ".trc" else set())
    bad = next((c for c in label if c in breaks), None)
    if bad is not None and suffix.lower() != ".c3d":  # a C3D label is a counted string
        return f"label {label!r} holds a control character ({bad!r}), which {fmt} cannot store"
    if not label and suffix.lower() in (".trc", ".csv"):
        return f"a marker has no label, which {fmt} cannot store (its reader names such a column *N)"
    if label != label.strip():
        return f"label {label!r} starts or ends with a blank, which {fmt} readers strip"
    if suffix.lower() == ".c3d" and len(label.encode("utf-8")) > BYTE_MAX:
        return f"label {label[:20]!r}... is longer than the {BYTE_MAX} bytes a C3D label can hold"
    return None


def check_labels(motion: Motion, path: str | os.PathLike[str]) -> None:
    """MotionFileError naming ``path`` if a label of ``motion`` cannot be written there and read
    back (see :func:`label_problem`); a C3D written back over its own source keeps the source's
    labels byte for byte and is always fine.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill.motion import Motion
    >>> take = Motion(np.zeros((1, 2, 3)), ("LSHO", "LSHO"), rate=100.0)
    >>> check_labels(take, "out.trc")  # TRC names each marker's columns apart: fine
    >>> check_labels(take, "out.csv")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: out.csv: label 'LSHO' names two markers, and a CSV column's name is its marker; rename one or write C3D or TRC
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".c3d" and motion.info.get("format") == "c3d" and motion.source is not None:
        return
    for label in motion.labels:
        problem = label_problem(label, suffix)
        if problem:
            raise MotionFileError(path, f"{problem}; rename the marker or write another format")
    if suffix == ".csv":
        twice = [lab for lab, n in Counter(motion.labels).items() if n > 1 and lab]
        if twice:
            raise MotionFileError(path, f"label {twice[0]!r} names two markers, and a CSV column's name is "
                                        "its marker; rename one or write C3D or TRC")
