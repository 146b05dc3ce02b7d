"""The paper's experiments (Section 6) as gap patterns cut into complete takes.

Each protocol turns a take into trials: a condition (what the paper's table row or figure
axis names), the value on the figure's axis, the seed, and the (frames, points) mask of
samples to remove. Masks touch observed samples of marker points only, so a take's
unlabelled copies of markers (HDM05's ``*0 *1 *2``) never give the truth away: they are not
fillable and no method reads them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..motion import Motion
from ..corruption import long_gap, random_gaps

PROTOCOLS = ("table2", "gap-duration", "long-gaps", "generalization")
TABLE2_RATES = (10, 20, 30)
GAP_DURATION_FRAMES = (10, 20, 40, 60, 80, 100, 150, 200, 300, 400)
LONG_GAP_MARKERS = (3, 30)
# Section 6.3: measured from 1.5 s into the clip, 1 s complete, 5 s with markers missing, then
# complete again (1 s, as Figure 5's caption says).
LONG_GAP_SKIP_S, LONG_GAP_BEFORE_S, LONG_GAP_LENGTH_S, LONG_GAP_AFTER_S = 1.5, 1.0, 5.0, 1.0


@dataclass(frozen=True)
class Trial:
    """One trial of a protocol: its condition, the figure's axis value, the seed and the samples to remove.

    Examples
    --------
    >>> import numpy as np
    >>> trial = Trial("10 % missing", 10, 0, np.zeros((5, 2), bool))
    >>> trial.condition, trial.x, trial.window
    ('10 % missing', 10, (0, 0))
    """
    condition: str
    x: float  # the figure's axis value: missing %, gap frames, or markers missing
    seed: int
    mask: np.ndarray
    window: tuple[int, int] = (0, 0)  # frames measured over time (long-gaps), else (0, 0)


def _eligible(truth: Motion) -> np.ndarray:
    return ~truth.missing & truth.fillable[None, :]


def _markers(truth: Motion, n: int, rng: np.random.Generator) -> np.ndarray:
    markers = np.flatnonzero(truth.fillable)
    if n > markers.size:
        raise ValueError(f"the take has {markers.size} markers; the protocol needs {n}")
    return np.sort(rng.choice(markers, size=n, replace=False))


def table2(truth: Motion, seeds: tuple[int, ...] = (0, 1, 2)) -> list[Trial]:
    """Table 2: 10, 20, 30 % of the marker samples missing in gaps of N(10, 5) frames.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> trials = table2(take, seeds=(0,))
    >>> [(t.condition, round(float(t.mask.mean()), 2)) for t in trials]
    [('10 % missing', 0.1), ('20 % missing', 0.2), ('30 % missing', 0.3)]
    """
    trials = []
    for rate in TABLE2_RATES:
        for seed in seeds:
            rng = np.random.default_rng([rate, seed])
            mask = random_gaps(truth.n_frames, truth.n_points, rate / 100, rng, 10.0, 5.0, _eligible(truth))
            trials.append(Trial(f"{rate} % missing", rate, seed, mask))
    return trials


def gap_duration(truth: Motion, seeds: tuple[int, ...] = (0, 1, 2),
                 lengths: tuple[int, ...] = GAP_DURATION_FRAMES, n_markers: int = 5) -> list[Trial]:
    """Figure 4: 5 random markers, each with one gap of the given length at a random place
    with at least one observed frame on both sides; lengths the take cannot hold are skipped.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> trials = gap_duration(take, seeds=(0,), lengths=(10, 20, 100))  # 100 frames do not fit in 60
    >>> [(t.condition, int(t.mask.sum())) for t in trials]
    [('10 frames', 50), ('20 frames', 100)]
    """
    trials = []
    for length in lengths:
        if length > truth.n_frames - 2:
            continue
        for seed in seeds:
            rng = np.random.default_rng([length, seed])
            mask = np.zeros(truth.missing.shape, dtype=bool)
            for p in _markers(truth, n_markers, rng):
                start = int(rng.integers(1, truth.n_frames - length))
                mask[start:start + length, p] = True
            trials.append(Trial(f"{length} frames", length, seed, mask & _eligible(truth)))
    return trials


def long_gap_window(n_frames: int, rate: float) -> tuple[int, int, int, int]:
    """(measure_from, gap_start, gap_stop, measure_to) in frames. A take shorter than the
    paper's 8.5 s keeps the 1.5 s skip and the 1 s either side and shortens the gap.

    Examples
    --------
    >>> long_gap_window(1200, 120.0)  # 10 s: 1.5 s skipped, 1 s before, 5 s gap, 1 s after
    (180, 300, 900, 1020)
    >>> long_gap_window(480, 120.0)  # 4 s: the gap shortened to 0.5 s
    (180, 300, 360, 480)
    >>> long_gap_window(300, 120.0)
    Traceback (most recent call last):
    ...
    ValueError: the take (2.5 s) is too short for the long-gaps protocol (needs more than 3.5 s)
    """
    skip, before, after = (int(round(s * rate)) for s in (LONG_GAP_SKIP_S, LONG_GAP_BEFORE_S, LONG_GAP_AFTER_S))
    length = min(int(round(LONG_GAP_LENGTH_S * rate)), n_frames - skip - before - after)
    if length < 1:
        raise ValueError(f"the take ({n_frames / rate:.1f} s) is too short for the long-gaps protocol "
                         f"(needs more than {(skip + before + after) / rate:.1f} s)")
    gap_start = skip + before
    return skip, gap_start, gap_start + length, gap_start + length + after


def long_gaps(truth: Motion, seeds: tuple[int, ...] = (0, 1, 2, 3, 4),
              marker_counts: tuple[int, ...] = LONG_GAP_MARKERS) -> list[Trial]:
    """Figure 5: the same markers missing for 5 s after 1.5 s skipped and 1 s complete.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> trials = long_gaps(read_motion(sample_path()), seeds=(0,))
    >>> [(t.condition, t.window, int(t.mask.any(axis=0).sum()), int(t.mask.any(axis=1).sum())) for t in trials]
    [('3 markers', (180, 480), 3, 60), ('30 markers', (180, 480), 30, 60)]
    """
    frm, a, b, to = long_gap_window(truth.n_frames, truth.rate)
    trials = []
    for n in marker_counts:
        for seed in seeds:
            rng = np.random.default_rng([n, seed])
            mask = long_gap(truth.n_frames, truth.n_points, _markers(truth, n, rng), a, b - a)
            trials.append(Trial(f"{n} markers", n, seed, mask & _eligible(truth), (frm, to)))
    return trials


def generalization(truth: Motion, seeds: tuple[int, ...] = (0, 1, 2)) -> list[Trial]:
    """Tables 3 and 4: 20 % of the marker samples missing in gaps of 100 frames.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.gaps import find_gaps
    >>> trial = generalization(take.frames(0, 60), seeds=(0,))[0]
    >>> trial.condition, round(float(trial.mask.mean()), 2)
    ('20 % missing, gaps of 100 frames', 0.2)
    """
    trials = []
    for seed in seeds:
        rng = np.random.default_rng([100, seed])
        mask = random_gaps(truth.n_frames, truth.n_points, 0.2, rng, 100.0, 0.0, _eligible(truth))
        trials.append(Trial("20 % missing, gaps of 100 frames", 20, seed, mask))
    return trials


def trials_for(protocol: str, truth: Motion, seeds: tuple[int, ...] | None = None) -> list[Trial]:
    """The trials of ``protocol`` (one of PROTOCOLS) on ``truth``, with its own seeds unless ``seeds`` are given.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> len(trials_for("table2", take)), len(trials_for("table2", take, seeds=(0,)))
    (9, 3)
    >>> trials_for("table9", take)
    Traceback (most recent call last):
    ...
    ValueError: unknown protocol 'table9'; choose from table2, gap-duration, long-gaps, generalization
    """
    makers = {"table2": table2, "gap-duration": gap_duration, "long-gaps": long_gaps,
              "generalization": generalization}
    if protocol not in makers:
        raise ValueError(f"unknown protocol {protocol!r}; choose from {', '.join(PROTOCOLS)}")
    return makers[protocol](truth) if seeds is None else makers[protocol](truth, seeds)


def error_over_time(truth_mm: np.ndarray, estimate_mm: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Per frame, RMSE per coordinate in cm over that frame's removed samples (NaN where a
    frame has none or none was filled) — Figure 5's curves.

    Examples
    --------
    >>> import numpy as np
    >>> truth = np.zeros((3, 2, 3)); estimate = truth.copy(); estimate[1, 0] = 10.0
    >>> mask = np.array([[False, False], [True, True], [False, False]])
    >>> error_over_time(truth, estimate, mask).tolist()  # frame 1: 1 cm on 3 of 6 coordinates
    [nan, 0.7071067811865476, nan]
    """
    err = np.where(mask[..., None], (estimate_mm - truth_mm) / 10.0, np.nan).reshape(len(mask), -1)
    counted = np.isfinite(err).sum(axis=1)
    total = np.nansum(err**2, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counted > 0, np.sqrt(total / np.maximum(counted, 1)), np.nan)
