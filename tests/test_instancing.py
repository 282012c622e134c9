"""Instanced draws (glshade.gl.instancing): neighbours drawn with one program are drawn in
one multi-draw over their meshes' shared buffers, each object's uniforms read from a
table; the pixels are those of the same objects drawn one by one, bit for bit."""

from __future__ import annotations

import dataclasses
import gc
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import glshade
from glshade.compose import make_scene
from glshade.demo import torus
from glshade.gl import renderer as renderer_module
from glshade.gl.binding import item_uniforms, uniform_columns
from glshade.gl.instancing import (
    FIXED_TEXELS,
    FRAGMENT_FETCHES,
    INSTANCE_UNIFORMS,
    MAX_INSTANCED_LIGHTS,
    ROW_LAYOUT,
    ROW_LINES,
    VARYINGS,
    VERTEX_ATTRIBUTES,
    RowField,
    draw_commands,
    fetches,
    instance_table,
    row_layout,
    runs,
)
from glshade.gl.program import program_key
from glshade.gl.renderer import SPLIT_ALWAYS
from glshade.glsl import read_shader
from glshade.prepare import prepare_frame
from glshade.scene import RenderOptions, make_options

from .test_objects import icosphere, pose

OUTPUTS = ("object_id", "normals")


MESHES = ("shared", "distinct", "mixed")


def meshes(n: int, kind: str = "shared") -> list[glshade.Mesh]:
    """``n`` meshes: one shared by all, each its own (spheres and tori of other sizes and
    subdivisions, in turn), or pairs of neighbours sharing one of those ('mixed')."""
    v, f = icosphere(2)
    if kind == "shared":
        return [glshade.Mesh(v, f)] * n
    shapes = [icosphere(1), icosphere(2), torus(n_major=12, n_minor=6)]
    own = []
    for i in range(n if kind == "distinct" else (n + 1) // 2):
        v, f = shapes[i % len(shapes)]
        own.append(glshade.Mesh(v * (0.8 + 0.05 * i), f))
    return own if kind == "distinct" else [own[i // 2] for i in range(n)]


def crowd(
    n: int = 12, offset: float = 0.0, mirrored: range = range(4, 8), kind: str = "shared"
) -> glshade.Scene:
    """``n`` objects of ``meshes(n, kind)`` in a grid ``offset`` along x from the origin,
    each its own material, those of ``mirrored`` mirrored (a negative determinant: the
    other culling sign, and a rescaled pose's program)."""
    rng = np.random.default_rng(n)
    objects = []
    for i, mesh in enumerate(meshes(n, kind)):
        p = pose([0, 0, 1], 17.0 * i, [offset + (i % 4) * 2.5 - 4.0, (i // 4) * 2.5 - 2.5, 0.0])
        if i in mirrored:
            p[:3, 0] *= -1.0
        material = glshade.Material(
            ka=rng.random(3), kd=rng.random(3), ks=rng.random(3), ncoeff=float(rng.integers(1, 90))
        )
        objects.append(glshade.Object(mesh, p, material, allow_scale=i in mirrored))
    scene = make_scene(objects, size=(96, 128), Ia=(0.3, 0.3, 0.3))
    lights = [glshade.PointLight([offset + 2.0, -3.0, 4.0]), glshade.PointLight([offset, 3, 2])]
    return scene.replace(lights=lights)


def one_by_one(renderer, scene, **options):
    renderer.instancing = False
    try:
        return renderer.render(scene, **options)
    finally:
        renderer.instancing = True


def assert_same(a, b, outputs=OUTPUTS):
    assert np.array_equal(a.color, b.color)
    assert np.array_equal(a.depth, b.depth)
    assert np.array_equal(a.mask, b.mask)
    for name in outputs:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


MODES = {VARYINGS: "varyings", FRAGMENT_FETCHES: "fragment fetches"}


def force(renderer, monkeypatch, mode: int) -> list[int | None]:
    """The renderer's multi-draws get their fragment stage's values so (``MODES``);
    returns the INSTANCED define of each program the renderer is asked for from now on
    (None: not instanced)."""
    fetch = mode == FRAGMENT_FETCHES
    monkeypatch.setattr(renderer, "_fragment_fetches_pay", lambda work: fetch)
    asked: list[int | None] = []
    get = renderer.programs.get

    def recorded(key, *args, **kwargs):
        asked.append(dict(key.defines).get("INSTANCED"))
        return get(key, *args, **kwargs)

    monkeypatch.setattr(renderer.programs, "get", recorded)
    return asked


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("kind", MESHES)
@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
@pytest.mark.parametrize("depth_prepass", ["off", "on"])
def test_an_instanced_crowd_is_the_crowd_drawn_object_by_object(
    renderer, monkeypatch, shading, depth_prepass, kind, mode
):
    asked = force(renderer, monkeypatch, mode)
    scene = crowd(kind=kind)
    options = dict(shading=shading, outputs=OUTPUTS, depth_prepass=depth_prepass)
    a = renderer.render(scene, **options)
    assert set(asked) == {mode}  # every program drawn is of that mode's
    b = one_by_one(renderer, scene, **options)
    assert a.info["instancing"] == MODES[mode] and "instancing" not in b.info
    assert (a.info["instanced"], a.info["alone"]) == (12, 0)  # runs of 4, 4 and 4
    assert (b.info["instanced"], b.info["alone"]) == (0, 12)
    assert a.info["culled"] == 12  # each run culls: the mirrored ones the other faces
    assert len(np.unique(a.object_id)) == 13  # every object shows, and the background
    assert_same(a, b)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("kind", MESHES)
def test_far_from_the_origin_an_instanced_crowd_keeps_its_precision(
    renderer, monkeypatch, kind, mode
):
    force(renderer, monkeypatch, mode)
    near, far = crowd(kind=kind), crowd(offset=1e5, kind=kind)
    a, b = renderer.render(far, outputs=OUTPUTS), one_by_one(renderer, far, outputs=OUTPUTS)
    assert a.info["instanced"] == 12
    assert_same(a, b)
    # relative to each object's own centre, 1e5 away renders as at the origin (the
    # camera and the lights moved with the crowd)
    camera = dataclasses.replace(far.camera, position=near.camera.position + [1e5, 0.0, 0.0])
    c = renderer.render(near, outputs=OUTPUTS)
    a = renderer.render(far.replace(camera=camera), outputs=OUTPUTS)
    m = a.mask & c.mask
    assert m.sum() > (1000 if kind == "shared" else 500)
    assert np.abs(a.color - c.color)[m].max() < 1e-4


def test_objects_1e5_apart_share_one_instanced_draw(renderer):
    v, f = icosphere(3)
    mesh = glshade.Mesh(v, f)
    near = glshade.Object(mesh, material=glshade.Material(ncoeff=200))
    far = glshade.Object(mesh, pose([0, 0, 1], 0, [1e5, 0.0, 0.0]))
    camera = glshade.Camera.look_at([0.0, -4.0, 1.0], [0, 0, 0], [0, 0, 1], 1, 1, 1, 64, 64)
    lights = [glshade.PointLight([2.0, -3.0, 3.0])]
    both = glshade.Scene(objects=[near, far], camera=camera, lights=lights)
    alone = glshade.Scene(objects=[near], camera=camera, lights=lights)
    a = renderer.render(both, outputs=OUTPUTS)
    assert a.info["instanced"] == 2
    assert_same(a, one_by_one(renderer, both, outputs=OUTPUTS))
    b = renderer.render(alone)
    m = a.mask & b.mask
    assert m.sum() > 500 and np.abs(a.color - b.color)[m].max() < 1e-5


@pytest.mark.parametrize(
    "options", [{"visibility": "painter"}, {"max_error": 1 / 255}, {"preset": "seed-approx"}]
)
def test_ordered_and_split_frames_are_not_instanced(renderer, monkeypatch, options):
    monkeypatch.setattr(renderer, "costs", {**renderer.costs, **SPLIT_ALWAYS})
    scene = crowd(4, mirrored=range(0), kind="distinct")
    a = renderer.render(scene, outputs=("object_id",), **options)
    assert (a.info["instanced"], a.info["alone"]) == (0, 4)
    assert a.info.get("budget", "split") == "split"
    b = one_by_one(renderer, scene, outputs=("object_id",), **options)
    assert np.array_equal(a.color, b.color) and np.array_equal(a.object_id, b.object_id)


def test_only_neighbours_in_the_draw_order_are_grouped(renderer):
    # a, b, a: the first a and the last are apart in the draw order, so each is drawn
    # alone (a depth tie keeps going to the object drawn first)
    scene = crowd(3, mirrored=range(1, 2))
    assert renderer.render(scene).info["instanced"] == 0
    assert renderer.render(crowd(3, mirrored=range(2, 3))).info["instanced"] == 2


def test_the_row_layout_is_read_from_the_vertex_prelude():
    layout = row_layout(read_shader("instancing_vertex.glsl"))
    assert layout == ROW_LAYOUT and tuple(layout) == INSTANCE_UNIFORMS
    assert layout["u_clip_from_object"] == RowField(0, 4, (0, 4))
    # affine: its first 3 rows (the 4th is the identity's, filled in by the prelude)
    assert layout["u_world_from_object"] == RowField(4, 3, (0, 4), rows=True)
    assert layout["u_normal_from_object"] == RowField(7, 3, (0, 3))
    assert layout["u_camera_position"] == RowField(7, 3, (3, 4))  # the normal matrix's w
    assert layout["u_object_index"] == RowField(11, 1, (3, 4))
    assert layout["u_light_position"] == RowField(FIXED_TEXELS, None, (0, 3))
    assert FIXED_TEXELS == 13
    # every texel component of a row is one uniform's, once
    owner = {}
    for name, field in layout.items():
        for texel in range(field.first, field.first + (field.texels or 1)):
            for channel in range(*field.channels):
                assert (texel, channel) not in owner, (name, owner.get((texel, channel)))
                owner[texel, channel] = name
    # packed: every component of the texels before the lights' is taken
    assert len(owner) == 4 * 4 + 4 * 3 + 3 * 3 + 3 + 3 * 4 + 3 == 4 * FIXED_TEXELS + 3


@pytest.mark.parametrize(
    "text, match",
    [
        ("u_a = TEXEL(0);", "no"),
        (
            "// row layout\nu_a = mat2(TEXEL(0).xy, TEXEL(2).xy);\n// end of the row layout",
            "consecutive texels",
        ),
        ("// row layout\nu_a = TEXEL(0).xz;\n// end of the row layout", "components"),
        ("// row layout\nu_a = 1.0;\n// end of the row layout", "consecutive texels"),
        (
            "// row layout\nu_a = TEXEL(0);\nu_light_position[i] = TEXEL(2 + i).xyz;\n"
            "// end of the row layout",
            "start at texel 1",
        ),
    ],
)
def test_a_row_layout_that_cannot_be_read_is_refused(text, match):
    with pytest.raises(ValueError, match=match):
        row_layout(text)


# the mesh's attributes an INSTANCED program reads: its position and normal, and the
# triangle's centroid where it lights there (flat shading, lighting_point='centroid')
MESH_ATTRIBUTES = {"in_position", "in_normal", "in_centroid"}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("n_lights", [0, 1, 2, MAX_INSTANCED_LIGHTS])
@pytest.mark.parametrize(
    "options",
    [{}, {"shading": "gouraud"}, {"shading": "flat"}, {"lighting_point": "centroid"}],
)
def test_the_row_is_read_as_attributes_as_far_as_they_go(renderer, options, n_lights, mode):
    opts = make_options(RenderOptions(), outputs=OUTPUTS, **options)
    program = renderer.programs.get(program_key(opts, (n_lights, 0, 0), instanced=mode))
    mesh = 3 if opts.shading == "flat" or opts.lighting_point == "centroid" else 2
    texels = FIXED_TEXELS + n_lights
    inputs = {name: program[name] for name in program if name.startswith("in_")}
    assert set(inputs) - {"in_row", "in_instance_row"} <= MESH_ATTRIBUTES
    # the row's texels up to what GL's least 16 leave beside the mesh's and the row's
    # number, which is left out where the whole row fits and the fragment stage takes
    # flat varyings (one light at most, none beside a centroid)
    whole = mode == VARYINGS and texels + mesh <= VERTEX_ATTRIBUTES
    assert whole == (mode == VARYINGS and n_lights <= (0 if mesh == 3 else 1))
    room = VERTEX_ATTRIBUTES - mesh - (0 if whole else 1)
    assert inputs["in_row"].array_length == min(texels, room)
    # fetched: the rest of the row (the lights) or, with FRAGMENT_FETCHES, the fragment
    # stage's values (object_id's index at least)
    assert fetches(program) == ("in_instance_row" in inputs) == (not whole)
    locations = sum(getattr(a, "array_length", 1) for a in inputs.values())
    assert locations <= VERTEX_ATTRIBUTES == 16  # GL's least GL_MAX_VERTEX_ATTRIBS


def test_the_fragment_stage_reads_the_vertex_stages_row_layout():
    # stated once: instancing_fragment.glsl holds no texel of its own, program.py puts
    # the vertex prelude's row layout lines in its place
    fragment = read_shader("instancing_fragment.glsl")
    assert "TEXEL(" in fragment and not re.search(r"TEXEL\(\d", fragment)
    first, lines = ROW_LINES
    vertex = read_shader("instancing_vertex.glsl").split("\n")
    assert vertex[first - 1 : first - 1 + len(lines)] == lines and len(lines) > len(ROW_LAYOUT)
    key = program_key(make_options(RenderOptions()), (2, 0, 0), instanced=FRAGMENT_FETCHES)
    for text, _ in key.compiled_sources():
        assert "\n".join(lines) in text  # both stages
        assert text.count("// row layout") == 1


def test_the_fragment_stage_fetches_where_the_cost_model_says_it_pays(renderer, monkeypatch):
    # per triangle (the varyings) against per fragment (the fetches): the first frame
    # counts the box's pixels, the next the last frame's fragments
    monkeypatch.setattr(renderer, "_queries", {})  # no frame of it yet
    scene = crowd()
    triangles = sum(len(o.mesh.faces) for o in scene.objects)
    first = renderer.render(scene)
    assert first.info["instancing"] == "varyings"  # a small crowd: few triangles
    box = first.info["box"][2] * first.info["box"][3]
    fragments = next(q for q, done in renderer._queries.values() if done).samples
    assert 0 < fragments < box

    def priced(fetch: float) -> str:
        costs = {"instance_varyings": 1.0, "instance_fetch": fetch}
        monkeypatch.setattr(renderer, "costs", {**renderer.costs, **costs})
        return renderer.render(scene).info["instancing"]

    assert priced(0.99 * triangles / fragments) == "fragment fetches"
    assert priced(1.01 * triangles / fragments) == "varyings"
    monkeypatch.setattr(renderer, "_queries", {})  # no query: the box's pixels
    assert priced(1.01 * triangles / box) == "varyings"
    monkeypatch.setattr(renderer, "_queries", {})
    assert priced(0.99 * triangles / box) == "fragment fetches"


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("n_lights", [0, 1, 2])
@pytest.mark.parametrize(
    "options",
    [{}, {"shading": "gouraud"}, {"shading": "flat"}, {"lighting_point": "centroid"}],
)
def test_a_row_read_as_attributes_or_fetched_draws_the_same(
    renderer, monkeypatch, options, n_lights, mode
):
    force(renderer, monkeypatch, mode)
    scene = crowd(kind="mixed")
    scene = scene.replace(lights=[*scene.lights, glshade.PointLight([1.0, 0.0, 5.0])][:n_lights])
    a = renderer.render(scene, outputs=OUTPUTS, **options)
    assert a.info["instanced"] == 12
    assert_same(a, one_by_one(renderer, scene, outputs=OUTPUTS, **options))
    # no extra output: Gouraud without a light reads nothing of the row per fragment
    a, b = renderer.render(scene, **options), one_by_one(renderer, scene, **options)
    assert a.info["instanced"] == 12 and np.array_equal(a.color, b.color)


def test_the_columns_are_each_objects_uniforms_stacked():
    scene = crowd(5, offset=1e5, kind="distinct")
    items = prepare_frame(scene, RenderOptions()).items
    names = [n for n, v in item_uniforms(items[0]).items() if v is not None]
    columns = uniform_columns(items, names)
    for name in names:
        stacked = np.array([item_uniforms(item)[name] for item in items], dtype=np.float64)
        assert np.array_equal(columns[name], stacked), name
    assert uniform_columns(items, ["u_ka"])["u_ka"].shape == (5, 3)
    assert uniform_columns([], ["u_ka"])["u_ka"].shape == (0,)


def test_the_table_holds_the_uniforms_in_float32():
    scene = crowd(3, offset=1e5)
    items = prepare_frame(scene, RenderOptions()).items
    table = instance_table(items)
    assert table.dtype == np.float32 and table.shape == (3, 13 + 2, 4)
    for row, item in zip(table, items, strict=True):
        assert np.array_equal(row[0:4], item.clip_from_local.T.astype(np.float32))
        # the world matrix's rows: its last, left out, is the identity's
        assert np.array_equal(row[4:7], item.world_from_local[:3].astype(np.float32))
        assert np.array_equal(item.world_from_local[3], [0.0, 0.0, 0.0, 1.0])
        assert np.array_equal(row[7:10, :3], item.normal_from_local.T.astype(np.float32))
        assert np.array_equal(row[7:10, 3], item.camera_position.astype(np.float32))
        assert np.array_equal(row[13:, :3], item.light_position.astype(np.float32))
        assert row[11, 3] == item.index
    # in float32 after the float64 subtraction: 1e5 away, still a small number
    assert np.abs(table[:, 7:10, 3]).max() < 100


@pytest.mark.parametrize("kind", MESHES)
def test_the_table_from_the_stacked_rows_is_the_items_table(kind):
    frame = prepare_frame(crowd(9, offset=1e5, kind=kind), RenderOptions())
    order = np.array([4, 3, 2, 1, 0, 6, 7, 8])  # a run reversed (the pre-pass), then one
    items = [frame.items[k] for k in order]
    table = instance_table(items, frame.stacked, order)
    assert table.dtype == np.float32
    assert np.array_equal(table.view(np.uint32), instance_table(items).view(np.uint32))
    names = list(ROW_LAYOUT)
    gathered = uniform_columns(items, names, frame.stacked, order)
    for name, column in uniform_columns(items, names).items():
        assert np.array_equal(gathered[name], column), name


def test_a_crowds_next_frame_looks_up_no_buffers(renderer, monkeypatch):
    renderer.forget()
    scene = crowd(40, kind="distinct")  # kept facts from 32 objects (prepare's crowds)
    looked_up = []
    lookup = renderer._buffers
    monkeypatch.setattr(renderer, "_buffers", lambda *a: looked_up.append(a) or lookup(*a))
    a = renderer.render(scene, outputs=OUTPUTS)
    assert len(looked_up) == 40
    b = renderer.render(scene, outputs=OUTPUTS)  # the same crowd, the cache unchanged
    assert len(looked_up) == 40
    assert_same(a, b)
    renderer.render(crowd(40))  # another crowd's lookups: this one's are made again
    assert len(looked_up) == 80
    renderer.render(scene)
    assert len(looked_up) == 120
    renderer.forget()  # its buffers released: looked up (and uploaded) again
    c = renderer.render(scene, outputs=OUTPUTS)
    assert len(looked_up) == 160
    assert_same(a, c)
    # the same Objects drawn again in a new Scene: still the same crowd
    renderer.render(scene.replace(Ia=(0.2, 0.2, 0.2)))
    assert len(looked_up) == 160
    # the pre-pass draws the runs reversed: the kept materials' columns are made again
    # for that order, and each frame is the one-by-one frame
    for prepass in ("on", "off", "on"):
        a = renderer.render(scene, outputs=OUTPUTS, depth_prepass=prepass)
        assert a.info["instanced"] == 40
        assert_same(a, one_by_one(renderer, scene, outputs=OUTPUTS, depth_prepass=prepass))


def test_the_materials_columns_are_kept_and_read_back():
    frame = prepare_frame(crowd(6, kind="distinct"), RenderOptions())
    order, kept = np.arange(6)[::-1], {}
    items = [frame.items[k] for k in order]
    first = uniform_columns(items, ROW_LAYOUT, frame.stacked, order, kept)
    assert sorted(kept) == ["u_ka", "u_kd", "u_ks", "u_ncoeff"]
    assert not any(column.flags.writeable for column in kept.values())
    kept["u_ka"] = np.full_like(kept["u_ka"], 7.0)  # read from it, not the materials
    again = uniform_columns(items, ROW_LAYOUT, frame.stacked, order, kept)
    assert (again["u_ka"] == 7.0).all() and np.array_equal(again["u_kd"], first["u_kd"])
    assert np.array_equal(first["u_ka"], [item.material.ka for item in items])


def test_the_frames_query_key_and_triangles_are_each_objects():
    from glshade.gl.renderer import _frame_meshes, _FrameWork, _triangles

    def key(scene, **options):
        opts = make_options(None, **options)
        frame = prepare_frame(scene, opts)
        return _FrameWork(scene, opts, None, frame, None, (0, 0, 1, 1), []).query_key

    scene = crowd(9, kind="mixed")
    frame = prepare_frame(scene, RenderOptions())
    assert _triangles(frame) == sum(len(item.mesh.faces) for item in frame.items)
    ids, faces = _frame_meshes(frame)
    assert list(ids) == list({id(i.mesh): 0 for i in frame.items})
    assert faces.tolist() == [len({id(i.mesh): i.mesh for i in frame.items}[k].faces) for k in ids]
    facts: dict = {}
    assert _triangles(frame, facts) == _triangles(frame) and facts["meshes"][0] == ids
    # the same objects' meshes and culls, in order: the same key; anything else, not
    assert key(scene) == key(scene.replace(Ia=(0.1, 0.1, 0.1)))
    assert key(scene) != key(scene, cull="none")
    objects = list(scene.objects)
    objects[1], objects[2] = objects[2], objects[1]  # meshes (a, a, b) -> (a, b, a)
    assert key(scene) != key(scene.replace(objects=objects))
    objects = list(scene.objects)
    o = objects[5]  # an equal mesh, but another one: its buffers are others
    mesh = glshade.Mesh(o.mesh.vertices, o.mesh.faces)
    objects[5] = glshade.Object(mesh, o.pose, o.material, allow_scale=o.allow_scale)
    assert key(scene) != key(scene.replace(objects=objects))


def test_runs_group_equal_neighbours_only():
    assert runs(["a", "a", "b", None, None, "a", "a", "a"]) == [(0, 2), (5, 8)]
    assert runs(["a", "b", "a"]) == [] and runs([None, None]) == []


def test_only_instanced_programs_change_their_text():
    opts = make_options(RenderOptions(), outputs=("object_id",))
    plain = program_key(opts, (2, 0, 0))
    instanced = program_key(opts, (2, 0, 0), instanced=True)
    fixed = {"INSTANCED": 1, "FIXED_TEXELS": FIXED_TEXELS}  # the parsed layout's
    assert dict(instanced.defines) == {**dict(plain.defines), **fixed}
    for (text, _), (plain_text, _) in zip(
        instanced.compiled_sources(), plain.compiled_sources(), strict=True
    ):
        assert "shaded_main" in text and "shaded_main" not in plain_text
        assert not any(
            line.startswith("uniform") and name in line.split()[-1]
            for line in text.split("\n")
            for name in INSTANCE_UNIFORMS
        )
        assert text.count("\n") > plain_text.count("\n")


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(textures={"kd": 0}),
        dict(per_vertex=True),
        dict(orthographic=True),
        dict(role="estimate_faces"),
    ],
)
def test_an_instanced_program_of_what_the_table_does_not_hold_is_refused(kwargs):
    with pytest.raises(ValueError, match="instanced"):
        program_key(RenderOptions(), (1, 0, 0), instanced=True, **kwargs)


@pytest.mark.parametrize("instanced", [3, -1, 2.5, "2", None])
def test_an_instanced_value_that_is_no_mode_is_refused(instanced):
    with pytest.raises(ValueError, match="instanced: .* is not False, True, VARYINGS"):
        program_key(RenderOptions(), (1, 0, 0), instanced=instanced)
    for good in (False, True, VARYINGS, FRAGMENT_FETCHES):  # each a program
        program_key(RenderOptions(), (1, 0, 0), instanced=good)


def test_runs_past_the_table_rows_or_lights_past_the_varyings_are_drawn_alone(
    renderer, monkeypatch
):
    scene = crowd()  # runs of 4, 4 and 4
    monkeypatch.setattr(renderer, "max_table_rows", 9)
    a = renderer.render(scene, outputs=OUTPUTS)
    assert a.info["instanced"] == 8
    assert_same(a, one_by_one(renderer, scene, outputs=OUTPUTS))
    monkeypatch.undo()
    lights = [glshade.PointLight([x, -3.0, 4.0]) for x in range(MAX_INSTANCED_LIGHTS + 1)]
    assert renderer.render(scene.replace(lights=lights)).info["instanced"] == 0
    for n_lights in (MAX_INSTANCED_LIGHTS, 0):  # no light: no light's texel nor varying
        lit = scene.replace(lights=lights[:n_lights])
        a = renderer.render(lit, outputs=OUTPUTS)
        assert a.info["instanced"] == 12
        assert_same(a, one_by_one(renderer, lit, outputs=OUTPUTS))


def moved(scene: glshade.Scene, dx: float) -> glshade.Scene:
    """The same objects (the same meshes) moved ``dx`` along x."""
    objects = []
    for o in scene.objects:
        p = o.pose.copy()
        p[0, 3] += dx
        objects.append(glshade.Object(o.mesh, p, o.material, allow_scale=o.allow_scale))
    return scene.replace(objects=objects)


def test_a_moving_crowd_uploads_its_meshes_once(renderer):
    renderer.forget()
    scene = crowd(kind="distinct")
    a = renderer.render(scene)
    assert len(renderer._pools) == 1
    pool = next(iter(renderer._pools.values()))
    # its vertex and index buffers, and a vertex array per program (rigid, mirrored)
    assert len(pool.n_faces) == 12 and renderer.live_objects()["pool objects"] == 4
    # no object's own buffers: its mesh is in the pool alone
    assert renderer.live_objects()["mesh objects"] == 0
    b = renderer.render(moved(scene, 0.3))
    assert next(iter(renderer._pools.values())) is pool and len(renderer._pools) == 1
    assert not np.array_equal(a.color, b.color)
    # the same meshes in another order: the same set, the same pool
    renderer.render(scene.replace(objects=scene.objects[::-1]))
    assert next(iter(renderer._pools.values())) is pool
    # another crowd's meshes: its own pool, both kept, the oldest released past POOLS_KEPT
    others = [crowd(kind="distinct") for _ in range(2)]
    renderer.render(others[0])
    assert len(renderer._pools) == 2
    renderer.render(others[1])
    assert len(renderer._pools) == 2 and pool not in renderer._pools.values()
    del others
    renderer.render(scene)  # a frame sweeps the pools whose meshes are gone
    assert len(renderer._pools) == 1
    renderer.forget()
    assert renderer.live_objects()["pool objects"] == 0


@pytest.mark.parametrize("depth_prepass", ["off", "on"])
@pytest.mark.parametrize("mode", MODES)
def test_without_multi_draw_the_commands_are_drawn_one_at_a_time(
    renderer, monkeypatch, depth_prepass, mode
):
    force(renderer, monkeypatch, mode)
    scene = crowd(kind="mixed")
    a = renderer.render(scene, outputs=OUTPUTS, depth_prepass=depth_prepass)
    monkeypatch.setattr(renderer, "_multi_draw", False)  # a context older than GL 4.3
    drawn = []

    def counted(*args):
        drawn.append(len(args[3]))  # the commands drawn
        draw_commands(*args)

    monkeypatch.setattr(renderer_module, "draw_commands", counted)
    b = renderer.render(scene, outputs=OUTPUTS, depth_prepass=depth_prepass)
    assert (a.info["instanced"], b.info["instanced"], b.info["alone"]) == (12, 12, 0)
    # runs of one mesh only (re-pointing the attributes costs what an object drawn alone
    # does): the 6 pairs, a command each, drawn once a pass (the pre-pass's, then shading)
    assert drawn == [1] * 6 * (2 if depth_prepass == "on" else 1)
    assert_same(a, b)
    assert_same(b, one_by_one(renderer, scene, outputs=OUTPUTS, depth_prepass=depth_prepass))
    # the same vertex arrays in a multi-draw again: draw_commands set their attributes back
    monkeypatch.setattr(renderer, "_multi_draw", True)
    assert_same(a, renderer.render(scene, outputs=OUTPUTS, depth_prepass=depth_prepass))


@pytest.mark.parametrize("mode", MODES)
def test_the_tables_texture_is_made_only_for_a_program_that_fetches(monkeypatch, mode):
    renderer = glshade.Renderer()  # its own: no texture from an earlier frame
    try:
        force(renderer, monkeypatch, mode)
        scene = crowd()
        scene = scene.replace(lights=scene.lights[:1])  # one light: the whole row fits
        a = renderer.render(scene, outputs=("normals",))
        assert a.info["instanced"] == 12
        assert (renderer._instances is None) == (mode == VARYINGS)
        assert_same(a, one_by_one(renderer, scene, outputs=("normals",)), outputs=("normals",))
    finally:
        renderer.release()


ON_OLDER_GL = """
import json, sys
import numpy as np
sys.path.insert(0, {root!r})
from tests.test_instancing import OUTPUTS, assert_same, crowd, one_by_one
import glshade
renderer = glshade.Renderer()
scene = crowd(kind="mixed")
a = renderer.render(scene, outputs=OUTPUTS)
assert_same(a, one_by_one(renderer, scene, outputs=OUTPUTS))
renderer._fragment_fetches_pay = lambda work: True  # the fragment stage's fetches too
b = renderer.render(scene, outputs=OUTPUTS)
assert b.info["instancing"] == "fragment fetches" and a.info["instancing"] == "varyings"
assert_same(a, b)
print(json.dumps([renderer.ctx.version_code, a.info["instanced"], int(a.mask.sum())]))
"""


@pytest.mark.parametrize("version", ["3.3", "4.1"])
def test_a_context_below_gl_4_3_draws_a_crowd_instanced(renderer, version):
    """A real context of an older GL (Mesa's version override: llvmpipe, as in CI)."""
    if "Mesa" not in renderer.ctx.info["GL_VERSION"]:
        pytest.skip("MESA_GL_VERSION_OVERRIDE is Mesa's")
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "MESA_GL_VERSION_OVERRIDE": version, "GLSHADE_PLATFORM": "egl"}
    done = subprocess.run(
        [sys.executable, "-c", ON_OLDER_GL.format(root=root)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert done.returncode == 0, done.stderr
    code, instanced, covered = json.loads(done.stdout.splitlines()[-1])
    assert (code, instanced) == (int(version.replace(".", "")) * 10, 12)
    assert covered == int(renderer.render(crowd(kind="mixed")).mask.sum()) > 0


def test_a_crowd_of_some_instanceable_objects_draws_the_others_alone(renderer):
    scene = crowd(6, mirrored=range(0), kind="distinct")
    texture = glshade.Texture(np.random.default_rng(1).random((8, 8, 3)))
    objects = list(scene.objects)
    o = objects[2]  # a textured material is bound per object: drawn alone, between runs
    uv = np.random.default_rng(2).random((len(o.mesh.vertices), 2))
    mesh = glshade.Mesh(o.mesh.vertices, o.mesh.faces, uv=uv)
    objects[2] = glshade.Object(mesh, o.pose, glshade.Material(kd=texture))
    scene = scene.replace(objects=objects)
    a = renderer.render(scene, outputs=OUTPUTS)
    assert (a.info["instanced"], a.info["alone"]) == (5, 1)  # runs of 2 and 3
    assert_same(a, one_by_one(renderer, scene, outputs=OUTPUTS))


def test_the_sweep_looks_for_gone_buffers_only_after_a_mesh_goes(renderer, monkeypatch):
    from glshade.gl.renderer import _MeshBuffers

    renderer.forget()
    scene = crowd(12, kind="distinct")
    renderer.render(scene)
    asked = []
    alive = _MeshBuffers.alive
    monkeypatch.setattr(_MeshBuffers, "alive", lambda self: asked.append(self) or alive(self))
    renderer.render(scene)
    assert asked == []  # nothing went: nothing looked at
    other = crowd(3, kind="distinct")
    renderer.render(other)
    assert len(renderer._meshes) == 15 and len(renderer._pools) == 2
    del other
    gc.collect()
    renderer.render(scene)  # its three meshes went: their buffers and pool are freed
    assert len(asked) >= 15 and len(renderer._meshes) == 12 and len(renderer._pools) == 1
