"""Shadows (SPEC section 14): options, programs, GPU-vs-reference parity of the maps, the
analytic disc under a sphere, the hard cases."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import glshade
from glshade.demo import icosphere
from glshade.gl.program import program_key
from glshade.reference import ambiguous_pixels, render_reference
from glshade.scene import (
    DirectionalLight,
    Material,
    Mesh,
    Object,
    PointLight,
    RenderOptions,
    Scene,
    SpotLight,
)
from glshade.shadows import shadow_maps, tile_count

MATERIAL = Material(ka=(0.2, 0.2, 0.2), kd=(0.7, 0.7, 0.7), ks=(0.3, 0.3, 0.3), ncoeff=20)
SUN = DirectionalLight((0.3, 0.2, -1.0))
POINT = PointLight((0.5, -0.3, 2.5))
SPOT = SpotLight((0.3, -0.2, 2.8), (-0.1, 0.05, -1.0), 20, 35)


def plane(half: float = 2.0, z: float = 0.0) -> Mesh:
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    return Mesh(v, np.array([[0, 1, 2], [0, 2, 3]]))


def sphere_over_plane(
    lights: list, r: float = 0.5, h: float = 1.0, size: int = 128, sub: int = 3,
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Scene:  # fmt: skip
    """A ball of radius r, centre at height h over a 4 x 4 plane, seen from above."""
    v, f = icosphere(sub, r)
    o = np.asarray(offset, dtype=float)
    pose = np.eye(4)
    pose[:3, 3] = o + (0.0, 0.0, h)
    ground = np.eye(4)
    ground[:3, 3] = o
    objects = [Object(Mesh(v, f), pose, MATERIAL), Object(plane(), ground, MATERIAL)]
    camera = glshade.Camera.look_at(
        o + (0.0, -3.0, 5.0), o + (0.0, 0.0, 0.3), (0, 0, 1), 1.0, 0.8, 0.8, size, size
    )
    lights = [_moved(light, o) for light in lights]
    return Scene(objects=objects, camera=camera, lights=lights, Ia=(1.0, 1.0, 1.0), bC=(0, 0, 0))


def _moved(light, o):
    if isinstance(light, DirectionalLight):
        return light
    if isinstance(light, SpotLight):
        return SpotLight(light.position + o, light.direction, light.inner, light.outer,
                         light.intensity, light.cast_shadows)  # fmt: skip
    return PointLight(light.position + o, light.intensity, light.cast_shadows)


# -- options and programs ---------------------------------------------------------------


def test_options_are_checked_by_name():
    for kwargs, name in (
        (dict(shadows="maps"), "shadows"),
        (dict(shadow_map_size=8), "shadow_map_size"),
        (dict(shadow_map_size=True), "shadow_map_size"),
        (dict(shadow_kernel=2), "shadow_kernel"),
        (dict(shadow_bias=-1.0), "shadow_bias"),
        (dict(shadow_normal_offset=float("nan")), "shadow_normal_offset"),
        (dict(shadows="map", max_error=0.01), "shadows"),
        (dict(shadows="map", preset="seed"), "shadows"),
    ):
        with pytest.raises(ValueError, match=f"^{name}"):
            RenderOptions(**kwargs)
    with pytest.raises(ValueError, match="^cast_shadows"):
        PointLight((0, 0, 1), cast_shadows="yes")


def test_off_compiles_no_shadow_code_and_tiles_count_casting_lights():
    scene = sphere_over_plane([POINT, SUN, SPOT, PointLight((1, 1, 3), cast_shadows=False)])
    assert tile_count(scene, RenderOptions()) == 0
    assert tile_count(scene, RenderOptions(shadows="exact")) == 0
    assert tile_count(scene, RenderOptions(shadows="map")) == 6 + 1 + 1
    counts = scene.light_counts
    off = dict(program_key(RenderOptions(), counts).defines)
    assert "SHADOWS" not in off
    on = dict(program_key(RenderOptions(shadows="map"), counts, shadow_tiles=8).defines)
    assert on["SHADOWS"] == 1 and on["NUM_SHADOW_TILES"] == 8
    # ambient alone lights nothing a shadow could darken: no shadow code
    ambient = RenderOptions(shadows="map", terms="ambient")
    assert "SHADOWS" not in dict(program_key(ambient, counts, shadow_tiles=8).defines)
    maps = shadow_maps(scene, RenderOptions(shadows="map"))
    assert maps is not None
    assert maps.first["point"].tolist() == [0, -1] and maps.first["directional"].tolist() == [6]
    assert maps.first["spot"].tolist() == [7]


def test_the_gpu_refuses_exact(renderer):
    with pytest.raises(ValueError, match="^shadows: 'exact'"):
        renderer.render(sphere_over_plane([SUN]), shadows="exact")


# -- parity ---------------------------------------------------------------------------


@pytest.mark.parametrize("light", [SUN, POINT, SPOT], ids=["sun", "point", "spot"])
@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_maps_agree_with_the_reference(renderer, light, shading):
    """Measured at 128 x 128 with 512-texel maps: max 4.1e-5 off ambiguous pixels (Gouraud;
    Phong 1.2e-5), none above 1e-4; at most 30 pixels are shadow-ambiguous."""
    scene = sphere_over_plane([light])
    kw = dict(shadows="map", shadow_map_size=512, shading=shading)
    gpu = renderer.render(scene, **kw)
    cpu = render_reference(scene, **kw)
    unsure = ambiguous_pixels(scene, **kw) | cpu.info["shadow_ambiguous"]
    assert cpu.info["shadow_ambiguous"].sum() <= 0.01 * cpu.mask.sum()
    diff = np.abs(gpu.color - cpu.color).max(axis=2)
    assert diff[~unsure].max() <= 1e-4
    np.testing.assert_array_equal(gpu.mask, cpu.mask)
    # and the light is shadowed: the ball's shadow darkens the plane (Phong, per pixel)
    off = render_reference(scene, shading=shading)
    darker = (off.color - cpu.color).max(axis=2) > 0.05
    if shading == "phong":
        assert darker.sum() > 100
    assert np.all(cpu.color <= off.color + 1e-6)  # a shadow only ever takes light away


def test_a_light_that_casts_none_and_ambient_are_never_shadowed(renderer):
    scene = sphere_over_plane([DirectionalLight((0.3, 0.2, -1.0), cast_shadows=False)])
    np.testing.assert_array_equal(
        renderer.render(scene, shadows="map").color, renderer.render(scene).color
    )
    scene = sphere_over_plane([SUN])
    for render in (renderer.render, render_reference):
        np.testing.assert_array_equal(
            render(scene, shadows="map", terms="ambient").color,
            render(scene, terms="ambient").color,
        )


def _disc_truth(scene: Scene, r: float) -> np.ndarray:
    """Per pixel, |Q_xy| - r for the point Q where the pixel centre's ray meets z = 0."""
    cam = scene.camera
    rows, cols = np.mgrid[0 : cam.rows, 0 : cam.cols] + 0.5
    d = np.stack([(cols - cam.cx) / cam.fx, -(rows - cam.cy) / cam.fy, np.ones_like(rows)], -1)
    world = d @ cam.rotation  # rows of rotation are the camera's axes in world space
    t = -cam.position[2] / world[..., 2]
    Q = cam.position + t[..., None] * world
    return np.hypot(Q[..., 0], Q[..., 1]) - r


def test_a_sphere_under_a_sun_straight_down_casts_its_disc(renderer):
    """The shadow on the plane is the disc of radius r under the ball, to within 1 pixel
    of its edge, at the default map size (and on the reference at 512 texels)."""
    r = 0.5
    scene = sphere_over_plane([DirectionalLight((0.0, 0.0, -1.0))], r=r, size=160, sub=5)
    truth = _disc_truth(scene, r) < 0
    # pixels whose 3 x 3 neighbourhood crosses the disc's edge: "within 1 pixel"
    pad = np.pad(truth, 1, mode="edge")
    near = np.zeros_like(truth)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near |= pad[1 + dy : 1 + dy + truth.shape[0], 1 + dx : 1 + dx + truth.shape[1]] != truth
    off = renderer.render(scene, outputs=("object_id",))
    ground = off.object_id == 1
    for image in (
        renderer.render(scene, shadows="map"),
        render_reference(scene, shadows="map", shadow_map_size=512),
        render_reference(scene, shadows="exact"),
    ):
        shadowed = (off.color - image.color).max(axis=2) > 0.1
        wrong = (shadowed != truth) & ground & ~near
        assert wrong.sum() == 0, np.argwhere(wrong)[:5]
        assert (shadowed & ground).sum() > 0.9 * (truth & ground).sum()


# -- hard cases -------------------------------------------------------------------------


def test_a_light_inside_a_closed_object_lights_nothing_outside(renderer):
    scene = sphere_over_plane([PointLight((0.0, 0.0, 1.0))])  # the ball's centre
    kw = dict(shadows="map", shadow_map_size=256, terms="diffuse")
    exact = render_reference(scene, shadows="exact", terms="diffuse")
    for image in (renderer.render(scene, **kw), render_reference(scene, **kw), exact):
        lit = image.color.max(axis=2) > 1e-3
        assert not lit.any(), "the ball's inside faces away and its outside is shadowed"


def test_a_sun_parallel_to_the_ground_and_a_wide_spot_give_finite_images(renderer):
    for light in (DirectionalLight((1.0, 0.0, 0.0)), SpotLight((0, 0, 3), (0, 0, -1), 80, 89)):
        scene = sphere_over_plane([light])
        kw = dict(shadows="map", shadow_map_size=256)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            gpu, cpu = renderer.render(scene, **kw), render_reference(scene, **kw)
            unsure = ambiguous_pixels(scene, **kw) | cpu.info["shadow_ambiguous"]
        # an 89-degree cone spreads 256 texels over 2 x tan(89) = 115 depths: it warns
        assert bool(caught) == isinstance(light, SpotLight)
        assert np.isfinite(gpu.color).all() and np.isfinite(cpu.color).all()
        assert np.abs(gpu.color - cpu.color).max(axis=2)[~unsure].max() <= 1e-4


def test_a_scene_larger_than_the_map_resolves_warns():
    scene = sphere_over_plane([SUN], size=512)
    big = scene.replace(objects=[*scene.objects, Object(plane(500.0, -0.5), None, MATERIAL)])
    with pytest.warns(UserWarning, match="larger than the map resolves"):
        shadow_maps(big, RenderOptions(shadows="map", shadow_map_size=64))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        shadow_maps(scene, RenderOptions(shadows="map"))


def test_degenerate_triangles_cast_nothing(renderer):
    scene = sphere_over_plane([SUN])
    # collinear corners, inside the scene's box so the sun's map is fitted the same
    flat = Mesh(np.array([[0.0, 0, 1.6], [0.5, 0, 1.6], [1, 0, 1.6]]), np.array([[0, 1, 2]]))
    more = scene.replace(objects=[*scene.objects, Object(flat, None, MATERIAL)])
    kw = dict(shadows="map", shadow_map_size=256)
    with_it, without = renderer.render(more, **kw), renderer.render(scene, **kw)
    np.testing.assert_array_equal(with_it.color, without.color)


def test_objects_far_from_the_origin_shadow_as_at_the_origin(renderer):
    """Per-object origins (SPEC section 8): the same scene 1e5 away casts the same shadow
    (measured: 0 pixels differ by more than 1e-3)."""
    kw = dict(shadows="map", shadow_map_size=512)
    near = renderer.render(sphere_over_plane([POINT]), **kw)
    far = renderer.render(sphere_over_plane([POINT], offset=(1e5, -1e5, 0.0)), **kw)
    assert (np.abs(near.color - far.color).max(axis=2) > 1e-3).sum() <= 5


def test_many_lights_few_casting_and_msaa(renderer):
    rng = np.random.default_rng(3)
    lights = [
        PointLight(rng.uniform(-2, 2, 3) + (0, 0, 3), 0.05, cast_shadows=k < 8) for k in range(32)
    ]
    scene = sphere_over_plane(lights)
    kw = dict(shadows="map", shadow_map_size=128, shadow_kernel=1)
    gpu, cpu = renderer.render(scene, **kw), render_reference(scene, **kw)
    unsure = ambiguous_pixels(scene, **kw) | cpu.info["shadow_ambiguous"]
    assert np.abs(gpu.color - cpu.color).max(axis=2)[~unsure].max() <= 1e-4
    msaa = renderer.render(scene, samples=4, **kw)
    ids = renderer.render(scene, outputs=("object_id",), **kw).object_id
    pad = np.pad(ids, 1, constant_values=-1)
    inside = ids == 1  # the plane: flat, so its two triangles shade alike at any centre
    for dy in (-1, 0, 1):  # pixels whose neighbours all show the same object: no edge
        for dx in (-1, 0, 1):
            inside &= pad[1 + dy : 1 + dy + ids.shape[0], 1 + dx : 1 + dx + ids.shape[1]] == ids
    # there every sample of a pixel is covered and shaded at its centre, shadows included
    assert inside.sum() > 1000
    assert np.abs(msaa.color - gpu.color).max(axis=2)[inside].max() <= 1e-5


def test_probe_reports_each_lights_visibility():
    scene = sphere_over_plane([SUN, PointLight((0.0, 0.0, 4.0), 0.3, cast_shadows=False)])
    kw = dict(shadows="map", shadow_map_size=512)
    image = render_reference(scene, **kw)
    dark = (render_reference(scene).color - image.color).max(axis=2) > 0.1
    for (row, col), expected in (
        (np.argwhere(dark)[0], 0.0),
        (np.argwhere(image.mask & ~dark)[-1], 1.0),
    ):
        p = glshade.probe(scene, int(row), int(col), **kw)
        assert p.visibility is not None
        assert p.visibility["directional"].tolist() == [expected]
        assert p.visibility["point"].tolist() == [1.0]  # it casts none
        np.testing.assert_allclose(sum(p.terms.values()), image.color[row, col], atol=1e-6)
        assert "visibility of the directional lights" in str(p)
    assert glshade.probe(scene, 60, 60).visibility is None


def test_exact_and_the_maps_agree_off_the_edges(renderer):
    """The corpus's box under a spot: the default map's shadow state differs from the ray
    cast's on at most 0.5% of covered pixels (measured: see docs/shadows.md)."""
    from glshade.demo import shadow_scene

    scene = shadow_scene("box", 160, 160)
    off, ambient = render_reference(scene), render_reference(scene, terms="ambient")
    lit = (off.color - ambient.color).sum(axis=2)
    exact = render_reference(scene, shadows="exact")
    gpu = renderer.render(scene, shadows="map")
    with np.errstate(divide="ignore", invalid="ignore"):
        states = [((image.color - ambient.color).sum(axis=2) / lit < 0.5) & (lit > 1e-4)
                  for image in (exact, gpu)]  # fmt: skip
    assert states[0].sum() > 200  # the box's shadow
    assert (states[0] != states[1]).sum() <= 0.005 * off.mask.sum()
    # exact visibility is 0 or 1: the exact image takes each light's share whole or not at all
    assert np.isin(np.round((exact.color - ambient.color).sum(axis=2)[lit > 1e-3] /
                            lit[lit > 1e-3], 6), (0.0, 1.0)).all()  # fmt: skip


def test_a_bop_job_with_shadows_changes_rgb_only(tmp_path):
    """The manifest's shadows keys and a light's cast_shadows; BOP's depth and masks are
    those of the job without shadows, byte for byte, and its RGB is darker where the
    ball's shadow falls."""
    import json

    import trimesh

    from glshade.cli import main
    from glshade.demo import box_mesh

    v, f = icosphere(2)
    trimesh.Trimesh(v * 0.4, f, process=False).export(tmp_path / "ball.ply")
    ground = box_mesh((-2, -2, -0.1), (2, 2, 0))
    trimesh.Trimesh(ground.vertices, ground.faces, process=False).export(tmp_path / "ground.ply")
    eye = np.eye(3).tolist()
    base = {
        "objects": [
            {"mesh": "ball.ply", "pose": {"R": eye, "t": [0, 0, 0.8]}, "obj_id": 1},
            {"mesh": "ground.ply", "pose": {"R": eye, "t": [0, 0, 0]}, "obj_id": 2},
        ],
        "lights": [
            {"type": "directional", "direction": [0.2, 0.1, -1]},
            {
                "type": "point",
                "position": [0, 0, 5],
                "intensity": [0.1, 0.1, 0.1],
                "cast_shadows": False,
            },
        ],  # fmt: skip
        "camera": {"C": [0, -3, 3], "K": [0, 0, 0.3], "u": [0, 0, 1]},
        "size": [48, 64],
        "layout": "bop",
        "bop": {"mm_per_unit": 100.0},
    }
    jobs = [
        {**base, "id": "plain", "output": "plain"},
        {
            **base,
            "id": "shadowed",
            "output": "shadowed",
            "shadows": "map",
            "shadow_map_size": 512,
        },  # fmt: skip
    ]
    manifest = tmp_path / "jobs.jsonl"
    manifest.write_text("".join(json.dumps(job) + "\n" for job in jobs))
    assert main(["batch", str(manifest), "--workers", "1", "--no-progress"]) == 0
    plain, shadowed = (tmp_path / name / "000000" for name in ("plain", "shadowed"))
    for folder in ("depth", "mask", "mask_visib"):
        names = sorted(p.name for p in (plain / folder).iterdir())
        assert names and names == sorted(p.name for p in (shadowed / folder).iterdir())
        for name in names:
            assert (plain / folder / name).read_bytes() == (shadowed / folder / name).read_bytes()
    from PIL import Image as PILImage

    a, b = (
        np.asarray(PILImage.open(root / "rgb" / "000000.png"), dtype=int)
        for root in (plain, shadowed)
    )
    assert (b <= a).all() and ((a - b).max(axis=2) > 40).sum() > 20  # the ball's shadow


def test_the_bias_alone_keeps_a_curved_surface_lit(renderer):
    """No normal offset: the bias alone must keep the ball's faceted, smoothly shaded
    surface from shadowing itself. Its slope term follows the shading normal, which is
    not the facets'; the constant term covers the difference. Off a 1-pixel band at the
    true shadow's edge, no pixel that the ray cast lights is darkened by the map."""
    scene = sphere_over_plane([DirectionalLight((0.5, 0.3, -1.0))], size=128)
    kw = dict(shadows="map", shadow_normal_offset=0.0, shadow_kernel=1)
    exact = render_reference(scene, shadows="exact")
    off = render_reference(scene)
    truth_dark = (off.color - exact.color).max(axis=2) > 1e-3
    pad = np.pad(truth_dark, 1)
    band = np.zeros_like(truth_dark)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            band |= pad[1 + dy : 129 + dy, 1 + dx : 129 + dx]
    for render in (renderer.render, render_reference):
        dark = (off.color - render(scene, **kw).color).max(axis=2) > 1e-3
        assert not (dark & ~band).any(), np.argwhere(dark & ~band)[:5]


def test_a_suns_map_holds_every_objects_box():
    """Every corner of every object's box lands inside the sun's tile (the fit's padding
    keeps them off its edge, where a texel past the map casts nothing)."""
    from glshade._validate import box_corners

    scene = sphere_over_plane([DirectionalLight((0.4, -0.3, -1.0))])
    maps = shadow_maps(scene, RenderOptions(shadows="map", shadow_map_size=512))
    assert maps is not None
    (tile,) = maps.tiles
    corners = np.concatenate([box_corners(obj.bounds) for obj in scene.items]) - tile.anchor
    h = np.concatenate([corners, np.ones((len(corners), 1))], axis=1) @ tile.texel_from_world.T
    st = h[:, :2] / h[:, 3:]
    assert (st > 0).all() and (st < 512).all(), st
    # and fitted tight: the larger extent fills the map but for its 1% padding
    assert max(st.min(axis=0).min(), 512 - st.max(axis=0).max()) < 512 * 0.01


def test_the_references_depth_maps_are_kept_for_the_same_tiles_and_triangles():
    """A frame of the same tiles and triangles reuses its maps (the check renders each
    shadow case with many lighting models); another light, or the ball moved, renders
    new ones; the kept maps are read-only and equal to freshly rendered ones."""
    from glshade.prepare import prepare_frame
    from glshade.reference import shadow
    from glshade.scene import make_options

    def frame(scene, **options):
        opts = make_options(shadows="map", shadow_map_size=64, **options)
        return prepare_frame(scene, opts)

    scene = sphere_over_plane([SUN], size=32, sub=1)
    first = shadow.depth_maps(frame(scene))
    assert not first.flags.writeable
    assert shadow.depth_maps(frame(scene, shading="gouraud", terms="diffuse")) is first
    assert np.array_equal(first, shadow._render_depth_maps(frame(scene)))
    other = shadow.depth_maps(frame(sphere_over_plane([SPOT], size=32, sub=1)))
    moved = shadow.depth_maps(frame(sphere_over_plane([SUN], h=1.2, size=32, sub=1)))
    assert other is not first and moved is not first and not np.array_equal(moved, first)
