"""The Phong reflection model of SPEC section 4 in NumPy, float64.

This module mirrors shaders/lighting.glsl function by function and line by line; the
CPU reference renderer and the tests call it. Argument order follows the assignment
(ambientLight, diffuseLight, specularLight). What the shaders read from uniforms
(attenuation, the distance epsilon, Blinn) comes in here as keywords.

Shapes: P, N (..., 3) world space (N unit or zero); S, I0 (L, 3); ka, kd, ks (3,) or
(..., 3); every function returns (..., 3).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

EPSILON = 1e-6  # a shorter normal has no orientation
EPS_COS = 1e-6  # N.L this small is 0: the light grazes the surface
EPS_DISTANCE = 1e-9  # default: a light or camera this close to P is "at" P

Quadratic = tuple[float, float, float] | None


def safe_normalize(v: np.ndarray) -> np.ndarray:
    """(..., 3) unit vectors; those of length <= EPSILON become zero (ambient only)."""
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(length > EPSILON, v / np.where(length > EPSILON, length, 1.0), 0.0)


def attenuation_factor(d: np.ndarray, attenuation: Quadratic = None) -> np.ndarray:
    """fatt(d): 1 (the seed's) or 1/(c0 + c1 d + c2 d^2) for attenuation = (c0, c1, c2)."""
    if attenuation is None:
        return np.ones_like(d)
    c0, c1, c2 = attenuation
    return 1.0 / (c0 + c1 * d + c2 * d * d)


def phong_factor(R: np.ndarray, V: np.ndarray, ncoeff: float) -> np.ndarray:
    """max(R.V, 0)^n for unit R, V (..., 3), with 0^0 = 1, computed as the shader does:
    1 - R.V = |R - V|^2 / 2 without cancellation, exp(n log(R.V)) without NaN."""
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
    """ka * Ia: (..., 3)."""
    return np.asarray(ka) * np.asarray(Ia)


def light_vector(P: np.ndarray, S: np.ndarray, eps: float) -> tuple[np.ndarray, ...]:
    """Unit directions L (..., L, 3) from P to each light, distances d, and lit = d > eps."""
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
    """kd * sum_i fatt(d_i) I0_i max(N.L_i, 0): (..., 3)."""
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
    """ks * sum_i fatt(d_i) I0_i [N.L_i > 0] max(R_i.V, 0)^n, R_i = 2(N.L_i)N - L_i: (..., 3)."""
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
) -> np.ndarray:
    """ambient + diffuse + specular (the terms asked for), unclamped: (..., 3)."""
    terms = set(terms)
    P = np.asarray(P, dtype=np.float64)
    color = np.zeros(np.broadcast_shapes(P.shape, np.shape(N)))
    if "ambient" in terms:
        color = color + ambient_light(ka, Ia)
    if len(S) and "diffuse" in terms:
        color = color + diffuse_light(P, N, kd, S, I0, attenuation=attenuation, eps=eps)
    if len(S) and "specular" in terms:
        color = color + specular_light(
            P, N, C, ks, ncoeff, S, I0, attenuation=attenuation, eps=eps, blinn=blinn
        )
    return color
