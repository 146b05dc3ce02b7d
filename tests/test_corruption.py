import numpy as np
import pytest

from mocapfill.corruption import long_gap, random_gaps
from mocapfill.evaluation.metrics import rmse_euclidean, rmse_per_coordinate
from mocapfill.gaps import runs


@pytest.mark.parametrize("rate", [0.1, 0.2, 0.3])
def test_random_gaps_hit_the_rate_and_length_distribution(rate):
    rng = np.random.default_rng(3)
    mask = random_gaps(2000, 41, rate, rng)
    assert mask.mean() == pytest.approx(rate, abs=1 / mask.size)
    lengths = [b - a for p in range(41) for a, b in runs(mask[:, p])]
    # merged neighbours make some runs longer; at 10 % few merge
    if rate == 0.1:
        assert np.mean(lengths) == pytest.approx(10, abs=1.5)


def test_random_gaps_respect_eligibility_and_seed():
    elig = np.ones((500, 5), bool)
    elig[:, 2] = False
    a = random_gaps(500, 5, 0.2, np.random.default_rng(7), eligible=elig)
    b = random_gaps(500, 5, 0.2, np.random.default_rng(7), eligible=elig)
    assert not a[:, 2].any() and np.array_equal(a, b)


def test_long_gap():
    m = long_gap(100, 4, [1, 3], 10, 50)
    assert m.sum() == 100 and m[10:60, 1].all() and not m[60:, 1].any()


def test_metrics_by_hand():
    truth = np.zeros((2, 1, 3))
    est = truth.copy()
    est[0, 0] = [30.0, 40.0, 0.0]  # 5 cm away
    mask = np.array([[True], [True]])
    assert rmse_euclidean(truth, est, mask) == pytest.approx(np.sqrt(25 / 2))
    assert rmse_per_coordinate(truth, est, mask) == pytest.approx(np.sqrt((9 + 16) / 6))
    est[1, 0] = np.nan  # unfilled samples are not counted
    assert rmse_euclidean(truth, est, mask) == pytest.approx(5.0)
