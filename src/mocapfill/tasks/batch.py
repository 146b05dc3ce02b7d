"""Batch fills: many takes (files and whole folders) into one output folder.

The tree under each input folder is kept under the output folder; each output's format is the
one asked for or the input's. Finished outputs are skipped unless forced, so a batch that was
stopped resumes where it was. Each file is filled in a process of its own (at most ``jobs`` at
once, each on one thread of the numerical libraries, a default fill's members in its share of
the cores): a file that fails, even one whose process dies, is recorded and the others go on.
A summary (CSV and JSON, :mod:`.summary`) is written beside the outputs.
"""

from __future__ import annotations

import glob
import importlib
import multiprocessing as mp
import os
import signal
import time
from dataclasses import replace
from multiprocessing.connection import wait
from pathlib import Path
from typing import Callable, Sequence

from ..fills.parallel import available_cores, progress_bars
from ..interrupt import raise_if_stopped
from ..io import READ_SUFFIXES, WRITE_SUFFIXES, find_takes
from ..io.atomic import temporary_prefix
from ..io.errors import printable
from .cluster import parse_scheduler, run_on_cluster
from .fill_file import fill_file
from .records import FileRecord, Job
from .settings import FillSettings, SettingsError
from .summary import SUMMARY, earlier_records, skipped


STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}
#: seconds between a waiting batch's looks for a stop request whose exception was discarded
#: where it landed (:mod:`mocapfill.interrupt`): the issue asks for a stop within a few seconds
POLL_S = 0.5
#: seconds a fill told to stop has to unwind its write before it is killed; its own atomic write
#: takes milliseconds to unwind, the rest is a numerical library finishing the call it is in
END_GRACE_S = 3.0
FORMATS = tuple(s.lstrip(".") for s in WRITE_SUFFIXES)


def plan(inputs: Sequence[str | os.PathLike[str]], outdir: str | os.PathLike[str], fmt: str | None = None) -> list[Job]:
    """The jobs of a batch: every take under each input folder (its tree kept under ``outdir``)
    and each input file (at ``outdir``'s top), written as ``fmt`` (``c3d``, ``trc``, ``csv``) or
    in the input's own format. SettingsError for an input that does not exist, a format that
    cannot be written, or two inputs that would write one output.

    Examples
    --------
    >>> import tempfile
    >>> root = Path(tempfile.mkdtemp())
    >>> (root / "takes" / "day1").mkdir(parents=True)
    >>> _ = (root / "takes" / "day1" / "walk.c3d").write_bytes(b"")
    >>> _ = (root / "takes" / "run.trc").write_text("")
    >>> [str(j.output.relative_to(root)) for j in plan([root / "takes"], root / "out", fmt="csv")]
    ['out/day1/walk.csv', 'out/run.csv']
    >>> plan([root / "takes"], root / "out", fmt="bvh")
    Traceback (most recent call last):
    ...
    mocapfill.tasks.settings.SettingsError: --format 'bvh': mocapfill writes c3d, trc, csv
    """
    outdir = Path(outdir)
    if fmt is not None and fmt.lower().lstrip(".") not in FORMATS:
        raise SettingsError(f"--format {fmt!r}: mocapfill writes {', '.join(FORMATS)}")
    jobs: list[Job] = []
    out_root = _real(outdir)
    for given in map(Path, inputs):
        if not given.exists():
            raise SettingsError(f"{printable(str(given))}: no such file or folder")
        if given.is_dir() and (_real(given) == out_root or out_root in _real(given).parents):
            raise SettingsError(f"{printable(str(given))} is inside the output folder {printable(str(outdir))}: its "
                                "takes would be mixed with the outputs (and taken for outputs on a rerun); "
                                "choose an -o outside it")
        # an output folder inside an input folder holds outputs, not more inputs
        files = [f for f in find_takes(given) if not given.is_dir() or
                 (out_root not in _real(f).parents and not _earlier_output(f, given))]
        if given.is_file() and given.suffix.lower() not in READ_SUFFIXES:
            raise SettingsError(f"{printable(str(given))}: not a motion file mocapfill reads ({', '.join(READ_SUFFIXES)})")
        for f in files:
            relative = f.relative_to(given) if given.is_dir() else Path(f.name)
            suffix = f".{fmt.lower().lstrip('.')}" if fmt else f.suffix.lower()
            if suffix not in WRITE_SUFFIXES:
                raise SettingsError(f"{printable(str(f))}: {f.suffix.lstrip('.').upper()} is read but not written; "
                                    f"pass --format ({', '.join(FORMATS)})")
            jobs.append(Job(f, outdir / relative.with_suffix(suffix)))
    seen: dict[Path, Path] = {}
    for job in jobs:
        key = _real(job.output)
        if key in seen:
            raise SettingsError(f"{printable(str(seen[key]))} and {printable(str(job.source))} would both be "
                                f"written to {printable(str(job.output))}")
        seen[key] = job.source
    sources = {_real(j.source) for j in jobs}
    inside = [j for j in jobs if _real(j.output) in sources]
    if inside:
        raise SettingsError(f"{printable(str(inside[0].output))} is an input of this batch and would be overwritten; choose "
                            "another -o")
    return jobs


def _real(path: Path) -> Path:
    """The path with every link followed (``Path.resolve`` raises on a loop of links)."""
    return Path(os.path.realpath(path))


def _earlier_output(path: Path, root: Path) -> bool:
    """Whether ``path`` (under input folder ``root``) is a batch's summary or lies in a folder an
    earlier batch wrote (one holding its summary): outputs, not takes to fill again."""
    if path.name.startswith(SUMMARY):
        return True
    return any((folder / f"{SUMMARY}.json").is_file() for folder in path.parents
               if folder == root or root in folder.parents)


def run_local(jobs: Sequence[Job], settings: FillSettings = FillSettings(), n_jobs: int | None = None,
              force: bool = False, done: Callable[[FileRecord], None] = lambda r: None) -> list[FileRecord]:
    """Fill every job's file, at most ``n_jobs`` (None: every core) in processes at once, each
    with its share of the cores where it is the default fill (its member processes); every
    fill's numerical libraries on one thread, as a single fill's. Returns the records in the jobs' order; ``done`` is
    called with each as it comes. A process that dies (killed, out of memory) is its file's
    failure; an interrupt or termination ends every running fill, which leaves no output.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> root = Path(tempfile.mkdtemp())
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> write_motion(gappy, root / "walk.c3d")
    []
    >>> _ = (root / "broken.trc").write_text("not a TRC file")
    >>> jobs = [Job(root / "walk.c3d", root / "out" / "walk.c3d"), Job(root / "broken.trc", root / "out" / "broken.trc")]
    >>> records = run_local(jobs, FillSettings(method="linear"), n_jobs=1)
    >>> [(r.status, r.samples_filled) for r in records]  # one file's failure does not stop the others
    [('filled', 15), ('failed', None)]
    """
    cores = available_cores()
    n = max(1, min(n_jobs or cores, len(jobs) or 1))
    share = max(1, cores // n)
    if settings.method == "auto" and settings.jobs is None:  # auto spreads over its share itself
        settings = replace(settings, jobs=share)
    records: list[FileRecord | None] = [None] * len(jobs)
    pending = list(range(len(jobs)))[::-1]
    running: dict[int, tuple[mp.Process, object]] = {}  # job index: (process, its end of the pipe)
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    try:
        while pending or running:
            while pending and len(running) < n:
                raise_if_stopped()
                i = pending.pop()
                reader, writer = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_child, args=(jobs[i], settings, force, writer), daemon=False)
                # no signal between the fork and the bookkeeping: a child started but not yet
                # recorded would be left filling after the batch stopped (it unblocks its own)
                signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
                try:
                    proc.start()
                    running[i] = (proc, reader)
                finally:
                    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
                writer.close()
            ready = wait([r for _, r in running.values()] + [p.sentinel for p, _ in running.values()],
                         timeout=POLL_S)
            raise_if_stopped()
            for i, (proc, reader) in list(running.items()):
                if reader not in ready and proc.sentinel not in ready:
                    continue
                record = None
                if reader.poll(0):  # a result, or the end of the pipe
                    try:
                        record = reader.recv()
                    except (EOFError, OSError):
                        record = None
                if record is None and proc.sentinel not in ready:
                    continue  # the pipe ended before the process: wait for its exit
                if record is None:  # the process died before it could report
                    proc.join()
                    _end_group(proc, signal.SIGKILL)  # and its own workers with it
                    record = FileRecord(str(jobs[i].source), str(jobs[i].output), "failed",
                                        error=f"{printable(str(jobs[i].source))}: the fill's process ended "
                                              f"without a result ({_exit_reason(proc.exitcode)})")
                proc.join()
                reader.close()
                del running[i]
                records[i] = record
                done(record)
    finally:
        # interrupted: end the fills, which unwind their writes; one that has not ended when its
        # grace is over is killed, and what its write left beside the output is removed
        for proc, reader in running.values():
            if proc.is_alive():
                _end_group(proc, signal.SIGTERM)
        deadline = time.monotonic() + END_GRACE_S
        for i, (proc, reader) in running.items():
            proc.join(max(0.0, deadline - time.monotonic()))
            _end_group(proc, signal.SIGKILL)
            proc.join()
            reader.close()
            sweep_partial(jobs[i].output)
    return [r for r in records if r is not None]


def _end_group(proc, sig: int) -> None:
    """Send ``sig`` to a fill's process and the workers it started (its own process group, or
    the process alone if it has not made its group yet)."""
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError, OSError):
        if proc.is_alive():
            try:
                os.kill(proc.pid, sig)
            except OSError:
                pass


def _child(job: Job, settings: FillSettings, force: bool, conn) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent ends its fills on Ctrl-C
    # SIGTERM: the command line's handler (inherited over fork) unwinds the write; elsewhere
    # the default ends the process, and atomic writes leave no output either way. One the
    # parent sent before this child was ready is delivered at the unblocking, inside the try
    try:
        os.setpgid(0, 0)  # a group of its own, its workers in it: the parent can end them together
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)  # blocked by the parent over the fork
        with progress_bars(False):  # one bar, the batch's
            # one thread, as every fill (tasks.fill_file.fill_motion): the same bits whatever the batch
            record = fill_file(job.source, job.output, settings, force)
    except BaseException:  # terminated: the write has unwound; end without a traceback
        raise SystemExit(143) from None
    conn.send(record)
    conn.close()


def _exit_reason(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def run_batch(jobs: Sequence[Job], settings: FillSettings = FillSettings(), n_jobs: int | None = None,
              force: bool = False, scheduler: str | None = None,
              done: Callable[[FileRecord], None] = lambda r: None, outdir: str | os.PathLike[str] | None = None
              ) -> list[FileRecord]:
    """Every job's record: outputs that exist are skipped (unless ``force``), the rest filled
    here (:func:`run_local`) or on the Dask cluster at ``scheduler`` (``tasks.cluster``). With
    ``outdir``, temporary files that a killed fill left beside its output are removed.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> root = Path(tempfile.mkdtemp())
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> write_motion(gappy, root / "walk.c3d")
    []
    >>> from mocapfill.tasks.summary import write_summary
    >>> jobs = plan([root / "walk.c3d"], root / "out")
    >>> _ = write_summary(run_local(jobs, FillSettings(method="linear"), n_jobs=1), root / "out")
    >>> [record] = run_batch(jobs, FillSettings(method="linear"), outdir=root / "out")  # resumed: nothing to do
    >>> record.status, record.samples_filled, record.notes
    ('skipped', 15, ['output existed: filled by an earlier run'])
    >>> run_batch(jobs, scheduler="http://cluster:8786")
    Traceback (most recent call last):
    ...
    mocapfill.tasks.settings.SettingsError: --scheduler 'http://cluster:8786': http:// is not a Dask transport; give tcp://HOST:PORT (or tls://)
    """
    if scheduler is not None:
        parse_scheduler(scheduler)  # a malformed address: refused before anything is read
    earlier = earlier_records(outdir) if outdir is not None else {}
    todo = [j for j in jobs if force or not j.output.exists()]
    if todo:
        # once here, before any file: settings that do not go together, or a model or blend
        # file that cannot be read, stop the batch (SettingsError, MotionFileError) rather than
        # fail every file; and the forked processes inherit what it imported
        settings.build()
        importlib.import_module("torch")  # every fill imports it (one_thread): once, before the forks
    records = {j: skipped(j, earlier) for j in jobs if j not in set(todo)}
    for r in records.values():
        done(r)
    if scheduler is not None:
        filled = run_on_cluster(todo, scheduler, settings, force, done)
    else:
        filled = run_local(todo, settings, n_jobs, force, done)
    records.update(zip(todo, filled))
    for job in todo:
        sweep_partial(job.output)
    return [records[j] for j in jobs]


def sweep_partial(output: Path) -> None:
    """Remove what a fill killed mid-write leaves beside ``output``: its atomic write's hidden
    temporary file (``.name.XXXX.partSUFFIX``, which no finished write leaves behind).

    Examples
    --------
    >>> import tempfile
    >>> out = Path(tempfile.mkdtemp()) / "walk.c3d"
    >>> _ = out.write_bytes(b"finished")
    >>> _ = (out.parent / ".walk.x1y2.part.c3d").write_bytes(b"half")  # a killed fill's temporary file
    >>> sweep_partial(out)
    >>> sorted(p.name for p in out.parent.iterdir())
    ['walk.c3d']
    """
    folder = output.parent
    if not folder.is_dir():
        return
    for tmp in folder.glob(f"{glob.escape(temporary_prefix(output))}*.part{glob.escape(output.suffix)}"):
        try:
            tmp.unlink()
        except OSError:
            pass
