"""Speed against shadow error: shadow maps measured against exact visibility (SPEC section 14).

For each scene of the shadow corpus (``glshade.demo.SHADOW_SCENES``, one casting light
each) the CPU reference's ``shadows="exact"`` (ray casting) is the truth. Each shadow-map
setting (map size, PCF kernel, bias, normal offset) is rendered on the GPU and compared,
pixel by pixel, through each pixel's visibility of the light,

    vis = (colour - ambient-only colour) / (unshadowed colour - ambient-only colour),

which holds for any shading that is linear in the light's intensity (glshade's, and
pyrender's). A pixel is shadowed when vis < 0.5. It prints, per setting and scene:

- mismatch: covered pixels whose shadow state differs from exact, outside a band of 1
  pixel (3 x 3) at an exact shadow's edge, as a percentage of covered pixels;
- acne: pixels with N.L >= 0.05, lit in truth, that the map darkens (vis < 0.99) though
  no texel around the lookup holds anything nearer the light than the surface itself
  could be: the GPU's own maps, read back, looked up over a kernel two texels wider with
  a bias four times larger (at least 4 texels) find nothing (``far_visibility``). A
  darkened pixel that fails this test, or lies within 2 pixels of a true shadow (a
  contact shadow's occluder touches the receiver, so passes it), is a real occluder's
  soft edge (the filter's reach), which may lie where the camera cannot see it;
- gap (peter-panning): ground pixels within 4 pixels of an object that stands on it,
  shadowed in truth but lit by the map, per pixel of contact line (ground pixels
  shadowed in truth next to the object): the mean width of the gap, in pixels;
- time: the GPU frame, best of 3, and its ratio to the frame without shadows.

Then the cost on the duck over a plane at 1200 x 1200 (Phong, 1 to 3 casting suns),
beside pyrender's shadowed frame (RenderFlags.SHADOWS_DIRECTIONAL) and pyrender's acne by
the same measure; ``--plot FILE`` writes the mismatch-against-time front as SVG.

    python scripts/bench_shadows.py [--size 320] [--quick] [--plot docs/img/shadows_front.svg]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from collections.abc import Callable
from typing import Any

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np  # noqa: E402

import glshade  # noqa: E402
from glshade.demo import SHADOW_SCENES, shadow_scene  # noqa: E402
from glshade.gl.binding import atlas_origins  # noqa: E402
from glshade.reference.shadow import cube_face, tile_visibility  # noqa: E402
from glshade.scene import DirectionalLight  # noqa: E402
from glshade.shadows import shadow_maps  # noqa: E402

STANDING = ("duck", "pole", "box")  # scenes whose object touches the ground
BIASES = (0.25, 0.5, 1.0, 2.0)
OFFSETS = (0.0, 0.5, 1.0, 2.0)
SIZES = (256, 512, 1024, 2048, 4096)
KERNELS = (1, 3, 5)


def best_time(fn: Callable[[], Any], repeats: int = 3) -> float:
    fn()  # warm: programs compiled, buffers uploaded
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def pixel_points(scene: glshade.Scene, depth: np.ndarray) -> np.ndarray:
    """(M, N, 3) world points of the pixel centres at their camera depth."""
    cam = scene.camera
    rows, cols = np.mgrid[0 : cam.rows, 0 : cam.cols] + 0.5
    d = np.stack([(cols - cam.cx) / cam.fx, -(rows - cam.cy) / cam.fy, np.ones_like(rows)], -1)
    return cam.position + depth[..., None] * (d @ cam.rotation)


def to_light(scene: glshade.Scene, P: np.ndarray) -> np.ndarray:
    light = scene.lights[0]
    if isinstance(light, DirectionalLight):
        return np.broadcast_to(-light.direction, P.shape)
    v = light.position - P
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def visibility(image: np.ndarray, off: np.ndarray, ambient: np.ndarray) -> np.ndarray:
    lit = (off - ambient).sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(lit > 1e-4, (image - ambient).sum(axis=-1) / lit, 1.0)


def neighbours_differ(state: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Pixels with a valid 8-neighbour of the other state: the 1-pixel edge band."""
    out = np.zeros_like(state)
    rows, cols = state.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            a = np.zeros_like(state)
            b = np.zeros_like(valid)
            ys, yd = slice(max(dy, 0), rows + min(dy, 0)), slice(max(-dy, 0), rows + min(-dy, 0))
            xs, xd = slice(max(dx, 0), cols + min(dx, 0)), slice(max(-dx, 0), cols + min(-dx, 0))
            a[yd, xd] = state[ys, xs]
            b[yd, xd] = valid[ys, xs]
            out |= b & (a != state)
    return out


def dilate(mask: np.ndarray, steps: int) -> np.ndarray:
    out = mask.copy()
    for _ in range(steps):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        out = grown
    return out


class Truth:
    """One corpus scene's exact visibility and what the metrics need of it."""

    def __init__(self, name: str, size: int, renderer: glshade.Renderer) -> None:
        self.name = name
        self.scene = shadow_scene(name, size, size)
        ref = glshade.render_reference
        off = ref(self.scene)
        ambient = ref(self.scene, terms="ambient")
        t0 = time.perf_counter()
        exact = ref(self.scene, shadows="exact")
        self.exact_seconds = time.perf_counter() - t0
        self.covered = off.mask
        self.contributing = ((off.color - ambient.color).sum(axis=-1) > 1e-4) & off.mask
        self.shadowed = (
            visibility(exact.color, off.color, ambient.color) < 0.5
        ) & self.contributing
        self.band = neighbours_differ(self.shadowed, self.contributing)
        gpu = renderer.render(self.scene, outputs=("normals", "object_id"))
        P = pixel_points(self.scene, gpu.depth)
        n_dot_l = np.einsum("...j,...j->...", gpu.normals, to_light(self.scene, P))
        self.facing = (n_dot_l >= 0.05) & self.contributing
        self.normals = gpu.normals.astype(np.float64)
        self.points = P
        ground = gpu.object_id == 0
        objects = gpu.object_id > 0
        self.contact_zone = ground & dilate(objects, 4) & self.shadowed
        self.contact_line = ground & dilate(objects, 1) & self.shadowed
        self.off = renderer.render(self.scene).color
        self.ambient = renderer.render(self.scene, terms="ambient").color
        self.off_seconds = best_time(lambda: renderer.render(self.scene))

    def far_visibility(self, renderer: glshade.Renderer, setting: dict) -> np.ndarray:
        """(M, N): the lookup at each pixel's point over the GPU's maps of the frame just
        rendered with ``setting``, with a kernel two texels wider and four times the bias
        (at least 4 texels): 1 where nothing but the surface itself is near (acne there
        is self-shadowing), < 1 where a real occluder is within the filter's reach."""
        opts = glshade.RenderOptions(shadows="map", **setting)
        maps = shadow_maps(self.scene, opts)
        assert maps is not None and renderer._atlas is not None
        _, texture, _ = renderer._atlas  # the maps the GPU looked up, R32F, bottom row first
        atlas = np.frombuffer(texture.read(), dtype=np.float32).reshape(texture.height, -1)
        size = maps.size
        origins = atlas_origins(len(maps.tiles), size)
        depth = np.stack([atlas[y : y + size, x : x + size] for x, y in origins])
        wide = dataclasses.replace(maps, kernel=maps.kernel + 2, bias=4.0 * max(maps.bias, 1.0))
        P = self.points[self.contributing]
        N = self.normals[self.contributing]
        cube = len(maps.tiles) == 6
        tiles = cube_face(P - maps.tiles[0].anchor) if cube else np.zeros(len(P), dtype=np.int64)
        texel_from = np.array([tile.relative(np.zeros(3))[1] for tile in maps.tiles])
        out = np.ones(self.covered.shape)
        out[self.contributing] = tile_visibility(wide, depth, texel_from, tiles, P, N, cube)
        return out

    def measure(self, color: np.ndarray, far: np.ndarray) -> dict[str, float]:
        vis = visibility(color, self.off, self.ambient)
        shadowed = (vis < 0.5) & self.contributing
        outside = self.covered & ~self.band
        wrong = (shadowed != self.shadowed) & outside
        # beyond 2 pixels of a true shadow (the band, and a contact shadow's soft edge,
        # whose occluder touches the receiver and so passes the far test)
        near = dilate(self.shadowed, 2)
        acne = (vis < 0.99) & self.contributing & ~near & self.facing & (far >= 1.0)
        gap = float("nan")
        if self.name in STANDING and self.contact_line.any():
            gap = float((self.contact_zone & ~shadowed).sum() / self.contact_line.sum())
        return {
            "mismatch": 100.0 * wrong.sum() / max(self.covered.sum(), 1),
            "acne": int(acne.sum()),
            "gap": gap,
        }


def sweep(truths: list[Truth], renderer: glshade.Renderer, settings: list[dict]) -> list[dict]:
    rows = []
    for setting in settings:
        for truth in truths:
            kw = dict(shadows="map", **setting)
            image = renderer.render(truth.scene, **kw).color
            seconds = best_time(lambda t=truth, k=kw: renderer.render(t.scene, **k))
            m = truth.measure(image, truth.far_visibility(renderer, setting))
            rows.append(
                {
                    **setting,
                    "scene": truth.name,
                    **m,
                    "seconds": seconds,
                    "ratio": seconds / truth.off_seconds,
                }
            )
    return rows


def summary(rows: list[dict], keys: tuple[str, ...]) -> list[dict]:
    """Per setting: the worst mismatch and gap, the total acne, the mean time ratio."""
    out: dict[tuple, dict] = {}
    for r in rows:
        k = tuple(r[key] for key in keys)
        s = out.setdefault(
            k,
            {**{key: r[key] for key in keys}, "mismatch": 0.0, "acne": 0, "gap": 0.0, "ratios": []},
        )
        s["mismatch"] = max(s["mismatch"], r["mismatch"])
        s["acne"] += r["acne"]
        if not np.isnan(r["gap"]):
            s["gap"] = max(s["gap"], r["gap"])
        s["ratios"].append(r["ratio"])
    for s in out.values():
        s["ratio"] = float(np.mean(s.pop("ratios")))
    return list(out.values())


def print_rows(rows: list[dict], keys: tuple[str, ...]) -> None:
    head = "".join(f"{k:>9s}" for k in keys)
    columns = f"{'mismatch%':>10s} {'acne':>6s} {'gap px':>7s} {'ms':>8s} {'x off':>6s}"
    print(f"{head} {'scene':>8s} {columns}")
    for r in rows:
        lead = "".join(f"{r[k]:>9g}" for k in keys)
        gap = "-" if np.isnan(r["gap"]) else f"{r['gap']:.2f}"
        print(
            f"{lead} {r['scene']:>8s} {r['mismatch']:10.3f} {r['acne']:6d} {gap:>7s} "
            f"{1e3 * r['seconds']:8.1f} {r['ratio']:6.2f}"
        )


def print_summary(rows: list[dict], keys: tuple[str, ...]) -> None:
    head = "".join(f"{k:>9s}" for k in keys)
    print(f"{head} {'worst mismatch%':>16s} {'acne':>6s} {'worst gap':>10s} {'mean x off':>11s}")
    for s in rows:
        lead = "".join(f"{s[k]:>9g}" for k in keys)
        print(f"{lead} {s['mismatch']:16.3f} {s['acne']:6d} {s['gap']:10.2f} {s['ratio']:11.2f}")


def meets(s: dict) -> bool:
    return s["mismatch"] <= 0.5 and s["acne"] == 0 and s["gap"] <= 1.0


def duck_cost(renderer: glshade.Renderer, settings: dict, size: int) -> None:
    """The duck over a plane, Phong, 1 to 3 casting suns: frame time against none."""
    base = shadow_scene("duck", size, size)
    suns = [
        DirectionalLight((0.35, 0.45, -1.0)),
        DirectionalLight((-0.5, 0.3, -1.0)),
        DirectionalLight((0.2, -0.6, -1.0)),
    ]
    print(f"\nduck over a plane, {size} x {size}, Phong: GPU frame time (best of 3)")
    fns = {"off": lambda: renderer.render(base.replace(lights=suns[:1]))}
    for n in (1, 2, 3):
        scene = base.replace(lights=suns[:n])
        fns[f"{n} sun(s) casting"] = lambda s=scene: renderer.render(s, shadows="map", **settings)
    times = {k: best_time(fn) for k, fn in fns.items()}
    for k, t in times.items():
        print(f"  {k:20s} {1e3 * t:8.1f} ms  {t / times['off']:5.2f} x off")
    pyrender_cost(base.replace(lights=suns[:1]), size)


def pyrender_cost(scene: glshade.Scene, size: int) -> None:
    """pyrender's frame with and without its directional shadow map, and its acne."""
    try:
        import pyrender
        import trimesh
    except ImportError as exc:  # a peer, not a dependency
        print(f"  pyrender: not installed ({exc})")
        return
    if "infty" not in vars(np):  # pyrender 0.1.45's shadow maps read np.infty (NumPy < 2)
        setattr(np, "infty", np.inf)  # noqa: B010  (NumPy 2 has no np.infty to assign)
    ps = pyrender.Scene(bg_color=[0, 0, 0, 1], ambient_light=[0.15, 0.15, 0.15])
    for obj in scene.items:
        tm = trimesh.Trimesh(obj.mesh.vertices, obj.mesh.faces, process=False)
        ps.add(pyrender.Mesh.from_trimesh(tm, smooth=True), pose=obj.pose)
    c = scene.camera
    ps.add(
        pyrender.IntrinsicsCamera(c.fx, c.fy, c.cx, c.cy, znear=0.05, zfar=50.0), pose=c.gl_pose()
    )
    sun = scene.lights[0]
    z = -sun.direction  # pyrender's light shines down its -z
    x = np.cross([0.0, 0.0, 1.0], z)
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.array([1.0, 0.0, 0.0])
    pose = np.eye(4)
    pose[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    node = ps.add(pyrender.DirectionalLight(intensity=3.0), pose=pose)
    r = pyrender.OffscreenRenderer(c.cols, c.rows)
    flags = pyrender.RenderFlags
    shadowed = lambda: r.render(ps, flags=flags.SHADOWS_DIRECTIONAL)[0]  # noqa: E731
    plain = lambda: r.render(ps)[0]  # noqa: E731
    t_plain, t_shadow = best_time(plain), best_time(shadowed)
    lit, with_shadow = plain().astype(float), shadowed().astype(float)
    ps.remove_node(node)
    ambient = plain().astype(float)
    r.delete()
    vis = visibility(with_shadow, lit, ambient)
    ref = glshade.render_reference  # exact visibility of the same scene, at this size
    off, amb = ref(scene), ref(scene, terms="ambient")
    exact = ref(scene, shadows="exact")
    contributing = ((off.color - amb.color).sum(axis=-1) > 1e-4) & off.mask
    truth_shadowed = (visibility(exact.color, off.color, amb.color) < 0.5) & contributing
    band = neighbours_differ(truth_shadowed, contributing)
    gpu = glshade.Renderer().render(scene, outputs=("normals",))
    P = pixel_points(scene, gpu.depth)
    facing = (np.einsum("...j,...j->...", gpu.normals, to_light(scene, P)) >= 0.05) & contributing
    acne = (
        (vis < 0.5)
        & ~truth_shadowed
        & facing
        & ~band
        & (lit.sum(axis=-1) > ambient.sum(axis=-1) + 3)
    )
    print(
        f"  pyrender 4x MSAA     {1e3 * t_plain:8.1f} ms unshadowed, {1e3 * t_shadow:8.1f} ms "
        f"shadowed ({t_shadow / t_plain:4.2f} x); acne {int(acne.sum())} pixels"
    )


def svg_front(rows: list[dict], path: str) -> None:
    """Mismatch (%) against frame time ratio, one dot per setting (worst over the corpus)."""
    w, h, m = 560, 360, 50
    xs = [r["ratio"] for r in rows]
    ys = [r["mismatch"] for r in rows]
    x0, x1 = 0.0, max(xs) * 1.05
    y1 = max(max(ys) * 1.05, 1.0)

    def px(x: float, y: float) -> tuple[float, float]:
        return m + (x - x0) / (x1 - x0) * (w - 2 * m), h - m - y / y1 * (h - 2 * m)

    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
        'font-family="sans-serif" font-size="11">',
        f'<rect width="{w}" height="{h}" fill="white"/>',
        f'<line x1="{m}" y1="{h - m}" x2="{w - m}" y2="{h - m}" stroke="black"/>',
        f'<line x1="{m}" y1="{m}" x2="{m}" y2="{h - m}" stroke="black"/>',
        f'<text x="{w / 2}" y="{h - 12}" text-anchor="middle">frame time, x the frame '
        "without shadows (mean over the corpus)</text>",
        f'<text x="14" y="{h / 2}" transform="rotate(-90 14 {h / 2})" text-anchor="middle">'
        "worst mismatch against exact, %</text>",
    ]
    ty, tx = px(0, 0.5)[1], px(x1, 0)[0]
    parts.append(
        f'<line x1="{m}" y1="{ty}" x2="{tx}" y2="{ty}" stroke="grey" stroke-dasharray="4"/>'
    )
    parts.append(
        f'<text x="{tx - 4}" y="{ty - 4}" text-anchor="end" fill="grey">target 0.5%</text>'
    )
    for r in rows:
        x, y = px(r["ratio"], r["mismatch"])
        colour = "seagreen" if meets(r) else "firebrick"
        label = f"{r['shadow_map_size']}/{r['shadow_kernel']}"
        parts.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="4" fill="{colour}"/>')
        parts.append(f'<text x="{x + 6:.1f}" y="{y + 4:.1f}">{label}</text>')
    for v in np.linspace(0, y1, 5):
        _, y = px(0, v)
        parts.append(f'<text x="{m - 6}" y="{y + 4:.1f}" text-anchor="end">{v:.2g}</text>')
    for v in np.linspace(0, x1, 6):
        x, _ = px(v, 0)
        parts.append(f'<text x="{x:.1f}" y="{h - m + 16}" text-anchor="middle">{v:.2g}</text>')
    parts.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(parts) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=320, help="image rows and columns")
    parser.add_argument("--quick", action="store_true", help="a smaller sweep, no duck cost")
    parser.add_argument("--cost-size", type=int, default=1200, help="the duck's image size")
    parser.add_argument("--plot", help="write the size/kernel front as SVG here")
    parser.add_argument(
        "--bias", nargs=2, type=float, metavar=("BIAS", "OFFSET"),
        help="skip stage 1: sweep sizes and kernels at this bias and normal offset",
    )  # fmt: skip
    args = parser.parse_args()
    renderer = glshade.Renderer()
    print(
        f"glshade {glshade.__version__}, {renderer.limits()['renderer']}; images "
        f"{args.size} x {args.size}"
    )
    truths = []
    for name in SHADOW_SCENES:
        truth = Truth(name, args.size, renderer)
        truths.append(truth)
        print(
            f"  {name:8s} exact (ray cast, reference) {truth.exact_seconds:6.2f} s; GPU frame "
            f"without shadows {1e3 * truth.off_seconds:6.1f} ms; covered "
            f"{int(truth.covered.sum())} px, shadowed in truth "
            f"{int(truth.shadowed.sum())}"
        )
    biases = (0.5, 1.0) if args.quick else BIASES
    offsets = (0.5, 1.0) if args.quick else OFFSETS
    stage1 = [
        dict(shadow_map_size=2048, shadow_kernel=3, shadow_bias=b, shadow_normal_offset=o)
        for b in biases
        for o in offsets
    ]
    keys1 = ("shadow_bias", "shadow_normal_offset")
    if args.bias:
        stage1 = []
    print("\n1. bias and normal offset (texels), 2048-texel maps, 3 x 3 PCF")
    rows1 = sweep(truths, renderer, stage1)
    print_rows(rows1, keys1)
    s1 = summary(rows1, keys1)
    print()
    print_summary(s1, keys1)
    if args.bias:
        s1 = [{"shadow_bias": args.bias[0], "shadow_normal_offset": args.bias[1], "acne": 0,
               "gap": 0.0, "mismatch": 0.0, "ratio": 0.0}]  # fmt: skip
    # the gap in texels grows on coarser maps: half the 1-pixel target is kept in hand
    pick = min(s1, key=lambda s: (s["gap"] > 0.5, s["acne"], s["mismatch"] + s["gap"], s["ratio"]))
    bias, offset = pick["shadow_bias"], pick["shadow_normal_offset"]
    print(f"\n   least acne with a gap within 0.5 px: bias {bias:g}, normal offset {offset:g}")
    sizes = (512, 2048) if args.quick else SIZES
    fixed = dict(shadow_bias=bias, shadow_normal_offset=offset)
    stage2 = [dict(shadow_map_size=n, shadow_kernel=k, **fixed) for n in sizes for k in KERNELS]
    keys2 = ("shadow_map_size", "shadow_kernel")
    print(f"\n2. map size and PCF kernel, bias {bias:g}, normal offset {offset:g}")
    rows2 = sweep(truths, renderer, stage2)
    print_rows(rows2, keys2)
    s2 = summary(rows2, keys2)
    print()
    print_summary(s2, keys2)
    passing = [s for s in s2 if meets(s)]
    if passing:
        best = min(passing, key=lambda s: s["ratio"])
        print(
            f"\n   fastest meeting the targets (mismatch <= 0.5%, no acne, gap <= 1 px): "
            f"size {best['shadow_map_size']}, kernel {best['shadow_kernel']} "
            f"({best['ratio']:.2f} x the frame without shadows)"
        )
    else:
        print("\n   no setting meets every target")
    if args.plot:
        svg_front(s2, args.plot)
        print(f"   front written to {args.plot}")
    if not args.quick:
        default = glshade.RenderOptions()
        names = ("shadow_map_size", "shadow_kernel", "shadow_bias", "shadow_normal_offset")
        settings = {name: getattr(default, name) for name in names}
        print(f"\n3. the defaults {settings}")
        duck_cost(renderer, settings, args.cost_size)
    renderer.release()


if __name__ == "__main__":
    main()
