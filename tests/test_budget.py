"""The error budget (RenderOptions.max_error): Gouraud where its estimated error against
Phong is within the budget, Phong elsewhere, in one depth buffer, on both renderers."""

from __future__ import annotations

import numpy as np
import pytest

import glshade
from glshade.prepare import gouraud_error, prepare_frame
from glshade.reference import ambiguous_pixels, render_reference
from glshade.scene import make_options

from .test_objects import posed_scene

# the split itself, in every frame (the cost model's choice: tests/test_budget_choice.py)
pytestmark = pytest.mark.usefixtures("split_always")

BUDGET = 1 / 255


def check_parity(gl, cpu, ambiguous, tol=1e-4):
    assert not ((gl.mask != cpu.mask) & ~ambiguous).any()
    both = gl.mask & cpu.mask & ~ambiguous
    assert np.abs(gl.color - cpu.color).max(axis=2)[both].max() <= tol


@pytest.mark.parametrize("preset", ["standard", "seed-approx"])
def test_hybrid_parity_on_the_duck(renderer, duck, preset):
    gl = renderer.render(duck, max_error=BUDGET, preset=preset)
    split = gl.info["split"]
    assert 0 < split["triangles_phong"] < len(duck.mesh.faces)
    cpu = render_reference(duck, max_error=BUDGET, preset=preset, split=split["phong_faces"])
    check_parity(gl, cpu, ambiguous_pixels(duck, preset=preset))
    # the reference's own float64 estimate splits the same faces
    own = render_reference(duck, max_error=BUDGET, preset=preset)
    assert np.array_equal(own.info["split"]["phong_faces"][0], split["phong_faces"][0])


@pytest.mark.parametrize("preset", ["standard", "seed-approx"])
def test_hybrid_parity_on_posed_objects(renderer, preset):
    scene = posed_scene(4)
    options = dict(max_error=BUDGET, preset=preset, outputs=("object_id", "normals"))
    gl = renderer.render(scene, **options)
    phong = gl.info["split"]["phong_faces"]
    assert len(phong) == 4 and any(len(p) for p in phong)
    cpu = render_reference(scene, split=phong, **options)
    ambiguous = ambiguous_pixels(scene, preset=preset)
    check_parity(gl, cpu, ambiguous)
    assert not ((gl.object_id != cpu.object_id) & ~ambiguous).any()
    both = gl.mask & cpu.mask & ~ambiguous
    assert np.abs(gl.normals - cpu.normals)[both].max() <= 1e-4


def test_the_gpu_estimate_is_the_numpy_estimate(renderer):
    # every face the two estimates split differently lies within float32 noise of the
    # budget: the GLSL estimator and prepare.gouraud_error compute the same thing
    scene = posed_scene(4)
    opts = make_options(None, max_error=BUDGET)
    frame = prepare_frame(scene, opts)
    gl = renderer.render(scene, opts)
    for item, phong in zip(frame.items, gl.info["split"]["phong_faces"], strict=True):
        error = gouraud_error(frame, item, opts)
        mine = np.zeros(len(error), dtype=bool)
        mine[phong] = True
        differ = mine != (error > BUDGET)
        assert np.all(np.abs(error[differ] - BUDGET) < 1e-5)
        assert error.max() > 10 * BUDGET  # the scene has highlights to find


def test_meshes_beyond_the_tables_are_estimated_in_numpy(renderer, duck, monkeypatch):
    # a mesh whose faces fill more table rows than a texture holds is estimated by
    # prepare.gouraud_error: the same split, up to float32 noise at the budget
    gpu = renderer.render(duck, max_error=BUDGET).info["split"]
    monkeypatch.setattr(renderer, "max_table_rows", 0)

    def no_gpu(*args):
        raise AssertionError("estimated on the GPU")

    monkeypatch.setattr(glshade.gl.renderer._MeshBuffers, "estimate", no_gpu)
    numpy = renderer.render(duck, max_error=BUDGET).info["split"]
    opts = make_options(None, max_error=BUDGET)
    frame = prepare_frame(duck, opts)
    error = gouraud_error(frame, frame.items[0], opts)
    assert np.array_equal(numpy["phong_faces"][0], np.flatnonzero(error > BUDGET))
    differ = np.setxor1d(gpu["phong_faces"][0], numpy["phong_faces"][0])
    assert np.all(np.abs(error[differ] - BUDGET) < 1e-5)


def test_the_budget_spans_gouraud_to_phong(renderer, duck):
    gouraud = renderer.render(duck, shading="gouraud")
    phong = renderer.render(duck)
    lax = renderer.render(duck, max_error=10.0)
    assert lax.info["split"]["triangles_phong"] == 0
    assert np.array_equal(lax.color, gouraud.color)  # all within budget: Gouraud, exactly
    strict = renderer.render(duck, max_error=0.0)
    # faces whose estimate is exactly 0 (no light reaches them) stay Gouraud, where the
    # two shadings agree up to float32 rounding
    assert np.abs(strict.color - phong.color).max() < 1e-4


def test_the_budget_holds_on_the_duck(renderer, duck):
    phong = renderer.render(duck)
    hybrid = renderer.render(duck, max_error=BUDGET)
    off = np.abs(hybrid.color - phong.color).max(axis=2)
    assert np.array_equal(hybrid.mask, phong.mask)
    assert (off > BUDGET).sum() <= 0.001 * phong.mask.sum()
    assert hybrid.info["split"]["estimated_max_error"] <= BUDGET
    assert np.array_equal(renderer.render_uint8(duck, max_error=BUDGET), hybrid.to_uint8())


@pytest.mark.parametrize("where", ["gpu", "reference"])
def test_a_face_exactly_at_the_budget_stays_gouraud(renderer, duck, where):
    """SPEC section 7: Phong where the estimate is above max_error. The largest estimate
    among Gouraud faces is one face's own; as the budget, exactly, it keeps that face
    Gouraud (the split unchanged), one float32 step below it makes it Phong."""
    render = renderer.render if where == "gpu" else render_reference
    first = render(duck, max_error=BUDGET).info["split"]
    worst = first["estimated_max_error"]
    assert 0 < worst <= BUDGET
    at = render(duck, max_error=worst).info["split"]
    assert at["estimated_max_error"] == worst
    np.testing.assert_array_equal(at["phong_faces"][0], first["phong_faces"][0])
    below = float(np.nextafter(np.float32(worst), np.float32(0)))
    under = render(duck, max_error=below).info["split"]
    assert under["triangles_phong"] > first["triangles_phong"]
    assert under["estimated_max_error"] < worst


def test_bad_budgets_are_named():
    with pytest.raises(ValueError, match="max_error: .* needs shading='phong'"):
        glshade.RenderOptions(shading="gouraud", max_error=0.01)
    with pytest.raises(ValueError, match="max_error: must be >= 0"):
        glshade.RenderOptions(max_error=-1)
    with pytest.raises(ValueError, match="max_error: expected a number"):
        glshade.RenderOptions(max_error=True)
    with pytest.raises(ValueError, match="max_error: "):
        glshade.RenderOptions(max_error=float("nan"))


def test_a_mesh_shared_by_scaled_and_rigid_objects(renderer):
    # a scaled pose compiles other estimate programs (NORMALS_RESCALED) than a rigid one
    # on the same mesh: each pair keeps its own tables, made once, not every frame
    from glshade.compose import make_scene
    from glshade.demo import icosphere

    mesh = glshade.Mesh(*icosphere(2))

    def at(x, scale=1.0):
        pose = np.diag([scale, scale, scale, 1.0])
        pose[0, 3] = x
        return pose

    objects = [
        glshade.Object(mesh, at(-2.5)),
        glshade.Object(mesh, at(0.0, 1.3), allow_scale=True),
        glshade.Object(mesh, at(2.5)),
    ]
    scene = make_scene(objects, size=(64, 128))
    first = renderer.render(scene, max_error=BUDGET)
    held = renderer.live_objects()["mesh objects"]
    for _ in range(2):
        again = renderer.render(scene, max_error=BUDGET)
    assert renderer.live_objects()["mesh objects"] == held  # nothing made anew
    assert np.array_equal(again.color, first.color)
    split = first.info["split"]["phong_faces"]
    assert any(len(p) for p in split)
    cpu = render_reference(scene, max_error=BUDGET, split=split)
    check_parity(first, cpu, ambiguous_pixels(scene))


@pytest.mark.parametrize("terms", ["diffuse", "ambient+diffuse", "specular"])
def test_a_sun_alone_needs_no_positions(renderer, terms):
    # diffuse light from a sun does not depend on the position: the compiled estimate
    # reads no position table, and nothing is left behind when a frame is made
    from glshade.compose import make_scene
    from glshade.demo import icosphere

    base = make_scene(glshade.Mesh(*icosphere(2)), size=(64, 64))
    scene = base.replace(lights=[glshade.DirectionalLight((0.3, 0.4, -1.0), (0.9, 0.8, 0.7))])
    image = renderer.render(scene, max_error=BUDGET, terms=terms)
    held = renderer.live_objects()["mesh objects"]
    assert renderer.render(scene, max_error=BUDGET, terms=terms).info["split"] is not None
    assert renderer.live_objects()["mesh objects"] == held
    cpu = render_reference(scene, max_error=BUDGET, terms=terms)
    assert np.array_equal(
        cpu.info["split"]["phong_faces"][0], image.info["split"]["phong_faces"][0]
    )
    check_parity(image, cpu, ambiguous_pixels(scene))


NO_DIFFUSE = """vec3 diffuse_light(vec3 P, vec3 N, vec3 kd,
                   vec3 S[NUM_LIGHTS], vec3 I0[NUM_LIGHTS]) {
    return vec3(0.0);
}
"""


def no_diffuse_model() -> glshade.ShadingModel:
    return glshade.ShadingModel.from_source(
        NO_DIFFUSE, "no_diffuse.glsl", numpy={"diffuse_light": lambda P, *a, **k: 0.0 * P}
    )


@pytest.mark.parametrize("where", ["reference", "gpu", "gpu beyond the tables"])
def test_the_split_follows_the_users_model(renderer, where, monkeypatch):
    # a model with no diffuse term varies less across a triangle than Phong's lighting:
    # the split must be made by its lighting, not glshade's (on the demo at 0.004, the
    # model's lighting needs 13 Phong faces; glshade's own needs 158, which it was given)
    scene, model, budget = glshade.demo_scene(), no_diffuse_model(), 0.004
    if where == "reference":
        split = render_reference(scene, max_error=budget, model=model).info["split"]
        own = render_reference(scene, max_error=budget).info["split"]
    else:
        if where == "gpu beyond the tables":
            monkeypatch.setattr(renderer, "max_table_rows", 0)  # the NumPy estimate
        split = renderer.render(scene, max_error=budget, model=model).info["split"]
        own = renderer.render(scene, max_error=budget).info["split"]
    frame = prepare_frame(scene, make_options(None, max_error=budget))
    error = gouraud_error(frame, frame.items[0], make_options(None), lighting=model.numpy_lighting)
    expected = np.flatnonzero(error > budget)
    got = split["phong_faces"][0]
    assert len(expected) == 13 and own["triangles_phong"] == 158
    # the model's own estimate picks the faces, up to float32 noise at the budget on the GPU
    differ = np.setxor1d(got, expected)
    assert np.all(np.abs(error[differ] - budget) < 1e-5), error[differ]
    if where == "reference":
        assert np.array_equal(got, expected)
