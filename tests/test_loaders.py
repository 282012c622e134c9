"""glshade.load_scene and the loaders (SPEC section 9's file materials): OBJ + MTL with
exact coefficients and textures, glTF scenes with node poses and base colours, paths
relative to the file, warnings naming what is not rendered, clear errors."""

from __future__ import annotations

import json
import struct
import warnings

import numpy as np
import pytest
from PIL import Image

import glshade
from glshade.demo import icosphere, pattern_texture

QUAD_OBJ = """mtllib {mtl}
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
v 2 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
usemtl red
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
usemtl textured
f 2/1/1 5/2/1 6/3/1
f 2/1/1 6/3/1 3/4/1
"""


def write_obj(folder, mtl_extra: str = "", map_kd: str = "maps/wood.png", vt: bool = True):
    """A two-material OBJ + MTL + PNG in ``folder`` (the texture in a subfolder)."""
    (folder / "maps").mkdir(parents=True, exist_ok=True)
    image = pattern_texture(8)
    image[0, 0] = (255, 0, 0)  # top-left texel
    Image.fromarray(image).save(folder / "maps" / "wood.png")
    obj = QUAD_OBJ.format(mtl="quad.mtl")
    if not vt:
        obj = "\n".join(
            " ".join(p.split("/")[0] for p in line.split()) if line.startswith("f ") else line
            for line in obj.splitlines()
            if not line.startswith("vt")
        )
    (folder / "quad.obj").write_text(obj)
    (folder / "quad.mtl").write_text(
        "newmtl red\nKa 0.1 0 0\nKd 1 0 0\nKs 0.25 0.5 0.75\nNs 42\nillum 2\n"
        f"newmtl textured\nKd 0.5 0.5 0.5\nmap_Kd {map_kd}\n{mtl_extra}"
    )
    return folder / "quad.obj", image


def by_name(scene: glshade.Scene) -> dict[str, glshade.Object]:
    return {o.name or "": o for o in scene.items}


def test_obj_mtl_coefficients_are_exact_and_map_kd_is_a_texture(tmp_path, monkeypatch):
    path, image = write_obj(tmp_path / "asset")
    monkeypatch.chdir(tmp_path)  # paths inside the files resolve relative to the file
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing unrendered in this file
        scene = glshade.load_scene("asset/quad.obj")
    objects = by_name(scene)
    red = objects["red"].material
    np.testing.assert_array_equal(red.ka, [0.1, 0, 0])
    np.testing.assert_array_equal(red.kd, [1, 0, 0])
    np.testing.assert_array_equal(red.ks, [0.25, 0.5, 0.75])
    assert red.ncoeff == 42 and not red.textured
    textured = objects["textured"]
    assert list(textured.material.textures) == ["kd"]
    np.testing.assert_array_equal(textured.material.kd, [0.5, 0.5, 0.5])
    texture = textured.material.kd_map
    np.testing.assert_array_equal(texture.image, image.astype(np.float32) / np.float32(255))
    assert texture.name == "wood.png"
    uv = textured.mesh.uv
    corner = np.argmin(uv[:, 0] - uv[:, 1])  # uv (0, 1): the top-left of the image
    np.testing.assert_allclose(uv[corner], [0, 1])
    image_gl = glshade.render(scene, shading="phong")
    assert image_gl.mask.sum() > 1000


def test_load_mesh_reads_through_the_same_loader(tmp_path):
    path, _ = write_obj(tmp_path)
    # two materials, one textured: load_mesh cannot merge them and says what to use
    with pytest.raises(
        ValueError, match="path: quad.obj holds 2 objects with textures.*load_scene"
    ):
        glshade.load_mesh(path)
    (tmp_path / "one.obj").write_text(QUAD_OBJ.format(mtl="quad.mtl").split("usemtl textured")[0])
    mesh = glshade.load_mesh(tmp_path / "one.obj", ks=(0.1, 0.1, 0.1))
    np.testing.assert_array_equal(mesh.material.kd, [1, 0, 0])  # from the MTL
    np.testing.assert_array_equal(mesh.material.ks, [0.1, 0.1, 0.1])  # overridden


def test_unrendered_mtl_features_are_named(tmp_path):
    extra = "map_Bump maps/wood.png\nKe 1 1 1\nd 0.5\nmap_Kd -bm 2 maps/wood.png\n"
    path, _ = write_obj(tmp_path, mtl_extra=extra)
    with pytest.warns(glshade.UnrenderedWarning) as caught:
        glshade.load_scene(path)
    message = str(caught[0].message)
    for name in ("quad.obj", "bump map", "emission (Ke)", "transparency (d)", "-bm 2"):
        assert name in message


def test_a_missing_texture_file_is_an_error_naming_it(tmp_path):
    path, _ = write_obj(tmp_path, map_kd="maps/missing.png")
    with pytest.raises(ValueError, match=r"map_kd: quad.mtl names texture file maps/missing.png"):
        glshade.load_scene(path)
    (tmp_path / "nomtl.obj").write_text(QUAD_OBJ.format(mtl="absent.mtl"))
    with pytest.raises(ValueError, match="mtllib: nomtl.obj names material file absent.mtl"):
        glshade.load_scene(tmp_path / "nomtl.obj")


def test_a_textured_material_without_texture_coordinates_is_an_error(tmp_path):
    path, _ = write_obj(tmp_path, vt=False)
    with pytest.raises(ValueError, match=r"uv: quad.obj: material textured has map_Kd .* \(vt\)"):
        glshade.load_scene(path)


# -- glTF -------------------------------------------------------------------------------


def write_gltf(folder, material: dict, image_uri: str = "tex/checker.png", nodes=None):
    """A .gltf with an external buffer and image: one triangle mesh used by two nodes."""
    (folder / "tex").mkdir(parents=True, exist_ok=True)
    Image.fromarray(pattern_texture(4)).save(folder / "tex" / "checker.png")
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    uvs = np.array([[0, 0], [1, 0], [0, 1]], np.float32)
    indices = np.array([0, 1, 2], np.uint16)
    blob = positions.tobytes() + uvs.tobytes() + indices.tobytes() + b"\0\0"
    (folder / "data.bin").write_bytes(blob)
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"uri": "data.bin", "byteLength": len(blob)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 24},
            {"buffer": 0, "byteOffset": 60, "byteLength": 6},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
        "images": [{"uri": image_uri}],
        "samplers": [{"wrapS": 33071, "wrapT": 10497}],
        "textures": [{"source": 0, "sampler": 0}],
        "materials": [material],
        "meshes": [
            {
                "primitives": [
                    {"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}
                ]
            }
        ],
        "nodes": nodes
        or [
            {"name": "root", "translation": [0, 0, 2], "children": [1, 2]},
            {"name": "a", "mesh": 0, "rotation": [0, 0, 0.7071068, 0.7071068]},
            {"name": "b", "mesh": 0, "matrix": [2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 3, 0, 0, 1]},
        ],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }
    path = folder / "scene.gltf"
    path.write_text(json.dumps(doc))
    return path


BASE = {"name": "paint", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1.0, 1.0]}}


def test_gltf_nodes_give_posed_objects_with_the_base_colour(tmp_path):
    material = {
        "name": "paint",
        "pbrMetallicRoughness": {
            "baseColorFactor": [0.5, 0.25, 1.0, 1.0],
            "baseColorTexture": {"index": 0},
        },
    }
    path = write_gltf(tmp_path / "g", material)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = glshade.load_scene(path)
    objects = by_name(scene)
    a, b = objects["a"], objects["b"]
    expected_a = np.eye(4)
    expected_a[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]  # 90 degrees about z
    expected_a[:3, 3] = [0, 0, 2]
    np.testing.assert_allclose(a.pose, expected_a, atol=1e-6)
    np.testing.assert_allclose(b.pose[:3, :3], 2 * np.eye(3))
    np.testing.assert_allclose(b.pose[:3, 3], [3, 0, 2])
    assert b.allow_scale and not a.allow_scale
    m = a.material
    c = np.array([0.5, 0.25, 1.0])
    np.testing.assert_allclose(m.ka, 0.5 * c)
    np.testing.assert_allclose(m.kd, 0.75 * c)
    np.testing.assert_allclose(m.ks, c)
    assert m.ka_map is m.kd_map is m.ks_map and m.maps[1] == {"ka": 0, "kd": 0, "ks": 0}
    assert m.kd_map.wrap == ("clamp", "repeat")
    # glTF's (0, 0) is the image's top-left, SPEC section 9's the bottom-left
    np.testing.assert_allclose(a.mesh.uv, [[0, 1], [1, 1], [0, 0]])
    assert a.mesh is not b.mesh and len(scene.items) == 2
    assert glshade.render(scene).mask.sum() > 100


def test_gltf_features_that_are_not_rendered_are_named(tmp_path):
    material = {
        "name": "shiny",
        "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.2},
        "normalTexture": {"index": 0},
        "emissiveFactor": [1, 0, 0],
        "alphaMode": "BLEND",
    }
    path = write_gltf(tmp_path, material)
    with pytest.warns(glshade.UnrenderedWarning) as caught:
        glshade.load_scene(path)
    message = str(caught[0].message)
    for name in ("scene.gltf", "normal map", "metallic-roughness", "emission", "BLEND", "shiny"):
        assert name in message


def test_gltf_missing_image_and_missing_uv_are_errors_naming_the_file(tmp_path):
    material = {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}
    path = write_gltf(tmp_path / "a", material, image_uri="tex/gone.png")
    with pytest.raises(ValueError, match=r"images\[0\].uri: scene.gltf names file tex/gone.png"):
        glshade.load_scene(path)
    path = write_gltf(tmp_path / "b", material)
    doc = json.loads(path.read_text())
    del doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"]
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="uv: scene.gltf: primitive a has a base colour texture"):
        glshade.load_scene(path)


def test_glb_written_by_trimesh_reads_back(tmp_path):
    import trimesh

    v, f = icosphere(2)
    colors = np.tile([[255, 128, 0, 255]], (len(v), 1)).astype(np.uint8)
    trimesh.Trimesh(v, f, vertex_colors=colors, process=False).export(tmp_path / "ball.glb")
    scene = glshade.load_scene(tmp_path / "ball.glb")
    (obj,) = scene.items
    np.testing.assert_allclose(obj.material.ks[0], [1, 128 / 255, 0], atol=1e-6)
    mesh = glshade.load_mesh(tmp_path / "ball.glb")
    assert len(mesh.faces) == len(f)


def test_corrupt_glb_is_a_value_error_naming_the_path(tmp_path):
    (tmp_path / "x.glb").write_bytes(struct.pack("<4sII", b"glTF", 2, 20) + b"\x05\0\0\0JSON{")
    with pytest.raises(ValueError, match="path: x.glb"):
        glshade.load_scene(tmp_path / "x.glb")


def test_load_scene_overrides_and_the_seed_mat(duck):
    scene = glshade.load_scene(glshade.data.DUCK_MAT, kd=(0.1, 0.2, 0.3), bC=(0, 0, 0))
    np.testing.assert_array_equal(scene.items[0].material.kd, [0.1, 0.2, 0.3])
    assert scene.camera is duck.camera or np.allclose(scene.camera.position, duck.camera.position)
    assert len(scene.lights) == len(duck.lights)
    np.testing.assert_array_equal(scene.bC, [0, 0, 0])


def test_a_required_extension_is_an_error_naming_it(tmp_path):
    """Draco-compressed files (as real GLBs on the npm registry are) cannot be decoded:
    refused by name rather than rendered empty."""
    path = write_gltf(tmp_path, BASE)
    doc = json.loads(path.read_text())
    doc["extensionsRequired"] = doc["extensionsUsed"] = ["KHR_draco_mesh_compression"]
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="extensionsRequired: scene.gltf needs KHR_draco"):
        glshade.load_scene(path)


def test_texels_are_read_exactly_16_bit_grey_and_alpha_named(tmp_path):
    # read_texture keeps one copy of the texels at a time; the values are as before
    from PIL import Image as PILImage

    from glshade.loaders import read_texture

    grey = (np.arange(12, dtype=np.uint16).reshape(3, 4) * 5957).astype(np.uint16)
    PILImage.fromarray(grey).save(tmp_path / "g16.png")
    unrendered: list[str] = []
    texture = read_texture(tmp_path / "g16.png", "g16.png", unrendered)
    want = (np.asarray(grey, np.float64) / 65535.0).astype(np.float32)
    assert np.array_equal(texture.image, np.repeat(want[:, :, None], 3, axis=2))
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., :3], rgba[..., 3] = 200, 255
    PILImage.fromarray(rgba).save(tmp_path / "opaque.png")
    rgba[0, 0, 3] = 10
    PILImage.fromarray(rgba).save(tmp_path / "clear.png")
    PILImage.fromarray(rgba[..., [0, 3]]).convert("LA").save(tmp_path / "la.png")
    for name, named in (("opaque.png", False), ("clear.png", True), ("la.png", True)):
        unrendered = []
        texture = read_texture(tmp_path / name, name, unrendered)
        assert np.allclose(texture.image, 200 / 255)
        assert (f"the alpha channel of {name}" in unrendered) == named, name


def test_an_mtl_colour_of_one_value_is_grey(tmp_path):
    """MTL's "Ka r [g b]": g and b default to r."""
    path, _ = write_obj(tmp_path, mtl_extra="Ka 0.3\nKs 0.2\n")
    textured = by_name(glshade.load_scene(path))["textured"].material
    np.testing.assert_array_equal(textured.ka, [0.3, 0.3, 0.3])
    np.testing.assert_array_equal(textured.ks, [0.2, 0.2, 0.2])


def test_gltf_attributes_interleaved_in_one_buffer_view_are_read_by_stride(tmp_path):
    """POSITION and NORMAL interleaved in one bufferView (byteStride 24, the normal at
    byteOffset 12), as exporters write them: each read by its stride, not as if packed."""
    import base64

    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    normals = np.array([[0, 0, 1], [0, 0.6, 0.8], [0.6, 0, 0.8]], np.float32)
    blob = np.concatenate([positions, normals], axis=1).tobytes()
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [
            {
                "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode(),
                "byteLength": len(blob),
            }
        ],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(blob), "byteStride": 24}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 3, "type": "VEC3"},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }
    path = tmp_path / "interleaved.gltf"
    path.write_text(json.dumps(doc))
    mesh = glshade.load_scene(path).items[0].mesh
    np.testing.assert_array_equal(mesh.vertices, positions)
    np.testing.assert_array_equal(mesh.normals, normals)
