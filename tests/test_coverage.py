"""SPEC section 7: the reference covers exactly the pixels the GL rasteriser covers."""

from __future__ import annotations

import numpy as np
import pytest

import glshade
from glshade.reference import ambiguous_pixels
from glshade.reference.probe import id_scene, jittered_grid, triangle_ids


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_every_pixel_goes_to_the_same_triangle(renderer, seed):
    p, faces = jittered_grid(seed)
    scene = id_scene(p, faces)
    gl = triangle_ids(renderer.render(scene, shading="flat", terms="ambient"))
    cpu = triangle_ids(glshade.render_reference(scene, shading="flat", terms="ambient"))
    assert (gl >= 0).all(), "the grid covers the image; a pixel with no triangle is a gap"
    bad = gl != cpu
    # measured over 12 seeds: one pixel, in an image corner, where a triangle crossing
    # the image border has an edge 0.1/256 pixel from the centre; inside, none
    assert bad.sum() <= 1
    inside = np.all((p[faces] >= 0) & (p[faces] <= 64), axis=(1, 2))
    assert not inside[gl[bad]].any() and not inside[cpu[bad]].any()
    assert not (bad & ~ambiguous_pixels(scene, shading="flat")).any()


def test_edges_through_pixel_centres_follow_the_bottom_left_rule(renderer):
    # a square of two triangles with its sides and diagonal through pixel centres: the
    # centres on its left and bottom sides are in, those on its top and right sides out
    p = np.array([[8.5, 8.5], [40.5, 8.5], [40.5, 40.5], [8.5, 40.5]])
    scene = id_scene(p, np.array([[0, 1, 2], [0, 2, 3]]))
    ids = triangle_ids(renderer.render(scene, shading="flat", terms="ambient"))
    cpu = triangle_ids(glshade.render_reference(scene, shading="flat", terms="ambient"))
    np.testing.assert_array_equal(ids, cpu)
    assert ids[8, 20] == -1 and ids[40, 20] == 1  # top side out, bottom side in
    assert ids[20, 8] == 1 and ids[20, 40] == -1  # left side in, right side out
    assert ids[20, 20] == 0 and ids[21, 20] == 1  # the diagonal is the left edge of 0


def test_ambiguous_pixels_are_those_near_an_edge():
    p = np.array([[8.5, 8.5], [40.5, 8.5], [40.5, 40.5], [8.5, 40.5]])
    amb = ambiguous_pixels(id_scene(p, np.array([[0, 1, 2], [0, 2, 3]])), shading="flat")
    assert amb[8, 20] and amb[20, 8] and amb[20, 20]  # centres on the sides and diagonal
    assert not amb[15, 30] and not amb[2, 2]  # inside one triangle; outside both
