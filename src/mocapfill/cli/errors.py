"""The command line's own error: a bad combination of options, reported like argparse's."""

from __future__ import annotations


class UsageError(Exception):
    """A bad combination of options (or a take the chosen method cannot work on); ``main``
    prints it as one line and exits 2.

    Examples
    --------
    >>> import contextlib, io
    >>> from mocapfill.cli.main import main
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     code = main(["fit-blend", "walk.c3d", "-o", "blend.json"])  # refused before any file is read
    >>> code
    2
    >>> print(err.getvalue().strip())
    mocapfill fit-blend: error: give two or more takes: each is held out in turn to fit the blend
    """
