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
import dataclasses
import json
import os
import signal
import sys
import time
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..coco import frame_annotations
from ..compose import load_scene as load_file
from ..image import Image, append_bytes, atomic_write, write_png, written_together
from ..limits import Limits
from ..loaders import load_mat
from ..scene import Camera, Object, Scene
from .manifest import (
    BOP_RECORDS,
    CAMERAS_FILE,
    COCO_FILE,
    COCO_RECORDS,
    EXTRA_OUTPUTS,
    GEOMETRY,
    PNG_LEVEL,
    Job,
    make_lights,
)

PR_SET_PDEATHSIG = 1  # linux/prctl.h
WRITES_BEHIND = 2  # frames the writer thread may be behind the renderer
# the Images a job's frames are rendered into in turn (Renderer.render's out): more than
# the writer can hold (those behind, the one it writes) and the one being rendered
HELD_IMAGES = WRITES_BEHIND + 2


def die_with_parent(parent_pid: int) -> None:
    """Ask Linux to SIGKILL this process when the process that started it ends (and end
    now if it already has). Elsewhere the closed pipe does the same, a little later.

    Parameters
    ----------
    parent_pid : int
        The batch's pid; a parent already gone (another parent pid) ends this process
        at once with exit status 1.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent went before prctl took hold
        os._exit(1)


def _cache_key(source: dict[str, Any], limits: Limits) -> str:
    keys = ("mesh", "mat", "scene", "material", "objects")
    return json.dumps(
        {**{k: source.get(k) for k in keys}, "allow": [str(p) for p in limits.allow]},
        sort_keys=True,
    )


def _file_objects(path: str, size: Any, limits: Limits) -> list[Object]:
    """The objects of a mesh or scene file (glshade.load_scene) or a seed .mat."""
    return list(load_file(path, size=tuple(size or (512, 512)), limits=limits).items)


def _with_material(
    obj: Object, m: dict[str, Any] | None, pose: Any = None, name: Any = None
) -> Object:
    """The object with a material override (its mesh, normals included, kept as it is)
    and moved by ``pose`` (world_from_file)."""
    from ..loaders import override_material

    material = override_material(obj.material, **m) if m else obj.material
    placed = obj.pose if pose is None else np.asarray(pose, float) @ obj.pose
    return Object(obj.mesh, placed, material, name or obj.name, obj.allow_scale)


class Loaded(NamedTuple):
    """A job's base scene; per object its BOP obj_id, the entry of the job's
    ``objects`` it came from (None without objects) and its pose within its file.

    Attributes
    ----------
    scene : Scene
        The base scene (``load_job``).
    ids : list of int
        Per object of the scene: its BOP obj_id.
    entries : list of int or None
        Per object: the index of the job's ``objects`` entry it came from.
    local : list of (4, 4) float
        Per object: its pose within its file (file_from_object).
    """

    scene: Scene
    ids: list[int]
    entries: list[int | None]
    local: list[np.ndarray]


def load_job(source: dict[str, Any], cache: dict[str, Any], limits: Limits | None = None) -> Loaded:
    """The job's base scene (camera and lights are set per view, ``frame_scene``) and
    each object's BOP obj_id (default 1, 2, ...), its entry and its pose in its file.
    Every file is read by ``glshade.load_scene`` under ``limits``, the scene built by
    ``glshade.make_scene``; the base scene is cached, so a worker uploads a mesh once
    for all its views and jobs.

    Parameters
    ----------
    source : dict
        A Job's ``source``: ``mesh``, ``mat``, ``scene`` or ``objects``, and overrides
        (``material``, ``lights``, ``ambient``, ``background``, ``size``).
    cache : dict
        Loaded scenes by their source, updated in place (at most 17 kept, the oldest
        dropped first).
    limits : Limits, optional
        The loaders' budgets and allowed folders; default ``Limits()``.

    Returns
    -------
    Loaded
        Its scene with the job's size, lights, ambient and background applied.

    Raises
    ------
    FileNotFoundError
        A file the job names is missing.
    ValueError
        A scene with no faces, or vertices that are not finite; a file a loader refuses
        (``glshade.load_scene``, ``glshade.load_mat``); a bad override.
    """
    from ..compose import make_scene
    from ..demo import demo_scene

    limits = limits or Limits()
    size = source.get("size")
    key = _cache_key(source, limits)
    if key not in cache:
        m = source.get("material")
        local: list[np.ndarray] = []
        entries: list[int | None] = []
        if "objects" in source:
            objects, ids = [], []
            for k, entry in enumerate(source["objects"]):
                path = entry.get("mesh") or entry["mat"]
                for obj in _file_objects(path, size, limits):
                    objects.append(
                        _with_material(
                            obj, entry.get("material"), entry.get("pose"), entry.get("name")
                        )
                    )
                    ids.append(int(entry.get("obj_id", k + 1)))
                    entries.append(k)
                    local.append(obj.pose)
            scene = make_scene(objects, size=tuple(size or (512, 512)))
        else:
            if "mat" in source:
                scene = load_mat(source["mat"])
            elif "mesh" in source:
                scene = load_file(source["mesh"], size=tuple(size or (512, 512)), limits=limits)
            else:
                scene = demo_scene()
            if m:
                scene = scene.replace(objects=[_with_material(o, m) for o in scene.items])
            ids = list(range(1, len(scene.items) + 1))
            entries, local = [None] * len(ids), [o.pose for o in scene.items]
        name = os.path.basename(
            source.get("mesh") or source.get("mat") or source.get("scene") or "objects"
        )
        if scene.n_faces == 0:
            raise ValueError(f"mesh: {name} has no faces")
        if not all(np.all(np.isfinite(o.mesh.vertices)) for o in scene.items):
            raise ValueError(f"mesh: {name} has vertices that are not finite")
        if len(cache) > 16:
            cache.pop(next(iter(cache)))
        cache[key] = Loaded(scene, ids, entries, local)
    loaded: Loaded = cache[key]
    scene = loaded.scene
    changes: dict[str, Any] = {}
    # the cached scene has the size of the job that loaded it: a mesh file's or the
    # objects' camera frames them at this job's size (512 x 512 by default), as loading
    # afresh would, and so does the demo's at a size given; a .mat's own camera (its
    # sensor) is rescaled to a size given
    framed = "objects" in source or (
        "mesh" in source and not str(source["mesh"]).lower().endswith(".mat")
    )
    demo = not framed and "mat" not in source and "mesh" not in source
    want = tuple(size) if size else (512, 512) if framed else None
    if want and (scene.camera.rows, scene.camera.cols) != want:
        if framed:
            changes["camera"] = make_scene(list(scene.items), size=want).camera
        elif demo:
            changes["camera"] = demo_scene(*want).camera
        else:
            changes["camera"] = scene.camera.with_resolution(*want)
    if "lights" in source:
        changes["lights"] = list(source["lights"])  # made by the manifest, once
    if "ambient" in source:
        changes["Ia"] = source["ambient"]
    if isinstance(source.get("background"), list):  # a colour; an image is drawn over
        changes["bC"] = source["background"]
    return loaded._replace(scene=scene.replace(**changes)) if changes else loaded


def job_scene(source: dict[str, Any], cache: dict[str, Any], limits: Limits | None = None) -> Scene:
    """The job's base scene (see ``load_job``).

    Parameters
    ----------
    source : dict
        A Job's ``source``.
    cache : dict
        Loaded scenes, updated in place.
    limits : Limits, optional

    Returns
    -------
    Scene

    Raises
    ------
    FileNotFoundError, ValueError
        As ``load_job``.
    """
    return load_job(source, cache, limits).scene


def own_lights(source: dict[str, Any]) -> bool:
    """Whether a job's scene keeps the lights it has: a job's ``lights``, a .mat's or the
    demo's. Otherwise (a mesh or scene file, objects) each view gets the default light
    from its camera, ``glshade.default_lights``, as ``glshade render`` does.

    Parameters
    ----------
    source : dict
        A Job's ``source``.

    Returns
    -------
    bool

    Examples
    --------
    >>> own_lights({"mesh": "duck.obj"}), own_lights({"scene": "demo"})
    (False, True)
    """
    return any(k in source for k in ("lights", "mat", "scene"))


def frame_scene(
    base: Scene, source: dict[str, Any], view: dict[str, Any], loaded: Loaded | None = None
) -> Scene:
    """The scene of one view: its camera, the view's own object poses (``poses``, one
    per entry of the job's objects, needing ``loaded``), and the default light from
    that camera unless the job's scene has its own (``own_lights``).

    Parameters
    ----------
    base : Scene
        The job's base scene (``load_job``).
    source : dict
        The Job's ``source``.
    view : dict
        One of the Job's ``views``.
    loaded : Loaded, optional
        The job's loaded objects; needed when the view has ``poses``.

    Returns
    -------
    Scene

    Raises
    ------
    ValueError
        A view with poses and no ``loaded``; a camera the view's numbers cannot make
        (``view_camera``).
    """
    from ..compose import default_lights

    camera = view_camera(base, view)
    if view.get("poses") or view.get("materials"):
        if loaded is None:
            raise ValueError("poses: a view's own poses need the job's loaded objects")
        poses = view.get("poses") or [None] * len(source["objects"])
        materials = view.get("materials") or [None] * len(source["objects"])
        objects = []
        for obj, k, local in zip(base.items, loaded.entries, loaded.local, strict=True):
            pose = None if k is None else poses[k]
            if pose is not None or (k is not None and materials[k]):
                placed = None if pose is None else np.asarray(pose, float) @ local
                obj = _with_material(obj, None if k is None else materials[k])
                if placed is not None:
                    obj = Object(obj.mesh, placed, obj.material, obj.name, obj.allow_scale)
            objects.append(obj)
        base = base.replace(objects=objects)
    changes: dict[str, Any] = {"camera": camera}
    if isinstance(view.get("background"), list):
        changes["bC"] = view["background"]
    if "lights" in view:  # the view's own, or drawn: made as a job's are
        changes["lights"] = make_lights(view["lights"], "lights")
    elif not own_lights(source):
        changes["lights"] = default_lights(camera, base.bounds)
    return base.replace(**changes)


def view_camera(base: Scene, view: dict[str, Any]) -> Camera:
    """The Camera of one view spec, at the base scene's resolution.

    Parameters
    ----------
    base : Scene
        The job's base scene: its camera's size, and its bounds for an orbit (looking at
        their centre).
    view : dict
        One of a Job's ``views``: the default (the base camera), an orbit's view (framed
        to fit the scene unless it has a radius), OpenCV's K, R, t, a GL pose with
        intrinsics, or a look-at (f in units of an H x W image plane, default the base
        camera's fx and size; or pixel intrinsics).

    Returns
    -------
    Camera

    Raises
    ------
    ValueError
        From the Camera constructors: e.g. a centre at its target, an up along the view,
        a rotation that is not one.
    """
    camera = base.camera
    rows, cols = camera.rows, camera.cols
    if view.get("default"):
        return camera
    lo, hi = base.bounds
    centre = (lo + hi) / 2
    if "orbit" in view:
        from ..compose import framing_camera

        d = np.asarray(view["direction"], float)
        up = np.asarray(view.get("up", (0.0, 0.0, 1.0)), float)
        if abs(float(np.dot(d, up))) > np.linalg.norm(up) * (1 - 1e-9):  # straight along up
            up = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
        c = framing_camera(base.bounds, rows, cols, direction=d, up=up, fov_deg=view["fov"])
        if view.get("radius"):
            c = Camera.look_at(
                centre + float(view["radius"]) * d, centre, up, c.fx, rows, cols, rows, cols
            )
        return c
    if "R" in view:
        return Camera.from_opencv(
            view["K"], view["R"], view["t"], rows, cols, dist=view.get("dist")
        )
    if "gl_pose" in view:
        i = view["intrinsics"]
        return Camera.from_gl_pose(view["gl_pose"], i["fx"], i["fy"], i["cx"], i["cy"], rows, cols)
    up = view.get("u", [0, 0, 1])
    if view.get("orthographic"):  # SPEC section 15: H x W world units
        return Camera.orthographic(view["C"], view["K"], up, view["H"], view["W"], rows, cols)
    if "intrinsics" in view:
        i = view["intrinsics"]
        return Camera.from_intrinsics(
            i["fx"], i["fy"], i["cx"], i["cy"], rows, cols, C=view["C"], K=view["K"], u=up
        )
    f = view.get("f", camera.fx)  # default: the base camera's focal length in pixels
    return Camera.look_at(
        view["C"], view["K"], up, f, view.get("H", rows), view.get("W", cols), rows, cols
    )


def camera_record(job: Job, view: int, scene: Scene, ids: list[int]) -> dict[str, Any]:
    """One line of cameras.jsonl: the frame's camera (K, R, t in OpenCV's convention,
    SPEC section 11; the image size) and each object's pose in that camera (R, t).

    Parameters
    ----------
    job : Job
    view : int
    scene : Scene
        The frame's scene (``frame_scene``).
    ids : list of int
        Per object of the scene: its BOP obj_id.

    Returns
    -------
    dict
        ``id``, ``view``, ``K``, ``R``, ``t`` (``x_cam = R X_world + t``), ``size``
        ``[rows, cols]`` and ``objects``: per object its ``index``, ``name``,
        ``obj_id`` and ``R``, ``t`` (``x_cam = R X_object + t``), all as lists. An
        orthographic camera (SPEC section 15) has no K: ``K`` is null, and
        ``"projection": "orthographic"``, ``pixels_per_unit`` [fx, fy] and
        ``principal_point`` [cx, cy] (OpenCV's pixels) say where a camera-space point
        (x, y) lands: u = fx x + cx, v = fy y + cy. A distorted camera (SPEC section 16)
        adds its ``dist``.
    """
    camera = scene.camera
    R, t = camera.opencv_pose()
    objects = []
    for k, obj in enumerate(scene.items):
        objects.append(
            {
                "index": k,
                "name": obj.name,
                "obj_id": ids[k],
                "R": (R @ obj.pose[:3, :3]).tolist(),
                "t": (R @ obj.pose[:3, 3] + t).tolist(),
            }
        )
    orthographic = camera.projection == "orthographic"
    record: dict[str, Any] = {
        "id": job.id,
        "view": view,
        "K": None if orthographic else camera.opencv()[0].tolist(),
        "R": R.tolist(),
        "t": t.tolist(),
        "size": [camera.rows, camera.cols],
        "objects": objects,
    }
    if orthographic:
        record["projection"] = camera.projection
        record["pixels_per_unit"] = [camera.fx, camera.fy]
        record["principal_point"] = [camera.cx - 0.5, camera.cy - 0.5]
    if camera.dist is not None:
        record["dist"] = list(camera.dist)
    return record


def append_line(path: str | os.PathLike[str], record: dict[str, Any]) -> None:
    """Append one JSON line with one write(2) on an O_APPEND descriptor, so lines of
    concurrent workers never interleave; fsynced (and a new file's folder too) unless
    ``GLSHADE_FSYNC=0``, as the frame's outputs are, so that a frame the journal calls
    done has its records on disk as well as its files (``image.append_bytes``).

    Parameters
    ----------
    path : str or os.PathLike
        The file; it and its folder are made when missing.
    record : dict
        JSON-serialisable.

    Raises
    ------
    OSError
        The file cannot be opened or written, or the write was short (ENOSPC).
    """
    append_bytes(path, (json.dumps(record) + "\n").encode())


def save_npy(path: str | os.PathLike[str], array: np.ndarray) -> None:
    """Write a .npy file, atomically (a temporary file renamed into place).

    Parameters
    ----------
    path : str or os.PathLike
        The file; its folder is made when missing.
    array : numpy.ndarray
        Saved C-contiguous.
    """
    atomic_write(path, lambda tmp: np.save(tmp, np.ascontiguousarray(array)), suffix=".npy")


def write_outputs(job: Job, view: int, image: Image | np.ndarray) -> list[str]:
    """Write every format of one frame, each atomically (an array: 8-bit colour only).

    Parameters
    ----------
    job : Job
        Its formats, output paths and PNG level.
    view : int
    image : Image or numpy.ndarray
        The render; an (M, N, 3) uint8 array (``Renderer.render_uint8``) for a job
        whose only format is png.

    Returns
    -------
    list of str
        The files written, in the order of the job's formats.
    """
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
        else:
            write_extra(path, fmt, getattr(image, fmt), job.png_level)
        paths.append(path)
    return paths


def write_extra(path: str | os.PathLike[str], fmt: str, array: Any, level: int = PNG_LEVEL) -> None:
    """Write an extra output, atomically: ``object_id`` as a 16-bit grey PNG
    (``object_id_png``), ``normals`` as a float32 (M, N, 3) NPY.

    Parameters
    ----------
    path : str or os.PathLike
    fmt : {"object_id", "normals"}
    array : numpy.ndarray
        The Image's ``object_id`` (int32, -1 background) or ``normals``.
    level : int
        zlib's level of the PNG.
    """
    if fmt == "object_id":
        write_png(path, object_id_png(array), level)
    else:
        save_npy(path, np.asarray(array, np.float32))


def object_id_png(object_id: np.ndarray) -> np.ndarray:
    """The 16-bit PNG pixels of an object-id image: each pixel the index of its object
    in the scene's objects (``cameras.jsonl``'s ``objects[].index``), the background
    (-1) 65535: the int32 ids cast to uint16.

    Parameters
    ----------
    object_id : (M, N) int
        -1 on the background.

    Returns
    -------
    (M, N) uint16

    Raises
    ------
    ValueError
        An index of 65535 or more (it would read as the background).

    Examples
    --------
    >>> object_id_png(np.array([[-1, 0, 3]])).tolist()
    [[65535, 0, 3]]
    """
    if object_id.max(initial=-1) >= 65535:
        raise ValueError(f"object_id: index {object_id.max()} does not fit 16 bits below 65535")
    return object_id.astype(np.uint16)


def write_png16(path: str | os.PathLike[str], color: np.ndarray, level: int = PNG_LEVEL) -> Any:
    """Write a 16-bit RGB PNG of round(clamp(c, 0, 1) * 65535), atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its folder is made when missing.
    color : (M, N, 3) float
        Linear colour, rows top to bottom.
    level : int
        zlib's compression level, 0 to 9.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return write_png(path, np.rint(np.clip(color, 0.0, 1.0) * 65535.0).astype(np.uint16), level)


def resident_mb() -> float:
    """This process's resident memory in MiB (Linux; NaN elsewhere).

    Returns
    -------
    float
    """
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return float("nan")


def describe(exc: BaseException) -> str:
    """An exception as a failure's reason: its type's name and message.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str

    Examples
    --------
    >>> describe(ValueError("mesh: no faces"))
    'ValueError: mesh: no faces'
    """
    return f"{type(exc).__name__}: {exc}"


def bop_options(options: Any) -> dict[str, Any]:
    """A job's RenderOptions as the keywords of glshade.bop.render_frame.

    Parameters
    ----------
    options : RenderOptions

    Returns
    -------
    dict
        Every field but ``outputs`` (a BOP frame asks for its own).
    """
    return {k: getattr(options, k) for k in type(options).__dataclass_fields__ if k != "outputs"}


def _out_image(cache: dict[str, Any] | None, scene: Scene, what: str) -> Image | None:
    """The Image to render this frame into (``Renderer.render``'s ``out``): a new one
    until the job has ``HELD_IMAGES`` of this size and kind (``what``: the outputs and
    samples), then the oldest, which no writer holds any more (the writer thread is at
    most ``WRITES_BEHIND`` frames behind); None without a ``cache`` or for a distorted
    camera (new arrays)."""
    if cache is None or scene.camera.dist is not None:  # a distorted camera's is remapped
        return None
    rows, cols = scene.camera.rows, scene.camera.cols
    ring = cache.setdefault(f"held\0{rows}x{cols}\0{what}", [])
    if len(ring) < HELD_IMAGES:
        image = Image(
            color=np.empty((rows, cols, 3), np.float32),
            mask=np.empty((rows, cols), bool),
            depth=np.empty((rows, cols), np.float32),
        )
    else:
        image = ring.pop(0)
    ring.append(image)
    return image


def render_frame(
    renderer: Any,
    job: Job,
    scene: Scene,
    ids: list[int],
    background: np.ndarray | None = None,
    cache: dict[str, Any] | None = None,
) -> Any:
    """Render one frame of a job as its layout and formats ask.

    Under MSAA (``samples`` > 1) only the colour is anti-aliased: the mask, depth,
    object ids and normals come from a one-sample pass, of the pixel centre, never
    blended (as ``Renderer.render`` makes its extra outputs).

    Parameters
    ----------
    renderer : Renderer
    job : Job
    scene : Scene
        The frame's (``frame_scene``).
    ids : list of int
        Per object of the scene: its BOP obj_id.
    background : (M, N, 3) float, optional
        An image behind the objects (``glshade.backdrop``); None: the scene's colour.
    cache : dict, optional
        The worker's (``render_chunk``'s): the frame is rendered into an Image of an
        earlier frame that no writer holds any more (``HELD_IMAGES``), its arrays
        reused; None: new arrays.

    Returns
    -------
    Image, numpy.ndarray or dict
        An (M, N, 3) uint8 array for a png-only job (``Renderer.render_uint8``), a
        frame dict of ``glshade.bop.render_frame`` under the bop layout, else an Image.
    """
    from .. import backdrop, bop

    options = job.options
    if job.bop is not None:
        b = job.bop
        normals = "normals" in job.formats
        frame = bop.render_frame(
            renderer, scene, ids, b.depth_scale, b.mm_per_unit, normals=normals,
            background=background, out=_out_image(cache, scene, f"bop {normals}"),
            **bop_options(options),
        )  # fmt: skip
        if b.coco:
            frame["coco"] = frame_annotations(frame["object_id"], ids)
        return frame
    if job.colour_only and background is None:
        return renderer.render_uint8(scene, options)
    wanted = set(job.formats) | ({"object_id"} if job.layout == "coco" else set())
    extras = tuple(f for f in EXTRA_OUTPUTS if f in wanted)  # coco: its annotations' ids
    one = options.samples == 1
    if one or not any(f in GEOMETRY for f in wanted):
        out = _out_image(cache, scene, f"{extras} {options.samples}")
        image = renderer.render(scene, options, outputs=extras, out=out)
    else:
        colour = renderer.render(scene, options)
        centres = renderer.render(scene, options, samples=1, outputs=extras)
        image = dataclasses.replace(
            colour,
            mask=centres.mask,
            depth=centres.depth,
            object_id=centres.object_id,
            normals=centres.normals,
        )
    if background is not None:
        fields = bop_options(options)
        color = backdrop.over(renderer, scene, background, image if one else None, **fields)
        image = dataclasses.replace(image, color=color)
    return image.to_uint8() if job.colour_only else image


def frame_background(job: Job, view: dict[str, Any], scene: Scene, cache: dict[str, Any]) -> Any:
    """The frame's background image (the view's, else the job's), at its size; None for
    a colour. The last 8 images read are kept.

    Parameters
    ----------
    job : Job
    view : dict
        The view with its draw.
    scene : Scene
        The frame's: its camera's size.
    cache : dict
        Updated in place (keys ``"background\\0PATH\\0ROWSxCOLS"``).

    Returns
    -------
    (M, N, 3) float32 or None
    """
    from ..backdrop import load_background

    path = view.get("background", job.source.get("background"))
    if not isinstance(path, str):
        return None
    key = f"background\0{path}\0{scene.camera.rows}x{scene.camera.cols}"
    if key not in cache:
        held = [k for k in cache if k.startswith("background\0")]
        for old in held[: max(0, len(held) - 7)]:
            cache.pop(old)
        cache[key] = load_background(path, scene.camera.rows, scene.camera.cols, job.limits)
    return cache[key]


def job_draw(job: Job, view: int, loaded: Loaded, cache: dict[str, Any]) -> dict[str, Any]:
    """View ``view``'s randomisation (``glshade.batch.randomize.draw``); {} without a
    ``randomize`` block. The entries' shapes are computed once a job and kept in
    ``cache``.

    Parameters
    ----------
    job : Job
    view : int
    loaded : Loaded
        The job's objects (``load_job``).
    cache : dict
        Updated in place.

    Returns
    -------
    dict
        The view keys drawn: ``poses``, ``lights``, ``materials``, ``background``.
    """
    from . import randomize

    spec = job.randomize
    if spec is None:
        return {}
    entries = job.source.get("objects", [])
    first = [loaded.entries.index(k) for k in range(len(entries))]
    bases = [loaded.scene.items[i].material for i in first]
    shapes = None
    if spec.placement is not None:
        key = f"shapes\0{job.digest}\0{job.id}"
        if key not in cache:
            vertices = []
            for k in range(len(entries)):
                parts = [
                    np.asarray(o.mesh.vertices, float) @ local[:3, :3].T + local[:3, 3]
                    for o, e, local in zip(
                        loaded.scene.items, loaded.entries, loaded.local, strict=True
                    )
                    if e == k
                ]
                vertices.append(np.concatenate(parts))
            rotations = [np.asarray(e.get("pose", np.eye(4)), float)[:3, :3] for e in entries]
            normal = np.asarray(spec.placement.normal, float)
            cache[key] = randomize.shapes(vertices, rotations, normal / np.linalg.norm(normal))
        shapes = cache[key]
    return randomize.draw(spec, view, shapes, bases, job.backgrounds)


def render_chunk(
    renderer: Any, cache: dict[str, Any], job: Job, views: list[int], stop: Any = None
) -> Iterator[tuple[Any, ...]]:
    """Render some views of one job, one at a time.

    A bad scene fails the chunk, a bad view that view; no exception escapes.

    Parameters
    ----------
    renderer : Renderer
    cache : dict
        Loaded scenes (``load_job``), updated in place.
    job : Job
    views : list of int
    stop : object, optional
        Anything with a true ``value`` once the batch stops: no further view is begun.

    Yields
    ------
    tuple
        ``("done", view, result, seconds, record)``, the result an Image (an 8-bit
        array for a png-only job, a frame dict of glshade.bop.render_frame under the
        bop layout) and the record its line of cameras.jsonl (``camera_record``); or
        ``("failed", views, reason)``.
    """
    try:
        loaded = load_job(job.source, cache, job.limits)
        base, ids = loaded.scene, loaded.ids
    except Exception as exc:
        yield ("failed", views, describe(exc))
        return
    for v in views:
        if stop is not None and stop.value:
            return
        try:
            drawn = job_draw(job, v, loaded, cache)
            view = {**job.views[v], **drawn}
            scene = frame_scene(base, job.source, view, loaded)
            background = frame_background(job, view, scene, cache)
            t0 = time.perf_counter()
            result = render_frame(renderer, job, scene, ids, background, cache)
            seconds = time.perf_counter() - t0
            record = camera_record(job, v, scene, ids)
            if job.randomize is not None:
                record["draw"] = drawn  # the frame renders again from this alone
        except Exception as exc:
            yield ("failed", [v], describe(exc))
            continue
        yield ("done", v, result, seconds, record)


def write_job_frame(job: Job, view: int, result: Any, record: dict[str, Any]) -> list[str]:
    """Write one rendered frame: its line of cameras.jsonl first (a frame rendered again
    appends another; the last line of a (job, view) is the one), then its outputs.

    A BOP frame appends its JSON record to the scene's ``.bop_records.jsonl``, then
    writes its masks and depth, rgb last (its rgb on disk means the frame is whole).

    Parameters
    ----------
    job : Job
    view : int
    result : Image, numpy.ndarray or dict
        A ``render_chunk`` result.
    record : dict
        The frame's line of cameras.jsonl.

    Returns
    -------
    list of str
        The output files written.
    """
    from .. import bop

    append_line(os.path.join(job.frame_dir(view), CAMERAS_FILE), record)
    if job.layout == "coco":  # its annotations, then its images (the record first, as BOP's)
        rows, cols = result.color.shape[:2]
        rec = {
            "im_id": view,
            "file_name": os.path.relpath(job.outputs(view)[0], job.frame_dir(view)),
            "width": cols,
            "height": rows,
            "annotations": frame_annotations(
                result.object_id, [o["obj_id"] for o in record["objects"]]
            ),
            "categories": _categories(record),
        }
        append_line(os.path.join(job.frame_dir(view), COCO_RECORDS), rec)
    if job.bop is None:
        with written_together():  # renamed into place together at the end
            return write_outputs(job, view, result)
    # a BOP frame: its JSON record, then masks and depth, rgb last (its rgb on disk
    # means the frame is whole); the scene's JSON files are merged from the records
    # at the end of the run (merge_bop)
    rec = {"im_id": view, **{k: result[k] for k in ("camera", "gt", "gt_info")}}
    if "coco" in result:
        rows, cols = result["rgb"].shape[:2]
        rec["coco"] = {
            "file_name": f"rgb/{view:06d}.png",
            "width": cols,
            "height": rows,
            "annotations": result["coco"],
            "categories": _categories(record),
        }
    append_line(os.path.join(job.root, BOP_RECORDS), rec)
    extras = [job.bop_extra(fmt, view) for fmt in job.formats]
    with written_together():  # renamed in order at the end: rgb last
        for fmt, path in zip(job.formats, extras, strict=True):  # before rgb, which is last
            write_extra(path, fmt, result[fmt], job.png_level)
        written = bop.write_bop_frame(job.root, view, result)
    return extras + [str(p) for p in written]


def _categories(record: dict[str, Any]) -> dict[str, str]:
    """A frame's COCO categories from its cameras.jsonl record: obj_id -> the object's
    name (``obj_{id:06d}`` when it has none)."""
    return {str(o["obj_id"]): o["name"] or f"obj_{o['obj_id']:06d}" for o in record["objects"]}


def merge_coco(job: Job) -> int:
    """Write a COCO dataset from its per-frame records, atomically: a coco job's
    ``annotations.json``, a BOP scene's ``scene_gt_coco.json`` (when its ``bop.coco``);
    the last record of an image wins, a line cut short by a kill is skipped.

    Parameters
    ----------
    job : Job

    Returns
    -------
    int
        The images written (0: no records, or no COCO output).
    """
    from .. import coco

    if job.layout == "files" or (job.bop is not None and not job.bop.coco):
        return 0
    bop = job.bop is not None
    folder = job.root if bop else job.frame_dir(0)
    path = os.path.join(folder, BOP_RECORDS if bop else COCO_RECORDS)
    if not os.path.exists(path):
        return 0
    images: dict[int, dict[str, Any]] = {}
    categories: dict[int, str] = {}
    with open(path) as fh:
        for line in fh:
            try:
                rec = json.loads(line)
                image = rec["coco"] if bop else rec
                images[int(rec["im_id"])] = image
                categories.update({int(k): v for k, v in image["categories"].items()})
            except (ValueError, KeyError, TypeError):
                continue  # cut short by a kill: its frame is rendered again
    data = coco.dataset(images, categories)
    coco.write(os.path.join(folder, "scene_gt_coco.json" if bop else COCO_FILE), data)
    return len(images)


def merge_bop(job: Job) -> int:
    """Merge a BOP job's per-frame records into its scene's three JSON files (keeping
    the images already there; the last record of an image wins).

    A line cut short (by a kill) is skipped: its frame is rendered again.

    Parameters
    ----------
    job : Job
        A job under the bop layout.

    Returns
    -------
    int
        How many images the records describe (0 without a records file).
    """
    from .. import bop

    path = os.path.join(job.root, BOP_RECORDS)
    if not os.path.exists(path):
        return 0
    records: dict[int, dict[str, Any]] = {}
    with open(path) as fh:
        for line in fh:
            try:
                rec = json.loads(line)
                records[int(rec["im_id"])] = {k: rec[k] for k in ("camera", "gt", "gt_info")}
            except (ValueError, KeyError, TypeError):
                continue  # a line cut short by a kill: its frame is rendered again
    bop.write_scene_json(job.root, records)
    return len(records)


def write_bop_dataset(job: Job, cache: dict[str, Any] | None = None) -> list[str]:
    """Write a BOP job's dataset files, once per run, each atomically: ``camera.json``
    (view 0's intrinsics, the image size and the depth scale), ``models/obj_{id:06d}.ply``
    (each obj_id's mesh in mm, in its own frame, with its vertex normals) and
    ``models/models_info.json`` (merged with the ids other jobs of the dataset wrote).

    The same content is written again by a resume or another shard, so a run stopped
    between them leaves whole files. Run after the frames, in the batch's process (the
    scene is loaded without a GL context).

    Parameters
    ----------
    job : Job
        A job under the bop layout.
    cache : dict, optional
        Loaded scenes (``load_job``).

    Returns
    -------
    list of str
        The files written.

    Raises
    ------
    ValueError
        One obj_id given two different meshes (two objects of one file, or two entries
        naming different files under one id): BOP has one model an id.
    """
    from .. import bop
    from ..normals import vertex_normals

    assert job.bop is not None
    loaded = load_job(job.source, {} if cache is None else cache, job.limits)
    scale = job.bop.mm_per_unit
    models: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    symmetries: dict[int, dict[str, Any]] = {}
    entries = job.source.get("objects", [])
    for obj, obj_id, entry in zip(loaded.scene.items, loaded.ids, loaded.entries, strict=True):
        mesh = obj.mesh
        v, f = np.asarray(mesh.vertices, float), np.asarray(mesh.faces)
        if obj_id in models:
            seen = models[obj_id]
            if seen[0].shape != v.shape or not np.array_equal(seen[0], v * scale):
                raise ValueError(
                    f"obj_id {obj_id}: given two different meshes; a BOP dataset has one "
                    "model an id (give each object its own obj_id)"
                )
            continue
        n = mesh.normals if mesh.normals is not None else vertex_normals(v, f)
        models[obj_id] = (v * scale, np.asarray(n, float), f)
        if entry is not None and "symmetries" in entries[entry]:
            symmetries[obj_id] = entries[entry]["symmetries"]
    camera = view_camera(loaded.scene, job.views[0])
    K, _, _ = camera.opencv()
    paths = [bop.write_camera(job.dataset, K, camera.rows, camera.cols, job.bop.depth_scale)]
    paths.append(bop.write_models(job.dataset, models, symmetries))
    paths += [Path(job.dataset, "models", f"obj_{i:06d}.ply") for i in sorted(models)]
    return [str(p) for p in paths]


def worker_main(
    jobs: list[Job],
    conn: Any,
    stop: Any,
    write: bool,
    platform: str | None,
    parent_pid: int,
) -> None:
    """A worker process: one Renderer; chunks in over ``conn``, records out.

    The messages are the module's. SIGINT and SIGTERM are ignored (the batch decides,
    through ``stop``); frames are written on a thread beside rendering, at most two
    behind.

    Parameters
    ----------
    jobs : list of Job
        The manifest's valid jobs.
    conn : multiprocessing.connection.Connection
        The worker's end of its pipe.
    stop : object
        A shared value, true once the batch stops.
    write : bool
        Whether to write the frames' files.
    platform : str or None
        The GL context platform.
    parent_pid : int
        The batch's pid (``die_with_parent``).
    """
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the batch decides when to stop
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    from ..backends import make_gl

    try:
        renderer = make_gl(platform=platform)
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
                _, v, image, seconds, record = item
                fut = writer.submit(write_job_frame, jobs[j], v, image, record)
                pending.append((fut, cid, j, v, seconds))
                drain(WRITES_BEHIND)  # encode and write beside rendering
            else:
                conn.send(("done", cid, j, item[1], [], item[3]))
        if rss_first is None:
            rss_first = resident_mb()
    drain(0)
    writer.shutdown(wait=True)
    rss_last = resident_mb()
    conn.send(("exit", os.getpid(), rss_last if rss_first is None else rss_first, rss_last))
    renderer.release()
