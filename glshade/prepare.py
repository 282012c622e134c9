"""Scene preparation shared by both renderers (NumPy, float64).

Data flows one way: scene -> these quantities -> the GL renderer or the CPU reference.
"""

from __future__ import annotations

import dataclasses
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

from . import camera as cam
from ._validate import box_corners, frozen
from .normals import face_normal_columns, face_normals, vertex_normals
from .scene import (
    Material,
    Mesh,
    Object,
    RenderOptions,
    Scene,
    identity_poses,
    make_options,
    normal_matrices,
    posed_boxes,
    union_box,
)
from .shadows import ShadowMaps, shadow_maps

EPS_DISTANCE_REL = 1e-6  # lights/camera closer than this x the scene size are "at" P


def origin_and_scale(mesh: Mesh) -> tuple[np.ndarray, float]:
    """The mesh's box centre (the origin the GPU works relative to) and its diagonal.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    origin : (3,) float64
        The box centre, the mesh's own coordinates.
    scale : float
        The box's diagonal (at least 1e-30).

    Examples
    --------
    >>> origin_and_scale(Mesh([[0, 0, 0], [2, 0, 0], [0, 2, 0]], [[0, 1, 2]]))[0]
    array([1., 1., 0.])
    """
    lo, hi = mesh.bounds
    return (lo + hi) / 2.0, max(float(np.linalg.norm(hi - lo)), 1e-30)


def mesh_normals(mesh: Mesh) -> np.ndarray:
    """(V, 3) the mesh's own normals, or area-weighted vertex normals.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    numpy.ndarray
        (V, 3) float64, the mesh's own coordinates.
    """
    if mesh.normals is not None:
        return mesh.normals
    columns = _FACE_COLUMNS.pop(mesh, None)  # closed_orientation's, where it made them
    return vertex_normals(mesh.vertices, mesh.faces, face_columns=columns)


def unit_face_normals(mesh: Mesh) -> np.ndarray:
    """(T, 3) unit face normals; zero for zero-area faces.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    numpy.ndarray
        (T, 3) float64, the mesh's own coordinates, by the faces' winding
        (counter-clockwise: towards the viewer).

    Examples
    --------
    >>> unit_face_normals(Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]],
    ...                        [[0, 1, 2], [0, 1, 3]]))
    array([[0., 0., 1.],
           [0., 0., 0.]])
    """
    n = face_normals(mesh.vertices, mesh.faces)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(length > 0, n / np.where(length > 0, length, 1.0), 0.0)


def corner_attributes(
    mesh: Mesh, normals: np.ndarray, flat: bool, material: Material | None = None
) -> dict[str, np.ndarray]:
    """Per-corner (3T, k) attributes for the centroid lighting point and flat shading.

    Corner 3t + k is corner k of face t.

    Parameters
    ----------
    mesh : Mesh
    normals : (V, 3) float
        Vertex normals (``mesh_normals``).
    flat : bool
        Face normals and the face's mean material; else vertex normals and materials.
    material : Material, optional
        The object's (default: the mesh's own).

    Returns
    -------
    dict of str to numpy.ndarray
        ``position``, ``centroid`` (the face's), ``normal``, and for a
        per-vertex material ``ka``, ``kd``, ``ks``, for a textured one ``uv``
        (per corner even when flat: sampled per pixel); the mesh's own coordinates.
    """
    F = mesh.faces
    corners = F.reshape(-1)
    out = {"position": mesh.vertices[corners]}
    out["centroid"] = np.repeat(mesh.vertices[F].mean(axis=1), 3, axis=0)
    if flat:
        out["normal"] = np.repeat(unit_face_normals(mesh), 3, axis=0)
    else:
        out["normal"] = normals[corners]
    material = mesh.material if material is None else material
    if material.per_vertex:
        mat = material.per_vertex_arrays(len(mesh.vertices))
        per_corner = np.repeat(mat[F].mean(axis=1), 3, axis=0) if flat else mat[corners]
        out["ka"], out["kd"], out["ks"] = np.split(per_corner, 3, axis=1)
    if material.textured:
        out["uv"] = mesh.uv[corners]  # per corner even when flat: sampled per pixel
    return out


def layout_kind(options: RenderOptions) -> str:
    """How a mesh's attributes are laid out for these options: 'indexed' (per vertex),
    'centroid' (per corner, the seed's lighting point) or 'flat' (per corner, face values).

    Parameters
    ----------
    options : RenderOptions
        Its shading and lighting point.

    Returns
    -------
    str

    Examples
    --------
    >>> layout_kind(RenderOptions(shading="flat")), layout_kind(RenderOptions(preset="seed"))
    ('flat', 'centroid')
    """
    if options.shading == "flat":
        return "flat"
    return "centroid" if options.lighting_point == "centroid" else "indexed"


def vertex_attributes(
    mesh: Mesh,
    normals: np.ndarray,
    kind: str,
    origin: np.ndarray,
    material: Material | None = None,
) -> dict[str, np.ndarray]:
    """The attributes both renderers interpolate, positions relative to ``origin``:
    (V, k) per vertex for the 'indexed' layout, (3T, k) per corner for the others (k = 3,
    and 2 for the texture coordinates uv of a textured material).

    Parameters
    ----------
    mesh : Mesh
    normals : (V, 3) float
        Vertex normals (``mesh_normals``).
    kind : str
        ``layout_kind``'s: ``'indexed'``, ``'centroid'`` or ``'flat'``.
    origin : (3,) float
        Subtracted from positions and centroids (the mesh's box centre), in float64.
    material : Material, optional
        The object's (default: the mesh's own).

    Returns
    -------
    dict of str to numpy.ndarray
        ``position``, ``normal``, ``centroid`` (per-corner layouts), and
        ``ka``, ``kd``, ``ks`` and ``uv`` where the material needs them; the
        mesh's own coordinates.
    """
    material = mesh.material if material is None else material
    if kind == "indexed":
        attrs = {"position": mesh.vertices, "normal": normals}
        if material.per_vertex:
            mat = material.per_vertex_arrays(len(mesh.vertices))
            attrs["ka"], attrs["kd"], attrs["ks"] = np.split(mat, 3, axis=1)
        if material.textured:
            attrs["uv"] = mesh.uv
    else:
        attrs = corner_attributes(mesh, normals, flat=kind == "flat", material=material)
    for key in ("position", "centroid"):
        if key in attrs:
            attrs[key] = attrs[key] - origin  # float64; the GPU gets it as float32
    return attrs


T = TypeVar("T")


class _PerMesh(Generic[T]):
    """A value computed once per mesh (a Mesh is immutable) and held while the mesh lives,
    in a dict by ``id(mesh)`` whose entry's weak reference says it is that mesh's: one
    dict lookup a call, where a WeakKeyDictionary makes a weak reference at every get
    (about 1 us a call, paid per mesh per frame by a crowd of distinct meshes). The
    value must not hold the mesh, or it would never go."""

    def __init__(self, make: Callable[[Mesh], T]) -> None:
        self._make = make
        self._held: dict[int, tuple[weakref.ref[Mesh], T]] = {}

    def __call__(self, mesh: Mesh) -> T:
        held = self._held.get(id(mesh))
        if held is not None and held[0]() is mesh:
            return held[1]
        value = self._make(mesh)
        key, values = id(mesh), self._held
        values[key] = (weakref.ref(mesh, lambda _: values.pop(key, None)), value)
        return value


# the face normals' columns closed_orientation's volumes were made from, kept for the
# mesh's vertex normals (mesh_normals takes them out) when the mesh has no normals of its
# own: for the latest such mesh only (a mesh whose normals are never made, or were made
# first, would hold them for its life)
_FACE_COLUMNS: weakref.WeakKeyDictionary[Mesh, tuple[np.ndarray, np.ndarray, np.ndarray]] = (
    weakref.WeakKeyDictionary()
)


def closed_orientation(mesh: Mesh) -> int:
    """+1 when the mesh is closed and consistently wound with every connected part
    enclosing positive volume (counter-clockwise seen from outside), -1 when every part is
    wound the other way, 0 otherwise (open, a non-manifold or inconsistent edge, a
    degenerate part). Decided once per mesh (meshes are immutable) and cached.

    Closed and consistent: every directed edge (a, b) occurs once and its reverse (b, a)
    once, so each edge joins exactly two faces that traverse it in opposite directions.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    int
        +1, -1 or 0.

    Examples
    --------
    >>> from glshade.demo import icosphere
    >>> v, f = icosphere(1)
    >>> closed_orientation(Mesh(v, f)), closed_orientation(Mesh(v, f[:, ::-1]))
    (1, -1)
    """
    return _ORIENTATION(mesh)


def _closed_orientation(mesh: Mesh) -> int:
    twins = _edge_twins(mesh)
    return 0 if twins is None else _part_volume_sign(mesh, _face_parts(mesh, *twins))


_ORIENTATION = _PerMesh(_closed_orientation)


PACKED_SORT_BITS = 63  # an edge key and a face index packed in one int64 sort when they fit


def _edge_twins(mesh: Mesh) -> tuple[np.ndarray, np.ndarray] | None:
    """The faces on either side of each edge, (E,) and (E,), when every directed edge
    (a, b) of the mesh occurs once and its reverse (b, a) once; else None.

    One sort of the corner edges keyed (min, max, direction): sorted, a closed and
    consistent mesh's keys come in pairs (2 k, 2 k + 1), each edge once in each direction.
    A degenerate edge (a, a) has direction bit 0 and no partner, so it fails the test too.
    Where the key and the corner's face fit in PACKED_SORT_BITS, they are packed into one
    int64 and sorted by value: faster than an argsort, whose keys and faces are then
    gathered at random through the whole array; else an argsort.
    """
    F = mesh.faces
    if len(F) == 0 or len(F) % 2:  # 3 T corner edges pair up only when T is even
        return None
    n = np.int64(len(mesh.vertices))
    # corner edge c of face c // 3 (np.roll: about half the time of F[:, [1, 2, 0]])
    a, b = F.reshape(-1), np.roll(F, -1, axis=1).reshape(-1)
    key = np.minimum(a, b)
    key *= 2 * n
    key += 2 * np.maximum(a, b)
    key += a > b  # below 2 n^2
    shift = (len(F) - 1).bit_length()
    if (2 * int(n) ** 2 - 1).bit_length() + shift <= PACKED_SORT_BITS:
        key <<= shift
        key |= np.repeat(np.arange(len(F)), 3)
        key.sort()
        keys, faces = key >> shift, key & ((1 << shift) - 1)
    else:
        order = np.argsort(key)
        keys, faces = key[order], order // 3
    if np.any(keys[0::2] & 1) or not np.array_equal(keys[1::2], keys[0::2] + 1):
        return None
    return faces[0::2], faces[1::2]


def _face_parts(mesh: Mesh, u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(T,) each face's part: the least face index of its connected component in the
    graph of faces joined by an edge (faces u[e] and w[e]). A vectorised union-find: each
    round hooks every root to the least root it shares an edge with, then compresses the
    trees to their roots. A root left alone in a round (its neighbours all hooked to lesser
    roots) hooks in the next, so within two rounds every tree with an edge out merges with
    another: the unfinished trees at least halve, at most 2 log2 T rounds (2 to 9 on the
    meshes measured, where a label propagation took one pass per hop across the mesh, 469
    on a 328k-face sphere). Edges whose faces share a root drop out of later rounds."""
    label = np.arange(len(mesh.faces))
    while len(u):
        lu, lw = label[u], label[w]
        apart = lu != lw
        u, w, lu, lw = u[apart], w[apart], lu[apart], lw[apart]
        np.minimum.at(label, np.maximum(lu, lw), np.minimum(lu, lw))
        while True:  # to the roots: the trees' depth at least halves each pass
            up = label[label]
            if np.array_equal(up, label):
                break
            label = up
    return label


def _part_volume_sign(mesh: Mesh, part: np.ndarray) -> int:
    """The common sign of each part's signed volume (0: mixed or flat); ``part`` is
    ``_face_parts``'s label of each face (the part's least face).

    Each face's volume is p0 . ((p1 - p0) x (p2 - p0)) / 6 (equal to p0 . (p1 x p2) / 6),
    p0 relative to the vertices' mean: the face normals' columns the vertex normals are
    made from, so they are made once (kept for ``mesh_normals``)."""
    F = mesh.faces
    nx, ny, nz = columns = face_normal_columns(mesh.vertices, F)
    if mesh.normals is None:  # the latest mesh's only: 24 bytes a face, kept until used
        _FACE_COLUMNS.clear()
        _FACE_COLUMNS[mesh] = columns
    x, y, z = (np.ascontiguousarray(c - c.mean()) for c in mesh.vertices.T)
    first = F[:, 0]
    volume = x[first] * nx
    volume += y[first] * ny
    volume += z[first] * nz
    volume /= 6.0
    roots = part == np.arange(len(F))
    per_part = np.bincount(part, weights=volume, minlength=len(F))[roots]
    lo, hi = mesh.bounds
    tiny = 1e-9 * float((hi - lo).max()) ** 3
    if np.all(per_part > tiny):
        return 1
    if np.all(per_part < -tiny):
        return -1
    return 0


def winding_number(mesh: Mesh, point: np.ndarray) -> float:
    """The generalised winding number of ``point`` (object space) with respect to the
    mesh: the faces' signed solid angles / 4 pi (van Oosterom and Strackee).

    Parameters
    ----------
    mesh : Mesh
    point : (3,) float
        Object space.

    Returns
    -------
    float
        1 inside a closed mesh wound counter-clockwise from outside, 0 outside.

    Examples
    --------
    >>> from glshade.demo import icosphere
    >>> sphere = Mesh(*icosphere(1))
    >>> [round(winding_number(sphere, p), 6) + 0.0 for p in (np.zeros(3), np.full(3, 5.0))]
    [1.0, 0.0]
    """
    v = mesh.vertices[mesh.faces] - np.asarray(point, dtype=np.float64)
    a, b, c = v[:, 0], v[:, 1], v[:, 2]
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = (
        la * lb * lc
        + np.einsum("ij,ij->i", a, b) * lc
        + np.einsum("ij,ij->i", b, c) * la
        + np.einsum("ij,ij->i", c, a) * lb
    )
    return float(np.arctan2(num, den).sum() / (2.0 * np.pi))


def cull_sign(obj: Object, camera_position: np.ndarray, options: RenderOptions) -> int:
    """Which faces of ``obj`` may be culled this frame: +1 those wound clockwise on
    screen (GL's back faces), -1 those wound counter-clockwise (front), 0 none
    (``cull_signs`` of one object).

    Parameters
    ----------
    obj : Object
    camera_position : (3,) float
        World space.
    options : RenderOptions
        Its ``cull`` and ``visibility``.

    Returns
    -------
    int
        +1, -1 or 0.
    """
    return int(cull_signs([obj], camera_position, options)[0])


def cull_signs(
    objects: list[Object],
    camera_position: np.ndarray,
    options: RenderOptions,
    determinants: np.ndarray | None = None,
) -> np.ndarray:
    """``cull_sign`` of each object, the per-object arithmetic in one pass over them all.

    auto: only a closed, consistently wound mesh (closed_orientation) with the camera
    outside it (outside its box, else a winding number of 0) under the depth test, where
    the first surface any view ray meets faces the camera, so culling the others changes
    no pixel. A pose with negative determinant mirrors the winding; glshade's projection
    itself does not (the camera frame x = z cross y and GL's y-up window cancel out).

    Parameters
    ----------
    objects : list of Object
    camera_position : (3,) float
        World space.
    options : RenderOptions
        Its ``cull`` and ``visibility``.
    determinants : (n,) float, optional
        The determinants of the poses' linear parts, if the caller has them.

    Returns
    -------
    numpy.ndarray
        (n,) int64: +1, -1 or 0 per object.
    """
    return _Crowd(objects).cull_signs(objects, camera_position, options, determinants)


def painter_order(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """All objects' triangles sorted together by mean vertex depth, farthest first (the
    seed's order): (T,) object index and (T,) face index within that object, stable
    (ties keep the objects' order, then the faces').

    Parameters
    ----------
    scene : Scene
        Depth is camera-space z of the posed vertices.

    Returns
    -------
    obj, face : (T,) int64
    """
    camera = scene.camera
    depth = [
        cam.world_to_camera(o.world_vertices(), camera)[:, 2][o.mesh.faces].mean(axis=1)
        for o in scene.items
    ]
    none = [np.zeros(0, dtype=np.int64)]
    obj = np.concatenate([np.full(len(d), i, dtype=np.int64) for i, d in enumerate(depth)] or none)
    face = np.concatenate([np.arange(len(d), dtype=np.int64) for d in depth] or none)
    order = np.argsort(-np.concatenate(depth or [np.zeros(0)]), kind="stable")
    return obj[order], face[order]


def painter_runs(obj: np.ndarray) -> list[tuple[int, int, int]]:
    """Runs of one object in the global painter order: (object, start, stop) into it.

    Parameters
    ----------
    obj : (T,) int
        ``painter_order``'s object index of each triangle.

    Returns
    -------
    list of (int, int, int)
        The object, and the run's [start, stop) in the order.

    Examples
    --------
    >>> painter_runs(np.array([0, 0, 1, 0]))
    [(0, 0, 2), (1, 2, 3), (0, 3, 4)]
    """
    if len(obj) == 0:
        return []
    cut = np.flatnonzero(np.diff(obj)) + 1
    starts = np.concatenate([[0], cut])
    stops = np.concatenate([cut, [len(obj)]])
    return [(int(obj[a]), int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


@dataclass(frozen=True, eq=False)
class DrawItem:
    """One object of a frame, as both renderers consume it.

    Each object is projected and lit relative to its own centre in world space, so far
    apart objects keep the precision of a scene of one (SPEC sections 5 and 8). Made by
    ``prepare_frame``: its arrays are views of the rows of the frame's ``Stacked``
    (``Frame.stacked``), read-only where they are the objects' own (kept for frames to
    come).

    Attributes
    ----------
    index : int
        The object's index in the scene.
    obj : Object
    origin : (3,) float64
        The mesh's box centre in object space: vertex buffers hold P - origin.
    world_from_local : (4, 4) float64
        From those buffer coordinates to world space relative to the object's centre
        (the pose's linear part).
    normal_from_local : (3, 3) float64
        The same for normals.
    clip_from_local : (4, 4) float64
        To clip coordinates (SPEC section 2's projection, GL's clip space).
    camera_position : (3,) float64
        The camera, world space relative to the object's centre.
    light_position : (L, 3) float64
        The point lights, likewise.
    spot_position : (Ls, 3) float64
        The spot lights, likewise (SPEC section 13).
    eps_distance : float
        Lights or the camera closer than this to P are "at" P (SPEC section 5): the
        object's size times EPS_DISTANCE_REL.
    cull : int
        ``cull_sign``: +1 cull GL's back faces, -1 its front faces, 0 none.
    centre : (3,) float64
        The object's centre in world space: what its positions are relative to.
    view_offset : (3,) float64 or None
        Under an orthographic camera (SPEC section 15), the camera point of each P is
        P + view_offset: minus the viewing direction times the object's size, so V is
        the constant -z; None for a perspective camera, whose camera point is
        ``camera_position`` (``viewer``).
    """

    index: int
    obj: Object
    origin: np.ndarray
    world_from_local: np.ndarray
    normal_from_local: np.ndarray
    clip_from_local: np.ndarray
    camera_position: np.ndarray
    light_position: np.ndarray
    spot_position: np.ndarray
    eps_distance: float
    cull: int = 0  # prepare.cull_sign: +1 cull GL's back faces, -1 its front faces, 0 none
    centre: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    view_offset: np.ndarray | None = None  # orthographic: the camera point is P + this

    def viewer(self, P: np.ndarray) -> np.ndarray:
        """The camera point the lighting's V looks towards from P (SPEC sections 4 and 15):
        the camera centre, or P + view_offset under a parallel projection (as
        shaders/lighting.glsl defines u_camera_position for ORTHOGRAPHIC).

        Parameters
        ----------
        P : (..., 3) float
            Surface points, world space relative to the object's centre.

        Returns
        -------
        numpy.ndarray
            (3,) or (..., 3) float64.
        """
        if self.view_offset is None:
            return self.camera_position
        return np.asarray(P, dtype=np.float64) + self.view_offset

    @property
    def mesh(self) -> Mesh:
        """The object's mesh."""
        return self.obj.mesh

    @property
    def material(self) -> Material:
        """The object's material."""
        assert self.obj.material is not None
        return self.obj.material

    @property
    def rescaled(self) -> bool:
        """The pose has scale or shear, so normals are renormalised per vertex after the
        transform."""
        return self.obj.allow_scale

    def world_attributes(self, kind: str, functions: Any = None) -> dict[str, np.ndarray]:
        """vertex_attributes taken to the object's world space (float64): what the vertex
        shader computes from the buffers and the model matrices, for the reference.

        Parameters
        ----------
        kind : str
            ``layout_kind``'s layout.
        functions : module or NumpyLighting, optional
            Whose ``world_position`` and ``world_normal`` (camera.glsl's steps) transform
            the buffers: a shading model's ``numpy_lighting`` (default: glshade.lighting's).

        Returns
        -------
        dict of str to numpy.ndarray
            As ``vertex_attributes``, positions, centroids and normals in world space
            relative to the object's centre.
        """
        from . import lighting
        from .lighting import safe_normalize

        functions = lighting if functions is None else functions
        attrs = vertex_attributes(
            self.mesh, mesh_normals(self.mesh), kind, self.origin, self.material
        )
        for key in ("position", "centroid"):
            if key in attrs:
                attrs[key] = functions.world_position(attrs[key], self.world_from_local)
        attrs["normal"] = functions.world_normal(
            attrs["normal"], self.world_from_local, self.normal_from_local
        )
        if self.rescaled:  # renormalised after the transform, as the vertex shaders do
            attrs["normal"] = safe_normalize(attrs["normal"])
        return attrs


@dataclass(frozen=True, eq=False)
class Stacked:
    """A frame's per-object arrays, stacked in its items' order: row k of each is item
    k's field of that name (each DrawItem holds a view of its row; scalars as Python
    numbers), so a renderer may take all objects' values at once. Made by
    ``prepare_frame``; the arrays are read-only where they are kept for frames to come.
    Of n items:

    Attributes
    ----------
    origin, camera_position, centre : (n, 3) float64
    world_from_local, clip_from_local : (n, 4, 4) float64
    normal_from_local : (n, 3, 3) float64
    light_position, spot_position : (n, L, 3), (n, Ls, 3) float64
    eps_distance : (n,) float64
    cull : (n,) int64
    view_offset : (n, 3) float64 or None
        None for a perspective camera.
    index : (n,) int64
        Each item's object's index in the scene.
    mesh_of : (n,) int64
        Each item's mesh, numbered in the order the items first meet it: items with the
        same number share a mesh.
    """

    origin: np.ndarray
    world_from_local: np.ndarray
    normal_from_local: np.ndarray
    clip_from_local: np.ndarray
    camera_position: np.ndarray
    light_position: np.ndarray
    spot_position: np.ndarray
    eps_distance: np.ndarray
    cull: np.ndarray
    centre: np.ndarray
    view_offset: np.ndarray | None
    index: np.ndarray
    mesh_of: np.ndarray


@dataclass(frozen=True, eq=False)
class Frame:
    """What one frame of a scene needs, prepared once in float64 for both renderers.

    Made by ``prepare_frame``.

    Attributes
    ----------
    near, far : float
        The clip planes (from the scene's bounds), camera-space z.
    items : tuple of DrawItem
        One per object with triangles, in the scene's order (the draw order).
    Ia : (3,) float64
        The ambient intensity.
    I0 : (L, 3) float64
        The point lights' intensities.
    casters : dict of str to numpy.ndarray
        The directional and spot lights' arrays but positions (``Scene.light_arrays``:
        directions, intensities, the spots' cone cosines), of the types the scene holds.
    attenuation : (c0, c1, c2) or None
        The quadratic attenuation's coefficients (``RenderOptions.quadratic``); None:
        fatt = 1.
    shadows : ShadowMaps or None
        The casting lights' shadow maps (SPEC section 14), with ``shadows="map"``.
    depth_from_window : (a, b) or None
        Under an orthographic camera (SPEC section 15), depth zc = a + b * window z (GL's
        gl_FragCoord.z, in [0, 1], for this frame's depth mapping); None for a
        perspective camera, whose depth is clip w.
    stacked : Stacked or None
        The items' per-object arrays, stacked (``prepare_frame`` always gives them).
    """

    near: float
    far: float
    items: tuple[DrawItem, ...]
    Ia: np.ndarray
    I0: np.ndarray
    casters: dict[str, np.ndarray]
    attenuation: tuple[float, float, float] | None
    shadows: ShadowMaps | None = None
    depth_from_window: tuple[float, float] | None = None
    stacked: Stacked | None = None

    @property
    def orthographic(self) -> bool:
        """The frame's camera is a parallel projection (SPEC section 15)."""
        return self.depth_from_window is not None

    def item_of(self, index: int) -> DrawItem | None:
        """The item of scene object ``index`` (None for an object without faces).

        Parameters
        ----------
        index : int
            The object's index in the scene.

        Returns
        -------
        DrawItem or None
        """
        return next((item for item in self.items if item.index == index), None)


def prepare_frame(scene: Scene, options: RenderOptions, reversed_z: bool = False) -> Frame:
    """The unit of work both renderers consume (SPEC sections 2, 4 and 8).

    Parameters
    ----------
    scene : Scene
    options : RenderOptions
    reversed_z : bool
        Clip depth for glClipControl's zero-to-one range (the GPU's reversed-Z); the
        reference uses the classic [-1, 1].

    Returns
    -------
    Frame
        The scene-wide uniforms and one DrawItem per object with faces, in draw order.
    """
    camera = scene.camera
    drawn = [(index, obj) for index, obj in enumerate(scene.items) if len(obj.mesh.faces)]
    objects = [obj for _, obj in drawn]
    crowd = _crowd(objects)  # the objects' own facts, kept for frames to come
    near, far = cam.near_far(camera, union_box(crowd.boxes))  # scene.bounds
    orthographic = camera.projection == "orthographic"  # SPEC section 15
    # each object's arithmetic for all objects at once (numpy's stacked products compute
    # each object's as its own product would): a crowd costs one pass, not one per object
    clip = cam.clip_from_world(camera, crowd.centre, near, far, options.pixel_shift, reversed_z)
    cull = crowd.cull_signs(objects, camera.position, options)
    if options.cull == "auto":
        cull = _near_plane_cull(crowd.corners, camera, near, cull)
    view_offset = None
    if orthographic:  # -z times the object's size
        view_offset = -camera.rotation[2] * np.maximum(crowd.size, 1e-30)[:, None]
    stacked = Stacked(
        crowd.origin,
        crowd.world_from_local,
        crowd.normal_from_local,
        clip @ crowd.world_from_local,
        camera.position - crowd.centre,
        scene.S[None] - crowd.centre[:, None],
        scene.spot_S[None] - crowd.centre[:, None],  # SPEC section 13
        crowd.eps_distance,
        cull,
        crowd.centre,
        view_offset,
        np.array([index for index, _ in drawn], dtype=np.int64),
        crowd.mesh_of,
    )
    items = _draw_items(drawn, stacked, crowd.rows)
    casters = scene.light_arrays()  # SPEC section 13
    depth: tuple[float, float] | None = None
    if orthographic:  # window z is linear in zc (SPEC section 15)
        depth = (far, near - far) if reversed_z else (near, far - near)
    maps = shadow_maps(scene, options, reversed_z) if items else None  # SPEC section 14
    return Frame(
        near, far, items, scene.Ia, scene.I0, casters, options.quadratic,
        shadows=maps, depth_from_window=depth, stacked=stacked,
    )  # fmt: skip


_ITEM_FIELDS = tuple(f.name for f in dataclasses.fields(DrawItem))


def _draw_items(
    drawn: list[tuple[int, Object]], stacked: Stacked, rows: dict[str, list[Any]]
) -> tuple[DrawItem, ...]:
    """The frame's DrawItems: row k of each of ``stacked``'s arrays (a view; scalars as
    Python numbers) is item k's field, ``rows`` the views a crowd keeps of its own
    arrays. Each item is the one DrawItem(...) makes of those values (it has no
    __post_init__), filled with one update of its __dict__: the frozen dataclass's
    __init__ sets its 13 fields one object.__setattr__ at a time, about twice as long
    (3.8 against 2.0 ms for 1,000 objects)."""
    n = len(drawn)
    columns: dict[str, Any] = {
        "index": [index for index, _ in drawn],
        "obj": [obj for _, obj in drawn],
        "clip_from_local": list(stacked.clip_from_local),
        "camera_position": list(stacked.camera_position),
        "light_position": list(stacked.light_position),
        "spot_position": list(stacked.spot_position),
        "cull": stacked.cull.tolist(),
        "view_offset": [None] * n if stacked.view_offset is None else list(stacked.view_offset),
        **rows,
    }
    new = object.__new__
    items = []
    for values in zip(*(columns[name] for name in _ITEM_FIELDS), strict=True):
        item = new(DrawItem)
        item.__dict__.update(zip(_ITEM_FIELDS, values, strict=True))
        items.append(item)
    return tuple(items)


def _near_plane_cull(
    corners: np.ndarray, camera: cam.Camera, near: float, sign: np.ndarray
) -> np.ndarray:
    """``cull_signs``' auto decisions, each kept only where the whole object lies beyond
    the near plane: the visible part of every view ray starts on that plane (under a
    parallel projection, SPEC section 15, it starts nowhere else), so where the plane cuts
    a closed mesh some rays start inside it and meet back faces first. The corners of each
    object's world box (``corners``, (n, 8, 3)) stand for its vertices: a bound, eight
    points an object."""
    z = cam.world_to_camera(corners, camera)[:, :, 2]
    return np.where(z.min(axis=1, initial=np.inf) > near, sign, 0)


_MESH_ORIGIN = _PerMesh(origin_and_scale)


def _local_points(mesh: Mesh) -> np.ndarray:
    """(H, 3) the mesh's bounding points (``hull_points``) relative to its origin, as
    its vertex buffers hold positions."""
    return frozen(hull_points(mesh) - _MESH_ORIGIN(mesh)[0])


_LOCAL_POINTS = _PerMesh(_local_points)


CROWD_CACHE_FROM = 32  # objects: fewer are stacked afresh each frame (cheap)


CROWDS_KEPT = 4  # crowds whose stacked facts are kept (the latest used)


_CROWDS: dict[tuple[int, int], _Crowd] = {}


def _crowd(objects: list[Object]) -> _Crowd:
    """The objects' ``_Crowd``, made again only when they are not those of one of the
    last CROWDS_KEPT crowds (the same Objects, in the same order: exact, since Objects
    and their meshes are immutable). A crowd of fewer than CROWD_CACHE_FROM objects is
    made afresh (a scene of one object per mask, as the BOP masks make, would otherwise
    push a crowd out)."""
    if len(objects) < CROWD_CACHE_FROM:
        return _Crowd(objects)
    key = (len(objects), id(objects[0]))
    crowd = _CROWDS.pop(key, None)
    if crowd is None or not crowd.holds(objects):
        crowd = _Crowd(objects)
    _CROWDS[key] = crowd  # the latest last
    while len(_CROWDS) > CROWDS_KEPT:
        _CROWDS.pop(next(iter(_CROWDS)), None)
    return crowd


class _Crowd:
    """What a frame needs of its objects alone (not of the camera, the lights or the
    options), stacked in the objects' order, each row the value the per-object code
    gives (numpy's stacked products compute each object's as its own product would):
    their poses, centres, matrices and world boxes, and their meshes' origins and sizes.
    Its arrays are read-only, since a crowd is kept for frames to come (``_crowd``) and
    each frame's DrawItems hold views of its rows (``rows``). It holds weak references to
    its objects, never the objects or their meshes, so it keeps neither alive. Of n
    objects:

    Attributes
    ----------
    mesh_of : (n,) int64
        Each object's mesh, by the order the crowd first meets it (``Stacked.mesh_of``).
    poses, world_from_local, normal_from_local : (n, 4, 4), (n, 4, 4), (n, 3, 3)
    determinant, size, eps_distance : (n,)
        The linear parts' determinants; the object's size, its mesh's box diagonal times
        the cube root of the determinant's magnitude, times EPS_DISTANCE_REL.
    origin, centre : (n, 3)
        The mesh's box centre (object space) and the object's centre (world space).
    mesh_boxes, boxes, corners : (n, 2, 3), (n, 2, 3), (n, 8, 3)
        The mesh's box, the object's world box and that box's corners.
    rows : dict of str to list
        The object-only DrawItem fields, one value an object.
    """

    def __init__(self, objects: Sequence[Object]) -> None:
        self._refs = [weakref.ref(o) for o in objects]
        meshes = [o.mesh for o in objects]
        slot: dict[int, int] = {}
        self.mesh_of = frozen(
            np.array([slot.setdefault(id(m), len(slot)) for m in meshes], dtype=np.int64)
        )
        unique = list({id(m): m for m in meshes}.values())  # in the order of mesh_of
        self._orientation: np.ndarray | None = None
        n = len(objects)
        self.poses = frozen(np.array([o.pose for o in objects]) if n else np.zeros((0, 4, 4)))
        linear = self.poses[:, :3, :3]
        facts = [_MESH_ORIGIN(m) for m in unique]
        origins = np.array([f[0] for f in facts]).reshape(-1, 3)
        diagonals = np.array([f[1] for f in facts])
        self.origin = frozen(origins[self.mesh_of])
        self.mesh_boxes = frozen(
            np.array([m.bounds for m in unique]).reshape(-1, 2, 3)[self.mesh_of]
        )
        identity = identity_poses(self.poses)
        self.boxes = frozen(posed_boxes(self.mesh_boxes, self.poses, identity))
        self.corners = frozen(box_corners(self.boxes))
        moved = (linear @ self.origin[:, :, None])[:, :, 0]
        # the object's centre in world space: its frame's origin (exact at the identity)
        self.centre = frozen(self.poses[:, :3, 3] + np.where(identity[:, None], self.origin, moved))
        world_from_local = np.zeros_like(self.poses)
        world_from_local[:, :3, :3] = linear
        world_from_local[:, 3, 3] = 1.0
        self.world_from_local = frozen(world_from_local)
        self.normal_from_local = frozen(
            normal_matrices(linear, np.array([o.allow_scale for o in objects], dtype=bool))
        )
        self.determinant = frozen(np.linalg.det(linear))
        size = [
            d * abs(t) ** (1 / 3)
            for d, t in zip(
                diagonals[self.mesh_of].tolist(), self.determinant.tolist(), strict=True
            )
        ]
        self.size = frozen(np.array(size))
        eps = [EPS_DISTANCE_REL * s for s in size]
        self.eps_distance = frozen(np.array(eps))
        self.rows: dict[str, list[Any]] = {
            "origin": list(self.origin),
            "world_from_local": list(self.world_from_local),
            "normal_from_local": list(self.normal_from_local),
            "eps_distance": eps,
            "centre": list(self.centre),
        }

    def holds(self, objects: Sequence[Object]) -> bool:
        """Whether these are the crowd's objects, in its order."""
        return len(objects) == len(self._refs) and all(
            ref() is obj for ref, obj in zip(self._refs, objects, strict=True)
        )

    def orientation(self, objects: Sequence[Object]) -> np.ndarray:
        """(n,) each object's mesh's ``closed_orientation`` (once per mesh)."""
        if self._orientation is None:
            first = np.unique(self.mesh_of, return_index=True)[1]
            signs = np.array([closed_orientation(objects[k].mesh) for k in first], dtype=np.int64)
            self._orientation = frozen(signs[self.mesh_of])
        return self._orientation

    def cull_signs(
        self,
        objects: Sequence[Object],
        camera_position: np.ndarray,
        options: RenderOptions,
        determinants: np.ndarray | None = None,
    ) -> np.ndarray:
        """``cull_signs`` of the crowd's ``objects``."""
        n = len(objects)
        if options.cull == "none" or (options.cull == "auto" and options.visibility == "painter"):
            return np.zeros(n, dtype=np.int64)
        if determinants is None:
            determinants = self.determinant
        mirror = np.where(determinants < 0, -1, 1)
        if options.cull == "back":
            return mirror
        sign = self.orientation(objects).copy()
        closed = np.flatnonzero(sign)
        if len(closed) == 0:
            return sign
        pose = self.poses[closed]
        offset = np.asarray(camera_position, dtype=np.float64) - pose[:, :3, 3]
        C = np.linalg.solve(pose[:, :3, :3], offset[:, :, None])[:, :, 0]  # object space
        boxes = self.mesh_boxes[closed]
        lo, hi = boxes[:, 0], boxes[:, 1]
        pad = 1e-9 * np.maximum(np.abs(hi - lo).max(axis=1), 1e-300)[:, None]
        outside_box = np.any(C < lo - pad, axis=1) | np.any(C > hi + pad, axis=1)
        for j in np.flatnonzero(~outside_box):  # the camera in an object's box: rare
            if abs(winding_number(objects[closed[j]].mesh, C[j])) > 0.25:
                sign[closed[j]] = 0
        return sign * mirror


BOX_PAD = 2  # pixels added around a projected box: float32 on the GPU and the snap


_HULLS: weakref.WeakKeyDictionary[Mesh, np.ndarray] = weakref.WeakKeyDictionary()


HULL_FROM = 20_000  # vertices: fewer are projected as they are (no hull, no scipy import)


HULL_CELLS = 16  # cells a side of the grid whose boxes bound a big mesh (hull_points)


def hull_points(mesh: Mesh) -> np.ndarray:
    """(H, 3) points whose projection bounds every pixel the mesh can cover: the vertices
    themselves for a mesh of fewer than HULL_FROM, else the corners of the boxes of its
    vertices in each cell of a HULL_CELLS^3 grid over its box. Every vertex lies in its
    cell's box, so the points' convex hull holds the mesh: a conservative bound, a little
    larger than the convex hull (at most a cell's size), made in one pass over the
    vertices where scipy's ConvexHull took 22 s on a million triangles. Cached per mesh.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    numpy.ndarray
        (H, 3) float64, the mesh's own coordinates.
    """
    hull = _HULLS.get(mesh)
    if hull is None:
        v = mesh.vertices
        if len(v) < HULL_FROM:
            _HULLS[mesh] = v
            return v
        hull = _cell_box_corners(v, mesh.bounds, HULL_CELLS)
        _HULLS[mesh] = hull
    return hull


def _cell_box_corners(v: np.ndarray, bounds: np.ndarray, cells: int) -> np.ndarray:
    """The 8 corners of the box of the vertices in each non-empty cell of a cells^3 grid
    over ``bounds``: (8 C, 3)."""
    lo, hi = bounds
    extent = np.where(hi > lo, hi - lo, 1.0)
    index = np.minimum(((v - lo) / extent * cells).astype(np.int64), cells - 1)
    cell = (index[:, 0] * cells + index[:, 1]) * cells + index[:, 2]
    order = np.argsort(cell, kind="stable")
    sorted_cells = cell[order]
    starts = np.flatnonzero(np.r_[True, sorted_cells[1:] != sorted_cells[:-1]])
    ordered = v[order]
    low = np.minimum.reduceat(ordered, starts, axis=0)
    high = np.maximum.reduceat(ordered, starts, axis=0)
    pick = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=bool)
    corners = np.where(pick[None, :, :], high[:, None, :], low[:, None, :])
    return corners.reshape(-1, 3)


BOX_BATCH_POINTS = 4_000_000  # points projected in one product at most (memory)


def _bounding_clips(frame: Frame) -> np.ndarray:
    """(P, 4) clip coordinates of every item's bounding points (``hull_points``): one
    (H, 3) @ (3, 4) product per object, in one stacked product for all objects, each
    mesh's points repeated up to the largest count (a repeated point moves no bound);
    per mesh, its objects together, where that would hold too many points. Objects that
    all share one mesh take its points as they are, broadcast (the same products)."""
    assert frame.stacked is not None  # prepare_frame's frames have it
    clip_from_local, mesh_of = frame.stacked.clip_from_local, frame.stacked.mesh_of
    first = np.unique(mesh_of, return_index=True)[1]  # an item of each mesh, in order
    points = [_LOCAL_POINTS(frame.items[k].mesh) for k in first.tolist()]
    linear = np.swapaxes(clip_from_local[:, :, :3], 1, 2)  # (n, 3, 4): GL's x @ M^T
    shift = clip_from_local[:, None, :, 3]
    counts = [len(p) for p in points]
    most = max(counts)
    if len(points) > 1 and most * len(mesh_of) > BOX_BATCH_POINTS:
        order = np.argsort(mesh_of, kind="stable")
        groups = np.split(order, np.cumsum(np.bincount(mesh_of))[:-1])
        clips = [
            (p @ linear[rows] + shift[rows]).reshape(-1, 4)
            for p, rows in zip(points, groups, strict=True)
        ]
        return np.concatenate(clips)
    if len(points) == 1:
        clip = points[0] @ linear
    else:
        if min(counts) == most:
            by_mesh = np.concatenate(points).reshape(len(points), most, 3)
        else:  # each mesh's points, then its first repeated, from all meshes' points
            start = np.concatenate([[0], np.cumsum(counts)[:-1]])
            at = np.arange(most)[None, :]
            gather = start[:, None] + np.where(at < np.array(counts)[:, None], at, 0)
            by_mesh = np.concatenate(points)[gather]
        # each object its own mesh: numbered in order, so object k's is mesh k
        clip = (by_mesh if len(points) == len(mesh_of) else by_mesh[mesh_of]) @ linear
    clip += shift
    return clip.reshape(-1, 4)


def screen_box(scene: Scene, frame: Frame) -> tuple[int, int, int, int]:
    """(x, y, width, height) in GL window pixels (y up) holding every pixel the frame's
    objects can cover: their bounding points (``hull_points``) projected, padded by
    BOX_PAD; the whole image
    when a hull reaches the camera plane. Width or height 0: nothing can be covered.

    Parameters
    ----------
    scene : Scene
        Its image size.
    frame : Frame
        ``prepare_frame(scene, ...)``.

    Returns
    -------
    (int, int, int, int)
        Within the image.
    """
    rows, cols = scene.camera.rows, scene.camera.cols
    if not frame.items:
        return 0, 0, 0, 0
    clip = _bounding_clips(frame)
    w = clip[:, 3]  # 1 under a parallel projection, where every point projects
    if not frame.orthographic and not np.all(w > 0.5 * frame.near):
        return 0, 0, cols, rows
    # a pixel is (t + 1) * size / 2 of t = clip / w: monotonic in t, each of its roundings
    # too, so the extreme points' pixels are the extreme pixels, bit for bit
    tx, ty = clip[:, 0] / w, clip[:, 1] / w
    x_lo, x_hi = ((np.array([tx.min(), tx.max()]) + 1.0) * (cols / 2.0)).tolist()
    y_lo, y_hi = ((np.array([ty.min(), ty.max()]) + 1.0) * (rows / 2.0)).tolist()
    x0 = int(np.clip(np.floor(x_lo) - BOX_PAD, 0, cols))
    x1 = int(np.clip(np.ceil(x_hi) + BOX_PAD, 0, cols))
    y0 = int(np.clip(np.floor(y_lo) - BOX_PAD, 0, rows))
    y1 = int(np.clip(np.ceil(y_hi) + BOX_PAD, 0, rows))
    if x1 <= x0 or y1 <= y0:
        return 0, 0, 0, 0
    return x0, y0, x1 - x0, y1 - y0


def lighting_arguments(frame: Frame, item: DrawItem, options: RenderOptions) -> dict[str, Any]:
    """glshade.lighting's keyword arguments from the frame: the same values the GPU's
    uniforms hold (``glshade.gl.binding``).

    Parameters
    ----------
    frame : Frame
    item : DrawItem
        One object of the frame: positions are relative to its centre.
    options : RenderOptions
        Its terms and reflection.

    Returns
    -------
    dict of str to Any
        ``Ia``, ``C``, ``ncoeff``, ``S``, ``I0``, ``terms``, ``attenuation``, ``eps``,
        ``blinn`` and the light casters' arrays, as glshade.lighting.phong_light takes
        them.
    """
    return dict(
        Ia=frame.Ia,
        C=item.camera_position,
        ncoeff=item.material.ncoeff,
        S=item.light_position,
        I0=frame.I0,
        terms=options.terms,
        attenuation=frame.attenuation,
        eps=item.eps_distance,
        blinn=options.reflection == "blinn",
        spot_position=item.spot_position,
        **frame.casters,
    )


def viewed(light: dict[str, Any], item: DrawItem, P: np.ndarray) -> dict[str, Any]:
    """``lighting_arguments``' dict with the camera point C of the points P
    (``DrawItem.viewer``): unchanged for a perspective camera, P + view_offset per point
    under a parallel projection (SPEC section 15).

    Parameters
    ----------
    light : dict of str to Any
        ``lighting_arguments(frame, item, options)``.
    item : DrawItem
    P : (..., 3) float
        The points about to be lit, world space relative to the object's centre.

    Returns
    -------
    dict of str to Any
    """
    if item.view_offset is None:
        return light
    return {**light, "C": item.viewer(P)}


# barycentric points where the error budget compares Gouraud with Phong: the centroid and
# the three edge midpoints, defined here once (program_key writes them into estimate.frag)
ESTIMATE_POINTS = np.array(
    [[1 / 3, 1 / 3, 1 / 3], [0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.5, 0.0, 0.5]]
)


def estimate_options(options: RenderOptions) -> RenderOptions:
    """The options the estimate is specialised to: ambient left out, since ka * Ia is
    linear in the interpolated ka and so identical under Gouraud and Phong.

    Parameters
    ----------
    options : RenderOptions

    Returns
    -------
    RenderOptions
        Without ambient and without max_error.

    Examples
    --------
    >>> sorted(estimate_options(RenderOptions(max_error=0.01)).terms)
    ['diffuse', 'specular']
    """
    return make_options(options, terms=options.term_set - {"ambient"}, max_error=None)


def gouraud_error(
    frame: Frame,
    item: DrawItem,
    options: RenderOptions,
    points: np.ndarray | None = None,
    lighting: Any = None,
) -> np.ndarray:
    """The error budget's estimate, in float64 (shaders/estimate.frag on the GPU).

    Parameters
    ----------
    frame : Frame
    item : DrawItem
        One object of the frame.
    options : RenderOptions
        Its terms (ambient left out), reflection, lighting point and attenuation.
    points : numpy.ndarray, optional
        (S, 3) barycentric points to compare at; default ESTIMATE_POINTS, the budget's
        four (a denser set measures how often those four underestimate).
    lighting : module or NumpyLighting, optional
        Whose ``phong_light`` and ``safe_normalize`` light the points: a ShadingModel's
        ``numpy_lighting``, so the split follows the model's own lighting (default:
        glshade.lighting).

    Returns
    -------
    numpy.ndarray
        (T,) the largest channel difference between Gouraud's and Phong's colour of each
        face over ``points``: an estimate at those points, not a bound.
    """
    if lighting is None:
        from . import lighting

    at = ESTIMATE_POINTS if points is None else np.asarray(points, dtype=np.float64)
    est = estimate_options(options)
    attrs = item.world_attributes("indexed", lighting)
    F = item.mesh.faces
    light = lighting_arguments(frame, item, est)
    P = attrs["position"][F]  # (T, 3, 3): face, corner, xyz
    if options.lighting_point == "centroid":
        P = np.repeat(P.mean(axis=1, keepdims=True), 3, axis=1)
    M = attrs["normal"][F]
    k = {
        name: attrs[name][F]
        if name in attrs
        else np.broadcast_to(getattr(item.material, name), F.shape + (3,))
        for name in ("ka", "kd", "ks")
    }
    T = len(F)
    corner = lighting.phong_light(
        P.reshape(-1, 3),
        lighting.safe_normalize(M.reshape(-1, 3)),
        *(k[n].reshape(-1, 3) for n in ("ka", "kd", "ks")),
        **viewed(light, item, P.reshape(-1, 3)),
    ).reshape(T, 3, 3)

    def at_points(a: np.ndarray) -> np.ndarray:
        return np.einsum("sk,tkc->tsc", at, a).reshape(-1, 3)

    phong = lighting.phong_light(
        at_points(P),
        lighting.safe_normalize(at_points(M)),
        *(at_points(k[n]) for n in ("ka", "kd", "ks")),
        **viewed(light, item, at_points(P)),
    )
    gouraud = at_points(corner)
    return np.abs(phong - gouraud).reshape(T, -1).max(axis=1)
