"""Invariants of every fill method on real takes, and where each is expected to win."""

import numpy as np
import pytest

from mocapfill import read_motion, sample_path
from mocapfill.evaluation.cases import case_mask
from mocapfill.corruption import apply_mask, long_gap, random_gaps
from mocapfill.evaluation.runner import score_fill
from mocapfill.methods import METHODS, get_method


@pytest.fixture(scope="module")
def walk(data):
    return read_motion(data / "c3d/cmu41/02_01.c3d")


@pytest.fixture(scope="module")
def hdm(data):
    return read_motion(data / "c3d/hdm05/HDM_dg_06-03_03_120.c3d")


def corrupted_take(truth, seed=0):
    """Random gaps plus several markers missing at once, at both edges and mid-take."""
    mask = case_mask(truth, "r20", seed)
    idx = truth.index_of(["LELB", "LWRA", "LWRB", "LFIN"])
    mask |= long_gap(truth.n_frames, truth.n_points, idx, 100, 60)
    mask |= long_gap(truth.n_frames, truth.n_points, truth.index_of(["RKNE"]), 0, 15)
    mask |= long_gap(truth.n_frames, truth.n_points, truth.index_of(["LKNE"]), truth.n_frames - 12, 12)
    return truth.with_positions(apply_mask(truth.positions, mask)), mask


@pytest.mark.parametrize("name", list(METHODS))
def test_invariants_on_a_real_take(walk, name):
    corrupted, mask = corrupted_take(walk)
    result = get_method(name).fit_transform(corrupted)
    observed = ~corrupted.missing
    np.testing.assert_array_equal(result.motion.positions[observed], corrupted.positions[observed])
    assert (result.filled <= corrupted.missing).all()  # only gaps are filled
    assert np.isfinite(result.motion.positions[result.filled]).all()
    assert np.isnan(result.motion.positions[corrupted.missing & ~result.filled]).all()
    assert result.motion.labels == walk.labels and result.motion.positions.shape == walk.positions.shape
    # every gap is filled whole or reported
    from mocapfill.gaps import find_gaps

    left = {(lg.gap.point, lg.gap.start) for lg in result.left}
    for g in find_gaps(corrupted.missing):
        whole = result.filled[g.start:g.stop, g.point]
        assert whole.all() or (not whole.any() and (g.point, g.start) in left)
    again = get_method(name).fit_transform(corrupted)
    np.testing.assert_array_equal(again.motion.positions, result.motion.positions)
    assert result.filled.sum() > 0.4 * meant_for(name, corrupted.missing, walk.rate).sum()


def meant_for(name, missing, rate):
    """The samples of ``missing`` a method sets out to fill: the self-similarity fill fills long
    gaps only (fills.kinds), the others every gap."""
    if name != "similar":
        return missing
    from mocapfill.fills.kinds import GAP_KINDS
    from mocapfill.gaps import gap_arrays, runs_mask

    p, a, b = gap_arrays(missing)
    long = b - a >= GAP_KINDS.long_frames(rate)
    return runs_mask(missing.shape, p[long], a[long], b[long])


@pytest.mark.parametrize("name", list(METHODS))
def test_unlabelled_copies_are_never_read_or_filled(hdm, name):
    """HDM05's *0 *1 *2 copy labelled markers: a fill that read them would see the truth."""
    truth = hdm
    copies = [i for i, k in enumerate(truth.kinds) if k == "unlabelled"]
    assert len(copies) == 3
    mask = case_mask(truth, "l3", 0)
    corrupted = truth.with_positions(apply_mask(truth.positions, mask))
    shifted = corrupted.positions.copy()
    shifted[:, copies] += 1000.0  # if a method used the copies, its fill would change
    a = get_method(name).fit_transform(corrupted)
    b = get_method(name).fit_transform(corrupted.with_positions(shifted))
    np.testing.assert_array_equal(a.filled, b.filled)
    np.testing.assert_allclose(a.motion.positions[a.filled], b.motion.positions[b.filled])
    assert not a.filled[:, copies].any()


def test_never_observed_marker_is_reported(walk):
    pos = walk.positions.copy()
    pos[:, 5] = np.nan
    for name in METHODS:
        r = get_method(name).fit_transform(walk.with_positions(pos))
        assert not r.filled[:, 5].any()
        assert any(lg.gap.point == 5 and "never observed" in lg.reason for lg in r.left)


def test_long_gap_models_beat_interpolation(data):
    """Section 6.3's point on a real take: over a long gap, the fills that use other markers
    (rigid, pca, kalman) beat interpolation from the marker's own ends."""
    truth = read_motion(data / "c3d/cmu41/85_12.c3d").frames(0, 1200)
    mask = case_mask(truth, "l3", 0)
    err = {m: score_fill(get_method(m), truth, mask).rmse_cm for m in ("linear", "rigid", "pca", "kalman")}
    assert err["rigid"] < err["linear"] / 3
    assert err["pca"] < err["linear"] / 2
    assert err["kalman"] < err["linear"]


def test_spline_beats_linear_on_short_gaps(data):
    truth = read_motion(data / "c3d/cmu41/85_12.c3d").frames(0, 1200)
    mask = case_mask(truth, "r10", 1)
    lin = score_fill(get_method("linear"), truth, mask)
    spl = score_fill(get_method("spline"), truth, mask)
    assert spl.rmse_cm < lin.rmse_cm


def test_rigid_needs_three_rigid_donors():
    """Three points moving apart are no rigid body: nothing is filled."""
    from mocapfill.motion import Motion

    t = np.linspace(0, 1, 50)[:, None]
    pos = np.stack([np.hstack([t * 0, t * 0, t * 0]), np.hstack([100 + 500 * t, t * 0, t * 0]),
                    np.hstack([t * 0, 100 + 400 * t, t * 0]), np.hstack([t * 0, t * 0, 100 + 300 * t])], 1)
    pos[20:30, 0] = np.nan
    r = get_method("rigid").fit_transform(Motion(pos, ("A", "B", "C", "D"), rate=50))
    assert r.filled.sum() == 0 and r.left


def _turning(body: np.ndarray, n_frames: int, turns: float, drift: float = 500.0) -> np.ndarray:
    """(frames, points, 3): ``body`` (points, 3), or (frames, points, 3), turning about z by
    ``turns`` radians and drifting by ``drift`` mm along every axis."""
    angles = np.linspace(0, turns, n_frames)
    rot = np.stack([np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]) for a in angles])
    local = np.broadcast_to(body, (n_frames,) + body.shape[-2:])
    return np.einsum("fij,fpj->fpi", rot, local) + np.linspace(0, drift, n_frames)[:, None, None]


def _rigid_gap_errors(pos: np.ndarray, p: int, a: int, b: int, **settings: dict) -> dict[str, float]:
    """RMSE (mm) over frames [a, b) of point p, cut from ``pos`` (a 100 Hz take of points A, B,
    ...), of the rigid fill with each of ``settings`` (name -> RigidFill keywords)."""
    from mocapfill.fills.rigid import RigidFill
    from mocapfill.motion import Motion

    gappy = pos.copy()
    gappy[a:b, p] = np.nan
    take = Motion(gappy, tuple("ABCDEFGH"[:pos.shape[1]]), rate=100)
    return {name: float(np.sqrt(np.mean((RigidFill(**kw).fit_transform(take).motion.positions[a:b, p] - pos[a:b, p]) ** 2)))
            for name, kw in settings.items()}


def test_rigid_is_exact_on_a_rigid_body():
    from mocapfill.motion import Motion

    pos = _turning(np.random.default_rng(0).normal(size=(5, 3)) * 100, 80, 2)
    gappy = pos.copy()
    gappy[30:50, 2] = np.nan
    r = get_method("rigid").fit_transform(Motion(gappy, tuple("ABCDE"), rate=100))
    np.testing.assert_allclose(r.motion.positions, pos, atol=1e-6)


def test_rigid_fill_is_exact_on_a_rigid_body_over_a_long_gap():
    """On a long gap the marker's place among its donors comes from the frames it is seen in;
    on a rigid body that place never changes, so the fill stays exact."""
    from mocapfill.fills.rigid import RigidFill
    from mocapfill.motion import Motion

    pos = _turning(np.random.default_rng(0).normal(size=(5, 3)) * 100, 300, 3)
    gappy = pos.copy()
    gappy[100:220, 2] = np.nan
    r = RigidFill().fit_transform(Motion(gappy, tuple("ABCDE"), rate=100))
    np.testing.assert_allclose(r.motion.positions, pos, atol=1e-6)


def test_rigid_fill_places_the_marker_where_its_donors_were_shaped_alike():
    """A marker and one donor slide on the skin with the same rhythm (8 mm): over a gap of one
    full cycle, the place interpolated between the gap's ends misses the slide, the place
    taken from the seen frames with the same donor shape follows it."""
    n = 600
    slide = 8.0 * np.sin(2 * np.pi * np.arange(n) / 100.0)[:, None]
    body = np.tile(np.array([[0, 0, 0], [120, 0, 0], [0, 110, 0], [60, 60, 90], [80, 40, 40.0]]), (n, 1, 1))
    body[:, 3] += slide * np.array([1.0, 0, 0])  # the sliding donor
    body[:, 4] += slide * np.array([0, 0.6, 0.8])  # the marker, sliding another way
    errors = _rigid_gap_errors(_turning(body, n, 2), 4, 250, 350, interpolated={"shape_kernel": None}, shaped={})
    assert errors["interpolated"] > 3.0  # mm: the slide is there to miss
    assert errors["shaped"] < errors["interpolated"] / 5


def test_joining_all_gaps_at_once_equals_joining_each(data):
    """The vectorised join of whole-take models gives what the per-gap join gives, edges included."""
    from mocapfill.fills.continuity import join_gap_ends, match_gap_ends
    from mocapfill.gaps import runs

    truth = read_motion(data / "c3d/cmu41/02_01.c3d")
    rng = np.random.default_rng(5)
    mask = random_gaps(truth.n_frames, truth.n_points, 0.3, rng)
    mask[:15, 0] = True  # a gap at the start
    mask[-9:, 1] = True  # and at the end
    observed = apply_mask(truth.positions, mask)
    estimate = truth.positions + rng.normal(0, 5, truth.positions.shape)
    estimate[100:103, 5] = np.nan  # an estimate with a hole of its own
    joined = join_gap_ends(estimate, observed, mask)
    for p in range(truth.n_points):
        for a, b in runs(mask[:, p]):
            np.testing.assert_allclose(joined[a:b, p], match_gap_ends(estimate[:, p], observed[:, p], a, b))
    np.testing.assert_array_equal(joined[~mask], estimate[~mask])


def test_rigidity_error_tells_a_rigid_body_from_markers_across_joints(data):
    """The head's markers carry each other; the trunk's do not carry a wrist."""
    from mocapfill.fills.rigid import RigidFill, rigidity_error

    take = read_motion(data / "c3d/cmu41/02_01.c3d")
    pos = take.in_units("mm").positions
    names = [n.split(":")[-1] for n in take.labels]
    idx = {n: i for i, n in enumerate(names)}
    frames = np.arange(take.n_frames)
    head = rigidity_error(pos, idx["LFHD"], [idx["RFHD"], idx["LBHD"], idx["RBHD"]], 0, frames)
    wrist = rigidity_error(pos, idx["LWRA"], [idx["C7"], idx["CLAV"], idx["STRN"], idx["T10"]], 0, frames)
    assert head < 5 < 30 < wrist
    mask = np.zeros(take.missing.shape, bool)
    mask[100:200, idx["LFHD"]] = True  # long enough to be checked
    mask[100:110, idx["RFHD"]] = True  # too short to be
    measures = RigidFill().fit_transform(take.with_positions(apply_mask(take.positions, mask))).measures
    assert set(measures) == {(idx["LFHD"], 100)} and measures[(idx["LFHD"], 100)]["rigidity_mm"] < 10
    # as long in time at any rate: at 30 Hz a 12-frame gap lasts as long as 48 frames at 120
    slow = take.every(4)
    mask = np.zeros(slow.missing.shape, bool)
    mask[30:42, idx["LFHD"]] = True
    mask[30:38, idx["RFHD"]] = True  # 32 frames at 120 Hz: too short
    measures = RigidFill().fit_transform(slow.with_positions(apply_mask(slow.positions, mask))).measures
    assert set(measures) == {(idx["LFHD"], 30)}


def test_kalman_fills_a_long_take_window_by_window(data):
    """Windows (here 10 s on a 43 s take) fill every gap, about as well as the whole take at once."""
    take = read_motion(data / "c3d/cmu41/135_02.c3d")
    mask = case_mask(take, "r20", 0)
    whole = score_fill(get_method("kalman", window_s=None), take, mask)
    windows = score_fill(get_method("kalman", window_s=10.0, margin_s=2.0), take, mask)
    assert windows.filled == whole.filled == 1.0
    assert windows.rmse_cm < 1.3 * whole.rmse_cm


def _turned(take, start: int, stop: int, degrees: float):
    """The take turned about the vertical (z) through ``degrees`` between frames start and
    stop (and held there after), about the first frame's centroid: a real walk made to turn."""
    pos = take.in_units("mm").positions
    angle = np.radians(degrees) * np.clip((np.arange(take.n_frames) - start) / (stop - start), 0, 1)
    c, s = np.cos(angle), np.sin(angle)
    rot = np.zeros((take.n_frames, 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -s, s, c, 1
    centre = np.nanmean(pos[0], axis=0)
    take = take.in_units("mm")
    return take.with_positions(np.einsum("fij,fpj->fpi", rot, pos - centre) + centre)


def test_pca_predictability_is_how_well_the_donors_predict_the_marker(walk):
    """A marker that is another marker plus noise: the donors predict it to the noise, so its
    long gap's measure is about the noise's size per coordinate (mm); without it, what the PCs
    kept (99 % of the singular values) leave out."""
    from mocapfill.fills.pca import PCAFill

    idx = {label.split(":")[-1]: i for i, label in enumerate(walk.labels)}
    p, q = idx["LFHD"], idx["RFHD"]
    mask = long_gap(walk.n_frames, walk.n_points, [p], 100, 200)
    for noise, low, high in ((0.0, 0.0, 2.0), (5.0, 3.5, 6.5)):
        pos = walk.positions.copy()
        pos[:, p] = pos[:, q] + 40.0 + np.random.default_rng(0).normal(0.0, noise, pos[:, q].shape)
        gappy = walk.with_positions(apply_mask(pos, mask))
        measures = PCAFill().fit_transform(gappy).measures
        assert set(measures) == {(p, 100)}
        assert low <= measures[(p, 100)]["predictability_mm"] <= high
        assert measures[(p, 100)]["predictability_frames"] > 100
    short = walk.with_positions(apply_mask(walk.positions, long_gap(*walk.missing.shape, [p], 100, 30)))
    assert not PCAFill().fit_transform(short).measures  # short gaps are filled in the lab frame, unmeasured


def test_pca_with_three_donors_fills_the_same_from_data_moved_by_round_off():
    """Three donors less their centroid span six dimensions, the PCA with the marker nine: axes
    kept past the rank of the PCA with the marker zeroed are any basis of its null space, and the
    fill rested on round-off there: 1e-5 mm of noise on the data (above the 1e-6 mm that pca rounds
    its input to) moved it by up to 28 mm; with the rank kept, by 7.5e-5 mm."""
    from mocapfill.fills.pca import PCAFill

    take = read_motion(sample_path()).in_units("mm")
    rng = np.random.default_rng(0)
    for points, start in (([18, 28, 33, 39], 294), ([12, 15, 17, 24], 91), ([1, 28, 30, 36], 312)):
        pos = take.select(points).positions.copy()
        pos[start:start + 15, 0] = np.nan
        fills = [PCAFill().fit_transform(take.select(points).with_positions(p)).motion.positions[start:start + 15, 0]
                 for p in (pos, pos + rng.normal(0.0, 1e-5, pos.shape))]
        assert np.abs(fills[0] - fills[1]).max() < 1e-3


def test_pca_fills_a_long_gap_through_a_turn_in_the_donors_frame(walk):
    """A long gap across a turn: the lab-frame PCA, learned from frames that face two ways,
    cannot express the poses between; removing the donors' rotation can (and is about as
    good as on the same walk without the turn)."""
    from mocapfill.fills.pca import PCAFill

    turned = _turned(walk, 80, 260, 180.0)
    mask = long_gap(walk.n_frames, walk.n_points, walk.index_of(["LELB", "RKNE", "LFHD"]), 60, 240)
    lab = score_fill(PCAFill(aligned=False), turned, mask).rmse_cm
    aligned = score_fill(PCAFill(), turned, mask).rmse_cm
    straight = score_fill(PCAFill(), walk, mask).rmse_cm
    assert aligned < lab / 2
    assert aligned < 1.1 * straight + 0.1  # the turn makes no difference in the donors' frame


def test_rigid_fill_trusts_steady_donors_most():
    """Four donors ride with the marker; one of them jitters by 10 mm (a marker on skin): the
    fill that weighs donors by the steadiness of their distance errs less than equal weights."""
    rng = np.random.default_rng(1)
    pos = _turning(rng.normal(size=(5, 3)) * 100, 200, 3, drift=800.0)
    pos[:, 1] += rng.normal(0, 10, size=(200, 3))  # the unsteady donor
    errors = _rigid_gap_errors(pos, 0, 60, 160, equal={"steady_mm": None}, steady={"steady_mm": 0.5})
    assert errors["steady"] < errors["equal"] / 2


def test_the_spline_bridge_is_scipys_not_a_knot_cubic_spline():
    """fills.spline.bridge solves the spline itself, for speed; it must be CubicSpline's."""
    from scipy.interpolate import CubicSpline

    from mocapfill.fills.spline import bridge

    rng = np.random.default_rng(0)
    for n_before in range(2, 11):
        for n_after in range(2, 11):
            before = np.sort(rng.choice(40, n_before, replace=False))
            after = np.sort(rng.choice(np.arange(60, 100), n_after, replace=False))
            x = np.concatenate([before, after]).astype(float)
            y = rng.normal(size=(x.size, 3)) * 100
            query = np.arange(before[-1] + 1, after[0], dtype=float)
            np.testing.assert_allclose(bridge(x, y, n_before - 1, query), CubicSpline(x, y, axis=0)(query),
                                       rtol=0, atol=1e-9)


def test_the_spline_fill_of_a_take_is_scipys_spline_gap_by_gap():
    """SplineFill solves all its gaps' splines as stacks (gaps with as many knots and knots
    before the gap together): each gap must still be CubicSpline through its own knots."""
    from scipy.interpolate import CubicSpline

    from mocapfill.fills.spline import SplineFill
    from mocapfill.gaps import runs
    from mocapfill.motion import Motion

    rng = np.random.default_rng(2)
    t = np.arange(400)[:, None, None]
    pos = 100 * np.sin(t / 17.0 + rng.normal(size=(1, 4, 3))) + rng.normal(size=(400, 4, 3))
    gappy = pos.copy()
    for p in range(4):
        for a in rng.choice(np.arange(5, 380, 12), 12, replace=False):
            gappy[a:a + rng.integers(1, 9), p] = np.nan
    take = Motion(gappy, ("A", "B", "C", "D"), rate=100)
    filled = SplineFill().fit_transform(take).motion.positions
    fill = SplineFill()
    checked = 0
    for p in range(4):
        seen = np.isfinite(gappy[:, p]).all(axis=1)
        for a, b in runs(~seen):
            before = np.flatnonzero(seen[max(0, a - 40):a])[-fill.support:] + max(0, a - 40)
            after = np.flatnonzero(seen[b:b + 40])[:fill.support] + b
            if a == 0 or b == 400 or before.size < 2 or after.size < 2:
                continue
            knots = np.concatenate([before, after])
            want = CubicSpline(knots.astype(float), gappy[knots, p], axis=0)(np.arange(a, b, dtype=float))
            np.testing.assert_allclose(filled[a:b, p], want, rtol=0, atol=1e-6)
            checked += 1
    assert checked > 30


def test_the_spline_needs_two_samples_each_side():
    from mocapfill.fills.spline import SplineFill

    with pytest.raises(ValueError, match=r"SplineFill: min_support must be an integer in \[2, inf\), got 1"):
        SplineFill(min_support=1)


def test_the_causal_stream_fills_as_the_causal_fill(data):
    """CausalFiller.step, frame by frame, gives CausalFill's numbers (edges="fill"): one fill, two
    interfaces; a marker not yet seen stays missing in both."""
    from mocapfill import read_motion
    from mocapfill.corruption import apply_mask
    from mocapfill.evaluation.cases import case_mask
    from mocapfill.fills.causal import CausalFiller

    take = read_motion(data / "c3d/cmu41/02_01.c3d")
    gappy = take.with_positions(apply_mask(take.positions, case_mask(take, "r20", 4)))
    batch = get_method("causal", edges="fill").fit_transform(gappy).motion.positions * take.scale_to_mm()
    stream = CausalFiller(take.n_points, take.rate)
    out = np.stack([stream.step(frame) for frame in gappy.positions * take.scale_to_mm()])
    np.testing.assert_array_equal(np.isnan(out), np.isnan(batch))
    np.testing.assert_allclose(out, batch, rtol=0, atol=1e-6)
    assert np.isnan(out).sum() < 0.2 * np.isnan(gappy.positions).sum()  # left: what no past frame shows


def test_the_causal_stream_keeps_its_own_copy_of_each_frame_and_checks_its_shape():
    """A live source reuses one buffer for every frame: the stream must not carry a marker from a
    reference frame the caller has since overwritten."""
    from mocapfill.fills.causal import CausalFiller

    rng = np.random.default_rng(1)
    body = rng.normal(size=(5, 3)) * 100
    stream, buffer = CausalFiller(5, rate=100), np.empty((5, 3))
    for t in range(140):
        buffer[:] = body + [t, 0.0, 0.0]
        if t >= 120:
            buffer[2] = np.nan
        out = stream.step(buffer)
    np.testing.assert_allclose(out[2], body[2] + [139, 0, 0], atol=1e-9)
    with pytest.raises(ValueError, match=r"\(5, 3\) mm"):
        stream.step(np.zeros((4, 3)))


def test_the_causal_fill_carries_a_marker_by_its_own_segment_after_a_still_start():
    """A take that starts still makes every pair of markers steady: by the distances' spread
    alone a foot's marker was carried by the other foot's, which stays behind when the foot
    moves. The distance prior (fills.causal.expected_spread) prefers the nearest while nothing has
    moved: carried by its own foot, the marker follows it."""
    from mocapfill.motion import Motion

    rng = np.random.default_rng(5)
    foot = rng.normal(size=(5, 3)) * 40  # marker 0 and four others, within about 10 cm
    other = rng.normal(size=(4, 3)) * 40 + [400.0, 0.0, 0.0]  # the other foot, 40 cm away
    still, moving = 200, 100
    frames = np.concatenate([np.broadcast_to(np.concatenate([foot, other]), (still, 9, 3)),
                             np.concatenate([_turning(foot, moving, 1.0, drift=300.0),
                                             np.broadcast_to(other, (moving, 4, 3))], axis=1)])
    noise = np.zeros_like(frames)
    noise[:still, :5] = rng.normal(size=(still, 5, 3)) * 0.3  # the moving foot's markers jitter more
    noise[:still, 5:] = rng.normal(size=(still, 4, 3)) * 0.02
    truth = frames + noise
    gappy = truth.copy()
    gap = slice(still + 10, still + moving - 1)
    gappy[gap, 0] = np.nan
    take = Motion(gappy, tuple("ABCDEFGHI"), rate=100)
    filled = get_method("causal").fit_transform(take).motion.positions
    assert np.linalg.norm(filled[gap, 0] - truth[gap, 0], axis=1).max() < 5.0  # mm
    by_spread_alone = get_method("causal", spread_per_mm=0.0).fit_transform(take).motion.positions
    assert np.linalg.norm(by_spread_alone[gap, 0] - truth[gap, 0], axis=1).max() > 100.0  # left behind


def test_pca_uses_distal_markers_seen_throughout_when_the_near_ones_share_the_gap(walk):
    """As published (R2): a distal marker is left out only where it has gaps, so when every
    near marker is missing with this one, the markers seen throughout the take still serve,
    and the fill is joined to the gap's observed ends."""
    from mocapfill.fills.pca import PCAFill

    idx = {label.split(":")[-1]: i for i, label in enumerate(walk.labels)}
    p = idx["LFHD"]
    kept = [idx[m] for m in ("LTOE", "RTOE", "LANK", "RANK", "LKNE", "RKNE", "LHEE", "RHEE")]
    gone = [i for i in range(walk.n_points) if i not in kept]
    context = PCAFill()._prepare(walk.positions, rate=120.0)
    observed = context.observed.copy()
    observed[100:160, gone] = False
    donors, train = PCAFill()._donors(observed, observed[100:160].all(axis=0), observed.all(axis=0),
                                      context.mean_d[p], context.cutoff, p)
    assert set(donors) == set(kept)  # all of them, distal as they are
    mask = long_gap(walk.n_frames, walk.n_points, gone, 100, 60)
    result = PCAFill().fit_transform(walk.with_positions(apply_mask(walk.positions, mask)))
    assert result.filled[100:160, p].all()


@pytest.mark.parametrize("name,params", [("pca", {}), ("pca", {"min_cum_sv": 0.3}), ("rigid", {})])
def test_a_gaps_fill_is_the_same_to_the_bit_whatever_it_is_batched_with(walk, name, params):
    """pca solves its gaps' eigendecompositions in stacks and rigid its short gaps' best fits in
    batches, for speed alone: a gap filled alone (``only``) gets the numbers it gets among all the
    take's gaps, to the bit (``min_cum_sv=0.3`` keeps one axis for some gaps, a product whose
    rounding follows the axes' layout)."""
    corrupted, mask = corrupted_take(walk)
    full = get_method(name, edges="fill", **params).fit_transform(corrupted)
    compared = 0
    for p in np.flatnonzero(mask.any(axis=0))[:12]:
        a = int(np.flatnonzero(mask[:, p])[0])
        asked = np.zeros_like(mask)
        asked[a, p] = True
        alone = get_method(name, edges="fill", **params).fit_transform(corrupted, only=asked)
        if alone.filled.any():
            np.testing.assert_array_equal(alone.motion.positions[alone.filled], full.motion.positions[alone.filled])
            compared += 1
    assert compared >= 6


def test_the_splines_are_the_same_to_the_bit_in_batches_of_any_size(walk, monkeypatch):
    """The spline solves its gaps' knot systems in stacks of at most ``BATCH_BYTES``, for memory
    alone (one stack held 0.4 GB on a 15-minute take): stacks of one gap each give the same fill."""
    import mocapfill.fills.spline as spline

    corrupted, mask = corrupted_take(walk)
    whole = get_method("spline", edges="fill").fit_transform(corrupted)
    monkeypatch.setattr(spline, "BATCH_BYTES", 1024)  # below one gap's system: a stack of one
    one_by_one = get_method("spline", edges="fill").fit_transform(corrupted)
    assert whole.filled.sum() > 0.9 * mask.sum()
    np.testing.assert_array_equal(whole.motion.positions, one_by_one.motion.positions)
