"""The error budget's split only where the renderer's cost model (COSTS, measured per
machine by scripts/measure_costs.py) says it pays; plain Phong otherwise, bit for bit,
and ``Image.info["budget"]`` says which."""

from __future__ import annotations

import numpy as np
import pytest

from glshade.gl.renderer import COSTS, SPLIT_ALWAYS, costs_for

BUDGET = 1 / 255


@pytest.fixture
def small_duck(duck):
    return duck.replace(camera=duck.camera.with_resolution(256, 256))


@pytest.fixture
def own_costs(renderer):
    """The renderer's cost table, restored after the test."""
    costs = renderer.costs
    yield costs
    renderer.costs = costs


def test_on_llvmpipe_a_small_duck_is_plain_phong_bit_for_bit(renderer, small_duck, own_costs):
    assert costs_for(renderer.limits()["renderer"]) is own_costs
    phong = renderer.render(small_duck)
    for _ in range(2):  # the first frame knows no share kept Gouraud yet: the most
        image = renderer.render(small_duck, max_error=BUDGET)
        assert image.info["budget"] == "phong" and "split" not in image.info
        for name in ("color", "depth", "mask"):
            assert np.array_equal(getattr(image, name), getattr(phong, name)), name
    assert image.info["options"].max_error == BUDGET  # what was asked is reported


def test_the_split_runs_where_the_model_says_it_pays(renderer, small_duck, own_costs):
    renderer.costs = {**own_costs, **SPLIT_ALWAYS}
    image = renderer.render(small_duck, max_error=BUDGET)
    assert image.info["budget"] == "split" and image.info["split"]["triangles_gouraud"] > 0
    # Phong's fragments made dear: the same saving now outweighs the estimate
    renderer.costs = {**own_costs, "fragment": 1e7}
    assert renderer.render(small_duck, max_error=BUDGET).info["budget"] == "split"
    # and the estimate made dear: plain Phong
    renderer.costs = {**own_costs, "estimate_base": 1e12}
    assert renderer.render(small_duck, max_error=BUDGET).info["budget"] == "phong"


def test_every_cost_table_holds_the_budget_entries():
    """llvmpipe's are measured; an unmeasured renderer (a GPU) splits as before."""
    for name, table in COSTS.items():
        assert set(SPLIT_ALWAYS) <= set(table), name
    assert all(COSTS["llvmpipe"][k] > 0 for k in SPLIT_ALWAYS)
    assert costs_for("NVIDIA H100/PCIe/SSE2") is COSTS["default"]
    assert all(COSTS["default"][k] == 0 for k in SPLIT_ALWAYS)
    assert COSTS["default"]["fragment"] == COSTS["llvmpipe"]["fragment"]  # the pre-pass's
