"""Untrusted inputs (glshade.limits): crafted assets naming files outside their folder,
URIs with schemes, decompression bombs, headers announcing huge meshes, deep nesting.
Each is refused with its message, nothing outside is opened (a sentinel file's bytes
never appear in any output), and refusing stays within a small memory budget."""

from __future__ import annotations

import base64
import json
import struct
import tracemalloc
import zlib
from pathlib import Path

import numpy as np
import pytest

import glshade
from glshade.image import encode_png
from glshade.limits import Limits, RefusedInput, check_image_file, check_mesh_file, confine

SENTINEL = b"SENTINEL-7d1f0c-must-never-be-read"


@pytest.fixture
def sandbox(tmp_path):
    """An asset folder, and beside it a secret folder holding a sentinel image."""
    assets = tmp_path / "assets"
    secret = tmp_path / "secret"
    assets.mkdir()
    secret.mkdir()
    png = encode_png(np.full((4, 4, 3), 200, np.uint8))
    # the sentinel rides in a PNG text chunk, so a texture read from it would carry it
    text = b"tEXt" + b"Comment\x00" + SENTINEL
    chunk = struct.pack(">I", len(text) - 4) + text + struct.pack(">I", zlib.crc32(text))
    (secret / "secret.png").write_bytes(png[:-12] + chunk + png[-12:])
    (secret / "secret.mtl").write_bytes(b"newmtl m\nKd 1 0 0\n# " + SENTINEL + b"\n")
    return assets, secret


def quad_obj(mtl: str, texture: str | None = None) -> str:
    lines = [f"mtllib {mtl}", "v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0"]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1", "usemtl m", "f 1/1 2/2 3/3", "f 1/1 3/3 4/4"]
    return "\n".join(lines) + "\n"


def write_obj(folder: Path, mtl_name: str, map_kd: str) -> Path:
    (folder / "quad.obj").write_text(quad_obj(mtl_name))
    if not mtl_name.startswith(("/", "..")):
        (folder / mtl_name).write_text(f"newmtl m\nKd 1 1 1\nmap_Kd {map_kd}\n")
    return folder / "quad.obj"


def no_sentinel_in(folder: Path) -> None:
    for path in folder.rglob("*"):
        if path.is_file():
            assert SENTINEL not in path.read_bytes(), path


@pytest.mark.parametrize("how", ["relative", "absolute", "symlink"])
def test_an_mtl_texture_outside_the_folder_is_refused(sandbox, how, tmp_path):
    assets, secret = sandbox
    target = secret / "secret.png"
    if how == "relative":
        ref = "../secret/secret.png"
    elif how == "absolute":
        ref = str(target)
    else:
        (assets / "link.png").symlink_to(target)
        ref = "link.png"
    obj = write_obj(assets, "quad.mtl", ref)
    with pytest.raises(RefusedInput, match=r"quad.mtl|quad.obj") as err:
        glshade.load_mesh(obj)
    assert "outside the asset's folder" in str(err.value)
    assert str(target.resolve()) in str(err.value)  # the resolved path is named


def test_an_mtllib_outside_the_folder_is_refused(sandbox):
    assets, secret = sandbox
    obj = write_obj(assets, "../secret/secret.mtl", "unused.png")
    with pytest.raises(RefusedInput, match="quad.obj: refers to '../secret/secret.mtl'"):
        glshade.load_mesh(obj)


def test_an_allowed_folder_may_be_read(sandbox):
    assets, secret = sandbox
    obj = write_obj(assets, "quad.mtl", "../secret/secret.png")
    mesh = glshade.load_mesh(obj, limits=Limits().allowing(secret))
    assert len(mesh.faces) == 2


def gltf(uri: str) -> dict:
    return {
        "asset": {"version": "2.0"},
        "buffers": [{"uri": uri, "byteLength": 36}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": 3,
                "type": "VEC3",
                "min": [0, 0, 0],
                "max": [1, 1, 0],
            }
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
    }


@pytest.mark.parametrize(
    ("uri", "message"),
    [
        ("../secret/buffer.bin", "outside the asset's folder"),
        ("file:///etc/passwd", "file: URIs are not read"),
        ("http://example.invalid/buffer.bin", "http: URIs are not read"),
        ("https://example.invalid/buffer.bin", "https: URIs are not read"),
    ],
)
def test_a_gltf_uri_outside_or_with_a_scheme_is_refused(sandbox, uri, message):
    assets, secret = sandbox
    (secret / "buffer.bin").write_bytes(SENTINEL + bytes(36))
    path = assets / "scene.gltf"
    path.write_text(json.dumps(gltf(uri)))
    with pytest.raises(RefusedInput, match=message):
        glshade.load_mesh(path)


def test_a_data_uri_is_allowed(tmp_path):
    import base64

    data = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4").tobytes()
    path = tmp_path / "scene.gltf"
    path.write_text(
        json.dumps(gltf("data:application/octet-stream;base64," + base64.b64encode(data).decode()))
    )
    check_mesh_file(path)  # nothing refused


def bomb_png(path: Path, side: int) -> None:
    """A grey PNG of side x side zero pixels whose file is small: zlib of zeros."""
    raw = zlib.compressobj(9)
    row = b"\x00" * (side + 1)
    body = b"".join(raw.compress(row) for _ in range(side)) + raw.flush()

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    ihdr = struct.pack(">IIBBBBB", side, side, 8, 0, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", body) + chunk(b"IEND", b"")
    )


def test_a_decompression_bomb_is_refused_from_its_header(tmp_path):
    path = tmp_path / "bomb.png"
    bomb_png(path, 12_000)  # 144 megapixels in a small file
    assert path.stat().st_size < 300_000
    tracemalloc.start()
    with pytest.raises(RefusedInput, match="max_texture_pixels"):
        check_image_file(path)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 200 * 2**20


def test_a_bomb_named_by_an_mtl_is_refused(tmp_path):
    bomb_png(tmp_path / "bomb.png", 12_000)
    obj = write_obj(tmp_path, "quad.mtl", "bomb.png")
    with pytest.raises(RefusedInput, match="bomb.png: 12000 x 12000 pixels: .* max_texture_pixels"):
        glshade.load_mesh(obj)


def test_a_ply_announcing_2_31_faces_is_refused(tmp_path):
    path = tmp_path / "huge.ply"
    header = (
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        "property float y\nproperty float z\nelement face 2147483648\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    path.write_bytes(header.encode() + bytes(1024 - len(header)))
    assert path.stat().st_size == 1024
    tracemalloc.start()
    with pytest.raises(
        RefusedInput,
        match=r"huge.ply: header 'element face': 2,147,483,648 exceeds the limit max_faces",
    ):
        glshade.load_mesh(path)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 200 * 2**20


def test_a_binary_stl_announcing_too_many_triangles_is_refused(tmp_path):
    path = tmp_path / "huge.stl"
    path.write_bytes(bytes(80) + struct.pack("<I", 2**31) + bytes(100))
    with pytest.raises(RefusedInput, match="max_faces"):
        glshade.load_mesh(path)


def test_deep_gltf_nesting_is_refused(tmp_path):
    doc = gltf("data:,")
    deep: dict = {}
    cursor = deep
    for _ in range(200):
        cursor["x"] = {}
        cursor = cursor["x"]
    doc["extras"] = deep
    path = tmp_path / "deep.gltf"
    path.write_text(json.dumps(doc))
    with pytest.raises(RefusedInput, match="deep.gltf: JSON nesting: .* max_depth"):
        glshade.load_mesh(path)
    nodes = [{"children": [i + 1]} for i in range(100)] + [{"mesh": 0}]
    doc = gltf("data:,")
    doc["nodes"] = nodes
    path.write_text(json.dumps(doc))
    with pytest.raises(RefusedInput, match="node nesting"):
        glshade.load_mesh(path)


def json_depth(value) -> int:
    """A JSON value's nesting depth, counted here: a scalar is 1, a container 1 + its
    deepest element (an empty one 1)."""
    items = (
        value.values() if isinstance(value, dict) else value if isinstance(value, list) else None
    )
    return 1 + max(map(json_depth, items), default=0) if items is not None else 1


TRIANGLE_URI = (
    "data:application/octet-stream;base64,"
    + base64.b64encode(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4").tobytes()).decode()
)


def test_json_nesting_at_max_depth_is_read_and_one_deeper_refused(tmp_path):
    doc = gltf(TRIANGLE_URI)
    depth = json_depth(doc)
    path = tmp_path / "scene.gltf"
    path.write_text(json.dumps(doc))
    glshade.load_mesh(path, limits=Limits(max_depth=depth))
    with pytest.raises(RefusedInput, match=f"JSON nesting: {depth} exceeds the limit max_depth"):
        glshade.load_mesh(path, limits=Limits(max_depth=depth - 1))


def test_a_glb_json_chunk_one_byte_past_the_file_is_refused(tmp_path):
    """A GLB whose JSON chunk fits the file exactly is read; one announcing a byte more
    than the file holds is refused."""
    text = json.dumps(gltf(TRIANGLE_URI)).encode()
    text += b" " * (-len(text) % 4)
    for extra in (0, 1):
        header = struct.pack("<4sII", b"glTF", 2, 20 + len(text))
        chunk = struct.pack("<I4s", len(text) + extra, b"JSON")
        path = tmp_path / "scene.glb"
        path.write_bytes(header + chunk + text)
        if extra == 0:
            assert len(glshade.load_mesh(path).vertices) == 3
        else:
            with pytest.raises(RefusedInput, match="scene.glb has no valid GLB JSON chunk"):
                glshade.load_mesh(path)


def test_confine_names_the_asset_the_reference_and_the_path(tmp_path):
    asset = tmp_path / "a" / "x.obj"
    asset.parent.mkdir()
    asset.write_text("")
    with pytest.raises(RefusedInput) as err:
        confine(asset, "../../etc/passwd")
    text = str(err.value)
    assert "x.obj" in text and "'../../etc/passwd'" in text and str(Path("/etc/passwd")) in text
    assert confine(asset, "sub/t.png") == (tmp_path / "a" / "sub" / "t.png").resolve()


def test_refused_assets_leave_no_sentinel_in_outputs(sandbox, tmp_path):
    assets, _ = sandbox
    out = tmp_path / "out"
    out.mkdir()
    obj = write_obj(assets, "quad.mtl", "../secret/secret.png")
    with pytest.raises(RefusedInput):
        glshade.load_mesh(obj)
    no_sentinel_in(out)
    no_sentinel_in(assets)


def test_no_pickles_are_loaded():
    # every np.load in the package refuses pickles
    root = Path(glshade.__file__).parent
    for path in root.rglob("*.py"):
        text = path.read_text()
        for part in text.split("np.load(")[1:]:
            call = part[: part.index(")")]
            assert "allow_pickle=False" in call, f"{path.name}: np.load({call})"
        assert "pickle.load" not in text and "eval(" not in text, path.name


# -- only PNG and JPEG are decoded: no input runs an external program ---------------------

EPS = b"%!PS-Adobe-3.0 EPSF-3.0\n%%BoundingBox: 0 0 4 4\nnewpath 0 0 moveto 4 4 lineto stroke\n"

RUN_GS = """
import sys
from pathlib import Path
what, path = sys.argv[1], Path(sys.argv[2])
if what == "pillow":  # the control: Pillow's full plugin set runs gs for an EPS
    from PIL import Image
    try:
        Image.open(path).load()
    except Exception:
        pass
    sys.exit(0)
import glshade
try:
    glshade.load_scene(path)
except ValueError as exc:
    print(type(exc).__name__, exc)
    sys.exit(3)
sys.exit(0)
"""


def eps_assets(folder: Path) -> dict[str, Path]:
    """Assets that name an EPS file called tex.png, one per way a texture is named."""
    folder.mkdir()
    (folder / "tex.png").write_bytes(EPS)
    (folder / "quad.mtl").write_text("newmtl m\nKd 1 1 1\nmap_Kd tex.png\n")
    (folder / "quad.obj").write_text(quad_obj("quad.mtl"))
    ply = [
        "ply", "format ascii 1.0", "comment TextureFile tex.png", "element vertex 3",
        "property float x", "property float y", "property float z", "property float s",
        "property float t", "element face 1", "property list uchar int vertex_indices",
        "end_header", "0 0 0 0 0", "1 0 0 1 0", "0 1 0 0 1", "3 0 1 2",
    ]  # fmt: skip
    (folder / "tri.ply").write_text("\n".join(ply) + "\n")
    doc = gltf("tri.bin")
    doc["accessors"].append({"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"})
    doc["buffers"][0]["byteLength"] = 60
    doc["bufferViews"].append({"buffer": 0, "byteOffset": 36, "byteLength": 24})
    doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = 1
    doc["meshes"][0]["primitives"][0]["material"] = 0
    doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    doc["textures"] = [{"source": 0}]
    doc["images"] = [{"uri": "tex.png"}]
    xyz = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4").tobytes()
    (folder / "tri.bin").write_bytes(xyz + np.array([[0, 0], [1, 0], [0, 1]], "<f4").tobytes())
    (folder / "tri.gltf").write_text(json.dumps(doc))
    return {"obj": folder / "quad.obj", "ply": folder / "tri.ply", "gltf": folder / "tri.gltf"}


@pytest.fixture
def fake_gs(tmp_path):
    """A `gs` first on PATH that leaves a sentinel file when anything runs it."""
    import os

    bin_dir, sentinel = tmp_path / "bin", tmp_path / "gs-ran"
    bin_dir.mkdir()
    gs = bin_dir / "gs"
    gs.write_text(f"#!/bin/sh\ntouch {sentinel}\nexit 1\n")
    gs.chmod(0o755)
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}")
    return env, sentinel


def test_the_fake_gs_is_what_pillow_runs_for_an_eps(tmp_path, fake_gs):
    import subprocess
    import sys

    env, sentinel = fake_gs
    assets = eps_assets(tmp_path / "assets")
    subprocess.run([sys.executable, "-c", RUN_GS, "pillow", assets["obj"].with_name("tex.png")],
                   env=env, check=True, timeout=120)  # fmt: skip
    assert sentinel.exists()  # the control: without glshade's decoder list, gs runs


@pytest.mark.parametrize("kind", ["obj", "ply", "gltf"])
def test_no_input_runs_an_external_program(tmp_path, fake_gs, kind):
    import subprocess
    import sys

    env, sentinel = fake_gs
    path = eps_assets(tmp_path / "assets")[kind]
    done = subprocess.run([sys.executable, "-c", RUN_GS, "glshade", path], env=env,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert not sentinel.exists(), f"{kind}: an input ran gs"
    assert done.returncode == 3, done.stderr  # refused, by a clear error
    assert "tex.png" in done.stdout and "PNG or JPEG" in done.stdout, done.stdout


def test_an_eps_texture_is_refused_in_process(tmp_path):
    path = eps_assets(tmp_path / "assets")["obj"]
    with pytest.raises(ValueError, match=r"tex.png.*PNG or JPEG"):
        glshade.load_scene(path)
    with pytest.raises(ValueError, match="not a PNG or JPEG image"):
        check_image_file(path.with_name("tex.png"))


# -- memory bombs under the limits: memory only for bytes the asset holds ------------------

PEAK_RSS = """
import resource, sys, warnings
import glshade
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
try:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        glshade.load_scene(sys.argv[1])
    print("loaded")
except ValueError as exc:
    print(type(exc).__name__, exc)
grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
print("grown_mb", grown // 1024)
"""


def load_in_child(path: Path, *, timeout: float = 120) -> tuple[str, int]:
    """What loading ``path`` in a fresh process says, and how far its peak RSS grew (MB):
    Pillow's and NumPy's buffers are not seen by tracemalloc."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", PEAK_RSS, str(path)], capture_output=True,
                          text=True, timeout=timeout, check=True)  # fmt: skip
    said, grown = done.stdout.rsplit("grown_mb ", 1)
    return said.strip(), int(grown)


def test_an_accessor_without_a_buffer_view_is_refused_before_allocating(tmp_path):
    # 200 bytes announcing 33,554,430 zero vertices: was 139 s and 5.8 GB
    doc = {
        "asset": {"version": "2.0"},
        "accessors": [{"componentType": 5126, "count": 33_554_430, "type": "VEC3"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
    }
    path = tmp_path / "zeros.gltf"
    path.write_text(json.dumps(doc, separators=(",", ":")))
    assert path.stat().st_size <= 200
    tracemalloc.start()
    with pytest.raises(
        RefusedInput, match=r"accessors\[0\]: 33,554,430 elements and no bufferView"
    ):
        glshade.load_scene(path)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 50 * 2**20


def test_a_zero_accessor_at_the_limit_is_read_and_one_past_it_refused(tmp_path):
    """An accessor without a bufferView (all zeros) of ZERO_ACCESSOR_MAX elements is
    read; one element more is refused, by name, before anything is allocated."""
    from glshade.limits import ZERO_ACCESSOR_MAX

    (tmp_path / "tri.bin").write_bytes(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4").tobytes())
    for count in (ZERO_ACCESSOR_MAX, ZERO_ACCESSOR_MAX + 1):
        doc = gltf("tri.bin")
        doc["accessors"].append({"componentType": 5126, "count": count, "type": "SCALAR"})
        path = tmp_path / "scene.gltf"
        path.write_text(json.dumps(doc))
        if count == ZERO_ACCESSOR_MAX:
            assert len(glshade.load_scene(path).items[0].mesh.vertices) == 3
        else:
            with pytest.raises(RefusedInput, match=rf"accessors\[1\]: {count:,} elements and no"):
                glshade.load_scene(path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["accessors"][0].update(count=3_000_000), r"past its bufferView's 36"),
        (lambda d: d["accessors"][0].update(count=4), r"need 48 bytes, past its bufferView's 36"),
        (lambda d: d["bufferViews"][0].update(byteLength=36_000_000), "past the 36 bytes"),
        (lambda d: d["bufferViews"][0].update(byteStride=4), "byteStride 4 is less than"),
        (lambda d: d["accessors"][0].update(count=1e30), r"count: 1e\+30 is not a non-negative"),
    ],
)
def test_an_accessor_needs_the_bytes_it_announces(tmp_path, change, message):
    data = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4").tobytes()
    (tmp_path / "tri.bin").write_bytes(data)
    doc = gltf("tri.bin")
    change(doc)
    path = tmp_path / "scene.gltf"
    path.write_text(json.dumps(doc))
    with pytest.raises(RefusedInput, match=message):
        glshade.load_scene(path)


@pytest.mark.parametrize("where", ["byteLength", "count", "bufferView"])
def test_infinity_in_a_gltf_is_refused_by_name(tmp_path, where):
    # JSON's Infinity (Python's json reads it): was OverflowError from int(inf)
    (tmp_path / "tri.bin").write_bytes(bytes(36))
    doc = gltf("tri.bin")
    target = doc["buffers"][0] if where == "byteLength" else doc["accessors"][0]
    target[where] = float("inf")
    path = tmp_path / "inf.gltf"
    path.write_text(json.dumps(doc))
    with pytest.raises(RefusedInput, match=rf"inf.gltf: \w+\[0\]\.{where}: inf is not"):
        glshade.load_scene(path)


@pytest.fixture(scope="module")
def big_png(tmp_path_factory) -> bytes:
    """An 8000 x 8000 grey PNG of zeros (64 million pixels, under max_texture_pixels) in
    some 63 kB."""
    path = tmp_path_factory.mktemp("png") / "big.png"
    bomb_png(path, 8000)
    return path.read_bytes()


def three_maps(folder: Path, png: bytes) -> dict[str, Path]:
    """An OBJ whose MTL names three such PNGs as map_Ka, map_Kd, map_Ks, and a glTF
    naming the same three images."""
    for k in ("ka", "kd", "ks"):
        (folder / f"{k}.png").write_bytes(png)
    maps = "".join(f"map_{k} {k.lower()}.png\n" for k in ("Ka", "Kd", "Ks"))
    (folder / "quad.mtl").write_text("newmtl m\nKd 1 1 1\n" + maps)
    (folder / "quad.obj").write_text(quad_obj("quad.mtl"))
    (folder / "tri.bin").write_bytes(bytes(36))
    doc = gltf("tri.bin")
    doc["images"] = [{"uri": f"{k}.png"} for k in ("ka", "kd", "ks")]
    (folder / "tri.gltf").write_text(json.dumps(doc))
    return {"obj": folder / "quad.obj", "gltf": folder / "tri.gltf"}


@pytest.mark.parametrize("kind", ["obj", "gltf"])
def test_an_assets_textures_together_are_budgeted_before_decoding(tmp_path, big_png, kind):
    # each image is under max_texture_pixels; the three together took 7.6 GB
    path = three_maps(tmp_path, big_png)[kind]
    said, grown = load_in_child(path)
    assert said.startswith("RefusedInput"), said
    assert "pixels of all its images" in said and "max_asset_texture_pixels" in said, said
    assert "192,000,000" in said, said
    assert grown < 150, f"{grown} MB to refuse"  # from the headers: nothing decoded


def test_the_asset_texture_budget_can_be_raised(tmp_path):
    png = encode_png(np.full((4, 4, 3), 200, np.uint8))
    path = three_maps(tmp_path, png)["obj"]
    with pytest.raises(RefusedInput, match="max_asset_texture_pixels=32"):
        glshade.load_scene(path, limits=Limits(max_asset_texture_pixels=32))
    scene = glshade.load_scene(path, limits=Limits(max_asset_texture_pixels=48))
    assert scene.items[0].material.kd_map is not None


def jpeg_claiming(width: int, height: int, padded: bool = False) -> bytes:
    """A few hundred bytes of JPEG whose frame header claims width x height (``padded``:
    zeros after it, up to the fewest bytes such a JPEG can hold, ``jpeg_least_bytes``)."""
    import io

    from PIL import Image as PILImage

    out = io.BytesIO()
    PILImage.new("RGB", (16, 16), (200, 10, 10)).save(out, "JPEG")
    data = bytearray(out.getvalue())
    sof = data.find(b"\xff\xc0")
    struct.pack_into(">HH", data, sof + 5, height, width)
    if padded:
        from glshade.limits import jpeg_least_bytes

        data += bytes(max(0, jpeg_least_bytes(width, height) - len(data)))
    return bytes(data)


def test_a_small_jpeg_claiming_many_pixels_is_refused_from_its_header(tmp_path):
    # padded to the bytes its pixels need at least: a JPEG of fewer is refused for that
    (tmp_path / "big.jpg").write_bytes(jpeg_claiming(9000, 9000, padded=True))
    assert (tmp_path / "big.jpg").stat().st_size == 158_203
    obj = write_obj(tmp_path, "quad.mtl", "big.jpg")
    said, grown = load_in_child(obj)
    assert "big.jpg: 9000 x 9000 pixels: 81,000,000 exceeds the limit max_texture_pixels" in said
    assert grown < 100, f"{grown} MB to refuse"


def test_a_small_jpeg_claiming_64_megapixels_under_the_limit_is_refused(tmp_path):
    # 8000 x 8000 is 64.0 Mpx, under max_texture_pixels: 629 bytes were decoded (the
    # missing data filled in) to 8000 x 8000 texels, 950 MB at the peak
    (tmp_path / "big.jpg").write_bytes(jpeg_claiming(8000, 8000))
    held = (tmp_path / "big.jpg").stat().st_size
    obj = write_obj(tmp_path, "quad.mtl", "big.jpg")
    said, grown = load_in_child(obj)
    assert f"big.jpg: a JPEG of 8000 x 8000 pixels holds {held:,} bytes, fewer than" in said
    assert "125,000 its pixels need at least" in said, said
    assert grown < 100, f"{grown} MB to refuse"


def test_the_smallest_real_jpegs_hold_more_than_their_pixels_need_at_least():
    # the bound above is one bit an 8 x 8 block: JPEG's smallest codings of a flat
    # image, baseline and progressive, grey and colour, hold more
    import io

    from PIL import Image as PILImage

    from glshade.limits import jpeg_least_bytes, open_image

    for mode, options in [("L", {}), ("RGB", {"progressive": True, "optimize": True})]:
        out = io.BytesIO()
        PILImage.new(mode, (2000, 1000)).save(out, "JPEG", quality=1, **options)
        assert len(out.getvalue()) > 2 * jpeg_least_bytes(2000, 1000)
        with open_image(out) as im:
            im.load()
            assert im.size == (2000, 1000)
        short = io.BytesIO(out.getvalue()[: jpeg_least_bytes(2000, 1000) - 1])
        with pytest.raises(RefusedInput, match="a header without its image data"):
            open_image(short)


def sparse_file(path: Path, size: int) -> Path:
    with open(path, "wb") as fh:
        fh.truncate(size)  # no blocks written: the size is what is checked
    return path


def test_an_mtl_counts_against_max_bytes_before_it_is_read(tmp_path):
    sparse_file(tmp_path / "quad.mtl", 2**31)  # 2 GB: was read whole
    (tmp_path / "quad.obj").write_text(quad_obj("quad.mtl"))
    tracemalloc.start()
    with pytest.raises(RefusedInput, match=r"quad.obj: bytes with the files it names \(at quad"):
        glshade.load_scene(tmp_path / "quad.obj")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 50 * 2**20


@pytest.mark.parametrize("what", ["buffer", "image"])
def test_a_percent_encoded_uri_is_counted_as_it_is_read(tmp_path, what):
    # "%62ig.bin" is big.bin to the loader: the size check must look at the same file
    sparse_file(tmp_path / f"big.{'bin' if what == 'buffer' else 'png'}", 2**30 + 1)
    (tmp_path / "tri.bin").write_bytes(bytes(36))
    doc = gltf("%62ig.bin" if what == "buffer" else "tri.bin")
    if what == "image":
        doc["images"] = [{"uri": "%62ig.png"}]
    path = tmp_path / "scene.gltf"
    path.write_text(json.dumps(doc))
    with pytest.raises(RefusedInput, match=r"scene.gltf: bytes with the files it names .*big"):
        check_mesh_file(path)


OUT_OF_MEMORY = """
import resource, sys
import glshade.cli
vm = int([l for l in open("/proc/self/status") if l.startswith("VmSize")][0].split()[1])
cap = vm * 1024 + 400 * 2**20  # 400 MB more than it has: a texture of 64 megapixels needs more
resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
sys.exit(glshade.cli.main(["render", sys.argv[1], "-o", sys.argv[2]]))
"""


def test_running_out_of_memory_is_said_as_such(tmp_path, big_png):
    import subprocess
    import sys

    (tmp_path / "big.png").write_bytes(big_png)
    obj = write_obj(tmp_path, "quad.mtl", "big.png")
    done = subprocess.run([sys.executable, "-c", OUT_OF_MEMORY, obj, tmp_path / "out.png"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    assert "quad.obj: memory ran out while loading it" in done.stderr, done.stderr
    assert "could not be read as a mesh" not in done.stderr


# -- every file a reference names is a regular file ---------------------------------------

PLY_NAMING = """ply
format ascii 1.0
comment TextureFile {name}
element vertex 3
property float x
property float y
property float z
property float s
property float t
element face 1
property list uchar int vertex_indices
end_header
0 0 0 0 0
1 0 0 1 0
0 1 0 0 1
3 0 1 2
"""

LOAD = """
import sys, warnings
import glshade
from glshade.limits import Limits
try:
    glshade.load_scene(sys.argv[1], limits=Limits().allowing(*sys.argv[2:]))
    print("loaded")
except ValueError as exc:
    print(type(exc).__name__, exc)
"""


def load_with_timeout(path: Path, *allow: str) -> str:
    """Load in a child process that may not hang: a FIFO blocks its reader forever."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", LOAD, path, *allow], capture_output=True,
                          text=True, timeout=60, check=True)  # fmt: skip
    return done.stdout.strip()


@pytest.mark.parametrize("kind", ["ply", "obj", "gltf"])
def test_a_fifo_named_by_an_asset_is_refused_not_opened(tmp_path, kind):
    import os

    os.mkfifo(tmp_path / "fifo.png")  # trimesh's resolver opened it and blocked forever
    if kind == "ply":
        path = tmp_path / "tri.ply"
        path.write_text(PLY_NAMING.format(name="fifo.png"))
    elif kind == "obj":
        path = write_obj(tmp_path, "quad.mtl", "fifo.png")
    else:
        (tmp_path / "tri.bin").write_bytes(bytes(36))
        doc = gltf("tri.bin")
        doc["images"] = [{"uri": "fifo.png"}]
        path = tmp_path / "tri.gltf"
        path.write_text(json.dumps(doc))
    said = load_with_timeout(path)
    assert said.startswith("RefusedInput"), said
    assert "'fifo.png'" in said and "a FIFO, not a regular file" in said, said


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null"])
def test_a_device_named_by_an_asset_is_refused_even_in_an_allowed_folder(tmp_path, device):
    path = tmp_path / "tri.ply"
    path.write_text(PLY_NAMING.format(name=device))
    said = load_with_timeout(path, "/dev")
    assert said.startswith("RefusedInput"), said
    assert f"resolves to {device}, a character device, not a regular file" in said, said
    obj = write_obj(tmp_path, "quad.mtl", device)
    said = load_with_timeout(obj, "/dev")
    assert "a character device, not a regular file" in said, said


def test_a_symlink_loop_or_a_long_name_is_refused_by_name(tmp_path):
    (tmp_path / "loop1").symlink_to("loop2")
    (tmp_path / "loop2").symlink_to("loop1")
    obj = write_obj(tmp_path, "quad.mtl", "loop1")
    with pytest.raises(RefusedInput, match=r"quad.mtl: refers to 'loop1', which cannot be"):
        glshade.load_scene(obj)  # was "could not be read as a mesh (Symlink loop ...)"
    long = "a" * 300 + ".png"
    obj = write_obj(tmp_path, "quad.mtl", long)
    with pytest.raises(RefusedInput, match=r"a name longer than 255 bytes"):
        glshade.load_scene(obj)  # was "could not be read as a mesh (File name too long)"
    with pytest.raises(RefusedInput, match=r"cannot be read \(File name too long\)"):
        glshade.load_scene(tmp_path / ("b" * 300 + ".obj"))  # was OSError
    with pytest.raises(RefusedInput, match=r"loop1: cannot be read \(Too many levels"):
        glshade.load_scene(tmp_path / "loop1")
    with pytest.raises(RefusedInput, match=r"is a directory, not a regular file"):
        glshade.load_scene(tmp_path)


@pytest.mark.parametrize("where", ["buffer file", "data uri"])
def test_images_in_buffer_views_count_against_the_asset_budget(tmp_path, where):
    # images held in a buffer rather than named: their headers are read from that buffer
    import base64

    pngs = [encode_png(np.full((4, 4, 3), 50 * k, np.uint8)) for k in range(3)]
    xyz = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4").tobytes()
    st = np.array([[0, 0], [1, 0], [0, 1]], "<f4").tobytes()
    blob = xyz + st + b"".join(pngs)
    doc = gltf("tri.bin")
    doc["buffers"][0]["byteLength"] = len(blob)
    if where == "buffer file":
        (tmp_path / "tri.bin").write_bytes(blob)
    else:
        doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(
            blob
        ).decode("ascii")
    doc["bufferViews"].append({"buffer": 0, "byteOffset": 36, "byteLength": 24})
    doc["accessors"].append({"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"})
    offset = 60
    for png in pngs:
        doc["bufferViews"].append({"buffer": 0, "byteOffset": offset, "byteLength": len(png)})
        offset += len(png)
    doc["images"] = [{"bufferView": 2 + k, "mimeType": "image/png"} for k in range(3)]
    doc["textures"] = [{"source": k} for k in range(3)]
    doc["materials"] = [
        {"pbrMetallicRoughness": {"baseColorTexture": {"index": k}}} for k in range(3)
    ]
    primitive = {"attributes": {"POSITION": 0, "TEXCOORD_0": 1}}
    doc["meshes"] = [{"primitives": [dict(primitive, material=k) for k in range(3)]}]
    path = tmp_path / "tri.gltf"
    path.write_text(json.dumps(doc))
    assert len(glshade.load_scene(path).items) == 3
    with pytest.raises(RefusedInput, match=r"tri.gltf: pixels of all its images .*: 48 exceeds"):
        glshade.load_scene(path, limits=Limits(max_asset_texture_pixels=40))


SWAP_AFTER_CONFINE = """
import os, sys
from pathlib import Path
import glshade, glshade.limits as limits
real = limits.confine
looks = []

def confine_then_swap(asset, reference, *args, **kwargs):
    # the race: the file is regular when confine looks, a FIFO when it is read
    resolved = real(asset, reference, *args, **kwargs)
    if resolved.name == "tex.png":
        looks.append(resolved)
        if len(looks) == int(sys.argv[2]):
            resolved.unlink()
            os.mkfifo(resolved)
    return resolved

limits.confine = confine_then_swap
glshade.loaders.confine = confine_then_swap
try:
    glshade.load_scene(sys.argv[1])
    print("loaded")
except ValueError as exc:
    print(type(exc).__name__, exc)
"""


@pytest.mark.parametrize("kind", ["ply", "obj"])
def test_a_file_swapped_for_a_fifo_after_confine_is_not_waited_on(tmp_path, kind):
    import subprocess
    import sys

    (tmp_path / "tex.png").write_bytes(encode_png(np.full((4, 4, 3), 9, np.uint8)))
    if kind == "ply":
        path = tmp_path / "tri.ply"
        path.write_text(PLY_NAMING.format(name="tex.png"))
    else:
        path = write_obj(tmp_path, "quad.mtl", "tex.png")
    look = {"ply": "1", "obj": "2"}[kind]  # obj: after glshade's MTL read, at trimesh's
    done = subprocess.run([sys.executable, "-c", SWAP_AFTER_CONFINE, path, look],
                          capture_output=True, text=True, timeout=60, check=True)  # fmt: skip
    assert "tex.png is a FIFO, not a regular file" in done.stdout, done.stdout + done.stderr


# Found by scripts/fuzz_inputs.py (issue 24's mutation fuzzer); one test per finding.


@pytest.mark.parametrize("where", ["mtllib", "map_Kd"])
def test_a_name_with_a_nul_byte_is_refused_by_name(tmp_path, where):
    """It was a bare ValueError ("embedded null byte") from os.path."""
    (tmp_path / "tex.png").write_bytes(encode_png(np.full((4, 4, 3), 9, np.uint8)))
    obj = write_obj(tmp_path, "m.mtl", "tex.png\x00.jpg")
    if where == "mtllib":
        obj.write_text(quad_obj("bad\x00.mtl"))
    with pytest.raises(RefusedInput, match=r"refers to '(bad|tex\.png)\\x00.*a name with a NUL"):
        glshade.load_scene(obj)


def test_file_names_repeated_past_the_limit_are_refused_before_any_is_resolved(tmp_path):
    """20,000 'map_Kd tex.png' lines in a 300 kB MTL took 25 s (a path resolution and a
    header read each, in glshade and again in trimesh); the names are counted first."""
    (tmp_path / "tex.png").write_bytes(encode_png(np.full((4, 4, 3), 9, np.uint8)))
    obj = write_obj(tmp_path, "m.mtl", "tex.png")
    mtl = tmp_path / "m.mtl"
    mtl.write_text(mtl.read_text() + "map_Kd tex.png\n" * 20_000)
    with pytest.raises(RefusedInput, match=r"file names \(at m\.mtl\): 20,002 exceeds .*max_refe"):
        glshade.load_scene(obj)
    mtl.write_text(mtl.read_text().replace("map_Kd tex.png\n" * 19_990, ""))
    assert glshade.load_scene(obj).items  # 12 names: well within the limit
    with pytest.raises(RefusedInput, match=r"quad\.obj: mtllib lines: 3 exceeds"):
        (tmp_path / "quad.obj").write_text(quad_obj("m.mtl m.mtl") + "mtllib m.mtl\nmtllib m.mtl\n")
        glshade.load_scene(obj, limits=Limits(max_references=2))
    doc = gltf("data:application/octet-stream;base64," + "A" * 48)
    doc["images"] = [{"uri": "tex.png"}] * 3
    (tmp_path / "many.gltf").write_text(json.dumps(doc))
    with pytest.raises(RefusedInput, match=r"many\.gltf: file names \(at many\.gltf\): 4 exceeds"):
        glshade.load_scene(tmp_path / "many.gltf", limits=Limits(max_references=3))
