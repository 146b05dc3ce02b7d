"""The default fill's distance constraints: a filled marker is drawn to where its seen
neighbours' distances put it, as far as its σ allows, and nothing else moves."""

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.corruption import apply_mask, long_gap
from mocapfill.evaluation.cases import case_mask
from mocapfill.ensemble.auto import AutoFill
from mocapfill.ensemble.blend import blend
from mocapfill.ensemble.constraints import constrain


def constrain_take(gappy, estimate, sigma, **kw):
    """``constrain`` on a take's arrays: the estimate's finite samples moved, the rest NaN."""
    t, p = np.nonzero(np.isfinite(estimate).all(axis=2))
    out = np.full_like(estimate, np.nan)
    out[t, p] = constrain(gappy, t, p, estimate[t, p], sigma[t, p], **kw)
    return out


@pytest.fixture(scope="module")
def walk(data):
    return read_motion(data / "c3d/cmu41/02_01.c3d")


def test_a_displaced_estimate_is_drawn_back_by_its_seen_neighbours(walk):
    truth = walk.positions * walk.scale_to_mm()
    p = walk.labels.index("LFHD") if "LFHD" in walk.labels else 23  # a head marker: a rigid segment
    mask = long_gap(walk.n_frames, walk.n_points, [p], 100, 130)
    gappy = apply_mask(truth, mask)
    estimate = np.full_like(truth, np.nan)
    estimate[100:130, p] = truth[100:130, p] + [30.0, -20.0, 10.0]  # 38 mm off
    sigma = np.full(mask.shape, np.nan)
    sigma[100:130, p] = 60.0
    out = constrain_take(gappy, estimate, sigma)
    before = np.linalg.norm(estimate[100:130, p] - truth[100:130, p], axis=1).mean()
    after = np.linalg.norm(out[100:130, p] - truth[100:130, p], axis=1).mean()
    assert after < before / 3
    untouched = ~mask
    np.testing.assert_array_equal(np.isnan(out[untouched]), np.isnan(estimate[untouched]))
    assert out is not estimate and np.isfinite(estimate[100:130, p]).all()
    sure = constrain_take(gappy, estimate, np.where(np.isfinite(sigma), 0.1, np.nan))  # a σ of 0.1 mm: kept
    np.testing.assert_allclose(sure[100:130, p], estimate[100:130, p], atol=1.0)


def test_samples_without_a_sigma_or_observed_are_left_as_they_are(walk):
    truth = walk.positions * walk.scale_to_mm()
    mask = long_gap(walk.n_frames, walk.n_points, [3], 50, 60)
    gappy = apply_mask(truth, mask)
    estimate = np.where(mask[..., None], truth + 25.0, np.nan)
    out = constrain_take(gappy, estimate, np.full(mask.shape, np.nan))
    np.testing.assert_array_equal(out, estimate)


def test_the_constraints_take_the_default_fill_closer_on_real_random_gaps(walk):
    mask = case_mask(walk, "r30", 2)
    estimates = AutoFill(network=None).estimate(walk.with_positions(apply_mask(walk.positions, mask)))
    errors = {}
    for on in (False, True):
        filled = blend(estimates, AutoFill().blend_model(), edges="fill", constrained=on).motion
        errors[on] = np.sqrt(np.nanmean((filled.positions[mask] - walk.positions[mask]) ** 2))
    assert errors[True] < 0.9 * errors[False], errors


def test_the_result_is_the_same_on_one_process_or_several(data):
    take = read_motion(data / "c3d/cmu41/85_12.c3d").frames(0, 2400)
    truth = take.positions * take.scale_to_mm()
    mask = case_mask(take, "r20", 0)
    assert mask.sum() > 2 * 8192  # several chunks
    estimate = np.where(mask[..., None], truth + np.random.default_rng(1).normal(0, 15, truth.shape), np.nan)
    sigma = np.where(mask, 20.0, np.nan)
    gappy = apply_mask(truth, mask)
    np.testing.assert_array_equal(constrain_take(gappy, estimate, sigma, jobs=1),
                                  constrain_take(gappy, estimate, sigma, jobs=2))


def test_positions_in_metres_are_taken_to_mm_by_the_scale(walk):
    truth = walk.positions * walk.scale_to_mm()
    mask = long_gap(walk.n_frames, walk.n_points, [5], 100, 130)
    gappy = apply_mask(truth, mask)
    t, p = np.nonzero(mask)
    estimate = truth[t, p] + [20.0, 0.0, -15.0]
    sigma = np.full(t.size, 40.0)
    in_mm = constrain(gappy, t, p, estimate, sigma)
    np.testing.assert_allclose(constrain(gappy / 1000.0, t, p, estimate, sigma, scale=1000.0), in_mm, atol=1e-3)
    assert np.abs(in_mm - estimate).max() > 1.0  # it did move them


def test_a_sample_whose_system_is_singular_does_not_stop_the_others():
    """A damaged take: one filled sample's σ is so wide (10⁶ mm) that its 3x3 system in float32 is
    its partners' alone, and they lie on one line through it, so the system is singular. That
    sample is not moved; another sample solved with it moves as it does alone."""
    frames = 40
    line = np.ones(3) / np.sqrt(3.0)
    bent = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])
    pos = np.zeros((frames, 4, 3))  # marker 0 at the origin, its partners 100, 200, 300 mm from it
    pos[:20, 1:] = [100 * line, 200 * line, 300 * line]  # frames 0-19: on a line through it
    pos[20:, 1:] = [100 * bent[0], 200 * bent[1], 300 * bent[2]]  # frames 20-39: not
    pos[[10, 30], 0] = np.nan
    estimates = np.array([-10 * line, [30.0, 0.0, 0.0]])  # frame 10's on the line, frame 30's 30 mm off
    sigma = np.array([1e6, 20.0])
    together = constrain(pos, np.array([10, 30]), np.array([0, 0]), estimates, sigma)
    alone = constrain(pos, np.array([30]), np.array([0]), estimates[1:], sigma[1:])
    assert np.array_equal(together[0], estimates[0])
    assert np.linalg.norm(alone[0]) < 25.0  # drawn towards the origin
    np.testing.assert_array_equal(together[1], alone[0])
