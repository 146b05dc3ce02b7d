"""The report's data, the uncertainty file and the gap plot, without a browser
(tests/test_report_browser.py drives the page itself)."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest

from mocapfill import read_motion, sample_path
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.evaluation.speed import bench_take
from mocapfill.fill import get_method
from mocapfill.fill.auto import CONFIG
from mocapfill.io import write_motion
from mocapfill.io.sigma_csv import read_sigma_csv
from mocapfill.report import render, report_input
from mocapfill.report.data import pack, positions_of
from mocapfill.report.segments import segments


def gappy(data, tmp_path, seed=3):
    truth = read_motion(data / "c3d/cmu41/135_02.c3d").frames(0, 1200)
    mask = random_gaps(truth.n_frames, truth.n_points, 0.1, np.random.default_rng(seed), mean_length=20, sd_length=10)
    mask[400:700, 5] = True  # one long gap, 2.5 s
    path = tmp_path / "gappy.c3d"
    write_motion(truth.with_positions(apply_mask(truth.positions, mask)), path)
    return truth, mask, path


def test_fill_writes_sigma_for_every_filled_sample_and_long_gaps_get_more(data, tmp_path):
    truth, mask, src = gappy(data, tmp_path)
    out, sig = tmp_path / "filled.c3d", tmp_path / "sigma.csv"
    assert main(["fill", str(src), "-o", str(out), "--uncertainty", str(sig), "-q"]) == 0
    take, filled = read_motion(src), read_motion(out)
    s = read_sigma_csv(sig, take)
    was_filled = take.missing & ~filled.missing
    assert ((s.source >= 0) == was_filled).all()
    assert np.isfinite(s.sigma[was_filled]).all() and (s.sigma[was_filled] > 0).all()
    assert set(s.methods) <= set(CONFIG.members)
    long_gap = s.sigma[450:650, 5]
    short = s.sigma[was_filled & ~np.isin(np.arange(take.n_points), [5])[None, :]]
    assert np.median(long_gap) > 2 * np.median(short)
    # the errors where the truth is known: σ is a scale of them, not a constant
    err = np.linalg.norm((filled.positions - truth.positions) * truth.scale_to_mm(), axis=2)[was_filled & mask]
    assert np.corrcoef(np.log(s.sigma[was_filled & mask]), np.log(err + 0.1))[0, 1] > 0.2


def test_uncertainty_needs_the_default_fill(data, tmp_path, capsys):
    _, _, src = gappy(data, tmp_path)
    assert main(["fill", str(src), "-o", str(tmp_path / "f.c3d"), "--method", "spline",
                 "--uncertainty", str(tmp_path / "s.csv")]) == 2
    assert "default fill" in capsys.readouterr().err
    assert not (tmp_path / "f.c3d").exists() and not (tmp_path / "s.csv").exists()
    # the σ file cannot be the filled take
    assert main(["fill", str(src), "-o", str(tmp_path / "f.csv"), "--uncertainty", str(tmp_path / "f.csv")]) == 2
    assert "different files" in capsys.readouterr().err and not (tmp_path / "f.csv").exists()


def test_held_edges_have_no_sigma_and_say_so(data, tmp_path):
    truth = read_motion(data / "c3d/cmu41/02_01.c3d")
    mask = np.zeros(truth.missing.shape, bool)
    mask[:20, 3] = True  # a gap at the start: held by edges=hold
    mask[100:110, 4] = True
    src = tmp_path / "t.c3d"
    write_motion(truth.with_positions(apply_mask(truth.positions, mask)), src)
    sig = tmp_path / "s.csv"
    assert main(["fill", str(src), "-o", str(tmp_path / "f.c3d"), "--edges", "hold", "--uncertainty", str(sig),
                 "-q"]) == 0
    take = read_motion(src)
    s = read_sigma_csv(sig, take)
    assert "hold" in s.methods
    held = s.source == s.methods.index("hold")
    assert held[:20, 3].all() and held.sum() == 20 and np.isnan(s.sigma[held]).all()
    assert np.isfinite(s.sigma[100:110, 4]).all()


def test_report_data_keeps_every_gap_and_decimates_to_its_budget(data, tmp_path):
    _, _, src = gappy(data, tmp_path)
    take = read_motion(src)
    result = get_method("rigid").fit_transform(take)
    full = pack(report_input(take, result))
    assert full["step"] == 1 and full["segments_from"] == "CMU 41" and len(full["segments"]) > 50
    gaps = full["gaps"]
    start = np.frombuffer(base64.b64decode(gaps["start"]), np.int32)
    method = np.frombuffer(base64.b64decode(gaps["method"]), np.int8)
    cols = np.flatnonzero(take.fillable)
    assert gaps["count"] == sum(len(np.flatnonzero(np.diff(np.r_[0, take.missing[:, c].astype(int)]) == 1))
                                for c in cols)
    assert (method == -1).sum() == len(result.left) and start.min() >= 0
    # what the page decodes is the filled take, to the packing's step (under 0.1 mm here)
    cols = np.flatnonzero(take.fillable)
    shown = positions_of(full)
    want = result.motion.positions[:, cols] * take.scale_to_mm()
    assert np.array_equal(np.isnan(shown), np.isnan(want))
    assert np.nanmax(np.abs(shown - want)) <= full["quantum"] / 2 + 1e-9 and full["quantum"] < 0.1
    small = pack(report_input(take, result), max_bytes=50_000)
    assert small["step"] > 1 and small["shown"] == -(-take.n_frames // small["step"])
    assert small["gaps"]["count"] == gaps["count"]  # gaps are never decimated


def test_an_hour_long_take_makes_a_report_under_25_mb():
    sample = read_motion(sample_path())
    _, take = bench_take(sample, 432_000, seed=5)
    result = get_method("linear").fit_transform(take)
    page = render(report_input(take, result, "one hour"))
    assert len(page.encode()) < 25_000_000
    data = json.loads(re.search(r'id="mocapfill-data" type="application/json">(.*?)</script>', page, re.S).group(1))
    assert data["step"] > 1 and data["summary"]["decimated"]


def test_segments_fall_back_to_the_rigid_graph(data):
    take = read_motion(data / "c3d/real-gaps/numediart_03_rolling.c3d")
    cols = np.flatnonzero(take.fillable)
    kind, pairs = segments([take.labels[i] for i in cols], take.positions[:, cols] * take.scale_to_mm())
    assert kind == "rigid donor graph" and len(pairs) >= len(cols) // 2
    assert all(0 <= a < b < len(cols) for a, b in pairs)


def test_info_plots_the_gap_timeline(data, tmp_path):
    out = tmp_path / "gaps.png"
    take = data / "c3d/real-gaps/numediart_03_rolling.c3d"
    assert main(["info", str(take), "--plot", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert main(["info", str(take), "--plot", str(out)]) == 2  # exists: needs --force
    assert main(["info", str(take), "--plot", str(out), "--force"]) == 0


@pytest.mark.parametrize("bad", ["nosuch.csv", "header"])
def test_report_refuses_a_bad_uncertainty_file(data, tmp_path, bad, capsys):
    _, _, src = gappy(data, tmp_path)
    filled = tmp_path / "f.c3d"
    assert main(["fill", str(src), "-o", str(filled), "--method", "spline", "-q"]) == 0
    sig = tmp_path / "nosuch.csv"
    if bad == "header":
        sig.write_text("a,b\n1,2\n")
    assert main(["report", str(src), str(filled), "-o", str(tmp_path / "r.html"), "--uncertainty", str(sig)]) == 2
    assert str(sig) in capsys.readouterr().err and not (tmp_path / "r.html").exists()
