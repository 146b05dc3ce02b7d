"""The command line as users meet it: info, fill, demo and the bad-input promise."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.io import write_motion


def run_cli(*args, cwd=None):
    """Run the installed console command in a fresh process (real exit codes and output)."""
    exe = shutil.which("mocapfill", path=os.path.dirname(sys.executable)) or "mocapfill"
    return subprocess.run([exe, *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=120)


def test_info_text_and_json(data, capsys):
    f = data / "c3d/real-gaps/numediart_03_rolling.c3d"
    assert main(["info", str(f)]) == 0
    text = capsys.readouterr().out
    assert "frames 2305, 175 Hz" in text and "total" in text
    assert main(["info", str(f), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["frames"] == 2305 and d["points"] == 68 and d["units"] == "mm"
    per = {p["label"]: p for p in d["per_point"]}
    assert sum(p["missing_samples"] for p in per.values()) == d["missing_samples"]
    assert d["longest_gap_frames"] == max(p["longest_gap_frames"] for p in per.values())
    assert d["longest_gap_seconds"] == pytest.approx(d["longest_gap_frames"] / 175)


def test_fill_gaps_cut_into_a_cmu41_take(data, tmp_path, capsys):
    truth = read_motion(data / "c3d/cmu41/02_01.c3d")
    rng = np.random.default_rng(1)
    mask = random_gaps(truth.n_frames, truth.n_points, 0.1, rng, mean_length=8, sd_length=3)
    src = tmp_path / "gappy.c3d"
    write_motion(truth.with_positions(apply_mask(truth.positions, mask)), src)
    out = tmp_path / "filled.c3d"
    assert main(["fill", str(src), "-o", str(out), "--method", "linear"]) == 0
    summary = capsys.readouterr().out
    assert "linear filled" in summary
    filled = read_motion(out)
    inner = mask & ~filled.missing
    err = np.sqrt(np.mean((filled.positions[inner] - truth.positions[inner]) ** 2))
    assert inner.sum() > 0.9 * mask.sum()
    assert err < 20.0  # mm; walking, gaps of ~8 frames
    np.testing.assert_array_equal(filled.positions[~mask], truth.positions[~mask].astype(np.float32))
    # edge gaps are left and reported
    edge = mask[0].any() or mask[-1].any()
    assert ("take's start or end" in summary) == edge


def test_fill_online_is_the_online_default_and_beats_the_networks_online_mode(data, tmp_path, capsys):
    """``fill --online`` uses no future frame (tests/test_fill_contract.py checks that); on the
    walk's short random gaps it is closer than the shipped LSTM run online, the paper's method."""
    from mocapfill.shipped import LSTM, shipped

    truth = read_motion(data / "c3d/cmu41/02_01.c3d")
    mask = random_gaps(truth.n_frames, truth.n_points, 0.2, np.random.default_rng(3), mean_length=10, sd_length=5)
    src = tmp_path / "gappy.c3d"
    write_motion(truth.with_positions(apply_mask(truth.positions, mask)), src)
    errors = {}
    for name, extra in (("online", ["--online"]),
                        ("lstm", ["--online", "--method", "lstm", "--model", str(shipped(LSTM))])):
        out = tmp_path / f"{name}.c3d"
        assert main(["fill", str(src), "-o", str(out), "--edges", "fill", *extra]) == 0
        filled = read_motion(out)
        inner = mask & ~filled.missing
        assert inner.sum() > 0.9 * mask.sum()
        errors[name] = np.sqrt(np.mean((filled.positions[inner] - truth.positions[inner]) ** 2))
        np.testing.assert_array_equal(filled.positions[~mask], truth.positions[~mask].astype(np.float32))
    assert "online filled" in capsys.readouterr().out
    assert errors["online"] < 0.8 * errors["lstm"], errors
    assert main(["fill", str(src), "-o", str(tmp_path / "x.c3d"), "--online", "--blend", str(src)]) == 2


def test_method_lstm_uses_the_shipped_model_unless_told_and_says_so(data, tmp_path, capsys):
    """``--method lstm`` without ``--model`` is the shipped LSTM (the same fill as naming it) and
    the output says which model it took; ``--method window``, of which none ships, is refused
    in one line naming what it needs."""
    from mocapfill.shipped import LSTM, shipped

    truth = read_motion(data / "c3d/cmu41/02_01.c3d")
    mask = random_gaps(truth.n_frames, truth.n_points, 0.05, np.random.default_rng(4), mean_length=10, sd_length=5)
    src = tmp_path / "gappy.c3d"
    write_motion(truth.with_positions(apply_mask(truth.positions, mask)), src)
    assert main(["fill", str(src), "-o", str(tmp_path / "default.c3d"), "--method", "lstm"]) == 0
    out = capsys.readouterr().out
    assert out.count("model: the shipped lstm-cmu41.pt (no --model given") == 1 and "lstm filled" in out
    assert main(["fill", str(src), "-o", str(tmp_path / "named.c3d"), "--method", "lstm", "--model",
                 str(shipped(LSTM)), "-q"]) == 0
    np.testing.assert_array_equal(read_motion(tmp_path / "default.c3d").positions,
                                  read_motion(tmp_path / "named.c3d").positions)
    assert main(["fill", str(src), "-o", str(tmp_path / "w.c3d"), "--method", "window"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs --model MODEL: no window model ships" in err[0]
    assert not (tmp_path / "w.c3d").exists()


def test_fill_to_other_formats(data, tmp_path):
    src = data / "trc/other/Gait.trc"
    for suffix in (".csv", ".trc", ".c3d"):
        out = tmp_path / f"o{suffix}"
        assert main(["fill", str(src), "-o", str(out), "-q"]) == 0
        assert read_motion(out).missing.sum() < read_motion(src).missing.sum()


def test_max_gap_leaves_long_gaps(data, tmp_path, capsys):
    src = data / "c3d/real-gaps/numediart_03_rolling.c3d"
    out = tmp_path / "o.c3d"
    assert main(["fill", str(src), "-o", str(out), "--max-gap", "0.1"]) == 0
    text = capsys.readouterr().out
    assert "longer than --max-gap" in text
    m = read_motion(out)
    from mocapfill.gaps import find_gaps

    limit = int(0.1 * 175)
    for g in find_gaps(read_motion(src).missing):
        if g.length > limit:
            assert m.missing[g.start:g.stop, g.point].all()


def test_existing_output_needs_force_on_the_command_line(data, tmp_path):
    out = tmp_path / "o.c3d"
    out.write_bytes(b"keep me")
    r = run_cli("fill", data / "c3d/cmu41/02_01.c3d", "-o", out)
    assert r.returncode == 2 and "--force" in r.stderr
    assert out.read_bytes() == b"keep me"
    r = run_cli("fill", data / "c3d/cmu41/02_01.c3d", "-o", out, "--force")
    assert r.returncode == 0, r.stderr


BAD_INPUTS = {
    "missing": None,
    "empty.c3d": b"",
    "text.c3d": b"this is not a motion file\n" * 40,
    "random.c3d": bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8)),
    "empty.trc": b"",
    "garbage.trc": b"hello\nworld\n",
    "binary.csv": b"\x00\x01\x02" * 100,
    "empty.bvh": b"",
    "notbvh.bvh": b"HIERARCHY\nROOT\n",
    "take.xyz": b"1 2 3\n",
    "noext": b"1 2 3\n",
}


@pytest.mark.parametrize("name", sorted(BAD_INPUTS))
def test_bad_input_gives_one_line_exit_2_and_no_output(tmp_path, name):
    content = BAD_INPUTS[name]
    src = tmp_path / (name if content is not None else "nope.c3d")
    if content is not None:
        src.write_bytes(content)
    out = tmp_path / "out.c3d"
    for args in (("info", src), ("fill", src, "-o", out)):
        r = run_cli(*args)
        assert r.returncode == 2, (args, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and str(src) in lines[0], r.stderr
        assert "Traceback" not in r.stderr
        assert not out.exists()
        assert [p.name for p in tmp_path.iterdir()] == ([src.name] if content is not None else [])


def test_truncated_c3d(data, tmp_path):
    raw = (data / "c3d/cmu41/02_01.c3d").read_bytes()
    for cut in (100, 600, 5000, len(raw) // 2):
        src = tmp_path / f"cut{cut}.c3d"
        src.write_bytes(raw[:cut])
        r = run_cli("fill", src, "-o", tmp_path / "o.c3d")
        assert r.returncode == 2, (cut, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and src.name in r.stderr
        assert not (tmp_path / "o.c3d").exists()


def test_bad_parameter_section_is_read_with_a_note(data):
    """ezc3d 1.7 crashed the whole process on this file (its last, empty group links to -1
    instead of ending the section); mocapfill reads the complete parameters before it and says so."""
    r = run_cli("info", data / "c3d/samples/c3d.org/sample18/bad_parameter_section.c3d")
    assert r.returncode == 0, r.stderr
    assert "frames 332, 120 Hz" in r.stdout and "links backwards" in r.stdout


def test_help_lists_methods():
    r = run_cli("fill", "--help")
    assert r.returncode == 0 and "linear" in r.stdout


def test_demo_runs_and_writes_its_outputs(tmp_path):
    r = run_cli("demo", "-o", tmp_path / "demo")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "demo" / "filled.c3d").exists() and (tmp_path / "demo" / "trajectory.png").exists()
    report = (tmp_path / "demo" / "report.html").read_text()
    assert "mocapfill-data" in report and "report.html" in r.stdout
    assert "linear interpolation" in r.stdout and " cm" in r.stdout
    again = run_cli("demo", "-o", tmp_path / "demo")
    assert again.stdout == r.stdout  # deterministic


def test_a_reader_that_leaves_ends_the_command_quietly_and_main_leaves_sigpipe_alone(data):
    """`mocapfill info take | head -1` ends without a traceback; and SIGPIPE stays ignored (as
    Python leaves it): at its default, a write to the pipe of a worker that died (a batch's
    file process, a fill's worker) would kill the whole command instead of reporting it."""
    import signal

    take = str(data / "c3d/real-gaps/numediart_03_rolling.c3d")
    before = signal.getsignal(signal.SIGPIPE)
    assert main(["info", take]) == 0
    assert signal.getsignal(signal.SIGPIPE) == before
    run = subprocess.run(f"'{sys.executable}' -m mocapfill.cli.main info '{take}' | head -c 10", shell=True,
                         capture_output=True, text=True, timeout=120)
    assert len(run.stdout) == 10 and run.stderr == ""


def test_fill_with_a_corpus_and_its_usage_errors(data, tmp_path):
    whole = read_motion(data / "c3d/cmu41/135_02.c3d")
    take = whole.frames(0, 1200)
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    write_motion(whole.frames(1200, whole.n_frames), corpus / "rest.c3d")
    mask = np.zeros(take.missing.shape, bool)
    mask[600:960, :20] = True
    src = tmp_path / "gappy.c3d"
    write_motion(take.with_positions(apply_mask(take.positions, mask)), src)
    out = tmp_path / "filled.c3d"
    r = run_cli("fill", src, "-o", out, "--method", "similar", "--corpus", corpus)
    assert r.returncode == 0, r.stderr
    assert not read_motion(out).missing[mask].any()
    assert f"corpus: 1 of 1 takes searched ({whole.n_frames - 1200} frames)" in r.stdout, r.stdout
    for extra, says in ((("--online",), "--corpus"), (("--method", "pca"), "--corpus")):
        r = run_cli("fill", src, "-o", tmp_path / "x.c3d", "--corpus", corpus, *extra)
        assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, r.stderr
    missing = tmp_path / "nowhere.c3d"
    r = run_cli("fill", src, "-o", tmp_path / "y.c3d", "--method", "similar", "--corpus", missing)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and str(missing) in lines[0], r.stderr
    assert not (tmp_path / "y.c3d").exists() and not (tmp_path / "x.c3d").exists()


def test_fill_with_the_gap_network_and_its_usage_errors(data, tmp_path):
    take = read_motion(data / "c3d/cmu41/02_01.c3d")
    mask = np.zeros(take.missing.shape, bool)
    mask[100:220, 5:25] = True
    src = tmp_path / "gappy.c3d"
    write_motion(take.with_positions(apply_mask(take.positions, mask)), src)
    out = tmp_path / "filled.c3d"
    r = run_cli("fill", src, "-o", out, "--method", "bidir")  # the shipped gap network
    assert r.returncode == 0, r.stderr
    filled = read_motion(out)
    assert not filled.missing[mask].any()
    err = (filled.positions[mask] - take.positions[mask]) * take.scale_to_mm()
    linear = run_cli("fill", src, "-o", tmp_path / "linear.c3d", "--method", "linear")
    assert linear.returncode == 0
    lin = (read_motion(tmp_path / "linear.c3d").positions[mask] - take.positions[mask]) * take.scale_to_mm()
    assert np.sqrt(np.mean(err**2)) < 0.8 * np.sqrt(np.mean(lin**2))  # a 1 s gap of 20 markers of a walk (5.0 vs 7.8 cm)
    for extra in (("--online",), ("--blend", src), ("--no-network",)):
        r = run_cli("fill", src, "-o", tmp_path / "x.c3d", "--method", "bidir", *extra)
        assert r.returncode == 2 and "bidir" in r.stderr and "Traceback" not in r.stderr, r.stderr
    r = run_cli("fill", src, "-o", tmp_path / "x.c3d", "--method", "bidir", "--model", src)
    lines = r.stderr.strip().splitlines()
    assert r.returncode != 0 and len(lines) == 1 and str(src) in lines[0] and "gap network" in lines[0], r.stderr
    assert not (tmp_path / "x.c3d").exists()
