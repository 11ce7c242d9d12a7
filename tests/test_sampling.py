"""Sampling of every model: ``sample`` against ``pdf`` by Pearson's chi² test (as Mitsuba 3's
``chi2`` module does), the density's mass against the sampled mass, weights against
f_r cos θo / pdf and against closed forms, the numba kernels against the numpy reference, hard
cases, bad input, and Monte Carlo albedo with the models' own sampling.

Every chi² test of this module runs at the Šidák-corrected level 1 - (1 - 0.01)^(1/T) for its
T tests, so that all of them pass together with probability 0.99 when every sampler is right;
one test shows that a wrong density is rejected.
"""

import math
import zlib

import numpy as np
import pytest

from brdfviz import BRDF_MODELS, InputError, ParameterError, make_brdf
from brdfviz.chi2 import Cap, HEMISPHERE, fit_test, half_vector_density, sidak, to_half_vectors
from brdfviz.brdf.facets import g1_over_cos_ggx
from conftest import directions
from test_models import TABLE          # a small glossy table (the tabulated model needs a file)

NP = {"backend": "numpy"}
SAMPLES = 100_000


SUM = {"components": [{"model": "lambert", "reflectance": 0.3},
                      {"model": "cook-torrance", "alpha": 0.08, "fresnel": "schlick"},
                      {"model": "phong-normalized", "reflectance": 0.0, "specular": 0.3,
                       "n": 40}]}
ALL_PRINCIPLED = dict(metallic=0.4, subsurface=0.7, roughness=0.3, specular_tint=0.6,
                      anisotropic=0.8, sheen=1.0, sheen_tint=0.3, clearcoat=0.5,
                      clearcoat_gloss=0.2, base_color=[0.9, 0.2, 0.05])

# id: (model, parameters, incidence angles in degrees, lobe). The chi² grid: for lobe None the
# (cos θo, φo) grid over the hemisphere; ("wo", w) a cap of 10 w about the mirror direction,
# for lobes of width w about it; ("h", w) a cap of 10 w about the normal in the space of half
# vectors, for half-vector lobes of width w (the rest of the sphere is one more cell). Caps
# resolve lobes of any width.
CASES = {
    "lambert": ("lambert", {}, (0, 45, 89.9), None),
    "oren-nayar": ("oren-nayar", {"sigma": 30}, (0, 60, 89), None),
    "phong": ("phong", {}, (0, 60, 89), None),
    "phong-p1e6": ("phong", {"kd": 0.0, "ks": 1.0, "p": 1e6}, (30, 85), ("wo", 1.4e-3)),
    "blinn-phong": ("blinn-phong", {}, (0, 60, 89), None),
    "blinn-phong-s1e5": ("blinn-phong", {"kd": 0.0, "s": 1e5}, (20, 80), ("h", 3e-3)),
    "phong-normalized": ("phong-normalized", {}, (0, 45, 80), None),
    "phong-normalized-n1e6": ("phong-normalized", {"n": 1e6}, (0, 70, 89), ("wo", 1.4e-3)),
    "blinn-normalized": ("blinn-phong-normalized", {"n": 50}, (0, 60, 89), None),
    "blinn-normalized-n1e4": ("blinn-phong-normalized", {"n": 1e4, "reflectance": 0.1},
                              (30, 88), ("h", 1e-2)),
    "ggx": ("cook-torrance", {"alpha": 0.3}, (0, 45, 80, 89.5), None),
    "ggx-rough": ("cook-torrance", {"alpha": 1.0}, (60,), None),
    "ggx-aniso": ("cook-torrance", {"alpha_x": 0.05, "alpha_y": 0.4, "fresnel": "schlick",
                                    "f0": 0.5, "reflectance": 0.3}, (30, 70), None),
    "ggx-alpha1e-4": ("cook-torrance", {"alpha": 1e-4, "reflectance": 0.2}, (0, 60, 89),
                      ("h", 1e-4)),
    "beckmann": ("cook-torrance", {"distribution": "beckmann", "alpha": 0.3}, (0, 60, 89),
                 None),
    "beckmann-aniso": ("cook-torrance", {"distribution": "beckmann", "alpha_x": 0.1,
                                         "alpha_y": 0.5, "fresnel": "conductor", "eta": 0.2,
                                         "k": 3.0}, (40,), None),
    "beckmann-alpha1e-4": ("cook-torrance", {"distribution": "beckmann", "alpha": 1e-4},
                           (45, 89), ("h", 1e-4)),
    "ward": ("ward", {}, (0, 60, 85), None),
    "ward-aniso": ("ward", {"alpha_x": 0.04, "alpha_y": 0.3, "specular": 0.6,
                            "reflectance": 0.2}, (45,), None),
    "ward-alpha1e-4": ("ward", {"alpha": 1e-4}, (30, 80), ("h", 1e-4)),
    "sum": ("sum", SUM, (0, 50, 85), None),
    "tabulated": ("tabulated", {"path": TABLE}, (10, 50, 80), None),
    "principled": ("principled", {}, (0, 45, 85), None),
    "principled-all": ("principled", ALL_PRINCIPLED, (30, 70), None),
    "principled-metal": ("principled", {"metallic": 1.0, "anisotropic": 1.0,
                                        "roughness": 0.4}, (45,), None),
    "principled-smooth": ("principled", {"roughness": 0.05, "clearcoat": 1.0,
                                         "clearcoat_gloss": 0.9}, (20, 80), ("h", 2.5e-3)),
}
TESTS = [(case, t) for case, (_, _, thetas, _) in CASES.items() for t in thetas]
LEVEL = sidak(0.01, len(TESTS))
MODELS = {case: make_brdf(name, **params) for case, (name, params, _, _) in CASES.items()}


def test_every_model_is_sampled():
    assert {name for name, *_ in CASES.values()} == set(BRDF_MODELS)


def incidence(theta_deg, phi=0.3):
    t = math.radians(theta_deg)
    return np.array([math.sin(t) * math.cos(phi), math.sin(t) * math.sin(phi), math.cos(t)])


def draw(model, wi, n=SAMPLES, seed=1, backend="numba"):
    u = np.random.default_rng(seed).random((n, 3))
    return model.sample(np.broadcast_to(wi, (n, 3)), u, backend=backend, with_pdf=True)


def density(model, wi):
    return lambda w: model.pdf(np.broadcast_to(wi, w.shape), w)




# ---- the chi² tests ------------------------------------------------------------------------

@pytest.mark.parametrize("case, theta", TESTS, ids=[f"{c}-{t:g}" for c, t in TESTS])
def test_chi2(case, theta):
    model, lobe = MODELS[case], CASES[case][3]
    wi = incidence(theta)
    wo, _, _ = draw(model, wi, seed=zlib.crc32(f"{case}{theta}".encode()))
    if lobe is None:
        # a piecewise-constant density needs no finer cells than 1e-6 (0.1 of a sample)
        tol = 1e-6 if case == "tabulated" else None
        result = fit_test(wo, density(model, wi), HEMISPHERE, res=(24, 48), tol=tol)
    elif lobe[0] == "wo":
        cap = Cap(tuple(wi * [-1.0, -1.0, 1.0]), min(math.pi / 2, 10 * lobe[1]))
        result = fit_test(wo, density(model, wi), cap, res=(16, 32))
    else:
        cap = Cap((0.0, 0.0, 1.0), min(math.pi / 2, 10 * lobe[1]))
        result = fit_test(to_half_vectors(wi, wo), half_vector_density(density(model, wi), wi),
                          cap, res=(16, 32))
    assert result.dof > 20, result          # the grid resolves the lobe: a real test
    assert result.p_value > LEVEL, (result.statistic, result.dof, result.p_value)


def test_chi2_rejects_a_wrong_density():
    """The test can fail: samples of cos^20 about the mirror direction against cos^22's
    density, and cosine samples against the uniform density."""
    from brdfviz.brdf.lobes import PHONG, Mixture
    wi = np.ascontiguousarray(np.broadcast_to(incidence(30), (SAMPLES, 3)))
    u = np.random.default_rng(5).random((SAMPLES, 3))
    wo, _ = Mixture([PHONG], [[20.0, 0]], np.ones((SAMPLES, 1))).sample(wi, u, "numpy")

    def wrong(w):
        return Mixture([PHONG], [[22.0, 0]], np.ones((len(w), 1))).pdf(
            np.ascontiguousarray(np.broadcast_to(wi[0], w.shape)), w, "numpy")
    assert fit_test(wo, wrong, res=(24, 48)).p_value < 1e-12
    lam = make_brdf("lambert")
    wo, _, _ = draw(lam, incidence(0))
    assert fit_test(wo, lambda w: np.where(w[:, 2] > 0, 1 / (2 * np.pi), 0.0),
                    res=(24, 48)).p_value < 1e-12


# ---- the density's mass, the weights --------------------------------------------------------

@pytest.mark.parametrize("case", CASES)
def test_density_integrates_to_the_sampled_mass(case):
    """∫ pdf over the upper hemisphere by a second method (radiometry's quadrature, graded
    about the mirror direction; for the tabulated model's piecewise-constant density, whose
    jumps that rule does not see, chi2.integrate's adaptive cells) against the fraction of
    samples above the horizon."""
    from brdfviz.chi2 import integrate
    from brdfviz.radiometry import albedo_quadrature
    from brdfviz.sampling import DensityAsBRDF
    model = MODELS[case]
    for theta in CASES[case][2]:
        wi = incidence(theta, phi=0.0)
        wo, weight, pdf = draw(model, wi, seed=7)
        sampled = float(np.mean((wo[:, 2] > 0) & (pdf > 0)))
        if case == "tabulated":     # to about 1e-4 (finer costs seconds)
            mass = float(integrate(density(model, wi), HEMISPHERE, (24, 48), tol=1e-6,
                                   max_depth=4).sum())
            tol = 2e-4
        else:
            mass = float(albedo_quadrature(DensityAsBRDF(model), math.radians(theta))[0][0, 0])
            tol = 1e-5
        sigma = math.sqrt(max(sampled * (1 - sampled), 1 / SAMPLES) / SAMPLES)
        assert abs(mass - sampled) < 5 * sigma + tol, (theta, mass, sampled)
        assert mass <= 1 + tol


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("case", CASES)
def test_weight_is_f_cos_over_pdf(case, backend):
    model = MODELS[case]
    rng = np.random.default_rng(3)
    wi = np.concatenate([directions(rng, 3000), hard_incidence()])
    u = np.concatenate([rng.random((3000, 3)), hard_u(len(hard_incidence()))])
    wo, weight, pdf = model.sample(wi, u, backend=backend, with_pdf=True)
    np.testing.assert_allclose(pdf, model.pdf(wi, wo, backend=backend), rtol=1e-12, atol=0)
    f = model.f(wi, wo, backend=backend)
    ok = (wo[:, 2] > 0) & (pdf > 0)
    expect = np.where(ok[:, None], f * np.maximum(wo[:, 2], 0)[:, None]
                      / np.where(ok, pdf, 1)[:, None], 0)
    np.testing.assert_allclose(weight, expect, rtol=1e-10, atol=1e-300)
    assert np.all(weight[~ok] == 0)


def hard_incidence():
    """Normal, grazing (cos θi = 0.01, 1e-8, 1e-300, 0), on the horizon and below."""
    g = [0.01, 1e-8, 1e-300]
    rows = [[0, 0, 1.0]] + [[math.sqrt(1 - c * c), 0, c] for c in g]
    rows += [[1.0, 0, 0], [0.6, 0, -1e-17], [0, 0, -1.0]]
    return np.repeat(np.array(rows), 4, axis=0)


def hard_u(n):
    """Samples at the corners of the square: 0 and 1 in every component."""
    corners = np.array([[0, 0, 0], [1, 1, 1], [0, 1, 0.5], [1, 0, 1e-300]], dtype=float)
    return np.tile(corners, (n // 4, 1))


@pytest.mark.parametrize("case", CASES)
def test_hard_cases(case):
    """Finite, unit wo; finite, non-negative weights and densities, 0 where wi or wo is not
    above the horizon; numba and numpy agree."""
    model = MODELS[case]
    wi, u = hard_incidence(), hard_u(len(hard_incidence()))
    for backend in ("numba", "numpy"):
        wo, weight, pdf = model.sample(wi, u, backend=backend, with_pdf=True)
        assert np.all(np.isfinite(wo)) and np.allclose(np.linalg.norm(wo, axis=1), 1)
        assert np.all(np.isfinite(weight)) and np.all(weight >= 0)
        assert np.all(np.isfinite(pdf)) and np.all(pdf >= 0)
        assert np.all(weight[wi[:, 2] <= 0] == 0) and np.all(weight[wo[:, 2] <= 0] == 0)
    ref = model.sample(wi, u, backend="numpy", with_pdf=True)
    for a, b in zip(model.sample(wi, u, with_pdf=True), ref):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("case", CASES)
def test_kernel_equals_numpy(case):
    model = MODELS[case]
    rng = np.random.default_rng(11)
    # above the parallel threshold of the kernels, half of wi over the whole sphere
    wi = np.concatenate([directions(rng, 3000), directions(rng, 3000, lower=True)])
    u = rng.random((6000, 3))
    a = model.sample(wi, u, with_pdf=True)
    b = model.sample(wi, u, backend="numpy", with_pdf=True)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, rtol=1e-11, atol=1e-300)
    wo = directions(rng, 6000, lower=True)
    np.testing.assert_allclose(model.pdf(wi, wo), model.pdf(wi, wo, **NP), rtol=1e-11,
                               atol=1e-300)


# ---- weights in closed form (independent of the sampler's density) ----------------------------

def _pure_lobe_samples(model, theta=40, n=4000):
    wi = np.broadcast_to(incidence(theta), (n, 3))
    u = np.random.default_rng(2).random((n, 3))
    wo, weight = model.sample(wi, u)
    up = wo[:, 2] > 0
    return wi[up], wo[up], weight[up]


def test_lambert_weight_is_the_reflectance():
    _, _, weight = _pure_lobe_samples(make_brdf("lambert", reflectance=[0.2, 0.5, 0.9]))
    np.testing.assert_allclose(weight, np.broadcast_to([0.2, 0.5, 0.9], weight.shape), rtol=1e-14)


@pytest.mark.parametrize("alpha", [(1e-4, 1e-4), (0.3, 0.3), (0.05, 0.6)])
def test_ggx_visible_normal_weight_is_g1_of_wo(alpha):
    """Heitz (2018), eq. 19: with F = 1, weight = G2/G1(wi) = G1(wo) (separable Smith)."""
    ax, ay = alpha
    wi, wo, weight = _pure_lobe_samples(make_brdf("cook-torrance", alpha_x=ax, alpha_y=ay))
    g1 = g1_over_cos_ggx(wo, ax, ay) * wo[:, 2]
    np.testing.assert_allclose(weight[:, 0], g1, rtol=1e-10)


@pytest.mark.parametrize("n", [0, 20, 1e6])
def test_phong_normalized_lobe_weight(n):
    """Lafortune & Willems (1994): f cos θo / p = ρ_s (n + 2)/(n + 1) cos θo."""
    wi, wo, weight = _pure_lobe_samples(make_brdf("phong-normalized", reflectance=0,
                                                  specular=0.7, n=n))
    np.testing.assert_allclose(weight[:, 0], 0.7 * (n + 2) / (n + 1) * wo[:, 2], rtol=1e-10)


@pytest.mark.parametrize("n", [0, 50, 1e5])
def test_blinn_normalized_lobe_weight(n):
    """f cos θo / p = ρ_s N(n) cos^n θh cos θo / ((n+1)/(2π) cos^n θh / (4 wo·h))."""
    m = make_brdf("blinn-phong-normalized", reflectance=0, specular=0.6, n=n)
    wi, wo, weight = _pure_lobe_samples(m)
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=1)[:, None]
    expect = 0.6 * m.norm * 4 * np.sum(wo * h, axis=1) * wo[:, 2] * 2 * np.pi / (n + 1)
    np.testing.assert_allclose(weight[:, 0], expect, rtol=1e-9)


@pytest.mark.parametrize("alpha", [(0.2, 0.2), (0.04, 0.3), (1e-4, 1e-4)])
def test_ward_lobe_weight(alpha):
    """Walter (2005), eq. 10: weight = ρ_s (wo·h) cos³θh sqrt(cos θo / cos θi)."""
    ax, ay = alpha
    wi, wo, weight = _pure_lobe_samples(make_brdf("ward", reflectance=0, specular=0.5,
                                                  alpha_x=ax, alpha_y=ay))
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=1)[:, None]
    expect = 0.5 * np.sum(wo * h, axis=1) * h[:, 2] ** 3 * np.sqrt(wo[:, 2] / wi[:, 2])
    np.testing.assert_allclose(weight[:, 0], expect, rtol=1e-9)


def test_lecture_phong_weight_carries_one_over_cos_theta_i():
    """The lecture's f_r has 1/cos θi; the weight of a lobe sample is k_s 2π cos θo /
    ((p + 1) cos θi): finite at grazing incidence, and its mean is the albedo of that f_r."""
    from brdfviz.radiometry import albedo_quadrature
    m = make_brdf("phong", kd=0.0, ks=1.0, p=30)
    for theta in (10, 80, 89.9):
        wi, wo, weight = _pure_lobe_samples(m, theta, n=40_000)
        assert np.all(np.isfinite(weight))
        exact = albedo_quadrature(m, math.radians(theta))[0][0, 0]
        assert abs(weight[:, 0].sum() / 40_000 - exact) < 0.02 * exact
        np.testing.assert_allclose(weight[:, 0], 2 * np.pi / 31 * wo[:, 2] / wi[:, 2], rtol=1e-10)


# ---- the interface ---------------------------------------------------------------------------

class TestSampleInterface:
    def test_broadcasting_and_shapes(self):
        m = MODELS["ggx-aniso"]
        wi = np.stack([incidence(20), incidence(70)])[:, None, :]       # (2, 1, 3)
        u = np.random.default_rng(0).random((5, 3))                     # (5, 3)
        wo, weight, pdf = m.sample(wi, u, with_pdf=True)
        assert wo.shape == (2, 5, 3) and weight.shape == (2, 5, 3) and pdf.shape == (2, 5)
        assert m.pdf(wi, wo).shape == (2, 5)
        one = m.sample(incidence(20), u[0])
        np.testing.assert_allclose(one[0], wo[0, 0])
        assert one[0].shape == (3,) and one[1].shape == (3,)

    def test_float32_is_promoted(self):
        m = make_brdf("lambert")
        wo, weight = m.sample(np.float32([0, 0, 1]), np.float32([0.5, 0.5, 0.5]))
        assert wo.dtype == np.float64 and weight.dtype == np.float64

    @pytest.mark.parametrize("u, match", [([0.5, 0.5], "last axis of length 3"),
                                          ([0.5, 1.5, 0.5], r"\[0, 1\]"),
                                          ([0.5, -0.1, 0.5], r"\[0, 1\]"),
                                          ([0.5, np.nan, 0.5], r"\[0, 1\]")])
    def test_bad_samples(self, u, match):
        with pytest.raises(InputError, match=match):
            make_brdf("lambert").sample([0, 0, 1.0], u)

    @pytest.mark.parametrize("backend", ["numba", "numpy"])
    def test_non_finite_direction(self, backend):
        m = make_brdf("principled")
        with pytest.raises(InputError, match="NaN or infinite"):
            m.sample([np.nan, 0, 1], [0.5, 0.5, 0.5], backend=backend)
        with pytest.raises(InputError, match="NaN or infinite"):
            m.pdf([0, 0, 1.0], [np.inf, 0, 1], backend=backend)

    def test_bad_backend(self):
        with pytest.raises(ParameterError, match="backend"):
            make_brdf("lambert").sample([0, 0, 1.0], [0.5, 0.5, 0.5], backend="cuda")
        with pytest.raises(ParameterError, match="backend"):
            make_brdf("lambert").pdf([0, 0, 1.0], [0, 0, 1.0], backend="cuda")

    def test_pdf_is_zero_below_the_horizon_and_cosine_for_wi_below(self):
        m = MODELS["principled-all"]
        wi = np.array([incidence(30), incidence(30), [0, 0, -1.0]])
        wo = np.array([[0.6, 0, -0.8], [1.0, 0, 0], [0.6, 0, 0.8]])
        np.testing.assert_allclose(m.pdf(wi, wo), [0, 0, 0.8 / np.pi])


# ---- Monte Carlo albedo with the models' own sampling -------------------------------------------

def test_mc_albedo_uses_model_sampling_by_default():
    from brdfviz.radiometry import albedo
    m = make_brdf("cook-torrance", alpha=0.01)
    theta = np.radians([0, 60])
    default = albedo(m, theta, method="mc", samples=20_000, seed=3)
    model = albedo(m, theta, method="mc", samples=20_000, seed=3, sampling="model")
    np.testing.assert_array_equal(default.value, model.value)
    exact = albedo(m, theta).value
    assert np.all(np.abs(default.value - exact) < 5 * default.stderr + 1e-12)


@pytest.mark.parametrize("name, params", [("cook-torrance", {"alpha": 0.01}),
                                          ("phong-normalized", {"n": 1e4}),
                                          ("principled", {"roughness": 0.1, "clearcoat": 1})])
def test_model_sampling_beats_the_fixed_mixture_on_sharp_lobes(name, params):
    """The same samples count: the models' own sampling has a far smaller standard error than
    the cosine / log-radial mixture, and both agree with the quadrature."""
    from brdfviz.radiometry import albedo
    m = make_brdf(name, **params)
    theta = np.radians([0, 45, 80])
    exact = albedo(m, theta).value
    runs = {s: albedo(m, theta, method="mc", samples=20_000, seed=4, sampling=s)
            for s in ("model", "mixture")}
    for r in runs.values():
        assert np.all(np.abs(r.value - exact) < 5 * r.stderr + 1e-9)
    # the mean over the channels: one choice of lobes cannot suit every channel best
    assert np.all(runs["model"].stderr.mean(axis=1) < runs["mixture"].stderr.mean(axis=1) / 3)


@pytest.mark.parametrize("sampling", ["uniform", "cosine", "mixture", "model"])
def test_every_sampling_strategy_is_unbiased(sampling):
    from brdfviz.radiometry import albedo
    m = make_brdf("principled", roughness=0.6, sheen=0.5)
    theta = np.radians([10, 70])
    r = albedo(m, theta, method="mc", samples=40_000, seed=1, sampling=sampling)
    assert np.all(np.abs(r.value - albedo(m, theta).value) < 5 * r.stderr)


def test_bad_sampling_strategy():
    from brdfviz.radiometry import albedo
    with pytest.raises(ParameterError, match="sampling"):
        albedo(make_brdf("lambert"), 0.3, method="mc", sampling="importance")
    with pytest.raises(ParameterError, match="sampling"):
        albedo(make_brdf("lambert"), 0.3, sampling="model")     # quadrature takes none


# ---- brdfviz sample and its study -------------------------------------------------------------

def test_cli_sample_json():
    import json
    from conftest import ok
    data = json.loads(ok("sample", "cook-torrance", "-p", "alpha=0.02", "-p",
                         "reflectance=0.3", "--theta-i", "70", "--mc-samples", "40000",
                         "--json").output)
    assert data["model"]["model"] == "cook-torrance" and data["samples"] == 40000
    assert data["chi2_hemisphere"]["p_value"] > 1e-4 and data["chi2_hemisphere"]["dof"] > 100
    assert data["chi2_lobe"]["space"] == "h" and data["chi2_lobe"]["p_value"] > 1e-4
    assert 0.99 < data["efficiency"] <= 1
    est, ref, err = (np.array(data[k]) for k in ("albedo_estimate", "albedo_quadrature",
                                                  "stderr"))
    assert np.all(np.abs(est - ref) < 5 * err + 1e-9)
    assert abs(data["sampled_mass"] - data["pdf_mass"]) < 0.002


def test_cli_sample_picture(tmp_path):
    from PIL import Image
    from conftest import ok
    out = tmp_path / "s.png"
    text = ok("sample", "principled", "-p", "roughness=0.2", "--theta-i", "30", "--mc-samples",
              "20000", "--out", out, "--size", "900x360").output
    assert "chi² hemisphere" in text and "efficiency" in text and f"wrote {out}" in text
    img = np.asarray(Image.open(out).convert("RGB"), dtype=float)
    assert img.shape[1] == 900 and img.shape[0] >= 720        # two rows: hemisphere and lobe
    assert img.std() > 20


def test_cli_sample_a_needle_lobe_is_tested_on_its_cap():
    import json
    from conftest import ok
    data = json.loads(ok("sample", "cook-torrance", "-p", "alpha=1e-4", "--theta-i", "40",
                         "--mc-samples", "20000", "--json").output)
    assert data["chi2_hemisphere"] is None and data["chi2_lobe"]["cap_deg"] < 0.5
    assert data["chi2_lobe"]["p_value"] > 1e-4


@pytest.mark.parametrize("args, fragments", [
    (("sample", "lambert", "--theta-i", "90"), ("--theta-i", "[0, 90)")),
    (("sample", "lambert", "--theta-i", "-5"), ("--theta-i",)),
    (("sample", "lambert", "--mc-samples", "10"), ("--mc-samples",)),
    (("sample", "lambert", "--out", "s.jpg"), ("s.jpg", ".png")),
    (("sample", "lamber"), ("unknown model 'lamber'",)),
    (("sample",), ("no material", "--material")),
])
def test_cli_sample_bad_input(args, fragments):
    from conftest import assert_one_line_error, run
    assert_one_line_error(run(*args), *fragments)


def test_study_rejects_bad_arguments():
    from brdfviz.sampling import study_sampling
    m = make_brdf("lambert")
    with pytest.raises(InputError, match="theta_i"):
        study_sampling(m, math.pi / 2)
    with pytest.raises(ParameterError, match="samples"):
        study_sampling(m, 0.3, samples=10)
