"""Long runs on one Renderer: memory stays flat and GL objects are given back.
scripts/soak.py runs the 10,000-frame version and prints its figures."""

from __future__ import annotations

import gc

import numpy as np

import glshade
from glshade.batch import resident_mb as rss_mb
from glshade.compose import default_lights, framing_camera
from glshade.demo import icosphere, torus

RSS_GROWTH_MB = 50


def frames(n: int, rows: int = 96, cols: int = 128):
    """Scenes with a new camera and light every frame and a new mesh every 25 frames."""
    rng = np.random.default_rng(0)
    shapes = [icosphere(2), icosphere(3), torus(n_major=32, n_minor=16)]
    mesh = None
    for i in range(n):
        if i % 25 == 0:
            v, f = shapes[(i // 25) % len(shapes)]
            mesh = glshade.Mesh(v * (1 + 0.1 * rng.random()), f)
        assert mesh is not None
        direction = rng.normal(size=3)
        camera = framing_camera(mesh, rows, cols, direction=direction)
        lights = default_lights(camera, mesh)[: 1 + i % 2]
        shading = ("flat", "gouraud", "phong")[i % 3]
        yield glshade.Scene(mesh=mesh, camera=camera, lights=lights), shading


def test_memory_is_flat_and_gl_objects_return(renderer):
    for scene, shading in frames(60):  # warm up: every program, caches at size
        renderer.render(scene, shading=shading)
    renderer.forget()
    start = renderer.live_objects()
    gc.collect()
    rss0 = rss_mb()
    for scene, shading in frames(600):
        image = renderer.render(scene, shading=shading)
        assert image.mask.any()
    gc.collect()
    growth = rss_mb() - rss0
    assert growth < RSS_GROWTH_MB, f"resident memory grew by {growth:.1f} MB"
    live = renderer.live_objects()
    assert live["meshes"] <= glshade.gl.renderer.MESH_CACHE_SIZE
    del scene, image
    gc.collect()
    renderer.forget()
    end = renderer.live_objects()
    assert end == start and end["mesh objects"] == 0
    assert renderer.ctx.error == "GL_NO_ERROR"


def test_dropped_meshes_release_their_buffers(renderer):
    renderer.forget()
    v, f = icosphere(2)
    camera = framing_camera(glshade.Mesh(v, f), 32, 32)
    for k in range(3):
        mesh = glshade.Mesh(v * (k + 1), f)
        renderer.render(glshade.Scene(mesh=mesh, camera=camera))
        del mesh
    gc.collect()
    renderer.render(glshade.Scene(mesh=glshade.Mesh(v, f), camera=camera))
    assert renderer.live_objects()["meshes"] == 1  # the three dropped ones were freed


def test_a_crowd_seen_in_turn_with_another_scene_keeps_its_buffers(renderer, monkeypatch):
    """Older meshes are kept while their buffers fit MESH_CACHE_BYTES, not only
    MESH_CACHE_SIZE of them: a crowd of 20 distinct meshes drawn one by one (instancing
    off: a multi-draw keeps its meshes in a pool of its own), then a scene of one other
    mesh, keeps the crowd's buffers. With a budget of no bytes, only MESH_CACHE_SIZE
    older meshes stay."""
    from glshade.gl import renderer as gl_renderer

    renderer.forget()
    monkeypatch.setattr(renderer, "instancing", False)
    v, f = icosphere(1)
    meshes = [glshade.Mesh(v * (1 + 0.01 * k), f) for k in range(20)]
    objects = [
        glshade.Object(m, pose=np.eye(4) + np.eye(4, k=3) * (k - 10)) for k, m in enumerate(meshes)
    ]
    crowd = glshade.Scene(objects=objects, camera=framing_camera(glshade.Mesh(v * 12, f), 48, 64))
    other = glshade.Scene(mesh=glshade.Mesh(v * 2, f), camera=crowd.camera)
    renderer.render(crowd)
    renderer.render(other)
    assert renderer.live_objects()["meshes"] == 21
    monkeypatch.setattr(gl_renderer, "MESH_CACHE_BYTES", 0)
    renderer.render(other)
    assert renderer.live_objects()["meshes"] == 1 + gl_renderer.MESH_CACHE_SIZE
