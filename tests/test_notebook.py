"""Notebook helpers (show, probe, Image._repr_png_) and docs/notebook.ipynb, executed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import glshade

NOTEBOOK = Path(__file__).resolve().parent.parent / "docs" / "notebook.ipynb"


def test_image_and_figure_show_themselves_as_png(renderer):
    scene = glshade.demo_scene(32, 40)
    a, b = renderer.render(scene, shading="gouraud"), renderer.render(scene)
    assert a._repr_png_().startswith(b"\x89PNG")
    figure = glshade.show(a, b, diff=True, cell=64)
    assert figure._repr_png_().startswith(b"\x89PNG")
    assert figure.pixels.shape[1] == 3 * 64  # two images and their difference
    assert figure.pixels[30:, 128:].max() > 0  # the difference panel is not blank
    with pytest.raises(ValueError, match="images"):
        glshade.show()
    with pytest.raises(ValueError, match="labels"):
        glshade.show(a, labels=["x", "y"])


@pytest.mark.parametrize("shading", ["phong", "gouraud"])
def test_probe_takes_the_equation_apart_at_a_pixel(shading):
    scene = glshade.demo_scene(48, 48)
    p = glshade.probe(scene, 24, 22, shading=shading, quiet=True)
    assert p.covered and p.N is not None and p.L is not None and p.R is not None
    assert abs(np.linalg.norm(p.N) - 1.0) < 1e-9
    assert np.allclose(p.n_dot_l, p.L @ p.N) and np.allclose(
        p.R, 2 * p.n_dot_l[:, None] * p.N - p.L
    )
    total = sum(p.terms.values())
    phong = glshade.render_reference(scene, shading="phong").color[24, 22]
    assert np.abs(total - phong).max() < 1e-6  # the terms are what Phong shading adds up
    if shading == "gouraud":
        assert np.abs(p.color - phong).max() > 0  # Gouraud's pixel is interpolated
    assert "N.L" in str(p) and "specular" in str(p)


@pytest.mark.parametrize("terms", ["all", "diffuse+specular"])
def test_probe_terms_add_up_under_every_light_type(terms):
    # a sun and a spot light besides the point light: the terms asked for, from all
    # three, are the pixel's Phong colour
    base = glshade.demo_scene(48, 48)
    lights = [
        *base.lights,
        glshade.DirectionalLight((0.3, 0.4, -1.0), (0.5, 0.4, 0.3)),
        glshade.SpotLight(base.camera.position, -base.camera.position, 5.0, 25.0, 0.8),
    ]
    scene = base.replace(lights=lights)
    p = glshade.probe(scene, 24, 22, terms=terms, quiet=True)
    assert sorted(p.terms) == sorted(glshade.RenderOptions(terms=terms).terms)
    phong = glshade.render_reference(scene, terms=terms).color[24, 22]
    assert np.abs(sum(p.terms.values()) - phong).max() < 1e-6
    point_only = glshade.probe(base, 24, 22, terms=terms, quiet=True)
    assert np.abs(p.terms["diffuse"] - point_only.terms["diffuse"]).max() > 0.01


def test_probe_of_the_background_and_of_bad_pixels(capsys):
    scene = glshade.demo_scene(16, 16)
    p = glshade.probe(scene, 0, 0)
    assert not p.covered and capsys.readouterr().out == ""  # printing is opt-in
    assert "background" in repr(p)  # a notebook shows the table
    glshade.probe(scene, 0, 0, echo=True)
    assert "background" in capsys.readouterr().out
    glshade.probe(scene, 0, 0, quiet=False)  # the old switch still works
    assert "background" in capsys.readouterr().out
    with pytest.raises(ValueError, match="row"):
        glshade.probe(scene, 16, 0)
    with pytest.raises(ValueError, match="col"):
        glshade.probe(scene, 0, -1)


def test_the_notebook_runs():
    import nbformat  # a test extra: no skip when it is missing
    from nbclient import NotebookClient

    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3").execute()
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
    assert any("image/png" in o.get("data", {}) for o in outputs)
    text = "".join(o.get("text", "") + o.get("data", {}).get("text/plain", "") for o in outputs)
    assert "P (lighting point)" in text  # the probe's table, shown as the cell's result
    assert "ambient_light': True" in text


def test_probe_reports_the_point_in_world_space():
    # an object far from the origin: P is where the depth says the pixel's point is
    base = glshade.demo_scene(40, 40)
    moved = np.eye(4)
    moved[:3, 3] = (30.0, -20.0, 10.0)
    cam = base.camera
    scene = base.replace(
        objects=[glshade.Object(base.mesh, moved)],
        camera=glshade.Camera.look_at(
            cam.position + moved[:3, 3], moved[:3, 3], (0, 0, 1), 1.0, 1.0, 1.0, 40, 40
        ),
        lights=[glshade.PointLight(np.asarray(base.lights[0].position) + moved[:3, 3])],
    )
    p = glshade.probe(scene, 20, 20, quiet=True)
    image = glshade.render_reference(scene)
    from glshade.camera import world_to_camera

    zc = world_to_camera(p.P[None], scene.camera)[0, 2]
    assert abs(zc - image.depth[20, 20]) < 1e-6  # on the ray of the pixel, at its depth
    assert np.linalg.norm(p.P - moved[:3, 3]) < 1.5  # on the unit sphere, moved


def test_probe_of_a_model_shows_its_own_glsl_beside_the_reference(renderer):
    """probe(model=) reads the student's values from their GLSL on the GPU: glshade's own
    lighting as a model agrees with the reference; a model without ka shows Ia there."""
    from glshade.glsl import read_shader
    from glshade.mistakes import MISTAKES
    from glshade.model import ShadingModel

    scene = glshade.demo_scene(48, 48)
    own = ShadingModel.from_source(read_shader("lighting.glsl"), "own.glsl")
    p = glshade.probe(scene, 24, 22, model=own, renderer=renderer)
    assert p.model == "own.glsl" and set(p.model_terms) == set(p.terms)
    assert np.abs(p.model_color - p.color).max() < 1e-4
    for name, value in p.model_terms.items():
        assert np.abs(value - p.terms[name]).max() < 1e-4, name
    without_ka = next(m for m in MISTAKES if m.name == "ambient_without_ka")
    # its GLSL only: the reference side keeps glshade's NumPy, so the two differ
    model = ShadingModel.from_source(without_ka.glsl(), "student.glsl")
    q = glshade.probe(scene, 24, 22, model=model)  # a renderer made for the call
    Ia = np.asarray(scene.Ia, dtype=np.float32)
    assert np.abs(q.model_terms["ambient"] - Ia).max() < 1e-6
    assert np.abs(q.terms["ambient"] - Ia).max() > 0.01  # the reference's is ka * Ia
    assert np.abs(q.model_color - q.color).max() > 0.01
    assert "yours (student.glsl" in str(q) and "reference" in str(q)
    assert glshade.probe(scene, 24, 22).model_color is None  # no model: the reference only


def test_a_check_result_shows_itself_in_a_notebook(renderer, tmp_path):
    from glshade.mistakes import MISTAKES
    from glshade.testing import check_shader

    mistake = next(m for m in MISTAKES if m.name == "ambient_without_ka")
    path = tmp_path / "student.glsl"
    path.write_text(mistake.glsl())
    result = check_shader(path, renderer=renderer)
    page = result._repr_html_()
    failed = [r for r in result.results if not r.passed]
    assert failed and page.count("<tr class=fail>") == len(failed)
    kept = sum(r.images is not None for r in failed)
    assert kept and page.count('src="data:image/png;base64,') == 3 * kept
    assert "Looks like: ambient_without_ka" in page and "FAIL" in page
    text = repr(result)
    assert text.startswith("<CheckResult ") and "ambient_without_ka" in text
    assert f"{len(failed)} of {len(result.results)} cases failed" in text
    assert len(text) < 200  # not the dataclass's dump of every case and image
