"""Directional albedo: closed forms (white furnace, normalized lobes, GGX, the lecture's Phong),
quadrature against Monte Carlo and against scipy's adaptive dblquad, order convergence,
anisotropy, the horizon convention, result fields and argument validation.

The numpy reference of the models is used (backend="numpy"); one test compares the numba
kernels when they exist."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import integrate

from brdfviz import InputError, ParameterError, make_brdf
from brdfviz.radiometry import (DEFAULT_ORDER, DEFAULT_SAMPLES, Albedo, albedo, albedo_mc,
                                albedo_quadrature)
from brdfviz.brdf.base import BRDF
from brdfviz.geometry import spherical_to_cartesian

NP = {"backend": "numpy"}
DEG = np.radians


def value(model, theta, **kw):
    return albedo(model, theta, **NP, **kw).value


# -- closed forms ----------------------------------------------------------------------------

def test_lambert_white_furnace():
    a = albedo(make_brdf("lambert", reflectance=1.0), DEG([0, 30, 60, 80, 89]), **NP)
    assert np.abs(a.value - 1).max() < 1e-10
    assert a.stderr.max() == 0 and a.method == "quadrature"


def test_lambert_per_channel():
    rho = [0.1, 0.55, 0.9]
    v = value(make_brdf("lambert", reflectance=rho), DEG([0, 45, 85]))
    np.testing.assert_allclose(v, np.tile(rho, (3, 1)), rtol=0, atol=1e-11)


@pytest.mark.parametrize("n", [0, 1, 10, 1e4, 1e6])
def test_phong_normalized_reflects_everything_at_normal_incidence(n):
    m = make_brdf("phong-normalized", reflectance=0, specular=1, n=n)
    v = value(m, DEG([0, 40, 70]))[:, 0]
    assert abs(v[0] - 1) < 1e-10
    # at oblique incidence the horizon cuts the lobe (for a lobe of width 1e-3 and less, by
    # less than the rounding of f at 40 degrees)
    assert np.all(v[1:] < 1 + 1e-12)
    if n <= 10:
        assert np.all(v[1:] < 1 - 1e-3)


@pytest.mark.parametrize("n", [0, 1, 10, 100, 1e4, 1e6])
def test_blinn_phong_exact_normalization_gives_specular(n):
    m = make_brdf("blinn-phong-normalized", reflectance=0.0, specular=0.7, n=n,
                  normalization="exact")
    assert abs(value(m, 0.0)[0, 0] - 0.7) < 1e-10


def ggx_normal_incidence(alpha):
    """albedo(0) = ∫_{θh < π/4} D(h) cos θh G1(wo) dω_h (dωo = 4 (wo·h) dωh, G1(n) = 1), an
    independent 1-D integral over θh with the angle form of D and G1 (Walter et al. 2007)."""
    def integrand(th):
        t = math.tan(th)
        d = alpha ** 2 / (math.pi * math.cos(th) ** 4 * (alpha ** 2 + t * t) ** 2)
        g1 = 2 / (1 + math.sqrt(1 + alpha ** 2 * math.tan(2 * th) ** 2))
        return 2 * math.pi * d * math.cos(th) * math.sin(th) * g1
    points = [p for p in alpha * np.array([0.1, 0.3, 1, 3, 10, 30, 100, 300]) if p < math.pi / 4]
    return integrate.quad(integrand, 0, math.pi / 4, points=points, epsabs=1e-15, epsrel=1e-13,
                          limit=500)[0]


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("alpha", [1e-4, 1e-2, 0.3])
def test_ggx_normal_incidence(alpha):
    v = value(make_brdf("cook-torrance", alpha=alpha), 0.0)[0, 0]
    assert abs(v - ggx_normal_incidence(alpha)) < 1e-9
    # only masking loses energy; 1 - ρ(0) ≈ α² for small α, so tiny α tends to 1
    assert v < 1
    if alpha < 0.1:
        assert 0.9 * alpha ** 2 < 1 - v < 1.1 * alpha ** 2


def test_ggx_alpha_one_is_one_minus_ln2():
    # for α = 1, D = 1/π and the integral above is 1 - ln 2
    v = value(make_brdf("cook-torrance", alpha=1.0), 0.0)[0, 0]
    assert abs(v - (1 - math.log(2))) < 1e-12


@pytest.mark.parametrize("p", [0, 10, 1e4, 1e6])
def test_lecture_phong_normal_incidence(p):
    # f_r = cos^p α / cos θi, so ρ(0) = ∫ cos^p θ cos θ dω = 2π/(p + 2)
    m = make_brdf("phong", kd=0, ks=1, p=p)
    assert value(m, 0.0)[0, 0] == pytest.approx(2 * math.pi / (p + 2), rel=1e-9)


def test_lecture_phong_diffuse_term_exceeds_one():
    # the lecture's k_d is the BRDF itself (no 1/π): albedo π k_d at every incidence
    v = value(make_brdf("phong", kd=0.5, ks=0.0), DEG([0, 45, 89]))
    np.testing.assert_allclose(v, math.pi * 0.5, rtol=1e-10)


def test_lecture_phong_grows_toward_grazing():
    # f_r carries 1/cos θi: a broad specular lobe's albedo grows without bound toward
    # grazing (a narrow one stays near 2π/(p+2), since cos θo ≈ cos θi in the lobe)
    v = value(make_brdf("phong", kd=0.0, ks=1.0, p=1), DEG([0, 60, 80, 89]))[:, 0]
    assert np.all(np.diff(v) > 0) and v[-1] > 10 * v[0]
    # p = 0: f_r = 1/cos θi on the half of the hemisphere in front of the mirror plane
    v = value(make_brdf("phong", kd=0.0, ks=1.0, p=0), DEG([0, 60]))[:, 0]
    np.testing.assert_allclose(v, [math.pi, 1.5 * math.pi], rtol=1e-10)


def test_oren_nayar_sigma_zero_is_lambert():
    rho = [0.2, 0.5, 0.9]
    theta = DEG([0, 20, 50, 75, 89])
    np.testing.assert_allclose(value(make_brdf("oren-nayar", reflectance=rho, sigma=0), theta),
                               value(make_brdf("lambert", reflectance=rho), theta),
                               rtol=0, atol=1e-12)


def test_oren_nayar_against_dblquad():
    """A second, independent method: scipy's adaptive dblquad in (θo, φo) about the normal,
    split where the model has kinks (θo = θi, φo - φi = ±π/2), using the φ -> -φ symmetry."""
    m = make_brdf("oren-nayar", reflectance=0.8, sigma=30)
    ti = DEG(60)
    wi = spherical_to_cartesian(ti, 0.0)

    def integrand(phi, theta):
        wo = spherical_to_cartesian(theta, phi)
        return float(m.f(wi, wo, **NP)[0]) * math.cos(theta) * math.sin(theta)

    total = 0.0
    for t0, t1 in ((0, ti), (ti, math.pi / 2)):
        for p0, p1 in ((0, math.pi / 2), (math.pi / 2, math.pi)):
            total += 2 * integrate.dblquad(integrand, t0, t1, p0, p1, epsabs=1e-12,
                                           epsrel=1e-11)[0]
    assert abs(value(m, ti)[0, 0] - total) < 1e-9


# -- quadrature against Monte Carlo ---------------------------------------------------------

MC_CASES = [
    ("diffuse", "oren-nayar", {"sigma": 30, "reflectance": [0.2, 0.5, 0.8]}, 40, 0.0),
    ("glossy", "cook-torrance", {"alpha": 0.3, "fresnel": "schlick", "f0": 0.5}, 50, 0.0),
    ("very sharp", "phong-normalized", {"reflectance": 0.1, "specular": 0.9, "n": 1e6}, 30, 0),
    ("sharp GGX", "cook-torrance", {"alpha": 1e-3}, 70, 0.0),
    ("anisotropic", "ward", {"alpha_x": 0.05, "alpha_y": 0.3}, 60, 0.4),
    ("very anisotropic", "cook-torrance", {"alpha_x": 0.002, "alpha_y": 0.2}, 35, 0.7),
    ("lecture", "phong", {}, 80, 0.0),
]


@pytest.mark.parametrize("label,name,params,theta,phi", MC_CASES, ids=[c[0] for c in MC_CASES])
def test_quadrature_agrees_with_monte_carlo(label, name, params, theta, phi):
    m = make_brdf(name, **params)
    q = albedo(m, DEG(theta), phi_i=phi, **NP)
    mc = albedo(m, DEG(theta), phi_i=phi, method="mc", samples=1 << 15, seed=7, **NP)
    assert mc.method == "mc" and mc.evaluations == 1 << 15
    assert np.all(mc.stderr > 0)
    # the mixture keeps the variance bounded for any lobe width; a lobe 100 times narrower
    # across than along is sampled less well (its density is isotropic about the mirror)
    assert np.all(mc.stderr < (0.1 if label == "very anisotropic" else 0.05) * mc.value)
    # the models' own sampling leaves weights so even (G1(wo) for GGX) that the rare grazing
    # samples a run of 2^15 does not draw, not its standard error, bound its error: 1e-5
    assert np.all(np.abs(mc.value - q.value) < 4 * mc.stderr + 1e-5 * q.value)


def test_monte_carlo_is_reproducible():
    m = make_brdf("cook-torrance", alpha=0.2)
    theta = DEG([10, 50])
    a = albedo(m, theta, method="mc", samples=5000, seed=3, **NP)
    b = albedo(m, theta, method="mc", samples=5000, seed=3, **NP)
    c = albedo(m, theta, method="mc", samples=5000, seed=4, **NP)
    np.testing.assert_array_equal(a.value, b.value)
    np.testing.assert_array_equal(a.stderr, b.stderr)
    assert not np.array_equal(a.value, c.value)
    g = albedo(m, theta, method="mc", samples=5000, seed=np.random.default_rng(3), **NP)
    np.testing.assert_array_equal(a.value, g.value)


def test_monte_carlo_chunks_combine():
    # more samples than one chunk: the pairwise mean/variance update must match the estimate
    m = make_brdf("lambert", reflectance=1.0)
    v, se = albedo_mc(m, DEG(30), samples=300_001, seed=0, **NP)
    assert abs(v[0, 0] - 1) < 4 * se[0, 0] and se[0, 0] < 2e-3


def test_monte_carlo_standard_error_shrinks():
    m = make_brdf("oren-nayar")
    small = albedo(m, 0.5, method="mc", samples=4000, **NP).stderr[0, 0]
    large = albedo(m, 0.5, method="mc", samples=64000, **NP).stderr[0, 0]
    assert 3 < small / large < 5.5                       # about sqrt(16) = 4


# -- order, anisotropy, horizon --------------------------------------------------------------

@pytest.mark.parametrize("name,params,theta", [
    ("cook-torrance", {"alpha": 1e-4}, 60),
    ("cook-torrance", {"alpha": 0.05, "distribution": "beckmann"}, 85),
    ("blinn-phong-normalized", {"n": 1e3}, 75),
    ("ward", {"alpha": 0.5}, 89),
])
def test_default_order_is_converged(name, params, theta):
    m = make_brdf(name, **params)
    a = albedo(m, DEG(theta), **NP)
    b = albedo(m, DEG(theta), order=40, **NP)
    assert np.abs(a.value - b.value).max() < 1e-8
    assert b.evaluations > a.evaluations


@pytest.mark.parametrize("params,phi,tol", [
    ({"alpha_x": 0.05, "alpha_y": 0.2}, 0.8, 1e-9),
    ({"alpha_x": 0.01, "alpha_y": 0.1}, 0.8, 1e-6),
    ({"alpha_x": 0.1, "alpha_y": 0.001, "distribution": "beckmann"}, 1.2, 1e-6),
])
def test_anisotropic_lobes_are_resolved(params, phi, tol):
    # the rings are split along the ridges h_x = 0, h_y = 0 of the lobe; without that,
    # α_x/α_y = 1/10 was off by 3e-2 at the default order
    m = make_brdf("cook-torrance", **params)
    t = DEG([0, 20, 50, 80])
    a = value(m, t, phi_i=phi)
    assert np.abs(a - value(m, t, phi_i=phi, order=40)).max() < tol
    assert np.all(a <= 1 + 1e-9)


class HiddenAnisotropy(BRDF):
    """An anisotropic Ward lobe behind a model without ``alphas``: found by the probe."""

    name = "hidden"

    def __init__(self):
        super().__init__()
        self.inner = make_brdf("ward", reflectance=0.0, specular=1.0, alpha_x=0.03, alpha_y=0.3)

    def _f_numpy(self, wi, wo):
        return self.inner._f_numpy(wi, wo)


def test_anisotropy_without_alphas_is_probed():
    hidden, ward = HiddenAnisotropy(), make_brdf("ward", reflectance=0.0, specular=1.0,
                                                 alpha_x=0.03, alpha_y=0.3)
    t = DEG([10, 60])
    a, b = albedo(hidden, t, phi_i=0.5, **NP), albedo(ward, t, phi_i=0.5, **NP)
    assert a.evaluations > b.evaluations                  # assumed a = 1e-3: more ridge panels
    assert np.abs(a.value - b.value).max() < 1e-6


def test_phi_matters_only_for_anisotropic_models():
    aniso = make_brdf("ward", alpha_x=0.05, alpha_y=0.4)
    iso = make_brdf("ward", alpha=0.2)
    t = DEG(70)
    assert abs(value(aniso, t, phi_i=0)[0, 0] - value(aniso, t, phi_i=math.pi / 2)[0, 0]) > 1e-3
    assert abs(value(iso, t, phi_i=0)[0, 0] - value(iso, t, phi_i=1.1)[0, 0]) < 1e-10
    # reflection symmetry of Ward's ellipse: φi and -φi and π - φi agree
    a = [value(aniso, t, phi_i=p, order=24)[0, 0] for p in (0.3, -0.3, math.pi - 0.3)]
    assert np.ptp(a) < 1e-8


def test_grazing_incidence_is_zero_and_its_limit_is_not():
    lam = make_brdf("lambert", reflectance=1.0)
    for method in ("quadrature", "mc"):
        a = albedo(lam, [0.0, math.pi / 2], method=method, **NP)
        assert a.value[1, 0] == 0 and a.stderr[1, 0] == 0
    near = np.nextafter(math.pi / 2, 0)
    assert abs(value(lam, near)[0, 0] - 1) < 1e-9


@settings(max_examples=25, deadline=None)
@given(st.floats(0, math.pi / 2, exclude_max=True), st.floats(0, 1))
def test_lambert_albedo_is_reflectance_property(theta, rho):
    v = value(make_brdf("lambert", reflectance=rho), theta, order=12)
    assert np.abs(v - rho).max() < 1e-9


@settings(max_examples=15, deadline=None)
@given(st.floats(0, math.radians(89)), st.floats(-3, 1), st.sampled_from(["ggx", "beckmann"]))
def test_microfacet_albedo_at_most_one_property(theta, log_alpha, dist):
    # F = 1 and separable Smith G = G1(wi) G1(wo) <= G1(wi): the albedo cannot exceed 1
    m = make_brdf("cook-torrance", alpha=10.0 ** log_alpha, distribution=dist)
    v = value(m, theta)[0, 0]
    assert 0 < v <= 1 + 2e-8                             # the quadrature's error bound


# -- result and API --------------------------------------------------------------------------

def test_result_fields_and_shapes():
    m = make_brdf("lambert", reflectance=[0.1, 0.2, 0.3, 0.4, 0.5])
    a = albedo(m, 0.3, **NP)
    assert isinstance(a, Albedo)
    assert a.theta_i.shape == (1,) and a.value.shape == (1, 5) and a.stderr.shape == (1, 5)
    assert a.theta_i.dtype == a.value.dtype == np.float64
    assert isinstance(a.evaluations, int) and a.evaluations > 0
    b = albedo(m, np.linspace(0, 1.5, 7), **NP)
    assert b.value.shape == (7, 5)
    with pytest.raises(ValueError):
        b.value[0, 0] = 1.0                                # read-only
    with pytest.raises(AttributeError):
        b.method = "mc"                                    # frozen


def test_dispatch_matches_the_two_functions():
    m = make_brdf("cook-torrance", alpha=0.2)
    t = DEG([0, 45])
    v, se = albedo_quadrature(m, t, order=12, **NP)
    np.testing.assert_array_equal(albedo(m, t, order=12, **NP).value, v)
    assert not se.any()
    v, se = albedo_mc(m, t, samples=3000, seed=5, **NP)
    a = albedo(m, t, method="monte-carlo", samples=3000, seed=5, **NP)
    np.testing.assert_array_equal(a.value, v)
    np.testing.assert_array_equal(a.stderr, se)
    assert a.method == "mc"
    assert albedo(m, t, method="mc", **NP).evaluations == DEFAULT_SAMPLES
    assert DEFAULT_ORDER == 16


def test_cost_grows_with_order():
    m = make_brdf("lambert")
    counts = [albedo(m, DEG(30), order=o, **NP).evaluations for o in (4, 8, 16)]
    assert counts[0] < counts[1] < counts[2]
    assert albedo(m, 0.0, **NP).evaluations == 29696


def test_sum_model_albedo_adds():
    parts = [{"model": "lambert", "reflectance": 0.25}, {"model": "cook-torrance", "alpha": 0.2}]
    s = make_brdf("sum", components=parts)
    t = DEG([0, 60])
    expected = sum(value(make_brdf(p["model"], **{k: v for k, v in p.items() if k != "model"}), t)
                   for p in parts)
    np.testing.assert_allclose(value(s, t), expected, rtol=1e-12)


def test_numba_backend_matches_numpy():
    m = make_brdf("cook-torrance", alpha=0.1, reflectance=0.2)
    try:
        fast = albedo(m, DEG([0, 60, 85]))
    except (ImportError, NotImplementedError):
        pytest.skip("numba kernels are not available yet")
    np.testing.assert_allclose(fast.value, value(m, DEG([0, 60, 85])), rtol=1e-10)


# -- validation ------------------------------------------------------------------------------

LAMBERT = make_brdf("lambert")


@pytest.mark.parametrize("theta,match", [
    (float("nan"), "not finite"),
    ([0.1, float("inf")], "not finite"),
    (-0.1, "out of range"),
    (1.6, r"out of range; allowed \[0, pi/2\]"),
    (45, "looks like degrees"),
    ([[0.1, 0.2]], "1-D"),
    ([], "empty"),
    ("0.5", "number"),
    (None, "number"),
])
def test_bad_theta(theta, match):
    with pytest.raises(InputError, match=match):
        albedo(LAMBERT, theta, **NP)
    with pytest.raises(InputError, match=match):
        albedo_mc(LAMBERT, theta, samples=10, **NP)


@pytest.mark.parametrize("phi", [float("nan"), float("inf"), "0", [0.1, 0.2], True])
def test_bad_phi(phi):
    with pytest.raises(InputError, match="phi_i"):
        albedo(LAMBERT, 0.1, phi_i=phi, **NP)


@pytest.mark.parametrize("kw,match", [
    ({"method": "simpson"}, "method='simpson' is not one of"),
    ({"order": 0}, r"order=0 .* integer in \[1, 128\]"),
    ({"order": 129}, "order=129"),
    ({"order": 2.5}, "order=2.5"),
    ({"order": True}, "order=True"),
    ({"order": "16"}, "order='16'"),
    ({"method": "mc", "samples": 1}, r"samples=1 .* integer in \[2, 100,000,000\]"),
    ({"method": "mc", "samples": 10 ** 9}, "samples=1000000000"),
    ({"method": "mc", "order": 16}, "order=16 applies to method='quadrature'"),
    ({"samples": 1000}, "samples=1000 applies to method='mc'"),
    ({"method": "mc", "samples": 10, "seed": -1}, "seed=-1"),
    ({"method": "mc", "samples": 10, "seed": 1.5}, "seed=1.5"),
])
def test_bad_parameters(kw, match):
    with pytest.raises(ParameterError, match=match):
        albedo(LAMBERT, 0.1, **NP | kw)


def test_integral_floats_are_accepted_as_counts():
    assert albedo(LAMBERT, 0.1, order=8.0, **NP).value.shape == (1, 3)
    assert albedo(LAMBERT, 0.1, method="mc", samples=1e3, **NP).evaluations == 1000


def test_bad_brdf_and_backend():
    with pytest.raises(ParameterError, match="brdf must be a BRDF"):
        albedo("lambert", 0.1)
    with pytest.raises(ParameterError, match="backend='gpu'"):
        albedo(LAMBERT, 0.1, backend="gpu")
