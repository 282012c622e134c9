"""Manifests: reading, the job schema, frames and their output paths.

A manifest is JSON Lines (one job an object a line) or TOML (``[[job]]`` tables). Every
key of a job, nested ones included, is declared once in the dataclasses below
(``JobSpec`` and what it holds); ``schema.read`` checks a raw job against them. Views are
never listed up front: ``Views`` computes view k on demand, so a job of 1e9 orbit views
costs what one costs until its frames are rendered.
"""

from __future__ import annotations

import json
import os
import tomllib
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

from ..scene import RenderOptions
from . import schema

FORMATS = {  # name -> suffix added to the output pattern
    "png": ".png",
    "png16": ".16.png",
    "npy": ".npy",
    "depth": ".depth.npy",
    "mask": ".mask.png",
}
Format = Literal["png", "png16", "npy", "depth", "mask"]
PNG_LEVEL = 1  # zlib level of the batch's PNGs: fast, and little larger than at 6
DEFAULT_OUTPUT = "out/batch/{id}/{view:05d}"
EXACT_OUTPUT_CHECK = 200_000  # up to this many output paths are compared one by one
Vec3 = tuple[float, float, float]


# -- the schema: one dataclass a nesting level -------------------------------------------


@dataclass(frozen=True)
class MaterialSpec:
    ka: Vec3 | None = None
    kd: Vec3 | None = None
    ks: Vec3 | None = None
    ncoeff: float | None = None


@dataclass(frozen=True)
class LightSpec:
    position: Vec3
    intensity: Vec3 = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Intrinsics:
    fx: float
    fy: float
    cx: float
    cy: float


@dataclass(frozen=True)
class ViewSpec:
    """One look-at camera: centre C, target K, up u, focal length f in pixels of an H x W
    image plane (default: the base camera's); or C, K, u and pixel intrinsics."""

    C: Vec3
    K: Vec3
    u: Vec3 = (0.0, 0.0, 1.0)
    f: float | None = None
    H: int | None = None
    W: int | None = None
    intrinsics: Intrinsics | None = None


@dataclass(frozen=True)
class Orbit:
    views: int
    elevation: float = 20.0
    radius: float | None = None
    fov: float = 40.0

    def __post_init__(self) -> None:
        if self.views < 1:
            raise ValueError(f"views: a positive integer, got {self.views}")


@dataclass(frozen=True)
class OrbitSet:
    orbit: Orbit


@dataclass(frozen=True)
class JobSpec:
    """Every key a job may hold (render options as RenderOptions names them)."""

    id: str | int | None = None
    mesh: str | None = None
    mat: str | None = None
    scene: Literal["demo"] | None = None
    material: MaterialSpec | None = None
    lights: list[LightSpec] | None = None
    ambient: Vec3 | None = None
    background: Vec3 | None = None
    camera: ViewSpec | None = None
    cameras: list[ViewSpec] | OrbitSet | None = None
    size: tuple[int, int] | None = None
    output: str = DEFAULT_OUTPUT
    formats: list[Format] | Format = field(default_factory=lambda: ["png"])
    png_level: int = PNG_LEVEL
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


NOT_OPTIONS = ("outputs",)  # extra per-pixel results: no batch format writes them yet
OPTION_KEYS = tuple(k for k in RenderOptions.__dataclass_fields__ if k not in NOT_OPTIONS)


# -- reading ----------------------------------------------------------------------------


def read_manifest(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Jobs of a .jsonl (one JSON object a line) or .toml ([[job]] tables) manifest.

    A line that is not valid JSON becomes a job holding only its parse error, so it is
    recorded as failed without stopping the batch. A missing file raises
    FileNotFoundError, a file that is not TOML ValueError.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"JOBS: no such manifest: {path}")
    text = path.read_text()
    if path.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"JOBS: {path.name} is not valid TOML ({exc})") from exc
        unknown = set(data) - {"job"}
        if unknown:
            raise schema.unknown_key("", sorted(unknown)[0], ["job"])
        jobs = data.get("job", [])
        if not isinstance(jobs, list):
            raise ValueError("JOBS: a TOML manifest holds [[job]] tables")
        return [dict(j, _line=i + 1) for i, j in enumerate(jobs)]
    out = []
    for i, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            job = json.loads(line)
            if not isinstance(job, dict):
                raise ValueError("a job is a JSON object")
            out.append(dict(job, _line=i))
        except ValueError as exc:
            out.append({"id": f"line{i}", "_line": i, "_error": f"line {i}: {exc}"})
    return out


class Views:
    """A job's camera set, view k computed on demand (a dict the worker resolves)."""

    def __init__(self, cameras: list[ViewSpec] | OrbitSet | None) -> None:
        self.cameras = cameras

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
                "orbit": (k, o.views),
                "elevation": o.elevation,
                "radius": o.radius,
                "fov": o.fov,
            }
        return _drop_none(asdict(self.cameras[k]))

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return (self[k] for k in range(len(self)))


def _drop_none(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if v is not None}


@dataclass
class Job:
    """One validated job: everything but the (worker-side) loading of its scene."""

    id: str
    source: dict[str, Any]
    views: Views
    options: RenderOptions
    output: str
    formats: list[str]
    png_level: int = PNG_LEVEL

    @property
    def colour_only(self) -> bool:
        """Only 8-bit PNG asked for: render to an 8-bit target (Renderer.render_uint8)."""
        return self.formats == ["png"]

    def base(self, view: int) -> str:
        o = self.options
        return self.output.format(
            id=self.id,
            view=view,
            shading=o.shading,
            terms="+".join(sorted(o.terms)),
            preset=o.preset,
        )

    def outputs(self, view: int) -> list[str]:
        base = self.base(view)
        return [base + FORMATS[f] for f in self.formats]


def _resolve(path: str, base: Path | None) -> str:
    p = Path(path).expanduser()
    return str(p if p.is_absolute() or base is None else base / p)


def parse_job(raw: dict[str, Any], index: int, base: str | os.PathLike[str] | None = None) -> Job:
    """Validate one manifest entry; ValueError naming the field's path otherwise.

    Relative mesh, mat and output paths resolve against ``base`` (the manifest's folder).
    """
    if "_error" in raw:
        raise ValueError(raw["_error"])
    raw = {k: v for k, v in raw.items() if k != "_line"}
    spec: JobSpec = schema.read(JobSpec, raw, "")
    folder = None if base is None else Path(base)
    job_id = str(spec.id if spec.id is not None else f"job{index}")
    given = [k for k in ("mesh", "mat", "scene") if getattr(spec, k) is not None]
    if len(given) != 1:
        raise ValueError("mesh, mat, scene: give exactly one of them")
    if spec.camera is not None and spec.cameras is not None:
        raise ValueError("camera, cameras: give one of them")
    if spec.size is not None and min(spec.size) < 1:
        raise ValueError(f"size: expected [rows, cols] of positive integers, got {list(spec.size)}")
    if isinstance(spec.cameras, list) and not spec.cameras:
        raise ValueError("cameras: an empty list")
    if not 0 <= spec.png_level <= 9:
        raise ValueError(f"png_level: an integer 0-9, got {spec.png_level}")
    source: dict[str, Any] = {}
    if spec.mesh is not None:
        source["mesh"] = _resolve(spec.mesh, folder)
    if spec.mat is not None:
        source["mat"] = _resolve(spec.mat, folder)
    if spec.scene is not None:
        source["scene"] = spec.scene
    if spec.material is not None:
        source["material"] = _drop_none(asdict(spec.material))
    if spec.lights is not None:
        source["lights"] = [asdict(light) for light in spec.lights]
    for key in ("ambient", "background"):
        if getattr(spec, key) is not None:
            source[key] = list(getattr(spec, key))
    if spec.size is not None:
        source["size"] = list(spec.size)
    opts = {k: getattr(spec, k) for k in OPTION_KEYS if getattr(spec, k) is not None}
    options = RenderOptions(**opts)
    views = Views([spec.camera] if spec.camera is not None else spec.cameras)
    output = spec.output
    for ext in (".png", ".npy"):
        if output.endswith(ext):
            output = output[: -len(ext)]
    output = _resolve(output, folder) if output else output
    try:
        output.format(id="x", view=0, shading="s", terms="t", preset="p")
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"output: bad pattern {output!r} ({exc})") from exc
    if len(views) > 1 and "{view" not in output:
        raise ValueError("output: a camera set needs {view} in the pattern")
    formats: list[str] = (
        [spec.formats] if isinstance(spec.formats, str) else [str(f) for f in spec.formats]
    )
    if not formats:
        raise ValueError(f"formats: choose from {', '.join(FORMATS)}, got []")
    if len(set(formats)) != len(formats):
        raise ValueError(f"formats: each at most once, got {formats}")
    return Job(job_id, source, views, options, output, formats, spec.png_level)


# -- frames -----------------------------------------------------------------------------


def shard_range(jobs: list[Job], shard: tuple[int, int] = (0, 1)) -> tuple[int, int]:
    """[lo, hi) of this shard's frames in manifest order: shard i of n takes the i-th of n
    contiguous, equal slices of all frames (deterministic)."""
    total = sum(len(job.views) for job in jobs)
    i, n = shard
    return total * i // n, total * (i + 1) // n


def iter_frames(jobs: list[Job], shard: tuple[int, int] = (0, 1)) -> Iterator[tuple[int, int]]:
    """(job index, view) of every frame in this shard, generated lazily."""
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
    """iter_frames as a list."""
    return list(iter_frames(jobs, shard))


def check_outputs(jobs: list[Job]) -> None:
    """ValueError when two frames of the manifest would write one path.

    Up to EXACT_OUTPUT_CHECK paths are compared one by one; past that, each job's
    pattern (with its id and options filled in, {view} left) must differ from every
    other job's, which within one job {view} already guarantees.
    """
    total = sum(len(job.views) * len(job.formats) for job in jobs)
    seen: dict[str, tuple[str, int]] = {}
    if total <= EXACT_OUTPUT_CHECK:
        for job in jobs:
            for v in range(len(job.views)):
                for path in job.outputs(v):
                    key = os.path.normpath(path)
                    if key in seen:
                        other, w = seen[key]
                        raise ValueError(
                            f"output: job {other!r} view {w} and job {job.id!r} view {v} "
                            f"would both write {path}"
                        )
                    seen[key] = (job.id, v)
        return
    for job in jobs:
        o = job.options
        pattern = _view_literal(job.output).format(
            id=job.id, shading=o.shading, terms="+".join(sorted(o.terms)), preset=o.preset
        )
        for suffix in (FORMATS[f] for f in job.formats):
            key = os.path.normpath(pattern + suffix)
            if key in seen:
                raise ValueError(
                    f"output: jobs {seen[key][0]!r} and {job.id!r} would both write {key}"
                )
            seen[key] = (job.id, -1)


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
