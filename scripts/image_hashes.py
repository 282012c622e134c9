"""Hashes of every output of a fixed set of renders, to show a refactor changed no image.

Each line: a case name and the SHA-256 (first 16 hex digits) of each array the render
returned (colour, depth, mask, object ids, normals) and of the error budget's split, on
the GPU renderer and the CPU reference. Run it on two commits and diff the outputs:

    python scripts/image_hashes.py > after.txt
    git stash; python scripts/image_hashes.py > before.txt; git stash pop
    diff before.txt after.txt

The cases: the demo's eight-image figure and flat shading; the duck's seed-preset figure
(the reference for its all-terms images only: 1200 x 1200 is slow there); the error
budget on the duck, on the demo and with a user's model; posed objects with object ids
and normals; a textured GLB of three posed objects; the three light types; MSAA.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

import glshade
from glshade.compose import make_scene
from glshade.demo import demo_scene, write_textured_glb
from glshade.gl.renderer import SPLIT_ALWAYS

DUCK = Path(glshade.__file__).resolve().parent / "data" / "hw3.mat"  # the glshade imported
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the posed scene
from tests.test_objects import posed_scene  # noqa: E402

NO_DIFFUSE = """vec3 diffuse_light(vec3 P, vec3 N, vec3 kd,
                   vec3 S[NUM_LIGHTS], vec3 I0[NUM_LIGHTS]) {
    return vec3(0.0);
}
"""
TERMS = ("ambient", "diffuse", "specular", "all")


def digest(value: Any) -> str:
    if isinstance(value, list | tuple):
        value = np.concatenate([np.asarray(v, dtype=np.int64).ravel() for v in value])
    a = np.ascontiguousarray(value)
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()[
        :16
    ]


def describe(image: glshade.Image) -> str:
    parts = [f"color={digest(image.color)}", f"depth={digest(image.depth)}"]
    parts.append(f"mask={digest(image.mask)}")
    for name in ("object_id", "normals"):
        value = getattr(image, name, None)
        if value is not None:
            parts.append(f"{name}={digest(value)}")
    split = image.info.get("split") if isinstance(image.info, dict) else None
    if split:
        parts.append(f"split={digest(split['phong_faces'])}")
    return " ".join(parts)


def cases(tmp: Path) -> Iterator[tuple[str, glshade.Scene, dict[str, Any], bool]]:
    """(name, scene, options, also on the reference)."""
    demo = demo_scene(96, 128)
    for shading in ("gouraud", "phong"):
        for terms in TERMS:
            yield f"demo {shading} {terms}", demo, dict(shading=shading, terms=terms), True
    yield "demo flat", demo, dict(shading="flat"), True
    yield "demo msaa", demo, dict(samples=4), False
    duck = glshade.load_mat(DUCK)
    for shading in ("gouraud", "phong"):
        for terms in TERMS:
            # labels as before preset 'seed' became the program's: seed-approx renders
            # what 'seed' did, so hashes from either side of that rename compare
            opts = dict(shading=shading, terms=terms, preset="seed-approx")
            yield f"duck seed {shading} {terms}", duck, opts, terms == "all"
    yield "duck phong", duck, {}, False
    yield "duck budget", duck, dict(max_error=1 / 255), False
    yield "demo budget", demo, dict(max_error=0.004), True
    model = glshade.ShadingModel.from_source(
        NO_DIFFUSE, "no_diffuse.glsl", numpy={"diffuse_light": lambda P, *a, **k: 0.0 * P}
    )
    yield "demo model budget", demo, dict(max_error=0.004, model=model), True
    posed = posed_scene(4)
    for shading in ("flat", "gouraud", "phong"):
        opts = dict(shading=shading, outputs=("object_id", "normals"))
        yield f"posed {shading}", posed, opts, True
    yield "posed painter", posed, dict(preset="seed-approx", outputs=("object_id",)), True
    write_textured_glb(tmp / "balls.glb")
    balls = make_scene(list(glshade.load_scene(tmp / "balls.glb").items), size=(96, 128))
    for shading in ("gouraud", "phong"):
        yield f"textured {shading}", balls, dict(shading=shading), True
    lit = demo.replace(
        lights=[
            glshade.PointLight([2, -2, 3], [0.6, 0.6, 0.6]),
            glshade.DirectionalLight([0.3, 0.2, -1], [0.5, 0.4, 0.3]),
            glshade.SpotLight([0, 0, 4], [0, 0, -1], 10, 25, [0.8, 0.8, 0.8]),
        ]
    )
    for shading in ("flat", "gouraud", "phong"):
        yield f"lights {shading}", lit, dict(shading=shading, attenuation="inverse_square"), True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-reference", action="store_true", help="the GPU renders only")
    args = parser.parse_args(argv)
    renderer = glshade.Renderer()
    # the budget's cases render its split, as before the cost model chose where it pays
    renderer.costs = {**renderer.costs, **SPLIT_ALWAYS}
    render_reference: Callable[..., glshade.Image] = glshade.render_reference
    with tempfile.TemporaryDirectory() as tmp:
        for name, scene, opts, reference in cases(Path(tmp)):
            model = opts.pop("model", None)
            extra = {"model": model} if model is not None else {}
            print(f"{name:28s} gl  {describe(renderer.render(scene, **opts, **extra))}")
            if reference and not args.no_reference:
                cpu = render_reference(scene, **opts, **extra)
                print(f"{name:28s} cpu {describe(cpu)}")
            sys.stdout.flush()
    # every program those renders compiled, as a reader sees it: without the blank lines
    # and #line directives that only keep compile errors' line numbers
    texts = []
    for program in renderer.programs._programs.values():
        for text in renderer.programs.compiled_source(program):
            lines = text.split("\n")
            texts.append("\n".join(x for x in lines if x.strip() and not x.startswith("#line")))
    joined = np.frombuffer("\0".join(sorted(texts)).encode(), dtype=np.uint8)
    print(f"{'programs':28s} gl  {len(texts)} stages={digest(joined)}")
    renderer.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
