"""The figure of docs/scenes.md, a three-object scene: colour, depth and object index side by
side, rendered on the GPU (docs/img/objects.png).

    python scripts/objects_figure.py [--out docs/img/objects.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import glshade
from glshade.compose import framing_camera
from glshade.demo import icosphere, torus
from glshade.image import write_png

PALETTE = np.array([[0.90, 0.35, 0.30], [0.30, 0.65, 0.35], [0.30, 0.45, 0.90]])


def three_objects() -> glshade.Scene:
    v_t, f_t = torus(n_major=64, n_minor=32)
    v_s, f_s = icosphere(4)
    ring = np.eye(4)
    ring[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # stood up: 90 degrees about x
    ball, box = np.eye(4), np.eye(4)
    ball[:3, 3] = [0.0, 0.0, 0.0]
    box[:3, 3] = [1.6, 0.8, -0.4]
    objects = [
        glshade.Object(glshade.Mesh(v_t, f_t), ring, glshade.Material(kd=PALETTE[0] * 0.9)),
        glshade.Object(glshade.Mesh(v_s * 0.55, f_s), ball, glshade.Material(kd=PALETTE[1])),
        glshade.Object(
            glshade.Mesh(v_s * [0.5, 0.5, 0.9], f_s),
            box,
            glshade.Material(kd=PALETTE[2], ncoeff=60),
            allow_scale=False,
        ),
    ]
    bounds = glshade.Scene(objects=objects, camera=glshade.demo_scene(8, 8).camera).bounds
    camera = framing_camera(bounds, 300, 400, direction=np.array([0.6, -1.0, 0.5]), fov_deg=28)
    return glshade.make_scene(objects, camera, Ia=(0.25,) * 3, bC=(1.0, 1.0, 1.0))


def panels(image: glshade.Image) -> np.ndarray:
    color = image.to_uint8()
    d = image.depth
    lo, hi = d[image.mask].min(), d[image.mask].max()
    gray = np.where(image.mask, 1.0 - 0.8 * (d - lo) / max(hi - lo, 1e-9), 1.0)
    depth = np.rint(np.repeat(gray[:, :, None], 3, axis=2) * 255).astype(np.uint8)
    ids = image.object_id
    assert ids is not None
    index = np.where(ids[:, :, None] >= 0, PALETTE[np.maximum(ids, 0)], 1.0)
    index = np.rint(index * 255).astype(np.uint8)
    gap = np.full((color.shape[0], 8, 3), 255, np.uint8)
    return np.concatenate([color, gap, depth, gap, index], axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).resolve().parent.parent
    ap.add_argument("--out", type=Path, default=here / "docs" / "img" / "objects.png")
    args = ap.parse_args()
    image = glshade.render(three_objects(), outputs=("object_id",))
    write_png(args.out, panels(image))
    seen = {int(i): int((image.object_id == i).sum()) for i in np.unique(image.object_id)}
    print(f"wrote {args.out}: pixels per object index {seen}")


if __name__ == "__main__":
    main()
