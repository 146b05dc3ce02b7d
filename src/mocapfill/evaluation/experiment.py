"""Run a protocol: every take x trial x contender, scored over the removed samples."""

from __future__ import annotations

import platform
import sys
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..version import __version__
from ..fills import FillMethod
from ..motion import Motion
from .protocols import error_over_time, trials_for
from .runner import fill_and_score


@dataclass(frozen=True)
class Contender:
    """A fill to compare: ``make`` gives a fresh method for each trial.

    Examples
    --------
    >>> from mocapfill.methods import get_method
    >>> spline = Contender("spline", lambda: get_method("spline"), detail="cubic spline")
    >>> spline.make().name, spline.detail
    ('spline', 'cubic spline')
    """

    name: str
    make: Callable[[], FillMethod]
    detail: str = ""


@dataclass(frozen=True)
class Row:
    """One fill of one trial, scored: the take, method, condition, axis value, seed and its scores.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.methods import get_method
    >>> ev = run_protocol("table2", [("85_02.c3d", take)], [Contender("linear", lambda: get_method("linear"))],
    ...                   seeds=(0,), progress=False)
    >>> row = ev.rows[0]
    >>> row.take, row.method, row.condition, row.seed, row.rmse_cm > 0, 0 < row.filled <= 1
    ('85_02.c3d', 'linear', '10 % missing', 0, True, True)
    """
    take: str
    method: str
    condition: str
    x: float
    seed: int
    rmse_cm: float
    rmse3d_cm: float
    filled: float
    seconds: float


@dataclass
class Evaluation:
    """A protocol's rows (every take x trial x contender), Figure 5's curves and what it ran with.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.methods import get_method
    >>> ev = run_protocol("table2", [("85_02.c3d", take)], [Contender("linear", lambda: get_method("linear"))],
    ...                   seeds=(0,), progress=False)
    >>> len(ev.rows), sorted(ev.summary())[0]
    (3, ('85_02.c3d', 'linear', '10 % missing'))
    >>> mean, sd, mean3d, filled, n = ev.summary()[("85_02.c3d", "linear", "20 % missing")]
    >>> n, sd, 0 < filled <= 1  # the linear fill leaves gaps at the take's ends
    (1, 0.0, True)
    """
    protocol: str
    rows: list[Row] = field(default_factory=list)
    # (take, method, condition) -> (seconds from the take's start, mean error over repeats)
    curves: dict[tuple[str, str, str], tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def summary(self) -> dict[tuple[str, str, str], tuple[float, float, float, float, int]]:
        """(take, method, condition) -> (mean, s.d. of rmse_cm, mean rmse3d_cm, mean filled, n)."""
        groups: dict[tuple[str, str, str], list[Row]] = {}
        for r in self.rows:
            groups.setdefault((r.take, r.method, r.condition), []).append(r)
        out = {}
        for key, rows in groups.items():
            e = np.array([r.rmse_cm for r in rows])
            e3 = np.array([r.rmse3d_cm for r in rows])
            f = np.array([r.filled for r in rows])
            finite = np.isfinite(e)
            out[key] = (float(np.mean(e[finite])) if finite.any() else float("nan"),
                        float(np.std(e[finite])) if finite.sum() > 1 else 0.0,
                        float(np.mean(e3[finite])) if finite.any() else float("nan"),
                        float(np.mean(f)), len(rows))
        return out


def versions() -> dict[str, str]:
    """The versions of mocapfill, Python and the libraries an evaluation ran with, and the machine.

    Examples
    --------
    >>> import mocapfill
    >>> found = versions()
    >>> found["mocapfill"] == mocapfill.__version__, sorted(found)[:4]
    (True, ['machine', 'mocapfill', 'numpy', 'python'])
    """
    import numpy
    import scipy

    out = {"mocapfill": __version__, "python": sys.version.split()[0], "numpy": numpy.__version__,
           "scipy": scipy.__version__, "machine": f"{platform.machine()} {platform.system()}"}
    try:
        import torch

        out["torch"] = torch.__version__
    except ImportError:  # pragma: no cover - torch is a dependency
        pass
    return out


def _file_id(take: Motion) -> str:
    src = take.source
    return f"sha256 {src.sha256[:12]}" if getattr(src, "sha256", None) else take.info.get("format", "")


def run_protocol(protocol: str, takes: list[tuple[str, Motion]], contenders: list[Contender],
                 seeds: tuple[int, ...] | None = None, progress: bool = True) -> Evaluation:
    """Takes must be complete where the protocol cuts gaps (observed samples are the truth).

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> from mocapfill.methods import get_method
    >>> ev = run_protocol("table2", [("85_02.c3d", take)], [Contender("linear", lambda: get_method("linear"))],
    ...                   seeds=(0,), progress=False)
    >>> ev.protocol, [r.condition for r in ev.rows], ev.meta["seeds"]
    ('table2', ['10 % missing', '20 % missing', '30 % missing'], [0])
    """
    from tqdm import tqdm

    plan = [(name, truth.select(np.flatnonzero(truth.fillable)), trial)
            for name, truth in takes
            for trial in trials_for(protocol, truth.select(np.flatnonzero(truth.fillable)), seeds)]
    ev = Evaluation(protocol, meta={"versions": versions(), "takes": [n for n, _ in takes],
                                    "files": {n: _file_id(t) for n, t in takes},
                                    "methods": {c.name: c.detail for c in contenders},
                                    "seeds": sorted({t.seed for _, _, t in plan})})
    curve_sums: dict[tuple[str, str, str], list[np.ndarray]] = {}
    bar = tqdm(total=len(plan) * len(contenders), desc=protocol, unit="fill", disable=not progress)
    for take_name, truth, trial in plan:
        t_mm = truth.positions * truth.scale_to_mm()
        for c in contenders:
            score, e_mm = fill_and_score(c.make(), truth, trial.mask)
            ev.rows.append(Row(take_name, c.name, trial.condition, trial.x, trial.seed, score.rmse_cm,
                               score.rmse3d_cm, score.filled, score.seconds))
            if trial.window != (0, 0):
                a, b = trial.window
                curve = error_over_time(t_mm[a:b], e_mm[a:b], trial.mask[a:b])
                curve_sums.setdefault((take_name, c.name, trial.condition), []).append(curve)
                ev.curves[(take_name, c.name, trial.condition)] = (np.arange(a, b) / truth.rate, curve)
            bar.update()
    bar.close()
    for key, curves in curve_sums.items():
        t, _ = ev.curves[key]
        with np.errstate(invalid="ignore"):
            stack = np.vstack(curves)
            counted = np.isfinite(stack).sum(axis=0)
            mean = np.where(counted > 0, np.nansum(stack, axis=0) / np.maximum(counted, 1), np.nan)
        ev.curves[key] = (t, mean)
    return ev
