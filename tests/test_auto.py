"""The default fill: gap kinds, the measured blend, the take's own probes, the shipped weights."""

from __future__ import annotations

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.cli.main import main
from mocapfill.evaluation.cases import case_mask
from mocapfill.corruption import apply_mask
from mocapfill.fill import get_method
from mocapfill.fill.auto import (
    ALL_GAPS,
    MEASURE_SLOPES,
    RIGIDITY_SCALE,
    AutoFill,
    Weights,
    gap_kind,
    length_bin,
    shipped_weights,
)
from mocapfill.gaps import runs


@pytest.fixture(scope="module")
def walk(data):
    return read_motion(data / "c3d/cmu41/02_01.c3d")


def test_gap_kinds():
    assert [length_bin(n) for n in (1, 5, 6, 15, 16, 40, 41, 100, 101, 300, 301, 5000)] == \
        [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]
    missing = np.zeros((100, 10), bool)
    missing[10:20, 0] = True
    assert gap_kind(missing, 0, 10, 20) == (1, 0, 2)  # 10 frames, nobody else missing, seen 90 %
    missing[10:20, 1:5] = True  # 4 of the 9 others
    missing[30:80, 0] = True
    assert gap_kind(missing, 0, 10, 20) == (1, 2, 0)  # crowded; the marker is seen in 40 % of the take
    # the weights' length bins are of 120 Hz frames: 10 frames at 30 Hz last as long as 40 at 120
    assert gap_kind(missing, 0, 10, 20, rate=30.0)[0] == length_bin(40) == 2
    assert gap_kind(missing, 0, 10, 20, rate=240.0)[0] == length_bin(5) == 0


def test_blend_weights_by_inverse_variance(walk):
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "r20", 0)))
    sigma = {"spline": {ALL_GAPS: 1.0}, "pca": {ALL_GAPS: 2.0}}
    auto = AutoFill(weights=Weights(sigma), use_network=False, probes=0, blend_within=float("inf"),
                    predictability=None, edges="fill")  # PCA's own measure of a long gap: tested apart
    result = auto.fit_transform(gappy)
    spline = get_method("spline").fit_transform(gappy).motion.positions
    pca = get_method("pca", edges="fill").fit_transform(gappy).motion.positions
    both = result.filled & np.isfinite(spline).all(axis=2) & np.isfinite(pca).all(axis=2)
    expected = (spline * 1.0 + pca * 0.25) / 1.25
    np.testing.assert_allclose(result.motion.positions[both], expected[both], rtol=1e-9, atol=1e-9)
    only_pca = result.filled & ~np.isfinite(spline).all(axis=2)  # edge gaps: spline cannot fill them
    np.testing.assert_allclose(result.motion.positions[only_pca], pca[only_pca])
    assert set(auto.used) == {"spline", "pca"} and auto.used["spline"] > auto.used["pca"]
    assert not result.left
    # a candidate beyond blend_within x the best σ is dropped, not blended
    near = AutoFill(weights=Weights(sigma), use_network=False, probes=0, blend_within=1.5,
                    predictability=None, edges="fill").fit_transform(gappy)
    np.testing.assert_allclose(near.motion.positions[both], spline[both])


def test_a_method_straying_from_the_others_beyond_its_sigma_loses_its_weight():
    rng = np.random.default_rng(0)
    truth = np.cumsum(rng.normal(0, 5, (200, 3)), axis=0)  # mm
    # three methods within their σ (1, 2, 3 cm) of the truth, a fourth 14 cm off that claims 1.5
    gaps = {m: truth + rng.normal(0, 10 * s, truth.shape) for m, s in (("a", 1.0), ("b", 2.0), ("c", 3.0))}
    gaps["d"] = truth + 140.0
    weights = {"a": 1.0, "b": 1 / 4, "c": 1 / 9, "d": 1 / 1.5**2}
    auto = AutoFill(weights=Weights({}), use_network=False, consensus=2.0)
    checked = auto._consistent(weights, gaps)
    assert checked["d"] < 1 / 13.0**2  # raised to about the 14 cm it strays by
    assert {m: checked[m] for m in "abc"} == {m: weights[m] for m in "abc"}  # the others keep theirs
    honest = {m: gaps[m] for m in "abc"}
    assert auto._consistent({m: weights[m] for m in "abc"}, honest) == {m: weights[m] for m in "abc"}
    # far from one other only (the third allows anything): either of the two may be right
    vague = {"a": 1.0, "d": weights["d"], "e": 1 / 20.0**2}
    assert auto._consistent(vague, {**gaps, "e": truth}) == vague
    # d's σ measured on this gap's own copies (as many coordinates as the kind's prior): kept
    auto._gap_evidence = {"d": {(3, 50): [0.0, 100]}}
    assert auto._consistent(weights, gaps, (3, 50)) == weights
    assert auto._consistent(weights, gaps, (4, 50))["d"] == checked["d"]  # another gap's copies
    auto._gap_evidence = {"d": {(3, 50): [0.0, 99]}}
    assert auto._consistent(weights, gaps, (3, 50))["d"] == checked["d"]  # more of the kind's than its own
    auto._gap_evidence = {"d": {(3, 50): [0.0, 100]}}
    before = AutoFill(weights=Weights({}), use_network=False, consensus=2.0, consensus_evidenced=False)
    before._gap_evidence = auto._gap_evidence
    assert before._consistent(weights, gaps, (3, 50))["d"] == checked["d"]
    # two candidates cannot tell which one strays; without the check nothing changes
    assert auto._consistent({"a": 1.0, "d": weights["d"]}, gaps) == {"a": 1.0, "d": weights["d"]}
    assert AutoFill(weights=Weights({}), use_network=False, consensus=None)._consistent(weights, gaps) == weights


def test_probes_copy_the_takes_own_gaps_onto_observed_samples_of_the_same_markers(walk):
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "r20", 0)))
    auto = AutoFill(weights=Weights({"spline": {ALL_GAPS: 1.0}}), use_network=False, probes=3, seed=4,
                    other_marker_from=None)  # copies on other markers: the tests below
    probes = auto.probe_copies(gappy)
    assert len(probes) == 3
    real = {(p, a, b) for p in range(walk.n_points) for a, b in runs(gappy.missing[:, p])}
    n = walk.n_frames
    seen = ~gappy.missing
    for copies in probes:
        inner = [c for c in copies if 0 < c[4] and c[5] < n]
        edge = [c for c in copies if c[4] == 0 or c[5] == n]
        assert inner and edge
        for q, a, b, p, a0, b0 in copies:
            assert q == p and (p, a0, b0) in real and b - a == b0 - a0  # a whole real gap, on its marker
            # on observed samples, with an observed frame either side (a copy never runs into a gap)
            assert seen[max(0, a - 1):min(n, b + 1), p].all()
        # gaps inside the take all shifted by the same frames; a gap at one end copied to the other
        assert len({(a - a0) % n for _, a, _, _, a0, _ in inner}) == 1
        assert all((a, b) == ((n - b0, n) if a0 == 0 else (0, b0 - a0)) for _, a, b, _, a0, b0 in edge)
    half = AutoFill(weights=Weights({"spline": {ALL_GAPS: 1.0}}), use_network=False, probes=1, seed=4,
                    probe_share=0.5, other_marker_from=None)  # the same shift, half the copies
    assert half.probe_masks(gappy)[0].sum() < auto.probe_masks(gappy)[0].sum()


def test_a_long_gap_without_room_on_its_marker_is_copied_onto_another(walk):
    """In the 2.9 s walk a 1.9 s gap on 3 markers has no room elsewhere on them."""
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "l3", 0)))
    real = {(p, a, b) for p in range(walk.n_points) for a, b in runs(gappy.missing[:, p])}
    auto = AutoFill(weights=Weights({"spline": {ALL_GAPS: 1.0}}), use_network=False, probes=2, seed=1)
    for copies in auto.probe_copies(gappy):
        assert copies
        for q, a, b, p, a0, b0 in copies:
            assert (p, a0, b0) in real and q != p and b - a == b0 - a0
            assert not gappy.missing[max(0, a - 1):b + 1, q].any()
    alone = AutoFill(weights=Weights({"spline": {ALL_GAPS: 1.0}}), use_network=False, probes=2, seed=1,
                     other_marker_from=None)
    assert not any(alone.probe_copies(gappy))


def test_copies_on_other_markers_leave_most_markers_seen_at_each_frame(walk):
    """A 1.9 s occlusion of 30 markers in the 2.9 s walk: no copy has room on its own marker,
    and placed together their copies on the 11 markers left would land at the occlusion's own
    frames and leave next to nothing seen there. With ``other_marker_share`` each probe's copies take
    at most that share of the markers seen at a frame; the rest go to extra probes, as many as
    ``extra_probe_frames`` allows, the last of which takes what is left."""
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "l30", 0)))
    seen = (~gappy.missing & gappy.fillable[None, :]).sum(axis=1)
    weights = Weights({"spline": {ALL_GAPS: 1.0}})
    together = AutoFill(weights=weights, use_network=False, probes=2, seed=1, other_marker_share=None)
    apart = AutoFill(weights=weights, use_network=False, probes=2, seed=1, other_marker_share=0.25)
    [first, second] = together.probe_copies(gappy)
    spread = apart.probe_copies(gappy)
    assert len(spread) > 2
    assert sorted(c for probe in spread for c in probe) == sorted(first + second)  # the same copies
    for copies in spread:
        crowd = np.zeros(gappy.n_frames, dtype=int)
        for q, a, b, p, *_ in copies:
            assert q != p
            crowd[a:b] += 1
        assert (crowd <= np.maximum(1, np.floor(0.25 * seen))).all()
    def fewest_seen(probe_mask):
        return int((~(probe_mask | gappy.missing) & gappy.fillable[None, :]).sum(axis=1).min())

    assert seen.min() == 11
    assert min(fewest_seen(m) for m in together.probe_masks(gappy)) <= 3  # what the share prevents
    assert min(fewest_seen(m) for m in apart.probe_masks(gappy)) >= 11 - 2
    # no frames for extra probes: all in one, as without the share
    assert AutoFill(weights=weights, use_network=False, probes=2, seed=1, other_marker_share=0.25,
                    extra_probe_frames=0).probe_copies(gappy) == [first, second]


def test_a_copys_errors_count_for_the_kind_of_the_gap_it_copies(walk):
    """A 100-frame gap in the 343-frame walk: its marker is seen in 71 % of the take, its copy's
    in 42 %. The evidence must still update the real gap's kind, the σ it is blended with."""
    mask = np.zeros(walk.missing.shape, dtype=bool)
    mask[200:300, 5] = True
    gappy = walk.with_positions(apply_mask(walk.positions, mask))
    kind = gap_kind(gappy.missing, 5, 200, 300)
    prior = {"spline": {kind: 50.0, ALL_GAPS: 50.0}, "pca": {kind: 50.0, ALL_GAPS: 50.0}}
    auto = AutoFill(weights=Weights(prior), use_network=False, probes=2, seed=0)
    auto.transform(gappy)
    assert any(copies for copies in auto.probe_copies(gappy))
    inside, at_end = kind + (0,), kind + (1,)
    assert auto._sigma["pca"][inside] < 45.0 and auto._sigma["spline"][inside] < 45.0  # (unmoved: 50)
    # without copies of gaps at an end, their σ is that of the gaps inside, on this take
    assert auto._sigma["pca"][at_end] == auto._sigma["pca"][inside]


def test_a_gaps_own_copies_weigh_on_that_gap_alone(walk):
    """Two 40-frame gaps of the same kind: each copy on its own marker is evidence on its own
    gap's σ (gap_prior), the other gap's unmoved by it."""
    mask = np.zeros(walk.missing.shape, dtype=bool)
    mask[100:140, 5] = True
    mask[200:240, 9] = True
    gappy = walk.with_positions(apply_mask(walk.positions, mask))
    kind = gap_kind(gappy.missing, 5, 100, 140)
    assert gap_kind(gappy.missing, 9, 200, 240) == kind
    prior = {"spline": {kind: 50.0, ALL_GAPS: 50.0}, "pca": {kind: 50.0, ALL_GAPS: 50.0}}
    auto = AutoFill(weights=Weights(prior), use_network=False, probes=2, seed=0, gap_prior=300.0)
    auto.transform(gappy)
    copies = [c for probe in auto.probe_copies(gappy) for c in probe]
    column = {int(p): j for j, p in enumerate(np.flatnonzero(gappy.fillable))}
    for p, a in ((5, 100), (9, 200)):
        own = [c for c in copies if c[0] == c[3] == p and c[4] == a]
        assert own  # each has room on its own marker in the 343 frames
        s_sum, n = auto._gap_evidence["pca"][(column[p], a)]
        assert n == 3 * 40 * len(own) and s_sum > 0
        # that gap's σ: its kind's, pooled with its own copies' squared errors
        expected = np.sqrt((s_sum + 300.0 * 2.0**2) / (n + 300.0))
        assert auto._gap_sigma("pca", column[p], a, 2.0) == pytest.approx(expected)
    assert auto._gap_sigma("pca", column[5], 0, 2.0) == 2.0  # no copies of a gap there
    assert AutoFill(weights=Weights(prior), use_network=False, probes=2)._gap_sigma("pca", 0, 0, 2.0) == 2.0


def test_a_gap_at_one_end_is_probed_at_the_other_and_counted_apart(walk):
    """Filling the first 60 frames of a marker is extrapolation, which a copy inside the take
    (bridged from both sides) would rate too kindly: the copy goes to the take's last 60
    frames, and its evidence updates the σ of gaps at an end, not of those inside."""
    mask = np.zeros(walk.missing.shape, dtype=bool)
    mask[:60, 5] = True
    gappy = walk.with_positions(apply_mask(walk.positions, mask))
    kind = gap_kind(gappy.missing, 5, 0, 60)
    prior = {"pca": {kind: 50.0, ALL_GAPS: 50.0}}
    auto = AutoFill(weights=Weights(prior), use_network=False, probes=2, seed=0)
    auto.transform(gappy)
    assert all(copies == [(5, walk.n_frames - 60, walk.n_frames, 5, 0, 60)] for copies in auto.probe_copies(gappy))
    assert auto._sigma["pca"][kind + (1,)] < 45.0 and auto._sigma["pca"][kind + (0,)] == 50.0
    before = AutoFill(weights=Weights(prior), use_network=False, probes=2, seed=0, edge_probes=False)
    before.transform(gappy)
    assert kind in before._sigma["pca"] and kind + (1,) not in before._sigma["pca"]  # one σ for both


def _one_long_gap(walk, marker):
    """The walk with frames 100-200 of ``marker`` cut, the marker's column and that gap's kind."""
    p = [n.split(":")[-1] for n in walk.labels].index(marker)
    mask = np.zeros(walk.missing.shape, dtype=bool)
    mask[100:200, p] = True
    gappy = walk.with_positions(apply_mask(walk.positions, mask))
    return gappy, p, gap_kind(gappy.missing, p, 100, 200)


def _share_factor(walk, method: str) -> float:
    """(gap length / frames seen)^β of ``_one_long_gap``'s gap: the measures grow with it (MEASURE_SLOPES)."""
    return (100 / (walk.n_frames - 100)) ** MEASURE_SLOPES[method]


def _pooled_weight(measure_cm: float, frames: int, kind_sigma: float, scale: float) -> float:
    """1/σ² of a measure seen over ``frames`` (3 coordinates each) pooled with 300 of the kind's σ."""
    return 1.0 / ((3 * frames * max(scale * measure_cm, 0.05) ** 2 + 300 * kind_sigma**2) / (3 * frames + 300))


def _gap_fills(gappy, p: int, measured: str, other: str):
    """The ``measured`` method fitted on ``gappy`` (its measures read after), and its and
    ``other``'s fill of ``_one_long_gap``'s gap."""
    method = get_method(measured)
    fill = method.fit_transform(gappy).motion.positions[100:200, p]
    return method, fill, get_method(other).fit_transform(gappy).motion.positions[100:200, p]


def _assert_blended(auto: AutoFill, gappy, p: int, weight: float, first: np.ndarray, second: np.ndarray) -> None:
    """``auto`` fills ``_one_long_gap``'s gap as first and second blended by weight : 1."""
    np.testing.assert_allclose(auto.transform(gappy).motion.positions[100:200, p],
                               (weight * first + second) / (weight + 1.0), rtol=1e-9)


def test_a_long_gaps_rigidity_counts_by_the_frames_it_saw(walk):
    """The rigidity measure of a head marker says a few millimetres; seen over the
    243 frames of the walk around the gap it is 729 coordinates of evidence against the 300
    of the rigid σ of that kind of gap, so the blend gives the rigid fill the pooled σ, not
    the measure's alone (which on a short take sees little of the motion)."""
    gappy, p, kind = _one_long_gap(walk, "LFHD")
    sigma = {"rigid": {kind: 10.0}, "pca": {kind: 1.0}}
    rigid, rigid_pos, pca_pos = _gap_fills(gappy, p, "rigid", "pca")
    measure, frames = rigid.rigidity_[(p, 100)] / 10.0, rigid.rigidity_frames_[(p, 100)]
    assert frames == walk.n_frames - 100 and measure < 0.5
    scale = RIGIDITY_SCALE * _share_factor(walk, "rigid")
    pooled = AutoFill(weights=Weights(sigma), use_network=False, probes=0, blend_within=float("inf"),
                      predictability=None)  # PCA's own measure: the test below
    _assert_blended(pooled, gappy, p, _pooled_weight(measure, frames, 10.0, scale), rigid_pos, pca_pos)
    alone = AutoFill(weights=Weights(sigma), use_network=False, probes=0, blend_within=float("inf"),
                     rigidity_pooled=False, predictability=None)
    _assert_blended(alone, gappy, p, 1.0 / max(scale * measure, 0.05) ** 2, rigid_pos, pca_pos)


def test_a_long_gaps_pca_predictability_counts_like_the_rigidity(walk):
    """PCA's estimate of a long gap is weighed by how well the gap's donors predict its marker
    in the take (PCAFill.predictability_), pooled with the PCA σ of that kind of gap by the
    frames the measure saw, as the rigid fill's rigidity is."""
    from mocapfill.fill.auto import PREDICTABILITY_SCALE

    gappy, p, kind = _one_long_gap(walk, "LWRA")
    sigma = {"spline": {kind: 1.0}, "pca": {kind: 1.0}}
    pca, pca_pos, spline_pos = _gap_fills(gappy, p, "pca", "spline")
    measure, frames = pca.predictability_[(p, 100)] / 10.0, pca.predictability_frames_[(p, 100)]
    assert frames > 100 and measure > 0.1  # a wrist from the trunk: centimetres
    w_pca = _pooled_weight(measure, frames, 1.0, PREDICTABILITY_SCALE * _share_factor(walk, "pca"))
    auto = AutoFill(weights=Weights(sigma), use_network=False, probes=0, blend_within=float("inf"))
    _assert_blended(auto, gappy, p, w_pca, pca_pos, spline_pos)
    off = AutoFill(weights=Weights(sigma), use_network=False, probes=0, blend_within=float("inf"), predictability=None)
    _assert_blended(off, gappy, p, 1.0, pca_pos, spline_pos)
    # without the growth with the gap's length against the frames seen: the measure as it is
    flat = AutoFill(weights=Weights(sigma), use_network=False, probes=0, blend_within=float("inf"), measure_slopes={})
    w_flat = _pooled_weight(measure, frames, 1.0, PREDICTABILITY_SCALE)
    assert w_pca > w_flat  # a 100-frame gap against 243 frames seen: the measure shrinks
    _assert_blended(flat, gappy, p, w_flat, pca_pos, spline_pos)


def test_take_probes_move_the_weights_toward_what_works_on_the_take(walk):
    """A method much worse on this take than its prior says loses weight."""
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "r20", 1)))
    prior = {"linear": {ALL_GAPS: 0.5}, "spline": {ALL_GAPS: 0.5}}
    auto = AutoFill(weights=Weights(prior), use_network=False, probes=2)
    auto.transform(gappy)
    assert "linear" not in auto._sigma  # only the methods the default fill runs are candidates
    assert auto._sigma["spline"][ALL_GAPS] != 0.5


def test_shipped_default_fill_fills_everything_and_says_how(walk, tmp_path, capsys):
    weights = shipped_weights()
    assert weights is not None and {"spline", "pca", "rigid"} <= set(weights.sigma)
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "r10", 0)))
    src = tmp_path / "gappy.c3d"
    from mocapfill import write_motion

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
    assert "network: not used" in capsys.readouterr().out


def test_the_progress_bar_counts_every_fill_and_changes_nothing(walk, capsys):
    """Every method fills the take and each probe of it; the bar counts those fills."""
    gappy = walk.with_positions(apply_mask(walk.positions, case_mask(walk, "l3", 0)))
    quiet = AutoFill(use_network=False)
    shown = AutoFill(use_network=False, progress=True)
    a, b = quiet.fit_transform(gappy).motion.positions, shown.fit_transform(gappy).motion.positions
    np.testing.assert_array_equal(a, b)
    fills = len(shown._estimates) * (1 + sum(1 for copies in shown.probe_copies(gappy) if copies))
    assert f" 0/{fills} " in capsys.readouterr().err
