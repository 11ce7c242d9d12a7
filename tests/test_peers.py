"""Our models against Mitsuba 3 (scalar_rgb, float32), a renderer nobody here wrote.

Mitsuba's ``bsdf.eval(ctx, si, wo)`` returns f_r · cos θ of its ``wo`` argument; its ``si.wi``
is the other direction. We pass our wi (toward the light) as Mitsuba's wo, so the peer value is
our ``f_cos(wi, wo)``.
"""

import math

import numpy as np
import pytest

from brdfviz import make_brdf
from brdfviz.brdf.facets import g1_over_cos_beckmann
from conftest import directions

mi = pytest.importorskip("mitsuba")
mi.set_variant("scalar_rgb")


def pairs(n=150, seed=7):
    rng = np.random.default_rng(seed)
    # keep away from the horizon, where float32 rounding in the peer dominates
    wi, wo = directions(rng, 4 * n), directions(rng, 4 * n)
    keep = (wi[:, 2] > 0.05) & (wo[:, 2] > 0.05)
    return wi[keep][:n], wo[keep][:n]


def peer_eval(spec, wi, wo):
    bsdf = mi.load_dict(spec)
    ctx = mi.BSDFContext()
    out = []
    for a, b in zip(wi, wo):
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*b)
        out.append(list(bsdf.eval(ctx, si, mi.Vector3f(*a))))
    return np.array(out)


def rgb(v):
    return {"type": "rgb", "value": list(v)}


def assert_close_f32(ours, peer):
    big = peer > 1e-3 * peer.max()
    np.testing.assert_allclose(ours[big], peer[big], rtol=2e-5)
    np.testing.assert_allclose(ours[~big], peer[~big], atol=2e-6 * peer.max())


def test_lambert():
    wi, wo = pairs()
    ours = make_brdf("lambert", reflectance=[0.2, 0.5, 0.9]).f_cos(wi, wo)
    assert_close_f32(ours, peer_eval({"type": "diffuse", "reflectance": rgb([0.2, 0.5, 0.9])}, wi, wo))


@pytest.mark.parametrize("alpha", [0.02, 0.3, 0.9])
def test_ggx_white(alpha):
    wi, wo = pairs()
    ours = make_brdf("cook-torrance", distribution="ggx", alpha=alpha).f_cos(wi, wo)
    peer = peer_eval({"type": "roughconductor", "distribution": "ggx", "alpha": alpha,
                      "material": "none", "sample_visible": False}, wi, wo)
    assert_close_f32(ours, peer)


def test_ggx_anisotropic_conductor():
    wi, wo = pairs()
    eta, k = [0.2, 0.9, 1.1], [3.9, 2.4, 2.2]
    ours = make_brdf("cook-torrance", alpha_x=0.1, alpha_y=0.4, fresnel="conductor", eta=eta,
                     k=k).f_cos(wi, wo)
    peer = peer_eval({"type": "roughconductor", "distribution": "ggx", "alpha_u": 0.1,
                      "alpha_v": 0.4, "eta": rgb(eta), "k": rgb(k), "sample_visible": False}, wi, wo)
    assert_close_f32(ours, peer)


def g1_walter_rational(w, alpha):
    """The rational approximation of the Beckmann G1 that Mitsuba uses (Walter et al. 2007,
    eq. 27); we use the exact erf form instead."""
    a = w[2] / (alpha * math.hypot(w[0], w[1]))
    return 1.0 if a >= 1.6 else (3.535 * a + 2.181 * a * a) / (1 + 2.276 * a + 2.577 * a * a)


@pytest.mark.parametrize("alpha", [0.05, 0.5])
def test_beckmann_white(alpha):
    wi, wo = pairs()
    ours = make_brdf("cook-torrance", distribution="beckmann", alpha=alpha).f_cos(wi, wo)
    peer = peer_eval({"type": "roughconductor", "distribution": "beckmann", "alpha": alpha,
                      "material": "none", "sample_visible": False}, wi, wo)
    # exact against rational masking: Walter's approximation is good to well under 1 %
    big = peer > 1e-3 * peer.max()
    assert np.max(np.abs(ours[big] / peer[big] - 1)) < 1e-2
    # with Mitsuba's masking substituted, every other factor agrees to float32 precision
    exact = [g1_over_cos_beckmann(w[None], alpha, alpha)[0] * w[2] for w in (*wi, *wo)]
    rational = [g1_walter_rational(w, alpha) for w in (*wi, *wo)]
    ratio = np.array(rational) / np.array(exact)
    n = len(wi)
    assert_close_f32(ours * (ratio[:n] * ratio[n:])[:, None], peer)
