"""Parity of textured scenes, GPU against the CPU reference, off the ambiguous pixels:
the grazing plane (repeat wrapping, a noisy 64 x 64 texture), the textured duck (smooth
generated texture; and with texel noise, where the float32 interpolation of texture
coordinates across sliver triangles shows) and a GLB of posed textured spheres, in flat,
Gouraud and Phong. Prints the largest colour difference of each.

    python scripts/texture_parity.py [--mat glshade/data/hw3.mat]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import glshade
from glshade.demo import grazing_plane_scene, textured_duck, write_textured_glb
from glshade.reference import ambiguous_pixels, render_reference


def residual(renderer: glshade.Renderer, scene: glshade.Scene, shading: str) -> str:
    gl = renderer.render(scene, shading=shading)
    cpu = render_reference(scene, shading=shading)
    off = ambiguous_pixels(scene, shading=shading)
    both = gl.mask & cpu.mask & ~off
    d = np.abs(gl.color.astype(np.float64) - cpu.color).max(axis=2)[both]
    return (
        f"{d.max():9.2g} {int((d > 1e-4).sum()):>6} {int(both.sum()):>8} "
        f"{int((gl.mask != cpu.mask).sum()):>9}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mat", type=Path, default=glshade.data.DUCK_MAT)
    args = ap.parse_args()
    duck = glshade.load_mat(args.mat)
    with tempfile.TemporaryDirectory() as folder:
        write_textured_glb(Path(folder) / "balls.glb")
        balls = glshade.load_scene(Path(folder) / "balls.glb", size=(150, 200))
    scenes = {
        "grazing plane, repeat": grazing_plane_scene(),
        "duck, smooth texture": textured_duck(duck),
        "duck, texel noise 0.02": textured_duck(duck, noise=0.02),
        "GLB, 3 posed spheres": balls,
    }
    print(
        f"{'scene':<24} {'shading':<8} {'max diff':>9} {'> 1e-4':>6} {'pixels':>8} {'coverage':>9}"
    )
    with glshade.Renderer() as r:
        for name, scene in scenes.items():
            for shading in ("flat", "gouraud", "phong"):
                print(f"{name:<24} {shading:<8} {residual(r, scene, shading)}")


if __name__ == "__main__":
    main()
