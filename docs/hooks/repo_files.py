"""MkDocs hook: the repository's Markdown that lives outside docs/ brought into the site.

- The home page (``index.md``) opens with README.md, the newcomer's page, followed by the map of
  every page that docs/index.md holds, its headings one level down.
- The model cards, ``src/mocapfill/data/models/*.md``, become the pages ``models/<name>.md``.
- In the API reference, the docstrings' Sphinx roles (``:class:`BlendModel```, ``:func:`~a.b.f```),
  which Markdown leaves as text, become code, linked where the name is a full path that the
  reference documents (mkdocs-autorefs resolves them, silently leaving the others plain).
- A link in any of these pages is written relative to the file it is in, as it reads on a clone;
  a link that leaves docs/ for README.md or a model card is pointed at that page of the site, a
  link to a folder of docs/ at the folder's ``index.md``. Links inside docs/ are left as they are.

Nothing is copied into docs/: the pages are generated at build time, so the sources stay where
the package and the README need them.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path

from mkdocs.structure.files import File

CARDS = "src/mocapfill/data/models"
# [text](target) and ![alt](target); the target without spaces, an optional "title" after it
LINK = re.compile(r"(!?\[[^\]]*\]\()([^)\s]+)((?:\s+\"[^\"]*\")?\))")
FENCE = re.compile(r"^(```|~~~)", re.MULTILINE)


def _repo(config) -> Path:
    return Path(config.config_file_path).resolve().parent


def _docs_prefix(config) -> str:
    return Path(config.docs_dir).resolve().relative_to(_repo(config)).as_posix() + "/"


_CARD_PAGES: set[str] = set()


def on_files(files, config):
    _CARD_PAGES.clear()
    for card in sorted((_repo(config) / CARDS).glob("*.md")):
        _CARD_PAGES.add(f"models/{card.name}")
        files.append(File.generated(config, f"models/{card.name}", content=card.read_text(encoding="utf-8")))
    return files


def _site_target(resolved: str, config) -> str | None:
    """The docs_dir path a repository path is shown at, or None where the site has no page for it."""
    repo, docs = _repo(config), _docs_prefix(config)
    if resolved == "README.md":
        return "index.md"
    if resolved.startswith(CARDS + "/") and resolved.endswith(".md"):
        return "models/" + resolved[len(CARDS) + 1:]
    if resolved.startswith(docs) or resolved + "/" == docs:
        inside = resolved[len(docs):]
        if (repo / resolved).is_dir():
            return posixpath.join(inside, "index.md") if (repo / resolved / "index.md").is_file() else None
        return inside
    return None


def _rewrite(markdown: str, repo_path: str, page_uri: str, config, everything: bool) -> str:
    """The page's relative links, resolved from ``repo_path`` (where the text lives in the repository)
    and written relative to ``page_uri`` (where it is shown in the site)."""
    docs = _docs_prefix(config)

    def link(m: re.Match) -> str:
        target = m.group(2)
        if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:|^#|^/", target):  # a URL, an anchor, an absolute path
            return m.group(0)
        path, _, anchor = target.partition("#")
        resolved = posixpath.normpath(posixpath.join(posixpath.dirname(repo_path), path))
        if not everything and resolved.startswith(docs) and not (_repo(config) / resolved).is_dir():
            return m.group(0)  # a link inside docs/: MkDocs resolves it itself
        site = _site_target(resolved, config)
        if site is None:
            return m.group(0)  # left for MkDocs to report
        new = posixpath.relpath(site, posixpath.dirname(page_uri) or ".")
        return m.group(1) + new + ("#" + anchor if anchor else "") + m.group(3)

    return _outside_code(markdown, lambda text: LINK.sub(link, text))


def _outside_code(markdown: str, change) -> str:
    """``change`` applied to the Markdown outside fenced code blocks."""
    parts = FENCE.split(markdown)
    # FENCE.split keeps the fence markers: text, marker, code, marker, text, ...
    out, in_code = [], False
    for i, part in enumerate(parts):
        if i % 2 == 1:  # a fence marker
            out.append(part)
            in_code = not in_code
            continue
        out.append(part if in_code else change(part))
    return "".join(out)


def on_page_markdown(markdown, page, config, files):
    uri = page.file.src_uri
    docs = _docs_prefix(config)
    if uri in _CARD_PAGES:
        return _rewrite(markdown, f"{CARDS}/{uri[len('models/'):]}", uri, config, everything=True)
    markdown = _rewrite(markdown, docs + uri, uri, config, everything=False)
    if uri == "index.md":
        readme = (_repo(config) / "README.md").read_text(encoding="utf-8")
        # the map's headings one level down, under the README's title, so that the page has one
        markdown = _outside_code(markdown, lambda text: re.sub(r"^#", "##", text, flags=re.MULTILINE))
        markdown = _rewrite(readme, "README.md", uri, config, everything=True) + "\n\n---\n\n" + markdown
    return markdown


# a role as the Markdown of a docstring renders it: :class:<code>~mocapfill.x.Y</code>
# (a name may be wrapped over two lines of the docstring, or relative: .c3d_format)
ROLE = re.compile(r":(?:py:)?(?:class|meth|func|mod|data|attr|exc|obj|const):<code>(~?)(\.?[A-Za-z_][\w.\s]*?)(\(\))?</code>")


def on_page_content(html, page, config, files):
    if not page.file.src_uri.startswith("api/"):
        return html

    def role(m: re.Match) -> str:
        short, name, call = m.group(1), re.sub(r"\s+", "", m.group(2)), m.group(3) or ""
        title = (name.rsplit(".", 1)[-1] if short else name) + call
        code = f"<code>{title}</code>"
        if "." not in name or name.startswith("."):
            return code
        return f'<autoref identifier="{name}" optional>{code}</autoref>'

    return ROLE.sub(role, html)
