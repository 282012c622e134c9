"""The parity corpus: small scenes that exercise shading, visibility and coverage."""

from __future__ import annotations

import numpy as np

import glshade
from glshade.compose import default_lights, framing_camera
from glshade.demo import icosphere, torus

SIZE = (72, 88)  # rows, cols: small, not square, so row/column mix-ups show


def _colored(v: np.ndarray, f: np.ndarray, ncoeff: float = 12.0) -> glshade.Mesh:
    c = 0.35 + 0.3 * (v - v.min(0)) / np.maximum(np.ptp(v, axis=0), 1e-9)
    return glshade.Mesh(v, f, glshade.Material(0.4 * c, 0.7 * c, 0.9 * c, ncoeff))


def _scene(mesh, n_lights=1, direction=None, **camera_kw):
    camera = framing_camera(mesh, *SIZE, direction=direction, **camera_kw)
    lights = default_lights(camera, mesh)
    if n_lights > 1:
        lo, hi = mesh.bounds
        centre, r = (lo + hi) / 2, np.linalg.norm(hi - lo)
        lights += [
            glshade.PointLight(
                centre + r * np.array([np.cos(k), np.sin(k), 0.7]), [0.5, 0.4 + 0.1 * k, 0.3]
            )
            for k in range(n_lights - 1)
        ]
    return glshade.Scene(
        mesh=mesh, camera=camera, lights=lights, Ia=(0.4, 0.4, 0.4), bC=(1.0, 1.0, 1.0)
    )


def grazing_plane() -> glshade.Scene:
    t = np.linspace(-3, 3, 7)
    x, y = np.meshgrid(t, t, indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    i, j = np.meshgrid(np.arange(6), np.arange(6), indexing="ij")
    a = (i * 7 + j).ravel()
    f = np.concatenate([np.stack([a, a + 7, a + 8], 1), np.stack([a, a + 8, a + 1], 1)])
    mesh = _colored(v, f, ncoeff=30.0)
    camera = glshade.Camera.look_at([0.0, -6.0, 0.35], [0, 0, 0], [0, 0, 1], 1.0, 0.5, 0.6, *SIZE)
    return glshade.Scene(
        mesh=mesh, camera=camera, lights=[glshade.PointLight([0, 2.5, 0.6])], Ia=(0.3, 0.3, 0.3)
    )


def triangle_soup(seed: int = 0, n: int = 60) -> glshade.Scene:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-1, 1, (n, 1, 3))
    v = (centres + rng.normal(scale=0.45, size=(n, 3, 3))).reshape(-1, 3)
    f = np.arange(3 * n).reshape(n, 3)
    return _scene(_colored(v, f), n_lights=2)


def through_the_near_plane() -> glshade.Scene:
    """A floor that runs under and behind the camera: triangles cross the near plane."""
    t = np.linspace(-10, 10, 5)
    x, y = np.meshgrid(t, t, indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.full(x.size, -1.0)], 1)
    i, j = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
    a = (i * 5 + j).ravel()
    f = np.concatenate([np.stack([a, a + 5, a + 6], 1), np.stack([a, a + 6, a + 1], 1)])
    camera = glshade.Camera.look_at(
        [0.3, 0.2, 0.0], [0.3, 5.0, -1.0], [0, 0, 1], 1.0, 0.8, 1.0, *SIZE, near=0.05
    )
    return glshade.Scene(
        mesh=_colored(v, f),
        camera=camera,
        lights=[glshade.PointLight([0, 3, 1.0])],
        Ia=(0.3, 0.3, 0.3),
    )


def corpus() -> dict[str, glshade.Scene]:
    scenes = {"demo": glshade.demo_scene(*SIZE)}
    for k in (0, 2, 4):
        scenes[f"icosphere{k}"] = _scene(_colored(*icosphere(k)), n_lights=1 + k // 2)
    scenes["torus"] = _scene(
        _colored(*torus(n_major=24, n_minor=12)), n_lights=2, direction=np.array([0.3, -1.0, 0.8])
    )
    scenes["grazing_plane"] = grazing_plane()
    scenes["soup"] = triangle_soup()
    scenes["near_plane"] = through_the_near_plane()
    return scenes
