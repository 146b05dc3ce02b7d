"""The offline gap network: its resampling and frame, its file, its fill's invariants, and
training that resumes exactly."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.corruption import apply_mask
from mocapfill.nn.bidir_fill import BidirFill
from mocapfill.io.errors import MotionFileError
from mocapfill.nn.bidir import RATE, load_bidir, reconstruct, resample, up_rotation
from mocapfill.nn.bidir_net import new_model, save_bidir


@pytest.fixture(scope="module")
def walk(data):
    return read_motion(data / "c3d/cmu41/02_01.c3d")


def tiny_model(labels, seed=0):
    torch.manual_seed(seed)
    return new_model(labels, top=[0, 1], bottom=[2, 3], width=8, depth=1)


def test_resampling_interpolates_between_frames_and_misses_where_a_neighbour_is_missing():
    t = np.arange(13, dtype=np.float64)
    pos = np.stack([t, 2 * t, -t], axis=1)[:, None, :].repeat(2, axis=1)  # (13, 2, 3), linear in time
    pos[5, 1] = np.nan
    out = resample(pos, 120.0, 50.0)  # steps of 2.4 frames
    s = np.arange(len(out)) * 2.4
    np.testing.assert_allclose(out[:, 0, 0], s)
    bad = (np.floor(s) == 5) | (np.floor(s) + 1 == 5) & (s % 1 > 1e-9)
    assert np.isnan(out[bad, 1]).all() and np.isfinite(out[~bad, 1]).all()
    assert len(resample(pos, 120.0, 120.0)) == 13


def test_the_up_rotation_takes_the_bodys_up_axis_to_z(walk):
    labels = [n.upper() for n in walk.names]
    top, bottom = [labels.index("LFHD"), labels.index("RFHD")], [labels.index("LHEE"), labels.index("RHEE")]
    tilt = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)  # Z-up to Y-up, as the MOTEK TRC is
    lying = walk.positions @ tilt.T
    turn = up_rotation(lying, top, bottom)
    np.testing.assert_allclose(turn @ turn.T, np.eye(3), atol=1e-12)
    up = np.nanmean(lying[:, top].mean(axis=1) - lying[:, bottom].mean(axis=1), axis=0) @ turn.T
    np.testing.assert_allclose(up / np.linalg.norm(up), [0, 0, 1], atol=1e-9)


def test_a_model_file_round_trips_and_a_damaged_one_is_refused(tmp_path, walk):
    model = _eval(tiny_model(walk.names))
    path = tmp_path / "net.pt"
    save_bidir(model, path)
    again = load_bidir(path)
    x = walk.positions[:200] * walk.scale_to_mm()
    np.testing.assert_array_equal(reconstruct(again, x, walk.rate), reconstruct(model, x, walk.rate))
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(MotionFileError, match="net.pt"):
        load_bidir(path)
    with pytest.raises(MotionFileError, match="no such gap network file"):
        load_bidir(tmp_path / "none.pt")


def test_a_model_file_keeps_the_rate_and_window_the_network_reads(tmp_path, walk):
    """A network trained at another rate and window is run at those after a save and load: a
    40 Hz take and every third frame of a 120 Hz take (its 40 Hz frames) give the same estimate,
    windows of 32 frames make a 12 s take many windows. A version 1 file, which stored none,
    reads as the defaults it was written with."""
    torch.manual_seed(0)
    model = _eval(new_model(walk.names, top=[0, 1], bottom=[2, 3], width=8, depth=1, rate=40.0, window=32,
                            scale_mm=500.0))
    save_bidir(model, tmp_path / "net.pt")
    again = load_bidir(tmp_path / "net.pt")
    assert (again.rate, again.window, again.scale_mm, again.hop) == (40.0, 32, 500.0, 16)
    x = apply_mask(walk.positions, case_mask(walk, "l30", 0)) * walk.scale_to_mm()
    np.testing.assert_allclose(reconstruct(again, x, walk.rate)[::3], reconstruct(again, x[::3], 40.0), atol=1e-6)
    payload = torch.load(tmp_path / "net.pt", weights_only=True)
    for key in ("rate", "window", "scale_mm"):
        del payload[key]
    torch.save(dict(payload, version=1), tmp_path / "old.pt")
    old = load_bidir(tmp_path / "old.pt")
    assert (old.rate, old.window, old.scale_mm) == (RATE, 256, 1000.0)
    for bad in (32.5, True, "32", 1):  # a window is a whole number of frames, at least 2
        torch.save(dict(payload, version=2, rate=40.0, window=bad, scale_mm=500.0), tmp_path / "bad.pt")
        with pytest.raises(MotionFileError, match="damaged"):
            load_bidir(tmp_path / "bad.pt")


def _eval(model):
    model.net.eval()
    return model


def test_the_fill_keeps_observed_samples_fills_every_gap_and_is_deterministic(walk):
    model = _eval(tiny_model(walk.names))
    mask = case_mask(walk, "r20", 0) | case_mask(walk, "l3", 0)
    gappy = walk.with_positions(apply_mask(walk.positions, mask))
    result = BidirFill(model=model, edges="fill").fit_transform(gappy)
    observed = ~gappy.missing
    np.testing.assert_array_equal(result.motion.positions[observed], gappy.positions[observed])
    assert result.filled.sum() == mask.sum() and np.isfinite(result.motion.positions[result.filled]).all()
    again = BidirFill(model=model, edges="fill").fit_transform(gappy)
    np.testing.assert_array_equal(again.motion.positions, result.motion.positions)


def test_long_gaps_only_leaves_the_short_gaps_as_they_were(walk):
    """As the default fill's member: the long gaps filled as the plain fill fills them, the short
    ones (fills.kinds) left missing."""
    from mocapfill.fills.kinds import GAP_KINDS
    from mocapfill.gaps import gap_arrays

    model = _eval(tiny_model(walk.names))
    mask = case_mask(walk, "r20", 0) | case_mask(walk, "l3", 0)
    gappy = walk.with_positions(apply_mask(walk.positions, mask))
    every = BidirFill(model=model, edges="fill").fit_transform(gappy)
    long_only = BidirFill(model=model, edges="fill", long_gaps_only=True).fit_transform(gappy)
    points, starts, stops = gap_arrays(mask)
    is_long = stops - starts >= GAP_KINDS.long_frames(walk.rate)
    assert is_long.any() and (~is_long).any()
    for p, a, b, long in zip(points, starts, stops, is_long):
        if long:
            np.testing.assert_array_equal(long_only.motion.positions[a:b, p], every.motion.positions[a:b, p])
        else:
            assert not long_only.filled[a:b, p].any() and np.isnan(long_only.motion.positions[a:b, p]).all()


def test_the_network_follows_the_takes_rate(walk):
    """The network runs at its own rate: a 120 Hz take and every fourth frame of it (30 Hz) give
    the same estimate at the frames they share."""
    model = _eval(tiny_model(walk.names))
    x = apply_mask(walk.positions, case_mask(walk, "l30", 0)) * walk.scale_to_mm()
    fast = reconstruct(model, x, walk.rate)
    slow = reconstruct(model, x[::4], RATE)
    np.testing.assert_allclose(fast[::4], slow, atol=1e-6)


def test_the_estimate_at_the_takes_frames_is_the_same_in_batches_of_any_size(walk, monkeypatch):
    """The network's estimate is taken back to the take's frames ``BATCH_BYTES`` of frames at a
    time, for memory alone: a frame at a time gives the same numbers."""
    import mocapfill.nn.bidir as bidir

    model = _eval(tiny_model(walk.names))
    x = apply_mask(walk.positions, case_mask(walk, "l30", 0)) * walk.scale_to_mm()
    whole = reconstruct(model, x, walk.rate)
    monkeypatch.setattr(bidir, "BATCH_BYTES", 1)
    np.testing.assert_array_equal(reconstruct(model, x, walk.rate), whole)


def test_the_fill_refuses_a_take_without_the_networks_markers(walk):
    from mocapfill.errors import MarkerSetMismatch

    model = tiny_model(walk.names)
    with pytest.raises(MarkerSetMismatch):
        BidirFill(model=model).fit_transform(walk.select(list(range(20))))


def test_training_resumes_exactly_where_it_stopped(data, tmp_path):
    from mocapfill.nn.bidir_training import train

    class Interrupted(Exception):
        pass

    def stop_after_first_epoch(line):
        if line.startswith("epoch 1/"):
            raise Interrupted  # as if the process were killed once the epoch's checkpoint is written

    kw = dict(epochs=2, batches_per_epoch=2, width=8, depth=1)
    whole = train(data, tmp_path / "a.pt", log=lambda s: None, **kw)
    with pytest.raises(Interrupted):
        train(data, tmp_path / "b.pt", log=stop_after_first_epoch, **kw)
    lines = []
    resumed = train(data, tmp_path / "b.pt", log=lines.append, **kw)
    assert lines[0].startswith("resumed at epoch 1")
    for (k, v), w in zip(whole.net.state_dict().items(), resumed.net.state_dict().values()):
        torch.testing.assert_close(v, w, rtol=0, atol=0, msg=k)
    assert [h["val_rmse_cm"] for h in whole.card["history"]] == [h["val_rmse_cm"] for h in resumed.card["history"]]


def test_fine_tuning_on_the_take_learns_it_and_leaves_the_model_as_it_was(walk):
    from mocapfill.nn.bidir_training import fine_tune

    model = _eval(tiny_model(walk.names))
    before = {k: v.clone() for k, v in model.net.state_dict().items()}
    mask = case_mask(walk, "l3", 0)
    gappy = apply_mask(walk.positions, mask) * walk.scale_to_mm()
    truth = walk.positions * walk.scale_to_mm()

    def error(m):
        return np.sqrt(np.mean((reconstruct(m, gappy, walk.rate)[mask] - truth[mask]) ** 2))

    tuned = fine_tune(model, gappy, walk.rate, steps=20, lr=1e-2)  # a tiny model learns fast enough at this rate
    again = fine_tune(model, gappy, walk.rate, steps=20, lr=1e-2)
    assert error(tuned) < 0.7 * error(model)  # it never saw the gap's samples, only the take's others
    np.testing.assert_array_equal(reconstruct(tuned, gappy, walk.rate), reconstruct(again, gappy, walk.rate))
    for k, v in model.net.state_dict().items():
        assert torch.equal(v, before[k]), k


def test_degenerate_takes_do_not_break_the_shipped_gap_network(walk):
    pos = walk.positions.copy()
    pos[:, 3] = np.nan  # never observed
    pos[40:60, 5] = np.nan
    cases = {"zero frames": walk.frames(0, 0), "one frame": walk.frames(0, 1), "two frames": walk.frames(0, 2),
             "all missing": walk.with_positions(np.full_like(walk.positions, np.nan)),
             "one marker never observed": walk.with_positions(pos)}
    for name, take in cases.items():
        for edges in ("leave", "fill"):
            result = BidirFill(edges=edges).fit_transform(take)
            assert result.motion.positions.shape == take.positions.shape, name
            assert np.isfinite(result.motion.positions[result.filled]).all(), name
            still = result.motion.missing & take.fillable[None, :]
            explained = np.zeros_like(still)
            for lg in result.left:
                explained[lg.gap.start:lg.gap.stop, lg.gap.point] = True
            assert not (still & ~explained).any(), f"{name}: NaN left without a reason"
    assert BidirFill().fit_transform(cases["one marker never observed"]).filled[40:60, 5].all()


def test_the_numpy_gap_network_gives_what_torch_gives_on_the_shipped_network(walk):
    """The shipped gap network as the fill runs it (read without torch, in numpy: a bidirectional
    GRU, nn.arrays) against torch's nn.GRU with the same weights, on the windows of a real take
    with a long gap, the backward direction from each window's end. To float32 round-off."""
    from mocapfill.nn.bidir import encode_window, window_starts
    from mocapfill.nn.bidir_net import BidirNet
    from mocapfill.shipped import BIDIR, shipped

    model = load_bidir(shipped(BIDIR))
    assert type(model.net).__name__ == "BidirNetArrays"
    net = BidirNet(len(model.labels), model.width, model.depth).eval()
    net.load_state_dict({k: torch.from_numpy(v) for k, v in model.net.state_dict().items()})
    pos = apply_mask(walk.positions, case_mask(walk, "l30", 0)) * walk.scale_to_mm()
    low = resample(pos, walk.rate, model.rate) @ up_rotation(resample(pos, walk.rate, model.rate),
                                                               model.top, model.bottom).T
    window = 60  # 02_01 is 86 frames at the network's rate: windows of 60, 30 apart
    batch = [encode_window(model, low[s:s + window]) for s in window_starts(len(low), window, window // 2)]
    coords, seen, velocity = (np.stack([b[i] for b in batch]) for i in range(3))
    with torch.no_grad():
        reference = net(*(torch.from_numpy(a) for a in (coords, seen, velocity))).numpy()
    got = model.net(coords, seen, velocity)
    assert np.abs(got - reference).max() * model.scale_mm < 1e-3  # mm
