"""The contract every fill method keeps, checked on every method alike (in the spirit of
scikit-learn's estimator checks), on small synthetic takes: no recording needed.

Observed samples come back bit for bit and only gaps change; a gap is filled whole or left
whole with a reason; the input is never modified; the same call gives the same output;
``edges`` and ``max_gap`` mean the same for every method; and a method is exact where its
model of motion holds exactly (the rigid fill on a rigid body, the linear fill on uniform
motion, the spline on a cubic path).
"""

from __future__ import annotations

import numpy as np
import pytest

from mocapfill.methods import METHODS, get_method
from mocapfill.fills.results import REASON_EDGE, REASON_TOO_LONG
from mocapfill.motion import Motion

RATE = 100.0
N = 400
NAMES = ("LFWT", "RFWT", "LBWT", "RBWT", "A", "B", "C", "D")


def rotation(angle: np.ndarray, axis: int) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    r = np.zeros(angle.shape + (3, 3))
    i, j = [k for k in range(3) if k != axis]
    r[..., axis, axis] = 1
    r[..., i, i], r[..., i, j], r[..., j, i], r[..., j, j] = c, -s, s, c
    return r


def rigid_take() -> Motion:
    """Eight markers on one rigid body turning and travelling, plus an unlabelled trajectory."""
    t = np.arange(N) / RATE
    rng = np.random.default_rng(0)
    body = rng.uniform(-150, 150, (len(NAMES), 3))
    rot = rotation(0.8 * np.sin(1.3 * t), 2) @ rotation(0.3 * np.sin(0.7 * t + 1), 0)
    centre = np.stack([400 * np.sin(0.5 * t), 300 * t, 900 + 50 * np.cos(2 * t)], axis=1)
    pos = np.einsum("fij,pj->fpi", rot, body) + centre[:, None]
    stray = centre[:, None] + np.array([0, 0, 400.0])
    pos = np.concatenate([pos, stray], axis=1)
    return Motion(pos, NAMES + ("*9",), rate=RATE)


def with_gaps(take: Motion) -> tuple[Motion, np.ndarray]:
    pos = take.positions.copy()
    gaps = np.zeros(pos.shape[:2], bool)
    for p, a, b in ((4, 100, 112), (5, 200, 260), (6, 0, 15), (7, N - 9, N), (1, 300, 304), (8, 50, 60)):
        gaps[a:b, p] = True
    pos[gaps] = np.nan
    return take.with_positions(pos), gaps


@pytest.fixture(scope="module")
def network_model():
    from mocapfill.nn.config import NetworkConfig
    from mocapfill.nn.training import Trainer

    take = rigid_take()
    cfg = NetworkConfig(model="lstm", width=8, depth=1, epochs=1, max_batches_per_epoch=1, batch_size=4, stride=32)
    return Trainer(cfg, [take], [take], device="cpu", log=lambda s: None, progress=False).fit()


NAMES_OF_METHODS = ["auto", *METHODS, "lstm"]


@pytest.fixture(params=NAMES_OF_METHODS)
def make(request, network_model):
    name = request.param

    def build(**params):
        if name == "lstm":
            from mocapfill.nn.network_fill import NetworkFill

            return NetworkFill(network_model, **params)
        if name == "auto":
            params.setdefault("network", None)
        return get_method(name, **params)

    build.method_name = name
    return build


def explained(result) -> np.ndarray:
    mask = np.zeros(result.filled.shape, bool)
    for lg in result.left:
        mask[lg.gap.start:lg.gap.stop, lg.gap.point] = True
    return mask


def test_observed_samples_come_back_bit_for_bit_and_only_gaps_change(make):
    gappy, gaps = with_gaps(rigid_take())
    before = gappy.positions.copy()
    result = make().fit_transform(gappy)
    np.testing.assert_array_equal(gappy.positions, before)  # the input is not modified
    observed = ~gaps
    assert np.array_equal(result.motion.positions[observed], before[observed])
    assert not (result.filled & observed).any()
    assert not result.filled[:, 8].any()  # the unlabelled trajectory is never filled
    assert result.motion.positions is not gappy.positions


def test_a_gap_is_filled_whole_or_left_whole_with_a_reason(make):
    gappy, gaps = with_gaps(rigid_take())
    result = make(edges="fill").fit_transform(gappy)
    still = result.motion.missing & gappy.fillable[None, :]
    assert not (still & ~explained(result)).any()
    for lg in result.left:
        assert not result.filled[lg.gap.start:lg.gap.stop, lg.gap.point].any() and lg.reason
    assert np.isfinite(result.motion.positions[result.filled]).all()


def test_the_same_call_gives_the_same_output(make):
    gappy, _ = with_gaps(rigid_take())
    first = make().fit_transform(gappy)
    again = make().fit_transform(gappy)
    np.testing.assert_array_equal(first.motion.positions, again.motion.positions)
    assert first.left == again.left


def test_the_default_fill_gives_the_same_output_with_any_number_of_jobs():
    from mocapfill.ensemble.auto import AutoFill

    gappy, _ = with_gaps(rigid_take())
    one = AutoFill(network=None, jobs=1).fit_transform(gappy)
    two = AutoFill(network=None, jobs=2).fit_transform(gappy)
    np.testing.assert_array_equal(one.motion.positions, two.motion.positions)
    assert one.left == two.left


def test_edges_mean_the_same_for_every_method(make):
    gappy, gaps = with_gaps(rigid_take())
    left = make().fit_transform(gappy)
    edge_gaps = {(6, 0), (7, N - 9)}
    assert {(lg.gap.point, lg.gap.start) for lg in left.left if lg.reason == REASON_EDGE} == edge_gaps
    held = make(edges="hold").fit_transform(gappy)
    np.testing.assert_array_equal(held.motion.positions[:15, 6], np.repeat(gappy.positions[15:16, 6], 15, axis=0))
    np.testing.assert_array_equal(held.motion.positions[N - 9:, 7], np.repeat(gappy.positions[N - 10:N - 9, 7], 9, 0))
    inside = gaps.copy()
    inside[:, 6:8] = False
    np.testing.assert_array_equal(held.motion.positions[inside], left.motion.positions[inside])


def test_max_gap_means_the_same_for_every_method(make):
    gappy, _ = with_gaps(rigid_take())
    result = make(max_gap=0.2).fit_transform(gappy)  # 20 frames: the 60-frame gap is too long
    too_long = [lg for lg in result.left if lg.reason == REASON_TOO_LONG]
    assert [(lg.gap.point, lg.gap.start) for lg in too_long] == [(5, 200)]
    assert result.motion.missing[200:260, 5].all()


def test_units_do_not_change_what_is_filled(make):
    gappy, _ = with_gaps(rigid_take())
    mm = make().fit_transform(gappy)
    metres = make().fit_transform(gappy.in_units("m"))
    np.testing.assert_array_equal(mm.filled, metres.filled)
    np.testing.assert_allclose(metres.motion.positions[mm.filled] * 1000, mm.motion.positions[mm.filled],
                               rtol=1e-6, atol=1e-4)


@pytest.mark.parametrize("name", ["rigid", "causal"])
def test_the_rigid_and_causal_fills_are_exact_on_a_rigid_body(name):
    truth = rigid_take()
    gappy, gaps = with_gaps(truth)
    result = get_method(name).fit_transform(gappy)
    inner = gaps & result.filled
    assert result.filled[100:112, 4].all() and result.filled[200:260, 5].all()
    np.testing.assert_allclose(result.motion.positions[inner], truth.positions[inner], atol=1e-6)


def _online(name: str):
    from mocapfill.ensemble.online import OnlineBlendFill

    return OnlineBlendFill(edges="fill") if name == "online" else get_method(name, edges="fill")


@pytest.mark.parametrize("name", ["causal", "online"])
def test_the_online_fills_read_no_frame_after_the_one_they_fill(name):
    """What --online promises: changing every frame after t (moving markers, cutting or
    restoring samples) leaves the fill of frames up to t as it was (gaps at the take's end
    filled, and no max_gap: those rules, gap by gap, would read how a gap ends)."""
    truth = rigid_take()
    gappy, _ = with_gaps(truth)
    rng = np.random.default_rng(5)
    for t in (105, 230):
        other = gappy.positions.copy()
        later = other[t + 1:]
        later += rng.normal(0, 30, later.shape)
        later[rng.random(later.shape[:2]) < 0.3] = np.nan
        a = _online(name).fit_transform(gappy).motion.positions[:t + 1]
        b = _online(name).fit_transform(gappy.with_positions(other)).motion.positions[:t + 1]
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name,path", [("linear", lambda t: 3 * t + 5), ("spline", lambda t: 0.01 * t**3 - t**2 + 2 * t)])
def test_interpolation_is_exact_on_the_path_it_assumes(name, path):
    t = np.arange(120.0)
    pos = np.stack([path(t), 2 * path(t), -path(t)], axis=1)[:, None, :]
    truth = Motion(pos, ("M",), rate=RATE)
    gappy = truth.with_positions(np.where((t >= 40) & (t < 47), np.nan, 1.0)[:, None, None] * pos)
    result = get_method(name).fit_transform(gappy)
    assert result.filled[40:47, 0].all()
    np.testing.assert_allclose(result.motion.positions[40:47], truth.positions[40:47], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("units, edges, asked", [("mm", "fill", False), ("mm", "hold", True), ("cm", "leave", False)])
def test_the_estimate_at_samples_is_the_filled_take_there(make, units, edges, asked):
    """``estimate_at``, which the default fill's members answer with: the filled take's samples
    in mm, gaps filled or left, observed samples and the held edges, as ``transform`` gives them."""
    gappy, gaps = with_gaps(rigid_take())
    gappy = gappy.in_units(units)
    only = None
    if asked:
        only = np.zeros_like(gaps)
        only[100, 4] = only[250, 5] = True
    frames, points = np.nonzero(gaps | (np.arange(N)[:, None] % 37 == 0))
    method = make(edges=edges).fit([gappy])
    est, measures = method.estimate_at(gappy, only, points, frames)
    result = method.transform(gappy, only)
    whole = result.motion.positions[frames, points] * gappy.scale_to_mm()
    if units == "mm":
        np.testing.assert_array_equal(est, whole)
    else:  # the estimate in mm straight from the fill, the take in cm and back: round-off apart
        np.testing.assert_array_equal(np.isnan(est), np.isnan(whole))
        np.testing.assert_allclose(est, whole, rtol=1e-12, atol=1e-9)
    assert measures == result.measures


def test_only_fills_the_gaps_asked_for_as_a_full_fill_does(make):
    """``only``: the gaps that overlap it, filled as a fill of every gap fills them (a gap's fill
    rests on no other gap's), the rest left as not asked for."""
    gappy, mask = with_gaps(rigid_take())
    asked = np.zeros_like(mask)
    p = int(np.argmax(mask.sum(axis=0)))  # the longest gap: every method fills it (similar: long gaps only)
    a = int(np.flatnonzero(mask[:, p])[0])
    asked[a, p] = True
    part = make(edges="fill").transform(gappy, only=asked)
    full = make(edges="fill").transform(gappy)
    assert part.filled.any() and not part.filled[:, np.arange(gappy.n_points) != p].any()
    np.testing.assert_allclose(part.motion.positions[part.filled], full.motion.positions[part.filled], rtol=0, atol=1e-9)
    assert {lg.reason for lg in part.left} >= {"not among the gaps asked for"}
    observed = ~gappy.missing
    np.testing.assert_array_equal(part.motion.positions[observed], gappy.positions[observed])


def test_a_take_without_gaps_or_with_a_marker_never_seen(make):
    take = rigid_take()
    whole = make().fit_transform(take)
    assert whole.n_filled == 0 and not whole.left
    np.testing.assert_array_equal(whole.motion.positions, take.positions)
    gappy, _ = with_gaps(take)
    pos = gappy.positions.copy()
    pos[:, 0] = np.nan  # never observed
    result = make(edges="fill").fit_transform(gappy.with_positions(pos))
    assert not result.filled[:, 0].any()
    assert any(lg.gap.point == 0 and lg.reason == "marker never observed in the take" for lg in result.left)


# --- the public check suite (mocapfill.fills.checks) over every method --------------------


@pytest.fixture(scope="module")
def cmu_take(data):
    """Two seconds of a 41-marker CMU walk with gaps inside it and at its start: what the shipped
    networks know."""
    from mocapfill import read_motion

    take = read_motion(data / "c3d/cmu41/02_01.c3d").frames(0, 240)
    pos = take.positions.copy()
    for p, a, b in ((3, 100, 112), (10, 150, 200), (5, 0, 10), (20, 60, 64)):
        pos[a:b, p] = np.nan
    return take.with_positions(pos)


@pytest.fixture(scope="module")
def window_model():
    """A tiny window network trained here (two batches), as ``mocapfill train --model window``."""
    from mocapfill.nn.config import NetworkConfig
    from mocapfill.nn.training import Trainer

    take = rigid_take()
    cfg = NetworkConfig(model="window", width=8, depth=1, epochs=1, max_batches_per_epoch=2, batch_size=4, stride=32)
    return Trainer(cfg, [take], [take], device="cpu", log=lambda s: None, progress=False).fit()


def _shipped_lstm():
    from mocapfill.shipped import LSTM, shipped
    from mocapfill.nn.modelfile import load_model

    return load_model(shipped(LSTM))


#: name -> (factory of a factory, the take it fills: "synthetic" or "cmu", whether it is causal)
CONTRACT = {
    **{name: (lambda models, name=name: (lambda **p: get_method(name, **p)), "synthetic", name == "causal")
       for name in METHODS},
    "auto": (lambda models: (lambda **p: get_method("auto", **{"network": None, **p})), "synthetic", False),
    "lstm": (lambda models: _network(models["lstm"], online=False), "cmu", False),
    "lstm online": (lambda models: _network(models["lstm"], online=True), "cmu", True),
    "window": (lambda models: _network(models["window"], online=False), "synthetic", False),
    "bidir": (lambda models: (lambda **p: get_method_bidir(**p)), "cmu", False),
    "online": (lambda models: (lambda **p: online_blend(**p)), "cmu", True),
}


def _network(model, online: bool):
    from mocapfill.nn.network_fill import NetworkFill

    return lambda **p: NetworkFill(**{"model": model, "online": online, **p})


def get_method_bidir(**params):
    from mocapfill.nn.bidir_fill import BidirFill

    return BidirFill(**params)


def online_blend(**params):
    from mocapfill.ensemble.online import OnlineBlendFill

    return OnlineBlendFill(**params)


@pytest.fixture(scope="module")
def models(window_model):
    return {"lstm": _shipped_lstm(), "window": window_model}


@pytest.mark.parametrize("name", list(CONTRACT))
def test_every_method_keeps_the_contract(name, models, cmu_take):
    """mocapfill.fills.checks over all fourteen: the nine of METHODS, the default fill, the
    shipped LSTM offline and online, a window network, the gap network and the online blend."""
    from mocapfill.fills.checks import CAUSAL_CHECKS, CHECKS, check_fill_method

    factory, which, causal = CONTRACT[name]
    take = with_gaps(rigid_take())[0] if which == "synthetic" else cmu_take
    if causal and which == "cmu":  # streamed frame by frame, a few times over: its first gaps suffice
        take = take.frames(0, 130)
    run = check_fill_method(factory(models), take, causal=causal)
    assert run == list(CHECKS) + (list(CAUSAL_CHECKS) if causal else [])


def test_a_parameter_outside_its_constraint_is_refused_with_one_message():
    from mocapfill.fills.kalman import KalmanFill
    from mocapfill.fills.pca import PCAFill

    with pytest.raises(ValueError, match=r"^PCAFill: min_cum_sv must be a number in \(0, 1\], got -3$"):
        PCAFill(min_cum_sv=-3)
    with pytest.raises(ValueError, match=r"^KalmanFill: iterations must be an integer in \[1, inf\), got -5$"):
        KalmanFill(iterations=-5)
    with pytest.raises(ValueError, match=r"^ModelAveragingFill: kernel_width must be a number in \(0, inf\), got 'x'$"):
        get_method("pma", kernel_width="x")
    with pytest.raises(ValueError, match=r"^SplineFill: support must be at least min_support \(5\), got 4$"):
        get_method("spline", support=4, min_support=5)
    pca = PCAFill(min_cum_sv=0.5)
    assert pca.with_params(edges="fill").get_params() == {**pca.get_params(), "edges": "fill"}
    with pytest.raises(ValueError, match="PCAFill: with_params takes max_gap, edges, .*, not colour"):
        pca.with_params(colour="red")


def test_a_check_that_fails_says_which_and_why():
    """The suite catches a method that keeps per-take state on itself."""
    from mocapfill.fills.checks import check_transform_leaves_method_unchanged
    from mocapfill.fills.interpolation import LinearFill

    class Forgetful(LinearFill):
        def transform(self, motion, only=None):
            self.last_take = motion.n_frames
            return super().transform(motion, only)

    with pytest.raises(AssertionError, match="Forgetful: transform changed last_take"):
        check_transform_leaves_method_unchanged(Forgetful, with_gaps(rigid_take())[0])
