"""Built-in procedural scenes: no data file needed."""

from __future__ import annotations

from typing import Any

import numpy as np

from .compose import default_lights, framing_camera
from .scene import (
    Camera,
    DirectionalLight,
    Light,
    Material,
    Mesh,
    Object,
    PointLight,
    Scene,
    SpotLight,
    Texture,
)

__all__ = [
    "icosphere",
    "torus",
    "demo_scene",
    "pattern_texture",
    "spherical_uv",
    "textured_by_longitude",
    "grazing_plane_scene",
    "textured_duck",
    "write_textured_glb",
    "box_mesh",
    "SHADOW_SCENES",
    "shadow_scene",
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


def pattern_texture(
    size: int = 64, seed: int = 0, contrast: float = 0.6, noise: float = 0.02
) -> np.ndarray:
    """(size, size, 3) uint8: a seamless colour pattern (sums of periodic waves) plus
    texel noise of standard deviation ``noise``, for textured tests and figures.

    Parameters
    ----------
    size : int
        Texels a side.
    seed : int
        Seeds the waves and the noise: the same seed gives the same pattern.
    contrast : float
        The waves' amplitude (three per channel, each ``contrast / 6``, about grey 0.5).
    noise : float
        The noise's standard deviation, in colour units (0 to 1).

    Returns
    -------
    numpy.ndarray
        (size, size, 3) uint8, rows top to bottom.

    Examples
    --------
    >>> pattern_texture(8).shape
    (8, 8, 3)
    """
    rng = np.random.default_rng(seed)
    t = (np.arange(size) + 0.5) / size * 2 * np.pi
    x, y = np.meshgrid(t, t)
    out = np.full((size, size, 3), 0.5)
    for c in range(3):
        for _ in range(3):
            kx, ky = rng.integers(1, 4, 2)
            phase = rng.random() * 2 * np.pi
            out[:, :, c] += contrast / 6 * np.sin(kx * x + ky * y + phase)
    out += rng.normal(0.0, noise, out.shape)
    return np.rint(np.clip(out, 0.0, 1.0) * 255).astype(np.uint8)


def spherical_uv(vertices: np.ndarray, centre: np.ndarray | None = None) -> np.ndarray:
    """(V, 2) texture coordinates by longitude and latitude about ``centre`` (default: the
    box centre): u = atan2(y, x) / 2pi + 0.5, v = 1 - acos(z / r) / pi.

    Parameters
    ----------
    vertices : (V, 3) float
        Positions; x, y, z as given (the poles on the z axis).
    centre : (3,) float, optional
        Default: the centre of the vertices' box.

    Returns
    -------
    numpy.ndarray
        (V, 2) float64, u in [0, 1] and v in [0, 1] (1 at +z).

    Examples
    --------
    >>> spherical_uv(np.array([[1.0, 0, 0], [-1, 0, 0], [0, 0, 1], [0, 0, -1]]))
    array([[0.5, 0.5],
           [1. , 0.5],
           [0.5, 1. ],
           [0.5, 0. ]])
    """
    v = np.asarray(vertices, dtype=np.float64)
    c = (v.min(axis=0) + v.max(axis=0)) / 2 if centre is None else np.asarray(centre, float)
    d = v - c
    r = np.maximum(np.linalg.norm(d, axis=1), 1e-30)
    u = np.arctan2(d[:, 1], d[:, 0]) / (2 * np.pi) + 0.5
    return np.stack([u, 1.0 - np.arccos(np.clip(d[:, 2] / r, -1, 1)) / np.pi], axis=1)


def textured_by_longitude(mesh: Mesh, material: Material) -> Mesh:
    """``mesh`` with ``material`` and spherical_uv texture coordinates, its vertices split
    at the seam (u jumps from 1 to 0) as a modelling tool splits them: the corners of a
    triangle across it get copies with u + 1 (repeat wrapping continues the texture).
    Normals stay those of the unsplit mesh, so the shading is unchanged.

    Parameters
    ----------
    mesh : Mesh
    material : Material
        Replaces the mesh's (its per-vertex arrays, if any, would need the new vertex
        count).

    Returns
    -------
    Mesh
        The copies appended after the original vertices.

    Examples
    --------
    >>> v, f = icosphere(1)
    >>> textured = textured_by_longitude(Mesh(v, f), Material())
    >>> len(v), len(textured.vertices)
    (42, 46)
    """
    from .prepare import mesh_normals

    uv = spherical_uv(mesh.vertices)
    faces = mesh.faces.copy()
    u = uv[faces][:, :, 0]
    across = (u.max(axis=1) - u.min(axis=1)) > 0.5
    low = across[:, None] & (u < 0.5)  # the corners to move to u + 1
    copies = np.unique(faces[low])
    index = np.full(len(mesh.vertices), -1)
    index[copies] = len(mesh.vertices) + np.arange(len(copies))
    faces[low] = index[faces[low]]
    keep = np.concatenate([np.arange(len(mesh.vertices)), copies])
    uv = uv[keep]
    uv[len(mesh.vertices) :, 0] += 1.0
    normals = mesh_normals(mesh)[keep]
    return Mesh(mesh.vertices[keep], faces, material, normals=normals, uv=uv)


def grazing_plane_scene(rows: int = 120, cols: int = 160, repeats: float = 8.0) -> Scene:
    """A textured ground plane seen at a grazing angle, its texture repeated ``repeats``
    times in u and v (repeat wrapping), lit by one light: perspective and wrapping.

    Parameters
    ----------
    rows, cols : int
        The image's size.
    repeats : float
        How many times the texture repeats across the plane, in u and in v.

    Returns
    -------
    Scene
        A 20 x 20 plane z = 0 of 32 triangles, kd from ``pattern_texture(64)``.

    Examples
    --------
    >>> grazing_plane_scene(12, 16).n_faces
    32
    """
    n = 4
    g = np.linspace(-10.0, 10.0, n + 1)
    x, y = np.meshgrid(g, g)
    vertices = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    uv = (vertices[:, :2] + 10.0) / 20.0 * repeats
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    faces = np.concatenate(
        [np.stack([a, a + 1, a + n + 2], 1), np.stack([a, a + n + 2, a + n + 1], 1)]
    )
    texture = Texture(pattern_texture(64), wrap="repeat", name="pattern")
    material = Material(ka=(0.3, 0.3, 0.3), kd=texture, ks=(0.4, 0.4, 0.4), ncoeff=20.0)
    mesh = Mesh(vertices, faces, material, uv=uv)
    camera = Camera.look_at(
        (0.0, -9.5, 0.6), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 1.0, 0.75, 1.0, rows, cols
    )
    light = PointLight((2.0, -4.0, 3.0), (0.9, 0.9, 0.9))
    return Scene(mesh=mesh, camera=camera, lights=[light], Ia=(0.4, 0.4, 0.4), bC=(1, 1, 1))


def textured_duck(duck: Scene, noise: float = 0.0) -> Scene:
    """The seed duck with ka, kd and ks from one generated 256 x 256 texture (factors
    0.5, 0.8, 0.5), by longitude and latitude, split at the seam.

    Parameters
    ----------
    duck : Scene
        The seed's scene (``load_mat`` of hw3.mat): its first object's mesh is textured.
    noise : float
        Texel noise of the pattern (see pattern_texture).

    Returns
    -------
    Scene
        The duck's scene with the textured mesh (``textured_by_longitude``), the
        material's ncoeff kept.
    """
    mesh = duck.items[0].mesh
    texture = Texture(pattern_texture(256, seed=3, noise=noise), name="pattern")
    material = Material(
        ka=(0.5, 0.5, 0.5), kd=(0.8, 0.8, 0.8), ks=(0.5, 0.5, 0.5), ncoeff=mesh.material.ncoeff,
        ka_map=texture, kd_map=texture, ks_map=texture,
    )  # fmt: skip
    return duck.replace(mesh=textured_by_longitude(mesh, material))


def write_textured_glb(path: Any, n: int = 3) -> list[np.ndarray]:
    """Write a GLB (with trimesh) of ``n`` textured spheres, each a node under its own
    rotation and translation with its own base colour factor and texture; returns the
    nodes' poses in order.

    Parameters
    ----------
    path : str or os.PathLike
        The .glb file to write.
    n : int
        Spheres, ``ball0`` ... (the base colour's green is 255 - 60k, so at most 5).

    Returns
    -------
    list of (4, 4) float
        Each node's world_from_object pose.
    """
    import trimesh as _trimesh
    from PIL import Image

    trimesh: Any = _trimesh  # untyped library calls

    v, f = icosphere(3)
    sphere = textured_by_longitude(Mesh(v, f), Material())
    scene = trimesh.Scene()
    poses = []
    for k in range(n):
        image = Image.fromarray(pattern_texture(32, seed=k))
        material = trimesh.visual.material.PBRMaterial(
            name=f"m{k}", baseColorFactor=[255, 255 - 60 * k, 200, 255], baseColorTexture=image
        )
        visual = trimesh.visual.TextureVisuals(uv=sphere.uv, material=material)
        mesh = trimesh.Trimesh(
            sphere.vertices * (0.6 + 0.2 * k), sphere.faces, visual=visual, process=False
        )
        pose = trimesh.transformations.rotation_matrix(0.7 * k + 0.3, [1, 0.5 * k, 0.2])
        pose[:3, 3] = [1.6 * k - 1.6, 0.3 * k, 0.2 * (k % 2)]
        scene.add_geometry(mesh, node_name=f"ball{k}", geom_name=f"ball{k}", transform=pose)
        poses.append(pose)
    from .image import atomic_write

    atomic_write(path, lambda tmp: scene.export(tmp, file_type="glb"))
    return poses


def box_mesh(lo: Any, hi: Any) -> Mesh:
    """An axis-aligned box from corner ``lo`` to corner ``hi``: 12 triangles wound
    counter-clockwise seen from outside, each face with its own four vertices, so its
    vertex normals are the faces' (flat faces, sharp edges).

    Parameters
    ----------
    lo, hi : (3,) float
        Opposite corners, lo < hi.

    Returns
    -------
    Mesh

    Examples
    --------
    >>> box = box_mesh((0, 0, 0), (1, 2, 3))
    >>> box.bounds.tolist(), box.vertices.shape
    ([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]], (24, 3))
    """
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    corners = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)])
    points = lo + corners * (hi - lo)
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    vertices = np.array([points[i] for quad in quads for i in quad])
    faces = [(4 * q, 4 * q + 1, 4 * q + 2) for q in range(6)]
    faces += [(4 * q, 4 * q + 2, 4 * q + 3) for q in range(6)]
    return Mesh(vertices, np.array(faces))


#: The shadow corpus of SPEC section 14's measurements (scripts/bench_shadows.py): each
#: scene has one light that casts.
SHADOW_SCENES = ("sphere", "duck", "pole", "box", "between")


def shadow_scene(name: str, rows: int = 240, cols: int = 240) -> Scene:
    """One scene of the shadow corpus (SHADOW_SCENES), on a ground plane z = 0.

    - ``sphere``: a ball of radius 0.5 at height 1, a sun straight down and a little
      aslant;
    - ``duck``: the seed's duck standing on the ground, a sun from above and behind;
    - ``pole``: a thin pole (0.04 wide, 1.5 tall) under a sun 12 degrees over the
      horizon: a long, thin shadow;
    - ``box``: a box resting on the ground (its contact edges: peter-panning) under a
      spot light;
    - ``between``: a point light between two balls, shadows cast both ways (a cube map's
      faces).

    Parameters
    ----------
    name : str
        One of SHADOW_SCENES.
    rows, cols : int
        The image's size.

    Returns
    -------
    Scene

    Raises
    ------
    ValueError
        An unknown name.

    Examples
    --------
    >>> shadow_scene("box", 24, 24).light_counts
    (0, 0, 1)
    """
    if name not in SHADOW_SCENES:
        raise ValueError(f"name: expected one of {', '.join(SHADOW_SCENES)}, got {name!r}")
    material = Material(ka=(0.15,) * 3, kd=(0.7,) * 3, ks=(0.25,) * 3, ncoeff=16)
    ground = box_mesh((-2.0, -2.0, -0.05), (2.0, 2.0, 0.0))  # a slab: closed, its top z = 0
    objects: list[Object] = [Object(ground, None, material)]
    lights: list[Light]
    C, K = (0.0, -3.2, 3.2), (0.0, 0.0, 0.3)
    if name in ("sphere", "between"):
        v, f = icosphere(4, 0.5)
        ball = Mesh(v, f)
        for x in (-0.9, 0.9) if name == "between" else (0.0,):
            pose = np.eye(4)
            pose[:3, 3] = (x, 0.0, 1.0 if name == "sphere" else 0.6)
            objects.append(Object(ball, pose, material))
        light = PointLight((0.0, 0.2, 0.7)) if name == "between" else None
        lights = [light] if light else [DirectionalLight((0.25, 0.15, -1.0))]
    elif name == "pole":
        objects.append(Object(box_mesh((-0.02, -0.02, 0.0), (0.02, 0.02, 1.5)), None, material))
        elevation = np.radians(12.0)
        lights = [DirectionalLight((-np.cos(elevation), -0.3, -np.sin(elevation)))]
        C, K = (1.2, -3.4, 2.6), (-1.0, 0.0, 0.4)
    elif name == "box":
        objects.append(Object(box_mesh((-0.4, -0.3, 0.0), (0.4, 0.3, 0.6)), None, material))
        lights = [SpotLight((1.0, -0.6, 2.4), (-0.4, 0.25, -1.0), 25.0, 40.0)]
    else:  # the duck, scaled to about 1.2 high and stood on the ground
        from .data import duck

        seed = duck()
        mesh = seed.items[0].mesh
        lo, hi = mesh.bounds
        scale = 1.2 / float(hi[2] - lo[2])
        pose = np.diag([scale, scale, scale, 1.0])
        pose[:3, 3] = -scale * np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
        objects.append(Object(mesh, pose, material, allow_scale=True))
        lights = [DirectionalLight((0.35, 0.45, -1.0))]
        C, K = (-2.2, -2.6, 2.2), (0.0, 0.0, 0.5)
    camera = Camera.look_at(C, K, (0, 0, 1), 1.0, 0.9, 0.9 * cols / rows, rows, cols)
    return Scene(objects=objects, camera=camera, lights=lights, Ia=(1.0,) * 3, bC=(0.0,) * 3)
