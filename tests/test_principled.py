"""The principled model against an independent computation of Burley's formulas (the BRDF
Explorer's disney.brdf, restated here in scalar Python, one dot product at a time), its
defaults, term decomposition and normalizations, and every command taking it.

Hard cases, reciprocity, broadcasting and the kernels are covered with the other models
(tests/test_models.py, tests/test_kernels.py), sampling in tests/test_sampling.py, Mitsuba 3's
``principled`` in tests/test_principled_mitsuba.py.
"""

import json
import math

import numpy as np
import pytest

from brdfviz import ParameterError, make_brdf
from brdfviz.brdf.principled import EXPLORER_BASE_COLOR, Principled
from conftest import directions, ok


# -- disney.brdf's BRDF(L, V, N, X, Y), written out again from the shader -----------------------

def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _mix(a, b, t):
    return a * (1 - t) + b * t


def _schlick(u):
    m = min(max(1 - u, 0.0), 1.0)
    return m ** 5


def disney(L, V, display, metallic=0.0, subsurface=0.0, specular=0.5, roughness=0.5,
           specularTint=0.0, anisotropic=0.0, sheen=0.0, sheenTint=0.5, clearcoat=0.0,
           clearcoatGloss=1.0):
    """f_r per channel of disney.brdf for one pair; ``display`` is the Explorer's slider
    colour (mon2lin: each component ** 2.2). N = z, X = x, Y = y."""
    N, X, Y = (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    NdotL, NdotV = _dot(N, L), _dot(N, V)
    if NdotL < 0 or NdotV < 0:
        return [0.0, 0.0, 0.0]
    s = [L[k] + V[k] for k in range(3)]
    norm = math.sqrt(_dot(s, s))
    H = [x / norm for x in s]
    NdotH, LdotH = _dot(N, H), _dot(L, H)
    Cdlin = [c ** 2.2 for c in display]
    Cdlum = 0.3 * Cdlin[0] + 0.6 * Cdlin[1] + 0.1 * Cdlin[2]
    Ctint = [c / Cdlum for c in Cdlin] if Cdlum > 0 else [1.0, 1.0, 1.0]
    Cspec0 = [_mix(specular * 0.08 * _mix(1.0, t, specularTint), c, metallic)
              for t, c in zip(Ctint, Cdlin)]
    Csheen = [_mix(1.0, t, sheenTint) for t in Ctint]
    FL, FV = _schlick(NdotL), _schlick(NdotV)
    Fd90 = 0.5 + 2 * LdotH * LdotH * roughness
    Fd = _mix(1.0, Fd90, FL) * _mix(1.0, Fd90, FV)
    Fss90 = LdotH * LdotH * roughness
    Fss = _mix(1.0, Fss90, FL) * _mix(1.0, Fss90, FV)
    ss = 1.25 * (Fss * (1 / (NdotL + NdotV) - 0.5) + 0.5)
    aspect = math.sqrt(1 - anisotropic * 0.9)
    ax, ay = max(0.001, roughness ** 2 / aspect), max(0.001, roughness ** 2 * aspect)
    HdotX, HdotY = _dot(H, X), _dot(H, Y)
    Ds = 1 / (math.pi * ax * ay * ((HdotX / ax) ** 2 + (HdotY / ay) ** 2 + NdotH * NdotH) ** 2)
    FH = _schlick(LdotH)
    Fs = [_mix(c, 1.0, FH) for c in Cspec0]

    def smith_aniso(NdotW, WdotX, WdotY):
        return 1 / (NdotW + math.sqrt((WdotX * ax) ** 2 + (WdotY * ay) ** 2 + NdotW ** 2))

    Gs = smith_aniso(NdotL, _dot(L, X), _dot(L, Y)) * smith_aniso(NdotV, _dot(V, X), _dot(V, Y))
    Fsheen = [FH * sheen * c for c in Csheen]
    a = _mix(0.1, 0.001, clearcoatGloss)
    Dr = (a * a - 1) / (math.pi * math.log(a * a) * (1 + (a * a - 1) * NdotH * NdotH))
    Fr = _mix(0.04, 1.0, FH)

    def smith(NdotW, alphaG):
        aa, b = alphaG * alphaG, NdotW * NdotW
        return 1 / (NdotW + math.sqrt(aa + b - aa * b))

    Gr = smith(NdotL, 0.25) * smith(NdotV, 0.25)
    return [((1 / math.pi) * _mix(Fd, ss, subsurface) * cd + fsh) * (1 - metallic)
            + Gs * fs * Ds + 0.25 * clearcoat * Gr * Fr * Dr
            for cd, fsh, fs in zip(Cdlin, Fsheen, Fs)]


# Explorer parameters: the slider colour, then the other sliders
SETS = [
    ((0.82, 0.67, 0.16), {}),
    ((0.9, 0.3, 0.1), dict(metallic=0.3, subsurface=0.6, specular=0.8, roughness=0.25,
                           specularTint=0.7, anisotropic=0.6, sheen=0.9, sheenTint=0.2,
                           clearcoat=0.7, clearcoatGloss=0.35)),
    ((0.2, 0.5, 0.95), dict(metallic=1.0, roughness=0.05, anisotropic=1.0, clearcoat=1.0,
                            clearcoatGloss=1.0)),
    ((0.0, 0.0, 0.0), dict(roughness=1.0, sheen=1.0, sheenTint=1.0, subsurface=1.0)),
    ((1.0, 1.0, 1.0), dict(roughness=0.0, specular=0.0, clearcoatGloss=0.0, clearcoat=0.3)),
]
SNAKE = {"specularTint": "specular_tint", "sheenTint": "sheen_tint",
         "clearcoatGloss": "clearcoat_gloss"}


def ours(display, sliders):
    return make_brdf("principled", base_color=[c ** 2.2 for c in display],
                     **{SNAKE.get(k, k): v for k, v in sliders.items()})


class TestAgainstBurley:
    @pytest.mark.parametrize("display, sliders", SETS)
    @pytest.mark.parametrize("backend", ["numba", "numpy"])
    def test_to_1e12(self, display, sliders, backend, rng):
        wi, wo = directions(rng, 400), directions(rng, 400)
        keep = (wi[:, 2] > 1e-3) & (wo[:, 2] > 1e-3)
        wi, wo = wi[keep], wo[keep]
        expect = np.array([disney(a, b, display, **sliders) for a, b in zip(wi, wo)])
        got = ours(display, sliders).f(wi, wo, backend=backend)
        np.testing.assert_allclose(got, expect, rtol=1e-12, atol=0)

    def test_grazing_and_retro_reflection(self):
        """The pairs where single terms are largest: grazing light (sheen, subsurface's
        1/(cos θl + cos θv), F_D90), retro-reflection (θd = 0), the mirror direction."""
        t = np.radians([0.5, 30, 60, 89.5])
        wi = np.stack([np.sin(t), 0 * t, np.cos(t)], axis=-1)
        for wo in (wi * [-1, 1, 1], wi, np.roll(wi, 1, axis=0) * [-1, 1, 1]):
            for display, sliders in SETS:
                expect = np.array([disney(a, b, display, **sliders) for a, b in zip(wi, wo)])
                got = ours(display, sliders).f(wi, wo)
                np.testing.assert_allclose(got, expect, rtol=1e-11, atol=0)


def test_defaults_are_the_explorers():
    """disney.brdf's parameter block: baseColor .82 .67 .16 (display values), metallic 0,
    subsurface 0, specular .5, roughness .5, specularTint 0, anisotropic 0, sheen 0,
    sheenTint .5, clearcoat 0, clearcoatGloss 1, each in [0, 1]."""
    p = {q.name: q for q in Principled.PARAMS}
    np.testing.assert_allclose(EXPLORER_BASE_COLOR, np.array([0.82, 0.67, 0.16]) ** 2.2,
                               rtol=1e-6)
    defaults = {k: v.default for k, v in p.items()}
    assert defaults == {"base_color": EXPLORER_BASE_COLOR, "metallic": 0.0, "subsurface": 0.0,
                        "specular": 0.5, "roughness": 0.5, "specular_tint": 0.0,
                        "anisotropic": 0.0, "sheen": 0.0, "sheen_tint": 0.5, "clearcoat": 0.0,
                        "clearcoat_gloss": 1.0}
    assert all((q.low, q.high) == (0, 1) for q in p.values())
    # the default model is the Explorer's default material (its colour to 6 digits)
    rng = np.random.default_rng(1)
    wi, wo = directions(rng, 50), directions(rng, 50)
    expect = np.array([disney(a, b, (0.82, 0.67, 0.16)) for a, b in zip(wi, wo)])
    np.testing.assert_allclose(make_brdf("principled").f(wi, wo), expect, rtol=2e-6)


@pytest.mark.parametrize("params, match", [
    ({"roughness": 1.5}, "roughness=1.5 is out of range"),
    ({"base_color": [0.5, 1.2, 0.1]}, "base_color=1.2"),
    ({"clearcoat": -0.1}, "clearcoat"),
    ({"sheen_tint": float("nan")}, "not finite"),
    ({"gloss": 1}, "unknown parameter 'gloss'"),
])
def test_bad_parameters(params, match):
    with pytest.raises(ParameterError, match=match):
        make_brdf("principled", **params)


def test_terms_add_up_and_isolate(rng):
    m = ours(*SETS[1])
    wi, wo = directions(rng, 500, lower=True), directions(rng, 500)
    t = m.terms(wi, wo)
    assert set(t) == {"diffuse", "sheen", "specular", "clearcoat"}
    np.testing.assert_allclose(sum(t.values()), m.f(wi, wo, backend="numpy"), rtol=1e-14)
    # each term alone, by its parameters
    zero = dict(base_color=0.0, specular=0.0, metallic=0.0)
    only = {"sheen": make_brdf("principled", sheen=1.0, **zero),
            "clearcoat": make_brdf("principled", clearcoat=1.0, **zero)}
    for name, model in only.items():
        parts = model.terms(wi, wo)
        assert np.all(parts["diffuse"] == 0) and np.any(parts[name] > 0)


def test_metallic_has_no_diffuse_and_schlick_to_the_base_colour(rng):
    m = make_brdf("principled", metallic=1.0, base_color=[0.9, 0.5, 0.1], sheen=1.0)
    wi, wo = directions(rng, 300), directions(rng, 300)
    t = m.terms(wi, wo)
    assert np.all(t["diffuse"] == 0) and np.all(t["sheen"] == 0)
    # at the mirror direction of normal incidence F = base colour, f = C D G/(4) with D(n)
    f = m.f([0, 0, 1.0], [0, 0, 1.0])
    alpha = 0.25
    np.testing.assert_allclose(f, np.array([0.9, 0.5, 0.1]) / (4 * np.pi * alpha ** 2),
                               rtol=1e-12)


@pytest.mark.parametrize("gloss", [0.0, 0.5, 1.0])
def test_gtr1_is_normalized(gloss):
    """∫ D_GTR1(θh) cos θh dωh = 1 (Burley 2012, App. B eq. 4, as corrected Aug 2012)."""
    from brdfviz.brdf.facets import d_gtr1
    from brdfviz.brdf.principled import clearcoat_alpha
    a = clearcoat_alpha(gloss)
    x, w = np.polynomial.legendre.leggauss(400)
    # θh on a grid graded toward 0, where a lobe of width α lives: θ = (π/2) s², ds Gauss
    s = (x + 1) / 2
    theta = np.pi / 2 * s * s
    h = np.stack([np.sin(theta), 0 * theta, np.cos(theta)], axis=-1)
    integrand = d_gtr1(h, a) * np.cos(theta) * np.sin(theta) * 2 * np.pi * np.pi * s
    assert abs(np.sum(integrand * w / 2) - 1) < 1e-9


def test_albedo_is_plausible():
    """Not energy conserving (the diffuse and specular terms add), but bounded: the
    Explorer's default reflects at most the base colour plus the specular lobe."""
    from brdfviz.radiometry import albedo
    a = albedo(make_brdf("principled", base_color=1.0), np.radians([0, 45, 80, 89])).value
    assert np.all(a > 0.9) and np.all(a < 1.4)
    # a black metal reflects only Schlick's grazing term (F0 = 0 but F -> 1 at grazing)
    m = make_brdf("principled", base_color=0.0, metallic=1.0, roughness=0.2)
    a = albedo(m, np.radians([0, 60, 85])).value[:, 0]
    assert a[0] < 1e-5 and a[0] < a[1] < a[2] < 0.5


# -- every command takes it ---------------------------------------------------------------------

P = ("principled", "-p", "roughness=0.35", "-p", "clearcoat=0.6", "-p", "sheen=0.4",
     "-p", "base_color=0.7,0.2,0.1")


def test_eval_albedo_check(tmp_path):
    data = json.loads(ok("eval", *P, "--wi", "30,0", "--wo", "30,180", "--json").output)
    expect = disney(np.array([0.5, 0, math.sqrt(0.75)]), np.array([-0.5, 0, math.sqrt(0.75)]),
                    [c ** (1 / 2.2) for c in (0.7, 0.2, 0.1)], roughness=0.35, clearcoat=0.6,
                    sheen=0.4)
    np.testing.assert_allclose(data["f_r"], expect, rtol=1e-9)
    a = json.loads(ok("albedo", *P, "--theta-i", "0,60", "--json").output)
    assert np.all(np.array(a["albedo"]) > 0)
    c = json.loads(ok("check", *P, "--json").output)["report"]
    rows = {r["name"]: r["passed"] for r in c["rows"]}
    assert rows["reciprocity"] and rows["non-negative"] and rows["zero below horizon"]
    assert rows["finite"]


def test_pictures(tmp_path):
    from PIL import Image
    lobe, slice_, sphere = (tmp_path / n for n in ("lobe.png", "slice.png", "sphere.png"))
    ok("lobe", *P, "--theta-i", "50", "--polar", "--out", lobe, "--size", "400x320")
    ok("slice", *P, "--out", slice_, "--size", "400x320", "--resolution", "32")
    ok("sphere", *P, "--out", sphere, "--size", "48x48")
    for path in (lobe, slice_, sphere):
        img = np.asarray(Image.open(path).convert("RGB"), dtype=float)
        assert img.std() > 5                                   # not blank
    img = np.asarray(Image.open(sphere).convert("RGB"), dtype=float)
    assert img[24, 24, 0] > img[24, 24, 2]                      # a red material


def test_raster_with_a_principled_material(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text('[camera]\ntype = "orthographic"\nview_width = 2.4\nwidth = 40\n'
                     'height = 40\n\n[[objects]]\ntype = "sphere"\nmaterial = "m"\n\n'
                     '[materials.m]\nmodel = "principled"\nbase_color = [0.7, 0.2, 0.1]\n'
                     'roughness = 0.3\nclearcoat = 1.0\n\n[[lights]]\ntype = "directional"\n'
                     'direction = [-1, -1, -2]\nirradiance = 3.0\n')
    out = tmp_path / "r.npy"
    ok("raster", scene, "--shading", "phong", "--out", out, "--tessellation", "24")
    img = np.load(out)
    assert img.shape == (40, 40, 3) and np.isfinite(img).all() and img[..., 0].max() > 0.1


def test_gonio_and_fit_recover_the_parameters(tmp_path):
    """A principled table from the gonioreflectometer (MERL format) fitted by the principled
    model: the parameters come back."""
    table = tmp_path / "p.binary"
    ok("gonio", "principled", "-p", "roughness=0.3", "-p", "base_color=0.6,0.25,0.1",
       "-p", "clearcoat=0.5", "-p", "metallic=0.2", "--grid", "merl", "--seed", "1",
       "--out", table)
    fit = json.loads(ok("fit", table, "principled", "-p", "anisotropic=0",
                        "-p", "sheen=0", "-p", "sheen_tint=0.5", "-p", "subsurface=0",
                        "-p", "specular_tint=0", "-p", "clearcoat_gloss=1", "--subsample",
                        "4000", "--starts", "1", "--no-delta-e", "--json").output)
    params = fit["fits"][0]["params"]
    np.testing.assert_allclose(params["base_color"], [0.6, 0.25, 0.1], atol=2e-3)
    for key, value in (("roughness", 0.3), ("clearcoat", 0.5), ("metallic", 0.2),
                       ("specular", 0.5)):
        assert abs(params[key] - value) < 2e-3, (key, params[key])
