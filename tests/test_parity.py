"""GPU against the CPU reference over the corpus (issue targets: float colour within 1e-4
and 8-bit within 1 LSB on pixels both cover, depth within 1e-5 relative, no coverage
mismatch), through glshade.testing.assert_parity."""

from __future__ import annotations

import importlib.util
import itertools

import numpy as np
import pytest

import glshade
from glshade.testing import assert_parity

from .corpus import corpus

SCENES = corpus()
SHADINGS = ("flat", "gouraud", "phong")
TERMS = ("ambient", "diffuse", "specular", "all")
PRESETS = ("standard", "seed-approx")


@pytest.mark.parametrize("name", list(SCENES))
@pytest.mark.parametrize("shading", SHADINGS)
def test_parity_over_the_corpus(renderer, name, shading):
    scene = SCENES[name]
    for terms, preset in itertools.product(TERMS, PRESETS):
        c = assert_parity(scene, renderer=renderer, shading=shading, terms=terms, preset=preset)
        assert c.coverage_mismatch == 0, (name, terms, preset)
        assert c.covered > 100


@pytest.mark.parametrize("attenuation", [("inverse_square", None), ("quadratic", (1, 0.3, 0.05))])
@pytest.mark.parametrize("reflection", ["phong", "blinn"])
def test_parity_with_attenuation_and_blinn(renderer, attenuation, reflection):
    mode, coeffs = attenuation
    for name in ("icosphere4", "torus"):
        for shading in SHADINGS:
            assert_parity(
                SCENES[name],
                renderer=renderer,
                shading=shading,
                attenuation=mode,
                attenuation_coeffs=coeffs,
                reflection=reflection,
            )


@pytest.mark.parametrize(
    "combo",
    [dict(interpolation="screen"), dict(visibility="painter"), dict(lighting_point="centroid")],
)
def test_parity_of_each_seed_choice_alone(renderer, combo):
    for name in ("icosphere2", "soup", "near_plane"):
        for shading in ("gouraud", "phong"):
            assert_parity(SCENES[name], renderer=renderer, shading=shading, **combo)


def test_parity_on_the_seed_duck(renderer, duck):
    small = duck.replace(camera=duck.camera.with_resolution(300, 300))
    for shading, terms, preset in itertools.product(SHADINGS, TERMS, PRESETS):
        assert_parity(small, renderer=renderer, shading=shading, terms=terms, preset=preset)


@pytest.mark.parametrize("preset", PRESETS)
def test_parity_on_the_full_size_duck(renderer, duck, preset):
    c = assert_parity(duck, renderer=renderer, shading="phong", preset=preset)
    assert c.coverage_mismatch == 0
    assert c.outliers <= 3  # measured: 2 (seed-approx), 1 (standard) of 195,146 pixels
    if importlib.util.find_spec("skimage") is None:  # the base install (.ci/run)
        assert c.ssim is None
    else:
        assert c.ssim is not None and c.ssim > 0.9999


def test_the_reference_returns_the_same_result_type(duck):
    image = glshade.render_reference(duck.replace(camera=duck.camera.with_resolution(60, 60)))
    assert image.color.dtype == np.float32 and image.color.shape == (60, 60, 3)
    assert image.mask.dtype == bool and image.depth.dtype == np.float32
    assert image.info["backend"] == "reference"


def test_assert_parity_fails_when_the_renderers_disagree(renderer):
    scene = SCENES["icosphere2"]
    brighter = scene.replace(Ia=scene.Ia * 1.01)

    class Skewed:
        def render(self, s, **kw):
            return renderer.render(brighter, **kw)

    with pytest.raises(AssertionError, match="colour differs by more than"):
        assert_parity(scene, renderer=Skewed(), terms="ambient")


def test_the_reference_refuses_multisampling():
    with pytest.raises(ValueError, match="samples"):
        glshade.render_reference(SCENES["demo"], samples=4)
