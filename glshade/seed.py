"""The seed's own program, exactly (SPEC section 6): its input to the scanline fill.

Both renderers of ``preset="seed"`` start here (float64, NumPy): vertices projected and
snapped to the program's integer pixel grid, vertex normals and the per-vertex material
(terms not asked for zeroed, as the seed's demo does), triangles in the painter's order
(farthest first) with their corners sorted by scan position as ``sortrows`` sorts them,
and ``seed_light``, the program's lighting, which ``shaders/seed_common.glsl`` mirrors.
The scan itself is ``glshade.reference.seedscan`` (CPU) and ``glshade.gl.seed`` (GPU).

The program's image coordinates: a vertex's scan position ``y`` is ``floor(col)`` and its
span coordinate ``x`` is ``floor(row)`` of SPEC section 2's continuous (col, row), used as
MATLAB's 1-based indices: it writes ``X(x, y)``, pixel (row x - 1, column y - 1) of the
image, so its scanlines run along image columns and its image lies one pixel up and left
of section 2's (measured against the program's images: silhouette IoU 1.0 on all eight,
``scripts/seed_exact.py``). The continuous coordinates are section 2's, from the camera's
intrinsics; the program scales both axes by M/H and N/W in the other order and centres
columns on M/2, which is the same for its square sensor and image and is not copied.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import world_to_camera
from .normals import vertex_normals
from .scene import PointLight, RenderOptions, Scene

#: Snapped coordinates must stay within this many pixels of the image, so that the
#: shader's exact integer arithmetic (2 (x dy + k dx) + dy in int32) cannot overflow.
COORD_LIMIT = 8192


@dataclass(frozen=True)
class SeedFrame:
    """The program's input, per triangle in drawing order (painter's, farthest first).

    Corners are sorted as the program's ``sortrows`` sorts them: by scan position ``y``,
    then by ``x``, stable.

    Attributes
    ----------
    y, x : (T, 3) int64
        Corner scan position (1-based image column) and span coordinate (1-based row).
    values : (T, 3, 12) float64
        Per corner: the vertex normal (unit, world space), ka, kd, ks (zero for the terms
        not asked for).
    centroid : (T, 3) float64
        Pc, the lighting point of every pixel of the triangle (world space).
    ncoeff : (T,) float64
        The Phong exponent of the triangle's object.
    depth : (T,) float64
        Mean camera-space depth of the corners (the painter's key).
    obj, face : (T,) int64
        The scene object and its face.
    S, I0 : (L, 3) float64
        Point lights.
    Ia, C, bC : (3,) float64
        Ambient intensity, camera centre, background.
    rows, cols : int
    """

    y: np.ndarray
    x: np.ndarray
    values: np.ndarray
    centroid: np.ndarray
    ncoeff: np.ndarray
    depth: np.ndarray
    obj: np.ndarray
    face: np.ndarray
    S: np.ndarray
    I0: np.ndarray
    Ia: np.ndarray
    C: np.ndarray
    bC: np.ndarray
    rows: int
    cols: int

    @property
    def n_triangles(self) -> int:
        """T."""
        return len(self.y)


def check_scene(scene: Scene) -> None:
    """Raise for what the seed's program cannot draw: lights other than point lights,
    textures, an orthographic or distorted camera.

    Parameters
    ----------
    scene : Scene

    Raises
    ------
    ValueError
        Naming the argument, and the preset that can.
    """
    camera = scene.camera
    if camera.projection == "orthographic" or camera.dist is not None:
        raise ValueError(
            "camera: preset 'seed' is the seed's program, whose camera is a pinhole without "
            "distortion; preset 'seed-approx' takes an orthographic or distorted camera"
        )
    other = [type(light).__name__ for light in scene.lights if not isinstance(light, PointLight)]
    if other:
        raise ValueError(
            f"lights: preset 'seed' is the seed's program, which has point lights only, "
            f"got {', '.join(sorted(set(other)))}; preset 'seed-approx' takes any light"
        )
    for i, obj in enumerate(scene.items):
        assert obj.material is not None
        if obj.material.textured:
            raise ValueError(
                f"material of object {i}: preset 'seed' is the seed's program, which has no "
                "textures; preset 'seed-approx' takes them"
            )


def snap(scene: Scene, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The program's ``rasterize``: continuous (col, row) floored, 1-based.

    Parameters
    ----------
    scene : Scene
    points_world : (V, 3) float64

    Returns
    -------
    y, x : (V,) int64
        Scan position (1-based column index) and span coordinate (1-based row index);
        zero where the point is not in front of the camera.
    zc : (V,) float64
        Camera-space depth.
    """
    camera = scene.camera
    pc = world_to_camera(points_world, camera)
    zc = pc[:, 2]
    front = zc > 0
    safe = np.where(front, zc, 1.0)
    col = camera.cx + camera.fx * pc[:, 0] / safe
    row = camera.cy - camera.fy * pc[:, 1] / safe
    y = np.where(front, np.floor(col), 0.0)
    x = np.where(front, np.floor(row), 0.0)
    limit = COORD_LIMIT + max(camera.rows, camera.cols)
    far = front & ((np.abs(y) > limit) | (np.abs(x) > limit))
    y, x = np.where(far, 0.0, y), np.where(far, 0.0, x)
    return y.astype(np.int64), x.astype(np.int64), np.where(front & ~far, zc, -1.0)


def prepare_seed(scene: Scene, options: RenderOptions) -> SeedFrame:
    """The program's input for ``scene``: all objects' triangles together.

    Vertex normals are the program's (``findVertNormals``: the faces' cross products
    summed, then normalised), from the posed geometry; a mesh's own normals are not used.
    Triangles with a corner behind the camera, or snapped more than ``COORD_LIMIT``
    pixels outside the image, are dropped (the program would index outside its image).

    Parameters
    ----------
    scene : Scene
    options : RenderOptions
        preset 'seed'; its terms zero the coefficients of the others.

    Returns
    -------
    SeedFrame

    Raises
    ------
    ValueError
        As ``check_scene``.
    """
    check_scene(scene)
    parts: dict[str, list[np.ndarray]] = {
        k: [] for k in ("y", "x", "values", "centroid", "ncoeff", "depth", "obj", "face")
    }
    for i, obj in enumerate(scene.items):
        faces = obj.mesh.faces
        if len(faces) == 0:
            continue
        world = obj.world_vertices()
        normals = vertex_normals(world, faces)  # the program's findVertNormals
        material = obj.material
        assert material is not None
        k = material.per_vertex_arrays(len(world)).copy()
        for j, term in enumerate(("ambient", "diffuse", "specular")):
            if term not in options.terms:
                k[:, 3 * j : 3 * j + 3] = 0.0  # as the seed's demo.m asks for one term
        y, x, zc = snap(scene, world)
        keep = np.all(zc[faces] > 0, axis=1)
        f = faces[keep]
        parts["y"].append(y[f])
        parts["x"].append(x[f])
        parts["values"].append(np.concatenate([normals, k], axis=1)[f])
        parts["centroid"].append(world[f].sum(axis=1) / 3.0)
        parts["ncoeff"].append(np.full(len(f), material.ncoeff))
        parts["depth"].append(zc[f].sum(axis=1) / 3.0)
        parts["obj"].append(np.full(len(f), i, dtype=np.int64))
        parts["face"].append(np.flatnonzero(keep))
    shapes = {"y": (0, 3), "x": (0, 3), "values": (0, 3, 12), "centroid": (0, 3)}
    a = {
        name: np.concatenate(v) if v else np.zeros(shapes.get(name, (0,)), dtype=np.float64)
        for name, v in parts.items()
    }
    for name in ("y", "x", "obj", "face"):
        a[name] = a[name].astype(np.int64)
    # painter: the program sorts by distance ascending (stable) and draws from the end
    draw = np.argsort(a["depth"], kind="stable")[::-1]
    a = {name: v[draw] for name, v in a.items()}
    # corners as sortrows sorts them: by y, then x, stable
    key = a["y"] * (1 << 32) + (a["x"] + (1 << 31))
    corner = np.argsort(key, axis=1, kind="stable")
    for name in ("y", "x"):
        a[name] = np.take_along_axis(a[name], corner, axis=1)
    a["values"] = np.take_along_axis(a["values"], corner[:, :, None], axis=1)
    camera = scene.camera
    return SeedFrame(
        **a,
        S=scene.S.astype(np.float64),
        I0=scene.I0.astype(np.float64),
        Ia=scene.Ia.astype(np.float64),
        C=np.asarray(camera.position, dtype=np.float64),
        bC=scene.bC.astype(np.float64),
        rows=camera.rows,
        cols=camera.cols,
    )


def _normc(v: np.ndarray) -> np.ndarray:
    """Rows to unit length; zero rows stay zero (the seed's ``normc`` on columns)."""
    n = np.sqrt((v * v).sum(axis=-1, keepdims=True))
    return v / np.where(n == 0.0, 1.0, n)


def seed_light(
    normal: np.ndarray,
    ka: np.ndarray,
    kd: np.ndarray,
    ks: np.ndarray,
    Pc: np.ndarray,
    ncoeff: np.ndarray,
    frame: SeedFrame,
) -> np.ndarray:
    """The program's colour at points lit at their triangle's centroid (SPEC section 6).

    ``ka Ia + sum_i [kd I0 max(N.L, 0) + ks I0 spec]`` with ``L = normc(S - Pc)``, the
    normal N as given (Phong's is interpolated and not renormalised), ``R = 2 N (N.L) - L``,
    ``spec = (normc(R).normc(C - Pc))^ncoeff`` with no [N.L > 0] gate, fatt = 1.

    Parameters
    ----------
    normal, ka, kd, ks : (P, 3) float64
    Pc : (P, 3) float64
        The lighting point.
    ncoeff : (P,) float64
    frame : SeedFrame
        Lights, Ia, C.

    Returns
    -------
    numpy.ndarray
        (P, 3) float64, unclamped.
    """
    color = ka * frame.Ia
    V = _normc(frame.C - Pc)
    for s, i0 in zip(frame.S, frame.I0, strict=True):
        L = _normc(s - Pc)
        cos_a = (normal * L).sum(axis=1, keepdims=True)
        color = color + kd * i0 * np.maximum(cos_a, 0.0)
        R = 2.0 * normal * cos_a - L
        cos_b = (_normc(R) * V).sum(axis=1)
        color = color + ks * i0 * spec_power(cos_b, ncoeff)[:, None]
    return color


def spec_power(cos_b: np.ndarray, ncoeff: np.ndarray) -> np.ndarray:
    """The program's ``cosab .^ ncoeff`` as its images show it: ``max(cos_b, 0)^ncoeff``
    (measured: the specular images match this, not a signed power of a negative cosine).

    Parameters
    ----------
    cos_b : (P,) float64
        normc(R).normc(V).
    ncoeff : (P,) float64

    Returns
    -------
    numpy.ndarray
        (P,) float64.
    """
    return np.power(np.maximum(cos_b, 0.0), ncoeff)
