"""The per-sample uncertainty file (``mocapfill fill ... --uncertainty sigma.csv``): one row per
filled sample, ``frame,marker,sigma_mm,method``, frame as the file numbers it (its first frame
and on), in frame order then the take's marker order. ``mocapfill report`` reads it back to
colour the filled samples and draw their ±2σ bands.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import atomic_path, check_output_path
from .errors import MotionFileError

HEADER = ("frame", "marker", "sigma_mm", "method")


@dataclass(frozen=True)
class SampleSigmas:
    """σ (mm, NaN where not given) and the filling method's index into ``methods`` (-1 where
    none) per (frame, point) of a take."""

    sigma: np.ndarray
    source: np.ndarray
    methods: tuple[str, ...]


def write_sigma_csv(path: str | os.PathLike[str], labels: list[str], first_frame: int, result,
                    force: bool = False) -> int:
    """Write a row per sample a fill (``FillResult``) filled, with its σ (empty where the method
    gives none) and the method it came from. Returns the rows written."""
    path = Path(path)
    check_output_path(path, (), force, (".csv",))
    fr, pt = np.nonzero(result.filled)
    names = [result.method] * fr.size if result.source is None else \
        [result.source_names[i] for i in result.source[fr, pt]]
    values = np.full(fr.size, np.nan) if result.sigma is None else result.sigma[fr, pt]
    text = io.StringIO()
    w = csv.writer(text, lineterminator="\n")
    w.writerow(HEADER)
    for f, p, s, m in zip((fr + first_frame).tolist(), pt.tolist(), values.tolist(), names):
        w.writerow((f, labels[p], "" if s != s else f"{s:.3f}", m))
    with atomic_path(path, overwrite=force) as tmp:
        tmp.write_text(text.getvalue())
    return int(fr.size)


def read_sigma_csv(path: str | os.PathLike[str], labels: list[str], first_frame: int, shape: tuple[int, int]
                   ) -> SampleSigmas:
    """Read a file :func:`write_sigma_csv` wrote, for a take of these labels and ``shape``
    (frames, points); MotionFileError for another file or another take."""
    path = Path(path)
    index = {name: i for i, name in enumerate(labels)}
    sigma = np.full(shape, np.nan)
    source = np.full(shape, -1, dtype=np.int16)
    methods: dict[str, int] = {}
    try:
        with open(path, newline="") as fh:
            rows = csv.reader(fh)
            if tuple(next(rows, ())) != HEADER:
                raise MotionFileError(path, f"not a mocapfill uncertainty file (header {', '.join(HEADER)})")
            for n, row in enumerate(rows, start=2):
                if len(row) != 4:
                    raise MotionFileError(path, f"line {n}: {len(row)} fields, not 4")
                frame, marker, value, method = row
                if marker not in index:
                    raise MotionFileError(path, f"line {n}: marker {marker!r} is not in the take")
                f = int(frame) - first_frame
                if not 0 <= f < shape[0]:
                    raise MotionFileError(path, f"line {n}: frame {frame} is outside the take")
                p = index[marker]
                sigma[f, p] = float(value) if value else np.nan
                source[f, p] = methods.setdefault(method, len(methods))
    except (OSError, UnicodeDecodeError) as exc:
        raise MotionFileError(path, f"cannot read ({exc})") from None
    except ValueError as exc:
        raise MotionFileError(path, f"bad number ({exc})") from None
    return SampleSigmas(sigma, source, tuple(methods))
