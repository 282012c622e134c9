"""Shader-vs-CPU parity assertions for users' own tests.

from glshade.testing import assert_parity, assert_shader_parity

def test_my_scene():
    assert_parity(my_scene, shading="phong", terms="all")

def test_my_specular():  # my GLSL specular_light against glshade.lighting's, every case
    assert_shader_parity("my_lighting.glsl", functions=["specular_light"])
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .compare import Comparison, compare
from .scene import Scene

if TYPE_CHECKING:
    from pathlib import Path

    from .check import CheckResult, Tolerance
    from .model import ShadingModel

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

    On every pixel both cover: colour within ``tol``, 8-bit within ``lsb``, depth within
    ``depth_rtol`` relative, and coverage the same, except on *ambiguous* pixels (an edge
    within 1.5/256 pixel of the centre, see ``glshade.reference.ambiguous_pixels``), where
    the GPU's float32 vertex transform may snap a vertex to another sub-pixel cell than
    float64 does and so hand the pixel to another triangle. Coverage mismatches must also
    stay within ``share`` of the covered pixels.

    Parameters
    ----------
    scene : Scene
        The scene to render.
    tol : float
        Largest float colour difference on [0, 1].
    lsb : int
        Largest 8-bit colour difference.
    depth_rtol : float
        Largest relative camera-space depth difference.
    share : float
        Largest share of covered pixels whose coverage may differ.
    renderer : Renderer, optional
        The GPU renderer to use (default: ``glshade.render``'s shared one).
    **options
        RenderOptions fields, as for ``glshade.render``.

    Returns
    -------
    Comparison
        The comparison of the two renders.

    Raises
    ------
    AssertionError
        Naming each check that failed, with the comparison table.
    """
    from .backends import shared_backend
    from .reference import ambiguous_pixels, as_rendered, render_reference

    gl = (
        renderer.render(scene, **options)
        if renderer is not None
        else shared_backend("gl").render(scene, **options)
    )
    cpu = render_reference(scene, **{**options, **as_rendered(gl)})
    c = compare(gl, cpu, tol=tol)
    ambiguous = ambiguous_pixels(scene, **options)
    both = gl.mask & cpu.mask
    d = np.abs(gl.color.astype(np.float64) - cpu.color.astype(np.float64)).max(axis=2)
    lsb_diff = np.abs(gl.to_uint8().astype(int) - cpu.to_uint8().astype(int)).max(axis=2)
    rel = np.abs(gl.depth.astype(np.float64) - cpu.depth) / np.maximum(cpu.depth, 1e-30)
    checks = {
        "coverage differs": gl.mask != cpu.mask,
        f"colour differs by more than {tol:g}": both & (d > tol),
        f"8-bit colour differs by more than {lsb} LSB": both & (lsb_diff > lsb),
        f"depth differs by more than {depth_rtol:g} relative": both & (rel > depth_rtol),
    }
    problems = [
        f"{what} at {int((bad & ~ambiguous).sum())} unambiguous pixels"
        for what, bad in checks.items()
        if (bad & ~ambiguous).any()
    ]
    if c.coverage_mismatch > share * c.covered:
        problems.append(
            f"{c.coverage_mismatch} coverage mismatches exceed {share:.2%} of "
            f"{c.covered} covered pixels"
        )
    if problems:
        raise AssertionError(
            "GPU and CPU reference disagree: " + "; ".join(problems) + "\n" + c.table()
        )
    return c


def check_shader(
    glsl: str | Path | ShadingModel,
    *,
    functions: list[str] | None = None,
    numpy: dict[str, Any] | None = None,
    report: str | Path | None = None,
    tolerance: Tolerance | None = None,
    renderer: Any = None,
) -> CheckResult:
    """Check a GLSL lighting file (or a ShadingModel) against its NumPy functions (default
    glshade.lighting) over the corpus of glshade.check; see CheckResult.summary().

    Parameters
    ----------
    glsl : str, pathlib.Path or ShadingModel
        A GLSL file with lighting.glsl's signatures (all functions or some), or a model.
    functions : list of str, optional
        Which of the file's functions replace glshade's (default: every one it defines);
        ignored for a ShadingModel.
    numpy : dict of str to callable, optional
        NumPy functions the GLSL must match, replacing glshade.lighting's of the same
        name; ignored for a ShadingModel.
    report : str or pathlib.Path, optional
        A folder for the HTML report (images, heat-maps, index.html).
    tolerance : Tolerance, optional
        Default ``Tolerance()``.
    renderer : Renderer, optional
        The GPU renderer to use (default: a new one, released at the end).

    Returns
    -------
    CheckResult
        ``passed`` says whether every case passed; a compile error is a result too.

    Raises
    ------
    ValueError
        No such file; a function or NumPy name that is not a lighting function, or
        functions the GLSL does not define.
    GLContextError
        With no ``renderer``, when no OpenGL context can be made.
    """
    from .check import run_check
    from .model import ShadingModel

    model = (
        glsl if isinstance(glsl, ShadingModel) else ShadingModel.from_file(glsl, functions, numpy)
    )
    return run_check(model, renderer=renderer, tolerance=tolerance, report=report)


def assert_shader_parity(glsl: str | Path | ShadingModel, **kwargs: Any) -> CheckResult:
    """check_shader(...), raising AssertionError with the case table when a case fails.

    Parameters
    ----------
    glsl : str, pathlib.Path or ShadingModel
        As for ``check_shader``.
    **kwargs
        ``check_shader``'s keywords: functions, numpy, report, tolerance, renderer.

    Returns
    -------
    CheckResult
        Of a check that passed.

    Raises
    ------
    AssertionError
        A case failed, or the GLSL did not compile; the message is the result's summary.
    ValueError, GLContextError
        As ``check_shader``.
    """
    result = check_shader(glsl, **kwargs)
    if not result.passed:
        raise AssertionError(result.summary())
    return result
