"""The ``mocapfill`` console script: the stopping signals' handlers first, then the rest.

Importing the command line takes a second (numpy, scipy, the fills); a Ctrl-C or SIGTERM in
that second must end the command like one later on (exit 130 or 143, one line), not in a
traceback from whatever module was being imported. This module imports nothing heavy: the
handlers are in place from the interpreter's first moments.
"""

from __future__ import annotations

import signal
import sys
import threading

from ..interrupt import Terminated, on_signal


def run() -> None:
    """Install the handlers, import the command line and run it; exit with its code.

    Examples
    --------
    >>> from unittest import mock
    >>> before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    >>> with mock.patch.object(sys, "argv", ["mocapfill", "--version"]):
    ...     try:
    ...         run()
    ...     except SystemExit as e:
    ...         print(e.code)
    mocapfill ...
    0
    >>> _ = signal.signal(signal.SIGINT, before[0]), signal.signal(signal.SIGTERM, before[1])  # this session's own
    """
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, on_signal)
    try:
        from .main import main
    except KeyboardInterrupt:
        print("mocapfill: interrupted", file=sys.stderr)
        sys.exit(130)
    except Terminated:
        print("mocapfill: terminated", file=sys.stderr)
        sys.exit(143)
    sys.exit(main(keep_request=True))
