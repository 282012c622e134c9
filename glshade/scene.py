"""Plain scene dataclasses: Material, Mesh, PointLight, Camera, Scene, RenderOptions.

Every array is copied on construction into a read-only float64 (or int64) array, so a
Renderer may cache GPU buffers by object identity. Symbols follow SPEC section 1.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import camera as _camera

__all__ = [
    "Material",
    "Mesh",
    "PointLight",
    "Camera",
    "Scene",
    "RenderOptions",
    "TERMS",
    "SHADINGS",
    "PRESETS",
]

TERMS = ("ambient", "diffuse", "specular")
SHADINGS = ("flat", "gouraud", "phong")
PRESETS = ("standard", "seed")
PRESET_FIELDS = ("interpolation", "visibility", "lighting_point")  # what a preset decides
ATTENUATIONS = ("none", "inverse_square", "quadratic")


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def as_float_array(value: Any, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """Copy ``value`` into a read-only C-ordered float64 array of ``shape`` (None: any).

    Raises ValueError naming ``name`` for a wrong shape, a non-numeric value, NaN or Inf.
    """
    try:
        a = np.array(value, dtype=np.float64, order="C", copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected numbers, got {type(value).__name__}") from exc
    if a.ndim != len(shape) or any(
        s is not None and s != d for s, d in zip(shape, a.shape, strict=True)
    ):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or Inf")
    return _frozen(a)


def _as_scalar(value: Any, name: str) -> float:
    try:
        v = float(np.asarray(value, dtype=np.float64).reshape(()))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected one number, got {value!r}") from exc
    if not np.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {v}")
    return v


def _as_coefficient(value: Any, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64) if not isinstance(value, np.ndarray) else value
    if a.ndim == 0:
        a = np.full(3, float(a))
    shape: tuple[int | None, ...] = (3,) if a.ndim == 1 else (None, 3)
    return as_float_array(a, name, shape)


@dataclass(frozen=True, eq=False)
class Material:
    """Phong reflection coefficients.

    ka, kd, ks: (3,) uniform RGB, or (V, 3) per vertex (a scalar means grey).
    ncoeff: Phong exponent n >= 0.
    """

    ka: Any = (0.2, 0.2, 0.2)
    kd: Any = (0.7, 0.7, 0.7)
    ks: Any = (0.5, 0.5, 0.5)
    ncoeff: float = 16.0

    def __post_init__(self) -> None:
        for name in ("ka", "kd", "ks"):
            object.__setattr__(self, name, _as_coefficient(getattr(self, name), name))
        n = _as_scalar(self.ncoeff, "ncoeff")
        if n < 0:
            raise ValueError(f"ncoeff: must be >= 0, got {n}")
        object.__setattr__(self, "ncoeff", n)

    @property
    def per_vertex(self) -> bool:
        """True when any coefficient is given per vertex."""
        return any(getattr(self, k).ndim == 2 for k in ("ka", "kd", "ks"))

    def per_vertex_arrays(self, n_vertices: int) -> np.ndarray:
        """(V, 9) float64: ka, kd, ks broadcast to every vertex."""
        return np.concatenate(
            [np.broadcast_to(getattr(self, k), (n_vertices, 3)) for k in ("ka", "kd", "ks")],
            axis=1,
        )

    @classmethod
    def from_colors(cls, colors: Any, ncoeff: float = 4.0) -> Material:
        """The seed's convention for vertex colour c: ka = 0.5c, kd = 0.75c, ks = c."""
        c = as_float_array(colors, "colors", (None, 3) if np.ndim(colors) == 2 else (3,))
        return cls(ka=0.5 * c, kd=0.75 * c, ks=c, ncoeff=ncoeff)


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh in world space.

    vertices: (V, 3) float64 world positions (R).
    faces: (T, 3) int, 0-based vertex indices (F).
    material: Material whose per-vertex arrays, if any, have V rows.
    normals: optional (V, 3) vertex normals; computed by glshade.normals when None.
    """

    vertices: Any
    faces: Any
    material: Material = field(default_factory=Material)
    normals: Any = None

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
        object.__setattr__(self, "faces", _frozen(f))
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

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned box [min, max]; zeros for an empty mesh."""
        if len(self.vertices) == 0:
            return np.zeros((2, 3))
        return np.stack([self.vertices.min(axis=0), self.vertices.max(axis=0)])


@dataclass(frozen=True, eq=False)
class PointLight:
    """A point light: position S (3,) world space and RGB intensity I0 (3,)."""

    position: Any
    intensity: Any = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", as_float_array(self.position, "S", (3,)))
        object.__setattr__(self, "intensity", _as_coefficient(self.intensity, "I0"))
        if self.intensity.ndim != 1:
            raise ValueError(f"I0: expected shape (3,), got {self.intensity.shape}")


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole camera (SPEC section 2).

    position C (3,), rotation (3, 3) with rows x (right), y (up), z (viewing direction)
    in world space with x = z × y (det -1: the image is not mirrored), intrinsics fx, fy,
    cx, cy in pixels (top-left origin, row 0 at the top), resolution rows M x cols N,
    optional near/far planes (camera-space z).
    Build one with Camera.look_at(...) or Camera.from_intrinsics(...).
    """

    position: Any
    rotation: Any
    fx: float
    fy: float
    cx: float
    cy: float
    rows: int
    cols: int
    near: float | None = None
    far: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", as_float_array(self.position, "C", (3,)))
        r = as_float_array(self.rotation, "rotation", (3, 3))
        # rows x, y, z orthonormal with x = z cross y (SPEC 2): a left-handed frame, det -1
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-9) or np.linalg.det(r) > 0:
            raise ValueError(
                "rotation: rows must be orthonormal right, up, forward with right = forward x up"
            )
        object.__setattr__(self, "rotation", r)
        for name in ("fx", "fy"):
            v = _as_scalar(getattr(self, name), name)
            if v <= 0:
                raise ValueError(f"{name}: focal length in pixels must be > 0, got {v}")
            object.__setattr__(self, name, v)
        for name in ("cx", "cy"):
            object.__setattr__(self, name, _as_scalar(getattr(self, name), name))
        for name, label in (("rows", "M"), ("cols", "N")):
            v = getattr(self, name)
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
                raise ValueError(f"{label}: image {name} must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        near = None if self.near is None else _as_scalar(self.near, "near")
        far = None if self.far is None else _as_scalar(self.far, "far")
        if near is not None and near <= 0:
            raise ValueError(f"near: must be > 0, got {near}")
        if near is not None and far is not None and far <= near:
            raise ValueError(f"far: must be > near ({near}), got {far}")
        object.__setattr__(self, "near", near)
        object.__setattr__(self, "far", far)

    @classmethod
    def look_at(
        cls,
        C: Any,
        K: Any,
        u: Any,
        f: float,
        H: float,
        W: float,
        M: int,
        N: int,
        near: float | None = None,
        far: float | None = None,
    ) -> Camera:
        """The assignment's camera: centre C, target K, up u, focal length f and sensor
        H x W (same unit), image M rows x N columns."""
        f = _as_scalar(f, "f")
        H = _as_scalar(H, "H")
        W = _as_scalar(W, "W")
        for name, v in (("f", f), ("H", H), ("W", W)):
            if v <= 0:
                raise ValueError(f"{name}: must be > 0, got {v}")
        c = as_float_array(C, "C", (3,))
        rot = _camera.look_at_rotation(
            c, as_float_array(K, "K", (3,)), as_float_array(u, "u", (3,))
        )
        fx, fy, cx, cy = _camera.sensor_intrinsics(f, H, W, _as_int(M, "M"), _as_int(N, "N"))
        return cls(c, rot, fx, fy, cx, cy, M, N, near, far)

    @classmethod
    def from_intrinsics(
        cls,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        M: int,
        N: int,
        C: Any,
        K: Any | None = None,
        u: Any | None = None,
        rotation: Any | None = None,
        near: float | None = None,
        far: float | None = None,
    ) -> Camera:
        """OpenCV-style intrinsics (pixels, top-left origin) with a pose given either as
        look-at (K, u) or as a rotation whose rows are right, up, forward."""
        c = as_float_array(C, "C", (3,))
        if rotation is None:
            if K is None or u is None:
                raise ValueError("rotation: give either rotation or both K and u")
            rotation = _camera.look_at_rotation(
                c, as_float_array(K, "K", (3,)), as_float_array(u, "u", (3,))
            )
        return cls(c, rotation, fx, fy, cx, cy, M, N, near, far)

    def with_resolution(self, M: int, N: int) -> Camera:
        """The same view at another resolution (intrinsics scaled)."""
        sy, sx = _as_int(M, "M") / self.rows, _as_int(N, "N") / self.cols
        return Camera(
            self.position,
            self.rotation,
            self.fx * sx,
            self.fy * sy,
            self.cx * sx,
            self.cy * sy,
            M,
            N,
            self.near,
            self.far,
        )


def _as_int(v: Any, name: str) -> int:
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if isinstance(v, np.ndarray) and v.size == 1:
        v = v.reshape(()).item()
    if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
        raise ValueError(f"{name}: must be a positive integer, got {v!r}")
    return int(v)


@dataclass(frozen=True, eq=False)
class Scene:
    """Everything one image needs.

    mesh: Mesh; lights: sequence of PointLight (L >= 0); Ia: (3,) ambient intensity;
    camera: Camera; bC: (3,) background colour.
    """

    mesh: Mesh
    camera: Camera
    lights: Sequence[PointLight] = ()
    Ia: Any = (1.0, 1.0, 1.0)
    bC: Any = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not isinstance(self.mesh, Mesh):
            raise ValueError("mesh: expected a glshade.Mesh")
        if not isinstance(self.camera, Camera):
            raise ValueError("camera: expected a glshade.Camera")
        lights = (self.lights,) if isinstance(self.lights, PointLight) else tuple(self.lights)
        for i, light in enumerate(lights):
            if not isinstance(light, PointLight):
                raise ValueError(f"lights[{i}]: expected a glshade.PointLight")
        object.__setattr__(self, "lights", lights)
        object.__setattr__(self, "Ia", _as_coefficient(self.Ia, "Ia"))
        object.__setattr__(self, "bC", _as_coefficient(self.bC, "bC"))
        if self.Ia.ndim != 1 or self.bC.ndim != 1:
            raise ValueError("Ia, bC: expected shape (3,)")

    @property
    def S(self) -> np.ndarray:
        """(L, 3) light positions."""
        return np.array([light.position for light in self.lights]).reshape(-1, 3)

    @property
    def I0(self) -> np.ndarray:
        """(L, 3) light intensities."""
        return np.array([light.intensity for light in self.lights]).reshape(-1, 3)

    def replace(self, **changes: Any) -> Scene:
        """A copy with some fields replaced (arrays are shared, they are read-only)."""
        fields = dict(
            mesh=self.mesh, camera=self.camera, lights=self.lights, Ia=self.Ia, bC=self.bC
        )
        fields.update(changes)
        return Scene(**fields)


def parse_terms(terms: str | Iterable[str]) -> frozenset[str]:
    """'all', 'ambient', 'diffuse+specular', or an iterable of term names."""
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

    shading: flat | gouraud | phong.
    terms: 'all', one term, or a '+'-joined combination of ambient, diffuse, specular.
    preset: standard | seed.
    attenuation: none | inverse_square | quadratic (then give attenuation_coeffs c0, c1, c2).
    interpolation: perspective | screen (linear in screen space, as GLSL noperspective).
    visibility: depth (depth buffer) | painter (sorted by mean vertex depth).
    lighting_point: surface | centroid (the seed's: the triangle centroid).
    reflection: phong (R.V) | blinn (N.H).
    samples: multisample anti-aliasing on the GPU (1: none). With samples > 1 colour is
    the samples' mean, so silhouettes blend with the background; mask means any sample
    covered and depth at silhouette pixels is coverage-weighted. The CPU reference
    renders one sample.
    """

    shading: str = "phong"
    terms: Any = "all"
    preset: str = "standard"
    attenuation: str = "none"
    attenuation_coeffs: tuple[float, float, float] | None = None
    interpolation: str | None = None
    visibility: str | None = None
    lighting_point: str | None = None
    reflection: str = "phong"
    samples: int = 1

    def __post_init__(self) -> None:
        _choice("shading", self.shading, SHADINGS)
        if not isinstance(self.samples, int) or self.samples not in (1, 2, 4, 8, 16):
            raise ValueError(f"samples: expected 1, 2, 4, 8 or 16, got {self.samples!r}")
        _choice("preset", self.preset, PRESETS)
        _choice("attenuation", self.attenuation, ATTENUATIONS)
        _choice("reflection", self.reflection, ("phong", "blinn"))
        object.__setattr__(self, "terms", parse_terms(self.terms))
        seed = self.preset == "seed"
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
        if self.attenuation == "quadratic":
            if self.attenuation_coeffs is None:
                raise ValueError("attenuation_coeffs: quadratic attenuation needs (c0, c1, c2)")
            c = as_float_array(self.attenuation_coeffs, "attenuation_coeffs", (3,))
            if np.any(c < 0) or not np.any(c > 0):
                raise ValueError("attenuation_coeffs: need c0, c1, c2 >= 0, not all zero")
            object.__setattr__(self, "attenuation_coeffs", tuple(float(x) for x in c))
        elif self.attenuation_coeffs is not None:
            raise ValueError("attenuation_coeffs: only used with attenuation='quadratic'")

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
        return 1.0 if self.preset == "seed" else 0.0


def _choice(name: str, value: Any, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise ValueError(f"{name}: expected one of {', '.join(allowed)}, got {value!r}")


def make_options(options: RenderOptions | None = None, **kwargs: Any) -> RenderOptions:
    """RenderOptions from keyword arguments (or an existing one updated by them)."""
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
