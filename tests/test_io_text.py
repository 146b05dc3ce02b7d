"""TRC and CSV: readers on real files, and round trips that keep every value."""

import numpy as np
import pytest

from mocapfill import MotionFileError, read_motion, write_motion


@pytest.mark.parametrize("rel", ["trc/other/Gait.trc", "trc/other/MOTEK_ballet_reduced.trc", "trc/other/Knee.trc"])
@pytest.mark.parametrize("suffix", [".trc", ".csv", ".c3d"])
def test_round_trip_keeps_values_and_gaps(data, tmp_path, rel, suffix):
    m = read_motion(data / rel)
    out = tmp_path / f"copy{suffix}"
    write_motion(m, out)
    back = read_motion(out)
    expected = m.labels if suffix != ".csv" else tuple(lab or f"*{i}" for i, lab in enumerate(m.labels))
    assert back.labels == expected
    assert back.rate == pytest.approx(m.rate)
    np.testing.assert_array_equal(back.missing, m.missing)
    obs = ~m.missing
    if suffix == ".c3d":  # C3D stores float32
        np.testing.assert_allclose(back.positions[obs], m.positions[obs], rtol=1e-6)
    else:
        np.testing.assert_array_equal(back.positions[obs], m.positions[obs])


def test_trc_header_survives(data, tmp_path):
    m = read_motion(data / "trc/other/Gait.trc")
    out = tmp_path / "g.trc"
    write_motion(m, out)
    lines = out.read_text().splitlines()
    assert lines[0].startswith("PathFileType\t4\t(X/Y/Z)\tg.trc")
    assert lines[1].split("\t")[:5] == ["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units"]
    # the header counts the markers written: all the 105 the rows hold, not the 66 it declared
    assert lines[2].split("\t")[:5] == ["100.00", "100.00", "487", "105", "mm"]
    orig = (data / "trc/other/Gait.trc").read_text().splitlines()
    assert [r.split("\t")[:2] for r in lines[6:9]] == [r.split("\t")[:2] for r in orig[6:9]]


def test_csv_with_header_and_labels(data):
    m = read_motion(data / "csv/cmu/kucherenko_Test_seq.csv")
    assert m.n_points == 41 and m.labels[:3] == ("LSHO", "LUPA", "LELB")
    assert "assumed" in m.info["note"] and m.rate == 120


def test_headerless_csv(data):
    m = read_motion(data / "csv/other/mogapfill_gait-raw.csv")
    assert m.n_points == 13 and m.labels[0] == "M1"
    assert m.missing.any()


def test_csv_rate_from_comment_or_time(tmp_path):
    p = tmp_path / "a.csv"
    p.write_text("frame,time,A_X,A_Y,A_Z\n1,0.00,1,2,3\n2,0.01,,,\n3,0.02,4,5,6\n")
    m = read_motion(p)
    assert m.rate == 100 and m.missing.tolist() == [[False], [True], [False]]
    p.write_text("# units=cm rate=50\nA_X,A_Y,A_Z\n1,2,3\n")
    m = read_motion(p)
    assert m.rate == 50 and m.units == "cm"


def test_csv_bad_columns(tmp_path):
    p = tmp_path / "a.csv"
    p.write_text("A_X,A_Y,B_Z\n1,2,3\n")
    with pytest.raises(MotionFileError, match="lacks a coordinate"):
        read_motion(p)
