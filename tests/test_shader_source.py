"""`glshade shader` prints only the live branch of each #if (program.live_branches)."""

from __future__ import annotations

import pytest

from glshade.cli import main
from glshade.gl import program as prog
from glshade.scene import RenderOptions


def test_live_branches_keep_what_the_defines_choose():
    text = "\n".join(
        [
            "#version 330 core",
            "#define A 1",
            "#define B 0",
            "#if A && !B",
            "keep1",
            "#elif 1",
            "drop1",
            "#else",
            "drop2",
            "#endif",
            "#if B > 0",
            "drop3",
            "#else",
            "keep2",
            "#endif",
            "#ifdef A",
            "keep3",
            "#endif",
            "#ifndef A",
            "drop4",
            "#endif",
        ]
    )
    live = prog.live_branches(text)
    assert [ln for ln in live.split("\n") if ln.startswith(("keep", "drop"))] == [
        "keep1",
        "keep2",
        "keep3",
    ]


@pytest.mark.parametrize("interpolation", ["perspective", "screen"])
def test_the_printed_shader_has_one_branch_and_compiles(renderer, interpolation):
    opts = RenderOptions(interpolation=interpolation)
    vert, frag = prog.shader_sources(opts, 1, False, live=True)
    for text in (vert, frag):
        assert "#if" not in text and "#else" not in text
        assert text.count("#define TO_VARYING") == 1
    screen = "#define TO_VARYING(a) ((a) * gl_Position.w)" in frag
    assert screen == (interpolation == "screen")
    renderer.ctx.program(vertex_shader=vert, fragment_shader=frag).release()


def test_glshade_shader_prints_the_live_source(capsys):
    assert main(["shader", "--stage", "fragment", "--reflection", "blinn"]) == 0
    out = capsys.readouterr().out
    assert "#if" not in out and "safe_normalize(L + V)" in out and "2.0 * n_dot_l" not in out
