"""Posed objects against one merged mesh, and the cost of the object-index output.

100 tori of 2,000 triangles each (--objects, --triangles: 400 or 2,000), each under its
own rigid pose and material, sharing one mesh or each its own (--distinct), at 512 x 512
(Phong, all terms), against the same triangles moved into world space and merged into
one mesh; then the same scene with ``outputs=("object_id",)``. Frames of the
variants are taken in turn (medians of --frames), so the ratios compare like with like
on a noisy machine. Prints a table.

--sweep: the crowd table instead, in one run: 10, 100 and 1,000 objects of 400
triangles, one shared mesh and distinct meshes, three runs each (posed / merged, what
object_id adds, and the posed objects drawn one by one, instancing off / merged), then
flat against Gouraud on the seed duck at 256 x 256, three runs (--flat: that row alone).
--reference: the CPU reference's frame of 100 and 1,000 objects of 400 triangles at
256 x 256 against the same triangles merged (medians of three frames).
--prepare: the preparation both renderers share, for 1,000 objects of 400 triangles:
``prepare_frame`` and ``screen_box`` (medians of 7), the same scene each frame (a crowd's
own facts are kept between frames) and, last, the same poses as Objects made anew each
frame (those facts made again).
--stages: where a GL frame of 100 and 1,000 objects of 400 triangles goes, against the
merged mesh's, frames in turn (medians of --frames): ``prepare_frame``, ``screen_box``,
the bind pass (programs, vertex arrays, the instance table and draw commands), the
draws (between two ``ctx.finish``, so they include llvmpipe's rasterisation) and the
rest (clear, readback, Image); the stages are timed by wrapping the renderer's methods.

    python scripts/bench_objects.py [--frames 15] [--objects 100] [--triangles 2000]
                                    [--distinct] [--size 512] [--sweep] [--reference]
                                    [--prepare] [--stages] [--flat]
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


TORI = {400: (20, 10), 2000: (40, 25)}  # triangles: (n_major, n_minor)


def scenes(
    n_objects: int, size: int, triangles: int = 2000, distinct: bool = False
) -> tuple[glshade.Scene, glshade.Scene]:
    """(posed objects, the same triangles as one merged world-space mesh)."""
    rng = np.random.default_rng(0)
    n_major, n_minor = TORI[triangles]
    v, f = torus(n_major=n_major, n_minor=n_minor)
    shared = glshade.Mesh(v, f)
    side = int(np.ceil(np.sqrt(n_objects)))
    objects, vertices, faces = [], [], []
    for k in range(n_objects):
        pose = np.eye(4)
        pose[:3, :3] = rotation(rng)
        pose[:3, 3] = [3.0 * (k % side), 3.0 * (k // side), rng.uniform(-0.5, 0.5)]
        mesh = glshade.Mesh(v, f) if distinct else shared
        objects.append(glshade.Object(mesh, pose, glshade.Material(kd=rng.uniform(0.2, 0.9, 3))))
        vertices.append(v @ pose[:3, :3].T + pose[:3, 3])
        faces.append(f + k * len(v))
    merged = glshade.Mesh(np.concatenate(vertices), np.concatenate(faces))
    camera = framing_camera(merged, size, size, direction=np.array([0.2, -0.6, 1.0]))
    lights = glshade.default_lights(camera, merged)
    posed = glshade.Scene(objects=objects, camera=camera, lights=lights, Ia=(0.3,) * 3)
    return posed, glshade.Scene(mesh=merged, camera=camera, lights=lights, Ia=(0.3,) * 3)


def interleaved(renderers: dict, variants: dict, frames: int) -> dict[str, float]:
    """Median ms per frame of each (scene, options) variant, frames taken in turn, each
    variant on a renderer of its own (``renderers``, by variant): one renderer would
    release a crowd's distinct meshes while it draws the merged mesh (it keeps the last
    frame's meshes and MESH_CACHE_SIZE more) and upload them again on the next frame."""
    for name, (scene, options) in variants.items():
        renderers[name].render(scene, **options)  # compile and upload
    samples: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(frames):
        for name, (scene, options) in variants.items():
            t = time.perf_counter()
            renderers[name].render(scene, **options)
            samples[name].append(time.perf_counter() - t)
    return {k: statistics.median(v) * 1e3 for k, v in samples.items()}


def sweep(frames: int, size: int) -> None:
    """The crowd table and flat against Gouraud (--sweep)."""
    print(f"posed objects of 400 triangles / the same triangles merged, {size} x {size}, Phong")
    print("three runs each, medians of", frames, "frames; object_id: what asking for it adds")
    print("one by one: the posed objects with instancing off (Renderer.instancing = False)")
    header = f"{'objects':>8} {'meshes':<9}{'merged ms':>10}"
    print(f"{header}{'posed / merged':>22}{'object_id adds':>24}{'one by one / merged':>24}")
    renderers = {name: glshade.Renderer() for name in ("merged", "posed", "id", "alone")}
    renderers["alone"].instancing = False
    for n in (10, 100, 1000):
        for distinct in (False, True):
            posed, merged = scenes(n, size, 400, distinct)
            variants = {
                "merged": (merged, {}),
                "posed": (posed, {}),
                "id": (posed, {"outputs": ("object_id",)}),
                "alone": (posed, {}),
            }
            runs = [interleaved(renderers, variants, frames) for _ in range(3)]
            ratio = "  ".join(f"{m['posed'] / m['merged']:.2f}" for m in runs)
            adds = "  ".join(f"{m['id'] / m['posed'] - 1:+.0%}" for m in runs)
            alone = "  ".join(f"{m['alone'] / m['merged']:.2f}" for m in runs)
            base = statistics.median(m["merged"] for m in runs)
            kind = "distinct" if distinct else "shared"
            print(f"{n:>8} {kind:<9}{base:>10.1f}{ratio:>22}{adds:>24}{alone:>24}")
            for r in renderers.values():
                r.forget()  # the next scene's meshes only
    for r in renderers.values():
        r.release()
    flat_against_gouraud(frames)


def flat_against_gouraud(frames: int) -> None:
    """Flat and Gouraud against Phong on the seed duck at 256 x 256, three runs (the end
    of --sweep, and --flat alone)."""
    from pathlib import Path

    duck = glshade.load_mat(Path(glshade.__file__).parent / "data" / "hw3.mat")
    camera = framing_camera(duck.items[0].mesh, 256, 256)
    small = glshade.Scene(objects=list(duck.items), camera=camera, lights=duck.lights, Ia=duck.Ia)
    shadings = {s: (small, {"shading": s}) for s in ("flat", "gouraud", "phong")}
    one = glshade.Renderer()
    runs = [interleaved(dict.fromkeys(shadings, one), shadings, 4 * frames) for _ in range(3)]
    one.release()
    print(f"the seed duck ({duck.n_faces} triangles) at 256 x 256, three runs:")
    for s in ("flat", "gouraud"):
        times = "  ".join(f"{m[s]:.2f}" for m in runs)
        ratios = "  ".join(f"{m[s] / m['phong']:.2f}" for m in runs)
        print(f"  {s:<8} ms {times}   / Phong {ratios}")
    print("  flat / Gouraud " + "  ".join(f"{m['flat'] / m['gouraud']:.2f}" for m in runs))


def reference() -> None:
    """The CPU reference on crowds (--reference)."""
    print("CPU reference, 256 x 256, Phong, objects of 400 triangles (one shared mesh)")
    for n in (100, 1000):
        posed, merged = scenes(n, 256, 400)
        ms = {}
        for name, scene in (("merged", merged), ("posed", posed)):
            times = []
            for _ in range(3):
                t = time.perf_counter()
                glshade.render_reference(scene)
                times.append(time.perf_counter() - t)
            ms[name] = statistics.median(times) * 1e3
        print(f"{n:>6} objects: {ms['posed']:8.0f} ms, merged {ms['merged']:6.0f} ms, "
              f"ratio {ms['posed'] / ms['merged']:.2f}")  # fmt: skip


def prepare() -> None:
    """The shared preparation of a crowd's frame (--prepare)."""
    from glshade.prepare import prepare_frame, screen_box
    from glshade.scene import make_options

    options = make_options(None)
    rows = (("one shared mesh", False, False), ("distinct meshes", True, False))
    for kind, distinct, anew in (*rows, ("one shared mesh, new Objects each frame", False, True)):
        posed, _ = scenes(1000, 512, 400, distinct)
        frame = prepare_frame(posed, options, True)  # the meshes' cached facts made
        # the same poses as Objects made anew: a crowd's kept facts never serve them
        frames = [
            posed.replace(objects=[glshade.Object(o.mesh, o.pose, o.material) for o in posed.items])
            if anew
            else posed
            for _ in range(7)
        ]
        ms: dict[str, list[float]] = {"prepare_frame": [], "screen_box": []}
        for scene in frames:
            t = time.perf_counter()
            frame = prepare_frame(scene, options, True)
            ms["prepare_frame"].append(time.perf_counter() - t)
            t = time.perf_counter()
            screen_box(scene, frame)
            ms["screen_box"].append(time.perf_counter() - t)
        figures = ", ".join(f"{k} {statistics.median(v) * 1e3:.1f} ms" for k, v in ms.items())
        print(f"1,000 objects, {kind}: {figures}")


def stages(frames: int, size: int) -> None:
    """Where a crowd's GL frame goes (--stages)."""
    from glshade.gl import renderer as gl_renderer

    spent: dict[str, float] = {}

    def timed(name: str, fn, finish: bool = False):
        def wrapper(*args, **kwargs):
            if finish:
                args[0].ctx.finish()
            t = time.perf_counter()
            out = fn(*args, **kwargs)
            if finish:
                args[0].ctx.finish()
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - t
            return out

        return wrapper

    patched = {
        "prepare_frame": (gl_renderer, False),
        "screen_box": (gl_renderer, False),
        "_bind_pass": (gl_renderer.Renderer, False),
        "_depth_pass": (gl_renderer.Renderer, True),
    }
    saved = {name: getattr(owner, name) for name, (owner, _) in patched.items()}
    for name, (owner, finish) in patched.items():
        setattr(owner, name, timed(name, saved[name], finish))
    names = ("prepare_frame", "screen_box", "_bind_pass", "_depth_pass", "rest")
    print(f"GL frame stages, ms (medians of {frames}), {size} x {size}, Phong, objects of 400")
    print(f"{'':<40}" + "".join(f"{n.strip('_'):>15}" for n in (*names, "frame")))
    try:
        for n in (100, 1000):
            for distinct in (False, True):
                posed, merged = scenes(n, size, 400, distinct)
                renderers = {"posed": glshade.Renderer(), "merged": glshade.Renderer()}
                scenes_of = {"posed": posed, "merged": merged}
                for name, r in renderers.items():
                    r.render(scenes_of[name])  # compile and upload
                samples: dict[str, list[dict[str, float]]] = {k: [] for k in renderers}
                info: dict = {}
                for _ in range(frames):
                    for name, r in renderers.items():
                        spent.clear()
                        t = time.perf_counter()
                        image = r.render(scenes_of[name])
                        total = time.perf_counter() - t
                        sample = {k: spent.get(k, 0.0) for k in names[:-1]}
                        sample["rest"] = total - sum(sample.values())
                        sample["frame"] = total
                        samples[name].append(sample)
                        if name == "posed":
                            info = image.info
                for r in renderers.values():
                    r.release()
                kind = "distinct" if distinct else "shared"
                for name in renderers:
                    label = f"{n} {kind}, {name}" + (
                        f" ({info['instanced']} instanced)" if name == "posed" else ""
                    )
                    med = [
                        statistics.median(s[k] for s in samples[name]) * 1e3
                        for k in (*names, "frame")
                    ]
                    print(f"{label:<40}" + "".join(f"{m:>15.1f}" for m in med))
    finally:
        for name, (owner, _) in patched.items():
            setattr(owner, name, saved[name])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--objects", type=int, default=100)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--triangles", type=int, choices=sorted(TORI), default=2000)
    ap.add_argument("--distinct", action="store_true", help="each object its own mesh")
    ap.add_argument("--sweep", action="store_true", help="the crowd table (see above)")
    ap.add_argument("--reference", action="store_true", help="the CPU reference on crowds")
    ap.add_argument("--prepare", action="store_true", help="a crowd's shared preparation")
    ap.add_argument("--flat", action="store_true", help="--sweep's flat against Gouraud only")
    ap.add_argument("--stages", action="store_true", help="where a crowd's GL frame goes")
    args = ap.parse_args()
    if args.flat:
        flat_against_gouraud(args.frames)
        return
    if args.sweep:
        sweep(args.frames, args.size)
        return
    if args.reference:
        reference()
        return
    if args.prepare:
        prepare()
        return
    if args.stages:
        stages(args.frames, args.size)
        return
    posed, merged = scenes(args.objects, args.size, args.triangles, args.distinct)
    variants = {
        "merged mesh": (merged, {}),
        f"{args.objects} posed objects": (posed, {}),
        "posed + object_id": (posed, {"outputs": ("object_id",)}),
    }
    renderers = {name: glshade.Renderer() for name in variants}
    ms = interleaved(renderers, variants, args.frames)
    for r in renderers.values():
        r.release()
    base = ms["merged mesh"]
    kind = "distinct meshes" if args.distinct else "one shared mesh"
    print(f"{posed.n_faces} triangles at {args.size} x {args.size}, Phong, all terms, {kind}")
    print(f"{'variant':<24}{'ms/frame':>10}{'ratio':>8}")
    for name, t in ms.items():
        print(f"{name:<24}{t:>10.1f}{t / base:>8.2f}")
    posed_ms = ms[f"{args.objects} posed objects"]
    # the targets: crowds of 400-triangle objects (1.2 up to 100 objects, 1.5 at 1,000,
    # object_id 10%); 100 tori of 2,000 triangles, the posed-objects figure (1.3, 15%)
    if args.triangles == 400:
        target, id_target = (1.2 if args.objects <= 100 else 1.5), 0.10
    else:
        target, id_target = 1.3, 0.15
    print(f"posed / merged: {posed_ms / base:.2f} (target <= {target})")
    adds = ms["posed + object_id"] / posed_ms - 1
    print(f"object_id adds: {adds:+.1%} (target <= {id_target:.0%})")


if __name__ == "__main__":
    main()
