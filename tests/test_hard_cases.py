"""SPEC section 5's hard cases on both renderers: no NaN or Inf anywhere, the defined
result, and GPU-vs-CPU parity (glshade.testing.assert_parity)."""

from __future__ import annotations

import numpy as np
import pytest

import glshade
from glshade.demo import icosphere
from glshade.testing import assert_parity

KA = np.array([0.2, 0.25, 0.3])
IA = np.array([0.5, 0.5, 0.5])


def both(renderer, scene, **options):
    """GPU and CPU renders, checked finite and in parity."""
    gl = renderer.render(scene, **options)
    cpu = glshade.render_reference(scene, **options)
    for image in (gl, cpu):
        assert np.all(np.isfinite(image.color)) and np.all(np.isfinite(image.depth))
    assert_parity(scene, renderer=renderer, **options)
    return gl, cpu


def camera(C=(0.0, -4.0, 1.0), K=(0.0, 0.0, 0.0), size=(48, 56), **kw):
    return glshade.Camera.look_at(C, K, [0, 0, 1], 1.5, 1.0, 1.0 * size[1] / size[0], *size, **kw)


def quad(z=0.0, half=1.0):
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def scene_of(v, f, lights=((0.5, -1.0, 2.0),), material=None, cam=None, **kw):
    material = material or glshade.Material(KA, (0.6, 0.5, 0.4), (0.8, 0.8, 0.8), 10.0)
    return glshade.Scene(
        mesh=glshade.Mesh(v, f, material, **kw),
        camera=cam or camera(),
        lights=[glshade.PointLight(s) for s in lights],
        Ia=IA,
    )


SMOOTH = ["gouraud", "phong"]
ALL = ["flat", "gouraud", "phong"]


@pytest.mark.parametrize("shading", SMOOTH)
def test_cancelling_normals_give_ambient_only(renderer, shading):
    v, f = quad()
    f2 = np.concatenate([f, f[:, ::-1]])  # the same faces with opposite winding
    for image in both(renderer, scene_of(v, f2), shading=shading):
        assert image.mask.sum() > 100
        np.testing.assert_allclose(
            image.color[image.mask], np.tile(KA * IA, (image.mask.sum(), 1)), atol=1e-7
        )


@pytest.mark.parametrize("shading", ALL)
def test_zero_vertex_normals_are_ambient_only(renderer, shading):
    v, f = quad()
    sc = scene_of(v, f, normals=np.zeros((4, 3)))
    for image in both(renderer, sc, shading=shading):
        if shading != "flat":  # flat shading uses the face normal
            np.testing.assert_allclose(
                image.color[image.mask], np.tile(KA * IA, (image.mask.sum(), 1)), atol=1e-7
            )


@pytest.mark.parametrize("shading", SMOOTH)
def test_interpolated_normals_through_zero(renderer, shading):
    v = np.array([[-1.0, -1, 0], [1, -1, 0], [0, 1, 0]])
    normals = np.array([[0, 0, 1.0], [0, 0, -1.0], [0, 0, 1.0]])  # cancel along a line
    gl, cpu = both(renderer, scene_of(v, [[0, 1, 2]], normals=normals), shading=shading)
    assert gl.mask.sum() > 100


@pytest.mark.parametrize("shading", ALL)
def test_light_at_a_vertex_and_on_the_surface(renderer, shading):
    v, f = quad()
    for light in ([1.0, 1.0, 0.0], [0.25, 0.1, 0.0], [0.0, 0.0, 0.0]):  # a vertex, inside
        gl, cpu = both(renderer, scene_of(v, f, lights=[light]), shading=shading)
        # in the plane: N.L = 0, so no diffuse and no specular: ambient only
        np.testing.assert_allclose(
            cpu.color[cpu.mask], np.tile(KA * IA, (cpu.mask.sum(), 1)), atol=1e-6
        )


@pytest.mark.parametrize("shading", ALL)
def test_camera_on_the_surface(renderer, shading):
    v, f = icosphere(2)
    cam = camera(C=v[7], K=v[7] * 3.0)  # at a vertex, looking outward
    both(renderer, scene_of(v, f, cam=cam), shading=shading)
    cam = camera(C=v[7], K=-v[7])  # at a vertex, looking through the sphere
    gl, _ = both(renderer, scene_of(v, f, cam=cam), shading=shading)
    assert gl.mask.mean() > 0.5


@pytest.mark.parametrize("ncoeff", [0.0, 1.0, 3.0, 4.0, 1e4, 1e6])
def test_phong_exponents(renderer, ncoeff):
    v, f = icosphere(4)
    m = glshade.Material(KA, (0.5, 0.5, 0.5), (1.0, 1.0, 1.0), ncoeff)
    sc = scene_of(v, f, lights=[(1.0, -3.0, 2.0)], material=m)
    for shading in ALL:
        gl, cpu = both(renderer, sc, shading=shading, terms="specular")
        if ncoeff == 0.0 and shading != "gouraud":  # 1 wherever N.L > 0, else 0
            assert set(np.unique(cpu.color[cpu.mask])) <= {0.0, 1.0}
        if ncoeff >= 1e4:
            assert cpu.color[cpu.mask].mean() < 1e-3


@pytest.mark.parametrize("ncoeff", [3.0, 4.0])
def test_negative_r_dot_v_gives_no_highlight(renderer, ncoeff):
    v, f = quad()
    m = glshade.Material(KA, 0.5, 1.0, ncoeff)
    # the light grazes in from the camera's side: R points away from the camera everywhere
    sc = scene_of(v, f, lights=[(0.0, -30.0, 1.0)], material=m, cam=camera(C=(0, -4.0, 3.0)))
    for shading in ALL:
        gl, cpu = both(renderer, sc, shading=shading, terms="specular")
        assert np.all(cpu.color[cpu.mask] == 0.0) and np.all(gl.color[gl.mask] == 0.0)


def test_degenerate_triangles_add_nothing(renderer):
    v, f = quad()
    v = np.concatenate([v, [[0.3, 0.3, 0.1], [0.6, 0.6, 0.1], [0.9, 0.9, 0.1]]])
    junk = np.array([[0, 0, 1], [4, 5, 6], [2, 2, 2], [0, 2, 0]])  # repeated, collinear
    clean, dirty = scene_of(v, f), scene_of(v, np.concatenate([f, junk]))
    for shading in ALL:
        a, _ = both(renderer, clean, shading=shading)
        b, _ = both(renderer, dirty, shading=shading)
        np.testing.assert_array_equal(a.color, b.color)


def test_sub_pixel_triangles_and_slivers(renderer):
    rng = np.random.default_rng(1)
    centres = rng.uniform(-1, 1, (300, 1, 3)) * [1, 0, 1]
    tiny = centres + rng.normal(scale=2e-3, size=(300, 3, 3))  # well under a pixel
    sliver = np.array([[-1.0, 0, -0.5], [1.0, 0, 0.5], [1.0, 0, 0.5 + 1e-6]])  # 1e-6 wide
    v = np.concatenate([tiny.reshape(-1, 3), sliver])
    f = np.arange(len(v)).reshape(-1, 3)
    for shading in ALL:
        gl, cpu = both(renderer, scene_of(v, f), shading=shading)
        assert gl.mask.sum() < 300


def test_one_triangle_covering_the_whole_image(renderer):
    v = np.array([[-100.0, 50, -100], [100, 50, -100], [0, 50, 200]])
    for shading in ALL:
        gl, cpu = both(renderer, scene_of(v, [[0, 1, 2]], lights=[(0, 40, 1)]), shading=shading)
        assert gl.mask.all() and cpu.mask.all()


@pytest.mark.parametrize("shading", ALL)
def test_near_plane_crossing_behind_the_camera_and_inside_the_mesh(renderer, shading):
    floor = np.array([[-20.0, -20, -1], [20, -20, -1], [20, 20, -1], [-20, 20, -1]])
    behind = np.array([[-1.0, -9, 0], [1, -9, 0], [0, -9, 1]])  # entirely behind the camera
    v = np.concatenate([floor, behind])
    f = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    cam = camera(C=(0.0, -4.0, 0.0), K=(0.0, 10.0, -1.5), near=0.1)
    gl, cpu = both(renderer, scene_of(v, f, cam=cam, lights=[(0, 0, 3)]), shading=shading)
    assert 0.2 < gl.mask.mean() < 0.9
    sv, sf = icosphere(3)
    inside = camera(C=(0.1, 0.0, 0.05), K=(0.0, 1.0, 0.0))
    gl, cpu = both(renderer, scene_of(sv * 5, sf, cam=inside, lights=[(0, 0, 1)]), shading=shading)
    assert gl.mask.all()


@pytest.mark.parametrize("offset", [1e6, 1e7])
def test_far_from_the_origin_on_both_renderers(renderer, offset):
    v, f = icosphere(3)
    shift = np.array([offset, 0.5 * offset, -offset])

    def at(s):
        cam = camera(C=np.array([0.0, -4.0, 1.0]) + s, K=s)
        return scene_of(v + s, f, lights=[np.array([1.0, -2.0, 2.0]) + s], cam=cam)

    for shading in ALL:
        for render in (renderer.render, glshade.render_reference):
            a = render(at(np.zeros(3)), shading=shading).to_uint8().astype(int)
            b = render(at(shift), shading=shading).to_uint8().astype(int)
            assert np.abs(a - b).max() <= 1


@pytest.mark.parametrize("camera_in_bounds", [False, True])
def test_close_parallel_surfaces_do_not_z_fight(renderer, camera_in_bounds):
    """1e-3 apart, seen from 100 with a far plane at 1e5. With the camera inside the
    scene's bounds the near plane falls to far/1e5 = 1: a 24-bit depth buffer then
    z-fights (measured: 113 of 2,304 pixels wrong); reversed-Z float depth does not."""
    assert renderer.reversed_z  # llvmpipe has glClipControl
    near_v, f = quad(z=0.0, half=3.0)
    far_v, _ = quad(z=-1e-3, half=3.0)
    marker = np.array([[0, -500.0, 600], [1, -500, 600], [0, -500, 601]])  # behind the camera
    v = np.concatenate([far_v, near_v, marker if camera_in_bounds else np.zeros((0, 3))])
    red = np.tile([1.0, 0, 0], (4, 1))
    blue = np.tile([0, 0, 1.0], (4, 1))
    ka = np.concatenate([red, blue, np.zeros((len(v) - 8, 3))])
    extra = [[8, 9, 10]] if camera_in_bounds else []
    for faces in (
        [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7], *extra],  # the far one drawn first
        [[4, 5, 6], [4, 6, 7], [0, 1, 2], [0, 2, 3], *extra],  # and last
    ):
        m = glshade.Material(ka=ka, kd=0.0, ks=0.0)
        cam = glshade.Camera.look_at(
            [0.0, -60.0, 80.0], [0, 0, 0], [0, 0, 1], 25.0, 1.0, 1.0, 48, 48, far=1e5
        )  # from distance 100
        sc = scene_of(v, faces, material=m, cam=cam)
        gl, cpu = both(renderer, sc, terms="ambient")
        for image in (gl, cpu):
            assert image.mask.sum() > 500
            assert np.all(image.color[image.mask][:, 2] > 0)  # the near (blue) one, everywhere


def test_colours_above_one_on_both_renderers(renderer):
    v, f = quad()
    sc = scene_of(v, f, lights=[(0, 0, 1.0)] * 5)
    gl, cpu = both(renderer, sc, shading="phong")
    assert gl.color.max() > 2 and cpu.color.max() > 2
    assert gl.to_uint8().max() == 255


def test_empty_mesh_zero_lights_and_no_terms(renderer):
    empty = scene_of(np.zeros((0, 3)), np.zeros((0, 3), int))
    gl, cpu = both(renderer, empty)
    assert not gl.mask.any() and not cpu.mask.any()
    v, f = quad()
    dark = scene_of(v, f, lights=[])
    for shading in ALL:
        gl, cpu = both(renderer, dark, shading=shading)
        np.testing.assert_allclose(
            gl.color[gl.mask], np.tile(KA * IA, (gl.mask.sum(), 1)), atol=1e-7
        )
        gl, cpu = both(renderer, scene_of(v, f), shading=shading, terms="none")
        assert np.all(gl.color[gl.mask] == 0) and np.all(cpu.color[cpu.mask] == 0)


def test_input_dtypes_and_memory_layouts_render_the_same(renderer):
    v, f = icosphere(2)
    base = renderer.render(scene_of(v, f))
    for vv, ff in (
        (v.astype(np.float32), f.astype(np.int32)),
        (np.asfortranarray(v), np.asfortranarray(f.astype(np.uint32))),
        (np.repeat(v, 2, axis=0)[::2], f[:, [0, 1, 2]]),
    ):  # non-contiguous
        out = renderer.render(scene_of(vv, ff))
        tol = 1e-5 if vv.dtype == np.float32 else 0.0
        assert np.abs(out.color - base.color).max() <= tol + 1e-6
    ints = renderer.render(scene_of(np.rint(v * 4).astype(np.int16), f))
    assert ints.mask.sum() > 0


@pytest.mark.parametrize("shading", SMOOTH)
def test_given_normals_of_any_length_are_normalised(renderer, shading):
    v, f = quad()
    unit = np.tile([0.0, 0.0, 1.0], (4, 1))
    long = unit * np.array([[2.0], [3.0], [0.5], [10.0]])  # the same directions, other lengths
    want, _ = both(renderer, scene_of(v, f, normals=unit), shading=shading)
    got, cpu = both(renderer, scene_of(v, f, normals=long), shading=shading)
    assert np.abs(got.color - want.color).max() < 1e-6
    assert np.abs(cpu.color - want.color).max() < 1e-4
