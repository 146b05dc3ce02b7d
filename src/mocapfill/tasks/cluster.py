"""A batch on a Dask distributed cluster (``mocapfill fill ... --scheduler tcp://HOST:PORT``).

Each file is one task; the workers need mocapfill installed and the inputs readable (and the
output folder writable) at the same paths. A worker that dies mid-file (killed, out of memory,
its machine gone) loses nothing: the file's output is written atomically, so it does not
exist until whole, and the scheduler runs the task again on another worker (up to Dask's
``distributed.scheduler.allowed-failures`` times, then the file is recorded as failed). Each
task runs the fill on one thread with no processes of its own: the cluster's workers are
the parallelism (start them with ``--nthreads 1``, one per core).

Before any task runs, the batch is checked against what the cluster is:

- the address must be ``[tcp://|tls://]HOST:PORT`` (refused at once otherwise);
- the scheduler must answer Dask's handshake, and have a worker, within Dask's own connect
  timeout (``distributed.comm.timeouts.connect``, 30 s unless configured: for instance
  ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT=5s``); a port that accepts and says nothing, or
  that speaks another protocol (HTTP), fails within it in one line, never by reading a length
  of exabytes off a web server's reply;
- every path is made absolute on this machine, and every worker must see each input there
  with the same content (its size and SHA-256) and the output folder: a worker in another
  folder would otherwise fill a file of the same name that is not the one meant. Each task
  checks its input again before it reads it (a worker may join after the check).
"""

from __future__ import annotations

import hashlib
import os
import socket
import struct
import uuid
from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

from ..fills.parallel import progress_bars
from ..io.errors import printable
from .fill_file import fill_file
from .records import FileRecord
from .settings import FillSettings, SettingsError

#: the transports a batch can reach a scheduler over
SCHEMES = ("tcp", "tls")
#: the largest first message a scheduler's handshake can be (bytes; a real one is under 1 kB)
MAX_HANDSHAKE_BYTES = 1 << 20


def parse_scheduler(address: str) -> tuple[str, str, int]:
    """(scheme, host, port) of a scheduler address, or SettingsError saying what is wrong.

    Examples
    --------
    >>> parse_scheduler("tcp://10.0.0.5:8786")
    ('tcp', '10.0.0.5', 8786)
    >>> parse_scheduler("localhost:8786")
    ('tcp', 'localhost', 8786)
    >>> parse_scheduler("http://localhost:8787")
    Traceback (most recent call last):
    ...
    mocapfill.tasks.settings.SettingsError: --scheduler 'http://localhost:8787': http:// is not a Dask transport; give tcp://HOST:PORT (or tls://)
    """
    shown = printable(address)
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in SCHEMES:
        raise SettingsError(f"--scheduler {shown!r}: {printable(scheme)}:// is not a Dask transport; give "
                            "tcp://HOST:PORT (or tls://)")
    host, colon, port_text = rest.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host  # [IPv6]
    if not colon or not host or "/" in rest or any(c.isspace() for c in rest):
        raise SettingsError(f"--scheduler {shown!r}: not HOST:PORT (the scheduler prints its address as "
                            "tcp://HOST:PORT)")
    if not (port_text.isascii() and port_text.isdigit() and 0 < int(port_text) < 65536):
        raise SettingsError(f"--scheduler {shown!r}: the port must be a number from 1 to 65535")
    return scheme, host, int(port_text)


def connect_timeout() -> float:
    """Seconds to wait for the scheduler's answer and for a worker: Dask's own connect timeout.

    Examples
    --------
    >>> import dask
    >>> with dask.config.set({"distributed.comm.timeouts.connect": "12s"}):
    ...     connect_timeout()
    12.0
    """
    import dask
    from dask.utils import parse_timedelta

    return float(parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"), default="s"))


def probe(address: str, timeout: float) -> None:
    """OSError unless a Dask scheduler answers at ``address`` within ``timeout`` s: a TCP
    scheduler speaks first (its handshake, a length-prefixed message), so a silent port, a web
    server or any other service is told apart without handing Dask a reply it would misread.

    Examples
    --------
    >>> import socket
    >>> with socket.socket() as free:  # a local port no scheduler listens on
    ...     free.bind(("127.0.0.1", 0))
    ...     port = free.getsockname()[1]
    >>> probe(f"tcp://127.0.0.1:{port}", timeout=1.0)
    Traceback (most recent call last):
    ...
    OSError: cannot reach the Dask scheduler at tcp://127.0.0.1:...
    >>> probe("tls://cluster:8786", timeout=1.0)  # TLS: left to Dask's own connect
    """
    scheme, host, port = parse_scheduler(address)
    if scheme != "tcp":  # TLS: the handshake is encrypted; Dask's own timeout bounds the connect
        return
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            sock.settimeout(timeout)
            head = b""
            while len(head) < 8:
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    raise OSError(f"the service at {printable(address)} closed the connection without a Dask handshake")
                head += chunk
    except socket.timeout:
        raise OSError(f"{printable(address)} accepted the connection but sent no Dask handshake within "
                      f"{timeout:g} s (distributed.comm.timeouts.connect): is it a Dask scheduler?") from None
    except OSError as exc:
        if "Dask handshake" in str(exc):
            raise
        raise OSError(f"cannot reach the Dask scheduler at {printable(address)} ({exc.strerror or exc})") from None
    (length,) = struct.unpack("<Q", head)
    if not 0 < length <= MAX_HANDSHAKE_BYTES:
        raise OSError(f"the service at {printable(address)} does not speak Dask's protocol "
                      f"(its first bytes are {head!r})")


def input_identity(path: Path) -> tuple[int, str]:
    """(size, SHA-256) of a file: what a worker compares to be sure it opens the file meant.

    Examples
    --------
    >>> import hashlib, tempfile
    >>> path = Path(tempfile.mkdtemp()) / "walk.c3d"
    >>> _ = path.write_bytes(b"take")
    >>> input_identity(path) == (4, hashlib.sha256(b"take").hexdigest())
    True
    """
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return path.stat().st_size, digest.hexdigest()


def _view_problems(inputs: list[tuple[str, int, str]], folders: list[str]) -> list[str]:
    """On a worker: what it does not see as the client does (a missing or other input, an output
    folder it cannot see or write)."""
    problems = []
    for path, size, sha in inputs:
        try:
            same = input_identity(Path(path)) == (size, sha)
        except OSError as exc:
            problems.append(f"cannot read {printable(path)} ({exc.strerror or exc})")
            continue
        if not same:
            problems.append(f"{printable(path)} is another file there (other size or content)")
    for folder in folders:
        if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
            problems.append(f"cannot write in the output folder {printable(folder)}")
    return problems


def _fill_on_worker(source: str, output: str, settings: FillSettings, force: bool, identity: tuple[int, str]
                    ) -> FileRecord:
    if settings.method == "auto" and not settings.online:
        settings = replace(settings, jobs=1)  # a worker's own processes would compete with its peers
    problems = _view_problems([(source, *identity)], [])
    if problems:
        return FileRecord(source, output, "failed", error=f"{printable(source)}: on worker {socket.gethostname()}: "
                                                          f"{problems[0]}")
    with progress_bars(False):
        return fill_file(source, output, settings, force, threads=1)


def run_on_cluster(jobs: Sequence, scheduler: str, settings: FillSettings = FillSettings(), force: bool = False,
                   done: Callable[[FileRecord], None] = lambda r: None, timeout_s: float | None = None
                   ) -> list[FileRecord]:
    """Every job's record (in the jobs' order), the files filled by the cluster's workers.
    ``scheduler``: the scheduler's address; ``timeout_s``: for its answer and for a worker
    (None: Dask's connect timeout). A malformed address or a batch the workers do not see as
    this machine does is a SettingsError before any task runs; a scheduler that cannot be
    reached, does not answer or has no worker, an OSError.

    Examples
    --------
    >>> run_on_cluster([], "cluster")
    Traceback (most recent call last):
    ...
    mocapfill.tasks.settings.SettingsError: --scheduler 'cluster': not HOST:PORT (the scheduler prints its address as tcp://HOST:PORT)
    """
    parse_scheduler(scheduler)
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise OSError("--scheduler needs dask.distributed: pip install 'mocapfill[cluster]'") from None

    timeout = connect_timeout() if timeout_s is None else timeout_s
    probe(scheduler, timeout)
    try:
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise OSError(f"cannot reach the Dask scheduler at {printable(scheduler)} ({exc})") from None
    records: list[FileRecord | None] = [None] * len(jobs)
    with client:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except (TimeoutError, OSError):
            raise OSError(f"the Dask scheduler at {printable(scheduler)} has no worker (waited {timeout:g} s): "
                          "start some with dask worker ADDRESS") from None
        sources = [Path(os.path.abspath(j.source)) for j in jobs]
        outputs = [Path(os.path.abspath(j.output)) for j in jobs]
        identities = [input_identity(s) for s in sources]
        folders = sorted({str(_existing_folder(o.parent)) for o in outputs})
        views = client.run(_view_problems, [(str(s), *i) for s, i in zip(sources, identities)], folders)
        for worker, problems in sorted(views.items()):
            if problems:
                more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
                raise SettingsError(f"worker {worker} does not see the batch as this machine does: {problems[0]}"
                                    f"{more}; the workers need the inputs and the output folder at the same paths")
        batch = uuid.uuid4().hex[:12]  # Dask takes equal keys for one task: two batches' must differ
        futures = [client.submit(_fill_on_worker, str(s), str(o), settings, force, ident, pure=False,
                                 key=f"mocapfill-fill-{batch}-{i}")
                   for i, (s, o, ident) in enumerate(zip(sources, outputs, identities))]
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for future in as_completed(futures, loop=client.loop):
                i = index[future.key]
                try:
                    record = future.result()
                except Exception as exc:  # noqa: BLE001 - the task itself never raises: its workers died
                    record = FileRecord(str(jobs[i].source), str(jobs[i].output), "failed",
                                        error=f"{printable(str(jobs[i].source))}: {type(exc).__name__}: {exc}")
                # the paths as the batch names them (a resumed batch finds them so)
                records[i] = replace(record, file=str(jobs[i].source), output=str(jobs[i].output))
                done(records[i])
        finally:  # interrupted: no task of this batch goes on
            client.cancel([f for f in futures if not f.done()])
    return [r for r in records if r is not None]


def _existing_folder(folder: Path) -> Path:
    """The nearest folder at or above ``folder`` that exists (a batch makes the rest)."""
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder
