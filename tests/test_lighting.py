"""Per-term analytic cases of SPEC section 4, run through one helper over both
implementations: glshade.lighting (NumPy) and the GLSL shaders (flat-shaded patch)."""

from __future__ import annotations

import numpy as np
import pytest

from glshade import lighting

from .helpers import patch_scene, shade_gl, shade_numpy

UP = np.array([0.0, 0.0, 1.0])
ORIGIN = np.zeros(3)
KA, KD, KS = np.array([0.2, 0.3, 0.4]), np.array([0.5, 0.6, 0.7]), np.array([0.9, 0.8, 0.7])
I0 = np.array([1.0, 0.5, 0.25])


@pytest.fixture(params=["numpy", "gl"])
def shade(request):
    if request.param == "numpy":
        return shade_numpy
    return shade_gl(request.getfixturevalue("renderer"))


def light_at(angle_deg: float, distance: float = 5.0, azimuth_deg: float = 0.0) -> np.ndarray:
    """A light at ``angle_deg`` from the +z normal, in the x-z plane rotated by azimuth."""
    t, a = np.radians(angle_deg), np.radians(azimuth_deg)
    return distance * np.array([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.cos(t)])


def scene(S, C=(0.3, -2.0, 4.0), **kw):
    return patch_scene(ORIGIN, UP, C, S, I0, ka=KA, kd=KD, ks=KS, **kw)


@pytest.mark.parametrize("angle", [0.0, 45.0, 90.0, 120.0, 180.0])
def test_diffuse_is_kd_i0_cos_angle(shade, angle):
    got = shade(scene(light_at(angle)), terms="diffuse")
    want = KD * I0 * max(np.cos(np.radians(angle)), 0.0)
    np.testing.assert_allclose(got, want, atol=2e-6)


def test_ambient_is_ka_ia(shade):
    np.testing.assert_allclose(shade(scene(light_at(30)), terms="ambient"), KA * 1.0, atol=1e-7)


@pytest.mark.parametrize("n", [1.0, 8.0, 50.0])
def test_specular_in_the_mirror_direction_is_ks_i0(shade, n):
    S = light_at(40.0, azimuth_deg=0.0)
    C = light_at(40.0, distance=3.0, azimuth_deg=180.0)  # the mirror of S about N
    got = shade(scene(S, C=C, ncoeff=n), terms="specular")
    np.testing.assert_allclose(got, KS * I0, atol=2e-5)


@pytest.mark.parametrize("n", [1.0, 4.0, 9.0])
def test_specular_off_the_mirror_direction_is_cos_power(shade, n):
    S = light_at(30.0, azimuth_deg=0.0)
    C = light_at(60.0, distance=3.0, azimuth_deg=180.0)  # 30 degrees past the mirror ray
    got = shade(scene(S, C=C, ncoeff=n), terms="specular")
    np.testing.assert_allclose(got, KS * I0 * np.cos(np.radians(30.0)) ** n, atol=2e-5)


@pytest.mark.parametrize("n", [2.0, 3.0])
def test_specular_away_from_the_mirror_direction_is_zero(shade, n):
    S = light_at(45.0, azimuth_deg=0.0)
    C = light_at(60.0, 3.0, azimuth_deg=0.0)  # on the light's side: R.V < 0, odd and even n
    assert np.all(shade(scene(S, C=C, ncoeff=n), terms="specular") == 0.0)


def test_light_behind_the_surface_adds_nothing(shade):
    S = light_at(150.0)
    C = light_at(150.0, 3.0, azimuth_deg=180.0)  # the camera is behind the surface too
    got = shade(scene(S, C=C, ncoeff=2.0), terms="diffuse+specular")
    assert np.all(got == 0.0)


def test_all_is_the_sum_of_the_terms(shade):
    sc = scene(light_at(20.0), ncoeff=5.0)
    parts = sum(shade(sc, terms=t) for t in ("ambient", "diffuse", "specular"))
    np.testing.assert_allclose(shade(sc, terms="all"), parts, atol=1e-6)


def test_several_lights_add_up(shade):
    S = np.stack([light_at(20.0), light_at(60.0, 3.0, 90.0)])
    both = patch_scene(
        ORIGIN, UP, (0.3, -2.0, 4.0), S, np.stack([I0, I0[::-1]]), ka=KA, kd=KD, ks=KS
    )
    one = patch_scene(ORIGIN, UP, (0.3, -2.0, 4.0), S[0], I0, ka=KA, kd=KD, ks=KS)
    two = patch_scene(ORIGIN, UP, (0.3, -2.0, 4.0), S[1], I0[::-1], ka=KA, kd=KD, ks=KS)
    for t in ("diffuse", "specular"):
        np.testing.assert_allclose(
            shade(both, terms=t), shade(one, terms=t) + shade(two, terms=t), atol=1e-6
        )


@pytest.mark.parametrize("coeffs", [(0.0, 0.0, 1.0), (1.0, 0.5, 0.25)])
def test_attenuation_divides_by_the_quadratic(shade, coeffs):
    d = 4.0
    sc = scene(light_at(0.0, distance=d))
    c0, c1, c2 = coeffs
    got = shade(sc, terms="diffuse", attenuation=coeffs)
    np.testing.assert_allclose(got, KD * I0 / (c0 + c1 * d + c2 * d * d), rtol=1e-5)


def test_ncoeff_zero_gives_one_wherever_n_dot_l_is_positive(shade):
    S = light_at(45.0)
    C = light_at(60.0, 3.0, azimuth_deg=0.0)  # R.V < 0: still 0^0 = 1
    np.testing.assert_allclose(
        shade(scene(S, C=C, ncoeff=0.0), terms="specular"), KS * I0, atol=1e-6
    )


@pytest.mark.parametrize("n", [1e4, 1e6])
def test_huge_ncoeff_underflows_cleanly(shade, n):
    S = light_at(30.0)
    C = light_at(35.0, 3.0, azimuth_deg=180.0)  # 5 degrees off the mirror ray
    got = shade(scene(S, C=C, ncoeff=n), terms="specular")
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, KS * I0 * np.cos(np.radians(5.0)) ** n, atol=1e-12)


@pytest.mark.parametrize(("off_deg", "n"), [(5.7, 200.0), (1.8, 2000.0), (0.57, 2e4)])
def test_specular_next_to_the_mirror_direction_is_cos_power(shade, off_deg, n):
    """Where 1 - R.V < 0.01, log(R.V) comes from a series in 1 - R.V (phong_factor); here
    n (1 - R.V) is about 1, so a wrong series term would move the result by n x^2/2 = 2e-3."""
    S = light_at(30.0, azimuth_deg=0.0)
    C = light_at(30.0 + off_deg, distance=3.0, azimuth_deg=180.0)  # off_deg past the mirror
    got = shade(scene(S, C=C, ncoeff=n), terms="specular")
    want = KS * I0 * np.cos(np.radians(off_deg)) ** n
    assert 0.3 < want[0] / KS[0] < 0.4
    np.testing.assert_allclose(got, want, rtol=5e-5)


@pytest.mark.parametrize("n", [300.0, 700.0])
def test_specular_at_the_end_of_the_series_is_cos_power(shade, n):
    """1 - R.V = 0.0097, just below the series' switch at 0.01, where its x^3/3 term
    counts most: a wrong third coefficient (1/4) moves the result by n x^3/12 = 5e-5
    relative at n = 700; measured on llvmpipe: 1.8e-6."""
    S = light_at(30.0, azimuth_deg=0.0)
    C = light_at(38.0, distance=3.0, azimuth_deg=180.0)  # 8 degrees past the mirror ray
    got = shade(scene(S, C=C, ncoeff=n), terms="specular")
    np.testing.assert_allclose(got, KS * I0 * np.cos(np.radians(8.0)) ** n, rtol=1e-5)


def test_specular_past_the_series_is_cos_power(shade):
    """1 - R.V = 0.09, past the series' switch: log(R.V) itself; the series there would
    be off by n x^5/5 = 4e-5 relative at n = 30."""
    S = light_at(30.0, azimuth_deg=0.0)
    C = light_at(54.5, distance=3.0, azimuth_deg=180.0)  # 24.5 degrees past the mirror ray
    got = shade(scene(S, C=C, ncoeff=30.0), terms="specular")
    np.testing.assert_allclose(got, KS * I0 * np.cos(np.radians(24.5)) ** 30.0, rtol=1e-5)


def test_phong_factor_is_float64_pow_next_to_the_highlight():
    """max(R.V, 0)^n against float64 pow for 1 - R.V in [0, 0.02] (both branches of the
    series switch at 0.01) and n up to 1e6, to 1e-6 relative wherever the power is above
    1e-300 (below it, a colour's contribution is 0 in every output)."""
    x = np.concatenate([[0.0], np.geomspace(1e-9, 0.02, 500), np.linspace(0.0095, 0.0105, 101)])
    t = np.arccos(1.0 - x)
    R = np.broadcast_to([0.0, 0.0, 1.0], (len(x), 3))
    V = np.stack([np.sin(t), np.zeros_like(t), np.cos(t)], axis=1)
    r_dot_v = V[:, 2]
    for n in (1.0, 2.0, 4.0, 12.0, 100.0, 1e3, 1e4, 1e5, 1e6):
        got = lighting.phong_factor(R, V, n)
        want = r_dot_v**n
        big = want > 1e-300
        assert big.sum() > 50, n
        np.testing.assert_allclose(got[big], want[big], rtol=1e-6, atol=0, err_msg=f"n = {n}")
        assert np.all(got[~big] < 1e-290) and np.all(got >= 0), n


# NumPy-only properties of the building blocks ------------------------------------------


def test_zero_normal_is_ambient_only():
    P = np.zeros((1, 3))
    N = lighting.safe_normalize(np.zeros((1, 3)))
    S, I1 = np.array([[0.0, 0.0, 1.0]]), np.ones((1, 3))
    out = lighting.phong_light(
        P, N, KA, KD, KS, Ia=np.ones(3), C=np.array([0, 0, 2.0]), ncoeff=0.0, S=S, I0=I1
    )
    np.testing.assert_array_equal(out[0], KA)


def test_light_at_the_point_and_camera_at_the_point_add_nothing():
    P = np.zeros((1, 3))
    N = np.array([[0.0, 0.0, 1.0]])
    assert np.all(lighting.diffuse_light(P, N, KD, P, np.ones((1, 3))) == 0)
    spec = lighting.specular_light(P, N, P[0], KS, 2.0, np.array([[0, 0, 1.0]]), np.ones((1, 3)))
    assert np.all(spec == 0) and np.all(np.isfinite(spec))


def test_vectorised_shapes_broadcast():
    P = np.random.default_rng(0).normal(size=(4, 5, 3))
    N = lighting.safe_normalize(P)
    S, I1 = np.array([[3.0, 0, 0], [0, 3.0, 0]]), np.ones((2, 3))
    assert lighting.diffuse_light(P, N, np.ones((4, 5, 3)), S, I1).shape == (4, 5, 3)
    assert lighting.specular_light(P, N, np.zeros(3) + 5, KS, 4.0, S, I1).shape == (4, 5, 3)
    assert lighting.ambient_light(KA, np.ones(3)).shape == (3,)


def test_blinn_uses_the_half_vector():
    P, N = np.zeros(3), np.array([0.0, 0.0, 1.0])
    S, C = light_at(30.0), light_at(50.0, 3.0, azimuth_deg=180.0)
    H = lighting.safe_normalize(S / np.linalg.norm(S) + C / np.linalg.norm(C))
    got = lighting.specular_light(P, N, C, KS, 4.0, S[None], I0[None], blinn=True)
    np.testing.assert_allclose(got, KS * I0 * np.dot(N, H) ** 4.0)
