"""The report's data, the uncertainty file and the gap plot, without a browser
(tests/test_report_browser.py drives the page itself)."""

from __future__ import annotations

import base64
import json
import re
from html.parser import HTMLParser

import numpy as np
import pytest

import mocapfill.cli.fill as fill_command
from mocapfill import read_motion, sample_path
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.evaluation.speed import bench_take
from mocapfill.methods import get_method
from mocapfill.ensemble.config import CONFIG
from mocapfill.io import write_motion
from mocapfill.report.sigma_csv import read_sigma_csv
from mocapfill.motion import Motion
from mocapfill.report import ReportInput, render, report_input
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


def unlabelled_take(data, path):
    """A real take's trajectories as unlabelled points (``*0``, ``*1``, ...: what a C3D holds
    before labelling), with a gap: nothing in it is a marker to fill or to show."""
    take = read_motion(data / "c3d/cmu41/02_01.c3d").frames(0, 300)
    mask = np.zeros(take.missing.shape, bool)
    mask[50:80, 2] = True
    write_motion(Motion(apply_mask(take.positions, mask), tuple(f"*{i}" for i in range(take.n_points)), take.rate),
                 path)
    assert not read_motion(path).fillable.any()
    return path


def test_fill_of_a_take_without_markers_with_a_report_writes_nothing(data, tmp_path, capsys):
    src = unlabelled_take(data, tmp_path / "unlabelled.c3d")
    outputs = [tmp_path / "f.c3d", tmp_path / "r.html", tmp_path / "s.csv"]
    assert main(["fill", str(src), "-o", str(outputs[0]), "--report", str(outputs[1]),
                 "--uncertainty", str(outputs[2])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(src) in err and "no markers" in err
    assert not any(p.exists() for p in outputs)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["unlabelled.c3d"]  # no temporary file either
    assert main(["report", str(src), str(src), "-o", str(outputs[1])]) == 2
    assert "no markers" in capsys.readouterr().err and not outputs[1].exists()
    # without --report the take itself is filled (there is nothing to fill) and written
    assert main(["fill", str(src), "-o", str(outputs[0]), "-q"]) == 0 and outputs[0].exists()


def test_fill_writes_its_outputs_all_or_none(data, tmp_path, monkeypatch, capsys):
    """A report that appears meanwhile (another process) stops the last write: the take and the
    σ file written before it are taken back."""
    _, _, src = gappy(data, tmp_path)
    out, page, sig = tmp_path / "f.c3d", tmp_path / "r.html", tmp_path / "s.csv"
    real_render = fill_command.render

    def render_while_another_writes(report):
        page.write_text("another process's report")
        return real_render(report)

    monkeypatch.setattr(fill_command, "render", render_while_another_writes)
    assert main(["fill", str(src), "-o", str(out), "--report", str(page), "--uncertainty", str(sig), "-q"]) == 2
    assert "output exists" in capsys.readouterr().err
    assert not out.exists() and not sig.exists() and page.read_text() == "another process's report"


def test_the_page_holds_hostile_strings_as_text(data):
    """Without a browser: labels, methods, notes and a title that are markup leave the page's
    elements as they are (two scripts, no comment, no other element) and come back whole from
    the embedded JSON (tests/test_report_browser.py loads such pages)."""
    hostile = ("<!--<script>", "</script><script>window.x=1</script>", "<img src=x onerror=alert(1)>",
               "\"'><svg onload=alert(1)>", "a\u2028b\u2029c", "&lt;&amp;")
    take = read_motion(data / "c3d/cmu41/02_01.c3d").frames(0, 200)
    take = take.with_positions(apply_mask(take.positions, np.eye(200, take.n_points, dtype=bool)))
    take = Motion(take.positions, hostile + take.labels[len(hostile):], take.rate)
    result = get_method("linear").fit_transform(take)
    page = render(ReportInput(take, result.motion, hostile[1], notes=hostile, title=hostile[0]))

    class Elements(HTMLParser):
        def __init__(self):
            super().__init__()
            self.tags, self.comments = [], 0

        def handle_starttag(self, tag, attrs):
            self.tags.append(tag)

        def handle_comment(self, data):
            self.comments += 1

    parsed = Elements()
    parsed.feed(page)
    assert parsed.tags.count("script") == 2 and parsed.comments == 0
    assert not {"img", "svg", "iframe"} & set(parsed.tags)
    payload = re.search(r'id="mocapfill-data" type="application/json">(.*?)</script>', page, re.S).group(1)
    assert not set("<>&\u2028\u2029") & set(payload)
    packed = json.loads(payload)
    assert tuple(packed["labels"][:len(hostile)]) == hostile and tuple(packed["summary"]["notes"]) == hostile
    assert packed["summary"]["method"] == hostile[1] and packed["title"] == hostile[0]
    # the page's own script and style cannot end their elements or open a comment either
    script = page.split('<script>\n', 1)[1].rsplit("\n</script>", 1)[0]
    assert "</script" not in script.lower() and "<!--" not in script and "innerHTML" not in script
