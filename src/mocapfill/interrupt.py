"""Stopping when told: SIGINT (Ctrl-C) and SIGTERM (what ``timeout`` and job schedulers send)
turned into exceptions that unwind every ``with`` and ``finally``, and remembered.

The first signal raises where the program is. An exception raised in a signal handler can
land where Python discards it (a finaliser or ``__del__`` running at that moment prints
"Exception ignored" and goes on), so the request is also remembered: long loops, a batch's
among them, call :func:`raise_if_stopped` as they go and stop within their own polling
interval even then. Later signals are remembered too but raise nothing, so that they cannot
break the clean-up the first one started.

Examples
--------
>>> stop_requested() is None
True
"""

from __future__ import annotations

import signal


class Terminated(BaseException):
    """SIGTERM, raised where the program is so that every ``with`` and ``finally`` unwinds
    (a BaseException: no ``except Exception`` on the way swallows it).

    Examples
    --------
    >>> issubclass(Terminated, Exception), issubclass(Terminated, BaseException)
    (False, True)
    """


_requested: int | None = None  # the first signal received, if any


def stop_requested() -> int | None:
    """The first stopping signal this process received (``signal.SIGINT``, ``SIGTERM``), or None.

    Examples
    --------
    >>> stop_requested() is None  # no signal received
    True
    """
    return _requested


def _exception(signum: int) -> BaseException:
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def on_signal(signum: int, frame) -> None:
    """The handler: the first signal is remembered and raised; later ones only remembered.

    Examples
    --------
    >>> import signal
    >>> on_signal(signal.SIGTERM, None)
    Traceback (most recent call last):
    ...
    mocapfill.interrupt.Terminated
    >>> stop_requested() == signal.SIGTERM
    True
    >>> on_signal(signal.SIGINT, None)  # a later signal raises nothing
    >>> forget()
    """
    global _requested
    if _requested is not None:
        return
    _requested = signum
    raise _exception(signum)


def raise_if_stopped() -> None:
    """Raise the stopping signal's exception if one was received (even if its first raise was
    discarded where it landed).

    Examples
    --------
    >>> import signal
    >>> raise_if_stopped()  # nothing received: returns
    >>> try:
    ...     on_signal(signal.SIGTERM, None)
    ... except Terminated:
    ...     pass
    >>> raise_if_stopped()  # raised again, even if the first raise was discarded
    Traceback (most recent call last):
    ...
    mocapfill.interrupt.Terminated
    >>> forget()
    """
    if _requested is not None:
        raise _exception(_requested)


def forget() -> None:
    """Clear the request: a forked worker starts with none of its parent's.

    Examples
    --------
    >>> import signal
    >>> try:
    ...     on_signal(signal.SIGTERM, None)
    ... except Terminated:
    ...     pass
    >>> forget(); stop_requested() is None
    True
    """
    global _requested
    _requested = None
