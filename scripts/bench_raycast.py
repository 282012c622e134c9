"""Benchmark exact visibility (glshade.reference.raycast) against the other candidates.

Two scenes:

- the duck (glshade.data.duck()) over a ground plane (two triangles, four times the
  duck's extent, under its lowest point along the camera's up): one shadow ray per
  covered pixel of a 1200 x 1200 frame, to the duck's point light and to a sun. The
  duck's pixels come from a GL render's depth; the plane's by intersecting each other
  pixel's view ray with it (the camera is above the plane, so the plane hides nothing);
- an icosphere of 1.3M triangles (glshade.demo.icosphere(8)) over a plane: one ray from
  each point of a 1000 x 1000 grid on the plane, to a point light and to a sun above.

For each engine it prints the build time, the cast time of each light and the fraction
of rays blocked; every engine's answers are compared with the NumPy engine's. The
engines: the NumPy BVH (the reference's), open3d's RaycastingScene (Embree inside, float32;
when open3d is installed), and brute force (all pairs, on a sample of rays). Ray origins
are offset towards the light by 1e-6 of the scene's size (a stand-in for the shaded
point's eps). Timings are one run each on a shared machine: compare within a run.

    python scripts/bench_raycast.py [--size 1200] [--subdivisions 8] [--grid 1000]
    python scripts/bench_raycast.py --leaf-sizes   # LEAF_SIZE 2, 4, 8, 16 on the duck
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import glshade
from glshade.demo import icosphere
from glshade.reference import raycast


def pixel_points(scene: glshade.Scene, size: int) -> tuple[np.ndarray, np.ndarray]:
    """World points of the duck's covered pixels and the plane's, and the plane's corners."""
    cam = scene.camera.with_resolution(size, size)
    image = glshade.render(scene.replace(camera=cam), shading="phong")
    rows, cols = np.mgrid[0:size, 0:size]
    x = (cols + 0.5 - cam.cx) / cam.fx
    y = -(rows + 0.5 - cam.cy) / cam.fy
    view = np.stack([x, y, np.ones_like(x)], axis=-1) @ cam.rotation  # world, per unit zc
    duck = cam.position + view[image.mask] * image.depth[image.mask][:, None]
    up = cam.rotation[1]
    verts = scene.mesh.vertices
    low = (verts @ up).min()
    centre = verts.mean(axis=0)
    centre = centre - ((centre @ up) - low) * up
    ext = 2.0 * np.ptp(verts, axis=0).max()
    side = cam.rotation[0]
    fwd = np.cross(up, side)
    corners = np.array(
        [centre + ext * (a * side + b * fwd) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    )
    height = (cam.position - centre) @ up
    assert height > 0, "the camera must be above the ground plane"
    rest = view[~image.mask]
    denom = rest @ up
    with np.errstate(divide="ignore", invalid="ignore"):
        zc = ((centre - cam.position) @ up) / denom
    hit = cam.position + rest * np.where(denom < 0, zc, np.nan)[:, None]
    local = hit - centre
    on = (denom < 0) & (np.abs(local @ side) <= ext) & (np.abs(local @ fwd) <= ext)
    points = np.vstack([duck, hit[on]])
    quad = np.array([[corners[0], corners[1], corners[2]], [corners[0], corners[2], corners[3]]])
    return points, quad


def shadow_rays(points: np.ndarray, light: np.ndarray | None, sun: np.ndarray | None, eps: float):
    """Origins, directions and max_t of one ray per point to a point light or a sun."""
    if light is not None:
        d = light - points
        length = np.linalg.norm(d, axis=1)
        u = d / length[:, None]
        return points + eps * u, d, 1.0 - eps / length
    d = np.broadcast_to(-sun / np.linalg.norm(sun), points.shape)
    return points + eps * d, np.ascontiguousarray(d), np.full(len(points), np.inf)


def open3d_blocked(scene, o, d, max_t):
    import open3d as o3d

    rays = o3d.core.Tensor(np.hstack([o, d]).astype(np.float32))
    t = scene.cast_rays(rays)["t_hit"].numpy()
    return t < max_t


def brute(tri, o, d, max_t):
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    area2 = np.linalg.norm(np.cross(e1, e2), axis=1)
    out = np.zeros(len(o), dtype=bool)
    for i in range(len(o)):
        out[i] = raycast.pair_hits(
            tri[:, 0], e1, e2, area2, o[i], d[i], np.linalg.norm(d[i]), 0.0, max_t[i]
        ).any()
    return out


def run(label: str, tri: np.ndarray, points: np.ndarray, lights: dict, eps: float, sample: int):
    print(f"\n{label}: {len(tri):,} triangles, {len(points):,} rays per light")
    t0 = time.perf_counter()
    caster = raycast.RayCaster(tri)
    print(f"  numpy BVH  build {time.perf_counter() - t0:7.2f} s")
    o3d_scene = None
    try:
        import open3d as o3d

        t0 = time.perf_counter()
        mesh = o3d.t.geometry.TriangleMesh()
        verts = tri.reshape(-1, 3).astype(np.float32)
        mesh.vertex.positions = o3d.core.Tensor(verts)
        mesh.triangle.indices = o3d.core.Tensor(
            np.arange(len(verts), dtype=np.int32).reshape(-1, 3)
        )
        o3d_scene = o3d.t.geometry.RaycastingScene()
        o3d_scene.add_triangles(mesh)
        print(f"  open3d     build {time.perf_counter() - t0:7.2f} s")
    except ImportError:
        print("  open3d     not installed")
    for name, (light, sun) in lights.items():
        o, d, max_t = shadow_rays(points, light, sun, eps)
        t0 = time.perf_counter()
        ours = caster.blocked(o, d, max_t)
        t_ours = time.perf_counter() - t0
        rate = len(o) / t_ours / 1e6
        share = f"blocked {ours.mean():.4f}"
        print(f"  {name:<6} numpy BVH  {t_ours:7.2f} s  {rate:5.2f} Mrays/s  {share}")
        if o3d_scene is not None:
            open3d_blocked(o3d_scene, o[:1000], d[:1000], max_t[:1000])  # warm up
            t0 = time.perf_counter()
            theirs = open3d_blocked(o3d_scene, o, d, max_t)
            t_o3d = time.perf_counter() - t0
            print(
                f"  {name:<6} open3d     {t_o3d:7.2f} s  ({t_ours / t_o3d:.0f}x faster)  "
                f"differs on {int((theirs != ours).sum()):,} rays"
            )
        pick = np.random.default_rng(0).choice(len(o), size=min(sample, len(o)), replace=False)
        t0 = time.perf_counter()
        bf = brute(tri, o[pick], d[pick], max_t[pick])
        t_bf = (time.perf_counter() - t0) / len(pick) * len(o)
        print(
            f"  {name:<6} brute force {t_bf:7.0f} s (from {len(pick)} rays)  "
            f"differs on {int((bf != ours[pick]).sum())} of them"
        )


def leaf_sizes(tri: np.ndarray, points: np.ndarray, light: np.ndarray, eps: float) -> None:
    """The cast time of one light against the hierarchy's leaf size (LEAF_SIZE)."""
    o, d, max_t = shadow_rays(points, light, None, eps)
    default = raycast.LEAF_SIZE
    for size in (2, 4, 8, 16):
        raycast.LEAF_SIZE = size
        caster = raycast.RayCaster(tri)
        t0 = time.perf_counter()
        caster.blocked(o, d, max_t)
        print(f"  leaf size {size:>2}: point light {time.perf_counter() - t0:6.2f} s")
    raycast.LEAF_SIZE = default


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--size", type=int, default=1200)
    parser.add_argument("--subdivisions", type=int, default=8)
    parser.add_argument("--grid", type=int, default=1000)
    parser.add_argument("--sample", type=int, default=200, help="rays for brute force")
    parser.add_argument(
        "--leaf-sizes", action="store_true", help="only the duck's point light per LEAF_SIZE"
    )
    args = parser.parse_args()

    duck = glshade.data.duck()
    points, plane = pixel_points(duck, args.size)
    faces = duck.mesh.faces
    tri = np.vstack([duck.mesh.vertices[faces], plane])
    size = np.ptp(tri.reshape(-1, 3), axis=0).max()
    up = duck.camera.rotation[1]
    sun = -(up + 0.5 * duck.camera.rotation[0])  # travelling down, from the side
    lights = {"point": (np.asarray(duck.lights[0].position), None), "sun": (None, sun)}
    if args.leaf_sizes:
        print(f"duck over a plane, {args.size} x {args.size}: the leaf size")
        leaf_sizes(tri, points, lights["point"][0], 1e-6 * size)
        return
    label = f"duck over a plane, {args.size} x {args.size}"
    run(label, tri, points, lights, 1e-6 * size, args.sample)

    v, f = icosphere(args.subdivisions)
    s = np.linspace(-3, 3, args.grid)
    gx, gy = np.meshgrid(s, s)
    ground = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, -1.5)], axis=1)
    lights = {"point": (np.array([0.5, 0.3, 4.0]), None), "sun": (None, np.array([0.3, 0.2, -1.0]))}
    run(f"icosphere({args.subdivisions})", v[f], ground, lights, 6e-6, args.sample)


if __name__ == "__main__":
    main()
