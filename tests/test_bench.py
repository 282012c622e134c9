"""`glshade bench`: the speed-against-error sweep on a small grid."""

from __future__ import annotations

import csv

import numpy as np

from glshade.bench import ground_truth, pareto, regions, sweep
from glshade.cli import main


def test_ground_truth_regions():
    truth, coverage, centre, hit = ground_truth(64)
    interior, band = regions(coverage)
    assert interior.sum() > 500 and band.sum() > 50 and not (interior & band).any()
    point_interior, _ = regions(hit)  # the centres' own interior: a little larger
    assert (interior & ~point_interior).sum() == 0 and point_interior.sum() > interior.sum()
    assert hit[point_interior].all() and (coverage[hit] > 0).all()
    assert truth[~(coverage > 0)].max() == 0.0  # background is black
    assert centre[~(coverage > 0)].max() == 0.0


def test_one_sample_renders_are_measured_at_the_pixel_centre():
    # a fine one-sample Phong render estimates the shading at the pixel centre: against
    # the box filter its interior error is the filter's, several times larger
    from glshade.bench import sphere_scene
    from glshade.reference import render_reference

    truth, coverage, centre, hit = ground_truth(96)
    interior, _ = regions(hit)
    image = render_reference(sphere_scene(6, 96)).color.astype(float)
    at_centre = np.abs(image - centre)[interior]
    boxed = np.abs(image - truth)[interior]
    assert at_centre.max() < 0.25 * boxed.max()
    rows = sweep([6], [96], [1], shadings=("phong",), cpu=True, repeats=1)
    gpu, cpu = rows
    # RMSE over every channel of the point-sampled interior, max over channels
    assert cpu.interior_rmse == float(np.sqrt((at_centre**2).mean()))
    assert cpu.interior_max == float(at_centre.max())
    assert abs(gpu.interior_max - at_centre.max()) < 2e-4


def test_sweep_orders_the_shadings_as_expected():
    rows = sweep([1, 2, 3, 4], [96], [1, 4], cpu=True, repeats=1)
    at = {(r.renderer, r.shading, r.subdivision, r.samples): r for r in rows}
    for k in (2, 3, 4):
        assert at["gpu", "phong", k, 1].interior_rmse < at["gpu", "gouraud", k, 1].interior_rmse
        assert at["gpu", "gouraud", k, 1].interior_rmse < at["gpu", "flat", k, 1].interior_rmse
    for k in (2, 3, 4):  # the budget lies between Gouraud and Phong
        budget = at["gpu", "budget", k, 1].interior_rmse
        assert at["gpu", "phong", k, 1].interior_rmse <= budget * 1.0001
        assert budget <= at["gpu", "gouraud", k, 1].interior_rmse
    phong = [at["gpu", "phong", k, 1].interior_rmse for k in (1, 2, 3, 4)]
    assert phong == sorted(phong, reverse=True)  # finer meshes, smaller error
    assert at["gpu", "phong", 4, 4].silhouette_rmse < 0.7 * at["gpu", "phong", 4, 1].silhouette_rmse
    # the CPU reference computes the same image as the GPU, so the same error
    ref, gpu = at["cpu", "phong", 4, 1], at["gpu", "phong", 4, 1]
    assert abs(ref.interior_rmse - gpu.interior_rmse) < 1e-5


def test_pareto_front():
    pts = [(1.0, 5.0), (2.0, 3.0), (3.0, 4.0), (4.0, 1.0), (0.5, 9.0)]
    assert pareto(pts) == [4, 0, 1, 3]


def test_cli_writes_csv_table_and_plot(tmp_path, capsys):
    assert (
        main(
            [
                "bench",
                "--subdivisions",
                "1",
                "3",
                "--resolutions",
                "48",
                "--samples",
                "1",
                "--repeats",
                "1",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    rows = list(csv.DictReader(open(tmp_path / "speed_vs_error.csv")))
    assert len(rows) == 2 * 4 * 2  # subdivisions x shadings (with the budget) x (GPU, CPU)
    assert "| gpu | phong |" in (tmp_path / "speed_vs_error.md").read_text()
    assert (tmp_path / "speed_vs_error.png").stat().st_size > 10_000
    assert "best interior RMSE in the sweep" in capsys.readouterr().out
