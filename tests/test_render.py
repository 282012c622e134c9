"""The GPU renderer against closed-form answers: per-pixel Phong on a plane and at a
sphere's pole (the reference too), perspective-correct and screen-space interpolation,
background, depth, reuse, far-from-origin."""

from __future__ import annotations

import numpy as np
import pytest

import glshade
from glshade import camera as cam
from glshade.demo import icosphere

Z_UP = np.array([0.0, 0.0, 1.0])


def grid_plane(n=8, size=4.0):
    """An n x n grid of quads on z = 0, centred at the origin."""
    t = np.linspace(-size / 2, size / 2, n + 1)
    x, y = np.meshgrid(t, t, indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    b, c, d = a + n + 1, a + n + 2, a + 1
    return v, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def pixel_rays_to_plane(camera, z=0.0):
    """World points where each pixel centre's ray meets the plane z = const: (M, N, 3)."""
    r, c = np.mgrid[0 : camera.rows, 0 : camera.cols] + 0.5
    d_cam = np.stack(
        [(c - camera.cx) / camera.fx, -(r - camera.cy) / camera.fy, np.ones_like(r)], axis=-1
    )
    d_world = d_cam @ camera.rotation
    t = (z - camera.position[2]) / d_world[..., 2]
    return camera.position + t[..., None] * d_world


def oblique_camera(M=48, N=64):
    return glshade.Camera.look_at([1.0, -3.5, 2.5], [0.2, 0.1, 0.0], [0, 0, 1], 1.2, 1.0, 1.2, M, N)


def phong_by_hand(P, N, C, lights, material, Ia, coeffs, blinn):
    """SPEC section 4 written out once more, independently of glshade.lighting: for each
    light, L = (S - P)/|S - P|, R = 2(N.L)N - L (or H = (L + V)/|L + V|), and
    ka Ia + sum fatt I0 (kd max(N.L, 0) + ks [N.L > 0] max(R.V, 0)^n), with plain pow."""
    c0, c1, c2 = coeffs
    V = C - P
    V = V / np.linalg.norm(V, axis=-1, keepdims=True)
    out = np.asarray(material.ka) * np.asarray(Ia) + np.zeros(P.shape)
    for light in lights:
        to_light = light.position - P
        d = np.linalg.norm(to_light, axis=-1, keepdims=True)
        L = to_light / d
        n_dot_l = np.sum(N * L, axis=-1, keepdims=True)
        if blinn:
            H = (L + V) / np.linalg.norm(L + V, axis=-1, keepdims=True)
            cos = np.sum(N * H, axis=-1, keepdims=True)
        else:
            cos = np.sum((2.0 * n_dot_l * N - L) * V, axis=-1, keepdims=True)
        spec = np.where(n_dot_l > 0, np.maximum(cos, 0.0) ** material.ncoeff, 0.0)
        fatt = 1.0 / (c0 + c1 * d + c2 * d * d)
        diffuse = material.kd * np.maximum(n_dot_l, 0.0)
        out = out + fatt * light.intensity * (diffuse + material.ks * spec)
    return out


@pytest.mark.parametrize("reflection", ["phong", "blinn"])
def test_phong_shading_is_the_lighting_equation_at_each_pixel(renderer, reflection):
    v, f = grid_plane()
    material = glshade.Material((0.1, 0.2, 0.1), (0.5, 0.4, 0.6), (0.8, 0.8, 0.9), 12.0)
    camera = oblique_camera()
    lights = [
        glshade.PointLight([0.5, 0.5, 1.5], [1.0, 0.9, 0.8]),
        glshade.PointLight([-1.5, -0.5, 0.7], [0.3, 0.4, 0.5]),
    ]
    scene = glshade.Scene(
        mesh=glshade.Mesh(v, f, material), camera=camera, lights=lights, Ia=(0.6, 0.6, 0.6)
    )
    image = renderer.render(
        scene,
        shading="phong",
        reflection=reflection,
        attenuation="quadratic",
        attenuation_coeffs=(1.0, 0.2, 0.1),
    )
    P = pixel_rays_to_plane(camera)
    inside = (np.abs(P[..., 0]) < 1.95) & (np.abs(P[..., 1]) < 1.95)
    assert inside.sum() > 1000
    assert image.mask[inside].all()
    N = np.broadcast_to(Z_UP, P.shape)
    want = phong_by_hand(
        P, N, camera.position, lights, material, scene.Ia, (1.0, 0.2, 0.1), reflection == "blinn"
    )
    err = np.abs(image.color - want)[inside]
    assert err.max() < 2e-4, err.max()
    assert np.abs(want - want[inside].mean(axis=0))[inside].max() > 0.1  # a real highlight
    depth = cam.world_to_camera(P, camera)[..., 2]
    np.testing.assert_allclose(image.depth[inside], depth[inside], rtol=1e-5)


def pole_up_sphere(subdivisions=3):
    """A unit icosphere turned so that a vertex sits at the pole (0, 0, 1), with its exact
    normals (the vertex positions)."""
    v, f = icosphere(subdivisions)
    a = v[0] / np.linalg.norm(v[0])
    e1 = np.cross(a, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    turn = np.stack([e1, np.cross(a, e1), a])  # a rotation taking a to +z
    v = v @ turn.T
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    assert np.allclose(v[0], [0.0, 0.0, 1.0], atol=1e-15)
    return v, f


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
@pytest.mark.parametrize("reflection", ["phong", "blinn"])
def test_closed_form_phong_at_the_pole_of_a_sphere(renderer, shading, reflection):
    """A unit sphere at the origin seen from C = (0, 0, 5); the centre pixel of a 21 x 21
    image looks straight down at the pole P = (0, 0, 1), a vertex of the mesh. There
    N = V = (0, 0, 1). A light at S = (0, 4, 4): S - P = (0, 4, 3), d = 5,
    L = (0, 0.8, 0.6), N.L = 0.6; R = 2(0.6)N - L = (0, -0.8, 0.6), R.V = 0.6;
    H = (L + V)/|L + V| = (0, 0.8, 1.6)/sqrt(3.2), N.H = sqrt(0.8). With n = 4:
    (R.V)^n = 0.1296, (N.H)^n = 0.64; fatt = 1/(1 + 0.2 d + 0.1 d^2) = 1/4.5."""
    v, f = pole_up_sphere()
    ka, kd, ks = np.array([0.1, 0.2, 0.3]), np.array([0.5, 0.4, 0.3]), np.array([0.8, 0.7, 0.6])
    Ia, I0 = np.array([0.5, 0.5, 0.5]), np.array([1.0, 0.9, 0.8])
    mesh = glshade.Mesh(v, f, glshade.Material(ka, kd, ks, 4.0), normals=v)
    camera = glshade.Camera.look_at([0, 0, 5.0], [0, 0, 0], [0, 1, 0], 1.0, 1.0, 1.0, 21, 21)
    scene = glshade.Scene(
        mesh=mesh, camera=camera, lights=[glshade.PointLight([0, 4.0, 4.0], I0)], Ia=Ia
    )
    specular = 0.64 if reflection == "blinn" else 0.1296
    want = ka * Ia + I0 / 4.5 * (kd * 0.6 + ks * specular)
    for render in (renderer.render, glshade.render_reference):  # the GPU and the CPU
        image = render(
            scene,
            shading=shading,
            reflection=reflection,
            attenuation="quadratic",
            attenuation_coeffs=(1.0, 0.2, 0.1),
        )
        assert image.mask[10, 10]
        np.testing.assert_allclose(image.depth[10, 10], 4.0, rtol=1e-6)
        np.testing.assert_allclose(image.color[10, 10], want, atol=2e-6)


def _ramp_scene(camera):
    """A plane whose per-vertex ka is linear in world x: ka(P) = 0.1 + 0.2 (x + 2)."""
    v, f = grid_plane(n=1)
    ka = np.repeat((0.1 + 0.2 * (v[:, 0:1] + 2.0)), 3, axis=1)
    mesh = glshade.Mesh(v, f, glshade.Material(ka=ka, kd=0.0, ks=0.0))
    return glshade.Scene(mesh=mesh, camera=camera, Ia=(1.0, 1.0, 1.0))


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_interpolation_is_perspective_correct_by_default(renderer, shading):
    camera = oblique_camera()
    image = renderer.render(_ramp_scene(camera), shading=shading, terms="ambient")
    P = pixel_rays_to_plane(camera)
    inside = (np.abs(P[..., 0]) < 1.95) & (np.abs(P[..., 1]) < 1.95)
    want = 0.1 + 0.2 * (P[..., 0] + 2.0)
    assert np.abs(image.color[..., 0] - want)[inside].max() < 1e-5
    screen = renderer.render(
        _ramp_scene(camera), shading=shading, terms="ambient", interpolation="screen"
    )
    assert np.abs(screen.color[..., 0] - want)[inside].max() > 1e-2  # visibly different


def test_background_mask_and_depth(renderer):
    camera = glshade.Camera.look_at([0, 0, 5], [0, 0, 0], [0, 1, 0], 1.0, 1.0, 1.0, 20, 30)
    tri = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0, 0.5, 0]])
    scene = glshade.Scene(mesh=glshade.Mesh(tri, [[0, 1, 2]]), camera=camera, bC=(0.25, 0.5, 0.75))
    image = renderer.render(scene)
    assert 0 < image.mask.sum() < image.mask.size
    np.testing.assert_array_equal(
        image.color[~image.mask],
        np.tile([0.25, 0.5, 0.75], ((~image.mask).sum(), 1)).astype(np.float32),
    )
    assert np.all(image.depth[~image.mask] == 0) and np.all(image.depth[image.mask] > 0)
    empty = glshade.Scene(
        mesh=glshade.Mesh(np.zeros((0, 3)), np.zeros((0, 3), int)),
        camera=camera,
        bC=(0.25, 0.5, 0.75),
    )
    e = renderer.render(empty)
    assert not e.mask.any() and np.all(e.color == image.color[0, 0])


def test_colours_above_one_are_kept_and_8_bit_clamps(renderer):
    v, f = grid_plane(n=2)
    camera = glshade.Camera.look_at([0, 0, 3], [0, 0, 0], [0, 1, 0], 1.0, 1.0, 1.0, 16, 16)
    lights = [glshade.PointLight([0, 0, 2], [3.0, 3.0, 3.0]) for _ in range(4)]
    scene = glshade.Scene(mesh=glshade.Mesh(v, f), camera=camera, lights=lights)
    image = renderer.render(scene)
    assert image.color.max() > 5.0
    u8 = image.to_uint8()
    assert u8.dtype == np.uint8 and u8[image.mask].min() == 255


def test_zero_lights_is_ambient_only(renderer):
    v, f = grid_plane(n=2)
    camera = glshade.Camera.look_at([0, 0, 3], [0, 0, 0], [0, 1, 0], 1.0, 1.0, 1.0, 16, 16)
    scene = glshade.Scene(
        mesh=glshade.Mesh(v, f, glshade.Material(ka=(0.2, 0.3, 0.4))),
        camera=camera,
        Ia=(0.5, 0.5, 0.5),
    )
    for shading in ("flat", "gouraud", "phong"):
        image = renderer.render(scene, shading=shading)
        np.testing.assert_allclose(
            image.color[image.mask], [[0.1, 0.15, 0.2]] * image.mask.sum(), atol=1e-7
        )


def test_painter_and_depth_buffer_agree_on_separated_layers(renderer):
    camera = glshade.Camera.look_at([0, 0, 5], [0, 0, 0], [0, 1, 0], 1.0, 1.0, 1.0, 32, 32)
    near = np.array([[-0.5, -0.5, 1.0], [0.5, -0.5, 1.0], [0, 0.5, 1.0]])
    far = np.array([[-1.5, -1.5, -1.0], [1.5, -1.5, -1.0], [0, 1.5, -1.0]])
    ka = np.repeat([[1.0, 0, 0]] * 3 + [[0, 0, 1.0]] * 3, 1, axis=0)
    for order in ([[0, 1, 2], [3, 4, 5]], [[3, 4, 5], [0, 1, 2]]):  # both draw orders
        mesh = glshade.Mesh(np.concatenate([near, far]), order, glshade.Material(ka=ka))
        scene = glshade.Scene(mesh=mesh, camera=camera)
        a = renderer.render(scene, terms="ambient", visibility="depth")
        b = renderer.render(scene, terms="ambient", visibility="painter")
        np.testing.assert_array_equal(a.color, b.color)
        assert a.color[16, 16, 0] == 1.0  # the near (red) triangle in front
        np.testing.assert_allclose(a.depth[16, 16], 4.0, rtol=1e-6)


def test_renderer_reuses_buffers_across_cameras_lights_and_meshes(renderer):
    v, f = grid_plane(n=3)
    mesh = glshade.Mesh(v, f)
    other = glshade.Mesh(v * 0.5, f)
    c1 = oblique_camera()
    c2 = glshade.Camera.look_at([0, 0, 4], [0, 0, 0], [0, 1, 0], 1.0, 1.0, 1.0, 40, 40)
    s1 = glshade.Scene(mesh=mesh, camera=c1, lights=[glshade.PointLight([0, 0, 1])])
    first = renderer.render(s1)
    n_buffers = len(renderer._meshes)
    for camera in (c1, c2):
        for light in ([1, 0, 1], [0, 1, 2]):
            renderer.render(s1.replace(camera=camera, lights=[glshade.PointLight(light)]))
    assert len(renderer._meshes) == n_buffers  # no new upload for new cameras or lights
    renderer.render(s1.replace(mesh=other))
    again = renderer.render(s1)
    np.testing.assert_array_equal(first.color, again.color)


@pytest.mark.parametrize("offset", [1e6, 1e7])
def test_far_from_the_origin_renders_the_same(renderer, offset):
    base = glshade.demo_scene(64, 64)
    shift = np.array([offset, -offset, 0.5 * offset])

    def moved(s):
        c = base.camera
        camera = glshade.Camera(c.position + s, c.rotation, c.fx, c.fy, c.cx, c.cy, c.rows, c.cols)
        lights = [glshade.PointLight(li.position + s, li.intensity) for li in base.lights]
        mesh = glshade.Mesh(base.mesh.vertices + s, base.mesh.faces, base.mesh.material)
        return base.replace(mesh=mesh, camera=camera, lights=lights)

    for shading in ("gouraud", "phong"):
        a = renderer.render(base, shading=shading).to_uint8().astype(int)
        b = renderer.render(moved(shift), shading=shading).to_uint8().astype(int)
        assert np.abs(a - b).max() <= 1


def test_resolution_beyond_the_context_limit_is_named(renderer):
    camera = glshade.Camera.look_at(
        [0, 0, 5], [0, 0, 0], [0, 1, 0], 1, 1, 1, 8, renderer.max_size + 1
    )
    scene = glshade.Scene(mesh=glshade.Mesh(np.eye(3), [[0, 1, 2]]), camera=camera)
    with pytest.raises(ValueError, match=f"N: .*limit of {renderer.max_size}"):
        renderer.render(scene)


def test_classic_depth_buffer_path_renders_the_same(renderer):
    """Where glClipControl is missing the Renderer falls back to a 24-bit depth buffer."""
    scene = glshade.demo_scene(64, 80)
    with glshade.Renderer(reversed_z=False) as classic:
        assert not classic.reversed_z
        for shading in ("flat", "gouraud", "phong"):
            a, b = renderer.render(scene, shading=shading), classic.render(scene, shading=shading)
            np.testing.assert_array_equal(a.mask, b.mask)
            assert np.abs(a.color - b.color).max() < 1e-6
    renderer.make_current()


def test_render_into_a_previous_result(renderer):
    a = glshade.demo_scene(40, 56)
    b = a.replace(lights=[glshade.PointLight([3.0, -3.0, 0.0])])
    image = renderer.render(a)
    before = image.color.copy()
    again = renderer.render(b, out=image)
    assert again is image and not np.array_equal(image.color, before)
    fresh = renderer.render(b)
    np.testing.assert_array_equal(image.color, fresh.color)
    np.testing.assert_array_equal(image.mask, fresh.mask)
    np.testing.assert_array_equal(image.depth, fresh.depth)
    u = renderer.render_uint8(a)
    v = renderer.render_uint8(b, out=u)
    assert v is u  # the same array: C-contiguous, no view
    np.testing.assert_array_equal(v, fresh.to_uint8())
    with pytest.raises(ValueError, match="out:"):
        renderer.render(glshade.demo_scene(24, 24), out=image)
