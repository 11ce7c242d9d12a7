"""Model values against closed forms and independent (angle-form) re-statements of the papers,
plus the invariants: reciprocity, non-negativity, zero below the horizon, broadcasting, hard
cases, and parameter validation. The numpy reference is tested here; the kernels are held equal
to it in test_kernels.py."""

import math
import warnings

import numpy as np
import pytest
from scipy.special import erf

from brdfviz import BRDF_MODELS, BrdfvizWarning, InputError, ParameterError, make_brdf
from brdfviz.brdf import brdf_from_dict
from brdfviz.brdf.facets import (d_beckmann, d_ggx, fresnel_conductor, fresnel_dielectric,
                                     g1_over_cos_beckmann, g1_over_cos_ggx)
from brdfviz.geometry import reflect, spherical_to_cartesian as sph
from conftest import directions, hard_pairs

NP = {"backend": "numpy"}


def _small_table():
    """A small half/difference table of a glossy Cook-Torrance, written once per session (the
    ``tabulated`` model needs a file)."""
    import tempfile
    from brdfviz import write_table
    from brdfviz.gonio import Instrument, measure
    _small_table.dir = tempfile.TemporaryDirectory(prefix="brdfviz-test-")
    path = f"{_small_table.dir.name}/ct.npz"
    write_table(measure(make_brdf("cook-torrance", alpha=0.3, reflectance=0.2),
                        Instrument(grid="merl", dims=(16, 16, 32))), path)
    return path


TABLE = _small_table()

# One representative per model and option, with the extreme parameters the hard cases need.
CASES = {
    "lambert": [{}, {"reflectance": [0.1, 0.5, 1.0]}],
    "phong": [{}, {"p": 0}, {"p": 1e6}, {"kd": 0, "ks": 1, "p": 1e4}],
    "blinn-phong": [{}, {"s": 0}, {"s": 1e6}],
    "phong-normalized": [{}, {"n": 0}, {"n": 1e6}, {"reflectance": 0, "specular": 1, "n": 1e4}],
    "blinn-phong-normalized": [{}, {"n": 1e6}, {"normalization": "exact", "n": 0}],
    "cook-torrance": [
        {}, {"distribution": "beckmann"},
        {"alpha": 1e-5}, {"alpha": 1e-5, "distribution": "beckmann"}, {"alpha": 10},
        {"alpha": 10, "distribution": "beckmann"},
        {"alpha_x": 0.05, "alpha_y": 0.6, "fresnel": "schlick", "f0": [0.9, 0.6, 0.3]},
        {"alpha_x": 1e-5, "alpha_y": 10, "distribution": "beckmann"},
        {"fresnel": "dielectric", "eta": 1.5, "reflectance": 0.3},
        {"fresnel": "dielectric", "eta": 0.5},
        {"fresnel": "conductor", "eta": [0.2, 0.9, 1.1], "k": [3.9, 2.4, 2.2]},
    ],
    "oren-nayar": [{}, {"sigma": 0}, {"sigma": 90}],
    "ward": [{}, {"alpha": 1e-5}, {"alpha_x": 0.05, "alpha_y": 0.3}, {"alpha": 1}],
    "sum": [{"components": [{"model": "lambert", "reflectance": 0.4},
                            {"model": "cook-torrance", "alpha": 0.05, "fresnel": "schlick"}]}],
    "tabulated": [{"path": TABLE}, {"path": TABLE, "lookup": "nearest"}],
    "principled": [{}, {"roughness": 0.0, "specular": 1.0, "clearcoat": 1.0},
                   {"metallic": 0.4, "subsurface": 0.7, "roughness": 0.3, "specular_tint": 0.6,
                    "anisotropic": 0.8, "sheen": 1.0, "sheen_tint": 0.3, "clearcoat": 0.5,
                    "clearcoat_gloss": 0.2, "base_color": [0.9, 0.2, 0.05]},
                   {"metallic": 1.0, "roughness": 1.0, "anisotropic": 1.0, "base_color": 0.0}],
}
ALL = [(name, p) for name, ps in CASES.items() for p in ps]
IDS = [f"{n}-{i}" for n, ps in CASES.items() for i in range(len(ps))]
RECIPROCAL, RECIPROCAL_IDS = zip(*[(c, i) for c, i in zip(ALL, IDS)
                                   if c[0] not in ("phong", "blinn-phong")])


def test_every_model_is_covered():
    assert set(CASES) == set(BRDF_MODELS)


# ---- closed forms and independent statements of the formulas ---------------------------------

def rgb(x):
    return np.full(3, x)


def test_lambert_value():
    m = make_brdf("lambert", reflectance=[0.2, 0.4, 0.8])
    np.testing.assert_allclose(m.f(sph(0.3, 1), sph(1.2, -2), **NP), np.array([0.2, 0.4, 0.8]) / np.pi)


@pytest.mark.parametrize("theta", [0.0, 0.4, 1.3])
def test_phong_lecture_formula(theta):
    # c = c_l (kd (L·n) + ks (R·e)^p): at the mirror direction R·e = 1
    m = make_brdf("phong", kd=0.3, ks=0.6, p=7)
    wi = sph(theta, 0.2)
    np.testing.assert_allclose(m.f_cos(wi, reflect(wi), **NP), rgb(0.3 * np.cos(theta) + 0.6))
    np.testing.assert_allclose(m.f(wi, reflect(wi), **NP), rgb(0.3 + 0.6 / np.cos(theta)))
    # 30 degrees off the mirror direction within the plane of incidence
    wo = sph(theta + 0.3, 0.2 + np.pi) if theta + 0.3 < np.pi / 2 else sph(theta - 0.3, 0.2 + np.pi)
    np.testing.assert_allclose(m.f_cos(wi, wo, **NP), rgb(0.3 * np.cos(theta) + 0.6 * np.cos(0.3) ** 7))


def test_blinn_lecture_formula():
    m = make_brdf("blinn-phong", kd=0.1, ks=0.9, s=25)
    wi, wo = sph(0.5, 0.0), sph(0.9, 2.0)
    h = (wi + wo) / np.linalg.norm(wi + wo)
    np.testing.assert_allclose(m.f_cos(wi, wo, **NP), rgb(0.1 * wi[2] + 0.9 * h[2] ** 25))


def test_phong_normalized_value():
    m = make_brdf("phong-normalized", reflectance=0.2, specular=0.7, n=30)
    wi, wo = sph(0.6, 0.0), sph(0.7, np.pi)  # 0.1 rad off the mirror direction
    np.testing.assert_allclose(m.f(wi, wo, **NP), rgb(0.2 / np.pi + 0.7 * 32 / (2 * np.pi) * np.cos(0.1) ** 30))


@pytest.mark.parametrize("norm, expected", [("approximate", (50 + 8) / (8 * np.pi)),
                                            ("exact", 52 * 54 / (8 * np.pi * (2 ** -25 + 50)))])
def test_blinn_phong_normalized_value(norm, expected):
    m = make_brdf("blinn-phong-normalized", reflectance=0, specular=1, n=50, normalization=norm)
    wi, wo = sph(0.3, 0.0), sph(0.5, np.pi)   # h is 0.1 rad from the normal
    np.testing.assert_allclose(m.f(wi, wo, **NP), rgb(expected * np.cos(0.1) ** 50))


# Walter et al. 2007 in the angle form of the paper (eqs. 25-27, 33-34), independent of the
# Cartesian form the library uses.
def walter(wi, wo, alpha, dist):
    h = (wi + wo) / np.linalg.norm(wi + wo)
    tm = math.acos(h[2])
    if dist == "ggx":
        d = alpha ** 2 / (math.pi * math.cos(tm) ** 4 * (alpha ** 2 + math.tan(tm) ** 2) ** 2)
        g1 = [2 / (1 + math.sqrt(1 + alpha ** 2 * math.tan(math.acos(w[2])) ** 2)) for w in (wi, wo)]
    else:
        d = math.exp(-math.tan(tm) ** 2 / alpha ** 2) / (math.pi * alpha ** 2 * math.cos(tm) ** 4)
        g1 = []
        for w in (wi, wo):
            a = 1 / (alpha * math.tan(math.acos(w[2])))
            lam = (erf(a) - 1) / 2 + math.exp(-a * a) / (2 * a * math.sqrt(math.pi))
            g1.append(1 / (1 + lam))
    return d * g1[0] * g1[1] / (4 * wi[2] * wo[2])


@pytest.mark.parametrize("dist", ["ggx", "beckmann"])
@pytest.mark.parametrize("alpha", [0.02, 0.3, 1.0])
def test_cook_torrance_against_angle_form(dist, alpha, rng):
    m = make_brdf("cook-torrance", distribution=dist, alpha=alpha)
    for _ in range(30):
        wi, wo = directions(rng, 1)[0], directions(rng, 1)[0]
        np.testing.assert_allclose(m.f(wi, wo, **NP)[0], walter(wi, wo, alpha, dist), rtol=1e-10)


def test_cook_torrance_normal_incidence_fresnel():
    # at wi = wo = n: D = 1/(π α²), G1 = 1, so f = F(1) / (4 π α²)
    n = [0, 0, 1.0]
    a = 0.25
    base = 1 / (4 * np.pi * a * a)
    eta, k = np.array([0.2, 0.9, 1.1]), np.array([3.9, 2.4, 2.2])
    cases = [
        ("none", {}, rgb(1.0)),
        ("schlick", {"f0": [0.9, 0.5, 0.1]}, np.array([0.9, 0.5, 0.1])),
        ("dielectric", {"eta": 1.5}, rgb(0.04)),
        ("conductor", {"eta": eta, "k": k}, ((eta - 1) ** 2 + k ** 2) / ((eta + 1) ** 2 + k ** 2)),
    ]
    for fresnel, extra, expected in cases:
        m = make_brdf("cook-torrance", alpha=a, fresnel=fresnel, **extra)
        np.testing.assert_allclose(m.f(n, n, **NP), base * expected, rtol=1e-12)


def test_fresnel_limits():
    c = np.array([1.0, 0.5, 1e-9])
    # conductor with k = 0 is a dielectric
    np.testing.assert_allclose(fresnel_conductor(c, 1.7, 0.0), fresnel_dielectric(c, 1.7), rtol=1e-12)
    # grazing: everything reflects
    np.testing.assert_allclose(fresnel_dielectric(np.array([0.0]), 1.5), [1.0])
    # total internal reflection for eta < 1 beyond the critical angle
    assert fresnel_dielectric(np.array([0.1]), 0.5)[0] == 1.0
    # Fresnel's formulas for s and p polarization at 45 degrees, eta = 1.5 (Born & Wolf 1.5.2)
    ti = np.pi / 4
    tt = np.arcsin(np.sin(ti) / 1.5)
    rs = (np.sin(ti - tt) / np.sin(ti + tt)) ** 2
    rp = (np.tan(ti - tt) / np.tan(ti + tt)) ** 2
    np.testing.assert_allclose(fresnel_dielectric(np.array([np.cos(ti)]), 1.5), [(rs + rp) / 2], rtol=1e-12)


def _hemisphere_grid(n_theta=400, n_phi=256, power=3):
    """Gauss-Legendre over (u, φ) with θ = (π/2) u^power, clustering nodes near the pole."""
    u, wu = np.polynomial.legendre.leggauss(n_theta)
    u, wu = (u + 1) / 2, wu / 2
    theta = np.pi / 2 * u ** power
    dtheta = np.pi / 2 * power * u ** (power - 1) * wu
    phi = (np.arange(n_phi) + 0.5) * 2 * np.pi / n_phi
    T, P = np.meshgrid(theta, phi, indexing="ij")
    w = (dtheta * np.sin(theta))[:, None] * (2 * np.pi / n_phi)
    return sph(T, P).reshape(-1, 3), np.broadcast_to(w, T.shape).ravel()


@pytest.mark.parametrize("dist", ["ggx", "beckmann"])
@pytest.mark.parametrize("ax, ay", [(0.3, 0.3), (0.8, 0.8), (0.2, 0.6)])
def test_microfacet_normalization_and_smith_identity(dist, ax, ay):
    """∫ D(m) (m·n) dm = 1 and G1(wo) ∫ max(0, wo·m) D(m) dm = cos θo (Heitz 2014, eqs. 4 and 2):
    D and the Smith G1 hold each other to account."""
    m, w = _hemisphere_grid()
    d = (d_ggx if dist == "ggx" else d_beckmann)(m, ax, ay)
    assert np.sum(d * m[:, 2] * w) == pytest.approx(1, rel=2e-5)
    g1_over_cos = g1_over_cos_ggx if dist == "ggx" else g1_over_cos_beckmann
    for theta_o, phi_o in [(0.3, 0.0), (1.0, 0.7), (1.45, 2.0)]:
        wo = sph(theta_o, phi_o)[None]
        projected = np.sum(np.maximum(m @ wo[0], 0) * d * w)
        g1 = g1_over_cos(wo, ax, ay)[0] * wo[0, 2]
        assert g1 * projected == pytest.approx(wo[0, 2], rel=2e-5)


def test_oren_nayar_against_paper_angles(rng):
    # Oren & Nayar 1994 eq. 30 with explicit α = max(θi, θo), β = min, φ difference
    sigma = 25.0
    s2 = np.radians(sigma) ** 2
    A, B = 1 - 0.5 * s2 / (s2 + 0.33), 0.45 * s2 / (s2 + 0.09)
    m = make_brdf("oren-nayar", reflectance=0.8, sigma=sigma)
    for _ in range(20):
        ti, to = rng.uniform(0, 1.5, 2)
        pi_, po = rng.uniform(-np.pi, np.pi, 2)
        expected = 0.8 / np.pi * (A + B * max(0, np.cos(pi_ - po)) * np.sin(max(ti, to)) * np.tan(min(ti, to)))
        np.testing.assert_allclose(m.f(sph(ti, pi_), sph(to, po), **NP), rgb(expected), rtol=1e-12)


def test_ward_against_paper_angles(rng):
    ax, ay = 0.1, 0.35
    m = make_brdf("ward", reflectance=0.1, specular=0.5, alpha_x=ax, alpha_y=ay)
    for _ in range(20):
        wi, wo = directions(rng, 1)[0], directions(rng, 1)[0]
        h = (wi + wo) / np.linalg.norm(wi + wo)
        th, ph = np.arccos(h[2]), np.arctan2(h[1], h[0])
        lobe = np.exp(-np.tan(th) ** 2 * (np.cos(ph) ** 2 / ax ** 2 + np.sin(ph) ** 2 / ay ** 2))
        expected = 0.1 / np.pi + 0.5 * lobe / (4 * np.pi * ax * ay * np.sqrt(wi[2] * wo[2]))
        np.testing.assert_allclose(m.f(wi, wo, **NP), rgb(expected), rtol=1e-10)


def test_sum_adds_components(rng):
    a = make_brdf("lambert", reflectance=0.3)
    b = make_brdf("ward", reflectance=0.0, specular=0.4, alpha=0.2)
    s = make_brdf("sum", components=[a, b])
    wi, wo = directions(rng, 50), directions(rng, 50)
    np.testing.assert_allclose(s.f(wi, wo, **NP), a.f(wi, wo, **NP) + b.f(wi, wo, **NP))
    assert s.params["components"][1] == b


def test_oren_nayar_sigma_zero_is_lambert(rng):
    wi, wo = directions(rng, 100), directions(rng, 100)
    np.testing.assert_allclose(make_brdf("oren-nayar", sigma=0, reflectance=0.7).f(wi, wo, **NP),
                               make_brdf("lambert", reflectance=0.7).f(wi, wo, **NP), rtol=1e-14)


# ---- invariants over every model ----------------------------------------------------------------

@pytest.mark.parametrize("name, params", ALL, ids=IDS)
def test_nonnegative_finite_and_zero_below(name, params, rng):
    m = make_brdf(name, **params)
    wi, wo = directions(rng, 2000, lower=True), directions(rng, 2000, lower=True)
    for f in (m.f(wi, wo, **NP), m.f_cos(wi, wo, **NP)):
        assert f.shape == (2000, m.channels)
        assert np.all(np.isfinite(f)) and np.all(f >= 0)
        below = (wi[:, 2] <= 0) | (wo[:, 2] <= 0)
        assert np.all(f[below] == 0)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("name, params", ALL, ids=IDS)
def test_hard_cases(name, params, dtype):
    m = make_brdf(name, **params)
    wi, wo = hard_pairs(dtype)
    for f in (m.f(wi, wo, **NP), m.f_cos(wi, wo, **NP)):
        assert f.dtype == dtype
        assert np.all(np.isfinite(f)) and np.all(f >= 0), f
        assert np.all(f[:2] == 0) and np.all(f[4:6] == 0) and np.all(f[-2:] == 0)


@pytest.mark.parametrize("name, params", RECIPROCAL, ids=RECIPROCAL_IDS)
def test_reciprocity(name, params, rng):
    m = make_brdf(name, **params)
    wi, wo = directions(rng, 2000), directions(rng, 2000)
    np.testing.assert_allclose(m.f(wi, wo, **NP), m.f(wo, wi, **NP), rtol=1e-12, atol=1e-300)


def test_lecture_models_are_not_reciprocal():
    wi, wo = sph(0.2, 0.0), sph(1.2, np.pi)
    for name in ("phong", "blinn-phong"):
        m = make_brdf(name, kd=0, ks=1, **({"p": 1} if name == "phong" else {"s": 1}))
        a, b = m.f(wi, wo, **NP)[0], m.f(wo, wi, **NP)[0]
        assert a / b == pytest.approx(np.cos(1.2) / np.cos(0.2))   # the 1/(n·L) factor


@pytest.mark.parametrize("shape", [(6, 3), (2, 3, 3), (3,)])
@pytest.mark.parametrize("name, params", ALL[::3], ids=IDS[::3])
def test_broadcasting(name, params, shape, rng):
    m = make_brdf(name, **params)
    n = int(np.prod(shape[:-1]))
    wi = directions(rng, n).reshape(shape)
    wo = directions(rng, n).reshape(shape)
    f = m.f(wi, wo, **NP)
    assert f.shape == shape[:-1] + (m.channels,)
    flat = m.f(wi.reshape(-1, 3), wo.reshape(-1, 3), **NP)
    np.testing.assert_array_equal(f.reshape(-1, m.channels), flat)
    # one wi against many wo
    f1 = m.f(wi.reshape(-1, 3)[0], wo, **NP)
    assert f1.shape == shape[:-1] + (m.channels,)


def test_float32_in_float32_out():
    m = make_brdf("cook-torrance")
    w = np.array([[0, 0, 1]], np.float32)
    assert m.f(w, w, **NP).dtype == np.float32
    assert m.f(w, w.astype(np.float64), **NP).dtype == np.float64


# ---- bad input ---------------------------------------------------------------------------------

@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_direction_is_an_error(bad):
    m = make_brdf("lambert")
    with pytest.raises(InputError, match="finite"):
        m.f([[0, 0, 1.0], [bad, 0, 1]], [0, 0, 1.0], **NP)


@pytest.mark.parametrize("wi, msg", [([0, 1.0], "length 3"), ([["a", "b", "c"]], "numeric")])
def test_bad_direction_shapes(wi, msg):
    with pytest.raises(InputError, match=msg):
        make_brdf("lambert").f(wi, [0, 0, 1.0], **NP)


def test_non_broadcasting_shapes():
    with pytest.raises(InputError, match="broadcast"):
        make_brdf("lambert").f(np.ones((4, 3)), np.ones((5, 3)), **NP)


@pytest.mark.parametrize("name, params, match", [
    ("lambert", {"reflectance": 1.2}, "out of range"),
    ("lambert", {"reflectance": np.nan}, "not finite"),
    ("lambert", {"reflectance": "red"}, "not a number"),
    ("lambert", {"reflectance": True}, "not a number"),
    ("lambert", {"albedo": 0.5}, "unknown parameter 'albedo'"),
    ("cook-torrance", {"alpha": -0.1}, "out of range"),
    ("cook-torrance", {"alpha_x": 0.0}, "out of range"),
    ("cook-torrance", {"distribution": "phong"}, "ggx | beckmann"),
    ("cook-torrance", {"eta": [1.5, 1.5], "k": [0, 0, 0]}, "channel counts"),
    ("phong", {"p": -1}, "out of range"),
    ("phong", {"p": np.inf}, "not finite"),
    ("phong-normalized", {"reflectance": 0.6, "specular": 0.6}, "at most 1"),
    ("ward", {"reflectance": [0.5, 0.5, 0.9], "specular": 0.2}, "at most 1"),
    ("oren-nayar", {"sigma": 91}, "out of range"),
    ("sum", {"components": []}, "non-empty"),
    ("sum", {"components": [{"reflectance": 0.3}]}, "'model' key"),
])
def test_bad_parameters(name, params, match):
    with pytest.raises(ParameterError, match=match):
        make_brdf(name, **params)


def test_channel_counts_must_agree():
    with pytest.raises(ParameterError, match="channel counts"):
        make_brdf("phong-normalized", reflectance=[0.1, 0.2], specular=[0.1, 0.2, 0.3])
    m = make_brdf("lambert", reflectance=np.linspace(0.1, 0.9, 31))   # spectral
    assert m.channels == 31 and m.f([0, 0, 1.0], [0, 0, 1.0], **NP).shape == (31,)


def test_unknown_model_suggests_nearest():
    with pytest.raises(ParameterError, match="did you mean 'lambert'"):
        make_brdf("lamber")
    with pytest.raises(ParameterError, match="models are: lambert"):
        make_brdf("xyz")


def test_sum_energy_warning():
    with pytest.warns(BrdfvizWarning, match="add up to 1.3"):
        make_brdf("sum", components=[{"model": "lambert", "reflectance": 0.8},
                                     {"model": "phong-normalized", "reflectance": 0, "specular": 0.5}])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make_brdf("sum", components=[{"model": "lambert", "reflectance": 0.5}])


# ---- params and replace ---------------------------------------------------------------------------

@pytest.mark.parametrize("name, params", ALL, ids=IDS)
def test_params_round_trip(name, params):
    m = make_brdf(name, **params)
    assert make_brdf(name, **m.params) == m
    assert m.replace() == m


def test_replace_changes_one_parameter():
    m = make_brdf("cook-torrance", alpha=0.2, fresnel="schlick")
    m2 = m.replace(alpha=0.4)
    assert m2.alpha == 0.4 and m2.fresnel == "schlick" and m.alpha == 0.2
    assert m2.alphas == (0.4, 0.4)
    with pytest.raises(ParameterError):
        m.replace(alpha=-1)


def test_from_dict():
    m = brdf_from_dict({"model": "ward", "alpha": 0.3}, "plastic.toml")
    assert m.alpha == 0.3
    with pytest.raises(ParameterError, match="plastic.toml: ward: unknown parameter"):
        brdf_from_dict({"model": "ward", "alfa": 0.3}, "plastic.toml")


def test_energy_limit_is_declared_and_enforced():
    # the models that promise ρ_d + ρ_s <= 1 say so in one attribute, which construction checks
    # (and fitting keeps to: gonio.fit reads the same attribute)
    from brdfviz.gonio.fit import _energy_coupled
    limited = [name for name, cls in BRDF_MODELS.items() if cls.ENERGY_LIMITED]
    assert limited == ["phong-normalized", "blinn-phong-normalized", "ward"]
    assert [name for name, cls in BRDF_MODELS.items() if _energy_coupled(cls)] == limited
    for name in limited:
        cls = BRDF_MODELS[name]
        assert set(cls.ENERGY_LIMITED) <= {p.name for p in cls.PARAMS}
        m = make_brdf(name, reflectance=[0.25, 0.5, 0.75], specular=[0.75, 0.5, 0.25])   # sum 1
        assert np.all(m.reflectance + m.specular == 1)
        with pytest.raises(ParameterError, match=rf"{name}: reflectance \+ specular = 1.1 > 1"):
            make_brdf(name, reflectance=[0.5, 0.5, 0.6], specular=0.5)
    make_brdf("cook-torrance", reflectance=1.0, f0=1.0, fresnel="schlick")   # no such promise


@pytest.mark.parametrize("name", sorted(BRDF_MODELS))
def test_docstring_table_is_made_from_the_parameters(name):
    # one row per declared parameter, with its default, unit and range, before the Examples
    cls = BRDF_MODELS[name]
    doc = cls.__doc__
    lines = doc[:doc.index("Examples")].splitlines()
    rules = [i for i, line in enumerate(lines) if line.strip().startswith("=====")]
    assert len(rules) == 3 and lines[rules[0] + 1].split()[0] == "parameter"
    rows = lines[rules[1] + 1:rules[2]]
    assert [r.split()[0] for r in rows] == [p.name for p in cls.PARAMS]
    for p, row in zip(cls.PARAMS, rows):
        assert p.unit in row.split() and p.range in row and row.rstrip().endswith(p.doc)
    assert ("is refused" in doc) == bool(cls.ENERGY_LIMITED)
    assert "===" not in doc.split("\n\n")[0]          # the summary (brdfviz models) comes first


@pytest.mark.parametrize("name", sorted(BRDF_MODELS))
def test_docstring_has_formula_reference_and_table(name):
    doc = BRDF_MODELS[name].__doc__
    assert "f_r" in doc and "parameter" in doc and "default" in doc
    if name != "sum":
        assert any(str(year) in doc for year in range(1760, 2030))   # cites a paper


# ---- randomized parameters and directions -----------------------------------------------------

from hypothesis import given, settings, strategies as st  # noqa: E402

unit = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1e-3, 1)).filter(
    lambda v: 1e-6 < np.linalg.norm(v)).map(lambda v: np.array(v) / np.linalg.norm(v))
log_alpha = st.floats(-5, 1).map(lambda e: 10.0 ** e)
log_exponent = st.floats(-3, 6).map(lambda e: 10.0 ** e)


@settings(max_examples=150, deadline=None)
@given(wi=unit, wo=unit, ax=log_alpha, ay=log_alpha, dist=st.sampled_from(["ggx", "beckmann"]),
       fresnel=st.sampled_from(["none", "schlick", "dielectric", "conductor"]))
def test_cook_torrance_property(wi, wo, ax, ay, dist, fresnel):
    m = make_brdf("cook-torrance", distribution=dist, alpha_x=ax, alpha_y=ay, fresnel=fresnel,
                  eta=1.3, k=2.0 if fresnel == "conductor" else 0.0)
    a, b = m.f(wi, wo, **NP), m.f(wo, wi, **NP)
    assert np.all(np.isfinite(a)) and np.all(a >= 0)
    np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-300)


@settings(max_examples=150, deadline=None)
@given(wi=unit, wo=unit, n=log_exponent, name=st.sampled_from(["phong", "blinn-phong",
       "phong-normalized", "blinn-phong-normalized"]))
def test_exponent_models_property(wi, wo, n, name):
    key = {"phong": "p", "blinn-phong": "s"}.get(name, "n")
    m = make_brdf(name, **{key: n})
    for f in (m.f(wi, wo, **NP), m.f_cos(wi, wo, **NP)):
        assert np.all(np.isfinite(f)) and np.all(f >= 0)
