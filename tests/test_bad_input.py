"""Bad input: clear errors naming the argument, no crash or hang on corrupted files, and a
Renderer that renders the next scene correctly after a failed one."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import glshade
from glshade.demo import icosphere

from .test_io import write_seed_mat

SETTINGS = settings(
    max_examples=60,
    deadline=5000,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)


def _valid_mesh_files() -> dict[str, bytes]:
    import trimesh

    v, f = icosphere(1)
    colors = np.tile([[200, 100, 50, 255]], (len(v), 1)).astype(np.uint8)
    mesh = trimesh.Trimesh(v, f, vertex_colors=colors, process=False)
    out = {}
    for ext in ("obj", "ply", "stl", "off"):
        data = mesh.export(file_type=ext)
        out[ext] = data.encode() if isinstance(data, str) else bytes(data)
    return out


MESH_FILES = _valid_mesh_files()


def _valid_mat() -> bytes:
    buf = io.BytesIO()
    write_seed_mat(buf)
    return buf.getvalue()


MAT_FILE = _valid_mat()

MESH_ARGUMENTS = {"path", "vertices", "faces", "normals", "ka", "kd", "ks", "ncoeff"}
MAT_ARGUMENTS = {"path", *"R F ka kd ks ncoeff Ia S I0 C K u f H W M N bC".split()}


def assert_names_the_argument(exc: ValueError, arguments: set[str], path) -> None:
    """A clean failure: 'argument: why', the argument one of ``arguments``, and a bad
    file named by its file name."""
    m = re.match(r"(\w+): ", str(exc))
    assert m is not None and m.group(1) in arguments, f"unclear error: {exc}"
    if m.group(1) == "path":
        assert path.name in str(exc), f"the error does not name the file: {exc}"


def assert_valid_mesh(mesh) -> None:
    assert isinstance(mesh, glshade.Mesh)
    assert mesh.vertices.ndim == 2 and mesh.vertices.shape[1] == 3
    assert np.all(np.isfinite(mesh.vertices))
    assert mesh.faces.ndim == 2 and mesh.faces.shape[1] == 3
    assert mesh.faces.min(initial=0) >= 0 and mesh.faces.max(initial=-1) < len(mesh.vertices)


def corrupt(data: bytes, cut: float, flips: list[tuple[float, int]]) -> bytes:
    b = bytearray(data[: max(1, int(len(data) * cut))])
    for where, value in flips:
        b[int(where * (len(b) - 1))] = value
    return bytes(b)


corruptions = st.tuples(
    st.floats(0.0, 1.0),
    st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 255)), max_size=8),
)


@SETTINGS
@given(ext=st.sampled_from(sorted(MESH_FILES)), how=corruptions)
def test_corrupted_mesh_files_fail_cleanly(tmp_path_factory, ext, how):
    path = tmp_path_factory.mktemp("m") / f"bad.{ext}"
    path.write_bytes(corrupt(MESH_FILES[ext], *how))
    try:
        mesh = glshade.load_mesh(path)
    except ValueError as exc:
        assert_names_the_argument(exc, MESH_ARGUMENTS, path)
    else:  # a corruption may still parse: then it is a valid Mesh
        assert_valid_mesh(mesh)


@SETTINGS
@given(data=st.binary(max_size=2048), ext=st.sampled_from(["obj", "ply", "stl", "off", "glb"]))
def test_random_bytes_as_a_mesh_fail_cleanly(tmp_path_factory, data, ext):
    path = tmp_path_factory.mktemp("r") / f"random.{ext}"
    path.write_bytes(data)
    try:
        mesh = glshade.load_mesh(path)
    except ValueError as exc:
        assert_names_the_argument(exc, MESH_ARGUMENTS, path)
    else:  # bytes that happen to parse (OBJ and STL readers skip what they do not know)
        assert_valid_mesh(mesh)


@SETTINGS
@given(how=corruptions)
def test_corrupted_mat_files_fail_cleanly(tmp_path_factory, how):
    path = tmp_path_factory.mktemp("mat") / "bad.mat"
    path.write_bytes(corrupt(MAT_FILE, *how))
    try:
        scene = glshade.load_mat(path)
    except ValueError as exc:
        assert_names_the_argument(exc, MAT_ARGUMENTS, path)
    else:  # a corruption that still parses is a whole, valid scene
        assert isinstance(scene, glshade.Scene)
        assert_valid_mesh(scene.mesh)
        assert scene.camera.rows > 0 and scene.camera.cols > 0
        assert np.all(np.isfinite(scene.S)) and np.all(np.isfinite(scene.I0))


@SETTINGS
@given(data=st.binary(max_size=2048))
@example(data=bytes(200))  # long enough, no endian indicator
@example(data=b"\x89HDF" + bytes(600))  # MATLAB v7.3
@example(data=MAT_FILE[:128] + bytes(range(256)) * 4)  # a valid header, then garbage
@example(data=MAT_FILE[: len(MAT_FILE) // 2])  # cut in the middle of a variable
def test_random_bytes_as_a_mat_file_fail_cleanly(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("matr") / "random.mat"
    path.write_bytes(data)
    with pytest.raises(ValueError) as info:
        glshade.load_mat(path)
    assert_names_the_argument(info.value, MAT_ARGUMENTS, path)


def test_mat_values_are_validated(tmp_path):
    write_seed_mat(tmp_path / "s.mat")
    for key, bad, name in (
        ("R", np.nan, "vertices"),
        ("ncoeff", -1, "ncoeff"),
        ("S", np.inf, "S"),
        ("M", 0, "M"),
        ("M", np.inf, "M: expected a whole number"),  # was OverflowError from int(inf)
        ("N", 2.5, "N: expected a whole number"),
    ):
        data = {
            k: v for k, v in scipy.io.loadmat(tmp_path / "s.mat").items() if not k.startswith("__")
        }
        data[key] = np.full_like(data[key], bad, dtype=np.float64)
        scipy.io.savemat(tmp_path / "b.mat", data)
        with pytest.raises(ValueError, match=name):
            glshade.load_mat(tmp_path / "b.mat")


def test_a_failed_render_leaves_the_renderer_working(renderer, monkeypatch):
    good = glshade.demo_scene(48, 48)
    want = renderer.render(good).color.copy()
    too_big = good.replace(camera=good.camera.with_resolution(8, renderer.max_size + 1))
    with pytest.raises(ValueError, match="N:"):
        renderer.render(too_big)
    np.testing.assert_array_equal(renderer.render(good).color, want)
    # a failure in the middle of a frame, after GL state was changed
    from glshade.gl import renderer as module

    def broken(*args, **kwargs):
        raise RuntimeError("injected failure")

    monkeypatch.setattr(module._MeshBuffers, "vertex_array", broken)
    with pytest.raises(RuntimeError, match="injected"):
        renderer.render(glshade.demo_scene(32, 40))
    monkeypatch.undo()
    assert renderer.ctx.error == "GL_NO_ERROR"
    np.testing.assert_array_equal(renderer.render(good).color, want)
    with pytest.raises(ValueError, match="scene"):
        renderer.render("not a scene")  # type: ignore[arg-type]
    np.testing.assert_array_equal(renderer.render(good).color, want)
