"""03: specular light. ks * I0 * max(R.V, 0)^n where N.L > 0: the highlight, which
tightens as the Phong exponent n grows."""

import argparse
from pathlib import Path

import glshade

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--out", type=Path, default=Path("out/examples"))
out = parser.parse_args().out

base = glshade.demo_scene(256, 256)
for n in (4, 32, 256):
    m = base.mesh.material
    mesh = glshade.Mesh(
        base.mesh.vertices, base.mesh.faces, glshade.Material(m.ka, m.kd, m.ks, ncoeff=n)
    )
    image = glshade.render(base.replace(mesh=mesh), shading="phong", terms="specular")
    print(image.save(out / f"03_specular_n{n}.png"))
