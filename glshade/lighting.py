"""The Phong reflection model of SPEC section 4 in NumPy, float64.

This module mirrors shaders/lighting.glsl function by function and line by line, and
the two vertex steps of shaders/camera.glsl that a user may replace (``world_position``,
``world_normal``: SPEC section 8); the CPU reference renderer and the tests call it.
Argument order follows the assignment (ambientLight, diffuseLight, specularLight). What
the shaders read from uniforms (attenuation, the distance epsilon, Blinn) comes in here
as keywords.

Shapes: P, N (..., 3) world space (N unit or zero); S, I0 (L, 3); ka, kd, ks (3,) or
(..., 3); every function returns (..., 3). Point lights come as S, I0; directional and spot
lights (SPEC section 13) as the arrays of Scene.light_arrays and spot_S, named as lighting.glsl's
uniforms.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

EPSILON = 1e-6  # a shorter normal has no orientation
EPS_COS = 1e-6  # N.L this small is 0: the light grazes the surface
EPS_DISTANCE = 1e-9  # default: a light or camera this close to P is "at" P

Quadratic = tuple[float, float, float] | None
NO_LIGHTS = np.zeros((0, 3))  # no directional or spot light: (0, 3) arrays
NO_LIGHTS.flags.writeable = False
NO_SPOT_COS = np.zeros((0, 2))
NO_SPOT_COS.flags.writeable = False


def safe_normalize(v: np.ndarray) -> np.ndarray:
    """(..., 3) unit vectors; those of length <= EPSILON become zero (ambient only).

    Parameters
    ----------
    v : (..., 3) float
        Vectors in any frame.

    Returns
    -------
    numpy.ndarray
        (..., 3) unit vectors, or zero where ``v`` has no direction (lit by ambient only).

    Examples
    --------
    >>> safe_normalize(np.array([[3.0, 0.0, 4.0], [0.0, 0.0, 0.0]]))
    array([[0.6, 0. , 0.8],
           [0. , 0. , 0. ]])
    """
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(length > EPSILON, v / np.where(length > EPSILON, length, 1.0), 0.0)


def attenuation_factor(d: np.ndarray, attenuation: Quadratic = None) -> np.ndarray:
    """fatt(d): 1 (the seed's) or 1/(c0 + c1 d + c2 d^2) for attenuation = (c0, c1, c2).

    Parameters
    ----------
    d : numpy.ndarray
        Distances from the surface point to a light, any shape.
    attenuation : (c0, c1, c2) or None
        The quadratic's coefficients; None for no fall-off.

    Returns
    -------
    numpy.ndarray
        fatt, the shape of ``d``.

    Examples
    --------
    >>> attenuation_factor(np.array([1.0, 2.0]), (1.0, 0.0, 1.0))
    array([0.5, 0.2])
    """
    if attenuation is None:
        return np.ones_like(d)
    c0, c1, c2 = attenuation
    return 1.0 / (c0 + c1 * d + c2 * d * d)


def phong_factor(R: np.ndarray, V: np.ndarray, ncoeff: float) -> np.ndarray:
    """max(R.V, 0)^n for unit R, V, with 0^0 = 1, computed as the shader does.

    1 - R.V = |R - V|^2 / 2 without cancellation, exp(n log(R.V)) without NaN.

    Parameters
    ----------
    R, V : (..., 3) float
        Unit vectors: the mirrored light direction (or N for Blinn) and the direction to
        the camera (or the half vector H).
    ncoeff : float
        The Phong exponent n >= 0.

    Returns
    -------
    numpy.ndarray
        (...,) the factor in [0, 1].

    Examples
    --------
    >>> phong_factor(np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.6, 0.8]), 2.0)
    array(0.64)
    """
    r_dot_v = np.einsum("...j,...j->...", R, V)
    if ncoeff == 0.0:
        return np.ones_like(r_dot_v)  # max(R.V, 0)^0 = 1, R.V <= 0 included
    d = R - V
    x = 0.5 * np.einsum("...j,...j->...", d, d)  # 1 - R.V
    with np.errstate(divide="ignore", invalid="ignore", under="ignore"):
        log_c = np.where(
            x < 0.01,
            -x * (1.0 + x * (0.5 + x * (1.0 / 3.0 + 0.25 * x))),  # log(1 - x)
            np.log(np.where(r_dot_v > 0.0, r_dot_v, 1.0)),
        )
        return np.where(r_dot_v > 0.0, np.exp(ncoeff * log_c), 0.0)


def ambient_light(ka: np.ndarray, Ia: np.ndarray) -> np.ndarray:
    """ka * Ia: the ambient term, (..., 3).

    Parameters
    ----------
    ka : (3,) or (..., 3) float
        Ambient reflectance.
    Ia : (3,) float
        Ambient light intensity.

    Returns
    -------
    numpy.ndarray
        (..., 3), the broadcast of the two.

    Examples
    --------
    >>> ambient_light(np.array([0.5, 0.5, 0.2]), np.array([0.3, 0.3, 0.3]))
    array([0.15, 0.15, 0.06])
    """
    return np.asarray(ka) * np.asarray(Ia)


def light_vector(P: np.ndarray, S: np.ndarray, eps: float) -> tuple[np.ndarray, ...]:
    """Unit directions L (..., L, 3) from P to each light, distances d, and lit = d > eps.

    Parameters
    ----------
    P : (..., 3) float
        Surface points, world space.
    S : (L, 3) float
        Light positions, world space.
    eps : float
        A light within this distance of P does not light it.

    Returns
    -------
    L : numpy.ndarray
        (..., L, 3) unit vectors, world space (zero where not lit).
    d : numpy.ndarray
        (..., L) distances.
    lit : numpy.ndarray
        (..., L) bool.
    """
    to_light = S - P[..., None, :]
    d = np.linalg.norm(to_light, axis=-1)
    lit = d > eps  # a light at P adds nothing
    L = to_light / np.where(lit, d, 1.0)[..., None]
    return L, d, lit


def diffuse_light(
    P: np.ndarray,
    N: np.ndarray,
    kd: np.ndarray,
    S: np.ndarray,
    I0: np.ndarray,
    *,
    attenuation: Quadratic = None,
    eps: float = EPS_DISTANCE,
) -> np.ndarray:
    """kd * sum_i fatt(d_i) I0_i max(N.L_i, 0): the diffuse term, (..., 3).

    Parameters
    ----------
    P : (..., 3) float
        Surface points, world space.
    N : (..., 3) float
        Unit normals at P, world space; a zero normal gets no diffuse or specular light.
    kd : (3,) or (..., 3) float
        Diffuse reflectance.
    S : (L, 3) float
        Light positions, world space.
    I0 : (L, 3) float
        Light intensities (RGB).
    attenuation : (c0, c1, c2) or None
        fatt(d) = 1 / (c0 + c1 d + c2 d^2); None: fatt = 1 (the seed's).
    eps : float
        A light (or the camera) within this distance of P is "at" P and adds nothing.

    Returns
    -------
    numpy.ndarray
        (..., 3), unclamped.

    Examples
    --------
    >>> diffuse_light(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.5, 0.0]),
    ...               np.array([[0.0, 3.0, 4.0]]), np.ones((1, 3)))
    array([0.8, 0.4, 0. ])
    """
    P, N = np.asarray(P, dtype=np.float64), np.asarray(N, dtype=np.float64)
    S, I0 = np.asarray(S, dtype=np.float64).reshape(-1, 3), np.asarray(I0).reshape(-1, 3)
    L, d, lit = light_vector(P, S, eps)
    n_dot_l = np.einsum("...j,...lj->...l", N, L)
    w = np.where(lit, attenuation_factor(d, attenuation) * np.maximum(n_dot_l, 0.0), 0.0)
    return np.asarray(kd) * (w @ I0)


def specular_light(
    P: np.ndarray,
    N: np.ndarray,
    C: np.ndarray,
    ks: np.ndarray,
    ncoeff: float,
    S: np.ndarray,
    I0: np.ndarray,
    *,
    attenuation: Quadratic = None,
    eps: float = EPS_DISTANCE,
    blinn: bool = False,
) -> np.ndarray:
    """ks * sum_i fatt(d_i) I0_i [N.L_i > 0] max(R_i.V, 0)^n: the specular term, (..., 3).

    R_i = 2(N.L_i)N - L_i is the mirror direction of the light, V the unit vector to the
    camera; with ``blinn``, (N.H_i)^n with H_i = normalize(L_i + V) replaces (R_i.V)^n.

    Parameters
    ----------
    P : (..., 3) float
        Surface points, world space.
    N : (..., 3) float
        Unit normals at P, world space; a zero normal gets no diffuse or specular light.
    C : (3,) float
        The camera centre, world space.
    ks : (3,) or (..., 3) float
        Specular reflectance.
    ncoeff : float
        The Phong exponent n >= 0.
    S : (L, 3) float
        Light positions, world space.
    I0 : (L, 3) float
        Light intensities (RGB).
    attenuation : (c0, c1, c2) or None
        fatt(d) = 1 / (c0 + c1 d + c2 d^2); None: fatt = 1 (the seed's).
    eps : float
        A light (or the camera) within this distance of P is "at" P and adds nothing.
    blinn : bool
        The Blinn-Phong half-vector form.

    Returns
    -------
    numpy.ndarray
        (..., 3), unclamped.
    """
    P, N = np.asarray(P, dtype=np.float64), np.asarray(N, dtype=np.float64)
    S, I0 = np.asarray(S, dtype=np.float64).reshape(-1, 3), np.asarray(I0).reshape(-1, 3)
    to_camera = np.asarray(C, dtype=np.float64) - P
    dc = np.linalg.norm(to_camera, axis=-1, keepdims=True)
    seen = dc > eps  # camera at P: no specular
    V = to_camera / np.where(seen, dc, 1.0)
    L, d, lit = light_vector(P, S, eps)
    n_dot_l = np.einsum("...j,...lj->...l", N, L)
    Vl = np.broadcast_to(V[..., None, :], L.shape)
    if blinn:
        Nl = np.broadcast_to(N[..., None, :], L.shape)
        factor = phong_factor(Nl, safe_normalize(L + Vl), ncoeff)  # (N.H)^n
    else:
        R = 2.0 * n_dot_l[..., None] * N[..., None, :] - L
        factor = phong_factor(R, Vl, ncoeff)  # (R.V)^n
    on = lit & (n_dot_l > EPS_COS) & seen  # [N.L > 0]: no highlight from behind
    w = np.where(on, attenuation_factor(d, attenuation) * factor, 0.0)
    return np.asarray(ks) * (w @ I0)


# -- SPEC section 13's light casters: directional and spot lights (lighting.glsl's LIGHT_CASTERS) --


def view_vector(P: np.ndarray, C: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """The unit direction V (..., 3) from P to the camera C (zero where the camera is at P)
    and seen (...,) = |C - P| > eps.

    Parameters
    ----------
    P : (..., 3) float
        Surface points, world space.
    C : (3,) float
        The camera position, world space.
    eps : float
        A camera within this distance of P is "at" P.

    Returns
    -------
    V : numpy.ndarray
        (..., 3) unit vectors, world space (zero where not seen).
    seen : numpy.ndarray
        (...,) bool.

    Examples
    --------
    >>> V, seen = view_vector(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 2.0]]),
    ...                       np.array([0.0, 0.0, 2.0]), 1e-9)
    >>> V, seen
    (array([[0., 0., 1.],
           [0., 0., 0.]]), array([ True, False]))
    """
    to_camera = np.asarray(C, dtype=np.float64) - P
    dc = np.linalg.norm(to_camera, axis=-1, keepdims=True)
    seen = dc > eps
    V = np.where(seen, to_camera / np.where(seen, dc, 1.0), 0.0)
    return V, seen[..., 0]


def caster_light(
    N: np.ndarray,
    L: np.ndarray,
    V: np.ndarray,
    seen: np.ndarray,
    kd: np.ndarray,
    ks: np.ndarray,
    ncoeff: float,
    *,
    terms: Iterable[str] = ("diffuse", "specular"),
    blinn: bool = False,
) -> np.ndarray:
    """Each light seen along unit L (..., L, 3): kd max(N.L, 0) + ks [N.L > 0] max(R.V, 0)^n,
    R = 2(N.L)N - L; no specular where not seen (the camera at P). Returns (..., L, 3).

    The intensity and any fall-off are the caller's: this is each light's colour factor.

    Parameters
    ----------
    N : (..., 3) float
        Unit normals, world space.
    L : (..., L, 3) float
        Unit directions to each light, world space.
    V : (..., 3) float
        Unit directions to the camera (``view_vector``).
    seen : (...,) bool
        Where the camera is not at P.
    kd, ks : (3,) or (..., 3) float
        Diffuse and specular reflectance.
    ncoeff : float
        The Phong exponent n >= 0.
    terms : iterable of str
        Which of ``"diffuse"`` and ``"specular"`` to add.
    blinn : bool
        (N.H)^n with H the unit half vector of L and V, instead of (R.V)^n.

    Returns
    -------
    numpy.ndarray
        (..., L, 3).
    """
    terms = set(terms)
    n_dot_l = np.einsum("...j,...lj->...l", N, L)
    color = np.zeros(L.shape)
    if "diffuse" in terms:
        color = color + np.asarray(kd)[..., None, :] * np.maximum(n_dot_l, 0.0)[..., None]
    if "specular" in terms:
        on = seen[..., None] & (n_dot_l > EPS_COS)  # [N.L > 0]: no highlight from behind
        Vl = np.broadcast_to(V[..., None, :], L.shape)
        if blinn:
            Nl = np.broadcast_to(N[..., None, :], L.shape)
            factor = phong_factor(Nl, safe_normalize(L + Vl), ncoeff)  # (N.H)^n
        else:
            factor = phong_factor(2.0 * n_dot_l[..., None] * N[..., None, :] - L, Vl, ncoeff)
        color = color + np.asarray(ks)[..., None, :] * np.where(on, factor, 0.0)[..., None]
    return color


def directional_light(
    P: np.ndarray,
    N: np.ndarray,
    kd: np.ndarray,
    ks: np.ndarray,
    D: np.ndarray,
    I0: np.ndarray,
    *,
    C: np.ndarray,
    ncoeff: float,
    terms: Iterable[str] = ("diffuse", "specular"),
    eps: float = EPS_DISTANCE,
    blinn: bool = False,
) -> np.ndarray:
    """The suns of SPEC section 13: L = -D at every point, fatt = 1, no distance test, (..., 3).

    Parameters
    ----------
    P : (..., 3) float
        Surface points, world space.
    N : (..., 3) float
        Unit normals at P, world space; a zero normal gets no light.
    kd, ks : (3,) or (..., 3) float
        Diffuse and specular reflectance.
    D : (L, 3) float
        Unit directions the light travels, world space.
    I0 : (L, 3) float
        Light intensities (RGB).
    C, ncoeff, terms, eps, blinn
        As for phong_light; terms picks "diffuse" and "specular".

    Returns
    -------
    numpy.ndarray
        (..., 3), unclamped.

    Examples
    --------
    >>> directional_light(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.5, 0.0]),
    ...                   np.zeros(3), np.array([[0.0, -0.6, -0.8]]), np.ones((1, 3)),
    ...                   C=np.array([0.0, 0.0, 5.0]), ncoeff=1.0)
    array([0.8, 0.4, 0. ])
    """
    P, N = np.asarray(P, dtype=np.float64), np.asarray(N, dtype=np.float64)
    V, seen = view_vector(P, C, eps)
    D = np.asarray(D, dtype=np.float64).reshape(-1, 3)
    L = np.broadcast_to(-D, np.broadcast_shapes(P.shape, N.shape)[:-1] + D.shape)
    color = caster_light(N, L, V, seen, kd, ks, ncoeff, terms=terms, blinn=blinn)
    return np.einsum("...lc,lc->...c", color, np.reshape(I0, (-1, 3)))


def cone_factor(cos_theta: np.ndarray, cos_cone: np.ndarray) -> np.ndarray:
    """The spot cone factor clamp((cos(theta) - cos(outer)) / (cos(inner) - cos(outer)), 0, 1).

    Parameters
    ----------
    cos_theta : (..., L) float
        cos of the angle between each light's axis and the way to the point, (-L).D.
    cos_cone : (L, 2) float
        cos(inner), cos(outer) per light; inner == outer is a hard edge at the outer cone.

    Returns
    -------
    numpy.ndarray
        (..., L) in [0, 1]: 1 inside the inner cone, 0 outside the outer.

    Examples
    --------
    >>> cone_factor(np.array([[1.0], [0.9], [0.5]]), np.array([[0.95, 0.85]]))
    array([[1. ],
           [0.5],
           [0. ]])
    """
    cos_inner, cos_outer = cos_cone[:, 0], cos_cone[:, 1]
    band = cos_inner - cos_outer
    hard = np.where(cos_theta >= cos_outer, 1.0, 0.0)
    soft = np.clip((cos_theta - cos_outer) / np.where(band > 0.0, band, 1.0), 0.0, 1.0)
    return np.where(band > 0.0, soft, hard)


def spot_light(
    P: np.ndarray,
    N: np.ndarray,
    kd: np.ndarray,
    ks: np.ndarray,
    S: np.ndarray,
    D: np.ndarray,
    cos_cone: np.ndarray,
    I0: np.ndarray,
    *,
    C: np.ndarray,
    ncoeff: float,
    terms: Iterable[str] = ("diffuse", "specular"),
    attenuation: Quadratic = None,
    eps: float = EPS_DISTANCE,
    blinn: bool = False,
) -> np.ndarray:
    """The spots of SPEC section 13: a point light's L and fatt(d) times the cone factor, (..., 3).

    Parameters
    ----------
    P : (..., 3) float
        Surface points, world space.
    N : (..., 3) float
        Unit normals at P, world space; a zero normal gets no light.
    kd, ks : (3,) or (..., 3) float
        Diffuse and specular reflectance.
    S : (L, 3) float
        Light positions, world space.
    D : (L, 3) float
        Unit cone axes, world space.
    cos_cone : (L, 2) float
        cos(inner), cos(outer) per light (see cone_factor).
    I0 : (L, 3) float
        Light intensities (RGB).
    C, ncoeff, terms, attenuation, eps, blinn
        As for phong_light; terms picks "diffuse" and "specular".

    Returns
    -------
    numpy.ndarray
        (..., 3), unclamped.

    Examples
    --------
    >>> spot_light(np.zeros(3), np.array([0.0, 0.0, 1.0]), np.ones(3), np.zeros(3),
    ...            np.array([[0.0, 0.0, 2.0]]), np.array([[0.0, 0.0, -1.0]]),
    ...            np.array([[0.9, 0.8]]), np.ones((1, 3)), C=np.array([0.0, 3.0, 3.0]),
    ...            ncoeff=1.0, terms=("diffuse",))
    array([1., 1., 1.])
    """
    P, N = np.asarray(P, dtype=np.float64), np.asarray(N, dtype=np.float64)
    V, seen = view_vector(P, C, eps)
    S = np.asarray(S, dtype=np.float64).reshape(-1, 3)
    L, d, lit = light_vector(P, S, eps)  # a light at P adds nothing
    cone = cone_factor(np.einsum("...lj,lj->...l", -L, D), np.reshape(cos_cone, (-1, 2)))
    w = np.where(lit, attenuation_factor(d, attenuation) * cone, 0.0)
    color = caster_light(N, L, V, seen, kd, ks, ncoeff, terms=terms, blinn=blinn)
    return np.einsum("...l,...lc,lc->...c", w, color, np.reshape(I0, (-1, 3)))


def phong_light(
    P: np.ndarray,
    N: np.ndarray,
    ka: np.ndarray,
    kd: np.ndarray,
    ks: np.ndarray,
    *,
    Ia: np.ndarray,
    C: np.ndarray,
    ncoeff: float,
    S: np.ndarray,
    I0: np.ndarray,
    terms: Iterable[str] = ("ambient", "diffuse", "specular"),
    attenuation: Quadratic = None,
    eps: float = EPS_DISTANCE,
    blinn: bool = False,
    directional_direction: np.ndarray = NO_LIGHTS,
    directional_intensity: np.ndarray = NO_LIGHTS,
    spot_position: np.ndarray = NO_LIGHTS,
    spot_direction: np.ndarray = NO_LIGHTS,
    spot_cos: np.ndarray = NO_SPOT_COS,
    spot_intensity: np.ndarray = NO_LIGHTS,
    functions: Any = None,
    visibility: Mapping[str, np.ndarray] | None = None,
) -> np.ndarray:
    """ambient + diffuse + specular (the terms asked for), unclamped: (..., 3).

    The one sum of the NumPy side: the reference, a user's ShadingModel
    (``model.NumpyLighting``, through ``functions``) and the error budget's estimate all
    add their terms here.

    Parameters
    ----------
    P : (..., 3) float
        Surface points, world space.
    N : (..., 3) float
        Unit normals at P, world space; a zero normal gets no diffuse or specular light.
    ka, kd, ks : (3,) or (..., 3) float
        Ambient, diffuse and specular reflectance.
    Ia : (3,) float
        Ambient light intensity.
    C : (3,) float
        The camera centre, world space.
    ncoeff : float
        The Phong exponent n >= 0.
    S : (L, 3) float
        Point light positions, world space.
    I0 : (L, 3) float
        Point light intensities (RGB).
    terms : iterable of str
        Which of "ambient", "diffuse", "specular" to add.
    attenuation : (c0, c1, c2) or None
        fatt(d) = 1 / (c0 + c1 d + c2 d^2); None: fatt = 1 (the seed's).
    eps : float
        A light (or the camera) within this distance of P is "at" P and adds nothing.
    blinn : bool
        The Blinn-Phong half-vector form of the specular term.
    directional_direction, directional_intensity : (Ld, 3) float
        The suns of SPEC section 13 (Scene.light_arrays): unit directions the light travels,
        intensities; empty for none.
    spot_position, spot_direction, spot_intensity : (Ls, 3) float
        The spot lights (Scene.spot_S and Scene.light_arrays): positions, unit axes,
        intensities; empty for none.
    spot_cos : (Ls, 2) float
        cos(inner), cos(outer) of each spot light's cone.
    functions : object, optional
        Whose ``ambient_light``, ``diffuse_light`` and ``specular_light`` give the point
        lights' terms (a user's, ``model.NumpyLighting``), and whose
        ``directional_light`` and ``spot_light``, where it has them, the casters'; default
        this module's.
    visibility : mapping of str to (..., L) float, optional
        SPEC section 14: per light kind (``"point"``, ``"directional"``, ``"spot"``),
        each light's visibility at P; each light's diffuse and specular share is
        multiplied by it (lighting.glsl multiplies its I0), ambient never. None: all 1.

    Returns
    -------
    numpy.ndarray
        (..., 3) the colour, unclamped: it can exceed 1 where terms and lights add up.
    """
    if visibility is not None:
        return _shadowed(
            P, N, ka, kd, ks, visibility, Ia=Ia, C=C, ncoeff=ncoeff, S=S, I0=I0,
            terms=terms, attenuation=attenuation, eps=eps, blinn=blinn,
            directional_direction=directional_direction,
            directional_intensity=directional_intensity, spot_position=spot_position,
            spot_direction=spot_direction, spot_cos=spot_cos, spot_intensity=spot_intensity,
            functions=functions,
        )  # fmt: skip
    ambient, diffuse, specular = (
        (ambient_light, diffuse_light, specular_light)
        if functions is None
        else (functions.ambient_light, functions.diffuse_light, functions.specular_light)
    )
    suns = getattr(functions, "directional_light", directional_light)
    spots = getattr(functions, "spot_light", spot_light)
    terms = set(terms)
    P = np.asarray(P, dtype=np.float64)
    color = np.zeros(np.broadcast_shapes(P.shape, np.shape(N)))
    if "ambient" in terms:
        color = color + ambient(ka, Ia)
    if len(S) and "diffuse" in terms:
        color = color + diffuse(P, N, kd, S, I0, attenuation=attenuation, eps=eps)
    if len(S) and "specular" in terms:
        color = color + specular(
            P, N, C, ks, ncoeff, S, I0, attenuation=attenuation, eps=eps, blinn=blinn
        )
    lit = terms & {"diffuse", "specular"}
    view: dict[str, Any] = dict(C=C, ncoeff=ncoeff, terms=terms, eps=eps, blinn=blinn)
    if len(directional_direction) and lit:
        color = color + suns(P, N, kd, ks, directional_direction, directional_intensity, **view)
    if len(spot_position) and lit:
        color = color + spots(
            P, N, kd, ks, spot_position, spot_direction, spot_cos, spot_intensity,
            attenuation=attenuation, **view,
        )  # fmt: skip
    return color


def fragment_normal(
    interpolated: np.ndarray, normalize: Callable[[np.ndarray], np.ndarray] = safe_normalize
) -> np.ndarray:
    """phong.frag's N at each fragment: the interpolated world normal, renormalised
    (SPEC section 6); a zero one stays zero.

    Parameters
    ----------
    interpolated : (..., 3) float
        The normals interpolated across the triangle, world space (shorter than 1 inside
        it).
    normalize : callable
        The ``safe_normalize`` to use (a shading model's NumPy may replace it).

    Returns
    -------
    numpy.ndarray
        (..., 3) unit normals, or zero where ``interpolated`` has no direction.

    Examples
    --------
    >>> fragment_normal(np.array([[0.0, 0.0, 0.5]]))
    array([[0., 0., 1.]])
    """
    return normalize(interpolated)


def world_position(position: np.ndarray, world_from_object: np.ndarray) -> np.ndarray:
    """camera.glsl's lighting point: a vertex buffer's position taken to world space by
    the pose (SPEC section 8), ``(u_world_from_object * vec4(p, 1.0)).xyz``.

    Parameters
    ----------
    position : (..., 3) float
        Buffer coordinates: object space, relative to the mesh's centre.
    world_from_object : (4, 4) float
        The pose as the shaders get it (``prepare.DrawItem.world_from_local``: its linear
        part; world space is relative to the object's centre, so its translation is 0).

    Returns
    -------
    numpy.ndarray
        (..., 3) float64, world space relative to the object's centre.

    Examples
    --------
    >>> world_position(np.array([[1.0, 2.0, 3.0]]), np.diag([2.0, 1.0, 1.0, 1.0]))
    array([[2., 2., 3.]])
    """
    M = np.asarray(world_from_object, dtype=np.float64)
    return np.asarray(position, dtype=np.float64) @ M[:3, :3].T + M[:3, 3]


def world_normal(
    normal: np.ndarray, world_from_object: np.ndarray, normal_from_object: np.ndarray
) -> np.ndarray:
    """camera.glsl's normal transform: a buffer's normal taken to world space by the
    normal matrix, ``u_normal_from_object * n``, not by the pose (SPEC section 8).

    Parameters
    ----------
    normal : (..., 3) float
        Object-space normals, unit or zero.
    world_from_object : (4, 4) float
        The pose (``world_position``'s): unused here, given so that a replacement (a
        known mistake's) may transform by it.
    normal_from_object : (3, 3) float
        The normal matrix (``scene.Object.normal_matrix``): the rotation of a rigid pose,
        the inverse transpose of a scaled one's linear part.

    Returns
    -------
    numpy.ndarray
        (..., 3) float64 world-space normals, not renormalised (the shaders renormalise).

    Examples
    --------
    >>> world_normal(np.array([[1.0, 1.0, 0.0]]), np.eye(4), np.diag([0.5, 1.0, 1.0]))
    array([[0.5, 1. , 0. ]])
    """
    return np.asarray(normal, dtype=np.float64) @ np.asarray(normal_from_object).T


def _shadowed(
    P: np.ndarray,
    N: np.ndarray,
    ka: np.ndarray,
    kd: np.ndarray,
    ks: np.ndarray,
    visibility: Mapping[str, np.ndarray],
    **light: Any,
) -> np.ndarray:
    """phong_light with each light's diffuse and specular share times its visibility
    (SPEC section 14): the ambient term, then each light on its own, scaled."""
    terms = set(light.pop("terms"))
    none = {
        "S": NO_LIGHTS, "I0": NO_LIGHTS, "directional_direction": NO_LIGHTS,
        "directional_intensity": NO_LIGHTS, "spot_position": NO_LIGHTS,
        "spot_direction": NO_LIGHTS, "spot_cos": NO_SPOT_COS, "spot_intensity": NO_LIGHTS,
    }  # fmt: skip
    color = phong_light(P, N, ka, kd, ks, **{**light, **none, "terms": terms & {"ambient"}})
    lit = terms - {"ambient"}
    if not lit:
        return color
    kinds = {
        "point": ("S", "I0"),
        "directional": ("directional_direction", "directional_intensity"),
        "spot": ("spot_position", "spot_direction", "spot_cos", "spot_intensity"),
    }
    for kind, names in kinds.items():
        arrays = [np.asarray(light[name]) for name in names]
        vis = visibility.get(kind)
        for i in range(len(arrays[0])):
            one = {name: a[i : i + 1] for name, a in zip(names, arrays, strict=True)}
            share = phong_light(P, N, ka, kd, ks, **{**light, **none, **one, "terms": lit})
            color = color + (share if vis is None else vis[..., i, None] * share)
    return color
