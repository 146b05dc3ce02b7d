"""mocapfill's experiments: run from the checkout's root as ``python -m benchmarks.<name>``.

Every experiment takes its takes, gap patterns and scores from :mod:`benchmarks.harness` and
calls the package's public API only.
"""
