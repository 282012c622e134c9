"""Manifests: reading, the job schema, frames and their output paths.

A manifest is JSON Lines (one job an object a line) or TOML (``[[job]]`` tables). Every
key of a job, nested ones included, is declared once in the dataclasses below
(``JobSpec`` and what it holds); ``schema.read`` checks a raw job against them. Views are
never listed up front: ``Views`` computes view k on demand, so a job of 1e9 orbit views
costs what one costs until its frames are rendered.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import textwrap
import tomllib
import typing
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

import numpy as np

from .._validate import is_rotation
from ..bop import MASK_FOLDERS
from ..limits import Limits, check_input_file, confine
from ..scene import RenderOptions
from . import schema

FORMATS = {  # name -> suffix added to the output pattern
    "png": ".png",
    "png16": ".16.png",
    "npy": ".npy",
    "depth": ".depth.npy",
    "mask": ".mask.png",
    "object_id": ".object_id.png",  # 16-bit: the object's index, 65535 the background
    "normals": ".normals.npy",  # float32 (M, N, 3): unit world-space normals, 0 off
}
Format = Literal["png", "png16", "npy", "depth", "mask", "object_id", "normals"]
GEOMETRY = ("mask", "depth", "object_id", "normals")  # of the pixel centre, never blended
EXTRA_OUTPUTS = ("object_id", "normals")  # the renderer's extra outputs a format asks for
BOP_FORMATS = EXTRA_OUTPUTS  # what a BOP scene writes on request, a folder each
PNG_LEVEL = 1  # zlib level of the batch's PNGs: fast, and little larger than at 6
DEFAULT_OUTPUT = "out/batch/{id}/{view:05d}"
DEFAULT_BOP_OUTPUT = "out/bop/{id}"  # the scene is {output}/{scene_id:06d}
DEFAULT_COCO_OUTPUT = "out/coco/{id}"  # images/{view:06d}.png and annotations.json
COCO_FILE = "annotations.json"  # a coco layout's dataset; beside BOP: scene_gt_coco.json
COCO_RECORDS = ".coco_records.jsonl"  # a COCO dataset's per-frame records, merged at the end
CAMERAS_FILE = "cameras.jsonl"  # every frame's camera and object poses, beside its outputs
BOP_RECORDS = ".bop_records.jsonl"  # a BOP scene's per-frame JSON records, merged at the end
EXACT_OUTPUT_CHECK = 10_000_000  # up to this many output paths are compared exactly (hashed)
Vec3 = tuple[float, float, float]


# -- the schema: one dataclass a nesting level -------------------------------------------


@dataclass(frozen=True)
class MaterialSpec:
    """A job's (or an object's) material override: the coefficients given replace the
    loaded material's, the mesh and its normals kept.

    Parameters
    ----------
    ka, kd, ks : (float, float, float), optional
        Ambient, diffuse and specular reflectance (RGB).
    ncoeff : float, optional
        The Phong exponent.
    """

    ka: Vec3 | None = None
    kd: Vec3 | None = None
    ks: Vec3 | None = None
    ncoeff: float | None = None


@dataclass(frozen=True)
class LightSpec:
    """A point light (position), a directional one (direction: the way the light
    travels) or a spot light (position, direction, inner and outer cone half-angles in
    degrees), SPEC section 13; each takes an RGB intensity.

    Parameters
    ----------
    type : {"point", "directional", "spot"}
    position : (float, float, float), optional
        World space; point and spot lights.
    direction : (float, float, float), optional
        The way the light travels, world space; directional and spot lights.
    inner, outer : float, optional
        A spot light's cone half-angles in degrees.
    intensity : (float, float, float)
        RGB.
    cast_shadows : bool
        Whether it casts shadows under the ``shadows`` option (SPEC section 14).

    Raises
    ------
    ValueError
        A key the type needs is missing, or one it does not have is given (named).
    """

    type: Literal["point", "directional", "spot"] = "point"
    position: Vec3 | None = None
    direction: Vec3 | None = None
    inner: float | None = None
    outer: float | None = None
    intensity: Vec3 = (1.0, 1.0, 1.0)
    cast_shadows: bool = True

    def __post_init__(self) -> None:
        keys = LIGHT_KEYS[self.type]
        for name in keys:
            if getattr(self, name) is None:
                raise ValueError(f"{name}: missing (a {self.type} light has {', '.join(keys)})")
        for name in ("position", "direction", "inner", "outer"):
            if name not in keys and getattr(self, name) is not None:
                raise ValueError(
                    f"{name}: not a key of a {self.type} light ({', '.join(keys)}, intensity)"
                )


LIGHT_KEYS = {
    "point": ("position",),
    "directional": ("direction",),
    "spot": ("position", "direction", "inner", "outer"),
}


@dataclass(frozen=True)
class Intrinsics:
    """A camera's pixel intrinsics, OpenCV's (SPEC section 11).

    Parameters
    ----------
    fx, fy : float
        Focal lengths in pixels.
    cx, cy : float
        The principal point in pixels, the first pixel's centre at 0.
    """

    fx: float
    fy: float
    cx: float
    cy: float


Mat3 = tuple[Vec3, Vec3, Vec3]
Row4 = tuple[float, float, float, float]
Mat4 = tuple[Row4, Row4, Row4, Row4]
Dist = tuple[float, float, float, float, float]
VIEW_DATA = ("poses", "lights", "materials", "background")  # a view's own scene data
CAMERA_KEYS = {  # each kind of camera: its required keys, then the optional ones
    "look-at": (("C", "K"), ("u", "f", "H", "W", "intrinsics", *VIEW_DATA)),
    "orthographic": (("C", "K", "H", "W", "orthographic"), ("u", *VIEW_DATA)),
    "OpenCV": (("K", "R", "t"), ("dist", *VIEW_DATA)),
    "GL pose": (("gl_pose", "intrinsics"), VIEW_DATA),
}
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")  # a background image: PNG or JPEG only


@dataclass(frozen=True)
class ViewSpec:
    """One camera: look-at (centre C, target K, up u, focal length f in pixels of an
    H x W image plane, default the base camera's; or C, K, u and pixel intrinsics),
    orthographic (C, K, u and a view H x W world units, SPEC section 15), OpenCV's K
    (3 x 3), R, t (world to camera, SPEC section 11) with optional distortion ``dist``
    (SPEC section 16), or an OpenGL camera-to-world ``gl_pose`` (4 x 4) with pixel
    intrinsics.

    Which kind it is follows from the keys: R or t make it OpenCV's, ``gl_pose`` a GL
    pose, ``"orthographic": true`` an orthographic camera, anything else a look-at. Every
    camera renders at the job's ``size``.

    Parameters
    ----------
    C : (float, float, float), optional
        A look-at camera's centre, world space.
    K : (float, float, float) or 3 x 3, optional
        A look-at camera's target (world space), or OpenCV's intrinsic matrix.
    u : (float, float, float), optional
        A look-at camera's up direction.
    f : float, optional
        A look-at camera's focal length, in the units of its image plane.
    H, W : float, optional
        A look-at camera's image plane height and width; an orthographic camera's view,
        world units.
    orthographic : bool, optional
        true: an orthographic camera (C, K, u, H, W).
    dist : (float, float, float, float, float), optional
        An OpenCV camera's distortion coefficients k1, k2, p1, p2, k3.
    intrinsics : Intrinsics, optional
        Pixel intrinsics: of a look-at camera (instead of f, H, W) or a GL pose.
    R : 3 x 3, optional
        OpenCV's rotation, world to camera.
    t : (float, float, float), optional
        OpenCV's translation, world to camera.
    gl_pose : 4 x 4, optional
        An OpenGL (pyrender) camera-to-world pose.
    poses : list of (4 x 4, PoseSpec or None), optional
        This view's own pose of each entry of the job's ``objects`` (None keeps the
        job's).
    lights : list of LightSpec, optional
        This view's own lights (instead of the job's).
    materials : list of (MaterialSpec or None), optional
        This view's material override of each entry of the job's ``objects`` (None
        keeps the job's), over the job's.
    background : (float, float, float) or str, optional
        This view's background: a colour, or a PNG or JPEG image file.

    Raises
    ------
    ValueError
        A key the kind needs is missing, a key it does not have is given, or K is not
        the kind's shape.
    """

    C: Vec3 | None = None
    K: Vec3 | Mat3 | None = None
    u: Vec3 | None = None
    f: float | None = None
    H: int | float | None = None  # an integer stays one (a job's digest is unchanged)
    W: int | float | None = None
    intrinsics: Intrinsics | None = None
    R: Mat3 | None = None
    t: Vec3 | None = None
    gl_pose: Mat4 | None = None
    orthographic: bool | None = None
    dist: Dist | None = None
    poses: list[Mat4 | PoseSpec | None] | None = None  # per entry of objects; None: kept
    lights: list[LightSpec] | None = None
    materials: list[MaterialSpec | None] | None = None  # per entry of objects; None: kept
    background: Vec3 | str | None = None

    @property
    def kind(self) -> str:
        """``"look-at"``, ``"orthographic"``, ``"OpenCV"`` or ``"GL pose"``."""
        if self.R is not None or self.t is not None:
            return "OpenCV"
        if self.gl_pose is not None:
            return "GL pose"
        return "orthographic" if self.orthographic is not None else "look-at"

    def __post_init__(self) -> None:
        if self.orthographic is False:
            raise ValueError("orthographic: true, or leave the key out for a look-at camera")
        required, optional = CAMERA_KEYS[self.kind]
        for name in required:
            if getattr(self, name) is None:
                raise ValueError(f"{name}: missing")
        for f in dataclasses.fields(self):
            if f.name not in required + optional and getattr(self, f.name) is not None:
                raise ValueError(
                    f"{f.name}: not a key of a{'n' if self.kind[0] in 'Oo' else ''} "
                    f"{self.kind} camera ({', '.join(required + optional)})"
                )
        matrix = self.K is not None and isinstance(self.K[0], tuple)
        if self.kind in ("look-at", "orthographic") and matrix:
            raise ValueError(
                f"K: a{'n' if self.kind[0] == 'o' else ''} {self.kind} camera's target is 3 "
                "numbers (OpenCV's K needs R, t)"
            )
        if self.kind == "OpenCV" and not matrix:
            raise ValueError("K: expected OpenCV's 3 x 3 intrinsic matrix")


@dataclass(frozen=True)
class Orbit:
    """Views around the scene's centre, looking at it: ``views`` of them, at azimuths in
    ``azimuth`` (degrees, about ``up``) and elevations ``elevation`` (degrees above the
    plane normal to ``up``: one value or a range). A grid by default (azimuth steps,
    elevation from the range's low end to its high end); ``hemisphere``: directions
    spread evenly over the area of the band (a Fibonacci spiral; elevation [0, 90] by
    default); ``random``: a seed, each view drawn at random, view k from the seed and k
    alone (area-uniform with ``hemisphere``).

    Parameters
    ----------
    views : int
        How many views, >= 1.
    elevation : float or (float, float), optional
        Degrees above the plane normal to ``up``: one value or a [low, high] range
        (default 20; [0, 90] with ``hemisphere``).
    radius : float, optional
        The cameras' distance from the centre (default: each framed to fit the scene).
    fov : float
        The field of view in degrees.
    up : (float, float, float)
        The axis of the azimuths, also the images' up.
    azimuth : (float, float)
        [low, high] in degrees about ``up``.
    hemisphere : bool
        Spread the directions evenly over the area of the band.
    random : int, optional
        A seed: each view drawn at random.

    Raises
    ------
    ValueError
        ``views`` < 1, an elevation range outside [-90, 90] or reversed, a reversed
        azimuth range, a zero ``up``, a ``radius`` <= 0 or a ``fov`` outside (0, 180)
        (degenerate frames).
    """

    views: int
    elevation: float | tuple[float, float] | None = None
    radius: float | None = None
    fov: float = 40.0
    up: Vec3 = (0.0, 0.0, 1.0)
    azimuth: tuple[float, float] = (0.0, 360.0)
    hemisphere: bool = False
    random: int | None = None

    def __post_init__(self) -> None:
        if self.views < 1:
            raise ValueError(f"views: a positive integer, got {self.views}")
        lo, hi = self.elevations
        if not -90.0 <= lo <= hi <= 90.0:
            raise ValueError(f"elevation: degrees, low <= high within [-90, 90], got {lo}, {hi}")
        if self.azimuth[1] < self.azimuth[0]:
            raise ValueError(f"azimuth: [low, high] in degrees, got {list(self.azimuth)}")
        if not np.linalg.norm(self.up) > 0:
            raise ValueError("up: must be a nonzero vector")
        if self.radius is not None and not 0.0 < self.radius < np.inf:
            raise ValueError(
                f"radius: a distance > 0 (the camera off the centre), got {self.radius}"
            )
        if not 0.0 < self.fov < 180.0:
            raise ValueError(f"fov: degrees, more than 0 and less than 180, got {self.fov}")

    @property
    def elevations(self) -> tuple[float, float]:
        """(low, high) elevation in degrees, defaults applied."""
        e = self.elevation
        if e is None:
            return (0.0, 90.0) if self.hemisphere else (20.0, 20.0)
        return (float(e), float(e)) if isinstance(e, float) else (float(e[0]), float(e[1]))

    def direction(self, k: int) -> list[float]:
        """The unit direction from the centre to view k's camera.

        Parameters
        ----------
        k : int
            The view, 0 <= k < ``views``.

        Returns
        -------
        list of float
            3 numbers, world space.

        Examples
        --------
        >>> [round(x, 6) for x in Orbit(views=4, elevation=0.0).direction(1)]
        [0.0, 1.0, 0.0]
        """
        (a0, a1), (e0, e1) = np.radians(self.azimuth), np.radians(self.elevations)
        n = self.views
        if self.random is not None:
            r1, r2 = np.random.default_rng([self.random, k]).random(2)
        elif self.hemisphere:
            r1, r2 = (k * 0.6180339887498949) % 1.0, (k + 0.5) / n
        else:
            full = np.isclose(a1 - a0, 2 * np.pi)
            r1, r2 = k / (n if full else max(n - 1, 1)), k / max(n - 1, 1)
        az = a0 + (a1 - a0) * r1
        if self.hemisphere:  # area-uniform: sin(elevation) uniform
            el = np.arcsin(np.sin(e0) + (np.sin(e1) - np.sin(e0)) * r2)
        else:
            el = e0 + (e1 - e0) * r2
        up = np.asarray(self.up, float) / np.linalg.norm(self.up)
        e_1 = np.array([1.0, 0.0, 0.0]) - up[0] * up  # x (or y) made normal to up
        if np.linalg.norm(e_1) < 1e-6:
            e_1 = np.array([0.0, 1.0, 0.0]) - up[1] * up
        e_1 /= np.linalg.norm(e_1)
        e_2 = np.cross(up, e_1)
        d = np.cos(el) * (np.cos(az) * e_1 + np.sin(az) * e_2) + np.sin(el) * up
        return [float(x) for x in d]


@dataclass(frozen=True)
class OrbitSet:
    """A job's ``cameras`` given as ``{"orbit": {...}}``.

    Parameters
    ----------
    orbit : Orbit
    """

    orbit: Orbit


@dataclass(frozen=True)
class PoseSpec:
    """An object's pose: rotation R (3 x 3) and translation t, or its origin at
    ``position`` with its +z axis towards ``look_at`` and its +y towards ``up``.

    Poses are world_from_object.

    Parameters
    ----------
    R : 3 x 3, optional
        The rotation, with ``t``.
    t : (float, float, float), optional
        The translation, world space.
    position : (float, float, float), optional
        The object's origin, world space, with ``look_at``.
    look_at : (float, float, float), optional
        Where its +z axis points to.
    up : (float, float, float), optional
        Where its +y axis points (default +z).

    Raises
    ------
    ValueError
        Keys of both forms, none, or one of a pair missing.
    """

    R: Mat3 | None = None
    t: Vec3 | None = None
    position: Vec3 | None = None
    look_at: Vec3 | None = None
    up: Vec3 | None = None

    def __post_init__(self) -> None:
        given = {f.name for f in dataclasses.fields(self) if getattr(self, f.name) is not None}
        if given and given <= {"R", "t"}:
            need = {"R", "t"}
        elif given and given <= {"position", "look_at", "up"}:
            need = {"position", "look_at"}
        else:
            raise ValueError(f": give R and t, or position, look_at (and up); got {sorted(given)}")
        if need - given:
            raise ValueError(f"{sorted(need - given)[0]}: missing")

    def matrix(self) -> list[list[float]]:
        """The pose as a 4 x 4 list, world_from_object.

        Returns
        -------
        list of list of float

        Raises
        ------
        ValueError
            ``look_at`` at ``position``, or ``up`` parallel to ``look_at - position``.

        Examples
        --------
        >>> PoseSpec(R=((1, 0, 0), (0, 1, 0), (0, 0, 1)), t=(1, 2, 3)).matrix()[0]
        [1.0, 0.0, 0.0, 1.0]
        """
        pose = np.eye(4)
        if self.R is not None and self.t is not None:
            pose[:3, :3], pose[:3, 3] = self.R, self.t
        else:
            p, target = np.asarray(self.position, float), np.asarray(self.look_at, float)
            z = target - p
            if not np.linalg.norm(z) > 0:
                raise ValueError("look_at: must differ from position")
            z /= np.linalg.norm(z)
            x = np.cross(np.asarray(self.up or (0.0, 0.0, 1.0), float), z)
            if not np.linalg.norm(x) > 1e-9:
                raise ValueError("up: parallel to look_at - position")
            x /= np.linalg.norm(x)
            pose[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
            pose[:3, 3] = p
        return pose.tolist()


@dataclass(frozen=True)
class ContinuousSymmetry:
    """A continuous symmetry of an object, as BOP's models_info.json writes it.

    Parameters
    ----------
    axis : (float, float, float)
        The axis of rotation, in the object's frame; nonzero.
    offset : (float, float, float)
        A point on the axis, in mm.
    """

    axis: Vec3
    offset: Vec3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not np.linalg.norm(self.axis) > 0:
            raise ValueError("axis: must be a nonzero vector")


@dataclass(frozen=True)
class SymmetrySpec:
    """An object's symmetries for BOP's models_info.json (its pose error metrics read
    them), in the object's frame, lengths in mm.

    Parameters
    ----------
    discrete : list of 4 x 4
        Rigid transforms that leave the object's look unchanged (translation in mm).
    continuous : list of ContinuousSymmetry
        Axes of rotation that do.

    Raises
    ------
    ValueError
        A discrete symmetry that is not rigid.
    """

    discrete: list[Mat4] = field(default_factory=list)
    continuous: list[ContinuousSymmetry] = field(default_factory=list)

    def __post_init__(self) -> None:
        for k, m in enumerate(self.discrete):
            try:
                _check_pose([list(row) for row in m])
            except ValueError as exc:
                raise ValueError(f"discrete[{k}]{str(exc).removeprefix('pose')}") from None

    def bop(self) -> dict[str, Any]:
        """The symmetries as models_info.json's keys.

        Returns
        -------
        dict
            ``symmetries_discrete`` (each matrix's 16 numbers, row-major) and
            ``symmetries_continuous`` (``axis``, ``offset``), the empty ones left out.
        """
        out: dict[str, Any] = {}
        if self.discrete:
            out["symmetries_discrete"] = [[x for row in m for x in row] for m in self.discrete]
        if self.continuous:
            out["symmetries_continuous"] = [
                {"axis": list(c.axis), "offset": list(c.offset)} for c in self.continuous
            ]
        return out


@dataclass(frozen=True)
class ObjectSpec:
    """One posed object of a job: a mesh or scene file (every object it holds, each
    moved by ``pose``) or a seed .mat, a material override, a name and a BOP obj_id.

    Parameters
    ----------
    mesh : str, optional
        A mesh or scene file (``glshade.load_scene``).
    mat : str, optional
        A seed .mat instead.
    pose : 4 x 4 or PoseSpec, optional
        world_from_object; must be rigid.
    material : MaterialSpec, optional
    name : str, optional
    obj_id : int, optional
        The BOP object id (default the entry's place, 1, 2, ...).
    symmetries : SymmetrySpec, optional
        For the BOP dataset's models_info.json (the bop layout only).

    Raises
    ------
    ValueError
        Both or neither of ``mesh`` and ``mat``.
    """

    mesh: str | None = None
    mat: str | None = None
    pose: Mat4 | PoseSpec | None = None
    material: MaterialSpec | None = None
    name: str | None = None
    obj_id: int | None = None
    symmetries: SymmetrySpec | None = None

    def __post_init__(self) -> None:
        if (self.mesh is None) == (self.mat is None):
            raise ValueError("mesh: give exactly one of mesh, mat")


@dataclass(frozen=True)
class BopSpec:
    """The BOP layout's scene.

    Parameters
    ----------
    depth_scale : float
        Millimetres per unit of the 16-bit depth images, > 0.
    mm_per_unit : float
        The millimetres a scene unit is, > 0.
    scene_id : int
        The scene folder, ``%06d``, >= 0.
    coco : bool
        Also write the scene's COCO annotations, ``scene_gt_coco.json`` (as the BOP
        toolkit's ``calc_gt_coco.py`` names them; images ``rgb/{im:06d}.png``).

    Raises
    ------
    ValueError
        A scale that is not > 0, a negative scene id.
    """

    depth_scale: float = 0.1
    mm_per_unit: float = 1.0
    scene_id: int = 0
    coco: bool = False

    def __post_init__(self) -> None:
        if not self.depth_scale > 0 or not self.mm_per_unit > 0:
            raise ValueError("depth_scale: depth_scale and mm_per_unit must be > 0")
        if self.scene_id < 0:
            raise ValueError(f"scene_id: must be >= 0, got {self.scene_id}")


@dataclass(frozen=True)
class PlacementSpec:
    """Objects placed at random on a support plane, each resting on it (its lowest point
    on the plane), turned about the plane's normal by a random angle, its centre drawn
    uniformly in a rectangle of the plane; no two bounding spheres overlap (redrawn up to
    ``tries`` times an object).

    Parameters
    ----------
    centre : (float, float, float)
        A point of the plane, the rectangle's centre.
    normal : (float, float, float)
        The plane's normal (up); nonzero.
    extent : (float, float)
        The rectangle's half-sizes along the plane's two axes, >= 0.
    rotate : bool
        Turn each object about the normal by an angle drawn in [0, 360) degrees.
    gap : float
        The least distance between two bounding spheres, >= 0.
    tries : int
        Draws an object gets before the view fails, >= 1.

    Raises
    ------
    ValueError
        A zero normal, a negative extent or gap, tries < 1.
    """

    centre: Vec3 = (0.0, 0.0, 0.0)
    normal: Vec3 = (0.0, 0.0, 1.0)
    extent: tuple[float, float] = (0.5, 0.5)
    rotate: bool = True
    gap: float = 0.0
    tries: int = 100

    def __post_init__(self) -> None:
        if not np.linalg.norm(self.normal) > 0:
            raise ValueError("normal: must be a nonzero vector")
        if min(self.extent) < 0:
            raise ValueError(f"extent: half-sizes >= 0, got {list(self.extent)}")
        if self.gap < 0:
            raise ValueError(f"gap: a distance >= 0, got {self.gap}")
        if self.tries < 1:
            raise ValueError(f"tries: a positive integer, got {self.tries}")


def _check_range(name: str, lo: float, hi: float, least: float = -np.inf) -> None:
    if not least <= lo <= hi:
        raise ValueError(f"{name}: [low, high] with {least:g} <= low <= high, got [{lo}, {hi}]")


@dataclass(frozen=True)
class LightDraw:
    """Lights drawn at random: how many, of which types, where, of which colour.

    A light's direction from ``target`` has an azimuth drawn in [0, 360) degrees about
    ``up`` and an elevation in ``elevation``; a point or spot light stands at a distance
    drawn in ``distance`` along it (a spot light aimed at ``target``); a directional
    light travels the other way. Its intensity is a colour drawn per channel between
    ``colour``'s two ends, times a factor drawn in ``intensity``.

    Parameters
    ----------
    count : (int, int)
        [low, high] lights, each number as likely; low >= 1.
    types : list of {"point", "directional", "spot"}
        Drawn from, each as likely.
    target : (float, float, float)
        What the lights face.
    up : (float, float, float)
        The axis of the azimuths; nonzero.
    distance : (float, float)
        [low, high] from ``target``, > 0.
    elevation : (float, float)
        [low, high] degrees above the plane normal to ``up``, within [-90, 90].
    colour : ((float, float, float), (float, float, float))
        The ends of each channel's range.
    intensity : (float, float)
        [low, high] factor, >= 0.
    cone : (float, float)
        A spot light's inner and outer half-angles in degrees.

    Raises
    ------
    ValueError
        A reversed or out-of-range range, no types, a zero ``up``.
    """

    count: tuple[int, int] = (1, 1)
    types: list[Literal["point", "directional", "spot"]] = field(default_factory=lambda: ["point"])
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 0.0, 1.0)
    distance: tuple[float, float] = (2.0, 4.0)
    elevation: tuple[float, float] = (20.0, 80.0)
    colour: tuple[Vec3, Vec3] = ((1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    intensity: tuple[float, float] = (1.0, 1.0)
    cone: tuple[float, float] = (15.0, 25.0)

    def __post_init__(self) -> None:
        _check_range("count", *self.count, least=1)
        if not self.types:
            raise ValueError("types: at least one light type")
        if not np.linalg.norm(self.up) > 0:
            raise ValueError("up: must be a nonzero vector")
        _check_range("distance", *self.distance, least=1e-12)
        _check_range("elevation", *self.elevation, least=-90.0)
        if self.elevation[1] > 90.0:
            raise ValueError(f"elevation: degrees within [-90, 90], got {list(self.elevation)}")
        _check_range("intensity", *self.intensity, least=0.0)
        for lo, hi in zip(*self.colour, strict=True):
            _check_range("colour", lo, hi, least=0.0)


@dataclass(frozen=True)
class MaterialJitter:
    """Each object's material drawn about its own: every RGB channel of ka, kd and ks
    times a factor drawn in [1 - j, 1 + j] (clamped to [0, 1]), ncoeff times one in
    [1 - j, 1 + j]; a coefficient with a texture map is kept as it is.

    Parameters
    ----------
    ka, kd, ks, ncoeff : float
        The relative amplitude j of each, in [0, 1].

    Raises
    ------
    ValueError
        An amplitude outside [0, 1].
    """

    ka: float = 0.0
    kd: float = 0.0
    ks: float = 0.0
    ncoeff: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if not 0.0 <= getattr(self, f.name) <= 1.0:
                raise ValueError(f"{f.name}: an amplitude in [0, 1], got {getattr(self, f.name)}")


@dataclass(frozen=True)
class RandomizeSpec:
    """A job's domain randomisation: each view's object placement, lights, materials and
    background drawn from ``seed`` and the view's number alone (numpy's Generator seeded
    with ``[seed, view, part]``), so any worker, engine, shard or resume draws the same.

    Parameters
    ----------
    seed : int
        >= 0.
    placement : PlacementSpec, optional
        Objects on a support plane (needs ``objects``).
    lights : LightDraw, optional
    materials : MaterialJitter, optional
        Needs ``objects``.
    backgrounds : str, optional
        A folder of PNG and JPEG images, one drawn a view.

    Raises
    ------
    ValueError
        A negative seed.
    """

    seed: int
    placement: PlacementSpec | None = None
    lights: LightDraw | None = None
    materials: MaterialJitter | None = None
    backgrounds: str | None = None

    def __post_init__(self) -> None:
        if self.seed < 0:
            raise ValueError(f"seed: an integer >= 0, got {self.seed}")


@dataclass(frozen=True)
class JobSpec:
    """Every key a job may hold (render options as RenderOptions names them).

    Parameters
    ----------
    id : str or int, optional
        The job's id (default ``job<k>``, k its place in the manifest).
    mesh : str, optional
        A mesh or scene file (``glshade.load_scene``). Exactly one of ``mesh``, ``mat``,
        ``scene`` and ``objects``.
    mat : str, optional
        A seed .mat.
    scene : {"demo"}, optional
        The built-in demo scene.
    objects : list of ObjectSpec, optional
        Posed objects.
    material : MaterialSpec, optional
        Replaces coefficients of every object's material.
    lights : list of LightSpec, optional
        The scene's lights (default: a .mat's and the demo's own; otherwise
        ``glshade.default_lights`` from each view's camera).
    ambient : (float, float, float), optional
        The ambient light Ia.
    background : (float, float, float) or str, optional
        The background colour bC, or a PNG or JPEG image file behind the objects.
    randomize : RandomizeSpec, optional
        Each view's placement, lights, materials and background drawn from a seed.
    camera : ViewSpec, optional
        One view; at most one of ``camera`` and ``cameras``.
    cameras : list of ViewSpec or OrbitSet, optional
        A camera set.
    size : (int, int), optional
        (rows, cols) of every view.
    output : str, optional
        The output pattern, with ``{id}``, ``{view}``, ``{shading}``, ``{terms}``,
        ``{preset}`` (default ``out/batch/{id}/{view:05d}``; the bop layout: the split
        folder, default ``out/bop/{id}``).
    formats : list of str or str, optional
        Of ``FORMATS`` (default ``png``); the bop layout: of ``BOP_FORMATS``, on request.
    png_level : int
        zlib's level of the PNGs, 0 to 9.
    layout : {"files", "bop", "coco"}
        Files by the pattern, a BOP scene folder, or a COCO dataset folder.
    bop : BopSpec, optional
        The BOP scene's settings (only with the bop layout).
    shading, terms, preset, attenuation, attenuation_coeffs, interpolation : optional
        RenderOptions fields of the same name, checked by RenderOptions itself.
    visibility, lighting_point, reflection, samples, max_error, cull, depth_prepass : optional
        RenderOptions fields too.
    shadows, shadow_map_size, shadow_kernel, shadow_bias, shadow_normal_offset : optional
        RenderOptions fields too (SPEC section 14; shadows change RGB only).
    """

    id: str | int | None = None
    mesh: str | None = None
    mat: str | None = None
    scene: Literal["demo"] | None = None
    objects: list[ObjectSpec] | None = None
    material: MaterialSpec | None = None
    lights: list[LightSpec] | None = None
    ambient: Vec3 | None = None
    background: Vec3 | str | None = None
    randomize: RandomizeSpec | None = None
    camera: ViewSpec | None = None
    cameras: list[ViewSpec] | OrbitSet | None = None
    size: tuple[int, int] | None = None
    output: str | None = None
    formats: list[Format] | Format | None = None
    png_level: int = PNG_LEVEL
    layout: Literal["files", "bop", "coco"] = "files"
    bop: BopSpec | None = None
    # render options, checked by RenderOptions itself
    shading: str | None = None
    terms: str | list[str] | None = None
    preset: str | None = None
    attenuation: str | None = None
    attenuation_coeffs: Vec3 | None = None
    interpolation: str | None = None
    visibility: str | None = None
    lighting_point: str | None = None
    reflection: str | None = None
    samples: int | None = None
    max_error: float | None = None
    cull: str | None = None
    depth_prepass: str | None = None
    shadows: str | None = None
    shadow_map_size: int | None = None
    shadow_kernel: int | None = None
    shadow_bias: float | None = None
    shadow_normal_offset: float | None = None


def manifest_help() -> str:
    """What ``glshade batch --help`` says of the manifest: its form, an example, every
    key of a job (JobSpec's fields, so the list follows the schema) and the ``K`` trap.

    Returns
    -------
    str
        Lines of at most 88 characters.

    Examples
    --------
    >>> "cameras" in manifest_help() and "intrinsic matrix" in manifest_help()
    True
    """
    keys = ", ".join(f.name for f in dataclasses.fields(JobSpec))
    return "\n".join(
        [
            "The manifest: JSON Lines (one job an object a line) or TOML ([[job]] tables).",
            "A job, for example:",
            '  {"id": "duck", "mesh": "duck.glb", "size": [480, 640],',
            '   "cameras": {"orbit": {"views": 100, "elevation": 20}},',
            '   "output": "out/{id}/{view:05d}", "formats": ["png", "depth"]}',
            "",
            *textwrap.wrap(f"A job's keys: {keys}.", 88),
            "",
            "A camera is a look-at {C, K, u, f, H, W}: there K is the point looked at;",
            "or OpenCV's {K, R, t}: there K is the 3 x 3 intrinsic matrix; or",
            "{gl_pose, intrinsics}. Every key, with what it holds, is in one table on the",
            "Batch rendering page of glshade's documentation.",
        ]
    )


NOT_OPTIONS = ("outputs",)  # extra per-pixel results: no batch format writes them yet
OPTION_KEYS = tuple(k for k in RenderOptions.__dataclass_fields__ if k not in NOT_OPTIONS)


SCHEMA_FORMS = ("jsonl", "toml")  # glshade batch --schema FORM


def manifest_schema(form: str = "jsonl") -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a manifest, generated from ``JobSpec`` and what
    it holds (``schema.json_schema``), the render options' choices taken from
    RenderOptions' own Literal types (which it checks them against).

    Parameters
    ----------
    form : {"jsonl", "toml"}
        ``"jsonl"``: the schema of one job, which each line of a JSON Lines manifest
        meets; ``"toml"``: of a TOML manifest's document, ``{"job": [job, ...]}``.

    Returns
    -------
    dict of str to Any

    Raises
    ------
    ValueError
        An unknown ``form``.
    """
    if form not in SCHEMA_FORMS:
        raise ValueError(f"form: choose from {', '.join(SCHEMA_FORMS)}, got {form!r}")
    found = schema.json_schema(
        JobSpec,
        "glshade batch manifest" + (" (TOML)" if form == "toml" else " job"),
        "A job of a glshade batch manifest: one line of a JSON Lines manifest, or one "
        "[[job]] table of a TOML manifest (docs/batch.md). Paths resolve against the "
        "manifest's folder.",
    )
    properties = found["$defs"]["JobSpec"]["properties"]
    hints = typing.get_type_hints(RenderOptions)
    for key in OPTION_KEYS:
        hint = hints[key]
        literals = [t for t in (hint, *get_args(hint)) if get_origin(t) is Literal]
        if literals:  # the option's fixed values: a Literal, or an Optional one
            properties[key]["anyOf"] = [{"enum": list(get_args(literals[0]))}, {"type": "null"}]
    if form == "toml":
        defs = found.pop("$defs")
        job = {"type": "array", "items": {"$ref": found.pop("$ref")}}
        found.update(type="object", properties={"job": job}, additionalProperties=False)
        found["$defs"] = defs
    return found


# -- reading ----------------------------------------------------------------------------


def read_manifest(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Jobs of a .jsonl (one JSON object a line) or .toml ([[job]] tables) manifest.

    A line that is not valid JSON (or not UTF-8) becomes a job holding only its parse
    error, so it is recorded as failed without stopping the batch. Blank lines and lines
    starting with ``#`` are skipped.

    Parameters
    ----------
    path : str or os.PathLike
        The manifest; ``.toml`` (any case) is read as TOML, anything else as JSON Lines.

    Returns
    -------
    list of dict
        The raw jobs, not yet validated (``parse_job``), each with its ``_line`` (a
        TOML job: its place, 1, 2, ...); a bad line's ``{"id": "line<i>", "_line": i,
        "_error": ...}``.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        A .toml file that is not UTF-8 or not valid TOML, holds a key other than
        ``job``, or whose ``job`` is not an array of tables.
    """
    path = Path(path)
    try:
        check_input_file(path)  # a name too long, a symlink loop, a FIFO or a folder
    except ValueError as exc:
        raise ValueError(f"JOBS: {str(exc).removeprefix('path: ')}") from None
    if not path.is_file():
        raise FileNotFoundError(f"JOBS: no such manifest: {path}")
    raw = path.read_bytes()
    if path.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(raw.decode("utf-8"))
        except UnicodeDecodeError as exc:  # a ValueError, but Python's words name no file
            raise ValueError(
                f"JOBS: {path.name} is not UTF-8 text ({exc.reason} at byte {exc.start})"
            ) from None
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"JOBS: {path.name} is not valid TOML ({exc})") from exc
        except RecursionError:  # a RuntimeError, which would read as a failed render
            raise ValueError(f"JOBS: {path.name}: TOML nested too deeply to read") from None
        unknown = set(data) - {"job"}
        if unknown:
            raise schema.unknown_key("", sorted(unknown)[0], ["job"])
        jobs = data.get("job", [])
        if not isinstance(jobs, list):
            raise ValueError("JOBS: a TOML manifest holds [[job]] tables")
        return [dict(j, _line=i + 1) for i, j in enumerate(jobs)]
    out = []
    text = raw.decode("utf-8", errors="surrogateescape")  # a bad byte fails its line only
    for i, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        if not line.isascii() and not _is_utf8(line):
            out.append({"id": f"line{i}", "_line": i, "_error": f"line {i}: not UTF-8 text"})
            continue
        try:
            job = json.loads(line)
            if not isinstance(job, dict):
                raise ValueError("a job is a JSON object")
            out.append(dict(job, _line=i))
        except ValueError as exc:
            out.append({"id": f"line{i}", "_line": i, "_error": f"line {i}: {exc}"})
        except RecursionError:  # a RuntimeError, which would read as a failed render
            error = f"{path.name} line {i}: JSON nested too deeply to read"
            out.append({"id": f"line{i}", "_line": i, "_error": error})
    return out


def _is_utf8(line: str) -> bool:
    """Whether ``line`` (decoded with surrogateescape) held only valid UTF-8."""
    try:
        line.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


class Views:
    """A job's camera set, view k computed on demand (a dict the worker resolves).

    ``len(views)`` is the number of views; ``views[k]`` the dict of view k:
    ``{"default": True}`` (no cameras: the scene's own), an orbit's ``{"orbit": k,
    "direction", "up", "radius", "fov"}``, or a ViewSpec's keys that are given, with
    ``poses`` as 4 x 4 lists. An index outside the set raises IndexError.

    Parameters
    ----------
    cameras : list of ViewSpec, OrbitSet or None
        None: one view, the scene's own camera.
    """

    def __init__(self, cameras: list[ViewSpec] | OrbitSet | None) -> None:
        self.cameras = cameras
        self.paths: dict[str, str] = {}  # a view's background image -> resolved (parse_job)

    def __len__(self) -> int:
        if self.cameras is None:
            return 1
        if isinstance(self.cameras, OrbitSet):
            return self.cameras.orbit.views
        return len(self.cameras)

    def __getitem__(self, k: int) -> dict[str, Any]:
        if not 0 <= k < len(self):
            raise IndexError(f"view {k} of {len(self)}")
        if self.cameras is None:
            return {"default": True}
        if isinstance(self.cameras, OrbitSet):
            o = self.cameras.orbit
            return {
                "orbit": k,
                "direction": o.direction(k),
                "up": list(o.up),
                "radius": o.radius,
                "fov": o.fov,
            }
        view = self.cameras[k]
        out = _drop_none(asdict(view))
        if view.poses is not None:
            out["poses"] = [None if p is None else pose_matrix(p) for p in view.poses]
        if view.materials is not None:
            out["materials"] = [_material(m) for m in view.materials]
        if view.lights is not None:
            out["lights"] = [_drop_none(asdict(light)) for light in view.lights]
        if isinstance(view.background, str):
            out["background"] = self.paths.get(view.background, view.background)
        elif view.background is not None:
            out["background"] = list(view.background)
        return out

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return (self[k] for k in range(len(self)))


def _drop_none(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if v is not None}


@dataclass
class Job:
    """One validated job: everything but the (worker-side) loading of its scene.

    layout "files": each format of a frame at ``output`` (a pattern) plus its suffix;
    "bop": a BOP scene folder ``root`` (``bop`` its BopSpec), frame k its image k.
    Made by ``parse_job``.

    Attributes
    ----------
    id : str
    source : dict
        The scene: ``mesh``, ``mat``, ``scene`` or ``objects`` (paths resolved), and the
        overrides given (``material``, ``lights`` as glshade lights, made once here,
        ``ambient``, ``background``, ``size``), as ``load_job`` reads them.
    views : Views
    options : RenderOptions
    output : str
        The output pattern, resolved (the bop layout: the split folder).
    formats : list of str
        Of ``FORMATS`` (the bop layout: of ``BOP_FORMATS``, those asked for, or none).
    png_level : int
        zlib's level of the PNGs.
    layout : str
        ``"files"`` or ``"bop"``.
    bop : BopSpec or None
        Under the bop layout.
    limits : Limits
        The budgets and allowed folders the loaders read the job's files with.
    digest : str
        A hash of the job's manifest entry (16 hex digits): a resume renders again the
        frames recorded under another (the entry was edited since).
    randomize : RandomizeSpec or None
        What each view draws (``glshade.batch.randomize.draw``).
    backgrounds : tuple of str
        The images ``randomize.backgrounds`` holds, resolved, in name order.
    """

    id: str
    source: dict[str, Any]
    views: Views
    options: RenderOptions
    output: str
    formats: list[str]
    png_level: int = PNG_LEVEL
    layout: str = "files"
    bop: BopSpec | None = None
    limits: Limits = field(default_factory=Limits)
    digest: str = ""  # the manifest entry's content hash: its frames' records carry it
    randomize: RandomizeSpec | None = None
    backgrounds: tuple[str, ...] = ()  # randomize.backgrounds' images, resolved, sorted

    @property
    def colour_only(self) -> bool:
        """Only 8-bit PNG asked for: render to an 8-bit target (Renderer.render_uint8)."""
        return self.formats == ["png"] and self.layout == "files"

    @property
    def root(self) -> str:
        """A BOP job's scene folder."""
        assert self.bop is not None
        return os.path.join(self._fill(self.output), f"{self.bop.scene_id:06d}")

    @property
    def dataset(self) -> str:
        """A BOP job's dataset folder, the split folder's parent: its camera.json and
        models/ (``glshade.bop.write_camera``, ``write_models``)."""
        return os.path.dirname(os.path.normpath(self._fill(self.output))) or "."

    def _fill(self, pattern: str, **view: int) -> str:
        o = self.options
        terms = "+".join(sorted(o.terms))
        return pattern.format(id=self.id, shading=o.shading, terms=terms, preset=o.preset, **view)

    def base(self, view: int) -> str:
        """The frame's outputs' path without suffix (a BOP frame: its rgb image's).

        Parameters
        ----------
        view : int

        Returns
        -------
        str
        """
        if self.layout == "bop":
            return os.path.join(self.root, "rgb", f"{view:06d}")
        if self.layout == "coco":
            return os.path.join(self._fill(self.output), "images", f"{view:06d}")
        return self._fill(self.output, view=view)

    def outputs(self, view: int) -> list[str]:
        """The frame's files whose presence says it is done (a BOP frame: its depth and
        rgb images, written after its masks and records, rgb last).

        Parameters
        ----------
        view : int

        Returns
        -------
        list of str
            One path a format, in the order of ``formats``.

        Examples
        --------
        >>> job = parse_job({"id": "d", "scene": "demo", "cameras": {"orbit": {"views": 10}},
        ...                  "output": "out/{id}/{view:03d}", "formats": ["png", "depth"]}, 0)
        >>> job.outputs(7)
        ['out/d/007.png', 'out/d/007.depth.npy']
        """
        if self.layout == "bop":  # the formats asked for, depth, then rgb (written last)
            extras = [self.bop_extra(f, view) for f in self.formats]
            depth = os.path.join(self.root, "depth", f"{view:06d}.png")
            return [*extras, depth, self.base(view) + ".png"]
        base = self.base(view)
        return [base + FORMATS[f] for f in self.formats]

    def bop_extra(self, fmt: str, view: int) -> str:
        """A BOP frame's file of an extra format: ``{scene}/{fmt}/{view:06d}`` with the
        format's extension (``object_id/000007.png``, ``normals/000007.npy``).

        Parameters
        ----------
        fmt : str
            Of ``BOP_FORMATS``.
        view : int

        Returns
        -------
        str
        """
        return os.path.join(self.root, fmt, f"{view:06d}{Path(FORMATS[fmt]).suffix}")

    def planned(self, view: int) -> list[str]:
        """Every file the frame writes, for ``--dry-run``: ``outputs`` and, for a BOP
        frame, its masks, one pattern a folder (``mask/{view:06d}_*.png``: one file an
        object, counted only once the job's files are read).

        Parameters
        ----------
        view : int

        Returns
        -------
        list of str

        Examples
        --------
        >>> job = parse_job({"id": "d", "scene": "demo", "layout": "bop", "output": "ds"}, 0)
        >>> [p.split("000000/")[1] for p in job.planned(3)]
        ['depth/000003.png', 'rgb/000003.png', 'mask/000003_*.png', 'mask_visib/000003_*.png']
        """
        paths = self.outputs(view)
        if self.layout == "bop":
            paths += [os.path.join(self.root, k, f"{view:06d}_*.png") for k in MASK_FOLDERS]
        return paths

    def frame_dir(self, view: int) -> str:
        """The folder whose cameras.jsonl describes the frame: a BOP job's scene folder,
        else the folder of the frame's first output.

        Parameters
        ----------
        view : int

        Returns
        -------
        str
            ``"."`` for outputs in the current folder.
        """
        if self.layout == "bop":
            return self.root
        if self.layout == "coco":
            return self._fill(self.output)
        return os.path.dirname(self.outputs(view)[0]) or "."


def _resolve(path: str, base: Path | None) -> str:
    p = Path(path).expanduser()
    return str(p if p.is_absolute() or base is None else base / p)


def _confined(key: str, path: str, manifest: Path | None, limits: Limits) -> str:
    """The file a manifest names: resolved against the manifest's folder and, when the
    manifest is known, confined to it or to a folder ``limits`` allows."""
    if manifest is None:
        return path
    try:
        confine(manifest, os.path.expanduser(path), limits)
    except ValueError as exc:
        raise ValueError(f"{key}: {exc}") from None
    return _resolve(path, manifest.parent)


def _material(spec: MaterialSpec | None) -> dict[str, Any] | None:
    return None if spec is None else _drop_none(asdict(spec))


def make_lights(specs: Sequence[LightSpec | dict[str, Any]], at: str) -> list[Any]:
    """The glshade lights of a manifest's lights (a job's, a view's or a drawn view's):
    the one place a manifest light becomes a light, so a new light field is one line
    here and one in LightSpec.

    Parameters
    ----------
    specs : sequence of LightSpec or dict
        LightSpecs, or their dicts (``cameras.jsonl``'s drawn lights).
    at : str
        Where they are, for errors (``"lights"``, ``"cameras[3].lights"``).

    Returns
    -------
    list of PointLight, DirectionalLight or SpotLight

    Raises
    ------
    ValueError
        Naming ``at[k].field``: from the light's own checks.
    """
    out = []
    for k, light in enumerate(specs):
        try:
            out.append(make_light(light if isinstance(light, dict) else asdict(light)))
        except ValueError as exc:
            raise ValueError(f"{at}[{k}].{exc}") from None
    return out


def make_light(spec: dict[str, Any]) -> Any:
    """The glshade light of a manifest's light (LightSpec as a dict).

    Parameters
    ----------
    spec : dict
        ``type`` (default ``"point"``), ``intensity`` (default white) and the type's
        keys.

    Returns
    -------
    PointLight, DirectionalLight or SpotLight

    Raises
    ------
    ValueError
        From the light's own checks (named by field).

    Examples
    --------
    >>> make_light({"type": "directional", "direction": (0, 0, -1)}).direction
    array([ 0.,  0., -1.])
    """
    from ..scene import DirectionalLight, PointLight, SpotLight

    kind, intensity = spec.get("type", "point"), spec.get("intensity", (1.0, 1.0, 1.0))
    cast = spec.get("cast_shadows", True)
    if kind == "directional":
        return DirectionalLight(spec["direction"], intensity, cast)
    if kind == "spot":
        return SpotLight(
            spec["position"], spec["direction"], spec["inner"], spec["outer"], intensity, cast
        )
    return PointLight(spec["position"], intensity, cast)


def pose_matrix(pose: Any) -> list[list[float]]:
    """A manifest's pose (a 4 x 4 list or a PoseSpec) as a 4 x 4 list.

    Parameters
    ----------
    pose : 4 x 4 sequence or PoseSpec
        world_from_object.

    Returns
    -------
    list of list of float
        Not checked rigid here (``parse_job`` checks).

    Raises
    ------
    ValueError
        As ``PoseSpec.matrix``.
    """
    return pose.matrix() if isinstance(pose, PoseSpec) else [list(row) for row in pose]


def _check_pose(pose: list[list[float]]) -> None:
    m = np.asarray(pose, float)
    R = m[:3, :3]
    if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"pose: the last row must be [0, 0, 0, 1], got {m[3].tolist()}")
    if not is_rotation(R):
        raise ValueError("pose: not rigid (its 3 x 3 part must be a rotation, det +1)")


def parse_job(
    raw: dict[str, Any],
    index: int,
    base: str | os.PathLike[str] | None = None,
    manifest: str | os.PathLike[str] | None = None,
    limits: Limits | None = None,
) -> Job:
    """Validate one manifest entry; ValueError naming the field's path otherwise.

    Relative mesh, mat, objects and output paths resolve against ``base`` (the
    manifest's folder; ``manifest``'s folder when given). With ``manifest`` given, the
    files a job names must lie, after symlinks, inside the manifest's folder or a
    folder ``limits.allow`` holds (``--allow-path``); ``limits`` also go to the loaders.
    No file is opened here.

    Parameters
    ----------
    raw : dict
        A job as ``read_manifest`` gives it.
    index : int
        Its place among the manifest's jobs (its default id is ``job<index>``).
    base : str or os.PathLike, optional
        The folder relative paths resolve against (default: as given).
    manifest : str or os.PathLike, optional
        The manifest file: its folder is ``base`` and confines the job's files.
    limits : Limits, optional
        Default ``Limits()``.

    Returns
    -------
    Job

    Raises
    ------
    ValueError
        Naming the field's path: a line that was not JSON, an unknown key, a wrong type,
        a missing or conflicting key, a file outside the allowed folders, a pose that is
        not rigid, a bad output pattern or formats, keys the layout does not take.

    Examples
    --------
    >>> parse_job({"scene": "demo", "mesh": "duck.obj"}, 0)
    Traceback (most recent call last):
    ...
    ValueError: mesh, mat, scene, objects: give exactly one of them
    """
    if "_error" in raw:
        raise ValueError(raw["_error"])
    raw = {k: v for k, v in raw.items() if k != "_line"}
    spec: JobSpec = schema.read(JobSpec, raw, "")
    limits = limits or Limits()
    where = None if manifest is None else Path(manifest)
    folder = where.parent if where is not None else None if base is None else Path(base)
    job_id = str(spec.id if spec.id is not None else f"job{index}")
    _check_keys(spec)

    def path_of(key: str, path: str) -> str:
        if where is not None:
            return _confined(key, path, where, limits)
        return _resolve(path, folder)

    source = _job_source(spec, path_of)
    opts = {k: getattr(spec, k) for k in OPTION_KEYS if getattr(spec, k) is not None}
    options = RenderOptions(**opts)
    views = Views([spec.camera] if spec.camera is not None else spec.cameras)
    _check_view_data(spec, views, path_of)
    backgrounds = _randomize(spec, path_of, folder)
    bop = layout_checks(spec, options)
    output = _job_output(spec, len(views), folder)
    if spec.layout == "files":
        formats = _job_formats(spec)
    else:  # a dataset: its own images (coco: png), and the extras asked for
        formats = (["png"] if spec.layout == "coco" else []) + _dataset_formats(spec)
    digest = hashlib.sha256(json.dumps(raw, sort_keys=True, default=str).encode()).hexdigest()
    return Job(
        job_id, source, views, options, output, formats, spec.png_level, spec.layout, bop, limits,
        digest[:16], spec.randomize, backgrounds,
    )  # fmt: skip


def _check_keys(spec: JobSpec) -> None:
    """The checks across a job's keys that its schema cannot make."""
    given = [k for k in ("mesh", "mat", "scene", "objects") if getattr(spec, k) is not None]
    if len(given) != 1:
        raise ValueError("mesh, mat, scene, objects: give exactly one of them")
    if spec.camera is not None and spec.cameras is not None:
        raise ValueError("camera, cameras: give one of them")
    if spec.size is not None and min(spec.size) < 1:
        raise ValueError(f"size: expected [rows, cols] of positive integers, got {list(spec.size)}")
    if isinstance(spec.cameras, list) and not spec.cameras:
        raise ValueError("cameras: an empty list")
    if isinstance(spec.objects, list) and not spec.objects:
        raise ValueError("objects: an empty list")
    if not 0 <= spec.png_level <= 9:
        raise ValueError(f"png_level: an integer 0-9, got {spec.png_level}")


def _job_source(spec: JobSpec, path_of: Any) -> dict[str, Any]:
    """What a job renders (files resolved by ``path_of(key, path)``), lights checked."""
    source: dict[str, Any] = {}
    for key in ("mesh", "mat"):
        if getattr(spec, key) is not None:
            source[key] = path_of(key, getattr(spec, key))
    if spec.scene is not None:
        source["scene"] = spec.scene
    if spec.objects is not None:
        objects = []
        for k, o in enumerate(spec.objects):
            at = f"objects[{k}]"
            kind = "mesh" if o.mesh is not None else "mat"
            entry: dict[str, Any] = {kind: path_of(f"{at}.{kind}", getattr(o, kind))}
            if o.pose is not None:
                entry["pose"] = _checked_pose(o.pose, f"{at}.pose")
            entry.update(material=_material(o.material), name=o.name, obj_id=o.obj_id)
            if o.symmetries is not None:
                entry["symmetries"] = o.symmetries.bop()
            objects.append(_drop_none(entry))
        source["objects"] = objects
    if spec.material is not None:
        source["material"] = _material(spec.material)
    if spec.lights is not None:  # made here, once: the worker takes them as they are
        source["lights"] = make_lights(spec.lights, "lights")
    if spec.ambient is not None:
        source["ambient"] = list(spec.ambient)
    if spec.background is not None:
        source["background"] = _background(spec.background, "background", path_of)
    if spec.size is not None:
        source["size"] = list(spec.size)
    return source


def _background(value: Any, at: str, path_of: Any) -> Any:
    """A background as the worker takes it: a colour as a list, an image file's path
    resolved and confined (``path_of``), PNG or JPEG by its name (its decoder checks the
    content when it is read)."""
    if not isinstance(value, str):
        return list(value)
    if not value.lower().endswith(IMAGE_SUFFIXES):
        raise ValueError(f"{at}: a colour or a PNG or JPEG image, got {value!r}")
    return path_of(at, value)


def _check_view_data(spec: JobSpec, views: Views, path_of: Any) -> None:
    """Each view's own scene data: one pose (rigid) and one material override (or null)
    per object, lights a glshade light accepts; background images resolved into
    ``views.paths``."""
    if not isinstance(views.cameras, list):
        return
    n = 0 if spec.objects is None else len(spec.objects)
    for i, view in enumerate(views.cameras):
        at = "camera" if spec.camera is not None else f"cameras[{i}]"
        for key in ("poses", "materials"):
            given = getattr(view, key)
            if given is not None and len(given) != n:
                what = "pose" if key == "poses" else "material"
                raise ValueError(f"{at}.{key}: one {what} (or null) per object; {n} objects")
        for k, pose in enumerate(view.poses or []):
            if pose is not None:
                _checked_pose(pose, f"{at}.poses[{k}]")
        make_lights(view.lights or [], f"{at}.lights")
        if isinstance(view.background, str):
            views.paths[view.background] = _background(view.background, f"{at}.background", path_of)


def _randomize(spec: JobSpec, path_of: Any, base: Path | None) -> tuple[str, ...]:
    """The randomize block checked against the job; its background images, sorted, each
    confined (``path_of``) as a file the manifest names."""
    r = spec.randomize
    if r is None:
        return ()
    for key in ("placement", "materials"):
        if getattr(r, key) is not None and spec.objects is None:
            raise ValueError(f"randomize.{key}: needs the job's objects")
    if r.backgrounds is None:
        return ()
    folder = Path(_resolve(os.path.expanduser(r.backgrounds), base))
    if not folder.is_dir():
        raise ValueError(f"randomize.backgrounds: {r.backgrounds!r} is not a folder")
    names = sorted(p.name for p in folder.iterdir() if p.name.lower().endswith(IMAGE_SUFFIXES))
    if not names:
        raise ValueError(f"randomize.backgrounds: no PNG or JPEG image in {r.backgrounds!r}")
    return tuple(path_of("randomize.backgrounds", os.path.join(r.backgrounds, n)) for n in names)


def _job_output(spec: JobSpec, n_views: int, folder: Path | None) -> str:
    """The job's output pattern, resolved and checked against its layout and views."""
    default = {"files": DEFAULT_OUTPUT, "bop": DEFAULT_BOP_OUTPUT, "coco": DEFAULT_COCO_OUTPUT}
    output = spec.output or default[spec.layout]
    bop = spec.layout != "files"  # a dataset folder
    for ext in (".png", ".npy"):
        if output.endswith(ext) and not bop:
            output = output[: -len(ext)]
    output = _resolve(output, folder) if output else output
    try:
        output.format(id="x", view=0, shading="s", terms="t", preset="p")
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"output: bad pattern {output!r} ({exc})") from exc
    if bop and "{view" in output:
        raise ValueError(
            f"output: the {spec.layout} layout's output is the dataset folder, without {{view}}"
        )
    if not bop and n_views > 1 and "{view" not in output:
        raise ValueError("output: a camera set needs {view} in the pattern")
    return output


def _job_formats(spec: JobSpec) -> list[str]:
    """The job's output formats, each at most once (default png)."""
    if spec.formats is None:
        formats = ["png"]
    else:
        formats = (
            [spec.formats] if isinstance(spec.formats, str) else [str(f) for f in spec.formats]
        )
    if not formats:
        raise ValueError(f"formats: choose from {', '.join(FORMATS)}, got []")
    if len(set(formats)) != len(formats):
        raise ValueError(f"formats: each at most once, got {formats}")
    return formats


def _checked_pose(pose: Any, at: str) -> list[list[float]]:
    """The 4 x 4 list of a manifest's pose, checked rigid; ValueError naming ``at``."""
    try:
        matrix = pose_matrix(pose)
        _check_pose(matrix)
    except ValueError as exc:
        text = str(exc).removeprefix("pose")
        raise ValueError(f"{at}{text if text.startswith(':') else '.' + text}") from None
    return matrix


def layout_checks(spec: JobSpec, options: RenderOptions) -> BopSpec | None:
    """The job's BopSpec under the bop layout (None under "files"), its keys checked.

    Parameters
    ----------
    spec : JobSpec
    options : RenderOptions
        The job's.

    Returns
    -------
    BopSpec or None
        The job's ``bop``, default ``BopSpec()``, under the bop layout.

    Raises
    ------
    ValueError
        ``bop`` without the bop layout; under it, a format not of ``BOP_FORMATS``, or an
        orthographic or distorted camera.
    """
    if spec.layout != "bop":
        if spec.bop is not None:
            raise ValueError('bop: only with "layout": "bop"')
        for k, o in enumerate(spec.objects or []):
            if o.symmetries is not None:
                raise ValueError(f'objects[{k}].symmetries: only with "layout": "bop"')
        return None
    cameras = [spec.camera] if spec.camera is not None else spec.cameras
    for i, view in enumerate(cameras if isinstance(cameras, list) else []):
        at = "camera" if spec.camera is not None else f"cameras[{i}]"
        if view.kind == "orthographic":
            raise ValueError(f"{at}: BOP's camera is a pinhole (cam_K); this one is orthographic")
        if view.dist is not None and any(view.dist):
            raise ValueError(f"{at}.dist: BOP's camera is a pinhole without distortion (cam_K)")
    return spec.bop or BopSpec()


def _dataset_formats(spec: JobSpec) -> list[str]:
    """A dataset layout's formats: those asked for, of BOP_FORMATS (the layout writes
    its images itself)."""
    if spec.formats is None:
        return []
    extra = [f for f in _job_formats(spec) if f not in BOP_FORMATS]
    if extra:
        own = {"bop": "rgb, depth, mask and mask_visib", "coco": "images and annotations"}
        raise ValueError(
            f"formats: the {spec.layout} layout writes {own[spec.layout]} itself, and "
            f"{' and '.join(BOP_FORMATS)} on request; got {extra[0]!r}"
        )
    return _job_formats(spec)


# -- frames -----------------------------------------------------------------------------


def shard_range(jobs: list[Job], shard: tuple[int, int] = (0, 1)) -> tuple[int, int]:
    """[lo, hi) of this shard's frames in manifest order: shard i of n takes the i-th of n
    contiguous, equal slices of all frames (deterministic).

    Parameters
    ----------
    jobs : list of Job
    shard : (int, int)
        ``(i, n)``, 0 <= i < n (not checked here).

    Returns
    -------
    (int, int)
        Frame numbers over all jobs' views, in order.

    Examples
    --------
    >>> job = parse_job({"scene": "demo", "cameras": {"orbit": {"views": 10}}}, 0)
    >>> shard_range([job, job], (1, 4))
    (5, 10)
    """
    total = sum(len(job.views) for job in jobs)
    i, n = shard
    return total * i // n, total * (i + 1) // n


def iter_frames(jobs: list[Job], shard: tuple[int, int] = (0, 1)) -> Iterator[tuple[int, int]]:
    """(job index, view) of every frame in this shard, generated lazily.

    Parameters
    ----------
    jobs : list of Job
    shard : (int, int)
        ``(i, n)``: shard i of n (``shard_range``).

    Yields
    ------
    (int, int)
        The job's index in ``jobs`` and the view, in manifest order.

    Examples
    --------
    >>> job = parse_job({"scene": "demo", "cameras": {"orbit": {"views": 10}}}, 0)
    >>> list(iter_frames([job], (3, 4)))
    [(0, 7), (0, 8), (0, 9)]
    """
    lo, hi = shard_range(jobs, shard)
    offset = 0
    for j, job in enumerate(jobs):
        n = len(job.views)
        for v in range(max(lo - offset, 0), min(hi - offset, n)):
            yield j, v
        offset += n
        if offset >= hi:
            return


def expand(jobs: list[Job], shard: tuple[int, int] = (0, 1)) -> list[tuple[int, int]]:
    """iter_frames as a list.

    Parameters
    ----------
    jobs : list of Job
    shard : (int, int)
        ``(i, n)``: shard i of n.

    Returns
    -------
    list of (int, int)
        (job index, view) of every frame in the shard.
    """
    return list(iter_frames(jobs, shard))


def check_outputs(jobs: list[Job]) -> None:
    """ValueError when two frames of the manifest would write one path.

    Up to EXACT_OUTPUT_CHECK paths every path is compared with every other, in bounded
    memory: each normalised path's 64-bit hash goes into one NumPy array (8 bytes a
    path), sorted; a hash seen twice is settled by a second pass comparing those paths
    themselves, so two paths whose hashes collide are never taken for one. Past that,
    each job's pattern (with its id and options filled in, {view} left) must differ
    from every other job's, which within one job {view} already guarantees.

    Parameters
    ----------
    jobs : list of Job
        Every valid job of the manifest.

    Raises
    ------
    ValueError
        Naming the two jobs (and views) and the path.
    """
    total = sum(len(job.views) * len(job.formats) for job in jobs)
    if total <= EXACT_OUTPUT_CHECK:
        hashes = np.fromiter((hash(key) for key, _, _ in _output_keys(jobs)), np.int64, total)
        hashes.sort()
        repeated = set(hashes[1:][hashes[1:] == hashes[:-1]].tolist())
        del hashes
        if repeated:
            seen: dict[str, tuple[str, int]] = {}
            for key, job, v in _output_keys(jobs):
                if hash(key) not in repeated:
                    continue
                if key in seen:
                    other, w = seen[key]
                    raise ValueError(
                        f"output: job {other!r} view {w} and job {job.id!r} view {v} "
                        f"would both write {key}"
                    )
                seen[key] = (job.id, v)
        return
    seen = {}
    for job in jobs:
        o = job.options
        pattern = _view_literal(job.output).format(
            id=job.id, shading=o.shading, terms="+".join(sorted(o.terms)), preset=o.preset
        )
        suffixes = [FORMATS[f] for f in job.formats]
        if job.layout != "files":  # one job a dataset (a BOP scene) folder
            pattern, suffixes = job.frame_dir(0), [os.sep + "images"]
        for suffix in suffixes:
            key = os.path.normpath(pattern + suffix)
            if key in seen:
                raise ValueError(
                    f"output: jobs {seen[key][0]!r} and {job.id!r} would both write {key}"
                )
            seen[key] = (job.id, -1)


def _output_keys(jobs: list[Job]) -> Iterator[tuple[str, Job, int]]:
    """(normalised path, job, view) of every output of every frame, in order: a files
    job's paths from its pattern with the id and options filled in once (about 1 us a
    path), normalised only where normpath would change them."""
    for job in jobs:
        n = len(job.views)
        if job.layout != "files":
            for v in range(n):
                for path in job.outputs(v):
                    yield os.path.normpath(path), job, v
            continue
        o, escaped = job.options, job.id.replace("{", "{{").replace("}", "}}")
        fill = (
            _view_literal(job.output)
            .format(  # {view} left, the id's braces escaped
                id=escaped, shading=o.shading, terms="+".join(sorted(o.terms)), preset=o.preset
            )
            .format
        )
        suffixes = [FORMATS[f] for f in job.formats]
        for v in range(n):
            base = fill(view=v)
            for suffix in suffixes:
                path = base + suffix
                if "//" in path or "/." in path or path.startswith("./") or path == ".":
                    path = os.path.normpath(path)
                yield path, job, v


def confine_outputs(job: Job, roots: Sequence[Path], where: str = "the manifest's folder") -> None:
    """ValueError when a frame of the job would write outside ``roots``, its output paths
    resolved (symlinks followed) as the input files a manifest names are (``_confined``):
    an absolute ``output``, ``..`` that leaves the folder, an ``id`` such as ``../../x``.

    The outputs of one view for each count of digits in the view number are checked (a
    format spec such as ``{view:/>5}`` pads by the number of digits, so views of as many
    digits fall in the same folder); a BOP job's scene folder holds all its files.

    Parameters
    ----------
    job : Job
    roots : sequence of pathlib.Path
        Resolved folders the outputs may lie in (the manifest's, or ``--output-root``,
        then the ``--allow-path`` folders).
    where : str
        What the first root is, for the message.

    Raises
    ------
    ValueError
        Naming the job, the path its pattern gives and where it resolves.
    """
    n = len(job.views)
    if job.layout == "bop":  # the scene folder, and the dataset's camera.json and models/
        paths = [job.root, os.path.join(job.dataset, "camera.json")]
        paths.append(os.path.join(job.dataset, "models", "models_info.json"))
    elif job.layout == "coco":  # the dataset folder: its images and annotations
        paths = [job.outputs(0)[0], os.path.join(job.frame_dir(0), COCO_FILE)]
    else:
        views = {0, n - 1} | {10**d - 1 for d in range(1, len(str(n)))}
        views |= {10**d for d in range(1, len(str(n)))}
        paths = [p for v in sorted(views) if 0 <= v < n for p in job.outputs(v)]
    for path in paths:
        try:
            resolved = Path(path).resolve()
        except (RuntimeError, OSError) as exc:  # a symlink loop
            raise ValueError(f"output: {path} cannot be resolved ({exc})") from None
        if not any(resolved.is_relative_to(root) for root in roots):
            raise ValueError(
                f"output: job {job.id!r} would write {path}, which resolves to {resolved}, "
                f"outside {where} {roots[0]} (widen with --output-root DIR or --allow-path DIR)"
            )


def _view_literal(pattern: str) -> str:
    """The pattern with its {view...} fields escaped, so format() leaves them as text."""
    out, k = [], 0
    while True:
        at = pattern.find("{view", k)
        if at < 0:
            out.append(pattern[k:])
            return "".join(out)
        end = pattern.index("}", at)
        out.append(pattern[k:at] + "{" + pattern[at : end + 1] + "}")
        k = end + 1
