"""Light types of SPEC section 13: directional and spot lights in both renderers.

Analytic cases (the sun on a quad, a spot's cone on a plane) over [reference, gl];
parity with one light of each type; the point-light program's source pinned; every
light-type variant compiled; bad input.
"""

from __future__ import annotations

import hashlib
import itertools

import numpy as np
import pytest
from PIL import Image as PILImage

import glshade
from glshade import lighting
from glshade.cli import main
from glshade.demo import icosphere
from glshade.gl import program as prog
from glshade.prepare import gouraud_error, prepare_frame
from glshade.reference import ambiguous_pixels, render_reference
from glshade.scene import RenderOptions, make_options
from glshade.testing import assert_parity

KA, KD, KS = (0.1, 0.2, 0.3), np.array([0.5, 0.6, 0.7]), (0.4, 0.4, 0.4)
I0 = np.array([1.0, 0.8, 0.6])
CAM_HEIGHT, FX, SIZE = 3.0, 192.0, 128  # camera straight down: FX / CAM_HEIGHT px per unit


@pytest.fixture(params=["reference", "gl"])
def render(request):
    if request.param == "reference":
        return render_reference
    return request.getfixturevalue("renderer").render


def plane_scene(lights, half=2.0):
    """A quad z = 0 (normal +z) seen straight down from (0, 0, CAM_HEIGHT), +x right."""
    v = half * np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
    mesh = glshade.Mesh(v, [[0, 1, 2], [0, 2, 3]], glshade.Material(KA, KD, KS, 8.0))
    c = SIZE / 2
    camera = glshade.Camera.from_intrinsics(
        FX, FX, c, c, SIZE, SIZE, C=[0, 0, CAM_HEIGHT], K=[0, 0, 0], u=[0, 1, 0]
    )
    return glshade.Scene(mesh=mesh, camera=camera, lights=lights, Ia=(0.0, 0.0, 0.0))


def pixel_points():
    """(SIZE, SIZE, 3) the world point on z = 0 at each pixel centre."""
    c = np.arange(SIZE) + 0.5 - SIZE / 2
    x = CAM_HEIGHT * c[None, :] / FX
    y = -CAM_HEIGHT * c[:, None] / FX  # row 0 at the top: +y
    return np.stack(np.broadcast_arrays(x, y, np.zeros_like(x)), axis=-1)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("preset", ["standard", "seed-approx"])
def test_sun_straight_down_gives_kd_i0_everywhere(render, shading, preset):
    scene = plane_scene([glshade.DirectionalLight([0, 0, -5], I0)])
    image = render(scene, shading=shading, preset=preset, terms="diffuse")
    assert image.mask.sum() > 0.9 * SIZE * SIZE
    lit = image.color[image.mask]
    np.testing.assert_allclose(lit, np.broadcast_to(KD * I0, lit.shape), atol=1e-6)


def test_sun_follows_the_cosine_law_and_l_is_minus_d():
    N = np.array([[0.0, 0.0, 1.0]])
    for angle in (0.0, 45.0, 60.0, 90.0, 135.0):
        t = np.radians(angle)
        D = -np.array([np.sin(t), 0.0, np.cos(t)])  # travelling towards the surface
        got = lighting.phong_light(
            np.zeros((1, 3)), N, KA, KD, KS, Ia=0.0, C=[0, 0, 5], ncoeff=8.0,
            S=np.zeros((0, 3)), I0=np.zeros((0, 3)), terms={"diffuse"},
            directional_direction=D[None], directional_intensity=I0[None],
        )  # fmt: skip
        np.testing.assert_allclose(got[0], KD * I0 * max(np.cos(t), 0.0), atol=1e-12)


@pytest.mark.parametrize("inner, outer", [(15.0, 30.0), (30.0, 30.0), (0.0, 20.0)])
def test_spot_lit_disc_radius_is_h_tan_outer(render, inner, outer):
    h = 1.2
    spot = glshade.SpotLight([0.1, -0.2, h], [0, 0, -1], inner, outer, I0)
    image = render(plane_scene([spot]), shading="phong", terms="diffuse")
    lit = image.color.max(axis=2) > 0.0
    centre = (np.array([0.1, -0.2]) * [1, -1]) * FX / CAM_HEIGHT + SIZE / 2  # (col, row)
    rows, cols = np.mgrid[0:SIZE, 0:SIZE] + 0.5
    dist = np.hypot(cols - centre[0], rows - centre[1])  # pixel centres to the disc centre
    radius = h * np.tan(np.radians(outer)) * FX / CAM_HEIGHT  # in pixels
    assert radius > 20
    assert dist[lit].max() <= radius + 1.0  # nothing lit beyond the cone
    assert lit[dist < radius - 1.0].all()  # everything inside it lit
    assert abs(np.sqrt(lit.sum() / np.pi) - radius) < 1.0


@pytest.mark.parametrize("attenuation", ["none", "inverse_square"])
def test_spot_band_follows_the_cone_factor(render, attenuation):
    h, inner, outer = 1.0, 20.0, 35.0
    S = np.array([0.0, 0.0, h])
    scene = plane_scene([glshade.SpotLight(S, [0.2, 0, -1], inner, outer, I0)])
    image = render(scene, shading="phong", terms="diffuse", attenuation=attenuation)
    # SPEC section 13 evaluated independently at each pixel's point on the plane
    to_light = S - pixel_points()
    d = np.linalg.norm(to_light, axis=-1)
    L = to_light / d[..., None]
    D = np.array([0.2, 0, -1]) / np.linalg.norm([0.2, 0, -1])
    cos_theta = -L @ D
    ci, co = np.cos(np.radians([inner, outer]))
    cone = np.clip((cos_theta - co) / (ci - co), 0.0, 1.0)
    fatt = 1.0 / d**2 if attenuation == "inverse_square" else 1.0
    want = (fatt * cone * L[..., 2])[..., None] * KD * I0
    band = (cone > 0.05) & (cone < 0.95)
    assert band.sum() > 500 and (cone == 1.0).sum() > 500 and (cone == 0.0).sum() > 500
    assert image.mask.all()
    np.testing.assert_allclose(image.color, want, atol=2e-5)


def test_cone_factor_hard_edge_and_ends():
    cos_cone = np.cos(np.radians([[10.0, 10.0], [10.0, 30.0]]))
    cos_theta = np.cos(np.radians([[5.0, 5.0], [10.0, 10.0], [11.0, 20.0], [31.0, 31.0]]))
    got = lighting.cone_factor(cos_theta, cos_cone)
    mid = (np.cos(np.radians(20.0)) - cos_cone[1, 1]) / (cos_cone[1, 0] - cos_cone[1, 1])
    np.testing.assert_allclose(got, [[1, 1], [1, 1], [0, mid], [0, 0]])


def mixed_scene(kinds=("point", "directional", "spot")):
    """A sphere above a floor with one light of each type asked for."""
    v, f = icosphere(2)
    floor = np.array([[-3, -3, -1], [3, -3, -1], [3, 3, -1], [-3, 3, -1]], dtype=np.float64)
    verts = np.vstack([v, floor])
    faces = np.vstack([f, np.array([[0, 1, 2], [0, 2, 3]]) + len(v)])
    material = glshade.Material((0.1, 0.1, 0.1), (0.6, 0.5, 0.4), (0.5, 0.5, 0.5), 12.0)
    camera = glshade.Camera.look_at([0, -5, 3], [0, 0, -0.5], [0, 0, 1], 2.0, 1.0, 1.0, 64, 64)
    every = {
        "point": glshade.PointLight([2, -2, 3], [0.4, 0.4, 0.4]),
        "directional": glshade.DirectionalLight([1, 1, -2], [0.5, 0.4, 0.3]),
        "spot": glshade.SpotLight([-1, -1, 3], [0.3, 0.3, -1], 20, 30, [1.0, 0.9, 0.8]),
    }
    return glshade.Scene(
        mesh=glshade.Mesh(verts, faces, material),
        camera=camera,
        lights=[every[k] for k in kinds],
        Ia=(0.3, 0.3, 0.3),
    )


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("preset", ["standard", "seed-approx"])
def test_parity_with_one_light_of_each_type(renderer, shading, preset):
    scene = mixed_scene()
    for extra in ({}, {"attenuation": "inverse_square", "reflection": "blinn"}):
        c = assert_parity(scene, renderer=renderer, shading=shading, preset=preset, **extra)
        assert c.covered > 1000


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_parity_with_posed_objects_under_every_light_type(renderer, shading):
    """Two objects of different materials (u_ncoeff per object), one of them posed."""
    base = mixed_scene()
    v, f = icosphere(2)
    t = np.radians(30.0)
    pose = np.eye(4)
    pose[:3, :3] = [[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]]
    pose[:3, 3] = [1.2, 0.5, -0.4]
    shiny = glshade.Material((0.1, 0.1, 0.2), (0.3, 0.6, 0.5), (0.8, 0.8, 0.8), 40.0)
    objects = [glshade.Object(base.mesh), glshade.Object(glshade.Mesh(0.5 * v, f), pose, shiny)]
    scene = base.replace(objects=objects)
    assert_parity(scene, renderer=renderer, shading=shading, reflection="blinn")


def test_error_budget_under_every_light_type(renderer, split_always):
    """The budget's GPU estimate (estimate.frag) sees the light casters as the NumPy one
    (prepare.gouraud_error) does, and the hybrid render matches the reference."""
    scene = mixed_scene(("directional", "spot"))
    opts = make_options(None, max_error=1 / 255)
    gl = renderer.render(scene, opts)
    frame = prepare_frame(scene, opts)
    (item,), (phong,) = frame.items, gl.info["split"]["phong_faces"]
    error = gouraud_error(frame, item, opts)
    mine = np.zeros(len(error), dtype=bool)
    mine[phong] = True
    differ = mine != (error > 1 / 255)
    assert np.all(np.abs(error[differ] - 1 / 255) < 1e-5) and 0 < mine.sum() < len(mine)
    cpu = render_reference(scene, opts, split=gl.info["split"]["phong_faces"])
    both = gl.mask & cpu.mask & ~ambiguous_pixels(scene)
    assert np.abs(gl.color - cpu.color).max(axis=2)[both].max() <= 1e-4


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_every_term_sums_over_lights_of_all_types(renderer, shading):
    """The mixed scene's diffuse + specular is the sum of each light's alone."""
    terms = "diffuse+specular"
    mixed = renderer.render(mixed_scene(), shading=shading, terms=terms)
    alone = [
        renderer.render(mixed_scene((k,)), shading=shading, terms=terms).color
        for k in ("point", "directional", "spot")
    ]
    assert all(a.max() > 0.1 for a in alone)
    np.testing.assert_allclose(mixed.color, sum(alone), atol=2e-5)  # float32


# sha256 of the point-light sources (GLSL and GLSL ES) of every option below, as the code
# assembled them before light types existed: a point-light scene's program is unchanged.
# A deliberate change of the point-light program updates this figure (last: output.glsl
# writes the object's index to the object_id target, cleared to -1, where it wrote the
# index + 1 onto a target cleared to 0; the colour and depth lines unchanged).
POINT_SOURCES_SHA256 = "e17374aa4de9eb30ff2385a101332ac4eaa3f072b6b5a249dbf6a02d184802b9"


def _sources(n_directional=0, n_spot=0, n_lights=(0, 1, 3)):
    for sh, terms, att, refl, interp, lp, pv, nl, es in itertools.product(
        ["flat", "gouraud", "phong"],
        ["all", "ambient", "diffuse", "specular", "none"],
        ["none", "inverse_square"],
        ["phong", "blinn"],
        ["perspective", "screen"],
        ["surface", "centroid"],
        [False, True],
        n_lights,
        [False, True],
    ):
        opts = RenderOptions(
            shading=sh,
            terms=terms,
            attenuation=att,
            reflection=refl,
            interpolation=interp,
            lighting_point=lp,
        )
        yield from prog.shader_sources(opts, nl, pv, es, n_directional, n_spot)


def test_point_light_program_source_is_unchanged():
    h = hashlib.sha256()
    n = 0
    for source in _sources():
        h.update(source.encode())
        h.update(b"\0")
        n += 1
        assert "LIGHT_CASTERS" not in source and "spot" not in source
    assert n == 5760
    assert h.hexdigest() == POINT_SOURCES_SHA256


def test_sources_hold_only_the_light_types_of_the_scene():
    vert, frag = prog.shader_sources(RenderOptions(), 0, False, n_directional=2)
    assert "#define NUM_DIRECTIONAL_LIGHTS 2" in frag and "directional_light(" in frag
    assert "spot" not in frag and "u_light_position" not in frag.split("#if NUM_LIGHTS")[0]
    vert, frag = prog.shader_sources(RenderOptions(shading="gouraud"), 1, False, n_spot=1)
    assert "spot_light(" in vert and "directional_light(" not in vert
    assert "cone_factor(" not in frag  # Gouraud lights in the vertex shader
    d = prog.program_defines(RenderOptions(terms="ambient"), 0, False, 1, 1)
    assert "LIGHT_CASTERS" not in d  # no lit term: the casters add nothing
    d = prog.program_defines(RenderOptions(attenuation="inverse_square"), 0, False, 0, 1)
    assert d["ATTENUATION"] is True and d["TERM_DIFFUSE"] is False
    d = prog.program_defines(RenderOptions(attenuation="inverse_square"), 0, False, 1, 0)
    assert d["ATTENUATION"] is False  # the sun has fatt = 1


def test_undefined_light_type_groups_are_left_out():
    lines = ["a", "#ifdef LIGHT_CASTERS", "x", "#if Y", "y", "#endif", "#endif", "b",
             "#ifdef NUM_SPOT_LIGHTS", "z", "#else", "not z", "#endif", "#ifdef OTHER", "o",
             "#endif", "#ifdef NUM_DIRECTIONAL_LIGHTS", "w", "#endif"]  # fmt: skip
    kept = prog._drop_undefined(lines, {"NUM_DIRECTIONAL_LIGHTS": 1})
    assert len(kept) == len(lines)  # dropped lines are marked, so line numbers hold
    assert [line for line in kept if line != prog.DROPPED] == [
        "a", "b", "#ifdef NUM_SPOT_LIGHTS", "z", "#else", "not z", "#endif", "#ifdef OTHER",
        "o", "#endif", "#ifdef NUM_DIRECTIONAL_LIGHTS", "w", "#endif",
    ]  # fmt: skip


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_every_light_type_variant_compiles_and_renders(renderer, shading):
    """Any mix of counts, each term, attenuation and reflection: finite output, the
    program's sources compile, and 'all' is the sum of its terms."""
    v, f = icosphere(1)
    camera = glshade.Camera.look_at([0, -4, 1], [0, 0, 0], [0, 0, 1], 2.0, 1.0, 1.0, 12, 12)
    mesh = glshade.Mesh(v, f, glshade.Material((0.2, 0.1, 0.3), (0.5, 0.6, 0.4), 0.7, 6.0))
    programs, variants = set(), set()
    for n_point, n_dir, n_spot, att, refl in itertools.product(
        [0, 1], [0, 2], [0, 1], ["none", "inverse_square"], ["phong", "blinn"]
    ):
        lights = (
            [glshade.PointLight([2, -3, 1], 0.5)] * n_point
            + [glshade.DirectionalLight([-k, 1, -0.5], 0.4) for k in range(n_dir)]
            + [glshade.SpotLight([k, -3, 2], [0, 1, -0.5], 10, 40, 2.0) for k in range(n_spot)]
        )
        scene = glshade.Scene(mesh=mesh, camera=camera, lights=lights, Ia=(0.5, 0.5, 0.5))
        base = dict(shading=shading, attenuation=att, reflection=refl)
        out = {}
        for t in ("all", "ambient", "diffuse", "specular"):
            opts = RenderOptions(terms=t, **base)
            programs.add(id(renderer.program_for(scene, opts)))
            counts = scene.light_counts
            variants.add(tuple(prog.program_defines(opts, counts[0], False, *counts[1:]).items()))
            out[t] = renderer.render(scene, terms=t, **base).color
        assert all(np.isfinite(c).all() for c in out.values())
        parts = out["ambient"] + out["diffuse"] + out["specular"]
        np.testing.assert_allclose(out["all"], parts, rtol=1e-5, atol=3e-6)
        if n_dir + n_spot:
            assert out["diffuse"].max() > 0.05
    assert len(programs) == len(variants) > 60  # one program per variant, each compiled


def test_hard_cases_give_defined_results():
    P = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    N = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])  # the second has no orientation
    common = dict(
        Ia=(1.0, 1.0, 1.0), ncoeff=0.0, S=np.zeros((0, 3)), I0=np.zeros((0, 3)),
        directional_direction=np.array([[0.0, 0.0, -1.0]]), directional_intensity=[I0],
        spot_position=np.array([[0.0, 0.0, 0.0]]), spot_direction=[[0.0, 0.0, -1.0]],
        spot_cos=[[1.0, 0.5]], spot_intensity=[I0],
    )  # fmt: skip
    got = lighting.phong_light(P, N, KA, KD, KS, C=[0.0, 0.0, 0.0], **common)
    assert np.all(np.isfinite(got))
    # a spot at P adds nothing, the camera at P no specular: the sun's diffuse alone
    np.testing.assert_allclose(got[0], np.array(KA) + KD * I0)
    np.testing.assert_allclose(got[1], KA)  # zero normal: ambient only


@pytest.mark.parametrize(
    "make, name",
    [
        (lambda: glshade.DirectionalLight([0, 0, 0]), "direction"),
        (lambda: glshade.DirectionalLight([0, np.nan, 1]), "direction"),
        (lambda: glshade.DirectionalLight([0, 0, 1], [1, 1]), "intensity"),
        (lambda: glshade.SpotLight([0, 0, 1], [0, 0, 0], 10, 20), "direction"),
        (lambda: glshade.SpotLight([0, np.nan, 1], [0, 0, 1], 10, 20), "position"),
        (lambda: glshade.SpotLight([0, 0, 1], [0, 0, 1], -1, 20), "inner"),
        (lambda: glshade.SpotLight([0, 0, 1], [0, 0, 1], 30, 20), "inner"),
        (lambda: glshade.SpotLight([0, 0, 1], [0, 0, 1], 10, 90), "outer"),
        (lambda: glshade.SpotLight([0, 0, 1], [0, 0, 1], 10, -5), "outer"),
        (lambda: glshade.SpotLight([0, 0, 1], [0, 0, 1], np.nan, 20), "inner"),
        (lambda: glshade.SpotLight([0, 0, 1], [0, 0, 1], 10, np.inf), "outer"),
        (lambda: glshade.SpotLight([0, 0, 1], [0, 0, 1], 10, 20, np.nan), "intensity"),
        (lambda: plane_scene([glshade.DirectionalLight([0, 0, 1]), (0, 0, 1)]), r"lights\[1\]"),
    ],
)
def test_bad_lights_name_the_argument(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_lights_are_normalised_and_scenes_take_any_mix():
    sun = glshade.DirectionalLight([0, 0, -4])
    np.testing.assert_array_equal(sun.direction, [0, 0, -1])
    spot = glshade.SpotLight([1, 2, 3], [3, 0, 4], 10, 25)  # inner != outer: a swap shows
    np.testing.assert_allclose(spot.direction, [0.6, 0, 0.8])
    point = glshade.PointLight([1, 1, 1])
    scene = plane_scene([sun, point, spot])
    assert scene.light_counts == (1, 1, 1)
    np.testing.assert_array_equal(scene.S, [[1, 1, 1]])  # S, I0: the point lights
    arrays = scene.light_arrays()
    np.testing.assert_array_equal(scene.spot_S, [[1, 2, 3]])
    np.testing.assert_array_equal(arrays["spot_direction"], [spot.direction])
    np.testing.assert_allclose(arrays["spot_cos"], [np.cos(np.radians([10, 25]))])  # in, out
    assert set(plane_scene([point]).light_arrays()) == set()
    assert plane_scene(sun).lights == (sun,)


def test_cli_sun_and_spot(tmp_path, capsys):
    png = tmp_path / "s.png"
    argv = ["render", "demo", "-o", str(png), "--size", "48", "48", "--sun", "0", "0", "-1"]
    argv += ["--spot", "0", "-3", "2", "0", "1", "-0.6", "10", "25", "1", "0.5", "0.5"]
    assert main(argv) == 0
    img = np.asarray(PILImage.open(png))
    # the flags' lights, built by hand: the CLI's image is this scene's, to the bit
    sun = glshade.DirectionalLight([0, 0, -1])
    spot = glshade.SpotLight([0, -3, 2], [0, 1, -0.6], 10, 25, [1, 0.5, 0.5])
    scene = glshade.demo_scene(48, 48).replace(lights=[sun, spot])
    np.testing.assert_array_equal(img, glshade.render(scene).to_uint8())
    assert (img.min(axis=2) < 250).mean() > 0.1
    bad = ["render", "demo", "-o", str(tmp_path / "b.png"), "--spot", "0", "0", "1", "0", "0"]
    assert main([*bad, "-1", "40", "30"]) == 2
    assert "inner" in capsys.readouterr().err
    assert main([*bad, "-1"]) == 2
    assert "--spot" in capsys.readouterr().err
    assert main(["render", "demo", "-o", str(tmp_path / "c.png"), "--sun", "0", "0", "0"]) == 2
    assert "direction" in capsys.readouterr().err
    assert not (tmp_path / "b.png").exists() and not (tmp_path / "c.png").exists()
    assert main(["shader", "--lights", "0", "--suns", "1", "--spots", "2"]) == 0
    out = capsys.readouterr().out
    assert "#define NUM_SPOT_LIGHTS 2" in out and "#define NUM_DIRECTIONAL_LIGHTS 1" in out
