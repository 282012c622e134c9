"""04: Gouraud against Phong shading. Gouraud lights the vertices and interpolates
colours, so a highlight between vertices is lost or smeared into a star; Phong
interpolates normals and lights every pixel."""

import argparse
from pathlib import Path

import numpy as np

import glshade
from glshade.image import write_png

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--out", type=Path, default=Path("out/examples"))
out = parser.parse_args().out

scene = glshade.demo_scene(256, 256)
with glshade.Renderer() as renderer:
    images = [renderer.render_uint8(scene, shading=s) for s in ("flat", "gouraud", "phong")]
print(write_png(out / "04_flat_gouraud_phong.png", np.concatenate(images, axis=1)))
