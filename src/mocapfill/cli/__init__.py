"""The ``mocapfill`` command line."""
