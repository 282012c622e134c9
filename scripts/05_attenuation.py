"""05: attenuation. fatt(d) = 1 (the seed's choice), 1/d^2, or 1/(c0 + c1 d + c2 d^2):
how light falls off with distance from a point light close to the surface."""

import argparse
from pathlib import Path

import numpy as np

import glshade
from glshade.image import write_png

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--out", type=Path, default=Path("out/examples"))
out = parser.parse_args().out

scene = glshade.demo_scene(256, 256)
near = scene.replace(lights=[glshade.PointLight([-0.8, -1.6, 1.0], [3.0, 3.0, 3.0])])
options = [
    dict(attenuation="none"),
    dict(attenuation="inverse_square"),
    dict(attenuation="quadratic", attenuation_coeffs=(1.0, 0.5, 0.25)),
]
with glshade.Renderer() as renderer:
    images = [renderer.render_uint8(near, terms="diffuse", **o) for o in options]
print(write_png(out / "05_attenuation.png", np.concatenate(images, axis=1)))
