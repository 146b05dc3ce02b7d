"""What a fill hands back and what travels between a method and the fill contract: the
gaps left and why (``LeftGap`` and its reasons), the filled take (``FillResult``, which shows
itself in a notebook as a summary over its gap timeline, ``fills.timeline``), what a
method sees of a take (``TakeView``, ``ColumnsView``) and what it returns (``Filled``,
``GapEstimate``), and the default fill's members' own estimates of each gap beside their blend
(``MemberEstimates``: what the report shows per gap, and ``fill --decisions`` chooses from).

These are plain records, with no fill in them: they stand apart from the contract that
builds them (:class:`mocapfill.fills.base.FillMethod`) so that the callers that only read a
result (the report, the checks, the default fill's blend) need not know how a fill runs.
"""

from __future__ import annotations

import html
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..gaps import Gap
from ..motion import Motion
from .timeline import FILLED_COLOUR, MISSING_COLOUR, Layer, figure_svg, timeline_figure


#: Reasons a gap is left unfilled, as the summary prints them.
REASON_TOO_LONG = "longer than --max-gap"
REASON_NEVER_OBSERVED = "marker never observed in the take"
REASON_EDGE = "at the take's start or end (no observation on one side)"
REASON_METHOD = "the method could not fill it"
REASON_NOT_ASKED = "not among the gaps asked for"

#: The method a result names for the samples ``edges="hold"`` held (not estimated by any method).
HELD = "hold"


@dataclass(frozen=True)
class LeftGap:
    """A gap a fill left missing, and why (one line a user can read).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import SplineFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[:5, 4] = np.nan
    >>> [left] = SplineFill().fit_transform(take.with_positions(pos)).left
    >>> left.gap, left.reason
    (Gap(point=4, start=0, stop=5), "at the take's start or end (no observation on one side)")
    """
    gap: Gap
    reason: str


#: What a method measured of a gap while filling it, by (point, start): name -> value.
GapMeasures = Mapping[tuple[int, int], Mapping[str, float]]


@dataclass(frozen=True)
class MemberEstimates:
    """The default fill's members' own estimates of the take's gaps, beside the blend of them:
    what the report shows of a clicked gap and what a decision (``fill --decisions``) may take
    instead of the blend.

    ``points``, ``starts``, ``stops``: the gaps (the take's point, first frame, stop), ordered by
    point then start, as the first stage found them (every gap of the take's fillable markers);
    ``members``: the members that ran on the take; ``values[member]``: its estimate of the gaps'
    samples (mm, (samples, 3), gap after gap in that order, NaN where it could not fill), the
    very values the blend weighed; ``expected_mm`` (members, gaps): the 3D RMS error the blend's
    model expects of each member on each gap (NaN where the model does not know the member or the
    member did not fill the gap whole); ``strays_mm`` (members, gaps): how far its estimate is
    from the median of the others' (3D RMS over the gap, mm; NaN with fewer than two others, the
    blend's disagreement feature); ``weights`` (members, gaps): its weight in the blend;
    ``blend_mm`` (gaps,): the blend's expected error; ``blended`` (gaps,): the gaps the fill
    filled by the blend (not left, not held by ``edges="hold"``), the ones a decision may change;
    ``fill``: what made this fill's result beside the take, its options and shipped models
    (``ensemble.decisions.fill_identity``), which a decisions file records and is checked against.

    Examples
    --------
    >>> est = MemberEstimates(np.array([0]), np.array([2]), np.array([4]), ("a", "b"),
    ...                       {"a": np.zeros((2, 3)), "b": np.full((2, 3), np.nan)},
    ...                       np.array([[3.0], [np.nan]]), np.full((2, 1), np.nan), np.array([[1.0], [0.0]]),
    ...                       np.array([3.0]), np.array([True]))
    >>> est.gap(0, 2, 4), est.gap(0, 2, 5), est.whole()[:, 0].tolist(), est.estimate("a", 0).shape
    (0, None, [True, False], (2, 3))
    """

    points: np.ndarray
    starts: np.ndarray
    stops: np.ndarray
    members: tuple[str, ...]
    values: Mapping[str, np.ndarray]
    expected_mm: np.ndarray
    strays_mm: np.ndarray
    weights: np.ndarray
    blend_mm: np.ndarray
    blended: np.ndarray
    fill: Mapping[str, Any] | None = None

    def __len__(self) -> int:
        return int(self.points.size)

    def offsets(self) -> np.ndarray:
        """Where each gap's samples begin in ``values``."""
        return np.concatenate(([0], np.cumsum(self.stops - self.starts)[:-1])).astype(np.int64) if len(self) \
            else np.zeros(0, np.int64)

    def gap(self, point: int, start: int, stop: int) -> int | None:
        """The index of the gap of ``point`` over frames ``start`` to ``stop`` (exclusive), or None."""
        hit = np.flatnonzero((self.points == point) & (self.starts == start) & (self.stops == stop))
        return int(hit[0]) if hit.size else None

    def estimate(self, member: str, gap: int) -> np.ndarray:
        """``member``'s estimate of gap ``gap``: (its length, 3) mm."""
        a = int(self.offsets()[gap])
        return self.values[member][a:a + int(self.stops[gap] - self.starts[gap])]

    def whole(self) -> np.ndarray:
        """(members, gaps) bool: whether each member filled each gap whole."""
        if not len(self):
            return np.zeros((len(self.members), 0), bool)
        offsets = self.offsets()
        return np.stack([np.add.reduceat((~np.isfinite(self.values[m]).all(axis=1)).astype(np.int64), offsets) == 0
                         for m in self.members]) if self.members else np.zeros((0, len(self)), bool)


@dataclass(frozen=True)
class FillResult:
    """A filled take, which samples were filled, and which gaps were left and why.

    ``measures`` holds what the method measured of each gap on the take while filling it (the
    rigid fill: how rigid the marker and its donors are; PCA: how well the donors predict the
    marker), keyed by the take's (point, start): the default fill weighs estimates by them.
    ``notes`` are lines a user may want to read (which members the default fill used and why).
    ``shares``: the methods the filled samples came from, each one's share of their weight (the
    default fill's members; empty for a single method, whose share is all of it). ``sigma``: the
    uncertainty of every filled sample, where the method knows it.

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import LinearFill
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> pos = take.positions.copy()
    >>> pos[20:35, 5] = pos[40:45, 5] = np.nan
    >>> result = LinearFill().fit_transform(take.with_positions(pos))
    >>> result.method, result.n_filled, result.n_gaps_filled, result.filled.shape, result.sigma is None
    ('linear', 20, 2, (60, 41), True)
    """

    motion: Motion
    filled: np.ndarray  # (frames, points) bool
    left: tuple[LeftGap, ...]
    method: str
    measures: GapMeasures = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    shares: dict[str, float] = field(default_factory=dict)
    #: σ of each filled sample's 3D error (mm; NaN elsewhere), where the method models its own
    #: error (the default fill: ``ensemble.uncertainty``); None where it does not
    sigma: np.ndarray | None = None
    #: which method each filled sample came from (frames, points): an index into
    #: ``source_names`` (the default fill: the member of most weight in the sample's gap), -1
    #: elsewhere; None: all from ``method``
    source: np.ndarray | None = None
    source_names: tuple[str, ...] = ()
    #: the default fill's members' own estimates of each gap, beside the blend (None for a
    #: single method's fill)
    members: MemberEstimates | None = None

    @property
    def n_filled(self) -> int:
        return int(self.filled.sum())

    @property
    def n_gaps_filled(self) -> int:
        """Runs of filled samples, counted per point."""
        f = self.filled.astype(np.int8)
        return int((np.diff(f, axis=0, prepend=0) == 1).sum())

    # --- how a result shows itself: the terminal, and a notebook ----------------------------
    def _take_name(self) -> str | None:
        """The name of the file the take was read from (``read_motion``'s ``info["path"]``)."""
        path = self.motion.info.get("path")
        return Path(path).name if path else None

    def _gapped(self) -> np.ndarray:
        """(points,) bool: the markers that had gaps, filled or left."""
        return self.motion.fillable & (self.filled | self.motion.missing).any(axis=0)

    def __repr__(self) -> str:
        """One line: the method, the take, and what was filled and left (the dataclass's own repr
        would print every position of the take).

        Examples
        --------
        >>> from mocapfill.fills import LinearFill
        >>> from mocapfill.io.sample import gappy_sample
        >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
        >>> LinearFill().fit_transform(gappy)
        <FillResult: linear on sample_jumpturn.c3d, 60 frames at 120 Hz; 15 samples filled in 1 gaps, 0 gaps left>
        """
        name = self._take_name()
        m = self.motion
        return (f"<FillResult: {self.method}{f' on {name}' if name else ''}, {m.n_frames} frames at {m.rate:g} Hz; "
                f"{self.n_filled} samples filled in {self.n_gaps_filled} gaps, {len(self.left)} gaps left>")

    def summary_rows(self) -> list[tuple[str, str]]:
        """What the result shows of itself in a notebook, as (what, value) rows of plain text:
        the take, the method, frames and rate, what was filled and left, σ where the method
        models it, and the notes (the default fill's: its members' shares), as the command line
        prints them.

        Examples
        --------
        >>> from mocapfill.fills import LinearFill
        >>> from mocapfill.io.sample import gappy_sample
        >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
        >>> for what, value in LinearFill().fit_transform(gappy).summary_rows():
        ...     print(f"{what}: {value}")
        take: sample_jumpturn.c3d
        method: linear
        frames: 60 (0.50 s at 120 Hz, from frame 1)
        markers: 41, 1 with gaps
        filled: 15 samples in 1 gaps
        left: 0 gaps
        """
        m = self.motion
        rows = [("take", self._take_name()), ("method", self.method),
                ("frames", f"{m.n_frames} ({m.duration:.2f} s at {m.rate:g} Hz, from frame {m.first_frame})"),
                ("markers", f"{int(m.fillable.sum())}, {int(self._gapped().sum())} with gaps"),
                ("filled", f"{self.n_filled} samples in {self.n_gaps_filled} gaps")]
        left = f"{len(self.left)} gaps"
        if self.left:
            reasons = Counter(lg.reason for lg in self.left)
            left += (f" ({sum(lg.gap.length for lg in self.left)} samples): "
                     + "; ".join(f"{n} {reason}" for reason, n in reasons.items()))
        rows.append(("left", left))
        sigma = self.sigma[self.filled] if self.sigma is not None else np.empty(0)
        sigma = sigma[np.isfinite(sigma)]
        if sigma.size:
            rows.append(("σ (mm)", f"median {np.median(sigma):.1f}, 95th percentile {np.percentile(sigma, 95):.1f}, "
                                   f"largest {sigma.max():.1f}"))
        rows += [("note", note) for note in self.notes]
        return [(what, value) for what, value in rows if value]

    def timeline_svg(self) -> str | None:
        """The gap timeline of the markers that had gaps, filled samples and those left, against
        time in seconds from the take's first frame, as an ``<svg>`` element; None where no
        marker had a gap.

        Examples
        --------
        >>> from mocapfill.fills import LinearFill
        >>> from mocapfill.io.sample import gappy_sample
        >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
        >>> svg = LinearFill().fit_transform(gappy).timeline_svg()
        >>> svg.startswith("<svg"), ">LKNE<" in svg, ">filled<" in svg
        (True, True, True)
        >>> LinearFill().fit_transform(take).timeline_svg() is None
        True
        """
        m = self.motion
        rows = np.flatnonzero(self._gapped())
        if rows.size == 0:
            return None
        layers = [Layer("filled", FILLED_COLOUR, self.filled[:, rows]), Layer("left", MISSING_COLOUR, m.missing[:, rows])]
        # time from the take's first frame, as Motion.to_xarray and to_pandas count it
        figure = timeline_figure([m.names[i] for i in rows], m.rate, layers, width=7.0, row_height=0.14, min_height=1.4)
        return figure_svg(figure)

    def _repr_html_(self) -> str:
        """What a notebook shows of the result: :meth:`summary_rows` as a table and
        :meth:`timeline_svg` under it; every string from the file (labels, its name, notes)
        escaped as text.

        Examples
        --------
        >>> from mocapfill.fills import LinearFill
        >>> from mocapfill.io.sample import gappy_sample
        >>> take, gappy = gappy_sample()  # 60 frames; marker 5 missing over frames 20-34
        >>> page = LinearFill().fit_transform(gappy)._repr_html_()
        >>> page.startswith('<div class="mocapfill-fill-result">'), "<td" in page, "<svg" in page
        (True, True, True)
        """
        cell = 'style="text-align: left; padding: 1px 8px 1px 0"'
        table = "".join(f"<tr><th {cell}>{html.escape(what)}</th><td {cell}>{html.escape(value)}</td></tr>"
                        for what, value in self.summary_rows())
        svg = self.timeline_svg()
        timeline = (f'<div title="gap timeline: filled and left samples per marker">{svg}</div>' if svg
                    else "<p>No marker had a gap.</p>")
        return f'<div class="mocapfill-fill-result"><table>{table}</table>{timeline}</div>'



@dataclass(frozen=True)
class TakeView:
    """What a fill needs of the take it fills beyond the positions ``_fill`` gets: built per take
    by :meth:`FillMethod._view` and handed to ``_fill`` (``view=``, for methods that
    ``uses_view``), never kept on the method. Methods add fields in subclasses (the networks:
    the columns of their markers).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.fills import LinearFill
    >>> view = LinearFill()._view(read_motion(sample_path()).frames(0, 10))
    >>> view.labels[0], view.names[0]
    ('Male:LFWT', 'LFWT')
    """

    #: the labels and names (``Motion.names``) of the fillable points, the columns ``_fill`` sees
    labels: tuple[str, ...]
    names: tuple[str, ...]


@dataclass(frozen=True)
class ColumnsView(TakeView):
    """The take as a model of its own markers sees it (the networks): the column (among the
    fillable points) of each of the model's markers, in the model's order.

    Examples
    --------
    >>> view = ColumnsView(("S:LSHO", "S:RSHO"), ("LSHO", "RSHO"), columns=(1, 0))  # a model of RSHO, LSHO
    >>> [view.names[c] for c in view.columns]
    ['RSHO', 'LSHO']
    """

    columns: tuple[int, ...]


@dataclass(frozen=True)
class Filled:
    """What ``_fill`` returns (a bare array of positions is read as ``Filled(values)``): the
    positions (frames, points, 3) mm, NaN where it could not fill; what it measured of the gaps,
    by (column of ``positions``, start); notes and shares as :class:`FillResult` has them;
    ``reasons``: why it left a gap it did not fill, by (column, start), as its
    :class:`LeftGap` says it (a gap it leaves without one: :data:`REASON_METHOD`, or
    :data:`REASON_EDGE` at the take's start or end). Keep the reasons few (one per cause, not per
    gap): the summaries count the gaps left by reason.

    Examples
    --------
    >>> filled = Filled(np.zeros((5, 2, 3)), measures={(0, 1): {"rigidity_mm": 2.5}})
    >>> filled.values.shape, filled.measures[0, 1], filled.notes, filled.reasons
    ((5, 2, 3), {'rigidity_mm': 2.5}, (), {})
    """

    values: np.ndarray
    measures: GapMeasures = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    shares: Mapping[str, float] = field(default_factory=dict)
    reasons: Mapping[tuple[int, int], str] = field(default_factory=dict)


@dataclass(frozen=True)
class GapEstimate:
    """What ``_fill_gap`` may return where it measured the gap too (a bare array or None is read
    as ``GapEstimate(values)``): the (b - a, 3) estimate or None, and the gap's measures.

    Examples
    --------
    >>> estimate = GapEstimate(np.zeros((4, 3)), {"match_mm": 12.0})
    >>> estimate.values.shape, estimate.measures
    ((4, 3), {'match_mm': 12.0})
    """

    values: np.ndarray | None
    measures: Mapping[str, float] | None = None
