"""Mistake models: glshade's lighting with a known student bug, in GLSL and in NumPy.

Each Mistake changes lighting.glsl (or camera.glsl or shadow.glsl, its ``file``) by a
few exact text edits (its GLSL, for tests and for teachers) and glshade.lighting by the
same bug (its NumPy, what the check compares a failing submission with);
``gouraud_for_phong`` changes the pipeline instead. When a submission matches a mistake
better than the reference, the check names it and gives its hint (after the course
autograders that keep images of known mistakes).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import lighting
from .lighting import EPS_COS, EPS_DISTANCE, EPSILON, Quadratic, attenuation_factor
from .model import ShadingModel

__all__ = ["MISTAKES", "Mistake"]


@dataclass(frozen=True)
class Mistake:
    """A known bug: its name, the hint a student gets, and how to reproduce it.

    Parameters
    ----------
    name : str
        A short name, e.g. ``"nl_unclamped"``.
    hint : str
        What the check tells a student whose images match this bug.
    edits : tuple of (str, str)
        Exact text edits of lighting.glsl: glshade's text, then the bug's.
    numpy : dict of str to callable
        The bug in NumPy: functions replacing glshade.lighting's of the same name.
    shading : dict of str to str
        A pipeline bug instead: the shading asked for -> the one that ran (e.g.
        ``{"phong": "gouraud"}``).
    file : str
        The shader file ``edits`` change, one of glshade.model.SPLICED_FILES.

    Examples
    --------
    >>> [m.name for m in MISTAKES][:2]
    ['ambient_without_ka', 'nl_unclamped']
    """

    name: str
    hint: str
    edits: tuple[tuple[str, str], ...] = ()  # (glshade's text, the bug's) in lighting.glsl
    numpy: dict[str, Callable[..., Any]] = field(default_factory=dict)
    shading: dict[str, str] = field(default_factory=dict)  # asked-for -> what ran
    file: str = "lighting.glsl"  # the file the edits change

    def glsl(self) -> str:
        """The file (lighting.glsl, or ``file``) with this bug, whole.

        Returns
        -------
        str

        Raises
        ------
        ValueError
            An edit whose text is not in the file exactly once.
        """
        from .glsl import read_shader as _read

        text = _read(self.file)
        for old, new in self.edits:
            if text.count(old) != 1:
                raise ValueError(f"mistake {self.name}: {old!r} is not once in {self.file}")
            text = text.replace(old, new)
        return text

    def model(self) -> ShadingModel:
        """The mistake as a shading model: its GLSL and its NumPy.

        Returns
        -------
        ShadingModel
            Named ``<name>.glsl``.

        Raises
        ------
        ValueError
            As ``glsl``.
        """
        return ShadingModel.from_source(self.glsl(), f"{self.name}.glsl", numpy=self.numpy)


def _interpolated(v: np.ndarray) -> np.ndarray:
    """phong.frag's N as interpolated, not renormalised (fragment_normal returning it)."""
    return np.asarray(v, dtype=np.float64)


def _object_space_point(position: np.ndarray, world_from_object: np.ndarray) -> np.ndarray:
    """camera.glsl's world_position returning the buffer's object-space position: the
    pose left out."""
    return np.asarray(position, dtype=np.float64)


def _normal_by_pose(
    normal: np.ndarray, world_from_object: np.ndarray, normal_from_object: np.ndarray
) -> np.ndarray:
    """camera.glsl's world_normal by the pose's linear part, not the normal matrix."""
    return np.asarray(normal, dtype=np.float64) @ np.asarray(world_from_object)[:3, :3].T


def _light_vector(
    P: np.ndarray, S: np.ndarray, eps: float, normalise: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    to_light = S - P[..., None, :]
    d = np.linalg.norm(to_light, axis=-1)
    lit = d > eps
    L = to_light / np.where(lit, d, 1.0)[..., None] if normalise else to_light
    return L, d, lit


def _attenuation_by_d(d: np.ndarray, attenuation: Quadratic = None) -> np.ndarray:
    """fatt = 1/(c0 + c1 d + c2 d): the quadratic's last term by d, not d^2."""
    if attenuation is None:
        return np.ones_like(d)
    c0, c1, c2 = attenuation
    return 1.0 / (c0 + c1 * d + c2 * d)


Fatt = Callable[[np.ndarray, Quadratic], np.ndarray]


def _diffuse(
    clamp: bool = True, normalise: bool = True, fatt: Fatt = attenuation_factor
) -> Callable[..., np.ndarray]:
    def diffuse_light(
        P: Any,
        N: Any,
        kd: Any,
        S: Any,
        I0: Any,
        *,
        attenuation: Quadratic = None,
        eps: float = EPS_DISTANCE,
    ) -> np.ndarray:
        P, N = np.asarray(P, dtype=np.float64), np.asarray(N, dtype=np.float64)
        S, I0 = np.asarray(S, dtype=np.float64).reshape(-1, 3), np.asarray(I0).reshape(-1, 3)
        L, d, lit = _light_vector(P, S, eps, normalise)
        n_dot_l = np.einsum("...j,...lj->...l", N, L)
        cos = np.maximum(n_dot_l, 0.0) if clamp else n_dot_l
        w = np.where(lit, fatt(d, attenuation) * cos, 0.0)
        return np.asarray(kd) * (w @ I0)

    return diffuse_light


def _specular(
    gate: bool = True,
    reflect_sign: float = 1.0,
    halfway: bool = False,
    normalise: bool = True,
    eye_space: bool = False,
    fatt: Fatt = attenuation_factor,
    normalize: Callable[[np.ndarray], np.ndarray] = lighting.safe_normalize,
) -> Callable[..., np.ndarray]:
    def specular_light(
        P: Any,
        N: Any,
        C: Any,
        ks: Any,
        ncoeff: float,
        S: Any,
        I0: Any,
        *,
        attenuation: Quadratic = None,
        eps: float = EPS_DISTANCE,
        blinn: bool = False,
    ) -> np.ndarray:
        P, N = np.asarray(P, dtype=np.float64), np.asarray(N, dtype=np.float64)
        S, I0 = np.asarray(S, dtype=np.float64).reshape(-1, 3), np.asarray(I0).reshape(-1, 3)
        to_camera = -P if eye_space else np.asarray(C, dtype=np.float64) - P
        dc = np.linalg.norm(to_camera, axis=-1, keepdims=True)
        seen = dc > eps
        V = to_camera / np.where(seen, dc, 1.0)
        L, d, lit = _light_vector(P, S, eps, normalise)
        n_dot_l = np.einsum("...j,...lj->...l", N, L)
        Vl = np.broadcast_to(V[..., None, :], L.shape)
        if blinn or halfway:
            Nl = np.broadcast_to(N[..., None, :], L.shape)
            factor = lighting.phong_factor(Nl, normalize(L + Vl), ncoeff)  # Blinn's H
        else:
            R = reflect_sign * (2.0 * n_dot_l[..., None] * N[..., None, :] - L)
            factor = lighting.phong_factor(R, Vl, ncoeff)
        on = lit & seen & ((n_dot_l > EPS_COS) if gate else True)
        w = np.where(on, fatt(d, attenuation) * factor, 0.0)
        return np.asarray(ks) * (w @ I0)

    return specular_light


def _sun_unnegated(P: Any, N: Any, kd: Any, ks: Any, D: Any, I0: Any, **view: Any) -> np.ndarray:
    """glshade.lighting.directional_light with L = D, the way the light travels, not -D."""
    return lighting.directional_light(P, N, kd, ks, -np.asarray(D, dtype=np.float64), I0, **view)


def _spot(cone: bool = True, fatt: Fatt = attenuation_factor) -> Callable[..., np.ndarray]:
    """glshade.lighting.spot_light with its cone factor 1 everywhere (``cone`` False) or
    another fall-off ``fatt``."""

    def spot_light(
        P: Any,
        N: Any,
        kd: Any,
        ks: Any,
        S: Any,
        D: Any,
        cos_cone: Any,
        I0: Any,
        *,
        C: Any,
        ncoeff: float,
        terms: Any = ("diffuse", "specular"),
        attenuation: Quadratic = None,
        eps: float = EPS_DISTANCE,
        blinn: bool = False,
    ) -> np.ndarray:
        P, N = np.asarray(P, dtype=np.float64), np.asarray(N, dtype=np.float64)
        V, seen = lighting.view_vector(P, C, eps)
        L, d, lit = lighting.light_vector(P, np.asarray(S, dtype=np.float64).reshape(-1, 3), eps)
        factor = lighting.cone_factor(
            np.einsum("...lj,lj->...l", -L, D), np.reshape(cos_cone, (-1, 2))
        )
        w = np.where(lit, fatt(d, attenuation) * (factor if cone else 1.0), 0.0)
        color = lighting.caster_light(N, L, V, seen, kd, ks, ncoeff, terms=terms, blinn=blinn)
        return np.einsum("...l,...lc,lc->...c", w, color, np.reshape(I0, (-1, 3)))

    return spot_light


def _no_normalize(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(length > EPSILON, v, 0.0)


_LIGHT_DIVIDE = ("    L = to_light / d;", "    L = to_light;")
_EYE = (  # specular_light's own (view_vector, of the light casters, has the same line)
    "    vec3 to_camera = C - P;\n    float dc = length(to_camera);\n    if (dc <= u_eps_distance)",
    "    vec3 to_camera = -P;\n    float dc = length(to_camera);\n    if (dc <= u_eps_distance)",
)


def _shadow_inverted(
    P: Any, N: Any, ka: Any, kd: Any, ks: Any, *, visibility: Any = None, **light: Any
) -> np.ndarray:
    """glshade.lighting.phong_light with each light's visibility v taken as 1 - v."""
    if visibility is not None:
        visibility = {kind: 1.0 - v for kind, v in visibility.items()}
    return lighting.phong_light(P, N, ka, kd, ks, visibility=visibility, **light)


def _ambient_without_ka(ka: Any, Ia: Any) -> np.ndarray:
    return np.broadcast_to(np.asarray(Ia, dtype=np.float64), np.shape(ka)).copy()


MISTAKES = (
    Mistake(
        "ambient_without_ka",
        "The ambient term lacks ka: ambient = ka * Ia, the material's ambient reflectance "
        "times the light's ambient intensity (SPEC section 4), not Ia alone.",
        (("    return ka * Ia;", "    return Ia;"),),
        {"ambient_light": _ambient_without_ka},
    ),
    Mistake(
        "nl_unclamped",
        "N.L is not clamped: a light behind the surface subtracts light. "
        "Use max(dot(N, L), 0.0) (SPEC section 4: max(N.L_i, 0)).",
        (("max(dot(N, L), 0.0)", "dot(N, L)"),),
        {"diffuse_light": _diffuse(clamp=False)},
    ),
    Mistake(
        "l_unnormalised",
        "L is not normalised: divide S - P by its length d, so that N.L is a cosine "
        "(SPEC section 4: L_i = (S_i - P)/d_i).",
        (_LIGHT_DIVIDE,),
        {
            "diffuse_light": _diffuse(normalise=False),
            "specular_light": _specular(normalise=False),
        },
    ),
    Mistake(
        "n_unnormalised",
        "N is not renormalised: an interpolated normal is shorter than 1 inside a "
        "triangle. safe_normalize must return v / length(v) (and 0 for a zero vector).",
        (("return len > EPSILON ? v / len : vec3(0.0);", "return len > EPSILON ? v : vec3(0.0);"),),
        {  # lighting.glsl's safe_normalize also makes Blinn's H
            "safe_normalize": _no_normalize,
            "specular_light": _specular(normalize=_no_normalize),
        },
    ),
    Mistake(
        "normal_not_renormalised",
        "Phong's normal is not renormalised per fragment: the normal interpolated across a "
        "triangle is shorter than 1 inside it, so the shading dims between the vertices. "
        "fragment_normal must return safe_normalize(interpolated) (SPEC section 6).",
        (("    return safe_normalize(interpolated);", "    return interpolated;"),),
        {"fragment_normal": _interpolated},
    ),
    Mistake(
        "lighting_point_object_space",
        "The lighting point is in object space: world_position returns the vertex "
        "buffer's position, while the lights and the camera are in world space, so a posed "
        "object is lit as if it stood unposed (Gouraud's vertex highlights, and Phong's, "
        "sit where the unposed object would have them). world_position must apply the "
        "pose: (u_world_from_object * vec4(position_object, 1.0)).xyz (SPEC section 8). "
        "This is the commonest space error in students' vertex shaders: LearnOpenGL's "
        "FragPos = vec3(model * vec4(aPos, 1.0)) written as aPos. It shows only on a "
        "posed object (the posed case), since at the identity the two spaces are one.",
        (
            (
                "    return (u_world_from_object * vec4(position_object, 1.0)).xyz;",
                "    return position_object;",
            ),
        ),
        {"world_position": _object_space_point},
        file="camera.glsl",
    ),
    Mistake(
        "normal_matrix_wrong",
        "The normal is transformed by the pose, not by the normal matrix: under a "
        "non-uniform scale the pose tilts a normal off the surface (a sphere stretched "
        "along x gets normals leaning towards x). Normals take the inverse transpose of "
        "the pose's 3 x 3 part: u_normal_from_object * normal_object, or "
        "transpose(inverse(mat3(u_world_from_object))) * normal_object (SPEC section 8). "
        "For a rotation, or a uniform scale once renormalised, the two agree, so only "
        "the posed case's non-uniform scale shows it.",
        (
            (
                "    return u_normal_from_object * normal_object;",
                "    return mat3(u_world_from_object) * normal_object;",
            ),
        ),
        {"world_normal": _normal_by_pose},
        file="camera.glsl",
    ),
    Mistake(
        "no_specular_gate",
        "The specular term has no [N.L > 0] gate: a light behind the surface still makes "
        "a highlight. Skip the light when N.L <= 0 (the code tests N.L > 1e-6).",
        (
            (
                "        if (n_dot_l <= EPS_COS) continue;"
                "  // [N.L > 0]: no highlight from behind\n",
                "",
            ),
        ),
        {"specular_light": _specular(gate=False)},
    ),
    Mistake(
        "reflection_sign",
        "R has the wrong sign: R = 2(N.L)N - L points away from the surface; GLSL's "
        "reflect(I, N) wants the incident direction, reflect(-L, N), not reflect(L, N).",
        (("vec3 R = 2.0 * n_dot_l * N - L;", "vec3 R = reflect(L, N);"),),
        {"specular_light": _specular(reflect_sign=-1.0)},
    ),
    Mistake(
        "halfway_vector",
        "This is Blinn's N.H, not Phong's R.V: the highlight is wider. Phong's model "
        "reflects L about N: R = 2(N.L)N - L, and raises max(R.V, 0) to n.",
        (
            (
                "        float factor = phong_factor(R, V, ncoeff);  // (R.V)^n",
                "        float factor = phong_factor(N, safe_normalize(L + V), ncoeff);",
            ),
        ),
        {"specular_light": _specular(halfway=True)},
    ),
    Mistake(
        "eye_space_view",
        "Lighting in the wrong space: V = normalize(-P) assumes eye space (camera at the "
        "origin), but glshade lights in world space: V = normalize(C - P).",
        (_EYE,),
        {"specular_light": _specular(eye_space=True)},
    ),
    Mistake(
        "attenuation_by_d",
        "The attenuation divides by c0 + c1 d + c2 d, not c0 + c1 d + c2 d^2: the light falls "
        "off too slowly. fatt = 1/(c0 + c1 d + c2 d^2) in attenuation_factor "
        "(SPEC section 4).",
        (("u_attenuation.z * d * d", "u_attenuation.z * d"),),
        {
            "diffuse_light": _diffuse(fatt=_attenuation_by_d),
            "specular_light": _specular(fatt=_attenuation_by_d),
            "spot_light": _spot(fatt=_attenuation_by_d),
        },
    ),
    Mistake(
        "spot_cone_ignored",
        "The spot light has no cone: it lights every direction as a point light would. "
        "cone_factor must be clamp((cos(theta) - cos(outer)) / (cos(inner) - cos(outer)), "
        "0, 1), with cos(theta) = (-L).D (SPEC section 13).",
        (
            (
                "    return clamp((cos_theta - cos_cone.y) / band, 0.0, 1.0);",
                "    return 1.0;",
            ),
            (
                "    if (band <= 0.0) return cos_theta >= cos_cone.y ? 1.0 : 0.0;\n",
                "",
            ),
        ),
        {"spot_light": _spot(cone=False)},
    ),
    Mistake(
        "sun_direction_unnegated",
        "The sun's L is its direction D, the way the light travels: it lights the backs of "
        "the surfaces. L points towards the light: L = -D in directional_light "
        "(SPEC section 13).",
        (("vec3 L = -u_directional_direction[i];", "vec3 L = u_directional_direction[i];"),),
        {"directional_light": _sun_unnegated},
    ),
    Mistake(
        "shadow_inverted",
        "The shadow is inverted: lit points are dark and shadowed ones lit. The visibility is "
        "1 where the light reaches P (tile_visibility: the share of texels no nearer the "
        "light), so each casting light's intensity is I0 * vis, not I0 * (1 - vis) "
        "(LearnOpenGL's 'shadow' is 1 - vis; SPEC section 14).",
        tuple(
            (f"{u}[i] = {u}_unshadowed[i] * vis;", f"{u}[i] = {u}_unshadowed[i] * (1.0 - vis);")
            for u in ("u_light_intensity", "u_directional_intensity", "u_spot_intensity")
        ),
        {"phong_light": _shadow_inverted},
        file="shadow.glsl",
    ),
    Mistake(
        "gouraud_for_phong",
        "This is Gouraud shading where Phong was asked: light each fragment with the "
        "interpolated, renormalised normal, not each vertex.",
        shading={"phong": "gouraud"},
    ),
)
