"""The rendering contract lives in docs/spec.md, and every citation of it resolves.

"SPEC section N" (or "SPEC sections N and M") means section N of docs/spec.md, as the
package's docstring, the README and the docs' index say. These tests hold the code, the
shaders, the scripts, the tests and the docs to that one form, and to sections that exist.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "docs" / "spec.md"
SCANNED = ["glshade", "shaders", "scripts", "tests", "docs", "README.md"]
SUFFIXES = {".py", ".glsl", ".vert", ".frag", ".md", ".html", ".ipynb", ".sh", ".toml", ".txt"}

HEADING = re.compile(r"^## (\d+)\. (.+)$", re.M)
# "SPEC section 4", "SPEC sections 4 and 6", "SPEC sections 4, 6, 9 and 13", "SPEC sections 1-7"
CITATION = re.compile(r"\bSPEC\s+sections?\s+(\d+(?:(?:\s*,\s*|\s+and\s+|\s+to\s+|-)\d+)*)")
# any other way of pointing at the contract: "SPEC 13", "SPEC §13", "SPEC says", SPEC.md,
# or a citation broken across lines (its number out of reach of the check)
OTHER_FORM = re.compile(r"\bSPEC(?:\s*§|\s+\d|\s+says\b|\.md\b|(?:\s+sections?)?[ \t]*$)", re.M)


def spec_sections() -> dict[int, str]:
    return {int(n): title for n, title in HEADING.findall(SPEC.read_text())}


def scanned_files() -> list[Path]:
    files: list[Path] = []
    for name in SCANNED:
        path = ROOT / name
        if path.is_file():
            files.append(path)
            continue
        for p in sorted(path.rglob("*")):
            if p.is_file() and p.suffix in SUFFIXES and "__pycache__" not in p.parts:
                files.append(p)
    return [p for p in files if p != Path(__file__).resolve()]  # this file's wrong examples


def cited_sections(text: str) -> list[tuple[int, int, str]]:
    """(line, section, the citation) for each section a text cites."""
    found = []
    for m in CITATION.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        numbers = [int(n) for n in re.findall(r"\d+", m.group(1))]
        if re.search(r"-|\bto\b", m.group(1)) and len(numbers) == 2:
            numbers = list(range(numbers[0], numbers[1] + 1))
        found += [(line, n, m.group(0)) for n in numbers]
    return found


def test_the_spec_has_sections_1_to_16_in_order():
    assert list(spec_sections()) == list(range(1, 17))


def test_no_section_is_planned_any_more():
    text = SPEC.read_text()
    parts = HEADING.split(text)
    body = {int(parts[i]): parts[i + 2] for i in range(1, len(parts), 3)}
    # every section is implemented: shadows (14), the orthographic camera (15) and lens
    # distortion (16) included
    assert "Status: planned" not in "".join(body.values())


def test_every_citation_names_a_section_that_exists():
    sections = spec_sections()
    files = scanned_files()
    assert len(files) > 100  # the walk found the tree
    bad, count = [], 0
    for path in files:
        text = path.read_text(errors="replace")
        for line, n, citation in cited_sections(text):
            count += 1
            if n not in sections:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {citation!r}: no section {n}")
    assert not bad, "\n".join(bad)
    assert count > 60  # the code cites the contract throughout


def test_every_citation_has_the_one_form():
    bad = []
    for path in scanned_files():
        text = path.read_text(errors="replace")
        for m in OTHER_FORM.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            bad.append(f"{path.relative_to(ROOT)}:{line}: {text[m.start() : m.end() + 20]!r}")
    assert not bad, "write 'SPEC section N' (docs/spec.md):\n" + "\n".join(bad)


def test_the_citation_parser():
    assert cited_sections("SPEC section 4") == [(1, 4, "SPEC section 4")]
    assert [n for _, n, _ in cited_sections("(SPEC sections 4, 6, 9 and 13 options)")] == [
        4,
        6,
        9,
        13,
    ]
    assert [n for _, n, _ in cited_sections("SPEC sections 1-7")] == list(range(1, 8))
    assert cited_sections("SPEC section 99") == [(1, 99, "SPEC section 99")]
    for wrong in ("SPEC 13", "SPEC §13", "SPEC says", "../shared/SPEC.md", "(SPEC section\n# 4)"):
        assert OTHER_FORM.search(wrong), wrong
    assert not OTHER_FORM.search('"SPEC" not in text') and not OTHER_FORM.search("TERM_SPECULAR")


def test_where_the_package_is_introduced_the_citation_form_is_explained():
    import glshade

    sentence = "section N of docs/spec.md"
    assert glshade.__doc__ is not None and sentence in " ".join(glshade.__doc__.split())
    for page in (ROOT / "README.md", ROOT / "docs" / "index.md"):
        assert sentence in " ".join(page.read_text().split()), page
