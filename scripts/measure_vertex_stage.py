"""How many vertex-shader runs a frame of the seed duck costs in flat, Gouraud and Phong
shading, and the least any flat layout could cost: why flat is slower than Gouraud here.

llvmpipe runs the vertex shader in Mesa's draw module, on one thread. ``vsplit_runs``
models how it shades an indexed draw (Mesa's vsplit front end, as recalled, not read from
its source here): segments of 1,024 indices, 1,023 for triangles (whole triangles), each
segment's vertices shaded once, found in a 256-entry direct-mapped cache keyed by index
mod 256 and cleared per segment; so a vertex used by two segments is shaded twice, and
one evicted by a collision again. The script prints the model beside GL's own count
(GL_VERTEX_SHADER_INVOCATIONS of ARB_pipeline_statistics_query, one frame each), so a
reader sees whether it holds on this driver.

Flat shading lights each face once, at its provoking vertex (its last corner,
``glshade.gl.renderer.provoking_layout``), so those rows are the face's own: a segment of
341 faces shades at least their 341 own rows, plus a row for each vertex that a face of
the segment uses at corner 0 or 1 but that is no face's last corner there ("least with
these corners"). Choosing another corner per face (rotating its indices) could bring that
to the 341 alone ("least, any corner": T runs in all), but it changes the images: with
each face's indices rotated at random, llvmpipe's depth values changed in the last bits
in every one of ten views tried, the colours in none (a throwaway check, not this
script). Gouraud shades each vertex of a segment once, 0.77 runs per face on the duck.

    python scripts/measure_vertex_stage.py
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

import glshade
from glshade.compose import framing_camera
from glshade.gl.renderer import provoking_layout

GL_VERTEX_SHADER_INVOCATIONS = 0x82F0
GL_QUERY_RESULT = 0x8866
SEGMENT = 1023  # indices a segment of triangles takes (1,024 trimmed to whole triangles)
CACHE = 256  # entries of the segment's direct-mapped vertex cache


def vsplit_runs(index: np.ndarray) -> int:
    """Vertex-shader runs of an indexed triangle draw in the model above."""
    flat = np.asarray(index, dtype=np.int64).reshape(-1)
    runs = 0
    for start in range(0, len(flat), SEGMENT):
        cache = np.full(CACHE, -1, dtype=np.int64)
        for row in flat[start : start + SEGMENT].tolist():
            if cache[row % CACHE] != row:
                cache[row % CACHE] = row
                runs += 1
    return runs


def least_flat_runs(faces: np.ndarray) -> int:
    """The least runs of any flat layout whose faces keep their corners' order: per
    segment of SEGMENT // 3 faces, their own rows plus each vertex used at corner 0 or 1
    and last in no face of the segment."""
    per = SEGMENT // 3
    total = 0
    for start in range(0, len(faces), per):
        seg = faces[start : start + per]
        total += len(seg) + len(np.setdiff1d(seg[:, :2], seg[:, 2]))
    return total


def gl_runs(renderer: glshade.Renderer, scene: glshade.Scene, shading: str) -> int:
    """GL's count of vertex-shader runs over one frame."""
    load = renderer.ctx.mglo._context.load_opengl_function
    u, u64 = ctypes.c_uint, ctypes.c_uint64
    gen = ctypes.CFUNCTYPE(None, ctypes.c_int, ctypes.POINTER(u))(load("glGenQueries"))
    begin = ctypes.CFUNCTYPE(None, u, u)(load("glBeginQuery"))
    end = ctypes.CFUNCTYPE(None, u)(load("glEndQuery"))
    result = ctypes.CFUNCTYPE(None, u, u, ctypes.POINTER(u64))(load("glGetQueryObjectui64v"))
    delete = ctypes.CFUNCTYPE(None, ctypes.c_int, ctypes.POINTER(u))(load("glDeleteQueries"))
    renderer.render(scene, shading=shading)  # compiled and uploaded before the count
    query, value = u(), u64()
    gen(1, ctypes.byref(query))
    begin(GL_VERTEX_SHADER_INVOCATIONS, query.value)
    renderer.render(scene, shading=shading)
    end(GL_VERTEX_SHADER_INVOCATIONS)
    result(query.value, GL_QUERY_RESULT, ctypes.byref(value))
    delete(1, ctypes.byref(query))
    return int(value.value)


def main() -> None:
    duck = glshade.load_mat(Path(glshade.__file__).parent / "data" / "hw3.mat")
    mesh = duck.items[0].mesh
    camera = framing_camera(mesh, 256, 256)
    scene = glshade.Scene(objects=list(duck.items), camera=camera, lights=duck.lights, Ia=duck.Ia)
    faces = mesh.faces
    rows, index = provoking_layout(faces)
    renderer = glshade.Renderer()
    counts = {s: gl_runs(renderer, scene, s) for s in ("flat", "gouraud", "phong")}
    renderer.release()
    print(f"seed duck: {len(faces):,} faces, {len(mesh.vertices):,} vertices, 256 x 256")
    print(f"{'':32}{'rows':>8}{'GL count':>10}{'model':>8}{'/ Gouraud':>11}")
    gouraud = counts["gouraud"]
    table = [
        ("Gouraud (the mesh's vertices)", len(mesh.vertices), gouraud, vsplit_runs(faces)),
        ("Phong", len(mesh.vertices), counts["phong"], vsplit_runs(faces)),
        ("flat (provoking_layout)", len(rows), counts["flat"], vsplit_runs(index)),
    ]
    for name, n_rows, count, model in table:
        print(f"{name:32}{n_rows:>8,}{count:>10,}{model:>8,}{count / gouraud:>11.2f}")
    for name, least in (
        ("flat, least with these corners", least_flat_runs(faces)),
        ("flat, least, any corner", len(faces)),
    ):
        print(f"{name:32}{'':>8}{'':>10}{least:>8,}{least / gouraud:>11.2f}")


if __name__ == "__main__":
    main()
