"""The model-averaging fill after Tits et al. 2018 (``fills.averaging``): what its models learn
from the whole take, and where it is expected to win."""

import numpy as np

from mocapfill import read_motion
from mocapfill.evaluation.cases import case_mask
from mocapfill.evaluation.runner import score_fill
from mocapfill.methods import get_method
from mocapfill.motion import Motion


def turning(body: np.ndarray, turns: float) -> np.ndarray:
    """(frames, points, 3) ``body`` turning about z by ``turns`` radians and drifting 0.5 m."""
    n = body.shape[0]
    angles = np.linspace(0, turns, n)
    c, s = np.cos(angles), np.sin(angles)
    rot = np.zeros((n, 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -s, s, c, 1
    return np.einsum("fij,fpj->fpi", rot, body) + np.linspace(0, 500, n)[:, None, None]


def gap_rmse(truth: np.ndarray, p: int, a: int, b: int, method: str = "pma", **params) -> float:
    """RMSE (mm) of ``method``'s fill of point p over frames [a, b) cut from ``truth`` (a 100 Hz take)."""
    gappy = truth.copy()
    gappy[a:b, p] = np.nan
    take = Motion(gappy, tuple("ABCDEFGH"[:truth.shape[1]]), rate=100)
    result = get_method(method, **params).fit_transform(take)
    assert result.filled[a:b, p].all()
    return float(np.sqrt(np.mean((result.motion.positions[a:b, p] - truth[a:b, p]) ** 2)))


def test_exact_on_a_rigid_body_over_a_long_gap():
    """Every model it averages is exact where the marker rides rigidly with its references."""
    body = np.tile(np.random.default_rng(0).normal(size=(5, 3)) * 100, (400, 1, 1))
    assert gap_rmse(turning(body, 3), 2, 100, 300) < 1e-3


def test_a_marker_that_moves_with_its_references_shape_is_followed_through_the_gap():
    """A marker and a reference slide together (8 mm, one cycle a second): over a gap of one
    cycle, the regressions learned from the rest of the take follow the slide, which
    interpolating the marker's place between the gap's ends misses."""
    n = 600
    slide = 8.0 * np.sin(2 * np.pi * np.arange(n) / 100.0)[:, None]
    body = np.tile(np.array([[0, 0, 0], [120, 0, 0], [0, 110, 0], [60, 60, 90], [80, 40, 40.0]]), (n, 1, 1))
    body[:, 2] += slide * np.array([1.0, 0, 0])  # a reference whose place among the others slides
    body[:, 4] += slide * np.array([0, 0.6, 0.8])  # the marker, sliding another way
    truth = turning(body, 2)
    interpolated = gap_rmse(truth, 4, 250, 350, "rigid", shape_kernel=None)  # the place at the ends
    assert interpolated > 3.0  # mm: the slide is there to miss
    assert gap_rmse(truth, 4, 250, 350) < interpolated / 2


def test_gap_without_three_references_is_left():
    """Three references seen through the gap are needed; with two the gap is left, with a reason."""
    t = np.linspace(0, 1, 60)[:, None]
    pos = np.stack([np.hstack([t, t * 0, t * 0]), np.hstack([100 + t, t * 0, t * 0]),
                    np.hstack([t, 100 + t, t * 0])], 1) * 10
    pos[20:30, 0] = np.nan
    result = get_method("pma").fit_transform(Motion(pos, ("A", "B", "C"), rate=60))
    assert result.filled.sum() == 0 and [lg.gap.point for lg in result.left] == [0]


def test_beats_interpolation_and_pca_on_a_long_gap_of_three_markers(data):
    """Section 6.3's case on a real take: three markers gone for 5 s, the other markers seen.
    Learning each marker's place from the whole take beats interpolating it, and the windowed
    PCA too (85_12, seed 0: linear 38.8, pca 1.17, pma 0.87 cm)."""
    truth = read_motion(data / "c3d/cmu41/85_12.c3d")
    mask = case_mask(truth, "l3", 0)
    err = {m: score_fill(get_method(m), truth, mask).rmse_cm for m in ("linear", "pca", "pma")}
    assert err["pma"] < err["linear"] / 10
    assert err["pma"] < err["pca"]


def test_its_measure_tells_references_on_the_markers_segment_from_others(data):
    """The measure the default fill weighs the estimate by: on a real take, how far a marker's
    place strays from what its references' shape predicts is small for a marker on a segment
    with three others (the head) and larger for a hand marker (its references span the wrist)."""
    take = read_motion(data / "c3d/cmu41/85_12.c3d")
    pos = take.positions.copy()
    head, finger = take.index_of(["LFHD"])[0], take.index_of(["LFIN"])[0]
    pos[1000:1600, [head, finger]] = np.nan
    measures = get_method("pma").fit_transform(take.with_positions(pos)).measures
    fit = {p: measures[(p, 1000)]["fit_mm"] for p in (head, finger)}
    assert measures[(head, 1000)]["fit_frames"] > 500
    assert fit[head] < 5.0 and fit[finger] > 2 * fit[head]


def test_as_the_default_fills_member_it_fills_the_long_gaps_only(data):
    """``long_gaps_only`` (the default fill's member): the gaps shorter than ``fills.kinds``' long
    ones are left, with a reason, and the long ones filled as without it."""
    from mocapfill.fills.kinds import GAP_KINDS

    take = read_motion(data / "c3d/cmu41/02_01.c3d")
    pos = take.positions.copy()
    long_frames = GAP_KINDS.long_frames(take.rate)
    pos[100:100 + long_frames, 5] = np.nan
    pos[150:150 + long_frames - 1, 9] = np.nan
    gappy = take.with_positions(pos)
    every = get_method("pma").fit_transform(gappy)
    long_only = get_method("pma", long_gaps_only=True).fit_transform(gappy)
    assert every.filled[100:100 + long_frames, 5].all() and every.filled[150:150 + long_frames - 1, 9].all()
    assert long_only.filled[100:100 + long_frames, 5].all() and not long_only.filled[:, 9].any()
    np.testing.assert_array_equal(long_only.motion.positions[:, 5], every.motion.positions[:, 5])
    assert [lg.gap.point for lg in long_only.left] == [9]


def test_its_quadratic_regression_does_not_extrapolate_beyond_the_shapes_seen(data):
    """85_02's 5 s gap of 30 markers covers most of its 810 frames: many markers' references are
    far from them, and the gap's shapes lie outside those seen. Read beyond them, the quadratic
    regression had put the fill 86 cm off (mean of seeds 0-2); clipped to them, 9.65."""
    truth = read_motion(data / "c3d/cmu41/85_02.c3d")
    err = [score_fill(get_method("pma"), truth, case_mask(truth, "l30", seed)).rmse_cm for seed in (0, 1, 2)]
    assert np.mean(err) < 15.0
