"""01: ambient light. ka * Ia alone: every surface point gets its own ambient colour,
with no light direction at all, so nothing on the sphere is shaded by a light: what you
see is the material's ka, which varies over the demo sphere (blue at the top, red at the
bottom), times the dim Ia of 0.35. Its outline is flat, its colours a gradient."""

import argparse
from pathlib import Path

import glshade

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--out", type=Path, default=Path("out/examples"))
out = parser.parse_args().out

scene = glshade.demo_scene(256, 256)
image = glshade.render(scene, shading="phong", terms="ambient")
print(image.save(out / "01_ambient.png"))
