import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.gaps import find_gaps, gap_report, runs
from mocapfill.motion import Motion


def test_runs_finds_every_run_including_edges():
    assert runs(np.array([1, 1, 0, 0, 1, 0, 1], bool)) == [(0, 2), (4, 5), (6, 7)]
    assert runs(np.zeros(4, bool)) == []
    assert runs(np.ones(3, bool)) == [(0, 3)]


def test_gap_report_counts_by_hand():
    pos = np.zeros((10, 2, 3)) + 1.0
    pos[0:3, 0] = np.nan
    pos[5, 0] = np.nan
    pos[:, 1] = np.nan
    r = gap_report(Motion(pos, ("A", "B"), rate=5.0))
    a, b = r.per_point
    assert (a.missing_samples, a.gaps, a.longest_gap_frames, a.longest_gap_seconds) == (4, 2, 3, 0.6)
    assert (b.missing_samples, b.gaps, b.longest_gap_frames) == (10, 1, 10)
    assert r.missing_samples == 14 and r.gaps == 3 and r.never_observed == ("B",)
    assert r.duration_seconds == 2.0
    assert [(g.point, g.start, g.stop) for g in find_gaps(np.isnan(pos[..., 0]))] == [(0, 0, 3), (0, 5, 6), (1, 0, 10)]


MANIFEST_FILES = [
    "c3d/cmu41/02_01.c3d", "c3d/cmu41/85_02.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d",
    "c3d/real-gaps/PiG_Motion3_FF.c3d", "c3d/real-gaps/numediart_03_rolling.c3d",
    "c3d/samples/btk_others/Gait.c3d", "c3d/samples/c3d.org/sample01/Eb015vi.c3d",
    "c3d/samples/c3d.org/sample00/Innovative_Sports_Training/Gait_with_EMG.c3d",
    "trc/other/Gait.trc", "trc/other/Knee.trc", "trc/other/MOTEK_ballet_reduced.trc",
    "csv/cmu/kucherenko_Test_seq.csv", "csv/other/mogapfill_gait-raw.csv",
]


@pytest.mark.parametrize("rel", MANIFEST_FILES)
def test_info_figures_match_manifest(data, manifest, rel):
    row = manifest[rel]
    m = read_motion(data / rel)
    if rel == "trc/other/Gait.trc":
        # the manifest counts the 66 markers the header declares; the rows hold 105, all read
        assert m.n_points == 105
        m = m.select(range(66))
    r = gap_report(m)
    assert r.frames == int(row["frames"])
    assert r.points == int(row["markers_or_joints"])
    if row["fps"]:
        assert r.rate == pytest.approx(float(row["fps"]), rel=1e-4)
    assert r.missing_fraction == pytest.approx(float(row["missing_fraction"]), abs=6e-5)


def test_gap_arrays_runs_mask_and_run_sums_agree_with_runs():
    from mocapfill.gaps import gap_arrays, run_sums, runs_mask

    rng = np.random.default_rng(3)
    mask = rng.random((200, 7)) < 0.3
    mask[:, 2] = True
    mask[:, 3] = False
    points, starts, stops = gap_arrays(mask)
    expected = [(p, a, b) for p in range(7) for a, b in runs(mask[:, p])]
    assert list(zip(points.tolist(), starts.tolist(), stops.tolist())) == expected
    np.testing.assert_array_equal(runs_mask(mask.shape, points, starts, stops), mask)
    values = rng.random((200, 7))
    np.testing.assert_allclose(run_sums(values, points, starts, stops),
                               [values[a:b, p].sum() for p, a, b in expected])
