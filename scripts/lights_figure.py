"""The figure of docs/lights.md (SPEC section 13): one scene under a point light, a sun
and a spot light, each alone, then all three, rendered on the GPU (docs/img/lights.png).

    python scripts/lights_figure.py [--out docs/img/lights.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import glshade
from glshade.demo import icosphere
from glshade.image import write_png

LIGHTS = {
    "point": glshade.PointLight([2.0, -2.0, 2.5], (0.6, 0.6, 0.6)),
    "sun": glshade.DirectionalLight([1.0, 0.6, -1.5], (0.5, 0.47, 0.4)),
    "spot": glshade.SpotLight([-1.2, -1.4, 2.2], [0.45, 0.5, -1.0], 18.0, 28.0, (0.9, 0.8, 0.6)),
}


def scene(lights: list) -> glshade.Scene:
    """A ball on a floor, seen from the front and above."""
    v, f = icosphere(4)
    floor = np.array([[-4, -4, -1], [4, -4, -1], [4, 4, -1], [-4, 4, -1]], dtype=np.float64)
    objects = [
        glshade.Object(glshade.Mesh(v, f, glshade.Material(kd=(0.7, 0.35, 0.3), ncoeff=30.0))),
        glshade.Object(
            glshade.Mesh(floor, [[0, 1, 2], [0, 2, 3]], glshade.Material(kd=0.6, ks=0.1))
        ),
    ]
    camera = glshade.Camera.look_at(
        [0, -5.5, 3.0], [0, 0, -0.4], [0, 0, 1], 2.0, 1.0, 1.0, 240, 240
    )
    return glshade.Scene(
        objects=objects, camera=camera, lights=lights, Ia=(0.15,) * 3, bC=(1.0, 1.0, 1.0)
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).resolve().parent.parent
    ap.add_argument("--out", type=Path, default=here / "docs" / "img" / "lights.png")
    args = ap.parse_args()
    with glshade.Renderer() as renderer:
        shots = [[light] for light in LIGHTS.values()] + [list(LIGHTS.values())]
        images = [renderer.render(scene(lights)).to_uint8() for lights in shots]
    gap = np.full((images[0].shape[0], 8, 3), 255, np.uint8)
    row = [part for image in images for part in (image, gap)][:-1]
    write_png(args.out, np.concatenate(row, axis=1))
    print(f"wrote {args.out}: {', '.join(LIGHTS)}, all three")


if __name__ == "__main__":
    main()
