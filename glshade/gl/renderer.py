"""The GPU renderer: one headless context, mesh buffers kept across frames.

Per frame only uniforms change (camera, lights, material scalars); the painter's
algorithm also rewrites the index buffer in its new order. Scene preparation (normals,
matrices, the scene origin) is NumPy float64; the GPU sees positions relative to the
mesh's centre, so coordinates far from the world origin lose nothing.
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import itertools
import time
import warnings
import weakref
from collections import OrderedDict
from collections.abc import Callable, Hashable, Sequence
from typing import Any, NamedTuple, Unpack

import moderngl
import numpy as np

from .._validate import object_indices
from ..distortion import render_distorted
from ..image import Image, to_uint8
from ..prepare import (
    DrawItem,
    Frame,
    gouraud_error,
    layout_kind,
    mesh_normals,
    origin_and_scale,
    painter_order,
    painter_runs,
    prepare_frame,
    screen_box,
    vertex_attributes,
)
from ..scene import (
    OUTPUTS,
    Material,
    Mesh,
    RenderKwargs,
    RenderOptions,
    Scene,
    Texture,
    make_options,
)
from ..shadows import CLEAR_DEPTH, tile_count
from . import coverage, seed
from .binding import (
    SHADOW_UNIT,
    atlas_origins,
    attribute_name,
    frame_uniforms,
    item_shadow_uniforms,
    item_uniforms,
    shadow_tile_uniforms,
)
from .caller import image_texture, keeps_caller_state, set_clip_control, write_framebuffer
from .context import adopt_context, create_context, platform_of
from .instancing import (
    COMMAND_WORDS,
    FIXED_TEXELS,
    FRAGMENT_FETCHES,
    INSTANCE_UNIT,
    VARYINGS,
    MeshPool,
    commands,
    draw_commands,
    fetches,
    frame_instanceable,
    instance_table,
    item_instanceable,
    runs,
)
from .program import TABLE_WIDTH, ProgramCache, ProgramKey, object_program_keys, program_key
from .rawgl import GL_COLOR, GL_SCISSOR_TEST, FloatDepthBuffer, RawGL

QUERIES_KEPT = 16  # occlusion queries kept, one per recent (size, objects) of a frame
# meshes kept beyond those of the last frame: at least MESH_CACHE_SIZE of them, and more
# while all their buffers come to at most MESH_CACHE_BYTES (a crowd of distinct meshes
# seen in turn with another scene is not uploaded again each time); older ones released
MESH_CACHE_SIZE = 8
MESH_CACHE_BYTES = 256 << 20
ESTIMATES_KEPT = 4  # per mesh: the estimate objects of its most recently used programs
POOLS_KEPT = 2  # crowds' shared mesh buffers (glshade.gl.instancing.MeshPool) kept
_EXTRA = {"object_id": (1, "i4"), "normals": (4, "f4")}  # components and dtype per output


def _vertex_format(names: list[str], program: moderngl.Program) -> str:
    """moderngl's format of a vertex buffer of these GLSL attributes (vertex_attributes'
    k: 2 floats for in_uv, 3 for the others), skipping those the program does not use."""
    width = {n: 2 if n == attribute_name("uv") else 3 for n in names}
    return " ".join(f"{width[n]}f" if n in program else f"{width[n]}x4" for n in names)


def _uniform(program: moderngl.Program, name: str) -> moderngl.Uniform:
    uniform = program[name]
    assert isinstance(uniform, moderngl.Uniform), name
    return uniform


def _table_size(n: int) -> tuple[int, int]:
    """(width, height) of a table of n texels, TABLE_WIDTH a row (at least one row)."""
    return TABLE_WIDTH, max(1, -(-n // TABLE_WIDTH))


def _table(
    ctx: moderngl.Context, rows: np.ndarray | None, n: int | None = None
) -> tuple[moderngl.Buffer | None, moderngl.Texture]:
    """An (n, 3) array as estimate.frag's table: a TABLE_WIDTH-wide texture whose texel i
    is row i, nearest-sampled, int32 for integer rows and float32 otherwise; rows None:
    an empty float table of n rows and a buffer that fills it whole (Texture.write from
    it copies on the GPU)."""
    n = len(rows) if rows is not None else n
    assert n is not None
    size = _table_size(n)
    integer = rows is not None and rows.dtype.kind in "iu"
    texture = ctx.texture(size, 3, dtype="i4" if integer else "f4")
    texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
    if rows is None:
        return ctx.buffer(reserve=size[0] * size[1] * 12), texture
    padded = np.zeros((size[0] * size[1], 3), dtype=texture.dtype)
    padded[:n] = rows
    texture.write(padded.tobytes())
    return None, texture


def provoking_layout(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flat shading's indexed layout: which corners of the per-corner layout (corner 3t + k
    is corner k of face t) become vertex rows, and each face's three rows.

    GL takes a flat varying from a triangle's provoking vertex, its last (GL's default,
    which a caller's context is set to as well: ``glshade.gl.caller``), so only corner 2
    of a face needs that face's own values (its normal, centroid and mean material);
    corners 0 and 1 need only what every corner of their vertex shares (position, texture
    coordinates). One row per used vertex, copied from a corner of it: from the first
    face whose last corner it is, which takes it as its provoking vertex; each other face
    gets a row of its own, a copy of its corner 2: V + T - D rows (D: the distinct last
    vertices) where the per-corner layout has 3T (the duck: 21,054 for 52,512). The faces
    keep their corners' order, so each vertex a face is drawn with carries the per-corner
    layout's values, and the image is that layout's bit for bit.

    Parameters
    ----------
    faces : (T, 3) int
        A mesh's faces.

    Returns
    -------
    rows : (R,) int64
        The per-corner layout's corner of each row.
    index : (T, 3) uint32
        Each face's rows, corner by corner.

    Examples
    --------
    >>> rows, index = provoking_layout(np.array([[0, 1, 2], [2, 1, 3], [3, 1, 2]]))
    >>> rows.tolist(), index.tolist()
    ([0, 1, 2, 5, 8], [[0, 1, 2], [2, 1, 3], [3, 1, 4]])
    """
    corners = faces.reshape(-1)
    used, first_corner = np.unique(corners, return_index=True)
    row_of = np.zeros(int(used[-1]) + 1 if len(used) else 0, dtype=np.int64)
    row_of[used] = np.arange(len(used))
    source = first_corner.astype(np.int64)  # a corner of each used vertex
    last, first_face = np.unique(faces[:, 2], return_index=True)
    source[row_of[last]] = 3 * first_face + 2  # ... a face's last corner where it is one
    index = row_of[faces]
    own = np.ones(len(faces), dtype=bool)
    own[first_face] = False  # faces whose provoking vertex is a row of its own
    index[own, 2] = len(used) + np.arange(int(own.sum()))
    rows = np.concatenate([source, 3 * np.flatnonzero(own) + 2])
    return rows, index.astype(np.uint32)


class _Estimate(NamedTuple):
    """The error budget's GL objects for one pair of estimate programs (see estimate)."""

    first: moderngl.VertexArray  # estimate.vert's corner colours, transform feedback
    colors: moderngl.Buffer  # their output
    color_table: moderngl.Texture  # the same, as estimate.frag's table
    second: moderngl.VertexArray  # estimate.frag's pass
    fbo: moderngl.Framebuffer  # its target: one float per face
    target: moderngl.Texture
    tables: dict[str, moderngl.Texture]  # by sampler name, bound to units in this order
    n_points: int

    def objects(self) -> list[Any]:
        """Every GL object, once."""
        tables = [t for t in self.tables.values() if t is not self.color_table]
        return [
            self.first,
            self.colors,
            self.color_table,
            self.second,
            self.fbo,
            self.target,
            *tables,
        ]


class _MeshBuffers:
    """GPU buffers of one mesh (with one object's per-vertex material, if it has one),
    in object space relative to the mesh's centre, built lazily per layout: 'indexed',
    'centroid', 'flat'. Poses are uniforms, so a moved object re-uploads nothing."""

    def __init__(
        self,
        ctx: moderngl.Context,
        mesh: Mesh,
        material: Material,
        unbound: moderngl.Framebuffer,
        gone: Callable[[Any], None] | None = None,
    ) -> None:
        self.ctx = ctx
        # bound after the estimate's pass, so that none of its framebuffers is bound when
        # one is freed (moderngl rebinds the bound one while it makes another)
        self._unbound = unbound
        self.origin, self.scale = origin_and_scale(mesh)
        self.n_faces = len(mesh.faces)
        # gone: called as either goes (the renderer's sweep then looks for dead buffers)
        self._mesh = weakref.ref(mesh, gone)
        # a per-vertex material is part of the vertex data, a uniform one is not
        self._material = weakref.ref(material, gone) if material.per_vertex else None
        self._normals: np.ndarray | None = None
        self._layouts: dict[str, tuple[moderngl.Buffer, list[str], moderngl.Buffer | None]] = {}
        self._vaos: dict[tuple[int, str, str | None, bool], moderngl.VertexArray] = {}
        # index buffers rewritten per frame: a subset of the faces or a new order (the
        # painter's, the error budget's split), by (layout, role)
        self._dynamic_ibo: dict[tuple[str, str], moderngl.Buffer] = {}
        # the error budget's estimate objects, by programs, the most recently used last
        self._estimates: OrderedDict[tuple[int, int, str], _Estimate] = OrderedDict()
        self._reverse_ibo: dict[str, moderngl.Buffer] = {}  # the faces in reverse order
        self._flat: tuple[np.ndarray, np.ndarray] | None = None  # provoking_layout's

    def normals(self, mesh: Mesh) -> np.ndarray:
        if self._normals is None:
            self._normals = mesh_normals(mesh)
        return self._normals

    def layout_rows(
        self, mesh: Mesh, material: Material, kind: str
    ) -> tuple[np.ndarray, list[str]]:
        """The layout's vertex rows, float32, as its vertex buffer holds them (``faces``
        index them), and their attributes' names, as the vertex shaders call them."""
        attrs = vertex_attributes(mesh, self.normals(mesh), kind, self.origin, material)
        # cast as they are joined: no float64 (V, k) copy
        data = np.concatenate(list(attrs.values()), axis=1, dtype="f4")
        if kind == "flat":  # per corner -> the rows provoking_layout keeps
            data = data[self._flat_layout(mesh)[0]]
        return data, [attribute_name(k) for k in attrs]

    def _layout(
        self, mesh: Mesh, material: Material, kind: str
    ) -> tuple[moderngl.Buffer, list[str], Any]:
        if kind not in self._layouts:
            data, names = self.layout_rows(mesh, material, kind)
            ibo = None  # the seed's centroid layout is drawn as it is laid out
            if kind != "centroid":
                ibo = self.ctx.buffer(self.faces(mesh, kind))
            # handed to GL as arrays: no bytes copies (a million triangles: about 20 ms of a
            # first frame)
            self._layouts[kind] = (self.ctx.buffer(data), names, ibo)
        return self._layouts[kind]

    def _flat_layout(self, mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
        """``provoking_layout`` of the mesh's faces, made once."""
        if self._flat is None:
            self._flat = provoking_layout(mesh.faces)
        return self._flat

    def faces(self, mesh: Mesh, kind: str) -> np.ndarray:
        """(T, 3) uint32: each face's three rows of the layout's vertex buffer, corner k
        of face t at [t, k]: the mesh's faces ('indexed'), ``provoking_layout``'s
        ('flat') or rows 3t + k (the per-corner 'centroid')."""
        if kind == "indexed":
            return mesh.faces.astype("u4")
        if kind == "flat":
            return self._flat_layout(mesh)[1]
        return (3 * np.arange(self.n_faces)[:, None] + np.arange(3)).astype("u4")

    def vertex_array(
        self,
        mesh: Mesh,
        kind: str,
        program: moderngl.Program,
        role: str | None = None,
        material: Material | None = None,
        reverse: bool = False,
    ) -> moderngl.VertexArray:
        """A vertex array of ``program`` over this mesh; ``role`` names a dynamic index
        buffer (see write_faces) instead of the mesh's own faces. reverse: the mesh's faces
        in reverse order (the depth pre-pass's shading pass: with an equal depth test the
        last fragment drawn wins a tie, where GL's LESS keeps the first)."""
        key = (program.glo, kind, role, reverse)
        vao = self._vaos.get(key)
        if vao is None:
            vbo, names, ibo = self._layout(
                mesh, mesh.material if material is None else material, kind
            )
            fmt = _vertex_format(names, program)
            used = [n for n in names if n in program]
            if role is not None:
                ibo = self._dynamic_ibo.setdefault(
                    (kind, role), self.ctx.buffer(reserve=max(self.n_faces * 12, 4), dynamic=True)
                )
            elif reverse:
                if kind not in self._reverse_ibo:
                    indices = self.faces(mesh, kind)[::-1]
                    self._reverse_ibo[kind] = self.ctx.buffer(indices.tobytes())
                ibo = self._reverse_ibo[kind]
            vao = self.ctx.vertex_array(
                program, [(vbo, fmt, *used)], index_buffer=ibo, index_element_size=4
            )
            self._vaos[key] = vao
        return vao

    def write_faces(self, mesh: Mesh, kind: str, role: str, faces: np.ndarray) -> None:
        """The mesh's faces ``faces`` (indices, in drawing order) into the index buffer of
        ``role`` (the painter's order across all objects, or one side of a split)."""
        self._dynamic_ibo[kind, role].write(self.faces(mesh, kind)[faces].tobytes())

    def estimate(
        self,
        mesh: Mesh,
        material: Material,
        kind: str,
        corners: moderngl.Program,
        faces: moderngl.Program,
    ) -> np.ndarray:
        """(T,) float32 Gouraud-against-Phong error per face: the corner colours once per
        vertex (or corner, for the seed's centroid) by transform feedback, copied on the
        GPU into a table, then estimate.frag's one fragment per face; the programs'
        uniforms must be set. The tables are made once per pair of programs (objects of
        one mesh may need several: scaled and rigid poses); per frame, no mesh data goes
        through the CPU."""
        key = (corners.glo, faces.glo, kind)
        est = self._estimates.pop(key, None)
        if est is None:
            est = self._make_estimate(mesh, material, kind, corners, faces)
            while len(self._estimates) >= ESTIMATES_KEPT:
                self._release_estimate(self._estimates.pop(next(iter(self._estimates))))
        self._estimates[key] = est  # the most recently used last
        est.first.transform(est.colors, moderngl.POINTS, vertices=est.n_points)
        if "u_corner_colors" in est.tables:
            est.color_table.write(est.colors)  # buffer to texture, on the GPU
        for unit, texture in enumerate(est.tables.values()):
            texture.use(unit)
        _uniform(faces, "u_n_faces").value = self.n_faces
        est.fbo.use()
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
        est.second.render(moderngl.TRIANGLES, vertices=3)
        error = np.frombuffer(est.fbo.read(components=1, dtype="f4"), dtype=np.float32)
        self._unbound.use()  # no framebuffer of ours stays bound: any may be freed now
        return error[: self.n_faces]

    def _make_estimate(
        self,
        mesh: Mesh,
        material: Material,
        kind: str,
        corners: moderngl.Program,
        faces: moderngl.Program,
    ) -> _Estimate:
        """The estimate's GL objects for these programs: the tables estimate.frag reads
        (those its program uses), its target and vertex arrays; all freed on an error."""
        made: list[Any] = []

        def keep(obj: Any) -> Any:
            made.append(obj)
            return obj

        try:
            vbo, names, _ = self._layout(mesh, material, kind)
            first = keep(
                self.ctx.vertex_array(
                    corners,
                    [(vbo, _vertex_format(names, corners), *[n for n in names if n in corners])],
                )
            )
            n_points = len(mesh.vertices) if kind == "indexed" else 3 * self.n_faces
            colors, color_table = (keep(x) for x in _table(self.ctx, None, n_points))
            attrs = vertex_attributes(mesh, self.normals(mesh), "indexed", self.origin, material)
            attrs["faces"] = mesh.faces
            rows = {
                "u_face_vertices": "faces",
                "u_vertex_positions": "position",
                "u_vertex_normals": "normal",
                "u_vertex_kd": "kd",
                "u_vertex_ks": "ks",
            }
            tables = {  # only what the compiled program reads (a sun needs no positions)
                name: keep(_table(self.ctx, attrs[of])[1])
                for name, of in rows.items()
                if name in faces
            }
            if "u_corner_colors" in faces:
                tables["u_corner_colors"] = color_table
            target = keep(self.ctx.texture(_table_size(self.n_faces), 1, dtype="f4"))
            fbo = keep(self.ctx.framebuffer(color_attachments=[target]))
            second = keep(self.ctx.vertex_array(faces, []))
            for unit, name in enumerate(tables):
                _uniform(faces, name).value = unit
        except BaseException:
            self._unbound.use()
            for obj in made:
                obj.release()
            raise
        return _Estimate(first, colors, color_table, second, fbo, target, tables, n_points)

    def release(self) -> None:
        for vao in self._vaos.values():
            vao.release()
        for vbo, _, ibo in self._layouts.values():
            vbo.release()
            if ibo is not None:
                ibo.release()
        for ibo in [*self._dynamic_ibo.values(), *self._reverse_ibo.values()]:
            ibo.release()
        for est in self._estimates.values():
            self._release_estimate(est)
        self._estimates.clear()
        self._vaos.clear()
        self._layouts.clear()
        self._dynamic_ibo.clear()
        self._reverse_ibo.clear()

    def _release_estimate(self, est: _Estimate) -> None:
        self._unbound.use()
        for obj in est.objects():
            obj.release()

    def alive(self) -> bool:
        return self._mesh() is not None and (self._material is None or self._material() is not None)

    def holds(self, mesh: Mesh, material: Material) -> bool:
        """Whether these are the buffers of this mesh (and per-vertex material): an id
        in the cache's key may be a dead object's, reused."""
        if self._mesh() is not mesh:
            return False
        return self._material is None or self._material() is material

    def nbytes(self) -> int:
        """Bytes of the vertex and index buffers and the normals held (the error
        budget's are not counted)."""
        held = [b for vbo, _, ibo in self._layouts.values() for b in (vbo, ibo) if b]
        held += [*self._dynamic_ibo.values(), *self._reverse_ibo.values()]
        normals = 0 if self._normals is None else self._normals.nbytes
        return normals + sum(b.size for b in held)

    def n_objects(self) -> int:
        """GL objects held: vertex and index buffers, vertex arrays, and the error
        budget's buffers, textures and framebuffers."""
        n_ibo = sum(ibo is not None for _, _, ibo in self._layouts.values())
        n_estimate = sum(len(est.objects()) for est in self._estimates.values())
        n_ibo += len(self._dynamic_ibo) + len(self._reverse_ibo)
        return len(self._layouts) + n_ibo + len(self._vaos) + n_estimate


class _Target:
    """A render target: RGBA colour and a depth buffer, float32 for reversed-Z (``gl``
    given) or moderngl's own otherwise. dtype 'f4': rgb is the float colour, a the
    camera depth; 'f1': 8-bit colour, which GL rounds as SPEC section 4 does.
    samples > 1: multisampled buffers, resolved by averaging into ``read_fbo``."""

    def __init__(
        self,
        ctx: moderngl.Context,
        gl: RawGL,
        reversed_z: bool,
        rows: int,
        cols: int,
        dtype: str,
        samples: int = 1,
        outputs: tuple[str, ...] = (),
    ) -> None:
        self.ctx = ctx
        self.gl = gl
        self.size = (rows, cols)
        ms = samples if samples > 1 else 0
        self.color = ctx.renderbuffer((cols, rows), components=4, dtype=dtype, samples=ms)
        # extra outputs, at the locations program.output_defines gives them: the object
        # index as int32 (-1: background), the normal as RGBA float
        self.extras = {
            name: ctx.renderbuffer(
                (cols, rows), components=_EXTRA[name][0], dtype=_EXTRA[name][1], samples=ms
            )
            for name in outputs
        }
        attachments = [self.color, *self.extras.values()]
        self.depth: Any
        if reversed_z:
            self.fbo = ctx.framebuffer(color_attachments=attachments)
            self.depth = FloatDepthBuffer(gl, self.fbo, (cols, rows), ms)
        else:
            self.depth = ctx.depth_renderbuffer((cols, rows), samples=ms)
            self.fbo = ctx.framebuffer(color_attachments=attachments, depth_attachment=self.depth)
        self.resolved: Any = None
        self.read_fbo = self.fbo
        self._scratch: dict[tuple[int, int, str], np.ndarray] = {}
        if ms:
            self.resolved = ctx.renderbuffer((cols, rows), components=4, dtype=dtype)
            self.read_fbo = ctx.framebuffer(color_attachments=[self.resolved])
        self.fbo.use()

    def resolve(self) -> None:
        """Average the samples into read_fbo (a no-op for one sample)."""
        if self.read_fbo is not self.fbo:
            self.ctx.copy_framebuffer(self.read_fbo, self.fbo)

    def clear(self, background: np.ndarray, box: tuple[int, int, int, int]) -> None:
        """Clear the window rectangle ``box`` (x, y, w, h) only: nothing is drawn or read
        outside it."""
        self.fbo.use()
        self.ctx.viewport = (0, 0, self.size[1], self.size[0])
        if box[2] <= 0 or box[3] <= 0:
            return
        r, g, b = background.tolist()
        depth = self.depth
        if not isinstance(depth, FloatDepthBuffer):  # moderngl's clear, in its own scissor
            self.fbo.clear(r, g, b, 0.0, depth=1.0, viewport=box)  # alpha 0: not covered
        gl = self.gl
        gl.glEnable(GL_SCISSOR_TEST)
        gl.glScissor(*box)
        if isinstance(depth, FloatDepthBuffer):  # reversed-Z: 0 is the far plane
            # moderngl's clear knows no depth attachment here: one glClear of both
            depth.clear(0.0, (r, g, b, 0.0))  # alpha 0: not covered
        # after: the clear above reaches every attachment, with a float colour the integer
        # one cannot take. Each extra to its background (object -1, so that the readback
        # is a plain copy; normal 0) in the same fbo and scissor: a framebuffer of their
        # own cost 5 to 7 ms a frame here, the switch and its clear, against 0.2 ms for
        # the colour and depth
        for location, name in enumerate(self.extras, start=1):
            if _EXTRA[name][1] == "i4":
                gl.glClearBufferiv(GL_COLOR, location, (ctypes.c_int * 4)(-1, -1, -1, -1))
            else:
                gl.glClearBufferfv(GL_COLOR, location, (ctypes.c_float * 4)())
        gl.glDisable(GL_SCISSOR_TEST)

    def scratch(self, location: int, components: int, dtype: str) -> np.ndarray:
        """The array attachment ``location`` is read into, (rows, cols, components) in
        GL's row order (the first row at the bottom), kept with the target: a frame
        reads its box there and copies it, flipped, into the arrays it returns."""
        key = (location, components, dtype)
        if key not in self._scratch:
            self._scratch[key] = np.empty((*self.size, components), dtype=np.dtype(dtype))
        return self._scratch[key]

    def extra_location(self, name: str) -> int:
        """The colour attachment of an extra output (1, 2, ...: 0 is the colour)."""
        return 1 + list(self.extras).index(name)

    def release(self) -> None:
        for extra in self.extras.values():
            extra.release()
        self.fbo.release()
        self.color.release()
        self.depth.release()
        if self.resolved is not None:
            self.read_fbo.release()
            self.resolved.release()


# Per-item costs in nanoseconds (scripts/measure_costs.py): a triangle's transform and
# set-up, a shaded Phong fragment (plus each light), a Gouraud/flat fragment and a
# depth-only fragment. Only their ratios matter to the depth pre-pass decision.
COSTS = {
    "llvmpipe": {  # Mesa 22.3 llvmpipe, 2 cores (lightly loaded), 600 x 600
        "triangle": 310.0,
        "fragment": 24.0,
        "fragment_light": 10.0,
        "fragment_gouraud": 1.0,
        "depth_fragment": 4.6,
        # the error budget's split (_split_pays): what its frame costs beyond the plain
        # one (the estimate, the second draw, the index writes), a fixed part, per
        # triangle, per triangle and light (scripts/measure_costs.py, 48 x 48, least of
        # 25, the machine under load: 12 on 2 cores)
        "estimate_base": 815000.0,
        "estimate_triangle": 236.0,
        "estimate_triangle_light": 85.0,
        # a crowd's multi-draws (_fragment_fetches_pay): the per-object values as flat
        # varyings, per triangle, or fetched by the fragment stage, per shaded fragment
        # (fitted by hand to the draws of 10, 100 and 1,000 tori of 400 triangles at
        # 512 x 512, 33,000 to 40,000 fragments, each way, load 1.1; unlike the entries
        # above, scripts/measure_costs.py does not measure them)
        "instance_varyings": 15.0,
        "instance_fetch": 53.0,
    },
}
# cost entries under which the error budget's split always pays: for measuring and
# testing the split where this machine's model would not choose it
SPLIT_ALWAYS = {"estimate_base": 0.0, "estimate_triangle": 0.0, "estimate_triangle_light": 0.0}
# no GPU measured yet (scripts/gpu_check.py prints a table): llvmpipe's pre-pass costs,
# and the error budget's split always, as before its cost model (on a GPU the estimate
# is cheap and the draw's saving large; llvmpipe's budget entries would refuse it)
COSTS["default"] = {**COSTS["llvmpipe"], **SPLIT_ALWAYS}


def costs_for(gl_renderer: str) -> dict[str, float]:
    """The cost table of a GL_RENDERER string (llvmpipe's, else the default).

    Parameters
    ----------
    gl_renderer : str
        The context's GL_RENDERER.

    Returns
    -------
    dict of str to float
        The cost model's constants (the same dict as ``COSTS``'s entry).

    Examples
    --------
    >>> costs_for("llvmpipe (LLVM 15.0.7, 256 bits)") is COSTS["llvmpipe"]
    True
    """
    return COSTS["llvmpipe" if "llvmpipe" in gl_renderer else "default"]


def _fill_outside(
    raw: np.ndarray,
    value: np.ndarray,
    box: tuple[int, int, int, int],
    within: tuple[int, int, int, int],
) -> None:
    """Set raw (rows, cols, k), C-contiguous, to ``value`` (k,) on the rectangle
    ``within`` minus the rectangle ``box`` (both x, y, w, h, y the row): at most four
    strips, each row a contiguous copy of one repeated pattern (10x numpy's (k,)
    broadcast)."""
    rows, cols, k = raw.shape
    flat = raw.reshape(rows, cols * k)
    pattern = np.tile(value.astype(raw.dtype), cols)

    def fill(r0: int, r1: int, c0: int, c1: int) -> None:
        if r1 > r0 and c1 > c0:
            flat[r0:r1, c0 * k : c1 * k] = pattern[: (c1 - c0) * k]

    x, y, w, h = box
    wx, wy, ww, wh = within
    wx1, wy1 = wx + ww, wy + wh
    if w <= 0 or h <= 0:
        fill(wy, wy1, wx, wx1)
        return
    x1, y1 = x + w, y + h
    fill(wy, min(y, wy1), wx, wx1)  # below the box
    fill(max(y1, wy), wy1, wx, wx1)  # above
    r0, r1 = max(y, wy), min(y1, wy1)
    fill(r0, r1, wx, min(x, wx1))  # left
    fill(r0, r1, max(x1, wx), wx1)  # right


def _flip(box: tuple[int, int, int, int], rows: int) -> tuple[int, int, int, int]:
    """The rectangle (x, y, w, h) with its rows counted from the other end."""
    x, y, w, h = box
    return x, rows - y - h, w, h


def _union(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    """The least rectangle (x, y, w, h) holding both (an empty one holds nothing)."""
    boxes = [r for r in (a, b) if r[2] > 0 and r[3] > 0]
    if not boxes:
        return 0, 0, 0, 0
    x0, y0 = min(r[0] for r in boxes), min(r[1] for r in boxes)
    x1, y1 = max(r[0] + r[2] for r in boxes), max(r[1] + r[3] for r in boxes)
    return x0, y0, x1 - x0, y1 - y0


def _frame_meshes(
    frame: Frame, facts: dict[Any, Any] | None = None
) -> tuple[tuple[int, ...], np.ndarray]:
    """The ids of the frame's meshes, each once, numbered as its ``Stacked.mesh_of``
    numbers them (the order its items first meet them), and each one's faces; kept in
    ``facts`` (a crowd's, ``Renderer._crowd_facts``: its objects, alive while it is
    drawn, hold the meshes) once made."""
    if facts is not None and "meshes" in facts:
        return facts["meshes"]
    assert frame.stacked is not None  # prepare_frame's frames have it
    first = np.unique(frame.stacked.mesh_of, return_index=True)[1]
    meshes = [frame.items[k].mesh for k in first.tolist()]
    found = tuple(id(m) for m in meshes), np.array([len(m.faces) for m in meshes], np.int64)
    if facts is not None:
        facts["meshes"] = found
    return found


def _triangles(frame: Frame, facts: dict[Any, Any] | None = None) -> int:
    """The triangles the frame's items draw: each mesh's faces, times its objects
    (``facts``: as ``_frame_meshes``)."""
    assert frame.stacked is not None  # prepare_frame's frames have it
    faces = _frame_meshes(frame, facts)[1]
    return int(np.bincount(frame.stacked.mesh_of, minlength=len(faces)) @ faces)


# each array of an Image a frame writes: its shape after (M, N) and its dtype
_ARRAYS: dict[str, tuple[tuple[int, ...], type]] = {
    "color": ((3,), np.float32),
    "depth": ((), np.float32),
    "mask": ((), np.bool_),
    "object_id": ((), np.int32),
    "normals": ((3,), np.float32),
    "pixels": ((3,), np.uint8),  # render_uint8's
}


def _out_array(array: Any, rows: int, cols: int, name: str, label: str) -> np.ndarray | None:
    """``array`` where a frame can write into it in place (of the frame's shape and
    ``_ARRAYS``' dtype for ``name``, C-contiguous, writeable); None for None; else a
    ValueError naming ``out`` (then ``label``: what of it is wrong)."""
    if array is None:
        return None
    tail, dtype = _ARRAYS[name]
    shape = (rows, cols, *tail)
    if (
        isinstance(array, np.ndarray)
        and array.shape == shape
        and array.dtype == dtype
        and array.flags.c_contiguous
        and array.flags.writeable
    ):
        return array
    got = (
        f"{array.dtype} {array.shape}{'' if array.flags.c_contiguous else ', not C-contiguous'}"
        f"{'' if array.flags.writeable else ', read-only'}"
        if isinstance(array, np.ndarray)
        else type(array).__name__
    )
    raise ValueError(
        f"out: {label}{got}; expected a writeable C-contiguous "
        f"{np.dtype(dtype)} array of shape {shape}"
    )


def _out_arrays(out: Any, scene: Scene, names: tuple[str, ...]) -> dict[str, np.ndarray | None]:
    """The arrays of ``out`` (an Image) that a frame of ``scene`` writes into, by name:
    colour, depth and mask must fit, and the extra outputs of ``names`` that ``out``
    holds (a ValueError naming ``out`` otherwise); an extra ``out`` lacks is None (made
    anew)."""
    rows, cols = scene.camera.rows, scene.camera.cols
    if out is None:
        return dict.fromkeys(("color", "depth", "mask", *names))
    if not isinstance(out, Image):
        raise ValueError(f"out: expected a glshade.Image, got {type(out).__name__}")
    arrays = {
        name: _out_array(getattr(out, name), rows, cols, name, f"its {name} is ")
        for name in ("color", "depth", "mask", *names)
    }
    for name in ("color", "depth", "mask"):
        if arrays[name] is None:
            raise ValueError(f"out: its {name} is None; expected an Image a render returned")
    return arrays


@dataclasses.dataclass(eq=False)
class _FrameWork:
    """One frame's state as its passes share it (``Renderer._plan``)."""

    scene: Scene
    opts: RenderOptions
    model: Any
    frame: Frame
    target: _Target
    box: tuple[int, int, int, int]
    buffers: list[_MeshBuffers]
    chosen: dict[str, Any] = dataclasses.field(default_factory=dict)
    written: set[int] = dataclasses.field(default_factory=set)  # programs given the frame's
    split: list[np.ndarray | None] = dataclasses.field(default_factory=list)
    draws: dict[tuple[int, int], tuple[DrawItem, Any, Any]] = dataclasses.field(
        default_factory=dict
    )
    faces_of: dict[tuple[int, int], np.ndarray | None] = dataclasses.field(default_factory=dict)
    prepass: bool = False  # the depth pre-pass runs (chosen before the draws are bound)
    # a multi-draw's first (n, k): its first command of the frame's and how many
    instanced: dict[tuple[int, int], tuple[int, int]] = dataclasses.field(default_factory=dict)
    budget: bool = False  # the error budget's split runs (_split_pays), else plain shading
    # what the renderer keeps of the frame's crowd (Renderer._crowd_facts)
    facts: dict[Any, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        self.split = [None] * len(self.buffers)  # one shading for all, unless split

    @property
    def drawn(self) -> bool:
        """Anything to draw: objects with faces, and a box of pixels."""
        return bool(self.frame.items) and self.box[2] > 0 and self.box[3] > 0

    @property
    def painter(self) -> bool:
        return self.opts.visibility == "painter"

    @property
    def shadings(self) -> tuple[str, ...]:
        """Each object's shadings: its own, or the budget's Gouraud and Phong."""
        return ("gouraud", "phong") if self.budget else (self.opts.shading,)

    @functools.cached_property
    def query_key(self) -> tuple[Any, ...]:
        """The same objects, size and samples: the last such frame's fragments compare."""
        camera, stacked = self.scene.camera, self.frame.stacked
        assert stacked is not None  # prepare_frame's frames have it
        # each object's (mesh, cull) as each mesh once and the objects' numbers of them
        meshes = _frame_meshes(self.frame, self.facts)[0]
        objects = (meshes, stacked.mesh_of.tobytes(), stacked.cull.tobytes())
        return (camera.rows, camera.cols, self.opts.samples, objects)


class Renderer:
    """A reusable GPU renderer: one context; mesh buffers uploaded once and kept.

    Meshes are immutable, so their buffers are cached by identity (those of the last
    frame and older ones up to MESH_CACHE_SIZE, or MESH_CACHE_BYTES of buffers, are
    kept); poses, cameras and lights are uniforms.

    It is the back end ``"gl"`` of ``glshade.backends``.

    Parameters
    ----------
    platform : {'egl', 'osmesa', 'auto'}, optional
        The context's platform; None reads GLSHADE_PLATFORM (default 'auto': EGL, then
        OSMesa).
    device_index : int, optional
        The EGL device (GLSHADE_EGL_DEVICE).
    reversed_z : bool, optional
        None: reversed-Z with a float32 depth buffer where the context has
        glClipControl, else a classic 24-bit depth buffer; True or False force it.
    context : moderngl.Context, optional
        A caller's context (a window's, a simulator's) to draw on instead of one of
        glshade's: never released by glshade, and each call leaves its GL state as it
        found it (``glshade.gl.caller`` lists that state). With it, ``platform`` and
        ``device_index`` must be None.
    backend : str, optional
        The former name of ``platform``: still taken, with a DeprecationWarning.

    Attributes
    ----------
    owns_context : bool
        False for a caller's ``context``.
    instancing : bool
        Neighbouring objects that share a mesh and a program are drawn in one instanced
        draw (``glshade.gl.instancing``; default True). False draws each object alone:
        the same pixels, bit for bit.

    Raises
    ------
    GLContextError
        When no context can be made; the message says what to install
        (``glshade doctor`` lists the platforms).
    ValueError
        ``context`` is not a live moderngl Context of GL 3.3 or later, or comes with a
        platform or device index.
    """

    name = "gl"

    def __init__(
        self,
        platform: str | None = None,
        device_index: int | None = None,
        reversed_z: bool | None = None,
        *,
        context: moderngl.Context | None = None,
        backend: str | None = None,
    ) -> None:
        if backend is not None:
            warnings.warn(
                "Renderer(backend=...) is now Renderer(platform=...)",
                DeprecationWarning,
                stacklevel=2,
            )
            platform = platform or backend
        self.owns_context = context is None
        if context is None:
            self.ctx = create_context(platform, device_index)
        else:
            self.ctx = adopt_context(context, platform, device_index)
        self.platform: str = platform_of(self.ctx)
        self.make_current()
        self.gl = RawGL(self.ctx)
        # reversed-Z: zero-to-one clip depth, a float32 depth buffer, GREATER (where the
        # context has glClipControl, GL 4.5 or ARB_clip_control); else the classic LESS
        if reversed_z and not self.gl.has_reversed_z:
            raise ValueError("reversed_z: this context has no glClipControl (GL 4.5)")
        self.reversed_z = self.gl.has_reversed_z if reversed_z is None else reversed_z
        self._init_gl()

    @keeps_caller_state
    def _init_gl(self) -> None:
        """The renderer's caches, limits and first GL objects (on a caller's context, its
        state kept); the clip convention, set here once on a context of glshade's own."""
        self.programs = ProgramCache(self.ctx)
        self._last_split: dict[str, Any] | None = None  # the error budget's last split
        # the frame's item uniforms as bytes, by the item's id (_set_uniforms)
        self._item_bytes: dict[int, dict[str, bytes]] = {}
        self._meshes: OrderedDict[tuple[int, int], _MeshBuffers] = OrderedDict()
        # lookups, releases and uploads of _meshes so far (_frame_buffers)
        self._cache_changes = 0
        # meshes and materials of buffers and pools gone, counted as they go (a weak
        # reference's callback, holding the list, not the renderer), and that count at
        # the last sweep (_sweep)
        deaths = self._deaths = [0]

        def gone(_: Any) -> None:
            deaths[0] += 1

        self._gone = gone
        self._swept = 0
        # the last crowd's mesh_of (weakly) and what was derived of its objects
        self._crowd: tuple[weakref.ref[np.ndarray], dict[Any, Any]] | None = None
        self._textures: dict[int, tuple[weakref.ref[Texture], moderngl.Texture]] = {}
        # by (dtype 'f4'|'f1', samples, extra outputs)
        self._targets: dict[tuple[str, int, tuple[str, ...]], _Target] = {}
        self.max_samples = int(self.ctx.max_samples)
        # the error budget's tables hold TABLE_WIDTH texels a row: larger meshes are
        # estimated by the NumPy mirror instead
        self.max_table_rows = int(self.ctx.info["GL_MAX_TEXTURE_SIZE"])
        # a 1 x 1 framebuffer of its own, bound while another may be freed (moderngl
        # rebinds the bound framebuffer while it makes one: a freed name there is an error)
        self._unbound_color = self.ctx.renderbuffer((1, 1))
        self._unbound = self.ctx.framebuffer(self._unbound_color)
        if self.owns_context:  # a caller's is set per call (keeps_caller_state)
            set_clip_control(self.gl, self.reversed_z)
        info = self.ctx.info
        self.max_size = int(min(info["GL_MAX_RENDERBUFFER_SIZE"], *info["GL_MAX_VIEWPORT_DIMS"]))
        # the last box read into each out= array; the last frame's fragments per scene
        self._boxes: dict[
            int, tuple[weakref.ref[np.ndarray], tuple[int, int, int, int], bytes]
        ] = {}
        self._queries: dict[tuple[Any, ...], tuple[moderngl.Query, bool]] = {}
        # the error budget's last share of triangles kept Gouraud, by the same key
        self._kept_gouraud: dict[tuple[Any, ...], float] = {}
        self.costs = costs_for(str(info["GL_RENDERER"]))
        # SPEC section 14: the shadow maps' R32F atlas and its framebuffer, kept by size
        self._atlas: tuple[tuple[int, int], moderngl.Texture, moderngl.Framebuffer] | None = None
        # glshade.gl.instancing: whether neighbours drawn with one program are drawn in one
        # multi-draw (False: one draw per object, the same pixels): GL 4.3's
        # glMultiDrawElementsIndirect, else its commands one instanced draw each; an
        # INSTANCED program's attributes are at most GL's least 16 (VERTEX_ATTRIBUTES)
        self.instancing = True
        self._multi_draw = self.ctx.version_code >= 430
        self._command_words = np.zeros((0, COMMAND_WORDS), np.uint32)  # the same, here
        self._row_texels = 0  # of the frame's instance table
        self._instances: moderngl.Texture | None = None  # the frame's instance table
        self._table: moderngl.Buffer | None = None  # the same, its buffer (in_row)
        self._commands: moderngl.Buffer | None = None  # the frame's draw commands
        self._rows: moderngl.Buffer | None = None  # 0, 1, 2, ...: in_instance_row
        # crowds' meshes in shared buffers, by layout and set of meshes, the latest last
        self._pools: OrderedDict[tuple[str, frozenset[int]], MeshPool] = OrderedDict()

    def make_current(self) -> None:
        """Make this renderer's context current on the calling thread.

        glcontext's ``with ctx:`` is not re-entrant (an inner exit leaves no context
        current), so the renderer enters once per call and never exits.
        """
        self.ctx.__enter__()  # type: ignore[no-untyped-call]  # moderngl leaves it unannotated

    # -- resources -------------------------------------------------------------------
    def _buffers(self, mesh: Mesh, material: Material | None = None) -> _MeshBuffers:
        """The buffers of ``mesh``; a per-vertex ``material`` (an object's own) is part of
        the vertex data, so it is part of the key."""
        self._cache_changes += 1  # its order, at least (_frame_buffers)
        material = mesh.material if material is None else material
        # the layout holds in_uv for a textured material
        key = (id(mesh), id(material) if material.per_vertex else int(material.textured))
        buffers = self._meshes.get(key)  # O(1): a frame of many objects looks up each once
        if buffers is not None and not buffers.holds(mesh, material):
            self._meshes.pop(key).release()  # a dead mesh's id, reused by a new one
            buffers = None
        if buffers is None:
            buffers = _MeshBuffers(self.ctx, mesh, material, self._unbound, self._gone)
            self._meshes[key] = buffers
        self._meshes.move_to_end(key)
        return buffers

    def _crowd_facts(self, frame: Frame) -> dict[Any, Any]:
        """What this renderer derives from the frame's objects alone (their buffers,
        instancing keys, materials' columns), kept while frames bring the same
        ``Stacked.mesh_of`` array: prepare's kept crowd, made only for the same Objects
        in the same order (immutable, so their meshes and materials are the same too).
        Held for the last crowd drawn, weakly: a new crowd starts an empty dict."""
        assert frame.stacked is not None  # prepare_frame's frames have it
        mesh_of = frame.stacked.mesh_of
        if self._crowd is None or self._crowd[0]() is not mesh_of:
            self._crowd = (weakref.ref(mesh_of), {})
        return self._crowd[1]

    def _frame_buffers(self, frame: Frame) -> list[_MeshBuffers]:
        """Each item's buffers (``_buffers``), then the older meshes evicted (``_evict``).
        The last frame's list serves again, with no lookup, where that frame drew the
        same crowd (``_crowd_facts``) and the cache has not changed since (no lookup,
        release or upload: the frame's meshes are still the latest used)."""
        facts = self._crowd_facts(frame)
        last = facts.get("buffers")
        if last is not None and last[0] == self._cache_changes:
            return last[1]
        buffers = [self._buffers(item.mesh, item.material) for item in frame.items]
        self._evict(len({id(b) for b in buffers}))  # the frame's meshes, each once
        facts["buffers"] = (self._cache_changes, buffers)
        return buffers

    def _texture(self, texture: Texture) -> moderngl.Texture:
        """The GL texture of ``texture``, uploaded once (textures are immutable, cached by
        identity and released when the Texture is gone): float32 RGB texels, bilinear
        filtering, no mipmaps, its wrap modes."""
        for key in [k for k, (ref, _) in self._textures.items() if ref() is None]:
            self._textures.pop(key)[1].release()
        entry = self._textures.get(id(texture))
        if entry is None:
            rows, cols = texture.size
            rgba = np.ones((rows, cols, 4), dtype=np.float32)  # RGBA: 16-byte texels
            rgba[:, :, :3] = texture.image[::-1]  # GL's first row is the image's bottom
            gl_texture = self.ctx.texture((cols, rows), 4, rgba.tobytes(), dtype="f4")
            gl_texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
            gl_texture.repeat_x = texture.wrap[0] == "repeat"  # else CLAMP_TO_EDGE
            gl_texture.repeat_y = texture.wrap[1] == "repeat"
            entry = (weakref.ref(texture), gl_texture)
            self._textures[id(texture)] = entry
        return entry[1]

    def _bind_textures(self, material: Material) -> None:
        """Bind a material's textures to the units prepare_frame gave their samplers."""
        for unit, texture in enumerate(material.maps[0]):
            self._texture(texture).use(location=unit)

    def _sweep(self) -> None:
        """Free the GPU buffers of meshes that are gone (once a frame, before its
        lookups), where any mesh or material they hold has gone since the last sweep."""
        if self._deaths[0] == self._swept:
            return
        self._swept = self._deaths[0]  # one that goes during the scan: the next sweep's
        for key in [k for k, b in self._meshes.items() if not b.alive()]:
            self._meshes.pop(key).release()
            self._cache_changes += 1
        for pool_key in [k for k, p in self._pools.items() if not p.alive()]:
            self._pools.pop(pool_key).release()

    def _evict(self, keep: int) -> None:
        """Release the least recently used meshes beyond the ``keep`` latest (the
        frame's own) and MESH_CACHE_SIZE more, while the older ones' buffers come to more
        than MESH_CACHE_BYTES."""
        older = len(self._meshes) - keep
        if older <= MESH_CACHE_SIZE:
            return
        sizes = [b.nbytes() for b in itertools.islice(self._meshes.values(), older)]
        total = sum(sizes)
        for size in sizes:  # the least recently used first
            if older <= MESH_CACHE_SIZE or total <= MESH_CACHE_BYTES:
                break
            self._meshes.popitem(last=False)[1].release()
            self._cache_changes += 1
            older, total = older - 1, total - size

    def _framebuffer(
        self, rows: int, cols: int, dtype: str, samples: int, outputs: tuple[str, ...] = ()
    ) -> _Target:
        for name, v in (("M", rows), ("N", cols)):
            if v > self.max_size:
                raise ValueError(
                    f"{name}: {v} pixels exceeds this context's limit of {self.max_size}"
                )
        if samples > max(self.max_samples, 1):
            raise ValueError(
                f"samples: {samples} exceeds this context's limit of {self.max_samples}"
            )
        key = (dtype, samples, outputs)
        old = self._targets.get(key)
        if old is None or old.size != (rows, cols):
            # make the new target before freeing the old: moderngl rebinds the framebuffer
            # that was bound while it makes one, and a freed name there is a GL error
            self._targets[key] = _Target(
                self.ctx, self.gl, self.reversed_z, rows, cols, dtype, samples, outputs
            )
            if old is not None:
                old.release()
        return self._targets[key]

    def _release_targets(self) -> None:
        for target in self._targets.values():
            target.release()
        self._targets.clear()
        self._release_atlas()
        for obj in (self._instances, self._table, self._commands, self._rows):
            if obj is not None:
                obj.release()
        self._instances = self._table = self._commands = self._rows = None

    def live_objects(self) -> dict[str, int]:
        """GL objects this renderer holds, by kind (programs are kept for reuse)."""
        return {
            "programs": len(self.programs),
            "mesh objects": sum(b.n_objects() for b in self._meshes.values()),
            "pool objects": sum(p.n_objects() for p in self._pools.values()),
            "meshes": len(self._meshes),
            "textures": len(self._textures),
            "target objects": sum(3 + 2 * len(t.extras) for t in self._targets.values()),
        }

    @keeps_caller_state
    def forget(self) -> None:
        """Release every mesh's buffers; keep the programs and the render target (freeing
        the bound framebuffer would leave moderngl rebinding a dead name)."""
        self.make_current()
        for buffers in self._meshes.values():
            buffers.release()
        for pool in self._pools.values():
            pool.release()
        self._meshes.clear()
        self._cache_changes += 1
        self._pools.clear()
        for _, gl_texture in self._textures.values():
            gl_texture.release()
        self._textures.clear()

    @keeps_caller_state
    def release(self) -> None:
        """Free every GL object and the context; a caller's context (``context=``) is
        left alive, with every GL object of glshade's on it freed but its occlusion
        queries (at most QUERIES_KEPT: moderngl has no call that frees a query)."""
        self.forget()
        if not self.owns_context:  # on glshade's own, releasing the context frees these
            self._unbound.use()  # no target of ours stays bound while it is freed
        self._release_targets()
        if not self.owns_context:
            seed.release(self)
            self._unbound.release()
            self._unbound_color.release()
        self._queries.clear()
        self.programs.release()
        if not self.owns_context:
            return
        loader = self.ctx.extra.get("loader") if isinstance(self.ctx.extra, dict) else None
        self.ctx.release()
        if loader is not None:
            loader.release()

    def limits(self) -> dict[str, Any]:
        """The context's limits that a frame meets: its samples, texture size, platform
        and GL renderer.

        Returns
        -------
        dict of str to Any
        """
        return {
            "max_samples": self.max_samples,
            "max_texture_size": self.max_table_rows,
            "platform": self.platform,
            "renderer": self.ctx.info["GL_RENDERER"],
            "version": self.ctx.info["GL_VERSION"],
        }

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *args: Any) -> None:
        self.release()

    @keeps_caller_state
    def render_to(
        self,
        framebuffer: moderngl.Framebuffer,
        scene: Scene,
        options: RenderOptions | None = None,
        *,
        model: Any = None,
        **kwargs: Unpack[RenderKwargs],
    ) -> Image:
        """Render ``scene`` into a framebuffer of this renderer's context (a caller's
        window or their own), as ``glshade.gl.caller.write_framebuffer`` copies it.

        Parameters
        ----------
        framebuffer : moderngl.Framebuffer
            Of the camera's size; RGB gets the colour, A the coverage.
        scene : Scene
        options : RenderOptions, optional
        model : ShadingModel, optional
        **kwargs
            RenderOptions fields, as for ``render``.

        Returns
        -------
        Image
            What ``render`` returns, the same values the framebuffer got.

        Raises
        ------
        ValueError
            As ``render``, and a framebuffer of another context or size.
        """
        image = self.render(scene, options, model=model, **kwargs)
        write_framebuffer(self.ctx, framebuffer, image)
        return image

    @keeps_caller_state
    def render_texture(
        self,
        scene: Scene,
        options: RenderOptions | None = None,
        *,
        model: Any = None,
        **kwargs: Unpack[RenderKwargs],
    ) -> moderngl.Texture:
        """Render ``scene`` to a new texture of this renderer's context, which the caller
        owns: RGBA float32, as ``glshade.gl.caller.image_texture`` makes it.

        Parameters
        ----------
        scene : Scene
        options : RenderOptions, optional
        model : ShadingModel, optional
        **kwargs
            RenderOptions fields, as for ``render``.

        Returns
        -------
        moderngl.Texture
            (N, M) texels, GL's rows (the bottom first); RGB the colour, A the coverage.

        Raises
        ------
        ValueError
            As ``render``.
        """
        return image_texture(self.ctx, self.render(scene, options, model=model, **kwargs))

    # -- rendering -------------------------------------------------------------------
    @keeps_caller_state
    def program_for(
        self,
        scene: Scene,
        options: RenderOptions,
        material: Material | None = None,
        rescaled: bool = False,
        model: Any = None,
        role: str = "main",
    ) -> moderngl.Program:
        """The (cached) program of ``program_key`` for this scene's lights, these options
        and one object's material (default: the first object's) and pose.

        Parameters
        ----------
        scene : Scene
            Its light counts choose the light loops.
        options : RenderOptions
        material : Material, optional
            The object's material (default: the first object's).
        rescaled : bool
            The object's pose has scale or shear (``DrawItem.rescaled``).
        model : ShadingModel, optional
            Whose GLSL replaces lighting.glsl's functions.
        role : str
            ``"main"``, or one of the error budget's estimate programs
            (``glshade.gl.program.ROLES``).

        Returns
        -------
        moderngl.Program

        Raises
        ------
        ShaderCompileError
            The GLSL does not compile or link (the user's model's, typically).
        ValueError
            As ``program_key`` and the model's ``chosen``.
        """
        if material is None:
            material = scene.items[0].material if scene.items else Material()
        assert material is not None  # an Object's is set on construction
        self.make_current()
        key = program_key(
            options, scene.light_counts, material.per_vertex, material.maps[1], rescaled, role,
            orthographic=scene.camera.projection == "orthographic",
            shadow_tiles=tile_count(scene, options),
        )  # fmt: skip
        return self.programs.get(key, model)

    @keeps_caller_state
    def render(
        self,
        scene: Scene,
        options: RenderOptions | None = None,
        *,
        out: Image | None = None,
        model: Any = None,
        **kwargs: Unpack[RenderKwargs],
    ) -> Image:
        """Render ``scene`` on the GPU.

        Parameters
        ----------
        scene : Scene
        options : RenderOptions, optional
            Updated by the keyword arguments, which are RenderOptions fields (shading,
            terms, preset, attenuation, samples, outputs, max_error, ...).
        out : Image, optional
            An Image of the scene's size (one a render returned) to render into, as
            numpy's ``out=``: its colour, depth and mask arrays, and those of the extra
            outputs asked for that it holds, are overwritten in place, not allocated
            anew (for loops of frames); an extra output it lacks is made and set on it.
            Outside the frame's box only what the previous frame's box held is refilled
            with the background.
        model : ShadingModel, optional
            The user's GLSL lighting in place of glshade's.
        **kwargs
            RenderOptions fields that update ``options``.

        Returns
        -------
        Image
            Colour (M, N, 3) float32, mask, depth; object_id and normals when asked for,
            each C-contiguous; ``info`` with the options, the backend, timings and, with
            max_error, the split (``out`` itself, given one).

        Raises
        ------
        ValueError
            Naming the argument: a bad option, a size or sample count past the context's
            limits; ``out`` not an Image, or an array of it of another shape or dtype,
            not C-contiguous or read-only.
        """
        t0 = time.perf_counter()
        opts = requested = self._begin(scene, options, kwargs)
        if opts.preset == "seed":  # the seed's own program: its scanline fill (SPEC section 6)
            return seed.render_seed(self, scene, opts, out=out, model=model)
        if scene.camera.dist is not None:  # SPEC section 16: undistorted at a margin, remapped
            if out is not None:
                raise ValueError("out: a distorted camera's image is remapped into a new Image")
            return render_distorted(self.render, scene, options=opts, model=model)
        arrays = _out_arrays(out, scene, tuple(sorted(opts.outputs)))
        if opts.outputs and opts.samples > 1:
            # never a blend: the extras come from a one-sample pass (the pixel centre)
            one = dataclasses.replace(opts, samples=1)
            target, box, _ = self._draw(scene, one, "f4", model)
            self._read_extras(target, box, arrays, one.outputs)
            opts = dataclasses.replace(opts, outputs=frozenset())
        target, box, chosen = self._draw(scene, opts, "f4", model)
        self._read_extras(target, box, arrays, opts.outputs)
        raw = self._read(target, 0, 4, np.float32, box)
        background = scene.bC.astype(np.float32)
        color, (x, y, w, h) = self._place(raw, slice(0, 3), arrays["color"], background, box)
        depth, _ = self._place(raw, slice(3, 4), arrays["depth"], np.zeros(1, np.float32), box)
        mask = arrays["mask"]
        if mask is None:
            mask = np.zeros(depth.shape, dtype=bool)
        rows = slice(len(depth) - y - h, len(depth) - y)  # the rows read or refilled
        np.greater(depth[rows, x : x + w], 0.0, out=mask[rows, x : x + w])
        info = {
            "backend": self.name,
            "platform": self.platform,
            "options": requested,
            "objects": len(scene.items),
            **chosen,
            "seconds": time.perf_counter() - t0,
        }
        if self._last_split is not None:
            info["split"] = self._last_split
        if out is not None:
            out.info.clear()
            out.info.update(info)
            for name in ("object_id", "normals"):
                object.__setattr__(out, name, arrays.get(name))
            return out
        return Image(
            color=color,
            mask=mask,
            depth=depth,
            info=info,
            object_id=arrays.get("object_id"),
            normals=arrays.get("normals"),
        )

    @keeps_caller_state
    def render_uint8(
        self,
        scene: Scene,
        options: RenderOptions | None = None,
        *,
        out: np.ndarray | None = None,
        **kwargs: Unpack[RenderKwargs],
    ) -> np.ndarray:
        """Render ``scene`` to (M, N, 3) uint8 colour only: an 8-bit target, a quarter of
        the readback and no conversion on the CPU. Equals ``render(...).to_uint8()``
        (GL rounds float to 8 bits as SPEC section 4 does).

        Parameters
        ----------
        scene : Scene
        options : RenderOptions, optional
            Updated by the keyword arguments.
        out : numpy.ndarray, optional
            An (M, N, 3) uint8 C-contiguous array (one this method returned) to render
            into.
        **kwargs
            RenderOptions fields; not ``outputs``.

        Returns
        -------
        numpy.ndarray
            (M, N, 3) uint8, row 0 at the top.

        Raises
        ------
        ValueError
            Naming the argument: not a Scene, a bad option, ``outputs`` asked for, ``out``
            not an array of this renderer of the scene's size.
        """
        opts = self._begin(scene, options, kwargs)
        if opts.outputs:
            raise ValueError("outputs: render_uint8 returns colour only; use render()")
        into = _out_array(out, scene.camera.rows, scene.camera.cols, "pixels", "")
        if opts.preset == "seed" or scene.camera.dist is not None:
            # the seed's own program (SPEC section 6); a distorted camera's float image,
            # remapped (SPEC section 16)
            image = (
                seed.render_seed(self, scene, opts)
                if opts.preset == "seed"
                else render_distorted(self.render, scene, options=opts)
            )
            pixels = to_uint8(image.color)
            if into is None:
                return pixels
            np.copyto(into, pixels)
            return into
        target, box, _ = self._draw(scene, opts, "f1")
        raw = self._read(target, 0, 3, np.uint8, box)
        return self._place(raw, slice(0, 3), into, to_uint8(scene.bC.astype(np.float32)), box)[0]

    @keeps_caller_state
    def coverage_masks(
        self,
        scene: Scene,
        indices: Sequence[int],
        options: RenderOptions | None = None,
        **kwargs: Unpack[RenderKwargs],
    ) -> list[np.ndarray] | None:
        """The masks of objects ``indices`` of ``scene``, each exactly the ``mask`` of a
        render of that object alone with these options, from one coverage pass
        (``glshade.gl.coverage``) instead of a render each.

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
            One new array per index; None where the pass would not give a render's
            masks: the seed preset (its own scanline program, SPEC section 6) or a
            distorted camera (its render is remapped, SPEC section 16).

        Raises
        ------
        ValueError
            Naming the argument: a bad option, an index out of range.
        """
        opts = self._begin(scene, options, kwargs)
        indices = object_indices(indices, len(scene.items))
        if opts.preset == "seed" or scene.camera.dist is not None:
            return None
        return coverage.coverage_masks(self, scene, indices, opts)

    def _begin(
        self, scene: Scene, options: RenderOptions | None, kwargs: RenderKwargs
    ) -> RenderOptions:
        """Check the scene, settle the options, make the context current, clear errors."""
        if not isinstance(scene, Scene):
            raise ValueError("scene: expected a glshade.Scene")
        opts = make_options(options, **kwargs)
        if opts.shadows == "exact":
            raise ValueError(
                "shadows: 'exact' (visibility by ray casting) is the CPU reference's only; "
                "the GPU renders shadows='map'"
            )
        self.make_current()
        self.ctx.error  # noqa: B018  (reading it clears a stale error)
        return opts

    def _read(
        self,
        target: _Target,
        location: int,
        components: int,
        dtype: Any,
        box: tuple[int, int, int, int],
    ) -> np.ndarray:
        """Read the window rectangle ``box`` of colour attachment ``location`` into the
        target's scratch array (``_Target.scratch``, GL's row order; only ``box`` is
        this frame's) and return that array."""
        name = np.dtype(dtype).str[1:]  # 'f4', 'u1', 'i4'
        gl_type = "f1" if name == "u1" else name
        raw = target.scratch(location, components, name)
        self.gl.read_rect(target.read_fbo, location, box, raw, components, gl_type)
        error = self.ctx.error
        if error != "GL_NO_ERROR":
            raise RuntimeError(f"OpenGL error after rendering: {error}")
        return raw

    def _place(
        self,
        raw: np.ndarray,
        channels: slice,
        into: np.ndarray | None,
        background: np.ndarray,
        box: tuple[int, int, int, int],
    ) -> tuple[np.ndarray, tuple[int, int, int, int]]:
        """Copy ``channels`` of the window rectangle ``box`` of ``raw`` (GL's row order)
        into ``into`` (a new array for None), row 0 at the top: the one place the image is
        flipped, so that the result is C-contiguous (what ``torch.from_numpy`` and DLPack
        take). The rest of it gets ``background``, only where this array's last box was
        when it is one of ours and the background is the same. Returns the array (its
        channel axis dropped where ``channels`` is one) and the rectangle (x, y, w, h, GL
        window pixels) holding all that changed."""
        rows, cols = raw.shape[:2]
        k = len(range(*channels.indices(raw.shape[2])))
        if into is None:
            into = np.empty((rows, cols, k) if k > 1 else (rows, cols), dtype=raw.dtype)
        # what is not background any more: the last box written into this array, unless
        # the background itself changed (or the array is new to us): then all of it
        stale = (0, 0, cols, rows)
        previous = self._boxes.pop(id(into), None)
        if previous is not None and previous[0]() is into and previous[2] == background.tobytes():
            stale = previous[1]
        view = into.reshape(rows, cols, k)
        _fill_outside(view, background, _flip(box, rows), _flip(stale, rows))
        x, y, w, h = box
        if w > 0 and h > 0:
            top = rows - y - h
            source = raw[y : y + h, x : x + w, channels][::-1]  # GL's first row is the bottom
            into_box = view[top : top + h, x : x + w]
            if 1 < k < raw.shape[2]:  # channel by channel: numpy's loop runs along a row,
                for c in range(k):  # not along a pixel's k values (4x faster: the colour)
                    np.copyto(into_box[..., c], source[..., c])
            else:
                np.copyto(into_box, source)
        self._boxes = {key: v for key, v in self._boxes.items() if v[0]() is not None}
        self._boxes[id(into)] = (weakref.ref(into), box, background.tobytes())
        return into, _union(box, stale)

    def _read_extras(
        self,
        target: _Target,
        box: tuple[int, int, int, int],
        arrays: dict[str, np.ndarray | None],
        names: Any,
    ) -> None:
        """Read the extra outputs ``names`` of ``target`` into ``arrays`` (each array
        given there, or a new one): the object index (M, N) int32, -1 on the
        background; the normals (M, N, 3) float32, zero there."""
        for name in sorted(names):
            components, dtype = _EXTRA[name]
            raw = self._read(target, target.extra_location(name), components, np.dtype(dtype), box)
            # the backgrounds the target's clear gives them: object -1, normal 0
            fill = np.full(1, -1, np.int32) if name == "object_id" else np.zeros(3, np.float32)
            channels = slice(0, min(components, 3))
            arrays[name] = self._place(raw, channels, arrays[name], fill, box)[0]

    def _draw(
        self, scene: Scene, opts: RenderOptions, dtype: str, model: Any = None
    ) -> tuple[_Target, tuple[int, int, int, int], dict[str, Any]]:
        """Run the frame's plan of passes (``_plan``) into its target; returns the target,
        the box (x, y, w, h in GL window pixels) and what was chosen (for Image.info)."""
        camera = scene.camera
        outputs = tuple(name for name in OUTPUTS if name in opts.outputs)
        target = self._framebuffer(camera.rows, camera.cols, dtype, opts.samples, outputs)
        frame = prepare_frame(scene, opts, self.reversed_z)
        self._item_bytes = {}  # made anew per frame: ids of items that are gone repeat
        self._last_split = None
        box = screen_box(scene, frame)
        self._sweep()
        buffers = self._frame_buffers(frame)
        work = _FrameWork(scene, opts, model, frame, target, box, buffers)
        work.facts = self._crowd_facts(frame)  # the dict _frame_buffers kept its list in
        assert frame.stacked is not None  # prepare_frame's frames have it
        work.chosen = {
            "box": (camera.rows - box[1] - box[3], box[0], box[3], box[2]),  # top-left rows
            "culled": int(np.count_nonzero(frame.stacked.cull)),
            "depth_prepass": False,
            "instanced": 0,  # objects drawn in multi-draws (glshade.gl.instancing)
            "alone": 0,  # objects drawn one by one, a draw each (and shading)
        }
        for step in self._plan(work):
            step(work)
        self.ctx.disable(moderngl.CULL_FACE)
        target.resolve()
        return target, box, work.chosen

    def _plan(self, work: _FrameWork) -> list[Callable[[_FrameWork], None]]:
        """The frame's passes, in order: a pass is one method and one line here.

        The error budget's split (its estimate is read back before the clear, which the
        readback would otherwise wait for), the clear, the programs and vertex arrays of
        each draw, then the painter's draws, or the depth pre-pass and the shading pass,
        or the shading pass alone.
        """
        plan: list[Callable[[_FrameWork], None]] = []
        if work.opts.max_error is not None and work.drawn:
            work.budget = self._split_pays(work)
            work.chosen["budget"] = "split" if work.budget else work.opts.shading
            if not work.budget:  # the plain frame: its programs, no estimate's
                work.opts = dataclasses.replace(work.opts, max_error=None)
        if work.budget:
            plan.append(self._split_pass)
        if work.frame.shadows is not None and work.frame.shadows.tiles and work.drawn:
            plan.append(self._shadow_pass)
        plan.append(self._clear_pass)
        if not work.drawn:
            return plan
        plan.append(self._bind_pass)
        if work.painter:
            plan.append(self._painter_pass)
        else:
            work.prepass = self._choose_prepass(
                work.scene, work.opts, work.frame, work.box, work.query_key, work.facts
            )
            work.chosen["depth_prepass"] = work.prepass
            plan.append(self._depth_pass)
        return plan

    def _split_pass(self, work: _FrameWork) -> None:
        """The error budget: each object's faces, Gouraud or Phong (``_split``)."""
        args = (work.scene, work.frame, work.opts, work.buffers, work.written, work.model)
        work.split = self._split(*args, query_key=work.query_key)

    def _shadow_pass(self, work: _FrameWork) -> None:
        """SPEC section 14's depth pass: every object into each casting light's tiles of
        the R32F atlas, no culling and no depth test, blended with MIN so each texel keeps
        the least light depth covering its centre; then the atlas is bound for the
        lookups."""
        maps = work.frame.shadows
        assert maps is not None
        origins = atlas_origins(len(maps.tiles), maps.size)
        extent = (int(origins[:, 0].max()) + maps.size, int(origins[:, 1].max()) + maps.size)
        texture, fbo = self._shadow_atlas(extent)
        ctx = self.ctx
        fbo.use()
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.ONE, moderngl.ONE
        ctx.blend_equation = moderngl.MIN  # type: ignore[assignment]
        fbo.clear(CLEAR_DEPTH, 0.0, 0.0, 0.0)
        kind = layout_kind(work.opts)
        key = program_key(work.opts, work.scene.light_counts, role="shadow_depth")
        program = self.programs.get(key)
        self.gl.glEnable(GL_SCISSOR_TEST)
        for tile, (x, y) in zip(maps.tiles, origins.tolist(), strict=True):
            ctx.viewport = (x, y, maps.size, maps.size)
            self.gl.glScissor(x, y, maps.size, maps.size)
            for item, buffers in zip(work.frame.items, work.buffers, strict=True):
                for name, value in shadow_tile_uniforms(item, tile).items():
                    _write_uniform(program, name, value)
                vao = buffers.vertex_array(item.mesh, kind, program, None, item.material)
                vao.render(moderngl.TRIANGLES, vertices=3 * len(item.mesh.faces))
        self.gl.glDisable(GL_SCISSOR_TEST)
        ctx.blend_equation = moderngl.FUNC_ADD  # type: ignore[assignment]
        ctx.disable(moderngl.BLEND)
        texture.use(location=SHADOW_UNIT)
        work.target.fbo.use()

    def _release_atlas(self) -> None:
        """Free the shadow atlas and its framebuffer (bound elsewhere first: moderngl
        rebinds the bound framebuffer, and a freed name there is a GL error)."""
        if self._atlas is not None:
            self._unbound.use()
            self._atlas[2].release()
            self._atlas[1].release()
            self._atlas = None

    def _shadow_atlas(
        self, extent: tuple[int, int]
    ) -> tuple[moderngl.Texture, moderngl.Framebuffer]:
        """The R32F atlas of this size (kept between frames) and its framebuffer."""
        if self._atlas is not None and self._atlas[0] == extent:
            return self._atlas[1], self._atlas[2]
        limit = int(self.ctx.info["GL_MAX_TEXTURE_SIZE"])
        if max(extent) > min(limit, self.max_size):
            raise ValueError(
                f"shadow_map_size: the shadow maps' atlas needs {extent[0]} x {extent[1]} "
                f"texels, past this context's limit of {min(limit, self.max_size)}; use a "
                "smaller shadow_map_size or fewer casting lights"
            )
        texture = self.ctx.texture(extent, 1, dtype="f4")
        texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        fbo = self.ctx.framebuffer(color_attachments=[texture])
        self._release_atlas()
        self._atlas = (extent, texture, fbo)
        return texture, fbo

    def _clear_pass(self, work: _FrameWork) -> None:
        """The background, inside the frame's box."""
        work.target.clear(work.scene.bC, work.box)

    def _bind_pass(self, work: _FrameWork) -> None:
        """Each draw's program and vertex array: the multi-draws of neighbours drawn with
        one program (``_instance_runs``), then one per other object and shading (two
        under the budget), with its own index buffer where it draws a subset or an
        order."""
        kind, painter = layout_kind(work.opts), work.painter
        memo: dict[tuple[Any, ...], dict[str, ProgramKey]] = {}
        grouped: set[int] = set()
        if self.instancing and frame_instanceable(work.scene, work.opts, work.frame, work.model):
            grouped = self._instance_runs(work, memo)
        for n, item in enumerate(work.frame.items):
            if n in grouped:
                continue
            keys = self._program_keys(work.scene, work.opts, item, memo)
            for k, shading in enumerate(work.shadings):
                split = work.split[n]
                faces = None if split is None else np.flatnonzero(split == k)
                program = self.programs.get(keys[shading], work.model)
                # objects may share a mesh (and its buffers): dynamic index buffers are the
                # item's own
                role = f"{shading}#{n}" if (painter or faces is not None) else None
                reverse = work.prepass and role is None
                buffers = work.buffers[n]
                vao = buffers.vertex_array(item.mesh, kind, program, role, item.material, reverse)
                if role is not None and not painter:
                    assert faces is not None  # the pre-pass shades them in reverse order
                    reverse_faces = faces[::-1] if work.prepass else faces
                    buffers.write_faces(item.mesh, kind, role, reverse_faces)
                work.draws[n, k] = (item, program, vao)
                work.faces_of[n, k] = faces
        work.draws = dict(sorted(work.draws.items()))  # the draw order
        work.chosen["alone"] = len(work.frame.items) - len(grouped)

    def _instance_runs(
        self, work: _FrameWork, memo: dict[tuple[Any, ...], dict[str, ProgramKey]]
    ) -> set[int]:
        """Each run of neighbouring objects drawn with one program and culling sign
        becomes one multi-draw (glshade.gl.instancing) over the shared buffers of their
        meshes (``_pool``): its first draw's entry holds the INSTANCED program and the
        pool's vertex array, its commands (one per run of neighbours of one mesh) and
        rows (in the order drawn) go into the frame's command buffer and instance table,
        uploaded once; runs past the table's most rows (the context's texture size) are
        drawn object by object. A frame that may be instanced has one shading, so each
        object one draw (n, 0). Returns the objects drawn so."""
        kind, items, stacked = layout_kind(work.opts), work.frame.items, work.frame.stacked
        assert stacked is not None  # prepare_frame's frames have it
        found, total, facts = [], 0, work.facts
        shapes = facts.get(("shapes", work.frame.orthographic))  # the objects' alone
        if shapes is None:
            shapes = [
                self._program_shape(item, instanced=True) if item_instanceable(item) else None
                for item in items
            ]
            facts["shapes", work.frame.orthographic] = shapes
        culls = stacked.cull.tolist()
        keys: list[Hashable | None]
        keys = [None if s is None else (s, c) for s, c in zip(shapes, culls, strict=True)]
        if not self._multi_draw:  # one draw a command: runs of one mesh (draw_commands)
            meshes = stacked.mesh_of.tolist()
            keys = [None if k is None else (k, m) for k, m in zip(keys, meshes, strict=True)]
        for start, stop in runs(keys):
            if total + stop - start <= self.max_table_rows:
                found.append((start, stop))
                total += stop - start
        if not found:
            return set()
        grouped = np.concatenate([np.arange(start, stop) for start, stop in found])
        # each mesh once, where the grouped objects first meet it (Stacked.mesh_of)
        firsts = np.sort(grouped[np.unique(stacked.mesh_of[grouped], return_index=True)[1]])
        firsts_list = firsts.tolist()
        pool = self._pool(
            kind, [items[n] for n in firsts_list], [work.buffers[n] for n in firsts_list]
        )
        slot_of = np.zeros(len(stacked.mesh_of), dtype=np.int64)  # by mesh number
        slot_of[stacked.mesh_of[firsts]] = pool.slots([items[n].mesh for n in firsts_list])
        if self._rows is None:  # one row a texel row of the table, at most
            rows_of = np.arange(int(self.ctx.info["GL_MAX_TEXTURE_SIZE"]), dtype="i4")
            self._rows = self.ctx.buffer(rows_of.tobytes())
        if self._table is None:  # its GL name is kept: the pool's vertex arrays read it
            self._table = self.ctx.buffer(reserve=4096, dynamic=True)
        row_texels = FIXED_TEXELS + len(items[grouped[0]].light_position)
        rows: list[DrawItem] = []
        orders: list[np.ndarray] = []  # the rows' items, by position in the frame
        drawn: list[np.ndarray] = []
        n_commands, fetched = 0, False
        mode = FRAGMENT_FETCHES if self._fragment_fetches_pay(work) else VARYINGS
        work.chosen["instancing"] = "fragment fetches" if mode == FRAGMENT_FETCHES else "varyings"
        for start, stop in found:
            item = items[start]
            key = self._program_keys(work.scene, work.opts, item, memo, instanced=mode)
            program = self.programs.get(key[work.shadings[0]], work.model)
            used = [name for name in pool.names if name in program]
            fmt = _vertex_format(pool.names, program)
            buffers = (self._rows, self._table, row_texels)
            vao = pool.vertex_array(program, fmt, used, *buffers, work.prepass)
            fetched = fetched or fetches(program)
            members = list(items[start:stop])
            order = np.arange(start, stop)
            if work.prepass:
                members.reverse()  # as drawn
                order = order[::-1]
            drawn.append(commands(slot_of[stacked.mesh_of[order]], pool, len(rows)))
            rows += members
            orders.append(order)
            first = stop - 1 if work.prepass else start  # the run's first draw in that order
            work.draws[first, 0] = (items[first], program, vao)
            work.faces_of[first, 0] = None
            work.instanced[first, 0] = (n_commands, len(drawn[-1]))
            n_commands += len(drawn[-1])
        work.chosen["instanced"] = len(rows)
        order = np.concatenate(orders)
        # the materials' columns in this order (the objects' own), kept with the crowd
        # for the last order drawn (the runs change with the culling signs)
        materials = facts.get("materials")
        if materials is None or materials[0] != order.tobytes():
            materials = facts["materials"] = (order.tobytes(), {})
        table = instance_table(rows, stacked, order, materials[1])
        self._upload_instances(table, np.concatenate(drawn), fetched)
        return set(grouped.tolist())

    def _fragment_fetches_pay(self, work: _FrameWork) -> bool:
        """Whether a frame's multi-draws take the programs whose fragment stage fetches
        its per-object values from the instance table (``instancing.FRAGMENT_FETCHES``)
        over those that get them as flat varyings, where the cost model says it pays
        (COSTS): the varyings cost per triangle (stored per vertex, set up per
        triangle), the fetches per shaded fragment. Triangles: the frame's; fragments:
        the last frame's of the same objects and size (the pre-pass model's occlusion
        query), else the box's pixels (so a crowd's first frame takes varyings); both
        count the objects drawn alone too."""
        costs = self.costs
        fragments = self._last_fragments(work.query_key, work.opts.samples)
        if fragments is None:
            fragments = work.box[2] * work.box[3]
        varyings = _triangles(work.frame, work.facts) * costs["instance_varyings"]
        return bool(varyings > fragments * costs["instance_fetch"])

    def _pool(self, kind: str, items: list[DrawItem], buffers: list[_MeshBuffers]) -> MeshPool:
        """The shared vertex and index buffers of these objects' meshes in layout
        ``kind``, made once per set of meshes (a moving crowd uploads nothing); the
        latest POOLS_KEPT are kept."""
        unique = {id(item.mesh): (item, b) for item, b in zip(items, buffers, strict=True)}
        key = (kind, frozenset(unique))
        pool = self._pools.get(key)
        # a gone mesh's id, reused by a new one; none can be where no mesh went since the
        # frame's sweep, which released every pool of a gone mesh
        if pool is not None and self._deaths[0] != self._swept and not pool.alive():
            self._pools.pop(key).release()
            pool = None
        if pool is None:
            parts, names = [], set()
            for item, b in unique.values():
                data, attributes = b.layout_rows(item.mesh, item.material, kind)
                parts.append((data, b.faces(item.mesh, kind)))
                names.add(tuple(attributes))
            assert len(names) == 1, names  # uniform, untextured materials: one layout
            meshes = [item.mesh for item, _ in unique.values()]
            pool = MeshPool(self.ctx, meshes, parts, list(names.pop()), self._gone)
            self._pools[key] = pool
            while len(self._pools) > POOLS_KEPT:
                self._pools.popitem(last=False)[1].release()
        self._pools.move_to_end(key)
        return pool

    def _upload_instances(self, table: np.ndarray, drawn: np.ndarray, fetched: bool) -> None:
        """The frame's instance table into its buffer and, where a program ``fetched``
        part of its row, its RGBA32F texture (kept while its size holds), and its draw
        commands into theirs (kept while they fit)."""
        raw = np.ascontiguousarray(table).tobytes()
        if fetched:
            size = (table.shape[1], table.shape[0])
            if self._instances is None or self._instances.size != size:
                if self._instances is not None:
                    self._instances.release()
                self._instances = self.ctx.texture(size, 4, dtype="f4")
                self._instances.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._instances.write(raw)
        self._table = self._write_buffer(self._table, raw)
        self._command_words, self._row_texels = drawn.astype(np.uint32), table.shape[1]
        self._commands = self._write_buffer(self._commands, self._command_words.tobytes())

    def _write_buffer(self, buffer: moderngl.Buffer | None, raw: bytes) -> moderngl.Buffer:
        """``raw`` into ``buffer``: grown where it is too small (orphaned, so its GL name,
        which vertex arrays hold, stays), made where it is None."""
        if buffer is None:
            buffer = self.ctx.buffer(reserve=max(len(raw), 4096), dynamic=True)
        elif buffer.size < len(raw):
            buffer.orphan(len(raw))
        buffer.write(raw)
        return buffer

    def _depth_pass(self, work: _FrameWork) -> None:
        """The draws under a depth test, counted by an occlusion query (the pre-pass
        model's measure): depth only first where the pre-pass pays, then shading where
        the depth is the stored one, all in reverse order (draws and their faces), so a
        tie goes to the earlier face; else the shading pass alone."""
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.depth_func = ">" if self.reversed_z else "<"
        key = work.query_key
        query, _ = self._queries.pop(key, (None, False))
        if query is None and len(self._queries) >= QUERIES_KEPT:
            query = self._queries.pop(next(iter(self._queries)))[0]  # moderngl frees none
        if query is None:
            query = self.ctx.query(samples=True)
        order = list(work.draws)
        draw_args = (order, work.draws, work.faces_of, work.frame, work.written, work.instanced)
        if work.prepass:
            order.reverse()
            self.gl.glColorMask(0, 0, 0, 0)
            with query:
                self._draw_items(*draw_args)
            self.gl.glColorMask(1, 1, 1, 1)
            self.gl.glDepthMask(0)
            self.ctx.depth_func = "=="
            self._draw_items(*draw_args)
            self.gl.glDepthMask(1)
        else:
            with query:
                self._draw_items(*draw_args)
        self._queries[key] = (query, True)  # read next frame: it has long finished

    def _painter_pass(self, work: _FrameWork) -> None:
        """The painter's order over all objects' triangles together, no depth test: each
        draw's index buffer holds its faces in that order, drawn in runs of one draw."""
        self.ctx.disable(moderngl.DEPTH_TEST)
        kind, shadings = layout_kind(work.opts), work.shadings
        obj, face = painter_order(work.scene)
        n_of = {item.index: n for n, item in enumerate(work.frame.items)}
        item_of = np.array([n_of[o] for o in obj], dtype=np.int64)
        shading_of = np.zeros(len(obj), dtype=np.int64)
        for n, s in enumerate(work.split):
            if s is not None:
                here = item_of == n
                shading_of[here] = s[face[here]]
        draw_of = item_of * len(shadings) + shading_of
        start: dict[tuple[int, int], int] = {}
        for (n, k), (item, _, _) in work.draws.items():
            mine = draw_of == n * len(shadings) + k
            work.buffers[n].write_faces(item.mesh, kind, f"{shadings[k]}#{n}", face[mine])
            start[n, k] = 0
        for run, a, b in painter_runs(draw_of):
            n, k = divmod(run, len(shadings))
            item, program, vao = work.draws[n, k]
            self._cull(item)
            self._set_uniforms(program, work.frame, item, work.written)
            self._bind_textures(item.material)
            vao.render(moderngl.TRIANGLES, vertices=3 * (b - a), first=3 * start[n, k])
            start[n, k] += b - a

    def _draw_items(
        self,
        order: list[tuple[int, int]],
        draws: dict[tuple[int, int], tuple[DrawItem, moderngl.Program, Any]],
        faces_of: dict[tuple[int, int], np.ndarray | None],
        frame: Frame,
        written: set[int],
        instanced: dict[tuple[int, int], tuple[int, int]],
    ) -> None:
        """Draw ``draws`` in ``order``, culling the faces each DrawItem says may go; a
        draw of ``instanced`` is a multi-draw of its (first, count) of the frame's draw
        commands."""
        for nk in order:
            item, program, vao = draws[nk]
            faces = faces_of[nk]
            count = len(item.mesh.faces) if faces is None else len(faces)
            first, n_commands = instanced.get(nk, (0, 0))
            if n_commands:  # glshade.gl.instancing: the run's objects in one
                self._cull(item)
                self._set_frame_uniforms(program, frame, written)  # the object's: the table
                assert self._commands is not None
                if fetches(program):  # some of its row by texelFetch (either stage)
                    assert self._instances is not None
                    self._instances.use(location=INSTANCE_UNIT)
                    _write_uniform(program, "u_instances", INSTANCE_UNIT)
                if self._multi_draw:
                    vao.render_indirect(self._commands, moderngl.TRIANGLES, n_commands, first)
                else:  # below GL 4.3: the same commands, one instanced draw each
                    assert self._rows is not None and self._table is not None
                    words = self._command_words[first : first + n_commands]
                    buffers = (self._rows, self._table, self._row_texels)
                    draw_commands(self.gl, program, vao, words, *buffers)
            elif count:
                self._cull(item)
                self._set_uniforms(program, frame, item, written)
                self._bind_textures(item.material)
                vao.render(moderngl.TRIANGLES, vertices=3 * count)

    def _cull(self, item: DrawItem) -> None:
        """Cull the faces the item says may go (prepare.cull_sign), or none."""
        if item.cull:
            self.ctx.enable(moderngl.CULL_FACE)
            self.ctx.cull_face = "back" if item.cull > 0 else "front"
        else:
            self.ctx.disable(moderngl.CULL_FACE)

    def _choose_prepass(
        self,
        scene: Scene,
        opts: RenderOptions,
        frame: Frame,
        box: tuple[int, int, int, int],
        key: tuple[Any, ...],
        facts: dict[Any, Any] | None = None,
    ) -> bool:
        """The depth pre-pass where the cost model says it pays (COSTS): it saves shading
        the fragments that pass the depth test but are later overdrawn, and costs a
        second transform and rasterisation of every triangle plus a depth-only fragment
        for each of those fragments. Fragments: the last frame of the same objects and
        size and samples (an occlusion query); covered pixels: at most the box."""
        if opts.depth_prepass != "auto":
            return opts.depth_prepass == "on"
        fragments = self._last_fragments(key, opts.samples)
        if fragments is None:
            return False
        covered = min(fragments, box[2] * box[3])
        costs = self.costs
        shade = costs["fragment"] + costs["fragment_light"] * len(scene.lights)
        if opts.shading != "phong":
            shade = costs["fragment_gouraud"]
        triangles = _triangles(frame, facts)
        saved = (fragments - covered) * shade  # shaded once per pixel, not per sample
        spent = triangles * costs["triangle"] + fragments * costs["depth_fragment"] * opts.samples
        return bool(saved > spent)

    def _last_fragments(self, key: tuple[Any, ...], samples: int) -> float | None:
        """The fragments the last frame of ``key`` (the same objects and size) shaded, by
        its occlusion query (samples passed, per sample under MSAA), or None where none
        has come back: what the cost models (pre-pass, split, fragment fetches) count."""
        query, done = self._queries.get(key, (None, False))
        return query.samples / samples if query is not None and done else None

    def _split_pays(self, work: _FrameWork) -> bool:
        """The error budget's split where the cost model says it pays (COSTS), else the
        plain frame (Phong everywhere: never less accurate). It saves, on each fragment
        of a triangle kept Gouraud, Phong's shading less Gouraud's; it costs the
        estimate: a fixed part and a part per triangle (and per triangle and light),
        the split's second draw and index writes included. Fragments: the last frame's
        of the same objects and size (the pre-pass model's occlusion query), else the
        box's pixels; the share kept Gouraud: the last split's of the same objects,
        else all of them (the most it can save)."""
        costs, lights = self.costs, len(work.scene.lights)
        box = work.box
        fragments = self._last_fragments(work.query_key, work.opts.samples)
        if fragments is None:
            fragments = box[2] * box[3]
        kept = self._kept_gouraud.get(work.query_key, 1.0)
        shade = costs["fragment"] + costs["fragment_light"] * lights - costs["fragment_gouraud"]
        saved = fragments * kept * shade
        triangles = _triangles(work.frame, work.facts)
        per_triangle = costs["estimate_triangle"] + costs["estimate_triangle_light"] * lights
        spent = costs["estimate_base"] + triangles * per_triangle
        return bool(saved >= spent)

    def _split(
        self,
        scene: Scene,
        frame: Frame,
        opts: RenderOptions,
        buffers: list[_MeshBuffers],
        written: set[int],
        model: Any = None,
        query_key: tuple[Any, ...] = (),
    ) -> list[np.ndarray | None]:
        """The error budget: per item, each face's shading, 0 (Gouraud) where its
        estimated Gouraud error is within ``opts.max_error``, 1 (Phong) elsewhere, by the
        model's lighting (default: glshade's), its GLSL on the GPU and its NumPy beyond
        the tables."""
        t0 = time.perf_counter()
        assert opts.max_error is not None
        kind = layout_kind(opts)
        out: list[np.ndarray | None] = []
        phong_faces = [np.zeros(0, dtype=np.int64) for _ in scene.items]
        worst = 0.0
        for item, b in zip(frame.items, buffers, strict=True):
            error = np.zeros(len(item.mesh.faces), dtype=np.float32)
            keys = self._program_keys(scene, opts, item)
            lit = "estimate_faces" in keys  # else Gouraud is Phong: no estimate
            _, n_rows = _table_size(max(3 * len(item.mesh.faces), len(item.mesh.vertices)))
            if lit and n_rows > self.max_table_rows:
                functions = None if model is None else model.numpy_lighting
                error = gouraud_error(frame, item, opts, lighting=functions).astype(np.float32)
            elif lit:
                corners, faces_program = (
                    self.programs.get(keys[role], model)
                    for role in ("estimate_corners", "estimate_faces")
                )
                self._set_uniforms(corners, frame, item, written)
                self._set_uniforms(faces_program, frame, item, written)
                error = b.estimate(item.mesh, item.material, kind, corners, faces_program)
            phong = error > opts.max_error
            worst = max(worst, float(error[~phong].max(initial=0.0)))
            out.append(phong.astype(np.int64))
            phong_faces[item.index] = np.flatnonzero(phong)
        n_phong = sum(len(f) for f in phong_faces)
        if len(self._kept_gouraud) >= QUERIES_KEPT:  # the oldest goes
            self._kept_gouraud.pop(next(iter(self._kept_gouraud)))
        self._kept_gouraud[query_key] = 1.0 - n_phong / max(scene.n_faces, 1)
        self._last_split = {
            "phong_faces": phong_faces,
            "triangles_phong": n_phong,
            "triangles_gouraud": scene.n_faces - n_phong,
            "estimated_max_error": worst,
            "estimate_seconds": time.perf_counter() - t0,
        }
        return out

    def _program_keys(
        self,
        scene: Scene,
        opts: RenderOptions,
        item: DrawItem,
        memo: dict[tuple[Any, ...], dict[str, ProgramKey]] | None = None,
        instanced: bool | int = False,
    ) -> dict[str, ProgramKey]:
        """The programs one object draws with in this frame (``object_program_keys``);
        ``memo``: the frame's keys by what they depend on (a crowd has few such)."""
        material = item.material
        textures = material.maps[1]
        orthographic = item.view_offset is not None  # SPEC section 15
        shape = self._program_shape(item, instanced)
        keys = None if memo is None else memo.get(shape)
        if keys is None:
            keys = object_program_keys(
                opts,
                scene.light_counts,
                material.per_vertex,
                textures,
                item.rescaled,
                orthographic=orthographic,
                shadow_tiles=tile_count(scene, opts),  # SPEC section 14
                instanced=instanced,
            )
            if memo is not None:
                memo[shape] = keys
        return keys

    @staticmethod
    def _program_shape(item: DrawItem, instanced: bool | int = False) -> tuple[Any, ...]:
        """What of an object its programs depend on in a frame (``_program_keys``): objects
        of one shape draw with the same programs."""
        material = item.material
        orthographic = item.view_offset is not None  # SPEC section 15
        textures = tuple(material.maps[1].items())
        return (material.per_vertex, textures, item.rescaled, orthographic, instanced)

    def _set_frame_uniforms(
        self, program: moderngl.Program, frame: Frame, written: set[int]
    ) -> None:
        """Write the frame's uniforms, once per program and frame."""
        if program.glo not in written:
            for name, value in frame_uniforms(frame).items():
                _write_uniform(program, name, value)
            written.add(program.glo)

    def _set_uniforms(
        self, program: moderngl.Program, frame: Frame, item: DrawItem, written: set[int]
    ) -> None:
        """Write the frame's uniforms (once per program and frame) and the object's."""
        self._set_frame_uniforms(program, frame, written)
        if frame.shadows is not None and frame.shadows.tiles:
            for name, value in item_shadow_uniforms(item, frame.shadows).items():
                _write_uniform(program, name, value)
        data = self._item_bytes.get(id(item))  # the frame's items live through the frame
        if data is None:
            self._item_bytes = _items_bytes(frame.items)
            data = self._item_bytes[id(item)]
        for name, raw in data.items():
            uniform = program.get(name, None)  # a dict lookup ('in' walks every member)
            if isinstance(uniform, moderngl.Uniform):
                uniform.write(raw)


def _uniform_bytes(value: Any) -> bytes:
    """A uniform's value as GL reads it: ints as int32, the rest float32."""
    integer = isinstance(value, int) or (isinstance(value, np.ndarray) and value.dtype.kind in "iu")
    return np.asarray(value, dtype="i4" if integer else "f4").tobytes()


def _write_uniform(program: moderngl.Program, name: str, value: Any) -> None:
    """Write ``value`` to the program's uniform ``name``, if it has one (ints as int32)."""
    uniform = program.get(name, None)  # a dict lookup ('name in program' walks them all)
    if uniform is not None and value is not None:
        assert isinstance(uniform, moderngl.Uniform)
        uniform.write(_uniform_bytes(value))


def _items_bytes(items: tuple[DrawItem, ...]) -> dict[int, dict[str, bytes]]:
    """``item_uniforms`` of every item as bytes (``_uniform_bytes``), by the item's id: a
    float array of the same shape in every item (the matrices, the relative camera and
    lights) is cast to float32 for all items in one stacked cast, the same bytes as item
    by item."""
    values = [item_uniforms(item) for item in items]
    names = {name: None for v in values for name in v}  # every item's, in order
    columns: dict[str, list[bytes | None]] = {}
    for name in names:
        column = [v.get(name) for v in values]
        arrays = [c for c in column if isinstance(c, np.ndarray) and c.dtype.kind == "f"]
        if len(arrays) == len(column) and all(a.shape == arrays[0].shape for a in arrays):
            columns[name] = [row.tobytes() for row in np.stack(arrays).astype("f4")]
        else:
            columns[name] = [None if c is None else _uniform_bytes(c) for c in column]
    return {
        id(item): {n: raw for n, c in columns.items() if (raw := c[k]) is not None}
        for k, item in enumerate(items)
    }
