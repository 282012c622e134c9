"""Loaders: the seed's .mat scenes and mesh files (through trimesh)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ._validate import as_float_array
from .limits import DEFAULT_LIMITS, Limits
from .matfile import read_mat
from .scene import Camera, Material, Mesh, PointLight, Scene

__all__ = ["load_mat", "load_mesh", "load_scene_file"]

_MAT_KEYS = (
    "R",
    "F",
    "ka",
    "kd",
    "ks",
    "ncoeff",
    "Ia",
    "S",
    "I0",
    "C",
    "K",
    "u",
    "f",
    "H",
    "W",
    "M",
    "N",
    "bC",
)


def _mat_array(data: dict[str, Any], key: str, path: Path) -> np.ndarray:
    if key not in data:
        raise ValueError(f"{key}: missing from {path.name}")
    try:
        # integer-typed scalars (uint8/uint16) become float64 before any arithmetic
        return np.asarray(data[key]).astype(np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{key}: not numeric in {path.name}") from exc


def load_mat(path: str | os.PathLike[str]) -> Scene:
    """Load a seed .mat file (the assignment's scene format) as a Scene.

    The file holds 3 x n arrays, 1-based faces and integer-typed scalars; they are
    transposed to n x 3, the faces made 0-based, and everything cast to float64 before any
    arithmetic. The file is read by ``glshade.matfile``, which fails cleanly on corrupted
    files.

    Parameters
    ----------
    path : str or os.PathLike
        The .mat file (MAT-5, compressed or not).

    Returns
    -------
    Scene
        Mesh (R, F, ka, kd, ks, ncoeff), camera (C, K, u, f, H, W, M, N), lights (S, I0),
        Ia and bC, world space.

    Raises
    ------
    FileNotFoundError
        When ``path`` is not a file.
    ValueError
        When the file is not a valid .mat, or a variable is missing, not numeric or of the
        wrong shape (the message names it).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"path: no such .mat file: {path}")
    data = read_mat(path)
    a = {k: _mat_array(data, k, path) for k in _MAT_KEYS}

    def columns(key: str) -> np.ndarray:
        v = a[key]
        if v.ndim != 2 or 3 not in v.shape:
            raise ValueError(f"{key}: expected a 3 x n array in {path.name}, got {v.shape}")
        return v.T if v.shape[0] == 3 else v

    def vector(key: str) -> np.ndarray:
        return as_float_array(a[key].reshape(-1), key, (3,))

    def scalar(key: str) -> float:
        if a[key].size != 1:
            raise ValueError(f"{key}: expected a scalar in {path.name}, got shape {a[key].shape}")
        return float(a[key].reshape(()))

    def whole(key: str) -> int:
        value = scalar(key)
        if not np.isfinite(value) or value != round(value):
            raise ValueError(f"{key}: expected a whole number in {path.name}, got {value}")
        return int(value)

    faces = columns("F") - 1.0
    material = Material(
        ka=columns("ka"), kd=columns("kd"), ks=columns("ks"), ncoeff=scalar("ncoeff")
    )
    mesh = Mesh(columns("R"), faces, material)
    # the file's names for its lights' positions and intensities, in its errors
    S, I0 = (as_float_array(columns(k), k, (None, 3)) for k in ("S", "I0"))
    if S.shape != I0.shape:
        raise ValueError(f"I0: {I0.shape[0]} intensities for {S.shape[0]} lights in {path.name}")
    lights = [PointLight(s, i) for s, i in zip(S, I0, strict=True)]
    camera = Camera.look_at(
        vector("C"),
        vector("K"),
        vector("u"),
        scalar("f"),
        scalar("H"),
        scalar("W"),
        whole("M"),
        whole("N"),
    )
    return Scene(mesh=mesh, camera=camera, lights=lights, Ia=vector("Ia"), bC=vector("bC"))


def load_mesh(
    path: str | os.PathLike[str],
    ka: Any = None,
    kd: Any = None,
    ks: Any = None,
    ncoeff: float = 16.0,
    color: Any = (0.8, 0.8, 0.8),
    limits: Limits = DEFAULT_LIMITS,
) -> Mesh:
    """Load one Mesh from a mesh file (OBJ + MTL, glTF / GLB, PLY, STL, OFF), read by
    ``glshade.loaders.load_objects`` as ``glshade.load_scene`` reads it.

    The file's material is kept (MTL, glTF base colour and textures); vertex colours c,
    when the file has no other material, give the seed's material ka = 0.5c, kd = 0.75c,
    ks = c; otherwise ``color`` does. ``ka``, ``kd``, ``ks``, ``ncoeff`` given here
    override either. The objects of a scene file are taken to world space by their poses
    and merged into one mesh, which needs untextured materials (or one object):
    ``load_scene`` keeps them apart. The file is treated as untrusted
    (``glshade.limits``): its announced sizes are checked first, and the files it names
    must lie beside it.

    Parameters
    ----------
    path : str or os.PathLike
        The mesh file.
    ka, kd, ks : (3,) or (V, 3) float, or Texture, optional
        Coefficients that override the file's (an overridden one loses its texture).
    ncoeff : float
        The Phong exponent.
    color : (3,) float
        The colour of a mesh without a material or vertex colours, in [0, 1].
    limits : Limits
        The bounds an untrusted file must keep within.

    Returns
    -------
    Mesh
        Vertices (V, 3) float64, faces (T, 3) int64, the material, the file's normals (or
        None: computed at render time) and texture coordinates (V, 2) when textured.

    Raises
    ------
    FileNotFoundError
        When ``path`` is not a file.
    ValueError
        When the file holds no triangle mesh, breaks a limit, names a missing file, holds
        several textured objects, or a material value is invalid.
    """
    from .loaders import load_objects, override_material

    objects = load_objects(path, color=as_float_array(color, "color", (3,)), limits=limits)
    overrides = dict(ka=ka, kd=kd, ks=ks, ncoeff=ncoeff)
    materials = [o.material or Material() for o in objects]
    if len(objects) == 1 and objects[0].identity:
        mesh = objects[0].mesh
        material = override_material(materials[0], **overrides)
        return Mesh(mesh.vertices, mesh.faces, material, mesh.normals, mesh.uv)
    if any(m.textured for m in materials):
        raise ValueError(
            f"path: {Path(path).name} holds {len(objects)} objects with textures; "
            "glshade.load_scene keeps them apart"
        )
    offsets = np.cumsum([0] + [len(o.mesh.vertices) for o in objects])
    faces = np.concatenate([o.mesh.faces + k for o, k in zip(objects, offsets, strict=False)])
    mat = np.concatenate(
        [m.per_vertex_arrays(len(o.mesh.vertices)) for o, m in zip(objects, materials, strict=True)]
    )
    uniform = bool(np.all(mat == mat[:1]))  # one material for all: keep it uniform
    ka, kd, ks = (mat[0, k : k + 3] if uniform else mat[:, k : k + 3] for k in (0, 3, 6))
    merged = Material(ka, kd, ks, ncoeff=materials[0].ncoeff)
    normals = None
    if all(o.mesh.normals is not None for o in objects):
        normals = np.concatenate([o.mesh.normals @ o.normal_matrix.T for o in objects])
    vertices = np.concatenate([o.world_vertices() for o in objects])
    return Mesh(vertices, faces, override_material(merged, **overrides), normals)


def load_scene_file(path: str | os.PathLike[str]) -> Scene | Mesh:
    """Load a .mat file as a whole Scene, any other file as a Mesh.

    Parameters
    ----------
    path : str or os.PathLike
        A seed .mat file, or a mesh file trimesh reads.

    Returns
    -------
    Scene or Mesh
        See ``load_mat`` and ``load_mesh``.

    Raises
    ------
    FileNotFoundError, ValueError
        As ``load_mat`` and ``load_mesh``.
    """
    path = Path(path)
    if path.suffix.lower() == ".mat":
        return load_mat(path)
    return load_mesh(path)
