"""The figure of docs/textures.md, a textured asset loaded from a file: an OBJ + MTL + PNG (a
torus whose diffuse and ambient colours come from map_Ka / map_Kd, written by this
script into a temporary folder) loaded with glshade.load_scene, rendered Gouraud and
Phong on the GPU, beside the heat-map of each against the CPU reference
(docs/img/textures.png). Prints the parity figures.

    python scripts/textures_figure.py [--out docs/img/textures.png] [--size 300]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

import glshade
from glshade.compare import compare, heatmap
from glshade.compose import framing_camera
from glshade.demo import pattern_texture
from glshade.image import write_png
from glshade.reference import ambiguous_pixels, render_reference

SCALE = 2e-5  # heat-map: black 0, yellow at this difference (the parity tolerance is 1e-4)


def write_asset(folder: Path, n_major: int = 48, n_minor: int = 24) -> Path:
    """A torus OBJ with texture coordinates (seam vertices duplicated), its MTL naming a
    PNG in a subfolder for map_Ka and map_Kd, repeated 3 x 1 around the ring."""
    i, j = np.meshgrid(np.arange(n_major + 1), np.arange(n_minor + 1), indexing="ij")
    a = 2 * np.pi * i / n_major
    b = 2 * np.pi * j / n_minor
    r = 1.0 + 0.35 * np.cos(b)
    v = np.stack([r * np.cos(a), r * np.sin(a), 0.35 * np.sin(b)], -1).reshape(-1, 3)
    uv = np.stack([3.0 * i / n_major, j / n_minor], -1).reshape(-1, 2)
    k = (i[:-1, :-1] * (n_minor + 1) + j[:-1, :-1]).ravel()
    quads = np.stack([k, k + n_minor + 1, k + n_minor + 2, k + 1], 1) + 1  # OBJ is 1-based
    lines = ["mtllib torus.mtl"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v]
    lines += [f"vt {s:.6f} {t:.6f}" for s, t in uv]
    lines += ["usemtl painted"]
    lines += [f"f {p}/{p} {q}/{q} {s}/{s}" for p, q, _, s in quads]
    lines += [f"f {q}/{q} {w}/{w} {s}/{s}" for _, q, w, s in quads]
    (folder / "textures").mkdir(parents=True, exist_ok=True)
    Image.fromarray(pattern_texture(128, seed=7, contrast=0.9)).save(
        folder / "textures" / "paint.png"
    )
    (folder / "torus.mtl").write_text(
        "newmtl painted\nKa 0.6 0.6 0.6\nKd 0.9 0.9 0.9\nKs 0.4 0.4 0.4\nNs 30\n"
        "map_Ka textures/paint.png\nmap_Kd textures/paint.png\n"
    )
    path = folder / "torus.obj"
    path.write_text("\n".join(lines) + "\n")
    return path


def label(pixels: np.ndarray, text: str) -> np.ndarray:
    from PIL import ImageDraw

    image = Image.fromarray(pixels)
    ImageDraw.Draw(image).text((6, 4), text, fill=(0, 0, 0) if pixels.mean() > 128 else (255,) * 3)
    return np.asarray(image)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).resolve().parent.parent
    ap.add_argument("--out", type=Path, default=here / "docs" / "img" / "textures.png")
    ap.add_argument("--size", type=int, default=300)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = write_asset(Path(folder))
        loaded = glshade.load_scene(path)
    (obj,) = loaded.items
    camera = framing_camera(
        obj.bounds, args.size, args.size, direction=np.array([0.4, -1.0, 0.9]), fov_deg=32
    )
    scene = glshade.make_scene(
        [obj], camera, Ia=(0.35, 0.35, 0.35), bC=(1.0, 1.0, 1.0)
    )  # the default light
    row = []
    for shading in ("gouraud", "phong"):
        gl = glshade.render(scene, shading=shading)
        cpu = render_reference(scene, shading=shading)
        c = compare(gl, cpu)
        off = ambiguous_pixels(scene, shading=shading)
        both = gl.mask & cpu.mask & ~off
        d = np.abs(gl.color.astype(np.float64) - cpu.color).max(axis=2)
        print(
            f"{shading}: {c.covered} covered pixels, {c.coverage_mismatch} coverage mismatches, "
            f"max |GPU - reference| {c.max_abs:.2g} ({d[both].max():.2g} off the "
            f"{int(off.sum())} ambiguous pixels), RMSE {c.rmse:.2g}"
        )
        row.append(label(gl.to_uint8(), f"{shading} (GPU)"))
        row.append(label(heatmap(gl, cpu, scale=SCALE), f"|GPU - reference|, {SCALE:g} = yellow"))
    gap = np.full((args.size, 6, 3), 255, np.uint8)
    figure = np.concatenate([row[0], gap, row[1], gap, row[2], gap, row[3]], axis=1)
    write_png(args.out, figure)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
