"""The parity check of users' shaders (SPEC section 12): a corpus of SPEC section 5's hard
cases in flat, Gouraud and Phong, each a small scene rendered by the user's GLSL and by
the NumPy reference, compared case by case.

A case passes when every pixel both cover is within the tolerances (named as piglit's
``probe`` and Khronos CTS's image compares name theirs):

- ``absolute``: float colour, per channel (piglit's ``probe`` tolerance);
- ``lsb``: 8-bit colour, per channel (CTS's integer threshold compare);
- ``pixel_budget``: pixels allowed past either, per case (CTS's fuzzy error count);
- ``edge``: a silhouette pixel passes when the reference's 3 x 3 neighbourhood holds its
  colour, and coverage may differ on silhouettes (the autograders' edge allowance).

Every light type of SPEC section 13 is checked on its own: the ``sun_*`` cases hold one
directional light, the ``spot_*`` cases one spot light, the others point lights only
(``LIGHT_TYPES``); a report names the light type whose cases fail.

When a case fails, the check renders the reference again with each known mistake
(glshade.mistakes) and names the one the submission matches best, with its hint.
"""

from __future__ import annotations

import dataclasses
import html
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .compare import heatmap
from .image import Image, to_uint8, write_png, write_text
from .model import TERM_FUNCTIONS, ShadingModel
from .scene import (
    SHADINGS,
    Camera,
    DirectionalLight,
    Material,
    Mesh,
    Object,
    PointLight,
    RenderOptions,
    Scene,
    SpotLight,
    make_options,
)

__all__ = [
    "CASES",
    "LIGHT_TYPES",
    "SHADINGS",
    "Tolerance",
    "CaseResult",
    "CheckResult",
    "light_type",
    "precision_hint",
    "run_check",
]

SIZE = 40  # pixels a side: the corpus is small scenes


@dataclass(frozen=True)
class Tolerance:
    """The tolerances a case passes within, named as piglit and CTS name theirs.

    See the module's table.

    Parameters
    ----------
    absolute : float
        Float colour difference allowed per channel (piglit's ``probe`` tolerance).
    lsb : int
        8-bit colour difference allowed per channel (CTS's integer threshold compare).
    pixel_budget : int
        Pixels allowed past either, coverage mismatches included, per case (CTS's fuzzy
        error count).
    edge : bool
        The edge allowance: a silhouette pixel passes when the reference's 3 x 3
        neighbourhood holds its colour, and coverage may differ on silhouettes.

    Examples
    --------
    >>> Tolerance(lsb=2).table()
    'absolute 0.0001, lsb 2, pixel budget 0, edge allowance 3 x 3'
    """

    absolute: float = 1e-4  # glshade's own shaders: at most 3.4e-6 off (measured)
    lsb: int = 1
    pixel_budget: int = 0
    edge: bool = True

    def table(self) -> str:
        """The tolerances on one line, as the report prints them.

        Returns
        -------
        str
        """
        return (
            f"absolute {self.absolute:g}, lsb {self.lsb}, pixel budget {self.pixel_budget}, "
            f"edge allowance {'3 x 3' if self.edge else 'none'}"
        )


def _grid(n: int = 8, extent: float = 1.0, bowl: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A (n+1) x (n+1) grid over [-extent, extent]^2, z = bowl (x^2 + y^2)."""
    t = np.linspace(-extent, extent, n + 1)
    x, y = np.meshgrid(t, t, indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), bowl * (x.ravel() ** 2 + y.ravel() ** 2)], 1)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    f = np.concatenate([np.stack([a, a + n + 1, a + n + 2], 1), np.stack([a, a + n + 2, a + 1], 1)])
    return v, f


def _camera(C: Any, K: Any = (0.0, 0.0, 0.0), up: Any = (0.0, 0.0, 1.0), **kw: Any) -> Camera:
    return Camera.look_at(C, K, up, 1.0, 1.0, 1.0, SIZE, SIZE, **kw)


MATERIAL = Material((0.2, 0.15, 0.1), (0.6, 0.5, 0.4), (0.8, 0.8, 0.8), 16.0)
ABOVE = (0.0, -2.2, 1.6)  # camera above the quad
BACKGROUND = (0.45, 0.5, 0.55)


Light = PointLight | DirectionalLight | SpotLight


def _quad(lights: Sequence[Light], ncoeff: float = 16.0, **kw: Any) -> Scene:
    v, f = _grid()
    m = Material(MATERIAL.ka, MATERIAL.kd, MATERIAL.ks, ncoeff)
    return Scene(
        Mesh(v, f, m, kw.pop("normals", None)), _camera(ABOVE), list(lights), Ia=0.4, bC=BACKGROUND
    )


def _mirror(ncoeff: float) -> Scene:
    """The quad with the light at the camera's mirror image: the highlight in the middle."""
    return _quad([PointLight((0.0, 2.2, 1.6))], ncoeff)


def _sphere(lights: Sequence[Light] | None = None, subdivisions: int = 1) -> Scene:
    from .demo import icosphere

    v, f = icosphere(subdivisions)
    c = 0.5 + 0.4 * v
    material = Material(0.3 * c, 0.6 * c, 0.8 * np.ones_like(c), 20.0)
    if lights is None:
        lights = [PointLight((-2.0, -3.0, 2.5))]
    return Scene(
        Mesh(v, f, material), _camera((0.4, -3.2, 1.2)), list(lights), Ia=0.3, bC=BACKGROUND
    )


def _half_zero_normals() -> Scene:
    v, f = _grid()
    normals = np.where((v[:, 0] < 0)[:, None], 0.0, [0.0, 0.0, 1.0])
    return _quad([PointLight((0.5, -0.5, 1.5))], normals=normals)


def _light_on_surface() -> Scene:
    v, f = _grid(bowl=0.4)
    return Scene(
        Mesh(v, f, MATERIAL), _camera(ABOVE), [PointLight(v[len(v) // 2])], Ia=0.4, bC=BACKGROUND
    )  # the light at the bowl's lowest vertex: d = 0 there


def _camera_on_surface() -> Scene:
    """The camera at a vertex of a bowl, looking across it (a surface through the camera
    projects to a line, so the vertex's own triangles cover no pixel)."""
    v, f = _grid(bowl=0.4)
    C = v[4]  # the middle of one rim
    camera = Camera.look_at(C, (0.0, 0.3, 0.2), (0, 0, 1), 1.0, 1.2, 1.2, SIZE, SIZE, near=0.01)
    return Scene(Mesh(v, f, MATERIAL), camera, [PointLight((0.0, 0.0, 1.5))], Ia=0.4, bC=BACKGROUND)


def _ball_over_quad(lights: Sequence[Light]) -> Scene:
    """A ball standing over the quad, one mesh: the light's shadow of it on the quad, and
    the ball's own dark side, where only ambient light is left."""
    from .demo import icosphere

    quad, quad_faces = _grid(extent=1.2)
    ball, ball_faces = icosphere(1, 0.35)
    v = np.concatenate([quad, ball + (0.1, 0.1, 0.5)])
    f = np.concatenate([quad_faces, ball_faces + len(quad)])
    return Scene(Mesh(v, f, MATERIAL), _camera(ABOVE), list(lights), Ia=0.4, bC=BACKGROUND)


def _posed() -> Scene:
    """An ellipsoid: a sphere posed with a non-uniform scale, a rotation and a translation
    (SPEC section 8), so that the lighting point must be taken to world space by the pose
    and the normal by the normal matrix (the inverse transpose), not by the pose."""
    from .demo import icosphere

    v, f = icosphere(2)
    turn = np.radians(35.0)
    c, s = np.cos(turn), np.sin(turn)
    pose = np.eye(4)
    pose[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([1.4, 0.5, 0.8])
    pose[:3, 3] = (0.2, 0.1, -0.1)
    obj = Object(Mesh(v, f, MATERIAL), pose, allow_scale=True)
    return Scene(
        camera=_camera((0.4, -3.2, 1.2)),
        lights=[PointLight((-1.5, -2.5, 2.0))],
        Ia=0.3,
        bC=BACKGROUND,
        objects=[obj],
    )


# SPEC section 14's shadow maps, small (the 40 x 40 images need no more) and filtered
# 3 x 3, so that the visibility takes values between 0 and 1 at the shadow's edge.
SHADOWS = {"shadows": "map", "shadow_map_size": 128, "shadow_kernel": 3}

CASES: dict[str, tuple[Callable[[], Scene], dict[str, Any]]] = {
    "light_behind": (lambda: _quad([PointLight((0.3, 3.0, -0.3))]), {}),  # R.V > 0 behind
    "grazing": (lambda: _quad([PointLight((3.0, 0.4, 0.04))]), {}),
    "light_on_surface": (_light_on_surface, {}),
    "camera_on_surface": (_camera_on_surface, {}),
    "zero_normal": (_half_zero_normals, {}),
    "n_0": (lambda: _mirror(0.0), {}),
    "n_1": (lambda: _mirror(1.0), {}),
    "n_1e4": (lambda: _mirror(1e4), {}),
    "n_1e6": (lambda: _mirror(1e6), {}),
    "several_lights": (
        lambda: _sphere(
            [
                PointLight((-2.0, -3.0, 2.5), (0.9, 0.3, 0.3)),
                PointLight((2.5, -2.0, 0.5), (0.3, 0.9, 0.3)),
                PointLight((0.0, -1.0, -3.0), (0.3, 0.3, 0.9)),
            ]
        ),
        {},
    ),
    "attenuation": (
        lambda: _sphere([PointLight((-1.0, -1.6, 1.2), (2.0, 2.0, 2.0))]),
        {"attenuation": "quadratic", "attenuation_coeffs": (0.5, 0.3, 0.4)},
    ),
    "sphere": (_sphere, {}),
    # SPEC section 13's light types, each on its own: a sun whose L = -D lights the quad
    # from one side (reversed, it lights only the back), a sun on the sphere (its
    # terminator), and a spot whose cone and smooth band cover part of the quad only.
    "sun": (lambda: _quad([DirectionalLight((0.15, -0.8, -0.6))], 8.0), {}),
    "sun_sphere": (lambda: _sphere([DirectionalLight((0.6, 0.8, -0.5), (0.9, 0.8, 0.7))]), {}),
    "spot": (lambda: _quad([SpotLight((0.1, 1.1, 0.8), (-0.2, -1.3, -0.8), 14.0, 28.0)], 8.0), {}),
    "spot_sphere": (
        lambda: _sphere([SpotLight((-1.2, -2.0, 1.6), (0.5, 0.85, -0.6), 8.0, 16.0, 1.6)]),
        {"attenuation": "quadratic", "attenuation_coeffs": (0.5, 0.3, 0.2)},
    ),
    # SPEC section 4's Blinn-Phong option: (N.H)^n, H = (L + V)/|L + V|, for R.V.
    "blinn": (_sphere, {"reflection": "blinn"}),
    # SPEC section 8: an object posed with a non-uniform scale, a rotation and a
    # translation: the vertex shaders' spaces (camera.glsl's world_position and
    # world_normal: the pose for the point, the normal matrix for the normal)
    "posed": (_posed, {}),
    # SPEC section 14: a ball's shadow on the quad under each light type. The lights'
    # functions see I0 vis (shadow.glsl's shadow_lights sets it before they run), so the
    # diffuse and specular shares fall in the shadow and the ambient term stays.
    "shadow": (lambda: _ball_over_quad([PointLight((-0.6, 0.5, 2.0))]), SHADOWS),
    "sun_shadow": (lambda: _ball_over_quad([DirectionalLight((0.35, 0.25, -1.0))]), SHADOWS),
    "spot_shadow": (
        lambda: _ball_over_quad([SpotLight((0.5, -0.4, 2.2), (-0.25, 0.25, -1.0), 22.0, 32.0)]),
        SHADOWS,
    ),
}
LIGHT_TYPES: dict[str, str] = {
    name: "sun" if name.startswith("sun") else "spot" if name.startswith("spot") else "point"
    for name in CASES
}  # each case's one light type: "point", "sun" (directional) or "spot"
LIGHT_FUNCTIONS = {
    "point": "ambient_light, diffuse_light, specular_light",
    "sun": "directional_light and caster_light",
    "spot": "spot_light, cone_factor and caster_light",
}  # where each light type's lighting is in lighting.glsl


def light_type(case: str) -> str:
    """The light type a case holds (SPEC section 13): ``"point"``, ``"sun"`` or ``"spot"``.

    Parameters
    ----------
    case : str
        A name of ``CASES``, or ``case/shading``.

    Returns
    -------
    str

    Examples
    --------
    >>> light_type("spot/phong"), light_type("grazing")
    ('spot', 'point')
    """
    return LIGHT_TYPES.get(case.split("/")[0], "point")


@dataclass
class CaseResult:
    """One case in one shading: the figures the report prints.

    Colour figures are over pixels both renders cover.

    Attributes
    ----------
    case : str
        The case's name, a key of ``CASES``.
    shading : str
        ``"flat"``, ``"gouraud"`` or ``"phong"``.
    passed : bool
        Whether the case is within the tolerances.
    max_abs, rms : float
        Largest and root-mean-square float colour difference (the largest channel's per
        pixel; NaN counts as infinitely far).
    max_lsb : int
        Largest 8-bit difference.
    failing_pixels : int
        Pixels past the tolerances plus coverage mismatches, the edge allowance applied.
    coverage_mismatch : int
        Pixels covered by one render only (no edge allowance).
    nan_pixels : int
        Pixels both cover where the user's colour is NaN (the report says NaN, not inf).
    images : (Image, Image) or None
        The user's render and the reference's, for a failed case when kept.
    """

    case: str
    shading: str
    passed: bool
    max_abs: float
    rms: float
    max_lsb: int
    failing_pixels: int
    coverage_mismatch: int
    nan_pixels: int = 0
    images: tuple[Image, Image] | None = None  # (the user's, the reference), when failed

    @property
    def key(self) -> str:
        """``case/shading``, e.g. ``"grazing/phong"``."""
        return f"{self.case}/{self.shading}"


@dataclass
class CheckResult:
    """The whole check: case results, what was checked, and the diagnosis of a failure.

    Attributes
    ----------
    source : str
        The name of the checked GLSL (its file).
    results : list of CaseResult
        One per case and shading; empty after a compile error.
    tolerance : Tolerance
    seconds : float
        How long the check took.
    mistake : (str, str) or None
        The name and hint of the known mistake (glshade.mistakes) the failing images
        match best.
    functions : dict of str to bool
        Per term function, when several were checked: whether it passes on its own (the
        others taken from glshade).
    todo : list of str
        Functions whose body still holds a TODO.
    error : str or None
        A compile error, mapped to the user's file and line, or why glshade refused the
        file before compiling it (model.UserSourceError).
    precision : str or None
        When only the huge-exponent cases fail, by a few LSB: the hint that it is
        float32 precision, and how ``phong_factor`` keeps the digits.
    """

    source: str
    results: list[CaseResult]
    tolerance: Tolerance
    seconds: float
    mistake: tuple[str, str] | None = None  # (name, hint) of the mistake matched best
    functions: dict[str, bool] = field(default_factory=dict)  # per term function: passes
    todo: list[str] = field(default_factory=list)  # functions still holding a TODO
    error: str | None = None  # a compile error, mapped to the user's file and line
    precision: str | None = None  # a precision hint, when only the huge-n cases fail

    @property
    def passed(self) -> bool:
        """True when the GLSL compiled and every case passed."""
        return self.error is None and all(r.passed for r in self.results)

    def __repr__(self) -> str:
        """One line: the source, the verdict, cases failed of run, the mistake matched."""
        failed = sum(not r.passed for r in self.results)
        verdict = "compile error" if self.error else "PASS" if self.passed else "FAIL"
        counts = f", {failed} of {len(self.results)} cases failed" if failed else ""
        mistake = f", looks like {self.mistake[0]!r}" if self.mistake else ""
        return f"<CheckResult {self.source}: {verdict}{counts}{mistake}>"

    def _repr_html_(self) -> str:
        """The report as a notebook shows it: the table and notes of ``write_report``'s
        page, each failed case's images inline (PNG data URIs), at 120 px."""
        import base64

        from .image import encode_png

        def inline(r: CaseResult) -> dict[str, str]:
            return {
                kind: "data:image/png;base64," + base64.b64encode(encode_png(px)).decode()
                for kind, px in case_images(r).items()
            }

        style = (
            "<style>.glshade-check img { width: 120px; height: 120px; "
            "image-rendering: pixelated; margin-right: 4px; }</style>"
        )
        return f'{style}<div class="glshade-check">{report_body(self, inline)}</div>'

    def light_types(self) -> dict[str, tuple[int, int]]:
        """Per light type (SPEC section 13), its cases failed and run.

        Returns
        -------
        dict of str to (int, int)
            ``"point"``, ``"sun"``, ``"spot"`` (those run) -> (failed, run).
        """
        out: dict[str, tuple[int, int]] = {}
        for r in self.results:
            failed, run = out.get(light_type(r.case), (0, 0))
            out[light_type(r.case)] = (failed + (not r.passed), run + 1)
        return out

    def as_dict(self) -> dict[str, Any]:
        """The result's figures as plain values (``glshade check --json``): ``source``,
        ``passed``, ``seconds``, ``tolerance`` (its fields), ``cases`` (one object per case
        and shading: the CaseResult fields but its images), ``light_types`` (type ->
        ``{"failed", "run"}``), ``mistake`` (``{"name", "hint"}`` or None),
        ``functions``, ``todo``, ``error`` and ``precision``.

        Returns
        -------
        dict of str to Any
        """
        return {
            "source": self.source,
            "passed": self.passed,
            "seconds": self.seconds,
            "tolerance": asdict(self.tolerance),
            "cases": [
                {k: v for k, v in asdict(replace(r, images=None)).items() if k != "images"}
                for r in self.results
            ],
            "light_types": {t: {"failed": k, "run": n} for t, (k, n) in self.light_types().items()},
            "mistake": None
            if self.mistake is None
            else {"name": self.mistake[0], "hint": self.mistake[1]},
            "functions": dict(self.functions),
            "todo": list(self.todo),
            "error": self.error,
            "precision": self.precision,
        }

    def light_notes(self) -> list[str]:
        """The report's lines on light types: one overview, then one per failing type.

        Returns
        -------
        list of str
            Empty without case results.
        """
        types = self.light_types()
        if not types:
            return []
        cells = [f"{t} {'pass' if k == 0 else f'FAIL ({k} of {n})'}" for t, (k, n) in types.items()]
        lines = ["light types: " + ", ".join(cells)]
        for t, (k, _) in types.items():
            if k and t != "point":
                where = "SPEC section 13"
                lines.append(
                    f"{t} light cases fail: look at {LIGHT_FUNCTIONS[t]} ({where}: "
                    + ("L = -D at every point, fatt = 1)" if t == "sun" else "the cone factor)")
                )
        return lines

    def summary(self) -> str:
        """The text report: tolerances, a line per case, the diagnosis, and the verdict.

        Returns
        -------
        str
            Lines ending with ``PASS`` or ``FAIL (k of n cases)``; after a compile error,
            the error and ``FAIL``.
        """
        lines = [f"glshade check {self.source}: tolerances {self.tolerance.table()}"]
        if self.error is not None:
            return "\n".join([*lines, "compile error:", self.error.strip(), "FAIL"])
        head = f"{'case':<28} {'result':<6} {'max':>9} {'rms':>9} {'LSB':>4} {'failing':>8}"
        lines.append(head)
        for r in self.results:
            lines.append(
                f"{r.key:<28} {'pass' if r.passed else 'FAIL':<6} {_figure(r, r.max_abs):>9} "
                f"{_figure(r, r.rms):>9} {r.max_lsb:>4d} {r.failing_pixels:>8d}"
            )
        n_fail = sum(not r.passed for r in self.results)
        lines += self.light_notes()
        nan = sum(r.nan_pixels for r in self.results)
        if nan:
            lines.append(f"NaN: {nan} pixels of yours are NaN (no colour), shown as NaN above")
        if self.precision is not None:
            lines.append(self.precision)
        for name in self.todo:
            lines.append(f"{name}: still a TODO in the file")
        for name, ok in self.functions.items():
            if not ok:
                lines.append(f"{name}: fails on its own (the others taken from glshade)")
        if self.mistake is not None:
            lines.append(f"looks like mistake '{self.mistake[0]}': {self.mistake[1]}")
        verdict = "PASS" if self.passed else f"FAIL ({n_fail} of {len(self.results)} cases)"
        lines.append(f"{verdict}  [{len(self.results)} renders each side, {self.seconds:.2f} s]")
        return "\n".join(lines)


def _figure(r: CaseResult, value: float) -> str:
    """A difference as the report prints it: NaN where the user's image holds NaN."""
    return "NaN" if r.nan_pixels else f"{value:.2e}"


HUGE_N = ("n_1e4", "n_1e6")  # the cases whose exponent magnifies float32's rounding


def precision_hint(results: Sequence[CaseResult]) -> str | None:
    """The hint for a failure that is float32 precision at a huge exponent, if it is one.

    Parameters
    ----------
    results : sequence of CaseResult

    Returns
    -------
    str or None
        The hint, when every failing case is one of ``HUGE_N``, none is NaN, and each
        is off by at most 32 LSB; else None.
    """
    failed = [r for r in results if not r.passed]
    if not failed or any(r.case not in HUGE_N or r.nan_pixels for r in failed):
        return None
    if max(r.max_lsb for r in failed) > 32:
        return None
    worst = max(r.max_lsb for r in failed)
    keys = ", ".join(r.key for r in failed)
    return (
        f"precision: only the huge-exponent cases fail ({keys}),"
        f" by {worst} LSB at most: float32 rounding, not the model. pow(max(dot(R, V), 0.0), n)"
        " raises R.V's rounding near the highlight to the n-th power; lighting.glsl's"
        " phong_factor(R, V, n) takes 1 - R.V as |R - V|^2 / 2 and keeps the digits."
    )


def _compare(user: Image, ref: Image, tol: Tolerance) -> tuple[bool, dict[str, Any]]:
    """Pass/fail and the figures of one case (NaN counts as failing everywhere)."""
    a = user.color.astype(np.float64)
    b = ref.color.astype(np.float64)
    both = user.mask & ref.mask
    with np.errstate(invalid="ignore"):
        d = np.where(a == b, 0.0, np.abs(a - b))  # inf == inf: the same colour
    d[np.isnan(d)] = np.inf  # NaN is no colour
    ua = to_uint8(np.nan_to_num(a, nan=0.0)).astype(int)
    ua[np.isnan(a)] = 1000
    lsb = np.abs(ua - ref.to_uint8().astype(int)).max(axis=2)
    bad = both & ((d.max(axis=2) > tol.absolute) | (lsb > tol.lsb))
    coverage = user.mask != ref.mask
    if tol.edge:
        bad &= ~_in_neighbourhood(a, b, ref.mask, tol.absolute)
        coverage &= ~_silhouette(ref.mask)
    failing = int(bad.sum()) + int(coverage.sum())
    dm = d.max(axis=2)[both]
    figures = dict(
        max_abs=float(dm.max()) if dm.size else 0.0,
        rms=float(np.sqrt(np.mean(np.minimum(dm, 1e30) ** 2))) if dm.size else 0.0,
        max_lsb=int(lsb[both].max()) if dm.size else 0,
        failing_pixels=failing,
        coverage_mismatch=int((user.mask != ref.mask).sum()),
        nan_pixels=int((np.isnan(a).any(axis=2) & both).sum()),
    )
    return failing <= tol.pixel_budget, figures


def _neighbours(shape: tuple[int, int]) -> Iterable[tuple[slice, slice, slice, slice]]:
    rows, cols = shape
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            yield (
                slice(max(dr, 0), rows + min(dr, 0)),
                slice(max(dc, 0), cols + min(dc, 0)),
                slice(max(-dr, 0), rows + min(-dr, 0)),
                slice(max(-dc, 0), cols + min(-dc, 0)),
            )


def _in_neighbourhood(a: np.ndarray, b: np.ndarray, mask: np.ndarray, tol: float) -> np.ndarray:
    """(M, N) bool: a's colour is within tol of some covered pixel of b's 3 x 3 around it,
    on silhouette pixels only (the edge allowance)."""
    edge = _silhouette(mask)
    ok = np.zeros(mask.shape, dtype=bool)
    for r0, c0, r1, c1 in _neighbours(mask.shape):
        with np.errstate(invalid="ignore"):
            close = (np.abs(a[r0, c0] - b[r1, c1]).max(axis=2) <= tol) & mask[r1, c1]
        ok[r0, c0] |= close
    return ok & edge


def _silhouette(mask: np.ndarray) -> np.ndarray:
    """(M, N) bool: pixels whose 3 x 3 neighbourhood is neither all covered nor all empty."""
    any_on = np.zeros_like(mask)
    all_on = np.ones_like(mask)
    for r0, c0, r1, c1 in _neighbours(mask.shape):
        any_on[r0, c0] |= mask[r1, c1]
        all_on[r0, c0] &= mask[r1, c1]
    return any_on & ~all_on


Render = Callable[[Scene, RenderOptions], Image]


def corpus(cases: Iterable[str] | None = None) -> list[tuple[str, Scene, RenderOptions]]:
    """The corpus's scenes: each case in flat, Gouraud and Phong shading.

    Parameters
    ----------
    cases : iterable of str, optional
        Names of ``CASES`` (default: all of them, in their order).

    Returns
    -------
    list of (str, Scene, RenderOptions)
        ``case/shading``, the case's scene (40 x 40 pixels) and its options.

    Raises
    ------
    ValueError
        An unknown case.

    Examples
    --------
    >>> [key for key, scene, options in corpus(["grazing"])]
    ['grazing/flat', 'grazing/gouraud', 'grazing/phong']
    """
    names = list(CASES) if cases is None else list(cases)
    out = []
    for name in names:
        if name not in CASES:
            raise ValueError(f"cases: unknown case {name!r} (known: {', '.join(CASES)})")
        build, options = CASES[name]
        scene = build()
        for shading in SHADINGS:
            out.append((f"{name}/{shading}", scene, RenderOptions(shading=shading, **options)))
    return out


def _reference(
    model: ShadingModel | None,
    shading_map: dict[str, Any] | None = None,
    cache: dict[Any, Image] | None = None,
) -> Render:
    """The NumPy reference with ``model``'s functions; its images kept in ``cache`` when
    given, keyed by the functions' identities and the scene's and options' bytes (the
    grader's workers reuse them from student to student: the corpus and the mistakes
    are the same for all)."""
    import hashlib
    import pickle

    from .reference import render_reference

    functions = tuple(sorted((k, id(f)) for k, f in (model.numpy if model else {}).items()))
    pinned = tuple((model.numpy if model else {}).values())  # the ids stay theirs

    def render(scene: Scene, options: RenderOptions) -> Image:
        if shading_map and options.shading in shading_map:
            options = dataclasses.replace(options, shading=shading_map[options.shading])
        if cache is None:
            return render_reference(scene, options, model=model)
        key = (functions, hashlib.sha256(pickle.dumps((scene, options))).hexdigest())
        if key not in cache:
            cache[key] = render_reference(scene, options, model=model)
            cache[("pinned", functions)] = pinned  # type: ignore[assignment]
        return cache[key]

    return render


def compare_renders(
    user: Render,
    reference: Render,
    tolerance: Tolerance | None = None,
    cases: Iterable[str] | None = None,
    keep_images: bool = True,
) -> list[CaseResult]:
    """Run the corpus through two renderers and compare them case by case.

    Parameters
    ----------
    user, reference : callable
        ``render(scene, options) -> Image``: the renderer checked and the one it is
        checked against.
    tolerance : Tolerance, optional
        Default ``Tolerance()``.
    cases : iterable of str, optional
        Names of ``CASES`` (default: all of them).
    keep_images : bool
        Keep both images of each failed case in its result (for ``diagnose`` and the
        report).

    Returns
    -------
    list of CaseResult
        In the corpus's order.

    Raises
    ------
    ValueError
        An unknown case.
    """
    tol = tolerance or Tolerance()
    results = []
    for key, scene, options in corpus(cases):
        case, shading = key.split("/")
        mine, ref = user(scene, options), reference(scene, options)
        passed, figures = _compare(mine, ref, tol)
        images = (mine, ref) if keep_images and not passed else None
        results.append(CaseResult(case, shading, passed, images=images, **figures))
    return results


def _distance(
    results: list[CaseResult], candidate: Render, scenes: dict[str, Scene] | None = None
) -> float:
    """Mean squared difference between the submission's failing images and ``candidate``
    (``scenes``: the cases' scenes, built once for every candidate)."""
    scenes = {} if scenes is None else scenes
    total = 0.0
    for r in results:
        if r.images is None:
            continue
        build, options = CASES[r.case]
        mine = r.images[0]
        scene = scenes.setdefault(r.case, build())
        other = candidate(scene, make_options(shading=r.shading, **options))
        both = mine.mask & other.mask
        a, b = mine.color.astype(np.float64)[both], other.color.astype(np.float64)[both]
        with np.errstate(invalid="ignore"):
            d = np.where(a == b, 0.0, a - b)
        d[~np.isfinite(d)] = 1.0
        total += float(np.mean(d**2)) if d.size else 0.0
        total += float((mine.mask != other.mask).mean())
    return total


MATCH = 0.1  # a mistake explains a failure when it is this much closer than the reference
DIAGNOSED = 16  # failed cases the mistakes are rendered on, at most


def _few(results: list[CaseResult], most: int = DIAGNOSED) -> list[CaseResult]:
    """The results, with images kept on at most ``most`` failing ones, taken in turn
    from each shading (what the diagnosis compares the mistakes on)."""
    failed = {s: [r for r in results if r.images is not None and r.shading == s] for s in SHADINGS}
    chosen: set[int] = set()
    while len(chosen) < most and any(failed.values()):
        for s in SHADINGS:
            if failed[s] and len(chosen) < most:
                chosen.add(id(failed[s].pop(0)))
    return [r if id(r) in chosen else replace(r, images=None) for r in results]


def diagnose(
    results: list[CaseResult],
    numpy: dict[str, Any] | None = None,
    cache: dict[Any, Image] | None = None,
) -> tuple[str, str] | None:
    """The known mistake that best explains the failing images, if one does.

    Each mistake of glshade.mistakes is rendered by the NumPy reference on the failed cases
    (``DIAGNOSED`` of them at most, taken in turn from each shading) and scored by its
    mean squared difference to the user's images (plus the share of pixels whose coverage
    differs); it explains the failure when its score is at most ``MATCH`` times the
    correct reference's.

    Parameters
    ----------
    results : list of CaseResult
        The check's results, failed cases with their images (``keep_images``).
    numpy : dict of str to callable, optional
        The model's own NumPy functions, under each mistake's.
    cache : dict, optional
        The reference's images, kept across calls (with the same function objects).

    Returns
    -------
    (str, str) or None
        The best mistake's name and hint; None when no case kept images or no mistake is
        close enough.
    """
    from .mistakes import MISTAKES

    if all(r.images is None for r in results):
        return None
    results = _few(results)
    base = ShadingModel.from_source("", numpy=numpy) if numpy else None
    scenes: dict[str, Scene] = {}
    reference = _distance(results, _reference(base, cache=cache), scenes)
    best: tuple[float, Any] = (reference, None)
    with np.errstate(all="ignore"):  # a mistake may overflow, as the submission did
        for mistake in MISTAKES:
            model = ShadingModel.from_source("", numpy={**(numpy or {}), **mistake.numpy})
            score = _distance(results, _reference(model, mistake.shading, cache), scenes)
            if score < best[0]:
                best = (score, mistake)
    if best[1] is None or best[0] > MATCH * reference:
        return None
    return best[1].name, best[1].hint


def run_check(
    model: ShadingModel,
    renderer: Any = None,
    tolerance: Tolerance | None = None,
    report: str | Path | None = None,
    diagnose_failures: bool = True,
    cache: dict[Any, Image] | None = None,
) -> CheckResult:
    """Check ``model``'s GLSL against its NumPy functions over the corpus.

    Each case is rendered on the GPU with the model's GLSL and by the NumPy reference with
    its NumPy functions. When a case fails (and ``diagnose_failures``), the result also
    says which chosen functions still hold a TODO, which term functions fail on their own,
    and, without TODOs, the known mistake the failure looks like.

    Parameters
    ----------
    model : ShadingModel
        The user's GLSL and the NumPy functions it should match.
    renderer : Renderer, optional
        The GPU renderer to use; default a new one, released at the end.
    tolerance : Tolerance, optional
        Default ``Tolerance()``.
    report : str or pathlib.Path, optional
        A folder to write the HTML report in (``write_report``).
    diagnose_failures : bool
        On a failure, look for TODOs, failing functions and the mistake matched.
    cache : dict, optional
        The NumPy reference's images, kept across checks of models with the same NumPy
        function objects (glshade.grade's workers pass one).

    Returns
    -------
    CheckResult
        A compile error is a result too, with ``error`` set and no case results.

    Raises
    ------
    GLContextError
        With no ``renderer``, when no OpenGL context can be made.
    ValueError
        From ``model.chosen``: a function asked for that the GLSL does not define, or a
        GLSL that defines none of lighting.glsl's.
    OSError
        The model's file cannot be read.
    """
    from .gl.program import ShaderCompileError
    from .model import UserSourceError

    tol = tolerance or Tolerance()
    own = renderer is None
    if own:
        from .backends import make_gl

        renderer = make_gl()
    t0 = time.perf_counter()
    if cache is None:  # the reference's images, for the functions-alone checks too
        cache = {}
    try:
        reference = _reference(model, cache=cache)

        try:
            results = compare_renders(_gpu(renderer, model), reference, tol)
        except (ShaderCompileError, UserSourceError) as exc:
            result = CheckResult(model.name, [], tol, time.perf_counter() - t0, error=str(exc))
            if report is not None:
                write_report(result, report)
            return result
        result = CheckResult(model.name, results, tol, time.perf_counter() - t0)
        result.precision = precision_hint(results)
        if not result.passed and diagnose_failures:
            text = model.source()
            result.todo = _todo_functions(model, text)
            chosen = [f for f in model.chosen(text) if f in TERM_FUNCTIONS]
            if len(chosen) > 1:
                for name in chosen:
                    alone = model.replace(functions=(name,))
                    part = compare_renders(_gpu(renderer, alone), reference, tol, keep_images=False)
                    result.functions[name] = all(r.passed for r in part)
            if not result.todo:  # a TODO is its own hint
                result.mistake = diagnose(results, dict(model.numpy), cache)
    finally:
        if own:
            renderer.release()
    if report is not None:
        write_report(result, report)
    return result


def _gpu(renderer: Any, model: ShadingModel) -> Render:
    def render(scene: Scene, options: RenderOptions) -> Image:
        return renderer.render(scene, options, model=model)

    return render


def _todo_functions(model: ShadingModel, text: str) -> list[str]:
    from .model import function_spans

    lines = text.split("\n")
    spans = function_spans(text)
    return [
        name
        for name in model.chosen(text)
        if "TODO" in "\n".join(lines[spans[name][0] : spans[name][1] + 1])
    ]


IMAGE_KINDS = ("user", "reference", "diff")  # a failed case's images, in the report's order


def case_images(r: CaseResult) -> dict[str, np.ndarray]:
    """A failed case's kept images as 8-bit RGB, by IMAGE_KINDS: the user's (NaN shown
    white), the reference's, and their difference heat-map (glshade.compare.heatmap);
    empty when none were kept.

    Parameters
    ----------
    r : CaseResult

    Returns
    -------
    dict of str to numpy.ndarray
        (M, N, 3) uint8 each.
    """
    if r.images is None:
        return {}
    mine, ref = r.images
    safe = Image(np.nan_to_num(mine.color, nan=1.0), mine.mask, mine.depth)
    return {"user": safe.to_uint8(), "reference": ref.to_uint8(), "diff": heatmap(safe, ref)}


def report_body(result: CheckResult, sources: Callable[[CaseResult], dict[str, str]]) -> str:
    """The report's HTML body: the verdict, the notes (light types, precision, compile
    error, mistake, TODOs, functions on their own) and the table of cases, each failed
    case's images shown from ``sources(case)`` (kind -> an ``img`` src).

    Parameters
    ----------
    result : CheckResult
    sources : callable
        CaseResult -> {kind: src} for its kept images (see ``case_images``).

    Returns
    -------
    str
        HTML, from ``<h1>`` to ``</table>``.
    """
    rows = []
    for r in result.results:
        cells = "".join(
            f'<img src="{html.escape(src)}" title="{k}">' for k, src in sources(r).items()
        )
        rows.append(
            f"<tr class={'pass' if r.passed else 'fail'}><td>{r.key}</td>"
            f"<td>{'pass' if r.passed else 'FAIL'}</td><td>{_figure(r, r.max_abs)}</td>"
            f"<td>{_figure(r, r.rms)}</td><td>{r.max_lsb}</td><td>{r.failing_pixels}</td>"
            f"<td>{cells}</td></tr>"
        )
    notes = [f"<p>{html.escape(line)}</p>" for line in result.light_notes()]
    if result.precision:
        notes.append(f"<p>{html.escape(result.precision)}</p>")
    if result.error:
        notes.append(f"<h2>Compile error</h2><pre>{html.escape(result.error)}</pre>")
    if result.mistake:
        notes.append(
            f"<h2>Looks like: {html.escape(result.mistake[0])}</h2>"
            f"<p>{html.escape(result.mistake[1])}</p>"
        )
    for name in result.todo:
        notes.append(f"<p><code>{name}</code> still holds a TODO.</p>")
    for name, ok in result.functions.items():
        notes.append(f"<p><code>{name}</code> {'passes' if ok else 'fails'} on its own.</p>")
    verdict = "PASS" if result.passed else "FAIL"
    return f"""<h1>glshade check {html.escape(result.source)}: {verdict}</h1>
<p>Tolerances: {html.escape(result.tolerance.table())}. Images: yours, the reference,
|difference| (black 0, yellow the largest; cyan: coverage differs).</p>
{"".join(notes)}
<table><tr><th>case</th><th>result</th><th>max</th><th>rms</th><th>LSB</th>
<th>failing px</th><th>images</th></tr>
{chr(10).join(rows)}
</table>"""


def write_report(result: CheckResult, folder: str | Path) -> Path:
    """Write the check's HTML report: index.html with the table, and each failed case's images.

    Per failing case that kept its images: ``<case>_<shading>_user.png`` (NaN shown
    white), ``_reference.png`` and ``_diff.png``, a difference heat-map
    (glshade.compare.heatmap).

    Parameters
    ----------
    result : CheckResult
    folder : str or pathlib.Path
        Made when missing.

    Returns
    -------
    pathlib.Path
        The page, ``folder / "index.html"``.
    """
    folder = Path(folder)

    def files(r: CaseResult) -> dict[str, str]:
        names = {}
        for kind, pixels in case_images(r).items():
            names[kind] = f"{r.case}_{r.shading}_{kind}.png"
            write_png(folder / names[kind], pixels)
        return names

    body = report_body(result, files)
    verdict = "PASS" if result.passed else "FAIL"
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>glshade check: {verdict}</title>
<style>
body {{ font-family: sans-serif; margin: 1.5em; }}
td, th {{ padding: 0.2em 0.6em; text-align: right; }}
tr.fail td:nth-child(2) {{ color: #b00; font-weight: bold; }}
img {{ width: 120px; height: 120px; image-rendering: pixelated; margin-right: 4px; }}
</style></head><body>
{body}
</body></html>
"""
    return write_text(folder / "index.html", page)
