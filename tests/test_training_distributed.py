"""``mocapfill train`` under torchrun: two processes (gloo, this machine's CPUs) train one model
with DistributedDataParallel, from takes streamed off disk; the model file is what one process
writes; a resumed run continues where it stopped."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mocapfill.nn.modelfile import load_model

BIN = Path(sys.executable).parent
SMALL = ["--model", "lstm", "--width", "32", "--depth", "1", "--sequence-length", "32", "--max-batches", "4",
         "--memory-frames", "2000"]  # below the corpus: streamed, a take at a time


def train(out: Path, takes: list[Path], val: Path, *extra: str, processes: int = 2) -> str:
    command = [str(BIN / "mocapfill"), "train", *SMALL, "--train", *map(str, takes), "--val", str(val),
               "-o", str(out), *extra]
    if processes > 1:
        command = [str(BIN / "torchrun"), "--standalone", f"--nproc-per-node={processes}", *command]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run(command, capture_output=True, text=True, timeout=400, env=env)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-4000:]
    return done.stdout


@pytest.fixture(scope="module")
def takes(data):
    return [data / "c3d/cmu41/135_02.c3d", data / "c3d/cmu41/02_01.c3d"], data / "c3d/cmu41/02_01.c3d"


def test_two_processes_train_one_model_and_resume_where_they_stopped(takes, tmp_path):
    train_takes, val = takes
    straight = tmp_path / "straight.pt"
    log = train(straight, train_takes, val, "--epochs", "2")
    assert "streamed" in log and "2 processes" in log
    model = load_model(straight)
    assert model.summary["processes"] == 2
    assert model.summary["steps_per_process"] == [8, 8]  # both ranks trained every step of both epochs

    one = tmp_path / "one.pt"
    train(one, train_takes, val, "--epochs", "1", processes=1)
    alone = load_model(one)
    assert alone.summary["processes"] == 1
    assert (alone.config, alone.labels, alone.rate) == (model.config.__class__(**{**model.config.to_dict(),
                                                                                   "epochs": 1}), model.labels,
                                                         model.rate)
    a, b = model.net.state_dict(), alone.net.state_dict()
    assert {k: v.shape for k, v in a.items()} == {k: v.shape for k, v in b.items()}

    # stopped after an epoch, then resumed for the second: the same model as straight through
    resumed = tmp_path / "resumed.pt"
    train(resumed, train_takes, val, "--epochs", "1")
    log = train(resumed, train_takes, val, "--epochs", "2", "--resume", "--force")
    assert "resumed from" in log and "after epoch 1" in log
    again = load_model(resumed)
    assert again.summary["epochs"] == 2 and again.summary["steps_per_process"] == [8, 8]
    assert [h["val_rmse_cm"] for h in again.summary["history"]] == [h["val_rmse_cm"] for h in model.summary["history"]]
    for k, v in model.net.state_dict().items():  # read from the files: numpy arrays (nn.arrays)
        np.testing.assert_array_equal(v, again.net.state_dict()[k], err_msg=k)
