"""05: attenuation. fatt(d) = 1 (the seed's choice), 1/d^2, or 1/(c0 + c1 d + c2 d^2):
how light falls off with distance from a point light close to the surface. The light is
bright (I0 = 3), so at fatt = 1 the colour passes 1 on part of the sphere and clips to
white in the 8-bit image; each panel's label counts its clipped pixels."""

import argparse
from pathlib import Path

import glshade

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--out", type=Path, default=Path("out/examples"))
out = parser.parse_args().out

scene = glshade.demo_scene(256, 256)
near = scene.replace(lights=[glshade.PointLight([-0.8, -1.6, 1.0], [3.0, 3.0, 3.0])])
options = {
    "fatt = 1": dict(attenuation="none"),
    "1/d^2": dict(attenuation="inverse_square"),
    "1/(1 + 0.5 d + 0.25 d^2)": dict(attenuation="quadratic", attenuation_coeffs=(1.0, 0.5, 0.25)),
}
with glshade.Renderer() as renderer:
    images = [renderer.render(near, terms="diffuse", **o) for o in options.values()]
labels = []
for name, image in zip(options, images, strict=True):
    clipped = int(((image.color > 1.0).any(axis=2) & image.mask).sum())
    labels.append(f"{name}: {clipped} px clip")
    print(f"{name:<26} {clipped:6d} pixels clipped to 1 in 8 bits")
print(glshade.show(*images, labels=labels).save(out / "05_attenuation.png"))
