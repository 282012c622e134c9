"""A textured duck against the untextured one: the cost of textures on the GPU.

The seed duck (glshade/data/hw3.mat, 1200 x 1200, Phong, all terms) with uniform
coefficients, against the same duck with ka, kd and ks sampled from one 256 x 256
texture (spherical texture coordinates, split at the seam). Frames of the two are taken
in turn on one Renderer (medians of --frames), so the ratio compares like with like on
a noisy machine; also the render_uint8 path. Prints a table.

    python scripts/bench_textures.py [--mat glshade/data/hw3.mat] [--frames 21]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import glshade
from glshade.demo import pattern_texture, textured_by_longitude


def duck_scenes(path: Path) -> tuple[glshade.Scene, glshade.Scene]:
    """(untextured, textured) duck scenes with the same coefficients and mesh."""
    duck = glshade.load_mat(path)
    mesh = duck.items[0].mesh
    factors = dict(ka=(0.5, 0.5, 0.5), kd=(0.8, 0.8, 0.8), ks=(0.5, 0.5, 0.5))
    plain = glshade.Material(**factors, ncoeff=mesh.material.ncoeff)
    texture = glshade.Texture(pattern_texture(256, seed=3, noise=0.0), name="pattern")
    maps = dict(ka_map=texture, kd_map=texture, ks_map=texture)
    textured = glshade.Material(**factors, ncoeff=mesh.material.ncoeff, **maps)
    plain_mesh = glshade.Mesh(mesh.vertices, mesh.faces, plain)
    return duck.replace(mesh=plain_mesh), duck.replace(mesh=textured_by_longitude(mesh, textured))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mat", type=Path, default=glshade.data.DUCK_MAT)
    ap.add_argument("--frames", type=int, default=21)
    ap.add_argument("--shading", default="phong")
    args = ap.parse_args()
    plain, textured = duck_scenes(args.mat)
    variants = {"untextured": plain, "textured (ka, kd, ks)": textured}
    paths = {"render": "render", "render_uint8": "render_uint8"}
    samples: dict[tuple[str, str], list[float]] = {(v, p): [] for v in variants for p in paths}
    with glshade.Renderer() as r:
        for scene in variants.values():
            r.render(scene, shading=args.shading)  # compile and upload
            r.render_uint8(scene, shading=args.shading)
        for _ in range(args.frames):
            for (name, path), times in samples.items():
                draw = getattr(r, path)
                t0 = time.perf_counter()
                draw(variants[name], shading=args.shading)
                times.append(time.perf_counter() - t0)
        print(
            f"GL: {r.ctx.info['GL_RENDERER']}; duck {plain.camera.rows} x {plain.camera.cols}, "
            f"{args.shading}, median of {args.frames} frames taken in turn"
        )
    print(f"{'variant':<24} {'path':<13} {'ms':>7} {'ratio':>6}")
    for path in paths:
        base = statistics.median(samples["untextured", path])
        for name in variants:
            ms = statistics.median(samples[name, path])
            print(f"{name:<24} {path:<13} {1e3 * ms:7.1f} {ms / base:6.2f}")


if __name__ == "__main__":
    main()
