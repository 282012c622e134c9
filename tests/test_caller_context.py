"""Renderer(context=ctx): a context the caller made, its framebuffer filled, its GL state
left as it was, and the context never released by glshade (glshade.gl.caller)."""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np
import pytest

import glshade
from glshade.demo import demo_scene
from glshade.gl.caller import CAPS, GLState

ROWS, COLS = 72, 96


@dataclass
class Caller:
    """A caller's EGL context, its float framebuffer, and a state set away from GL's
    defaults in every field GLState keeps."""

    ctx: moderngl.Context
    color: moderngl.Texture
    fbo: moderngl.Framebuffer
    program: moderngl.Program
    vao: moderngl.VertexArray
    textures: list[moderngl.Texture]

    def use(self) -> None:
        self.ctx.__enter__()

    def read(self) -> np.ndarray:
        """The framebuffer's colour attachment, row 0 at the top."""
        self.use()
        raw = np.frombuffer(self.color.read(), dtype=np.float32)
        return raw.reshape(ROWS, COLS, 4)[::-1]


def _odd_state(caller: Caller, gl: Any) -> None:
    """Every kept value set to something other than what glshade's frames use."""
    ctx = caller.ctx
    caller.use()
    caller.fbo.use()
    ctx.viewport = (3, 5, 40, 30)
    ctx.scissor = (2, 1, 20, 10)
    ctx.enable(moderngl.BLEND | moderngl.CULL_FACE | moderngl.DEPTH_TEST)
    ctx.enable(moderngl.PROGRAM_POINT_SIZE)
    ctx.front_face = "cw"
    ctx.cull_face = "front"
    ctx.depth_func = ">="
    ctx.provoking_vertex = moderngl.FIRST_VERTEX_CONVENTION
    for cap in ("framebuffer_srgb", "polygon_offset_fill", "stencil_test", "color_logic_op"):
        gl.glEnable(CAPS[cap][0])
    gl.glDisable(CAPS["dither"][0])
    gl.glDisable(CAPS["multisample"][0])
    gl.glColorMask(1, 0, 1, 0)
    gl.glDepthMask(0)
    gl.glClearColor(0.25, 0.5, 0.125, 0.75)
    gl.glDepthRange(0.25, 0.75)
    gl.glBlendFuncSeparate(
        0x0302, 0x0303, 0x0306, 0x0307
    )  # SRC_ALPHA, ONE_MINUS_..., DST_COLOR, ...
    gl.glBlendEquationSeparate(0x800A, 0x800B)  # GL_FUNC_SUBTRACT, GL_FUNC_REVERSE_SUBTRACT
    gl.glLogicOp(0x1506)  # GL_XOR
    gl.glPolygonMode(0x0408, 0x1B01)  # GL_FRONT_AND_BACK, GL_LINE
    gl.glPixelStorei(0x0D05, 8)  # GL_PACK_ALIGNMENT
    gl.glPixelStorei(0x0CF5, 2)  # GL_UNPACK_ALIGNMENT
    gl.glPixelStorei(0x0CF2, 7)  # GL_UNPACK_ROW_LENGTH
    gl.glUseProgram(caller.program.glo)
    gl.glBindVertexArray(caller.vao.glo)
    caller.textures[0].use(location=0)
    caller.textures[1].use(location=3)  # and unit 3 stays the active one
    caller.textures[0].use(location=40)  # past the units glshade binds
    if gl.functions["glClipControl"]:
        gl.glClipControl(0x8CA2, 0x935F)  # GL_UPPER_LEFT, GL_ZERO_TO_ONE


@pytest.fixture
def caller():
    ctx = moderngl.create_standalone_context(backend="egl", require=330)
    color = ctx.texture((COLS, ROWS), 4, dtype="f4")
    program = ctx.program(
        vertex_shader="#version 330\nin vec2 p; void main() { gl_Position = vec4(p, 0, 1); }",
        fragment_shader="#version 330\nout vec4 c; void main() { c = vec4(1); }",
    )
    vbo = ctx.buffer(np.zeros(6, dtype="f4").tobytes())
    caller = Caller(
        ctx=ctx,
        color=color,
        fbo=ctx.framebuffer(color_attachments=[color]),
        program=program,
        vao=ctx.vertex_array(program, [(vbo, "2f", "p")]),
        textures=[ctx.texture((2, 2), 4) for _ in range(2)],
    )
    yield caller
    caller.use()
    ctx.release()


@pytest.fixture(scope="module")
def scene():
    return demo_scene(ROWS, COLS)


def _state(caller: Caller, renderer: glshade.Renderer) -> dict[str, tuple[Any, ...]]:
    """GLState's values, and the 2D texture bound on every unit of the context (GLState
    keeps those glshade binds: this shows it binds no other)."""
    caller.use()
    gl = renderer.gl
    state = dict(GLState(caller.ctx, gl).values)
    active, units, bound = ctypes.c_int(), ctypes.c_int(), ctypes.c_int()
    gl.glGetIntegerv(0x84E0, ctypes.byref(active))  # GL_ACTIVE_TEXTURE
    gl.glGetIntegerv(0x8B4D, ctypes.byref(units))  # GL_MAX_COMBINED_TEXTURE_IMAGE_UNITS
    every = []
    for unit in range(units.value):
        gl.glActiveTexture(0x84C0 + unit)
        gl.glGetIntegerv(0x8069, ctypes.byref(bound))  # GL_TEXTURE_BINDING_2D
        every.append(bound.value)
    gl.glActiveTexture(active.value)
    state["every_unit"] = tuple(every)
    return state


@pytest.mark.parametrize(
    "options",
    [
        {"shading": "phong", "samples": 4},
        {"shading": "gouraud"},
        {"shading": "flat", "max_error": None},
        {"preset": "seed"},
        {"shadows": "map"},  # the shadow pass sets the blend function and equation (MIN)
    ],
    ids=["phong-msaa", "gouraud", "flat", "seed", "shadows"],
)
def test_caller_framebuffer_gets_glshades_image_bit_for_bit(renderer, caller, scene, options):
    own = renderer.render(scene, **options)
    own8 = renderer.render_uint8(scene, **options)
    ours = glshade.Renderer(context=caller.ctx)
    _odd_state(caller, ours.gl)
    before = _state(caller, ours)
    image = ours.render_to(caller.fbo, scene, **options)
    assert _state(caller, ours) == before  # every field, texture units included
    assert caller.ctx.fbo is caller.fbo  # and moderngl's record of the bound framebuffer
    assert caller.ctx.mglo.fbo is caller.fbo.mglo
    assert np.array_equal(ours.render_uint8(scene, **options), own8)
    assert _state(caller, ours) == before
    rgba = caller.read()
    assert np.array_equal(rgba[:, :, :3], own.color)
    assert np.array_equal(rgba[:, :, 3], own.mask.astype(np.float32))
    assert np.array_equal(image.color, own.color) and np.array_equal(image.depth, own.depth)
    _odd_state(caller, ours.gl)  # the read above changed pixel store and units
    before = _state(caller, ours)
    texture = ours.render_texture(scene, **options)
    assert _state(caller, ours) == before  # (reading the texture below changes it)
    assert (texture.size, texture.dtype) == ((COLS, ROWS), "f4")
    texels = np.frombuffer(texture.read(), dtype=np.float32).reshape(ROWS, COLS, 4)[::-1]
    assert np.array_equal(texels[:, :, :3], own.color)
    texture.release()
    assert caller.ctx.error == "GL_NO_ERROR"
    ours.release()
    renderer.make_current()


def test_without_the_keeping_the_state_and_the_image_would_change(renderer, caller, scene):
    """The test above bites: the unwrapped render leaves glshade's framebuffer, viewport,
    program and clear colour behind, and on the caller's state (no GLState.enter) draws
    another image."""
    own = renderer.render(scene)
    ours = glshade.Renderer(context=caller.ctx)
    _odd_state(caller, ours.gl)
    before = _state(caller, ours)
    unkept = type(ours).render.__wrapped__(ours, scene)  # type: ignore[attr-defined]
    after = _state(caller, ours)
    changed = {name for name in before if before[name] != after[name]}
    assert {"draw_framebuffer", "viewport", "current_program", "color_clear_value"} <= changed
    assert not np.array_equal(unkept.color, own.color)
    caller.fbo.use()  # not glshade's target, which release frees
    assert np.array_equal(ours.render(scene).color, own.color)
    ours.release()
    renderer.make_current()


def test_release_frees_glshades_objects_and_keeps_the_callers_context(caller, scene):
    ours = glshade.Renderer(context=caller.ctx)
    ours.render(scene, shading="phong", outputs={"object_id"})
    ours.render(scene, preset="seed")
    gl = ours.gl
    programs = [p.glo for p in ours.programs._programs.values()]
    framebuffers = [t.fbo.glo for t in ours._targets.values()] + [ours._unbound.glo]
    assert programs and all(gl.glIsProgram(p) for p in programs)
    assert all(gl.glIsFramebuffer(f) for f in framebuffers)
    ours.release()
    caller.use()
    assert not any(gl.glIsProgram(p) for p in programs)
    assert not any(gl.glIsFramebuffer(f) for f in framebuffers)
    # the caller's context and its objects live on
    assert gl.glIsProgram(caller.program.glo) and gl.glIsFramebuffer(caller.fbo.glo)
    caller.fbo.use()
    caller.fbo.clear(0.5, 0.25, 1.0, 1.0)
    assert np.array_equal(caller.read()[0, 0], np.float32([0.5, 0.25, 1.0, 1.0]))
    assert caller.ctx.error == "GL_NO_ERROR"


def test_bad_contexts_and_framebuffers_are_named(caller, scene):
    with pytest.raises(ValueError, match="^context: expected a moderngl.Context"):
        glshade.Renderer(context="egl")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^context: .*not both"):
        glshade.Renderer(platform="egl", context=caller.ctx)
    released = moderngl.create_standalone_context(backend="egl")
    released.release()
    with pytest.raises(ValueError, match="^context: it has been released"):
        glshade.Renderer(context=released)
    caller.use()
    ours = glshade.Renderer(context=caller.ctx)
    small = caller.ctx.framebuffer(caller.ctx.renderbuffer((COLS - 1, ROWS), dtype="f4"))
    with pytest.raises(ValueError, match=r"^framebuffer: its size .* is \(95, 72\)"):
        ours.render_to(small, scene)
    with pytest.raises(ValueError, match="^framebuffer: expected a moderngl.Framebuffer"):
        ours.render_to(caller.color, scene)  # type: ignore[arg-type]
    other = moderngl.create_standalone_context(backend="egl")
    foreign = other.framebuffer(other.renderbuffer((COLS, ROWS)))
    caller.use()
    with pytest.raises(ValueError, match="^framebuffer: it belongs to another context"):
        ours.render_to(foreign, scene)
    ours.release()
    other.release()


def test_a_callers_context_is_named_as_such(caller):
    ours = glshade.Renderer(context=caller.ctx)
    assert (ours.owns_context, ours.platform, ours.limits()["platform"]) == (
        False,
        "caller",
        "caller",
    )
    ours.release()
    mine = glshade.Renderer(platform="egl")
    assert (mine.owns_context, mine.platform) == (True, "egl")
    mine.release()


def test_the_coverage_pass_keeps_the_callers_state(renderer, caller, scene):
    """The BOP frame's coverage pass ORs each object's bit with GL's logic op: on a
    caller's context the logic op mode, like every kept value, is as it was after it."""
    own = renderer.coverage_masks(scene, [0])
    ours = glshade.Renderer(context=caller.ctx)
    _odd_state(caller, ours.gl)
    before = _state(caller, ours)
    masks = ours.coverage_masks(scene, [0])
    assert _state(caller, ours) == before
    assert own is not None and masks is not None
    assert np.array_equal(masks[0], own[0]) and masks[0].any()
    assert caller.ctx.error == "GL_NO_ERROR"
    ours.release()
    renderer.make_current()


def test_a_crowds_multi_draw_keeps_the_callers_indirect_buffer(renderer, caller):
    from .test_instancing import crowd

    scene = crowd(kind="mixed")
    own = renderer.render(scene, outputs=("object_id",))
    ours = glshade.Renderer(context=caller.ctx)
    _odd_state(caller, ours.gl)
    commands = caller.ctx.buffer(reserve=64)
    ours.gl.glBindBuffer(0x8F3F, commands.glo)  # GL_DRAW_INDIRECT_BUFFER: the caller's
    before = _state(caller, ours)
    assert before["draw_indirect_buffer"] == (commands.glo,)
    image = ours.render(scene, outputs=("object_id",))
    assert image.info["instanced"] == 12  # drawn by multi-draws, which bind their commands
    assert _state(caller, ours) == before
    assert np.array_equal(image.color, own.color)
    assert np.array_equal(image.object_id, own.object_id)
    assert caller.ctx.error == "GL_NO_ERROR"
    ours.release()
    renderer.make_current()
