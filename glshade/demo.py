"""Built-in procedural scenes: no data file needed."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .scene import Camera, Light, Material, Mesh, Object, PointLight, Scene

__all__ = [
    "icosphere",
    "torus",
    "demo_scene",
    "framing_camera",
    "default_lights",
    "make_scene",
]


def icosphere(subdivisions: int = 1, radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """An icosphere: the icosahedron subdivided, its vertices pushed onto the sphere.

    Parameters
    ----------
    subdivisions : int
        Times each triangle is split in four (>= 0).
    radius : float
        The sphere's radius; it is centred on the origin.

    Returns
    -------
    vertices : numpy.ndarray
        (V, 3) float64.
    faces : numpy.ndarray
        (T, 3) int, T = 20 * 4**subdivisions, counter-clockwise seen from outside.

    Raises
    ------
    ValueError
        When ``subdivisions`` < 0.

    Examples
    --------
    >>> v, f = icosphere(2)
    >>> v.shape, f.shape
    ((162, 3), (320, 3))
    >>> bool(np.allclose(np.linalg.norm(v, axis=1), 1.0))
    True
    """
    if subdivisions < 0:
        raise ValueError(f"subdivisions: must be >= 0, got {subdivisions}")
    t = (1.0 + 5.0**0.5) / 2.0
    v = np.array(
        [
            [-1, t, 0],
            [1, t, 0],
            [-1, -t, 0],
            [1, -t, 0],
            [0, -1, t],
            [0, 1, t],
            [0, -1, -t],
            [0, 1, -t],
            [t, 0, -1],
            [t, 0, 1],
            [-t, 0, -1],
            [-t, 0, 1],
        ],
        dtype=np.float64,
    )
    f = np.array(
        [
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ],
        dtype=np.int64,
    )
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(subdivisions):
        edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        mid = v[unique].mean(axis=1)
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = inverse.reshape(3, -1).T + len(v)  # midpoints of edges 01, 12, 20
        v = np.concatenate([v, mid])
        a, b, c = f.T
        ab, bc, ca = m.T
        f = np.concatenate(
            [np.stack(x, axis=1) for x in ((a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca))]
        )
    return v * radius, f


def torus(
    major: float = 1.0, minor: float = 0.35, n_major: int = 48, n_minor: int = 24
) -> tuple[np.ndarray, np.ndarray]:
    """A torus about the z axis, centred on the origin, with outward winding.

    Parameters
    ----------
    major : float
        Distance from the centre to the tube's centre.
    minor : float
        The tube's radius.
    n_major, n_minor : int
        Segments around the z axis and around the tube.

    Returns
    -------
    vertices : numpy.ndarray
        (n_major * n_minor, 3) float64.
    faces : numpy.ndarray
        (2 * n_major * n_minor, 3) int.
    """
    u = np.linspace(0, 2 * np.pi, n_major, endpoint=False)
    w = np.linspace(0, 2 * np.pi, n_minor, endpoint=False)
    uu, ww = np.meshgrid(u, w, indexing="ij")
    r = major + minor * np.cos(ww)
    v = np.stack([r * np.cos(uu), r * np.sin(uu), minor * np.sin(ww)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    f = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    return v, f


def framing_camera(
    mesh: Mesh | np.ndarray,
    rows: int = 512,
    cols: int = 512,
    direction: np.ndarray | None = None,
    up: np.ndarray | None = None,
    fov_deg: float = 40.0,
) -> Camera:
    """A look-at camera that fits a bounding sphere in view from ``direction``.

    Parameters
    ----------
    mesh : Mesh or (2, 3) float
        What to frame: a mesh, or a box (lowest and highest corner), world space.
    rows, cols : int
        The image's height M and width N in pixels.
    direction : (3,) float, optional
        From the centre towards the camera, world space (default: (0, -1, 0.35)).
    up : (3,) float, optional
        The camera's up vector, world space (default: +z).
    fov_deg : float
        Vertical field of view in degrees.

    Returns
    -------
    Camera
        Focal length 1, the sensor sized to the field of view and the aspect ratio.
    """
    lo, hi = mesh.bounds if isinstance(mesh, Mesh) else np.asarray(mesh, dtype=float)
    centre, radius = (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)) / 2, 1e-9)
    d = np.array([0.0, -1.0, 0.35]) if direction is None else np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    distance = radius / np.sin(np.radians(fov_deg) / 2) * 1.05
    H = W = 2 * np.tan(np.radians(fov_deg) / 2)  # sensor of focal length 1
    if cols != rows:
        W = H * cols / rows
    return Camera.look_at(
        centre + distance * d,
        centre,
        np.array([0.0, 0.0, 1.0]) if up is None else up,
        1.0,
        H,
        W,
        rows,
        cols,
    )


def default_lights(camera: Camera, bounds: Mesh | np.ndarray) -> list[PointLight]:
    """The default light of a scene given without lights (the CLI, batch and make_scene).

    One white point light above, to the left of and a little behind the camera, at the
    camera's distance from the centre of ``bounds``.

    Parameters
    ----------
    camera : Camera
        The camera the light is placed from.
    bounds : Mesh or (2, 3) float
        The lit mesh, or a box (lowest and highest corner), world space.

    Returns
    -------
    list of PointLight
        One light of intensity (1, 1, 1), world space.
    """
    lo, hi = bounds.bounds if isinstance(bounds, Mesh) else np.asarray(bounds, dtype=float)
    centre = (lo + hi) / 2
    x, y, _ = camera.rotation
    offset = camera.position - centre
    r = np.linalg.norm(offset)
    return [PointLight(centre + offset + r * (0.6 * y - 0.5 * x), (1.0, 1.0, 1.0))]


def make_scene(
    source: Mesh | Object | Sequence[Object],
    camera: Camera | None = None,
    lights: Sequence[Light] | None = None,
    Ia: Any = (0.3, 0.3, 0.3),
    bC: Any = (1.0, 1.0, 1.0),
    size: tuple[int, int] = (512, 512),
    fov_deg: float = 40.0,
) -> Scene:
    """A Scene from a mesh or objects, as the CLI and batch build one.

    Parameters
    ----------
    source : Mesh, Object or sequence of Object
        What the scene holds.
    camera : Camera, optional
        None frames the scene (``framing_camera``) at ``size`` with a vertical field of
        view of ``fov_deg``.
    lights : sequence of PointLight, optional
        None gives ``default_lights``; an empty list gives none (ambient only).
    Ia, bC : (3,) float
        Ambient light and background colour.
    size : (int, int)
        (rows, cols): the height M and width N of a framed camera's image.
    fov_deg : float
        A framed camera's vertical field of view in degrees.

    Returns
    -------
    Scene
        One mesh when ``source`` is a Mesh, else objects.
    """
    objects = (source,) if isinstance(source, (Mesh, Object)) else tuple(source)
    objects = tuple(Object(o) if isinstance(o, Mesh) else o for o in objects)
    probe = Scene(objects=objects, camera=camera or _unit_camera())
    if camera is None:
        camera = framing_camera(probe.bounds, size[0], size[1], fov_deg=fov_deg)
    if lights is None:
        lights = default_lights(camera, probe.bounds)
    if len(objects) == 1 and isinstance(source, Mesh):
        return Scene(mesh=source, camera=camera, lights=lights, Ia=Ia, bC=bC)
    return Scene(objects=objects, camera=camera, lights=lights, Ia=Ia, bC=bC)


def _unit_camera() -> Camera:
    return Camera.look_at((0.0, -1.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 1, 1, 1, 1, 1)


def demo_scene(rows: int = 512, cols: int = 512) -> Scene:
    """The built-in scene: a coarse icosphere with per-vertex colour and a sharp highlight.

    Its 320 triangles show Gouraud's faceted highlight against Phong's round one.

    Parameters
    ----------
    rows, cols : int
        The image's height M and width N in pixels.

    Returns
    -------
    Scene
        The sphere, a framing camera, one light, ambient light 0.35 and a white background.

    Examples
    --------
    >>> scene = demo_scene(48, 64)
    >>> len(scene.mesh.faces), len(scene.lights)
    (320, 1)
    """
    v, f = icosphere(2)
    hue = 0.5 + 0.5 * v[:, 2:3]
    colors = np.concatenate([0.9 - 0.5 * hue, 0.35 + 0.3 * hue, 0.3 + 0.6 * hue], axis=1)
    material = Material(ka=0.5 * colors, kd=0.75 * colors, ks=(0.8, 0.8, 0.8), ncoeff=24.0)
    mesh = Mesh(v, f, material)
    camera = framing_camera(mesh, rows, cols, direction=np.array([0.0, -1.0, 0.25]))
    return Scene(
        mesh=mesh,
        camera=camera,
        lights=default_lights(camera, mesh),
        Ia=(0.35, 0.35, 0.35),
        bC=(1.0, 1.0, 1.0),
    )
