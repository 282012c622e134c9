"""The worker side: scenes of jobs, cameras of views, rendering a chunk, writing a frame.

A worker process holds one Renderer (one GL context) and a cache of loaded scenes, so a
mesh is uploaded once for all its views and jobs. It talks to the batch over its own
pipe: the batch sends ("chunk", id, job, views) or None (finish); the worker answers
("ready", pid) once its GL context exists (or ("fatal", reason)), then ("done", chunk,
job, view, paths, seconds) or ("failed", chunk, job, views, reason) per frame, after the
frame's files are in place, and ("exit", pid, rss, rss) at the end. It dies with the
batch (PR_SET_PDEATHSIG) and stops when its pipe closes.
"""

from __future__ import annotations

import ctypes
import json
import os
import signal
import sys
import time
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np

from ..image import Image, atomic_write, write_png
from ..scene import Camera, Material, Mesh, PointLight, Scene
from .manifest import PNG_LEVEL, Job

PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent_pid: int) -> None:
    """Ask Linux to SIGKILL this process when the process that started it ends (and end
    now if it already has). Elsewhere the closed pipe does the same, a little later."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent went before prctl took hold
        os._exit(1)


def load_scene(source: dict[str, Any], cache: dict[str, Any]) -> Scene:
    """The job's base scene (camera and lights may be replaced per view).

    A mesh with no faces, or a file that loads as nothing, is a ValueError.
    """
    from ..demo import demo_scene, framing_camera
    from ..io import load_mat, load_mesh

    size = source.get("size")
    key = json.dumps(
        {k: source.get(k) for k in ("mesh", "mat", "scene", "material")}, sort_keys=True
    )
    if key not in cache:  # one Mesh object per source: its GPU buffers are reused
        if "mat" in source:
            scene = load_mat(source["mat"])
        elif "mesh" in source:
            mesh = load_mesh(source["mesh"])
            camera = framing_camera(mesh, *(size or (512, 512)))
            scene = Scene(mesh=mesh, camera=camera, Ia=(0.3, 0.3, 0.3), bC=(1.0, 1.0, 1.0))
        else:
            scene = demo_scene()
        name = os.path.basename(source.get("mesh") or source.get("mat") or "demo")
        mesh = the_mesh(scene)
        if len(mesh.faces) == 0:
            raise ValueError(f"mesh: {name} has no faces")
        if not np.all(np.isfinite(mesh.vertices)):
            raise ValueError(f"mesh: {name} has vertices that are not finite")
        m = source.get("material")
        if m:
            base = mesh.material
            mat = Material(
                ka=m.get("ka", base.ka),
                kd=m.get("kd", base.kd),
                ks=m.get("ks", base.ks),
                ncoeff=m.get("ncoeff", base.ncoeff),
            )
            scene = scene.replace(mesh=Mesh(mesh.vertices, mesh.faces, mat))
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


def the_mesh(scene: Scene) -> Mesh:
    """The one mesh of a batch job's scene (a job names one mesh, .mat or the demo)."""
    if scene.mesh is None:
        raise ValueError("mesh: a batch job's scene holds one mesh")
    return scene.mesh


def view_camera(base: Scene, view: dict[str, Any]) -> Camera:
    """The Camera of one view spec, at the base scene's resolution."""
    camera = base.camera
    rows, cols = camera.rows, camera.cols
    if view.get("default"):
        return camera
    mesh = the_mesh(base)
    lo, hi = mesh.bounds
    centre = (lo + hi) / 2
    if "orbit" in view:
        k, n = view["orbit"]
        from ..demo import framing_camera

        az = 2 * np.pi * k / n
        el = np.radians(view["elevation"])
        d = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
        c = framing_camera(mesh, rows, cols, direction=d, fov_deg=view["fov"])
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


def save_npy(path: str | os.PathLike[str], array: np.ndarray) -> None:
    """A .npy file, atomically (a temporary file renamed into place)."""
    atomic_write(path, lambda tmp: np.save(tmp, np.ascontiguousarray(array)), suffix=".npy")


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
            save_npy(path, image.color)
        elif fmt == "depth":
            save_npy(path, image.depth)
        elif fmt == "mask":
            write_png(path, image.mask.astype(np.uint8) * 255)
        paths.append(path)
    return paths


def write_png16(path: str | os.PathLike[str], color: np.ndarray, level: int = PNG_LEVEL) -> Any:
    """16-bit RGB PNG of round(clamp(c, 0, 1) * 65535), atomically."""
    return write_png(path, np.rint(np.clip(color, 0.0, 1.0) * 65535.0).astype(np.uint16), level)


def resident_mb() -> float:
    """This process's resident memory in MiB (Linux; NaN elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return float("nan")


def describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def render_chunk(
    renderer: Any, cache: dict[str, Any], job: Job, views: list[int], stop: Any = None
) -> Iterator[tuple[Any, ...]]:
    """Render some views of one job; yields ("done", view, image, seconds) or
    ("failed", views, reason): a bad scene fails the chunk, a bad view that view.
    ``stop``: anything with a true ``value`` once the batch stops."""
    try:
        base = load_scene(job.source, cache)
    except Exception as exc:
        yield ("failed", views, describe(exc))
        return
    render = renderer.render_uint8 if job.colour_only else renderer.render
    for v in views:
        if stop is not None and stop.value:
            return
        try:
            scene = base.replace(camera=view_camera(base, job.views[v]))
            t0 = time.perf_counter()
            image = render(scene, job.options)
            seconds = time.perf_counter() - t0
        except Exception as exc:
            yield ("failed", [v], describe(exc))
            continue
        yield ("done", v, image, seconds)


def worker_main(
    jobs: list[Job],
    conn: Any,
    stop: Any,
    write: bool,
    backend: str | None,
    parent_pid: int,
) -> None:
    """A worker process: one Renderer; chunks in over ``conn``, records out."""
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the batch decides when to stop
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    from ..gl import Renderer

    try:
        renderer = Renderer(backend=backend)
    except Exception as exc:
        conn.send(("fatal", describe(exc)))
        return
    conn.send(("ready", os.getpid()))
    cache: dict[str, Any] = {}
    pending: deque[tuple[Future[list[str]], int, int, int, float]] = deque()
    writer = ThreadPoolExecutor(max_workers=1)
    rss_first = None

    def drain(limit: int) -> None:
        while len(pending) > limit:
            fut, cid, j, v, seconds = pending.popleft()
            try:
                conn.send(("done", cid, j, v, fut.result(), seconds))
            except Exception as exc:
                conn.send(("failed", cid, j, [v], f"write: {describe(exc)}"))

    while True:
        if not conn.poll():
            drain(0)  # nothing more in hand: report the frames still being written
        try:
            task = conn.recv()
        except (EOFError, OSError):  # the batch is gone
            os._exit(1)
        if task is None:
            break
        _, cid, j, views = task
        for item in render_chunk(renderer, cache, jobs[j], views, stop):
            if item[0] == "failed":
                conn.send(("failed", cid, j, item[1], item[2]))
            elif write:
                _, v, image, seconds = item
                fut = writer.submit(write_outputs, jobs[j], v, image)
                pending.append((fut, cid, j, v, seconds))
                drain(2)  # encode and write beside rendering, at most 2 frames behind
            else:
                conn.send(("done", cid, j, item[1], [], item[3]))
        if rss_first is None:
            rss_first = resident_mb()
    drain(0)
    writer.shutdown(wait=True)
    rss_last = resident_mb()
    conn.send(("exit", os.getpid(), rss_last if rss_first is None else rss_first, rss_last))
    renderer.release()
