"""`glshade shader` prints only the live branch of each #if (program.live_branches), and
with ``--compiled`` the text of the programs that run, byte for byte."""

from __future__ import annotations

import pytest

import glshade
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


# -- glshade shader prints the programs that run: one program_key for both ---------------

MODEL = """vec3 ambient_light(vec3 ka, vec3 Ia) {
    return 0.5 * ka * Ia;  // a user's ambient
}
"""


def printed_stages(out: str) -> list[str]:
    """The printed stages' texts: each a header line, then the text and print's newline."""
    import re

    chunks = re.split(r"^// ---- (?:vertex|fragment) shader \(.*\) ----\n", out, flags=re.M)
    assert chunks[0] == "" and all(c.endswith("\n") for c in chunks[1:])
    return [c[:-1] for c in chunks[1:]]


def glb(tmp_path):
    from glshade.demo import write_textured_glb

    write_textured_glb(tmp_path / "balls.glb")
    return str(tmp_path / "balls.glb")


CASES = {
    "demo": lambda tmp: ["demo"],
    "posed objects with a texture": lambda tmp: [glb(tmp), "--shading", "gouraud"],
    "three light types": lambda tmp: [
        "demo",
        "--sun",
        "0",
        "0",
        "-1",
        "--spot",
        "0",
        "0",
        "5",
        "0",
        "0",
        "-1",
        "10",
        "20",
    ],  # fmt: skip
    "extra outputs": lambda tmp: ["demo", "--outputs", "object_id,normals", "--shading", "flat"],
    "a user's model": lambda tmp: ["demo", "--model", str(tmp / "mine.glsl")],
    "the error budget's estimate": lambda tmp: ["demo", "--max-error", "0.004"],
}


@pytest.mark.parametrize("case", CASES)
def test_glshade_shader_prints_the_compiled_source(renderer, tmp_path, capsys, case, monkeypatch):
    from glshade import cli

    (tmp_path / "mine.glsl").write_text(MODEL)
    argv = ["shader", *CASES[case](tmp_path), "--compiled"]
    assert main(argv) == 0
    printed = printed_stages(capsys.readouterr().out)
    # the same command line's scene, rendered: every program the frame compiles or takes
    # from the cache, as the cache compiled it
    args = cli.build_parser().parse_args(argv)
    scene = cli._scene(cli._load(args.input, args), args)
    opts = cli._options(args, outputs=tuple(args.outputs.split(",")) if args.outputs else ())
    model = glshade.ShadingModel.from_file(args.model) if args.model else None
    used = []
    get = renderer.programs.get
    monkeypatch.setattr(renderer.programs, "get", lambda *a: used.append(get(*a)) or used[-1])
    renderer.render(scene, opts, model=model)
    ran = {renderer.programs.compiled_source(p) for p in used}  # distinct programs
    assert len(printed) == sum(len(stages) for stages in ran), case  # each printed once
    assert set(printed) == {text for stages in ran for text in stages}, case
    assert all(text.startswith("#version 330 core\n") for text in printed)
    if case == "the error budget's estimate":  # Gouraud, Phong and the two estimates
        assert len(ran) == 4 and sum("ESTIMATE_CORNERS" in s[0] for s in ran) == 2
