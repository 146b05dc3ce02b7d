"""The default fill: gap kinds, the take's probes, the two stages, the fitted blend's behaviour."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mocapfill import read_motion, write_motion
from mocapfill.cli.main import main
from mocapfill.corruption import apply_mask
from mocapfill.evaluation.cases import case_mask
from mocapfill.ensemble.auto import AutoFill
from mocapfill.ensemble.config import CLASSICAL
from mocapfill.ensemble.blend import blend
from mocapfill.ensemble.blend_model import FEATURES, BlendModel, design, shipped_blend
from mocapfill.ensemble.blend_fit import TrainingGaps, blended_sse, fit_blend, training_gaps
from mocapfill.fills.kinds import GAP_KINDS
from mocapfill.ensemble.probes import ProbeSettings, probe_copies, probe_mask
from mocapfill.gaps import runs


@pytest.fixture(scope="module")
def walk(data):
    return read_motion(data / "c3d/cmu41/02_01.c3d")


def _cut(take, mask):
    return take.with_positions(apply_mask(take.positions, mask))


def test_gap_kinds_count_time_not_frames():
    missing = np.zeros((100, 4), dtype=bool)
    missing[10:20, 0] = True
    assert GAP_KINDS.kind(missing, 0, 10, 20, 120.0) == (1, 0, 2, 0)  # 10 frames, nobody else missing, seen 90 %
    missing[10:20, 1:] = True
    missing[40:90, 0] = True
    assert GAP_KINDS.kind(missing, 0, 10, 20, 120.0)[1:3] == (2, 0)  # crowded; seen in 40 % of the take
    assert GAP_KINDS.kind(missing, 0, 10, 20, 30.0)[0] == GAP_KINDS.length_bin(40, 120.0) == 2
    assert GAP_KINDS.kind(missing, 0, 0, 20, 120.0)[3] == 1  # at the start: extrapolated
    # "long" is 41 frames at 120 Hz: a third of a second at any rate
    assert GAP_KINDS.long_frames(120.0) == 41 and GAP_KINDS.long_frames(30.0) == 10
    assert GAP_KINDS.is_long(10, 30.0) and not GAP_KINDS.is_long(10, 120.0)


def test_probes_copy_the_takes_own_gaps_onto_observed_samples_of_the_same_markers(walk):
    gappy = _cut(walk, case_mask(walk, "r20", 0))
    probes = probe_copies(gappy, ProbeSettings(probes=3, seed=4))
    assert len(probes) == 3
    real = {(p, a, b) for p in range(walk.n_points) for a, b in runs(gappy.missing[:, p])}
    n = walk.n_frames
    seen = ~gappy.missing
    for copies in probes:
        inner = [c for c in copies if 0 < c.source[1] and c.source[2] < n]
        edge = [c for c in copies if c.source[1] == 0 or c.source[2] == n]
        assert inner and edge
        for c in copies:
            assert c.on_own_marker and c.source in real and c.stop - c.start == c.source[2] - c.source[1]
            # on observed samples, with an observed frame either side (a copy never runs into a gap)
            assert seen[max(0, c.start - 1):min(n, c.stop + 1), c.point].all()
        # gaps inside the take all shifted by the same frames; a gap at one end copied to the other
        assert len({(c.start - c.source[1]) % n for c in inner}) == 1
        assert all((c.start, c.stop) == ((n - c.source[2], n) if c.source[1] == 0 else (0, c.source[2] - c.source[1]))
                   for c in edge)


def test_a_long_take_is_probed_in_one_window_holding_its_kinds_of_gap(walk):
    """A take longer than ProbeSettings.window_s is probed in a window of that length, the one
    holding whole gaps of the most kinds; a shorter take whole. A gap the window cuts short is
    not copied: a copy of it would be of a gap the take does not have."""
    from mocapfill.ensemble.gap_features import gap_table
    from mocapfill.ensemble.probes import probe_window

    settings = ProbeSettings(window_s=1.5)
    width = int(round(1.5 * walk.rate))
    mask = case_mask(walk, "r10", 0)
    mask[200:260, :20] = walk.fillable[:20] & ~walk.missing[200:260, :20]  # the only crowded long gap
    gappy = _cut(walk, mask)
    gaps = gap_table(gappy)
    lo, hi = probe_window(gaps.starts, gaps.stops, gaps.kinds, gappy.n_frames, gappy.rate, settings)
    assert hi - lo == width and lo <= 200 and 260 <= hi  # the window holds the long occlusion
    assert probe_window(gaps.starts, gaps.stops, gaps.kinds, gappy.n_frames, gappy.rate) == (0, gappy.n_frames)
    window = gappy.frames(lo, hi)
    for copies in probe_copies(window, settings, (lo == 0, hi == gappy.n_frames)):
        for c in copies:
            p, a, b = c.source
            assert (0 < a or lo == 0) and (b < width or hi == gappy.n_frames)
            assert gappy.missing[lo + a:lo + b, p].all()  # a whole gap of the take
            assert not gappy.missing[lo + a - 1, p] if lo + a > 0 else True
            assert not gappy.missing[lo + b, p] if lo + b < gappy.n_frames else True


def test_a_long_occlusion_without_room_is_copied_onto_other_markers_that_stay_seen(walk):
    """A 1.9 s occlusion of 30 markers in the 2.9 s walk: no copy has room on its own marker.
    Copied onto the 11 markers left, each probe takes at most a tenth of the markers seen at a
    frame (one at least), the rest going to extra probes: never is a frame left all but bare."""
    gappy = _cut(walk, case_mask(walk, "l30", 0))
    seen = (~gappy.missing & gappy.fillable[None, :]).sum(axis=1)
    assert seen.min() == 11
    probes = probe_copies(gappy)
    assert len(probes) > 2
    for copies in probes:
        crowd = np.zeros(gappy.n_frames, dtype=int)
        for c in copies:
            assert not c.on_own_marker and not gappy.missing[max(0, c.start - 1):c.stop + 1, c.point].any()
            crowd[c.start:c.stop] += 1
        left = (~(probe_mask(gappy.missing.shape, copies) | gappy.missing) & gappy.fillable[None, :]).sum(axis=1)
        assert left.min() >= 11 - 2


def test_the_first_stage_says_what_the_blend_needs_of_each_gap(walk):
    mask = np.zeros(walk.missing.shape, dtype=bool)
    mask[100:200, walk.index_of(["LFHD"])] = True  # a long gap of a head marker: a rigid body
    mask[50:58, 7] = True
    mask[:20, 9] = True  # at the start
    estimates = AutoFill(network=None, jobs=1).estimate(_cut(walk, mask))
    assert estimates.members == ("spline", "pca", "kalman", "rigid", "pattern", "similar", "pma", "tits", "woltring", "bidir")
    assert len(estimates.gaps) == 3 and any(n.startswith("network: not used") for n in estimates.notes)
    assert any(n.startswith("gap network: used") for n in estimates.notes)
    # the gap network fills the long gaps only (fills.kinds): the head marker's, not the 8 frames
    pt, fr, _ = estimates.gaps.samples(walk.missing.shape)
    head_samples = pt == walk.index_of(["LFHD"])[0]
    assert np.isfinite(estimates.values["bidir"][head_samples]).all()
    assert np.isnan(estimates.values["bidir"][(pt == 7)]).all()
    # and so do the model averagings
    for member in ("pma", "tits"):
        assert np.isfinite(estimates.values[member][head_samples]).all() and np.isnan(estimates.values[member][(pt == 7)]).all()
    classical = AutoFill(network=None, gap_network=None, jobs=1).estimate(_cut(walk, mask))
    assert classical.members == ("spline", "pca", "kalman", "rigid", "pattern", "similar", "pma", "tits", "woltring")
    other_markers = AutoFill(network=None, jobs=1).members(walk.select(list(range(30))))
    assert "bidir" not in other_markers[0] and any("gap network's markers do not match" in n for n in other_markers[1])
    col = {name: i for i, name in enumerate(FEATURES)}
    head = int(np.flatnonzero(estimates.gaps.points == walk.index_of(["LFHD"])[0])[0])
    for name, f in estimates.features.items():
        assert f.shape == (3, len(FEATURES))
        assert f[head, col["log_seconds"]] == pytest.approx(np.log(100 / 120))
        assert np.isfinite(f[:, col["log_kind_probe_cm"]]).all()  # the probes scored every member
    # what the rigid fill and PCA measured of the long gap, through the result, not their state
    rigid = estimates.features["rigid"][head]
    assert np.isfinite(rigid[col["log_measure_cm"]]) and rigid[col["log_measure_cm"]] < np.log(1.0)  # < 1 cm: rigid
    assert np.isfinite(estimates.features["pca"][head, col["log_measure_cm"]])
    assert np.isnan(estimates.features["spline"][head, col["log_measure_cm"]])
    edge = int(np.flatnonzero(estimates.gaps.starts == 0)[0])
    assert estimates.features["pca"][edge, col["edge"]] == 1


def _synthetic(rng, n_gaps, bias: dict[str, float], scatter: dict[str, float] | None = None) -> TrainingGaps:
    """Gaps whose members err by exp(log_kind_probe + bias + N(0, scatter)): the probes tell the
    truth, up to the scatter (0.2 unless given)."""
    members = tuple(bias)
    features = np.full((len(members), n_gaps, len(FEATURES)), np.nan)
    lengths = rng.integers(5, 60, n_gaps)
    gram = np.zeros((n_gaps, len(members), len(members)))
    for k, m in enumerate(members):
        probe = rng.normal(0.0, 1.0, n_gaps)
        features[k, :, FEATURES.index("log_seconds")] = np.log(lengths / 120)
        features[k, :, FEATURES.index("log_kind_probe_cm")] = probe + bias[m]
        features[k, :, FEATURES.index("kind_probe_weight")] = 0.9
        rmse = np.exp(probe + bias[m] + rng.normal(0, (scatter or {}).get(m, 0.2), n_gaps))
        gram[:, k, k] = rmse**2 * 3 * lengths
    return TrainingGaps(members, features, np.ones((len(members), n_gaps), bool), gram, lengths)


def test_a_member_that_errs_more_loses_weight_and_the_blend_beats_each_member():
    rng = np.random.default_rng(0)
    data = [_synthetic(rng, 400, {"good": 0.0, "poor": 1.0}) for _ in range(4)]
    model = fit_blend(data, [0, 1, 2, 3])
    test = _synthetic(np.random.default_rng(9), 400, {"good": 0.0, "poor": 1.0})
    pred = {m: model.expected_log_rms(m, test.features[k]) for k, m in enumerate(test.members)}
    assert (pred["poor"] > pred["good"]).mean() > 0.6  # same features, a worse member
    sse, n = blended_sse([test], [pred], model.sharpness)
    for k in range(2):
        alone = test.gram[:, k, k].sum()
        assert sse < alone  # independent errors: the weighted blend beats either
    # predicted log error follows the probes' evidence
    x = np.full((2, len(FEATURES)), np.nan)
    x[:, FEATURES.index("log_seconds")] = np.log(0.2)
    x[:, FEATURES.index("kind_probe_weight")] = 0.9
    x[:, FEATURES.index("log_kind_probe_cm")] = [-1.0, 1.0]
    low, high = model.predict("good", x)
    assert high - low > 1.0


def test_a_dataset_of_weight_two_counts_as_two_copies_of_it():
    """fit_blend's weights multiply a dataset's gaps in every sum of the fit: a weight of 2 is the
    dataset given twice (same group), and a weight changes the fit."""
    rng = np.random.default_rng(3)
    data = [_synthetic(rng, 200, {"good": 0.0, "poor": 1.0}, {"good": 0.2, "poor": 0.2 + 0.4 * i}) for i in range(4)]
    twice = fit_blend(data + [data[0]], [0, 1, 2, 3, 0])
    weighted = fit_blend(data, [0, 1, 2, 3], weights=[2.0, 1.0, 1.0, 1.0])
    plain = fit_blend(data, [0, 1, 2, 3])
    assert weighted.sharpness == twice.sharpness and weighted.card["ridge_strength"] == twice.card["ridge_strength"]
    assert weighted.card["cv_rmse_cm_by_sharpness"] == twice.card["cv_rmse_cm_by_sharpness"]  # blended_sse weighs too
    for m in ("good", "poor"):
        np.testing.assert_allclose(weighted.coefficients[m], twice.coefficients[m], rtol=1e-6, atol=1e-8)
        assert weighted.variance[m] == pytest.approx(twice.variance[m], rel=1e-9)
    assert not np.allclose(plain.variance["poor"], weighted.variance["poor"], rtol=1e-6)
    with pytest.raises(ValueError, match="weights"):
        fit_blend(data, [0, 1, 2, 3], weights=[1.0, 1.0, 1.0])


def test_a_member_whose_errors_scatter_more_is_trusted_less_for_the_same_median():
    """Two members as good in the median, one of them now and then far off: the squared error a
    blend pays is the mean, so the scattered one gets less weight (its residual variance)."""
    rng = np.random.default_rng(1)
    bias, scatter = {"steady": 0.0, "erratic": 0.0}, {"steady": 0.1, "erratic": 1.0}
    data = [_synthetic(rng, 400, bias, scatter) for _ in range(4)]
    model = fit_blend(data, [0, 1, 2, 3])
    assert model.variance["erratic"] > 0.5 > 0.1 > model.variance["steady"]
    x = data[0].features[0]
    assert (model.expected_log_rms("erratic", x) > model.expected_log_rms("steady", x) + 0.4).all()


def test_the_blend_is_pure_and_within_a_margin_of_its_best_member_on_held_out_gaps(walk):
    """The shipped blend on the walk's random gaps and a long gap of three markers, six draws
    of each with seeds no fit used (the walk's subject is among the blend's six; its
    leave-one-subject-out figures are in docs/default-fill-cv.md): over the six, the blend is
    within 10 % of the best single member, which a user could not know in advance, on each gap
    pattern. A few draws are not the claim: on one (r20, seed 6) the Kalman fill alone is 1.5
    times better; over three draws of l3 (nine gaps) the blend was 1.12 times the model
    averaging's, one foot marker's gap (seed 6) where it trusted the rigid fill, 1.8 cm off,
    deciding it (six draws: 0.50 cm, the model averaging 0.54)."""
    for case in ("r20", "l3"):
        sse, n, member_sse, member_whole = 0.0, 0, {}, {}
        for seed in (5, 6, 7, 8, 9, 10):
            mask = case_mask(walk, case, seed)
            estimates = AutoFill(jobs=1).estimate(_cut(walk, mask))
            model = shipped_blend()
            one = blend(estimates, model, edges="fill")
            two = blend(estimates, model, edges="fill")
            np.testing.assert_array_equal(one.motion.positions, two.motion.positions)
            data = training_gaps(estimates, walk, mask)
            for k, m in enumerate(data.members):
                member_sse[m] = member_sse.get(m, 0.0) + float(data.gram[:, k, k].sum())
                member_whole[m] = member_whole.get(m, True) and bool(data.available[k].all())
            sse += float(((one.motion.positions[mask] - walk.positions[mask]) ** 2).sum()) / 100.0  # cm²
            n += 3 * int(mask.sum())
        members = {m: np.sqrt(member_sse[m] / n) for m in member_sse if member_whole[m]}
        # the members that fill every gap of the pattern, whatever the draws: the comparison holds them
        assert {"kalman", "pca"} <= set(members) and (case != "l3" or {"rigid", "pma"} <= set(members)), members
        got = np.sqrt(sse / n)
        assert got <= 1.1 * min(members.values()), (case, got, members)


def test_blend_files_round_trip_and_damage_is_one_line(tmp_path, capsys, walk):
    model = shipped_blend()
    path = tmp_path / "b.json"
    model.save(path)
    again = BlendModel.load(path)
    assert again.sharpness == model.sharpness and set(again.coefficients) == set(model.coefficients)
    d = json.loads(path.read_text())
    d["coefficients"]["spline"] = d["coefficients"]["spline"][:3]
    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="damaged blend file"):
        BlendModel.load(path)
    src = tmp_path / "take.c3d"
    write_motion(_cut(walk, case_mask(walk, "r10", 0)), src)
    path.write_bytes(b"\x00garbage")
    assert main(["fill", str(src), "-o", str(tmp_path / "o.c3d"), "--blend", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and not (tmp_path / "o.c3d").exists()
    assert design(np.full((1, len(FEATURES)), np.nan)).shape[1] == len(model.coefficients["spline"])


def test_fit_blend_on_a_labs_own_takes_and_fill_with_it(walk, tmp_path, capsys):
    takes = []
    for k, (a, b) in enumerate(((0, 170), (170, 343))):
        path = tmp_path / f"t{k}.c3d"
        write_motion(walk.frames(a, b), path)
        takes.append(str(path))
    out = tmp_path / "lab.json"
    assert main(["fit-blend", *takes, "-o", str(out), "--no-network", "-q"]) == 0
    model = BlendModel.load(out)
    assert set(model.members) == set(CLASSICAL)
    assert model.card["fitted_by"] == "mocapfill fit-blend" and model.card["training_gaps"] > 0
    assert main(["fit-blend", *takes, "-o", str(out), "--no-network", "-q"]) == 2  # exists: needs --force
    gappy = tmp_path / "gappy.c3d"
    write_motion(_cut(walk, case_mask(walk, "r10", 1)), gappy)
    capsys.readouterr()
    assert main(["fill", str(gappy), "-o", str(tmp_path / "f.c3d"), "--blend", str(out), "--no-network"]) == 0
    assert "blend: " in capsys.readouterr().out
    assert main(["fit-blend", str(gappy), takes[0], "-o", str(tmp_path / "x.json")]) == 2  # not complete


def test_shipped_default_fill_fills_everything_and_says_how(walk, tmp_path, capsys):
    gappy = _cut(walk, case_mask(walk, "r10", 0))
    src = tmp_path / "gappy.c3d"
    write_motion(gappy, src)
    assert main(["fill", str(src), "-o", str(tmp_path / "out.c3d"), "--edges", "fill"]) == 0
    out, err_text = capsys.readouterr()
    assert "auto filled" in out and "network: used" in out and "blend:" in out
    assert "filling" not in err_text  # the progress bar is for a terminal, not a log
    filled = read_motion(tmp_path / "out.c3d")
    assert not filled.missing.any()
    mask = gappy.missing
    err = np.sqrt(np.mean((filled.positions[mask] - walk.positions[mask]) ** 2)) / 10
    assert err < 1.5  # cm; r10 on the walk (the linear fill gives about 2)
    assert main(["fill", str(src), "-o", str(tmp_path / "out2.c3d"), "--no-network"]) == 0
    out = capsys.readouterr().out
    assert "network: not used" in out and "gap network: not used" in out and "bidir" not in out.split("blend:")[1]


def test_the_networks_error_model_does_not_learn_from_its_own_training_takes():
    """Gaps of takes the network trained on flatter it; fit_blend(excluded=...) leaves them out of
    its error model, which then says what the network does on the other takes."""
    rng = np.random.default_rng(3)

    def takes(bias_lstm):
        data = _synthetic(rng, 300, {"spline": 0.0, "lstm": bias_lstm})
        f = data.features.copy()
        f[:, :, FEATURES.index("log_kind_probe_cm")] = np.nan  # nothing on the gap tells them apart
        f[:, :, FEATURES.index("kind_probe_weight")] = np.nan
        return TrainingGaps(data.members, f, data.available, data.gram, data.lengths)

    data = [takes(-2.0), takes(-2.0), takes(1.0), takes(1.0)]  # the first two: where it trained
    x = np.full((1, len(FEATURES)), np.nan)
    x[:, FEATURES.index("log_seconds")] = np.log(0.2)
    honest = fit_blend(data, [0, 1, 2, 3], excluded={"lstm": {0, 1}})
    flattered = fit_blend(data, [0, 1, 2, 3])
    assert honest.predict("lstm", x)[0] > flattered.predict("lstm", x)[0] + 0.5


def test_a_take_without_simulated_gaps_gives_no_training_gaps(walk):
    estimates = AutoFill(network=None, jobs=1).estimate(walk)  # complete: nothing to fill
    assert len(estimates.gaps) == 0
    data = training_gaps(estimates, walk)
    n = len(CLASSICAL) + 1  # and the gap network, not the paper's
    assert data.gram.shape == (0, n, n) and data.lengths.size == 0
    assert blend(estimates, shipped_blend()).n_filled == 0


def test_fit_refuses_takes_that_are_not_complete(walk):
    gappy = _cut(walk, case_mask(walk, "r10", 0))
    with pytest.raises(ValueError, match="take 1 has 10 % of its marker samples missing"):
        AutoFill(network=None).fit_blend([walk, gappy])


def test_candidates_choose_the_members_and_the_blend_weighs_only_its_own(walk):
    """An experiment's first stage may run fewer members (``candidates``); a member the blend was
    not fitted with is left out before blending, the others' disagreement computed without it:
    the fill is the one the blend without that member would make of the members' estimates."""
    take = walk.frames(0, 400)
    pos = take.positions.copy()
    pos[100:110, [3, 4]] = np.nan
    gappy = take.with_positions(pos)
    fewer = AutoFill(network=None, gap_network=None, jobs=1, candidates=CLASSICAL[:-1])
    assert fewer.estimate(gappy).members == CLASSICAL[:-1]
    shipped = shipped_blend()
    without = BlendModel({m: c for m, c in shipped.coefficients.items() if m != CLASSICAL[-1]}, shipped.sharpness,
                         {m: v for m, v in shipped.variance.items() if m != CLASSICAL[-1]})
    every = AutoFill(network=None, gap_network=None, jobs=1, blend=without).transform(gappy).motion.positions
    assert np.array_equal(fewer.with_params(blend=without).transform(gappy).motion.positions, every, equal_nan=True)
    with pytest.raises(ValueError, match="candidates"):
        AutoFill(candidates=("linear",))


def test_the_default_fill_runs_its_networks_without_torch(walk, tmp_path):
    """Both networks fill as members of the default fill in numpy (nn.arrays), read without
    torch (nn.ptfile): a fresh process that fills a take from the command line never imports it
    (importing it was 2 s of a short take's 3, issue #42)."""
    import subprocess
    import sys

    src = tmp_path / "gappy.c3d"
    write_motion(_cut(walk, case_mask(walk, "r10", 0) | case_mask(walk, "l3", 0)), src)
    code = ("import sys; from mocapfill.cli.main import main; "
            f"code = main(['fill', {str(src)!r}, '-o', {str(tmp_path / 'out.c3d')!r}, '--edges', 'fill']); "
            "print('torch imported' if 'torch' in sys.modules else 'no torch'); sys.exit(code)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert "network: used" in run.stdout and "gap network: used" in run.stdout, run.stdout
    assert run.stdout.strip().endswith("no torch"), run.stdout


def test_a_members_fill_of_the_take_cut_into_parts_is_its_fill_whole(walk):
    """The members of ``ensemble.config.SPLIT`` fill a take's gaps in one task per process, cut by
    time (``_gap_parts``); the estimates, measures and features are those of one fill of them all,
    to the bit, whatever the number of processes."""
    from mocapfill.ensemble.config import SPLIT

    mask = case_mask(walk, "r20", 0)
    mask[100:160, walk.index_of(["LELB", "LWRA", "LWRB"])] = True  # long gaps too: similar and the measures
    gappy = _cut(walk, mask)
    whole = AutoFill(network=None, gap_network=None, jobs=1).estimate(gappy)
    cut = AutoFill(network=None, gap_network=None, jobs=3).estimate(gappy)
    assert set(SPLIT) <= set(whole.members)
    for m in whole.members:
        np.testing.assert_array_equal(cut.values[m], whole.values[m])
        np.testing.assert_array_equal(cut.features[m], whole.features[m])
    asked = np.zeros_like(mask)
    asked[:, walk.index_of(["LELB"])] = True
    only = AutoFill(network=None, gap_network=None, jobs=3).estimate(gappy, only=asked)
    alone = AutoFill(network=None, gap_network=None, jobs=1).estimate(gappy, only=asked)
    for m in whole.members:
        np.testing.assert_array_equal(only.values[m], alone.values[m])
        np.testing.assert_array_equal(only.features[m], alone.features[m])
