"""Geometry against pyrender, an independent renderer on the same EGL: the same mesh and
camera give coverage masks that differ only on silhouette pixels, and the same depth."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))

from pyrender_peer import PyrenderPeer, pyrender_scene  # noqa: E402

import glshade  # noqa: E402
from glshade.compose import default_lights, framing_camera  # noqa: E402
from glshade.demo import icosphere, torus


def silhouette(mask: np.ndarray) -> np.ndarray:
    """Pixels of either side of the mask's boundary (4-neighbourhood)."""
    edge = np.zeros_like(mask)
    for axis in (0, 1):
        d = mask != np.roll(mask, 1, axis=axis)
        edge |= d | np.roll(d, -1, axis=axis)
    return edge


def scenes():
    out = {}
    v, f = torus(n_major=40, n_minor=20)
    for name, (vv, ff) in {"torus": (v, f), "icosphere": icosphere(4)}.items():
        mesh = glshade.Mesh(vv, ff)
        camera = framing_camera(mesh, 160, 200, direction=[0.4, -1.0, 0.7])
        out[name] = glshade.Scene(mesh=mesh, camera=camera, lights=default_lights(camera, mesh))
    return out


@pytest.fixture(scope="module")
def peer():
    p = PyrenderPeer(multisample=False)
    yield p
    p.release()


@pytest.mark.parametrize("name", ["torus", "icosphere"])
def test_masks_and_depth_agree_with_pyrender(renderer, peer, name):
    scene = scenes()[name]
    rows, cols = scene.camera.rows, scene.camera.cols
    ps, near, far = pyrender_scene(scene)
    _, depth = peer.render(ps, rows, cols)
    renderer.make_current()
    ours = renderer.render(scene)
    theirs = depth > 0
    border = silhouette(ours.mask) | silhouette(theirs)
    mismatch = ours.mask != theirs
    assert theirs.sum() > 2000
    assert not (mismatch & ~border).any(), "a mismatch away from the silhouette"
    assert mismatch.sum() <= 0.001 * silhouette(ours.mask).sum()
    both = ours.mask & theirs & ~border
    rel = np.abs(ours.depth[both] - depth[both]) / depth[both]
    assert rel.max() <= 1e-4, rel.max()
