"""Plain scene dataclasses: Material, Mesh, PointLight, DirectionalLight, SpotLight, Object,
Scene, RenderOptions (Camera lives in glshade.camera and is re-exported here).

Every array is copied on construction into a read-only float64 (or int64) array, so a
Renderer may cache GPU buffers by object identity. Symbols follow SPEC section 1.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, TypedDict, get_args

import numpy as np

from ._validate import as_float_array, as_scalar, box_corners, frozen, is_rotation
from .camera import Camera

__all__ = [
    "Texture",
    "Material",
    "Mesh",
    "PointLight",
    "DirectionalLight",
    "SpotLight",
    "Object",
    "Camera",
    "Scene",
    "RenderOptions",
    "RenderKwargs",
    "TERMS",
    "SHADINGS",
    "PRESETS",
]

# The options' values, as types (mypy checks a literal against them) and as tuples (the
# runtime check and its did-you-mean message): one list of values per option.
Term = Literal["ambient", "diffuse", "specular"]
Shading = Literal["flat", "gouraud", "phong"]
Preset = Literal["standard", "seed", "seed-approx"]
Attenuation = Literal["none", "inverse_square", "quadratic"]
Interpolation = Literal["perspective", "screen"]
Visibility = Literal["depth", "painter"]
LightingPoint = Literal["surface", "centroid"]
Reflection = Literal["phong", "blinn"]
Samples = Literal[1, 2, 4, 8, 16]
Output = Literal["object_id", "normals"]
Cull = Literal["auto", "back", "none"]
DepthPrepass = Literal["auto", "on", "off"]
Shadows = Literal["off", "map", "exact"]

TERMS: tuple[Term, ...] = get_args(Term)
SHADINGS: tuple[Shading, ...] = get_args(Shading)
PRESETS: tuple[Preset, ...] = get_args(Preset)
SEED_PRESETS = ("seed", "seed-approx")  # the seed's choices: centroid, painter, screen space
PRESET_FIELDS = ("interpolation", "visibility", "lighting_point")  # what a preset decides
ATTENUATIONS: tuple[Attenuation, ...] = get_args(Attenuation)
OUTPUTS: tuple[Output, ...] = get_args(Output)  # per-pixel results beyond colour, depth, mask
SHADOWS: tuple[Shadows, ...] = get_args(Shadows)  # SPEC section 14
SHADOW_KERNELS = (1, 3, 5, 7, 9)  # percentage-closer filter widths, texels (1: hard)
TEXTURED_TERMS = ("ka", "kd", "ks")  # the coefficients a texture may give
WRAPS = ("repeat", "clamp")  # texture wrapping: GL_REPEAT, GL_CLAMP_TO_EDGE


@dataclass(frozen=True, eq=False)
class Texture:
    """An RGB image that a material coefficient is sampled from (SPEC section 9).

    Parameters
    ----------
    image : (H, W, 3) uint8 or float
        RGB, row 0 the top of the picture (as images are stored); uint8 texels are
        t/255, float texels are taken as they are (linear). Stored as read-only float32,
        the values the GPU filters. (u, v) = (0, 0) is the bottom-left corner.
    wrap : str or (str, str)
        ``'repeat'`` or ``'clamp'`` (to the edge), or a pair (u, v); stored as the pair.
    srgb : bool
        Decode sRGB-encoded texels to linear on construction.
    name : str, optional
        Where the image came from, for errors and warnings.

    Raises
    ------
    ValueError
        Naming ``image`` (and ``name``): not (H, W, 3), another dtype, NaN or Inf; or
        ``wrap``: an unknown mode, not a mode or a pair.

    Examples
    --------
    >>> t = Texture(np.zeros((2, 4, 3), np.uint8), wrap="clamp")
    >>> t.size, t.wrap, t.image.dtype.name
    ((2, 4), ('clamp', 'clamp'), 'float32')
    """

    image: Any
    wrap: Any = "repeat"
    srgb: bool = False
    name: str | None = None

    def __post_init__(self) -> None:
        label = f" ({self.name})" if self.name else ""
        a = np.asarray(self.image) if not isinstance(self.image, np.ndarray) else self.image
        if a.ndim != 3 or a.shape[2] != 3 or a.shape[0] < 1 or a.shape[1] < 1:
            raise ValueError(f"image{label}: expected an (H, W, 3) RGB array, got {a.shape}")
        if a.dtype == np.uint8:
            texels = a.astype(np.float32) / np.float32(255.0)
        elif a.dtype.kind == "f":
            texels = np.array(a, dtype=np.float32)
            if not np.all(np.isfinite(texels)):
                raise ValueError(f"image{label}: contains NaN or Inf")
        else:
            raise ValueError(f"image{label}: expected uint8 or float texels, got {a.dtype}")
        if self.srgb:
            t = texels.astype(np.float64)
            linear = np.where(t <= 0.04045, t / 12.92, ((t + 0.055) / 1.055) ** 2.4)
            texels = linear.astype(np.float32)
        object.__setattr__(self, "image", frozen(np.ascontiguousarray(texels)))
        wrap = (self.wrap, self.wrap) if isinstance(self.wrap, str) else tuple(self.wrap)
        if len(wrap) != 2:
            raise ValueError(f"wrap{label}: expected a mode or a (u, v) pair, got {self.wrap!r}")
        for mode in wrap:
            _choice("wrap", mode, WRAPS)
        object.__setattr__(self, "wrap", wrap)

    @property
    def size(self) -> tuple[int, int]:
        """(height, width) in texels."""
        return int(self.image.shape[0]), int(self.image.shape[1])


# Converters of other libraries' meshes (glshade.adapters registers its own on import):
# each returns a Mesh, or None for a value it does not convert.
_MESH_ADAPTERS: list[Callable[[Any], Mesh | None]] = []


def register_mesh_adapter(adapter: Callable[[Any], Mesh | None]) -> None:
    """Let ``Object(mesh=...)`` and ``Mesh.from_trimesh`` take another library's mesh.

    Parameters
    ----------
    adapter : callable
        Takes a value, returns a glshade Mesh or None (not one it converts).
    """
    _MESH_ADAPTERS.append(adapter)


def _adapted(value: Any) -> Mesh | None:
    for adapter in _MESH_ADAPTERS:
        mesh = adapter(value)
        if mesh is not None:
            return mesh
    return None


CULLS: tuple[Cull, ...] = get_args(Cull)
PREPASSES: tuple[DepthPrepass, ...] = get_args(DepthPrepass)


def _as_coefficient(value: Any, name: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64) if not isinstance(value, np.ndarray) else value
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected numbers, got {value!r}") from None
    if a.ndim == 0:
        a = np.full(3, float(a))
    shape: tuple[int | None, ...] = (3,) if a.ndim == 1 else (None, 3)
    return as_float_array(a, name, shape)


@dataclass(frozen=True, eq=False)
class Material:
    """Phong reflection coefficients (SPEC sections 1 and 9).

    Parameters
    ----------
    ka, kd, ks : (3,) or (V, 3) float, scalar, or Texture
        Ambient, diffuse and specular reflectance: uniform RGB, per vertex, a scalar
        (grey), or a Texture (then the factor is 1).
    ncoeff : float
        The Phong exponent n >= 0.
    ka_map, kd_map, ks_map : Texture, optional
        Textures; the coefficient is then its (3,) factor times the texture sampled at
        the mesh's ``uv``. A textured material takes uniform (3,) coefficients only.

    Raises
    ------
    ValueError
        Naming the coefficient: a wrong shape, NaN or Inf, a negative ``ncoeff``.

    Examples
    --------
    >>> Material(kd=(0.8, 0.2, 0.2), ncoeff=32).kd
    array([0.8, 0.2, 0.2])
    """

    ka: Any = (0.2, 0.2, 0.2)
    kd: Any = (0.7, 0.7, 0.7)
    ks: Any = (0.5, 0.5, 0.5)
    ncoeff: float = 16.0
    ka_map: Texture | None = None
    kd_map: Texture | None = None
    ks_map: Texture | None = None

    def __post_init__(self) -> None:
        for name in ("ka", "kd", "ks"):
            value = getattr(self, name)
            if isinstance(value, Texture):
                if getattr(self, f"{name}_map") is not None:
                    raise ValueError(f"{name}: a Texture given twice ({name} and {name}_map)")
                object.__setattr__(self, f"{name}_map", value)
                value = 1.0
            object.__setattr__(self, name, _as_coefficient(value, name))
            texture = getattr(self, f"{name}_map")
            if texture is not None and not isinstance(texture, Texture):
                raise ValueError(
                    f"{name}_map: expected a glshade.Texture, got {type(texture).__name__}"
                )
        if self.textured and self.per_vertex:
            raise ValueError(
                "ka, kd, ks: a textured material takes uniform (3,) coefficients "
                "(the factors of its textures), not per-vertex arrays"
            )
        n = as_scalar(self.ncoeff, "ncoeff")
        if n < 0:
            raise ValueError(f"ncoeff: must be >= 0, got {n}")
        object.__setattr__(self, "ncoeff", n)

    @functools.cached_property  # a Material is immutable
    def per_vertex(self) -> bool:
        """True when any coefficient is given per vertex."""
        return any(getattr(self, k).ndim == 2 for k in ("ka", "kd", "ks"))

    @property
    def textures(self) -> dict[str, Texture]:
        """The textured coefficients: {'ka' | 'kd' | 'ks': Texture}, in that order."""
        maps = {k: getattr(self, f"{k}_map") for k in TEXTURED_TERMS}
        return {k: t for k, t in maps.items() if t is not None}

    @functools.cached_property  # a Material is immutable
    def maps(self) -> tuple[list[Texture], dict[str, int]]:
        """The distinct textures (each sampled once per fragment, bound to texture unit
        k in this order) and, per textured coefficient, the index of its texture."""
        distinct: list[Texture] = []
        slots: dict[str, int] = {}
        for name, texture in self.textures.items():
            if not any(texture is t for t in distinct):
                distinct.append(texture)
            slots[name] = next(k for k, t in enumerate(distinct) if t is texture)
        return distinct, slots

    @functools.cached_property  # a Material is immutable
    def textured(self) -> bool:
        """True when any coefficient is sampled from a texture."""
        return any(getattr(self, f"{k}_map") is not None for k in TEXTURED_TERMS)

    def per_vertex_arrays(self, n_vertices: int) -> np.ndarray:
        """(V, 9) float64: ka, kd, ks broadcast to every vertex.

        Parameters
        ----------
        n_vertices : int
            V; a per-vertex material must have V rows.

        Returns
        -------
        numpy.ndarray
            Columns ka (3), kd (3), ks (3).

        Examples
        --------
        >>> Material().per_vertex_arrays(2).shape
        (2, 9)
        """
        return np.concatenate(
            [np.broadcast_to(getattr(self, k), (n_vertices, 3)) for k in ("ka", "kd", "ks")],
            axis=1,
        )

    @classmethod
    def from_colors(cls, colors: Any, ncoeff: float = 4.0) -> Material:
        """The seed's convention for vertex colour c: ka = 0.5c, kd = 0.75c, ks = c.

        Parameters
        ----------
        colors : (3,) or (V, 3) float
            One colour or one per vertex.
        ncoeff : float
            The Phong exponent.

        Returns
        -------
        Material

        Raises
        ------
        ValueError
            Naming ``colors`` (a wrong shape, NaN or Inf) or ``ncoeff``.

        Examples
        --------
        >>> Material.from_colors((1.0, 0.5, 0.0)).kd
        array([0.75 , 0.375, 0.   ])
        """
        c = as_float_array(colors, "colors", (None, 3) if np.ndim(colors) == 2 else (3,))
        return cls(ka=0.5 * c, kd=0.75 * c, ks=c, ncoeff=ncoeff)


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh, in world space or (under an Object's pose) its own.

    Parameters
    ----------
    vertices : (V, 3) float
        Vertex positions (R), copied to read-only float64.
    faces : (T, 3) int
        Triangles, 0-based vertex indices (F).
    material : Material
        Its per-vertex arrays, if any, have V rows.
    normals : (V, 3) float, optional
        Vertex normals; computed by ``glshade.normals`` (area-weighted) when None.
    uv : (V, 2) float, optional
        Texture coordinates, (0, 0) the image's bottom-left corner (SPEC section 9); a textured
        material needs them. Vertices on a seam are split (one per uv).

    Raises
    ------
    ValueError
        Naming the argument: shapes, NaN or Inf, face indices out of range.

    Examples
    --------
    >>> m = Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> m.bounds
    array([[0., 0., 0.],
           [1., 1., 0.]])
    """

    vertices: Any
    faces: Any
    material: Material = field(default_factory=Material)
    normals: Any = None
    uv: Any = None

    def __post_init__(self) -> None:
        v = as_float_array(self.vertices, "vertices", (None, 3))
        object.__setattr__(self, "vertices", v)
        f = np.asarray(self.faces)
        if f.size == 0:
            f = f.reshape(0, 3)
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"faces: expected shape (n, 3), got {f.shape}")
        if f.dtype.kind == "f":
            if not np.all(np.isfinite(f)) or np.any(f != np.round(f)):
                raise ValueError("faces: indices must be whole numbers")
        elif f.dtype.kind not in "iu":
            raise ValueError(f"faces: expected integer indices, got dtype {f.dtype}")
        f = np.array(f, dtype=np.int64, order="C", copy=True)
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError(
                f"faces: index out of range [0, {len(v) - 1}]: min {f.min()}, max {f.max()}"
            )
        object.__setattr__(self, "faces", frozen(f))
        if not isinstance(self.material, Material):
            raise ValueError("material: expected a glshade.Material")
        for name in ("ka", "kd", "ks"):
            a = getattr(self.material, name)
            if a.ndim == 2 and len(a) != len(v):
                raise ValueError(f"{name}: per-vertex array has {len(a)} rows, mesh has {len(v)}")
        if self.normals is not None:
            object.__setattr__(
                self, "normals", as_float_array(self.normals, "normals", (len(v), 3))
            )
        if self.uv is not None:
            object.__setattr__(self, "uv", as_float_array(self.uv, "uv", (len(v), 2)))
        _check_uv(self, self.material, "")

    def welded(self) -> Mesh:
        """This mesh with its coincident vertices merged, so that vertex normals average
        across seams.

        Vertices merge where they match exactly in position and, if the mesh has them,
        in texture coordinate and per-vertex ka, kd and ks (a texture seam stays split).
        The normals are dropped, to be computed again over the merged faces. A file that
        repeats its vertices along patch seams (npm's ``utah-teapot``) then shades
        smoothly across them; a hard edge meant by split vertices is smoothed too.

        Returns
        -------
        Mesh
            The first of each set of coincident vertices, in their order; the faces
            re-indexed.

        Examples
        --------
        >>> quad = Mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0], [0, 1, 0]],
        ...             [[0, 1, 2], [3, 4, 5]])
        >>> w = quad.welded()
        >>> len(w.vertices), w.faces.tolist()
        (4, [[0, 1, 2], [0, 2, 3]])
        """
        m = self.material
        per_vertex = [n for n in ("ka", "kd", "ks") if getattr(m, n).ndim == 2]
        columns = [self.vertices, *([] if self.uv is None else [self.uv])]
        columns += [getattr(m, n) for n in per_vertex]
        rows = np.ascontiguousarray(np.concatenate(columns, axis=1))
        _, first, inverse = np.unique(rows, axis=0, return_index=True, return_inverse=True)
        order = np.argsort(first)  # the merged vertices in the order they first appear
        rank = np.empty(len(first), dtype=np.int64)
        rank[order] = np.arange(len(first))
        keep = first[order]
        material = dataclasses.replace(m, **{n: getattr(m, n)[keep] for n in per_vertex})
        uv = None if self.uv is None else self.uv[keep]
        return Mesh(self.vertices[keep], rank[inverse.ravel()][self.faces], material, uv=uv)

    def __repr__(self) -> str:
        """A short text for a notebook or a log: counts and kinds, never the arrays."""
        m = self.material
        kind = "textured" if m.textured else "per-vertex" if m.per_vertex else "uniform"
        normals = "given normals" if self.normals is not None else "computed normals"
        uv = ", uv" if self.uv is not None else ""
        return (
            f"<glshade.Mesh: {len(self.vertices)} vertices, {len(self.faces)} faces, "
            f"{kind} material, {normals}{uv}>"
        )

    @classmethod
    def from_trimesh(cls, mesh: Any) -> Mesh:
        """A Mesh from a ``trimesh.Trimesh``: its vertex colours or texture and uv, and
        its normals only if it carries its own (``glshade.adapters``).

        Parameters
        ----------
        mesh : trimesh.Trimesh
            The mesh to convert.

        Returns
        -------
        Mesh

        Raises
        ------
        ValueError
            ``mesh`` not a Trimesh.

        Examples
        --------
        >>> import trimesh
        >>> Mesh.from_trimesh(trimesh.creation.icosphere(1)).faces.shape
        (80, 3)
        """
        converted = _adapted(mesh) if type(mesh).__name__ == "Trimesh" else None
        if converted is None:
            raise ValueError(f"mesh: expected a trimesh.Trimesh, got {type(mesh).__name__}")
        return converted

    @functools.cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned box [min, max]; zeros for an empty mesh (computed once:
        a Mesh is immutable)."""
        if len(self.vertices) == 0:
            return frozen(np.zeros((2, 3)))
        # column by column: numpy's min(axis=0) over a (V, 3) array walks it three
        # values a row, 20 times slower (39 ms for 500k vertices, 2 ms this way)
        columns = self.vertices.T
        return frozen(np.array([[c.min() for c in columns], [c.max() for c in columns]]))


def _as_intensity(value: Any) -> np.ndarray:
    a = _as_coefficient(value, "intensity")
    if a.ndim != 1:
        raise ValueError(f"intensity: expected shape (3,), got {a.shape}")
    return a


def _as_direction(value: Any) -> np.ndarray:
    """A unit (3,) direction; a zero vector has none."""
    d = as_float_array(value, "direction", (3,))
    length = float(np.linalg.norm(d))
    if not length > 0.0:
        raise ValueError(f"direction: must be a nonzero vector, got {d.tolist()}")
    return frozen(d / length)


@dataclass(frozen=True, eq=False)
class PointLight:
    """A point light (SPEC section 4).

    Parameters
    ----------
    position : (3,) float
        S, world space.
    intensity : (3,) float or scalar
        I0, RGB.
    cast_shadows : bool
        Whether the light casts shadows when a render asks for them (SPEC section 14).

    Raises
    ------
    ValueError
        Naming ``S`` or ``I0``: a wrong shape, NaN or Inf.
    """

    position: Any
    intensity: Any = (1.0, 1.0, 1.0)
    cast_shadows: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", as_float_array(self.position, "position", (3,)))
        object.__setattr__(self, "intensity", _as_intensity(self.intensity))
        _check_cast(self.cast_shadows)


@dataclass(frozen=True, eq=False)
class DirectionalLight:
    """A directional light, the sun (SPEC section 13); L = -D at every point, fatt = 1.

    Parameters
    ----------
    direction : (3,) float
        D, the way the light travels in world space; normalised on construction.
    intensity : (3,) float or scalar
        I0, RGB.
    cast_shadows : bool
        Whether the light casts shadows when a render asks for them (SPEC section 14).

    Raises
    ------
    ValueError
        Naming ``direction`` (a wrong shape, NaN, Inf or a zero vector) or ``I0``.

    Examples
    --------
    >>> DirectionalLight((0.0, 0.0, -2.0)).direction
    array([ 0.,  0., -1.])
    """

    direction: Any
    intensity: Any = (1.0, 1.0, 1.0)
    cast_shadows: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "direction", _as_direction(self.direction))
        object.__setattr__(self, "intensity", _as_intensity(self.intensity))
        _check_cast(self.cast_shadows)


@dataclass(frozen=True, eq=False)
class SpotLight:
    """A spot light (SPEC section 13): full light inside the inner cone, none outside the outer,
    a smooth band between (a hard edge when inner == outer).

    Parameters
    ----------
    position : (3,) float
        S, world space.
    direction : (3,) float
        D, the cone's axis, the way the light travels in world space; normalised on
        construction.
    inner, outer : float
        Cone half-angles in degrees, 0 <= inner <= outer < 90.
    intensity : (3,) float or scalar
        I0, RGB.
    cast_shadows : bool
        Whether the light casts shadows when a render asks for them (SPEC section 14).

    Raises
    ------
    ValueError
        Naming the argument: a wrong shape, NaN or Inf, a zero direction, an angle out
        of range.

    Examples
    --------
    >>> SpotLight((0, 0, 1), (0, 0, -1), 10, 20).cos_cone
    array([0.98480775, 0.93969262])
    """

    position: Any
    direction: Any
    inner: float
    outer: float
    intensity: Any = (1.0, 1.0, 1.0)
    cast_shadows: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", as_float_array(self.position, "position", (3,)))
        object.__setattr__(self, "direction", _as_direction(self.direction))
        inner, outer = as_scalar(self.inner, "inner"), as_scalar(self.outer, "outer")
        if not 0.0 <= outer < 90.0:
            raise ValueError(f"outer: cone half-angle must be in [0, 90) degrees, got {outer}")
        if not 0.0 <= inner <= outer:
            raise ValueError(f"inner: cone half-angle must be in [0, outer={outer}], got {inner}")
        object.__setattr__(self, "inner", inner)
        object.__setattr__(self, "outer", outer)
        object.__setattr__(self, "intensity", _as_intensity(self.intensity))
        _check_cast(self.cast_shadows)

    @property
    def cos_cone(self) -> np.ndarray:
        """(2,) cos(inner), cos(outer)."""
        return np.cos(np.radians([self.inner, self.outer]))


def _check_cast(value: Any) -> None:
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"cast_shadows: expected True or False, got {value!r}")


LIGHT_TYPES = (PointLight, DirectionalLight, SpotLight)
Light = PointLight | DirectionalLight | SpotLight


@dataclass(frozen=True, eq=False, init=False)  # __init__ below: what is given, what is held
class Object:
    """A mesh placed in the world (SPEC section 8).

    Parameters
    ----------
    mesh : Mesh
        In its own (object) coordinates; a ``trimesh.Trimesh`` or an open3d
        ``TriangleMesh`` is converted (``glshade.adapters``).
    pose : (4, 4) float, optional
        Rigid ``world_from_object`` (rotation and translation); None is the identity.
    material : Material, optional
        Overrides the mesh's own (per-vertex arrays need the mesh's V rows).
    name : str, optional
        A label for reports and errors.
    allow_scale : bool
        Accept a pose with scale or shear (any invertible linear part); normals then
        use the inverse transpose, renormalised per vertex.

    Raises
    ------
    ValueError
        Naming the argument and the object: a pose that is not rigid (unless
        ``allow_scale``), singular, not finite or whose last row is not [0, 0, 0, 1].

    Examples
    --------
    >>> pose = np.eye(4); pose[:3, 3] = (1.0, 0.0, 0.0)
    >>> obj = Object(Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]]), pose)
    >>> obj.world_vertices()[1]
    array([2., 0., 0.])
    """

    mesh: Mesh
    pose: np.ndarray  # (4, 4) read-only float64, the identity when None was given
    material: Material  # the mesh's own when None was given
    name: str | None
    allow_scale: bool

    def __init__(
        self,
        mesh: Mesh,
        pose: Any = None,
        material: Material | None = None,
        name: str | None = None,
        allow_scale: bool = False,
    ) -> None:
        given = dict(mesh=mesh, pose=pose, material=material, name=name, allow_scale=allow_scale)
        for key, value in given.items():
            object.__setattr__(self, key, value)
        self.__post_init__()

    def __post_init__(self) -> None:
        label = f" of object {self.name!r}" if self.name else ""
        if not isinstance(self.mesh, Mesh):
            converted = _adapted(self.mesh)  # a trimesh or open3d mesh (glshade.adapters)
            if converted is None:
                raise ValueError(
                    f"mesh{label}: expected a glshade.Mesh, got {type(self.mesh).__name__}"
                )
            object.__setattr__(self, "mesh", converted)
        pose = np.eye(4) if self.pose is None else as_float_array(self.pose, f"pose{label}", (4, 4))
        if not np.array_equal(pose[3], (0.0, 0.0, 0.0, 1.0)):
            raise ValueError(
                f"pose{label}: the last row must be [0, 0, 0, 1], got {pose[3].tolist()}"
            )
        if not isinstance(self.allow_scale, bool):
            raise ValueError(
                f"allow_scale{label}: expected True or False, got {self.allow_scale!r}"
            )
        linear = pose[:3, :3]
        det = float(np.linalg.det(linear))
        big = float(np.abs(linear).max())
        if not np.isfinite(det) or abs(det) <= 1e-12 * big**3:  # relative: any scale
            raise ValueError(f"pose{label}: singular (determinant {det:.3g})")
        if not self.allow_scale and not is_rotation(linear):
            raise ValueError(
                f"pose{label}: not rigid (the 3 x 3 part is not a rotation); "
                "pass allow_scale=True for a scaled pose"
            )
        object.__setattr__(self, "pose", frozen(pose))
        material = self.mesh.material if self.material is None else self.material
        if not isinstance(material, Material):
            raise ValueError(f"material{label}: expected a glshade.Material")
        for name in ("ka", "kd", "ks"):
            a = getattr(material, name)
            if a.ndim == 2 and len(a) != len(self.mesh.vertices):
                raise ValueError(
                    f"{name}{label}: per-vertex array has {len(a)} rows, "
                    f"mesh has {len(self.mesh.vertices)}"
                )
        _check_uv(self.mesh, material, label)
        object.__setattr__(self, "material", material)

    @property
    def identity(self) -> bool:
        """True when the pose is exactly the identity (object space is world space)."""
        return bool(identity_poses(self.pose[None])[0])

    def world_vertices(self) -> np.ndarray:
        """(V, 3) float64 vertex positions in world space (the mesh's own at the identity)."""
        v = self.mesh.vertices
        return v if self.identity else v @ self.pose[:3, :3].T + self.pose[:3, 3]

    @property
    def normal_matrix(self) -> np.ndarray:
        """(3, 3) object-to-world matrix for normals: the rotation itself for a rigid
        pose; for a scaled one the inverse transpose of its linear part, times the cube
        root of its determinant (directions as the inverse transpose gives them, lengths
        near one whatever the scale: normals are renormalised after it)."""
        linear = self.pose[:3, :3]
        if not self.allow_scale:
            return linear
        return normal_matrices(linear[None], np.ones(1, dtype=bool))[0]

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) world-space box enclosing the mesh's box under the pose."""
        if self.identity:
            return self.mesh.bounds
        return world_boxes([self])[0]


def identity_poses(poses: np.ndarray) -> np.ndarray:
    """(n,) bool: which of the (n, 4, 4) poses are exactly the identity.

    Parameters
    ----------
    poses : (n, 4, 4) float

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> identity_poses(np.stack([np.eye(4), 2 * np.eye(4)])).tolist()
    [True, False]
    """
    return np.all(poses == np.eye(4), axis=(1, 2))


def normal_matrices(linear: np.ndarray, scaled: np.ndarray) -> np.ndarray:
    """(n, 3, 3) ``Object.normal_matrix`` of each of the (n, 3, 3) linear parts, all in
    one pass: the part itself where ``scaled`` (n,) is False, else its inverse transpose
    times the cube root of its absolute determinant (numpy's stacked inverse and
    determinant compute each matrix's as its own call would; the root is Python's, per
    object).

    Parameters
    ----------
    linear : (n, 3, 3) float
        The poses' linear parts.
    scaled : (n,) bool
        Which poses allow scale (``Object.allow_scale``).

    Returns
    -------
    numpy.ndarray
        (n, 3, 3) float64, a new array.

    Examples
    --------
    >>> normal_matrices(np.stack([np.eye(3), 2 * np.eye(3)]), np.array([False, True]))[1]
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    out = np.array(linear, dtype=np.float64)
    if np.any(scaled):
        part = out[scaled]
        root = [abs(d) ** (1 / 3) for d in np.linalg.det(part).tolist()]
        out[scaled] = np.linalg.inv(part).transpose(0, 2, 1) * np.array(root)[:, None, None]
    return out


def posed_boxes(mesh_boxes: np.ndarray, poses: np.ndarray, identity: np.ndarray) -> np.ndarray:
    """(n, 2, 3) the world-space box of each of the (n, 2, 3) ``mesh_boxes`` under its
    pose: the box itself where ``identity`` (``identity_poses(poses)``), else the box of
    its corners under the pose (``world_boxes``' arithmetic, on stacked arrays).

    Parameters
    ----------
    mesh_boxes : (n, 2, 3) float
        Each object's mesh's box (``Mesh.bounds``).
    poses : (n, 4, 4) float
    identity : (n,) bool

    Returns
    -------
    numpy.ndarray
        (n, 2, 3) float64: [min, max] per object.
    """
    # one (8, 3) @ (3, 3) product per object, as numpy's stacked matmul computes it
    world = box_corners(mesh_boxes) @ poses[:, :3, :3].transpose(0, 2, 1) + poses[:, None, :3, 3]
    boxes = np.stack([world.min(axis=1), world.max(axis=1)], axis=1)
    boxes[identity] = mesh_boxes[identity]
    return boxes


def world_boxes(objects: Sequence[Object]) -> np.ndarray:
    """(n, 2, 3) each object's world-space box: its mesh's box (``Mesh.bounds``) at the
    identity, else the box of that box's corners under the pose; all objects in one pass
    (a crowd's frame needs them all), each the value its own ``Object.bounds`` gives.

    Parameters
    ----------
    objects : sequence of Object

    Returns
    -------
    numpy.ndarray
        (n, 2, 3) float64: [min, max] per object.
    """
    if not objects:
        return np.zeros((0, 2, 3))
    mesh_boxes = np.stack([o.mesh.bounds for o in objects])
    poses = np.stack([o.pose for o in objects])
    return posed_boxes(mesh_boxes, poses, identity_poses(poses))


def union_box(boxes: np.ndarray) -> np.ndarray:
    """(2, 3) the box holding every one of the (n, 2, 3) ``boxes``; zeros for none.

    Parameters
    ----------
    boxes : (n, 2, 3) float

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> union_box(np.array([[[0, 0, 0], [1, 1, 1]], [[-1, 0, 0], [0, 2, 0]]])).tolist()
    [[-1, 0, 0], [1, 2, 1]]
    """
    if len(boxes) == 0:
        return np.zeros((2, 3))
    return np.stack([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)])


SCENE_IA = (1.0, 1.0, 1.0)  # a Scene's own defaults: ambient = ka, as SPEC section 4 writes it
SCENE_BC = (0.0, 0.0, 0.0)  # ... on black


@dataclass(frozen=True, eq=False, init=False)  # __init__ below: camera is required
class Scene:
    """Everything one image needs.

    Parameters
    ----------
    mesh : Mesh, optional
        One mesh in world space: the scene of one object at the identity pose.
    camera : Camera
        Required: None (the default, so that ``mesh`` may be left out for ``objects``)
        raises. After construction ``camera`` is always a Camera.
    lights : light or sequence of PointLight, DirectionalLight, SpotLight
        Any mix, none or more; stored as a tuple.
    Ia : (3,) float
        Ambient intensity; default (1, 1, 1), so that the ambient term is ka itself.
    bC : (3,) float
        Background colour; default black.
    objects : Object or sequence of Object, optional
        Posed meshes, each with its material; give ``mesh`` or ``objects``, not both.
        After construction ``objects`` always holds the tuple of Objects.

    Notes
    -----
    A Scene's defaults differ on purpose from ``make_scene``'s and ``load_scene``'s
    (ambient 0.3 on white, ``glshade.compose.AMBIENT`` and ``BACKGROUND``): a Scene is
    the contract's data, whose ambient term reads as SPEC section 4 writes it (Ia = 1:
    ambient = ka) on a background that shows the mask; the composers frame a mesh for
    viewing, with a soft ambient light under the default light, on white as the seed's
    figures are. Give ``Ia`` and ``bC`` to either for the other's look.

    Raises
    ------
    ValueError
        Naming the argument: both or neither of mesh and objects, a non-Object among
        the objects (by index), a missing camera, a light of another type.
    """

    mesh: Mesh | None
    camera: Camera
    lights: tuple[Light, ...]
    Ia: np.ndarray
    bC: np.ndarray
    objects: tuple[Object, ...]

    def __init__(
        self,
        mesh: Mesh | None = None,
        camera: Camera | None = None,
        lights: Light | Sequence[Light] = (),
        Ia: Any = SCENE_IA,
        bC: Any = SCENE_BC,
        objects: Object | Sequence[Object] | None = None,
    ) -> None:
        given = dict(mesh=mesh, camera=camera, lights=lights, Ia=Ia, bC=bC, objects=objects)
        for name, value in given.items():
            object.__setattr__(self, name, value)
        self.__post_init__()

    def __post_init__(self) -> None:
        given: Any = self.objects  # what was passed, before it becomes the tuple
        if given is not None:
            if self.mesh is not None:
                raise ValueError("mesh: give either mesh or objects, not both")
            objects = (given,) if isinstance(given, Object) else tuple(given)
            for i, obj in enumerate(objects):
                if not isinstance(obj, Object):
                    raise ValueError(
                        f"objects[{i}]: expected a glshade.Object, got {type(obj).__name__}"
                    )
        elif not isinstance(self.mesh, Mesh):
            raise ValueError("mesh: expected a glshade.Mesh (or give objects=[...])")
        else:
            objects = (Object(self.mesh),)
        object.__setattr__(self, "objects", objects)
        if not isinstance(self.camera, Camera):
            raise ValueError("camera: expected a glshade.Camera")
        lights_given: Any = self.lights
        lights = (lights_given,) if isinstance(lights_given, LIGHT_TYPES) else tuple(lights_given)
        for i, light in enumerate(lights):
            if not isinstance(light, LIGHT_TYPES):
                raise ValueError(
                    f"lights[{i}]: expected a glshade.PointLight, DirectionalLight or SpotLight"
                )
        object.__setattr__(self, "lights", lights)
        object.__setattr__(self, "Ia", _as_coefficient(self.Ia, "Ia"))
        object.__setattr__(self, "bC", _as_coefficient(self.bC, "bC"))
        if self.Ia.ndim != 1 or self.bC.ndim != 1:
            raise ValueError("Ia, bC: expected shape (3,)")

    def __repr__(self) -> str:
        """A short text for a notebook or a log: counts, the camera's size, the lights."""
        n_point, n_sun, n_spot = self.light_counts
        lights = ", ".join(
            f"{n} {kind}" for n, kind in ((n_point, "point"), (n_sun, "directional"),
                                          (n_spot, "spot")) if n
        ) or "no"  # fmt: skip
        objects = len(self.items)
        return (
            f"<glshade.Scene: {objects} object{'s' if objects != 1 else ''}, "
            f"{self.n_faces} faces, {self.camera.rows} x {self.camera.cols} camera, "
            f"{lights} light{'s' if len(self.lights) != 1 else ''}, "
            f"Ia {_short(self.Ia)}, bC {_short(self.bC)}>"
        )

    @property
    def items(self) -> tuple[Object, ...]:
        """The scene's objects (a typed view of ``objects``)."""
        return tuple(self.objects or ())

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) world-space box of every object with faces; zeros when there is none."""
        return union_box(world_boxes([o for o in self.items if len(o.mesh.faces)]))

    @property
    def n_faces(self) -> int:
        """Triangles over all objects."""
        return sum(len(o.mesh.faces) for o in self.items)

    def lights_of(self, kind: type) -> tuple[Any, ...]:
        """The scene's lights of one type (PointLight, DirectionalLight or SpotLight).

        Parameters
        ----------
        kind : type
            A light class.

        Returns
        -------
        tuple
            Those lights, in the scene's order.
        """
        return tuple(light for light in self.lights if isinstance(light, kind))

    @property
    def light_counts(self) -> tuple[int, int, int]:
        """How many point, directional and spot lights the scene holds."""
        kinds = [type(light) for light in self.lights]
        return kinds.count(PointLight), kinds.count(DirectionalLight), kinds.count(SpotLight)

    @property
    def S(self) -> np.ndarray:
        """(L, 3) point light positions."""
        points = self.lights_of(PointLight)
        return np.array([light.position for light in points]).reshape(-1, 3)

    @property
    def I0(self) -> np.ndarray:
        """(L, 3) point light intensities."""
        points = self.lights_of(PointLight)
        return np.array([light.intensity for light in points]).reshape(-1, 3)

    @property
    def spot_S(self) -> np.ndarray:
        """(Ls, 3) spot light positions."""
        spots = self.lights_of(SpotLight)
        return np.array([light.position for light in spots]).reshape(-1, 3)

    def light_arrays(self) -> dict[str, np.ndarray]:
        """The directional and spot lights' arrays but positions (SPEC section 13;
        positions are ``spot_S``), named as glshade.lighting's arguments, for the types
        the scene holds: directions unit, spot_cos (Ls, 2) = cos(inner), cos(outer)."""
        out: dict[str, np.ndarray] = {}
        suns = self.lights_of(DirectionalLight)
        if suns:
            out["directional_direction"] = np.array([light.direction for light in suns])
            out["directional_intensity"] = np.array([light.intensity for light in suns])
        spots = self.lights_of(SpotLight)
        if spots:
            out["spot_direction"] = np.array([light.direction for light in spots])
            out["spot_cos"] = np.array([light.cos_cone for light in spots])
            out["spot_intensity"] = np.array([light.intensity for light in spots])
        return out

    def replace(self, **changes: Any) -> Scene:
        """A copy with some fields replaced (arrays are shared, they are read-only).
        Replacing ``mesh`` drops the objects and replacing ``objects`` drops the mesh.

        Parameters
        ----------
        **changes
            New values of ``mesh``, ``camera``, ``lights``, ``Ia``, ``bC`` or
            ``objects``.

        Returns
        -------
        Scene

        Raises
        ------
        ValueError
            As the constructor.
        """
        fields: dict[str, Any] = dict(
            camera=self.camera, lights=self.lights, Ia=self.Ia, bC=self.bC
        )
        if self.mesh is not None:
            fields["mesh"] = self.mesh
        else:
            fields["objects"] = self.objects
        if "mesh" in changes:
            fields.pop("objects", None)
        if "objects" in changes:
            fields.pop("mesh", None)
        fields.update(changes)
        return Scene(**fields)


def parse_terms(terms: str | Iterable[str]) -> frozenset[str]:
    """The set of lighting terms that a terms option names.

    Parameters
    ----------
    terms : str or iterable of str
        ``'all'``, ``'none'``, one term, a ``'+'``- (or ``','``-) joined combination such
        as ``'diffuse+specular'``, or an iterable of names; terms are ambient, diffuse,
        specular.

    Returns
    -------
    frozenset of str

    Raises
    ------
    ValueError
        An unknown term.

    Examples
    --------
    >>> sorted(parse_terms("diffuse+specular"))
    ['diffuse', 'specular']
    """
    if isinstance(terms, str):
        parts = [p.strip() for p in terms.replace(",", "+").split("+") if p.strip()]
    else:
        parts = list(terms)
    out: set[str] = set()
    for p in parts:
        if p == "all":
            out.update(TERMS)
        elif p in TERMS:
            out.add(p)
        elif p == "none":
            continue
        else:
            raise ValueError(f"terms: unknown term {p!r}; choose from all, {', '.join(TERMS)}")
    return frozenset(out)


@dataclass(frozen=True)
class RenderOptions:
    """How to render (SPEC sections 4 and 6). Fields left None take the preset's value.

    Parameters
    ----------
    shading : {'flat', 'gouraud', 'phong'}
    terms : str or iterable of str
        ``'all'``, one term, or a ``'+'``-joined combination of ambient, diffuse,
        specular (``parse_terms``); stored as a frozenset.
    preset : {'standard', 'seed', 'seed-approx'}
        seed: the seed's own program, exactly (SPEC section 6: its scanline fill along
        image columns, unnormalised Phong normal, ungated specular); Gouraud or Phong,
        point lights, no textures, one sample, fatt = 1, no culling, and nothing else (a
        ValueError names the option). seed-approx: the seed's choices (centroid
        lighting, painter's order, screen-space interpolation, its pixel placement) on
        the standard pipeline, which every other option composes with.
    attenuation : {'none', 'inverse_square', 'quadratic'}
        With quadratic, give ``attenuation_coeffs``.
    attenuation_coeffs : (c0, c1, c2), optional
        fatt(d) = 1/(c0 + c1 d + c2 d^2), all >= 0 and not all zero; only with
        quadratic attenuation.
    interpolation : {'perspective', 'screen'}, optional
        screen: linear in screen space, as GLSL noperspective.
    visibility : {'depth', 'painter'}, optional
        depth: the depth buffer; painter: sorted by mean vertex depth.
    lighting_point : {'surface', 'centroid'}, optional
        centroid: the seed's, the triangle centroid.
    reflection : {'phong', 'blinn'}
        phong: R.V; blinn: N.H.
    samples : {1, 2, 4, 8, 16}
        Multisample anti-aliasing on the GPU (1: none). With samples > 1 colour is the
        samples' mean, so silhouettes blend with the background; mask means any sample
        covered and depth at silhouette pixels is coverage-weighted. The CPU reference
        renders one sample.
    outputs : str or iterable of str
        Extra per-pixel results, computed only when asked for: ``'object_id'`` (the
        index of the object seen, -1 on the background; with samples > 1 it comes from a
        one-sample pass: the object at the pixel centre, never a blend) and ``'normals'``
        (the unit world-space normal shading used, zero on the background); stored as a
        frozenset.
    max_error : float, optional
        An error budget in colour units (for example 1/255) for shading='phong': each
        frame, triangles whose Gouraud shading is estimated to differ from Phong's by at
        most this much are drawn with Gouraud, the rest with Phong, into one depth buffer
        (Image.info['split'] says how many of each and the estimated worst error). The
        GPU renderer splits only where its cost model says the split costs less than the
        plain Phong frame, and renders plain Phong otherwise (Image.info['budget'] says
        which: 'split' or 'phong').
    cull : {'auto', 'back', 'none'}
        auto: back faces of a closed, consistently oriented mesh seen from outside, where
        culling changes nothing; never under the painter's order. back: every object's
        back faces, by its winding (counter-clockwise seen from outside is the front).
    depth_prepass : {'auto', 'on', 'off'}
        A depth-only pass first, then shading with an equal depth test, so each covered
        pixel is shaded once; auto: where the renderer's cost model says it pays. The
        image is the same either way; Image.info says what was chosen.
    shadows : {'off', 'map', 'exact'}
        SPEC section 14. off: no light casts a shadow (the programs and images of a
        scene without shadows). map: each light whose ``cast_shadows`` is set renders a
        depth map (a cube for a point light), sampled with a percentage-closer filter,
        on both renderers. exact: the CPU reference only, visibility by ray casting.
    shadow_map_size : int
        Texels a side of each shadow map (16 to 8192).
    shadow_kernel : {1, 3, 5, 7, 9}
        The percentage-closer filter's width in texels; 1 is a hard shadow.
    shadow_bias : float
        The depth bias, in texels of the map at the point, scaled by the slope
        (``glshade.shadows.shadow_bias``); >= 0.
    shadow_normal_offset : float
        How far the point is moved along its normal before the lookup, in texels; >= 0.

    Raises
    ------
    ValueError
        Naming the field: a value not among its choices, an unknown term or output, a
        negative or non-numeric max_error or one without Phong shading, missing or bad
        attenuation coefficients, coefficients without quadratic attenuation.

    Examples
    --------
    >>> o = RenderOptions(preset="seed", terms="diffuse+specular")
    >>> o.visibility, o.interpolation, sorted(o.terms)
    ('painter', 'screen', ['diffuse', 'specular'])
    """

    shading: Shading = "phong"
    terms: str | Iterable[Term] = "all"  # a string joins terms: its spelling is checked at run time
    preset: Preset = "standard"
    attenuation: Attenuation = "none"
    attenuation_coeffs: tuple[float, float, float] | None = None
    interpolation: Interpolation | None = None
    visibility: Visibility | None = None
    lighting_point: LightingPoint | None = None
    reflection: Reflection = "phong"
    samples: Samples = 1
    outputs: Output | Iterable[Output] = ()
    max_error: float | None = None
    cull: Cull = "auto"
    depth_prepass: DepthPrepass = "auto"
    shadows: Shadows = "off"
    shadow_map_size: int = 1024  # the defaults: scripts/bench_shadows.py's front (docs/shadows.md)
    shadow_kernel: int = 1
    shadow_bias: float = 1.0
    shadow_normal_offset: float = 2.0

    @property
    def term_set(self) -> frozenset[str]:
        """The lighting terms, as the frozenset ``terms`` holds after construction."""
        return frozenset(self.terms)

    @property
    def output_set(self) -> frozenset[str]:
        """The extra outputs, as the frozenset ``outputs`` holds after construction."""
        return frozenset(self.outputs)

    def __post_init__(self) -> None:
        _choice("shading", self.shading, SHADINGS)
        _choice("cull", self.cull, CULLS)
        _choice("depth_prepass", self.depth_prepass, PREPASSES)
        if not isinstance(self.samples, int) or self.samples not in (1, 2, 4, 8, 16):
            raise ValueError(f"samples: expected 1, 2, 4, 8 or 16, got {self.samples!r}")
        _choice("preset", self.preset, PRESETS)
        _choice("attenuation", self.attenuation, ATTENUATIONS)
        _choice("reflection", self.reflection, ("phong", "blinn"))
        object.__setattr__(self, "terms", parse_terms(self.terms))
        outputs = (self.outputs,) if isinstance(self.outputs, str) else self.outputs
        try:
            outputs = frozenset(outputs)
        except TypeError as exc:
            raise ValueError(f"outputs: expected names, got {self.outputs!r}") from exc
        for output in outputs:
            _choice("outputs", output, OUTPUTS)
        object.__setattr__(self, "outputs", outputs)
        if self.max_error is not None:
            if isinstance(self.max_error, bool):
                raise ValueError(f"max_error: expected a number, got {self.max_error!r}")
            e = as_scalar(self.max_error, "max_error")
            if e < 0:
                raise ValueError(f"max_error: must be >= 0, got {e}")
            if self.shading != "phong":
                raise ValueError(
                    f"max_error: an error budget chooses Gouraud or Phong per triangle; "
                    f"it needs shading='phong', got {self.shading!r}"
                )
            object.__setattr__(self, "max_error", e)
        seed = self.preset in SEED_PRESETS
        defaults = {
            "interpolation": "screen" if seed else "perspective",
            "visibility": "painter" if seed else "depth",
            "lighting_point": "centroid" if seed else "surface",
        }
        allowed = {
            "interpolation": ("perspective", "screen"),
            "visibility": ("depth", "painter"),
            "lighting_point": ("surface", "centroid"),
        }
        for name, default in defaults.items():
            value = getattr(self, name)
            if value is None:
                object.__setattr__(self, name, default)
            else:
                _choice(name, value, allowed[name])
        if self.preset == "seed":
            self._check_seed(defaults)
        if self.attenuation == "quadratic":
            if self.attenuation_coeffs is None:
                raise ValueError("attenuation_coeffs: quadratic attenuation needs (c0, c1, c2)")
            c = as_float_array(self.attenuation_coeffs, "attenuation_coeffs", (3,))
            if np.any(c < 0) or not np.any(c > 0):
                raise ValueError("attenuation_coeffs: need c0, c1, c2 >= 0, not all zero")
            object.__setattr__(self, "attenuation_coeffs", tuple(float(x) for x in c))
        elif self.attenuation_coeffs is not None:
            raise ValueError("attenuation_coeffs: only used with attenuation='quadratic'")
        self._check_shadows()

    def _check_shadows(self) -> None:
        """SPEC section 14's options."""
        _choice("shadows", self.shadows, SHADOWS)
        size = self.shadow_map_size
        integer = isinstance(size, int | np.integer) and not isinstance(size, bool)
        if not integer or not 16 <= size <= 8192:
            raise ValueError(f"shadow_map_size: expected an integer in [16, 8192], got {size!r}")
        object.__setattr__(self, "shadow_map_size", int(size))
        kernel = self.shadow_kernel
        if isinstance(kernel, bool) or kernel not in SHADOW_KERNELS:
            raise ValueError(
                f"shadow_kernel: expected one of {', '.join(map(str, SHADOW_KERNELS))}, "
                f"got {kernel!r}"
            )
        object.__setattr__(self, "shadow_kernel", int(kernel))
        for name in ("shadow_bias", "shadow_normal_offset"):
            value = getattr(self, name)
            if isinstance(value, bool):
                raise ValueError(f"{name}: expected a number, got {value!r}")
            v = as_scalar(value, name)
            if v < 0:
                raise ValueError(f"{name}: must be >= 0, got {v}")
            object.__setattr__(self, name, v)
        if self.shadows != "off" and self.max_error is not None:
            raise ValueError(
                "shadows: the error budget (max_error) estimates unshadowed light; "
                "use one or the other"
            )

    def _check_seed(self, program: dict[str, str]) -> None:
        """The seed's program has one way to do each of these: refuse any other."""
        fixed: dict[str, tuple[Any, Any]] = {
            "interpolation": (self.interpolation, program["interpolation"]),
            "visibility": (self.visibility, program["visibility"]),
            "lighting_point": (self.lighting_point, program["lighting_point"]),
            "attenuation": (self.attenuation, "none"),
            "reflection": (self.reflection, "phong"),
            "samples": (self.samples, 1),
            "max_error": (self.max_error, None),
            "outputs": (self.outputs, frozenset()),
            "shadows": (self.shadows, "off"),
        }
        if self.shading not in ("gouraud", "phong"):
            fixed["shading"] = (self.shading, "gouraud or phong")
        if self.cull == "back":  # it draws every face
            fixed["cull"] = (self.cull, "auto or none")
        if self.depth_prepass == "on":  # it has no depth buffer
            fixed["depth_prepass"] = (self.depth_prepass, "auto or off")
        for name, (value, allowed) in fixed.items():
            if value != allowed:
                shown = sorted(value) if isinstance(value, frozenset) else value
                raise ValueError(
                    f"{name}: preset 'seed' is the seed's program exactly, which takes "
                    f"{name} {allowed!r} only, got {shown!r}; preset 'seed-approx' "
                    "takes every option"
                )

    @property
    def quadratic(self) -> tuple[float, float, float] | None:
        """(c0, c1, c2) of fatt = 1/(c0 + c1 d + c2 d^2), or None for fatt = 1."""
        if self.attenuation == "inverse_square":
            return (0.0, 0.0, 1.0)
        if self.attenuation == "quadratic":
            return self.attenuation_coeffs
        return None

    @property
    def pixel_shift(self) -> float:
        """Pixels the image is moved up and left: the seed's floor + 1-based indexing."""
        return 1.0 if self.preset in SEED_PRESETS else 0.0


class RenderKwargs(TypedDict, total=False):
    """The keyword arguments of ``render`` and its kin: RenderOptions' fields, typed, so
    that mypy names a misspelt option or a value not among its choices."""

    shading: Shading
    terms: str | Iterable[Term]
    preset: Preset
    attenuation: Attenuation
    attenuation_coeffs: tuple[float, float, float] | None
    interpolation: Interpolation | None
    visibility: Visibility | None
    lighting_point: LightingPoint | None
    reflection: Reflection
    samples: Samples
    outputs: Output | Iterable[Output]
    max_error: float | None
    cull: Cull
    depth_prepass: DepthPrepass
    shadows: Shadows
    shadow_map_size: int
    shadow_kernel: int
    shadow_bias: float
    shadow_normal_offset: float


def _short(v: np.ndarray) -> str:
    """(3,) as '0.3' when its entries are equal, else '(r, g, b)', 3 significant digits."""
    return f"{v[0]:.3g}" if np.all(v == v[0]) else "(" + ", ".join(f"{x:.3g}" for x in v) + ")"


def _check_uv(mesh: Mesh, material: Material, label: str) -> None:
    if material.textured and mesh.uv is None:
        names = ", ".join(f"{k}_map" for k in material.textures)
        raise ValueError(f"uv{label}: the material is textured ({names}) but the mesh has no uv")


def _choice(name: str, value: Any, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise ValueError(f"{name}: expected one of {', '.join(allowed)}, got {value!r}")


def make_options(options: RenderOptions | None = None, **kwargs: Any) -> RenderOptions:
    """RenderOptions from keyword arguments (or an existing one updated by them).

    A new ``preset`` among the keywords resets the fields a preset decides
    (interpolation, visibility, lighting_point) unless they are given too.

    Parameters
    ----------
    options : RenderOptions, optional
        The options to update (default: the defaults).
    **kwargs
        RenderOptions fields.

    Returns
    -------
    RenderOptions
        ``options`` itself when there are no keywords.

    Raises
    ------
    ValueError
        A bad value (named by field), or a keyword that is not a RenderOptions field
        (named, with the nearest field).

    Examples
    --------
    >>> make_options(RenderOptions(shading="flat"), preset="seed-approx").visibility
    'painter'
    """
    fields = list(RenderOptions.__dataclass_fields__)
    for key in kwargs:
        if key not in fields:
            near = difflib.get_close_matches(key, fields, n=1, cutoff=0.5)
            hint = f"did you mean {near[0]!r}?" if near else f"options: {', '.join(fields)}"
            raise ValueError(f"{key}: not a render option; {hint}")
    if options is None:
        return RenderOptions(**kwargs)
    if not kwargs:
        return options
    merged = {k: getattr(options, k) for k in RenderOptions.__dataclass_fields__}
    if "preset" in kwargs:  # the new preset's choices, unless given explicitly
        for name in PRESET_FIELDS:
            merged[name] = None
    merged.update(kwargs)
    return RenderOptions(**merged)
