"""Scene preparation shared by both renderers (NumPy, float64).

Data flows one way: scene -> these quantities -> the GL renderer or the CPU reference.
"""

from __future__ import annotations

import numpy as np

from . import camera as cam
from .normals import face_normals, vertex_normals
from .scene import Mesh, RenderOptions, Scene

EPS_DISTANCE_REL = 1e-6  # lights/camera closer than this x the scene size are "at" P


def origin_and_scale(mesh: Mesh) -> tuple[np.ndarray, float]:
    """The mesh's box centre (the origin the GPU works relative to) and its diagonal."""
    lo, hi = mesh.bounds
    return (lo + hi) / 2.0, max(float(np.linalg.norm(hi - lo)), 1e-30)


def distance_epsilon(mesh: Mesh) -> float:
    """SPEC section 5's 'within epsilon of P', scaled to the scene."""
    return EPS_DISTANCE_REL * origin_and_scale(mesh)[1]


def mesh_normals(mesh: Mesh) -> np.ndarray:
    """(V, 3) the mesh's own normals, or area-weighted vertex normals."""
    return mesh.normals if mesh.normals is not None else vertex_normals(mesh.vertices, mesh.faces)


def unit_face_normals(mesh: Mesh) -> np.ndarray:
    """(T, 3) unit face normals; zero for zero-area faces."""
    n = face_normals(mesh.vertices, mesh.faces)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), 0.0)


def corner_attributes(mesh: Mesh, normals: np.ndarray, flat: bool) -> dict[str, np.ndarray]:
    """Per-corner (3T, k) attributes for the centroid lighting point and flat shading.

    flat: face normals and the face's mean material; else vertex normals and materials.
    Corner 3t + k is corner k of face t.
    """
    F = mesh.faces
    corners = F.reshape(-1)
    out = {"in_position": mesh.vertices[corners]}
    out["in_centroid"] = np.repeat(mesh.vertices[F].mean(axis=1), 3, axis=0)
    if flat:
        out["in_normal"] = np.repeat(unit_face_normals(mesh), 3, axis=0)
    else:
        out["in_normal"] = normals[corners]
    if mesh.material.per_vertex:
        mat = mesh.material.per_vertex_arrays(len(mesh.vertices))
        per_corner = np.repeat(mat[F].mean(axis=1), 3, axis=0) if flat else mat[corners]
        out["in_ka"], out["in_kd"], out["in_ks"] = np.split(per_corner, 3, axis=1)
    return out


def layout_kind(options: RenderOptions) -> str:
    """How a mesh's attributes are laid out for these options: 'indexed' (per vertex),
    'centroid' (per corner, the seed's lighting point) or 'flat' (per corner, face values)."""
    if options.shading == "flat":
        return "flat"
    return "centroid" if options.lighting_point == "centroid" else "indexed"


def vertex_attributes(
    mesh: Mesh, normals: np.ndarray, kind: str, origin: np.ndarray
) -> dict[str, np.ndarray]:
    """The attributes both renderers interpolate, positions relative to ``origin``:
    (V, 3) per vertex for the 'indexed' layout, (3T, 3) per corner for the others."""
    if kind == "indexed":
        attrs = {"in_position": mesh.vertices, "in_normal": normals}
        if mesh.material.per_vertex:
            mat = mesh.material.per_vertex_arrays(len(mesh.vertices))
            attrs["in_ka"], attrs["in_kd"], attrs["in_ks"] = np.split(mat, 3, axis=1)
    else:
        attrs = corner_attributes(mesh, normals, flat=kind == "flat")
    for key in ("in_position", "in_centroid"):
        if key in attrs:
            attrs[key] = attrs[key] - origin  # float64; the GPU gets it as float32
    return attrs


def painter_order(mesh: Mesh, camera: cam.Camera) -> np.ndarray:
    """(T,) face indices sorted by mean vertex depth, farthest first (the seed's order)."""
    zc = cam.world_to_camera(mesh.vertices, camera)[:, 2]
    return np.argsort(-zc[mesh.faces].mean(axis=1), kind="stable")


def clip_matrix(
    scene: Scene, options: RenderOptions, origin: np.ndarray, reversed_z: bool = False
) -> np.ndarray:
    """(4, 4) float64: [P - origin, 1] to GL clip coordinates, near/far from the bounds."""
    near, far = cam.near_far(scene.camera, scene.mesh.bounds)
    return cam.clip_from_world(scene.camera, origin, near, far, options.pixel_shift, reversed_z)
