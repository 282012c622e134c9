"""The errors of SPEC sections 15 and 16, as docs/spec.md and docs/cameras.md state them.

Orthographic camera: a ball's image size (rows and columns of its mask) at distances from
3 to 1e4 of its radius; its masks against pyrender's own render of an OrthographicCamera;
the largest colour difference between the GPU and the CPU reference in each shading under
each light type.

Lens distortion: for a ball imaged by an OpenCV camera with distortion coefficients, the
distance from ``cv2.projectPoints`` of its silhouette vertices (normals within 20 degrees
of perpendicular to the ray) to the nearest covered pixel, on both renderers, with and
without the coefficients; the inverse's residual over the pixel map; GPU against the
reference.

    python scripts/measure_cameras.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

import glshade
from glshade.camera import distort
from glshade.distortion import distortion_map
from glshade.reference.render import render_reference

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the same scenes
from tests.test_camera_models import (  # noqa: E402
    DIST,
    K_CV,
    LIGHTS,
    T_CV,
    ball_scene,
    distance_to_mask,
    distorted_scene,
    pyrender_masks,
    pyrender_orthographic_scene,
    silhouette_vertices,
)


def orthographic(renderer: glshade.Renderer) -> None:
    print("orthographic camera (SPEC section 15), GPU:", renderer.platform)
    for distance in (3.0, 10.0, 100.0, 1e4):
        camera = glshade.Camera.orthographic(
            [0, -distance, 0], [0, 0, 0], [0, 0, 1], 3.0, 4.0, 60, 80
        )
        mask = renderer.render(ball_scene(camera)).mask
        rows, cols = np.nonzero(mask)
        print(
            f"  ball of diameter 40 px at distance {distance:g}: "
            f"{np.ptp(rows) + 1} x {np.ptp(cols) + 1} px, {mask.sum()} covered"
        )
    ps, nodes = pyrender_orthographic_scene()
    for name, (theirs, mine) in pyrender_masks(renderer, ps, nodes, 90, 120).items():
        iou = (mine & theirs).sum() / (mine | theirs).sum()
        print(
            f"  pyrender's OrthographicCamera, the {name}'s mask: IoU {iou:.4f}, "
            f"{(mine != theirs).sum()} of {theirs.sum()} pixels differ"
        )
    camera = glshade.Camera.orthographic([1, -6, 2], [0, 0, 0], [0, 0, 1], 3.0, 4.0, 48, 64)
    for light in sorted(LIGHTS):
        scene = ball_scene(camera, light)
        for shading in ("flat", "gouraud", "phong"):
            a, b = renderer.render(scene, shading=shading), render_reference(scene, shading=shading)
            both = a.mask & b.mask
            diff = np.abs(a.color - b.color)[both].max()
            depth = (np.abs(a.depth - b.depth)[both] / b.depth[both]).max()
            print(
                f"  {light:5s} {shading:7s}: colour max |GPU - reference| {diff:.2e}, depth "
                f"{depth:.1e} relative, coverage mismatches {(a.mask != b.mask).sum()}"
            )


def distortion(renderer: glshade.Renderer) -> None:
    print("lens distortion (SPEC section 16): dist =", DIST.tolist())
    scene = distorted_scene()
    dmap = distortion_map(scene.camera)
    cx, cy = scene.camera.cx - 0.5, scene.camera.cy - 0.5
    x = (dmap.col - (dmap.camera.cx - 0.5)) / scene.camera.fx
    y = (dmap.row - (dmap.camera.cy - 0.5)) / scene.camera.fy
    xd, yd = distort(x, y, scene.camera.dist)
    v, u = np.mgrid[0 : scene.camera.rows, 0 : scene.camera.cols]
    residual = np.hypot(xd * scene.camera.fx + cx - u, yd * scene.camera.fy + cy - v)
    print(
        f"  map: {dmap.valid.sum()} pixel centres, undistorted render "
        f"{dmap.camera.rows} x {dmap.camera.cols} for {scene.camera.rows} x "
        f"{scene.camera.cols}; inverse's residual max {residual[dmap.valid].max():.1e} px"
    )
    points = silhouette_vertices()
    uv = cv2.projectPoints(points, np.zeros(3), T_CV, K_CV, DIST)[0].reshape(-1, 2)
    plain = cv2.projectPoints(points, np.zeros(3), T_CV, K_CV, None)[0].reshape(-1, 2)
    images = {"GPU": renderer.render(scene), "reference": render_reference(scene)}
    for name, image in images.items():
        for label, at in (("with dist", uv), ("without", plain)):
            d = distance_to_mask(image.mask, at)
            print(
                f"  {name:9s} cv2.projectPoints {label:9s}: {len(d)} silhouette vertices, "
                f"{100 * np.mean(d <= 0.5):.1f}% within 0.5 px of the mask, max {d.max():.2f} px"
            )
    a, b = images["GPU"], images["reference"]
    both = a.mask & b.mask
    print(
        f"  GPU against reference: colour max {np.abs(a.color - b.color)[both].max():.2e}, "
        f"coverage mismatches {(a.mask != b.mask).sum()} of {both.sum()} covered"
    )


def main() -> None:
    with glshade.Renderer() as renderer:
        orthographic(renderer)
        distortion(renderer)


if __name__ == "__main__":
    main()
