"""The self-similarity fill: a take that repeats its motion gives back a long gap of most markers."""

from dataclasses import replace

import numpy as np
import pytest

from mocapfill import read_motion
from mocapfill.corruption import apply_mask, long_gap
from mocapfill.evaluation.runner import score_fill
from mocapfill.methods import get_method


def _turned(positions, radians, shift):
    c, s = np.cos(radians), np.sin(radians)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return positions @ rot.T + shift


@pytest.fixture(scope="module")
def repeated(data):
    """Four seconds of a real take, then the same four seconds again facing another way and
    standing elsewhere: every pose of the second half is in the first."""
    clip = read_motion(data / "c3d/cmu41/85_12.c3d").frames(0, 480)
    twice = np.concatenate([clip.positions, _turned(clip.positions, 1.2, np.array([800.0, -300.0, 0.0]))])
    return replace(clip, positions=twice)


def test_a_repeated_motion_fills_a_long_gap_of_most_markers(repeated):
    rng = np.random.default_rng(3)
    markers = rng.choice(np.flatnonzero(repeated.fillable), size=30, replace=False)
    mask = long_gap(repeated.n_frames, repeated.n_points, markers, 600, 240)  # 2 s in the second half
    similar = score_fill(get_method("similar"), repeated, mask)
    pca = score_fill(get_method("pca"), repeated, mask)
    assert similar.filled == 1.0
    assert similar.rmse_cm < 1.0 and similar.rmse_cm < pca.rmse_cm / 2


def test_it_leaves_short_gaps_and_says_how_near_the_match_was(repeated):
    mask = long_gap(repeated.n_frames, repeated.n_points, [3], 100, 10)
    mask |= long_gap(repeated.n_frames, repeated.n_points, [4, 5], 700, 120)
    take = repeated.with_positions(apply_mask(repeated.positions, mask))
    result = get_method("similar").fit_transform(take)
    assert not result.filled[:, 3].any()
    assert result.filled[700:820, [4, 5]].all()
    assert set(result.measures) == {(4, 700), (5, 700)}
    for measure in result.measures.values():
        assert 0 <= measure["match_mm"] < 5 and measure["match_frames"] >= 480


def test_a_take_whose_markers_are_rarely_seen_together_still_fills(data):
    """Scattered short gaps on every marker away from a long gap: few frames see all the
    markers visible through it at once, so the fill matches on fewer (the far ones dropped
    first) and still fills it."""
    from mocapfill.evaluation.cases import case_mask

    truth = read_motion(data / "c3d/cmu41/135_02.c3d").frames(0, 1440)
    scattered = case_mask(truth, "r20", 0)
    scattered[500:940] = False
    assert scattered[:, truth.fillable].any(axis=1).mean() > 0.6  # most frames miss some marker
    long = long_gap(truth.n_frames, truth.n_points, [10, 20, 30], 620, 240)
    take = truth.with_positions(apply_mask(truth.positions, scattered | long))
    result = get_method("similar").fit_transform(take)
    assert result.filled[620:860, [10, 20, 30]].all()
    err = result.motion.positions[620:860, [10, 20, 30]] - truth.positions[620:860, [10, 20, 30]]
    assert np.sqrt(np.mean(err**2)) < 30.0  # mm; 3 cm per coordinate over a 2 s gap


def test_a_corpus_take_holding_the_poses_fills_a_gap_the_take_alone_cannot(data):
    """Four seconds of 85_12's jump turns with a 2 s gap on 30 markers, and the same four seconds
    turned and moved as the corpus: its poses are found whatever way it faces (the take alone
    has only the other two seconds, unlike poses). A corpus take of another marker set is
    passed over."""
    take = read_motion(data / "c3d/cmu41/85_12.c3d").frames(1200, 1680)
    other = replace(take, positions=_turned(take.positions, 1.2, np.array([800.0, -300.0, 0.0])))
    rng = np.random.default_rng(3)
    markers = rng.choice(np.flatnonzero(take.fillable), size=30, replace=False)
    mask = long_gap(take.n_frames, take.n_points, markers, 120, 240)
    alone = score_fill(get_method("similar"), take, mask)
    with_corpus = score_fill(get_method("similar", corpus=[other]), take, mask)
    assert with_corpus.filled == 1.0 and with_corpus.rmse_cm < 2.5
    assert alone.rmse_cm > 2 * with_corpus.rmse_cm, (alone.rmse_cm, with_corpus.rmse_cm)
    renamed = replace(other, labels=tuple(f"X{i}" for i in range(other.n_points)))
    ignored = score_fill(get_method("similar", corpus=[renamed]), take, mask)
    assert (ignored.filled, ignored.rmse_cm) == (alone.filled, alone.rmse_cm)
    notes = get_method("similar", corpus=[other, renamed]).fit_transform(take).notes
    assert notes[-1] == "corpus: 1 of 2 takes searched (480 frames); 1 without this take's markers passed over"


def test_a_real_corpus_of_the_performers_other_moments_brings_a_short_takes_fill_closer(data):
    """Ten seconds of 135_02 with a 3 s gap on 20 markers, and the performer's other 33 s as
    the corpus."""
    whole = read_motion(data / "c3d/cmu41/135_02.c3d")
    take, other = whole.frames(0, 1200), whole.frames(1200, whole.n_frames)
    rng = np.random.default_rng(5)
    markers = rng.choice(np.flatnonzero(take.fillable), size=20, replace=False)
    mask = long_gap(take.n_frames, take.n_points, markers, 600, 360)
    alone = score_fill(get_method("similar"), take, mask)
    with_corpus = score_fill(get_method("similar", corpus=[other]), take, mask)
    assert with_corpus.filled == 1.0 and with_corpus.rmse_cm < alone.rmse_cm


def test_the_default_fill_passes_its_corpus_to_the_self_similarity_member(data):
    take = read_motion(data / "c3d/cmu41/85_12.c3d").frames(1200, 1680)
    other = replace(take, positions=_turned(take.positions, 1.2, np.array([800.0, -300.0, 0.0])))
    rng = np.random.default_rng(3)
    markers = rng.choice(np.flatnonzero(take.fillable), size=30, replace=False)
    mask = long_gap(take.n_frames, take.n_points, markers, 120, 240)
    alone = score_fill(get_method("auto", network=None, jobs=1), take, mask)
    with_corpus = score_fill(get_method("auto", network=None, jobs=1, corpus=[other]), take, mask)
    assert with_corpus.rmse_cm < 0.8 * alone.rmse_cm, (with_corpus.rmse_cm, alone.rmse_cm)
