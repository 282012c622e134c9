"""Headless batch rendering: `glshade batch JOBS`.

A manifest (JSON Lines, one job an object a line; or TOML with [[job]] tables) lists jobs;
each names a scene (mesh file, seed .mat, or "demo"), overrides, lights, a camera or a
camera set, render options, an output pattern and formats. Jobs expand to frames (one
per view); frames go, in chunks of one job's consecutive views, to worker processes that
each hold one GL context and keep meshes uploaded across views and jobs. Encoding and
writing run on a thread beside rendering. Every output is written atomically; a bad job
is recorded in the results file with its reason and the batch goes on.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import queue
import signal
import sys
import threading
import time
import tomllib
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .image import Image, atomic_write, write_png
from .scene import Camera, Material, Mesh, PointLight, RenderOptions, Scene

FORMATS = {  # name -> suffix added to the output pattern
    "png": ".png",
    "png16": ".16.png",
    "npy": ".npy",
    "depth": ".depth.npy",
    "mask": ".mask.png",
}
CHUNK = 32  # consecutive views of one job handed to a worker at a time
OPTION_KEYS = tuple(RenderOptions.__dataclass_fields__)  # shading, terms, preset, ...
JOB_KEYS = {
    "id",
    "mesh",
    "mat",
    "scene",
    "material",
    "lights",
    "ambient",
    "background",
    "camera",
    "cameras",
    "size",
    "output",
    "formats",
    "png_level",
    *OPTION_KEYS,
}
PNG_LEVEL = 1  # zlib level of the batch's PNGs: fast, and little larger than at 6


# -- manifest -------------------------------------------------------------------------


def read_manifest(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Jobs of a .jsonl (one JSON object a line) or .toml ([[job]] tables) manifest.

    A line that is not valid JSON becomes a job holding only its parse error, so it is
    recorded as failed without stopping the batch.
    """
    path = Path(path)
    text = path.read_text()
    if path.suffix.lower() == ".toml":
        try:
            jobs = tomllib.loads(text).get("job", [])
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"JOBS: {path.name} is not valid TOML ({exc})") from exc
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


@dataclass
class Job:
    """One validated job: everything but the (worker-side) loading of its scene."""

    id: str
    source: dict[str, Any]
    views: list[dict[str, Any]]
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


def _vec(value: Any, name: str, n: int = 3) -> list[float]:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected {n} finite numbers, got {value!r}")
    return a.tolist()


def parse_job(raw: dict[str, Any], index: int) -> Job:
    """Validate one manifest entry; ValueError naming the field otherwise."""
    if "_error" in raw:
        raise ValueError(raw["_error"])
    unknown = set(raw) - JOB_KEYS - {"_line"}
    if unknown:
        raise ValueError(f"unknown field(s): {', '.join(sorted(unknown))}")
    job_id = str(raw.get("id", f"job{index}"))
    sources = [k for k in ("mesh", "mat", "scene") if k in raw]
    if len(sources) != 1:
        raise ValueError("give exactly one of mesh, mat, scene")
    source: dict[str, Any] = {
        k: raw[k]
        for k in ("mesh", "mat", "scene", "material", "ambient", "background", "lights", "size")
        if k in raw
    }
    if "scene" in raw and raw["scene"] != "demo":
        raise ValueError(f"scene: only 'demo' is built in, got {raw['scene']!r}")
    if "lights" in raw:
        if not isinstance(raw["lights"], list):
            raise ValueError("lights: a list of {position, intensity}")
        for i, light in enumerate(raw["lights"]):
            if not isinstance(light, dict) or "position" not in light:
                raise ValueError(f"lights[{i}]: needs a position")
            _vec(light["position"], f"lights[{i}].position")
            _vec(light.get("intensity", [1, 1, 1]), f"lights[{i}].intensity")
    if "size" in raw:
        size = raw["size"]
        if (
            not isinstance(size, list)
            or len(size) != 2
            or not all(isinstance(s, int) and s > 0 for s in size)
        ):
            raise ValueError(f"size: expected [rows, cols] of positive integers, got {size!r}")
    options = RenderOptions(**{k: raw[k] for k in OPTION_KEYS if k in raw})
    views = _views(raw)
    output = str(raw.get("output", "out/batch/{id}/{view:05d}"))
    for ext in (".png", ".npy"):
        if output.endswith(ext):
            output = output[: -len(ext)]
    try:
        output.format(id="x", view=0, shading="s", terms="t", preset="p")
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"output: bad pattern {output!r} ({exc})") from exc
    if len(views) > 1 and "{view" not in output:
        raise ValueError("output: a camera set needs {view} in the pattern")
    formats = raw.get("formats", ["png"])
    if isinstance(formats, str):
        formats = [formats]
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ValueError(f"formats: choose from {', '.join(FORMATS)}, got {formats!r}")
    level = raw.get("png_level", PNG_LEVEL)
    if not isinstance(level, int) or not 0 <= level <= 9:
        raise ValueError(f"png_level: an integer 0-9, got {level!r}")
    return Job(job_id, source, views, options, output, list(formats), level)


def _views(raw: dict[str, Any]) -> list[dict[str, Any]]:
    """The job's camera set as a list of view specs (resolved in the worker)."""
    if "camera" in raw and "cameras" in raw:
        raise ValueError("camera, cameras: give one of them")
    spec = raw.get("cameras", raw.get("camera"))
    if spec is None:
        return [{"default": True}]
    if isinstance(spec, list):
        if not spec:
            raise ValueError("cameras: an empty list")
        return [_one_view(v, f"cameras[{i}]") for i, v in enumerate(spec)]
    if isinstance(spec, dict) and "orbit" in spec:
        orbit = spec["orbit"]
        n = orbit.get("views")
        if not isinstance(n, int) or n < 1:
            raise ValueError(f"cameras.orbit.views: a positive integer, got {n!r}")
        elevation = float(orbit.get("elevation", 20.0))
        radius = orbit.get("radius")
        fov = float(orbit.get("fov", 40.0))
        return [
            {"orbit": (k, n), "elevation": elevation, "radius": radius, "fov": fov}
            for k in range(n)
        ]
    if isinstance(spec, dict):
        return [_one_view(spec, "camera")]
    raise ValueError("camera: expected an object, a list, or {orbit: {...}}")


def _one_view(v: Any, name: str) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise ValueError(f"{name}: expected an object")
    if "intrinsics" in v:
        intr = v["intrinsics"]
        for k in ("fx", "fy", "cx", "cy"):
            if k not in intr:
                raise ValueError(f"{name}.intrinsics.{k}: missing")
    for k in ("C", "K"):
        if k not in v:
            raise ValueError(f"{name}.{k}: missing")
        _vec(v[k], f"{name}.{k}")
    return v


def expand(jobs: list[Job], shard: tuple[int, int] = (0, 1)) -> list[tuple[int, int]]:
    """(job index, view) of every frame in this shard: shard i of n takes the i-th of n
    contiguous, equal slices of all frames in manifest order (deterministic)."""
    frames = [(j, v) for j, job in enumerate(jobs) for v in range(len(job.views))]
    i, n = shard
    lo, hi = len(frames) * i // n, len(frames) * (i + 1) // n
    return frames[lo:hi]


# -- worker ---------------------------------------------------------------------------


def load_scene(source: dict[str, Any], cache: dict[str, Any]) -> Scene:
    """The job's base scene (camera and lights may be replaced per view)."""
    from .demo import demo_scene
    from .io import load_mat, load_mesh

    size = source.get("size")
    key = json.dumps(
        {k: source.get(k) for k in ("mesh", "mat", "scene", "material")}, sort_keys=True
    )
    if key not in cache:  # one Mesh object per source: its GPU buffers are reused
        if "mat" in source:
            scene = load_mat(source["mat"])
        elif "mesh" in source:
            mesh = load_mesh(source["mesh"])
            from .demo import framing_camera

            camera = framing_camera(mesh, *(size or (512, 512)))
            scene = Scene(mesh=mesh, camera=camera, Ia=(0.3, 0.3, 0.3), bC=(1.0, 1.0, 1.0))
        else:
            scene = demo_scene()
        m = source.get("material")
        if m:
            base = scene.mesh.material
            mat = Material(
                ka=m.get("ka", base.ka),
                kd=m.get("kd", base.kd),
                ks=m.get("ks", base.ks),
                ncoeff=m.get("ncoeff", base.ncoeff),
            )
            scene = scene.replace(mesh=Mesh(scene.mesh.vertices, scene.mesh.faces, mat))
        if len(cache) > 16:
            cache.pop(next(iter(cache)))
        cache[key] = scene
    scene = cache[key]
    changes: dict[str, Any] = {}
    if size and (scene.camera.rows, scene.camera.cols) != tuple(size):
        changes["camera"] = scene.camera.with_resolution(*size)
    if "lights" in source:
        changes["lights"] = [
            PointLight(li["position"], li.get("intensity", (1, 1, 1))) for li in source["lights"]
        ]
    if "ambient" in source:
        changes["Ia"] = source["ambient"]
    if "background" in source:
        changes["bC"] = source["background"]
    return scene.replace(**changes) if changes else scene


def view_camera(base: Scene, view: dict[str, Any]) -> Camera:
    """The Camera of one view spec, at the base scene's resolution."""
    camera = base.camera
    rows, cols = camera.rows, camera.cols
    if view.get("default"):
        return camera
    lo, hi = base.mesh.bounds
    centre = (lo + hi) / 2
    if "orbit" in view:
        k, n = view["orbit"]
        from .demo import framing_camera

        az = 2 * np.pi * k / n
        el = np.radians(view["elevation"])
        d = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
        c = framing_camera(base.mesh, rows, cols, direction=d, fov_deg=view["fov"])
        if view.get("radius"):
            c = Camera.look_at(
                centre + float(view["radius"]) * d, centre, [0, 0, 1], c.fx, rows, cols, rows, cols
            )
        return c
    up = view.get("u", [0, 0, 1])
    if "intrinsics" in view:
        i = view["intrinsics"]
        return Camera.from_intrinsics(
            i["fx"], i["fy"], i["cx"], i["cy"], rows, cols, C=view["C"], K=view["K"], u=up
        )
    f = view.get("f", camera.fx)  # default: the base camera's focal length in pixels
    return Camera.look_at(
        view["C"], view["K"], up, f, view.get("H", rows), view.get("W", cols), rows, cols
    )


def write_outputs(job: Job, view: int, image: Image | np.ndarray) -> list[str]:
    """Write every format of one frame, each atomically (an array: 8-bit colour only)."""
    if isinstance(image, np.ndarray):
        (path,) = job.outputs(view)
        write_png(path, image, job.png_level)
        return [path]
    paths = []
    for fmt, path in zip(job.formats, job.outputs(view), strict=True):
        if fmt == "png":
            write_png(path, image.to_uint8(), job.png_level)
        elif fmt == "png16":
            write_png16(path, image.color, job.png_level)
        elif fmt == "npy":
            atomic_write(
                path, lambda tmp: np.save(tmp, np.ascontiguousarray(image.color)), suffix=".npy"
            )
        elif fmt == "depth":
            atomic_write(
                path, lambda tmp: np.save(tmp, np.ascontiguousarray(image.depth)), suffix=".npy"
            )
        elif fmt == "mask":
            write_png(path, image.mask.astype(np.uint8) * 255)
        paths.append(path)
    return paths


def write_png16(path: str | os.PathLike[str], color: np.ndarray, level: int = PNG_LEVEL) -> Path:
    """16-bit RGB PNG of round(clamp(c, 0, 1) * 65535), atomically."""
    return write_png(path, np.rint(np.clip(color, 0.0, 1.0) * 65535.0).astype(np.uint16), level)


def resident_mb() -> float:
    """This process's resident memory in MiB (Linux; NaN elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return float("nan")


def render_chunk(
    renderer: Any, cache: dict[str, Any], job: Job, views: list[int], stop: Any = None
) -> Any:
    """Render some views of one job; yields ("done", view, image, seconds) or
    ("failed", views, reason): a bad scene fails the chunk, a bad view that view."""
    try:
        base = load_scene(job.source, cache)
    except Exception as exc:
        yield ("failed", views, f"{type(exc).__name__}: {exc}")
        return
    render = renderer.render_uint8 if job.colour_only else renderer.render
    for v in views:
        if stop is not None and stop.is_set():
            return
        try:
            scene = base.replace(camera=view_camera(base, job.views[v]))
            t0 = time.perf_counter()
            image = render(scene, job.options)
            seconds = time.perf_counter() - t0
        except Exception as exc:
            yield ("failed", [v], f"{type(exc).__name__}: {exc}")
            continue
        yield ("done", v, image, seconds)


def worker_main(
    jobs: list[Job], tasks: Any, results: Any, stop: Any, write: bool, backend: str | None
) -> None:
    """A worker process: one Renderer; chunks of (job, views) in, records out."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    from .gl import Renderer

    try:
        renderer = Renderer(backend=backend)
    except Exception as exc:
        results.put(("fatal", f"{type(exc).__name__}: {exc}"))
        return
    cache: dict[str, Any] = {}
    pending: list[tuple[Future[list[str]], int, int, float]] = []
    writer = ThreadPoolExecutor(max_workers=1)
    rss_first = None

    def drain(limit: int) -> None:
        while len(pending) > limit:
            fut, j, v, seconds = pending.pop(0)
            try:
                results.put(("done", j, v, fut.result(), seconds))
            except Exception as exc:
                results.put(("failed", j, [v], f"write: {type(exc).__name__}: {exc}"))

    while not stop.is_set():
        try:
            task = tasks.get(timeout=0.2)
        except queue.Empty:
            continue
        if task is None:
            break
        j, views = task
        for item in render_chunk(renderer, cache, jobs[j], views, stop):
            if item[0] == "failed":
                results.put(("failed", j, item[1], item[2]))
            elif write:
                _, v, image, seconds = item
                pending.append((writer.submit(write_outputs, jobs[j], v, image), j, v, seconds))
                drain(2)  # encode and write beside rendering, at most 2 frames behind
            else:
                results.put(("done", j, item[1], [], item[3]))
        if rss_first is None:
            rss_first = resident_mb()
    drain(0)
    writer.shutdown(wait=True)
    rss_last = resident_mb()
    results.put(("exit", os.getpid(), rss_last if rss_first is None else rss_first, rss_last))
    renderer.release()


# -- parent ---------------------------------------------------------------------------


@dataclass
class Summary:
    frames: int = 0
    done: int = 0
    skipped: int = 0
    failed_frames: int = 0
    failed_jobs: set[str] = field(default_factory=set)
    seconds: float = 0.0
    render_seconds: float = 0.0
    interrupted: bool = False
    workers: list[tuple[int, float, float]] = field(default_factory=list)
    first_done: float | None = None  # perf_counter of the first and last finished frame
    last_done: float | None = None

    @property
    def steady_fps(self) -> float:
        """Frames per second between the first and the last finished frame (the workers'
        start-up left out)."""
        if self.first_done is None or self.last_done is None or self.done < 2:
            return float("nan")
        return (self.done - 1) / max(self.last_done - self.first_done, 1e-9)


class _Progress:
    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self.t0 = time.perf_counter()
        self.last = 0.0

    def update(self, s: Summary, force: bool = False) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.5):
            return
        self.last = now
        n = s.done + s.failed_frames
        fps = s.done / max(now - self.t0, 1e-9)
        eta = (self.total - n) / fps if fps > 0 else float("inf")
        width = 30
        filled = int(width * n / max(self.total, 1))
        bar = "#" * filled + "-" * (width - filled)
        sys.stderr.write(
            f"\r[{bar}] {n}/{self.total} {fps:6.1f} frames/s ETA {eta:5.0f} s"
            f" failed {s.failed_frames}"
        )
        sys.stderr.flush()


def run_batch(
    manifest: str | os.PathLike[str],
    workers: int | None = None,
    shard: tuple[int, int] = (0, 1),
    resume: bool = False,
    write: bool = True,
    results_path: str | os.PathLike[str] | None = None,
    progress: bool | None = None,
    backend: str | None = None,
    engine: str = "processes",
) -> Summary:
    """Render every frame of a manifest (this shard of it); returns the Summary.

    Results (one JSON object a line: done frames, failed jobs and frames with reasons)
    go to ``results_path``, default ``<manifest>.results.jsonl`` (shard: ``.i-of-n``).
    engine: "processes" (worker processes of this machine) or "ray" (Ray actors).
    """
    if engine not in ("processes", "ray"):
        raise ValueError(f"engine: expected processes or ray, got {engine!r}")
    i, n = shard
    if not (0 <= i < n):
        raise ValueError(f"shard: expected i/n with 0 <= i < n, got {i}/{n}")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers: must be >= 1, got {workers}")
    manifest = Path(manifest)
    suffix = f".{i}-of-{n}" if n > 1 else ""
    results_path = Path(
        results_path or manifest.with_name(manifest.name + suffix + ".results.jsonl")
    )
    results_path.parent.mkdir(parents=True, exist_ok=True)
    summary = Summary()
    t_start = time.perf_counter()
    with open(results_path, "w") as log:

        def record(obj: dict[str, Any]) -> None:
            log.write(json.dumps(obj) + "\n")
            log.flush()

        jobs: list[Job] = []
        slots: list[int] = []  # index into jobs, or -1 for a job that failed validation
        for k, raw in enumerate(read_manifest(manifest)):
            try:
                jobs.append(parse_job(raw, k))
                slots.append(len(jobs) - 1)
            except (ValueError, TypeError) as exc:
                job_id = str(raw.get("id", f"job{k}"))
                summary.failed_jobs.add(job_id)
                record(
                    {"id": job_id, "status": "failed", "line": raw.get("_line"), "error": str(exc)}
                )
        frames = expand(jobs, shard)
        summary.frames = len(frames)
        todo: dict[int, list[int]] = {}
        for j, v in frames:
            if resume and all(os.path.exists(p) for p in jobs[j].outputs(v)):
                summary.skipped += 1
                continue
            todo.setdefault(j, []).append(v)
        chunks = [
            (j, views[s : s + CHUNK])
            for j, views in todo.items()
            for s in range(0, len(views), CHUNK)
        ]
        total = sum(len(c[1]) for c in chunks)
        bar = _Progress(total, sys.stderr.isatty() if progress is None else progress)
        if chunks:
            dispatch = _dispatch_ray if engine == "ray" else _dispatch
            dispatch(jobs, chunks, min(workers, len(chunks)), write, backend, summary, record, bar)
        bar.update(summary, force=True)
        if bar.enabled:
            sys.stderr.write("\n")
        summary.seconds = time.perf_counter() - t_start
        record(
            {
                "status": "summary",
                "frames": summary.frames,
                "done": summary.done,
                "skipped": summary.skipped,
                "failed_frames": summary.failed_frames,
                "failed_jobs": sorted(summary.failed_jobs),
                "seconds": summary.seconds,
                "interrupted": summary.interrupted,
            }
        )
    return summary


def _tally(msg: tuple, jobs: list[Job], summary: Summary, record: Any) -> None:
    """Count and record one ("done", j, view, paths, seconds) or ("failed", j, views,
    reason) message."""
    if msg[0] == "done":
        _, j, v, paths, seconds = msg
        summary.done += 1
        summary.last_done = time.perf_counter()
        if summary.first_done is None:
            summary.first_done = summary.last_done
        summary.render_seconds += seconds
        record(
            {
                "id": jobs[j].id,
                "view": v,
                "status": "done",
                "outputs": paths,
                "render_ms": round(seconds * 1e3, 3),
            }
        )
    else:
        _, j, views, reason = msg
        summary.failed_frames += len(views)
        summary.failed_jobs.add(jobs[j].id)
        record({"id": jobs[j].id, "views": views, "status": "failed", "error": reason})


class _RayRenderer:
    """A Ray actor (made with ray.remote at run time): one Renderer, one scene cache."""

    def __init__(self, jobs: list[Job], write: bool, backend: str | None) -> None:
        from .gl import Renderer

        self.jobs, self.write = jobs, write
        self.renderer = Renderer(backend=backend)
        self.cache: dict[str, Any] = {}

    def run(self, j: int, views: list[int]) -> list[tuple]:
        out: list[tuple] = []
        for item in render_chunk(self.renderer, self.cache, self.jobs[j], views):
            if item[0] == "failed":
                out.append(("failed", j, item[1], item[2]))
                continue
            _, v, image, seconds = item
            try:
                paths = write_outputs(self.jobs[j], v, image) if self.write else []
            except Exception as exc:
                out.append(("failed", j, [v], f"write: {type(exc).__name__}: {exc}"))
                continue
            out.append(("done", j, v, paths, seconds))
        return out


def _dispatch_ray(
    jobs: list[Job],
    chunks: list[tuple[int, list[int]]],
    n_actors: int,
    write: bool,
    backend: str | None,
    summary: Summary,
    record: Any,
    bar: _Progress,
) -> None:
    """The same chunks on Ray actors, one Renderer each (a local Ray instance is started
    when none is running; an existing cluster, ray.init(address=...), is used as it is)."""
    import ray
    from ray.util import ActorPool

    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=n_actors, include_dashboard=False, log_to_driver=False)
    try:
        actor = ray.remote(num_cpus=1)(_RayRenderer)
        pool = ActorPool([actor.remote(jobs, write, backend) for _ in range(n_actors)])
        for messages in pool.map_unordered(lambda a, c: a.run.remote(*c), chunks):
            for msg in messages:
                _tally(msg, jobs, summary, record)
            bar.update(summary)
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        if started:
            ray.shutdown()


def _dispatch(
    jobs: list[Job],
    chunks: list[tuple[int, list[int]]],
    n_workers: int,
    write: bool,
    backend: str | None,
    summary: Summary,
    record: Any,
    bar: _Progress,
) -> None:
    ctx = mp.get_context("spawn")  # a fresh interpreter: no GL state is inherited
    tasks, results, stop = ctx.Queue(), ctx.Queue(), ctx.Event()
    for c in chunks:
        tasks.put(c)
    for _ in range(n_workers):
        tasks.put(None)
    procs = [
        ctx.Process(
            target=worker_main, args=(jobs, tasks, results, stop, write, backend), daemon=True
        )
        for _ in range(n_workers)
    ]
    interrupted = threading.Event()

    def on_signal(signum: int, frame: Any) -> None:
        interrupted.set()
        stop.set()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        for p in procs:
            p.start()
        exited = 0
        while exited < n_workers:
            try:
                msg = results.get(timeout=0.5)
            except queue.Empty:
                if not any(p.is_alive() for p in procs):
                    break
                continue
            kind = msg[0]
            if kind in ("done", "failed"):
                _tally(msg, jobs, summary, record)
            elif kind == "fatal":
                record({"status": "worker failed", "error": msg[1]})
                stop.set()
                summary.interrupted = True
            elif kind == "exit":
                exited += 1
                summary.workers.append((msg[1], msg[2], msg[3]))
            bar.update(summary)
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for p in procs:
            p.join(timeout=30)
            if p.is_alive():
                p.terminate()
    summary.interrupted = summary.interrupted or interrupted.is_set()


def main(args: Any) -> int:
    """The `glshade batch` command (see cli.py for its flags)."""
    shard = (0, 1)
    if args.shard:
        try:
            i, n = (int(x) for x in args.shard.split("/"))
        except ValueError:
            raise ValueError(f"--shard: expected i/n, got {args.shard!r}") from None
        shard = (i, n)
    try:
        summary = run_batch(
            args.jobs,
            workers=args.workers,
            shard=shard,
            resume=args.resume,
            write=not args.no_write,
            results_path=args.results,
            progress=args.progress,
            backend=args.backend,
            engine=args.engine,
        )
    except FileNotFoundError as exc:
        raise ValueError(f"JOBS: {exc}") from exc
    fps = summary.done / summary.seconds if summary.seconds else 0.0
    print(
        f"batch: {summary.done} frames rendered, {summary.skipped} skipped (resume), "
        f"{summary.failed_frames} failed in {len(summary.failed_jobs)} job(s); "
        f"{summary.seconds:.2f} s, {fps:.1f} frames/s ({summary.steady_fps:.1f} after start-up)"
        + (" (interrupted)" if summary.interrupted else "")
    )
    for pid, first, last in summary.workers:
        print(
            f"  worker {pid}: resident {first:.0f} MB after its first chunk, {last:.0f} MB "
            f"at the end ({last - first:+.1f} MB)"
        )
    if summary.interrupted:
        return 130
    return 1 if summary.failed_jobs or summary.failed_frames else 0


__all__ = [
    "FORMATS",
    "Job",
    "Summary",
    "expand",
    "parse_job",
    "read_manifest",
    "run_batch",
    "write_png16",
]
