"""Each factor of each formula held against its paper at interior angles, where a wrong constant
shows.

At normal and grazing incidence most constants cancel: (1 - cos θ)^5 and (1 - cos θ)^4 are both
0 at θ = 0 and both 1 at θ = 90°, so a check there cannot tell a Schlick exponent of 4 from 5.
The angles here are interior (30° to 75°), and each reference value is scalar Python (math,
cmath, fractions) written from the paper's own form of the formula (angles, tangents, Snell's
law), not from brdfviz's helpers. A comment by each test says which constants it pins and how
far a changed one moves the value (always by far more than the tolerance).

The assembled Cook-Torrance model is checked through both backends, so a formula changed in
the numpy reference and its numba twin alike (which test_kernels.py, holding them equal,
cannot see) fails here.
"""

import cmath
import math
from fractions import Fraction

import numpy as np
import pytest

from brdfviz import make_brdf
from brdfviz.brdf.facets import (d_beckmann, d_ggx, fresnel_conductor, fresnel_dielectric,
                                     fresnel_schlick, g1_over_cos_beckmann, g1_over_cos_ggx)
from brdfviz.brdf.oren_nayar import oren_nayar_ab
from brdfviz.lights import make_light

DEG = math.pi / 180
BACKENDS = ["numpy", "numba"]


def direction(theta, phi):
    """The unit vector at polar angle θ from +z and azimuth φ from +x (radians)."""
    s = math.sin(theta)
    return (s * math.cos(phi), s * math.sin(phi), math.cos(theta))


def angles(w):
    """(θ, φ) of a unit vector."""
    return math.acos(w[2]), math.atan2(w[1], w[0])


def half(wi, wo):
    s = [a + b for a, b in zip(wi, wo)]
    n = math.sqrt(sum(c * c for c in s))
    return tuple(c / n for c in s)


def rows(*ws):
    return np.array(ws, dtype=np.float64)


# ---- Walter, Marschner, Li & Torrance 2007, in the paper's angle form ----------------------
# The isotropic forms are eqs. 25-26 (Beckmann D and the exact Smith G1 with erf; eq. 27 is
# the rational approximation, which the library does not use) and eqs. 33-34 (GGX). The
# anisotropic forms replace 1/α² in the slope term by cos²φ/αx² + sin²φ/αy² and α² in Λ by
# αx² cos²φ + αy² sin²φ, with πα² becoming π αx αy (Heitz 2014, "Understanding the
# Masking-Shadowing Function in Microfacet-Based BRDFs", JCGT 3(2), Sec. 5).

def slope_term(theta, phi, ax, ay):
    """tan²θ (cos²φ/αx² + sin²φ/αy²)."""
    return math.tan(theta) ** 2 * (math.cos(phi) ** 2 / ax ** 2 + math.sin(phi) ** 2 / ay ** 2)


def alpha_along(phi, ax, ay):
    """α(φ) = sqrt(αx² cos²φ + αy² sin²φ), the roughness seen in azimuth φ."""
    return math.sqrt(ax ** 2 * math.cos(phi) ** 2 + ay ** 2 * math.sin(phi) ** 2)


def paper_d_ggx(theta, phi, ax, ay):
    """Walter eq. 33: α² / (π cos⁴θ (α² + tan²θ)²), = 1 / (π α² cos⁴θ (1 + tan²θ/α²)²)."""
    return 1 / (math.pi * ax * ay * math.cos(theta) ** 4 * (1 + slope_term(theta, phi, ax, ay)) ** 2)


def paper_d_beckmann(theta, phi, ax, ay):
    """Walter eq. 25: exp(-tan²θ/α²) / (π α² cos⁴θ)."""
    return math.exp(-slope_term(theta, phi, ax, ay)) / (math.pi * ax * ay * math.cos(theta) ** 4)


def paper_g1_ggx(theta, phi, ax, ay):
    """Walter eq. 34: 2 / (1 + sqrt(1 + α² tan²θ))."""
    return 2 / (1 + math.sqrt(1 + alpha_along(phi, ax, ay) ** 2 * math.tan(theta) ** 2))


def paper_g1_beckmann(theta, phi, ax, ay):
    """Walter eq. 26: 2 / (1 + erf(a) + exp(-a²)/(a √π)), a = 1/(α tan θ)."""
    a = 1 / (alpha_along(phi, ax, ay) * math.tan(theta))
    return 2 / (1 + math.erf(a) + math.exp(-a * a) / (a * math.sqrt(math.pi)))


# interior half vectors and roughnesses: isotropic and anisotropic, off both tangent axes
D_CASES = [(40 * DEG, 0.0, 0.5, 0.5), (25 * DEG, 1.1, 0.3, 0.3), (55 * DEG, 0.7, 0.3, 0.8),
           (30 * DEG, 2.5, 0.9, 0.2), (70 * DEG, -0.4, 1.5, 0.6)]


class TestNormalDistributions:
    # A changed constant of D (π, a square, the 1 in 1 + tan²θ/α², an αx for an αy) moves the
    # value by at least 0.05 % (π -> 3.14) and mostly by tens of per cent; the tolerance is 1e-12.
    def test_ggx_hand_value(self):
        # α = 1/2, cos θ = 4/5 (tan θ = 3/4): D = α² / (π cos⁴θ (α² + tan²θ)²) = (625/676)/π
        a, c, t = Fraction(1, 2), Fraction(4, 5), Fraction(3, 4)
        exact = a ** 2 / (c ** 4 * (a ** 2 + t ** 2) ** 2)
        assert exact == Fraction(625, 676)
        h = rows((0.6, 0.0, 0.8))
        assert d_ggx(h, 0.5, 0.5)[0] == pytest.approx(float(exact) / math.pi, rel=1e-14)

    def test_beckmann_hand_value(self):
        # α = 1/2, cos θ = 4/5: D = exp(-(3/4)²/(1/2)²) / (π (1/2)² (4/5)⁴) = exp(-9/4) (625/64)/π
        h = rows((0.0, 0.6, 0.8))
        assert d_beckmann(h, 0.5, 0.5)[0] == pytest.approx(
            math.exp(-2.25) * 625 / 64 / math.pi, rel=1e-14)

    @pytest.mark.parametrize("theta, phi, ax, ay", D_CASES)
    def test_ggx_angle_form(self, theta, phi, ax, ay):
        h = rows(direction(theta, phi))
        assert d_ggx(h, ax, ay)[0] == pytest.approx(paper_d_ggx(theta, phi, ax, ay), rel=1e-12)

    @pytest.mark.parametrize("theta, phi, ax, ay", D_CASES)
    def test_beckmann_angle_form(self, theta, phi, ax, ay):
        h = rows(direction(theta, phi))
        assert d_beckmann(h, ax, ay)[0] == pytest.approx(
            paper_d_beckmann(theta, phi, ax, ay), rel=1e-12)

    def test_anisotropy_follows_the_axes(self):
        # αx belongs to x: a half vector tilted along x sees αx only
        hx, hy = rows(direction(0.5, 0.0)), rows(direction(0.5, math.pi / 2))
        for d in (d_ggx, d_beckmann):
            assert d(hx, 0.2, 0.7)[0] == pytest.approx(d(hy, 0.7, 0.2)[0], rel=1e-12)
            assert d(hx, 0.2, 0.7)[0] != pytest.approx(d(hy, 0.2, 0.7)[0], rel=1e-2)


class TestSmithMasking:
    # G1 = cos θ · (G1/cos θ) from the library against eq. 34 / eq. 26. The 2 of GGX's
    # 2/(1 + sqrt(...)), the erf and exp(-a²)/(a√π) terms and the α of the azimuth are each
    # worth more than 1 % here; tolerance 1e-12.
    def test_ggx_hand_value(self):
        # α = 1, tan θ = 3/4: sqrt(1 + 9/16) = 5/4, so G1 = 2/(1 + 5/4) = 8/9
        w = rows((0.6, 0.0, 0.8))
        assert g1_over_cos_ggx(w, 1.0, 1.0)[0] * 0.8 == pytest.approx(8 / 9, rel=1e-14)

    @pytest.mark.parametrize("theta, phi, ax, ay", D_CASES)
    def test_ggx_angle_form(self, theta, phi, ax, ay):
        w = rows(direction(theta, phi))
        assert g1_over_cos_ggx(w, ax, ay)[0] * math.cos(theta) == pytest.approx(
            paper_g1_ggx(theta, phi, ax, ay), rel=1e-12)

    @pytest.mark.parametrize("theta, phi, ax, ay", D_CASES)
    def test_beckmann_angle_form(self, theta, phi, ax, ay):
        w = rows(direction(theta, phi))
        assert g1_over_cos_beckmann(w, ax, ay)[0] * math.cos(theta) == pytest.approx(
            paper_g1_beckmann(theta, phi, ax, ay), rel=1e-12)

    def test_beckmann_is_the_exact_form_not_the_rational_one(self):
        # at a = 1/(α tan θ) = 0.6 Walter's eq. 27 differs from eq. 26 by 0.29 %
        theta = math.atan(1 / 0.6)
        g1 = g1_over_cos_beckmann(rows(direction(theta, 0.0)), 1.0, 1.0)[0] * math.cos(theta)
        a = 0.6
        rational = (3.535 * a + 2.181 * a * a) / (1 + 2.276 * a + 2.577 * a * a)
        assert g1 == pytest.approx(0.8849979329591349, rel=1e-12)   # eq. 26 at a = 0.6
        assert abs(g1 / rational - 1) > 2e-3


# ---- Fresnel ---------------------------------------------------------------------------------

def born_wolf_dielectric(theta_i, eta):
    """Unpolarized reflectance from Fresnel's equations in angle form (Born & Wolf, Principles
    of Optics, Sec. 1.5.2) with Snell's law sin θt = sin θi / η; 1 beyond the critical angle."""
    s = math.sin(theta_i) / eta
    if s >= 1:
        return 1.0
    theta_t = math.asin(s)
    if theta_i == 0:
        return ((eta - 1) / (eta + 1)) ** 2
    rs = (math.sin(theta_i - theta_t) / math.sin(theta_i + theta_t)) ** 2
    rp = (math.tan(theta_i - theta_t) / math.tan(theta_i + theta_t)) ** 2
    return (rs + rp) / 2


def pbrt3_conductor(cos_i, eta, k):
    """Unpolarized reflectance of a conductor η + ik in the real a², b² form of pbrt-v3's
    FrConductor (Pharr, Jakob & Humphreys, PBR 3rd ed., Sec. 8.2.1; after Born & Wolf 14.2):
    Rs = (a² + b² - 2a cos θ + cos²θ)/(a² + b² + 2a cos θ + cos²θ),
    Rp = Rs (cos²θ (a² + b²) - 2a cos θ sin²θ + sin⁴θ)/(cos²θ (a² + b²) + 2a cos θ sin²θ + sin⁴θ),
    with a² + b² = sqrt((η² - k² - sin²θ)² + 4η²k²) and 2a² = (a² + b²) + η² - k² - sin²θ."""
    c2 = cos_i * cos_i
    s2 = 1 - c2
    t0 = eta * eta - k * k - s2
    a2b2 = math.sqrt(t0 * t0 + 4 * eta * eta * k * k)
    a = math.sqrt(0.5 * (a2b2 + t0))
    t1, t2 = a2b2 + c2, 2 * cos_i * a
    rs = (t1 - t2) / (t1 + t2)
    t3, t4 = c2 * a2b2 + s2 * s2, t2 * s2
    rp = rs * (t3 - t4) / (t3 + t4)
    return (rs + rp) / 2


def complex_snell_conductor(cos_i, eta, k):
    """The same reflectance from complex Snell's law, written with cmath (a second route)."""
    n = complex(eta, k)
    sin_i = math.sqrt(1 - cos_i * cos_i)
    cos_t = cmath.sqrt(1 - (sin_i / n) ** 2)
    rs = (cos_i - n * cos_t) / (cos_i + n * cos_t)
    rp = (n * cos_i - cos_t) / (n * cos_i + cos_t)
    return (abs(rs) ** 2 + abs(rp) ** 2) / 2


# gold and aluminium at 650/550/450 nm (approximate n, k), and a purely imaginary case
METALS = [((0.18, 0.42, 1.37), (3.42, 2.35, 1.80)), ((1.49, 0.96, 0.62), (7.82, 6.69, 5.26)),
          ((1.0, 1.0, 1.0), (1.0, 2.0, 4.0))]


class TestFresnel:
    def test_schlick_hand_values(self):
        # Schlick 1994 eq. 24, F = f0 + (1 - f0)(1 - cos θ)^5. At cos θ = 1/2 and f0 = 0.04:
        # 0.04 + 0.96/32 = 0.07 exactly (an exponent of 4 gives 0.1, of 6 0.055).
        assert Fraction(1, 25) + Fraction(24, 25) * Fraction(1, 2) ** 5 == Fraction(7, 100)
        c = np.array([0.5, 0.2, 0.75])
        f0 = 0.04
        np.testing.assert_allclose(fresnel_schlick(c, f0),
                                   [0.07, 0.04 + 0.96 * 0.8 ** 5, 0.04 + 0.96 * 0.25 ** 5],
                                   rtol=1e-14)
        # per channel: f0 = 0.9 at cos θ = 0.2 -> 0.9 + 0.1 · 0.32768
        assert fresnel_schlick(np.array([0.2]), 0.9)[0] == pytest.approx(0.932768, rel=1e-14)

    @pytest.mark.parametrize("eta", [1.5, 1.33, 2.4])
    @pytest.mark.parametrize("theta_deg", [30, 60, 75])
    def test_dielectric_against_born_and_wolf(self, eta, theta_deg):
        # Walter eq. 22 in g = sqrt(η² - 1 + c²) against the angle form: the ½, the squares
        # and the 1 in (1 + b²) each move the value by > 1 % at these angles
        t = theta_deg * DEG
        got = fresnel_dielectric(np.array([math.cos(t)]), eta)[0]
        assert got == pytest.approx(born_wolf_dielectric(t, eta), rel=1e-12)

    @pytest.mark.parametrize("theta_deg, expected_tir", [(20, False), (40, False), (45, True),
                                                         (70, True)])
    def test_dielectric_from_inside(self, theta_deg, expected_tir):
        # η = 1/1.5 (leaving glass): the critical angle is asin(1/1.5) = 41.8°
        t, eta = theta_deg * DEG, 1 / 1.5
        got = fresnel_dielectric(np.array([math.cos(t)]), eta)[0]
        assert (got == 1.0) == expected_tir
        assert got == pytest.approx(born_wolf_dielectric(t, eta), rel=1e-12)

    @pytest.mark.parametrize("eta, k", METALS)
    @pytest.mark.parametrize("theta_deg", [30, 60, 80])
    def test_conductor_against_the_real_form(self, eta, k, theta_deg):
        # two independent routes: pbrt-v3's a², b² form and complex Snell's law in cmath
        c = math.cos(theta_deg * DEG)
        got = fresnel_conductor(np.array([[c]]), np.array(eta), np.array(k))[0]
        want = [pbrt3_conductor(c, e, kk) for e, kk in zip(eta, k)]
        np.testing.assert_allclose(want, [complex_snell_conductor(c, e, kk)
                                          for e, kk in zip(eta, k)], rtol=1e-12)
        np.testing.assert_allclose(got, want, rtol=1e-12)


# ---- the assembled Cook-Torrance model, both backends ----------------------------------------

def paper_cook_torrance(wi, wo, distribution, ax, ay, fresnel_of_cos, rho_d=0.0):
    """Walter eq. 20 with separable Smith G (eq. 23): F(i·h) D(h) G1(i) G1(o) / (4 cos θi cos θo)
    + ρ_d/π, every factor from the angle forms above."""
    h = half(wi, wo)
    th, ph = angles(h)
    d = (paper_d_ggx if distribution == "ggx" else paper_d_beckmann)(th, ph, ax, ay)
    g1 = paper_g1_ggx if distribution == "ggx" else paper_g1_beckmann
    g = g1(*angles(wi), ax, ay) * g1(*angles(wo), ax, ay)
    cos_d = sum(a * b for a, b in zip(wi, h))
    return fresnel_of_cos(cos_d) * d * g / (4 * wi[2] * wo[2]) + rho_d / math.pi


# interior pairs, none a mirror pair about the normal (so h is tilted too)
PAIRS = [(direction(50 * DEG, 0.3), direction(35 * DEG, 3.6)),
         (direction(65 * DEG, -1.0), direction(40 * DEG, 1.9)),
         (direction(30 * DEG, 2.0), direction(55 * DEG, -0.9))]


@pytest.mark.parametrize("backend", BACKENDS)
class TestCookTorrance:
    def test_schlick_at_sixty_degrees(self, backend):
        # the mirror pair at θ = 60° has h = n, so cos θd = 1/2, D = 1/(π αx αy) and
        # F = f0 + (1 - f0)/32: with f0 = 0.04 F is 0.07, 43 % below an exponent of 4
        wi, wo = direction(60 * DEG, 0.0), direction(60 * DEG, math.pi)
        ax, ay = 0.3, 0.5
        f0 = np.array([0.04, 0.5, 0.9])
        m = make_brdf("cook-torrance", alpha_x=ax, alpha_y=ay, fresnel="schlick", f0=f0)
        g = paper_g1_ggx(60 * DEG, 0.0, ax, ay) * paper_g1_ggx(60 * DEG, math.pi, ax, ay)
        want = (f0 + (1 - f0) / 32) * g / (math.pi * ax * ay * 4 * 0.25)
        np.testing.assert_allclose(m.f(wi, wo, backend=backend), want, rtol=1e-12)

    @pytest.mark.parametrize("wi, wo", PAIRS)
    def test_schlick(self, backend, wi, wo):
        f0 = np.array([0.04, 0.3, 0.95])
        m = make_brdf("cook-torrance", alpha_x=0.3, alpha_y=0.6, fresnel="schlick", f0=f0)
        want = paper_cook_torrance(wi, wo, "ggx", 0.3, 0.6,
                                   lambda c: f0 + (1 - f0) * (1 - c) ** 5)
        np.testing.assert_allclose(m.f(wi, wo, backend=backend), want, rtol=1e-12)

    @pytest.mark.parametrize("wi, wo", PAIRS)
    def test_dielectric(self, backend, wi, wo):
        eta = (1.33, 1.5, 2.4)
        m = make_brdf("cook-torrance", alpha=0.4, fresnel="dielectric", eta=eta,
                      reflectance=0.25)
        want = [paper_cook_torrance(wi, wo, "ggx", 0.4, 0.4,
                                    lambda c, e=e: born_wolf_dielectric(math.acos(c), e), 0.25)
                for e in eta]
        np.testing.assert_allclose(m.f(wi, wo, backend=backend), want, rtol=1e-12)

    @pytest.mark.parametrize("wi, wo", PAIRS)
    def test_conductor(self, backend, wi, wo):
        eta, k = METALS[0]
        m = make_brdf("cook-torrance", alpha=0.25, fresnel="conductor", eta=eta, k=k)
        want = [paper_cook_torrance(wi, wo, "ggx", 0.25, 0.25,
                                    lambda c, e=e, kk=kk: pbrt3_conductor(c, e, kk))
                for e, kk in zip(eta, k)]
        np.testing.assert_allclose(m.f(wi, wo, backend=backend), want, rtol=1e-12)

    @pytest.mark.parametrize("distribution", ["ggx", "beckmann"])
    @pytest.mark.parametrize("wi, wo", PAIRS)
    def test_distributions_anisotropic(self, backend, distribution, wi, wo):
        m = make_brdf("cook-torrance", distribution=distribution, alpha_x=0.2, alpha_y=0.7)
        want = paper_cook_torrance(wi, wo, distribution, 0.2, 0.7, lambda c: 1.0)
        np.testing.assert_allclose(m.f(wi, wo, backend=backend), np.full(3, want), rtol=1e-12)
        # f_cos carries exactly one cos θi
        np.testing.assert_allclose(m.f_cos(wi, wo, backend=backend), np.full(3, want * wi[2]),
                                   rtol=1e-12)


# ---- the diffuse models ----------------------------------------------------------------------

class TestOrenNayar:
    @pytest.mark.parametrize("sigma_deg", [10.0, 30.0, 60.0])
    def test_a_and_b(self, sigma_deg):
        # Oren & Nayar 1994 eq. 30, σ in radians: A = 1 - 0.5 σ²/(σ² + 0.33),
        # B = 0.45 σ²/(σ² + 0.09); at σ = 30° (σ² = π²/36) A = 0.773108, B = 0.338784, and
        # each of the four constants moves A or B by more than 1 %
        s2 = (sigma_deg * DEG) ** 2
        a, b = oren_nayar_ab(sigma_deg)
        assert a == pytest.approx(1 - 0.5 * s2 / (s2 + 0.33), rel=1e-14)
        assert b == pytest.approx(0.45 * s2 / (s2 + 0.09), rel=1e-14)
        if sigma_deg == 30.0:
            assert (round(a, 6), round(b, 6)) == (0.773108, 0.338784)   # by hand

    @pytest.mark.parametrize("backend", BACKENDS)
    def test_value_at_interior_angles(self, backend):
        # θi = 60°, θo = 30°, φi - φo = 40°: α = 60°, β = 30°,
        # f = ρ/π (A + B cos 40° sin 60° tan 30°) = ρ/π (A + B cos 40° / 2)
        sigma = 30.0
        a, b = oren_nayar_ab(sigma)
        m = make_brdf("oren-nayar", reflectance=[0.2, 0.5, 0.8], sigma=sigma)
        wi, wo = direction(60 * DEG, 1.0), direction(30 * DEG, 1.0 - 40 * DEG)
        want = np.array([0.2, 0.5, 0.8]) / math.pi * (a + b * math.cos(40 * DEG) / 2)
        np.testing.assert_allclose(m.f(wi, wo, backend=backend), want, rtol=1e-12)
        # beyond 90° of azimuth the cos(φi - φo) term is clamped to 0: Lambert times A
        wo = direction(30 * DEG, 1.0 + 120 * DEG)
        np.testing.assert_allclose(m.f(wi, wo, backend=backend),
                                   np.array([0.2, 0.5, 0.8]) / math.pi * a, rtol=1e-12)


# ---- lights ----------------------------------------------------------------------------------

class TestSpotProfiles:
    # the profiles at interior angles: at the middle of the ramp a linear falloff and its
    # mirror image (or a smoothstep and 1 - smoothstep) agree, so the points here are not there
    @pytest.mark.parametrize("theta_deg, expected", [(32, 0.8), (38, 0.2), (30, 1.0), (25, 1.0),
                                                     (40, 0.0), (41, 0.0)])
    def test_linear_mitsuba(self, theta_deg, expected):
        # Mitsuba 3 spot: 1 inside beam_deg, (cone - θ)/(cone - beam) in the angle θ, 0 beyond
        light = make_light("spot", cone_deg=40, beam_deg=30, falloff="linear")
        got = light.profile(np.array([math.cos(theta_deg * DEG)]))[0]
        assert got == pytest.approx(expected, abs=1e-12)

    @pytest.mark.parametrize("t", [0.0, 0.25, 0.6, 0.9, 1.0])
    def test_smoothstep_pbrt(self, t):
        # pbrt-v4 SpotLight::I: SmoothStep(cos θ_max, cos θ_beam, cos θ) = 3t² - 2t³,
        # t = (cos θ - cos θ_max)/(cos θ_beam - cos θ_max): 0.15625 at t = 1/4, 0.648 at 0.6
        c0, c1 = math.cos(50 * DEG), math.cos(15 * DEG)
        light = make_light("spot", cone_deg=50, beam_deg=15, falloff="smoothstep")
        got = light.profile(np.array([c0 + t * (c1 - c0)]))[0]
        assert got == pytest.approx(3 * t * t - 2 * t ** 3, abs=1e-12)
        if t == 0.25:
            assert 3 * t * t - 2 * t ** 3 == 0.15625

    def test_default_beam_is_three_quarters_of_the_cone(self):
        # Mitsuba 3's default: beam = 3/4 cone; cone 40 -> beam 30, so 34° is 60 % of the way in
        light = make_light("spot", cone_deg=40, falloff="linear")
        assert light.profile(np.array([math.cos(34 * DEG)]))[0] == pytest.approx(0.6, abs=1e-12)

    @pytest.mark.parametrize("falloff, profile", [
        ("power", lambda c: c ** 2.5),
        ("linear", lambda c: min(1.0, (50 - math.acos(c) / DEG) / (50 - 20))),
        ("smoothstep", lambda c: (lambda t: 3 * t * t - 2 * t ** 3)(
            min(1.0, (c - math.cos(50 * DEG)) / (math.cos(20 * DEG) - math.cos(50 * DEG)))))])
    def test_illuminate_off_axis(self, falloff, profile):
        # a spot at (1, -2, 4) aimed along (1, 1, -3); E = I profile(-L·d) / d², the cone 50°
        pos, axis = np.array([1.0, -2.0, 4.0]), np.array([1.0, 1.0, -3.0])
        light = make_light("spot", position=pos, direction=axis, intensity=[2.0, 3.0, 5.0],
                           cone_deg=50, beam_deg=20, exponent=2.5, falloff=falloff)
        points = np.array([[2.0, -1.0, 0.5], [1.5, 0.0, 1.0], [3.5, -1.2, 0.0]])
        wi, e = light.illuminate(points)
        d_axis = axis / math.sqrt(11)
        for p, w, ep in zip(points, wi, e):
            to_light = pos - p
            d2 = float(to_light @ to_light)
            cos_t = float(-(to_light / math.sqrt(d2)) @ d_axis)
            assert math.acos(cos_t) < 50 * DEG                # every point is inside the cone
            np.testing.assert_allclose(w, to_light / math.sqrt(d2), rtol=1e-12)
            np.testing.assert_allclose(ep, np.array([2.0, 3.0, 5.0]) * profile(cos_t) / d2,
                                       rtol=1e-12)
