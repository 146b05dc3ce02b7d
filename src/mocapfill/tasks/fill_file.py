"""One take filled from its file to its output file, as ``mocapfill fill`` does it, whether for
one file on the command line, a batch's worker process or a Dask worker; and the same fill in
Python, of a file or a take in memory (:func:`fill_gaps`, ``mocapfill.fill``).

The settings are one picklable value (:class:`~mocapfill.tasks.settings.FillSettings`) so that
a batch can send them to any process; the outcome is one
:class:`~mocapfill.tasks.records.FileRecord`, whatever happened: a batch records a file's
failure and goes on with the others.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Sequence

from ..ensemble.decisions import Decisions, apply_decisions, check_fill, check_take, read_decisions
from ..errors import TakeError
from ..fills import FillResult
from ..fills.parallel import thread_limit
from ..io import WRITE_SUFFIXES, MotionFileError, check_labels, read_motion, write_motion
from ..io.atomic import check_output_path
from ..io.errors import OutputExists, printable
from ..motion import Motion
from .records import FileRecord, record_of
from .settings import FillSettings, SettingsError


def fill_take(source: str | Path, settings: FillSettings = FillSettings(), threads: int | None = None,
              output: str | Path | None = None) -> tuple[Motion, FillResult]:
    """Read the take in ``source`` and fill it: (the take read, the fill's result), nothing
    written, so that a caller can make every output of the fill before it writes any. With
    ``output``, a label its format cannot hold is refused before the work. With
    ``settings.decisions``, the file is read and checked against the take before the fill and
    honoured after it (:func:`mocapfill.ensemble.decisions.apply_decisions`). Every problem
    raises (MotionFileError, SettingsError, TakeError).

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> path = Path(tempfile.mkdtemp()) / "walk.c3d"
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> write_motion(gappy, path)
    []
    >>> motion, result = fill_take(path, FillSettings(method="linear"))
    >>> motion.n_frames, result.n_filled, sorted(p.name for p in path.parent.iterdir())  # nothing written
    (60, 15, ['walk.c3d'])
    """
    decisions = read_decisions(settings.decisions) if settings.decisions else None
    motion = read_motion(source, skeleton=settings.skeleton, units=settings.units)
    if decisions is not None:
        check_take(decisions, motion, str(source))  # before the work
    if output is not None:
        check_labels(motion, output)
    return motion, fill_motion(motion, settings, threads, decisions, str(source))


def fill_motion(motion: Motion, settings: FillSettings = FillSettings(), threads: int | None = None,
                decisions: Decisions | None = None, take_name: str = "the take") -> FillResult:
    """Fill ``motion`` with the method ``settings`` name, the numerical libraries on one thread
    (at most ``threads`` where given), honouring ``decisions`` (read from ``settings.decisions``
    if not given: ``ensemble.decisions``; refused before the work if made on a fill with other
    options or models, ``settings.identity()``, which the result's ``members.fill`` records)
    (SettingsError, TakeError, MotionFileError for a model, blend or decisions file that cannot be
    read or is not this take's). The result's notes begin with what the settings chose that they
    did not say (:meth:`FillSettings.notes`: the shipped model of a network method given no
    model), so that a notebook's fill says it as the command line does.

    Examples
    --------
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> fill_motion(gappy, FillSettings(method="linear")).n_filled
    15
    """
    if decisions is None and settings.decisions:
        decisions = read_decisions(settings.decisions)
        check_take(decisions, motion, take_name)  # before the work
    method = settings.build()
    identity = settings.identity()  # by file (--model, --blend reach the fill loaded)
    if decisions is not None:
        check_fill(decisions, identity)  # before the work
    # one thread unless more are asked for: a fill is then the same to the bit on every machine
    # (BLAS splits a product by its threads, and the sums' last bits follow), as the default fill's
    # members, a batch's and a cluster's fills are, and a gap decided for a member gets what
    # ``--method MEMBER`` gives it (ensemble.decisions)
    with thread_limit(threads or 1):
        result = method.fit_transform(motion)
    if result.members is not None and identity is not None:
        result = replace(result, members=replace(result.members, fill=identity))
    if decisions is not None:
        result = apply_decisions(motion, result, decisions, take_name)
    chosen = tuple(settings.notes())
    if chosen:
        result = replace(result, notes=chosen + tuple(note for note in result.notes if note not in chosen))
    return result


def fill_gaps(take: Motion | str | os.PathLike[str], method: str = "auto", *, model: str | None = None,
              network: bool = True, blend: str | None = None, online: bool = False, max_gap: float | None = None,
              edges: str = "leave", jobs: int | None = None, corpus: Sequence[str | os.PathLike[str]] = (),
              skeleton: str | None = None, units: str | None = None, decisions: str | os.PathLike[str] | None = None
              ) -> FillResult:
    """Fill the gaps of ``take`` (a :class:`~mocapfill.motion.Motion`, or a motion file's path) as
    ``mocapfill fill`` does, and return the result (nothing is written: ``write_motion(result.motion,
    path)`` writes the filled take). The options are ``fill``'s, as
    :class:`~mocapfill.tasks.settings.FillSettings` holds them: ``method`` (``--method``: ``"auto"``,
    the default fill, a classical fill, ``"lstm"``, ``"window"`` or ``"bidir"``), ``model``,
    ``network`` (False: ``--no-network``), ``blend``, ``online``, ``max_gap`` (seconds; None for no
    limit), ``edges``, ``jobs``, ``corpus`` (files or folders of takes) and, for a file,
    ``skeleton`` (AMC) and ``units`` (BVH), ``decisions`` (a decisions file the report exported:
    ``--decisions``). Options that do not go together raise
    :class:`~mocapfill.tasks.settings.SettingsError` (a ValueError), a file that cannot be read
    :class:`~mocapfill.io.errors.MotionFileError`.

    Examples
    --------
    >>> import mocapfill
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> result = mocapfill.fill(gappy, "spline", max_gap=0.5)
    >>> result
    <FillResult: spline on sample_jumpturn.c3d, 60 frames at 120 Hz; 15 samples filled in 1 gaps, 0 gaps left>
    >>> mocapfill.fill(mocapfill.sample_path(), "linear").n_filled  # a file: the shipped sample has no gaps
    0
    >>> mocapfill.fill(gappy, "linear", online=True)
    Traceback (most recent call last):
    ...
    mocapfill.tasks.settings.SettingsError: --model, --online, --no-network and --blend apply to --method auto ...
    """
    settings = FillSettings(method=method, model=None if model is None else str(model), network=network,
                            blend=None if blend is None else str(blend), online=online, max_gap=max_gap,
                            edges=edges, jobs=jobs, skeleton=None if skeleton is None else str(skeleton), units=units,
                            corpus=tuple(str(p) for p in corpus), decisions=None if decisions is None else str(decisions))
    if not isinstance(take, Motion):
        return fill_take(take, settings)[1]
    if skeleton is not None or units is not None:
        raise SettingsError("skeleton and units say how to read an AMC or BVH file; this take is read already")
    return fill_motion(take, settings)


def write_filled(motion: Motion, result: FillResult, source: str | Path, output: str | Path,
                 force: bool = False) -> list[str]:
    """Write ``result``'s take (a fill of ``motion``, read from ``source``) to ``output``,
    atomically: the notes on what the output could not keep (and the input's own note).

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> folder = Path(tempfile.mkdtemp())
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> write_motion(gappy, folder / "walk.c3d")
    []
    >>> motion, result = fill_take(folder / "walk.c3d", FillSettings(method="linear"))
    >>> write_filled(motion, result, folder / "walk.c3d", folder / "walk.trc")
    ['C3D analog channels, events and parameters have no place in TRC and are not written']
    >>> int(read_motion(folder / "walk.trc").missing.sum())
    0
    """
    notes = write_motion(result.motion, output, force=force, inputs=(source,))
    if "note" in motion.info:
        notes.insert(0, f"input: {motion.info['note']}")
    return notes


def fill_and_write(source: str | Path, output: str | Path, settings: FillSettings = FillSettings(),
                   force: bool = False, threads: int | None = None) -> tuple[Motion, FillResult, list[str]]:
    """Fill the take in ``source`` and write it atomically to ``output``, its folder existing:
    (the take read, the fill's result, notes on what the output could not keep). The output is
    checked before the work; every problem raises (MotionFileError, SettingsError, TakeError).

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> folder = Path(tempfile.mkdtemp())
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> write_motion(gappy, folder / "walk.c3d")
    []
    >>> motion, result, notes = fill_and_write(folder / "walk.c3d", folder / "filled.c3d", FillSettings(method="linear"))
    >>> result.n_filled, notes
    (15, [])
    >>> fill_and_write(folder / "walk.c3d", folder / "walk.c3d", FillSettings(method="linear"), force=True)
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.MotionFileError: ...walk.c3d: output is an input file of this command; choose another output name
    """
    source, output = Path(source), Path(output)
    check_output_path(output, (source,), force, WRITE_SUFFIXES)  # before the work
    motion, result = fill_take(source, settings, threads, output)
    return motion, result, write_filled(motion, result, source, output, force)


def fill_file(source: str | Path, output: str | Path, settings: FillSettings = FillSettings(), force: bool = False,
              threads: int | None = None) -> FileRecord:
    """:func:`fill_and_write`, the output's folder made if missing, as a record. Never raises
    for the file's own problems (unreadable, a take the method cannot fill, an output that
    exists without ``force``, a bug met on this take): they come back as a failed record, so
    that one file never stops a batch. An interrupt or termination does propagate, leaving no
    output behind.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> folder = Path(tempfile.mkdtemp())
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> write_motion(gappy, folder / "walk.c3d")
    []
    >>> record = fill_file(folder / "walk.c3d", folder / "out" / "walk.c3d", FillSettings(method="linear"))
    >>> record.status, record.samples_filled  # the output's folder made
    ('filled', 15)
    >>> again = fill_file(folder / "walk.c3d", folder / "out" / "walk.c3d", FillSettings(method="linear"))
    >>> again.status, again.notes  # its output exists: a resumed batch's file
    ('skipped', ['output exists; pass --force to overwrite it'])
    >>> lost = fill_file(folder / "lost.c3d", folder / "out" / "lost.c3d", FillSettings(method="linear"))
    >>> lost.status, lost.error  # a file's problem comes back as its record, never raised
    ('failed', '...lost.c3d: ...')
    """
    source, output = Path(source), Path(output)
    t0 = time.perf_counter()

    def failed(problem: str) -> FileRecord:
        return FileRecord(str(source), str(output), "failed", seconds=round(time.perf_counter() - t0, 3),
                          error=problem)

    try:
        try:
            output.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # a file where a folder must be, a folder that takes no new entry
            raise MotionFileError(output, f"cannot make its folder {output.parent} "
                                          f"({exc.strerror or type(exc).__name__})") from None
        _, result, notes = fill_and_write(source, output, settings, force, threads)
        return record_of(result, str(source), str(output), time.perf_counter() - t0, list(result.notes) + notes)
    except OutputExists as exc:  # another process (a second batch into the folder) wrote it first
        return FileRecord(str(source), str(output), "skipped", seconds=round(time.perf_counter() - t0, 3),
                          notes=[exc.problem])
    except MotionFileError as exc:
        return failed(str(exc) if exc.path == str(source) else f"{printable(str(source))}: {exc}")
    except (TakeError, SettingsError) as exc:
        return failed(f"{printable(str(source))}: {' '.join(str(exc).split())}")
    except Exception as exc:  # noqa: BLE001 - a bug met on one take must not stop a batch
        return failed(f"{printable(str(source))}: internal error: {type(exc).__name__}: {' '.join(str(exc).split())}")
