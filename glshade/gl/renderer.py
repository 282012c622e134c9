"""The GPU renderer: one headless context, mesh buffers kept across frames.

Per frame only uniforms change (camera, lights, material scalars); the painter's
algorithm also rewrites the index buffer in its new order. Scene preparation (normals,
matrices, the scene origin) is NumPy float64; the GPU sees positions relative to the
mesh's centre, so coordinates far from the world origin lose nothing.
"""

from __future__ import annotations

import time
import weakref
from collections import OrderedDict
from typing import Any

import moderngl
import numpy as np

from .. import camera as cam
from ..image import Image
from ..prepare import (
    EPS_DISTANCE_REL,
    clip_matrix,
    layout_kind,
    mesh_normals,
    origin_and_scale,
    painter_order,
    vertex_attributes,
)
from ..scene import Mesh, RenderOptions, Scene, make_options
from .context import create_context
from .program import ProgramCache, program_defines, shader_files
from .rawgl import GL_LOWER_LEFT, GL_ZERO_TO_ONE, FloatDepthBuffer, RawGL

MESH_CACHE_SIZE = 8  # meshes whose GPU buffers are kept; older ones are released


class _MeshBuffers:
    """GPU buffers of one mesh, built lazily per layout: 'indexed', 'centroid', 'flat'."""

    def __init__(self, ctx: moderngl.Context, mesh: Mesh) -> None:
        self.ctx = ctx
        self.origin, self.scale = origin_and_scale(mesh)
        self.n_faces = len(mesh.faces)
        self._mesh = weakref.ref(mesh)
        self._normals: np.ndarray | None = None
        self._layouts: dict[str, tuple[moderngl.Buffer, list[str], moderngl.Buffer | None]] = {}
        self._vaos: dict[tuple[int, str, bool], moderngl.VertexArray] = {}
        self._painter_ibo: dict[str, moderngl.Buffer] = {}

    def normals(self, mesh: Mesh) -> np.ndarray:
        if self._normals is None:
            self._normals = mesh_normals(mesh)
        return self._normals

    def _layout(self, mesh: Mesh, kind: str) -> tuple[moderngl.Buffer, list[str], Any]:
        if kind not in self._layouts:
            attrs = vertex_attributes(mesh, self.normals(mesh), kind, self.origin)
            ibo = self.ctx.buffer(mesh.faces.astype("u4").tobytes()) if kind == "indexed" else None
            names = list(attrs)
            data = np.concatenate([attrs[k] for k in names], axis=1).astype("f4")
            self._layouts[kind] = (self.ctx.buffer(data.tobytes()), names, ibo)
        return self._layouts[kind]

    def vertex_array(
        self, mesh: Mesh, kind: str, program: moderngl.Program, painter: bool
    ) -> moderngl.VertexArray:
        key = (program.glo, kind, painter)
        vao = self._vaos.get(key)
        if vao is None:
            vbo, names, ibo = self._layout(mesh, kind)
            fmt = " ".join("3f" if n in program else "3x4" for n in names)
            used = [n for n in names if n in program]
            if painter:
                ibo = self._painter_ibo.setdefault(
                    kind, self.ctx.buffer(reserve=max(self.n_faces * 12, 4), dynamic=True)
                )
            vao = self.ctx.vertex_array(
                program, [(vbo, fmt, *used)], index_buffer=ibo, index_element_size=4
            )
            self._vaos[key] = vao
        return vao

    def write_painter_order(self, mesh: Mesh, kind: str, camera: cam.Camera) -> None:
        """Triangles sorted by mean vertex depth, farthest first (the seed's visibility)."""
        order = painter_order(mesh, camera)
        if kind == "indexed":
            indices = mesh.faces[order]
        else:
            indices = order[:, None] * 3 + np.arange(3)
        self._painter_ibo[kind].write(indices.astype("u4").tobytes())

    def release(self) -> None:
        for vao in self._vaos.values():
            vao.release()
        for vbo, _, ibo in self._layouts.values():
            vbo.release()
            if ibo is not None:
                ibo.release()
        for ibo in self._painter_ibo.values():
            ibo.release()
        self._vaos.clear()
        self._layouts.clear()
        self._painter_ibo.clear()

    def alive(self) -> bool:
        return self._mesh() is not None

    def n_objects(self) -> int:
        """GL objects held: vertex and index buffers, vertex arrays."""
        n_ibo = sum(ibo is not None for _, _, ibo in self._layouts.values())
        return len(self._layouts) + n_ibo + len(self._vaos) + len(self._painter_ibo)


class _Target:
    """A render target: RGBA colour and a depth buffer, float32 for reversed-Z (``gl``
    given) or moderngl's own otherwise. dtype 'f4': rgb is the float colour, a the
    camera depth; 'f1': 8-bit colour, which GL rounds as SPEC section 4 does.
    samples > 1: multisampled buffers, resolved by averaging into ``read_fbo``."""

    def __init__(
        self,
        ctx: moderngl.Context,
        gl: RawGL | None,
        rows: int,
        cols: int,
        dtype: str,
        samples: int = 1,
    ) -> None:
        self.ctx = ctx
        self.size = (rows, cols)
        ms = samples if samples > 1 else 0
        self.color = ctx.renderbuffer((cols, rows), components=4, dtype=dtype, samples=ms)
        self.depth: Any
        if gl is not None:
            self.fbo = ctx.framebuffer(color_attachments=[self.color])
            self.depth = FloatDepthBuffer(gl, self.fbo, (cols, rows), ms)
        else:
            self.depth = ctx.depth_renderbuffer((cols, rows), samples=ms)
            self.fbo = ctx.framebuffer(color_attachments=[self.color], depth_attachment=self.depth)
        self.resolved: Any = None
        self.read_fbo = self.fbo
        if ms:
            self.resolved = ctx.renderbuffer((cols, rows), components=4, dtype=dtype)
            self.read_fbo = ctx.framebuffer(color_attachments=[self.resolved])
        self.fbo.use()

    def resolve(self) -> None:
        """Average the samples into read_fbo (a no-op for one sample)."""
        if self.read_fbo is not self.fbo:
            self.ctx.copy_framebuffer(self.read_fbo, self.fbo)

    def clear(self, background: np.ndarray) -> None:
        self.fbo.use()
        self.ctx.viewport = (0, 0, self.size[1], self.size[0])
        r, g, b = background.tolist()
        self.fbo.clear(r, g, b, 0.0, depth=1.0)  # alpha 0: no depth, not covered
        if isinstance(self.depth, FloatDepthBuffer):
            self.depth.clear(0.0)  # reversed-Z: 0 is the far plane

    def release(self) -> None:
        self.fbo.release()
        self.color.release()
        self.depth.release()
        if self.resolved is not None:
            self.read_fbo.release()
            self.resolved.release()


def _owner(view: np.ndarray, scene: Scene, components: int, dtype: type) -> np.ndarray:
    """The readback buffer behind an array a Renderer returned, checked against the scene."""
    raw = view.base
    want = (scene.camera.rows, scene.camera.cols, components)
    if not (
        isinstance(raw, np.ndarray)
        and raw.shape == want
        and raw.dtype == dtype
        and raw.flags.c_contiguous
        and raw.flags.writeable
    ):
        raise ValueError(f"out: expected a result of this renderer of shape {want[:2]}")
    return raw


class Renderer:
    """A reusable GPU renderer: one context; mesh buffers uploaded once and kept.

    backend: 'egl' | 'osmesa' | 'auto' | None (GLSHADE_BACKEND); device_index: EGL device.
    reversed_z: None (default) uses reversed-Z with a float32 depth buffer where the
    context has glClipControl, else a classic 24-bit depth buffer; True/False force it.
    render(scene, **options) takes the options of RenderOptions and returns an Image.
    Meshes are immutable, so their buffers are cached by identity (MESH_CACHE_SIZE kept).
    """

    def __init__(
        self,
        backend: str | None = None,
        device_index: int | None = None,
        reversed_z: bool | None = None,
    ) -> None:
        self.ctx = create_context(backend, device_index)
        self.backend: str = self.ctx.extra["backend"]
        self.programs = ProgramCache(self.ctx)
        self._meshes: OrderedDict[int, _MeshBuffers] = OrderedDict()
        self._targets: dict[tuple[str, int], _Target] = {}  # by (dtype 'f4'|'f1', samples)
        self.max_samples = int(self.ctx.max_samples)
        self.gl = RawGL(self.ctx)
        # reversed-Z: zero-to-one clip depth, a float32 depth buffer, GREATER (where the
        # context has glClipControl, GL 4.5 or ARB_clip_control); else the classic LESS
        if reversed_z and not self.gl.has_reversed_z:
            raise ValueError("reversed_z: this context has no glClipControl (GL 4.5)")
        self.reversed_z = self.gl.has_reversed_z if reversed_z is None else reversed_z
        if self.reversed_z:
            self.gl.glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE)
        info = self.ctx.info
        self.max_size = int(min(info["GL_MAX_RENDERBUFFER_SIZE"], *info["GL_MAX_VIEWPORT_DIMS"]))

    def make_current(self) -> None:
        """Make this renderer's context current on the calling thread.

        glcontext's ``with ctx:`` is not re-entrant (an inner exit leaves no context
        current), so the renderer enters once per call and never exits.
        """
        self.ctx.__enter__()

    # -- resources -------------------------------------------------------------------
    def _buffers(self, mesh: Mesh) -> _MeshBuffers:
        for key in [k for k, b in self._meshes.items() if not b.alive()]:
            self._meshes.pop(key).release()  # the mesh is gone: free its GPU buffers
        key = id(mesh)
        buffers = self._meshes.get(key)
        if buffers is None:
            buffers = _MeshBuffers(self.ctx, mesh)
            self._meshes[key] = buffers
            while len(self._meshes) > MESH_CACHE_SIZE:
                self._meshes.popitem(last=False)[1].release()
        self._meshes.move_to_end(key)
        return buffers

    def _framebuffer(self, rows: int, cols: int, dtype: str, samples: int) -> _Target:
        for name, v in (("M", rows), ("N", cols)):
            if v > self.max_size:
                raise ValueError(
                    f"{name}: {v} pixels exceeds this context's limit of {self.max_size}"
                )
        if samples > max(self.max_samples, 1):
            raise ValueError(
                f"samples: {samples} exceeds this context's limit of {self.max_samples}"
            )
        key = (dtype, samples)
        old = self._targets.get(key)
        if old is None or old.size != (rows, cols):
            # make the new target before freeing the old: moderngl rebinds the framebuffer
            # that was bound while it makes one, and a freed name there is a GL error
            gl = self.gl if self.reversed_z else None
            self._targets[key] = _Target(self.ctx, gl, rows, cols, dtype, samples)
            if old is not None:
                old.release()
        return self._targets[key]

    def _release_targets(self) -> None:
        for target in self._targets.values():
            target.release()
        self._targets.clear()

    def live_objects(self) -> dict[str, int]:
        """GL objects this renderer holds, by kind (programs are kept for reuse)."""
        return {
            "programs": len(self.programs),
            "mesh objects": sum(b.n_objects() for b in self._meshes.values()),
            "meshes": len(self._meshes),
            "target objects": 3 * len(self._targets),
        }

    def forget(self) -> None:
        """Release every mesh's buffers; keep the programs and the render target (freeing
        the bound framebuffer would leave moderngl rebinding a dead name)."""
        self.make_current()
        for buffers in self._meshes.values():
            buffers.release()
        self._meshes.clear()

    def release(self) -> None:
        """Free every GL object and the context."""
        self.forget()
        self._release_targets()
        self.programs.release()
        loader = self.ctx.extra.get("loader") if isinstance(self.ctx.extra, dict) else None
        self.ctx.release()
        if loader is not None:
            loader.release()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *args: Any) -> None:
        self.release()

    # -- rendering -------------------------------------------------------------------
    def program_for(self, scene: Scene, options: RenderOptions) -> moderngl.Program:
        """The (cached) program specialised to this scene and these options."""
        defines = program_defines(options, len(scene.lights), scene.mesh.material.per_vertex)
        self.make_current()
        return self.programs.get(shader_files(options), defines)

    def render(
        self,
        scene: Scene,
        options: RenderOptions | None = None,
        *,
        out: Image | None = None,
        **kwargs: Any,
    ) -> Image:
        """Render ``scene``; keyword arguments are RenderOptions fields.

        out: an Image this renderer returned before, of the same size, to render into:
        its arrays are overwritten and no new ones are allocated (for loops of frames).
        """
        t0 = time.perf_counter()
        opts = self._begin(scene, options, kwargs)
        into = None if out is None else _owner(out.color, scene, 4, np.float32)
        top_down = self._read(self._draw(scene, opts, "f4"), 4, np.float32, into)
        depth = top_down[:, :, 3]
        info = {"backend": self.backend, "options": opts, "seconds": time.perf_counter() - t0}
        if out is not None:
            np.greater(depth, 0.0, out=out.mask)
            out.info.clear()
            out.info.update(info)
            return out
        return Image(color=top_down[:, :, :3], mask=depth > 0.0, depth=depth, info=info)

    def render_uint8(
        self,
        scene: Scene,
        options: RenderOptions | None = None,
        *,
        out: np.ndarray | None = None,
        **kwargs: Any,
    ) -> np.ndarray:
        """Render ``scene`` to (M, N, 3) uint8 colour only: an 8-bit target, a quarter of
        the readback and no conversion on the CPU. Equals ``render(...).to_uint8()``
        (GL rounds float to 8 bits as SPEC section 4 does). out: an array this method
        returned before, of the same size, to render into."""
        opts = self._begin(scene, options, kwargs)
        into = None if out is None else _owner(out, scene, 3, np.uint8)
        return self._read(self._draw(scene, opts, "f1"), 3, np.uint8, into)

    def _begin(
        self, scene: Scene, options: RenderOptions | None, kwargs: dict[str, Any]
    ) -> RenderOptions:
        """Check the scene, settle the options, make the context current, clear errors."""
        if not isinstance(scene, Scene):
            raise ValueError("scene: expected a glshade.Scene")
        opts = make_options(options, **kwargs)
        self.make_current()
        self.ctx.error  # noqa: B018  (reading it clears a stale error)
        return opts

    def _read(
        self, target: _Target, components: int, dtype: type, into: np.ndarray | None = None
    ) -> np.ndarray:
        """Read the target back, row 0 at the top: the one place the image is flipped."""
        rows, cols = target.size
        raw: np.ndarray = np.empty((rows, cols, components), dtype=dtype) if into is None else into
        target.read_fbo.read_into(
            raw, components=components, alignment=1, dtype="f4" if dtype is np.float32 else "f1"
        )
        error = self.ctx.error
        if error != "GL_NO_ERROR":
            raise RuntimeError(f"OpenGL error after rendering: {error}")
        return raw[::-1]  # GL's first row is the bottom, ours the top

    def _draw(self, scene: Scene, opts: RenderOptions, dtype: str) -> _Target:
        mesh, camera = scene.mesh, scene.camera
        rows, cols = camera.rows, camera.cols
        target = self._framebuffer(rows, cols, dtype, opts.samples)
        target.clear(scene.bC)
        if len(mesh.faces):
            buffers = self._buffers(mesh)
            program = self.program_for(scene, opts)
            self._set_uniforms(program, scene, opts, buffers)
            kind = layout_kind(opts)
            painter = opts.visibility == "painter"
            vao = buffers.vertex_array(mesh, kind, program, painter)
            if painter:
                buffers.write_painter_order(mesh, kind, camera)
                self.ctx.disable(moderngl.DEPTH_TEST)
            else:
                self.ctx.enable(moderngl.DEPTH_TEST)
                self.ctx.depth_func = ">" if self.reversed_z else "<"
            self.ctx.disable(moderngl.CULL_FACE)
            vao.render(moderngl.TRIANGLES, vertices=3 * buffers.n_faces)
        target.resolve()
        return target

    def _set_uniforms(
        self, program: moderngl.Program, scene: Scene, opts: RenderOptions, buffers: _MeshBuffers
    ) -> None:
        mesh, camera, origin = scene.mesh, scene.camera, buffers.origin
        clip = clip_matrix(scene, opts, origin, self.reversed_z)
        values: dict[str, Any] = {
            "u_clip_from_world": clip.T,  # GL reads matrices column by column
            "u_ambient_intensity": scene.Ia,
            "u_camera_position": camera.position - origin,
            "u_ncoeff": mesh.material.ncoeff,
            "u_eps_distance": EPS_DISTANCE_REL * buffers.scale,
            "u_light_position": scene.S - origin,
            "u_light_intensity": scene.I0,
            "u_attenuation": opts.quadratic,
            "u_ka": mesh.material.ka,
            "u_kd": mesh.material.kd,
            "u_ks": mesh.material.ks,
        }
        for name, value in values.items():
            if name in program and value is not None:
                uniform = program[name]
                assert isinstance(uniform, moderngl.Uniform)
                uniform.write(np.asarray(value, dtype="f4").tobytes())
