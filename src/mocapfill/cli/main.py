"""Entry point: parse the command line, run one command, turn failures into one line.

Exit codes: 0 success, 2 bad input (a file that cannot be read or written, a bad option),
3 a batch in which some file failed (its summary says which and why), 1 an internal error
(set MOCAPFILL_DEBUG=1 for the traceback), 130 interrupted (SIGINT),
143 terminated (SIGTERM, what ``timeout`` and job schedulers send). An interrupted or
terminated command leaves its output as it was and no temporary file behind: the signal
unwinds the write like any other failure (:func:`mocapfill.io.atomic.atomic_path`).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import warnings

from ..version import __version__
from ..interrupt import Terminated, forget, on_signal, raise_if_stopped
from ..io import MotionFileError
from . import bench, demo, evaluate, fill, fit_blend, info, report, synth, train
from .errors import UsageError

COMMANDS = (demo, info, fill, report, fit_blend, train, evaluate, synth, bench)


class Parser(argparse.ArgumentParser):
    """argparse's parser, its refusals in one line as every other refusal is (argparse's own
    prints the usage first, many lines for a command of many options); the usage is a
    ``--help`` away. Subcommands' parsers are of this class too (argparse makes them so).

    Examples
    --------
    >>> import contextlib, io
    >>> parser = Parser(prog="demo")
    >>> _ = parser.add_argument("--count", type=int)
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     try:
    ...         parser.parse_args(["--count", "many"])
    ...     except SystemExit as e:
    ...         print(e.code)
    2
    >>> print(err.getvalue().strip())
    demo: error: argument --count: invalid int value: 'many' (see demo --help)
    """

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``mocapfill`` parser: ``--version`` and a subcommand for each of COMMANDS, each
    parsed namespace's ``run`` the command's own.

    Examples
    --------
    >>> args = build_parser().parse_args(["fill", "walk.c3d", "-o", "filled.c3d"])
    >>> args.command, args.inputs, args.output, args.method
    ('fill', ['walk.c3d'], 'filled.c3d', 'auto')
    >>> args.run is fill.run
    True
    """
    parser = Parser(
        prog="mocapfill",
        description="Reconstruct missing markers in motion capture (C3D, TRC, CSV; BVH and ASF/AMC in).",
    )
    parser.add_argument("--version", action="version", version=f"mocapfill {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in COMMANDS:
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None, keep_request: bool = False) -> int:
    """Run one command; ``keep_request`` (the console script): a stop requested before this
    call (its handlers caught it during start-up) is this call's too, and once the command
    has ended, the stopping signals are ignored while the process exits.

    Examples
    --------
    >>> import contextlib, io, tempfile
    >>> from pathlib import Path
    >>> from mocapfill import read_motion, sample_path, write_motion
    >>> root = Path(tempfile.mkdtemp())
    >>> from mocapfill.io.sample import gappy_sample
    >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
    >>> write_motion(gappy, root / "walk.c3d")
    []
    >>> main(["fill", str(root / "walk.c3d"), "-o", str(root / "filled.c3d"), "--method", "linear"])
    /.../walk.c3d -> /.../filled.c3d: linear filled 15 samples in 1 gaps of 1 points
    0
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):  # a refusal: one line, exit code 2
    ...     code = main(["fill", str(root / "walk.c3d"), "-o", str(root / "filled.c3d"), "--method", "linear"])
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill: error: /.../filled.c3d: output exists; pass --force to overwrite it
    """
    if not os.environ.get("MOCAPFILL_DEBUG"):
        warnings.simplefilter("ignore")  # numerical warnings on damaged data would break the one-line promise
    handlers = None
    if not keep_request:
        forget()  # a request that an earlier call in this process received is not this call's
    if threading.current_thread() is threading.main_thread():  # only there can signals be caught
        handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    command = "?"
    try:
        raise_if_stopped()  # a signal during start-up whose exception was discarded where it landed
        args = build_parser().parse_args(argv)
        command = args.command
        return int(args.run(args) or 0)
    except MotionFileError as exc:
        print(f"mocapfill: error: {exc}", file=sys.stderr)
        return 2
    except UsageError as exc:
        print(f"mocapfill {command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        if not _stdout_closed():  # a pipe of our own (a worker's) broke: say so
            return _internal_error(BrokenPipeError("a worker's pipe closed"))
        # `mocapfill info x | head`: the reader left; end quietly, as other tools do (SIGPIPE is
        # not left at its default for that: a worker that dies would then kill a whole batch)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except KeyboardInterrupt:
        print("mocapfill: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print("mocapfill: terminated", file=sys.stderr)
        return 143
    except Exception as exc:  # noqa: BLE001 - the promise is one line, never a traceback
        return _internal_error(exc)
    finally:
        for s, handler in (handlers or {}).items():
            # the console script ends here: a signal from now on changes nothing, and one that
            # came during the interpreter's shutdown (which puts Python's handlers back to the
            # default) killed it with the work done; a caller's own handlers, back as they were
            signal.signal(s, signal.SIG_IGN if keep_request else handler)


def _internal_error(exc: BaseException) -> int:
    if os.environ.get("MOCAPFILL_DEBUG"):
        raise exc
    print(f"mocapfill: internal error: {type(exc).__name__}: {exc} (MOCAPFILL_DEBUG=1 shows details)",
          file=sys.stderr)
    return 1


def _stdout_closed() -> bool:
    """Whether standard output is a pipe whose reader has gone (poll says so of its write end)."""
    import select

    try:
        fd = sys.stdout.fileno()
        poller = select.poll()
        poller.register(fd, select.POLLOUT)
        return any(event & select.POLLERR for _, event in poller.poll(0))
    except (AttributeError, OSError, ValueError):
        return False


if __name__ == "__main__":
    sys.exit(main())
