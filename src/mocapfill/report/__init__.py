"""Seeing a fill: the self-contained HTML report (``html``, ``data``, ``segments``) and the gap
timeline as an image (``timeline``)."""

from __future__ import annotations

from ..fills.results import FillResult
from ..motion import Motion
from .data import ReportInput
from .html import render, write_report


def report_input(original: Motion, result: FillResult, title: str = "") -> ReportInput:
    """What a report shows of a fill done here.

    Examples
    --------
    >>> import numpy as np
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import LinearFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = pos[:5, 6] = np.nan
    >>> gappy = take.with_positions(pos)
    >>> report = report_input(gappy, LinearFill().fit_transform(gappy), title="walk")
    >>> report.method, report.left
    ('linear', ((6, 0, 5, "at the take's start or end (no observation on one side)"),))
    """
    left = tuple((lg.gap.point, lg.gap.start, lg.gap.stop, lg.reason) for lg in result.left)
    return ReportInput(original, result.motion, result.method, result.sigma, result.source, result.source_names,
                       left, result.notes, result.shares or None, title, result.members)


__all__ = ["ReportInput", "render", "report_input", "write_report"]
