"""Scene preparation shared by both renderers (NumPy, float64).

Data flows one way: scene -> these quantities -> the GL renderer or the CPU reference.
"""

from __future__ import annotations

import dataclasses
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import camera as cam
from ._validate import box_corners
from .normals import face_normals, vertex_normals
from .scene import (
    Material,
    Mesh,
    Object,
    RenderOptions,
    Scene,
    identity_poses,
    make_options,
    union_box,
    world_boxes,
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
    return mesh.normals if mesh.normals is not None else vertex_normals(mesh.vertices, mesh.faces)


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


_ORIENTATION: weakref.WeakKeyDictionary[Mesh, int] = weakref.WeakKeyDictionary()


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
    cached = _ORIENTATION.get(mesh)
    if cached is not None:
        return cached
    twins = _edge_twins(mesh)
    sign = 0 if twins is None else _part_volume_sign(mesh, _face_parts(mesh, *twins))
    _ORIENTATION[mesh] = sign
    return sign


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
    a, b = F.reshape(-1), F[:, [1, 2, 0]].reshape(-1)  # corner edge c of face c // 3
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
    ``_face_parts``'s label of each face (the part's least face)."""
    F = mesh.faces
    # each face's p0 . (p1 x p2) / 6, relative to the vertices' mean, column by column
    x, y, z = (np.ascontiguousarray(c - c.mean()) for c in mesh.vertices.T)
    x0, y0, z0, x1, y1, z1, x2, y2, z2 = (c[F[:, k]] for k in range(3) for c in (x, y, z))
    volume = x0 * (y1 * z2 - z1 * y2) + y0 * (z1 * x2 - x1 * z2) + z0 * (x1 * y2 - y1 * x2)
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
    n = len(objects)
    if options.cull == "none" or (options.cull == "auto" and options.visibility == "painter"):
        return np.zeros(n, dtype=np.int64)
    poses = np.stack([o.pose for o in objects]) if n else np.zeros((0, 4, 4))
    if determinants is None:
        determinants = np.linalg.det(poses[:, :3, :3])
    mirror = np.where(determinants < 0, -1, 1)
    if options.cull == "back":
        return mirror
    sign = np.array([closed_orientation(o.mesh) for o in objects], dtype=np.int64)
    closed = np.flatnonzero(sign)
    if len(closed) == 0:
        return sign
    pose = poses[closed]
    offset = np.asarray(camera_position, dtype=np.float64) - pose[:, :3, 3]
    C = np.linalg.solve(pose[:, :3, :3], offset[:, :, None])[:, :, 0]  # object space
    boxes = np.stack([objects[k].mesh.bounds for k in closed])
    lo, hi = boxes[:, 0], boxes[:, 1]
    pad = 1e-9 * np.maximum(np.abs(hi - lo).max(axis=1), 1e-300)[:, None]
    outside_box = np.any(C < lo - pad, axis=1) | np.any(C > hi + pad, axis=1)
    for j in np.flatnonzero(~outside_box):  # the camera in an object's box: rare
        if abs(winding_number(objects[closed[j]].mesh, C[j])) > 0.25:
            sign[closed[j]] = 0
    return sign * mirror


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
    ``prepare_frame``.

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
    boxes = world_boxes(objects)  # each object's world box, as Object.bounds gives it
    near, far = cam.near_far(camera, union_box(boxes))  # scene.bounds
    orthographic = camera.projection == "orthographic"  # SPEC section 15
    # each object's arithmetic for all objects at once (numpy's stacked products compute
    # each object's as its own product would): a crowd costs one pass, not one per object
    poses = np.stack([o.pose for o in objects]) if objects else np.zeros((0, 4, 4))
    linear = poses[:, :3, :3]
    mesh_origin, diagonal = _origins_and_scales(objects)
    moved = (linear @ mesh_origin[:, :, None])[:, :, 0]
    # the object's centre in world space: its frame's origin (exact at the identity)
    identity = identity_poses(poses)[:, None]
    origin = poses[:, :3, 3] + np.where(identity, mesh_origin, moved)
    world_from_local = np.zeros_like(poses)
    world_from_local[:, :3, :3] = linear
    world_from_local[:, 3, 3] = 1.0
    clip = cam.clip_from_world(camera, origin, near, far, options.pixel_shift, reversed_z)
    clip_from_local = clip @ world_from_local
    determinant = np.linalg.det(linear)
    cull = cull_signs(objects, camera.position, options, determinant)
    if options.cull == "auto":
        cull = _near_plane_cull(boxes, camera, near, cull)
    camera_position = camera.position - origin
    light_position = scene.S[None] - origin[:, None]
    spot_position = scene.spot_S[None] - origin[:, None]  # SPEC section 13
    items = []
    for k, (index, obj) in enumerate(drawn):
        size = float(diagonal[k]) * abs(float(determinant[k])) ** (1 / 3)
        items.append(
            DrawItem(
                index,
                obj,
                mesh_origin[k],
                world_from_local[k],
                obj.normal_matrix,
                clip_from_local[k],
                camera_position[k],
                light_position[k],
                spot_position[k],
                EPS_DISTANCE_REL * size,
                int(cull[k]),
                origin[k],
                -camera.rotation[2] * max(size, 1e-30) if orthographic else None,  # -z
            )
        )
    casters = scene.light_arrays()  # SPEC section 13
    depth: tuple[float, float] | None = None
    if orthographic:  # window z is linear in zc (SPEC section 15)
        depth = (far, near - far) if reversed_z else (near, far - near)
    maps = shadow_maps(scene, options, reversed_z) if items else None  # SPEC section 14
    return Frame(
        near, far, tuple(items), scene.Ia, scene.I0, casters, options.quadratic,
        shadows=maps, depth_from_window=depth,
    )  # fmt: skip


def _near_plane_cull(
    boxes: np.ndarray, camera: cam.Camera, near: float, sign: np.ndarray
) -> np.ndarray:
    """``cull_signs``' auto decisions, each kept only where the whole object lies beyond
    the near plane: the visible part of every view ray starts on that plane (under a
    parallel projection, SPEC section 15, it starts nowhere else), so where the plane cuts
    a closed mesh some rays start inside it and meet back faces first. The corners of each
    object's world box (``boxes``, (n, 2, 3)) stand for its vertices: a bound, eight
    points an object."""
    z = cam.world_to_camera(box_corners(boxes), camera)[:, :, 2]
    return np.where(z.min(axis=1, initial=np.inf) > near, sign, 0)


_ORIGINS: weakref.WeakKeyDictionary[Mesh, tuple[np.ndarray, float]] = weakref.WeakKeyDictionary()


def _origins_and_scales(objects: list[Object]) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) each object's mesh's origin and (n,) its diagonal (``origin_and_scale``,
    once per mesh: meshes outlive the objects that pose them)."""
    pairs = []
    for obj in objects:
        pair = _ORIGINS.get(obj.mesh)
        if pair is None:
            pair = _ORIGINS[obj.mesh] = origin_and_scale(obj.mesh)
        pairs.append(pair)
    if not pairs:
        return np.zeros((0, 3)), np.zeros(0)
    return np.stack([p[0] for p in pairs]), np.array([p[1] for p in pairs])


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


def _bounding_clips(items: tuple[DrawItem, ...]) -> np.ndarray:
    """(P, 4) clip coordinates of every item's bounding points (``hull_points``): one
    (H, 3) @ (3, 4) product per object, in one stacked product for all objects, each
    mesh's points repeated up to the largest count (a repeated point moves no bound);
    per mesh, its objects together, where that would hold too many points."""
    by_mesh: dict[int, list[int]] = {}
    for k, item in enumerate(items):
        by_mesh.setdefault(id(item.mesh), []).append(k)
    points = {
        key: hull_points(items[rows[0]].mesh) - items[rows[0]].origin
        for key, rows in by_mesh.items()
    }
    clip_from_local = np.stack([item.clip_from_local for item in items])
    linear = np.swapaxes(clip_from_local[:, :, :3], 1, 2)  # (n, 3, 4): GL's x @ M^T
    most = max(len(p) for p in points.values())
    if most * len(items) > BOX_BATCH_POINTS:
        clips = [
            (points[key] @ linear[rows] + clip_from_local[rows, None, :, 3]).reshape(-1, 4)
            for key, rows in by_mesh.items()
        ]
        return np.concatenate(clips)
    padded = np.empty((len(items), most, 3))
    for key, rows in by_mesh.items():
        p = points[key]
        padded[rows, : len(p)] = p
        padded[rows, len(p) :] = p[0]
    return (padded @ linear + clip_from_local[:, None, :, 3]).reshape(-1, 4)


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
    clip = _bounding_clips(frame.items)
    w = clip[:, 3]  # 1 under a parallel projection, where every point projects
    if not frame.orthographic and not np.all(w > 0.5 * frame.near):
        return 0, 0, cols, rows
    x = (clip[:, 0] / w + 1.0) * (cols / 2.0)
    y = (clip[:, 1] / w + 1.0) * (rows / 2.0)
    x0 = int(np.clip(np.floor(x.min()) - BOX_PAD, 0, cols))
    x1 = int(np.clip(np.ceil(x.max()) + BOX_PAD, 0, cols))
    y0 = int(np.clip(np.floor(y.min()) - BOX_PAD, 0, rows))
    y1 = int(np.clip(np.ceil(y.max()) + BOX_PAD, 0, rows))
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
