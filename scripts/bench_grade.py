"""How long `glshade grade` takes on a class of 40: builds the folder and grades it.

The class: correct copies of glshade's lighting.glsl (some with comments changed), each
known mistake of glshade.mistakes that is a GLSL edit, attenuation by d instead of d^2,
a spot without its cone, a reversed sun, a runaway loop, a compile error and an empty
file. Prints each student's status and score, the wall time, the per-status counts and
the mean time of a passing student (the issue's target: 40 students within 60 s on two
cores, about 1 s a passing student).

    python scripts/bench_grade.py [--workers 2] [--timeout 30] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from glshade.glsl import read_shader
from glshade.grade import STATUSES, TIMEOUT, grade_folder
from glshade.mistakes import MISTAKES

RUNAWAY = """vec3 ambient_light(vec3 ka, vec3 Ia) {
    vec3 c = vec3(0.0);
    for (int i = 0; i >= 0; i += 0) { c += ka * Ia; }
    return c;
}
"""
CONE = """    float band = cos_cone.x - cos_cone.y;
    if (band <= 0.0) return cos_theta >= cos_cone.y ? 1.0 : 0.0;
    return clamp((cos_theta - cos_cone.y) / band, 0.0, 1.0);"""


def build(folder: Path, size: int = 40) -> dict[str, str]:
    """Write the class into ``folder``: name -> what the student did."""
    text = read_shader("lighting.glsl")
    students = {f"mistake_{m.name}": m.glsl() for m in MISTAKES if m.edits}
    students["attenuation_by_d"] = text.replace("u_attenuation.z * d * d", "u_attenuation.z * d")
    students["spot_without_cone"] = text.replace(CONE, "    return 1.0;")
    sun = "vec3 L = -u_directional_direction[i];"
    students["sun_reversed"] = text.replace(sun, sun.replace("-", ""))
    students["runaway_loop"] = RUNAWAY
    students["compile_error"] = text.replace("return ka * Ia;", "return ka * Ia")
    students["empty"] = ""
    k = 0
    while len(students) < size:
        k += 1
        students[f"correct_{k:02d}"] = f"// student {k}: my lighting\n" + text
    for name, glsl in students.items():
        if k % 2:  # some as a subfolder, as a course's hand-in might be
            (folder / name).mkdir()
            (folder / name / "lighting.glsl").write_text(glsl)
        else:
            (folder / f"{name}.glsl").write_text(glsl)
        k += 1
    return students


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--timeout", type=float, default=TIMEOUT)
    parser.add_argument("--students", type=int, default=40)
    parser.add_argument("--keep", metavar="DIR", help="build the class here and keep it")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        build(folder, args.students)
        t0 = time.perf_counter()
        grades = grade_folder(folder, workers=args.workers, timeout=args.timeout)
        wall = time.perf_counter() - t0
    print(f"{'student':<34} {'status':<13} {'score':>5} {'s':>6}  mistakes")
    for g in grades:
        print(
            f"{g.student:<34} {g.status:<13} {g.score:>5.1f} {g.seconds:>6.2f}  "
            f"{','.join(g.mistakes) or '-'}"
        )
    counts = {s: sum(g.status == s for g in grades) for s in STATUSES}
    passing = [g.seconds for g in grades if g.status == "graded" and g.score == 100]
    print(
        f"{len(grades)} students, {args.workers or 'default'} workers, {os.cpu_count()} cores: "
        f"{wall:.1f} s wall; " + ", ".join(f"{n} {s}" for s, n in counts.items())
    )
    if passing:
        print(
            f"passing students: {len(passing)}, {sum(passing) / len(passing):.2f} s each "
            f"(first {passing[0]:.2f} s, median {sorted(passing)[len(passing) // 2]:.2f} s)"
        )


if __name__ == "__main__":
    main()
