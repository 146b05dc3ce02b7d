"""What a batch is made of: a :class:`Job` (one input file and the output it is filled to) and
its :class:`FileRecord` (what became of the file: filled, skipped or failed, with its figures),
checked field by field when read back from a summary, and :func:`record_of` a finished fill.

It stands alone because everything that fills files speaks it: one file (``fill_file``), a
batch's processes (``batch``), Dask workers (``cluster``) and the summary they all write and a
resumed batch reads back (``summary``).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..fills import FillResult
from ..io.errors import printable


@dataclass(frozen=True)
class Job:
    """One input file and the output it is filled to.

    Examples
    --------
    >>> job = Job(Path("takes/walk.c3d"), Path("out/walk.trc"))
    >>> job.source.name, job.output.suffix
    ('walk.c3d', '.trc')
    """

    source: Path
    output: Path


#: what became of a file: filled, skipped (its output existed), failed
STATUSES = ("filled", "skipped", "failed")


def _count(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _counts(v: object) -> bool:
    return isinstance(v, dict) and all(isinstance(k, str) and _count(n) for k, n in v.items())


def _shares(v: object) -> bool:
    return isinstance(v, dict) and all(isinstance(k, str) and _number(x) and 0 <= x <= 1 for k, x in v.items())


#: each field of a record and the check a value read back from a summary must pass
def _number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


_RECORD_FIELDS = {
    "file": lambda v: isinstance(v, str), "output": lambda v: isinstance(v, str),
    "status": lambda v: isinstance(v, str), "frames": _count, "markers": _count, "samples_filled": _count,
    "gaps_filled": _count, "gaps_left": _count, "left_reasons": _counts, "shares": _shares,
    "seconds": lambda v: _number(v) and v >= 0,
    "error": lambda v: isinstance(v, str),
    "notes": lambda v: isinstance(v, list) and all(isinstance(n, str) for n in v),
}


@dataclass
class FileRecord:
    """What became of one input file: ``status`` is ``"filled"``, ``"skipped"`` (its output
    existed: a resumed batch) or ``"failed"`` (``error`` says why, in one line).

    Examples
    --------
    >>> record = FileRecord("walk.c3d", "out/walk.c3d", "filled", frames=60, samples_filled=15)
    >>> FileRecord.from_dict(record.to_dict()) == record
    True
    >>> FileRecord.from_dict({**record.to_dict(), "status": "done"})
    Traceback (most recent call last):
    ...
    ValueError: status 'done' is not one of filled, skipped, failed
    """

    file: str
    output: str
    status: str
    frames: int | None = None
    markers: int | None = None
    samples_filled: int | None = None
    gaps_filled: int | None = None
    gaps_left: int | None = None
    #: why gaps were left, with how many gaps each
    left_reasons: dict[str, int] = field(default_factory=dict)
    #: the methods the filled samples came from, each one's share
    shares: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0
    error: str | None = None
    #: what the output could not keep of the input, and other lines worth reading
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: object) -> "FileRecord":
        """The record a summary holds (:meth:`to_dict`'s), checked field by field: ValueError
        saying what is wrong, for a field this version does not know or a value of the wrong
        kind (a resumed batch reads its earlier summary back through this)."""
        if not isinstance(d, dict):
            raise ValueError("not a record (a JSON object)")
        unknown = sorted(set(d) - set(_RECORD_FIELDS))
        if unknown:
            raise ValueError(f"field {printable(str(unknown[0]))!r} is not one this mocapfill writes")
        for name in ("file", "output", "status"):
            if not isinstance(d.get(name), str):
                raise ValueError(f"{name} is not a string")
        if d["status"] not in STATUSES:
            raise ValueError(f"status {printable(d['status'])!r} is not one of {', '.join(STATUSES)}")
        for name, kind in _RECORD_FIELDS.items():
            value = d.get(name)
            if value is None and name in ("frames", "markers", "samples_filled", "gaps_filled", "gaps_left",
                                          "error"):
                continue
            if name in d and not kind(value):
                raise ValueError(f"{name} holds {type(value).__name__} {printable(repr(value))[:40]}, not what a "
                                 "summary holds there")
        return cls(**d)


def record_of(result: FillResult, source: str, output: str, seconds: float, notes: list[str]) -> FileRecord:
    """The record of a finished fill.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import LinearFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = pos[:5, 6] = np.nan
    >>> record = record_of(LinearFill().fit_transform(take.with_positions(pos)), "walk.c3d", "out/walk.c3d", 0.01, [])
    >>> record.status, record.samples_filled, record.gaps_left, record.shares
    ('filled', 15, 1, {'linear': 1.0})
    """
    reasons = Counter(lg.reason for lg in result.left)
    return FileRecord(source, output, "filled", result.motion.n_frames, int(result.motion.fillable.sum()),
                      result.n_filled, result.n_gaps_filled, len(result.left), dict(reasons),
                      {k: round(v, 4) for k, v in (result.shares or {result.method: 1.0}).items()} if result.n_filled else {},
                      round(seconds, 3), None, notes)
