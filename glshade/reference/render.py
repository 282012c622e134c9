"""The CPU reference renderer: the GPU path's contract in NumPy float64.

clip (near/far, homogeneous) -> window coordinates -> rasterise (llvmpipe's coverage)
-> visibility (depth buffer or painter's order) -> interpolate -> shade with
glshade.lighting, the one lighting implementation in Python. Names follow the shaders.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import lighting
from ..image import Image
from ..prepare import (
    clip_matrix,
    distance_epsilon,
    layout_kind,
    mesh_normals,
    origin_and_scale,
    painter_order,
    vertex_attributes,
)
from ..scene import RenderOptions, Scene, make_options
from .clip import clip_near_far
from .raster import ONE, barycentric, rasterize, snap


def _window(pos: np.ndarray, rows: int, cols: int) -> tuple[np.ndarray, ...]:
    """Clip coordinates (..., 4) to image coordinates (y down): fixed-point X, Y for
    coverage, float x, y for interpolation, and NDC z.

    The snap happens in GL's y-up window coordinates, as on the GPU; M * 256 is even, so
    flipping to rows-down afterwards changes no rounding.
    """
    w = pos[..., 3]
    x_win = (pos[..., 0] / w + 1.0) * (cols / 2.0)
    y_win = (pos[..., 1] / w + 1.0) * (rows / 2.0)
    X = snap(x_win)
    Y = rows * ONE - snap(y_win)
    return X, Y, x_win, rows - y_win, pos[..., 2] / w


def _resolve(
    scene: Scene, opts: RenderOptions, pos: np.ndarray, rank: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Visible (sub-)triangle and barycentric weights per pixel.

    Returns pixel (P,), tri (P,) sub-triangle index, b (P, 3) screen-space weights.
    Depth: the least NDC z wins, the earlier draw on ties (GL's LESS); painter: the
    latest in the painter's order wins.
    """
    rows, cols = scene.camera.rows, scene.camera.cols
    X, Y, x, y, z = _window(pos, rows, cols)
    n_pix = rows * cols
    painter = opts.visibility == "painter"
    best_key = np.full(n_pix, -np.inf if painter else np.inf)
    best_rank = np.full(n_pix, -1 if painter else np.iinfo(np.int64).max, dtype=np.int64)
    best_tri = np.full(n_pix, -1, dtype=np.int64)
    best_b = np.zeros((n_pix, 3))
    for tri, pixel in rasterize(X, Y, rows, cols):
        b = barycentric(x[tri], y[tri], pixel % cols + 0.5, pixel // cols + 0.5)
        r = rank[tri]
        if painter:
            key = r.astype(np.float64)
            order = np.lexsort((-key, pixel))  # per pixel, the latest drawn first
        else:
            key = (b * z[tri]).sum(axis=1)  # NDC z, linear in screen space
            order = np.lexsort((r, key, pixel))  # per pixel, nearest then earliest
        pixel, tri, b, key, r = pixel[order], tri[order], b[order], key[order], r[order]
        first = np.ones(len(pixel), dtype=bool)
        first[1:] = pixel[1:] != pixel[:-1]
        pixel, tri, b, key, r = pixel[first], tri[first], b[first], key[first], r[first]
        if painter:
            win = r > best_rank[pixel]
        else:
            old = best_key[pixel]
            win = (key < old) | ((key == old) & (r < best_rank[pixel]))
        p = pixel[win]
        best_key[p], best_rank[p], best_tri[p], best_b[p] = key[win], r[win], tri[win], b[win]
    covered = np.nonzero(best_tri >= 0)[0]
    return covered, best_tri[covered], best_b[covered]


def _weights(
    b: np.ndarray, w_sub: np.ndarray, bary: np.ndarray, w_src: np.ndarray, screen: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Each fragment's weights over its source triangle's corners, and its depth zc.

    b (P, 3) screen-space weights over the sub-triangle's corners, w_sub (P, 3) their clip
    w, bary (P, 3, 3) their weights over the source corners, w_src (P, 3) the source
    corners' clip w. Perspective-correct: sum_k (b_k / w_k) bary_k / sum_k b_k / w_k.
    Screen-space, as shaders/interpolation.glsl builds it: w_i * sum_k (b_k / w_k) bary_ki.
    """
    q = b / w_sub
    inv_w = q.sum(axis=1)
    mix = np.einsum("pk,pki->pi", q, bary)
    coeff = mix * w_src if screen else mix / inv_w[:, None]
    return coeff, 1.0 / inv_w


def _triangles(scene: Scene, opts: RenderOptions) -> tuple[np.ndarray, ...]:
    """Corner clip coordinates (T, 3, 4), and the near/far-clipped sub-triangles."""
    mesh = scene.mesh
    origin, _ = origin_and_scale(mesh)
    clip_from_world = clip_matrix(scene, opts, origin)
    vertex_clip = np.concatenate([mesh.vertices - origin, np.ones((len(mesh.vertices), 1))], 1)
    corner_clip = (vertex_clip @ clip_from_world.T)[mesh.faces]  # like gl_Position
    return (corner_clip, *clip_near_far(corner_clip))


AMBIGUITY_UNITS = 1.5  # fixed-point units (1/256 px) a float32 transform may move an edge


def ambiguous_pixels(
    scene: Scene, options: RenderOptions | None = None, **kwargs: Any
) -> np.ndarray:
    """(M, N) bool: pixels whose coverage changes when every edge moves by 1.5/256 pixel.

    The GPU transforms vertices in float32, the reference in float64; where an edge passes
    this close to a pixel centre the two may snap it to different sides, and another
    triangle can win the pixel. Parity checks report such pixels apart.
    """
    opts = make_options(options, **kwargs)
    rows, cols = scene.camera.rows, scene.camera.cols
    if len(scene.mesh.faces) == 0:
        return np.zeros((rows, cols), dtype=bool)
    _, _, pos, _ = _triangles(scene, opts)
    X, Y, *_ = _window(pos, rows, cols)
    counts = []
    for margin in (AMBIGUITY_UNITS, -AMBIGUITY_UNITS):
        n = np.zeros(rows * cols, dtype=np.int64)
        for _tri, pixel in rasterize(X, Y, rows, cols, margin):
            n += np.bincount(pixel, minlength=rows * cols)
        counts.append(n)
    return (counts[0] != counts[1]).reshape(rows, cols)


def render_reference(scene: Scene, options: RenderOptions | None = None, **kwargs: Any) -> Image:
    """Render ``scene`` on the CPU; the same arguments and result as glshade.render
    (one sample per pixel: samples > 1 is refused)."""
    if not isinstance(scene, Scene):
        raise ValueError("scene: expected a glshade.Scene")
    opts = make_options(options, **kwargs)
    if opts.samples != 1:
        raise ValueError(f"samples: the CPU reference renders one sample, got {opts.samples}")
    mesh, camera = scene.mesh, scene.camera
    rows, cols = camera.rows, camera.cols
    color = np.empty((rows * cols, 3), dtype=np.float32)
    color[:] = scene.bC.astype(np.float32)
    depth = np.zeros(rows * cols, dtype=np.float32)
    info: dict[str, Any] = {"backend": "reference", "options": opts}
    if len(mesh.faces) == 0:
        return _image(color, depth, rows, cols, info)

    origin, _ = origin_and_scale(mesh)
    F = mesh.faces
    corner_clip, src, pos, bary = _triangles(scene, opts)
    if opts.visibility == "painter":
        rank_of_face = np.empty(len(F), dtype=np.int64)
        rank_of_face[painter_order(mesh, camera)] = np.arange(len(F))
    else:
        rank_of_face = np.arange(len(F))
    pixel, sub, b = _resolve(scene, opts, pos, rank_of_face[src])
    if len(pixel) == 0:
        return _image(color, depth, rows, cols, info)

    tri = src[sub]
    coeff, zc = _weights(
        b, pos[sub, :, 3], bary[sub], corner_clip[tri, :, 3], screen=opts.interpolation == "screen"
    )
    color[pixel] = _shade(scene, opts, tri, coeff, origin)
    depth[pixel] = zc
    return _image(color, depth, rows, cols, info)


def _shade(
    scene: Scene, opts: RenderOptions, tri: np.ndarray, coeff: np.ndarray, origin: np.ndarray
) -> np.ndarray:
    """Colours of the visible fragments: (P, 3)."""
    mesh = scene.mesh
    F = mesh.faces
    kind = layout_kind(opts)
    attrs = vertex_attributes(mesh, mesh_normals(mesh), kind, origin)
    # (T, 3, 3): each face's three corners, gathered or already laid out per corner
    corner = {k: v[F] if kind == "indexed" else v.reshape(len(F), 3, -1) for k, v in attrs.items()}
    uniform = {k: getattr(mesh.material, k) for k in ("ka", "kd", "ks")}
    light = dict(
        Ia=scene.Ia,
        C=scene.camera.position - origin,
        ncoeff=mesh.material.ncoeff,
        S=scene.S - origin,
        I0=scene.I0,
        terms=opts.terms,
        attenuation=opts.quadratic,
        eps=distance_epsilon(mesh),
        blinn=opts.reflection == "blinn",
    )
    lighting_point = "in_centroid" if "in_centroid" in corner else "in_position"

    def material(name: str) -> np.ndarray:
        """The interpolated coefficient of the visible fragments, or the uniform one."""
        if f"in_{name}" not in corner:
            return uniform[name]
        return np.einsum("pi,pic->pc", coeff, corner[f"in_{name}"][tri])

    if opts.shading == "phong":  # phong.frag: interpolate, renormalise, light per fragment
        if lighting_point == "in_centroid":
            P = corner["in_centroid"][tri, 0]
        else:
            P = np.einsum("pi,pic->pc", coeff, corner["in_position"][tri])
        N = lighting.safe_normalize(np.einsum("pi,pic->pc", coeff, corner["in_normal"][tri]))
        return lighting.phong_light(
            P,
            N,
            material("ka"),
            material("kd"),
            material("ks"),
            **light,
        )
    # gouraud.vert: light each corner of the visible triangles, then interpolate (flat:
    # the corners agree, and the first one is the provoking vertex)
    faces, inverse = np.unique(tri, return_inverse=True)
    n_f = len(faces)
    P = corner[lighting_point][faces].reshape(n_f * 3, 3)
    N = lighting.safe_normalize(corner["in_normal"][faces].reshape(n_f * 3, 3))
    mats = [
        m if m.ndim == 1 else m.reshape(n_f * 3, 3)
        for m in (
            corner[f"in_{k}"][faces] if f"in_{k}" in corner else uniform[k]
            for k in ("ka", "kd", "ks")
        )
    ]
    v_color = lighting.phong_light(P, N, *mats, **light).reshape(n_f, 3, 3)[inverse]
    if kind == "flat":
        return v_color[:, 0]
    return np.einsum("pi,pic->pc", coeff, v_color)


def _image(color: np.ndarray, depth: np.ndarray, rows: int, cols: int, info: dict) -> Image:
    depth = depth.reshape(rows, cols)
    return Image(color=color.reshape(rows, cols, 3), mask=depth > 0, depth=depth, info=info)
