"""The GPU renderer of ``preset="seed"``: the seed's own program (SPEC section 6).

The program fills each triangle by scanlines that run along image columns, with span
ends rounded from incrementally summed crossings; GL's rasteriser has no such rule. So
each triangle is drawn as two quads that hold every pixel it may write (seed.vert), in
the painter's order with no depth test (GL keeps the order of a draw's primitives), and
seed.frag decides coverage and interpolation by the program's rule (see its header for
what is exact).
The program's input (snapped corners, painter's order, slopes, per-corner values) is
``glshade.seed.prepare_seed``'s, shared with the CPU reference; it travels in two tables
(textures), fetched by the instance's triangle index.
"""

from __future__ import annotations

import time
import weakref
from typing import TYPE_CHECKING, Any

import moderngl
import numpy as np

from ..image import Image
from ..scene import RenderOptions, Scene
from ..seed import SeedFrame, prepare_seed
from .program import assemble

if TYPE_CHECKING:
    from .renderer import Renderer

TABLE_WIDTH = 1024  # texels per row of the tables
_STATE: weakref.WeakKeyDictionary[Renderer, _SeedGL] = weakref.WeakKeyDictionary()


def has_fp64(ctx: moderngl.Context) -> bool:
    """Whether the context's GLSL has doubles (GL 4.0 or GL_ARB_gpu_shader_fp64).

    Parameters
    ----------
    ctx : moderngl.Context

    Returns
    -------
    bool
    """
    return ctx.version_code >= 400 or "GL_ARB_gpu_shader_fp64" in ctx.extensions


EDGES = ((0, 1), (0, 2), (1, 2))  # the program's edges 1-2, 1-3, 2-3 (sorted corners)


def slope_exact(frame: SeedFrame, slopes: np.ndarray) -> np.ndarray:
    """(T,) int: bit e set where edge e's (1-2, 1-3, 2-3) float64 sums are exact, so that
    the program lands exactly on a tie and rounds it up: its slope dx/dy has a
    power-of-two denominator and the program's ``1 / (dy / dx)`` is exactly it (every
    partial sum is then exact: corners are small integers).

    Parameters
    ----------
    frame : SeedFrame
    slopes : (T, 3) float
        The program's slopes of the three edges (``program_slopes``).

    Returns
    -------
    numpy.ndarray
        (T,) int64 bit masks.
    """
    bits = np.zeros(frame.n_triangles, dtype=np.int64)
    for e, (a, b) in enumerate(EDGES):
        dy = frame.y[:, b] - frame.y[:, a]
        dx = frame.x[:, b] - frame.x[:, a]
        g = np.gcd(dx, dy)
        den = dy // np.where(g == 0, 1, g)
        power_of_two = (den > 0) & ((den & (den - 1)) == 0)  # flat edges: never
        with np.errstate(divide="ignore", invalid="ignore"):
            exact = power_of_two & (slopes[:, e] == dx / np.where(dy == 0, 1, dy))
        bits |= np.where(exact, 1 << e, 0)
    return bits


def program_slopes(frame: SeedFrame) -> np.ndarray:
    """(T, 3) float64: the program's slopes, ``1 / ((ya - yb) / (xa - xb))``, of edges
    1-2, 1-3, 2-3 (infinite or NaN on flat edges, which are never summed).

    Parameters
    ----------
    frame : SeedFrame

    Returns
    -------
    numpy.ndarray
    """
    y, x = frame.y.astype(np.float64), frame.x.astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.stack(
            [1.0 / ((y[:, a] - y[:, b]) / (x[:, a] - x[:, b])) for a, b in EDGES],
            axis=1,
        )


def tables(frame: SeedFrame) -> tuple[np.ndarray, np.ndarray]:
    """seed_common.glsl's tables.

    Parameters
    ----------
    frame : SeedFrame

    Returns
    -------
    ints, values : numpy.ndarray
        (4T, 4) int32 and (14T, 4) float32 texels.
    """
    n = frame.n_triangles
    ints = np.zeros((n, 4, 4), dtype=np.int32)
    ints[:, 0, :3] = frame.y
    slopes = program_slopes(frame)  # the program's, once: tie exactness and the shader
    ints[:, 0, 3] = slope_exact(frame, slopes)
    ints[:, 1, :3] = frame.x
    halves = np.ascontiguousarray(slopes).view(np.int32).reshape(n, 6)
    ints[:, 2, :] = halves[:, :4]  # (low, high) of edges 1-2 and 1-3 (little-endian)
    ints[:, 3, :2] = halves[:, 4:]
    values = np.zeros((n, 14, 4), dtype=np.float32)
    values[:, :12, :3] = frame.values.reshape(n, 12, 3)  # corner k, value j at 4k + j
    values[:, 12, :3] = frame.centroid
    values[:, 12, 3] = frame.ncoeff
    values[:, 13, 0] = frame.depth
    return ints.reshape(-1, 4), values.reshape(-1, 4)


class _SeedGL:
    """One renderer's programs (by shading and lights) and framebuffers (by size)."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.fp64 = has_fp64(ctx)
        self.programs: dict[tuple[str, int], moderngl.Program] = {}
        self.targets: dict[tuple[int, int], moderngl.Framebuffer] = {}
        self.max_rows = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
        self._scratch = np.empty((0, 0, 4), dtype=np.float32)

    def program(self, shading: str, n_lights: int) -> moderngl.Program:
        key = (shading, n_lights)
        if key not in self.programs:
            defines = {
                "SHADING_PHONG": shading == "phong",
                "N_LIGHTS": n_lights,
                "TABLE_WIDTH": TABLE_WIDTH,
                "SEED_FP64": self.fp64,
            }
            self.programs[key] = self.ctx.program(
                vertex_shader=assemble("seed.vert", defines),
                fragment_shader=assemble("seed.frag", defines),
            )
        return self.programs[key]

    def target(self, rows: int, cols: int) -> moderngl.Framebuffer:
        if (rows, cols) not in self.targets:
            color = self.ctx.texture((cols, rows), 4, dtype="f4")
            self.targets[rows, cols] = self.ctx.framebuffer(color_attachments=[color])
        return self.targets[rows, cols]

    def scratch(self, rows: int, cols: int) -> np.ndarray:
        """The (rows, cols, 4) float32 array a frame of this size is read into (GL's
        row order), kept (the last size's only)."""
        if self._scratch.shape[:2] != (rows, cols):
            self._scratch = np.empty((rows, cols, 4), dtype=np.float32)
        return self._scratch

    def table(self, texels: np.ndarray, dtype: str) -> moderngl.Texture:
        height = max(1, -(-len(texels) // TABLE_WIDTH))
        if height > self.max_rows:
            raise ValueError(
                f"scene: {len(texels)} texels of preset 'seed' tables exceed this "
                f"context's {self.max_rows} rows of {TABLE_WIDTH}"
            )
        padded = np.zeros((height * TABLE_WIDTH, 4), dtype=texels.dtype)
        padded[: len(texels)] = texels
        texture = self.ctx.texture((TABLE_WIDTH, height), 4, padded.tobytes(), dtype=dtype)
        texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        return texture


def release(renderer: Renderer) -> None:
    """Free the programs and framebuffers ``render_seed`` kept for ``renderer`` (on a
    caller's context, which outlives the renderer); nothing if it kept none.

    Parameters
    ----------
    renderer : Renderer
    """
    state = _STATE.pop(renderer, None)
    if state is None:
        return
    for program in state.programs.values():
        program.release()
    for fbo in state.targets.values():
        attachments = list(fbo.color_attachments)
        fbo.release()
        for attachment in attachments:
            attachment.release()


def _write(program: moderngl.Program, name: str, value: Any, dtype: str = "f4") -> None:
    if name in program:
        uniform = program[name]
        assert isinstance(uniform, moderngl.Uniform), name
        uniform.write(np.asarray(value, dtype=dtype).tobytes())


def render_seed(
    renderer: Renderer,
    scene: Scene,
    opts: RenderOptions,
    out: Image | None = None,
    model: Any = None,
) -> Image:
    """Render ``scene`` as the seed's program does, on ``renderer``'s context.

    Parameters
    ----------
    renderer : Renderer
    scene : Scene
    opts : RenderOptions
        preset 'seed'.
    out : Image, optional
        An Image of this renderer, of the same size, to render into (Renderer.render).
    model : None
        The program has its own lighting: a ShadingModel is refused.

    Returns
    -------
    Image
        As the CPU reference's (glshade.reference.seedscan.render_seed): colour float32
        unclamped, mask, depth the mean camera depth of the triangle seen.

    Raises
    ------
    ValueError
        A model, an ``out`` of another size, what ``prepare_seed`` refuses.
    """
    from .renderer import _out_arrays

    t0 = time.perf_counter()
    if model is not None:
        raise ValueError("model: preset 'seed' is the seed's program, with its own lighting")
    arrays = _out_arrays(out, scene, ())
    state = _STATE.get(renderer)
    if state is None:
        state = _STATE[renderer] = _SeedGL(renderer.ctx)
    ctx = renderer.ctx
    frame = prepare_seed(scene, opts)
    rows, cols = frame.rows, frame.cols
    fbo = state.target(rows, cols)
    fbo.use()
    ctx.viewport = (0, 0, cols, rows)
    ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
    r, g, b = (float(c) for c in frame.bC)
    fbo.clear(r, g, b, 0.0)  # alpha 0: not covered
    made: list[Any] = []
    if frame.n_triangles:
        program = state.program(opts.shading, len(frame.S))
        ints, values = tables(frame)
        int_table, value_table = state.table(ints, "i4"), state.table(values, "f4")
        made += [int_table, value_table]
        int_table.use(location=0)
        value_table.use(location=1)
        _write(program, "u_ints", 0, "i4")
        _write(program, "u_values", 1, "i4")
        _write(program, "u_size", (cols, rows))
        _write(program, "u_rows", rows, "i4")
        _write(program, "u_Ia", frame.Ia)
        _write(program, "u_camera_position", frame.C)
        _write(program, "u_S", frame.S)
        _write(program, "u_I0", frame.I0)
        vao = ctx.vertex_array(program, [])
        made.append(vao)
        vao.render(moderngl.TRIANGLES, vertices=12 * frame.n_triangles)  # two quads each
    raw = state.scratch(rows, cols)
    fbo.read_into(raw, components=4, dtype="f4")
    for obj in made:
        obj.release()
    error = ctx.error
    if error != "GL_NO_ERROR":
        raise RuntimeError(f"OpenGL error after rendering: {error}")
    whole = (0, 0, cols, rows)  # flipped into C-contiguous arrays, row 0 at the top
    color, _ = renderer._place(raw, slice(0, 3), arrays["color"], frame.bC.astype("f4"), whole)
    depth, _ = renderer._place(raw, slice(3, 4), arrays["depth"], np.zeros(1, "f4"), whole)
    info = {
        "backend": renderer.name,
        "platform": renderer.platform,
        "options": opts,
        "objects": len(scene.items),
        "seed": {"fp64_ties": state.fp64},
        "seconds": time.perf_counter() - t0,
    }
    if out is not None:
        np.greater(depth, 0.0, out=out.mask)
        out.info.clear()
        out.info.update(info)
        for name in ("object_id", "normals"):
            object.__setattr__(out, name, None)
        return out
    return Image(color=color, mask=depth > 0.0, depth=depth, info=info)
