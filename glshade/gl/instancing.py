"""Instanced draws: many objects drawn with one program in one multi-draw call.

Each object of a crowd otherwise costs a program bind, a dozen uniform writes and a draw.
Objects next to each other in the draw order that are drawn with one program (their
meshes' uniform, untextured materials) and one culling sign are drawn as one multi-draw
instead (``glMultiDrawElementsIndirect``, GL 4.3; below it, runs of one mesh, one
instanced draw each: ``draw_commands``): their meshes live in one shared vertex and index
buffer (a ``MeshPool``, kept while the crowd's set of meshes is drawn, so a moving crowd
uploads its meshes once), each command draws one mesh's faces at its base vertex, as many
instances as there are neighbours of that mesh, from its base instance. Their per-object
uniforms (``binding.item_uniforms``: the matrices, the camera and the point lights
relative to the object's own centre, its material and index) go into one RGBA32F table
uploaded once per frame (a buffer, and the same bytes as a texture where a program
fetches), one row per object, packed into FIXED_TEXELS texels (13) and one per point
light. An INSTANCED program (``program.program_key(..., instanced=True)``,
shaders/instancing_*.glsl) reads its row in its vertex stage as instanced attributes over
the table's buffer (``in_row``), as many texels as GL's least VERTEX_ATTRIBUTES (16)
attributes leave beside the mesh's own (its position and normal, and the centroid where
it lights there) and, where it needs one, the row's number (an instanced attribute that
counts from the command's base instance), and the rest (the point lights, and the last
fixed texel beside a centroid) by ``texelFetch`` at that number (reading all of the row
as attributes, where it fits, measured within the noise of fetching part of it). Its
fragment stage (the camera, material, index and lights) takes the values as flat varyings
(VARYINGS), or fetches them from the table at the row's number, its one flat varying
(FRAGMENT_FETCHES): flat varyings cost per vertex and triangle (llvmpipe stores them per
vertex and sets them up per triangle: a 1,000-object crowd's draws took 1.2 to 1.3 times
the merged mesh's), fetches per fragment (10 objects filling the frame's box draw slower
so), and the renderer takes the cheaper per frame by its cost model, from a crowd's second
frame on (the first has no fragment count yet and takes the box's pixels). The table holds the
float32 values the uniforms would, so a multi-draw's pixels are those of the objects
drawn one by one: only neighbours in the draw order are grouped, drawn in that order (the
first drawn keeps winning a depth tie), and precision is the same (each object's
positions are still relative to its own centre, subtracted in float64, SPEC section 8).

The row's layout is stated once, by the lines of shaders/instancing_vertex.glsl that read
it (``ROW_LAYOUT``, ``ROW_LINES``), which program.py puts in the fragment stage's prelude
too.
"""

from __future__ import annotations

import ctypes
import dataclasses
import re
import weakref
from collections.abc import Callable, Hashable, Sequence
from typing import TYPE_CHECKING, Any, cast

import moderngl
import numpy as np

from ..glsl import read_shader
from .binding import uniform_columns
from .rawgl import GL_ARRAY_BUFFER, GL_FLOAT, GL_INT, GL_TRIANGLES, GL_UNSIGNED_INT, RawGL

if TYPE_CHECKING:
    from ..prepare import DrawItem, Frame, Stacked
    from ..scene import Mesh, RenderOptions, Scene

__all__ = [
    "COMMAND_WORDS",
    "FIXED_TEXELS",
    "FRAGMENT_FETCHES",
    "INSTANCE_UNIFORMS",
    "INSTANCE_UNIT",
    "MAX_INSTANCED_LIGHTS",
    "MIN_INSTANCES",
    "ROW_LAYOUT",
    "ROW_LINES",
    "VARYINGS",
    "VERTEX_ATTRIBUTES",
    "MeshPool",
    "RowField",
    "commands",
    "draw_commands",
    "fetches",
    "frame_instanceable",
    "instance_table",
    "item_instanceable",
    "layout_lines",
    "row_layout",
    "runs",
]

#: INSTANCED's values (``program_key``'s ``instanced``): the fragment stage's per-object
#: values come as flat varyings, or it fetches them from the table at the row's number
VARYINGS, FRAGMENT_FETCHES = 1, 2
INSTANCE_UNIT = 6  # the table's texture unit (materials use units 0 to 2, shadows 7)
MIN_INSTANCES = 2  # a run this long is drawn as one: one object gains nothing
# point lights an instanced draw takes: each is a flat varying of the fragment stage, and
# 16 + 3 x 8 components leave room for the shaders' own within GL 3.3's least 64
MAX_INSTANCED_LIGHTS = 8
# a draw command of glMultiDrawElementsIndirect: count, instanceCount, firstIndex,
# baseVertex, baseInstance (uint32 each)
COMMAND_WORDS = 5


@dataclasses.dataclass(frozen=True)
class RowField:
    """Where one uniform lies in an object's row of the instance table.

    Attributes
    ----------
    first : int
        Its first texel.
    texels : int or None
        How many texels it takes (a matrix's columns: 4 or 3, or its rows), None for one
        per point light.
    channels : (int, int)
        The components of each texel it takes, as a slice: (0, 4), (0, 3) or (3, 4).
    rows : bool
        A matrix's first ``texels`` rows (read through ``transpose``; the rows left out
        are the identity's, which the prelude fills in), not its columns.
    """

    first: int
    texels: int | None
    channels: tuple[int, int]
    rows: bool = False


_LAYOUT_BEGIN, _LAYOUT_END = "// row layout", "// end of the row layout"
_FIELD = re.compile(r"^\s*(u_\w+)(\[i\])?\s*=\s*(.+);\s*$")
_TEXEL = re.compile(r"TEXEL\((\d+)( \+ i)?\)(\.[xyzw]+)?")


def layout_lines(text: str) -> tuple[int, list[str]]:
    """A vertex prelude's row layout lines, ``// row layout`` to ``// end of the row
    layout``, and the number of the first.

    Parameters
    ----------
    text : str
        The text of shaders/instancing_vertex.glsl.

    Returns
    -------
    (int, list of str)
        The first line's number (from 1) and the lines, as they are.

    Raises
    ------
    ValueError
        No such lines.
    """
    lines = [line.strip() for line in text.split("\n")]
    if _LAYOUT_BEGIN not in lines or _LAYOUT_END not in lines:
        raise ValueError(f"text: no {_LAYOUT_BEGIN!r} ... {_LAYOUT_END!r} lines")
    first, last = lines.index(_LAYOUT_BEGIN), lines.index(_LAYOUT_END)
    return first + 1, text.split("\n")[first : last + 1]


def row_layout(text: str) -> dict[str, RowField]:
    """The row layout a vertex prelude's lines between ``// row layout`` and ``// end of
    the row layout`` read: each ``u_name = ...TEXEL(i)...;`` line, its texels in order
    (``TEXEL(k + i)`` in a loop over the point lights: one texel per light; a matrix read
    through ``transpose(``: its rows).

    Parameters
    ----------
    text : str
        The text of shaders/instancing_vertex.glsl.

    Returns
    -------
    dict of str to RowField
        By uniform name, in the order of the lines.

    Raises
    ------
    ValueError
        No layout, a line that reads no texel, texels out of order or with different
        components, or point lights' texels that do not follow the others.

    Examples
    --------
    >>> row_layout('''// row layout
    ...     u_m = mat2(TEXEL(0).xy, TEXEL(1).xy);
    ...     u_s = TEXEL(0).w;
    ...     u_a = mat4(transpose(mat3x4(TEXEL(2), TEXEL(3), TEXEL(4))));
    ...     u_light_position[i] = TEXEL(5 + i).xyz;
    ... // end of the row layout''')["u_a"]
    RowField(first=2, texels=3, channels=(0, 4), rows=True)
    """
    layout: dict[str, RowField] = {}
    for line in layout_lines(text)[1][1:-1]:
        line = line.strip()
        match = _FIELD.match(line)
        if match is None:
            continue  # a loop, a brace or a preprocessor line
        name, per_light, expression = match.groups()
        texels = _TEXEL.findall(expression)
        indices = [int(t[0]) for t in texels]
        swizzles = {t[2] or ".xyzw" for t in texels}
        if (
            not texels
            or len(swizzles) != 1
            or indices != list(range(indices[0], indices[0] + len(indices)))
        ):
            raise ValueError(
                f"text: {line!r} must read consecutive texels, each the same components"
            )
        swizzle = swizzles.pop()[1:]
        lo = "xyzw".index(swizzle[0])
        if "xyzw"[lo : lo + len(swizzle)] != swizzle:
            raise ValueError(f"text: {line!r} must read consecutive components")
        layout[name] = RowField(
            indices[0],
            None if per_light else len(indices),
            (lo, lo + len(swizzle)),
            "transpose(" in expression,
        )
    fixed = max((f.first + f.texels for f in layout.values() if f.texels is not None), default=0)
    if any(f.texels is None and f.first != fixed for f in layout.values()):
        raise ValueError(f"text: the point lights' texels must start at texel {fixed}")
    return layout


def _define(text: str, name: str) -> int:
    """The integer a ``#define name k`` line of ``text`` gives."""
    return int(re.findall(rf"^#define {name} (\d+)\b", text, re.M)[0])


_VERTEX_PRELUDE = read_shader("instancing_vertex.glsl")
#: Each per-object uniform's place in a row, read from shaders/instancing_vertex.glsl.
ROW_LAYOUT = row_layout(_VERTEX_PRELUDE)
#: The lines that read it (``layout_lines``), which program.py puts in the fragment
#: stage's prelude too: the layout is stated once.
ROW_LINES = layout_lines(_VERTEX_PRELUDE)
#: The uniforms an INSTANCED program reads per object: their declarations are left out of
#: its text (program.py), and shaders/instancing_*.glsl declare globals of the same names.
INSTANCE_UNIFORMS = tuple(ROW_LAYOUT)
#: Texels of a row before the point lights' (program.py defines it for the shaders).
FIXED_TEXELS = max(f.first + f.texels for f in ROW_LAYOUT.values() if f.texels is not None)
#: The vertex attributes an INSTANCED program shares out between its mesh's and its row's
#: (GL's least GL_MAX_VERTEX_ATTRIBS): how many of the row's texels it reads as
#: attributes, not by texelFetch, is its own (``in_row``'s length; instancing_vertex.glsl).
VERTEX_ATTRIBUTES = _define(_VERTEX_PRELUDE, "VERTEX_ATTRIBUTES")


def frame_instanceable(scene: Scene, opts: RenderOptions, frame: Frame, model: Any) -> bool:
    """Whether this frame's draws may be instanced: depth-tested draws of whole objects
    (no painter's order, no error budget's split), no shadow maps, spot lights or
    orthographic camera (their per-object uniforms are not in the table), at most
    MAX_INSTANCED_LIGHTS point lights, glshade's own lighting (a ShadingModel's text is
    the user's).

    Parameters
    ----------
    scene : Scene
    opts : RenderOptions
        The frame's options, as its passes use them (a budget that does not pay is gone).
    frame : Frame
    model : ShadingModel or None

    Returns
    -------
    bool
    """
    return (
        opts.visibility != "painter"
        and opts.max_error is None
        and (frame.shadows is None or not frame.shadows.tiles)
        and not frame.orthographic
        and scene.light_counts[2] == 0
        and scene.light_counts[0] <= MAX_INSTANCED_LIGHTS
        and model is None
    )


def item_instanceable(item: DrawItem) -> bool:
    """Whether an object may be one instance of a draw: its material is uniform and
    untextured (per-vertex coefficients are attributes, textures are bound per object).

    Parameters
    ----------
    item : DrawItem

    Returns
    -------
    bool
    """
    material = item.material
    return not material.per_vertex and not material.maps[0]


def instance_table(
    items: Sequence[DrawItem],
    stacked: Stacked | None = None,
    rows: np.ndarray | None = None,
    kept: dict[str, np.ndarray] | None = None,
) -> np.ndarray:
    """The rows of ``items``' instances: each its ``item_uniforms`` (``uniform_columns``)
    cast to float32, laid out as ROW_LAYOUT says (the texels shaders/instancing_vertex.glsl reads).

    Parameters
    ----------
    items : sequence of DrawItem
        Of one frame (the same number of point lights), in the order drawn.
    stacked : Stacked, optional
        The frame's stacked arrays, of which ``items`` are the rows ``rows``: the values
        it holds are gathered from it for all items at once (``uniform_columns``).
    rows : (len(items),) int, optional
    kept : dict, optional
        The materials' columns of the same objects in the same order, kept by the
        caller between frames (``uniform_columns``).

    Returns
    -------
    numpy.ndarray
        (len(items), FIXED_TEXELS + lights, 4) float32.

    Examples
    --------
    >>> instance_table([]).shape
    (0, 13, 4)
    """
    n, n_lights = len(items), len(items[0].light_position) if items else 0
    # float32 at once: each value is cast as it is placed, the bits a float64 table's
    # cast would give
    table = np.zeros((n, FIXED_TEXELS + n_lights, 4), dtype=np.float32)
    if not items:
        return table
    # matrices transposed: row i is GL's column i
    columns = uniform_columns(items, ROW_LAYOUT, stacked, rows, kept)
    for name, field in ROW_LAYOUT.items():
        lo, hi = field.channels
        texels = n_lights if field.texels is None else field.texels
        values = columns[name]
        if field.rows:  # the matrix's first rows (the others are the identity's)
            values = values.swapaxes(1, 2)[:, :texels]
        table[:, field.first : field.first + texels, lo:hi] = values.reshape(n, texels, hi - lo)
    return table


def runs(keys: Sequence[Hashable | None]) -> list[tuple[int, int]]:
    """The (start, stop) of each run of at least MIN_INSTANCES equal keys next to each
    other; a None key is never part of a run.

    Parameters
    ----------
    keys : sequence of hashable or None
        One per draw, in draw order: what must be shared to draw as one.

    Returns
    -------
    list of (int, int)

    Examples
    --------
    >>> runs(["a", "a", "b", None, None, "a", "a", "a"])
    [(0, 2), (5, 8)]
    """
    out = []
    start = 0
    for k in range(1, len(keys) + 1):
        if k == len(keys) or keys[k] != keys[start] or keys[k] is None:
            if keys[start] is not None and k - start >= MIN_INSTANCES:
                out.append((start, k))
            start = k
    return out


class MeshPool:
    """Meshes of one vertex layout in one vertex buffer and one index buffer, each at its
    base vertex and first index; the faces are the meshes' own (not offset: each draw
    command adds its mesh's base vertex). Its vertex arrays read the row of each instance
    from an instanced attribute over ``rows`` (0, 1, 2, ...), which GL starts at the
    command's base instance.

    Parameters
    ----------
    ctx : moderngl.Context
    meshes : sequence of Mesh
        Distinct meshes (kept by weak reference: the pool is dead once one is gone).
    parts : sequence of (numpy.ndarray, numpy.ndarray)
        Per mesh, its layout's vertex rows (V, k) float32 and its faces (T, 3), rows of
        those.
    names : sequence of str
        The vertex rows' attributes, as the vertex shaders call them.
    gone : callable, optional
        Called (with the weak reference) as a mesh of the pool goes.
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        meshes: Sequence[Mesh],
        parts: Sequence[tuple[np.ndarray, np.ndarray]],
        names: Sequence[str],
        gone: Callable[[Any], None] | None = None,
    ) -> None:
        self.ctx = ctx
        self.names = list(names)
        self._meshes = [weakref.ref(mesh, gone) for mesh in meshes]
        self._slots = {id(mesh): k for k, mesh in enumerate(meshes)}
        self.n_faces = np.array([len(faces) for _, faces in parts], dtype=np.int64)
        n_vertices = np.array([len(data) for data, _ in parts], dtype=np.int64)
        self.base_vertex = np.concatenate([[0], np.cumsum(n_vertices)[:-1]])
        self.first_index = 3 * np.concatenate([[0], np.cumsum(self.n_faces)[:-1]])
        # joined as float32 and handed to GL as an array: no copy more
        data = np.concatenate([data for data, _ in parts], dtype="f4")
        self._faces = [np.asarray(faces, dtype="u4") for _, faces in parts]
        self.vbo = ctx.buffer(data)
        self._ibo: dict[bool, moderngl.Buffer] = {}  # by reverse
        self._vaos: dict[tuple[int, bool], moderngl.VertexArray] = {}

    def slots(self, meshes: Sequence[Mesh]) -> np.ndarray:
        """Each mesh's index in the pool.

        Parameters
        ----------
        meshes : sequence of Mesh
            Meshes of the pool.

        Returns
        -------
        numpy.ndarray
            int64.
        """
        return np.array([self._slots[id(mesh)] for mesh in meshes], dtype=np.int64)

    def vertex_array(
        self,
        program: moderngl.Program,
        fmt: str,
        names: Sequence[str],
        rows: moderngl.Buffer,
        table: moderngl.Buffer,
        row_texels: int,
        reverse: bool = False,
    ) -> moderngl.VertexArray:
        """A vertex array of ``program`` over the pool, made once per program.

        Parameters
        ----------
        program : moderngl.Program
            An INSTANCED program.
        fmt : str
            moderngl's format of the vertex rows for this program.
        names : sequence of str
            The attributes it reads of them.
        rows : moderngl.Buffer
            int32 0, 1, 2, ...: the instanced attribute ``in_instance_row`` (of a program
            that fetches the rest of its row).
        table : moderngl.Buffer
            The frame's instance table (its GL name kept across frames): the instanced
            attribute ``in_row``, each row's first texels or all of them.
        row_texels : int
            The texels of a row (the program's number of point lights fixes it).
        reverse : bool
            Each mesh's faces in reverse order, at the same first index (the depth
            pre-pass's draws: see the renderer's vertex arrays).

        Returns
        -------
        moderngl.VertexArray
        """
        key = (program.glo, reverse)
        vao = self._vaos.get(key)
        if vao is None:
            if reverse not in self._ibo:
                faces = [f[::-1] for f in self._faces] if reverse else self._faces
                self._ibo[reverse] = self.ctx.buffer(np.concatenate(faces))
            attribute = program["in_row"]
            assert isinstance(attribute, moderngl.Attribute)
            n = attribute.array_length  # the program's ROW_ATTRIBUTES, or the first used
            row = f"{4 * n}f {16 * (row_texels - n)}x/i" if row_texels > n else f"{4 * n}f/i"
            content = [(self.vbo, fmt, *names), (table, row, "in_row")]
            if program.get("in_instance_row", None) is not None:  # it reads its row number
                content.append((rows, "1i/i", "in_instance_row"))
            vao = self.ctx.vertex_array(
                program, content, index_buffer=self._ibo[reverse], index_element_size=4
            )
            self._vaos[key] = vao
        return vao

    def alive(self) -> bool:
        """Whether every mesh of the pool is still there (its ids are then theirs)."""
        return all(ref() is not None for ref in self._meshes)

    def n_objects(self) -> int:
        """GL objects held: the vertex buffer, index buffers and vertex arrays."""
        return 1 + len(self._ibo) + len(self._vaos)

    def release(self) -> None:
        """Free the pool's GL objects."""
        for vao in self._vaos.values():
            vao.release()
        for buffer in [*self._ibo.values(), self.vbo]:
            buffer.release()
        self._vaos.clear()
        self._ibo.clear()


def fetches(program: moderngl.Program) -> bool:
    """Whether an INSTANCED program reads part of its row by texelFetch: its fragment
    stage's values, or its vertex stage's beyond its attributes (the table's texture
    ``u_instances`` at the row's number, ``in_instance_row``).

    Parameters
    ----------
    program : moderngl.Program

    Returns
    -------
    bool
    """
    return program.get("u_instances", None) is not None


def commands(slots: np.ndarray, pool: MeshPool, first_row: int) -> np.ndarray:
    """The multi-draw's commands of objects drawn in this order: one per run of
    neighbours of one mesh, its instances the run's objects, at rows ``first_row`` on.

    Parameters
    ----------
    slots : (n,) int64
        Each object's mesh in the pool (``MeshPool.slots``), in the order drawn.
    pool : MeshPool
    first_row : int
        The first object's row of the instance table.

    Returns
    -------
    numpy.ndarray
        (commands, COMMAND_WORDS) uint32: count, instances, first index, base vertex,
        base instance.
    """
    starts = np.flatnonzero(np.concatenate([[True], slots[1:] != slots[:-1]]))
    instances = np.diff(np.concatenate([starts, [len(slots)]]))
    mesh = slots[starts]
    words = (
        3 * pool.n_faces[mesh],
        instances,
        pool.first_index[mesh],
        pool.base_vertex[mesh],
        first_row + starts,
    )
    return np.stack(words, axis=1).astype(np.uint32)


def draw_commands(
    gl: RawGL,
    program: moderngl.Program,
    vao: moderngl.VertexArray,
    words: np.ndarray,
    rows: moderngl.Buffer,
    table: moderngl.Buffer,
    row_texels: int,
) -> None:
    """A multi-draw's commands (``commands``) one instanced draw each, for a context
    below GL 4.3: ``glDrawElementsInstancedBaseVertex`` (GL 3.2) per command, the base
    instance (GL 4.2's) being the offset of the instanced attributes, which are set back
    to the vertex array's own after. The same draws in the same order as the multi-draw,
    so the same pixels. Re-pointing the attributes costs about what an object drawn alone
    does (on llvmpipe, 0.11 ms a command against 0.12 ms an object, 1,000 distinct
    meshes), so below GL 4.3 the renderer groups runs of one mesh only: one command each.

    Parameters
    ----------
    gl : RawGL
        The context's functions.
    program : moderngl.Program
        An INSTANCED program.
    vao : moderngl.VertexArray
        Its vertex array over the pool (``MeshPool.vertex_array``).
    words : numpy.ndarray
        (commands, COMMAND_WORDS) uint32, the commands drawn.
    rows, table : moderngl.Buffer
        The buffers of ``in_instance_row`` and ``in_row`` (``MeshPool.vertex_array``'s).
    row_texels : int
        The texels of a row of ``table``.
    """
    stride = 16 * row_texels
    pointers = []  # (buffer, location, integer, components, stride, offset of row 0)
    number = program.get("in_instance_row", None)  # where it reads its row number
    if number is not None:
        location = int(cast(moderngl.Attribute, number).location)
        pointers.append((rows.glo, location, True, 1, 4, 0))
    row = program.get("in_row", None)
    if row is not None:
        attribute = cast(moderngl.Attribute, row)
        location = int(attribute.location)
        for i in range(attribute.array_length):
            pointers.append((table.glo, location + i, False, 4, stride, 16 * i))

    def point(base: int) -> None:
        for buffer, location, integer, components, step, offset in pointers:
            gl.glBindBuffer(GL_ARRAY_BUFFER, buffer)
            at = ctypes.c_void_p(offset + base * step)
            if integer:
                gl.glVertexAttribIPointer(location, components, GL_INT, step, at)
            else:
                gl.glVertexAttribPointer(location, components, GL_FLOAT, 0, step, at)

    gl.glUseProgram(program.glo)
    gl.glBindVertexArray(vao.glo)
    try:
        for count, instances, first_index, base_vertex, base in words.tolist():
            point(base)
            at = ctypes.c_void_p(4 * first_index)
            gl.glDrawElementsInstancedBaseVertex(
                GL_TRIANGLES, count, GL_UNSIGNED_INT, at, instances, base_vertex
            )
    finally:
        point(0)
