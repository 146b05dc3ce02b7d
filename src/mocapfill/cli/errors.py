"""The command line's own error: a bad combination of options, reported like argparse's."""

from __future__ import annotations


class UsageError(Exception):
    """A bad combination of options (or a take the chosen method cannot work on); ``main``
    prints it as one line and exits 2."""
