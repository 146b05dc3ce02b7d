"""Fill invariants, for every method, on crops of real takes with random gaps (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mocapfill import read_motion
from mocapfill.corruption import apply_mask, random_gaps
from mocapfill.methods import METHODS, get_method

TAKES = ("c3d/cmu41/02_01.c3d", "c3d/hdm05/HDM_dg_06-03_03_120.c3d", "c3d/real-gaps/PiG_Motion3_FF.c3d")


@pytest.fixture(scope="module")
def takes(data):
    return [read_motion(data / rel) for rel in TAKES]


gappy_case = st.fixed_dictionaries({
    "take": st.integers(0, len(TAKES) - 1),
    "start": st.integers(0, 150),
    "length": st.integers(1, 160),
    "n_points": st.integers(1, 20),
    "rate": st.floats(0.0, 0.6),
    "mean_length": st.floats(1.0, 40.0),
    "seed": st.integers(0, 2**31 - 1),
})


def build(takes, case):
    take = takes[case["take"]]
    rng = np.random.default_rng(case["seed"])
    points = np.sort(rng.choice(take.n_points, size=min(case["n_points"], take.n_points), replace=False))
    stop = min(take.n_frames, case["start"] + case["length"])
    m = take.frames(min(case["start"], stop - 1), stop).select(points)
    mask = random_gaps(m.n_frames, m.n_points, case["rate"], rng, mean_length=case["mean_length"],
                       sd_length=case["mean_length"] / 2, eligible=~m.missing)
    return m.with_positions(apply_mask(m.positions, mask))


def make(method):
    if method == "auto":
        from mocapfill.ensemble.auto import AutoFill

        return AutoFill(network=None)
    return get_method(method)


@pytest.mark.parametrize("method", list(METHODS) + ["auto"])
@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=gappy_case)
def test_fill_invariants(takes, method, case):
    m = build(takes, case)
    result = make(method).fit_transform(m)
    out = result.motion
    # shape, labels, kinds, rate and units are kept
    assert out.positions.shape == m.positions.shape
    assert (out.labels, out.kinds, out.rate, out.units) == (m.labels, m.kinds, m.rate, m.units)
    # observed samples are unchanged, bit for bit
    observed = ~m.missing
    np.testing.assert_array_equal(out.positions[observed], m.positions[observed])
    # `filled` is exactly the samples that were missing and now are not; fills are finite
    np.testing.assert_array_equal(result.filled, m.missing & ~out.missing)
    assert np.isfinite(out.positions[result.filled]).all()
    # only fillable points are touched
    assert not result.filled[:, ~m.fillable].any()
    # every sample still missing in a fillable point is in a gap reported as left, with a reason
    explained = np.zeros(m.missing.shape, dtype=bool)
    for lg in result.left:
        assert lg.reason
        explained[lg.gap.start:lg.gap.stop, lg.gap.point] = True
    assert not (out.missing & m.fillable[None, :] & ~explained).any()
    # deterministic
    again = make(method).fit_transform(m)
    np.testing.assert_array_equal(again.motion.positions, out.positions)


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=gappy_case)
def test_probe_copies_lie_on_observed_samples_and_spare_the_markers_seen(takes, case):
    """Whatever the gaps: each probe's copies lie whole on observed samples of a fillable
    marker with an observed frame either side, never two on one marker's frames, and the
    copies on other markers take at most the share of the markers seen at any frame (with
    room for as many extra probes as it takes)."""
    from mocapfill.ensemble.probes import ProbeSettings, probe_copies

    m = build(takes, case)
    settings = ProbeSettings(seed=case["seed"] % 1000, extra_probe_frames=10**9)
    probes = probe_copies(m, settings)
    observed = ~m.missing & m.fillable[None, :]
    cap = np.maximum(1, np.floor(settings.other_marker_share * observed.sum(axis=1)))
    for copies in probes:
        taken = np.zeros(m.missing.shape, dtype=int)
        crowd = np.zeros(m.n_frames, dtype=int)
        for c in copies:
            (p, a0, b0), q, a, b = c.source, c.point, c.start, c.stop
            assert 0 <= a < b <= m.n_frames and b - a == b0 - a0 and m.missing[a0:b0, p].all()
            assert observed[max(0, a - 1):min(m.n_frames, b + 1), q].all()
            taken[a:b, q] += 1
            crowd[a:b] += q != p
        assert taken.max(initial=0) <= 1 and (crowd <= cap).all()
    n_other = sum(not c.on_own_marker for copies in probes for c in copies)
    assert len(probes) <= settings.probes + n_other  # an extra probe only for copies that need one
