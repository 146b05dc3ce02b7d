"""The fuzzers at a small size: damaged C3D and text files are read (keeping every value) or
refused, never worse."""

import subprocess
import sys

import numpy as np
import pytest
from fuzz_c3d import fuzz, mutate


def test_mutated_c3d_files_are_read_or_refused(data):
    report = fuzz(data, cases=600, seed=2026, time_limit_s=20.0)
    assert report.failures == []
    assert report.read > 50 and report.refused > 50  # both paths were exercised


def test_mutations_change_the_file(data):
    blob = (data / "c3d/cmu41/02_01.c3d").read_bytes()
    rng = np.random.default_rng(0)
    assert sum(mutate(blob, rng) != blob for _ in range(50)) >= 45


def test_damaged_files_through_the_command_line(data, tmp_path):
    """A handful of cases through the real console command: one stderr line, no output left."""
    from test_cli import run_cli

    blob = (data / "c3d/cmu41/02_01.c3d").read_bytes()
    rng = np.random.default_rng(5)
    refused = 0
    for i in range(12):
        src = tmp_path / f"case{i}.c3d"
        src.write_bytes(mutate(mutate(blob, rng), rng))
        out = tmp_path / f"out{i}.c3d"
        r = run_cli("fill", src, "-o", out)
        assert r.returncode in (0, 2) and "Traceback" not in r.stderr, r.stderr
        if r.returncode == 2:
            refused += 1
            assert len(r.stderr.strip().splitlines()) == 1 and src.name in r.stderr
            assert not out.exists()
    assert refused >= 1


def test_mutated_text_files_keep_every_value_or_are_refused(data):
    from fuzz_text import fuzz as fuzz_text

    report = fuzz_text(data, cases=800, seed=2026, time_limit_s=20.0)
    assert report.failures == []
    assert report.read > 100 and report.refused > 100  # both paths were exercised


def test_text_mutations_change_the_file(data):
    from fuzz_text import mutate as mutate_text
    from fuzz_text import seed_cases

    rng = np.random.default_rng(0)
    texts = [next(iter(files.values())) for _, files in seed_cases(data)]
    assert sum(mutate_text(t, rng) != t for t in texts * 10) >= 0.8 * len(texts) * 10


@pytest.mark.parametrize("fuzzer", ["fuzz_c3d.py", "fuzz_text.py", "fuzz_files.py"])
def test_standalone_fuzzers_run(data, fuzzer):
    r = subprocess.run([sys.executable, f"tests/{fuzzer}", "--cases", "40", "--data", str(data)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "0 failures" in r.stdout, r.stdout + r.stderr


def test_mutated_sigma_model_and_summary_files_are_read_and_work_or_are_refused(data):
    """The σ file, the fitted models' JSON and a batch's summary (tests/fuzz_files.py)."""
    from fuzz_files import fuzz as fuzz_files

    report = fuzz_files(data, cases=300, seed=2026, time_limit_s=20.0)
    assert report.failures == []
    assert report.read > 30 and report.refused > 30  # both paths were exercised
