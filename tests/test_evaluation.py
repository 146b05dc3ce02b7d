"""The paper's protocols: what they cut, how they measure, and a small end-to-end run."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.cli.evaluate import subject_of
from mocapfill.cli.main import main
from mocapfill.evaluation.metrics import rmse_euclidean, rmse_per_coordinate
from mocapfill.evaluation.protocols import (
    error_over_time,
    gap_duration,
    generalization,
    long_gap_window,
    long_gaps,
    table2,
)
from mocapfill.gaps import runs


@pytest.fixture(scope="module")
def long_take(data):
    return read_motion(data / "c3d/cmu41/85_12.c3d").frames(0, 2000)


def gap_lengths(mask):
    return [b - a for p in range(mask.shape[1]) for a, b in runs(mask[:, p])]


def test_table2_rates_and_gap_lengths(long_take):
    trials = table2(long_take)
    assert [(t.x, t.seed) for t in trials] == [(r, s) for r in (10, 20, 30) for s in (0, 1, 2)]
    eligible = long_take.fillable.sum() * long_take.n_frames
    for t in trials:
        assert abs(t.mask.sum() - t.x / 100 * eligible) <= 1
        assert not t.mask[:, ~long_take.fillable].any()
    lengths = gap_lengths(trials[0].mask)  # 10 %: few merges
    assert 8.5 < np.mean(lengths) < 11.5 and 3.5 < np.std(lengths) < 6.5
    again = table2(long_take)
    assert all(np.array_equal(a.mask, b.mask) for a, b in zip(trials, again))
    assert not np.array_equal(trials[0].mask, trials[1].mask)


def test_gap_duration_cuts_one_gap_of_the_length_in_five_markers(long_take):
    trials = gap_duration(long_take, seeds=(0, 1))
    assert sorted({t.x for t in trials}) == [10, 20, 40, 60, 80, 100, 150, 200, 300, 400]
    for t in trials:
        cols = np.flatnonzero(t.mask.any(axis=0))
        assert len(cols) == 5
        assert gap_lengths(t.mask) == [t.x] * 5
        assert not t.mask[0].any() and not t.mask[-1].any()
    short = gap_duration(long_take.frames(0, 120), seeds=(0,))
    assert max(t.x for t in short) == 100  # lengths the take cannot hold are skipped


def test_long_gaps_placement(long_take):
    trials = long_gaps(long_take)
    assert len(trials) == 10 and sorted({t.x for t in trials}) == [3, 30]
    for t in trials:
        cols = np.flatnonzero(t.mask.any(axis=0))
        assert len(cols) == t.x
        frames = np.flatnonzero(t.mask.any(axis=1))
        assert frames[0] == 300 and frames[-1] == 300 + 600 - 1  # from 2.5 s, for 5 s at 120 Hz
        assert t.window == (180, 1020)  # measured from 1.5 s to 1 s after the gap
    assert long_gap_window(810, 120.0) == (180, 300, 690, 810)  # 85_02 (6.75 s): the gap shortens
    with pytest.raises(ValueError, match="too short"):
        long_gap_window(400, 120.0)


def test_generalization_gaps_are_100_frames(long_take):
    t = generalization(long_take, seeds=(0,))[0]
    lengths = gap_lengths(t.mask)
    assert abs(t.mask.sum() - 0.2 * long_take.fillable.sum() * long_take.n_frames) <= 1
    assert np.median(lengths) == 100 and max(lengths) <= 300


def test_metric_on_hand_computed_cases():
    truth = np.zeros((2, 2, 3))
    est = np.zeros((2, 2, 3))
    est[0, 0] = (30.0, 40.0, 0.0)  # mm: 5 cm away
    mask = np.zeros((2, 2), bool)
    mask[0, 0] = True
    assert rmse_per_coordinate(truth, est, mask) == pytest.approx(np.sqrt((9 + 16) / 3))
    assert rmse_euclidean(truth, est, mask) == pytest.approx(5.0)
    mask[1, 1] = True  # an exact reconstruction counts (the paper's code dropped it)
    assert rmse_euclidean(truth, est, mask) == pytest.approx(np.sqrt(25 / 2))
    est[1, 1] = np.nan  # a sample left unfilled is not counted
    assert rmse_euclidean(truth, est, mask) == pytest.approx(5.0)
    curve = error_over_time(truth, np.nan_to_num(est), mask)
    assert curve[0] == pytest.approx(np.sqrt(25 / 3)) and curve[1] == 0.0


def test_subjects_from_file_names():
    assert subject_of("x/85_02.c3d") == "85" and subject_of("HDM_bd_01-02_01_120.c3d") == "bd"


def test_evaluate_end_to_end(data, tmp_path, capsys):
    take = data / "c3d/cmu41/85_02.c3d"
    out = tmp_path / "report"
    assert main(["evaluate", "-q", "--protocol", "table2", "--takes", str(take), "--methods", "linear", "pca",
                 "--seeds", "0", "-o", str(out)]) == 0
    md = (out / "table2.md").read_text()
    assert "| 20 % missing |" in md and "LSTM (paper)" in md and "2.67 ± 0.2" in md
    rows = list(csv.DictReader(open(out / "table2.csv")))
    assert len(rows) == 6 and {r["method"] for r in rows} == {"linear", "pca"}
    assert all(float(r["rmse3d_cm"]) >= float(r["rmse_cm"]) for r in rows)
    assert (out / "table2-85_02.png").stat().st_size > 10000
    assert main(["evaluate", "-q", "--protocol", "long-gaps", "--takes", str(take), "--methods", "linear", "bidir",
                 "--seeds", "0", "-o", str(out)]) == 0
    md = (out / "long-gaps.md").read_text()
    assert "| 30 markers |" in md and "bidir (gap network)" in md
    rows = list(csv.DictReader(open(out / "long-gaps.csv")))
    linear = {r["condition"]: float(r["rmse_cm"]) for r in rows if r["method"] == "linear"}
    gapnet = {r["condition"]: float(r["rmse_cm"]) for r in rows if r["method"] == "bidir (gap network)"}
    assert set(gapnet) == set(linear) and all(gapnet[c] < linear[c] for c in linear)  # Figure 5's gaps


def test_evaluate_refuses_takes_with_gaps_and_short_takes(data, tmp_path, capsys):
    gappy = data / "c3d/real-gaps/numediart_03_rolling.c3d"
    assert main(["evaluate", "--protocol", "table2", "--takes", str(gappy), "-o", str(tmp_path)]) == 2
    assert "complete takes" in capsys.readouterr().err
    short = data / "c3d/cmu41/02_01.c3d"
    assert main(["evaluate", "--protocol", "long-gaps", "--takes", str(short), "-o", str(tmp_path)]) == 2
    assert "too short" in capsys.readouterr().err


def test_generalization_trains_three_models(data, tmp_path, capsys):
    d = data / "c3d"
    args = ["evaluate", "-q", "--protocol", "generalization", "--takes", str(d / "cmu41/85_02.c3d"),
            "--train", str(d / "cmu41/85_12.c3d"), str(d / "hdm05/HDM_bd_01-02_01_120.c3d"),
            "--val", str(d / "cmu41/02_01.c3d"), "--same-motion", str(d / "hdm05/HDM_bd_01-02_01_120.c3d"),
            "--epochs", "1", "--width", "16", "--depth", "1", "--max-batches", "2", "--seeds", "0",
            "-o", str(tmp_path)]
    assert main(args) == 0
    md = (tmp_path / "generalization.md").read_text()
    for variant in ("complete", "without the subject", "without the motion"):
        assert variant in md and (tmp_path / "models" / f"lstm-{variant.replace(' ', '-')}.pt").exists()
    assert "without the subject: HDM_bd_01-02_01_120" in md and "without the motion: 85_12" in md
    assert "shortened schedule" in md and "7.9 ± 0.14" in md


def test_recorded_gaps_lay_a_real_takes_occlusions_onto_a_complete_take(data):
    from mocapfill.corruption import recorded_gaps

    rng = np.random.default_rng(0)
    pattern = rng.random((240, 6)) < 0.3
    same = recorded_gaps(pattern, 120.0, 240, 6, 120.0, np.random.default_rng(1))
    assert sorted(map(bytes, same.T)) == sorted(map(bytes, pattern.T))  # the whole recording, markers permuted
    half = recorded_gaps(pattern, 120.0, 120, 8, 60.0, np.random.default_rng(1), points=np.arange(2, 8))
    assert half.shape == (120, 8) and not half[:, :2].any()
    assert sorted(map(bytes, half[:, 2:].T)) == sorted(map(bytes, pattern[::2].T))  # sampled at the take's frames
    np.testing.assert_array_equal(recorded_gaps(pattern, 120.0, 100, 6, 120.0, np.random.default_rng(3)),
                                  recorded_gaps(pattern, 120.0, 100, 6, 120.0, np.random.default_rng(3)))
    with pytest.raises(ValueError, match="shorter than the take"):
        recorded_gaps(pattern, 120.0, 300, 6, 120.0, rng)
    with pytest.raises(ValueError, match="markers"):
        recorded_gaps(pattern, 120.0, 100, 7, 120.0, rng)
    real = read_motion(data / "c3d/real-gaps/numediart_03_rolling.c3d")
    mask = recorded_gaps(real.missing, real.rate, 810, 41, 120.0, np.random.default_rng(0))
    assert 0.1 < mask.mean() < 0.4 and max(b - a for p in range(41) for a, b in runs(mask[:, p])) > 120
