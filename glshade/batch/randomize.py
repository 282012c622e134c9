"""Domain randomisation as data: each view's draw is the view's own keys.

``draw`` turns a job's ``randomize`` block and a view's number into what a view of a
manifest may give itself: ``poses`` (one per entry of ``objects``), ``lights``,
``materials`` (one override per entry) and ``background`` (an image file). The worker
renders the view with them as with keys written by hand, and records them in
``cameras.jsonl`` (``"draw"``), so a frame renders again from its record alone.

Every part draws from its own generator, ``numpy.random.default_rng([seed, view,
part])``: the same seed gives the same view on any worker, engine, shard or resume, and
adding one part (lights, say) leaves the others' draws as they were.

Placement rests each object on the support plane and keeps the bounding spheres of any
two apart. On a plane, two objects whose bounding spheres do not overlap cannot
interpenetrate (each object lies within its sphere); the test refuses some placements
that a mesh-to-mesh test would allow (two long objects side by side), which costs
density, never correctness, and it costs a few microseconds an object, where a mesh
collision test would cost more than the frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from .manifest import LightDraw, MaterialJitter, PlacementSpec, RandomizeSpec

PARTS = ("placement", "lights", "materials", "background")  # each its own generator


class Shape(NamedTuple):
    """An entry of ``objects`` as placement sees it, under its job's rotation.

    Attributes
    ----------
    rotation : (3, 3) float
        The entry's pose's rotation (world_from_file), kept under the drawn turn.
    centre : (3,) float
        Its bounding sphere's centre, in the file's frame turned by ``rotation``.
    radius : float
        Its bounding sphere's radius.
    low : float
        Its lowest point along the plane's normal, turned by ``rotation``.
    """

    rotation: np.ndarray
    centre: np.ndarray
    radius: float
    low: float


def shapes(
    vertices: Sequence[np.ndarray], rotations: Sequence[np.ndarray], normal: np.ndarray
) -> list[Shape]:
    """Each entry's Shape (computed once a job: a turn about the normal leaves the
    lowest point's height and the sphere's radius as they are, and moves its centre
    rigidly).

    Parameters
    ----------
    vertices : sequence of (V, 3) float
        Per entry: all its objects' vertices in the file's frame.
    rotations : sequence of (3, 3) float
        Per entry: its job pose's rotation.
    normal : (3,) float
        The plane's unit normal.

    Returns
    -------
    list of Shape
    """
    out = []
    for v, rotation in zip(vertices, rotations, strict=True):
        turned = np.asarray(v, float) @ np.asarray(rotation, float).T
        centre = (turned.min(axis=0) + turned.max(axis=0)) / 2
        radius = float(np.sqrt(((turned - centre) ** 2).sum(axis=1)).max())
        out.append(
            Shape(np.asarray(rotation, float), centre, radius, float((turned @ normal).min()))
        )
    return out


def _frame(normal: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit normal and two unit axes of the plane normal to it (right-handed)."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    e1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.array([0.0, 1.0, 0.0]) - n[1] * n
    e1 /= np.linalg.norm(e1)
    return n, e1, np.cross(n, e1)


def _turn(n: np.ndarray, angle: float) -> np.ndarray:
    """The rotation by ``angle`` radians about the unit axis ``n`` (Rodrigues)."""
    k = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def place(
    spec: PlacementSpec, entries: Sequence[Shape], rng: np.random.Generator
) -> list[list[list[float]]]:
    """Each entry's world_from_file pose, resting on the plane, spheres apart.

    Parameters
    ----------
    spec : PlacementSpec
    entries : sequence of Shape
        ``shapes`` of the job's entries, for ``spec.normal``.
    rng : numpy.random.Generator

    Returns
    -------
    list of 4 x 4 lists
        One per entry, in order.

    Raises
    ------
    ValueError
        An entry found no free place in ``spec.tries`` draws.
    """
    n, e1, e2 = _frame(spec.normal)
    origin = np.asarray(spec.centre, float)
    placed: list[tuple[np.ndarray, float]] = []
    poses = []
    for k, shape in enumerate(entries):
        for _ in range(spec.tries):
            a, b = rng.uniform(-1.0, 1.0, 2) * np.asarray(spec.extent)
            angle = rng.uniform(0.0, 2 * np.pi) if spec.rotate else 0.0
            turn = _turn(n, angle)
            c = turn @ shape.centre
            point = origin + a * e1 + b * e2
            t = point - (c - (c @ n) * n) - shape.low * n  # its centre above point, resting
            sphere = c + t
            if all(
                np.linalg.norm(sphere - other) >= shape.radius + r + spec.gap for other, r in placed
            ):
                break
        else:
            raise ValueError(
                f"randomize.placement: objects[{k}] found no free place in {spec.tries} "
                "draws; widen extent or place fewer objects"
            )
        placed.append((sphere, shape.radius))
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = turn @ shape.rotation, t
        poses.append(pose.tolist())
    return poses


def lights(spec: LightDraw, rng: np.random.Generator) -> list[dict[str, Any]]:
    """Lights as a manifest gives them (LightSpec's keys), drawn by ``spec``.

    Parameters
    ----------
    spec : LightDraw
    rng : numpy.random.Generator

    Returns
    -------
    list of dict
        ``type``, ``intensity`` and the type's keys, as lists of floats.
    """
    n, e1, e2 = _frame(spec.up)
    target = np.asarray(spec.target, float)
    out = []
    for _ in range(int(rng.integers(spec.count[0], spec.count[1] + 1))):
        kind = spec.types[int(rng.integers(len(spec.types)))]
        azimuth = rng.uniform(0.0, 2 * np.pi)
        elevation = np.radians(rng.uniform(*spec.elevation))
        d = np.cos(elevation) * (np.cos(azimuth) * e1 + np.sin(azimuth) * e2)
        d = d + np.sin(elevation) * n
        distance = rng.uniform(*spec.distance)
        colour = rng.uniform(spec.colour[0], spec.colour[1])
        intensity = (colour * rng.uniform(*spec.intensity)).tolist()
        light: dict[str, Any] = {"type": kind}
        if kind == "directional":
            light["direction"] = (-d).tolist()
        else:
            light["position"] = (target + distance * d).tolist()
        if kind == "spot":
            light.update(direction=(-d).tolist(), inner=spec.cone[0], outer=spec.cone[1])
        light["intensity"] = intensity
        out.append(light)
    return out


def materials(
    spec: MaterialJitter, bases: Sequence[Any], rng: np.random.Generator
) -> list[dict[str, Any]]:
    """Each entry's material override, drawn about its own material.

    Parameters
    ----------
    spec : MaterialJitter
    bases : sequence of Material
        Per entry: the material of its first object (the job's overrides applied).
    rng : numpy.random.Generator

    Returns
    -------
    list of dict
        Per entry: ``ka``, ``kd``, ``ks`` (3 floats, those without a texture map) and
        ``ncoeff``, as a manifest's material gives them.
    """
    out = []
    for base in bases:
        m: dict[str, Any] = {}
        for key in ("ka", "kd", "ks"):
            factor = rng.uniform(1.0 - getattr(spec, key), 1.0 + getattr(spec, key), 3)
            if getattr(base, f"{key}_map") is None:
                value = np.broadcast_to(np.asarray(getattr(base, key), float), (3,))
                m[key] = np.clip(value * factor, 0.0, 1.0).tolist()
        m["ncoeff"] = float(base.ncoeff * rng.uniform(1.0 - spec.ncoeff, 1.0 + spec.ncoeff))
        out.append(m)
    return out


def draw(
    spec: RandomizeSpec,
    view: int,
    entries: Sequence[Shape] | None = None,
    bases: Sequence[Any] = (),
    backgrounds: Sequence[str] = (),
) -> dict[str, Any]:
    """View ``view``'s draw: the view keys the job's ``randomize`` block makes.

    Parameters
    ----------
    spec : RandomizeSpec
    view : int
    entries : sequence of Shape, optional
        The entries' shapes (``shapes``), for the placement.
    bases : sequence of Material
        Per entry, for the material jitter.
    backgrounds : sequence of str
        The job's background images (``Job.backgrounds``).

    Returns
    -------
    dict
        Some of ``poses``, ``lights``, ``materials``, ``background``: the parts the
        block has.

    Raises
    ------
    ValueError
        Placement found no free place.

    Examples
    --------
    >>> spec = RandomizeSpec(seed=3, lights=LightDraw(count=(2, 2)))
    >>> a, b = draw(spec, 5), draw(spec, 5)
    >>> a == b and len(a["lights"]) == 2 and a != draw(spec, 6)
    True
    """

    def rng(part: str) -> np.random.Generator:
        return np.random.default_rng([spec.seed, view, PARTS.index(part)])

    out: dict[str, Any] = {}
    if spec.placement is not None and entries is not None:
        out["poses"] = place(spec.placement, entries, rng("placement"))
    if spec.lights is not None:
        out["lights"] = lights(spec.lights, rng("lights"))
    if spec.materials is not None:
        out["materials"] = materials(spec.materials, bases, rng("materials"))
    if backgrounds:
        out["background"] = backgrounds[int(rng("background").integers(len(backgrounds)))]
    return out
