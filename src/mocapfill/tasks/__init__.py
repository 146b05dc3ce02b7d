"""Tasks: whole jobs built on the package's parts. ``fill_file`` fills one take from file to
file, as ``settings`` say (one picklable value), into a ``records`` entry; ``batch`` fills many
(folders kept as trees, resumable) in local processes, or on a Dask cluster (``cluster``), with
a ``summary`` beside the outputs."""
