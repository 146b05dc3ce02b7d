"""The gap timeline, drawn once for every place that shows it: a row per marker, a bar per run of
samples of each layer (a take's missing samples; a fill's filled and left ones) against time.
``mocapfill info --plot`` writes it to an image (``report.timeline.plot_gaps``) and a fill's
result shows it in a notebook (``FillResult._repr_html_``, as inline SVG).

It lies in ``fill``, below ``report``, because :class:`~mocapfill.fills.results.FillResult`
draws it and may not import the report. The figure is matplotlib's ``Figure`` on its own, never
pyplot's: drawing it opens no window and leaves a notebook's plotting backend as it was.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..gaps import gap_arrays

#: The colour of missing samples (a take's gaps; the gaps a fill left).
MISSING_COLOUR = "#d04a3a"
#: The colour of the samples a fill filled.
FILLED_COLOUR = "#3b7dd8"


@dataclass(frozen=True)
class Layer:
    """One kind of bar on the timeline: ``mask`` (frames, rows) True where a bar covers the
    sample, drawn in ``colour``; ``label`` names it in the legend (drawn where there are two
    layers or more)."""

    label: str
    colour: str
    mask: np.ndarray


def timeline_figure(rows: Sequence[str], rate: float, layers: Sequence[Layer], start: float = 0.0, title: str = "",
                    width: float = 10.0, row_height: float = 0.16, min_height: float = 2.5):
    """The timeline of ``layers`` over the rows named ``rows``, as a matplotlib ``Figure``: time in
    seconds at ``rate`` Hz, the first frame at ``start``; ``width`` inches wide, ``row_height``
    inches a row (at least ``min_height`` and at most 30 inches in all).

    Examples
    --------
    >>> mask = np.zeros((100, 2), bool); mask[10:30, 1] = True
    >>> figure = timeline_figure(["LSHO", "RSHO"], 100.0, [Layer("missing", MISSING_COLOUR, mask)], title="walk")
    >>> [t.get_text() for t in figure.axes[0].get_yticklabels()], figure.axes[0].get_title()
    (['LSHO', 'RSHO'], 'walk')
    """
    # matplotlib takes a second to import: put off until a timeline is drawn, since the fill
    # package is imported by every command
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    n_rows = len(rows)
    n_frames = layers[0].mask.shape[0] if layers else 0
    t0 = start
    figure = Figure(figsize=(width, max(min_height, min(row_height * n_rows + 1.2, 30.0))), dpi=120)
    ax = figure.add_subplot()
    for layer in layers:
        points, starts, stops = gap_arrays(layer.mask)
        a, b = t0 + starts / rate, t0 + stops / rate
        boxes = np.stack([np.stack([a, points - 0.4], 1), np.stack([b, points - 0.4], 1),
                          np.stack([b, points + 0.4], 1), np.stack([a, points + 0.4], 1)], axis=1)
        ax.add_collection(PolyCollection(boxes, facecolors=layer.colour, edgecolors="none"))
    ax.set_xlim(t0, t0 + n_frames / rate)
    ax.set_ylim(n_rows - 0.5, -0.5)
    ax.set_yticks(range(n_rows))
    # labels come from files: text, never mathtext (a "$" in a label would be read as TeX)
    ax.set_yticklabels(rows, fontsize=max(4, min(8, 400 / max(n_rows, 1))), parse_math=False)
    ax.set_xlabel("time (s)")
    if title:
        ax.set_title(title, fontsize=10, parse_math=False)
    if len(layers) > 1:
        ax.legend(handles=[Patch(color=layer.colour, label=layer.label) for layer in layers], fontsize=7,
                  loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    ax.grid(axis="x", alpha=0.3)
    figure.tight_layout()
    return figure


def figure_svg(figure) -> str:
    """``figure`` as an ``<svg>`` element to put inside HTML (no XML prolog): text as text, the
    same figure the same SVG.

    Examples
    --------
    >>> mask = np.zeros((100, 1), bool); mask[10:30, 0] = True
    >>> svg = figure_svg(timeline_figure(["LSHO"], 100.0, [Layer("missing", MISSING_COLOUR, mask)]))
    >>> svg.startswith("<svg"), svg.rstrip().endswith("</svg>"), ">LSHO<" in svg
    (True, True, True)
    """
    from matplotlib import rc_context  # put off as timeline_figure's imports are

    out = io.StringIO()
    # text as <text> (a fraction of the size of glyphs drawn as paths); ids from a fixed salt
    with rc_context({"svg.fonttype": "none", "svg.hashsalt": "mocapfill-timeline"}):
        figure.savefig(out, format="svg", metadata={"Date": None})
    text = out.getvalue()
    return text[text.index("<svg"):]
