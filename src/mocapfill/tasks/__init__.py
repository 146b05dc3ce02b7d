"""Tasks: whole jobs built on the package's parts. ``fill_file`` fills one take from file to
file; ``batch`` fills many (folders kept as trees, resumable, a summary beside the outputs) in
local processes, or on a Dask cluster (``cluster``)."""
