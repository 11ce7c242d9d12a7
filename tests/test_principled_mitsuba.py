"""The principled model against Mitsuba 3's ``principled`` BSDF (scalar_rgb, float32,
``spec_trans = 0``), term by term.

Mitsuba's plugin follows Burley's later formulation (2015, "Extending the Disney BRDF to a
BSDF with Integrated Subsurface Scattering"). Where the two agree, they agree to float32
rounding: the diffuse term with its retro-reflection (Mitsuba writes it as
(1 - F_L/2)(1 - F_V/2) + R_R (F_L + F_V + F_L F_V (R_R - 1)), R_R = 2 roughness cos²θd,
which expands to Burley's 2012 f_d), the subsurface term (Mitsuba's ``flatness``), the GGX
D and G of the specular lobe with the same anisotropy mapping, the metallic Fresnel term and
the untinted sheen. Where they differ, each test shows that the difference is exactly one
substitution:

* dielectric specular: Mitsuba uses the exact dielectric Fresnel term of
  η = 2/(1 - sqrt(0.08 specular)) - 1 (η = 1.5 at specular = 0.5) where Burley has Schlick's
  F0 + (1 - F0)(1 - cos θd)^5 with F0 = 0.08 specular: ours / Mitsuba = Schlick / dielectric,
  from 0.768 at θd = 56° to 1.065 at θd = 83° at specular 0.5 (both 0.04 at θd = 0);
* specular tint: Mitsuba blends (1 - t) F_dielectric with a Schlick term from the tinted F0
  t c_tint r0; Burley tints F0 itself;
* tints: Mitsuba's c_tint divides by the Rec. 709 luminance (0.2127 R + 0.7152 G + 0.0722 B),
  Burley's by 0.3 R + 0.6 G + 0.1 B: a constant factor per channel of the tinted sheen;
* clearcoat: Mitsuba's value lacks the 1/(4 cos θi cos θo) that Burley's smithG_GGX folds in:
  Mitsuba = ours x 4 cos θi cos θo (4 times ours facing the light and viewer, 0 at grazing);
* defaults: Mitsuba's base colour 0.5, sheen_tint 0 and clearcoat_gloss 0 against the
  Explorer's (0.82, 0.67, 0.16)^2.2, 0.5 and 1 (the tests set every parameter).

Mitsuba's ``bsdf.eval(ctx, si, wo)`` returns f_r cos θ of its ``wo``; we pass our wi as
its wo (as tests/test_peers.py does), so the peer value is our f_r cos θi.
"""

import math

import numpy as np
import pytest

from brdfviz import make_brdf
from brdfviz.brdf.facets import fresnel_dielectric
from test_peers import assert_close_f32, mi, pairs, peer_eval, rgb

BASE = [0.6, 0.3, 0.1]
MI_DEFAULTS = {"base_color": [0.646235, 0.414347, 0.0177445], "metallic": 0.0, "specular": 0.5,
               "roughness": 0.5, "specular_tint": 0.0, "anisotropic": 0.0, "sheen": 0.0,
               "sheen_tint": 0.5, "subsurface": 0.0, "clearcoat": 0.0, "clearcoat_gloss": 1.0}
MI_NAMES = {"specular_tint": "spec_tint", "subsurface": "flatness"}


def both(**params):
    """(our model, Mitsuba's values on pairs(), the pairs): every parameter given to both."""
    p = {**MI_DEFAULTS, **params}
    spec = {"type": "principled", "spec_trans": 0.0,
            **{MI_NAMES.get(k, k): (rgb(v) if k == "base_color" else v) for k, v in p.items()}}
    wi, wo = pairs()
    return make_brdf("principled", **p), peer_eval(spec, wi, wo), wi, wo


def cos_i(wi):
    return wi[:, 2:3]


def cos_d(wi, wo):
    """cos θd = wi·h, (N, 1)."""
    h = wi + wo
    return np.sum(wi * h, axis=1)[:, None] / np.linalg.norm(h, axis=1)[:, None]


@pytest.mark.parametrize("roughness, subsurface", [(0.2, 0.0), (0.5, 0.0), (0.9, 0.6),
                                                   (0.4, 1.0)])
def test_diffuse_retro_reflection_and_subsurface_agree(roughness, subsurface):
    # specular = 0 gives Mitsuba η = 1 (no specular lobe); ours keeps Schlick's grazing F,
    # so the diffuse term is compared alone
    m, peer, wi, wo = both(base_color=BASE, specular=0.0, roughness=roughness,
                           subsurface=subsurface)
    assert_close_f32(m.terms(wi, wo)["diffuse"] * cos_i(wi), peer)


@pytest.mark.parametrize("roughness, anisotropic", [(0.15, 0.0), (0.4, 0.0), (0.4, 0.8),
                                                    (0.9, 1.0)])
def test_metallic_specular_agrees(roughness, anisotropic):
    m, peer, wi, wo = both(base_color=BASE, metallic=1.0, roughness=roughness,
                           anisotropic=anisotropic)
    assert_close_f32(m.f_cos(wi, wo), peer)


def test_untinted_sheen_agrees():
    m, peer, wi, wo = both(base_color=[0.0, 0.0, 0.0], specular=0.0, sheen=1.0,
                           sheen_tint=0.0)
    assert_close_f32(m.terms(wi, wo)["sheen"] * cos_i(wi), peer)


@pytest.mark.parametrize("specular, roughness", [(0.5, 0.3), (1.0, 0.5), (0.2, 0.7)])
def test_dielectric_specular_differs_by_schlick_against_the_exact_fresnel(specular, roughness):
    m, peer, wi, wo = both(base_color=[0.0, 0.0, 0.0], specular=specular, roughness=roughness)
    c = cos_d(wi, wo)
    eta = 2 / (1 - math.sqrt(0.08 * specular)) - 1
    f0 = 0.08 * specular
    ratio = (f0 + (1 - f0) * (1 - c) ** 5) / fresnel_dielectric(c, eta)
    ours = m.terms(wi, wo)["specular"] * cos_i(wi)
    assert np.ptp(ratio) > 0.1                         # a real difference ...
    assert_close_f32(ours, peer * ratio)               # ... and all of it


@pytest.mark.parametrize("tint", [0.5, 1.0])
def test_specular_tint_differs_by_the_tinted_fresnel(tint):
    m, peer, wi, wo = both(base_color=BASE, specular=0.5, specular_tint=tint, roughness=0.4)
    cd = cos_d(wi, wo)
    c = np.array(BASE)
    c709 = c / (0.212671 * c[0] + 0.715160 * c[1] + 0.072169 * c[2])
    c_burley = c / (0.3 * c[0] + 0.6 * c[1] + 0.1 * c[2])
    w = (1 - cd) ** 5
    r0 = 0.04                                          # ((η - 1)/(η + 1))², η = 1.5
    f_mitsuba = (1 - tint) * fresnel_dielectric(cd, 1.5) + tint * c709 * r0 \
        + (tint - tint * c709 * r0) * w
    f0 = 0.04 * (1 - tint + tint * c_burley)
    f_ours = f0 + (1 - f0) * w
    t = m.terms(wi, wo)
    assert np.ptp(f_ours / f_mitsuba) > 0.05
    assert_close_f32((t["diffuse"] + t["specular"] * f_mitsuba / f_ours) * cos_i(wi), peer)


@pytest.mark.parametrize("tint", [0.5, 1.0])
def test_sheen_tint_differs_by_the_luminance(tint):
    m, peer, wi, wo = both(base_color=BASE, specular=0.0, sheen=1.0, sheen_tint=tint)
    c = np.array(BASE)
    lum709 = 0.212671 * c[0] + 0.715160 * c[1] + 0.072169 * c[2]
    lum = 0.3 * c[0] + 0.6 * c[1] + 0.1 * c[2]
    factor = (1 - tint + tint * c / lum709) / (1 - tint + tint * c / lum)
    assert abs(factor - 1).max() > 0.01
    t = m.terms(wi, wo)
    assert_close_f32((t["diffuse"] + t["sheen"] * factor) * cos_i(wi), peer)


@pytest.mark.parametrize("gloss", [1.0, 0.3, 0.0])
def test_clearcoat_differs_by_four_cosines(gloss):
    m, peer, wi, wo = both(base_color=[0.0, 0.0, 0.0], specular=0.0, clearcoat=1.0,
                           clearcoat_gloss=gloss)
    ours = m.terms(wi, wo)["clearcoat"] * cos_i(wi)
    four = 4 * wi[:, 2:3] * wo[:, 2:3]
    assert four.min() < 0.1 and four.max() > 3
    assert_close_f32(ours * four, peer)


def test_mitsuba_is_a_float32_peer():
    """The comparison above is to float32 rounding: the peer is scalar_rgb."""
    assert mi.variant() == "scalar_rgb"
