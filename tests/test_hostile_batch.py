"""Hostile use of batches and clusters: a batch stops on the first Ctrl-C or SIGTERM every time,
file names that are not UTF-8 or hold control characters, two batches into one folder, a
summary this version did not write, and Dask addresses that are malformed, silent, another
protocol, a cluster without workers or whose workers see other files at the same paths."""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from http.server import HTTPServer, SimpleHTTPRequestHandler
from pathlib import Path

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.io import write_motion
from mocapfill.motion import Motion

#: the installed console script (its signal handlers are in place before the imports)
CLI = [shutil.which("mocapfill", path=os.path.dirname(sys.executable)) or "mocapfill"]


def gappy(data, path, frames=300, seed=0, take="02_01"):
    truth = read_motion(data / f"c3d/cmu41/{take}.c3d").frames(0, frames)
    mask = random_gaps(truth.n_frames, truth.n_points, 0.1, np.random.default_rng(seed), mean_length=8, sd_length=3)
    write_motion(truth.with_positions(apply_mask(truth.positions, mask)), path)
    return Path(path)


def one_line_error(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err and "internal error" not in err, err
    return lines[0]


def temporary_files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob(".*") if p.is_file()]


# ---- stopping ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def long_batch(data, tmp_path_factory):
    """A folder of takes that take a pca batch some seconds to fill."""
    folder = tmp_path_factory.mktemp("takes")
    for i in range(6):
        gappy(data, folder / f"take{i}.c3d", frames=4000, seed=i, take="85_12")
    return folder


def test_a_batch_stops_on_the_first_signal_every_time(long_batch, tmp_path):
    """Many runs, each signalled once at a random moment (seeded): every one ends within a few
    seconds with 130 (SIGINT) or 143 (SIGTERM), no traceback, its summary written and no
    temporary file left (a run stopped before its batch began, in its start-up, has nothing
    to summarise and leaves nothing); a run the signal finds already done exits 0. MOCAPFILL_STOP_RUNS sets
    the count (CI: 10; by hand, hundreds)."""
    runs = int(os.environ.get("MOCAPFILL_STOP_RUNS", "10"))
    rng = random.Random(0)
    stopped = 0
    for run in range(runs):
        out = tmp_path / f"out{run}"
        sig = signal.SIGINT if run % 2 == 0 else signal.SIGTERM
        proc = subprocess.Popen(CLI + ["fill", str(long_batch), "-o", str(out), "--method", "pca", "--jobs", "2", "-q"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(rng.uniform(1.0, 6.0))  # from the start-up (imports) to mid-fill
        proc.send_signal(sig)
        sent = time.monotonic()
        try:
            _, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f"run {run}: still running 30 s after {sig.name}")
        took = time.monotonic() - sent
        assert "Traceback" not in err, err
        if proc.returncode == 0:  # it had finished before the signal came
            continue
        assert proc.returncode == (130 if sig == signal.SIGINT else 143), (run, proc.returncode, err)
        assert took < 10, f"run {run}: {took:.1f} s to stop after {sig.name}"
        if not (out / "mocapfill-summary.json").exists():  # stopped before the batch began: nothing done
            assert not out.exists() or not any(out.iterdir()), (run, sorted(out.iterdir()))
            continue
        summary = json.loads((out / "mocapfill-summary.json").read_text())
        assert summary["interrupted"] is True
        assert summary["totals"]["files"] + summary["not_done"] == 6
        assert not temporary_files(out), temporary_files(out)
        stopped += 1
    assert stopped >= runs // 2, f"only {stopped} of {runs} runs were stopped mid-batch"


# ---- file names -------------------------------------------------------------------------

def test_file_names_that_are_not_utf8_or_hold_control_characters_are_filled_and_read_back(data, tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    names = [os.fsdecode(b"caf\xe9.c3d"), "two\nlines.c3d", "tab\there.c3d"]
    for i, name in enumerate(names):
        gappy(data, src / name, seed=i)
    out = tmp_path / "out"
    proc = subprocess.run(CLI + ["fill", str(src), "-o", str(out), "--method", "linear", "--format", "trc"],
                          capture_output=True)
    assert proc.returncode == 0, proc.stderr
    assert b"Traceback" not in proc.stderr
    summary = json.loads((out / "mocapfill-summary.json").read_text())
    assert sorted(Path(r["file"]).name for r in summary["files"]) == sorted(names)
    assert all(r["status"] == "filled" for r in summary["files"])
    for name in names:
        back = read_motion(out / Path(name).with_suffix(".trc"))  # the header names the file: it reads back
        assert back.n_frames == 300
    # the stdout summary is one line whatever the names hold
    assert proc.stdout.count(b"\n") == 1, proc.stdout
    # a rerun resumes from that summary: every output skipped, with the figures of the run that filled it
    again = subprocess.run(CLI + ["fill", str(src), "-o", str(out), "--method", "linear", "--format", "trc"],
                           capture_output=True)
    assert again.returncode == 0, again.stderr
    resumed = json.loads((out / "mocapfill-summary.json").read_text())
    assert all(r["status"] == "skipped" and r["frames"] == 300 for r in resumed["files"])


def test_a_label_a_text_format_cannot_hold_is_refused_before_the_fill(data, tmp_path, capsys):
    take = read_motion(data / "c3d/cmu41/02_01.c3d").frames(0, 200)
    labels = list(take.labels)
    labels[3] = "L\tSHO"
    hostile = Motion(positions=take.positions, labels=tuple(labels), rate=take.rate, units=take.units)
    src = tmp_path / "tab.c3d"
    write_motion(hostile, src)  # C3D holds it
    assert read_motion(src).labels[3] == "L\tSHO"
    code = main(["fill", str(src), "-o", str(tmp_path / "out.trc"), "--method", "linear"])
    line = one_line_error(capsys.readouterr().err)
    assert code == 2 and "out.trc" in line and "L\\tSHO" in line
    assert not (tmp_path / "out.trc").exists() and not temporary_files(tmp_path)


# ---- two batches, and a folder in the way ---------------------------------------------------

def test_two_identical_batches_into_one_folder_report_what_each_did(data, tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    for i in range(6):
        gappy(data, src / f"t{i}.c3d", frames=800, seed=i, take="85_02")
    out = tmp_path / "out"
    cmd = CLI + ["fill", str(src), "-o", str(out), "--method", "pca", "--jobs", "1"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [p.communicate(timeout=300) for p in procs]
    for p, (o, e) in zip(procs, results):
        assert p.returncode == 0, e
        assert "failed" not in e
    # "6 takes -> out: F filled, S skipped (output existed), 0 failed": every file filled by one
    filled = [int(o.split(": ")[1].split(" filled")[0]) for o, _ in results]
    assert sum(filled) == 6, results
    summary = json.loads((out / "mocapfill-summary.json").read_text())
    assert summary["totals"]["failed"] == 0
    assert all(r["frames"] == 800 for r in summary["files"]), summary["files"]
    for i in range(6):
        assert read_motion(out / f"t{i}.c3d").n_frames == 800


def test_an_output_folder_blocked_by_a_file_is_that_files_failure_in_one_line(data, tmp_path, capsys):
    src = tmp_path / "in"
    (src / "sub").mkdir(parents=True)
    gappy(data, src / "a.c3d")
    gappy(data, src / "sub" / "b.c3d", seed=1)
    out = tmp_path / "out"
    out.mkdir()
    (out / "sub").write_text("a file where the batch needs a folder")
    code = main(["fill", str(src), "-o", str(out), "--method", "linear", "-q"])
    err = capsys.readouterr().err
    assert code == 3
    assert "internal error" not in err and "FileExistsError" not in err and "cannot make its folder" in err
    assert (out / "a.c3d").exists()


def test_an_input_folder_inside_the_output_folder_is_refused(data, tmp_path, capsys):
    out = tmp_path / "out"
    (out / "takes").mkdir(parents=True)
    gappy(data, out / "takes" / "a.c3d")
    gappy(data, tmp_path / "b.c3d", seed=1)
    code = main(["fill", str(tmp_path / "b.c3d"), str(out / "takes"), "-o", str(out), "--method", "linear"])
    line = one_line_error(capsys.readouterr().err)
    assert code == 2 and "inside the output folder" in line
    assert sorted(p.name for p in out.rglob("*")) == ["a.c3d", "takes"]


@pytest.mark.parametrize("summary", [
    '{"files": [{"file": "a.c3d", "output": "out/a.c3d", "status": "filled", "mystery": 1}]}',
    "[" * 100_000 + "]" * 100_000,
    '{"files": [{"file": "a.c3d", "output": "out/a.c3d", "status": "filled", "frames": "many"}]}',
    '{"files": 7}',
    '"just a string"',
    "\x00\x01binary",
], ids=["unknown field", "nested", "wrong type", "files not a list", "not an object", "binary"])
def test_a_summary_this_version_did_not_write_stops_the_resume_in_one_line(data, tmp_path, capsys, summary):
    src = tmp_path / "in"
    src.mkdir()
    gappy(data, src / "a.c3d")
    out = tmp_path / "out"
    out.mkdir()
    (out / "mocapfill-summary.json").write_text(summary)
    code = main(["fill", str(src), "-o", str(out), "--method", "linear"])
    line = one_line_error(capsys.readouterr().err)
    assert code == 2 and "mocapfill-summary.json" in line
    assert sorted(p.name for p in out.iterdir()) == ["mocapfill-summary.json"]  # nothing written
    assert (out / "mocapfill-summary.json").read_text() == summary


# ---- Dask addresses -----------------------------------------------------------------------

@pytest.mark.parametrize("address", ["localhost", "http://127.0.0.1:8787", "tcp://127.0.0.1:0",
                                     "tcp://127.0.0.1:99999", "tcp://127.0.0.1:port", "", "tcp://:8786",
                                     "tcp://127.0.0.1:8786/x"])
def test_a_malformed_scheduler_address_is_refused_at_once(data, tmp_path, capsys, address):
    gappy(data, tmp_path / "a.c3d")
    code = main(["fill", str(tmp_path / "a.c3d"), "-o", str(tmp_path / "out") + "/", "--method", "linear",
                 "--scheduler", address])
    line = one_line_error(capsys.readouterr().err)
    assert code == 2 and "--scheduler" in line
    assert not (tmp_path / "out").exists()


def _listen() -> socket.socket:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)
    return s


def test_a_port_that_is_silent_or_speaks_http_fails_within_the_timeout(data, tmp_path):
    gappy(data, tmp_path / "a.c3d")
    silent = _listen()  # accepts (the kernel's backlog) and never answers
    web = HTTPServer(("127.0.0.1", 0), SimpleHTTPRequestHandler)
    threading.Thread(target=web.serve_forever, daemon=True).start()
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"}
    try:
        for port in (silent.getsockname()[1], web.server_address[1]):
            proc = subprocess.run(CLI + ["fill", str(tmp_path / "a.c3d"), "-o", str(tmp_path / "out") + "/",
                                         "--method", "linear", "--scheduler", f"tcp://127.0.0.1:{port}"],
                                  capture_output=True, text=True, timeout=60, env=env)
            line = one_line_error(proc.stderr)
            assert proc.returncode == 2 and "Dask handshake within 2 s" in line, line
            assert not (tmp_path / "out").exists()
    finally:
        silent.close()
        web.shutdown()


def _dask(*args, cwd=None, wrap=()):
    exe = Path(sys.executable).with_name("dask")
    return subprocess.Popen([*wrap, str(exe), *args], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


@pytest.fixture()
def scheduler():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = _dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")
    address = f"tcp://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.3)
    started = [proc]
    yield address, started
    for p in started:
        try:
            os.killpg(p.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    for p in started:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)


def _wait_for_worker(address: str) -> None:
    from distributed import Client

    with Client(address, timeout=30, set_as_default=False) as client:
        client.wait_for_workers(1, timeout=60)


def test_a_cluster_without_workers_fails_within_the_timeout(data, tmp_path, scheduler):
    address, _ = scheduler
    gappy(data, tmp_path / "a.c3d")
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "3s"}
    proc = subprocess.run(CLI + ["fill", str(tmp_path / "a.c3d"), "-o", str(tmp_path / "out") + "/", "--method",
                                 "linear", "--scheduler", address], capture_output=True, text=True, timeout=90, env=env)
    line = one_line_error(proc.stderr)
    assert proc.returncode == 2 and "has no worker (waited 3 s)" in line
    assert not (tmp_path / "out").exists()


def test_relative_paths_are_the_clients_files_whatever_folder_a_worker_runs_in(data, tmp_path, scheduler):
    """A worker started in another folder holding another file of the same name fills the
    client's file (paths are made absolute), into the client's output folder."""
    address, started = scheduler
    here, there = tmp_path / "client", tmp_path / "worker"
    here.mkdir()
    there.mkdir()
    gappy(data, here / "take.c3d", seed=0)
    gappy(data, there / "take.c3d", seed=5, take="85_02")  # same name, other take
    started.append(_dask("worker", address, "--nthreads", "1", "--no-dashboard", cwd=there))
    _wait_for_worker(address)
    proc = subprocess.run(CLI + ["fill", "take.c3d", "-o", "out/", "--method", "linear", "--scheduler", address, "-q"],
                          cwd=here, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr
    source, filled = read_motion(here / "take.c3d"), read_motion(here / "out" / "take.c3d")
    seen = ~source.missing
    assert np.array_equal(source.positions[seen], filled.positions[seen])
    assert not (there / "out").exists()
    summary = json.loads((here / "out" / "mocapfill-summary.json").read_text())
    assert [r["file"] for r in summary["files"]] == ["take.c3d"]  # as the batch names it


def _can_unshare() -> bool:
    return shutil.which("unshare") is not None and subprocess.run(
        ["unshare", "-m", "true"], capture_output=True).returncode == 0


def test_a_worker_that_sees_another_file_at_the_same_path_stops_the_batch_before_any_task(data, tmp_path, scheduler):
    """A worker in a mount namespace of its own (another machine's view: the same path, another
    file there) is found out before any task runs."""
    if not _can_unshare():
        pytest.skip("needs unshare -m (root): a worker with its own view of the file system")
    address, started = scheduler
    here, other = tmp_path / "client", tmp_path / "other"
    here.mkdir()
    other.mkdir()
    gappy(data, here / "take.c3d", seed=0)
    gappy(data, other / "take.c3d", seed=5, take="85_02")
    exe = Path(sys.executable).with_name("dask")
    started.append(subprocess.Popen(
        ["unshare", "-m", "sh", "-c", f"mount --bind '{other}' '{here}' && exec '{exe}' worker {address} "
                                      "--nthreads 1 --no-dashboard"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
    _wait_for_worker(address)
    proc = subprocess.run(CLI + ["fill", str(here / "take.c3d"), "-o", str(tmp_path / "out") + "/", "--method",
                                 "linear", "--scheduler", address], capture_output=True, text=True, timeout=180)
    line = one_line_error(proc.stderr)
    assert proc.returncode == 2 and "is another file there" in line, line
    assert not (tmp_path / "out").exists()
