"""Posed objects against one merged mesh, and the cost of the object-index output.

100 tori of 2,000 triangles each, each under its own rigid pose and material, at
512 x 512 (Phong, all terms), against the same triangles moved into world space and
merged into one mesh; then the same scene with ``outputs=("object_id",)``. Frames of the
variants are taken in turn (medians of --frames), so the ratios compare like with like
on a noisy machine. Prints a table.

    python scripts/bench_objects.py [--frames 15] [--objects 100] [--size 512]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import glshade
from glshade.compose import framing_camera
from glshade.demo import torus


def rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def scenes(n_objects: int, size: int) -> tuple[glshade.Scene, glshade.Scene]:
    """(posed objects, the same triangles as one merged world-space mesh)."""
    rng = np.random.default_rng(0)
    v, f = torus(n_major=40, n_minor=25)  # 2,000 triangles
    mesh = glshade.Mesh(v, f)
    side = int(np.ceil(np.sqrt(n_objects)))
    objects, vertices, faces = [], [], []
    for k in range(n_objects):
        pose = np.eye(4)
        pose[:3, :3] = rotation(rng)
        pose[:3, 3] = [3.0 * (k % side), 3.0 * (k // side), rng.uniform(-0.5, 0.5)]
        objects.append(glshade.Object(mesh, pose, glshade.Material(kd=rng.uniform(0.2, 0.9, 3))))
        vertices.append(v @ pose[:3, :3].T + pose[:3, 3])
        faces.append(f + k * len(v))
    merged = glshade.Mesh(np.concatenate(vertices), np.concatenate(faces))
    camera = framing_camera(merged, size, size, direction=np.array([0.2, -0.6, 1.0]))
    lights = glshade.default_lights(camera, merged)
    posed = glshade.Scene(objects=objects, camera=camera, lights=lights, Ia=(0.3,) * 3)
    return posed, glshade.Scene(mesh=merged, camera=camera, lights=lights, Ia=(0.3,) * 3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--objects", type=int, default=100)
    ap.add_argument("--size", type=int, default=512)
    args = ap.parse_args()
    posed, merged = scenes(args.objects, args.size)
    variants = {
        "merged mesh": (merged, {}),
        f"{args.objects} posed objects": (posed, {}),
        "posed + object_id": (posed, {"outputs": ("object_id",)}),
    }
    samples: dict[str, list[float]] = {k: [] for k in variants}
    with glshade.Renderer() as r:
        for scene, options in variants.values():
            r.render(scene, **options)  # compile and upload
        for _ in range(args.frames):
            for name, (scene, options) in variants.items():
                t = time.perf_counter()
                r.render(scene, **options)
                samples[name].append(time.perf_counter() - t)
    ms = {k: statistics.median(v) * 1e3 for k, v in samples.items()}
    base = ms["merged mesh"]
    print(f"{posed.n_faces} triangles at {args.size} x {args.size}, Phong, all terms")
    print(f"{'variant':<24}{'ms/frame':>10}{'ratio':>8}")
    for name, t in ms.items():
        print(f"{name:<24}{t:>10.1f}{t / base:>8.2f}")
    posed_ms = ms[f"{args.objects} posed objects"]
    print(f"posed / merged: {posed_ms / base:.2f} (target <= 1.3)")
    print(f"object_id adds: {ms['posed + object_id'] / posed_ms - 1:+.1%} (target <= 15%)")


if __name__ == "__main__":
    main()
