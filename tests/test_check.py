"""Users' shaders (SPEC section 12): shading models, the parity check, mistake models,
exercises, and compile errors that name the user's file and line."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import glshade
from glshade import check, exercise
from glshade.cli import main
from glshade.gl.program import ShaderCompileError
from glshade.glsl import read_shader as _read
from glshade.glsl import shader_dir
from glshade.mistakes import MISTAKES
from glshade.testing import assert_shader_parity, check_shader

LIGHTING = shader_dir() / "lighting.glsl"
SPECULAR_ONLY = """// my specular, LearnOpenGL style
float shininess(float n) { return n; }

vec3 specular_light(vec3 P, vec3 N, vec3 C, vec3 ks, float ncoeff,
                    vec3 S[NUM_LIGHTS], vec3 I0[NUM_LIGHTS]) {
    vec3 V = normalize(C - P);
    vec3 total = vec3(0.0);
    for (int i = 0; i < NUM_LIGHTS; ++i) {
        vec3 L = normalize(S[i] - P);
        vec3 R = reflect(-L, N);
        total += I0[i] * pow(max(dot(V, R), 0.0), shininess(ncoeff));
    }
    return ks * total;
}
"""


def test_glshades_own_lighting_passes_every_case(renderer):
    result = check_shader(LIGHTING, renderer=renderer)
    assert result.passed, result.summary()
    assert len(result.results) == 3 * len(check.CASES) == 63
    assert result.light_types() == {"point": (0, 45), "sun": (0, 9), "spot": (0, 9)}
    assert {r.shading for r in result.results} == {"flat", "gouraud", "phong"}
    assert max(r.max_abs for r in result.results) < check.Tolerance().absolute / 10


@pytest.mark.parametrize("mistake", [m for m in MISTAKES if m.edits], ids=lambda m: m.name)
def test_each_mistakes_glsl_fails_and_is_named(renderer, mistake, tmp_path):
    path = tmp_path / "student.glsl"
    path.write_text(mistake.glsl())
    result = check_shader(path, renderer=renderer)
    assert not result.passed
    assert result.mistake is not None and result.mistake[0] == mistake.name, result.summary()
    assert mistake.name in result.summary() and mistake.hint in result.summary()


CONE = """    float band = cos_cone.x - cos_cone.y;
    if (band <= 0.0) return cos_theta >= cos_cone.y ? 1.0 : 0.0;
    return clamp((cos_theta - cos_cone.y) / band, 0.0, 1.0);"""
SUN = "vec3 L = -u_directional_direction[i];"
# The issue's student: their own cone factor (none) and sun (reversed), nothing else.
CASTERS_ONLY = """float cone_factor(float cos_theta, vec2 cos_cone) {
    return 1.0;
}

vec3 directional_light(vec3 P, vec3 N, vec3 kd, vec3 ks) {
    vec3 V;
    bool seen = view_vector(P, u_camera_position, V);
    vec3 total = vec3(0.0);
    for (int i = 0; i < NUM_DIRECTIONAL_LIGHTS; ++i) {
        total += u_directional_intensity[i]
                 * caster_light(N, u_directional_direction[i], V, seen, kd, ks);
    }
    return total;
}
"""


@pytest.mark.parametrize("case", ["shadow", "sun_shadow", "spot_shadow"])
def test_a_shadow_case_darkens_the_lit_terms_and_never_ambient(case):
    """SPEC section 14, in each light type's shadow case: the shadow takes pixels' diffuse
    light (a student whose shadow does nothing fails there) and never adds specular
    light, and the ambient term, rendered alone, is the same with shadows on and off."""
    from glshade.reference import render_reference
    from glshade.scene import make_options

    build, options = check.CASES[case]
    scene = build()
    for shading in check.SHADINGS:
        on = make_options(shading=shading, **options)
        off = dataclasses.replace(on, shadows="off")
        for terms in ("diffuse", "specular"):
            lit, unlit = (
                render_reference(scene, dataclasses.replace(o, terms=terms)) for o in (on, off)
            )
            assert (lit.color <= unlit.color + 1e-6).all(), (shading, terms)
            darkened = (lit.color < unlit.color - 1e-3).any(axis=2).sum()
            assert terms == "specular" or darkened >= 10, (shading, darkened)
        ambient = [
            render_reference(scene, dataclasses.replace(o, terms="ambient")) for o in (on, off)
        ]
        assert np.array_equal(ambient[0].color, ambient[1].color)


def test_every_light_type_is_checked_on_its_own_in_every_shading():
    for light in ("point", "sun", "spot"):
        cases = [c for c in check.CASES if check.light_type(c) == light]
        assert len(cases) >= 2, light
        for case in cases:
            kinds = {type(x).__name__ for x in check.CASES[case][0]().lights}
            assert len(kinds) == 1, (case, kinds)
    assert [k for k, _, _ in check.corpus(["sun"])] == ["sun/flat", "sun/gouraud", "sun/phong"]


@pytest.mark.parametrize(
    ("old", "new", "light"),
    [(CONE, "    return 1.0;  // no cone", "spot"), (SUN, SUN.replace("-", ""), "sun")],
    ids=["cone_removed", "sun_reversed"],
)
def test_a_broken_light_type_fails_and_is_named(renderer, tmp_path, old, new, light):
    text = _read("lighting.glsl")
    assert text.count(old) == 1
    path = tmp_path / "student.glsl"
    path.write_text(text.replace(old, new))
    result = check_shader(path, renderer=renderer)
    failed = {r.key for r in result.results if not r.passed}
    assert failed == {f"{c}/{s}" for c in check.CASES if check.light_type(c) == light
                      for s in check.SHADINGS}  # fmt: skip
    summary = result.summary()
    n = len(failed)  # every case of the light type, in each shading
    assert f"{light} light cases fail" in summary and f"{light} FAIL ({n} of {n})" in summary
    assert n == 9  # the sun's and the spot's three cases: on a quad, on the ball, shadowed
    other = "sun" if light == "spot" else "spot"
    assert f"{other} pass" in summary and "point pass" in summary


def test_the_issues_sun_and_cone_file_fails_the_cli(tmp_path, capsys):
    path = tmp_path / "casters.glsl"
    path.write_text(CASTERS_ONLY)
    assert glshade.ShadingModel.from_file(path).chosen() == ("directional_light", "cone_factor")
    assert main(["check", str(path), "--report", str(tmp_path / "r")]) == 1
    out = capsys.readouterr().out
    assert "sun light cases fail" in out and "spot light cases fail" in out
    assert "spot light cases fail" in (tmp_path / "r" / "index.html").read_text()


def test_a_mistakes_glsl_matches_its_own_numpy(renderer):
    """The mistake models are the same bug on both sides: checked against each other,
    the GLSL and the NumPy of a mistake agree."""
    mistake = next(m for m in MISTAKES if m.name == "no_specular_gate")
    assert check.run_check(mistake.model(), renderer=renderer).passed


def test_an_unrenormalised_fragment_normal_fails_in_phong_only(renderer):
    """phong.frag's normal is lighting.glsl's fragment_normal, which a file may replace:
    returned as interpolated, the Phong cases fail and no flat or Gouraud one does (their
    normals are the vertices' own, unit); its GLSL and its NumPy (the reference's
    fragment_normal hook) agree with each other."""
    mistake = next(m for m in MISTAKES if m.name == "normal_not_renormalised")
    assert "fragment_normal" in glshade.ShadingModel.from_source(mistake.glsl()).chosen()
    user = glshade.ShadingModel.from_source(mistake.glsl(), "mine.glsl")  # glshade's NumPy
    result = check.run_check(user, renderer=renderer)
    failed = {(r.case, r.shading) for r in result.results if not r.passed}
    assert failed and {shading for _, shading in failed} == {"phong"}, result.summary()
    assert ("sphere", "phong") in failed and result.mistake[0] == mistake.name
    assert check.run_check(mistake.model(), renderer=renderer, diagnose_failures=False).passed


@pytest.mark.parametrize("name", ["lighting_point_object_space", "normal_matrix_wrong"])
def test_a_vertex_stage_mistake_fails_the_posed_case_only(renderer, tmp_path, name):
    """camera.glsl's world_position and world_normal, which gouraud.vert and phong.vert
    call, are a file's to replace: the lighting point left in object space, or the normal
    transformed by the pose, fails the posed case in every shading and no other (at the
    identity pose the spaces are one), and is named; its NumPy, given the pose and the
    normal matrix by the reference, renders what its GLSL does."""
    mistake = next(m for m in MISTAKES if m.name == name)
    assert mistake.file == "camera.glsl"
    path = tmp_path / "camera.glsl"
    path.write_text(mistake.glsl())
    result = check_shader(path, renderer=renderer)
    failed = {r.key for r in result.results if not r.passed}
    assert failed == {f"posed/{s}" for s in check.SHADINGS}, result.summary()
    assert result.mistake is not None and result.mistake[0] == name
    assert check.run_check(mistake.model(), renderer=renderer, diagnose_failures=False).passed


def test_the_pose_as_normal_matrix_is_wrong_only_under_a_non_uniform_scale(renderer):
    """A normal transformed by the pose's 3 x 3 part points as the normal matrix's does
    for a rotation and, once renormalised, for a uniform scale; a non-uniform scale tilts
    it, in every shading. Both renderers agree on each."""
    from glshade.reference import render_reference

    wrong = next(m for m in MISTAKES if m.name == "normal_matrix_wrong").model()
    scene = check.CASES["posed"][0]()
    obj = scene.items[0]
    turn = np.linalg.qr(obj.pose[:3, :3])[0]  # a rotation
    for scale, tilted in (((1.4, 0.5, 0.8), True), ((0.7, 0.7, 0.7), False), ((1, 1, 1), False)):
        pose = obj.pose.copy()
        pose[:3, :3] = turn @ np.diag(scale)
        posed = scene.replace(objects=[glshade.Object(obj.mesh, pose, allow_scale=True)])
        for shading in check.SHADINGS:
            mine = renderer.render(posed, shading=shading, model=wrong)
            ours = renderer.render(posed, shading=shading)
            cpu = render_reference(posed, shading=shading, model=wrong)
            both = mine.mask & ours.mask & cpu.mask
            off = np.abs(mine.color - ours.color)[both].max()
            assert (off > 0.02) if tilted else (off < 1e-4), (scale, shading, off)
            assert np.abs(mine.color - cpu.color)[both].max() < 1e-4


NORMALISING_HELPER = """vec3 unit(vec3 v) {
    float len = length(v);
    return len > 1e-6 ? v / len : vec3(0.0);
}

vec3 world_normal(vec3 normal_object) {
    return unit(u_normal_from_object * normal_object);
}

vec3 fragment_normal(vec3 interpolated) {
    return unit(interpolated);
}
"""


def test_a_helper_goes_into_each_shader_stage_once(renderer):
    """A file's helper, used by a function of camera.glsl and one of lighting.glsl, goes
    into the first of them each stage includes: camera.glsl in the vertex stages (before
    lighting.glsl in gouraud.vert), lighting.glsl in phong.frag; the program compiles
    and passes."""
    model = glshade.ShadingModel.from_source(NORMALISING_HELPER, "mine.glsl")
    assert model.chosen() == ("world_normal", "fragment_normal")
    first = model.spliced_source("camera.glsl", included=())
    after = model.spliced_source("lighting.glsl", included=("camera.glsl",))
    alone = model.spliced_source("lighting.glsl", included=())
    assert first.count("vec3 unit(") == alone.count("vec3 unit(") == 1
    assert "vec3 unit(" not in after and "return unit(interpolated);" in after
    result = check.run_check(model, renderer, diagnose_failures=False)
    assert result.passed, result.summary()


def test_gouraud_where_phong_was_asked_is_named(renderer):
    """A pipeline mistake, not a lighting one: Phong asked, Gouraud drawn."""

    def gouraud_for_phong(scene, options):
        if options.shading == "phong":
            options = dataclasses.replace(options, shading="gouraud")
        return renderer.render(scene, options)

    results = check.compare_renders(gouraud_for_phong, check._reference(None))
    failed = {r.key for r in results if not r.passed}
    assert failed and all(key.endswith("/phong") for key in failed)
    assert check.diagnose(results)[0] == "gouraud_for_phong"


def test_learnopengl_specular_fails_where_the_spec_says(renderer, tmp_path):
    path = tmp_path / "mine.glsl"
    path.write_text(SPECULAR_ONLY)
    result = check_shader(path, renderer=renderer)
    failed = {r.case for r in result.results if not r.passed}
    assert {"light_behind", "attenuation", "n_1e4"} <= failed  # no gate, no fatt, pow
    assert not result.passed


def test_a_naive_pow_misses_at_huge_n(renderer):
    naive = _read("lighting.glsl").replace(
        "phong_factor(R, V, ncoeff);  // (R.V)^n", "pow(max(dot(R, V), 0.0), ncoeff);"
    )
    result = check.run_check(
        glshade.ShadingModel.from_source(naive, "naive.glsl"), renderer, diagnose_failures=False
    )
    assert {r.case for r in result.results if not r.passed} == {"n_1e4", "n_1e6"}
    assert result.precision is not None and "phong_factor" in result.precision
    assert "float32 rounding" in result.summary()  # never a bare failure
    assert check.precision_hint(result.results[:3]) is None  # nothing failing, no hint


def test_nan_is_reported_as_nan_not_inf(renderer, tmp_path):
    model = glshade.ShadingModel.from_source(
        "vec3 ambient_light(vec3 ka, vec3 Ia) {\n    return sqrt(-1.0 - ka) * Ia;\n}\n",
        "nan.glsl",
    )
    result = check.run_check(model, renderer, report=tmp_path, diagnose_failures=False)
    assert not result.passed and all(r.nan_pixels for r in result.results)
    summary = result.summary()
    assert "NaN" in summary and "inf" not in summary and result.precision is None
    assert "inf" not in (tmp_path / "index.html").read_text()


def test_numpy_functions_given_by_module_and_function(renderer, tmp_path, capsys):
    """--numpy module:function: the user's NumPy is what the GLSL must match."""
    (tmp_path / "gate.glsl").write_text(
        next(m for m in MISTAKES if m.name == "no_specular_gate").glsl()
    )
    (tmp_path / "ungated.py").write_text(
        "from glshade.mistakes import MISTAKES\n"
        "specular_light = [m for m in MISTAKES if m.name == 'no_specular_gate'][0]"
        ".numpy['specular_light']\n"
    )
    glsl, py = str(tmp_path / "gate.glsl"), str(tmp_path / "ungated.py")
    assert main(["check", glsl, "--numpy", f"{py}:specular_light"]) == 0
    assert (
        main(["check", glsl, "--function", "specular_light", "--numpy", f"{py}:specular_light"])
        == 0
    )
    assert (
        main(["check", glsl, "--function", "diffuse_light", "ambient_light"]) == 0
    )  # no bug there
    assert main(["check", glsl]) == 1
    assert "no_specular_gate" in capsys.readouterr().out
    assert main(["check", glsl, "--numpy", f"{py}:not_lighting"]) == 2
    assert "numpy" in capsys.readouterr().err


def test_cli_check_passes_on_glshades_file_and_writes_a_report(tmp_path, capsys):
    assert main(["check", str(LIGHTING), "--report", str(tmp_path / "ok")]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and "light_behind/phong" in out
    assert (tmp_path / "ok" / "index.html").is_file()
    assert not list((tmp_path / "ok").glob("*.png"))  # images only for failing cases


def test_report_holds_images_reference_and_heatmap_of_failing_cases(renderer, tmp_path):
    path = tmp_path / "s.glsl"
    path.write_text(next(m for m in MISTAKES if m.name == "nl_unclamped").glsl())
    result = check_shader(path, renderer=renderer, report=tmp_path / "report")
    failing = [r for r in result.results if not r.passed]
    page = (tmp_path / "report" / "index.html").read_text()
    for r in failing:
        for kind in ("user", "reference", "diff"):
            assert (tmp_path / "report" / f"{r.case}_{r.shading}_{kind}.png").is_file()
            assert f"{r.case}_{r.shading}_{kind}.png" in page
    assert "nl_unclamped" in page and "FAIL" in page
    with pytest.raises(AssertionError, match="nl_unclamped"):
        assert_shader_parity(path, renderer=renderer)


def _with_error_at(text: str, k: int) -> str:
    lines = text.split("\n")
    assert lines[k - 1].strip().startswith("total +=") or "return" in lines[k - 1], lines[k - 1]
    lines[k - 1] = lines[k - 1].replace(";", " +* ;", 1)  # a syntax error on line k
    return "\n".join(lines)


def test_a_syntax_error_names_the_users_file_and_line(renderer, tmp_path):
    text = LIGHTING.read_text()
    k = next(i for i, line in enumerate(text.split("\n"), 1) if "return ka * Ia;" in line)
    path = tmp_path / "student.glsl"
    path.write_text(_with_error_at(text, k))
    result = check_shader(path, renderer=renderer)
    assert not result.passed and result.error is not None
    assert f"{path}:{k}(" in result.error, result.error
    # the same for a file holding only a few functions, spliced into glshade's
    only = tmp_path / "specular.glsl"
    k = next(i for i, line in enumerate(SPECULAR_ONLY.split("\n"), 1) if "total +=" in line)
    only.write_text(_with_error_at(SPECULAR_ONLY, k))
    with pytest.raises(ShaderCompileError, match=rf"{only}:{k}\("):
        renderer.render(glshade.demo_scene(16, 16), model=glshade.ShadingModel.from_file(only))


def test_an_edited_file_is_used_by_a_live_renderer(renderer, tmp_path):
    path = tmp_path / "student.glsl"
    path.write_text(LIGHTING.read_text())
    model = glshade.ShadingModel.from_file(path)
    assert check_shader(model, renderer=renderer).passed
    scene = glshade.demo_scene(48, 48)
    before = renderer.render(scene, model=model)
    path.write_text(next(m for m in MISTAKES if m.name == "reflection_sign").glsl())
    after = renderer.render(scene, model=model)
    assert np.abs(after.color - before.color).max() > 0.05
    result = check_shader(model, renderer=renderer)
    assert not result.passed and result.mistake[0] == "reflection_sign"


def test_render_and_reference_take_a_model(renderer):
    """The same mistake on both sides renders the same image; flat, Gouraud and Phong
    all run the user's functions."""
    scene = glshade.demo_scene(40, 40)
    model = next(m for m in MISTAKES if m.name == "eye_space_view").model()
    for shading in ("flat", "gouraud", "phong"):
        gl = renderer.render(scene, shading=shading, model=model)
        cpu = glshade.render_reference(scene, shading=shading, model=model)
        plain = renderer.render(scene, shading=shading)
        assert np.abs(gl.color - cpu.color)[gl.mask & cpu.mask].max() < 1e-4
        assert np.abs(gl.color - plain.color).max() > 0.01


def test_exercise_skeleton_says_which_functions_are_missing(renderer, tmp_path, capsys):
    assert main(["exercise", "init", str(tmp_path / "ex")]) == 0
    readme = (tmp_path / "ex" / "README.md").read_text()
    assert "glshade check lighting.glsl" in readme and "max(N.L_i, 0)" in readme
    skeleton = tmp_path / "ex" / "lighting.glsl"
    result = check_shader(skeleton, renderer=renderer)
    assert not result.passed
    assert result.todo == ["ambient_light", "diffuse_light", "specular_light"]
    # write the ambient term: it now passes on its own, the other two still fail
    skeleton.write_text(
        skeleton.read_text().replace(
            "    // TODO: ambient = ka * Ia\n    return vec3(0.0);", "    return ka * Ia;"
        )
    )
    result = check_shader(skeleton, renderer=renderer)
    assert result.todo == ["diffuse_light", "specular_light"]
    assert result.functions == {
        "ambient_light": True,
        "diffuse_light": False,
        "specular_light": False,
    }
    assert main(["exercise", "init", str(tmp_path / "ex")]) == 2  # no overwrite
    assert "exists" in capsys.readouterr().err
    assert exercise.skeleton().count("TODO") == 3


def test_bad_arguments_name_themselves(tmp_path):
    with pytest.raises(ValueError, match="functions"):
        glshade.ShadingModel.from_file(LIGHTING, functions=["no_such"])
    (tmp_path / "x.glsl").write_text("float nothing;\n")
    with pytest.raises(ValueError, match="defines none"):
        glshade.ShadingModel.from_file(tmp_path / "x.glsl").lighting_source()
    with pytest.raises(ValueError, match="functions: diffuse_light not defined"):
        glshade.ShadingModel.from_source(SPECULAR_ONLY, functions=["diffuse_light"]).chosen()
    with pytest.raises(ValueError, match="path"):
        glshade.ShadingModel.from_file(tmp_path / "missing.glsl")
    with pytest.raises(ValueError, match="cases"):
        check.corpus(["nope"])


def test_a_module_beside_the_users_files_is_imported_without_changing_sys_path(
    tmp_path, monkeypatch
):
    import sys

    from glshade.model import load_function

    (tmp_path / "my_lighting.py").write_text(
        "from glshade.lighting import specular_light as _s\n"
        "def specular_light(*args, **kwargs):\n    return _s(*args, **kwargs)\n"
    )
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p != ""])
    name, function = load_function("my_lighting:specular_light")
    assert name == "specular_light" and callable(function)
    assert "" not in sys.path  # the current folder was on it for that import only


KEPT = """const float K = 0.5;
const vec3 GAIN = vec3(2.0,
                       2.0, 2.0);  // over two lines
#define HALF(x) (0.5 * (x))
vec3 ambient_light(vec3 ka, vec3 Ia) {
    return HALF(GAIN * K * 2.0) * ka * Ia;
}
"""


def test_a_files_own_constants_and_macros_are_kept(renderer, tmp_path):
    path = tmp_path / "consts.glsl"
    path.write_text(KEPT)
    result = check_shader(path, renderer=renderer)
    assert result.passed, result.summary()
    source = glshade.ShadingModel.from_file(path).lighting_source()
    assert source.index("const float K = 0.5;") < source.index("vec3 ambient_light")


@pytest.mark.parametrize(
    ("line", "name"),
    [("#define NUM_LIGHTS 4", "NUM_LIGHTS"), ("const float EPSILON = 1e-3;", "EPSILON")],
)
def test_redefining_glshades_own_names_is_refused_with_a_reason(renderer, line, name):
    model = glshade.ShadingModel.from_source(f"{line}\n{KEPT}", "mine.glsl")
    result = check.run_check(model, renderer)
    assert not result.passed and result.error is not None
    assert f"mine.glsl:1: '{name}'" in result.error and "may not redefine" in result.error
    assert "FAIL" in result.summary()


# -- a case's verdict at each tolerance: exactly at it passes, one step past it fails --


def flat_image(value, size=8, mask=None) -> glshade.Image:
    color = np.full((size, size, 3), value, np.float32)
    mask = np.ones((size, size), bool) if mask is None else mask
    return glshade.Image(color, mask, mask.astype(np.float32))


def with_pixel(image, value, at=(4, 4)) -> glshade.Image:
    color = image.color.copy()
    color[at] = value
    return dataclasses.replace(image, color=color)


def test_a_colour_exactly_at_the_absolute_tolerance_passes():
    ref = flat_image(0.5)
    tol = check.Tolerance(absolute=2.0**-10, lsb=1, edge=False)  # exact in float32
    assert check._compare(with_pixel(ref, 0.5 + 2.0**-10), ref, tol)[0]
    assert not check._compare(with_pixel(ref, 0.5 + 2.0**-9), ref, tol)[0]


def test_a_colour_exactly_at_the_lsb_tolerance_passes():
    ref = flat_image(128 / 255)
    tol = check.Tolerance(absolute=1.0, lsb=1, edge=False)
    assert check._compare(with_pixel(ref, 129 / 255), ref, tol)[0]
    passed, figures = check._compare(with_pixel(ref, 130 / 255), ref, tol)
    assert not passed and figures["max_lsb"] == 2


def test_failing_pixels_exactly_at_the_pixel_budget_pass():
    ref = flat_image(0.5)
    tol = check.Tolerance(absolute=0.0, lsb=0, pixel_budget=2, edge=False)
    two = with_pixel(with_pixel(ref, 0.9, (1, 1)), 0.9, (2, 2))
    assert check._compare(two, ref, tol)[0]
    passed, figures = check._compare(with_pixel(two, 0.9, (3, 3)), ref, tol)
    assert not passed and figures["failing_pixels"] == 3


def test_a_coverage_mismatch_counts_against_the_budget():
    ref = flat_image(0.5)
    hole = ref.mask.copy()
    hole[4, 4] = False  # inside the silhouette: no edge allowance applies
    user = flat_image(0.5, mask=hole)
    for edge in (False, True):
        passed, figures = check._compare(user, ref, check.Tolerance(edge=edge))
        assert not passed and figures["failing_pixels"] == figures["coverage_mismatch"] == 1


def test_the_edge_allowance_is_for_silhouette_pixels_only():
    """A pixel coloured as its neighbour is, not as itself: inside the silhouette it fails
    (the allowance is for edges), on the silhouette it passes."""
    ramp = np.linspace(0.0, 0.7, 8, dtype=np.float32)
    mask = np.zeros((8, 8), bool)
    mask[:, :6] = True  # the silhouette: columns 5 and 6
    color = np.broadcast_to(ramp[None, :, None], (8, 8, 3)).copy()
    ref = glshade.Image(color, mask, mask.astype(np.float32))
    tol = check.Tolerance()
    inside = with_pixel(ref, color[4, 3], at=(4, 2))
    passed, figures = check._compare(inside, ref, tol)
    assert not passed and figures["failing_pixels"] == 1
    edge = with_pixel(ref, color[4, 4], at=(4, 5))
    assert check._compare(edge, ref, tol)[0]


def test_a_files_shadow_and_lighting_functions_each_go_into_their_file(renderer):
    """A file holding functions of lighting.glsl and of shadow.glsl: each replaces
    glshade's in its own file, its helper goes in once, before the first of them (in
    lighting.glsl, which the shaders include first), and the program compiles and
    renders a shadow case as glshade's own file does."""
    shadow_lights = _read("shadow.glsl")
    first, last = glshade.model.function_spans(shadow_lights)["shadow_lights"]
    body = "\n".join(shadow_lights.split("\n")[first : last + 1])
    text = (
        "vec3 twice(vec3 v) { return 2.0 * v; }\n"
        "vec3 ambient_light(vec3 ka, vec3 Ia) {\n    return 0.5 * twice(ka * Ia);\n}\n"
        + body.replace("* vis;", "* twice(vec3(0.5 * vis));")
    )
    model = glshade.ShadingModel.from_source(text, "mine.glsl")
    assert model.chosen() == ("ambient_light", "shadow_lights")
    lighting, shadows = model.lighting_source(), model.spliced_source("shadow.glsl")
    assert lighting.count("vec3 twice(") == 1 and "0.5 * twice(ka * Ia)" in lighting
    assert "vec3 twice(" not in shadows and shadows.count("twice(vec3(0.5 * vis))") == 3
    assert '#line 5 "mine.glsl"' in shadows  # the user's lines, for compile errors
    with pytest.raises(ValueError, match="^file: 'phong.frag' is not one of"):
        model.spliced_source("phong.frag")
    build, options = check.CASES["sun_shadow"]
    scene = build()
    mine = renderer.render(scene, model=model, **options)
    ours = renderer.render(scene, **options)
    assert np.abs(mine.color - ours.color).max() < 1e-6
    dark = model.replace(text=text.replace("0.5 * vis", "0.0 * vis"))  # the GPU runs it
    assert np.abs(renderer.render(scene, model=dark, **options).color - ours.color).max() > 0.1
