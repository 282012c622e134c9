"""The seed presets against the seed's own program: its eight exact images of the duck.

For each image of the demo figure ({gouraud, phong} x {ambient, diffuse, specular, all})
and each renderer (GPU, CPU reference), ``seed-approx`` (before: the JPEG-tuned preset)
and ``seed`` (after: the program's scanline fill): silhouette IoU, the share of pixels
both cover within 1/255 in every channel, MAD and max (float, ours clamped to [0, 1] as
the program's 16-bit PNG holds it). Then GPU against the CPU reference on ``seed``, the
duck's span ends on a tie, what float32 crossings would round otherwise, and the time of
one 1200 x 1200 frame on each renderer.

    python scripts/seed_exact.py [--platform egl] [--repeats 3] [--quick]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import glshade
from glshade.reference import ambiguous_pixels, render_reference
from glshade.reference.seedscan import Spans, float_ties, mround, seed_scan
from glshade.seed import SeedFrame, prepare_seed

REFERENCE = Path(__file__).resolve().parent.parent / "tests" / "data" / "reference"
SHADINGS = ("gouraud", "phong")
TERMS = ("ambient", "diffuse", "specular", "all")


def program_image(shading: str, terms: str) -> np.ndarray:
    """The program's image as float RGB, value / 65535 (cv2: Pillow reads 8 bits)."""
    import cv2

    raw = cv2.imread(str(REFERENCE / "seed-duck-exact" / f"{shading}_{terms}.png"), -1)
    return raw[:, :, ::-1].astype(np.float64) / 65535.0


def metrics(image: glshade.Image, ref: np.ndarray, bC: np.ndarray) -> tuple[float, ...]:
    """IoU, share within 1/255, MAD, max over the pixels both cover."""
    ref_mask = np.any(ref != bC, axis=2)
    both = ref_mask & image.mask
    d = np.abs(np.clip(image.color.astype(np.float64), 0, 1) - ref)[both]
    iou = both.sum() / (ref_mask | image.mask).sum()
    return iou, float((d.max(axis=1) <= 1 / 255).mean()), float(d.mean()), float(d.max())


def float32_crossings(scene: glshade.Scene) -> dict[str, int]:
    """Span ends that float32 arithmetic would round otherwise than the program's
    float64 sums: summed step by step (x += slope, as a GPU port of its loop would) and
    in closed form (x0 + j * slope); in all, and off ties."""
    frame = prepare_seed(scene, glshade.RenderOptions(preset="seed"))
    spans = seed_scan(frame, frame.values[:, :, :0])
    program = np.concatenate([mround(spans.x1), mround(spans.x2)])
    tie = np.concatenate([spans.tie1, spans.tie2])
    out = {}
    for how in ("summed", "closed"):
        f32 = np.concatenate([_float32_end(frame, spans, edge, how) for edge in (1, 2)])
        out[f"float32 {how}: span ends rounded otherwise"] = int((f32 != program).sum())
        out[f"float32 {how}: of them off ties"] = int(((f32 != program) & ~tie).sum())
    return out


def _float32_end(frame: SeedFrame, spans: Spans, edge: int, how: str) -> np.ndarray:
    """Edge ``edge``'s (1 or 2) crossing of each span, in float32, rounded as MATLAB."""
    y, x = frame.y[spans.tri], frame.x[spans.tri]
    n = np.arange(len(spans.tri))
    flat_all = y[:, 0] == y[:, 2]
    if edge == 1:  # corner 1 to 2, then 2 to 3; corner 2 (1 if all flat) on a flat bottom
        second = spans.y >= y[:, 1]
        a, b = np.where(second, 1, 0), np.where(second, 2, 1)
        corner = (second & (y[:, 1] == y[:, 2])) | flat_all
        exact = np.where(flat_all, x[:, 0], x[:, 1])
    else:  # corner 1 to 3; corner 3 on a flat bottom's last scanline
        a, b = np.zeros(len(n), dtype=int), np.full(len(n), 2)
        corner = flat_all | ((y[:, 1] == y[:, 2]) & (spans.y == y[:, 2]))
        exact = x[:, 2]
    ya, yb = y[n, a].astype(np.float32), y[n, b].astype(np.float32)
    xa, xb = x[n, a].astype(np.float32), x[n, b].astype(np.float32)
    j = spans.y - y[n, a]
    with np.errstate(divide="ignore", invalid="ignore"):  # flat edges: never used
        slope = np.float32(1) / ((ya - yb) / (xa - xb))
        if how == "closed":
            v = xa + j.astype(np.float32) * slope
        else:
            v = xa.copy()
            for k in range(int(j.max(initial=0))):
                more = j > k
                v[more] = v[more] + slope[more]
        rounded = mround(np.where(corner, 0.0, v.astype(np.float64))).astype(np.int64)
    return np.where(corner, exact, rounded)


def seconds(render, scene, repeats: int, **options) -> float:  # type: ignore[no-untyped-def]
    render(scene, **options)  # warm: programs, tables
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        render(scene, **options)
        best = min(best, time.perf_counter() - t0)
    return float(best)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--platform", default="egl")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="Phong, all terms only")
    args = parser.parse_args()
    duck = glshade.data.duck()
    renderer = glshade.Renderer(platform=args.platform)
    renderers = {"gpu": renderer.render, "cpu": render_reference}
    images = [("phong", "all")] if args.quick else [(s, t) for s in SHADINGS for t in TERMS]
    print(f"GPU: {renderer.ctx.info['GL_RENDERER']}")
    print("preset       renderer image             IoU      within 1/255  MAD       max")
    for shading, terms in images:
        ref = program_image(shading, terms)
        for preset in ("seed-approx", "seed"):
            for name, render in renderers.items():
                image = render(duck, shading=shading, terms=terms, preset=preset)
                iou, within, mad, worst = metrics(image, ref, duck.bC)
                print(
                    f"{preset:12s} {name:8s} {shading + '_' + terms:17s} {iou:.6f} "
                    f"{within:.6%}   {mad:.2e}  {worst:.2e}"
                )
    print()
    print("seed, GPU against the CPU reference")
    for shading in SHADINGS:
        gl = renderer.render(duck, shading=shading, preset="seed")
        cpu = render_reference(duck, shading=shading, preset="seed")
        amb = ambiguous_pixels(duck, preset="seed")
        d = np.abs(gl.color - cpu.color).max(axis=2)
        print(
            f"  {shading}: max |GPU - CPU| {d.max():.2e} (off ambiguous {d[~amb].max():.2e}), "
            f"coverage differs at {(gl.mask != cpu.mask).sum()} pixels, "
            f"{amb.sum()} ambiguous pixels, GPU ties in double: {gl.info['seed']['fp64_ties']}"
        )
    print(f"  span ends: {cpu.info['seed']}")
    frame = prepare_seed(duck, glshade.RenderOptions(preset="seed"))
    off1, off2 = float_ties(seed_scan(frame, frame.values[:, :, :0]))
    print(f"  spans with an end whose float64 sum is off x.5: {int((off1 | off2).sum())}")
    for what, n in float32_crossings(duck).items():
        print(f"  {what}: {n}")
    print()
    print(f"one 1200 x 1200 frame, Phong, all terms (best of {args.repeats})")
    for preset in ("seed-approx", "seed"):
        for name, render in renderers.items():
            t = seconds(render, duck, args.repeats, shading="phong", preset=preset)
            print(f"  {preset:12s} {name}: {t * 1000:.0f} ms")
    renderer.release()


if __name__ == "__main__":
    main()
