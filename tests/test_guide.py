"""docs/guide.md is built from the real files by scripts/build_guide.py and so cannot
drift: rebuilt here, it must equal the committed one."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import build_guide  # noqa: E402


def test_the_guide_is_up_to_date():
    assert (ROOT / "docs" / "guide.md").read_text() == build_guide.guide(), (
        "docs/guide.md is stale: run python scripts/build_guide.py"
    )


def test_the_guide_holds_both_implementations_of_every_term():
    text = build_guide.guide()
    for name in ("ambient_light", "diffuse_light", "specular_light"):
        assert f"vec3 {name}(" in text and f"def {name}(" in text
    for image in ("img/figure.png", "img/highlight.png", "img/vectors.svg"):
        assert image in text and (ROOT / "docs" / image).is_file()
    assert (ROOT / "docs" / "img" / "vectors.svg").read_text() == build_guide.vectors_svg()


def test_the_vectors_figures_formula_overlaps_no_label_or_arrow():
    """The formula's line (16 px text: its top 16 px above its baseline) lies below every
    other text's baseline and every arrow's end, so nothing overlaps it."""
    import re

    svg = build_guide.vectors_svg()
    texts = re.findall(r'<text x="[\d.]+" y="([\d.]+)"[^>]*>([^<]*)</text>', svg)
    formula = [float(y) for y, t in texts if t.startswith("R = ")]
    others = [float(y) for y, t in texts if not t.startswith("R = ")]
    ends = [float(y) for y in re.findall(r'y2="([\d.]+)"', svg)]
    assert len(formula) == 1 and len(others) == 7 and len(ends) == 6
    assert formula[0] - 16 > max(others + ends)
    assert formula[0] <= float(re.search(r'height="(\d+)"', svg)[1])


def test_the_guide_explains_what_a_student_meets():
    text = build_guide.guide()
    for word in ("TO_VARYING", "FROM_VARYING", "INTERPOLATION", "halfway", "fatt", "clamp"):
        assert word in text, word
    assert "N.L > 1e-6" in text and "faceted star" not in text
    head = text.split("its head:")[1].split("```")[1]
    assert "#define NUM_LIGHTS 2" in head
    assert "TO_VARYING" not in head  # the head is the specialisation, not interpolation.glsl


def test_every_guard_is_found_in_the_shader():
    """Each guard the guide explains is code in shaders/lighting.glsl (not a comment) and
    survives into the program the GPU compiles with every term and a light."""
    from glshade import RenderOptions
    from glshade.gl.program import shader_sources

    code = [
        ln.split("//")[0] for ln in (ROOT / "shaders" / "lighting.glsl").read_text().split("\n")
    ]
    _, compiled = shader_sources(RenderOptions(shading="phong", terms="all"), 1, False)
    compiled_code = [ln.split("//")[0] for ln in compiled.split("\n")]
    assert len(build_guide.GUARDS) >= 7
    for _, fragment, _ in build_guide.GUARDS:
        assert any(fragment in ln for ln in code), f"{fragment!r} is not code in lighting.glsl"
        assert any(fragment in ln for ln in compiled_code), f"{fragment!r} is not compiled"
    with pytest.raises(ValueError, match="not in shaders/lighting.glsl"):
        build_guide.guard_line("if (d < 0.0) discard;")


def test_the_readme_links_the_guide_and_the_playground():
    readme = (ROOT / "README.md").read_text()
    assert "docs/guide.md" in readme and "docs/playground.html" in readme
