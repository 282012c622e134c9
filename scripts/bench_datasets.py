"""Benchmark a training dataset from `glshade batch`: four 10 cm objects, 50 views at
480 x 640, BOP and COCO in one manifest (docs/batch.md, "A dataset from end to end").

Builds the job's inputs in a temporary folder (four meshes made with trimesh, three
background images), then renders the job four ways, each in a fresh output folder, and
prints per way the frames per second over the run and after the workers' start-up:

- fixed poses and the default light, one sample;
- randomised (placement on the table, 1 to 3 random lights, material jitter, an image
  background a view), one sample;
- fixed, MSAA (samples 4);
- randomised and MSAA: the issue's job.

Then what the randomisation costs: the draw alone (``job_draw``, milliseconds a view,
in this process) against a frame's time, and each randomised way's throughput over its
fixed one's (the image background's compositing included: under MSAA it renders the
colour twice more).

--bop-frame instead prints a BOP frame's CPU time in a worker (render and write, in
this process) against the same frame as colour only (issue 25: at most 1.4x), its
ten PNGs' encoding time and size at zlib levels 6 and 1, and where the BOP frame's CPU
time goes, stage by stage (each stage's functions timed where the worker calls them).

    python scripts/bench_datasets.py [--views 50] [--size 480 640] [--workers 2]
    python scripts/bench_datasets.py --bop-frame [--views 50]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

TABLE = 0.18  # half-size of the table's square the objects are placed in, metres


def meshes(folder: Path) -> list[dict[str, Any]]:
    """Write four 10 cm meshes (PLY, metres, origin at their middle); their entries."""
    import trimesh

    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    made = {
        "ball": trimesh.creation.icosphere(subdivisions=3, radius=0.05),
        "torus": trimesh.creation.torus(major_radius=0.04, minor_radius=0.015),
        "box": trimesh.creation.box(extents=(0.08, 0.06, 0.05)),
        "capsule": trimesh.creation.capsule(height=0.06, radius=0.025),
    }
    half_turn = [[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    symmetries = {
        "ball": {"continuous": [{"axis": [0, 0, 1]}, {"axis": [1, 0, 0]}]},
        "torus": {"continuous": [{"axis": [0, 0, 1]}]},
        "box": {"discrete": [half_turn]},
        "capsule": {"continuous": [{"axis": [0, 0, 1]}]},
    }
    places = [(-0.07, -0.05), (0.07, -0.05), (-0.07, 0.06), (0.07, 0.06)]
    entries = []
    for k, (name, mesh) in enumerate(made.items()):
        mesh.export(folder / "meshes" / f"{name}.ply")
        low = float(mesh.vertices[:, 2].min())
        x, y = places[k]
        entries.append(
            {
                "mesh": f"meshes/{name}.ply",
                "obj_id": k + 1,
                "name": name,
                "pose": {"R": np.eye(3).tolist(), "t": [x, y, -low]},  # on the table
                "symmetries": symmetries[name],
            }
        )
    return entries


def backgrounds(folder: Path) -> None:
    """Three smooth random textures, PNG and JPEG, of other sizes than the frames."""
    from PIL import Image as PILImage

    (folder / "backgrounds").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(5)
    for k, (size, suffix) in enumerate(
        (((240, 320), "png"), ((300, 300), "jpg"), ((200, 400), "png"))
    ):
        coarse = rng.integers(0, 256, (size[0] // 20, size[1] // 20, 3), dtype=np.uint8)
        image = PILImage.fromarray(coarse).resize(size[::-1], PILImage.Resampling.BICUBIC)
        image.save(folder / "backgrounds" / f"texture{k}.{suffix}")


RANDOMIZE = {
    "seed": 27,
    "placement": {"extent": [TABLE, TABLE], "gap": 0.005},
    "lights": {
        "count": [1, 3],
        "types": ["point", "spot", "directional"],
        "distance": [0.5, 1.0],
        "elevation": [30, 80],
        "colour": [[0.7, 0.7, 0.7], [1.0, 1.0, 1.0]],
        "intensity": [0.6, 1.1],
    },
    "materials": {"kd": 0.3, "ks": 0.3, "ncoeff": 0.5},
    "backgrounds": "backgrounds",
}


def job(folder: Path, views: int, size: list[int], samples: int, randomize: bool) -> dict[str, Any]:
    """The dataset job (its inputs written into ``folder``)."""
    entry: dict[str, Any] = {
        "id": "tabletop",
        "objects": meshes(folder),
        "cameras": {"orbit": {"views": views, "elevation": [30, 60], "random": 1, "radius": 0.6}},
        "size": size,
        "samples": samples,
        "layout": "bop",
        "bop": {"mm_per_unit": 1000, "depth_scale": 0.1, "coco": True},
        "output": "dataset/train_pbr",
    }
    if randomize:
        backgrounds(folder)
        entry["randomize"] = RANDOMIZE
    return entry


def build(folder: Path, views: int, size: list[int], samples: int, randomize: bool) -> Path:
    """Write the job's inputs and its manifest into ``folder``; the manifest."""
    folder.mkdir(parents=True, exist_ok=True)
    manifest = folder / "jobs.jsonl"
    manifest.write_text(json.dumps(job(folder, views, size, samples, randomize)) + "\n")
    return manifest


def draw_ms(manifest: Path, views: int) -> float:
    """Milliseconds a view of the job's draw takes (``job_draw``), in this process."""
    from glshade.batch import parse_job, read_manifest
    from glshade.batch.worker import frame_background, frame_scene, job_draw, load_job

    parsed = parse_job(read_manifest(manifest)[0], 0, manifest=manifest)
    loaded = load_job(parsed.source, {})
    cache: dict[str, Any] = {}
    job_draw(parsed, 0, loaded, cache)  # the shapes, once a job
    t0 = time.perf_counter()
    for v in range(views):
        view = {**parsed.views[v], **job_draw(parsed, v, loaded, cache)}
        scene = frame_scene(loaded.scene, parsed.source, view, loaded)
        frame_background(parsed, view, scene, cache)
    return (time.perf_counter() - t0) / views * 1e3


def parts_ms(manifest: Path, views: int) -> dict[str, float]:
    """Median milliseconds of a whole frame (draw, scene, render, no writing) in this
    process, one renderer, with the whole draw, without its background image, and with
    nothing drawn; the three interleaved view by view, so that a busy machine slows
    each alike."""
    from glshade.backends import make_gl
    from glshade.batch import parse_job, read_manifest
    from glshade.batch.worker import (
        frame_background,
        frame_scene,
        job_draw,
        load_job,
        render_frame,
    )

    parsed = parse_job(read_manifest(manifest)[0], 0, manifest=manifest)
    loaded = load_job(parsed.source, {})
    renderer, cache = make_gl(), {}
    ways = {"the whole draw": (), "no background image": ("background",)}
    ways["nothing drawn"] = ("poses", "lights", "materials", "background")
    times: dict[str, list[float]] = {way: [] for way in ways}
    for v in range(views):
        for way, dropped in ways.items():
            t0 = time.perf_counter()
            drawn = {
                k: x for k, x in job_draw(parsed, v, loaded, cache).items() if k not in dropped
            }
            view = {**parsed.views[v], **drawn}
            scene = frame_scene(loaded.scene, parsed.source, view, loaded)
            background = frame_background(parsed, view, scene, cache)
            render_frame(renderer, parsed, scene, loaded.ids, background, cache)
            if v >= 2:  # the first views compile the programs their lights need
                times[way].append(time.perf_counter() - t0)
    renderer.release()
    return {way: float(np.median(x) * 1e3) for way, x in times.items()}


def bop_frame_ms(folder: Path, views: int, size: list[int]) -> dict[str, float]:
    """Median CPU milliseconds (this process's, ``time.process_time``) of a worker's
    frame of the fixed job, render and write, as a BOP frame (colour, depth, each
    object's two masks, the COCO records), as the same frame colour only (one PNG), the
    BOP frame with writing off, and both with fsync off (``GLSHADE_FSYNC=0``), the five
    interleaved view by view; then, over the
    views again, each stage of the BOP and the colour-only frame (``stage_timers``), as
    ``stage bop: NAME`` and ``stage rgb only: NAME``."""
    from glshade.backends import make_gl
    from glshade.batch import parse_job, read_manifest
    from glshade.batch.worker import frame_scene, load_job, render_frame, write_job_frame

    manifest = build(folder / "bop", views, size, 1, False)
    bop_entry = read_manifest(manifest)[0]
    rgb_entry = {k: v for k, v in bop_entry.items() if k not in ("layout", "bop")}
    rgb_entry["objects"] = [
        {k: v for k, v in o.items() if k not in ("symmetries", "obj_id")}
        for o in bop_entry["objects"]
    ]  # BOP's own fields
    rgb_entry["output"] = "rgb_only/{view:06d}.png"
    bop, rgb = (
        parse_job(bop_entry, 0, manifest=manifest),
        parse_job(rgb_entry, 0, manifest=manifest),
    )
    ways = {  # job, writing, fsync (atomic_write's GLSHADE_FSYNC)
        "bop": (bop, True, "1"),
        "rgb only": (rgb, True, "1"),
        "bop, no writing": (bop, False, "1"),
        "bop, fsync off": (bop, True, "0"),
        "rgb only, fsync off": (rgb, True, "0"),
    }
    renderer, cache = make_gl(), {}
    times: dict[str, list[float]] = {way: [] for way in ways}
    fsync = os.environ.get("GLSHADE_FSYNC")
    for v in range(views):
        for way, (job, write, durable) in ways.items():
            os.environ["GLSHADE_FSYNC"] = durable  # atomic_write reads it at each call
            loaded = load_job(job.source, cache)
            t0 = time.process_time()
            scene = frame_scene(loaded.scene, job.source, job.views[v], loaded)
            result = render_frame(renderer, job, scene, loaded.ids, None, cache)
            if write:
                write_job_frame(job, v, result, {"objects": []})
            if v >= 2:  # the first views compile the programs
                times[way].append(time.process_time() - t0)
    if fsync is None:
        os.environ.pop("GLSHADE_FSYNC")
    else:
        os.environ["GLSHADE_FSYNC"] = fsync
    scene = frame_scene(loaded.scene, job.source, job.views[views - 1], loaded)
    last = render_frame(renderer, bop, scene, loaded.ids, None, cache)
    frames: dict[str, list[dict[str, float]]] = {"bop": [], "rgb only": []}
    with stage_timers(renderer) as spent:
        for v in range(2, views):
            for way, job in (("bop", bop), ("rgb only", rgb)):
                loaded = load_job(job.source, cache)
                spent.clear()
                t0 = time.process_time()
                with timed(spent, "the frame's scene"):
                    scene = frame_scene(loaded.scene, job.source, job.views[v], loaded)
                result = render_frame(renderer, job, scene, loaded.ids, None, cache)
                write_job_frame(job, v, result, {"objects": []})
                total = time.process_time() - t0
                frames[way].append(
                    {**spent, "the rest": total - sum(spent.values()), "total": total}
                )
    renderer.release()
    out = {way: float(np.median(x) * 1e3) for way, x in times.items()}
    for way, rows in frames.items():  # every stage, first seen first
        for k in dict.fromkeys(k for f in rows for k in f):
            out[f"stage {way}: {k}"] = float(np.median([f.get(k, 0.0) for f in rows]) * 1e3)
    return out | png_levels(last)


# a frame's stages: (whose, function, stage), each function wrapped where its caller
# looks it up, none nested in another (write_bop_frame encodes all ten, then writes them)
STAGES = [
    ("renderer", "render", "the render: draw and readback (float colour, depth, ids)"),
    ("renderer", "render_uint8", "the render: draw and readback (8-bit colour)"),
    ("image", "to_uint8", "the colour to 8 bits"),
    ("bop", "_seen_whole", "which objects nothing hides (amodal = visible)"),
    ("renderer", "coverage_masks", "the coverage pass (amodal masks of hidden objects)"),
    ("bop", "id_windows", "visible masks from the ids (BOP)"),
    ("worker", "frame_annotations", "COCO annotations (masks from the ids, RLE)"),
    ("worker", "append_line", "JSON records"),
    ("bop", "encode_png", "PNG encoding"),
    ("image", "encode_png", "PNG encoding"),  # write_png's, the colour-only frame's
    # every atomic write: its file written and fsynced, then renamed, its folder fsynced
    # (a frame's files together: image.written_together)
    ("image", "_stage", "file writes (atomic, fsync)"),
    ("image", "_commit", "file writes (atomic, fsync)"),
]


@contextlib.contextmanager
def timed(spent: dict[str, float], stage: str) -> Iterator[None]:
    """Add the CPU seconds the block takes to ``spent[stage]``."""
    t0 = time.process_time()
    try:
        yield
    finally:
        spent[stage] = spent.get(stage, 0.0) + time.process_time() - t0


@contextlib.contextmanager
def stage_timers(renderer: Any) -> Iterator[dict[str, float]]:
    """Time (CPU seconds, summed by stage) the functions of STAGES while the block
    runs, each wrapped where its caller looks it up; restored after."""
    from glshade import bop, image
    from glshade.batch import worker

    spent: dict[str, float] = {}
    owners = {"renderer": renderer, "bop": bop, "image": image, "worker": worker}
    wrapped = [(owners[owner], name, stage) for owner, name, stage in STAGES]
    saved = [(owner, name, getattr(owner, name)) for owner, name, _ in wrapped]

    def wrap(function: Any, stage: str) -> Any:
        def timed_call(*args: Any, **kwargs: Any) -> Any:
            with timed(spent, stage):
                return function(*args, **kwargs)

        return timed_call

    try:
        for (owner, name, stage), (_, _, function) in zip(wrapped, saved, strict=True):
            setattr(owner, name, wrap(function, stage))
        yield spent
    finally:
        for owner, name, function in saved:
            if owner is renderer:
                delattr(owner, name)  # the instance's wrapper: the class's method again
            else:
                setattr(owner, name, function)


def png_levels(frame: dict[str, Any]) -> dict[str, float]:
    """The CPU milliseconds (median of 5) and kilobytes of one BOP frame's ten PNGs
    (as ``write_bop_frame`` makes them: each mask's box only) at zlib levels 6 (what it
    writes) and 1 (the batch's other images)."""
    from glshade.bop import _mask_png
    from glshade.image import encode_png

    boxes = [r["bbox_obj"] for r in frame["gt_info"]] + [r["bbox_visib"] for r in frame["gt_info"]]
    masks = list(zip((*frame["mask"], *frame["mask_visib"]), boxes, strict=True))
    out = {}
    for level in (6, 1):
        runs = []
        for _ in range(5):
            t0 = time.process_time()
            size = len(encode_png(frame["rgb"], level)) + len(encode_png(frame["depth"], level))
            size += sum(len(_mask_png(mask, box, level)) for mask, box in masks)
            runs.append(time.process_time() - t0)
        out[f"png level {level} ms"] = float(np.median(runs) * 1e3)
        out[f"png level {level} kB"] = size / 1e3
    return out


def main() -> None:
    from glshade.batch import run_batch

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--views", type=int, default=50)
    parser.add_argument("--size", type=int, nargs=2, default=[480, 640])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--bop-frame",
        action="store_true",
        help="only a BOP frame's worker CPU time against the RGB-only frame's",
    )
    args = parser.parse_args()
    if args.bop_frame:
        with tempfile.TemporaryDirectory() as tmp:
            ms = bop_frame_ms(Path(tmp), args.views, list(args.size))
        shown = ", ".join(
            f"{way} {t:.1f} ms"
            for way, t in ms.items()
            if way in ("bop", "rgb only", "bop, no writing")
        )
        print(f"a frame's CPU time, 4 objects, {args.size[0]} x {args.size[1]}: {shown}")
        print(
            f"bop / rgb only: {ms['bop'] / ms['rgb only']:.2f}x (target <= 1.4x); "
            f"with writing off {ms['bop, no writing'] / ms['rgb only']:.2f}x; "
            f"both with fsync off {ms['bop, fsync off'] / ms['rgb only, fsync off']:.2f}x "
            f"({ms['bop, fsync off']:.1f} against {ms['rgb only, fsync off']:.1f} ms)"
        )
        print(
            "the frame's ten PNGs encoded: "
            + ", ".join(
                f"zlib level {lv} {ms[f'png level {lv} ms']:.1f} ms, "
                f"{ms[f'png level {lv} kB']:.1f} kB"
                for lv in (6, 1)
            )
        )
        print("where a frame's CPU time goes (ms, medians a frame, timed): BOP, colour only")
        names = ["the frame's scene", *dict.fromkeys(stage for *_, stage in STAGES), "the rest"]
        for name in names:
            bop_ms, rgb_ms = (ms.get(f"stage {way}: {name}", 0.0) for way in ("bop", "rgb only"))
            print(f"  {name:<58} {bop_ms:5.1f} {rgb_ms:5.1f}")
        bop_ms, rgb_ms = (ms[f"stage {way}: total"] for way in ("bop", "rgb only"))
        print(f"  {'their frame':<58} {bop_ms:5.1f} {rgb_ms:5.1f}")
        return
    rates = {}
    with tempfile.TemporaryDirectory() as tmp:
        for samples in (1, 4):
            for randomize in (False, True):
                name = f"{'randomised' if randomize else 'fixed'}, samples {samples}"
                folder = Path(tmp) / name.replace(", ", "-").replace(" ", "")
                manifest = build(folder, args.views, list(args.size), samples, randomize)
                s = run_batch(manifest, workers=args.workers, progress=False)
                assert s.exit_status == 0, f"{name}: {s.errors}"
                rates[randomize, samples] = s.steady_fps
                print(
                    f"{name:<24} {s.done} frames in {s.seconds:6.2f} s: "
                    f"{s.done / s.seconds:5.2f} frames/s overall, {s.steady_fps:5.2f} after "
                    f"start-up ({args.workers} workers, {args.size[0]} x {args.size[1]})"
                )
                if randomize and samples == 4:
                    ms = draw_ms(manifest, args.views)
                    frame = args.workers / s.steady_fps * 1e3
                    print(
                        f"the draw: {ms:.2f} ms a view (placement, lights, materials, reading "
                        f"the background image) against {frame:.0f} ms a frame a worker: "
                        f"{ms / frame:.1%} of a frame (target <= 10%)"
                    )
    for samples in (1, 4):
        ratio = rates[True, samples] / rates[False, samples]
        print(
            f"samples {samples}: randomised keeps {ratio:.0%} of the fixed throughput "
            "(the image background's compositing included)"
        )
    with tempfile.TemporaryDirectory() as tmp:
        for samples in (1, 4):
            manifest = build(
                Path(tmp) / f"parts{samples}", args.views, list(args.size), samples, True
            )
            ms = parts_ms(manifest, min(args.views, 24))
            base = ms["nothing drawn"]
            shown = ", ".join(f"{way} {t:.0f} ms ({t / base - 1:+.0%})" for way, t in ms.items())
            print(f"a frame in one process, samples {samples}: {shown}")


if __name__ == "__main__":
    main()
