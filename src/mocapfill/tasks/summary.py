"""A batch's summary beside its outputs: ``mocapfill-summary.csv`` and ``.json``, one row per
file (:func:`write_summary`, under a lock on the folder so that two batches into one folder
write one at a time), read back by a resumed batch (:func:`earlier_records`) to give the files
it skips their figures (:func:`skipped`), and the output folder checked before any work
(:func:`check_output_folder`).

It stands alone because it is the batch's record on disk, apart from how the files are
filled: the batch here and the command line both read and write it.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Iterator, Sequence

from ..io import MotionFileError
from ..io.atomic import atomic_path
from ..io.errors import printable
from ..io.jsonfile import read_json
from .records import FileRecord, Job

SUMMARY = "mocapfill-summary"  # the summary's name in the output folder (.csv, .json)


COLUMNS = ("file", "output", "status", "frames", "markers", "samples_filled", "gaps_filled", "gaps_left",
           "left_reasons", "shares", "seconds", "error")


def skipped(job: Job, earlier: dict[str, dict], notes: Sequence[str] = ("output existed",)) -> FileRecord:
    """The record of a job whose output exists: the figures of the run that filled it where a
    summary (``earlier``, by input file) has them, else ``notes``.

    Examples
    --------
    >>> job = Job(Path("takes/walk.c3d"), Path("out/walk.c3d"))
    >>> skipped(job, {}).notes
    ['output existed']
    >>> earlier = {"takes/walk.c3d": FileRecord("takes/walk.c3d", "out/walk.c3d", "filled", frames=60).to_dict()}
    >>> record = skipped(job, earlier)
    >>> record.status, record.frames, record.notes
    ('skipped', 60, ['output existed: filled by an earlier run'])
    """
    before = earlier.get(str(job.source))
    if before and before.get("status") in ("filled", "skipped") and before.get("frames") is not None \
            and before.get("output") == str(job.output):
        record = FileRecord(**{**before, "status": "skipped"})
        note = "output existed: filled by an earlier run"
        record.notes = [n for n in record.notes if n != note] + [note]
        return record
    return FileRecord(str(job.source), str(job.output), "skipped", notes=list(notes))


def check_output_folder(outdir: str | os.PathLike[str]) -> None:
    """MotionFileError, before any work, for an output folder a batch could not fill: one
    under a file, one it cannot create or write in, or one whose summary's place holds a
    folder (every fill would be done and its summary lost).

    Examples
    --------
    >>> import tempfile
    >>> root = Path(tempfile.mkdtemp())
    >>> check_output_folder(root / "out" / "day1")  # made later, inside a writable folder: fine
    >>> _ = (root / "file").write_text("")
    >>> check_output_folder(root / "file" / "out")
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...file/out: ...file is a file, not a folder: the batch cannot make its output folder there
    """
    outdir = Path(outdir)
    try:
        folder = outdir
        while not folder.exists() and folder != folder.parent:
            if folder.is_symlink():
                raise MotionFileError(outdir, f"{printable(str(folder))} is a symbolic link to nothing")
            folder = folder.parent
        if not folder.is_dir():
            raise MotionFileError(outdir, f"{printable(str(folder))} is a file, not a folder: the batch cannot make "
                                          "its output folder there")
        for suffix in (".csv", ".json"):
            summary = outdir / f"{SUMMARY}{suffix}"
            if summary.is_dir():
                raise MotionFileError(summary, "the batch's summary goes here, and this is a folder")
    except OSError as exc:  # a name too long, a loop of links
        raise MotionFileError(outdir, f"cannot be a batch's output folder ({exc.strerror or exc})") from None
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{SUMMARY}.", suffix=".probe", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise MotionFileError(outdir, f"cannot write in folder {printable(str(folder))} ({exc.strerror or exc})") \
            from None


def earlier_records(outdir: str | os.PathLike[str]) -> dict[str, dict]:
    """The records of an earlier run's summary in ``outdir``, by input file (empty if there is
    none). A summary this mocapfill did not write (damaged, of fields it does not know, nested
    beyond what a summary holds) is a MotionFileError naming it: the batch would otherwise
    write over it.

    Examples
    --------
    >>> import tempfile
    >>> out = Path(tempfile.mkdtemp())
    >>> earlier_records(out)  # no summary yet
    {}
    >>> _ = write_summary([FileRecord("takes/walk.c3d", str(out / "walk.c3d"), "filled", frames=60)], out)
    >>> earlier_records(out)["takes/walk.c3d"]["frames"]
    60
    >>> _ = (out / "mocapfill-summary.json").write_text('{"files": 3}')
    >>> earlier_records(out)
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...mocapfill-summary.json: not a mocapfill batch summary (no list of files); move it away to start afresh
    """
    path = Path(outdir) / f"{SUMMARY}.json"
    if not path.exists():
        return {}
    try:
        data = read_json(path, "batch summary")
    except (ValueError, RecursionError) as exc:
        raise MotionFileError(path, str(exc).removeprefix(f"{path}: ") if isinstance(exc, ValueError)
                              else "cannot read batch summary (nested too deeply)") from None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, list):
        raise MotionFileError(path, "not a mocapfill batch summary (no list of files); move it away to start afresh")
    records = {}
    for n, entry in enumerate(files, start=1):
        try:
            record = FileRecord.from_dict(entry)
        except ValueError as exc:
            raise MotionFileError(path, f"file {n} of the summary: {exc}; move the summary away to start "
                                        "afresh") from None
        records[record.file] = record.to_dict()
    return records


def write_summary(records: Sequence[FileRecord], outdir: str | os.PathLike[str], extra: dict | None = None
                  ) -> tuple[Path, Path]:
    """``mocapfill-summary.csv`` and ``.json`` in ``outdir`` (written atomically): one row per
    file; the JSON also holds the totals and ``extra`` (the run's settings).

    Examples
    --------
    >>> import json, tempfile
    >>> out = Path(tempfile.mkdtemp())
    >>> records = [FileRecord("walk.c3d", str(out / "walk.c3d"), "filled", frames=60, samples_filled=15),
    ...            FileRecord("run.c3d", str(out / "run.c3d"), "failed", error="run.c3d: file is empty")]
    >>> csv_path, json_path = write_summary(records, out, extra={"method": "linear"})
    >>> csv_path.name, json_path.name
    ('mocapfill-summary.csv', 'mocapfill-summary.json')
    >>> [f["status"] for f in json.loads(json_path.read_text())["files"]]
    ['filled', 'failed']
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    with _folder_lock(outdir):  # two batches into one folder: one summary written at a time
        try:  # a file another batch into this folder filled meanwhile: its figures, from its summary
            fresh = earlier_records(outdir)
        except MotionFileError:
            fresh = {}
        records = [skipped(Job(Path(r.file), Path(r.output)), fresh, r.notes)
                   if r.status == "skipped" and r.frames is None else r for r in records]
        return _write_summary_files(records, outdir, extra)


@contextlib.contextmanager
def _folder_lock(folder: Path) -> Iterator[None]:
    """An exclusive lock on ``folder`` itself (flock on its descriptor: no lock file is left)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def _write_summary_files(records: Sequence[FileRecord], outdir: Path, extra: dict | None) -> tuple[Path, Path]:
    rows = [r.to_dict() for r in records]
    text = io.StringIO()
    w = csv.DictWriter(text, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in rows:
        flat = dict(row)
        flat["left_reasons"] = "; ".join(f"{n} {k}" for k, n in row["left_reasons"].items())
        flat["shares"] = "; ".join(f"{k} {100 * v:.0f} %" for k, v in row["shares"].items())
        w.writerow(flat)
    totals = {s: sum(r.status == s for r in records) for s in ("filled", "skipped", "failed")}
    payload = {"totals": {"files": len(records), **totals,
                          "samples_filled": sum(r.samples_filled or 0 for r in records if r.status == "filled"),
                          "seconds": round(sum(r.seconds for r in records if r.status == "filled"), 3)},
               **(extra or {}), "files": rows}
    paths = outdir / f"{SUMMARY}.csv", outdir / f"{SUMMARY}.json"
    # a file name that is not UTF-8 is kept as its bytes in the CSV (what the file system holds)
    # and as \\udcXX escapes in the JSON (ASCII); both read back to the same name
    for path, content in zip(paths, (text.getvalue(), json.dumps(payload, indent=1, allow_nan=False) + "\n")):
        try:
            with atomic_path(path) as tmp:
                tmp.write_text(content, encoding="utf-8", errors="surrogateescape")
        except OSError as exc:
            raise MotionFileError(path, f"cannot write the batch's summary ({exc.strerror or exc})") from None
    return paths
