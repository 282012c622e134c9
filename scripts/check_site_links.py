"""Check every link of the built documentation site that stays inside it, offline.

``mkdocs build --strict`` already refuses a Markdown link to a missing page or anchor;
this reads the HTML it wrote (navigation, the API reference's cross-references, the raw
HTML of the generated guide) and checks that each relative ``href`` or ``src`` names a file
of the site and, with a fragment, an ``id`` on that page. Links with a scheme (https:,
mailto:, data:) are counted and left alone: CI reaches no network but package registries.

    python scripts/check_site_links.py [SITE]     # default: site/; exit 1 on a broken link
"""

from __future__ import annotations

import argparse
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

ROOT = Path(__file__).resolve().parent.parent


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if value is None:
                continue
            if name in ("id", "name"):
                self.ids.add(value)
            elif name in ("href", "src"):  # <a>, <img>, <script>, <link rel=stylesheet>
                self.links.append(value)


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(errors="replace"))
    return page


def check(site: Path) -> tuple[list[str], int, int]:
    """Broken links as 'page: link (why)', the local links checked, the external ones."""
    site = site.resolve()
    pages = {p: _parse(p) for p in sorted(site.rglob("*.html"))}
    broken: list[str] = []
    local = external = 0
    for path, page in pages.items():
        for link in page.links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc:
                external += 1
                continue
            local += 1
            if not parts.path:
                target = path
            elif parts.path.startswith("/"):  # 404.html's links are from the site's root
                target = (site / unquote(parts.path).lstrip("/")).resolve()
            else:
                target = (path.parent / unquote(parts.path)).resolve()
            if target.is_dir():
                target = target / "index.html"
            where = f"{path.relative_to(site)}: {link}"
            if not target.is_relative_to(site):
                broken.append(f"{where} (outside the site)")
                continue
            if not target.is_file():
                broken.append(f"{where} (no file {target.relative_to(site)})")
                continue
            if parts.fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else _parse(target).ids
                if unquote(parts.fragment) not in ids:
                    broken.append(f"{where} (no id {parts.fragment!r})")
    return broken, local, external


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("site", nargs="?", type=Path, default=ROOT / "site")
    args = parser.parse_args()
    site = args.site.resolve()
    if not (site / "index.html").is_file():
        print(f"check_site_links: {site} holds no built site (mkdocs build)", file=sys.stderr)
        return 2
    broken, local, external = check(site)
    for line in broken:
        print(line)
    print(
        f"check_site_links: {local} links inside the site checked, {len(broken)} broken; "
        f"{external} external links not followed"
    )
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
