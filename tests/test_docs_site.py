"""The documentation site's sources: every page in the navigation, every public module and
name in the API reference, and a README that is a front page whose links resolve.

Building the site (``mkdocs build --strict``) and checking the built HTML's links
(``scripts/check_site_links.py``) are CI steps of their own (.ci/run); these tests hold
what the build cannot see: a page left out of the navigation, a module left out of the
API reference, a README link to a file that is not there.
"""

from __future__ import annotations

import importlib
import pkgutil
import re
import sys
from pathlib import Path

import glshade

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
sys.path.insert(0, str(ROOT / "scripts"))

import check_site_links  # noqa: E402
import mkdocs_hooks  # noqa: E402


def nav_entries() -> list[str]:
    """The file names of mkdocs.yml's nav, read without a YAML parser (one entry a line)."""
    text = (ROOT / "mkdocs.yml").read_text().split("\nnav:\n")[1]
    return re.findall(r"^\s+- (?:[^:\n]+: )?([\w./-]+\.(?:md|html))\s*$", text, re.M)


def test_every_page_is_in_the_navigation_and_every_entry_exists():
    nav = nav_entries()
    assert len(nav) == len(set(nav))
    pages = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")}
    assert pages - set(nav) == set(), "pages the site's navigation leaves out"
    assert all((DOCS / n).is_file() for n in nav), [n for n in nav if not (DOCS / n).is_file()]
    for page in ("spec.md", "guide.md", "design.md", "api/index.md", "playground.html"):
        assert page in nav


def test_the_guide_is_included_as_generated():
    """docs/guide.md is the site's page as scripts/build_guide.py writes it: no plugin or
    include rewrites it (tests/test_guide.py compares the file itself)."""
    config = (ROOT / "mkdocs.yml").read_text()
    assert "guide.md" in config and "include-markdown" not in config and "macros" not in config


def public_modules() -> list[str]:
    names = ["glshade"]
    for info in pkgutil.walk_packages(glshade.__path__, "glshade."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


def api_directives() -> dict[str, str]:
    """Each ``::: name`` of docs/api/ -> the page it is on."""
    found = {}
    for page in sorted((DOCS / "api").glob("*.md")):
        for name in re.findall(r"^::: ([\w.]+)\s*$", page.read_text(), re.M):
            found[name] = page.name
    return found


def test_every_public_module_has_its_api_reference():
    documented = api_directives()
    missing = [m for m in public_modules() if m not in documented and m != "glshade"]
    assert not missing, f"modules with no '::: module' in docs/api/: {missing}"
    for name in documented:  # and each directive names something that exists
        module, _, attr = name.rpartition(".")
        try:
            importlib.import_module(name)
        except ModuleNotFoundError:
            assert hasattr(importlib.import_module(module), attr), name


def test_every_public_name_is_in_the_api_index():
    index = (DOCS / "api" / "index.md").read_text()
    for name in glshade.__all__:
        assert f"[`glshade.{name}`]" in index, name
    assert "::: glshade.render" in index


def test_the_readme_is_a_front_page():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 300
    for heading in ("## Quickstart", "## Install", "## Batch rendering", "## Teaching"):
        assert heading in text
    assert "bash scripts/setup.sh && .venv/bin/glshade demo --out out/demo" in text


def heading_anchors(markdown: str) -> set[str]:
    """The anchors GitHub and MkDocs give a page's headings (lower case, punctuation
    dropped, spaces as hyphens)."""
    return {
        re.sub(r"[^\w\- ]", "", h.lower()).strip().replace(" ", "-")
        for h in re.findall(r"^#+ (.+?)\s*$", markdown, re.M)
    }


def test_the_readmes_links_resolve():
    text = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    assert len(links) > 20
    for link in links:
        if re.match(r"\w+:", link):
            continue
        path, _, fragment = link.partition("#")
        target = ROOT / path if path else ROOT / "README.md"
        assert target.exists(), link
        if fragment:
            assert fragment in heading_anchors(target.read_text()), link


def test_the_link_check_finds_a_broken_link(tmp_path):
    (tmp_path / "index.html").write_text(
        '<a href="a.html#x">a</a> <a href="https://example.org/">out</a> <img src="b.png">'
        '<a href="a.html#nope"></a><a href="#top"></a><p id="top"></p>'
    )
    (tmp_path / "a.html").write_text('<h1 id="x">a</h1><a href="../../elsewhere.html"></a>')
    broken, local, external = check_site_links.check(tmp_path)
    assert (local, external) == (5, 1)
    assert sorted(broken) == [
        "a.html: ../../elsewhere.html (outside the site)",
        "index.html: a.html#nope (no id 'nope')",
        "index.html: b.png (no file b.png)",
    ]


def test_the_site_links_each_citation_to_its_section():
    anchors = mkdocs_hooks.section_anchors((DOCS / "spec.md").read_text())
    assert sorted(anchors) == list(range(1, 17)) and anchors[7] == "7-coverage-rule"
    missing = "SPEC section " + "99"  # written apart: tests/test_spec.py reads this file
    html = (
        f"<p>as SPEC sections 4 and 6 say ({missing})</p>"
        '<pre><code>// SPEC section 2</code></pre><a href="x">SPEC section 3</a>'
    )
    assert mkdocs_hooks.link_citations(html, "../spec.html", anchors) == (
        '<p>as SPEC sections <a href="../spec.html#4-lighting-equations-identical-on-gpu-and-cpu">'
        f'4</a> and <a href="../spec.html#6-shading">6</a> say ({missing})</p>'
        '<pre><code>// SPEC section 2</code></pre><a href="x">SPEC section 3</a>'
    )
