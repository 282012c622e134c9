"""Textures (SPEC section 9) on both renderers: the reference's sampling against the
measured filter, parity on a grazing textured plane, a textured duck and a glTF scene
of posed textured objects, per-term Gouraud, specialised programs, textures kept on the
GPU, bad input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import glshade
from glshade.demo import (
    grazing_plane_scene,
    icosphere,
    pattern_texture,
    spherical_uv,
    textured_duck,
    write_textured_glb,
)
from glshade.gl import program as prog
from glshade.reference import render_reference
from glshade.reference.texture import sample
from glshade.scene import RenderOptions
from glshade.testing import assert_parity

SHADINGS = ("flat", "gouraud", "phong")


# -- the texture type and the reference's sampling -----------------------------------


def test_texture_holds_float32_texels_with_row_0_at_the_top():
    image = np.zeros((2, 3, 3), np.uint8)
    image[0, 0] = (255, 0, 0)  # the top-left texel
    image[1, 2] = (0, 51, 0)
    t = glshade.Texture(image)
    assert t.image.dtype == np.float32 and not t.image.flags.writeable
    assert t.size == (2, 3) and t.wrap == ("repeat", "repeat")
    np.testing.assert_array_equal(t.image[1, 2], np.float32([0, 51, 0]) / np.float32(255))
    # (u, v) = (0, 0) is the bottom-left corner: the top-left texel's centre is at
    # (0.5/W, 1 - 0.5/H)
    np.testing.assert_allclose(sample(t, np.array([[0.5 / 3, 0.75]])), [[1, 0, 0]], atol=1e-7)
    np.testing.assert_allclose(sample(t, np.array([[2.5 / 3, 0.25]])), [[0, 0.2, 0]], atol=1e-7)
    srgb = glshade.Texture(np.full((1, 1, 3), 128, np.uint8), srgb=True)
    np.testing.assert_allclose(srgb.image[0, 0], 0.2158605, atol=1e-6)


def test_sampling_is_bilinear_between_texel_centres_and_wraps():
    texels = np.arange(4, dtype=np.float64)[None, :, None] * np.ones((1, 1, 3))  # 0 1 2 3
    t = glshade.Texture(texels.astype(np.float32))
    c = glshade.Texture(texels.astype(np.float32), wrap="clamp")
    u = np.array([0.125, 0.25, 0.375, 0.0, -0.125, 1.0, 2.25])
    uv = np.stack([u, np.full_like(u, 0.5)], 1)
    np.testing.assert_allclose(sample(t, uv)[:, 0], [0, 0.5, 1, 1.5, 3, 1.5, 0.5])
    np.testing.assert_allclose(sample(c, uv)[:, 0], [0, 0.5, 1, 0, 0, 3, 3])
    # 8-bit filtering rounds the weight to 1/256 texel (measured); glshade's does not
    np.testing.assert_allclose(sample(t, uv[:1] + [1 / 4 / 1000, 0], bits=8)[:, 0], 0)


@pytest.mark.parametrize("where", ["gl", "reference"])
def test_each_axis_wraps_by_its_own_mode(renderer, where):
    """wrap = (u's mode, v's mode), on both renderers: a quad facing the camera with uv
    from (0, 0) to (2, 2), ka textured by a 4 x 4 texture whose red grows with u and
    green with v, ambient light only. Past u = 1 + 1/8 (the last texel centre) u clamps:
    red is the last column's, 1, exactly; past v = 1 v repeats: green sweeps its range
    again. The pixels' (u, v) come from the quad's projected corners (the plane faces
    the camera, so uv is affine in the pixel coordinates)."""
    ramp = np.linspace(0.0, 1.0, 4)
    image = np.zeros((4, 4, 3), np.float32)
    image[..., 0] = ramp[None, :]  # red: u, left to right
    image[..., 1] = ramp[::-1, None]  # green: v, bottom (row 3) to top (row 0)
    texture = glshade.Texture(image, wrap=("clamp", "repeat"))
    v = np.array([[-1.0, 0, -1], [1.0, 0, -1], [1.0, 0, 1], [-1.0, 0, 1]])
    uv = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    mesh = glshade.Mesh(v, [[0, 1, 2], [0, 2, 3]], glshade.Material(ka=texture, kd=0, ks=0), uv=uv)
    camera = glshade.Camera.look_at([0, -3, 0], [0, 0, 0], [0, 0, 1], 1.0, 1.0, 1.0, 60, 60)
    scene = glshade.Scene(mesh, camera, [glshade.PointLight([0, -3, 0])], Ia=1.0)
    render = renderer.render if where == "gl" else render_reference
    image_out = render(scene, terms="ambient", shading="phong")
    (c0, r1), (c1, r0) = glshade.camera.project(
        glshade.camera.world_to_camera(v[[0, 2]], camera), camera
    )
    cols, rows = np.meshgrid(np.arange(60) + 0.5, np.arange(60) + 0.5)
    u_px = 2.0 * (cols - c0) / (c1 - c0)
    v_px = 2.0 * (r1 - rows) / (r1 - r0)
    inside = image_out.mask & (u_px > 0.05) & (u_px < 1.95) & (v_px > 0.05) & (v_px < 1.95)
    red, green = image_out.color[..., 0], image_out.color[..., 1]
    clamped = inside & (u_px > 1.2)
    assert clamped.sum() > 100
    np.testing.assert_allclose(red[clamped], 1.0, atol=1e-6)
    again = inside & (v_px > 1.2) & (v_px < 1.5)  # v 0.2 to 0.5 again: green 0.1 to 0.5
    assert again.sum() > 100
    np.testing.assert_allclose(green[again], (v_px[again] - 1.0) * 4 / 3 - 0.5 / 3, atol=2e-3)


def test_textured_coefficients_need_uv_and_uniform_factors():
    v, f = icosphere(0)
    t = glshade.Texture(pattern_texture(8), name="brick.png")
    with pytest.raises(ValueError, match=r"uv: .*kd_map.* no uv"):
        glshade.Mesh(v, f, glshade.Material(kd=t))
    mesh = glshade.Mesh(v, f)
    with pytest.raises(ValueError, match=r"uv of object 'duck'.*ks_map"):
        glshade.Object(mesh, material=glshade.Material(ks_map=t), name="duck")
    with pytest.raises(ValueError, match="per-vertex"):
        glshade.Material(ka=np.ones((len(v), 3)), kd=t)
    with pytest.raises(ValueError, match="kd_map: expected a glshade.Texture"):
        glshade.Material(kd_map=np.ones((4, 4, 3)))
    with pytest.raises(ValueError, match=r"uv: expected shape \(12, 2\)"):
        glshade.Mesh(v, f, uv=np.zeros((len(v), 3)))


@pytest.mark.parametrize(
    "image, match",
    [
        (np.zeros((4, 4), np.uint8), r"image \(brick.png\): expected an \(H, W, 3\)"),
        (np.zeros((4, 4, 4), np.uint8), r"image \(brick.png\): expected an \(H, W, 3\)"),
        (np.zeros((0, 4, 3), np.uint8), r"image \(brick.png\): expected an \(H, W, 3\)"),
        (np.zeros((4, 4, 3), np.int32), r"image \(brick.png\): expected uint8 or float"),
        (np.full((4, 4, 3), np.nan), r"image \(brick.png\): contains NaN"),
    ],
)
def test_a_texture_of_the_wrong_shape_or_dtype_is_refused(image, match):
    with pytest.raises(ValueError, match=match):
        glshade.Texture(image, name="brick.png")


def test_wrap_modes_are_checked():
    with pytest.raises(ValueError, match="wrap: expected one of repeat, clamp"):
        glshade.Texture(np.zeros((2, 2, 3)), wrap="mirror")
    assert glshade.Texture(np.zeros((2, 2, 3)), wrap=("clamp", "repeat")).wrap == (
        "clamp",
        "repeat",
    )


# -- parity -------------------------------------------------------------------------


@pytest.mark.parametrize("preset", ["standard", "seed-approx"])
@pytest.mark.parametrize("shading", SHADINGS)
def test_parity_on_a_grazing_plane_with_repeat_wrapping(renderer, shading, preset):
    """8 repeats of a noisy 64 x 64 texture seen at a grazing angle: far texels shrink
    below a pixel, so a filter off by a fraction of a texel shows."""
    scene = grazing_plane_scene()
    c = assert_parity(scene, shading=shading, preset=preset, renderer=renderer)
    assert c.covered > 10_000 and c.max_abs <= 1e-4


def test_the_plane_check_sees_a_filter_off_by_a_quarter_texel(renderer, monkeypatch):
    from glshade.reference import texture

    scene = grazing_plane_scene()
    real = texture.texel_weights
    monkeypatch.setattr(
        texture, "texel_weights", lambda coord, size, bits=None: real(coord + 0.25 / size, size)
    )
    with pytest.raises(AssertionError, match="colour differs"):
        assert_parity(scene, shading="phong", renderer=renderer)


@pytest.mark.parametrize("shading", SHADINGS)
def test_parity_on_a_textured_duck(renderer, duck, shading):
    scene = textured_duck(duck)
    c = assert_parity(scene, shading=shading, renderer=renderer)
    assert c.covered > 190_000


def test_the_seam_split_keeps_the_duck_and_its_shading(renderer, duck):
    scene = textured_duck(duck)
    mesh = scene.items[0].mesh
    original = duck.items[0].mesh
    assert len(mesh.faces) == len(original.faces) and len(mesh.vertices) > len(original.vertices)
    before = np.ptp(spherical_uv(original.vertices)[original.faces][:, :, 0], axis=1)
    after = np.ptp(mesh.uv[mesh.faces][:, :, 0], axis=1)
    assert before.max() > 0.9 and after.max() <= 0.5  # none runs back across the texture
    plain = duck.replace(mesh=glshade.Mesh(original.vertices, original.faces))
    a = renderer.render(scene, shading="phong", terms="diffuse")
    b = renderer.render(plain, shading="phong", terms="diffuse")
    np.testing.assert_array_equal(a.mask, b.mask)


@pytest.mark.parametrize("shading", SHADINGS)
def test_parity_on_a_gltf_scene_of_posed_textured_objects(renderer, tmp_path, shading):
    poses = write_textured_glb(tmp_path / "balls.glb")
    scene = glshade.load_scene(tmp_path / "balls.glb", size=(150, 200))
    assert len(scene.items) == 3
    for obj, pose in zip(sorted(scene.items, key=lambda o: o.name or ""), poses, strict=True):
        np.testing.assert_allclose(obj.pose, pose, atol=1e-6)
        assert obj.material.textured and obj.mesh.uv is not None
    c = assert_parity(scene, shading=shading, renderer=renderer)
    assert c.covered > 2_000


@pytest.mark.parametrize("shading", SHADINGS)
def test_parity_with_textures_under_every_light_type(renderer, shading):
    """A sun and a spot light beside the point light (SPEC section 13): Gouraud's per-term sums
    take the casters' diffuse and specular apart too."""
    scene = grazing_plane_scene()
    lights = [
        *scene.lights,
        glshade.DirectionalLight(direction=[0.3, 0.6, -1.0], intensity=(0.5, 0.4, 0.3)),
        glshade.SpotLight([0.0, -6.0, 2.0], direction=[0, 1, -0.4], inner=15, outer=30),
    ]
    lit = scene.replace(lights=lights)
    for terms in ("all", "diffuse", "specular"):
        assert_parity(lit, shading=shading, terms=terms, renderer=renderer)


# -- Gouraud's per-term sums (SPEC section 9) ---------------------------------------------------


def test_gouraud_with_a_white_texture_is_untextured_gouraud(renderer):
    v, f = icosphere(2)
    white = glshade.Texture(np.ones((4, 4, 3)))
    factors = dict(ka=(0.2, 0.1, 0.3), kd=(0.5, 0.6, 0.4), ks=(0.7, 0.7, 0.7), ncoeff=10.0)
    plain = glshade.Mesh(v, f, glshade.Material(**factors))
    textured = glshade.Mesh(v, f, glshade.Material(**factors, kd_map=white), uv=spherical_uv(v))
    camera = glshade.Camera.look_at([0, -4, 1], [0, 0, 0], [0, 0, 1], 2.0, 1.0, 1.0, 64, 64)
    light = [glshade.PointLight([2, -3, 2])]
    a, b = (
        renderer.render(glshade.Scene(m, camera, light), shading="gouraud")
        for m in (plain, textured)
    )
    np.testing.assert_array_equal(a.mask, b.mask)
    np.testing.assert_allclose(a.color, b.color, atol=2e-6)


def test_gouraud_multiplies_each_terms_sum_by_the_texture_per_pixel(renderer):
    """One triangle, the texture dark on its left and bright on its right: Gouraud with
    the texture is the per-pixel product of the interpolated diffuse sum and the texel,
    not the interpolation of per-vertex products (which would sample at the corners)."""
    v = np.array([[-1.0, 0, -1], [1.0, 0, -1], [0.0, 0, 1]])
    f = np.array([[0, 1, 2]])
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0]])
    image = np.zeros((1, 2, 3), np.float32)
    image[0, 1] = 1.0
    t = glshade.Texture(image, wrap="clamp")
    mesh = glshade.Mesh(v, f, glshade.Material(ka=0.0, kd=t, ks=0.0), uv=uv)
    camera = glshade.Camera.look_at([0, -3, 0], [0, 0, 0], [0, 0, 1], 1.0, 1.0, 1.0, 48, 48)
    scene = glshade.Scene(mesh, camera, [glshade.PointLight([0, -3, 0])], Ia=0.0)
    gl = renderer.render(scene, shading="gouraud")
    cpu = render_reference(scene, shading="gouraud")
    row = gl.color[30, :, 0][gl.mask[30]]
    assert row[0] < 0.1 and row[-1] > 0.8 and np.all(np.diff(row) >= -1e-6)
    np.testing.assert_allclose(gl.color[gl.mask], cpu.color[gl.mask], atol=1e-5)


# -- specialised programs --------------------------------------------------------------


def test_an_untextured_program_compiles_no_texture_code(renderer):
    v, f = icosphere(1)
    camera = glshade.Camera.look_at([0, -4, 1], [0, 0, 0], [0, 0, 1], 2.0, 1.0, 1.0, 12, 12)
    plain = glshade.Scene(glshade.Mesh(v, f), camera, [glshade.PointLight([1, -3, 2])])
    texture = glshade.Texture(pattern_texture(8))
    textured = plain.replace(
        mesh=glshade.Mesh(v, f, glshade.Material(kd=texture), uv=spherical_uv(v))
    )
    for shading in SHADINGS:
        options = RenderOptions(shading=shading)
        defines = prog.program_defines(options, 1, False)
        assert not any(k.startswith(("TEXTURE", "UV_")) for k in defines)
        assert prog.program_defines(options, 1, False, textures=()) == defines
        members = set(renderer.program_for(plain, options))
        assert not {"u_map0", "in_uv"} & members
        assert {"u_map0", "in_uv"} <= set(renderer.program_for(textured, options))
        vert, frag = prog.shader_sources(options, 1, False)
        for token in ("TEXTURE", "v_uv", "sampler", "sample_maps"):  # pruned from the text
            assert token not in vert + frag
        vert, frag = prog.shader_sources(options, 1, False, textures=["kd"])
        assert "sample_maps(" in frag and "in vec2 in_uv;" in vert


def test_textures_shared_by_coefficients_are_sampled_once():
    t, u = glshade.Texture(np.zeros((2, 2, 3))), glshade.Texture(np.ones((2, 2, 3)))
    material = glshade.Material(ka_map=t, kd_map=u, ks_map=t)
    distinct, slots = material.maps
    assert distinct == [t, u] and slots == {"ka": 0, "kd": 1, "ks": 0}
    d = prog.program_defines(RenderOptions(), 1, False, textures=slots)
    assert (d["TEXTURED"], d["TEXTURE_KA"], d["TEXTURE_KD"], d["TEXTURE_KS"]) == (2, 1, 2, 1)
    _, frag = prog.shader_sources(RenderOptions(), 1, False, textures=slots)
    assert "uniform sampler2D u_map1;" in frag
    with pytest.raises(ValueError, match="textures: unknown"):
        prog.program_defines(RenderOptions(), 1, False, textures=["kx"])


TEXTURE_SETS = [{"kd": 0}, {"ka": 0, "kd": 0, "ks": 0}, {"ka": 0, "kd": 1, "ks": 2}, {"ks": 0}]


@pytest.mark.parametrize("shading", SHADINGS)
def test_every_textured_variant_compiles_and_renders(renderer, shading):
    """Each set of textured coefficients under every other option: finite, covering the
    sphere, 'all' the sum of its terms, and equal to the reference."""
    v, f = icosphere(1)
    uv = spherical_uv(v) * 2.0
    maps = [glshade.Texture(pattern_texture(16, seed=k)) for k in range(3)]
    camera = glshade.Camera.look_at([0, -4, 1], [0, 0, 0], [0, 0, 1], 2.0, 1.0, 1.0, 16, 16)
    checked = 0
    for slots, n_lights, (interp, vis), point in itertools.product(
        TEXTURE_SETS, [0, 2], [("perspective", "depth"), ("screen", "painter")],
        ["surface", "centroid"],
    ):  # fmt: skip
        material = glshade.Material(
            ka=(0.3, 0.2, 0.1), kd=(0.6, 0.7, 0.5), ks=(0.5, 0.5, 0.5), ncoeff=8.0,
            **{f"{k}_map": maps[i] for k, i in slots.items()},
        )  # fmt: skip
        lights = [glshade.PointLight([2 * np.cos(k), -3, 1 + k]) for k in range(n_lights)]
        scene = glshade.Scene(glshade.Mesh(v, f, material, uv=uv), camera, lights, Ia=0.5)
        base = dict(shading=shading, interpolation=interp, lighting_point=point, visibility=vis)
        out = {t: renderer.render(scene, terms=t, **base) for t in ("all", *glshade.scene.TERMS)}
        mask = out["all"].mask
        assert mask.sum() > 40
        assert all(np.all(np.isfinite(image.color)) for image in out.values())
        parts = sum(out[t].color for t in glshade.scene.TERMS)
        np.testing.assert_allclose(out["all"].color[mask], parts[mask], atol=2e-6)
        cpu = render_reference(scene, terms="all", **base)
        np.testing.assert_array_equal(cpu.mask, mask)
        np.testing.assert_allclose(out["all"].color[mask], cpu.color[mask], atol=1e-4)
        checked += 1
    assert checked == len(TEXTURE_SETS) * 2 * 2 * 2


# -- textures on the GPU ---------------------------------------------------------------


def test_textures_are_uploaded_once_and_released_with_their_texture(renderer):
    scene = grazing_plane_scene(32, 40)
    renderer.render(scene)
    held = renderer.live_objects()["textures"]
    moved = scene.replace(camera=glshade.Camera.look_at(
        (0.5, -9.0, 0.8), (0, 0, 0), (0, 0, 1), 1.0, 0.75, 1.0, 32, 40))  # fmt: skip
    renderer.render(moved)
    assert renderer.live_objects()["textures"] == held
    fresh = grazing_plane_scene(32, 40)  # a new Texture object
    del scene, moved
    renderer.render(fresh)
    assert renderer.live_objects()["textures"] == held  # the old one was freed


def test_the_cli_prints_textured_variants(capsys):
    from glshade import cli

    assert cli.main(["shader", "--textured", "kd", "--shading", "gouraud"]) == 0
    out = capsys.readouterr().out
    assert "#define TEXTURED 1" in out and "uniform sampler2D u_map0;" in out
    assert cli.main(["shader", "--shading", "gouraud"]) == 0
    assert "#define TEXTURED" not in capsys.readouterr().out
    assert cli.main(["shader", "--textured", "kx"]) == 2
