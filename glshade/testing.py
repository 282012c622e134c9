"""Shader-vs-CPU parity assertions for users' own tests.

from glshade.testing import assert_parity

def test_my_scene():
    assert_parity(my_scene, shading="phong", terms="all")
"""

from __future__ import annotations

from typing import Any

from .compare import Comparison, compare
from .scene import Scene

TOL = 1e-4  # float colour, on pixels both renderers cover
LSB = 1  # 8-bit colour
DEPTH_RTOL = 1e-5
SHARE = 1e-4  # coverage mismatches, and pixels past TOL, as a share of covered pixels


def assert_parity(
    scene: Scene,
    *,
    tol: float = TOL,
    lsb: int = LSB,
    depth_rtol: float = DEPTH_RTOL,
    share: float = SHARE,
    renderer: Any = None,
    **options: Any,
) -> Comparison:
    """Render ``scene`` on the GPU and with the CPU reference and assert they agree.

    Coverage may differ, and colours may exceed ``tol`` (and ``lsb``), on at most
    ``share`` of the covered pixels: where the GPU's float32 vertex transform snaps a
    vertex to another 1/256-pixel cell than float64 does, another triangle can win a
    pixel. Everywhere else: colour within ``tol``, 8-bit within ``lsb``, depth within
    ``depth_rtol``. Returns the Comparison.
    """
    from . import render as gpu_render
    from .reference import render_reference

    gl = renderer.render(scene, **options) if renderer is not None else gpu_render(scene, **options)
    cpu = render_reference(scene, **options)
    c = compare(gl, cpu, tol=tol)
    allowed = int(share * c.covered)
    both = gl.mask & cpu.mask
    d = abs(gl.color.astype("f8") - cpu.color.astype("f8")).max(axis=2)
    good = both & (d <= tol)  # pixels where the same triangle won
    lsb_diff = abs(gl.to_uint8().astype(int) - cpu.to_uint8().astype(int)).max(axis=2)
    rel = abs(gl.depth.astype("f8") - cpu.depth) / cpu.depth.clip(min=1e-30)
    problems = []
    if c.coverage_mismatch > allowed:
        problems.append(f"{c.coverage_mismatch} coverage mismatches (allowed {allowed})")
    if c.outliers > allowed:
        problems.append(f"{c.outliers} pixels differ by more than {tol:g} (allowed {allowed})")
    if (lsb_diff[both] > lsb).sum() > allowed:
        problems.append(f"{int((lsb_diff[both] > lsb).sum())} pixels beyond {lsb} LSB")
    if good.any() and rel[good].max() > depth_rtol:
        problems.append(f"depth differs by {rel[good].max():.3g} relative (tol {depth_rtol:g})")
    if problems:
        raise AssertionError(
            "GPU and CPU reference disagree: " + "; ".join(problems) + "\n" + c.table()
        )
    return c
