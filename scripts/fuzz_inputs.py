"""Mutation fuzzer of glshade's loaders: seeded mutated files of every input format.

For each format a small valid asset is written (an OBJ with its MTL and a PNG or JPEG
texture, a glTF with its buffer, a GLB, PLY, STL, OFF, a seed .mat, a batch manifest),
then each case mutates one of its files (bit flips, interesting bytes and integers,
inserted, repeated or deleted chunks, truncation; in text, numbers swapped for extremes
and names for paths that leave the folder) and loads the asset in a worker process, as
``glshade.load_scene`` or, for a manifest, ``glshade.batch.run.load_jobs`` does.

Every case must end in a result or a clear glshade error: a ``LoadError`` or
``RefusedInput``, or a ValueError or FileNotFoundError raised by glshade's own code.
Findings are everything else:

- ``uncaught``: any other exception (its type and innermost frame are printed);
- ``hang``: past ``--timeout`` seconds (the worker is killed and replaced);
- ``outside``: a file opened outside the case's folder (a Python audit hook sees every
  ``open``; the folder's parent holds a bait file that mutations name);
- ``memory``: a MemoryError, or a glshade error saying memory ran out: the worker's
  address space is capped at ``--memory-mb`` above its size at start.

It prints a tally per format and the first cases of each finding (re-run one with
``--format F --first K --cases 1``).

    python scripts/fuzz_inputs.py [--cases 5000] [--seed 0] [--formats obj,png,...]
        [--timeout 30] [--memory-mb 1024] [--jobs 2]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np

FORMATS = ("obj", "mtl", "png", "jpeg", "gltf", "glb", "ply", "stl", "off", "mat", "manifest")
BAIT = "bait.png"  # in the fuzz root, beside the case folders: no case may read it
INTERESTING_NUMBERS = [
    "0", "-1", "1", "-0", "2147483647", "2147483648", "4294967296", "99999999999999999999",
    "1e308", "-1e308", "1e309", "inf", "-inf", "nan", "1e-320", "0x10", "1.5", "",
]  # fmt: skip
INTERESTING_NAMES = [
    "../bait.png", "../../bait.png", "/etc/passwd", "%2e%2e/bait.png", "..%2fbait.png",
    "/dev/zero", "/dev/stdin", "file:///etc/passwd", "a" * 300, "tex.png/../../bait.png",
    "\u00e9t\u00e9.png", "CON", "", ".", "..", "tex.png\x00.jpg",
]  # fmt: skip
MAX_CASE_BYTES = 4 << 20  # a mutated file's largest size
INTERESTING_INTS = [0, 1, 0x7F, 0x80, 0xFF, 0x7FFF, 0xFFFF, 0x7FFFFFFF, 0x80000000, 0xFFFFFFFF]


# ---------------------------------------------------------------- the seed assets


def _image(kind: str) -> bytes:
    from PIL import Image

    rng = np.random.default_rng(1)
    img = Image.fromarray(rng.integers(0, 255, (16, 16, 3), dtype=np.uint8))
    buf = io.BytesIO()
    img.save(buf, format="PNG" if kind == "png" else "JPEG")
    return buf.getvalue()


OBJ = """mtllib model.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
usemtl mat
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""
MTL = "newmtl mat\nKa 0.2 0.2 0.2\nKd 0.8 0.8 0.8\nKs 0.5 0.5 0.5\nNs 10\nmap_Kd {}\n"


def seed_assets() -> dict[str, tuple[dict[str, bytes], str, str]]:
    """Per format: the asset's files (name -> bytes), the file to mutate, the file to load."""
    import scipy.io
    import trimesh

    from glshade.demo import icosphere, write_textured_glb

    obj = {"model.obj": OBJ.encode(), "model.mtl": MTL.format("tex.png").encode()}
    obj["tex.png"] = _image("png")
    jpeg = dict(obj, **{"model.mtl": MTL.format("tex.jpg").encode(), "tex.jpg": _image("jpeg")})
    del jpeg["tex.png"]
    with tempfile.TemporaryDirectory() as tmp:
        glb_path = Path(tmp) / "scene.glb"
        write_textured_glb(glb_path, n=2)
        glb = glb_path.read_bytes()
        gltf = trimesh.load(glb_path).export(file_type="gltf")  # name -> bytes
    v, f = icosphere(1)
    box = trimesh.Trimesh(v, f, vertex_colors=(0.5 + 0.5 * v * 255).clip(0, 255).astype(np.uint8))
    mat = io.BytesIO()
    c = 0.5 + 0.25 * v
    scipy.io.savemat(
        mat,
        {
            "R": v.T * 10, "F": (f.T + 1).astype(np.uint16), "ka": 0.5 * c.T,
            "kd": 0.75 * c.T, "ks": c.T, "ncoeff": np.uint8(4), "Ia": np.full((3, 1), 0.75),
            "S": np.array([[15], [40], [60]], np.uint8), "I0": np.ones((3, 1), np.uint8),
            "C": np.array([[0.0], [-60.0], [10.0]]), "K": np.zeros((3, 1)),
            "u": np.array([[0.0], [0.0], [1.0]]), "f": np.uint8(70), "H": np.uint8(15),
            "W": np.uint8(15), "M": np.uint16(40), "N": np.uint16(48),
            "bC": np.ones((3, 1), np.uint8),
        },
        do_compression=True,
    )  # fmt: skip
    job = {"id": "a", "mesh": "model.obj", "size": [16, 16], "output": "out/{id}_{view}"}
    demo = {"id": "b", "scene": "demo", "size": [16, 16], "lights": [{"position": [1, 2, 3]}]}
    manifest = (json.dumps(job) + "\n" + json.dumps(demo) + "\n").encode()
    return {
        "obj": (obj, "model.obj", "model.obj"),
        "mtl": (obj, "model.mtl", "model.obj"),
        "png": (obj, "tex.png", "model.obj"),
        "jpeg": (jpeg, "tex.jpg", "model.obj"),
        "gltf": (gltf, "model.gltf", "model.gltf"),
        "glb": ({"scene.glb": glb}, "scene.glb", "scene.glb"),
        "ply": ({"m.ply": box.export(file_type="ply")}, "m.ply", "m.ply"),
        "stl": ({"m.stl": box.export(file_type="stl")}, "m.stl", "m.stl"),
        "off": ({"m.off": box.export(file_type="off").encode()}, "m.off", "m.off"),
        "mat": ({"s.mat": mat.getvalue()}, "s.mat", "s.mat"),
        "manifest": (dict(obj, **{"jobs.jsonl": manifest}), "jobs.jsonl", "jobs.jsonl"),
    }


# ---------------------------------------------------------------- mutations


def _is_text(data: bytes) -> bool:
    return b"\x00" not in data[:4096] and all(b < 0x80 for b in data[:4096])


def _mutate_text(data: bytes, rng: np.random.Generator) -> bytes:
    import re

    text = data.decode("latin-1")
    how = rng.integers(4)
    if how == 0:  # a number to an extreme
        nums = list(re.finditer(r"-?\d+(\.\d+)?(e-?\d+)?", text))
        if nums:
            m = nums[rng.integers(len(nums))]
            new = INTERESTING_NUMBERS[rng.integers(len(INTERESTING_NUMBERS))]
            text = text[: m.start()] + new + text[m.end() :]
    elif how == 1:  # a name (a word with a dot) to a path that leaves, or worse
        names = list(re.finditer(r"[\w.-]+\.(png|jpg|mtl|bin|obj|mat)", text))
        if names:
            m = names[rng.integers(len(names))]
            new = INTERESTING_NAMES[rng.integers(len(INTERESTING_NAMES))]
            text = text[: m.start()] + new + text[m.end() :]
    elif how == 2:  # a line repeated many times, or a line dropped
        lines = text.splitlines(keepends=True)
        if lines:
            k = int(rng.integers(len(lines)))
            times = min(int(rng.choice([0, 2, 1000, 20000])), MAX_CASE_BYTES // (len(lines[k]) + 1))
            lines[k : k + 1] = [lines[k]] * times
            text = "".join(lines)
    else:  # nesting, for JSON
        k = int(rng.integers(len(text) + 1))
        depth = int(rng.choice([10, 1000, 100000]))
        text = text[:k] + "[" * depth + "]" * depth + text[k:]
    return text.encode("latin-1")


def _mutate_bytes(data: bytes, rng: np.random.Generator) -> bytes:
    b = bytearray(data)
    how = rng.integers(6)
    n = len(b)
    if n == 0:
        return bytes(rng.integers(0, 256, 16, dtype=np.uint8))
    k = int(rng.integers(n))
    if how == 0:  # bit flips
        for _ in range(int(rng.integers(1, 9))):
            i = int(rng.integers(n))
            b[i] ^= 1 << int(rng.integers(8))
    elif how == 1:  # an interesting integer, 1, 2 or 4 bytes, either order
        width = int(rng.choice([1, 2, 4]))
        v = INTERESTING_INTS[rng.integers(len(INTERESTING_INTS))] & ((1 << (8 * width)) - 1)
        order = "little" if rng.integers(2) else "big"
        b[k : k + width] = v.to_bytes(width, order)
    elif how == 2:  # a chunk repeated
        m = int(rng.integers(1, min(n - k, 4096) + 1))
        b[k:k] = (b[k : k + m] * int(rng.choice([1, 2, 100])))[:MAX_CASE_BYTES]
    elif how == 3:  # a chunk deleted
        del b[k : k + int(rng.integers(1, 256))]
    elif how == 4:  # truncated
        del b[k:]
    else:  # random bytes over a stretch
        m = int(rng.integers(1, 64))
        b[k : k + m] = bytes(rng.integers(0, 256, m, dtype=np.uint8))
    return bytes(b)


def _leaves(node: Any, path: tuple = ()) -> list[tuple]:
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in _leaves(v, (*path, k))] + [path]
    if isinstance(node, list):
        return [p for k, v in enumerate(node) for p in _leaves(v, (*path, k))] + [path]
    return [path]


JSON_VALUES: list[Any] = [
    0, -1, 2**31, 2**53 + 1, 10**400, 1e308, -1e308, 0.5, None, True, "", "x", [], {},
    [0], [[0, 0, 0]] * 3, {"a": 1}, "../../bait.png", "/etc/passwd", "%2e%2e/bait.png",
]  # fmt: skip


def _mutate_json(data: bytes, rng: np.random.Generator) -> bytes | None:
    """A JSON document (or JSON Lines) with one value swapped or one key dropped; None
    when it does not parse."""
    lines = data.decode("utf-8", errors="replace").splitlines()
    k = int(rng.integers(len(lines))) if lines else 0
    try:
        doc = json.loads(lines[k])
    except (ValueError, IndexError, RecursionError):
        return None
    paths = _leaves(doc)
    path = paths[int(rng.integers(len(paths)))]
    if not path:
        return None
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    if rng.integers(4) == 0 and isinstance(parent, dict):
        del parent[path[-1]]
    else:
        parent[path[-1]] = JSON_VALUES[int(rng.integers(len(JSON_VALUES)))]
    lines[k] = json.dumps(doc, allow_nan=True)  # 10**400 goes out as digits, 1e308 as is
    return ("\n".join(lines) + "\n").encode()


def mutate(data: bytes, rng: np.random.Generator, json_like: bool = False) -> bytes:
    """One to three mutations: of JSON values for JSON files, text-aware for text; the
    result is cut to MAX_CASE_BYTES (the loaders' size limits are tested elsewhere)."""
    for _ in range(int(rng.integers(1, 4))):
        if json_like and rng.integers(2):
            data = _mutate_json(data, rng) or _mutate_text(data, rng)
        elif _is_text(data) and rng.integers(3):
            data = _mutate_text(data, rng)
        else:
            data = _mutate_bytes(data, rng)
        data = data[:MAX_CASE_BYTES]
    return data


def case_rng(seed: int, fmt: str, index: int) -> np.random.Generator:
    return np.random.default_rng([seed, FORMATS.index(fmt), index])


# ---------------------------------------------------------------- the worker


def _clear(exc: BaseException) -> bool:
    """A clear glshade error: glshade's own error types, or a ValueError or
    FileNotFoundError raised in glshade's code (its innermost frame is glshade's)."""
    from glshade.limits import RefusedInput
    from glshade.loaders import LoadError

    if isinstance(exc, (LoadError, RefusedInput)):
        return True
    if type(exc) not in (ValueError, FileNotFoundError) or not str(exc):
        return False
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    # by the frame's module, not its file's path: a checkout in a folder named glshade
    # (the usual clone) would make every frame under it glshade's
    module = "" if tb is None else str(tb.tb_frame.f_globals.get("__name__", ""))
    return module == "glshade" or module.startswith("glshade.")


def _innermost(exc: BaseException) -> str:
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    if tb is None:
        return "?"
    return f"{Path(tb.tb_frame.f_code.co_filename).name}:{tb.tb_lineno}"


def _allowed_path(path: str, folder: str, root: str) -> bool:
    p = os.path.realpath(path)
    if p == folder or p.startswith(folder + os.sep):
        return True
    if p == root or p.startswith(root + os.sep):
        return False  # beside the case: the bait, other cases
    system = (sys.prefix, sys.base_prefix, sys.exec_prefix, "/usr/lib", "/usr/share", "/proc/")
    here = str(Path(__file__).resolve().parent.parent)  # the package itself, its modules
    return p.startswith(system) or p.startswith(here) or p in ("/dev/null", "/dev/urandom")


def run_case(assets: dict, root: Path, seed: int, fmt: str, index: int) -> dict[str, Any]:
    """Write case ``index`` of ``fmt``, load it, and say how it ended."""
    import warnings

    from glshade.batch.run import load_jobs
    from glshade.compose import load_scene

    files, target, entry = assets[fmt]
    folder = root / f"{fmt}-{index}"
    folder.mkdir()
    try:
        rng = case_rng(seed, fmt, index)
        for name, data in files.items():
            json_like = name.endswith((".gltf", ".jsonl"))
            (folder / name).write_bytes(mutate(data, rng, json_like) if name == target else data)
        opened: list[str] = []
        _AUDIT["log"] = opened
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                if fmt == "manifest":
                    load_jobs(folder / entry)
                else:
                    load_scene(folder / entry)
            outcome, detail = "ok", ""
        except MemoryError as exc:
            outcome, detail = "memory", f"MemoryError {exc}"
        except Exception as exc:  # the fuzzer's point: every exception is classified
            if _clear(exc):
                outcome, detail = "clear", f"{type(exc).__name__}: {str(exc)[:160]}"
                if isinstance(exc.__cause__, MemoryError) or "memory" in str(exc).lower():
                    outcome = "memory"
            else:
                outcome = "uncaught"
                detail = f"{type(exc).__name__} at {_innermost(exc)}: {str(exc)[:160]}"
        finally:
            _AUDIT["log"] = None
        fold, base = os.path.realpath(folder), os.path.realpath(root)
        outside = [p for p in opened if not _allowed_path(p, fold, base)]
        if outside:
            outcome, detail = "outside", f"opened {outside[0]}"
        return {"outcome": outcome, "detail": detail}
    finally:
        shutil.rmtree(folder, ignore_errors=True)


_AUDIT: dict[str, Any] = {"log": None}


def _audit(event: str, args: tuple) -> None:
    log = _AUDIT["log"]
    if log is not None and event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
        log.append(os.fsdecode(args[0]))


def worker(root: Path, seed: int, memory_mb: int) -> None:
    """Read ``fmt index`` lines on stdin, answer one JSON line each on stdout."""
    import resource

    import glshade  # noqa: F401  (imported before the cap and the hook)
    import glshade.batch.run  # noqa: F401
    import glshade.compose  # noqa: F401

    assets = seed_assets()
    base = int(open("/proc/self/statm").read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    cap = base + memory_mb * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    sys.addaudithook(_audit)
    out = sys.stdout
    for line in sys.stdin:
        fmt, index = line.split()
        t0 = time.perf_counter()
        result = run_case(assets, root, seed, fmt, int(index))
        result["seconds"] = round(time.perf_counter() - t0, 4)
        out.write(json.dumps(result) + "\n")
        out.flush()


# ---------------------------------------------------------------- the driver


class Worker:
    """A worker process, restarted when a case kills or hangs it."""

    def __init__(self, root: Path, seed: int, memory_mb: int) -> None:
        self.args = [sys.executable, __file__, "--worker", str(root), str(seed), str(memory_mb)]
        self.start()

    def start(self) -> None:
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        self.proc = subprocess.Popen(
            self.args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env
        )
        self.case: tuple[str, int] | None = None
        self.since = 0.0

    def send(self, fmt: str, index: int) -> None:
        assert self.proc.stdin is not None
        self.case, self.since = (fmt, index), time.monotonic()
        self.proc.stdin.write(f"{fmt} {index}\n")
        self.proc.stdin.flush()

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait()
        self.start()


def fuzz(
    formats: list[str],
    cases: int,
    seed: int = 0,
    timeout: float = 10.0,
    memory_mb: int = 1024,
    jobs: int = 2,
    first: int = 0,
    show: bool = False,
) -> dict[str, Counter]:
    """Run the cases; returns per format a Counter of outcomes, and prints findings."""
    root = Path(tempfile.mkdtemp(prefix="glshade-fuzz-"))
    (root / BAIT).write_bytes(_image("png"))
    todo = [(fmt, i) for i in range(first, first + cases) for fmt in formats]
    tally: dict[str, Counter] = defaultdict(Counter)
    findings: dict[str, list[str]] = defaultdict(list)
    for k in range(jobs):
        (root / f"w{k}").mkdir()
    workers = [Worker(root / f"w{k}", seed, memory_mb) for k in range(jobs)]
    startup = 120.0  # the first case of a worker waits for its imports and seed assets

    def record(fmt: str, index: int, result: dict[str, Any]) -> None:
        outcome = result["outcome"]
        tally[fmt][outcome] += 1
        if show:
            print(f"{fmt} {index} {outcome} {result['detail']}")
        if outcome not in ("ok", "clear"):
            findings[outcome].append(f"{fmt} case {index}: {result['detail']}")

    try:
        pending = list(reversed(todo))
        fresh = {id(w): True for w in workers}
        while pending or any(w.case for w in workers):
            for w in workers:
                if w.case is None and pending:
                    w.send(*pending.pop())
            busy = {w.proc.stdout: w for w in workers if w.case is not None}
            ready, _, _ = select.select(list(busy), [], [], 0.5)
            for stream in ready:
                w = busy[stream]
                line = stream.readline()
                fmt, index = w.case  # type: ignore[misc]
                if not line:  # the worker died: a crash of the process
                    record(fmt, index, {"outcome": "uncaught", "detail": "the worker died"})
                    w.start()
                else:
                    record(fmt, index, json.loads(line))
                    w.case = None
                    fresh[id(w)] = False
            now = time.monotonic()
            for w in workers:
                limit = timeout + (startup if fresh[id(w)] else 0.0)
                if w.case is not None and now - w.since > limit:
                    fmt, index = w.case
                    record(fmt, index, {"outcome": "hang", "detail": f"past {timeout:g} s"})
                    w.kill()
                    fresh[id(w)] = True
    finally:
        for w in workers:
            w.proc.kill()
            w.proc.wait()
        shutil.rmtree(root, ignore_errors=True)
    for outcome, lines in sorted(findings.items()):
        print(f"\n{outcome}: {len(lines)}")
        for text in lines[:10]:
            print(f"  {text}")
    return tally


def print_tally(tally: dict[str, Counter], seconds: float) -> None:
    columns = ("ok", "clear", "uncaught", "hang", "outside", "memory")
    print(f"\n{'format':<10}" + "".join(f"{c:>10}" for c in columns) + f"{'cases':>10}")
    for fmt, counts in tally.items():
        row = "".join(f"{counts[c]:>10}" for c in columns)
        print(f"{fmt:<10}{row}{sum(counts.values()):>10}")
    total = Counter()
    for counts in tally.values():
        total.update(counts)
    print(
        f"{'all':<10}" + "".join(f"{total[c]:>10}" for c in columns) + f"{sum(total.values()):>10}"
    )
    print(f"{seconds:.0f} s")


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        worker(Path(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]))
        return
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=5000, help="cases per format")
    parser.add_argument("--first", type=int, default=0, help="the first case's index")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--formats", default=",".join(FORMATS))
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds per case")
    parser.add_argument("--memory-mb", type=int, default=1024, help="memory cap per case")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument("--show", action="store_true", help="print every case's outcome")
    args = parser.parse_args()
    formats = args.formats.split(",")
    unknown = set(formats) - set(FORMATS)
    if unknown:
        parser.error(f"--formats: unknown {sorted(unknown)}; choose from {', '.join(FORMATS)}")
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # so the workers are reaped
    t0 = time.perf_counter()
    tally = fuzz(
        formats,
        args.cases,
        args.seed,
        args.timeout,
        args.memory_mb,
        args.jobs,
        args.first,
        args.show,
    )
    print_tally(tally, time.perf_counter() - t0)
    bad = sum(c[k] for c in tally.values() for k in ("uncaught", "hang", "outside", "memory"))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
