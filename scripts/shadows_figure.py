"""The figures of docs/shadows.md (SPEC section 14), rendered on the GPU: shadow acne, peter-
panning and percentage-closer filtering on the corpus's box under a spot light
(docs/img/shadows.png), each panel labelled in the docs:

1. no bias and no normal offset: the lit faces shadow themselves (acne);
2. a large bias (24 texels of a 512-texel map): the shadow leaves the box's foot
   (peter-panning);
3. the defaults with a hard shadow (1 x 1 kernel) on a coarse 256-texel map: blocky edges;
4. the same map with a 5 x 5 kernel: the edge softened by the filter;
5. the defaults.

    python scripts/shadows_figure.py [--out docs/img/shadows.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import glshade
from glshade.demo import shadow_scene
from glshade.image import write_png

PANELS = {
    "acne: bias 0, offset 0": dict(shadow_bias=0.0, shadow_normal_offset=0.0),
    "peter-panning: bias 24 texels": dict(shadow_map_size=512, shadow_bias=24.0),
    "256 texels, hard (1 x 1)": dict(shadow_map_size=256, shadow_kernel=1),
    "256 texels, PCF 5 x 5": dict(shadow_map_size=256, shadow_kernel=5),
    "the defaults": {},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).resolve().parent.parent
    ap.add_argument("--out", type=Path, default=here / "docs" / "img" / "shadows.png")
    ap.add_argument("--size", type=int, default=220)
    args = ap.parse_args()
    scene = shadow_scene("box", args.size, args.size)
    with glshade.Renderer() as renderer:
        images = [renderer.render(scene, shadows="map", **kw).to_uint8() for kw in PANELS.values()]
    gap = np.full((images[0].shape[0], 6, 3), 255, np.uint8)
    row = [part for image in images for part in (image, gap)][:-1]
    write_png(args.out, np.concatenate(row, axis=1))
    print(f"wrote {args.out}: " + "; ".join(PANELS))


if __name__ == "__main__":
    main()
