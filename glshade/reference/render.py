"""The CPU reference renderer: the GPU path's contract in NumPy float64.

clip (near/far, homogeneous) -> window coordinates -> rasterise (llvmpipe's coverage)
-> visibility (depth buffer or painter's order) -> interpolate -> shade with
glshade.lighting, the one lighting implementation in Python. Names follow the shaders.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any, Unpack

import numpy as np

from .. import lighting
from .._validate import object_indices
from ..distortion import distortion_map, render_distorted, sample_nearest
from ..image import Image
from ..prepare import (
    DrawItem,
    Frame,
    gouraud_error,
    layout_kind,
    lighting_arguments,
    painter_order,
    prepare_frame,
    viewed,
)
from ..scene import RenderKwargs, RenderOptions, Scene, make_options
from . import shadow
from .clip import clip_near_far
from .raster import ONE, barycentric, rasterize, snap
from .seedscan import render_seed, seed_ambiguous
from .texture import sample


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


def _facing_kept(
    frame: Frame, owner: np.ndarray, pos: np.ndarray, rows: int, cols: int
) -> np.ndarray:
    """(S,) bool: the sub-triangles their item's culling keeps (DrawItem.cull: +1 drops
    those wound clockwise in GL's y-up window, -1 the counter-clockwise ones), from the
    snapped window corners the rasteriser uses."""
    cull = np.array([item.cull for item in frame.items])[owner]
    if not np.any(cull):
        return np.ones(len(owner), dtype=bool)
    X, Y, *_ = _window(pos, rows, cols)
    area = (X[:, 1] - X[:, 0]) * (Y[:, 2] - Y[:, 0]) - (X[:, 2] - X[:, 0]) * (Y[:, 1] - Y[:, 0])
    ccw = area < 0  # rows down: clockwise here is counter-clockwise in GL's window
    return (cull == 0) | ((cull > 0) & ccw) | ((cull < 0) & ~ccw)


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


def _triangles(frame: Frame, kind: str, functions: Any = None) -> tuple[Any, ...]:
    """All objects' triangles, in draw order (object by object).

    Returns each item's attributes gathered per corner (T_i, 3, k) in the frame's world
    space (by ``functions``' world_position and world_normal: a shading model's NumPy,
    default glshade.lighting's), the corner clip coordinates (T, 3, 4) like gl_Position,
    the item of each triangle (T,), and the near/far-clipped sub-triangles (src, pos, bary).
    """
    corners: list[dict[str, np.ndarray]] = []
    clips, owner = [], []
    for n, item in enumerate(frame.items):
        F = item.mesh.faces
        attrs = item.world_attributes(kind, functions)
        corners.append(
            {k: v[F] if kind == "indexed" else v.reshape(len(F), 3, -1) for k, v in attrs.items()}
        )
        local = item.mesh.vertices - item.origin  # as the GPU's buffers hold them
        vertex_clip = np.concatenate([local, np.ones((len(local), 1))], 1)
        clips.append((vertex_clip @ item.clip_from_local.T)[F])  # like gl_Position
        owner.append(np.full(len(F), n))
    corner_clip = np.concatenate(clips)
    return (corners, corner_clip, np.concatenate(owner), *clip_near_far(corner_clip))


AMBIGUITY_UNITS = 1.5  # fixed-point units (1/256 px) a float32 transform may move an edge


def ambiguous_pixels(
    scene: Scene, options: RenderOptions | None = None, **kwargs: Any
) -> np.ndarray:
    """(M, N) bool: pixels whose coverage changes when every edge moves by 1.5/256 pixel.

    The GPU transforms vertices in float32, the reference in float64; where an edge passes
    this close to a pixel centre the two may snap it to different sides, and another
    triangle can win the pixel. Parity checks report such pixels apart.

    Parameters
    ----------
    scene : Scene
    options : RenderOptions, optional
        Updated by the keyword arguments.
    **kwargs
        RenderOptions fields.

    Returns
    -------
    numpy.ndarray
        (M, N) bool, row 0 at the top: where the number of triangles covering the pixel
        differs between every edge moved 1.5/256 pixel outward and inward.

    Raises
    ------
    ValueError
        A bad option (named by field).
    """
    opts = make_options(options, **kwargs)
    if opts.preset == "seed":  # its spans with an end on x.5 (seedscan.seed_ambiguous)
        return seed_ambiguous(scene, opts)
    if scene.camera.dist is not None:  # the undistorted render's, remapped (SPEC section 16)
        dmap = distortion_map(scene.camera)
        undistorted = ambiguous_pixels(scene.replace(camera=dmap.camera), opts)
        return sample_nearest(undistorted, dmap, False)
    rows, cols = scene.camera.rows, scene.camera.cols
    frame = prepare_frame(scene, opts)
    if not frame.items:
        return np.zeros((rows, cols), dtype=bool)
    *_, pos, _ = _triangles(frame, "indexed")
    X, Y, *_ = _window(pos, rows, cols)
    counts = []
    for margin in (AMBIGUITY_UNITS, -AMBIGUITY_UNITS):
        n = np.zeros(rows * cols, dtype=np.int64)
        for _tri, pixel in rasterize(X, Y, rows, cols, margin):
            n += np.bincount(pixel, minlength=rows * cols)
        counts.append(n)
    return (counts[0] != counts[1]).reshape(rows, cols)


def render_reference(
    scene: Scene,
    options: RenderOptions | None = None,
    *,
    split: list[np.ndarray] | None = None,
    model: Any = None,
    **kwargs: Unpack[RenderKwargs],
) -> Image:
    """Render ``scene`` on the CPU in float64: the same arguments and result as
    glshade.render, one sample per pixel.

    Parameters
    ----------
    scene : Scene
    options : RenderOptions, optional
        Updated by the keyword arguments, which are RenderOptions fields.
    **kwargs
        RenderOptions fields (shading, terms, preset, attenuation, max_error, ...).
    split : list of (k,) int arrays, optional
        With max_error, the faces of each scene object to shade with Phong, as the GPU's
        ``Image.info['split']['phong_faces']`` lists them; by default the reference
        estimates its own (prepare.gouraud_error, float64), which can differ from the
        GPU's float32 estimate on faces within rounding of the budget.
    model : ShadingModel, optional
        Whose NumPy functions replace glshade.lighting's.

    Returns
    -------
    Image

    Raises
    ------
    ValueError
        Naming the argument: a bad option, samples > 1, a split without max_error.
    """
    if not isinstance(scene, Scene):
        raise ValueError("scene: expected a glshade.Scene")
    opts = make_options(options, **kwargs)
    if opts.samples != 1:
        raise ValueError(f"samples: the CPU reference renders one sample, got {opts.samples}")
    if opts.preset == "seed":  # the seed's own program: its scanline fill (SPEC section 6)
        for name, value in (("model", model), ("split", split)):
            if value is not None:
                raise ValueError(f"{name}: preset 'seed' is the seed's program; it takes none")
        return render_seed(scene, opts)
    if scene.camera.dist is not None:  # SPEC section 16: undistorted at a margin, remapped
        return render_distorted(render_reference, scene, options=opts, split=split, model=model)
    camera = scene.camera
    rows, cols = camera.rows, camera.cols
    color = np.empty((rows * cols, 3), dtype=np.float32)
    color[:] = scene.bC.astype(np.float32)
    depth = np.zeros(rows * cols, dtype=np.float32)
    extras: dict[str, np.ndarray] = {}
    if "object_id" in opts.outputs:
        extras["object_id"] = np.full(rows * cols, -1, dtype=np.int32)
    if "normals" in opts.outputs:
        extras["normals"] = np.zeros((rows * cols, 3), dtype=np.float32)
    info: dict[str, Any] = {"backend": "reference", "options": opts, "objects": len(scene.items)}
    frame = prepare_frame(scene, opts)
    if not frame.items:
        return _image(color, depth, rows, cols, info, extras)

    fragments = _fragments(scene, opts, frame, None if model is None else model.numpy_lighting)
    if fragments is None:
        return _image(color, depth, rows, cols, info, extras)
    kind, corners, owner, offsets, tri, pixel, coeff, zc = fragments
    depth[pixel] = zc
    if split is not None and opts.max_error is None:
        raise ValueError("split: only used with max_error")
    phong_faces = (
        _split(scene, frame, opts, split, info, model) if opts.max_error is not None else None
    )
    shadow = _shadow_function(scene, frame, opts)
    if shadow is not None and opts.shadows == "map":
        extras["shadow_ambiguous"] = np.zeros(rows * cols, dtype=bool)
    # each object's fragments, in their order, from one stable sort (not a mask per object)
    by_object = np.argsort(owner[tri], kind="stable")
    starts = np.searchsorted(owner[tri][by_object], np.arange(len(frame.items) + 1))
    for n, item in enumerate(frame.items):
        mine = by_object[starts[n] : starts[n + 1]]
        local = tri[mine] - offsets[n]
        args = lighting_arguments(frame, item, opts)
        for shading, which in _by_shading(opts, local, phong_faces, n):
            if len(which) == 0:
                continue
            here = mine[which]
            o = (
                opts
                if shading == opts.shading
                else make_options(opts, shading=shading, max_error=None)
            )
            functions = lighting if model is None else model.numpy_lighting  # a ShadingModel's
            rgb, normal, unsure = _shade(
                corners[n], item, args, o, kind, local[which], coeff[here], functions,
                None if shadow is None else functools.partial(shadow, item),
            )  # fmt: skip
            color[pixel[here]] = rgb
            if unsure is not None and "shadow_ambiguous" in extras:
                extras["shadow_ambiguous"][pixel[here]] = unsure
            if "object_id" in extras:
                extras["object_id"][pixel[here]] = item.index
            if "normals" in extras:
                extras["normals"][pixel[here]] = normal
    return _image(color, depth, rows, cols, info, extras)


def _fragments(
    scene: Scene, opts: RenderOptions, frame: Frame, functions: Any = None
) -> tuple[Any, ...] | None:
    """The frame's visible fragments, one a covered pixel centre (rasterised, culled,
    resolved by depth or the painter's order), for ``render_reference`` to shade and for
    ``ReferenceRenderer.coverage_masks``: the layout kind, each item's corners (in world
    space by ``functions``, a shading model's NumPy), each triangle's owner, the items'
    first faces, then per fragment its triangle, pixel, interpolation weights and camera
    depth zc; None when no pixel centre is covered."""
    rows, cols = scene.camera.rows, scene.camera.cols
    kind = layout_kind(opts)
    corners, corner_clip, owner, src, pos, bary = _triangles(frame, kind, functions)
    offsets = np.cumsum([0] + [len(item.mesh.faces) for item in frame.items])
    if opts.visibility == "painter":  # all objects' triangles sorted together
        obj, face = painter_order(scene)
        item_of_object = {item.index: n for n, item in enumerate(frame.items)}
        order = offsets[[item_of_object[o] for o in obj]] + face
        rank_of_face = np.empty(len(owner), dtype=np.int64)
        rank_of_face[order] = np.arange(len(owner))
    else:
        rank_of_face = np.arange(len(owner))  # draw order: object by object
    keep = _facing_kept(frame, owner[src], pos, rows, cols)
    src, pos, bary = src[keep], pos[keep], bary[keep]
    pixel, sub, b = _resolve(scene, opts, pos, rank_of_face[src])
    if len(pixel) == 0:
        return None
    tri = src[sub]
    coeff, zc = _weights(
        b, pos[sub, :, 3], bary[sub], corner_clip[tri, :, 3], screen=opts.interpolation == "screen"
    )
    if frame.depth_from_window is not None:  # a parallel projection: zc from window z
        a, scale = frame.depth_from_window  # SPEC section 15, as output.glsl computes it
        z_ndc = pos[sub, :, 2] / pos[sub, :, 3]
        zc = a + scale * ((b * z_ndc).sum(axis=1) + 1.0) / 2.0  # window z, linear on screen
    return kind, corners, owner, offsets, tri, pixel, coeff, zc


Visibility = tuple[dict[str, np.ndarray], np.ndarray | None]


def _shadow_function(
    scene: Scene, frame: Frame, opts: RenderOptions
) -> Callable[[DrawItem, np.ndarray, np.ndarray], Visibility] | None:
    """SPEC section 14: (item, P, N) -> each light's visibility at the points, by the
    shadow maps or by ray casting, and (maps only) which points are ambiguous; None when
    no light casts."""
    if opts.shadows == "map" and frame.shadows is not None and frame.shadows.tiles:
        depth = shadow.depth_maps(frame)

        def by_map(item: DrawItem, P: np.ndarray, N: np.ndarray) -> Visibility:
            vis = shadow.map_visibility(scene, frame, depth, item, P, N)
            return vis, shadow.ambiguous_points(scene, frame, depth, item, P, N, vis)

        return by_map
    if opts.shadows == "exact" and any(light.cast_shadows for light in scene.lights):
        from .raycast import RayCaster

        caster = RayCaster(shadow.scene_triangles(frame))
        return lambda item, P, N: (
            shadow.exact_visibility(scene, item, P, N, caster.blocked),
            None,
        )
    return None


def _split(
    scene: Scene,
    frame: Frame,
    opts: RenderOptions,
    given: list[np.ndarray] | None,
    info: dict[str, Any],
    model: Any = None,
) -> list[np.ndarray]:
    """Per item, a (T,) bool mask of the faces the error budget shades with Phong, by
    the model's lighting (default: glshade's). ``given``: the Phong faces of every scene
    object, as Image.info['split'] lists them."""
    assert opts.max_error is not None
    if given is not None and len(given) != len(scene.items):
        raise ValueError(f"split: {len(given)} arrays for {len(scene.items)} objects")
    masks, worst = [], 0.0
    phong_faces = [np.zeros(0, dtype=np.int64) for _ in scene.items]
    for item in frame.items:
        mask = np.zeros(len(item.mesh.faces), dtype=bool)
        if given is not None:
            mask[np.asarray(given[item.index], dtype=np.int64)] = True
        else:
            functions = None if model is None else model.numpy_lighting
            error = gouraud_error(frame, item, opts, lighting=functions)
            mask = error > opts.max_error
            worst = max(worst, float(error[~mask].max(initial=0.0)))
        masks.append(mask)
        phong_faces[item.index] = np.flatnonzero(mask)
    n_phong = int(sum(m.sum() for m in masks))
    info["split"] = {
        "phong_faces": phong_faces,
        "triangles_phong": n_phong,
        "triangles_gouraud": scene.n_faces - n_phong,
        "estimated_max_error": worst,
    }
    return masks


def _by_shading(
    opts: RenderOptions,
    local: np.ndarray,
    phong_faces: list[np.ndarray] | None,
    n: int,
) -> list[tuple[str, np.ndarray]]:
    """(shading, fragments) pairs for object n, whose fragments' faces are ``local``: one
    shading, or the budget's split; fragments as positions in ``local``, in its order."""
    if phong_faces is None:
        return [(opts.shading, np.arange(len(local)))]
    phong = phong_faces[n][local].astype(bool)
    return [("gouraud", np.flatnonzero(~phong)), ("phong", np.flatnonzero(phong))]


def _shade(
    corner: dict[str, np.ndarray],
    item: DrawItem,
    light: dict[str, Any],
    opts: RenderOptions,
    kind: str,
    tri: np.ndarray,
    coeff: np.ndarray,
    lighting: Any = lighting,
    shadow: Callable[[np.ndarray, np.ndarray], Visibility] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Colours (P, 3) of one object's visible fragments, the normals shading used, and
    (with shadow maps) which fragments' shadows are ambiguous.

    corner: the object's (T, 3, k) attributes in world space; tri: (P,) its faces;
    coeff: (P, 3) each fragment's weights over its face's corners; lighting:
    glshade.lighting or a shading model's NumPy functions (model.numpy_lighting);
    shadow: (P, N) -> each light's visibility where it lights and which points are
    ambiguous (SPEC section 14).
    """
    uniform = {k: getattr(item.material, k) for k in ("ka", "kd", "ks")}
    lighting_point = "centroid" if "centroid" in corner else "position"
    textures = item.material.textures
    if textures:  # texture.glsl: factor times the bilinear sample at the fragment's uv
        uv = np.einsum("pi,pic->pc", coeff, corner["uv"][tri])
        distinct, slots = item.material.maps
        texels = [sample(t, uv) for t in distinct]  # each texture sampled once
        sampled = {k: uniform[k] * texels[slots[k]] for k in textures}

    def material(name: str) -> np.ndarray:
        """The coefficient of the visible fragments: sampled, interpolated or uniform."""
        if name in textures:
            return sampled[name]
        if name not in corner:
            return uniform[name]
        return np.einsum("pi,pic->pc", coeff, corner[name][tri])

    if opts.shading == "phong":  # phong.frag: interpolate, renormalise, light per fragment
        if lighting_point == "centroid":
            P = corner["centroid"][tri, 0]
        else:
            P = np.einsum("pi,pic->pc", coeff, corner["position"][tri])
        N = lighting.fragment_normal(np.einsum("pi,pic->pc", coeff, corner["normal"][tri]))
        unsure = None
        if shadow is not None:  # shadow.glsl's shadow_lights, where phong.frag lights
            vis, unsure = shadow(P, N)
            light = {**light, "visibility": vis}
        rgb = lighting.phong_light(
            P, N, material("ka"), material("kd"), material("ks"), **viewed(light, item, P)
        )
        return rgb, N, unsure
    # gouraud.vert: light each corner of the visible triangles, then interpolate (flat:
    # the corners agree, and the first one is the provoking vertex)
    faces, inverse = np.unique(tri, return_inverse=True)
    n_f = len(faces)
    P = corner[lighting_point][faces].reshape(n_f * 3, 3)
    N = lighting.safe_normalize(corner["normal"][faces].reshape(n_f * 3, 3))
    unsure = None
    if shadow is not None:  # at the vertices, where gouraud.vert lights
        vis, at_vertices = shadow(P, N)
        light = {**light, "visibility": vis}
        if at_vertices is not None:  # a fragment is unsure where any corner of it is
            unsure = np.asarray(at_vertices.reshape(n_f, 3)[inverse].any(axis=1))
    mats = [
        m if m.ndim == 1 else m.reshape(n_f * 3, 3)
        for m in (corner[k][faces] if k in corner else uniform[k] for k in ("ka", "kd", "ks"))
    ]
    v_normal = N.reshape(n_f, 3, 3)[inverse]
    normal = (
        lighting.safe_normalize(v_normal[:, 0])
        if kind == "flat"
        else lighting.safe_normalize(np.einsum("pi,pic->pc", coeff, v_normal))
    )

    def varying(per_vertex: np.ndarray) -> np.ndarray:
        """A Gouraud varying at the fragments: the provoking vertex's when flat."""
        v = per_vertex.reshape(n_f, 3, 3)[inverse]
        return v[:, 0] if kind == "flat" else np.einsum("pi,pic->pc", coeff, v)

    if not textures:
        return varying(lighting.phong_light(P, N, *mats, **viewed(light, item, P))), normal, unsure
    # SPEC section 9: each term's light sum per vertex (a textured term's coefficient is 1
    # there), interpolated, times the textured coefficients per fragment
    color = np.zeros((len(tri), 3))
    for term, name in zip(("ambient", "diffuse", "specular"), ("ka", "kd", "ks"), strict=True):
        coefficients = [
            np.ones(3) if k == name and k in textures else m
            for k, m in zip(("ka", "kd", "ks"), mats, strict=True)
        ]
        args = {**viewed(light, item, P), "terms": set(light["terms"]) & {term}}
        term_sum = varying(lighting.phong_light(P, N, *coefficients, **args))
        color += material(name) * term_sum if name in textures else term_sum
    return color, normal, unsure


def as_rendered(image: Image) -> dict[str, Any]:
    """The RenderOptions fields that make ``render_reference`` render what a GPU Image
    rendered, where the GPU renderer chose (``Image.info``): ``max_error`` None where its
    cost model chose plain shading over the error budget's split (``info['budget']``).

    Parameters
    ----------
    image : Image
        A GPU renderer's.

    Returns
    -------
    dict
        Keyword arguments for ``render_reference``, on top of the same options.

    Examples
    --------
    >>> grey = Image(np.zeros((1, 1, 3), np.float32), np.ones((1, 1), bool),
    ...              np.ones((1, 1), np.float32), info={"budget": "phong"})
    >>> as_rendered(grey)
    {'max_error': None}
    """
    budget = image.info.get("budget")
    return {"max_error": None} if budget is not None and budget != "split" else {}


def _image(
    color: np.ndarray,
    depth: np.ndarray,
    rows: int,
    cols: int,
    info: dict[str, Any],
    extras: dict[str, np.ndarray],
) -> Image:
    depth = depth.reshape(rows, cols)
    if "shadow_ambiguous" in extras:  # SPEC section 14: ambiguous_points, per pixel
        info["shadow_ambiguous"] = extras["shadow_ambiguous"].reshape(rows, cols)
    object_id = extras.get("object_id")
    normals = extras.get("normals")
    return Image(
        color=color.reshape(rows, cols, 3),
        mask=depth > 0,
        depth=depth,
        info=info,
        object_id=None if object_id is None else object_id.reshape(rows, cols),
        normals=None if normals is None else normals.reshape(rows, cols, 3),
    )


class ReferenceRenderer:
    """The CPU reference as a back end (``glshade.backends``, ``"reference"``):
    ``render_reference`` behind the methods a Renderer has.

    Examples
    --------
    >>> from glshade.demo import demo_scene
    >>> ReferenceRenderer().render_uint8(demo_scene(12, 16)).shape
    (12, 16, 3)
    """

    name = "reference"

    def render(
        self,
        scene: Scene,
        options: RenderOptions | None = None,
        *,
        split: list[np.ndarray] | None = None,
        model: Any = None,
        **kwargs: Unpack[RenderKwargs],
    ) -> Image:
        """``render_reference(scene, options, split=split, model=model, **kwargs)``.

        Parameters
        ----------
        scene : Scene
        options : RenderOptions, optional
        split : list of (k,) int arrays, optional
            As ``render_reference``'s.
        model : ShadingModel, optional
            The user's lighting.
        **kwargs
            RenderOptions fields.

        Returns
        -------
        Image
        """
        return render_reference(scene, options, split=split, model=model, **kwargs)

    def coverage_masks(
        self,
        scene: Scene,
        indices: Sequence[int],
        options: RenderOptions | None = None,
        **kwargs: Unpack[RenderKwargs],
    ) -> list[np.ndarray] | None:
        """The masks of objects ``indices`` of ``scene``, each exactly the ``mask`` of a
        render of that object alone with these options: its rasterised and resolved
        fragments (``_fragments``), not shaded.

        Parameters
        ----------
        scene : Scene
        indices : sequence of int
            Objects of ``scene``.
        options : RenderOptions, optional
            Updated by the keyword arguments.
        **kwargs
            RenderOptions fields, as ``render`` takes them.

        Returns
        -------
        list of (M, N) bool, or None
            One new array per index; None where the renders are not the rasteriser's:
            the seed preset (its own scanline fill, SPEC section 6) or a distorted camera
            (remapped, SPEC section 16).

        Raises
        ------
        ValueError
            Naming the argument: a bad option, an index out of range, samples > 1.
        """
        if not isinstance(scene, Scene):
            raise ValueError("scene: expected a glshade.Scene")
        opts = make_options(options, **kwargs)
        indices = object_indices(indices, len(scene.items))
        if opts.samples != 1:
            raise ValueError(f"samples: the CPU reference renders one sample, got {opts.samples}")
        if opts.preset == "seed" or scene.camera.dist is not None:
            return None
        rows, cols = scene.camera.rows, scene.camera.cols
        masks = []
        for k in indices:
            alone = scene.replace(objects=[scene.items[k]])
            frame = prepare_frame(alone, opts)
            depth = np.zeros(rows * cols, dtype=np.float32)  # as render_reference's
            fragments = _fragments(alone, opts, frame) if frame.items else None
            if fragments is not None:
                depth[fragments[5]] = fragments[7]  # zc at each covered pixel
            masks.append((depth > 0).reshape(rows, cols))
        return masks

    def render_uint8(
        self, scene: Scene, options: RenderOptions | None = None, **kwargs: Unpack[RenderKwargs]
    ) -> np.ndarray:
        """The colour of ``render`` in 8 bits (SPEC section 4's rounding).

        Parameters
        ----------
        scene : Scene
        options : RenderOptions, optional
        **kwargs
            RenderOptions fields.

        Returns
        -------
        numpy.ndarray
            (M, N, 3) uint8.
        """
        return self.render(scene, options, **kwargs).to_uint8()

    def release(self) -> None:
        """Nothing to free: the reference holds no context."""

    def limits(self) -> dict[str, Any]:
        """What the reference cannot do: it renders one sample a pixel.

        Returns
        -------
        dict of str to Any
        """
        return {"max_samples": 1}

    def __enter__(self) -> ReferenceRenderer:
        return self

    def __exit__(self, *args: Any) -> None:
        self.release()
