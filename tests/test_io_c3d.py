"""C3D in and out: a fill changes only the filled samples; everything else reads back as it was."""

import hashlib
import shutil

import ezc3d
import numpy as np
import pytest

from mocapfill import MotionFileError, read_motion, write_motion
from mocapfill.fill import get_method

# Parameters that ezc3d rewrites as bookkeeping of the file layout, or adds of its own.
LAYOUT = {("POINT", "DATA_START")}
EZC3D_GROUPS = {"EZC3D", "ROTATION"}


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def flat_parameters(c):
    out = {}
    for g in c["parameters"].keys():
        for k in c["parameters"][g].keys():
            if k != "__METADATA__":
                out[(g, k)] = c["parameters"][g][k]["value"]
    return out


def assert_same_except_points(src, dst):
    a, b = ezc3d.c3d(str(src)), ezc3d.c3d(str(dst))
    pa, pb = flat_parameters(a), flat_parameters(b)
    for key in set(pa) | set(pb):
        if key in LAYOUT or key[0] in EZC3D_GROUPS:
            continue
        assert key in pa and key in pb, key
        va, vb = pa[key], pb[key]
        if isinstance(va, np.ndarray):
            np.testing.assert_array_equal(va, vb, err_msg=str(key))
        else:
            assert va == vb, key
    np.testing.assert_array_equal(a["data"]["analogs"], b["data"]["analogs"])
    ea, eb = a["header"]["events"], b["header"]["events"]
    assert ea["events_label"] == eb["events_label"]
    np.testing.assert_array_equal(ea["events_time"], eb["events_time"])
    assert a["header"]["points"]["first_frame"] == b["header"]["points"]["first_frame"]
    return a, b


def cut_gaps(motion, seed=0, rate=0.1):
    from mocapfill.evaluation.corruption import apply_mask, random_gaps

    rng = np.random.default_rng(seed)
    eligible = ~motion.missing & motion.fillable[None, :]
    mask = random_gaps(motion.n_frames, motion.n_points, rate, rng, eligible=eligible)
    return motion.with_positions(apply_mask(motion.positions, mask)), mask


def test_round_trip_cmu41_is_exact(data, tmp_path):
    src = data / "c3d/cmu41/85_02.c3d"
    m = read_motion(src)
    assert m.labels[0] == "Male:LFWT" and m.names[0] == "LFWT" and m.units == "mm" and m.rate == 120
    out = tmp_path / "copy.c3d"
    assert write_motion(m, out) == []
    back = read_motion(out)
    np.testing.assert_array_equal(back.positions, m.positions)
    assert back.labels == m.labels
    assert_same_except_points(src, out)


def test_fill_writes_only_filled_samples_and_keeps_the_rest(data, tmp_path):
    """PiG take with analog channels, events and model outputs; gaps cut into its markers."""
    src = tmp_path / "in.c3d"
    shutil.copy(data / "c3d/real-gaps/PiG_Motion3_FF.c3d", src)
    before = sha(src)
    truth = read_motion(src)
    corrupted, mask = cut_gaps(truth)
    result = get_method("linear").fit_transform(corrupted)
    out = tmp_path / "filled.c3d"
    write_motion(result.motion, out, inputs=(src,))
    assert sha(src) == before  # input untouched
    a, b = assert_same_except_points(src, out)
    back = read_motion(out)
    assert back.labels == truth.labels and back.kinds == truth.kinds
    observed = ~corrupted.missing
    np.testing.assert_array_equal(back.positions[observed], corrupted.positions[observed])
    # filled samples are stored as C3D float32
    np.testing.assert_array_equal(back.positions[result.filled],
                                  result.motion.positions[result.filled].astype(np.float32))
    res = b["data"]["meta_points"]["residuals"][0].T
    assert (res[result.filled] >= 0).all()
    # removed and not filled samples read back missing
    assert back.missing[mask & ~result.filled].all()


def test_unfilled_missing_samples_keep_their_raw_form(data, tmp_path):
    src = data / "c3d/real-gaps/PiG_Motion3_FF.c3d"
    m = read_motion(src)
    out = tmp_path / "same.c3d"
    write_motion(m, out)
    a, b = ezc3d.c3d(str(src)), ezc3d.c3d(str(out))
    np.testing.assert_array_equal(a["data"]["meta_points"]["residuals"], b["data"]["meta_points"]["residuals"])
    np.testing.assert_array_equal(a["data"]["points"], b["data"]["points"])


def test_existing_output_needs_force(data, tmp_path):
    m = read_motion(data / "c3d/cmu41/02_01.c3d")
    out = tmp_path / "x.c3d"
    write_motion(m, out)
    with pytest.raises(MotionFileError, match="--force"):
        write_motion(m, out)
    write_motion(m, out, force=True)


def test_output_may_not_be_the_input(data, tmp_path):
    src = tmp_path / "in.c3d"
    shutil.copy(data / "c3d/cmu41/02_01.c3d", src)
    m = read_motion(src)
    with pytest.raises(MotionFileError, match="input"):
        write_motion(m, src, force=True, inputs=(src,))


def test_failed_write_leaves_no_file(data, tmp_path, monkeypatch):
    import mocapfill.io.c3d as c3dio

    m = read_motion(data / "c3d/cmu41/02_01.c3d")

    def broken(*args, **kwargs):
        (tmp_path / "partial").write_text("x")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(c3dio, "write_c3d", broken)
    out = tmp_path / "out.c3d"
    with pytest.raises(MotionFileError, match="No space"):
        write_motion(m, out)
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["partial"]


def test_input_changed_since_read_is_refused(data, tmp_path):
    src = tmp_path / "in.c3d"
    shutil.copy(data / "c3d/cmu41/02_01.c3d", src)
    m = read_motion(src)
    src.write_bytes(src.read_bytes()[:-512])
    with pytest.raises(MotionFileError, match="changed"):
        write_motion(m, tmp_path / "out.c3d")


def test_zero_coordinates_are_missing(data, tmp_path):
    """Some writers store zeros for missing samples: read them as missing."""
    c = ezc3d.c3d(str(data / "c3d/cmu41/02_01.c3d"))
    c["data"]["points"][:3, 2, 10:15] = 0.0
    p = tmp_path / "zeros.c3d"
    c.write(str(p))
    m = read_motion(p)
    assert m.missing[10:15, 2].all() and m.missing.sum() == 5


def test_integer_storage_is_flagged(data, tmp_path):
    m = read_motion(data / "c3d/samples/btk_others/ADemo1_rewrite_c3d_pc_integer.c3d")
    notes = write_motion(m, tmp_path / "o.c3d")
    assert any("integers" in n for n in notes)
    back = read_motion(tmp_path / "o.c3d")
    obs = ~m.missing
    np.testing.assert_allclose(back.positions[obs], m.positions[obs], rtol=0, atol=1e-3)


def test_new_c3d_from_other_format(data, tmp_path):
    m = read_motion(data / "trc/other/Gait.trc")
    out = tmp_path / "gait.c3d"
    write_motion(m, out)
    back = read_motion(out)
    np.testing.assert_array_equal(back.missing, m.missing)
    np.testing.assert_allclose(back.positions[~m.missing], m.positions[~m.missing], rtol=1e-6)
    assert back.labels == m.labels and back.rate == m.rate and back.units == "mm"


def test_units_convert(data):
    m = read_motion(data / "c3d/samples/c3d.org/sample00/Innovative_Sports_Training/Gait_with_EMG.c3d")
    assert m.units == "m"
    mm = m.in_units("mm")
    np.testing.assert_allclose(mm.positions, m.positions * 1000)
