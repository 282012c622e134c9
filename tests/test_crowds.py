"""Crowds and flat shading's layout: what the GPU is sent changes, no pixel does.

Flat shading draws an indexed layout whose provoking vertices carry their faces' values
(``glshade.gl.renderer.provoking_layout``); it is checked bit for bit against the
per-corner layout (three vertices a face) it replaced.
"""

from __future__ import annotations

import numpy as np
import pytest

import glshade
from glshade.demo import textured_by_longitude
from glshade.gl import renderer as gl_renderer

from .corpus import corpus

SCENES = corpus()


def per_corner_layout(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The layout flat shading drew before: every corner a row of its own."""
    n = 3 * len(faces)
    return np.arange(n), np.arange(n, dtype=np.uint32).reshape(-1, 3)


@pytest.mark.parametrize("seed", range(5))
def test_each_face_is_drawn_with_its_own_corners_and_provoking_vertex(seed):
    rng = np.random.default_rng(seed)
    n_vertices = int(rng.integers(3, 40))
    faces = rng.integers(0, n_vertices, size=(int(rng.integers(1, 80)), 3))
    rows, index = gl_renderer.provoking_layout(faces)
    corner_vertex = faces.reshape(-1)[rows]  # the mesh vertex of each row
    assert index.dtype == np.uint32 and index.shape == faces.shape
    assert np.array_equal(corner_vertex[index], faces)  # positions and uv: each corner's
    # the provoking (last) vertex of face t is the per-corner layout's corner 3t + 2
    assert np.array_equal(rows[index[:, 2]], 3 * np.arange(len(faces)) + 2)
    distinct_last = len(np.unique(faces[:, 2]))
    assert len(rows) == len(np.unique(faces)) + len(faces) - distinct_last


def test_the_duck_sends_fewer_vertices_than_three_a_face(duck):
    mesh = duck.items[0].mesh
    rows, _ = gl_renderer.provoking_layout(mesh.faces)
    assert len(rows) < 1.25 * len(mesh.faces) < 3 * len(mesh.faces)


def _textured() -> glshade.Scene:
    scene = SCENES["icosphere2"]
    texture = glshade.Texture(np.random.default_rng(1).uniform(0.2, 1.0, (16, 16, 3)))
    material = glshade.Material(kd=texture, ks=0.3)
    mesh = textured_by_longitude(scene.items[0].mesh, material)
    return glshade.Scene(mesh=mesh, camera=scene.camera, lights=scene.lights, Ia=scene.Ia)


@pytest.mark.parametrize("name", [*SCENES, "textured"])
@pytest.mark.parametrize("preset", ["default", "painter"])
def test_flat_shading_indexed_is_the_per_corner_image_bit_for_bit(
    renderer, monkeypatch, name, preset
):
    scene = _textured() if name == "textured" else SCENES[name]
    kwargs = {"shading": "flat"}
    if preset == "painter":
        kwargs["visibility"] = "painter"
    renderer.forget()  # layouts are built per mesh, once: build them anew each way
    indexed = renderer.render(scene, **kwargs)
    renderer.forget()
    monkeypatch.setattr(gl_renderer, "provoking_layout", per_corner_layout)
    per_corner = renderer.render(scene, **kwargs)
    renderer.forget()
    assert indexed.mask.any()
    for field in ("color", "depth", "mask"):
        assert np.array_equal(getattr(indexed, field), getattr(per_corner, field)), field
