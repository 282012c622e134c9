"""MkDocs hook (mkdocs.yml, ``hooks:``): every "SPEC section N" of the site links to section N
of the spec page, in the API reference's docstrings and the generated guide too, whose
Markdown stays as written. Text inside links, headings, code and preformatted blocks is
left alone, and so is the spec page itself.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path
from typing import Any

SPEC_PAGE = "spec.md"
CITATION = re.compile(r"\bSPEC\s+sections?\s+\d+(?:(?:\s*,\s*|\s+and\s+|\s+to\s+|-)\d+)*")
HEADING = re.compile(r"^## (\d+)\. (.+?)\s*$", re.M)
_TOKENS = re.compile(r"(<[^>]*>)")
_SKIP = {"a", "code", "pre", "h1", "h2", "h3", "h4", "h5", "h6", "script", "style", "textarea"}


def section_anchors(spec_markdown: str) -> dict[int, str]:
    """Section number -> its heading's anchor, as MkDocs's toc (and GitHub) make them."""
    return {
        int(n): re.sub(r"[^\w\- ]", "", f"{n}. {title}".lower()).strip().replace(" ", "-")
        for n, title in HEADING.findall(spec_markdown)
    }


def link_citations(html: str, spec_url: str, anchors: dict[int, str]) -> str:
    """``html`` with each section number of each citation a link to ``spec_url#anchor``."""

    def numbers(match: re.Match[str]) -> str:
        def one(m: re.Match[str]) -> str:
            n = int(m.group(0))
            return f'<a href="{spec_url}#{anchors[n]}">{n}</a>' if n in anchors else m.group(0)

        words = re.match(r"SPEC\s+sections?\s+", match.group(0))  # then "4 and 6"
        assert words is not None
        return words.group(0) + re.sub(r"\d+", one, match.group(0)[words.end() :])

    out, skipping = [], 0
    for token in _TOKENS.split(html):
        if token.startswith("<"):
            tag = re.match(r"</?\s*([a-zA-Z0-9]+)", token)
            name = tag.group(1).lower() if tag else ""
            if name in _SKIP and not token.endswith("/>"):
                skipping += -1 if token.startswith("</") else 1
                skipping = max(skipping, 0)
            out.append(token)
        else:
            out.append(token if skipping else CITATION.sub(numbers, token))
    return "".join(out)


def on_page_content(html: str, page: Any, config: Any, files: Any) -> str:
    """MkDocs's hook: link the citations of every page but the spec's own."""
    if page.file.src_uri == SPEC_PAGE:
        return html
    anchors = section_anchors((Path(config["docs_dir"]) / SPEC_PAGE).read_text())
    spec = files.get_file_from_path(SPEC_PAGE)
    spec_url = posixpath.relpath(spec.url, posixpath.dirname(page.url) or ".")
    return link_citations(html, spec_url, anchors)
