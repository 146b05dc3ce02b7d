"""The paper's published figures (Kucherenko, Beskow & Kjellström 2018), RMSE in cm, as
(mean, s.d.); s.d. None where the paper gives none (numbers read off a diagram are marked).

The paper's test takes are CMU 102_03 (basketball), 14_01 (boxing) and 85_02 (jump turn);
only 85_02 is in ../shared/data, so only its column can be set beside our figures on the
same take. The paper trained on hours of CMU data; our models on what the model card says.
"""

from __future__ import annotations

TEST_TAKES = {"basketball": "102_03", "boxing": "14_01", "jump turn": "85_02"}

# Table 2 (a, b, c): 10, 20, 30 % of the markers missing, gaps of N(10, 5) frames.
TABLE2: dict[int, dict[str, dict[str, tuple[float, float | None] | None]]] = {
    10: {
        "interpolation": {"basketball": (0.64, 0.03), "boxing": (1.06, 0.12), "jump turn": (1.74, 0.3)},
        "Wang [20]*": {"basketball": (0.4, None), "boxing": (0.5, None), "jump turn": None},
        "Peng [15]": {"basketball": None, "boxing": None, "jump turn": None},
        "Burke [3]": {"basketball": (4.56, 0.17), "boxing": (3.47, 0.19), "jump turn": (15.97, 1.34)},
        "Window (paper)": {"basketball": (2.34, 0.27), "boxing": (2.61, 0.21), "jump turn": (4.4, 0.5)},
        "LSTM (paper)": {"basketball": (1.21, 0.02), "boxing": (1.44, 0.02), "jump turn": (2.52, 0.3)},
    },
    20: {
        "interpolation": {"basketball": (0.67, 0.04), "boxing": (1.09, 0.07), "jump turn": (1.91, 0.31)},
        "Wang [20]*": {"basketball": (1.6, None), "boxing": (1.5, None), "jump turn": None},
        "Peng [15]": {"basketball": None, "boxing": (4.94, None), "jump turn": (5.12, None)},
        "Burke [3]": {"basketball": (4.18, 0.48), "boxing": (3.98, 0.07), "jump turn": (27.1, 1.21)},
        "Window (paper)": {"basketball": (2.42, 0.32), "boxing": (2.77, 0.13), "jump turn": (4.3, 0.75)},
        "LSTM (paper)": {"basketball": (1.34, 0.01), "boxing": (1.58, 0.04), "jump turn": (2.67, 0.2)},
    },
    30: {
        "interpolation": {"basketball": (0.7, 0.1), "boxing": (1.21, 0.14), "jump turn": (2.29, 0.3)},
        "Wang [20]*": {"basketball": (0.9, None), "boxing": (0.9, None), "jump turn": None},
        "Peng [15]": {"basketball": None, "boxing": (4.36, None), "jump turn": (4.9, None)},
        "Burke [3]": {"basketball": (4.23, 0.57), "boxing": (4.01, 0.26), "jump turn": (34.9, 2.55)},
        "Window (paper)": {"basketball": (2.33, 0.13), "boxing": (2.63, 0.08), "jump turn": (4.53, 0.48)},
        "LSTM (paper)": {"basketball": (1.48, 0.03), "boxing": (1.75, 0.07), "jump turn": (3.1, 0.25)},
    },
}

# Tables 3 (LSTM) and 4 (Window): 20 % missing in gaps of 100 frames; no jump-turn column.
GENERALIZATION = {
    "lstm": {
        "complete": {"basketball": (7.9, 0.14), "boxing": (2.08, 0.5)},
        "without the subject": {"basketball": (9.93, 0.96), "boxing": (2.13, 0.42)},
        "without the motion": {"basketball": (8.54, 1.04), "boxing": (2.57, 1.18)},
    },
    "window": {
        "complete": {"basketball": (5.59, 0.29), "boxing": (3.54, 0.15)},
        "without the subject": {"basketball": (5.68, 0.48), "boxing": (4.37, 1.13)},
        "without the motion": {"basketball": (6.52, 0.54), "boxing": (4.58, 1.51)},
    },
}


def format_figure(value: tuple[float, float | None] | None) -> str:
    """A published figure as the reports print it: mean ± s.d., the mean alone, or n.a.

    Examples
    --------
    >>> format_figure((2.52, 0.3)), format_figure((0.4, None)), format_figure(None)
    ('2.52 ± 0.3', '0.4', 'n.a.')
    >>> format_figure(TABLE2[10]["LSTM (paper)"]["jump turn"])
    '2.52 ± 0.3'
    """
    if value is None:
        return "n.a."
    mean, sd = value
    return f"{mean:g}" if sd is None else f"{mean:g} ± {sd:g}"


# Issue #22's table: the published long-gap methods on the long complete takes of ../shared/data,
# one 5 s gap in mid-take on 30 or 3 markers (evaluation.cases ``l30``, ``l3``), seeds 11-13, RMSE
# per coordinate over the removed samples (cm, mean ± s.d. over the seeds), each run from its
# authors' published code as they ship it (measured when the issue was filed, not by this
# package's benchmarks): Gløersen & Federolf 2016 R2 (pyCGM2's port, fixed) and Tits, Tilmanne &
# Dutoit 2018 (PMA, under Octave). benchmarks/long_takes.py sets mocapfill's figures beside them.
LONG_TAKE_PEERS: dict[str, dict[str, dict[str, tuple[float, float]]]] = {
    "Gløersen R2": {
        "HDM_bd_01-02_01_120": {"l30": (4.51, 1.10), "l3": (0.76, 0.28)},
        "135_02": {"l30": (6.28, 2.58), "l3": (0.86, 0.33)},
        "85_12": {"l30": (6.80, 2.84), "l3": (0.91, 0.16)},
    },
    "Tits 2018": {
        "HDM_bd_01-02_01_120": {"l30": (3.81, 0.39), "l3": (0.50, 0.16)},
        "135_02": {"l30": (4.48, 1.63), "l3": (0.60, 0.11)},
        "85_12": {"l30": (5.26, 2.17), "l3": (1.94, 1.46)},
    },
}
