"""Shader assembly, and every shader variant compiled and rendered (pyrender's untested
#ifdef branches rotted: here each one runs)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import glshade
from glshade import glsl
from glshade.demo import icosphere
from glshade.gl import program as prog
from glshade.scene import RenderOptions


def test_defines_follow_version_and_includes_resolve():
    src = prog.assemble("phong.frag", {"NUM_LIGHTS": 2, "TERM_AMBIENT": True})
    lines = src.split("\n")
    assert lines[0] == "#version 330 core"
    assert lines[1:3] == ["#define NUM_LIGHTS 2", "#define TERM_AMBIENT 1"]
    assert "#include" not in src
    assert src.count("vec3 ambient_light(") == 1
    assert "// begin lighting.glsl" in src and "// begin output.glsl" in src


def test_an_include_is_pulled_in_once_and_a_missing_one_is_an_error(tmp_path, monkeypatch):
    (tmp_path / "lighting.glsl").write_text("float body_of_lighting;\n")
    (tmp_path / "a.glsl").write_text('#include "lighting.glsl"\nfloat a;\n')
    (tmp_path / "main.vert").write_text(
        '#version 330 core\n#include "a.glsl"\n#include "lighting.glsl"\nvoid main() {}\n'
    )
    (tmp_path / "bad.vert").write_text('#version 330 core\n#include "nope.glsl"\n')
    monkeypatch.setattr(glsl, "shader_dir", lambda: tmp_path)
    glsl._read_file.cache_clear()
    try:
        src = prog.assemble("main.vert")
        assert src.count("body_of_lighting") == 1 and "already included" in src
        with pytest.raises(FileNotFoundError, match="nope.glsl"):
            prog.assemble("bad.vert")
    finally:
        glsl._read_file.cache_clear()


def test_program_models_only_what_the_scene_needs():
    d = prog.program_defines(RenderOptions(terms="all", attenuation="inverse_square"), 0, False)
    assert d["TERM_DIFFUSE"] is False and d["TERM_SPECULAR"] is False  # no light
    assert d["ATTENUATION"] is False
    d = prog.program_defines(RenderOptions(terms="diffuse", reflection="blinn"), 2, True)
    assert d["REFLECTION_BLINN"] is False and d["NUM_LIGHTS"] == 2
    vert, frag = prog.shader_sources(RenderOptions(shading="gouraud"), 1, False)
    assert "#define INTERPOLATION smooth" in vert and "phong_light(" in vert


def _sphere_scene(n_lights: int, per_vertex: bool) -> glshade.Scene:
    v, f = icosphere(1)
    if per_vertex:
        c = 0.5 + 0.5 * v
        material = glshade.Material(ka=0.3 * c, kd=0.6 * c, ks=c, ncoeff=6.0)
    else:
        material = glshade.Material((0.2, 0.1, 0.3), (0.5, 0.6, 0.4), (0.7, 0.7, 0.7), 6.0)
    camera = glshade.Camera.look_at([0, -4, 1], [0, 0, 0], [0, 0, 1], 2.0, 1.0, 1.0, 12, 12)
    lights = [
        glshade.PointLight([2 * np.cos(k), -3, 2 * np.sin(k) + 1], [0.6, 0.7, 0.8])
        for k in range(n_lights)
    ]
    return glshade.Scene(
        mesh=glshade.Mesh(v, f, material), camera=camera, lights=lights, Ia=(0.5, 0.5, 0.5)
    )


VARIANTS = list(
    itertools.product(
        ["flat", "gouraud", "phong"],
        [False, True],
        ["none", "inverse_square"],
        [0, 1, 3],
        ["perspective", "screen"],
        ["surface", "centroid"],
        ["phong", "blinn"],
        ["depth", "painter"],
    )
)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_every_variant_compiles_and_renders(renderer, shading):
    """All terms, each term alone and no term, for every other option: the output is
    finite, covers the sphere, and 'all' is the sum of its parts."""
    scenes = {}
    checked = 0
    programs = set()
    for sh, pv, att, nl, interp, lp, refl, vis in VARIANTS:
        if sh != shading:
            continue
        scene = scenes.setdefault((nl, pv), _sphere_scene(nl, pv))
        base = dict(
            shading=sh,
            attenuation=att,
            interpolation=interp,
            lighting_point=lp,
            reflection=refl,
            visibility=vis,
        )
        for t in ("all", "ambient", "diffuse", "specular", "none"):
            programs.add(id(renderer.program_for(scene, RenderOptions(terms=t, **base))))
        out = {
            t: renderer.render(scene, terms=t, **base)
            for t in ("all", "ambient", "diffuse", "specular", "none")
        }
        mask = out["all"].mask
        assert mask.sum() > 40
        for image in out.values():
            assert np.all(np.isfinite(image.color))
            np.testing.assert_array_equal(image.mask, mask)
        parts = out["ambient"].color + out["diffuse"].color + out["specular"].color
        np.testing.assert_allclose(out["all"].color[mask], parts[mask], atol=2e-6)
        assert np.all(out["none"].color[mask] == 0.0)
        if nl == 0:
            assert np.all(out["diffuse"].color[mask] == 0.0)
        checked += 1
    assert checked == len(VARIANTS) // 3
    assert len(programs) >= {"flat": 50, "gouraud": 200, "phong": 200}[shading]
