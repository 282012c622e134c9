"""06: the GLSL that runs. Each scene gets a program specialised by #defines (lights,
terms, material, attenuation); this prints the fragment shader glshade compiles for a
Phong-shaded scene with two lights and diffuse + specular, and renders that scene."""

import argparse
from pathlib import Path

import glshade
from glshade.gl.program import shader_sources

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--out", type=Path, default=Path("out/examples"))
out = parser.parse_args().out

options = glshade.RenderOptions(shading="phong", terms="diffuse+specular")
scene = glshade.demo_scene(256, 256)
scene = scene.replace(
    lights=[*scene.lights, glshade.PointLight([2.0, -2.0, -1.0], [0.3, 0.3, 0.6])]
)
vertex, fragment = shader_sources(options, len(scene.lights), scene.mesh.material.per_vertex)
print(fragment)
print(glshade.render(scene, options).save(out / "06_two_lights.png"))
