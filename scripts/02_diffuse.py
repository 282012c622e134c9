"""02: diffuse light. kd * I0 * max(N.L, 0): brightest where the surface faces the light,
dark past 90 degrees. Moving the light moves the shading."""

import argparse
from pathlib import Path

import numpy as np

import glshade

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--out", type=Path, default=Path("out/examples"))
out = parser.parse_args().out

scene = glshade.demo_scene(256, 256)
for name, position in (("left", [-3.0, -3.0, 2.0]), ("right", [3.0, -3.0, 2.0])):
    lit = scene.replace(lights=[glshade.PointLight(np.array(position))])
    image = glshade.render(lit, shading="phong", terms="diffuse")
    print(image.save(out / f"02_diffuse_{name}.png"))
