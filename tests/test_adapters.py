"""Other libraries' meshes and scenes (glshade.adapters): trimesh meshes and scenes,
open3d meshes and pyrender scenes go into make_scene, Object, load_scene and
from_pyrender, and a pyrender scene renders with pyrender's geometry."""

from __future__ import annotations

import importlib.util
import os
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image as PILImage

import glshade
from glshade.adapters import from_trimesh, pyrender_parts

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))

from pyrender_peer import PyrenderPeer  # noqa: E402

from .test_pyrender import silhouette  # noqa: E402


def test_make_scene_takes_a_trimesh_mesh_and_renders():
    scene = glshade.make_scene(trimesh.creation.icosphere(), size=(48, 64))
    image = glshade.render_reference(scene)
    assert image.mask.sum() > 300
    np.testing.assert_allclose(scene.items[0].material.kd, 0.75 * 0.8)  # the files' grey


def test_object_and_mesh_from_trimesh_take_vertex_colours():
    tm = trimesh.creation.box()
    colours = np.tile([255, 0, 0, 255], (len(tm.vertices), 1)).astype(np.uint8)
    tm.visual = trimesh.visual.ColorVisuals(tm, vertex_colors=colours)
    mesh = glshade.Mesh.from_trimesh(tm)
    np.testing.assert_allclose(mesh.material.ka[0], (0.5, 0, 0))
    np.testing.assert_allclose(mesh.material.kd[0], (0.75, 0, 0))
    np.testing.assert_allclose(mesh.material.ks[0], (1.0, 0, 0))
    obj = glshade.Object(tm, name="box")
    assert isinstance(obj.mesh, glshade.Mesh) and obj.mesh.material.per_vertex
    with pytest.raises(ValueError, match="trimesh.Trimesh"):
        glshade.Mesh.from_trimesh("box.obj")


def test_trimesh_texture_becomes_a_glshade_texture():
    tm = trimesh.creation.box()
    uv = np.random.default_rng(0).random((len(tm.vertices), 2))
    image = np.zeros((2, 4, 3), np.uint8)
    image[:, :, 1] = 255
    tm.visual = trimesh.visual.TextureVisuals(uv=uv, image=PILImage.fromarray(image))
    mesh = from_trimesh(tm)
    np.testing.assert_allclose(mesh.uv, uv)
    assert mesh.material.kd_map is not None and mesh.material.kd_map.size == (2, 4)
    np.testing.assert_allclose(mesh.material.kd_map.image[0, 0], (0, 1, 0))
    np.testing.assert_allclose(mesh.material.kd, 0.75)
    pbr = trimesh.visual.material.PBRMaterial(
        baseColorFactor=[255, 128, 0, 255], baseColorTexture=PILImage.fromarray(image),
        normalTexture=PILImage.fromarray(image),
    )  # fmt: skip
    tm.visual = trimesh.visual.TextureVisuals(uv=uv, material=pbr)
    with pytest.warns(glshade.UnrenderedWarning, match="normalTexture"):
        mesh = from_trimesh(tm)
    np.testing.assert_allclose(mesh.material.ks, (1.0, 128 / 255, 0.0))


def test_only_a_trimesh_meshs_own_normals_are_kept():
    tm = trimesh.creation.icosphere(2)
    assert from_trimesh(tm).normals is None
    _ = tm.vertex_normals  # trimesh computes and caches its own on access
    assert from_trimesh(tm).normals is None
    flat = np.tile([0.0, 0.0, 1.0], (len(tm.vertices), 1))
    given = trimesh.Trimesh(tm.vertices, tm.faces, vertex_normals=flat, process=False)
    np.testing.assert_allclose(from_trimesh(given).normals, flat)


def test_make_scene_and_load_scene_take_a_trimesh_scene():
    ts = trimesh.Scene()
    ts.add_geometry(
        trimesh.creation.box(), node_name="box",
        transform=trimesh.transformations.translation_matrix([3.0, 0, 0]),
    )  # fmt: skip
    ts.add_geometry(
        trimesh.creation.icosphere(), node_name="ball", transform=np.diag([2, 2, 2, 1.0])
    )
    scene = glshade.make_scene(ts, size=(48, 64))
    by_name = {o.name: o for o in scene.items}
    assert set(by_name) == {"box", "ball"}
    np.testing.assert_allclose(by_name["box"].pose[:3, 3], (3, 0, 0))
    assert by_name["ball"].allow_scale and not by_name["box"].allow_scale
    np.testing.assert_allclose(scene.bounds, [[-2, -2, -2], [3.5, 2, 2]], atol=1e-9)
    image = glshade.render_reference(scene, outputs="object_id")
    assert set(np.unique(image.object_id)) == {-1, 0, 1}
    loaded = glshade.load_scene(ts, kd=(0.1, 0.2, 0.3), size=(48, 64))
    np.testing.assert_allclose(loaded.items[0].material.kd, (0.1, 0.2, 0.3))


@pytest.mark.skipif(
    importlib.util.find_spec("open3d") is None and not os.environ.get("CI"),
    reason="open3d is not installed (glshade[test] installs it; in CI its absence fails)",
)
def test_open3d_triangle_mesh():
    import open3d as o3d

    m = o3d.geometry.TriangleMesh.create_box()
    m.paint_uniform_color([0.0, 0.0, 1.0])
    scene = glshade.make_scene(m, size=(32, 32))
    np.testing.assert_allclose(scene.items[0].material.kd[0], (0, 0, 0.75))
    assert scene.items[0].mesh.normals is None  # open3d computes none unless asked
    m.compute_vertex_normals()
    np.testing.assert_allclose(glshade.Object(m).mesh.normals, np.asarray(m.vertex_normals))
    textured = o3d.geometry.TriangleMesh.create_box(create_uv_map=True)
    texels = np.zeros((4, 4, 3), np.uint8)
    texels[..., 0] = 255
    textured.textures = [o3d.geometry.Image(texels)]
    mesh = glshade.make_scene(textured, size=(32, 32)).items[0].mesh
    assert len(mesh.vertices) == 3 * len(np.asarray(textured.triangles))  # split per corner
    np.testing.assert_allclose(mesh.uv, np.asarray(textured.triangle_uvs))
    np.testing.assert_allclose(mesh.material.kd_map.image[0, 0], (1, 0, 0))
    assert glshade.render_reference(glshade.make_scene(textured, size=(32, 32))).mask.any()


# -- pyrender ---------------------------------------------------------------------------


def _look_at_gl(eye, target, up=(0.0, 1.0, 0.0)):
    eye, target, up = (np.asarray(a, float) for a in (eye, target, up))
    z = eye - target
    z /= np.linalg.norm(z)
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    pose[:3, 3] = eye
    return pose


def _pyrender_sphere_and_box(rows, cols):
    import pyrender

    ps = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 1.0], ambient_light=[0.2, 0.2, 0.2])
    red = pyrender.MetallicRoughnessMaterial(baseColorFactor=[1.0, 0.2, 0.2, 1.0],
                                             metallicFactor=0.5)  # fmt: skip
    sphere = pyrender.Mesh.from_trimesh(trimesh.creation.icosphere(4), material=red, smooth=True)
    box = pyrender.Mesh.from_trimesh(trimesh.creation.box((1.2, 1.2, 1.2)), smooth=False)
    nodes = [ps.add(sphere, name="sphere", pose=np.eye(4))]
    box_pose = trimesh.transformations.rotation_matrix(0.5, [0.3, 1.0, 0.2])
    box_pose[:3, 3] = (1.6, 0.2, -0.8)
    nodes.append(ps.add(box, name="box", pose=box_pose))
    camera = pyrender.PerspectiveCamera(yfov=np.radians(45), znear=0.5, zfar=20.0,
                                        aspectRatio=cols / rows)  # fmt: skip
    ps.add(camera, pose=_look_at_gl((1.0, 1.5, 5.0), (0.6, 0.0, -0.3)))
    ps.add(pyrender.DirectionalLight(color=[1.0, 1.0, 1.0], intensity=3.0),
           pose=_look_at_gl((0, 5, 5), (0, 0, 0)))  # fmt: skip
    ps.add(pyrender.PointLight(color=[1.0, 0.5, 0.5], intensity=10.0),
           pose=trimesh.transformations.translation_matrix([2, 2, 2]))  # fmt: skip
    return ps, nodes


def test_from_pyrender_maps_camera_lights_and_materials():
    ps, _ = _pyrender_sphere_and_box(60, 80)
    with pytest.warns(glshade.UnrenderedWarning, match="metallic"):
        scene = glshade.from_pyrender(ps, size=(60, 80))
    assert [o.name for o in scene.items] == ["box", "sphere"]  # by name
    np.testing.assert_allclose(scene.items[1].material.kd, 0.75 * np.array([1.0, 0.2, 0.2]))
    point, sun = sorted(scene.lights, key=lambda light: type(light).__name__, reverse=True)
    assert isinstance(sun, glshade.DirectionalLight) and isinstance(point, glshade.PointLight)
    np.testing.assert_allclose(sun.direction, -np.array([0, 1, 1]) / np.sqrt(2), atol=1e-12)
    np.testing.assert_allclose(sun.intensity, 3.0 / np.pi)
    np.testing.assert_allclose(point.intensity, np.array([1.0, 0.5, 0.5]) * 10 / np.pi)
    np.testing.assert_allclose(point.position, (2, 2, 2))
    np.testing.assert_allclose(scene.Ia, 0.2)
    np.testing.assert_allclose(scene.camera.fy, 30 / np.tan(np.radians(22.5)))
    assert (scene.camera.rows, scene.camera.cols) == (60, 80)
    image = glshade.render_reference(scene)
    assert image.mask.sum() > 500


def test_pyrender_parts_refuse_other_things():
    with pytest.raises(ValueError, match="pyrender.Scene"):
        pyrender_parts(trimesh.Scene())
    ps, _ = _pyrender_sphere_and_box(8, 8)
    with pytest.raises(ValueError, match="from_pyrender"):
        glshade.make_scene(ps)


@pytest.fixture(scope="module")
def peer():
    p = PyrenderPeer(multisample=False)
    yield p
    p.release()


def test_from_pyrender_matches_pyrenders_own_render(renderer, peer):
    import pyrender

    rows, cols = 120, 160
    ps, nodes = _pyrender_sphere_and_box(rows, cols)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", glshade.UnrenderedWarning)
        scene = glshade.from_pyrender(ps, size=(rows, cols))
    renderer.make_current()
    ours = renderer.render(scene, outputs="object_id")
    _, depth = peer.render(ps, rows, cols)
    seg_map = {node: (50 * (k + 1),) * 3 for k, node in enumerate(nodes)}
    seg, _ = peer.render(ps, rows, cols, flags=pyrender.RenderFlags.SEG, seg_node_map=seg_map)
    renderer.make_current()
    for k, node in enumerate(nodes):
        theirs_k = seg[:, :, 0] == 50 * (k + 1)
        ours_k = ours.object_id == [o.name for o in scene.items].index(node.name)
        assert theirs_k.sum() > 500
        iou = (ours_k & theirs_k).sum() / (ours_k | theirs_k).sum()
        assert iou >= 0.98, (k, iou)
    theirs = depth > 0
    border = silhouette(ours.mask) | silhouette(theirs)
    both = ours.mask & theirs & ~border
    rel = np.abs(ours.depth[both] - depth[both]) / depth[both]
    assert rel.max() <= 1e-4, rel.max()
