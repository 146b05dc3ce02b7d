"""``python -m mocapfill``: the command line."""

from .cli.entry import run

run()
