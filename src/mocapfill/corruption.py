"""Simulated gaps cut into complete takes, as in Section 6 of the paper: used to train the
networks (nn.masks) and to evaluate every fill (evaluation), so it lies below both.

Every generator returns a (frames, points) bool mask of samples to remove and takes a
``numpy.random.Generator``, so that every experiment is repeatable from its seed.
"""

from __future__ import annotations

import numpy as np


def random_gaps(
    n_frames: int,
    n_points: int,
    rate: float,
    rng: np.random.Generator,
    mean_length: float = 10.0,
    sd_length: float = 5.0,
    eligible: np.ndarray | None = None,
) -> np.ndarray:
    """Gaps of random markers and start frames, lengths drawn from N(mean, sd) (at least one
    frame), until ``rate`` of the eligible samples are missing (Section 6.1: 10, 20, 30 %).

    ``eligible`` (frames, points) limits the gaps to samples that may be removed (observed
    samples of markers); overlapping draws merge, and the last gap is cut so the missing
    fraction lands on ``rate`` (to one sample).

    Examples
    --------
    >>> import numpy as np
    >>> mask = random_gaps(200, 5, 0.2, np.random.default_rng(0))
    >>> mask.shape, int(mask.sum())
    ((200, 5), 200)
    >>> random_gaps(10, 2, 1.5, np.random.default_rng(0))
    Traceback (most recent call last):
    ...
    ValueError: rate must be in [0, 1)
    """
    if not 0.0 <= rate < 1.0:
        raise ValueError("rate must be in [0, 1)")
    ok = np.ones((n_frames, n_points), bool) if eligible is None else np.asarray(eligible, bool)
    target = int(round(rate * ok.sum()))
    mask = np.zeros((n_frames, n_points), bool)
    cols = np.flatnonzero(ok.any(axis=0))
    if target == 0 or cols.size == 0 or n_frames == 0:
        return mask
    count = 0
    for _ in range(100 * target + 1000):
        p = int(rng.choice(cols))
        length = max(1, int(round(rng.normal(mean_length, sd_length))))
        start = int(rng.integers(-length + 1, n_frames))
        a, b = max(0, start), min(n_frames, start + length)
        new = ok[a:b, p] & ~mask[a:b, p]
        idx = np.flatnonzero(new) + a
        if idx.size == 0:
            continue
        idx = idx[: target - count]
        mask[idx, p] = True
        count += idx.size
        if count >= target:
            break
    return mask


def long_gap(n_frames: int, n_points: int, points: np.ndarray | list[int], start: int, length: int) -> np.ndarray:
    """The same markers missing for ``length`` frames from ``start`` (Section 6.3).

    Examples
    --------
    >>> mask = long_gap(10, 4, [1, 3], start=2, length=5)
    >>> mask.sum(axis=0).tolist(), mask[:, 1].nonzero()[0].tolist()
    ([0, 5, 0, 5], [2, 3, 4, 5, 6])
    """
    mask = np.zeros((n_frames, n_points), bool)
    mask[max(0, start):min(n_frames, start + length), list(points)] = True
    return mask


def apply_mask(positions: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """A copy of ``positions`` with the samples of ``mask`` set missing.

    Examples
    --------
    >>> import numpy as np
    >>> pos = np.ones((3, 2, 3))
    >>> out = apply_mask(pos, long_gap(3, 2, [0], start=1, length=1))
    >>> np.isnan(out).any(axis=2).tolist(), bool(np.isnan(pos).any())
    ([[False, False], [True, False], [False, False]], False)
    """
    out = np.array(positions, dtype=np.float64, copy=True)
    out[mask] = np.nan
    return out



def recorded_gaps(pattern: np.ndarray, pattern_rate: float, n_frames: int, n_points: int, rate: float,
                  rng: np.random.Generator, points: np.ndarray | None = None) -> np.ndarray:
    """A real take's missing samples (``pattern``, (frames, markers) at ``pattern_rate`` Hz)
    laid onto ``points`` (default: all) of a complete take of ``n_frames`` at ``rate`` Hz: a
    random window of the recording as long in seconds as the take, sampled at the take's
    frame times, and a random recorded marker (without repeats) for each point. Real
    occlusions come in bursts, several markers at once and for seconds, which random
    N(10, 5)-frame gaps do not have.

    Examples
    --------
    >>> import numpy as np
    >>> pattern = np.zeros((240, 3), bool); pattern[:, 0] = True  # 2 s at 120 Hz, marker 0 always missing
    >>> mask = recorded_gaps(pattern, 120.0, 50, 2, 100.0, np.random.default_rng(0))
    >>> mask.shape, int(mask.sum()) in (0, 50)
    ((50, 2), True)
    >>> recorded_gaps(pattern, 120.0, 500, 2, 100.0, np.random.default_rng(0))
    Traceback (most recent call last):
    ...
    ValueError: the recording (2.0 s) is shorter than the take
    """
    pattern = np.asarray(pattern, bool)
    points = np.arange(n_points) if points is None else np.asarray(points, int)
    if pattern.shape[1] < points.size:
        raise ValueError(f"the recording has {pattern.shape[1]} markers, the take needs {points.size}")
    slack = pattern.shape[0] / pattern_rate - n_frames / rate  # seconds the window may start at
    if slack < 0:
        raise ValueError(f"the recording ({pattern.shape[0] / pattern_rate:.1f} s) is shorter than the take")
    t0 = float(rng.uniform(0.0, slack))
    frames = np.minimum((t0 * pattern_rate + np.arange(n_frames) * pattern_rate / rate).astype(int),
                        pattern.shape[0] - 1)
    columns = rng.choice(pattern.shape[1], size=points.size, replace=False)
    mask = np.zeros((n_frames, n_points), bool)
    mask[:, points] = pattern[np.ix_(frames, columns)]
    return mask


#: The gap patterns the default fill's blend is fitted on (``training_masks``): random gaps of
#: N(10, 5) and N(60, 30) frames at 120 Hz (as long in time at any rate) over 10-30 % of the
#: samples; one gap of 0.5-5 s on 3, 10 or 30 markers; and ``bursts``, occlusions of 0.2-2 s of
#: a marker and its nearest neighbours (a body part turned away) until 10-30 % is missing. None
#: is an evaluation case. Bursts joined when the self-similarity member did: with it, fitting on
#: bursts too was ahead on every case of leave-one-subject-out cross-validation
#: (benchmarks.blend_cv, "without bursts"); before it, behind.
TRAINING_PATTERNS = ("random10", "random60", "long3", "long10", "long30", "bursts")
PATTERNS = TRAINING_PATTERNS


#: Seconds of a take kept seen on each side of a training long gap (``training_masks``).
LONG_GAP_MARGIN_S = 0.5


def long_gap_frames(rate: float) -> int:
    """The fewest frames in which ``training_masks`` can cut its long gaps at ``rate`` Hz: the
    margin kept on each side and two frames between (a take shorter gets none of them).

    Examples
    --------
    >>> long_gap_frames(120.0), long_gap_frames(60.0)
    (122, 62)
    """
    return 2 * int(round(LONG_GAP_MARGIN_S * rate)) + 2


def training_masks(take, seeds: tuple[int, ...] = (0,), patterns: tuple[str, ...] = TRAINING_PATTERNS
                   ) -> list[tuple[str, np.ndarray]]:
    """(pattern, mask) for each of ``patterns`` (of PATTERNS) and seed, on a complete ``take`` (a
    ``Motion``): only observed samples of its marker points are removed, and each side of a long
    gap keeps half a second.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 200)
    >>> masks = training_masks(take, seeds=(0,), patterns=("random10", "long3"))
    >>> [(name, mask.shape) for name, mask in masks]
    [('random10', (200, 41)), ('long3', (200, 41))]
    >>> bool((masks[1][1][:60] | masks[1][1][-60:]).any())  # half a second kept on each side
    False
    """
    out = []
    eligible = ~take.missing & take.fillable[None, :]
    markers = np.flatnonzero(take.fillable)
    for seed in seeds:
        for pattern in patterns:
            k = PATTERNS.index(pattern)
            rng = np.random.default_rng([seed, k])
            if pattern.startswith("random"):
                length = int(pattern[6:]) * take.rate / 120.0
                mask = random_gaps(take.n_frames, take.n_points, float(rng.uniform(0.1, 0.3)), rng, length,
                                   length / 2, eligible=eligible)
            elif pattern == "bursts":
                mask = _bursts(take, eligible, markers, rng)
            else:
                margin = int(round(LONG_GAP_MARGIN_S * take.rate))
                room = take.n_frames - 2 * margin
                if take.n_frames < long_gap_frames(take.rate) or markers.size == 0:
                    continue
                chosen = rng.choice(markers, size=min(int(pattern[4:]), markers.size), replace=False)
                length = min(int(round(rng.uniform(0.5, 5.0) * take.rate)), room - 1)
                start = int(rng.integers(margin, take.n_frames - margin - length + 1))
                mask = long_gap(take.n_frames, take.n_points, chosen, start, length) & eligible
            out.append((pattern, mask))
    return out


def _bursts(take, eligible: np.ndarray, markers: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Occlusions of 0.2-2 s, each of a random marker and its 1-40 % nearest markers (by their
    mean distance in the take), at random times, until 10-30 % of the eligible samples are gone."""
    mask = np.zeros(eligible.shape, bool)
    if markers.size == 0 or take.n_frames < 2:
        return mask
    with np.errstate(invalid="ignore"):
        centre = np.nanmean(take.positions[:, markers], axis=0)  # (markers, 3)
    distance = np.linalg.norm(centre[:, None] - centre[None], axis=2)
    distance = np.where(np.isfinite(distance), distance, np.inf)
    target = float(rng.uniform(0.1, 0.3)) * eligible.sum()
    for _ in range(10_000):
        if mask.sum() >= target:
            break
        seed = int(rng.integers(markers.size))
        size = max(1, int(round(rng.uniform(0.01, 0.4) * markers.size)))
        group = markers[np.argsort(distance[seed])[:size]]
        length = max(1, int(round(rng.uniform(0.2, 2.0) * take.rate)))
        start = int(rng.integers(0, max(1, take.n_frames - length)))
        mask[start:start + length, group] = True
        mask &= eligible
    return mask
