"""``--method woltring``: Woltring's GCV quintic smoothing spline with Nexus's seed rule, on the
shipped take and on paths whose fill is known exactly."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BSpline
from scipy.linalg import solve

from mocapfill import read_motion, sample_path
from mocapfill.fills.results import REASON_EDGE, REASON_METHOD
from mocapfill.fills.woltring import QuinticSmoother, WoltringFill, penalty_gram, seed_sides
from mocapfill.methods import get_method
from mocapfill.motion import Motion


@pytest.fixture(scope="module")
def take() -> Motion:
    return read_motion(sample_path())


def short_gaps(take: Motion, seed: int = 0) -> np.ndarray:
    """Gaps of 5-40 frames in every marker, 40-120 frames apart, none at the take's edges."""
    rng = np.random.default_rng(seed)
    mask = np.zeros((take.n_frames, take.n_points), bool)
    for p in np.flatnonzero(take.fillable):
        a = 0
        while True:
            a += int(rng.integers(40, 120))
            length = int(rng.integers(5, 41))
            if a + length + 40 > take.n_frames:
                break
            mask[a:a + length, p] = True
            a += length
    return mask


def cut(take: Motion, mask: np.ndarray) -> Motion:
    pos = take.positions.copy()
    pos[mask] = np.nan
    return take.with_positions(pos)


def rms(result, take: Motion, mask: np.ndarray) -> float:
    return float(np.sqrt(((result.motion.positions[mask] - take.positions[mask]) ** 2).mean()))


def test_short_gaps_of_a_real_take_are_filled_better_than_by_a_line(take):
    mask = short_gaps(take)
    gappy = cut(take, mask)
    result = get_method("woltring").fit_transform(gappy)
    assert result.method == "woltring" and not result.left
    assert np.array_equal(result.filled, mask)
    linear = get_method("linear").fit_transform(gappy)
    assert rms(result, take, mask) < 0.8 * rms(linear, take, mask)


def test_observed_samples_are_unchanged(take):
    mask = short_gaps(take, seed=1)
    gappy = cut(take, mask)
    before = gappy.positions.copy()
    result = WoltringFill().fit_transform(gappy)
    np.testing.assert_array_equal(gappy.positions, before)
    assert np.array_equal(result.motion.positions[~mask], take.positions[~mask])


def test_a_gap_with_fewer_than_five_valid_frames_on_a_side_is_left_with_a_reason(take):
    pos = take.positions.copy()
    pos[100:110, 3] = np.nan
    pos[113:120, 3] = np.nan  # 3 valid frames between the two: Nexus rejects both
    pos[200:210, 3] = np.nan  # 5 frames after it: the minimum, accepted
    pos[215:230, 3] = np.nan
    result = WoltringFill().fit_transform(take.with_positions(pos))
    nexus = "fewer than 5 valid frames on a side (Nexus's rule: gap/2 + 5, at least 5)"
    assert [(lg.gap.point, lg.gap.start, lg.reason) for lg in result.left] == [(3, 100, nexus), (3, 113, nexus)]
    assert REASON_METHOD not in {lg.reason for lg in result.left}
    assert result.filled[200:210, 3].all() and result.filled[215:230, 3].all()
    assert result.notes == ()  # the reasons say it
    assert WoltringFill(min_seed=3).fit_transform(take.with_positions(pos)).n_filled == 10 + 7 + 10 + 15
    # the reason has the fill's own numbers
    own = WoltringFill(min_seed=8).fit_transform(take.with_positions(pos))
    assert {lg.reason for lg in own.left} == {
        "fewer than 8 valid frames on a side (the seed rule: gap/2 + 8, at least 8; Nexus: gap/2 + 5, at least 5)"}
    assert {lg.gap.start for lg in own.left} == {100, 113, 200, 215}  # 5 frames between: fewer than 8


def test_the_command_line_summary_gives_the_reason(take, tmp_path, capsys):
    from mocapfill import write_motion
    from mocapfill.cli.main import main

    part = take.frames(0, 150)
    pos = part.positions.copy()
    pos[100:110, 3] = np.nan
    pos[113:120, 3] = np.nan
    write_motion(part.with_positions(pos), tmp_path / "walk.c3d")
    assert main(["fill", str(tmp_path / "walk.c3d"), "-o", str(tmp_path / "out.c3d"), "--method", "woltring"]) == 0
    out = capsys.readouterr().out
    nexus = "fewer than 5 valid frames on a side (Nexus's rule: gap/2 + 5, at least 5)"
    assert f"left 2 gaps unfilled: 2 {nexus}" in out
    assert f"frames {part.first_frame + 100}-{part.first_frame + 109} (10 frames, " in out
    assert out.count(nexus) == 3 and "could not fill" not in out


def test_the_seed_is_half_the_gap_plus_five_frames_each_side(take):
    pos = take.positions.copy()
    pos[200:220, 7] = np.nan  # 20 frames: 15 each side, frames 185-199 and 220-234
    base = WoltringFill().fit_transform(take.with_positions(pos)).motion.positions[200:220, 7]
    outside = pos.copy()
    outside[184, 7] += 50.0
    outside[235, 7] -= 50.0
    np.testing.assert_array_equal(WoltringFill().fit_transform(take.with_positions(outside)).motion.positions[200:220, 7],
                                  base)
    inside = pos.copy()
    inside[185, 7] += 50.0
    assert not np.allclose(WoltringFill().fit_transform(take.with_positions(inside)).motion.positions[200:220, 7], base)
    assert seed_sides(~np.isnan(pos[:, 7, 0]), 200, 220) == (15, 15)
    assert seed_sides(~np.isnan(pos[:, 7, 0]), 200, 220, min_seed=5, seed_ratio=1.0) == (25, 25)


def test_gaps_at_the_take_edges_are_left_even_when_edges_say_fill(take):
    pos = take.positions.copy()
    pos[:12, 2] = np.nan
    pos[-7:, 4] = np.nan
    for edges in ("leave", "fill"):
        result = WoltringFill(edges=edges).fit_transform(take.with_positions(pos))
        assert [(lg.gap.point, lg.reason) for lg in result.left] == [(2, REASON_EDGE), (4, REASON_EDGE)]
        assert result.notes == ()  # the edge's reason says it: no note of short seeds
    assert WoltringFill(edges="hold").fit_transform(take.with_positions(pos)).n_filled == 19


def test_a_quadratic_path_is_filled_exactly():
    """A quintic smoothing spline penalises the third derivative only: a quadratic costs
    nothing and fits the seed exactly, so it is the fill whatever λ GCV picks."""
    t = np.arange(300.0)
    path = np.stack([0.02 * t**2 - 3 * t + 400, -0.01 * t**2 + 2 * t - 100, 5 * t + 900], axis=1)
    pos = np.repeat(path[:, None], 2, axis=1)
    pos[100:130, 0] = np.nan
    pos[200:205, 1] = np.nan
    result = WoltringFill().fit_transform(Motion(pos, ("A", "B"), rate=100.0))
    np.testing.assert_allclose(result.motion.positions[100:130, 0], path[100:130], atol=1e-6)
    np.testing.assert_allclose(result.motion.positions[200:205, 1], path[200:205], atol=1e-6)


def test_it_is_the_natural_quintic_smoothing_spline():
    """The Demmler-Reinsch solution is (BᵀB + λP)⁻¹ Bᵀy solved directly; at λ → 0 it
    interpolates; and it is natural: its third and fourth derivatives vanish at the seed's ends."""
    x = np.r_[np.arange(15.0), np.arange(45.0, 60.0)]
    y = np.stack([np.sin(x / 7) * 80, np.cos(x / 11) * 50, 0.001 * x**3], axis=1)
    smoother = QuinticSmoother(x)
    b = BSpline.design_matrix(x, smoother.knots, 5).toarray()
    p = penalty_gram(smoother.knots)
    for lam in (1e-2, 1.0, 1e2):
        direct = BSpline(smoother.knots, solve(b.T @ b + lam * p, b.T @ y, assume_a="pos"), 5)
        query = np.linspace(0, 59, 120)
        np.testing.assert_allclose(smoother.spline(y, lam)(query), direct(query), atol=1e-7)
    interpolating = smoother.spline(y, 1e-10)
    np.testing.assert_allclose(interpolating(x), y, atol=1e-5)
    for lam in (1e-10, 1.0):
        s = smoother.spline(y, lam)
        for order in (3, 4):
            np.testing.assert_allclose(s.derivative(order)(x[[0, -1]]), 0, atol=1e-8)


def test_gcv_smooths_noisier_data_more():
    x = np.r_[np.arange(20.0), np.arange(50.0, 70.0)]
    clean = np.stack([np.sin(x / 9) * 60, np.cos(x / 13) * 40, x], axis=1)
    smoother = QuinticSmoother(x)
    rng = np.random.default_rng(0)
    noise = rng.normal(0, 1, clean.shape)
    chosen = [smoother.choose(clean + sd * noise) for sd in (0.01, 0.3, 3.0)]
    assert chosen[0] < chosen[1] < chosen[2]
    assert smoother.trace(chosen[0]) > smoother.trace(chosen[2])


def test_the_fill_is_deterministic_and_does_not_depend_on_the_labs_axes(take):
    mask = short_gaps(take, seed=2)
    gappy = cut(take, mask)
    first = WoltringFill().fit_transform(gappy)
    again = WoltringFill().fit_transform(gappy)
    np.testing.assert_array_equal(first.motion.positions, again.motion.positions)
    assert first.left == again.left
    a = 0.7
    turn = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    turned = WoltringFill().fit_transform(gappy.with_positions(gappy.positions @ turn.T))
    np.testing.assert_allclose(turned.motion.positions[mask], (first.motion.positions @ turn.T)[mask], atol=1e-6)
