"""Frames in the BOP benchmark's scene-wise layout (thodan/bop_toolkit,
docs/bop_datasets_format.md), for pose-estimation and segmentation datasets.

A scene directory holds ``rgb/{im:06d}.png``, ``depth/{im:06d}.png`` (uint16; depth in mm
is the value times ``depth_scale``), ``mask/{im:06d}_{gt:06d}.png`` (each object alone,
amodal), ``mask_visib/{im:06d}_{gt:06d}.png`` (its visible part), and three JSON files
keyed by image id: ``scene_camera.json`` (cam_K, depth_scale, cam_R_w2c, cam_t_w2c),
``scene_gt.json`` (per object: obj_id, cam_R_m2c, cam_t_m2c) and ``scene_gt_info.json``
(bbox_obj, bbox_visib, px_count_all, px_count_valid, px_count_visib, visib_fract).
Rotations are row-major 3 x 3, translations in mm, in OpenCV's camera frame (SPEC section 11):
``mm_per_unit`` says how many millimetres one scene unit is.

A dataset folder (the split folder's parent) holds, once for all its scenes,
``camera.json`` (cx, cy, depth_scale, fx, fy, height, width), ``models/obj_{id:06d}.ply``
(each object's mesh in mm, in its own frame: the frame cam_R_m2c and cam_t_m2c map from)
and ``models/models_info.json`` (per obj_id: diameter, min_x/y/z, size_x/y/z in mm, and
symmetries_discrete / symmetries_continuous when given).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import backdrop
from .camera import near_far, project, world_to_camera
from .image import (
    Image,
    encode_png,
    id_windows,
    mask_box,
    to_uint8,
    write_bytes,
    write_text,
    written_together,
)
from .scene import Scene

__all__ = [
    "render_frame",
    "write_bop_frame",
    "write_scene_json",
    "read_scene_json",
    "write_camera",
    "write_models",
    "model_info",
    "write_ply",
]

JSON_FILES = ("scene_camera.json", "scene_gt.json", "scene_gt_info.json")
MASK_FOLDERS = ("mask", "mask_visib")  # one mask an object: alone (amodal), its visible part


def _seen_whole(scene: Scene, k: int, planes: tuple[float, float], object_id: np.ndarray) -> bool:
    """Whether object ``k``'s amodal mask (it rendered alone) is exactly its visible one
    (``object_id == k`` of ``scene``'s render, whose near and far are ``planes``), so
    that it needs no render of its own: no other object shows anywhere inside a window
    that holds every pixel ``k`` may cover. Then nothing hides any of ``k``'s pixels,
    and each shows ``k`` (a covered pixel shows an object that covers it). The window:
    the bounding box of its projected vertices, padded by 2 pixels, where every vertex
    is strictly between both renders' near and far planes (so neither clips a triangle:
    the coverage of a pixel centre does not depend on the planes otherwise); else
    False."""
    camera, obj = scene.camera, scene.items[k]
    if not len(obj.mesh.faces):  # it covers nothing, and nothing shows it
        return True
    at_camera = world_to_camera(obj.world_vertices(), camera)
    z = at_camera[:, 2]
    for near, far in (planes, near_far(camera, obj.bounds)):
        if not (z.min() > near and z.max() < far):
            return False
    at = project(at_camera, camera)  # (col, row), pixel centres at + 0.5
    c0, r0 = (max(int(np.floor(v)) - 2, 0) for v in at.min(axis=0))
    c1, r1 = (int(np.ceil(v)) + 2 for v in at.max(axis=0))
    window = object_id[r0 : min(r1, camera.rows), c0 : min(c1, camera.cols)]
    return not bool(np.any((window != k) & (window >= 0)))


def _alone_masks(
    renderer: Any, scene: Scene, indices: list[int], options: dict[str, Any]
) -> list[np.ndarray]:
    """The masks of objects ``indices`` of ``scene``, each that of a render of it alone
    (amodal): from the renderer's one coverage pass where it has one that applies
    (``Renderer.coverage_masks``, the same masks bit for bit), else a render each."""
    coverage = getattr(renderer, "coverage_masks", None)  # a Backend need not have one
    masks = coverage(scene, indices, **options) if coverage is not None and indices else None
    if masks is not None:
        return list(masks)
    return [
        renderer.render(scene.replace(objects=[scene.items[k]]), **options).mask for k in indices
    ]


def render_frame(
    renderer: Any,
    scene: Scene,
    obj_ids: Sequence[int] | None = None,
    depth_scale: float = 0.1,
    mm_per_unit: float = 1.0,
    samples: int = 1,
    normals: bool = False,
    background: np.ndarray | None = None,
    out: Image | None = None,
    **options: Any,
) -> dict[str, Any]:
    """Render one BOP frame of ``scene``: colour, 16-bit depth, each object's amodal and
    visible masks, and its records for the three JSON files.

    One render with object ids gives the depth, the visible masks and the amodal mask of
    every object nothing hides (exactly: nothing else shows where it may be); the amodal
    masks of objects another may hide come from the renderer's coverage pass (all of
    them in one, ``Renderer.coverage_masks``; the CPU reference's rasterised fragments
    of each, unshaded), or where it has none from a render of each alone: the masks of
    those renders either way, bit for bit.

    Depth, the masks, the object ids and the normals are of the pixel centre (a
    one-sample pass), never blended, whatever ``samples`` is: with ``samples`` > 1 only
    the colour is anti-aliased, in a pass of its own (as ``Renderer.render`` makes the
    extra outputs under MSAA).

    Parameters
    ----------
    renderer : Renderer
    scene : Scene
        Rigid poses only (cam_R_m2c must be a rotation).
    obj_ids : sequence of int, optional
        The BOP object id of each scene object (default 1, 2, ...).
    depth_scale : float
        Millimetres per unit of the 16-bit depth image.
    mm_per_unit : float
        Millimetres per scene unit.
    samples : int
        Samples per pixel of the colour (MSAA); 1: one pass for everything.
    normals : bool
        Also return the normals at the pixel centres.
    background : (M, N, 3) float, optional
        An image behind the objects (``glshade.backdrop.over``).
    out : Image, optional
        An Image of the scene's size to render the pixel centres' pass into
        (``Renderer.render``'s ``out``): the returned ``object_id`` (and ``normals``)
        are its arrays then.
    **options
        RenderOptions fields, but ``outputs`` (a BOP frame asks for its own).

    Returns
    -------
    dict
        ``rgb`` (M, N, 3) uint8, ``depth`` (M, N) uint16, ``mask`` and ``mask_visib``
        (lists of (M, N) bool), ``object_id`` ((M, N) int32, the index into the scene's
        objects, -1 on the background), ``normals`` ((M, N, 3) float32, with
        ``normals``), ``camera`` (the scene_camera record), ``gt`` and ``gt_info``
        (lists of records, one per object).

    Raises
    ------
    ValueError
        Naming the argument: ids of another count, depth beyond the 16-bit range at
        ``depth_scale``, a scaled pose, ``outputs`` given, ``samples`` < 1, a camera that
        BOP's pinhole ``cam_K`` cannot describe (orthographic or distorted).
    """
    if scene.camera.projection == "orthographic":
        raise ValueError("camera: BOP's camera is a pinhole (cam_K); this one is orthographic")
    if scene.camera.dist is not None:
        raise ValueError("camera: BOP's cam_K has no lens distortion; this camera has dist")
    objects = scene.items
    obj_ids = list(range(1, len(objects) + 1)) if obj_ids is None else list(obj_ids)
    if len(obj_ids) != len(objects):
        raise ValueError(f"obj_ids: {len(obj_ids)} ids for {len(objects)} objects")
    if not depth_scale > 0:
        raise ValueError(f"depth_scale: must be > 0, got {depth_scale}")
    if "outputs" in options:
        raise ValueError("outputs: a BOP frame asks for its own (object_id, normals)")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ValueError(f"samples: a positive integer, got {samples!r}")
    for k, obj in enumerate(objects):
        if obj.allow_scale:
            raise ValueError(
                f"objects[{k}]: BOP poses are rigid (cam_R_m2c a rotation); this object "
                "allows a scaled pose"
            )
    # the pixel centres: depth, masks, ids (and normals); the colour's own pass under MSAA
    into = {} if out is None else {"out": out}  # a back end without out= (the reference)
    image = renderer.render(
        scene, outputs=("object_id", "normals") if normals else ("object_id",), **into,
        **options,
    )  # fmt: skip
    if background is not None:
        rgb = to_uint8(
            backdrop.over(renderer, scene, background, image, samples=samples, **options)
        )
    elif samples == 1:
        rgb = image.to_uint8()
    else:
        rgb = renderer.render_uint8(scene, samples=samples, **options)
    depth = image.depth.astype(np.float64)  # rint(depth * mm_per_unit / depth_scale)
    np.multiply(depth, mm_per_unit, out=depth)
    np.divide(depth, depth_scale, out=depth)
    np.rint(depth, out=depth)
    if depth.max(initial=0) > 65535:
        depth_mm = float(image.depth.max()) * mm_per_unit
        raise ValueError(
            f"depth_scale: depth {depth_mm:.1f} mm exceeds the 16-bit range at "
            f"depth_scale {depth_scale} (largest {65535 * depth_scale:.1f} mm); raise it"
        )
    K, R_w2c, t_w2c = scene.camera.opencv()
    gt, info, masks, visible = [], [], [], []
    planes = near_far(scene.camera, scene.bounds)
    hidden = [k for k in range(len(objects)) if not _seen_whole(scene, k, planes, image.object_id)]
    alone_masks = dict(zip(hidden, _alone_masks(renderer, scene, hidden, options), strict=True))
    shape = image.object_id.shape
    for k, (obj, obj_id, (box, window)) in enumerate(
        zip(objects, obj_ids, id_windows(image.object_id, len(objects)), strict=True)
    ):
        seen = np.zeros(shape, dtype=bool)  # its visible mask, set inside its box only
        x, y, w, h = box
        seen[y : y + h, x : x + w] = window
        n_visib = int(np.count_nonzero(window))
        if k in alone_masks:
            alone = alone_masks[k]
            n_all, box_obj = int(np.count_nonzero(alone)), mask_box(alone)
        else:  # amodal: its own array, as a render's would be
            alone, n_all, box_obj = seen.copy(), n_visib, box
        pose = obj.pose
        R_m2c = R_w2c @ pose[:3, :3]
        t_m2c = (R_w2c @ pose[:3, 3] + t_w2c) * mm_per_unit
        gt.append(
            {
                "obj_id": int(obj_id),
                "cam_R_m2c": R_m2c.ravel().tolist(),
                "cam_t_m2c": t_m2c.tolist(),
            }
        )
        info.append(
            {
                "bbox_obj": box_obj,
                "bbox_visib": box,
                "px_count_all": n_all,
                "px_count_valid": n_all,  # rendered depth is valid wherever the object is
                "px_count_visib": n_visib,
                "visib_fract": n_visib / n_all if n_all else 0.0,
            }
        )
        masks.append(alone)
        visible.append(seen)
    camera = {
        "cam_K": K.ravel().tolist(),
        "depth_scale": float(depth_scale),
        "cam_R_w2c": R_w2c.ravel().tolist(),
        "cam_t_w2c": (t_w2c * mm_per_unit).tolist(),
    }
    extras = {"normals": image.normals} if normals else {}
    return {
        "rgb": rgb,
        "depth": depth.astype(np.uint16),
        "mask": masks,
        "mask_visib": visible,
        "object_id": image.object_id,
        **extras,
        "camera": camera,
        "gt": gt,
        "gt_info": info,
    }


def frame_paths(root: str | os.PathLike[str], im_id: int, n_objects: int) -> list[Path]:
    """Every image file one frame writes.

    Parameters
    ----------
    root : str or os.PathLike
        The scene folder (``.../000001``).
    im_id : int
        The image's id.
    n_objects : int
        Objects in the frame: one mask and one visible mask each.

    Returns
    -------
    list of pathlib.Path
        ``rgb/{im_id:06d}.png``, ``depth/...``, then ``mask/{im_id:06d}_{k:06d}.png``
        and ``mask_visib/...`` for each object k.

    Examples
    --------
    >>> [str(p) for p in frame_paths("scene", 7, 1)][1:]
    ['scene/depth/000007.png', 'scene/mask/000007_000000.png', 'scene/mask_visib/000007_000000.png']
    """
    root = Path(root)
    paths = [root / "rgb" / f"{im_id:06d}.png", root / "depth" / f"{im_id:06d}.png"]
    for kind in MASK_FOLDERS:
        paths += [root / kind / f"{im_id:06d}_{k:06d}.png" for k in range(n_objects)]
    return paths


def write_bop_frame(root: str | os.PathLike[str], im_id: int, frame: dict[str, Any]) -> list[Path]:
    """Write one frame's images, atomically and together (``written_together``): the
    masks first, then depth, rgb last, so a frame whose rgb image exists is whole.

    Parameters
    ----------
    root : path
        The scene folder (``.../000001``).
    im_id : int
    frame : dict
        What render_frame returned.

    Returns
    -------
    list of Path
        The files written (rgb, depth, masks); the JSON records are the caller's to
        collect for write_scene_json.
    """
    paths = frame_paths(root, im_id, len(frame["mask"]))
    boxes = [r["bbox_obj"] for r in frame["gt_info"]] + [r["bbox_visib"] for r in frame["gt_info"]]
    pngs = [
        _mask_png(mask, box)
        for mask, box in zip((*frame["mask"], *frame["mask_visib"]), boxes, strict=True)
    ]
    pngs = [encode_png(frame["rgb"]), encode_png(frame["depth"]), *pngs]
    with written_together():  # renamed in this order at the end: rgb's last
        for path, png in reversed(list(zip(paths, pngs, strict=True))):
            write_bytes(path, png)
    return paths


def _mask_png(mask: np.ndarray, box: Sequence[int], level: int = 6) -> bytes:
    """The PNG of a mask, 255 where it is True, 0 elsewhere (BOP's masks), at zlib's
    ``level``, with only ``box`` (x, y, width, height: its gt_info record's, ``[-1] *
    4`` for none) filtered and compressed (``encode_png``'s window) when the box holds
    every pixel of the mask (counted), else the mask's own box (``mask_box``)."""
    mask = np.asarray(mask, dtype=bool)
    rows, cols = mask.shape
    x, y, w, h = (int(v) for v in box) if list(box) != [-1] * 4 else (0, 0, 0, 0)
    fits = 0 <= x and 0 <= y and 0 <= w and 0 <= h and x + w <= cols and y + h <= rows
    inside = mask[y : y + h, x : x + w] if fits else mask[:0, :0]
    if not fits or np.count_nonzero(inside) != np.count_nonzero(mask):
        x, y, w, h = (max(v, 0) for v in mask_box(mask))  # [-1] * 4: the empty window
        inside = mask[y : y + h, x : x + w]
    pixels = np.multiply(inside, 255, dtype=np.uint8)
    return encode_png(pixels, level, canvas=(rows, cols), at=(x, y))


def write_scene_json(root: str | os.PathLike[str], records: dict[int, dict[str, Any]]) -> None:
    """Merge records into the scene's three JSON files, atomically.

    Parameters
    ----------
    root : path
        The scene folder.
    records : dict
        Image id -> {'camera', 'gt', 'gt_info'} (render_frame's records); images already
        recorded in the files (a resumed run) are kept.
    """
    root = Path(root)
    existing = read_scene_json(root)
    for name, key in zip(JSON_FILES, ("camera", "gt", "gt_info"), strict=True):
        merged = {int(k): v for k, v in existing[name].items()}
        merged.update({int(im): r[key] for im, r in records.items()})
        text = json.dumps({str(k): merged[k] for k in sorted(merged)}, indent=1)
        write_text(root / name, text + "\n")


def read_scene_json(root: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """The three JSON files of a scene directory (empty where absent).

    Parameters
    ----------
    root : str or os.PathLike
        The scene folder.

    Returns
    -------
    dict of str to dict
        ``scene_camera.json``, ``scene_gt.json`` and ``scene_gt_info.json`` -> their
        content, keyed by image id as a string.
    """
    out: dict[str, dict[str, Any]] = {}
    for name in JSON_FILES:
        path = Path(root) / name
        out[name] = json.loads(path.read_text()) if path.is_file() else {}
    return out


def write_camera(
    dataset: str | os.PathLike[str], K: np.ndarray, rows: int, cols: int, depth_scale: float
) -> Path:
    """Write the dataset's ``camera.json`` (its nominal camera; each image's own cam_K is
    in its scene_camera.json), atomically.

    Parameters
    ----------
    dataset : path
        The dataset folder.
    K : (3, 3) float
        OpenCV's intrinsic matrix.
    rows, cols : int
        The image size.
    depth_scale : float
        Millimetres per unit of the 16-bit depth images.

    Returns
    -------
    pathlib.Path
        The file.
    """
    K = np.asarray(K, float)
    record = {
        "cx": float(K[0, 2]),
        "cy": float(K[1, 2]),
        "depth_scale": float(depth_scale),
        "fx": float(K[0, 0]),
        "fy": float(K[1, 1]),
        "height": int(rows),
        "width": int(cols),
    }
    return _write_json(Path(dataset) / "camera.json", record)


def _write_json(path: Path, record: Any) -> Path:
    text = json.dumps(record, indent=1) + "\n"
    write_text(path, text)
    return path


def model_info(vertices_mm: np.ndarray, symmetries: dict[str, Any] | None = None) -> dict[str, Any]:
    """One object's entry of models_info.json.

    Parameters
    ----------
    vertices_mm : (V, 3) float
        The model's vertices in mm, in its own frame.
    symmetries : dict, optional
        ``symmetries_discrete`` (a list of 4 x 4 matrices, row-major, translation in mm)
        and ``symmetries_continuous`` (a list of ``{"axis", "offset"}``, offset in mm),
        written as given.

    Returns
    -------
    dict
        ``diameter`` (the largest distance between two vertices), ``min_x``, ``min_y``,
        ``min_z``, ``size_x``, ``size_y``, ``size_z``, and the symmetries given.

    Examples
    --------
    >>> info = model_info(np.array([[0, 0, 0], [30, 0, 0], [0, 40, 0.0]]))
    >>> info["diameter"], info["size_y"]
    (50.0, 40.0)
    """
    v = np.asarray(vertices_mm, float)
    lo, hi = v.min(axis=0), v.max(axis=0)
    info: dict[str, Any] = {"diameter": _diameter(v)}
    info.update({f"min_{a}": float(x) for a, x in zip("xyz", lo, strict=True)})
    info.update({f"size_{a}": float(x) for a, x in zip("xyz", hi - lo, strict=True)})
    for key, value in (symmetries or {}).items():
        if value:
            info[key] = value
    return info


def _diameter(v: np.ndarray) -> float:
    """The largest distance between two of the points: over their convex hull's vertices
    (the farthest pair lies on it), all points when the hull is degenerate (flat)."""
    from scipy.spatial import ConvexHull, QhullError

    points = np.unique(v, axis=0)
    if len(points) < 2:
        return 0.0
    try:
        points = points[ConvexHull(points).vertices]
    except (QhullError, ValueError):
        pass  # coplanar or collinear: the points themselves
    best = 0.0
    for start in range(0, len(points), 2048):  # rows of the distance matrix, bounded memory
        block = points[start : start + 2048]
        d = np.sqrt(((block[:, None, :] - points[None, :, :]) ** 2).sum(-1)).max()
        best = max(best, float(d))
    return best


def write_ply(
    path: str | os.PathLike[str], vertices: np.ndarray, normals: np.ndarray, faces: np.ndarray
) -> Path:
    """Write a binary little-endian PLY (vertex x y z nx ny nz as float; face
    vertex_indices as a uchar count and int indices), as BOP's models are, atomically.

    Parameters
    ----------
    path : path
    vertices, normals : (V, 3) float
    faces : (T, 3) int

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    v = np.ascontiguousarray(np.hstack([vertices, normals]), "<f4")
    f = np.zeros(len(faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    f["n"], f["i"] = 3, faces
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment written by glshade\n"
        f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    data = header.encode("ascii") + v.tobytes() + f.tobytes()
    write_bytes(path, data)
    return Path(path)


def write_models(
    dataset: str | os.PathLike[str],
    models: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]],
    symmetries: dict[int, dict[str, Any]] | None = None,
) -> Path:
    """Write ``models/obj_{id:06d}.ply`` for each object and merge their entries into
    ``models/models_info.json`` (the entries of other ids already there are kept, so
    the jobs of one dataset each add theirs), each file atomically.

    Parameters
    ----------
    dataset : path
        The dataset folder.
    models : dict
        obj_id -> (vertices in mm, unit vertex normals, faces), in the object's frame.
    symmetries : dict, optional
        obj_id -> its symmetries (``model_info``).

    Returns
    -------
    pathlib.Path
        The models_info.json file.
    """
    folder = Path(dataset) / "models"
    for obj_id, (vertices, normals, faces) in sorted(models.items()):
        write_ply(folder / f"obj_{obj_id:06d}.ply", vertices, normals, faces)
    path = folder / "models_info.json"
    info = json.loads(path.read_text()) if path.is_file() else {}
    for obj_id, (vertices, _, _) in models.items():
        info[str(obj_id)] = model_info(vertices, (symmetries or {}).get(obj_id))
    return _write_json(path, {k: info[k] for k in sorted(info, key=int)})
