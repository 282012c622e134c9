"""04: flat, Gouraud and Phong shading, labelled. Flat lights each face once; Gouraud
lights the vertices and interpolates colours, so a highlight between vertices is lost or
smeared over the triangles around them; Phong interpolates normals and lights every
pixel."""

import argparse
from pathlib import Path

import glshade

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--out", type=Path, default=Path("out/examples"))
out = parser.parse_args().out

scene = glshade.demo_scene(256, 256)
shadings = ("flat", "gouraud", "phong")
with glshade.Renderer() as renderer:
    images = [renderer.render(scene, shading=s) for s in shadings]
figure = glshade.show(*images, labels=shadings)
print(figure.save(out / "04_flat_gouraud_phong.png"))
