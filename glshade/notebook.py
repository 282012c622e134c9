"""Notebook helpers: ``show`` puts images in a labelled grid, ``probe`` prints the lighting
equation at one pixel, from the CPU reference (the debugger a student needs).

    glshade.show(gouraud, phong, diff=True)       # the two, and their |difference|
    glshade.probe(scene, 120, 200, shading="phong")
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import lighting
from .image import Image, encode_png, write_png
from .scene import RenderOptions, Scene, make_options

__all__ = ["Figure", "Probe", "probe", "show"]


@dataclass(frozen=True, eq=False)
class Figure:
    """A grid of images with labels; shown by notebooks (``_repr_png_``).

    Parameters
    ----------
    pixels : (H, W, 3) uint8
        The grid, rows top to bottom.
    """

    pixels: np.ndarray  # (H, W, 3) uint8

    def _repr_png_(self) -> bytes:
        return encode_png(self.pixels)

    def save(self, path: str | Path) -> Path:
        """Write the grid as a PNG file, atomically.

        Parameters
        ----------
        path : str or pathlib.Path
            The file; its folder is made when missing.

        Returns
        -------
        pathlib.Path
            ``path``.
        """
        return write_png(path, self.pixels)


def _label(image: Image, i: int) -> str:
    opts = image.info.get("options")
    where = image.info.get("backend", "")
    if isinstance(opts, RenderOptions):
        return f"{opts.shading} ({where})" if where else opts.shading
    return f"image {i}"


def show(
    *images: Image,
    diff: bool = False,
    labels: Sequence[str] | None = None,
    cell: int = 256,
    columns: int = 4,
) -> Figure:
    """A labelled grid of ``images``, to show in a notebook or save.

    Parameters
    ----------
    *images : Image
        One or more renders; each is shown as its 8-bit colour, scaled down to fit a
        cell (nearest neighbour) and centred in it.
    diff : bool
        Also each later image's |difference| from the first, as a heat-map (black 0,
        yellow the largest; cyan where coverage differs), labelled with its maximum.
    labels : sequence of str, optional
        One per image (default: the shading and backend from ``Image.info``, else
        ``image i``).
    cell : int
        A cell's width and image height in pixels (a 22-pixel label goes above).
    columns : int
        Cells a row at most.

    Returns
    -------
    Figure

    Raises
    ------
    ValueError
        No images, one that is not a glshade.Image, or ``labels`` of another length.

    Examples
    --------
    >>> import numpy as np
    >>> grey = Image(np.full((8, 8, 3), 0.5, np.float32), np.ones((8, 8), bool),
    ...              np.ones((8, 8), np.float32))
    >>> show(grey, grey, diff=True, cell=64).pixels.shape
    (86, 192, 3)
    """
    from PIL import Image as PILImage
    from PIL import ImageDraw, ImageFont

    from .compare import heatmap

    if not images or not all(isinstance(im, Image) for im in images):
        raise ValueError("images: expected one or more glshade.Image")
    if labels is not None and len(labels) != len(images):
        raise ValueError(f"labels: expected {len(images)}, got {len(labels)}")
    names = list(labels) if labels is not None else [_label(im, i) for i, im in enumerate(images)]
    tiles = [im.to_uint8() for im in images]
    if diff:
        for im, name in zip(images[1:], names[1:], strict=True):
            d = np.abs(im.color.astype(np.float64) - images[0].color).max(axis=2)
            top = (
                float(d[im.mask & images[0].mask].max()) if (im.mask & images[0].mask).any() else 0
            )
            tiles.append(heatmap(im, images[0]))
            names.append(f"|{name} - {names[0]}| max {top:.3g}")
    label_h = 22
    cols = min(columns, len(tiles))
    rows = -(-len(tiles) // cols)
    grid = PILImage.new("RGB", (cols * cell, rows * (cell + label_h)), "white")
    draw = ImageDraw.Draw(grid)
    font = ImageFont.load_default()
    for k, (tile, name) in enumerate(zip(tiles, names, strict=True)):
        picture = PILImage.fromarray(tile)
        picture.thumbnail((cell, cell), PILImage.Resampling.NEAREST)
        x, y = (k % cols) * cell, (k // cols) * (cell + label_h)
        grid.paste(picture, (x + (cell - picture.width) // 2, y + label_h))
        draw.text((x + 4, y + 5), name, fill="black", font=font)
    return Figure(np.asarray(grid))


@dataclass
class Probe:
    """The lighting equation's pieces at one pixel (SPEC section 4), ``probe``'s result.

    Vectors are in world space relative to the scene origin, as the shaders see it;
    ``str(probe)`` prints them. The pieces are None where the pixel is not covered.

    Attributes
    ----------
    row, col : int
        The pixel, row 0 at the top.
    covered : bool
        Whether a surface covers the pixel.
    color : (3,) float
        The reference's colour of the pixel (the background where not covered).
    P : (3,) float or None
        The lighting point, world space.
    N : (3,) float or None
        The unit normal there.
    V : (3,) float or None
        The unit direction to the camera.
    L, R : (L, 3) float or None
        Per point light i: the unit direction to it, L[i], and its mirror about N,
        R[i] = 2 (N.L[i]) N - L[i].
    n_dot_l, r_dot_v : (L,) float or None
        N.L[i] and R[i].V.
    terms : dict of str to (3,) float
        Each term the options ask for (``"ambient"``, ``"diffuse"``, ``"specular"``) at
        the pixel, from every light: they add up to Phong's colour there. ``L`` and the
        vectors after it are the point lights' only.
    shading : str
        The shading asked for; for flat and Gouraud the pixel's colour comes from its
        vertices, while the pieces are the equation at the pixel as Phong shading lights
        it.
    model : str or None
        The name of the ShadingModel probed (``probe(model=)``), else None.
    model_color : (3,) float or None
        The model's GLSL's colour of the pixel, rendered on the GPU in the shading asked
        for: beside ``color``, the NumPy reference's.
    model_terms : dict of str to (3,) float
        The model's GLSL's terms at the pixel, each rendered alone on the GPU with Phong
        shading: beside ``terms``.
    visibility : dict of str to (L,) float or None
        With shadows (SPEC section 14): per light kind (``"point"``, ``"directional"``,
        ``"spot"``), each light's visibility at the pixel's point, by which ``terms``
        are shadowed; None without shadows.
    """

    row: int
    col: int
    covered: bool
    color: np.ndarray  # the rendered pixel
    P: np.ndarray | None = None
    N: np.ndarray | None = None
    V: np.ndarray | None = None
    L: np.ndarray | None = None
    R: np.ndarray | None = None
    n_dot_l: np.ndarray | None = None
    r_dot_v: np.ndarray | None = None
    terms: dict[str, np.ndarray] = field(default_factory=dict)
    shading: str = "phong"
    model: str | None = None
    model_color: np.ndarray | None = None
    model_terms: dict[str, np.ndarray] = field(default_factory=dict)
    visibility: dict[str, np.ndarray] | None = None

    def __repr__(self) -> str:
        """The table ``str`` gives: a notebook cell that ends in ``probe(...)`` shows it."""
        return str(self)

    def __str__(self) -> str:
        def v(a: Any) -> str:
            return "(" + ", ".join(f"{x: .4f}" for x in np.atleast_1d(a)) + ")"

        head = f"pixel (row {self.row}, col {self.col})"
        if not self.covered:
            return f"{head}: background {v(self.color)}"
        lines = [
            f"{head}, {self.shading} shading: colour {v(self.color)}",
            f"  P (lighting point) {v(self.P)}",
            f"  N (unit normal)    {v(self.N)}",
            f"  V (to the camera)  {v(self.V)}",
        ]
        assert self.L is not None and self.R is not None
        assert self.n_dot_l is not None and self.r_dot_v is not None
        for i in range(len(self.L)):
            gate = "lit" if self.n_dot_l[i] > lighting.EPS_COS else "behind: [N.L > 0] = 0"
            lines += [
                f"  light {i}: L {v(self.L[i])}  R {v(self.R[i])}",
                f"           N.L {self.n_dot_l[i]: .5f} ({gate})  R.V {self.r_dot_v[i]: .5f}",
            ]
        for kind, vis in (self.visibility or {}).items():
            shown = ", ".join(f"{x:.3f}" for x in vis)
            lines.append(f"  visibility of the {kind} lights (1: lit, 0: shadowed): {shown}")
        for name, value in self.terms.items():
            lines.append(f"  {name:<9} {v(value)}")
        if self.model_color is not None:
            lines.append(f"  yours ({self.model}, its GLSL on the GPU), beside the reference:")
            lines.append(f"    colour    {v(self.model_color)}  reference {v(self.color)}")
            for name, value in self.model_terms.items():
                lines.append(f"    {name:<9} {v(value)}  reference {v(self.terms[name])}")
        if self.shading != "phong":
            lines.append(
                f"  ({self.shading} shading: the pixel's colour comes from its vertices; the "
                "terms above are the equation at the pixel, as Phong shading lights it)"
            )
        return "\n".join(lines)


def _probe_model(
    result: Probe, scene: Scene, opts: RenderOptions, model: Any, renderer: Any
) -> None:
    """Fill ``result``'s model fields from the model's GLSL on a GL renderer."""
    from .backends import make_gl

    gl = make_gl() if renderer is None else renderer
    try:
        at = (result.row, result.col)
        result.model = getattr(model, "name", None) or "model"
        result.model_color = gl.render(scene, opts, model=model).color[at]
        for term in result.terms:
            alone = make_options(opts, shading="phong", terms=term)
            result.model_terms[term] = gl.render(scene, alone, model=model).color[at]
    finally:
        if renderer is None:
            gl.release()


def probe(
    scene: Scene,
    row: int,
    col: int,
    options: RenderOptions | None = None,
    *,
    model: Any = None,
    renderer: Any = None,
    echo: bool = False,
    quiet: bool | None = None,
    **kwargs: Any,
) -> Probe:
    """The lighting at pixel (row, col) of the reference render: the lighting point P, N,
    L, V, R, N.L, R.V and each term (printed only with ``echo``); with a ``model``, also
    its GLSL's colour and terms there, rendered on the GPU, beside the reference's.

    A Probe shows itself as that table (its repr), so a notebook cell that ends in
    ``glshade.probe(...)`` displays it once; printing by default showed it twice there,
    and printed into logs and scripts that only wanted the numbers.

    The point and normal are those the reference interpolates for Phong shading there
    (captured from its call of the lighting, so they are exactly what it uses).

    Parameters
    ----------
    scene : Scene
    row, col : int
        The pixel, row 0 at the top.
    options : RenderOptions, optional
        Updated by the keyword arguments.
    model : ShadingModel, optional
        Whose NumPy functions replace glshade.lighting's in the reference, and whose GLSL
        gives ``model_color`` and ``model_terms`` (the student's own values).
    renderer : Renderer, optional
        The GL renderer the model's GLSL runs on (default: one made for the call).
    echo : bool
        Also print the table.
    quiet : bool, optional
        The old switch, kept for old code: ``quiet=False`` is ``echo=True``.
    **kwargs
        RenderOptions fields (shading, terms, preset, attenuation, ...).

    Returns
    -------
    Probe

    Raises
    ------
    ValueError
        A row or column that is not an integer inside the image; a bad option (the
        message names it).

    Examples
    --------
    >>> from glshade.demo import demo_scene
    >>> p = probe(demo_scene(24, 32), 12, 16, quiet=True)
    >>> p.covered, sorted(p.terms), p.L.shape
    (True, ['ambient', 'diffuse', 'specular'], (1, 3))
    """
    from .model import NumpyLighting
    from .prepare import prepare_frame
    from .reference import render_reference

    opts = make_options(options, **kwargs)
    rows, cols = scene.camera.rows, scene.camera.cols
    for name, value, top in (("row", row, rows), ("col", col, cols)):
        if not isinstance(value, int | np.integer) or not 0 <= value < top:
            raise ValueError(f"{name}: expected an integer in [0, {top}), got {value!r}")
    image = render_reference(scene, opts, model=model)
    result = Probe(
        row, col, bool(image.mask[row, col]), image.color[row, col], shading=opts.shading
    )
    if result.covered:
        calls: list[dict[str, Any]] = []  # one per object with visible fragments, in order
        base = model.numpy_lighting if model is not None else NumpyLighting()

        class Capture(NumpyLighting):
            def phong_light(self, P: Any, N: Any, ka: Any, kd: Any, ks: Any, **kw: Any) -> Any:
                calls.append(dict(P=P, N=N, ka=ka, kd=kd, ks=ks, **kw))
                return base.phong_light(P, N, ka, kd, ks, **kw)

        class Capturing:
            numpy_lighting = Capture(getattr(base, "overrides", None))

        phong = dataclasses.replace(opts, shading="phong", outputs=frozenset({"object_id"}))
        ids = render_reference(scene, phong, model=Capturing()).object_id
        assert ids is not None
        flat_ids = ids.ravel()
        p = row * cols + col
        call = calls[int(np.searchsorted(np.unique(flat_ids[flat_ids >= 0]), flat_ids[p]))]
        k = int((flat_ids[:p] == flat_ids[p]).sum())  # an object's fragments: pixel order

        def at(name: str) -> np.ndarray:
            a = np.asarray(call[name], dtype=np.float64)
            return a[k] if a.ndim == 2 else a

        P, N = at("P"), at("N")
        C = at("C")  # per point under an orthographic camera (SPEC section 15)
        Ia = np.asarray(call["Ia"], dtype=np.float64)
        S, I0 = (np.asarray(call[k], dtype=np.float64).reshape(-1, 3) for k in ("S", "I0"))
        to_light = S - P
        d = np.linalg.norm(to_light, axis=1, keepdims=True)
        L = np.where(d > 0, to_light / np.where(d > 0, d, 1.0), 0.0)
        V = lighting.safe_normalize(C - P)
        n_dot_l = L @ N
        R = 2.0 * n_dot_l[:, None] * N - L
        light = dict(
            attenuation=call.get("attenuation"), eps=call.get("eps", lighting.EPS_DISTANCE)
        )
        # the renderers light each object relative to its own centre: the point is
        # reported in world space
        item = prepare_frame(scene, phong).item_of(int(flat_ids[p]))
        assert item is not None
        world_P = P + (scene.camera.position - item.camera_position)
        result.P, result.N, result.V, result.L, result.R = world_P, N, V, L, R
        result.n_dot_l, result.r_dot_v = n_dot_l, R @ V
        terms = {
            "ambient": base.ambient_light(at("ka"), Ia),
            "diffuse": base.diffuse_light(P, N, at("kd"), S, I0, **light),
            "specular": base.specular_light(
                P, N, C, at("ks"), call["ncoeff"], S, I0, blinn=call.get("blinn", False), **light
            ),
        }
        casters: dict[str, Any] = {
            k: np.asarray(v, dtype=np.float64)
            for k, v in call.items()
            if k.startswith(("directional_", "spot_"))
        }
        if "visibility" in call:  # SPEC section 14: each light's share times its visibility
            vis = {
                kind: np.asarray(a, dtype=np.float64)[k] for kind, a in call["visibility"].items()
            }
            result.visibility = vis
            for term in ("diffuse", "specular"):
                terms[term] = base.phong_light(
                    P, N, at("ka"), at("kd"), at("ks"), Ia=Ia, C=C, ncoeff=call["ncoeff"],
                    S=S, I0=I0, terms=(term,), blinn=call.get("blinn", False), visibility=vis,
                    **light, **casters,
                )  # fmt: skip
        elif any(len(v) for v in casters.values()):  # the sun's and the spot lights' share
            for term in ("diffuse", "specular"):
                terms[term] = terms[term] + lighting.phong_light(
                    P, N, at("ka"), at("kd"), at("ks"), Ia=Ia, C=C, ncoeff=call["ncoeff"],
                    S=lighting.NO_LIGHTS, I0=lighting.NO_LIGHTS, terms=(term,),
                    blinn=call.get("blinn", False), **light, **casters,
                )  # fmt: skip
        result.terms = {t: terms[t] for t in ("ambient", "diffuse", "specular") if t in opts.terms}
        if model is not None:
            _probe_model(result, scene, opts, model, renderer)
    if echo or quiet is False:
        print(result)
    return result
