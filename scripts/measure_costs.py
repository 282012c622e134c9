"""Measure the per-item costs behind the depth pre-pass decision (glshade.gl.renderer.COSTS).

Scenes: K full-image squares stacked and drawn far to near (every layer passes the depth
test, K - 1 of them are overdrawn), and a cloud of triangles too small to cover a pixel
centre. Each is timed with the pre-pass off and on (the least of --repeats: load only
adds; the configurations' frames taken in turn), and the costs are fitted by least squares to

    pre-pass off: t = base + K P shade + n triangle
    pre-pass on:  t = base + K P depth_fragment + P shade + 2 n triangle

(P pixels, n triangles; shade = fragment + lights x fragment_light for Phong,
fragment_gouraud for Gouraud). Prints the table in nanoseconds, as COSTS holds it.

Then the error budget's costs (its split where they say it pays): spheres of n
triangles and L lights in a 48 x 48 image (so that what Gouraud saves is next to
nothing), the split forced (SPLIT_ALWAYS) against plain Phong, fitted to

    split - phong: t = estimate_base + n estimate_triangle + n L estimate_triangle_light

    python scripts/measure_costs.py [--size 600] [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import glshade
from glshade.gl.renderer import SPLIT_ALWAYS

NAMES = ("base", "triangle", "fragment", "fragment_light", "fragment_gouraud", "depth_fragment")
BUDGET = tuple(SPLIT_ALWAYS)  # estimate_base, estimate_triangle, estimate_triangle_light


def stack(layers: int, size: int, lights: int) -> glshade.Scene:
    """``layers`` squares filling the image, listed far to near."""
    v, f = [], []
    for k in reversed(range(layers)):
        z = -0.1 * k
        b = len(v)
        v += [[-1.2, -1.2, z], [1.2, -1.2, z], [1.2, 1.2, z], [-1.2, 1.2, z]]
        f += [[b, b + 1, b + 2], [b, b + 2, b + 3]]
    mesh = glshade.Mesh(np.array(v, float), np.array(f))
    return _scene(mesh, size, lights)


def cloud(n: int, size: int) -> glshade.Scene:
    """``n`` triangles of 1/50 pixel scattered over the image (they cover nothing)."""
    rng = np.random.default_rng(0)
    centre = np.concatenate([rng.uniform(-0.9, 0.9, (n, 2)), np.zeros((n, 1))], 1)
    corner = centre[:, None] + rng.normal(scale=0.02 / size, size=(n, 3, 3))
    mesh = glshade.Mesh(corner.reshape(-1, 3), np.arange(3 * n).reshape(n, 3))
    return _scene(mesh, size, 1)


def _scene(mesh: glshade.Mesh, size: int, lights: int) -> glshade.Scene:
    camera = glshade.Camera.look_at([0, 0, 3], [0, 0, 0], [0, 1, 0], 1.0, 0.5, 0.5, size, size)
    return glshade.Scene(
        mesh=mesh,
        camera=camera,
        lights=[glshade.PointLight([0.3 * i, 0.5, 2.0]) for i in range(lights)],
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, default=600)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    renderer = glshade.Renderer()
    P = args.size * args.size
    configs = []  # (scene, options, design row)
    for layers in (1, 6):
        for shading, lights in (("phong", 1), ("phong", 3), ("gouraud", 1)):
            scene = stack(layers, args.size, lights)
            n = 2 * layers
            for prepass in ("off", "on"):
                shade = np.zeros(3)
                shade[{"phong": 0, "gouraud": 2}[shading]] = 1.0
                if shading == "phong":
                    shade[1] = lights
                on = prepass == "on"
                k_shade = P if on else layers * P
                row = [1.0, n * (2 if on else 1), *(k_shade * shade), layers * P if on else 0.0]
                opts = glshade.RenderOptions(shading=shading, depth_prepass=prepass, cull="none")
                configs.append((scene, opts, row))
    n_cloud = 100_000
    for prepass in ("off", "on"):
        on = prepass == "on"
        opts = glshade.RenderOptions(depth_prepass=prepass, cull="none")
        configs.append(
            (cloud(n_cloud, args.size), opts, [1.0, n_cloud * (2 if on else 1), 0, 0, 0, 0])
        )
    samples: list[list[float]] = [[] for _ in configs]
    for scene, opts, _ in configs:
        renderer.render(scene, opts)
    for _ in range(args.repeats):
        for i, (scene, opts, _) in enumerate(configs):
            t = time.perf_counter()
            renderer.render(scene, opts)
            samples[i].append(time.perf_counter() - t)
    A = np.array([row for _, _, row in configs])
    t = np.array([min(s) for s in samples]) * 1e9
    fit, *_ = np.linalg.lstsq(A, t, rcond=None)
    print(f"{renderer.ctx.info['GL_RENDERER']}, {args.size} x {args.size}, ns:")
    for name, value in zip(NAMES, fit, strict=True):
        print(f"  {name:<17} {value:12.2f}")
    print(f"  largest residual {np.abs(A @ fit - t).max() / 1e6:.1f} ms of {t.max() / 1e6:.1f}")
    budget_costs(renderer, args.repeats)
    renderer.release()


def budget_costs(renderer: glshade.Renderer, repeats: int) -> None:
    """Fit and print BUDGET: the split's frame less plain Phong's, least of ``repeats``
    (the two taken in turn), over sphere sizes and light counts."""
    from glshade.demo import icosphere

    own = renderer.costs
    rows, diffs = [], []
    for level in (3, 4, 5):
        vertices, faces = icosphere(level)
        n = len(faces)
        for lights in (1, 3):
            scene = _scene(glshade.Mesh(vertices * 0.8, faces), 48, lights)
            times: dict[bool, list[float]] = {False: [], True: []}
            for k in range(repeats + 1):
                for split in (False, True):
                    renderer.costs = {**own, **SPLIT_ALWAYS} if split else own
                    t = time.perf_counter()
                    image = renderer.render(scene, max_error=1 / 255)
                    if k:  # the first: compiling and uploading
                        times[split].append(time.perf_counter() - t)
                    assert image.info["budget"] == ("split" if split else "phong")
            rows.append([1.0, n, n * lights])
            diffs.append((min(times[True]) - min(times[False])) * 1e9)
            print(f"    {n} triangles, {lights} lights: {diffs[-1] / 1e6:.2f} ms", flush=True)
    renderer.costs = own
    A, t = np.array(rows), np.array(diffs)
    fit, *_ = np.linalg.lstsq(A, t, rcond=None)
    print("  the error budget's split, less plain Phong, 48 x 48, ns:")
    for name, value in zip(BUDGET, fit, strict=True):
        print(f"  {name:<23} {value:12.2f}")
    print(f"  largest residual {np.abs(A @ fit - t).max() / 1e6:.2f} ms of {t.max() / 1e6:.2f}")


if __name__ == "__main__":
    main()
