"""C3D in and out: a fill changes only the filled samples; everything else reads back as it was."""

import hashlib
import shutil

import ezc3d
import numpy as np
import pytest

from mocapfill import MotionFileError, read_motion, write_motion
from mocapfill.methods import get_method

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
    from mocapfill.corruption import apply_mask, random_gaps

    rng = np.random.default_rng(seed)
    eligible = ~motion.missing & motion.fillable[None, :]
    mask = random_gaps(motion.n_frames, motion.n_points, rate, rng, eligible=eligible)
    return motion.with_positions(apply_mask(motion.positions, mask)), mask


def point_word_bytes(layout, mask):
    """Byte mask over a file: True on the four words of each sample in ``mask``."""
    size = layout.end
    out = np.zeros(size, dtype=bool)
    f_idx, p_idx = np.nonzero(mask)
    base = layout.data_offset + f_idx * layout.frame_bytes + p_idx * 4 * layout.word
    for k in range(4 * layout.word):
        out[base + k] = True
    return out


def assert_bytes_differ_only_at(src_bytes, out_bytes, layout, mask):
    assert len(src_bytes) == len(out_bytes)
    a = np.frombuffer(src_bytes, dtype=np.uint8)
    b = np.frombuffer(out_bytes, dtype=np.uint8)
    allowed = np.zeros(len(a), dtype=bool)
    allowed[:layout.end] = point_word_bytes(layout, mask)
    assert (a[~allowed] == b[~allowed]).all(), "bytes changed outside the filled samples"


def test_round_trip_cmu41_is_byte_exact(data, tmp_path):
    src = data / "c3d/cmu41/85_02.c3d"
    m = read_motion(src)
    assert m.labels[0] == "Male:LFWT" and m.names[0] == "LFWT" and m.units == "mm" and m.rate == 120
    out = tmp_path / "copy.c3d"
    assert write_motion(m, out) == []
    assert out.read_bytes() == src.read_bytes()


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
    # Only the words of missing samples may differ (filled, or marked missing if left).
    assert_bytes_differ_only_at(src.read_bytes(), out.read_bytes(), truth.source.layout, mask | truth.missing)
    # An independent reader (ezc3d) sees the same parameters, analog channels and events.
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


def test_unchanged_motion_writes_back_the_same_bytes(data, tmp_path):
    """Unfilled missing samples keep their raw form: the whole file comes back as it was."""
    for rel in ("c3d/real-gaps/PiG_Motion3_FF.c3d", "c3d/samples/btk_others/Gait.c3d",
                "c3d/samples/c3d.org/sample01/Eb015si.c3d"):
        src = data / rel
        out = tmp_path / (src.stem + ".c3d")
        write_motion(read_motion(src), out)
        assert out.read_bytes() == src.read_bytes(), rel


@pytest.mark.parametrize("rel", [
    "c3d/samples/c3d.org/sample26/Capture0004.c3d",  # Intel, float
    "c3d/samples/btk_others/Analysis.c3d",  # DEC, float
    "c3d/samples/c3d.org/sample03/gait-pig.c3d",  # DEC, integer
])
def test_gaps_stored_as_zeros_are_written_back_marked_missing(data, tmp_path, rel):
    """Gaps a writer stored as zeros with residual >= 0 read as points at the origin in ezc3d: written back with residual -1."""
    src = data / rel
    take = read_motion(src)
    before = ezc3d.c3d(str(src))["data"]["meta_points"]["residuals"][0].T
    zeros = take.missing & (before >= 0)
    assert zeros.any()
    out = tmp_path / "o.c3d"
    assert write_motion(take, out) == []
    assert_bytes_differ_only_at(src.read_bytes(), out.read_bytes(), take.source.layout, zeros)
    assert_same_except_points(src, out)
    c = ezc3d.c3d(str(out))
    assert (c["data"]["meta_points"]["residuals"][0].T[take.missing] < 0).all()
    assert np.isnan(c["data"]["points"][:3].transpose(2, 1, 0)[take.missing]).all()
    back = read_motion(out)
    np.testing.assert_array_equal(back.positions, take.positions)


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


@pytest.mark.parametrize("rel", [
    "c3d/samples/btk_others/ADemo1_rewrite_c3d_pc_integer.c3d",  # Intel, integer
    "c3d/samples/c3d.org/sample01/Eb015si.c3d",  # MIPS, integer
    "c3d/samples/c3d.org/sample01/Eb015sr.c3d",  # MIPS, float
    "c3d/samples/c3d.org/sample01/Eb015vi.c3d",  # DEC, integer
    "c3d/samples/c3d.org/sample01/Eb015vr.c3d",  # DEC, float
])
def test_fill_writes_back_in_the_files_own_encoding(data, tmp_path, rel):
    src = data / rel
    truth = read_motion(src)
    corrupted, mask = cut_gaps(truth, rate=0.05)
    result = get_method("linear").fit_transform(corrupted)
    out = tmp_path / "o.c3d"
    assert write_motion(result.motion, out) == []
    layout = truth.source.layout
    assert_bytes_differ_only_at(src.read_bytes(), out.read_bytes(), layout, mask | truth.missing)
    back = read_motion(out)
    obs = ~corrupted.missing
    np.testing.assert_array_equal(back.positions[obs], truth.positions[obs])
    step = abs(layout.scale) / 2 if layout.integer else 1e-3
    np.testing.assert_allclose(back.positions[result.filled], result.motion.positions[result.filled],
                               rtol=1e-6, atol=step + 1e-9)
    assert back.missing[mask & ~result.filled].all()


def test_processors_and_storages_read_alike(data):
    """The c3d.org sample01 take is stored six ways (Intel, DEC, MIPS x integer, float)."""
    d = data / "c3d/samples/c3d.org/sample01"
    takes = {n: read_motion(d / f"Eb015{n}.c3d") for n in ("pi", "pr", "vi", "vr", "si", "sr")}
    ref = takes["pr"]
    assert {m.info["processor"] for m in takes.values()} == {"Intel", "DEC", "MIPS"}
    for name, m in takes.items():
        assert m.labels == ref.labels and m.rate == ref.rate and m.n_frames == ref.n_frames, name
        np.testing.assert_array_equal(m.missing, ref.missing, err_msg=name)
        tol = 0.05 if name.endswith("i") else 1e-4  # integer storage: half a scale step
        np.testing.assert_allclose(m.positions[~m.missing], ref.positions[~ref.missing], atol=tol, err_msg=name)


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
