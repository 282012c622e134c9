"""The orthographic camera (SPEC section 15) and lens distortion (SPEC section 16), on
both renderers: closed-form projections, an object's size under a parallel projection,
parity, and OpenCV's distortion against cv2.projectPoints."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

import glshade
from glshade import camera as cam
from glshade.bop import render_frame
from glshade.demo import icosphere
from glshade.distortion import distortion_map
from glshade.reference.render import render_reference
from glshade.testing import assert_parity

LIGHTS = {
    "point": glshade.PointLight([2.0, -3.0, 2.0], [1.0, 1.0, 1.0]),
    "sun": glshade.DirectionalLight([-1.0, 1.0, -1.0], [1.0, 1.0, 1.0]),
    "spot": glshade.SpotLight([1.0, -3.0, 2.0], [-0.3, 1.0, -0.6], 20.0, 35.0, [1.0, 1.0, 1.0]),
}
MATERIAL = glshade.Material((0.2, 0.2, 0.2), (0.6, 0.5, 0.4), (0.8, 0.8, 0.8), 20.0)


def ball_scene(camera: glshade.Camera, light: str = "point", centre=(0.0, 0.0, 0.0), r=1.0):
    v, f = icosphere(3)
    mesh = glshade.Mesh(v * r + np.asarray(centre), f, MATERIAL)
    return glshade.Scene(mesh=mesh, camera=camera, lights=[LIGHTS[light]], Ia=(0.3, 0.3, 0.3))


def test_orthographic_clip_matrix_is_glortho():
    left, right, bottom, top, near, far = -2.0, 3.0, -1.0, 4.0, 0.5, 9.0
    m = cam.orthographic_clip_matrix(left, right, bottom, top, near, far)
    # glOrtho's corners: (left, bottom, -near) to NDC (-1, -1, -1), (right, top, -far) to 1
    assert np.allclose(m @ [left, bottom, -near, 1.0], [-1, -1, -1, 1], atol=1e-15)
    assert np.allclose(m @ [right, top, -far, 1.0], [1, 1, 1, 1], atol=1e-15)
    assert m.dtype == np.float64 and np.array_equal(m[3], [0, 0, 0, 1])
    for name, args in (("right", (1, 1, 0, 1, 1, 2)), ("far", (0, 1, 0, 1, 2, 2))):
        with pytest.raises(ValueError, match=name):
            cam.orthographic_clip_matrix(*args)


def test_orthographic_projection_in_closed_form():
    # C on -y looking at the origin, z up: x right, y up in the image; W = 4, H = 3 units
    camera = glshade.Camera.orthographic([0, -6, 0], [0, 0, 0], [0, 0, 1], 3.0, 4.0, 60, 80)
    P = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [-2.0, -40.0, 1.5], [2.0, 5.0, -1.5]])
    col_row = cam.project(cam.world_to_camera(P, camera), camera)
    # col = N/2 + x N/W, row = M/2 - z M/H, whatever the depth (P's y)
    expected = np.stack([40 + P[:, 0] * 20, 30 - P[:, 2] * 20], axis=1)
    assert np.abs(col_row - expected).max() < 1e-12
    # the clip matrix the renderers draw with lands them on the same pixels
    near, far = 0.1, 100.0
    clip = np.c_[P, np.ones(4)] @ cam.clip_from_world(camera, np.zeros(3), near, far).T
    window = (clip[:, :2] / clip[:, 3:] + 1.0) * [40, 30]
    assert np.abs(window - np.stack([expected[:, 0], 60 - expected[:, 1]], 1)).max() < 1e-9


def test_a_ball_keeps_its_image_size_whatever_its_distance(renderer):
    sizes, perspective = [], []
    for distance in (3.0, 10.0, 50.0, 400.0):
        C = [0.0, -distance, 0.0]
        ortho = glshade.Camera.orthographic(C, [0, 0, 0], [0, 0, 1], 3.0, 4.0, 60, 80)
        mask = renderer.render(ball_scene(ortho)).mask
        rows, cols = np.nonzero(mask)
        sizes.append((np.ptp(rows) + 1, np.ptp(cols) + 1, mask.sum()))
        pinhole = glshade.Camera.look_at(C, [0, 0, 0], [0, 0, 1], 2.0, 1.0, 1.0, 60, 80)
        perspective.append(renderer.render(ball_scene(pinhole)).mask.sum())
    sizes = np.array(sizes)
    # diameter 2 units at 20 px a unit: 40 px across, within 1 px at every distance
    assert np.all(np.abs(sizes[:, :2] - 40) <= 1), sizes
    assert np.ptp(sizes[:, 0]) <= 1 and np.ptp(sizes[:, 1]) <= 1
    assert perspective[0] > 10 * perspective[-1]  # a pinhole's image shrinks, as it must


@pytest.mark.parametrize("light", sorted(LIGHTS))
@pytest.mark.parametrize("shading", ["gouraud", "phong", "flat"])
def test_orthographic_parity(renderer, shading, light):
    camera = glshade.Camera.orthographic([1, -6, 2], [0, 0, 0], [0, 0, 1], 3.0, 4.0, 48, 64)
    result = assert_parity(ball_scene(camera, light), renderer=renderer, shading=shading)
    assert result.covered > 500


def test_orthographic_depth_is_the_distance_along_the_view(renderer):
    camera = glshade.Camera.orthographic([0, -7, 0], [0, 0, 0], [0, 0, 1], 3.0, 4.0, 48, 64)
    scene = ball_scene(camera, r=1.0)
    for image in (renderer.render(scene), render_reference(scene)):
        # the ball's front pole is 6 from C along the view; the rim's depth is 7
        assert abs(image.depth[image.mask].min() - 6.0) < 0.01
        assert image.depth[image.mask].max() <= 7.0 + 1e-5
        assert abs(image.mask.sum() - np.pi * 16**2) < 30  # 16 px a unit: radius 16 px


def test_orthographic_viewer_is_at_infinity(renderer):
    # a square facing the camera, lit by a sun along the view: V = -z everywhere, so the
    # highlight (R.V)^n is the same at every pixel; a pinhole's V varies across it
    square = glshade.Mesh(
        [[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], [[0, 1, 2], [0, 2, 3]], MATERIAL
    )
    sun = glshade.DirectionalLight([0.2, 1.0, 0.1], [1.0, 1.0, 1.0])
    ortho = glshade.Camera.orthographic([0, -3, 0], [0, 0, 0], [0, 0, 1], 3.0, 3.0, 40, 40)
    pinhole = glshade.Camera.look_at([0, -3, 0], [0, 0, 0], [0, 0, 1], 1.0, 1.0, 1.0, 40, 40)
    spread = []
    for camera in (ortho, pinhole):
        scene = glshade.Scene(mesh=square, camera=camera, lights=[sun], Ia=(0, 0, 0))
        image = renderer.render(scene, shading="phong", terms="specular")
        spread.append(np.ptp(image.color[image.mask]))
    assert spread[0] < 1e-5 < 1e-2 < spread[1], spread


def test_orthographic_camera_refusals():
    camera = glshade.Camera.orthographic([0, -6, 0], [0, 0, 0], [0, 0, 1], 3.0, 4.0, 60, 80)
    with pytest.raises(ValueError, match="camera: an orthographic camera has no pinhole"):
        camera.opencv()
    with pytest.raises(ValueError, match="camera: preset 'seed'"):
        render_reference(ball_scene(camera), preset="seed")
    with pytest.raises(ValueError, match="camera: BOP's camera is a pinhole"):
        render_frame(None, ball_scene(camera))
    with pytest.raises(ValueError, match="^W:"):
        glshade.Camera.orthographic([0, -6, 0], [0, 0, 0], [0, 0, 1], 3.0, 0.0, 60, 80)
    with pytest.raises(ValueError, match="projection"):
        glshade.Camera([0, 0, 0], np.diag([1.0, 1, -1]), 1, 1, 1, 1, 2, 2, projection="fish")
    assert camera.with_resolution(30, 40).projection == "orthographic"


# -- lens distortion (SPEC section 16) ---------------------------------------------------

K_CV = np.array([[300.0, 0.0, 79.5], [0.0, 300.0, 59.5], [0.0, 0.0, 1.0]])
DIST = np.array([-0.3, 0.1, 0.001, -0.002, 0.0])
T_CV = np.array([0.1, 0.06, 0.6])  # the ball off-centre, where the distortion is strong
RADIUS = 0.05


def distorted_scene(dist=DIST) -> glshade.Scene:
    camera = glshade.Camera.from_opencv(K_CV, np.eye(3), T_CV, 120, 160, dist=dist)
    return ball_scene(camera, r=RADIUS)


def distance_to_mask(mask: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Each OpenCV pixel point's distance to the nearest covered pixel's square."""
    rows, cols = np.nonzero(mask)
    dx = np.maximum(np.abs(uv[:, :1] - cols) - 0.5, 0.0)
    dy = np.maximum(np.abs(uv[:, 1:] - rows) - 0.5, 0.0)
    return np.hypot(dx, dy).min(axis=1)


def silhouette_vertices() -> np.ndarray:
    """The ball's vertices whose normal is within 20 degrees of perpendicular to the ray."""
    v, _ = icosphere(3)
    centre = -T_CV  # R = I: the camera centre
    ray = v * RADIUS - centre
    cos = np.abs(np.einsum("ij,ij->i", v, ray / np.linalg.norm(ray, axis=1, keepdims=True)))
    return v[cos < np.sin(np.radians(20))] * RADIUS


def test_distort_and_undistort_are_opencvs():
    rng = np.random.default_rng(5)
    X = rng.normal(size=(400, 3)) * 0.2 + [0, 0, 2]
    camera = glshade.Camera.from_opencv(K_CV, np.eye(3), (0, 0, 0), 120, 160, dist=DIST)
    uv, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), K_CV, DIST)
    col_row = cam.project(cam.world_to_camera(X, camera), camera)
    assert np.abs(col_row - 0.5 - uv.reshape(-1, 2)).max() < 1e-9
    xd, yd = cam.distort(X[:, 0] / X[:, 2], X[:, 1] / X[:, 2], DIST)
    x, y, ok = cam.undistort(xd, yd, DIST)
    assert ok.all() and np.abs(x - X[:, 0] / X[:, 2]).max() < 1e-10
    cv = cv2.undistortPoints(np.c_[xd, yd][:, None], np.eye(3), DIST).reshape(-1, 2)
    assert np.abs(cv - np.c_[x, y]).max() < 1e-4  # cv2's own stops after 5 steps


def test_distorted_vertices_land_in_the_mask_on_both_renderers(renderer):
    scene = distorted_scene()
    points = silhouette_vertices()
    assert len(points) > 100
    uv, _ = cv2.projectPoints(points, np.zeros(3), T_CV, K_CV, DIST)
    uv_plain, _ = cv2.projectPoints(points, np.zeros(3), T_CV, K_CV, None)
    for image in (renderer.render(scene), render_reference(scene)):
        d = distance_to_mask(image.mask, uv.reshape(-1, 2))
        assert np.mean(d <= 0.5) >= 0.99 and d.max() < 1.0, (np.mean(d <= 0.5), d.max())
        # the same vertices without the distortion miss the mask: the test has teeth
        assert np.mean(distance_to_mask(image.mask, uv_plain.reshape(-1, 2)) <= 0.5) < 0.95
        assert image.info["distortion"]["unconverged"] == 0


@pytest.mark.parametrize("shading", ["gouraud", "phong", "flat"])
def test_distortion_parity(renderer, shading):
    result = assert_parity(
        distorted_scene(), renderer=renderer, shading=shading, outputs=("object_id", "normals")
    )
    assert result.covered > 1000


def test_distorted_outputs_are_nearest_samples(renderer):
    image = renderer.render(distorted_scene(), outputs=("object_id", "normals"))
    assert image.color.shape == (120, 160, 3)
    assert set(np.unique(image.object_id)) == {-1, 0}
    assert np.array_equal(image.object_id == 0, image.mask)
    length = np.linalg.norm(image.normals, axis=2)
    assert np.allclose(length[image.mask], 1.0, atol=1e-5) and np.all(length[~image.mask] == 0)
    assert image.info["distortion"]["render_size"][0] > 120  # the margin
    # colour is bilinear: pixels just off the mask blend the ball with the background
    scene = distorted_scene()
    blended = ~image.mask & np.any(image.color != scene.bC.astype(np.float32), axis=2)
    assert blended.sum() > 20
    plain = renderer.render(scene)
    assert np.array_equal(renderer.render_uint8(distorted_scene()), plain.to_uint8())
    with pytest.raises(ValueError, match="^out:"):
        renderer.render(distorted_scene(), out=plain)
    # MSAA: colour resolved in the undistorted render, object_id from its pixel centres
    msaa = renderer.render(scene, samples=4, outputs=("object_id",))
    assert np.array_equal(msaa.object_id, image.object_id)
    assert msaa.mask[image.mask].all() and msaa.mask.sum() > image.mask.sum()


def test_zero_distortion_is_the_plain_camera(renderer):
    plain = glshade.Camera.from_opencv(K_CV, np.eye(3), T_CV, 120, 160)
    zero = glshade.Camera.from_opencv(K_CV, np.eye(3), T_CV, 120, 160, dist=np.zeros((1, 5)))
    assert zero.dist is None
    a = renderer.render(ball_scene(plain, r=RADIUS))
    b = renderer.render(ball_scene(zero, r=RADIUS))
    assert np.array_equal(a.color, b.color) and "distortion" not in a.info


def test_bad_distortion_is_named():
    for bad in ((0.1, 0.2), "abc", (np.nan, 0, 0, 0, 0)):
        with pytest.raises(ValueError, match="^dist:"):
            glshade.Camera.from_opencv(K_CV, np.eye(3), T_CV, 120, 160, dist=bad)
    with pytest.raises(ValueError, match="^dist: lens distortion is a pinhole"):
        glshade.Camera([0, 0, 0], np.diag([1.0, 1, -1]), 1, 1, 1, 1, 2, 2, None, None,
                       "orthographic", DIST)  # fmt: skip
    with pytest.raises(ValueError, match="camera: BOP's cam_K has no lens distortion"):
        render_frame(None, distorted_scene())


def test_strong_distortion(renderer, monkeypatch):
    # k1 = -8: r (1 - 8 r^2) peaks at r = 0.2, so the corners' centres (r' = 0.33) have no
    # undistorted point: they are background, counted, on both renderers alike
    scene = distorted_scene(dist=(-8.0, 0, 0, 0, 0))
    a, b = renderer.render(scene), render_reference(scene)
    lost = a.info["distortion"]["unconverged"]
    assert lost > 100 and lost == b.info["distortion"]["unconverged"]
    dmap = distortion_map(scene.camera)
    assert np.all(a.color[~dmap.valid] == scene.bC.astype(np.float32))
    assert not a.mask[~dmap.valid].any() and dmap.valid[60, 80]
    import glshade.distortion

    monkeypatch.setattr(glshade.distortion, "MAX_GROWTH", 1.0)
    with pytest.raises(ValueError, match="^dist: the undistorted view needs"):
        distortion_map(distorted_scene(dist=(-0.5, 0, 0, 0, 0)).camera)


# -- in the batch manifest ----------------------------------------------------------------


def test_batch_orthographic_and_distorted_views(tmp_path, renderer):
    from PIL import Image as PILImage

    from glshade.batch import parse_job, run_batch
    from glshade.batch.worker import frame_scene, load_job

    job = {
        "id": "cams",
        "scene": "demo",
        "size": [48, 64],
        "output": "out/{view}",
        "formats": ["png", "mask"],
        "cameras": [
            {"C": [0, -6, 1], "K": [0, 0, 0], "u": [0, 0, 1], "orthographic": True, "H": 3, "W": 4},
            {"K": K_CV.tolist(), "R": np.eye(3).tolist(), "t": [0, 0, 5], "dist": DIST.tolist()},
        ],
    }
    manifest = tmp_path / "jobs.jsonl"
    manifest.write_text(json.dumps(job) + "\n")
    summary = run_batch(manifest, workers=1, progress=False)
    assert summary.done == 2 and not summary.failed_jobs
    parsed = parse_job(job, 0, manifest=manifest)
    loaded = load_job(parsed.source, {})
    lines = (tmp_path / "out" / "cameras.jsonl").read_text().splitlines()
    scenes = [frame_scene(loaded.scene, parsed.source, parsed.views[v], loaded) for v in (0, 1)]
    for v, scene in enumerate(scenes):
        mask = np.asarray(PILImage.open(tmp_path / "out" / f"{v}.mask.png")) > 0
        assert mask.any() and np.array_equal(mask, renderer.render(scene).mask)
    assert scenes[0].camera.projection == "orthographic" and scenes[0].camera.fx == 16.0
    assert scenes[1].camera.dist == tuple(DIST)
    by_view = {r["view"]: r for r in map(json.loads, lines)}
    assert by_view[0]["K"] is None and by_view[0]["projection"] == "orthographic"
    assert by_view[0]["pixels_per_unit"] == [16.0, 16.0]
    assert by_view[0]["principal_point"] == [31.5, 23.5]
    assert by_view[1]["dist"] == DIST.tolist() and "projection" not in by_view[1]
    for bad, message in (
        ({"orthographic": False, "C": [0, -6, 1], "K": [0, 0, 0]}, r"^cameras\[0\]\.orthographic"),
        ({"orthographic": True, "C": [0, -6, 1], "K": [0, 0, 0], "H": 3}, r"^cameras\[0\]\.W: mi"),
        ({"C": [0, -6, 1], "K": [0, 0, 0], "dist": [0, 0, 0, 0, 0]}, r"^cameras\[0\]\.dist: not"),
    ):
        with pytest.raises(ValueError, match=message):
            parse_job({**job, "cameras": [bad]}, 0)
    for view, message in ((job["cameras"][0], "orthographic"), (job["cameras"][1], "distortion")):
        with pytest.raises(ValueError, match=message):
            parse_job({**job, "layout": "bop", "formats": None, "cameras": [view]}, 0)


def test_cli_ortho(tmp_path, renderer):
    from PIL import Image as PILImage

    from glshade.cli import main

    out = tmp_path / "top.png"
    args = ["render", "demo", "-o", str(out), "--size", "48", "64", "--camera"]
    args += ["0", "-6", "0", "0", "0", "0", "0", "0", "1", "--ortho", "3"]
    assert main(args) == 0
    camera = glshade.Camera.orthographic([0, -6, 0], [0, 0, 0], [0, 0, 1], 3.0, 4.0, 48, 64)
    scene = glshade.demo.demo_scene(48, 64)
    from glshade.compose import make_scene

    want = make_scene(list(scene.items), camera, list(scene.lights), scene.Ia, scene.bC)
    expected = renderer.render(want).to_uint8()
    assert np.array_equal(np.asarray(PILImage.open(out)), expected)
    assert main(["render", "demo", "-o", str(out), "--ortho", "-1"]) == 2


def test_orthographic_culling_and_probe(renderer):
    from glshade.notebook import probe

    # the near plane through the ball's centre: view rays start inside it and meet its
    # far half from within, so "auto" must not cull (it would for a camera outside)
    cut = glshade.Camera.orthographic([0, -6, 0], [0, 0, 0], [0, 0, 1], 3.0, 4.0, 48, 64, 6.0)
    scene = ball_scene(cut)
    auto, none = renderer.render(scene), renderer.render(scene, cull="none")
    assert auto.mask.sum() > 700 and np.array_equal(auto.color, none.color)
    assert abs(auto.depth[auto.mask].max() - 7.0) < 0.01  # the far pole, faceted
    # the same holds for a pinhole camera whose near plane cuts the ball (it culled: 0 px)
    pinhole = glshade.Camera.look_at([0, -6, 0], [0, 0, 0], [0, 0, 1], 2, 1, 1, 48, 64, 6.0)
    auto = renderer.render(ball_scene(pinhole))
    assert auto.mask.sum() > 700
    assert np.array_equal(auto.color, renderer.render(ball_scene(pinhole), cull="none").color)
    # probe takes the equation apart with the viewer at infinity: V = -z
    camera = glshade.Camera.orthographic([1, -6, 2], [0, 0, 0], [0, 0, 1], 3.0, 4.0, 48, 64)
    p = probe(ball_scene(camera), 24, 32, quiet=True)
    assert p.covered and np.allclose(p.V, -camera.rotation[2], atol=1e-12)
    assert np.allclose(sum(p.terms.values()), p.color, atol=1e-5)


def pyrender_orthographic_scene():
    """A pyrender scene of a ball and a box farther away, under an OrthographicCamera of
    4 x 3 world units, and its two mesh nodes."""
    import pyrender
    import trimesh

    ps = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 1.0], ambient_light=[0.2, 0.2, 0.2])
    ball = pyrender.Mesh.from_trimesh(trimesh.creation.icosphere(3))
    box = pyrender.Mesh.from_trimesh(trimesh.creation.box((1.0, 1.0, 1.0)))
    box_pose = trimesh.transformations.rotation_matrix(0.6, [0.3, 1.0, 0.2])
    box_pose[:3, 3] = (1.8, 0.3, -2.0)  # farther than the ball: no perspective shrinks it
    nodes = [ps.add(ball, name="ball"), ps.add(box, name="box", pose=box_pose)]
    pose = np.eye(4)
    pose[:3, 3] = (0.4, 0.2, 6.0)  # looking down -z
    ps.add(pyrender.OrthographicCamera(xmag=2.0, ymag=1.5, znear=1.0, zfar=20.0), pose=pose)
    return ps, nodes


def pyrender_masks(renderer, ps, nodes, rows, cols):
    """Per mesh node: (pyrender's mask, glshade's mask) of the scene at rows x cols."""
    import pyrender

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
    from pyrender_peer import PyrenderPeer

    with pytest.warns(glshade.UnrenderedWarning):
        scene = glshade.from_pyrender(ps, size=(rows, cols))
    assert scene.camera.projection == "orthographic" and scene.camera.fx == cols / 4.0
    ours = renderer.render(scene, outputs=("object_id",))
    peer = PyrenderPeer(multisample=False)
    try:
        seg_map = {node: (50 * (k + 1),) * 3 for k, node in enumerate(nodes)}
        seg, _ = peer.render(ps, rows, cols, flags=pyrender.RenderFlags.SEG, seg_node_map=seg_map)
    finally:
        peer.release()
    renderer.make_current()
    names = [o.name for o in scene.items]
    return {
        node.name: (seg[:, :, 0] == 50 * (k + 1), ours.object_id == names.index(node.name))
        for k, node in enumerate(nodes)
    }


def test_pyrenders_orthographic_camera(renderer):
    # pyrender's own image of an orthographic view: its masks are glshade's. (Its depth is
    # not compared: pyrender 0.1.45 linearises every depth buffer as a perspective one's.)
    ps, nodes = pyrender_orthographic_scene()
    for name, (theirs, mine) in pyrender_masks(renderer, ps, nodes, 90, 120).items():
        assert theirs.sum() > 300
        assert (mine & theirs).sum() / (mine | theirs).sum() >= 0.98, name
