"""Loaders: the seed's .mat format and mesh files through trimesh."""

from __future__ import annotations

import errno
import os

import numpy as np
import pytest
import scipy.io

import glshade
from glshade.demo import icosphere


def write_seed_mat(path, n_lights=1):
    """A small scene in the seed's layout: 3 x n arrays, 1-based uint16 faces, uint8 scalars."""
    v, f = icosphere(1)
    c = 0.5 + 0.25 * v
    scipy.io.savemat(
        path,
        {
            "R": v.T * 10,
            "F": (f.T + 1).astype(np.uint16),
            "ka": 0.5 * c.T,
            "kd": 0.75 * c.T,
            "ks": c.T,
            "ncoeff": np.uint8(4),
            "Ia": np.full((3, 1), 0.75),
            "S": np.tile(np.array([[15], [40], [60]], np.uint8), (1, n_lights)),
            "I0": np.ones((3, n_lights), np.uint8),
            "C": np.array([[0.0], [-60.0], [10.0]]),
            "K": np.zeros((3, 1)),
            "u": np.array([[0.0], [0.0], [1.0]]),
            "f": np.uint8(70),
            "H": np.uint8(15),
            "W": np.uint8(15),
            "M": np.uint16(100),
            "N": np.uint16(120),
            "bC": np.ones((3, 1), np.uint8),
        },
    )
    return v * 10, f


def test_load_mat_transposes_rebases_and_casts(tmp_path):
    v, f = write_seed_mat(tmp_path / "s.mat", n_lights=2)
    scene = glshade.load_mat(tmp_path / "s.mat")
    np.testing.assert_allclose(scene.mesh.vertices, v)
    np.testing.assert_array_equal(scene.mesh.faces, f)
    assert scene.mesh.material.ka.shape == (len(v), 3) and scene.mesh.material.ncoeff == 4.0
    assert scene.S.shape == (2, 3) and scene.S.dtype == np.float64
    np.testing.assert_array_equal(scene.S[0], [15, 40, 60])
    c = scene.camera
    assert (c.rows, c.cols) == (100, 120)
    # f/W in float64: 70 * 120 / 15 = 560 (uint8 arithmetic would truncate)
    assert (c.fx, c.fy, c.cx, c.cy) == (560.0, 70 * 100 / 15, 60.0, 50.0)
    np.testing.assert_array_equal(scene.bC, [1, 1, 1])


def test_load_mat_errors_name_the_field(tmp_path):
    write_seed_mat(tmp_path / "s.mat")
    data = scipy.io.loadmat(tmp_path / "s.mat")
    del data["ks"]
    scipy.io.savemat(
        tmp_path / "missing.mat", {k: v for k, v in data.items() if not k.startswith("__")}
    )
    with pytest.raises(ValueError, match="ks"):
        glshade.load_mat(tmp_path / "missing.mat")
    (tmp_path / "junk.mat").write_bytes(b"MATLAB 5.0 not really" * 10)
    with pytest.raises(ValueError, match="path"):
        glshade.load_mat(tmp_path / "junk.mat")
    data = scipy.io.loadmat(tmp_path / "s.mat")
    data["F"] = data["F"] + 1000
    scipy.io.savemat(
        tmp_path / "range.mat", {k: v for k, v in data.items() if not k.startswith("__")}
    )
    with pytest.raises(ValueError, match="faces"):
        glshade.load_mat(tmp_path / "range.mat")


def test_the_seed_duck_loads(duck):
    assert duck.mesh.vertices.shape == (8758, 3) and duck.mesh.faces.shape == (17504, 3)
    assert duck.mesh.faces.min() == 0 and duck.mesh.faces.max() == 8757
    assert duck.mesh.material.per_vertex and duck.mesh.material.ncoeff == 4.0
    assert (duck.camera.rows, duck.camera.cols) == (1200, 1200)
    np.testing.assert_allclose(duck.camera.fx, 70 * 1200 / 15)
    np.testing.assert_array_equal(duck.S, [[15, 40, 60]])


def test_load_mesh_uses_vertex_colours_and_overrides(tmp_path):
    import trimesh

    v, f = icosphere(1)
    colors = np.tile([[200, 100, 50, 255]], (len(v), 1)).astype(np.uint8)
    trimesh.Trimesh(v, f, vertex_colors=colors, process=False).export(tmp_path / "m.ply")
    mesh = glshade.load_mesh(tmp_path / "m.ply", ncoeff=8)
    c = np.array([200, 100, 50]) / 255
    np.testing.assert_allclose(mesh.material.ks, np.tile(c, (len(v), 1)))
    np.testing.assert_allclose(mesh.material.ka, np.tile(0.5 * c, (len(v), 1)))
    assert mesh.material.ncoeff == 8
    trimesh.Trimesh(v, f, process=False).export(tmp_path / "m.obj")
    plain = glshade.load_mesh(tmp_path / "m.obj", kd=(0.1, 0.2, 0.3))
    np.testing.assert_allclose(plain.material.kd, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(plain.material.ks, [0.8, 0.8, 0.8])
    assert len(plain.faces) == len(f)


def test_load_mesh_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="path"):
        glshade.load_mesh(tmp_path / "nope.obj")
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat nonsense\n")
    with pytest.raises(ValueError, match="path"):
        glshade.load_mesh(tmp_path / "bad.ply")


def test_png_writing_is_atomic(tmp_path, monkeypatch):

    from glshade.image import write_png

    path = write_png(tmp_path / "a" / "x.png", np.zeros((4, 5, 3), np.uint8))
    assert path.is_file()
    real = os.write

    def half_then_fail(fd, data):
        real(fd, data[: len(data) // 2])
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "write", half_then_fail)
    with pytest.raises(OSError, match="b.png: could not be written"):
        write_png(tmp_path / "b.png", np.zeros((4, 5, 3), np.uint8))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]  # no partial or temp file


def test_writes_are_durable_before_their_name_points_at_them(tmp_path, monkeypatch):
    # a power loss must leave the old file or the whole new one: the temporary file is
    # fsynced before the rename, the folder after it
    import os

    from glshade.image import write_png

    events: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd: int) -> None:
        events.append("fsync dir" if os.path.isdir(f"/proc/self/fd/{fd}") else "fsync file")
        real_fsync(fd)

    def replace(src, dst) -> None:
        events.append("replace")
        real_replace(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    write_png(tmp_path / "x.png", np.zeros((4, 5, 3), np.uint8))
    assert events == ["fsync file", "replace", "fsync dir"]
    events.clear()
    monkeypatch.setenv("GLSHADE_FSYNC", "0")  # left to the operating system
    write_png(tmp_path / "y.png", np.zeros((4, 5, 3), np.uint8))
    assert events == ["replace"]


def test_a_write_through_a_symlink_writes_what_it_names(tmp_path):
    # the rename replaced the link itself: link.png became a file, real.png kept the old
    from glshade.image import write_png

    real, link = tmp_path / "real.png", tmp_path / "link.png"
    write_png(real, np.zeros((4, 5, 3), np.uint8))
    link.symlink_to(real.name)
    write_png(link, np.full((6, 7, 3), 200, np.uint8))
    assert link.is_symlink() and os.readlink(link) == "real.png"
    from PIL import Image as PILImage

    assert PILImage.open(real).size == (7, 6)


def test_files_written_together_are_renamed_in_order_at_the_end(tmp_path, monkeypatch):
    # each file's bytes fsynced as it is written; at the block's end the renames in
    # order, each folder fsynced once, the others' before the last file's rename
    from glshade.image import is_temporary_name, write_text, written_together

    events: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd: int) -> None:
        target = os.readlink(f"/proc/self/fd/{fd}")
        kind = "dir" if os.path.isdir(target) else "file"
        events.append(f"fsync {kind} {os.path.basename(target)}")
        real_fsync(fd)

    def replace(src, dst) -> None:
        events.append(f"replace {os.path.relpath(dst, tmp_path)}")
        real_replace(src, dst)

    (tmp_path / "a").mkdir()  # (the folders a write makes: the test below)
    (tmp_path / "b").mkdir()
    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    with written_together():
        write_text(tmp_path / "a" / "1.txt", "one")
        with written_together():  # part of the outer block
            write_text(tmp_path / "b" / "2.txt", "two")
        write_text(tmp_path / "a" / "3.txt", "three")
        assert all(is_temporary_name(p.name) for p in tmp_path.glob("*/*"))
        assert len(list(tmp_path.glob("*/*"))) == 3  # written, none in place yet
    assert all(e.startswith("fsync file .") for e in events[:3])  # the temporary files
    assert events[3:] == [
        "replace a/1.txt",
        "replace b/2.txt",
        "fsync dir a",
        "fsync dir b",
        "replace a/3.txt",
        "fsync dir a",
    ]
    assert (tmp_path / "a" / "3.txt").read_text() == "three"
    assert sorted(p.name for p in tmp_path.glob("*/*")) == ["1.txt", "2.txt", "3.txt"]


def test_an_error_inside_written_together_renames_nothing(tmp_path):
    from glshade.image import write_text, written_together

    write_text(tmp_path / "old.txt", "old")
    with pytest.raises(RuntimeError, match="stop"), written_together():
        write_text(tmp_path / "old.txt", "new")
        write_text(tmp_path / "new.txt", "new")
        raise RuntimeError("stop")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.txt"]  # no temporary left
    assert (tmp_path / "old.txt").read_text() == "old"


def test_a_written_file_gets_the_usual_mode(tmp_path):
    from glshade.image import write_text

    old = os.umask(0o027)
    try:
        path = write_text(tmp_path / "x.txt", "x")
    finally:
        os.umask(old)
    assert (path.stat().st_mode & 0o777) == 0o640


def test_an_inner_block_that_fails_drops_only_its_own_files(tmp_path):
    from glshade.image import write_text, written_together

    with written_together():
        write_text(tmp_path / "kept.txt", "kept")
        with pytest.raises(RuntimeError), written_together():
            write_text(tmp_path / "dropped.txt", "dropped")
            raise RuntimeError("inner")
        write_text(tmp_path / "last.txt", "last")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.txt", "last.txt"]


def test_writing_leaves_pythons_random_state_alone(tmp_path):
    import random

    from glshade.image import write_text

    random.seed(0)
    expected = random.random()
    random.seed(0)
    write_text(tmp_path / "x.txt", "x")
    assert random.random() == expected


def test_a_devices_temporary_file_is_the_process_s_alone(tmp_path, monkeypatch):
    # written to the system's temporary folder, then copied to the device: 0600 meanwhile
    import shutil
    import stat

    from glshade.image import write_text

    modes = []
    real = shutil.copyfileobj

    def copy(src, dst, *args):
        modes.append(stat.S_IMODE(os.fstat(src.fileno()).st_mode))
        real(src, dst, *args)

    monkeypatch.setattr(shutil, "copyfileobj", copy)
    old = os.umask(0o022)
    try:
        write_text("/dev/null", "private")
    finally:
        os.umask(old)
    assert modes == [0o600]


def test_a_frames_record_line_is_fsynced_as_its_files_are(tmp_path, monkeypatch):
    # a frame the journal calls done has its cameras.jsonl line on disk too
    from glshade.batch.worker import append_line

    events: list[str] = []
    real_fsync = os.fsync

    def fsync(fd: int) -> None:
        events.append("dir" if os.path.isdir(f"/proc/self/fd/{fd}") else "file")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    path = tmp_path / "frames" / "cameras.jsonl"
    append_line(path, {"view": 0})
    append_line(path, {"view": 1})
    # the new folder's name in its parent, the line, the new file's name; then the line
    assert events == ["dir", "file", "dir", "file"]
    assert path.read_text() == '{"view": 0}\n{"view": 1}\n'
    events.clear()
    monkeypatch.setenv("GLSHADE_FSYNC", "0")
    append_line(path, {"view": 2})
    assert events == []


def test_the_folders_a_write_makes_are_fsynced_in_their_parents(tmp_path, monkeypatch):
    from glshade.image import write_text

    synced: list[str] = []
    real_fsync = os.fsync

    def fsync(fd: int) -> None:
        target = os.readlink(f"/proc/self/fd/{fd}")
        if os.path.isdir(target):
            synced.append(os.path.relpath(target, tmp_path))
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    write_text(tmp_path / "a" / "b" / "x.txt", "x")
    assert synced == [".", "a", "a/b"]  # a's name in tmp_path, b's in a; then x's in b
    synced.clear()
    write_text(tmp_path / "a" / "b" / "y.txt", "y")
    assert synced == ["a/b"]  # the folders are there: only the new file's name
