"""The report as one self-contained HTML file: the page, its style and its script are the
package's own (``report/assets``), the take's data is embedded, nothing is fetched.

Every string that comes from a file (labels, the file's name, method names, notes) is text on
the page, never markup: the template's values are HTML-escaped, the embedded JSON cannot end
its script element or open a comment or an element (:func:`embedded_json`), and the page's
script builds its DOM with ``textContent``, never ``innerHTML``.
"""

from __future__ import annotations

import html
import json
import os
from importlib.resources import files
from pathlib import Path
from string import Template

from ..version import __version__
from ..io.errors import printable
from ..io.atomic import check_output_path, write_text
from .data import ReportInput, pack


def _asset(name: str) -> str:
    return (files("mocapfill") / "report" / "assets" / name).read_text(encoding="utf-8")


#: what the embedded JSON writes as escapes: ``<`` ``>`` ``&`` (inside a script element
#: ``</script``, ``<!--`` and ``<script`` change how the HTML parser reads on, whatever the JSON
#: means) and U+2028/U+2029 (line ends to older script parsers)
JSON_ESCAPES = str.maketrans({"<": "\\u003c", ">": "\\u003e", "&": "\\u0026",
                              "\u2028": "\\u2028", "\u2029": "\\u2029"})


def embedded_json(data: object) -> str:
    r"""``data`` as JSON that can sit inside ``<script type="application/json">`` whatever its
    strings hold. The escaped characters appear only inside JSON strings (the syntax has none
    of them), where the escape is the same character to ``JSON.parse``.

    Examples
    --------
    >>> embedded_json({"label": "</script><!--<b>&"})
    '{"label":"\\u003c/script\\u003e\\u003c!--\\u003cb\\u003e\\u0026"}'
    """
    return json.dumps(data, separators=(",", ":"), allow_nan=False, ensure_ascii=True).translate(JSON_ESCAPES)


def render(report: ReportInput) -> str:
    """The page's HTML (TakeError for a take with no markers to show).

    Examples
    --------
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.report.data import ReportInput
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> page = render(ReportInput(take, take, "linear", title="walk"))
    >>> page.startswith("<!DOCTYPE html>"), "<title>mocapfill report: walk</title>" in page
    (True, True)
    """
    data = pack(report)
    payload = embedded_json(data)
    s = data["summary"]
    subtitle = (f"{data['frames']} frames at {data['rate']:g} Hz ({data['frames'] / data['rate']:.1f} s), "
                f"{s['markers']} markers; {s['filled_samples']} samples filled by {s['method']}, "
                f"{s['gaps_left']} of {s['gaps']} gaps left")
    return Template(_asset("report.html")).substitute(
        title=html.escape(f"mocapfill report: {printable(report.title)}" if report.title else "mocapfill report"),
        subtitle=html.escape(subtitle),
        version=html.escape(__version__), style=_asset("report.css"), data=payload, script=_asset("player.js"))


def write_report(report: ReportInput, path: str | os.PathLike[str], force: bool = False) -> Path:
    """Write the report to ``path`` (.html), atomically; an existing file needs ``force``.

    Examples
    --------
    >>> import tempfile
    >>> from mocapfill import read_motion, sample_path
    >>> from mocapfill.report.data import ReportInput
    >>> take = read_motion(sample_path()).frames(0, 60)
    >>> out = Path(tempfile.mkdtemp()) / "walk.html"
    >>> write_report(ReportInput(take, take, "linear"), out).name
    'walk.html'
    >>> write_report(ReportInput(take, take, "linear"), out)
    Traceback (most recent call last):
    ...
    mocapfill.io.errors.OutputExists: ...walk.html: output exists; pass --force to overwrite it
    """
    path = Path(path)
    check_output_path(path, (), force, (".html", ".htm"))
    write_text(path, render(report), overwrite=force)
    return path
