"""Speed against error: flat, Gouraud and Phong shading of icospheres against the exact
sphere, across subdivision, multisampling and resolution (`glshade bench`).

Ground truth is the analytic Phong shading of the exact unit sphere: rays intersected
with the sphere in float64 and lit with its exact normal by glshade.lighting. Each figure
is measured against what the render estimates:

- one-sample renders, on interior pixels (the ray through the pixel centre, and those
  through its 8 neighbours' centres, hit the sphere), against the shading at the *pixel
  centre*, which is what one sample estimates;
- MSAA renders on their interior pixels (every 4 x 4 sub-sample of the pixel and of its 8
  neighbours hits the sphere), and every render on its silhouette pixels (those the
  sphere covers in part, and their neighbours), against the *box-filtered* truth, the
  mean of 4 x 4 sub-pixel rays, which is what coverage-weighted samples estimate.

RMSE is over every channel of those pixels (as ``skimage.metrics.mean_squared_error``
counts), max is the largest channel difference.
"""

from __future__ import annotations

import csv
import statistics
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import lighting
from .demo import icosphere
from .extras import require_extra
from .image import atomic_write, write_text
from .scene import Camera, Material, Mesh, PointLight, Scene, make_options

MATERIAL: dict[str, Any] = dict(
    ka=(0.15, 0.1, 0.1), kd=(0.7, 0.45, 0.3), ks=(0.6, 0.6, 0.6), ncoeff=32.0
)
LIGHT = (2.0, -3.0, 3.0)
EYE = (0.0, -3.2, 1.2)
SUPER = 4  # sub-samples per pixel side for the ground truth
BUDGET = 1 / 255  # the error budget's rows: Phong with max_error = 1 LSB


@dataclass
class Row:
    """One render of the sweep: what was rendered, how long it took, and its errors.

    Errors are absolute channel differences from the ground truth: RMSE over every
    channel of a region's pixels, max the largest (see the module's doc for which truth
    and which interior each row is measured against).

    Attributes
    ----------
    renderer : str
        ``"gpu"`` or ``"cpu"`` (the NumPy reference).
    shading : str
        ``"flat"``, ``"gouraud"``, ``"phong"`` or ``"budget"`` (Phong with max_error =
        BUDGET).
    subdivision : int
        The icosphere's subdivision.
    triangles : int
    samples : int
        MSAA samples per pixel.
    resolution : int
        The image's side in pixels.
    ms : float
        Median time of a frame in milliseconds (render and readback), after a warm-up.
    interior_rmse, interior_max : float
        RMSE and largest error over interior pixels.
    silhouette_rmse : float
        RMSE over silhouette pixels.
    """

    renderer: str  # "gpu" or "cpu"
    shading: str
    subdivision: int
    triangles: int
    samples: int
    resolution: int
    ms: float
    interior_rmse: float
    interior_max: float
    silhouette_rmse: float


def camera(resolution: int) -> Camera:
    """The sweep's camera: from EYE towards the origin, z up, square.

    Parameters
    ----------
    resolution : int
        The image's side in pixels.

    Returns
    -------
    Camera

    Examples
    --------
    >>> camera(64).fx
    83.2
    """
    return Camera.look_at(
        EYE, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 1.3, 1.0, 1.0, resolution, resolution
    )


def sphere_scene(subdivision: int, resolution: int) -> Scene:
    """An icosphere with the exact sphere's normals at its vertices.

    The unit sphere at the origin with MATERIAL, one white point light at LIGHT, white
    ambient light and a black background.

    Parameters
    ----------
    subdivision : int
        The icosphere's subdivision (20 x 4^k triangles).
    resolution : int
        The image's side in pixels.

    Returns
    -------
    Scene

    Examples
    --------
    >>> sphere_scene(1, 16).n_faces
    80
    """
    v, f = icosphere(subdivision)
    mesh = Mesh(v, f, Material(**MATERIAL), normals=v)  # unit vertices: exact normals
    return Scene(
        mesh=mesh,
        camera=camera(resolution),
        lights=[PointLight(LIGHT)],
        Ia=(1.0, 1.0, 1.0),
        bC=(0.0, 0.0, 0.0),
    )


def ground_truth(resolution: int, block: int = 128) -> tuple[np.ndarray, ...]:
    """(M, N, 3) box-filtered exact image, (M, N) covered fraction, (M, N, 3) exact
    shading at the pixel centres and whether the centre's ray hits, float64, computed
    ``block`` pixel rows at a time.

    Parameters
    ----------
    resolution : int
        The image's side in pixels (M = N).
    block : int
        Pixel rows computed at a time (memory).

    Returns
    -------
    box : (M, N, 3) float64
        The mean of SUPER x SUPER sub-pixel rays' colours (0 where a ray misses).
    coverage : (M, N) float64
        The share of those rays that hit the sphere.
    centre : (M, N, 3) float64
        The colour at each pixel centre's ray (0 where it misses).
    hit : (M, N) bool
        The pixel centre's ray hits the sphere.

    Examples
    --------
    >>> box, coverage, centre, hit = ground_truth(8)
    >>> box.shape, coverage.shape, float(coverage.max()), bool(hit[4, 4])
    ((8, 8, 3), (8, 8), 1.0, True)
    """
    parts = [
        _truth_rows(resolution, r, min(r + block, resolution)) for r in range(0, resolution, block)
    ]
    box, coverage = (np.concatenate([p[k] for p in parts]) for k in (0, 1))
    points = [
        _rays(resolution, r, min(r + block, resolution), 1) for r in range(0, resolution, block)
    ]
    centre, hit = (np.concatenate([p[k] for p in points]) for k in (0, 1))
    return box, coverage, centre, hit


def _rays(resolution: int, r0: int, r1: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact colour (rows, cols, 3) and hit mask of n x n rays per pixel of rows r0..r1,
    at the centres of an n x n grid over each pixel (n = 1: the pixel centre)."""
    cam = camera(resolution)
    offsets = (np.arange(resolution * n) + 0.5) / n  # sub-sample centres, pixels
    rows_at = (np.arange(r0 * n, r1 * n) + 0.5) / n
    cols, rows = np.meshgrid(offsets, rows_at)
    d_cam = np.stack(
        [(cols - cam.cx) / cam.fx, -(rows - cam.cy) / cam.fy, np.ones_like(rows)], axis=-1
    )
    d = d_cam @ cam.rotation
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    C = cam.position
    b = d @ C
    disc = b * b - (C @ C - 1.0)
    hit = disc > 0
    t = -b - np.sqrt(np.where(hit, disc, 0.0))
    P = C + t[..., None] * d
    m = Material(**MATERIAL)
    color = lighting.phong_light(
        P,
        P,
        m.ka,
        m.kd,
        m.ks,
        Ia=np.ones(3),
        C=C,
        ncoeff=m.ncoeff,
        S=np.array([LIGHT]),
        I0=np.ones((1, 3)),
    )
    return np.where(hit[..., None], color, 0.0), hit


def _truth_rows(resolution: int, r0: int, r1: int) -> tuple[np.ndarray, np.ndarray]:
    color, hit = _rays(resolution, r0, r1, SUPER)
    n = r1 - r0
    box = color.reshape(n, SUPER, resolution, SUPER, 3).mean(axis=(1, 3))
    coverage = hit.reshape(n, SUPER, resolution, SUPER).mean(axis=(1, 3))
    return box, coverage


def regions(coverage: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interior (fully covered, with all 8 neighbours) and silhouette (partly covered,
    and their neighbours) pixel masks.

    Neighbours wrap around the image's edges (``numpy.roll``).

    Parameters
    ----------
    coverage : (M, N) float or bool
        The covered share of each pixel, from ``ground_truth``; given the pixel centres'
        hits instead, the interior is the point-sampled one.

    Returns
    -------
    interior, silhouette : (M, N) bool
    """
    full = coverage == 1.0
    part = (coverage > 0.0) & ~full
    interior = full.copy()
    band = part.copy()
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            interior &= np.roll(np.roll(full, dr, 0), dc, 1)
            band |= np.roll(np.roll(part, dr, 0), dc, 1)
    return interior, band


def _time(fn: Any, repeats: int) -> tuple[float, Any]:
    out = fn()  # warm: programs compiled, buffers uploaded
    samples = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        samples.append(time.perf_counter() - t)
    return statistics.median(samples) * 1e3, out


def sweep(
    subdivisions: list[int],
    resolutions: list[int],
    samples: list[int],
    shadings: tuple[str, ...] = ("flat", "gouraud", "phong", "budget"),
    cpu: bool = True,
    repeats: int = 5,
    progress: Any = None,
) -> list[Row]:
    """Every (shading, subdivision, samples, resolution) on the GPU, and samples = 1 on the
    CPU reference; returns the rows. Shading 'budget' is Phong with max_error = BUDGET:
    Gouraud on the triangles within it.

    Parameters
    ----------
    subdivisions : list of int
        Icosphere subdivisions.
    resolutions : list of int
        Image sides in pixels.
    samples : list of int
        MSAA sample counts; those above the GPU's maximum are left out.
    shadings : tuple of str
        Of ``"flat"``, ``"gouraud"``, ``"phong"``, ``"budget"``.
    cpu : bool
        Also time the CPU reference, one sample.
    repeats : int
        Timed renders per row after a warm-up (the CPU reference: half as many, at
        least 1); the median is taken.
    progress : callable, optional
        Called with each Row as it is measured.

    Returns
    -------
    list of Row
        By resolution, subdivision, shading, then renderer and samples.

    Raises
    ------
    GLContextError
        When no OpenGL context can be made.
    """
    from .backends import make_gl
    from .reference import render_reference

    rows: list[Row] = []
    with make_gl() as renderer:
        usable = [s for s in samples if s <= max(renderer.max_samples, 1)]
        for res in resolutions:
            truth, coverage, centre, hit = ground_truth(res)
            interior, band = regions(coverage)
            point_interior, _ = regions(hit)
            for k in subdivisions:
                scene = sphere_scene(k, res)
                tris = scene.n_faces
                for shading in shadings:
                    runs = [("gpu", s) for s in usable] + ([("cpu", 1)] if cpu else [])
                    for who, s in runs:
                        opts = (
                            make_options(samples=s, max_error=BUDGET)
                            if shading == "budget"
                            else make_options(shading=shading, samples=s)
                        )
                        if who == "gpu":
                            ms, image = _time(
                                lambda o=opts, sc=scene: renderer.render(sc, o), repeats
                            )
                        else:
                            ms, image = _time(
                                lambda o=opts, sc=scene: render_reference(sc, o),
                                max(1, repeats // 2),
                            )
                        color = image.color.astype(np.float64)
                        err = np.abs(color - truth)  # against the box filter
                        # one sample estimates the shading at the pixel centre
                        inner, where = (
                            (np.abs(color - centre), point_interior) if s == 1 else (err, interior)
                        )
                        row = Row(
                            who,
                            shading,
                            k,
                            tris,
                            s,
                            res,
                            ms,
                            float(np.sqrt((inner[where] ** 2).mean())),
                            float(inner[where].max()),
                            float(np.sqrt((err[band] ** 2).mean())),
                        )
                        rows.append(row)
                        if progress:
                            progress(row)
    return rows


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats in both time and error, by time.

    Parameters
    ----------
    points : list of (float, float)
        (time, error) pairs.

    Returns
    -------
    list of int
        The Pareto front, fastest first.

    Examples
    --------
    >>> pareto([(1.0, 5.0), (2.0, 1.0), (3.0, 2.0)])
    [0, 1]
    """
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], float("inf")
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def findings(rows: list[Row]) -> list[str]:
    """What the sweep says, in sentences, from the GPU rows.

    Per resolution: which Gouraud subdivision first matches each Phong one's interior
    RMSE (and at what cost), the best interior RMSE of each; where the error budget
    stands (``budget_findings``); and what the most samples do to the silhouette RMSE
    of Phong at the top subdivision.

    Parameters
    ----------
    rows : list of Row
        From ``sweep``.

    Returns
    -------
    list of str
    """
    out = []
    gpu = [r for r in rows if r.renderer == "gpu" and r.samples == 1]
    for res in sorted({r.resolution for r in gpu}):
        at = {(r.shading, r.subdivision): r for r in gpu if r.resolution == res}
        subs = sorted({k for _, k in at})
        pairs = []
        for j in subs:
            p = at.get(("phong", j))
            match = (
                next(
                    (
                        at["gouraud", k]
                        for k in subs
                        if ("gouraud", k) in at
                        and at["gouraud", k].interior_rmse <= p.interior_rmse
                    ),
                    None,
                )
                if p
                else None
            )
            if p and match:
                pairs.append(
                    f"Phong at subdivision {j} ({p.triangles} triangles, RMSE "
                    f"{p.interior_rmse:.1e}, {p.ms:.1f} ms) by subdivision {match.subdivision} "
                    f"({match.triangles // p.triangles}x the triangles, "
                    f"{match.ms / p.ms:.1f}x the time)"
                )
        if pairs:
            out.append(f"{res} x {res}: Gouraud matches " + "; ".join(pairs) + ".")
        phong = [at["phong", k] for k in subs if ("phong", k) in at]
        gouraud = [at["gouraud", k] for k in subs if ("gouraud", k) in at]
        if phong and gouraud:
            bp = min(phong, key=lambda r: r.interior_rmse)
            bg = min(gouraud, key=lambda r: r.interior_rmse)
            out.append(
                f"{res} x {res}: best interior RMSE in the sweep: Phong "
                f"{bp.interior_rmse:.1e} (subdivision {bp.subdivision}), Gouraud "
                f"{bg.interior_rmse:.1e} (subdivision {bg.subdivision})."
            )
    out += budget_findings(rows)
    ms_rows = [r for r in rows if r.renderer == "gpu" and r.shading == "phong"]
    top = max((r.subdivision for r in ms_rows), default=None)
    for res in sorted({r.resolution for r in ms_rows}):
        by_s = {r.samples: r for r in ms_rows if r.resolution == res and r.subdivision == top}
        if 1 in by_s and len(by_s) > 1:
            s = max(by_s)
            a, b = by_s[1], by_s[s]
            out.append(
                f"{res} x {res}, Phong, subdivision {top}: {s}x MSAA takes the silhouette RMSE "
                f"from {a.silhouette_rmse:.3f} to {b.silhouette_rmse:.3f} "
                f"({a.silhouette_rmse / b.silhouette_rmse:.1f}x lower) for {b.ms / a.ms:.2f}x "
                f"the time; interior RMSE {a.interior_rmse:.2e} -> {b.interior_rmse:.2e}."
            )
    return out


def budget_findings(rows: list[Row]) -> list[str]:
    """Where the error budget's front (time, interior RMSE; GPU, one sample) lies below
    both pure fronts: the budget rows that no Gouraud or Phong row beats in both.

    Parameters
    ----------
    rows : list of Row
        From ``sweep``.

    Returns
    -------
    list of str
        A sentence per resolution with both budget and pure rows.
    """
    out = []
    gpu = [r for r in rows if r.renderer == "gpu" and r.samples == 1]
    for res in sorted({r.resolution for r in gpu}):
        here = [r for r in gpu if r.resolution == res]
        pure = [r for r in here if r.shading in ("gouraud", "phong")]
        budget = [r for r in here if r.shading == "budget"]
        if not pure or not budget:
            continue
        ahead = [
            b
            for b in budget
            if not any(p.ms <= b.ms and p.interior_rmse <= b.interior_rmse for p in pure)
        ]
        if ahead:
            where = ", ".join(
                f"subdivision {b.subdivision} ({b.ms:.1f} ms, RMSE {b.interior_rmse:.1e})"
                for b in ahead
            )
            out.append(
                f"{res} x {res}: the error budget (max_error 1/255) is ahead of both pure "
                f"fronts at {where}."
            )
        else:
            out.append(f"{res} x {res}: the error budget is ahead of neither pure front.")
    return out


def write_outputs(rows: list[Row], out: Path) -> dict[str, Path]:
    """CSV, markdown table and the log-log plot (with the Pareto fronts) under ``out``.

    The plot needs matplotlib (the ``bench`` extra).

    Parameters
    ----------
    rows : list of Row
        From ``sweep``; at least one.
    out : pathlib.Path
        The folder, made when missing.

    Returns
    -------
    dict of str to pathlib.Path
        ``"csv"``, ``"md"`` (the table and the findings) and ``"png"``:
        ``speed_vs_error.*`` in ``out``.
    """
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "csv": out / "speed_vs_error.csv",
        "md": out / "speed_vs_error.md",
        "png": out / "speed_vs_error.png",
    }

    def write_csv(tmp: str) -> None:
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(asdict(rows[0])))
            w.writeheader()
            for r in rows:
                w.writerow(asdict(r))

    atomic_write(paths["csv"], write_csv)
    lines = [
        "| renderer | shading | subdivision | triangles | MSAA | resolution | ms | "
        "interior RMSE | interior max | silhouette RMSE |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.renderer} | {r.shading} | {r.subdivision} | {r.triangles} | "
            f"{r.samples} | {r.resolution} | {r.ms:.2f} | {r.interior_rmse:.3e} | "
            f"{r.interior_max:.3e} | {r.silhouette_rmse:.3e} |"
        )
    lines += ["", *[f"- {s}" for s in findings(rows)], ""]
    write_text(paths["md"], "\n".join(lines))
    _plot(rows, paths["png"])
    return paths


def _plot(rows: list[Row], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {
        "flat": "tab:gray",
        "gouraud": "tab:blue",
        "phong": "tab:orange",
        "budget": "tab:green",
    }
    markers = {1: "o", 2: "v", 4: "s", 8: "D", 16: "P"}
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for ax, key, title in (
        (axes[0], "interior_rmse", "interior RMSE"),
        (axes[1], "silhouette_rmse", "silhouette RMSE"),
    ):
        pts = [(r.ms, getattr(r, key)) for r in rows]
        for r, (x, y) in zip(rows, pts, strict=True):
            face = colors[r.shading] if r.renderer == "gpu" else "none"
            ax.scatter(
                x,
                y,
                s=12 + 6 * r.subdivision,
                marker=markers.get(r.samples, "o"),
                facecolors=face,
                edgecolors=colors[r.shading],
                linewidths=0.8,
                alpha=0.8,
            )
        front = pareto(pts)
        ax.step(
            [pts[i][0] for i in front],
            [pts[i][1] for i in front],
            where="post",
            color="black",
            linewidth=1.2,
            label="Pareto front",
        )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("ms per frame (render + readback)")
        ax.set_ylabel(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title(f"{title} against time")
    handles = [
        plt.Line2D([], [], color=c, marker="o", linestyle="", label=s) for s, c in colors.items()
    ]
    handles += [
        plt.Line2D([], [], color="k", marker=m, linestyle="", label=f"MSAA {s}")
        for s, m in markers.items()
        if any(r.samples == s for r in rows)
    ]
    handles += [
        plt.Line2D(
            [],
            [],
            color="k",
            marker="o",
            markerfacecolor="none",
            linestyle="",
            label="CPU reference",
        ),
        plt.Line2D([], [], color="black", label="Pareto front"),
    ]
    axes[1].legend(handles=handles, fontsize=8, loc="lower left")
    fig.suptitle("icospheres against the exact sphere; marker size grows with subdivision")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)


def main(args: Any) -> int:
    """`glshade bench`: run the sweep, print the table, write CSV, markdown and plot.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``subdivisions``, ``resolutions``, ``samples``,
        ``no_cpu``, ``repeats``, ``out``.

    Returns
    -------
    int
        The exit status, 0.

    Raises
    ------
    MissingExtraError
        Without matplotlib (the ``bench`` extra), before any work.
    GLContextError
        When no OpenGL context can be made.
    """
    require_extra("matplotlib", "bench", "glshade bench")  # before any work: the plot needs it

    def show(r: Row) -> None:
        print(
            f"{r.renderer:<4}{r.shading:<9}sub {r.subdivision}  {r.triangles:>7} tris  "
            f"MSAA {r.samples}  {r.resolution:>4}px  {r.ms:8.2f} ms  interior RMSE "
            f"{r.interior_rmse:.3e}  max {r.interior_max:.3e}  silhouette RMSE "
            f"{r.silhouette_rmse:.3e}",
            flush=True,
        )

    rows = sweep(
        args.subdivisions,
        args.resolutions,
        args.samples,
        cpu=not args.no_cpu,
        repeats=args.repeats,
        progress=show,
    )
    paths = write_outputs(rows, Path(args.out))
    for line in findings(rows):
        print(line)
    for p in paths.values():
        print(p)
    return 0
