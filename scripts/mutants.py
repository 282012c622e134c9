"""Mutation testing: do the tests catch what they claim to?

The hand-written mutants (by default): scripts/mutant_list.py's rows, one or more edits
each, over every module and shader (the same mistake in the GLSL and the NumPy at once
among them), and the first round's GLSL mutants of shaders/. Each is applied to one of
``--jobs`` temporary copies of the tree and run against only the tests its row names
(``pytest -x``); its files are put back in ``finally``. The working tree is never
written. A mutant whose text is no longer in its file is reported STALE and not run.

With ``--mutmut``, also mutmut's generated mutants of the core modules (MODULES), each
run against the tests of the module's related test files that call the mutated
function (hours on two cores).

It prints the mutants by kind, the score per module and over all, and every survivor
with its diff, and exits 1 under ``--threshold`` (95%). Mutants judged equivalent (no
test could tell them apart from the original) are listed in EQUIVALENT with a one-line
reason and left out of the score, never hidden.

    python scripts/mutants.py --jobs 2                 # every hand-written mutant
    python scripts/mutants.py --fast                   # CI's fixed subset (FAST)
    python scripts/mutants.py --changed origin/main    # those of the files a change touches
    python scripts/mutants.py --module batch --module bop
    python scripts/mutants.py --only "camera-at-P"     # rerun one survivor
    python scripts/mutants.py --list                   # the mutants and their tests, no run
    python scripts/mutants.py --mutmut --module lighting --limit 40   # mutmut's, spread

CI (.ci/run) runs ``--fast``; docs/testing.md has the figures.
"""

from __future__ import annotations

import argparse
import os
import queue
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mutant_list import KINDS, MUTANTS, Mutant  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PYTHON = sys.executable
MUTMUT = [PYTHON, "-m", "mutmut"]

RENDER_TESTS = ["tests/test_render.py", "tests/test_hard_cases.py", "tests/test_parity.py"]

# module -> (files mutmut mutates, the test files related to them)
MODULES: dict[str, tuple[list[str], list[str]]] = {
    "lighting": (["glshade/lighting.py"], ["tests/test_lighting.py", *RENDER_TESTS]),
    "normals": (
        ["glshade/normals.py"],
        ["tests/test_normals.py", "tests/test_prepare.py", "tests/test_seed.py", *RENDER_TESTS],
    ),
    "camera": (
        ["glshade/camera.py"],
        ["tests/test_camera.py", "tests/test_prepare.py", "tests/test_scene.py", *RENDER_TESTS],
    ),
    "prepare": (
        ["glshade/prepare.py"],
        ["tests/test_prepare.py", "tests/test_seed.py", *RENDER_TESTS],
    ),
    "reference": (
        ["glshade/reference/*.py"],
        ["tests/test_coverage.py", "tests/test_prepare.py", *RENDER_TESTS],
    ),
    "compare": (["glshade/compare.py"], ["tests/test_compare.py"]),
    "image": (
        ["glshade/image.py"],
        ["tests/test_io.py", "tests/test_compare.py", "tests/test_render.py", "tests/test_cli.py"],
    ),
    "matfile": (["glshade/matfile.py"], ["tests/test_io.py", "tests/test_bad_input.py"]),
    "scene": (
        ["glshade/scene.py"],
        ["tests/test_scene.py", "tests/test_bad_input.py", "tests/test_io.py", *RENDER_TESTS],
    ),
}

GLSL_TESTS = ("tests/test_lighting.py", *RENDER_TESTS, "tests/test_lights.py")  # lights last


def _m(name: str, file: str, old: str, new: str) -> Mutant:
    """One of the first round's GLSL mutants: shaders/``file``, run against GLSL_TESTS."""
    kind = next((k for k, words in _GLSL_KINDS.items() if any(w in name for w in words)), "swap")
    return Mutant("shaders", kind, name, GLSL_TESTS, ((f"shaders/{file}", old, new),))


_GLSL_KINDS = {
    "flip": ("flipped",),
    "guard": ("dropped", "ignored"),
    "sign": ("negated", "+ L", "V - R", "L - V"),
    "constant": ("as 1e-2", "0.1", "1/4", "x = 2", "gives 0", "1(N.L)", "c2 d", "w = 0"),
}
L = "lighting.glsl"
GLSL_MUTANTS = [
    # comparison flips
    _m("normalize: len > EPSILON flipped", L, "len > EPSILON ?", "len < EPSILON ?"),
    _m("phong_factor: r_dot_v <= 0 flipped", L, "if (r_dot_v <= 0.0)", "if (r_dot_v >= 0.0)"),
    _m("phong_factor: series branch x < 0.01 flipped", L, "x < 0.01 ?", "x > 0.01 ?"),
    _m("light_vector: d <= eps flipped", L, "if (d <= u_eps_distance)", "if (d >= u_eps_distance)"),
    _m(
        "specular: dc <= eps flipped",
        L,
        "if (dc <= u_eps_distance) return vec3(0.0);",
        "if (dc >= u_eps_distance) return vec3(0.0);",
    ),
    _m(
        "specular: n_dot_l <= EPS_COS flipped",
        L,
        "if (n_dot_l <= EPS_COS)",
        "if (n_dot_l >= EPS_COS)",
    ),
    _m("phong_factor: ncoeff == 0 flipped", L, "if (ncoeff == 0.0)", "if (ncoeff != 0.0)"),
    # dropped clamps and guards
    _m("diffuse: max(N.L, 0) dropped", L, "max(dot(N, L), 0.0)", "dot(N, L)"),
    _m(
        "normalize: zero-length guard dropped",
        L,
        "return len > EPSILON ? v / len : vec3(0.0);",
        "return v / len;",
    ),
    _m("phong_factor: R.V <= 0 guard dropped", L, "if (r_dot_v <= 0.0) return 0.0;", ""),
    _m("phong_factor: ncoeff == 0 guard dropped", L, "if (ncoeff == 0.0) return 1.0;", ""),
    _m("specular: N.L > 0 guard dropped", L, "if (n_dot_l <= EPS_COS) continue;", ""),
    _m("specular: camera-at-P guard dropped", L, "if (dc <= u_eps_distance) return vec3(0.0);", ""),
    _m(
        "phong.frag: renormalisation dropped",
        "phong.frag",
        "safe_normalize(FROM_VARYING(v_normal_world))",
        "FROM_VARYING(v_normal_world)",
    ),
    _m(
        "gouraud.vert: normalisation dropped",
        "gouraud.vert",
        "vec3 N = safe_normalize(world_normal(in_normal));",
        "vec3 N = world_normal(in_normal);",
    ),
    # swapped operands
    _m("light_vector: S - P swapped", L, "vec3 to_light = S - P;", "vec3 to_light = P - S;"),
    _m(
        "specular: C - P swapped",
        L,
        "vec3 to_camera = C - P;\n    float dc = length(to_camera);\n"
        "    if (dc <= u_eps_distance) return vec3",
        "vec3 to_camera = P - C;\n    float dc = length(to_camera);\n"
        "    if (dc <= u_eps_distance) return vec3",
    ),
    _m(
        "attenuation: c1 and c2 swapped",
        L,
        "u_attenuation.y * d + u_attenuation.z * d * d",
        "u_attenuation.z * d + u_attenuation.y * d * d",
    ),
    _m("specular: ks for kd", L, "return ks * total;", "return kd * total;"),
    _m(
        "phong_light: ambient with kd",
        L,
        "ambient_light(ka, u_ambient_intensity)",
        "ambient_light(kd, u_ambient_intensity)",
    ),
    _m("phong_factor: R - V as V - R", L, "vec3 d = R - V;", "vec3 d = V - R;"),
    _m(
        "phong.vert: ka from kd",
        "phong.vert",
        "v_ka = TO_VARYING(in_ka);",
        "v_ka = TO_VARYING(in_kd);",
    ),
    _m(
        "gouraud.vert: centroid ignored",
        "gouraud.vert",
        "vec3 P = world_position(in_centroid);",
        "vec3 P = world_position(in_position);",
    ),
    _m(
        "interpolation: a * w as a / w",
        "interpolation.glsl",
        "#define TO_VARYING(a) ((a) * gl_Position.w)",
        "#define TO_VARYING(a) ((a) / gl_Position.w)",
    ),
    _m(
        "interpolation: a * 1/w as a / (1/w)",
        "interpolation.glsl",
        "#define FROM_VARYING(a) ((a) * gl_FragCoord.w)",
        "#define FROM_VARYING(a) ((a) / gl_FragCoord.w)",
    ),
    _m("output: depth 1/w as w", "output.glsl", "1.0 / gl_FragCoord.w", "gl_FragCoord.w"),
    # sign flips
    _m("light_vector: L negated", L, "L = to_light / d;", "L = -to_light / d;"),
    _m("specular: V negated", L, "vec3 V = to_camera / dc;", "vec3 V = -to_camera / dc;"),
    _m(
        "specular: R = 2(N.L)N + L",
        L,
        "vec3 R = 2.0 * n_dot_l * N - L;",
        "vec3 R = 2.0 * n_dot_l * N + L;",
    ),
    _m(
        "casters: blinn H from L - V",
        L,
        "color += ks * phong_factor(N, safe_normalize(L + V), u_ncoeff);",
        "color += ks * phong_factor(N, safe_normalize(L - V), u_ncoeff);",
    ),
    _m("phong_factor: log series negated", L, "? -x * (1.0", "? x * (1.0"),
    _m(
        "phong_factor: exponent negated",
        L,
        "return exp(ncoeff * log_c);",
        "return exp(-ncoeff * log_c);",
    ),
    _m(
        "phong.vert: normal negated",
        "phong.vert",
        "v_normal_world = TO_VARYING(world_normal(in_normal));",
        "v_normal_world = TO_VARYING(-world_normal(in_normal));",
    ),
    # constant changes
    _m(
        "phong_factor: x = 2 |R - V|^2",
        L,
        "float x = 0.5 * dot(d, d);",
        "float x = 2.0 * dot(d, d);",
    ),
    _m("phong_factor: series 0.5 term dropped", L, "(1.0 + x * (0.5 + x *", "(1.0 + x * (x *"),
    _m("phong_factor: series 1/3 as 1/4", L, "1.0 / 3.0 + 0.25 * x", "1.0 / 4.0 + 0.25 * x"),
    _m("phong_factor: series switch at 0.1", L, "x < 0.01 ?", "x < 0.1 ?"),
    _m(
        "phong_factor: n = 0 gives 0",
        L,
        "if (ncoeff == 0.0) return 1.0;",
        "if (ncoeff == 0.0) return 0.0;",
    ),
    _m(
        "specular: R = 1(N.L)N - L",
        L,
        "vec3 R = 2.0 * n_dot_l * N - L;",
        "vec3 R = 1.0 * n_dot_l * N - L;",
    ),
    _m("attenuation: c2 d^2 as c2 d", L, "u_attenuation.z * d * d", "u_attenuation.z * d"),
    _m("EPSILON 1e-6 as 1e-2", L, "const float EPSILON = 1e-6;", "const float EPSILON = 1e-2;"),
    _m("EPS_COS 1e-6 as 1e-2", L, "const float EPS_COS = 1e-6;", "const float EPS_COS = 1e-2;"),
    _m(
        "camera: w = 0",
        "camera.glsl",
        "u_clip_from_object * vec4(position_object, 1.0)",
        "u_clip_from_object * vec4(position_object, 0.0)",
    ),
]

# Mutants no test could tell from the original: mutant -> (its changed line, why). The
# line is checked too, so a renumbered mutant is judged again, not excused.
F64 = "astype(None) is astype(float64)"
SK_RANGE = "scikit-image takes data_range 255 from the uint8 dtype"
CLIPPED = "clipped again (or already in range) before use"
EQUIVALENT: dict[str, tuple[str, str]] = {
    "textures: sRGB: linear segment below 0.04045 only": (
        "np.where(t < 0.04045, t / 12.92",
        "texels are float32 before the decode, and no float32 is 0.04045 (the nearest is "
        "0.0404499993): <= and < agree on every texel",
    ),
    "shaders: phong_factor: R - V as V - R": ("vec3 d = V - R;", "|V - R|^2 = |R - V|^2"),
    "shaders: specular: camera-at-P guard dropped": (
        "",
        "not observable on llvmpipe: a lighting point within eps (1e-6 x the scene) of the "
        "camera has zc < near (>= 1e-5 x far), so only clipped-away vertices reach it, and "
        "llvmpipe's 0/0 there left every image finite and unchanged (measured)",
    ),
    "glshade.compare.x_compare__mutmut_14": (
        "diff = np.abs(a.color.astype(None) - b.color.astype(np.float64))[both]",
        F64,
    ),
    "glshade.compare.x_compare__mutmut_15": (
        "diff = np.abs(a.color.astype(np.float64) - b.color.astype(None))[both]",
        F64,
    ),
    "glshade.compare.x_compare__mutmut_19": (
        "lsb = np.abs(a.to_uint8().astype(None) - b.to_uint8().astype(np.int16))[both]",
        "uint8 as float64: the same differences",
    ),
    "glshade.compare.x_compare__mutmut_20": (
        "lsb = np.abs(a.to_uint8().astype(np.int16) - b.to_uint8().astype(None))[both]",
        "uint8 as float64: the same differences",
    ),
    "glshade.compare.x_compare__mutmut_22": (
        "da, db = a.depth[both].astype(None), b.depth[both].astype(np.float64)",
        F64,
    ),
    "glshade.compare.x_compare__mutmut_23": (
        "da, db = a.depth[both].astype(np.float64), b.depth[both].astype(None)",
        F64,
    ),
    "glshade.compare.x_compare__mutmut_25": (
        "with np.errstate(divide=None):",
        "only whether a warning is shown",
    ),
    "glshade.compare.x_compare__mutmut_30": (
        "if ((ua != ub).any()) or True",
        "scikit-image's PSNR of equal images is inf too",
    ),
    "glshade.compare.x_compare__mutmut_34": (
        "float(peak_signal_noise_ratio(ua, ub, data_range=None))",
        SK_RANGE,
    ),
    "glshade.compare.x_compare__mutmut_37": ("float(peak_signal_noise_ratio(ua, ub, ))", SK_RANGE),
    "glshade.lighting.x_specular_light__mutmut_34": (
        "to_camera = np.asarray(C, dtype=None) - P",
        "C minus the float64 P is float64 whatever C's dtype",
    ),
    "glshade.compare.x_compare__mutmut_113": (
        "outliers=int((diff.max(axis=1) > tol).sum()) if (diff.size) or True else 0,",
        "an empty (0, 3) diff gives an empty max and a sum of 0 anyway",
    ),
    "glshade.compare.x_compare__mutmut_42": ('else float("INF")', 'float("INF") is inf'),
    "glshade.compare.x_compare__mutmut_50": (
        "float(structural_similarity(ua, ub, channel_axis=2, data_range=None))",
        SK_RANGE,
    ),
    "glshade.compare.x_compare__mutmut_54": (
        "float(structural_similarity(ua, ub, channel_axis=2, ))",
        SK_RANGE,
    ),
    "glshade.compare.x_compare__mutmut_62": ('else float("NAN")', 'float("NAN") is nan'),
    "glshade.compare.x_heatmap__mutmut_5": (
        "d = np.abs(a.color.astype(None) - b.color.astype(np.float64)).max(axis=2)",
        F64,
    ),
    "glshade.compare.x_heatmap__mutmut_6": (
        "d = np.abs(a.color.astype(np.float64) - b.color.astype(None)).max(axis=2)",
        F64,
    ),
    "glshade.compare.x_heatmap__mutmut_23": ("t = np.clip(d / top, None, 1.0)", "d >= 0"),
    "glshade.compare.x_heatmap__mutmut_24": ("t = np.clip(d / top, 0.0, None)", CLIPPED),
    "glshade.compare.x_heatmap__mutmut_30": ("t = np.clip(d / top, 0.0, 2.0)", CLIPPED),
    "glshade.compare.x_heatmap__mutmut_37": (
        "out = np.stack([np.clip(2 * t, None, 1), np.clip(2 * t - 1, 0, 1), "
        "np.zeros_like(t)], axis=2)",
        "t >= 0",
    ),
    "glshade.compare.x_heatmap__mutmut_48": (
        "out = np.stack([np.clip(2 * t, 0, 1), np.clip(2 * t - 1, 0, None), "
        "np.zeros_like(t)], axis=2)",
        CLIPPED,
    ),
    "glshade.compare.x_heatmap__mutmut_57": (
        "out = np.stack([np.clip(2 * t, 0, 1), np.clip(2 * t - 1, 0, 2), "
        "np.zeros_like(t)], axis=2)",
        CLIPPED,
    ),
}


def is_equivalent(o: Outcome) -> bool:
    return o.name in EQUIVALENT and EQUIVALENT[o.name][0] == changed_line(o.diff)


def copy_tree(dest: Path) -> None:
    """The working tree as git sees it (tracked and untracked, not ignored) into dest."""
    out = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "-z"],
        cwd=ROOT,
        check=True,
        capture_output=True,
    ).stdout.decode()
    for rel in filter(None, out.split("\0")):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def environment(work: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


PYTEST_ARGS = ["-x", "-q", "-p", "no:cacheprovider", "--hypothesis-profile=mutants"]


def mutmut_config(sources: list[str], tests: list[str]) -> str:
    def toml_list(items: list[str]) -> str:
        return "[" + ", ".join(f'"{x}"' for x in items) + "]"

    return (
        "\n[tool.mutmut]\n"
        'source_paths = ["glshade"]\n'
        f"only_mutate = {toml_list(sources)}\n"
        f"pytest_add_cli_args_test_selection = {toml_list(tests)}\n"
        f"pytest_add_cli_args = {toml_list(PYTEST_ARGS)}\n"
        'also_copy = ["shaders", "scripts", "docs", "README.md"]\n'
        'process_isolation = "forkserver"\n'  # fork after an EGL context is not safe
        "use_git_change_detection = false\n"
    )


LIST_MUTANTS = """
import sys
from pathlib import Path
from mutmut.mutation.file_mutation import mutate_file_contents
from mutmut.utils.format_utils import get_mutant_name
for pattern in sys.argv[1:]:
    for path in sorted(Path().glob(pattern)):
        for name in mutate_file_contents(str(path), path.read_text()).mutant_names:
            print(get_mutant_name(path, name))
"""


def mutant_names(work: Path, sources: list[str]) -> list[str]:
    """Every mutant mutmut makes of ``sources``, named as mutmut names them (listed in
    ``work``, where mutmut reads its configuration)."""
    out = subprocess.run(
        [PYTHON, "-c", LIST_MUTANTS, *sources],
        cwd=work,
        env=environment(work),
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return out.split()


def spread(items: list[str], limit: int | None) -> list[str]:
    """``limit`` items evenly spread over the list (every function gets its share)."""
    if limit is None or limit >= len(items):
        return items
    step = len(items) / limit
    return [items[int(i * step)] for i in range(limit)]


@dataclass
class Outcome:
    name: str
    status: str  # killed, survived, timeout, no tests, ...
    diff: str = ""


def changed_line(diff: str) -> str:
    added = [
        ln[1:].strip()
        for ln in diff.splitlines()
        if ln.startswith("+") and not ln.startswith("+++")
    ]
    return added[0] if added else ""


def run_python(
    module: str,
    tmp: Path,
    limit: int | None,
    jobs: int,
    only: str | None = None,
    results_only: bool = False,
) -> list[Outcome]:
    sources, tests = MODULES[module]
    work = tmp / f"py-{module}"
    env = environment(work)
    if results_only:  # the verdicts a previous run left in --keep's folder
        return collect(work, env, None)
    copy_tree(work)
    with open(work / "pyproject.toml", "a") as fh:
        fh.write(mutmut_config(sources, tests))
    names = spread([n for n in mutant_names(work, sources) if not only or only in n], limit)
    print(f"\n== {module}: {len(names)} mutants, tests {' '.join(Path(t).name for t in tests)}")
    if not names:
        return []
    start = time.perf_counter()
    log = work / "mutmut.log"
    print(f"   mutmut's progress: {log}")
    with open(log, "w") as fh:
        run = subprocess.run(
            [*MUTMUT, "run", "--max-children", str(jobs), *names],
            cwd=work,
            env=env,
            stdout=fh,
            stderr=subprocess.STDOUT,
        )
    if run.returncode != 0:
        print(log.read_text()[-4000:])
        raise SystemExit(f"mutmut failed on {module} (exit status {run.returncode})")
    outcomes = collect(work, env, names)
    print(f"   {time.perf_counter() - start:.0f} s")
    return outcomes


def collect(work: Path, env: dict[str, str], names: list[str] | None) -> list[Outcome]:
    """mutmut's verdicts on ``names`` (None: every mutant it has checked), with the diff
    of each one not killed."""
    listing = subprocess.run(
        [*MUTMUT, "results", "--all", "true"], cwd=work, env=env, capture_output=True, text=True
    ).stdout
    status = dict(re.findall(r"^\s+(\S+): (.+)$", listing, flags=re.MULTILINE))
    if names is None:
        names = [n for n, v in status.items() if v != "not checked"]
    outcomes = []
    for name in names:
        outcome = Outcome(name, status.get(name, "not checked"))
        if outcome.status not in ("killed", "timeout"):
            outcome.diff = subprocess.run(
                [*MUTMUT, "show", name], cwd=work, env=env, capture_output=True, text=True
            ).stdout
        outcomes.append(outcome)
    return outcomes


def hand_mutants() -> list[Mutant]:
    """Every hand-written mutant: scripts/mutant_list.py's rows, then the first round's
    GLSL mutants of shaders/."""
    return [*MUTANTS, *GLSL_MUTANTS]


def diff_of(m: Mutant) -> str:
    return "".join(f"--- {f}\n-    {old}\n+    {new}\n" for f, old, new in m.edits)


def stale(m: Mutant, root: Path) -> str | None:
    """Why the mutant cannot be applied to the tree at ``root`` (None: it can)."""
    for f, old, _ in m.edits:
        path = root / f
        n = path.read_text().count(old) if path.is_file() else 0
        if n != 1:
            return f"{old!r} is {n} times in {f}, not once"
    return None


def apply_and_test(m: Mutant, work: Path, timeout: float) -> str:
    """Apply ``m`` to the copy at ``work``, run its tests there, put the files back (also
    when the run is interrupted), and say killed, survived or timeout."""
    originals = {f: (work / f).read_text() for f, _, _ in m.edits}
    try:
        for f, old, new in m.edits:
            path = work / f
            path.write_text(path.read_text().replace(old, new))
        run = subprocess.run(
            [PYTHON, "-m", "pytest", *PYTEST_ARGS, *m.tests],
            cwd=work,
            env=dict(environment(work), PYTHONPATH=str(work)),
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        if run.returncode not in (0, 1):  # 2: interrupted or a collection error, ...
            tail = (run.stdout + run.stderr).strip().splitlines()[-3:]
            return "error: " + " / ".join(tail)
        return "survived" if run.returncode == 0 else "killed"
    except subprocess.TimeoutExpired:
        return "timeout"
    finally:
        for f, text in originals.items():
            (work / f).write_text(text)


def run_hand(
    mutants: list[Mutant], tmp: Path, jobs: int, timeout: float
) -> dict[str, list[Outcome]]:
    """Each mutant applied to one of ``jobs`` copies of the tree and run against its own
    tests; the outcomes by module. The working tree itself is never written."""
    results: dict[str, list[Outcome]] = {}
    runnable = []
    for m in mutants:
        why = stale(m, ROOT)
        if why:
            print(f"   STALE    {m.module}: {m.name}: {why}; not run")
        else:
            runnable.append(m)
    print(f"\n== {len(runnable)} hand-written mutants, {jobs} at a time")
    copies: queue.Queue[Path] = queue.Queue()
    for k in range(max(1, jobs)):
        work = tmp / f"hand-{k}"
        copy_tree(work)
        copies.put(work)

    def one(m: Mutant) -> Outcome:
        work = copies.get()
        start = time.perf_counter()
        try:
            status = apply_and_test(m, work, timeout)
        finally:
            copies.put(work)
        print(f"   {status[:8]:8s} {time.perf_counter() - start:5.1f} s  {m.module}: {m.name}")
        if status.startswith("error"):
            print(f"            {status}")
        return Outcome(f"{m.module}: {m.name}", status, diff_of(m))

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        outcomes = list(pool.map(one, runnable))
    for m, o in zip(runnable, outcomes, strict=True):
        results.setdefault(m.module, []).append(o)
    return results


def changed_files(ref: str) -> set[str]:
    """Files that differ between ``ref`` and the working tree (committed or not)."""
    out = subprocess.run(
        ["git", "diff", "--name-only", ref], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout
    return set(out.split())


def touching(mutants: list[Mutant], files: set[str]) -> list[Mutant]:
    """The mutants that edit one of ``files`` or whose tests are among them."""
    return [
        m
        for m in mutants
        if {f for f, _, _ in m.edits} & files or {t.split("::")[0] for t in m.tests} & files
    ]


def report(results: dict[str, list[Outcome]]) -> float:
    total_killed = total_judged = 0
    print("\n== score (killed + timeout) / (mutants - equivalent)")
    survivors, equivalents = [], []
    for module, outcomes in results.items():
        killed = sum(o.status in ("killed", "timeout") for o in outcomes)
        equivalent = [
            o for o in outcomes if o.status not in ("killed", "timeout") and is_equivalent(o)
        ]
        judged = len(outcomes) - len(equivalent)
        total_killed += killed
        total_judged += judged
        score = 100.0 * killed / judged if judged else 100.0
        shown = f"{killed:4d} / {judged:4d}  {score:5.1f}%"
        print(f"   {module:10s} {shown}  ({len(equivalent)} equivalent)")
        equivalents += equivalent
        survivors += [
            o for o in outcomes if o.status not in ("killed", "timeout") and o not in equivalent
        ]
    score = 100.0 * total_killed / total_judged if total_judged else 100.0
    print(f"   {'all':10s} {total_killed:4d} / {total_judged:4d}  {score:5.1f}%")
    for o in equivalents:
        print(f"\nequivalent: {o.name}: {changed_line(o.diff)}  # {EQUIVALENT[o.name][1]}")
    for o in survivors:
        print(f"\nSURVIVED ({o.status}): {o.name}\n{o.diff.strip()}")
    return score


# CI's fixed subset (--fast): quick to run (one test file or less each, about 3 minutes in
# all on two shared cores) and one of each kind of gap: both languages at once, what a test
# compares against, layouts and orders, thresholds.
FAST = (
    "lighting: diffuse: max(N.L, 0) dropped",
    "lighting: specular: R = 2(N.L)N + L",
    "lights: sun: L = +D",
    "lights: spot: band as outer - inner",
    "textures: texture rows not flipped (top for bottom)",
    "budget: budget: Phong where error >= max_error",
    "camera: OpenCV: cx without the half pixel",
    "bop: bbox width without + 1",
    "batch: a frame done when any output is whole",
    "batch: journal: torn line cut keeps its newline",
    "limits: a value equal to its limit refused",
    "check: the pixel budget itself fails",
    "grade: rubric: unweighted mean",
)


def kinds_table(mutants: list[Mutant]) -> None:
    print("\n== mutants by kind")
    for kind, what in KINDS.items():
        n = sum(m.kind == kind for m in mutants)
        print(f"   {kind:10s} {n:4d}  {what}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--module", action="append", help="repeatable (a row of the score); default: all"
    )
    ap.add_argument("--only", help="only mutants whose name contains this (e.g. a survivor)")
    ap.add_argument("--fast", action="store_true", help="CI's fixed subset (FAST)")
    ap.add_argument(
        "--changed", metavar="REF", help="the mutants of files that differ from git REF"
    )
    ap.add_argument("--jobs", type=int, default=1, help="mutants tested at once (default 1)")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds a mutant's tests get")
    ap.add_argument("--threshold", type=float, default=95.0, help="the score to reach, percent")
    ap.add_argument("--list", action="store_true", help="print the mutants, run nothing")
    ap.add_argument(
        "--mutmut",
        action="store_true",
        help="also mutmut's generated mutants of the core modules (hours on two cores)",
    )
    ap.add_argument("--limit", type=int, help="with --mutmut: at most this many per module")
    ap.add_argument(
        "--keep", type=Path, help="work in this folder and keep it (default: a temp folder)"
    )
    ap.add_argument(
        "--results-only",
        action="store_true",
        help="print the report of a previous --mutmut run kept with --keep",
    )
    args = ap.parse_args(argv)
    if args.results_only and args.keep is None:
        ap.error("--results-only needs --keep DIR")
    chosen = hand_mutants()
    if args.module:
        unknown = set(args.module) - {m.module for m in chosen} - set(MODULES)
        if unknown:
            ap.error(f"--module: no mutants of {sorted(unknown)}")
        chosen = [m for m in chosen if m.module in args.module]
    if args.only:
        chosen = [m for m in chosen if args.only in m.name]
    unknown_fast = set(FAST) - {f"{m.module}: {m.name}" for m in hand_mutants()}
    if unknown_fast:  # a renamed or removed mutant must not shrink CI's subset unseen
        ap.error(f"FAST names no mutant: {sorted(unknown_fast)}")
    if args.fast or args.changed:
        picked = [m for m in chosen if args.fast and f"{m.module}: {m.name}" in FAST]
        if args.changed:
            picked += [m for m in touching(chosen, changed_files(args.changed)) if m not in picked]
        chosen = picked
    if args.list:
        for m in chosen:
            files = " ".join(sorted({f for f, _, _ in m.edits}))
            print(f"{m.module:9s} {m.kind:10s} {m.name}  [{files}]  tests: {' '.join(m.tests)}")
        kinds_table(chosen)
        return 0
    tmp = args.keep or Path(tempfile.mkdtemp(prefix="glshade-mutants-"))
    tmp.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    results: dict[str, list[Outcome]] = {}
    try:
        if not args.results_only:
            results = run_hand(chosen, tmp, args.jobs, args.timeout)
        if args.mutmut:
            modules = [x for x in args.module or list(MODULES) if x in MODULES]
            for module in modules:
                results[f"mutmut {module}"] = run_python(
                    module, tmp, args.limit, args.jobs, args.only, args.results_only
                )
    finally:
        if args.keep is None:
            shutil.rmtree(tmp, ignore_errors=True)
    kinds_table(chosen)
    score = report(results)
    print(f"\n{time.perf_counter() - start:.0f} s in all")
    return 0 if score >= args.threshold else 1


if __name__ == "__main__":
    sys.exit(main())
