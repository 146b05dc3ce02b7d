"""The online default: frame by frame from the past only, the causal members blended by a fitted
model of their errors; the stream and the whole-take fill give the same numbers."""

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.corruption import apply_mask, long_gap, training_masks
from mocapfill.evaluation.cases import case_mask
from mocapfill.evaluation.runner import score_fill
from mocapfill.methods import get_method
from mocapfill.shipped import LSTM, ONLINE_BLEND, shipped
from mocapfill.nn.network_fill import NetworkFill
from mocapfill.ensemble.online import OnlineBlend, OnlineBlendFill
from mocapfill.ensemble.online_model import MEMBERS, OnlineBlendModel, shipped_online_blend
from mocapfill.ensemble.online_fit import blended_errors, fit_online_blend, online_samples


@pytest.fixture(scope="module")
def walk(data):
    return read_motion(data / "c3d/cmu41/02_01.c3d")


@pytest.fixture(scope="module")
def gappy(walk):
    mask = case_mask(walk, "r20", 1) | case_mask(walk, "l3", 1)
    return mask, walk.with_positions(apply_mask(walk.positions, mask))


def test_the_stream_gives_the_whole_take_fill_and_reads_no_future_frame(walk, gappy):
    mask, take = gappy
    batch = OnlineBlendFill(edges="fill").fit_transform(take)
    assert "network: used" in batch.notes[0] and set(batch.shares) == {"causal", "pca", "lstm"}
    observed = ~take.missing
    np.testing.assert_array_equal(batch.motion.positions[observed], take.positions[observed])
    stream = OnlineBlend(take.labels, take.rate)
    positions = take.positions * take.scale_to_mm()
    for t in range(take.n_frames):
        out = stream.step(positions[t])
        if t == 150:  # what a later frame holds cannot change an earlier one
            cut = OnlineBlendFill(edges="fill").fit_transform(take.frames(0, t + 1))
            np.testing.assert_allclose(cut.motion.positions[t], out / take.scale_to_mm(), atol=1e-9)
        filled = batch.filled[t]
        np.testing.assert_allclose(out[filled], batch.motion.positions[t, filled] * take.scale_to_mm(), atol=1e-9)


def test_without_the_network_it_blends_the_causal_fill_and_the_pca(gappy):
    _, take = gappy
    alone = OnlineBlendFill(edges="fill", network=None).fit_transform(take)
    causal = get_method("causal", edges="fill").fit_transform(take)
    assert "network: not used (no network)" in alone.notes and set(alone.shares) == {"causal", "pca"}
    np.testing.assert_array_equal(alone.filled, causal.filled)  # the PCA places no marker the causal fill cannot
    assert 0 < alone.shares["pca"] < 1
    observed = ~take.missing
    np.testing.assert_array_equal(alone.motion.positions[observed], take.positions[observed])


def test_the_causal_pca_places_a_marker_the_others_determine(walk):
    """A marker that is a fixed mix of two others (their midpoint, offset), hidden in every third
    frame, is read from the markers seen then by the frames before it alone: less than half as
    far off as holding it where it was a frame before (on this walk 3.9 mm against 10.7, median;
    the ridge, which keeps the weak components from amplifying noise, keeps it from exact)."""
    from mocapfill.fills.causal_pca import CausalPCA

    pos = walk.positions * walk.scale_to_mm()
    extra = 0.5 * (pos[:, 3] + pos[:, 9]) + [20.0, -10.0, 5.0]
    frames = np.concatenate([pos, extra[:, None]], axis=1)
    model = CausalPCA(frames.shape[1], walk.rate)
    errors, held = [], []
    for t, frame in enumerate(frames):
        gappy = frame.copy()
        if t >= 100 and t % 3 == 0:
            gappy[-1] = np.nan
            errors.append(np.linalg.norm(model.estimate(gappy)[-1] - frame[-1]))
            held.append(np.linalg.norm(frames[t - 1, -1] - frame[-1]))
        model.add(frame)
    assert len(errors) > 50 and np.median(errors) < np.median(held) / 2


def test_the_shipped_blend_is_near_the_better_member_on_a_real_take(walk):
    # the walk is one of the blend's training subjects; what is measured here is that the
    # weights work as a blend (never far behind the member that happens to be better), not
    # accuracy on unseen takes, which benchmarks.online_blend measures leaving it out
    # over six draws pooled: a 5 s gap of 3 markers is three gaps a draw, and one draw of them
    # decides little (draw 4 alone: the blend 0.46 cm, the causal member 0.38; the six: 1.01 x)
    network = NetworkFill(shipped(LSTM), edges="fill", online=True)
    methods = {"blend": OnlineBlendFill(edges="fill"), "causal": get_method("causal", edges="fill"), "lstm": network}
    for case in ("r20", "l3", "l30"):
        squares = dict.fromkeys(methods, 0.0)
        for seed in range(3, 9):
            mask = case_mask(walk, case, seed)
            for name, method in methods.items():
                squares[name] += score_fill(method, walk, mask).rmse_cm ** 2 * mask.sum()
        assert squares["blend"] <= 1.15**2 * min(squares["causal"], squares["lstm"]), (case, squares)


def test_the_fit_scores_on_its_own_training_data_at_least_as_well_as_each_member(walk, data):
    """Fitted on two real takes, the weights score on their own training data at least as well
    as either member alone (least squares can always give one member everything)."""
    other = read_motion(data / "c3d/hdm05/HDM_dg_06-03_03_120.c3d")
    samples = [online_samples(take, mask) for take in (walk, other) for _, mask in training_masks(take)]
    model = fit_online_blend(samples)

    def rms(errors):
        e = np.concatenate(errors)
        return np.sqrt(np.nanmean(e ** 2))

    both = [np.isfinite(d.errors["causal"]).all(axis=1) for d in samples]
    blend = rms([blended_errors(model, d)[b] for d, b in zip(samples, both)])
    for member in ("causal", "pca", "lstm"):
        assert blend <= rms([d.errors[member][b] for d, b in zip(samples, both)])


def test_the_fit_weighs_the_network_by_how_well_it_knows_the_take():
    """Where the network's miss of a marker while it was seen (log_history_mm) says how far off
    its estimate will be, the fitted weights give it less the more it missed: samples whose
    network error grows with that feature, the causal member's and the PCA's not. (On two real
    takes this direction held in some kinds and not others: too few samples per kind.)"""
    from mocapfill.ensemble.online_model import FEATURES
    from mocapfill.ensemble.online_fit import OnlineSamples

    rng = np.random.default_rng(0)
    n = 60000
    features = np.column_stack([np.log(rng.uniform(0.01, 4.0, n)), rng.uniform(0.0, 0.6, n),
                                rng.uniform(0.0, 3.0, (n, len(FEATURES) - 2))])
    history = FEATURES.index("log_history_mm")
    features[:, history] = np.log1p(rng.uniform(5.0, 200.0, n))
    errors = {"causal": rng.normal(size=(n, 3)) * 15.0, "pca": rng.normal(size=(n, 3)) * 30.0,
              "lstm": rng.normal(size=(n, 3)) * 0.5 * np.expm1(features[:, history:history + 1])}
    model = fit_online_blend([OnlineSamples(features, errors)])
    network = MEMBERS.index("lstm") - 1  # its column among the members after the causal one
    for seconds in (0.05, 0.5, 2.0):
        for crowd in (0.05, 0.5):
            row = np.full(len(FEATURES), 1.5)
            row[:2] = np.log(seconds), crowd
            worse = row.copy()
            row[history], worse[history] = np.log1p(20.0), np.log1p(150.0)
            assert model.weights(MEMBERS, worse[None])[0, network] < model.weights(MEMBERS, row[None])[0, network]


def test_the_model_file_round_trips_and_a_damaged_one_is_refused(tmp_path):
    model = shipped_online_blend()
    path = tmp_path / "online.json"
    model.save(path)
    again = OnlineBlendModel.load(path)
    assert set(again.coefficients) == set(model.coefficients) == {"causal+pca", "causal+lstm", "causal+pca+lstm"}
    for key, theta in model.coefficients.items():
        np.testing.assert_array_equal(again.coefficients[key], theta)
    text = shipped(ONLINE_BLEND).read_text().replace('"coefficients"', '"coefs"')
    path.write_text(text)
    with pytest.raises(ValueError, match="damaged online blend file"):
        OnlineBlendModel.load(path)
    OnlineBlendModel({}).save(path)  # no weights at all: not a blend
    with pytest.raises(ValueError, match="damaged online blend file"):
        OnlineBlendModel.load(path)
    path.write_text("{")
    with pytest.raises(ValueError, match="cannot read online blend file"):
        OnlineBlendModel.load(path)


def test_a_marker_never_seen_is_placed_by_the_network_alone(walk):
    mask = long_gap(walk.n_frames, walk.n_points, [5], 0, 60)
    take = walk.with_positions(apply_mask(walk.positions, mask))
    result = OnlineBlendFill(edges="fill").fit_transform(take)
    assert result.filled[:60, 5].all()
    causal = get_method("causal", edges="fill").fit_transform(take)
    assert not causal.filled[:60, 5].any()


def test_a_primed_network_places_the_markers_it_has_not_seen_nearer(walk):
    """From a zero state the network places the markers missing since the stream began far off;
    stepped first through the first frame held still (OnlineFiller.prime, what the online
    default does) it starts from a body standing there, and places them nearer."""
    from mocapfill.nn.inference import OnlineFiller
    from mocapfill.nn.modelfile import load_model
    from mocapfill.nn.markers import match_markers

    model = load_model(shipped(LSTM))
    truth = walk.positions[:, match_markers(walk, model.labels)] * walk.scale_to_mm()
    hidden = [0, 10, 20, 30, 40]  # missing for the first half second
    errors = {}
    for steps in (0, 30):
        filler = OnlineFiller(model)
        filler.prime(np.where(np.isin(np.arange(truth.shape[1]), hidden)[:, None], np.nan, truth[0]), steps)
        out = []
        for t in range(60):
            frame = truth[t].copy()
            frame[hidden] = np.nan
            out.append(filler.step(frame)[hidden])
        errors[steps] = float(np.sqrt(np.mean((np.stack(out) - truth[:60, hidden]) ** 2)))
    assert errors[30] < 0.95 * errors[0], errors  # here 21.1 against 24.3 mm


def test_a_take_the_network_does_not_know_is_filled_by_the_causal_member(data):
    take = read_motion(data / "trc/other/MOTEK_ballet_reduced.trc")
    mask = case_mask(take, "r20", 0)
    result = OnlineBlendFill(edges="fill").fit_transform(take.with_positions(apply_mask(take.positions, mask)))
    assert any(note.startswith("network: not used (the network") for note in result.notes), result.notes
    assert set(result.shares) == {"causal", "pca"} and result.filled[mask].mean() > 0.9


def test_a_take_with_nothing_to_fill_comes_back_as_it_is(walk):
    result = OnlineBlendFill(edges="fill").fit_transform(walk)
    np.testing.assert_array_equal(result.motion.positions, walk.positions)
    assert result.n_filled == 0 and result.shares == {}


def test_a_set_of_members_weighs_only_what_its_members_give():
    """Where the network does not join, the weights of the causal fill and the PCA do not read the
    network's features (fitted without them, as they are used without them); where the PCA has
    no estimate yet (a stream's first frames), the network's does not read the PCA's."""
    from mocapfill.ensemble.online_model import FEATURES

    model = shipped_online_blend()
    rng = np.random.default_rng(0)
    rows = np.column_stack([np.log(rng.uniform(0.01, 5, 50)), rng.uniform(0, 0.8, 50),
                            rng.uniform(0, 5, (50, len(FEATURES) - 2))])
    other = rows.copy()
    other[:, 3:7] = rng.uniform(0, 5, (50, 4))  # the network's features, changed
    np.testing.assert_array_equal(model.weights(["causal", "pca"], rows), model.weights(["causal", "pca"], other))
    other = rows.copy()
    other[:, 7] = rng.uniform(0, 5, 50)  # the PCA's disagreement, changed
    np.testing.assert_array_equal(model.weights(["causal", "lstm"], rows), model.weights(["causal", "lstm"], other))
    assert not np.array_equal(model.weights(["causal", "pca", "lstm"], rows),
                              model.weights(["causal", "pca", "lstm"], other))
