"""The report as one self-contained HTML file: the page, its style and its script are the
package's own (``report/assets``), the take's data is embedded, nothing is fetched."""

from __future__ import annotations

import html
import json
import os
from importlib.resources import files
from pathlib import Path
from string import Template

from .. import __version__
from ..io.atomic import atomic_path, check_output_path
from .data import ReportInput, pack


def _asset(name: str) -> str:
    return (files("mocapfill") / "report" / "assets" / name).read_text(encoding="utf-8")


def render(report: ReportInput) -> str:
    """The page's HTML."""
    data = pack(report)
    payload = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    s = data["summary"]
    subtitle = (f"{data['frames']} frames at {data['rate']:g} Hz ({data['frames'] / data['rate']:.1f} s), "
                f"{s['markers']} markers; {s['filled_samples']} samples filled by {s['method']}, "
                f"{s['gaps_left']} of {s['gaps']} gaps left")
    return Template(_asset("report.html")).substitute(
        title=html.escape(f"mocapfill report: {report.title}" if report.title else "mocapfill report"),
        subtitle=html.escape(subtitle),
        version=html.escape(__version__), style=_asset("report.css"), data=payload, script=_asset("player.js"))


def write_report(report: ReportInput, path: str | os.PathLike[str], force: bool = False) -> Path:
    """Write the report to ``path`` (.html), atomically; an existing file needs ``force``."""
    path = Path(path)
    check_output_path(path, (), force, (".html", ".htm"))
    text = render(report)
    with atomic_path(path, overwrite=force) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path
