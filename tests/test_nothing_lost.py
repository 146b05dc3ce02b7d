"""What a hostile or unlucky user meets: every value a file holds is kept or the file is
refused in one line; gaps at the take's ends are treated as --edges says by every method;
interrupted, racing and impossible writes leave nothing behind."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from test_cli import run_cli

from mocapfill import MotionFileError, read_motion, write_motion
from mocapfill.methods import METHODS, get_method
from mocapfill.ensemble.auto import AutoFill
from mocapfill.motion import Motion


def numeric_cells(rows: list[list[str]]) -> int:
    n = 0
    for row in rows:
        for c in row:
            try:
                n += np.isfinite(float(c))
            except ValueError:
                pass
    return n


def trc_rows(path: Path) -> list[list[str]]:
    return [line.rstrip("\r\n").split("\t")[2:] for line in path.read_text().splitlines()[5:] if line.strip()]


def one_line_refusal(path, *words):
    with pytest.raises(MotionFileError) as info:
        read_motion(path)
    text = str(info.value)
    assert "\n" not in text and str(path) in text
    for w in words:
        assert w in text, text
    return text


# --- text readers keep every value or refuse -----------------------------------------------

def test_a_trc_holding_more_markers_than_it_declares_loses_no_value(data, tmp_path):
    src = data / "trc/other/Gait.trc"
    m = read_motion(src)
    held = numeric_cells(trc_rows(src))
    assert np.isfinite(m.positions).sum() == held == 36360
    assert "NumMarkers" in m.info["note"]
    out = tmp_path / "g.trc"
    assert run_cli("fill", src, "-o", out, "--method", "linear").returncode == 0
    back = read_motion(out)
    observed = ~m.missing
    np.testing.assert_array_equal(back.positions[observed], m.positions[observed])


def test_a_trc_cut_short_is_refused(data, tmp_path):
    text = (data / "trc/other/MOTEK_ballet_reduced.trc").read_text()
    lines = text.splitlines()
    cut = tmp_path / "cut.trc"
    cut.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 2])  # mid-row, no newline
    one_line_refusal(cut, "truncated", "cut short")
    fewer = tmp_path / "fewer.trc"
    fewer.write_text("\n".join(lines[:-10]) + "\n")
    one_line_refusal(fewer, "truncated", "90 of the 100 frames")


def test_a_trc_cell_that_is_not_a_number_is_refused_not_made_a_gap(data, tmp_path):
    lines = (data / "trc/other/MOTEK_ballet_reduced.trc").read_text().splitlines()
    cells = lines[20].split("\t")
    for bad in ("12,5", "1e999", "abc", "inf"):
        cells[7] = bad
        lines[20] = "\t".join(cells)
        p = tmp_path / "bad.trc"
        p.write_text("\n".join(lines) + "\n")
        one_line_refusal(p, "row 15", "column 8", repr(bad))


def test_a_marker_with_some_coordinates_but_not_all_is_refused(data, tmp_path):
    lines = (data / "trc/other/MOTEK_ballet_reduced.trc").read_text().splitlines()
    cells = lines[30].split("\t")
    cells[4] = ""  # the first marker's Z
    lines[30] = "\t".join(cells)
    p = tmp_path / "partial.trc"
    p.write_text("\n".join(lines) + "\n")
    one_line_refusal(p, "2 of its 3 coordinates")


def test_a_headerless_csv_whose_first_row_ends_empty_keeps_its_last_marker(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("1,2,3,,,\n4,5,6,7,8,9\n")
    m = read_motion(p)
    assert m.n_points == 2 and m.missing[0, 1] and m.positions[1, 1].tolist() == [7, 8, 9]


def test_a_csv_naming_a_column_twice_is_refused(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("A_X,A_Y,A_Z,B_X,B_Y,B_Z,A_X\n1,2,3,4,5,6,7\n")
    one_line_refusal(p, "'A' X twice", "columns 1 and 7")


def test_a_csv_row_longer_than_its_header_is_refused(tmp_path):
    p = tmp_path / "long.csv"
    p.write_text("A_X,A_Y,A_Z\n1,2,3\n1,2,3,4,5,6\n")
    one_line_refusal(p, "row 3 has 6 cells", "names 3 columns")


def test_a_semicolon_csv_with_decimal_commas_keeps_its_numbers(tmp_path):
    p = tmp_path / "eu.csv"
    p.write_text("A_X;A_Y;A_Z\n1,5;2,25;-3\n;;\n")
    m = read_motion(p)
    assert m.positions[0, 0].tolist() == [1.5, 2.25, -3.0] and m.missing[1, 0]


def test_a_bvh_with_fewer_frames_than_it_declares_is_refused(data, tmp_path):
    lines = (data / "bvh/cmu/daz/01_01.bvh").read_text().splitlines()
    p = tmp_path / "cut.bvh"
    p.write_text("\n".join(lines[:-5]) + "\n")
    one_line_refusal(p, "truncated BVH")
    p.write_text("\n".join(lines[:-1]) + "\n" + " ".join(lines[-1].split()[:-3]) + "\n")
    one_line_refusal(p, "last frame is cut short")
    extra = tmp_path / "extra.bvh"
    extra.write_text("\n".join(lines + lines[-2:]) + "\n")
    m = read_motion(extra)
    assert m.n_frames == read_motion(data / "bvh/cmu/daz/01_01.bvh").n_frames + 2 and "all are read" in m.info["note"]


def test_an_overflowing_bvh_value_is_refused(data, tmp_path):
    lines = (data / "bvh/cmu/daz/01_01.bvh").read_text().splitlines()
    words = lines[-1].split()
    words[0] = "1e999"
    p = tmp_path / "big.bvh"
    p.write_text("\n".join(lines[:-1] + [" ".join(words)]) + "\n")
    one_line_refusal(p, "frame", "not a finite number")


def test_an_amc_whose_positions_overflow_is_refused(cmu02):
    amc = cmu02 / "02_01.amc"
    lines = amc.read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("root"))
    lines[at] = "root 1e307 0 0 0 0 0"
    amc.write_text("\n".join(lines) + "\n")
    one_line_refusal(amc, "overflow")


def test_a_value_too_large_for_c3d_is_refused_not_written_as_missing(tmp_path):
    p = tmp_path / "huge.csv"
    p.write_text("A_X,A_Y,A_Z\n1,2,3\n1e39,2,3\n")
    r = run_cli("fill", p, "-o", tmp_path / "o.c3d")
    assert r.returncode == 2 and "too large" in r.stderr and not (tmp_path / "o.c3d").exists()


@pytest.fixture()
def cmu02(data, tmp_path):
    for name in ("02.asf", "02_01.amc"):
        shutil.copy(data / "amc/cmu" / name, tmp_path / name)
    return tmp_path


def test_an_amc_frame_lacking_a_bone_is_refused_not_made_a_gap(cmu02):
    amc = cmu02 / "02_01.amc"
    lines = amc.read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.strip() == "20")
    del lines[at + 5]
    amc.write_text("\n".join(lines) + "\n")
    one_line_refusal(amc, "AMC frame 20 lacks bone")


def test_an_amc_naming_a_bone_the_skeleton_lacks_is_refused(cmu02):
    amc = cmu02 / "02_01.amc"
    lines = amc.read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if line.strip() == "3")
    lines.insert(at + 1, "tail 1 2 3")
    amc.write_text("\n".join(lines) + "\n")
    one_line_refusal(amc, "'tail'", "lacks")


@pytest.mark.parametrize("unit", ["0", "-1", "nan", "inf"])
def test_an_asf_with_no_usable_length_unit_is_refused(cmu02, unit):
    asf = cmu02 / "02.asf"
    asf.write_text(asf.read_text().replace("length 0.45", f"length {unit}"))
    with pytest.raises(MotionFileError, match="units length"):
        read_motion(cmu02 / "02_01.amc")
    r = run_cli("info", cmu02 / "02_01.amc")
    assert r.returncode == 2 and "internal error" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


# --- C3D past 65 535 frames and 255 points ---------------------------------------------------

def test_a_c3d_of_more_than_65535_frames_reads_back_whole_in_mocapfill_and_ezc3d(tmp_path):
    import ezc3d

    n = 70_000
    rng = np.random.default_rng(0)
    pos = np.cumsum(rng.normal(0, 1, (n, 2, 3)), axis=0) + 500.0
    pos[1000:1050, 1] = np.nan
    src = tmp_path / "long.csv"
    write_motion(Motion(pos, ("A", "B"), rate=120.0), src)
    out = tmp_path / "long.c3d"
    r = run_cli("fill", src, "-o", out, "--method", "linear")
    assert r.returncode == 0, r.stderr
    back = read_motion(out)
    assert back.n_frames == n and not back.missing.any()
    np.testing.assert_allclose(back.positions[~np.isnan(pos).any(axis=2)], pos[~np.isnan(pos).any(axis=2)],
                               rtol=1e-6)
    c = ezc3d.c3d(str(out))
    assert c["data"]["points"].shape == (4, 2, n)
    np.testing.assert_allclose(c["data"]["points"][:3, :, -1].T, back.positions[-1], rtol=1e-6)
    params = c["parameters"]
    assert params["POINT"]["LONG_FRAMES"]["value"][0] == n
    start, end = (params["TRIAL"][k]["value"] for k in ("ACTUAL_START_FIELD", "ACTUAL_END_FIELD"))
    assert (int(start[0]) & 0xFFFF) + ((int(start[1]) & 0xFFFF) << 16) == 1
    assert (int(end[0]) & 0xFFFF) + ((int(end[1]) & 0xFFFF) << 16) == n


def test_a_new_c3d_of_more_than_255_points_keeps_every_label_for_ezc3d(tmp_path):
    import ezc3d

    labels = tuple(f"M{i:03d}" for i in range(300))
    pos = np.random.default_rng(1).normal(0, 100, (5, 300, 3))
    write_motion(Motion(pos, labels, rate=100.0), tmp_path / "many.c3d")
    c = ezc3d.c3d(str(tmp_path / "many.c3d"))
    names = list(c["parameters"]["POINT"]["LABELS"]["value"]) + list(c["parameters"]["POINT"]["LABELS2"]["value"])
    assert tuple(names) == labels and read_motion(tmp_path / "many.c3d").labels == labels
    np.testing.assert_allclose(c["data"]["points"][:3].transpose(2, 1, 0), pos, rtol=1e-6)


def test_frame_words_stored_as_floats_are_read_as_ezc3d_reads_them(tmp_path):
    """ezc3d's own Python writer stores integer parameters given as Python ints in a list as
    floats; TRIAL:ACTUAL_END_FIELD so stored must count frames, not refuse the file."""
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c["parameters"]["POINT"]["LABELS"]["value"] = ["A"]
    c["data"]["points"] = np.ones((4, 1, 30))
    c.add_parameter("TRIAL", "ACTUAL_START_FIELD", [1, 0])
    c.add_parameter("TRIAL", "ACTUAL_END_FIELD", [30, 0])
    c.write(str(tmp_path / "f.c3d"))
    assert ezc3d.c3d(str(tmp_path / "f.c3d"))["parameters"]["TRIAL"]["ACTUAL_END_FIELD"]["type"] == 4
    assert read_motion(tmp_path / "f.c3d").n_frames == 30


# --- --edges for every method, --max-gap as users type it -----------------------------------

def edge_take(walk: Motion) -> Motion:
    pos = walk.positions.copy()
    pos[:30, 5] = np.nan  # at the start
    pos[-20:, 7] = np.nan  # at the end
    pos[100:110, 9] = np.nan  # inside
    return walk.with_positions(pos)


def build(name: str, **params):
    return AutoFill(network=None, **params) if name == "auto" else get_method(name, **params)


@pytest.mark.parametrize("name", list(METHODS) + ["auto"])
def test_every_method_leaves_gaps_at_the_takes_ends_unless_told(data, name):
    take = edge_take(read_motion(data / "c3d/cmu41/02_01.c3d"))
    left = build(name).fit_transform(take)
    # the self-similarity fill fills long gaps only: the short one in mid-take it leaves, saying so
    short = {(9, 100)} if name == "similar" else set()
    assert {(lg.gap.point, lg.gap.start) for lg in left.left} == {(5, 0), (7, take.n_frames - 20)} | short
    assert all(("start or end" in lg.reason) != ((lg.gap.point, lg.gap.start) in short) for lg in left.left)
    assert left.motion.missing[:30, 5].all() and left.motion.missing[-20:, 7].all()
    held = build(name, edges="hold").fit_transform(take)
    np.testing.assert_array_equal(held.motion.positions[:30, 5], np.repeat(take.positions[30:31, 5], 30, axis=0))
    np.testing.assert_array_equal(held.motion.positions[-20:, 7], np.repeat(take.positions[-21:-20, 7], 20, axis=0))
    np.testing.assert_array_equal(held.motion.positions[100:110, 9], left.motion.positions[100:110, 9])
    assert held.filled[:30, 5].all() and {(lg.gap.point, lg.gap.start) for lg in held.left} == short


def test_edges_reach_the_default_fill_through_the_command_line(data, tmp_path):
    take = edge_take(read_motion(data / "c3d/cmu41/02_01.c3d"))
    src = tmp_path / "edges.c3d"
    write_motion(take, src)
    r = run_cli("fill", src, "-o", tmp_path / "left.c3d", "--no-network")
    assert r.returncode == 0 and "left 2 gaps unfilled" in r.stdout
    r = run_cli("fill", src, "-o", tmp_path / "held.c3d", "--no-network", "--edges", "hold")
    assert r.returncode == 0 and not read_motion(tmp_path / "held.c3d").missing.any()


@pytest.mark.parametrize("value,ok", [("none", True), ("inf", True), ("1e308", True), ("0.25s", True),
                                      ("250ms", True), ("0", False), ("-1", False), ("nan", False),
                                      ("soon", False)])
def test_max_gap_takes_what_users_type_or_refuses_it(data, tmp_path, value, ok):
    take = edge_take(read_motion(data / "c3d/cmu41/02_01.c3d"))
    src = tmp_path / "g.c3d"
    write_motion(take, src)
    r = run_cli("fill", src, "-o", tmp_path / "o.c3d", "--method", "linear", f"--max-gap={value}")
    assert r.returncode == (0 if ok else 2) and "Traceback" not in r.stderr and "internal" not in r.stderr
    if not ok:
        assert "--max-gap" in r.stderr and not (tmp_path / "o.c3d").exists()
    elif value in ("0.25s", "250ms"):
        assert "longer than --max-gap" not in r.stdout  # the 10-frame gap (0.083 s) is filled
        assert "filled 10 samples" in r.stdout


# --- no internal error -----------------------------------------------------------------------

def tiny_model(tmp_path, data) -> dict:
    from mocapfill.nn.config import NetworkConfig
    from mocapfill.nn.models import save_model
    from mocapfill.nn.training import Trainer

    walk = read_motion(data / "c3d/cmu41/02_01.c3d")
    cfg = NetworkConfig(model="lstm", width=8, depth=1, epochs=1, max_batches_per_epoch=1, batch_size=4, stride=32)
    model = Trainer(cfg, [walk], [walk], device="cpu", log=lambda s: None, progress=False).fit()
    save_model(model, tmp_path / "m.pt")
    return torch.load(tmp_path / "m.pt", weights_only=True)


def test_a_damaged_model_file_is_refused_in_one_line(data, tmp_path):
    good = tiny_model(tmp_path, data)
    src = tmp_path / "t.c3d"
    write_motion(edge_take(read_motion(data / "c3d/cmu41/02_01.c3d")), src)
    damages = {
        "no config": lambda p: p.pop("config"),
        "labels not a list": lambda p: p.__setitem__("labels", 3),
        "no weights": lambda p: p.pop("state_dict"),
        "weights of another shape": lambda p: p["state_dict"].__setitem__(
            next(iter(p["state_dict"])), torch.zeros(2, 2)),
        "normaliser of another size": lambda p: p["normaliser"].__setitem__("mean_pose", [0.0] * 5),
        "rate zero": lambda p: p.__setitem__("rate", 0.0),
    }
    for what, damage in damages.items():
        payload = {k: (dict(v) if isinstance(v, dict) else v) for k, v in good.items()}
        damage(payload)
        path = tmp_path / "bad.pt"
        torch.save(payload, path)
        r = run_cli("fill", src, "-o", tmp_path / "o.c3d", "--method", "lstm", "--model", path)
        assert r.returncode == 2, what
        assert "damaged mocapfill model file" in r.stderr and len(r.stderr.strip().splitlines()) == 1, what
        assert not (tmp_path / "o.c3d").exists()


# --- interrupted, racing and impossible writes -----------------------------------------------

def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".part" in p.name or p.name.endswith(".probe"))


@pytest.mark.parametrize("sig,code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_during_a_fill_leaves_the_target_as_it_was(data, tmp_path, sig, code):
    src = data / "c3d/real-gaps/numediart_03_rolling.c3d"  # the default fill takes many seconds here
    out = tmp_path / "out.c3d"
    out.write_bytes(b"what was there before")
    exe = shutil.which("mocapfill", path=os.path.dirname(sys.executable))
    proc = subprocess.Popen([exe, "fill", str(src), "-o", str(out), "--force"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert out.read_bytes() == b"what was there before" and leftovers(tmp_path) == []
    assert len(err.strip().splitlines()) == 1


WRITE_THEN_SIGNAL = """
import os, signal, sys
import mocapfill.io.csvfile as csvfile
from mocapfill.cli.main import main
real = csvfile.write_csv
def half_then_signal(motion, target, final):
    real(motion, target, final)
    with open(target, "r+") as fh:
        fh.truncate(os.path.getsize(target) // 2)
    os.kill(os.getpid(), getattr(signal, sys.argv[1]))
    return []
csvfile.write_csv = half_then_signal
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.parametrize("sig,code", [("SIGTERM", 143), ("SIGINT", 130)])
def test_a_signal_in_the_middle_of_writing_leaves_no_partial_file(data, tmp_path, sig, code):
    out = tmp_path / "out.csv"
    r = subprocess.run([sys.executable, "-c", WRITE_THEN_SIGNAL, sig, "fill", str(data / "trc/other/Gait.trc"),
                        "-o", str(out), "--method", "linear"], capture_output=True, text=True, timeout=120)
    assert r.returncode == code, r.stderr
    assert not out.exists() and leftovers(tmp_path) == []


def test_two_fills_racing_for_one_new_output_never_overwrite(data, tmp_path):
    src = data / "trc/other/Gait.trc"
    exe = shutil.which("mocapfill", path=os.path.dirname(sys.executable))
    out = tmp_path / "out.trc"
    for round_ in range(3):
        if out.exists():
            out.unlink()
        procs = [subprocess.Popen([exe, "fill", str(src), "-o", str(out), "--method", m, "-q"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for m in ("linear", "spline")]
        results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
        codes = sorted(c for c, _ in results)
        assert codes == [0, 2], results
        loser = next(e for c, e in results if c == 2)
        assert "exists" in loser and "--force" in loser
        winner = ["linear", "spline"][[c for c, _ in results].index(0)]
        expected = get_method(winner).fit_transform(read_motion(src)).motion.positions
        np.testing.assert_array_equal(read_motion(out).positions, expected)
        assert leftovers(tmp_path) == []


def test_an_output_that_cannot_be_written_is_refused_before_the_input_is_read(tmp_path):
    garbage = tmp_path / "garbage.c3d"
    garbage.write_bytes(b"not a c3d file at all" * 40)
    for out, words in ((tmp_path / "o.xyz", "cannot write '.xyz'"),
                       (tmp_path / "nofolder" / "o.c3d", "does not exist"),
                       (garbage, "input file")):
        r = run_cli("fill", garbage, "-o", out)
        assert r.returncode == 2 and words in r.stderr and str(out) in r.stderr, r.stderr


def test_a_folder_that_takes_no_new_file_is_refused_before_the_fill(data, tmp_path):
    """A read-only folder; as root, which writes anywhere else, sysfs (/sys), where no process
    may create a file."""
    folder = tmp_path / "ro"
    folder.mkdir()
    if os.geteuid() == 0:
        folder = Path("/sys")
    else:
        folder.chmod(0o555)
    try:
        r = run_cli("fill", data / "trc/other/MOTEK_ballet_reduced.trc", "-o", folder / "o.trc")
    finally:
        (tmp_path / "ro").chmod(0o755)
    assert r.returncode == 2 and "cannot write in folder" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (folder / "o.trc").exists()
