"""The paper's networks, trained small on real takes."""

import numpy as np
import pytest
import torch

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.corruption import apply_mask, long_gap
from mocapfill.nn import network_fill
from mocapfill.nn.network_fill import NetworkFill
from mocapfill.gaps import runs
from mocapfill.nn.config import NetworkConfig
from mocapfill.nn.inference import (
    OnlineFiller,
    causal_centres,
    reconstruct,
    segment_plan,
)
from mocapfill.nn.masks import training_mask
from mocapfill.nn.modelfile import load_model
from mocapfill.nn.models import save_model
from mocapfill.nn.markers import match_markers
from mocapfill.nn.training import Trainer

SMALL = dict(width=32, depth=1, epochs=3, max_batches_per_epoch=6, batch_size=16, stride=16)


@pytest.fixture(scope="module")
def takes(data):
    train = [read_motion(data / "c3d/cmu41/85_12.c3d").frames(0, 1500)]
    val = [read_motion(data / "c3d/cmu41/02_01.c3d")]
    return train, val


@pytest.fixture(scope="module")
def lstm(takes):
    trainer = Trainer(NetworkConfig(model="lstm", **SMALL), *takes, device="cpu", log=lambda s: None, progress=False)
    return trainer.fit()


@pytest.fixture(scope="module")
def window(takes):
    cfg = NetworkConfig(model="window", sequence_length=10, **SMALL)
    return Trainer(cfg, *takes, device="cpu", log=lambda s: None, progress=False).fit()


def test_table1_defaults():
    lstm = NetworkConfig(model="lstm")
    win = NetworkConfig(model="window")
    assert (lstm.width, lstm.depth, lstm.dropout, lstm.learning_rate, lstm.sequence_length) == (1024, 2, 0.1, 2e-4, 64)
    assert (win.width, win.depth, win.dropout, win.learning_rate, win.sequence_length) == (512, 2, 0.1, 1e-4, 20)
    assert lstm.batch_size == 32 and lstm.noise == 0.3 and (lstm.gap_mean, lstm.gap_sd) == (10, 5)


@pytest.mark.parametrize("model", ["lstm", "window"])
def test_training_lowers_validation_error(takes, model):
    cfg = NetworkConfig(model=model, width=64, depth=1, epochs=6, max_batches_per_epoch=10, batch_size=16, stride=16,
                        learning_rate=1e-3)
    trainer = Trainer(cfg, *takes, device="cpu", log=lambda s: None, progress=False)
    before = trainer.validate()
    trainer.fit()
    assert trainer.best < 0.95 * before


def test_training_is_deterministic_and_resumes_exactly(takes, tmp_path):
    cfg = NetworkConfig(model="lstm", **{**SMALL, "epochs": 2})
    a = Trainer(cfg, *takes, device="cpu", log=lambda s: None, progress=False)
    a.fit()
    b = Trainer(cfg, *takes, device="cpu", log=lambda s: None, progress=False)
    b.run_epoch()
    b.save_checkpoint(tmp_path / "c.ckpt")
    c = Trainer(cfg, *takes, device="cpu", log=lambda s: None, progress=False)
    c.load_checkpoint(tmp_path / "c.ckpt")
    c.fit()
    for k, v in a.net.state_dict().items():
        assert torch.equal(v, c.net.state_dict()[k]), k
    assert [e.val_rmse_cm for e in a.history] == [e.val_rmse_cm for e in c.history]


def test_save_and_load_reproduce_outputs(lstm, takes, tmp_path):
    path = tmp_path / "m.pt"
    save_model(lstm, path)
    back = load_model(path)
    assert back.labels == lstm.labels and back.config == lstm.config and back.rate == 120
    assert back.summary["train_frames"] == 1500 and "best_val_rmse_cm" in back.summary
    take = takes[1][0]
    idx = match_markers(take, lstm.labels)
    pos = take.positions[:, idx]
    np.testing.assert_array_equal(reconstruct(lstm, pos), reconstruct(back, pos))


def test_online_api_agrees_with_the_offline_causal_pass(lstm, takes):
    take = takes[1][0]
    idx = match_markers(take, lstm.labels)
    mask = case_mask(take, "r20", 0)[:, idx]
    pos = apply_mask(take.positions[:, idx], mask)
    filler = OnlineFiller(lstm, join_tau_s=None)
    online = np.stack([filler.step(f) for f in pos])
    centres = causal_centres(lstm, pos)
    batch = reconstruct(lstm, pos - centres[:, None]) + centres[:, None]
    batch = np.where(np.isnan(pos), batch, pos)
    np.testing.assert_allclose(online, batch, atol=1e-3)  # mm; float32 batched vs stepwise
    np.testing.assert_array_equal(online[~mask], pos[~mask])


def test_online_join_carries_the_last_seen_offset_fading(lstm, takes):
    """Online, a gap starts where the marker was last seen relative to the network's
    reconstruction, and that offset fades with the join's time constant."""
    take = takes[1][0]
    pos = take.positions[:, match_markers(take, lstm.labels)].copy()
    pos[100:160, 7] = np.nan
    filler = OnlineFiller(lstm, join_tau_s=0.5)
    out, raw = [], []
    for f in pos:
        out.append(filler.step(f))
        raw.append(filler.reconstruction)
    out, raw = np.stack(out), np.stack(raw)
    offset = pos[99, 7] - raw[99, 7]
    fade = np.exp(-np.arange(1, 61) / (0.5 * lstm.rate))[:, None]
    np.testing.assert_allclose(out[100:160, 7], raw[100:160, 7] + fade * offset, atol=1e-9)
    np.testing.assert_array_equal(out[~np.isnan(pos).any(axis=2)], pos[~np.isnan(pos).any(axis=2)])


@pytest.mark.parametrize("which", ["lstm", "window"])
def test_online_uses_no_future_frame(which, lstm, window, takes):
    model = {"lstm": lstm, "window": window}[which]
    take = takes[1][0]
    pos = take.positions[:, match_markers(take, model.labels)].copy()
    pos[100:110, 5] = np.nan
    a = OnlineFiller(model)
    first = np.stack([a.step(f) for f in pos])
    changed = pos.copy()
    changed[110:] += 500.0
    b = OnlineFiller(model)
    second = np.stack([b.step(f) for f in changed])
    np.testing.assert_array_equal(first[:110], second[:110])


@pytest.mark.parametrize("which", ["lstm", "window"])
def test_fill_cli_method_and_online_equals_the_api(which, lstm, window, takes):
    model = {"lstm": lstm, "window": window}[which]
    take = takes[1][0]
    mask = case_mask(take, "r10", 2)
    pelvis = take.index_of(["LFWT", "RFWT", "LBWT", "RBWT"])
    mask |= long_gap(take.n_frames, take.n_points, pelvis, 150, 30)  # pelvis gone: frames still filled
    gappy = take.with_positions(apply_mask(take.positions, mask))
    offline = NetworkFill(model, edges="fill").fit_transform(gappy)
    assert offline.filled.sum() == mask.sum()
    online = NetworkFill(model, online=True, edges="fill").fit_transform(gappy)
    filler = OnlineFiller(model)
    idx = match_markers(gappy, model.labels)
    api = np.stack([filler.step(f) for f in gappy.positions[:, idx]])
    np.testing.assert_array_equal(online.motion.positions[:, idx], api)
    np.testing.assert_array_equal(offline.motion.positions[~mask], take.positions[~mask])


def test_marker_mismatch_is_a_clear_error(lstm, data):
    other = read_motion(data / "c3d/real-gaps/numediart_03_rolling.c3d")
    with pytest.raises(ValueError, match=r"missing \d+ of the model's markers: .*LFWT"):
        match_markers(other, lstm.labels)
    hdm = read_motion(data / "c3d/hdm05/HDM_dg_06-03_03_120.c3d")
    assert len(match_markers(hdm, lstm.labels)) == 41  # unlabelled copies are not extra markers


def test_training_masks_have_the_requested_rate_and_lengths():
    rng = np.random.default_rng(0)
    masks = [training_mask(64, 41, rng, 0.2, 10, 5) for _ in range(200)]
    rates = [m.mean() for m in masks]
    assert np.mean(rates) == pytest.approx(0.2, abs=0.002)
    lengths = [b - a for m in masks[:50] for p in range(41) for a, b in runs(m[:, p])]
    assert 7 < np.mean(lengths) < 14
    long = training_mask(64, 41, np.random.default_rng(1), 0.1, 10, 5, long_gap_probability=1.0, long_gap_markers=3)
    assert 1 <= long.all(axis=0).sum() <= 3 + 1


def test_fused_streaming_step_equals_the_batched_forward(lstm, takes):
    """The fused per-frame LSTM step gives what the batched numpy forward gives, frame after frame
    (which gives what nn.LSTM gives: the test below)."""
    truth = takes[1][0]
    idx = match_markers(truth, lstm.labels)
    pos = truth.positions[:, idx].copy()
    pos[50:120, 4] = np.nan
    fused, plain = OnlineFiller(lstm, fused=True), OnlineFiller(lstm, fused=False)
    a = np.stack([fused.step(f) for f in pos])
    b = np.stack([plain.step(f) for f in pos])
    np.testing.assert_allclose(a, b, atol=1e-3)  # mm


def test_batched_offline_pass_equals_one_pass(lstm, takes):
    """Segments run side by side with a warm-up give what one pass over the take gives."""
    truth = takes[0][0]
    idx = match_markers(truth, lstm.labels)
    pos = truth.positions[:, idx].copy()
    pos -= np.nanmean(pos, axis=1, keepdims=True)
    pos[200:260, 3] = np.nan
    one = reconstruct(lstm, pos, sequential=True)
    assert segment_plan(len(pos), 240, 4)[0] == 4  # the batched path is what runs below
    batched = reconstruct(lstm, pos, warmup=240, batch=4)
    first = len(pos) - 3 * segment_plan(len(pos), 240, 4)[1]  # frames the first segment gives
    np.testing.assert_allclose(batched[:first], one[:first], atol=1e-3)  # from the same zero state
    assert np.abs(one - batched).max() < 0.5  # mm, after the warm-up the states agree


def test_the_numpy_lstm_gives_what_torch_gives_on_the_shipped_network(takes):
    """The shipped LSTM as a fill runs it (read without torch, in numpy: nn.ptfile, nn.arrays)
    against torch's nn.LSTM with the same weights, on a real take with a gap: one pass over the
    take, and a batch of segments through two chunks with the state carried, as
    nn.inference runs it. To float32 round-off: reconstructions of about 1 m agree within a few
    of float32's steps there (1.2e-4 mm)."""
    from mocapfill.nn.models import build_net
    from mocapfill.nn.preprocessing import hip_centre
    from mocapfill.motion import Motion
    from mocapfill.shipped import LSTM, shipped

    model = load_model(shipped(LSTM))
    assert type(model.net).__name__ == "LSTMNetArrays"
    net = build_net(model.config, len(model.labels)).eval()
    net.load_state_dict({k: torch.from_numpy(v) for k, v in model.net.state_dict().items()})
    take = takes[1][0]
    pos = take.positions[:, match_markers(take, model.labels)].copy()
    pos[140:200, [3, 8, 20]] = np.nan
    centre = hip_centre(Motion(pos, model.labels, rate=take.rate, units="mm"))
    x = model.normaliser.encode(pos - centre[:, None])
    segments = np.stack([x[:160], x[90:250], x[180:340]])
    for batch in (x[None], segments):
        with torch.no_grad():
            first, state = net(torch.from_numpy(batch[:, :100]))
            rest, _ = net(torch.from_numpy(batch[:, 100:]), state)
            reference = torch.cat([first, rest], dim=1).numpy()
        got_first, got_state = model.net(batch[:, :100])
        got = np.concatenate([got_first, model.net(batch[:, 100:], got_state)[0]], axis=1)
        np.testing.assert_allclose(got_state[1], state[1].numpy(), atol=1e-5)
        mm = np.abs(model.normaliser.decode(got.reshape(-1, x.shape[1]))
                    - model.normaliser.decode(reference.reshape(-1, x.shape[1])))
        assert mm.max() < 1e-3, mm.max()


def test_only_the_wanted_frames_run_and_get_what_the_whole_pass_gives(lstm, takes):
    """``reconstruct(frames=...)``, what a fill asks for (its gaps and the frames beside them):
    the segments without a wanted frame are not run, and the wanted frames get the whole take's
    values; the fill is the same as from the whole take's reconstruction."""
    truth = takes[0][0]
    idx = match_markers(truth, lstm.labels)
    pos = truth.positions[:, idx].copy()
    pos -= np.nanmean(pos, axis=1, keepdims=True)
    whole = reconstruct(lstm, pos, warmup=240, batch=4)
    for lo, hi in [(0, 30), (700, 760), (1300, 1500), (20, 1480)]:
        wanted = np.zeros(len(pos), bool)
        wanted[lo:hi] = True
        part = reconstruct(lstm, pos, warmup=240, batch=4, frames=wanted)
        np.testing.assert_allclose(part[wanted], whole[wanted], atol=1e-4)  # mm
    assert np.isnan(reconstruct(lstm, pos, frames=np.zeros(len(pos), bool))).all()


def test_a_fill_of_only_the_gaps_segments_is_the_whole_passs_to_round_off(lstm, takes, monkeypatch):
    """``NetworkFill(whole_pass=False)``, how the default fill's probes run the LSTM: it asks the
    pass for its gaps' frames and the frame either side of each (where a gap is joined to its
    ends), and fills the same gaps, each within float32 round-off of the whole pass's fill, the
    observed samples as they were; the default asks for the whole pass."""
    asked = []
    run = network_fill.reconstruct
    monkeypatch.setattr(network_fill, "reconstruct", lambda *a, frames=None, **k: asked.append(frames) or
                        run(*a, frames=frames, **k))
    truth = takes[0][0]
    pos = truth.positions.copy()
    pos[100:160, [3, 9]] = np.nan  # gaps early in the take: later segments are not needed
    pos[400:430, 12] = np.nan
    gappy = truth.with_positions(pos)
    whole = NetworkFill(lstm).fit_transform(gappy)
    part = NetworkFill(lstm, whole_pass=False).fit_transform(gappy)
    assert asked[0] is None
    expected = np.zeros(len(pos), bool)
    expected[99:161] = expected[399:431] = True
    assert np.array_equal(asked[1], expected)
    assert np.array_equal(part.filled, whole.filled) and part.n_filled == 150
    np.testing.assert_allclose(part.motion.positions, whole.motion.positions, atol=1e-4)  # mm
    seen = ~np.isnan(pos).any(axis=2)
    assert np.array_equal(part.motion.positions[seen], pos[seen])
