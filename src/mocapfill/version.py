"""The package's version, in a module of its own at the bottom of the layers: the modules that
print or record it (the report, the experiments' records, ``--version``) import it from here,
not from the package itself, whose names reach every layer."""

__version__ = "0.1.0"
