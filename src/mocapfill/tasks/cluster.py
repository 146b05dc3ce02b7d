"""A batch on a Dask distributed cluster (``mocapfill fill ... --scheduler tcp://HOST:PORT``).

Each file is one task; the workers need mocapfill installed and the inputs readable (and the
output folder writable) at the same paths. A worker that dies mid-file (killed, out of memory,
its machine gone) loses nothing: the file's output is written atomically, so it does not
exist until whole, and the scheduler runs the task again on another worker (up to Dask's
``distributed.scheduler.allowed-failures`` times, then the file is recorded as failed). Each
task runs the fill on one thread with no processes of its own: the cluster's workers are
the parallelism (start them with ``--nthreads 1``, one per core).
"""

from __future__ import annotations

import uuid
from typing import Callable, Sequence

from .fill_file import FileRecord, FillSettings, fill_file


def _fill_on_worker(source: str, output: str, settings: FillSettings, force: bool) -> FileRecord:
    from dataclasses import replace

    from ..fill.parallel import progress_bars

    if settings.method == "auto" and not settings.online:
        settings = replace(settings, jobs=1)  # a worker's own processes would compete with its peers
    with progress_bars(False):
        return fill_file(source, output, settings, force, threads=1)


def run_on_cluster(jobs: Sequence, scheduler: str, settings: FillSettings = FillSettings(), force: bool = False,
                   done: Callable[[FileRecord], None] = lambda r: None, timeout_s: float = 30.0) -> list[FileRecord]:
    """Every job's record (in the jobs' order), the files filled by the cluster's workers.
    ``scheduler``: the scheduler's address. A connection that fails raises OSError."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise OSError("--scheduler needs dask.distributed: pip install 'mocapfill[cluster]'") from None

    try:
        client = Client(scheduler, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise OSError(f"cannot reach the Dask scheduler at {scheduler} ({exc})") from None
    records: list[FileRecord | None] = [None] * len(jobs)
    with client:
        batch = uuid.uuid4().hex[:12]  # Dask takes equal keys for one task: two batches' must differ
        futures = [client.submit(_fill_on_worker, str(j.source), str(j.output), settings, force, pure=False,
                                 key=f"mocapfill-fill-{batch}-{i}-{j.source.name}") for i, j in enumerate(jobs)]
        index = {f.key: i for i, f in enumerate(futures)}
        for future in as_completed(futures, loop=client.loop):
            i = index[future.key]
            try:
                record = future.result()
            except Exception as exc:  # noqa: BLE001 - the task itself never raises: its workers died
                record = FileRecord(str(jobs[i].source), str(jobs[i].output), "failed",
                                    error=f"{jobs[i].source}: {type(exc).__name__}: {exc}")
            records[i] = record
            done(record)
    return [r for r in records if r is not None]
