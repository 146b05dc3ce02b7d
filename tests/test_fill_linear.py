import numpy as np

from mocapfill import read_motion
from mocapfill.methods import get_method
from mocapfill.fills.results import REASON_EDGE, REASON_NEVER_OBSERVED, REASON_TOO_LONG
from mocapfill.motion import Motion


def toy():
    t = np.arange(10, dtype=float)
    pos = np.stack([np.stack([t, 2 * t, 3 * t], 1), np.stack([t, t, t], 1) + 5], 1)
    return Motion(pos, ("A", "B"), rate=10.0)


def test_linear_fills_interior_gaps_exactly_on_a_line():
    m = toy()
    pos = m.positions.copy()
    pos[3:6, 0] = np.nan
    r = get_method("linear").fit_transform(m.with_positions(pos))
    np.testing.assert_allclose(r.motion.positions, m.positions)
    assert r.filled[3:6, 0].all() and r.filled.sum() == 3 and not r.left


def test_edges_left_or_held():
    m = toy()
    pos = m.positions.copy()
    pos[:2, 1] = np.nan
    pos[8:, 0] = np.nan
    r = get_method("linear").fit_transform(m.with_positions(pos))
    assert {lg.reason for lg in r.left} == {REASON_EDGE} and len(r.left) == 2
    assert np.isnan(r.motion.positions[:2, 1]).all()
    h = get_method("linear", edges="hold").fit_transform(m.with_positions(pos))
    assert not h.left
    np.testing.assert_array_equal(h.motion.positions[:2, 1], np.repeat(pos[2:3, 1], 2, 0))


def test_max_gap_and_never_observed():
    m = toy()
    pos = m.positions.copy()
    pos[2:7, 0] = np.nan  # 5 frames = 0.5 s
    pos[:, 1] = np.nan
    r = get_method("linear", max_gap=0.4).fit_transform(m.with_positions(pos))
    reasons = {lg.gap.point: lg.reason for lg in r.left}
    assert reasons == {0: REASON_TOO_LONG, 1: REASON_NEVER_OBSERVED}
    assert r.filled.sum() == 0
    r = get_method("linear", max_gap=0.5).fit_transform(m.with_positions(pos))
    assert r.filled[2:7, 0].all()


def test_observed_samples_unchanged_on_a_real_take(data):
    m = read_motion(data / "c3d/real-gaps/numediart_03_rolling.c3d")
    r = get_method("linear").fit_transform(m)
    obs = ~m.missing
    np.testing.assert_array_equal(r.motion.positions[obs], m.positions[obs])
    assert (r.filled <= m.missing).all()
    assert not np.isnan(r.motion.positions[r.filled]).any()
    # deterministic
    r2 = get_method("linear").fit_transform(m)
    np.testing.assert_array_equal(r.motion.positions, r2.motion.positions)
