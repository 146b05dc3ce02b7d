"""Hostile content in valid files: every method and the command line take it without harm."""

from __future__ import annotations

import numpy as np
import pytest

from mocapfill import read_motion, write_motion
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.methods import METHODS, get_method
from mocapfill.io.c3d_format import _point_words
from mocapfill.motion import Motion


@pytest.fixture(scope="module")
def walk(data):
    return read_motion(data / "c3d/cmu41/02_01.c3d")


def with_gaps(m, seed=0, rate=0.1):
    mask = random_gaps(m.n_frames, m.n_points, rate, np.random.default_rng(seed), eligible=~m.missing)
    return m.with_positions(apply_mask(m.positions, mask)), mask


def fill_cli(capsys, src, out, *extra):
    code = main(["fill", str(src), "-o", str(out), *extra])
    o, e = capsys.readouterr()
    return code, o, e


def make(method):
    if method == "auto":
        from mocapfill.ensemble.auto import AutoFill

        return AutoFill()
    return get_method(method)


@pytest.mark.parametrize("method", list(METHODS) + ["auto"])
def test_degenerate_takes_do_not_break_any_method(walk, method):
    pos = walk.positions.copy()
    pos[:, 3] = np.nan  # never observed
    pos[40:60, 5] = np.nan
    cases = {
        "zero frames": walk.frames(0, 0),
        "one frame": walk.frames(0, 1),
        "all missing": walk.with_positions(np.full_like(walk.positions, np.nan)),
        "one marker never observed": walk.with_positions(pos),
        "only one marker": walk.select([0]).with_positions(apply_mask(walk.select([0]).positions,
                                                                       np.arange(walk.n_frames)[:, None] % 7 == 3)),
    }
    for name, m in cases.items():
        r = make(method).fit_transform(m)
        assert r.motion.positions.shape == m.positions.shape, name
        still = r.motion.missing & m.fillable[None, :]
        explained = np.zeros_like(still)
        for lg in r.left:
            explained[lg.gap.start:lg.gap.stop, lg.gap.point] = True
        assert not (still & ~explained).any(), f"{name}: NaN left without a reason"
    never = [lg for lg in make(method).fit_transform(cases["one marker never observed"]).left if lg.gap.point == 3]
    assert never and "never observed" in never[0].reason


def test_all_markers_missing_through_the_command_line(walk, tmp_path, capsys):
    src = tmp_path / "empty.c3d"
    write_motion(walk.with_positions(np.full_like(walk.positions, np.nan)), src)
    code, out, err = fill_cli(capsys, src, tmp_path / "o.c3d")
    assert code == 0 and "filled 0 samples" in out and "never observed" in out and err == ""
    assert read_motion(tmp_path / "o.c3d").missing.all()


def test_one_frame_and_zero_frames(walk, tmp_path, capsys):
    one = tmp_path / "one.c3d"
    write_motion(walk.frames(0, 1), one)
    code, out, _ = fill_cli(capsys, one, tmp_path / "o1.c3d")
    assert code == 0 and read_motion(tmp_path / "o1.c3d").n_frames == 1
    empty = tmp_path / "empty.csv"
    empty.write_text("A_X,A_Y,A_Z,B_X,B_Y,B_Z\n")
    assert main(["info", str(empty)]) == 0 and "frames 0" in capsys.readouterr().out
    code, out, err = fill_cli(capsys, empty, tmp_path / "o.c3d")
    assert code == 2 and "at least one frame" in err and not (tmp_path / "o.c3d").exists()
    code, out, err = fill_cli(capsys, empty, tmp_path / "o.csv")
    assert code == 0 and read_motion(tmp_path / "o.csv").n_frames == 0


def test_nan_and_infinity_in_a_c3d_are_missing_and_filled(walk, tmp_path, capsys):
    src = tmp_path / "inf.c3d"
    write_motion(walk, src)
    m = read_motion(src)
    buf = bytearray(src.read_bytes())
    words = _point_words(buf, m.source.layout)  # float storage
    words[20, 4, 0] = np.inf
    words[21, 4, 1] = -np.inf
    words[22, 4, 2] = np.nan
    words[23, 4, 3] = np.nan  # the residual word itself
    src.write_bytes(bytes(buf))
    back = read_motion(src)
    assert back.missing[20:24, 4].all() and back.missing.sum() == 4
    code, out, _ = fill_cli(capsys, src, tmp_path / "o.c3d")
    assert code == 0
    filled = read_motion(tmp_path / "o.c3d")
    assert not filled.missing.any()
    assert np.abs(filled.positions[20:24, 4] - walk.positions[20:24, 4]).max() < 20  # mm


#: mm a fill may move by with the take's units: the normalised PCA (fills.pca, and fills.tits through
#: it) is ill-conditioned on this short take, its axes moved by the float noise of a unit's
#: conversion (8 mm before it read positions to a millionth of a millimetre, 0.011 mm after):
#: an open problem of the PCA, held here to well under a marker's noise
UNIT_NOISE_MM = {"pca": 0.05, "tits": 0.05}


@pytest.mark.parametrize("method", list(METHODS))
def test_units_m_cm_mm_give_the_same_fill(walk, method):
    gappy, _ = with_gaps(walk, seed=3)
    ref = get_method(method).fit_transform(gappy)
    for unit, factor in (("cm", 0.1), ("m", 0.001)):
        other = get_method(method).fit_transform(gappy.in_units(unit))
        assert other.motion.units == unit
        np.testing.assert_array_equal(other.filled, ref.filled)
        np.testing.assert_allclose(other.motion.positions[ref.filled] / factor, ref.motion.positions[ref.filled],
                                   rtol=1e-6, atol=UNIT_NOISE_MM.get(method, 1e-6))


def test_units_written_and_read_in_metres(walk, tmp_path):
    metres = walk.in_units("m")
    # a new file takes the motion's unit
    write_motion(Motion(metres.positions, metres.labels, rate=metres.rate, units="m"), tmp_path / "m.c3d")
    back = read_motion(tmp_path / "m.c3d")
    assert back.units == "m"
    np.testing.assert_allclose(back.in_units("mm").positions, walk.positions, atol=1e-3)
    # writing back over a mm source keeps the source's unit and its bytes
    write_motion(metres, tmp_path / "back.c3d")
    assert (tmp_path / "back.c3d").read_bytes() == (walk.source.path and open(walk.source.path, "rb").read())


def test_duplicated_labels(walk, tmp_path, capsys):
    labels = list(walk.labels)
    labels[7] = labels[6]
    m = Motion(walk.positions, tuple(labels), rate=walk.rate, units="mm")
    gappy, _ = with_gaps(m)
    src = tmp_path / "dup.c3d"
    write_motion(gappy, src)
    assert read_motion(src).labels == tuple(labels)
    code, out, _ = fill_cli(capsys, src, tmp_path / "o.c3d", "--method", "pca", "--edges", "fill")
    assert code == 0 and not read_motion(tmp_path / "o.c3d").missing.any()
    from mocapfill.nn.markers import match_markers

    with pytest.raises(ValueError, match="appears twice"):
        match_markers(m, [lab.split(":")[-1] for lab in walk.labels])


def test_more_than_255_points(walk, tmp_path, capsys):
    n = 8
    big = Motion(np.concatenate([walk.positions + 200.0 * k for k in range(n)], axis=1),
                 tuple(f"S{k}:{name}" for k in range(n) for name in walk.names), rate=walk.rate, units="mm")
    assert big.n_points > 255
    gappy, mask = with_gaps(big)
    src = tmp_path / "big.c3d"
    write_motion(gappy, src)
    back = read_motion(src)
    assert back.labels == big.labels and back.n_points == big.n_points
    code, out, _ = fill_cli(capsys, src, tmp_path / "o.c3d", "--method", "spline")
    assert code == 0
    filled = read_motion(tmp_path / "o.c3d")
    inner = mask & ~filled.missing
    assert inner.sum() > 0.9 * mask.sum()
    assert np.sqrt(np.mean((filled.positions[inner] - big.positions[inner]) ** 2)) < 10


def test_model_rate_and_labels_mismatch_are_clear(data, walk, tmp_path, capsys):
    from mocapfill.nn.config import NetworkConfig
    from mocapfill.nn.models import save_model
    from mocapfill.nn.training import Trainer

    cfg = NetworkConfig(model="lstm", width=16, depth=1, epochs=1, max_batches_per_epoch=2, batch_size=8, stride=16)
    model = Trainer(cfg, [walk], [walk], device="cpu", log=lambda s: None, progress=False).fit()
    path = tmp_path / "tiny.pt"
    save_model(model, path)
    # another frame rate
    slow = tmp_path / "slow.c3d"
    write_motion(Motion(walk.positions[::2], walk.labels, rate=60.0, units="mm"), slow)
    code, _, err = fill_cli(capsys, slow, tmp_path / "o.c3d", "--method", "lstm", "--model", str(path))
    assert code == 2 and "60 Hz" in err and "120 Hz" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o.c3d").exists()
    # other markers
    renamed = tmp_path / "renamed.c3d"
    labels = ("XTRA",) + walk.names[1:]
    write_motion(Motion(walk.positions, labels, rate=walk.rate, units="mm"), renamed)
    code, _, err = fill_cli(capsys, renamed, tmp_path / "o.c3d", "--method", "lstm", "--model", str(path))
    assert code == 2 and "markers do not match" in err and "XTRA" in err and walk.names[0] in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "o.c3d").exists()
