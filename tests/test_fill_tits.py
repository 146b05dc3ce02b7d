"""Tits et al. 2018 as published (``fills.tits``): it fills a real take's gap far better than a
straight line, keeps what was observed, repeats itself, and fills recursively: a marker filled
earlier is a reference for the gaps after it; with ``long_gaps_only`` it fills the long gaps only,
its short-gapped markers (spline-filled first) still references."""

import numpy as np
import pytest

from mocapfill import read_motion, sample_path
from mocapfill.fills.results import REASON_METHOD
from mocapfill.fills.tits import MODELS, TitsFill
from mocapfill.methods import get_method


@pytest.fixture(scope="module")
def take():
    return read_motion(sample_path())


def cut(take, gaps):
    pos = take.positions.copy()
    for p, a, b in gaps:
        pos[a:b, p] = np.nan
    return take.with_positions(pos)


def test_a_real_gap_is_filled_far_better_than_by_a_straight_line(take):
    """A 1 s gap of the left knee in the shipped walk: the five models averaged stay within a
    bound that linear interpolation exceeds several times over."""
    gaps = [(5, 200, 320)]
    gappy = cut(take, gaps)
    err = {}
    for name in ("tits", "linear"):
        result = get_method(name).fit_transform(gappy)
        assert result.filled[200:320, 5].all()
        d = result.motion.positions[200:320, 5] - take.positions[200:320, 5]
        err[name] = float(np.sqrt(np.mean(d**2)))
    assert err["tits"] < 15.0 < err["linear"], err  # mm per coordinate
    assert err["tits"] < err["linear"] / 3, err


def test_observed_samples_stay_and_the_fill_repeats_itself(take):
    gappy = cut(take, [(5, 200, 320), (6, 250, 300), (20, 100, 130)])
    first = TitsFill().fit_transform(gappy)
    again = TitsFill().fit_transform(gappy)
    seen = ~gappy.missing
    assert np.array_equal(first.motion.positions[seen], gappy.positions[seen])
    assert np.array_equal(first.motion.positions, again.motion.positions, equal_nan=True)
    assert first.n_filled == 120 + 50 + 30 and not first.left


def test_recursive_filling_makes_an_earlier_filled_marker_a_reference(take):
    """Five markers. A (12 missing frames) is filled first, from the three always seen. B's gap
    over frames 110-130 then has two markers seen around and through it and A, whose own gap
    covers B's left border: only A filled first makes a third reference. G's gap covers B's right
    border and is filled last (most missing)."""
    small = take.select([0, 1, 2, 3, 4])  # pelvis markers and the left thigh
    a_, b_, g_ = 0, 1, 4
    gaps = [(a_, 100, 112), (b_, 110, 130), (b_, 300, 360), (g_, 113, 140), (g_, 380, 470)]
    gappy = cut(small, gaps)
    recursive = TitsFill().fit_transform(gappy)
    assert recursive.filled[110:130, b_].all() and recursive.filled[100:112, a_].all()
    flat = TitsFill(recursive=False).fit_transform(gappy)
    assert flat.filled[100:112, a_].all()
    left = {(lg.gap.point, lg.gap.start): lg.reason for lg in flat.left}
    assert left.get((b_, 110)) == REASON_METHOD
    assert any("not completely filled" in note for note in flat.notes)


def test_a_gap_without_three_references_is_left_with_a_reason(take):
    """Three markers: a gap has at most two references, and the published method fills nothing
    without three (the global regression and the PCA are averaged only beside the local models)."""
    gappy = cut(take.select([0, 1, 2]), [(0, 100, 140)])
    result = TitsFill().fit_transform(gappy)
    assert result.n_filled == 0
    assert [lg.reason for lg in result.left] == [REASON_METHOD]


@pytest.mark.parametrize("model", MODELS)
def test_each_model_alone_fills_the_gap(take, model):
    gappy = cut(take, [(5, 200, 260)])
    result = TitsFill(models=(model,)).fit_transform(gappy)
    d = result.motion.positions[200:260, 5] - take.positions[200:260, 5]
    assert result.filled[200:260, 5].all() and float(np.sqrt(np.mean(d**2))) < 40.0


def test_parameters_round_trip():
    method = TitsFill(models=("grnn", "pca"), smooth=0.5, space_constraint=False, orders=3, seed=4)
    assert TitsFill(**method.get_params()).get_params() == method.get_params()
    assert method.with_params(smooth=0.2).smooth == 0.2
    with pytest.raises(ValueError, match="presence_min"):
        TitsFill(presence_min=100.0)
    for bad in ({"orders": 0}, {"seed": -1}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            TitsFill(**bad)


def test_long_gaps_only_fills_the_long_gap_and_leaves_the_short_ones(take):
    """As the default fill's member reads it: the 1 s gap is filled (better than a straight line)
    and the short gaps (under fills.kinds' 41 frames at 120 Hz) are left, the method could not."""
    short = [(6, 250, 260), (20, 100, 110), (7, 400, 405), (5, 400, 430)]
    gappy = cut(take, [(5, 200, 320)] + short)
    result = TitsFill(long_gaps_only=True).fit_transform(gappy)
    linear = get_method("linear").fit_transform(gappy)
    assert result.filled[200:320, 5].all() and result.n_filled == 120
    err = {name: float(np.sqrt(np.mean((r.motion.positions[200:320, 5] - take.positions[200:320, 5]) ** 2)))
           for name, r in (("tits", result), ("linear", linear))}
    assert err["tits"] < err["linear"] / 3, err
    left = {(lg.gap.point, lg.gap.start): lg.reason for lg in result.left}
    assert left == {(p, a): REASON_METHOD for p, a, _ in short}
    for p, a, b in short:
        assert np.isnan(result.motion.positions[a:b, p]).all()


def test_long_gaps_only_uses_the_markers_with_short_gaps_as_references(take):
    """Four markers: the long gap's only three references each miss a short gap over one of its
    border frames, so as published (without recursion) there are no three references seen around
    it and it is left. With long_gaps_only their short gaps are first filled by the spline: they
    count as seen there, are the gap's references, and the gap is filled."""
    small = take.select([0, 1, 2, 3])  # the four waist markers; the right back one's gap is long
    gaps = [(3, 200, 260), (0, 195, 205), (1, 255, 265), (2, 190, 201)]
    gappy = cut(small, gaps)
    d = get_method("linear").fit_transform(gappy).motion.positions[200:260, 3] - small.positions[200:260, 3]
    linear = float(np.sqrt(np.mean(d**2)))
    flat = TitsFill(recursive=False).fit_transform(gappy)
    assert not flat.filled[200:260, 3].any()
    assert {(lg.gap.point, lg.gap.start): lg.reason for lg in flat.left}.get((3, 200)) == REASON_METHOD
    for recursive in (False, True):
        result = TitsFill(long_gaps_only=True, recursive=recursive).fit_transform(gappy)
        assert result.filled[200:260, 3].all() and result.n_filled == 60
        d = result.motion.positions[200:260, 3] - small.positions[200:260, 3]
        assert float(np.sqrt(np.mean(d**2))) < linear / 3, linear  # about 4 against 46 mm per coordinate


def test_three_markers_that_tie_in_the_order_are_filled_in_all_their_orders_whatever_the_files_order(take):
    """Three markers missing over the same frames tie in the recursion's order (as many frames
    seen). Filled in all six of their orders, the median is the same whichever order the file
    lists them in; filled in the file's order only (orders=1, the published code's), it is not:
    the first of them is filled without the other two as references, the others with it."""
    tied = [7, 8, 9]  # the left ankle, heel and fifth metatarsal: one rigid foot
    gappy = cut(take, [(p, 200, 320) for p in tied])
    swapped = list(range(take.n_points))
    swapped[tied[0]], swapped[tied[2]] = tied[2], tied[0]
    gappy_swapped = gappy.select(swapped)
    back = np.argsort(swapped)
    fills = {}
    for orders in (1, 6):
        first = TitsFill(orders=orders).fit_transform(gappy).motion.positions
        second = TitsFill(orders=orders).fit_transform(gappy_swapped).motion.positions[:, back]
        fills[orders] = float(np.abs(first - second)[200:320].max())
        assert np.isfinite(first[200:320, tied]).all()
    assert fills[6] < 1e-6 < 0.1 < fills[1], fills  # mm (42 mm apart in one order)


def test_more_orders_than_asked_for_are_drawn_with_the_seed(take):
    """Four tied markers of one foot have 24 orders: three are drawn (the file's and two at random)
    and the seed decides which, the same seed the same fill."""
    gappy = cut(take, [(p, 200, 320) for p in (7, 8, 9, 10)])
    fills = {seed: TitsFill(orders=3, seed=seed).fit_transform(gappy).motion.positions for seed in (0, 1)}
    again = TitsFill(orders=3, seed=0).fit_transform(gappy).motion.positions
    assert np.array_equal(fills[0], again)
    assert np.isfinite(fills[1][200:320, 7:11]).all()
    assert not np.array_equal(fills[0][200:320], fills[1][200:320])
