"""The per-sample uncertainty file (``mocapfill fill ... --uncertainty sigma.csv``): one row per
filled sample, ``frame,marker,sigma_mm,method``, frame as the file numbers it (its first frame
and on), in frame order then the take's marker order. ``mocapfill report`` reads it back to
colour the filled samples and draw their ±2σ bands.

Its first line, before the header, names the take it describes::

    # mocapfill uncertainty v1 take=<64 hex digits: Motion.fingerprint() of the take before the fill>
    frame,marker,sigma_mm,method
    101,LFWT,4.213,pca

The fingerprint is a comment line rather than a column so that the rows stay the four columns
a user plots (``pandas.read_csv(path, skiprows=1)``; a spreadsheet shows it as one cell above
the header), and rather than a file beside it so that the σ file cannot lose it. Without it, a
σ file of another take with the same labels and length would be read as this one's (the report
would then say that every gap was left); ``read_sigma_csv`` refuses such a file, and one with no
fingerprint line (not written by this version of mocapfill).

The file is read as untrusted: every refusal is one line naming the file, the line and the
problem, and nothing of what it holds goes further unchecked (its method names are mocapfill's
own, its σ finite and not negative, each sample given once).
"""

from __future__ import annotations

import csv
import io
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.atomic import check_output_path, write_text
from ..io.errors import MotionFileError
from ..methods import METHOD_NAMES
from ..motion import Motion
from ..io.inputs import check_input_file

HEADER = ("frame", "marker", "sigma_mm", "method")
#: the first line's start; the take's fingerprint follows it
MAGIC = "# mocapfill uncertainty v1 take="
FINGERPRINT = re.compile(r"[0-9a-f]{64}")
FRAME = re.compile(r"-?[0-9]{1,18}")  # what the writer writes: no sign but '-', no space, no '_', ASCII digits
SIGMA = re.compile(r"[0-9]{1,15}(\.[0-9]{1,15})?")  # finite and not negative by its form
SHOWN = 40  # characters of a field that a refusal quotes


@dataclass(frozen=True)
class SampleSigmas:
    """σ (mm, NaN where not given) and the filling method's index into ``methods`` (-1 where
    none) per (frame, point) of a take.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill.fills import LinearFill
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> gappy = gappy
    >>> path = Path(tempfile.mkdtemp()) / "walk.sigma.csv"
    >>> write_sigma_csv(path, gappy, LinearFill().fit_transform(gappy))
    15
    >>> sigmas = read_sigma_csv(path, gappy)
    >>> sigmas.methods, int((sigmas.source == 0).sum()), bool(np.isnan(sigmas.sigma).all())  # linear gives no σ
    (('linear',), 15, True)
    """

    sigma: np.ndarray
    source: np.ndarray
    methods: tuple[str, ...]


def sigma_csv_text(take: Motion, result) -> tuple[str, int]:
    """(the file's text, its rows) for a fill (``FillResult``) of ``take``, the take as read
    before the fill (its fingerprint is what the file names): a row per sample the fill filled,
    with its σ (empty where the method gives none) and the method it came from. Apart from
    writing, so that ``fill`` can make every output before it writes any.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import LinearFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:22, 5] = np.nan
    >>> gappy = take.with_positions(pos)
    >>> text, rows = sigma_csv_text(gappy, LinearFill().fit_transform(gappy))
    >>> print(text.replace(gappy.fingerprint(), "<fingerprint>"))
    # mocapfill uncertainty v1 take=<fingerprint>
    frame,marker,sigma_mm,method
    21,Male:LKNE,,linear
    22,Male:LKNE,,linear
    """
    fr, pt = np.nonzero(result.filled)
    names = [result.method] * fr.size if result.source is None else \
        [result.source_names[i] for i in result.source[fr, pt]]
    values = np.full(fr.size, np.nan) if result.sigma is None else result.sigma[fr, pt]
    text = io.StringIO()
    text.write(f"{MAGIC}{take.fingerprint()}\n")
    w = csv.writer(text, lineterminator="\n")
    w.writerow(HEADER)
    for f, p, s, m in zip((fr + take.first_frame).tolist(), pt.tolist(), values.tolist(), names):
        w.writerow((f, take.labels[p], "" if s != s else f"{s:.3f}", m))
    return text.getvalue(), int(fr.size)


def write_sigma_csv(path: str | os.PathLike[str], take: Motion, result, force: bool = False) -> int:
    """Write :func:`sigma_csv_text` to ``path`` atomically (an existing file needs ``force``).
    Returns the rows written.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill.fills import LinearFill
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> gappy = gappy
    >>> result = LinearFill().fit_transform(gappy)
    >>> path = Path(tempfile.mkdtemp()) / "walk.sigma.csv"
    >>> write_sigma_csv(path, gappy, result)
    15
    >>> write_sigma_csv(path.with_suffix(".txt"), gappy, result)
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...walk.sigma.txt: cannot write '.txt' files; mocapfill writes .csv
    """
    path = Path(path)
    check_output_path(path, (), force, (".csv",))
    text, rows = sigma_csv_text(take, result)
    write_text(path, text, overwrite=force)
    return rows


def _shown(text: str) -> str:
    """A field as a refusal quotes it: its repr (one line, whatever it holds), cut short."""
    return repr(text) if len(text) <= SHOWN else repr(text[:SHOWN]) + "..."


def read_sigma_csv(path: str | os.PathLike[str], take: Motion, take_name: str = "the take") -> SampleSigmas:
    """Read a file :func:`write_sigma_csv` wrote of ``take`` (the take before the fill; called
    ``take_name`` in refusals). MotionFileError, naming the file in one line, for a file without
    the take's fingerprint (another take's, or not written by this mocapfill) and for any row
    that is not one the writer writes.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill.fills import LinearFill
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> gappy = gappy
    >>> path = Path(tempfile.mkdtemp()) / "walk.sigma.csv"
    >>> write_sigma_csv(path, gappy, LinearFill().fit_transform(gappy))
    15
    >>> int((read_sigma_csv(path, gappy).source >= 0).sum())
    15
    >>> read_sigma_csv(path, take, "walk.c3d")  # the take without the gaps: another fingerprint
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...: is the uncertainty file of another take, not of walk.c3d (its take fingerprint differs)
    """
    path = Path(path)
    shape = take.missing.shape
    index = {name: i for i, name in enumerate(take.labels)}
    sigma = np.full(shape, np.nan)
    source = np.full(shape, -1, dtype=np.int8)
    methods: dict[str, int] = {}
    check_input_file(path, "uncertainty file")  # a FIFO or a device would block or never end
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            first = fh.readline(len(MAGIC) + 66).rstrip("\r\n")
            if not (first.startswith(MAGIC) and FINGERPRINT.fullmatch(first[len(MAGIC):])):
                raise MotionFileError(path, "not an uncertainty file written by this mocapfill version "
                                            f"(no take fingerprint: its first line is not '{MAGIC}...')")
            if first[len(MAGIC):] != take.fingerprint():
                raise MotionFileError(path, f"is the uncertainty file of another take, not of {take_name} "
                                            "(its take fingerprint differs)")
            rows = csv.reader(fh, strict=True)
            if tuple(next(rows, ())) != HEADER:
                raise MotionFileError(path, f"line 2: not a mocapfill uncertainty file (header {','.join(HEADER)})")
            for row in rows:
                n = rows.line_num + 1  # the fingerprint line was read before the reader
                if len(row) != 4:
                    raise MotionFileError(path, f"line {n}: {len(row)} fields, not 4")
                if any("\0" in field for field in row):
                    raise MotionFileError(path, f"line {n}: holds a NUL character")
                frame, marker, value, method = row
                if not FRAME.fullmatch(frame):
                    raise MotionFileError(path, f"line {n}: frame {_shown(frame)} is not a whole number")
                if marker not in index:
                    raise MotionFileError(path, f"line {n}: marker {_shown(marker)} is not in {take_name}")
                if value and not SIGMA.fullmatch(value):
                    raise MotionFileError(path, f"line {n}: sigma_mm {_shown(value)} is not a finite number "
                                                "of mm, 0 or more")
                if method not in METHOD_NAMES:
                    raise MotionFileError(path, f"line {n}: method {_shown(method)} is not one this mocapfill "
                                                "fills with")
                f = int(frame) - take.first_frame
                if not 0 <= f < shape[0]:
                    raise MotionFileError(path, f"line {n}: frame {frame} is outside {take_name}")
                p = index[marker]
                if not take.missing[f, p]:
                    raise MotionFileError(path, f"line {n}: frame {frame} of marker {_shown(marker)} was observed "
                                                f"in {take_name}; a σ file names filled samples only")
                if source[f, p] >= 0:
                    raise MotionFileError(path, f"line {n}: frame {frame} of marker {_shown(marker)} is given twice")
                sigma[f, p] = float(value) if value else np.nan
                source[f, p] = methods.setdefault(method, len(methods))
    except (OSError, UnicodeDecodeError) as exc:
        raise MotionFileError(path, f"cannot read ({exc})") from None
    except csv.Error as exc:  # a field over the csv module's limit, a stray quote
        raise MotionFileError(path, f"line {rows.line_num + 1}: not CSV ({exc})") from None
    return SampleSigmas(sigma, source, tuple(methods))
