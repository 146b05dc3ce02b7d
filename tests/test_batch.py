"""Batch fills of folders (``mocapfill fill DIR... -o OUTDIR``): the tree kept, resumable, one
file's failure recorded without stopping the others, a summary beside the outputs; in local
processes and on a Dask cluster whose worker dies mid-file."""

from __future__ import annotations

import csv
import json
import multiprocessing as mp
import os
import shutil
import signal
import threading
import time

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.io import write_motion
from mocapfill.tasks.batch import plan, run_batch, run_local
from mocapfill.tasks.records import Job
from mocapfill.tasks.settings import FillSettings


def gappy_take(data, path, frames=300, seed=0):
    """The first ``frames`` of 02_01 with 10 % of its samples cut, written to ``path``."""
    truth = read_motion(data / "c3d/cmu41/02_01.c3d").frames(0, frames)
    mask = random_gaps(truth.n_frames, truth.n_points, 0.1, np.random.default_rng(seed), mean_length=8, sd_length=3)
    write_motion(truth.with_positions(apply_mask(truth.positions, mask)), path)
    return path


def partial_files(folder):
    return [p for p in folder.rglob(".*") if p.is_file()]


def observed_kept(source, output):
    a, b = read_motion(source), read_motion(output)
    seen = ~a.missing
    return a.n_frames == b.n_frames and np.array_equal(a.positions[seen], b.positions[seen])


def summary_rows(out):
    with open(out / "mocapfill-summary.csv", newline="") as fh:
        return {os.path.basename(r["file"]): r for r in csv.DictReader(fh)}


def test_a_folder_is_filled_as_a_tree_resumed_and_a_bad_file_recorded(data, tmp_path, capsys):
    src = tmp_path / "session"
    (src / "walks").mkdir(parents=True)
    (src / "real" / "pig").mkdir(parents=True)
    gappy_take(data, src / "walks" / "walk.c3d")
    shutil.copy(data / "c3d/real-gaps/PiG_Motion-FlatFoot-Full.c3d", src / "real" / "pig" / "flatfoot.c3d")
    (src / "broken.c3d").write_bytes(b"\x00" * 700)
    (src / "notes.txt").write_text("not a take")
    out = tmp_path / "filled"
    assert main(["fill", str(src), "-o", str(out), "--jobs", "2", "-q"]) == 3  # a file failed
    assert observed_kept(src / "walks" / "walk.c3d", out / "walks" / "walk.c3d")
    assert observed_kept(src / "real" / "pig" / "flatfoot.c3d", out / "real" / "pig" / "flatfoot.c3d")
    assert not (out / "broken.c3d").exists() and not (out / "notes.txt").exists()
    assert not partial_files(out)
    rows = summary_rows(out)
    assert {k: r["status"] for k, r in rows.items()} == {"walk.c3d": "filled", "flatfoot.c3d": "filled",
                                                        "broken.c3d": "failed"}
    assert "broken.c3d" in rows["broken.c3d"]["error"]
    walk = rows["walk.c3d"]
    assert int(walk["samples_filled"]) > 0 and "%" in walk["shares"]
    assert int(walk["frames"]) == read_motion(src / "walks" / "walk.c3d").n_frames
    report = json.loads((out / "mocapfill-summary.json").read_text())
    assert report["totals"]["filled"] == 2 and report["totals"]["failed"] == 1

    # resumed: finished outputs are skipped (untouched), a missing one is filled again
    kept = (out / "real" / "pig" / "flatfoot.c3d").stat().st_mtime_ns
    (out / "walks" / "walk.c3d").unlink()
    assert main(["fill", str(src), "-o", str(out), "-q"]) == 3
    assert (out / "real" / "pig" / "flatfoot.c3d").stat().st_mtime_ns == kept
    rows = summary_rows(out)
    assert rows["walk.c3d"]["status"] == "filled" and rows["flatfoot.c3d"]["status"] == "skipped"
    assert rows["flatfoot.c3d"]["frames"] == "315"  # the earlier run's figures carried over
    # --force redoes them; --format picks the outputs' format
    (src / "broken.c3d").unlink()
    assert main(["fill", str(src), "-o", str(out), "--force", "-q"]) == 0
    assert (out / "real" / "pig" / "flatfoot.c3d").stat().st_mtime_ns != kept
    assert main(["fill", str(src / "walks"), str(src / "real"), "-o", str(tmp_path / "trc"), "--format", "trc",
                 "--method", "spline"]) == 0
    assert sorted(p.relative_to(tmp_path / "trc").as_posix() for p in (tmp_path / "trc").rglob("*.trc")) == \
        ["pig/flatfoot.trc", "walk.trc"]
    assert "2 takes" in capsys.readouterr().out


def test_plan_refuses_what_it_cannot_write(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for d in ("a", "b"):
        (tmp_path / d / "take.c3d").write_bytes(b"")
    with pytest.raises(ValueError, match="would both be written"):
        plan([tmp_path / "a", tmp_path / "b"], tmp_path / "out")
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "motion.bvh").write_text("")
    with pytest.raises(ValueError, match="pass --format"):
        plan([tmp_path / "c"], tmp_path / "out")
    assert [j.output.name for j in plan([tmp_path / "c"], tmp_path / "out", "csv")] == ["motion.csv"]
    # an output folder inside the input folder: its files are not inputs on the next run
    (tmp_path / "a" / "out").mkdir()
    (tmp_path / "a" / "out" / "take.c3d").write_bytes(b"")
    assert [j.source.name for j in plan([tmp_path / "a"], tmp_path / "a" / "out")] == ["take.c3d"]
    # nor is an earlier batch's output folder there (it holds a summary), nor a summary itself
    (tmp_path / "a" / "out" / "mocapfill-summary.json").write_text("{}")
    (tmp_path / "a" / "mocapfill-summary.csv").write_text("file\n")
    assert [str(j.source.relative_to(tmp_path)) for j in plan([tmp_path / "a"], tmp_path / "a" / "v2")] == \
        ["a/take.c3d"]
    # an output that is another input of the batch
    (tmp_path / "d" / "sub").mkdir(parents=True)
    (tmp_path / "d" / "sub" / "walk.c3d").write_bytes(b"")
    (tmp_path / "o" / "sub").mkdir(parents=True)
    (tmp_path / "o" / "sub" / "walk.trc").write_text("")
    with pytest.raises(ValueError, match="is an input of this batch"):
        plan([tmp_path / "d", tmp_path / "o" / "sub" / "walk.trc"], tmp_path / "o", "trc")


def test_bad_batch_options_are_usage_errors(data, tmp_path, capsys):
    (tmp_path / "in").mkdir()
    gappy_take(data, tmp_path / "in" / "t.c3d", frames=200)
    assert main(["fill", str(tmp_path / "in"), "-o", str(tmp_path / "o"), "--jobs", "0"]) == 2
    assert main(["fill", str(tmp_path / "in"), "-o", str(tmp_path / "o"), "--method", "window"]) == 2
    assert main(["fill", str(tmp_path / "in" / "t.c3d"), "-o", str(tmp_path / "x.c3d"), "--format", "trc"]) == 2
    assert main(["fill", str(tmp_path / "in"), "-o", str(tmp_path / "o"), "--model", str(tmp_path / "no.pt")]) == 2
    err = capsys.readouterr().err
    assert "--jobs must be 1 or more" in err and "needs --model" in err and "apply to a batch" in err
    assert "no such model file" in err
    assert not (tmp_path / "x.c3d").exists() and not list((tmp_path / "o").glob("*.c3d"))


def kill_when_started(find_pid, delay_s=0.5, timeout_s=60.0):
    """A thread that SIGKILLs the process ``find_pid()`` names once it names one."""
    killed = {}

    def loop():
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and not killed:
            pid = find_pid()
            if pid:
                time.sleep(delay_s)
                os.kill(pid, signal.SIGKILL)
                killed["pid"] = pid
            time.sleep(0.02)

    t = threading.Thread(target=loop, daemon=True)
    t.start()
    return t, killed


def test_a_fill_whose_process_dies_is_that_files_failure_only(data, tmp_path):
    slow = tmp_path / "in" / "rolling.c3d"
    slow.parent.mkdir()
    shutil.copy(data / "c3d/real-gaps/numediart_03_rolling.c3d", slow)
    quick = gappy_take(data, tmp_path / "in" / "walk.c3d")
    jobs = [Job(slow, tmp_path / "out" / "rolling.c3d"), Job(quick, tmp_path / "out" / "walk.c3d")]
    watcher, killed = kill_when_started(lambda: next((p.pid for p in mp.active_children()), None))
    records = run_local(jobs, FillSettings(method="pca"), n_jobs=1)
    watcher.join()
    assert killed
    assert records[0].status == "failed" and "SIGKILL" in records[0].error and "rolling.c3d" in records[0].error
    assert records[1].status == "filled" and observed_kept(quick, jobs[1].output)
    assert not jobs[0].output.exists()


def test_a_killed_worker_of_the_default_fill_is_an_error_not_a_hang(data):
    """A member's worker process killed mid-fill (the out-of-memory killer, kill -9): the fill
    raises WorkerDied, which a batch records as that file's failure."""
    from mocapfill.ensemble.auto import AutoFill
    from mocapfill.fills.parallel import WorkerDied

    take = read_motion(data / "c3d/real-gaps/numediart_03_rolling.c3d")
    outcome = {}

    def fill():
        try:
            AutoFill(jobs=2).fit_transform(take)
            outcome["done"] = True
        except WorkerDied as exc:
            outcome["error"] = exc

    worker = threading.Thread(target=fill, daemon=True)
    watcher, killed = kill_when_started(lambda: next((p.pid for p in mp.active_children()), None), delay_s=1.0)
    worker.start()
    worker.join(timeout=120)
    watcher.join()
    assert killed and not worker.is_alive(), "the fill hung after its worker was killed"
    assert "error" in outcome and "killed" in str(outcome["error"])


def test_a_dask_cluster_fills_the_batch_and_survives_a_worker_killed_mid_file(data, tmp_path):
    from distributed import Client, LocalCluster

    src = tmp_path / "in"
    for i in range(3):
        (src / f"s{i}").mkdir(parents=True)
        shutil.copy(data / "c3d/real-gaps/numediart_03_rolling.c3d", src / f"s{i}" / "rolling.c3d")
    jobs = plan([src], tmp_path / "out")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        def busy_worker_pid():
            executing = client.run(lambda dask_worker: (os.getpid(), len(dask_worker.state.executing)))
            return next((pid for pid, n in executing.values() if n), None)

        watcher, killed = kill_when_started(busy_worker_pid)
        records = run_batch(jobs, FillSettings(method="pca"), scheduler=cluster.scheduler_address,
                            outdir=tmp_path / "out")
        watcher.join()
    assert killed, "no worker was seen filling"
    assert [r.status for r in records] == ["filled"] * 3
    for job in jobs:
        assert observed_kept(job.source, job.output)
    assert not partial_files(tmp_path / "out")
    # the same figures as a local fill of the same file
    local = run_local([Job(jobs[0].source, tmp_path / "local.c3d")], FillSettings(method="pca"), n_jobs=1)[0]
    assert local.samples_filled == records[0].samples_filled
    a, b = read_motion(tmp_path / "local.c3d"), read_motion(jobs[0].output)
    np.testing.assert_array_equal(a.positions, b.positions)
