"""The Disney "principled" BRDF (Burley 2012), as the BRDF Explorer's ``disney.brdf`` writes it."""

import numpy as np

from ..geometry import both_above, cos_theta, dot, half_vector
from .base import BRDF, Param, kernel_call, prepare_directions
from .lobes import COSINE, GGX, GTR1, tune_mixture
from .facets import d_ggx, d_gtr1, g1_over_cos_ggx
from .registry import register

#: the BRDF Explorer's default base colour (display values 0.82, 0.67, 0.16), made linear as
#: its slider does (mon2lin: pow 2.2), to 6 significant digits
EXPLORER_BASE_COLOR = tuple(float(f"{c ** 2.2:.6g}") for c in (0.82, 0.67, 0.16))
CLEARCOAT_ROUGHNESS = 0.25     # α of the clearcoat's Smith G, fixed (Burley 2012, Sec. 5.6)
MIN_ALPHA = 0.001              # floor of the specular α (disney.brdf)


def schlick_weight(c):
    """(1 - c)^5 with c clamped to [0, 1] (Schlick 1994, eq. 24's weight; disney.brdf's
    SchlickFresnel)."""
    m = np.clip(1 - c, 0, 1)
    m2 = m * m
    return m2 * m2 * m


def mix(a, b, t):
    """a (1 - t) + b t (GLSL's mix)."""
    return a * (1 - t) + b * t


def luminance(c):
    """Burley's luminance approximation 0.3 R + 0.6 G + 0.1 B of a colour (C,) with three
    channels; the mean for any other channel count (spectral bands)."""
    c = np.asarray(c, dtype=np.float64)
    return float(0.3 * c[0] + 0.6 * c[1] + 0.1 * c[2]) if c.size == 3 else float(np.mean(c))


def specular_alphas(roughness, anisotropic):
    """(αx, αy) = (max(0.001, r²/aspect), max(0.001, r² aspect)), aspect = sqrt(1 - 0.9 a)
    (Burley 2012, Addenda, "Anisotropic specular details")."""
    aspect = np.sqrt(1 - 0.9 * anisotropic)
    r2 = roughness * roughness
    return max(MIN_ALPHA, r2 / aspect), max(MIN_ALPHA, r2 * aspect)


def clearcoat_alpha(gloss):
    """α of the GTR1 clearcoat lobe, mix(0.1, 0.001, clearcoat_gloss) (disney.brdf)."""
    return mix(0.1, 0.001, gloss)


@register
class Principled(BRDF):
    r"""The Disney principled BRDF, f_r = (1 - metallic) (base/π mix(f_d, f_ss, subsurface)
    + f_sheen) + f_spec + f_clearcoat.

    Burley, B. (2012). Physically-Based Shading at Disney. SIGGRAPH 2012 Course: Practical
    Physically-Based Shading in Film and Game Production, and the ``disney.brdf`` of its
    BRDF Explorer (Walt Disney Animation Studios, github.com/wdas/brdf), whose formulas and
    parameters this follows term by term, with C = ``base_color``, l = wi, v = wo,
    h = (l + v)/|l + v|, θd the angle between l and h, F(x) = (1 - x)^5 (Schlick 1994):

    * diffuse with retro-reflection (Sec. 5.3): f_d = (1 + (F_D90 - 1) F(cos θl))
      (1 + (F_D90 - 1) F(cos θv)), F_D90 = 0.5 + 2 roughness cos²θd;
    * subsurface, after the Hanrahan-Krueger BRDF of isotropic subsurface scattering
      (Hanrahan & Krueger 1993; Sec. 5.3): f_ss = 1.25 (F_ss (1/(cos θl + cos θv) - 0.5)
      + 0.5), F_ss = (1 + (F_SS90 - 1) F(cos θl)) (1 + (F_SS90 - 1) F(cos θv)),
      F_SS90 = roughness cos²θd;
    * specular (Sec. 5.4-5.6, App. B, Addenda): f_spec = D_GTR2(h) F_s G_s with the
      anisotropic GTR2 (= GGX, Walter et al. 2007 eq. 33 in Cartesian form) of
      (αx, αy) = (max(0.001, r²/aspect), max(0.001, r² aspect)), aspect = sqrt(1 - 0.9
      anisotropic); F_s = mix(C_spec0, 1, F(cos θd)), C_spec0 = mix(0.08 specular
      mix(1, C_tint, specular_tint), C, metallic), C_tint = C / lum(C); G_s the separable
      anisotropic Smith G of GGX with the 1/(4 cos θl cos θv) folded in,
      G1(l) G1(v)/(4 cos θl cos θv) (Heitz 2014, eq. 86);
    * sheen (Addenda, "Sheen details"): f_sheen = sheen mix(1, C_tint, sheen_tint) F(cos θd);
    * clearcoat (Sec. 5.4, App. B eq. 4, Sec. 5.6): f_cc = 0.25 clearcoat D_GTR1(h)
      mix(0.04, 1, F(cos θd)) G1(l) G1(v)/(4 cos θl cos θv), GTR1 of α = mix(0.1, 0.001,
      clearcoat_gloss) and the isotropic Smith G of GGX with its fixed α = 0.25.

    lum(C) = 0.3 R + 0.6 G + 0.1 B (disney.brdf's approximation; the mean of the channels
    when there are not three). Like every model here it is 0 when either direction is at or
    below the horizon.

    Defaults and ranges are those of ``disney.brdf``. ``base_color`` is **linear** RGB: the
    Explorer's colour slider shows display values and converts them with pow 2.2 (its
    ``mon2lin``), so its default (0.82, 0.67, 0.16) is (0.646, 0.414, 0.018) here; to enter
    an Explorer colour, raise each component to the power 2.2. The anisotropy stretches α
    along the tangent x. The model is not energy conserving (the diffuse and specular terms
    add; ``brdfviz check`` reports its albedo).

    Against Mitsuba 3's ``principled`` (``spec_trans = 0``; Burley's 2015 formulation; its
    ``flatness`` is ``subsurface`` here) the diffuse and retro-reflection term, the subsurface
    term, the GGX D and G with the same anisotropy mapping, the metallic Fresnel term and the
    untinted sheen agree to float32 rounding. Mitsuba differs in exactly these: the exact
    dielectric Fresnel term of η = 2/(1 - sqrt(0.08 specular)) - 1 where this has Schlick's
    (ours is 0.77 to 1.065 times Mitsuba's at specular 0.5, at θd = 56° and 83°); a tinted
    Schlick term blended with it for ``specular_tint``; tints normalized by Rec. 709 luminance;
    a clearcoat without the 1/(4 cos θi cos θo) (Mitsuba's is ours times 4 cos θi cos θo);
    and other defaults (base colour 0.5, sheen_tint 0, clearcoat_gloss 0).

    Sampling (``sample``): a mixture of cosine-weighted directions for the diffuse, subsurface
    and sheen terms, GGX visible normals (Heitz 2018) for the specular lobe and GTR1 half
    vectors (Burley 2012, App. B eq. 2) for the clearcoat, chosen in proportion to
    (1 - metallic) (lum(C) + sheen lum(C_sheen) F(cos θi)), lum(mix(C_spec0, 1, F(cos θi))) and
    0.25 clearcoat mix(0.04, 1, F(cos θi)).

    References
    ----------
    Burley, B. (2012). Physically-Based Shading at Disney. SIGGRAPH Course Notes (revised
    Aug 31, 2012), Sec. 5, App. B and the Addenda.
    Hanrahan, P. & Krueger, W. (1993). Reflection from Layered Surfaces due to Subsurface
    Scattering. SIGGRAPH '93, 165-174.
    Schlick, C. (1994). An Inexpensive BRDF Model for Physically-based Rendering. Computer
    Graphics Forum 13(3), 233-246.
    Walter, B. et al. (2007). Microfacet Models for Refraction through Rough Surfaces. EGSR.
    Heitz, E. (2014). Understanding the Masking-Shadowing Function in Microfacet-Based BRDFs.
    JCGT 3(2).

    Examples
    --------
    A white diffuse principled material at normal incidence and view, roughness 0: F_D90 =
    0.5 but F(1) = 0, so f_r = 1/π:

    >>> from brdfviz import make_brdf
    >>> m = make_brdf("principled", base_color=1.0, specular=0.0, roughness=0.0)
    >>> m.f([0, 0, 1.0], [0, 0, 1.0], backend="numpy").round(6)
    array([0.31831, 0.31831, 0.31831])
    """

    name = "principled"
    PARAMS = (
        Param("base_color", EXPLORER_BASE_COLOR, "1", 0, 1, "color",
              doc="base colour C, linear RGB (the Explorer's slider value ** 2.2)"),
        Param("metallic", 0.0, "1", 0, 1, doc="dielectric (0) to metal (1)"),
        Param("subsurface", 0.0, "1", 0, 1, doc="blend of the diffuse toward Hanrahan-Krueger"),
        Param("specular", 0.5, "1", 0, 1, doc="dielectric F0 = 0.08 specular"),
        Param("roughness", 0.5, "1", 0, 1, doc="roughness; specular α = roughness²"),
        Param("specular_tint", 0.0, "1", 0, 1, doc="tint of the dielectric F0 toward the hue"),
        Param("anisotropic", 0.0, "1", 0, 1, doc="anisotropy; aspect = sqrt(1 - 0.9 a)"),
        Param("sheen", 0.0, "1", 0, 1, doc="weight of the grazing sheen"),
        Param("sheen_tint", 0.5, "1", 0, 1, doc="tint of the sheen toward the hue"),
        Param("clearcoat", 0.0, "1", 0, 1, doc="weight of the clearcoat lobe"),
        Param("clearcoat_gloss", 1.0, "1", 0, 1, doc="clearcoat α = mix(0.1, 0.001, gloss)"),
    )

    @property
    def isotropic(self):
        """anisotropic = 0."""
        return self._params["anisotropic"] == 0

    @property
    def alphas(self):
        """(αx, αy) of the specular lobe (:func:`specular_alphas`)."""
        return specular_alphas(self._params["roughness"], self._params["anisotropic"])

    def colors(self):
        """(C, C_spec0, C_sheen), each (channels,): the base colour, the specular colour at
        normal incidence and the sheen colour (class docstring)."""
        p = self._params
        c = np.asarray(p["base_color"], dtype=np.float64)
        lum = luminance(c)
        tint = c / lum if lum > 0 else np.ones_like(c)
        spec0 = mix(p["specular"] * 0.08 * mix(1.0, tint, p["specular_tint"]), c, p["metallic"])
        sheen = mix(1.0, tint, p["sheen_tint"])
        return c, spec0, sheen

    def _weighted_colors(self, dtype):
        """The rows the terms are made of, in ``dtype``: (1 - metallic) C/π, C_spec0 and
        (1 - metallic) sheen C_sheen (the kernel's colours)."""
        p = self._params
        c, spec0, sheen_c = self.colors()
        dielectric = 1 - p["metallic"]
        return [np.asarray(x, dtype=dtype) for x in
                (dielectric * c / np.pi, spec0, dielectric * p["sheen"] * sheen_c)]

    def terms(self, wi, wo):
        """The four terms of f_r (class docstring), each (N, C) for (N, 3) directions, numpy:
        ``diffuse`` (1 - metallic) C/π mix(f_d, f_ss, subsurface), ``sheen`` (1 - metallic)
        f_sheen, ``specular`` and ``clearcoat`` (0.25 clearcoat f_cc); f_r is their sum."""
        wi, wo, shape = prepare_directions(wi, wo)
        with np.errstate(all="ignore"):
            parts = self._terms(wi, wo)
        return {k: v.reshape(shape + (self.channels,)) for k, v in parts.items()}

    def _f_numpy(self, wi, wo):
        d, s, sp, cc = self._terms(wi, wo).values()
        return d + s + sp + cc

    def _terms(self, wi, wo):
        p = self._params
        dtype = wi.dtype
        mask = both_above(wi, wo)
        n = np.array([0, 0, 1], dtype)
        wi_s = np.where(mask[:, None], wi, n)
        wo_s = np.where(mask[:, None], wo, n)
        h = half_vector(wi_s, wo_s)
        ci, co = cos_theta(wi_s), cos_theta(wo_s)
        # cos θd = l·h = v·h, taken as their mean so that f_r(l, v) = f_r(v, l) in floating
        # point too ((1 - cos θd)^5 magnifies the rounding of either one alone)
        cos_d = np.clip(0.5 * (dot(wi_s, h) + dot(wo_s, h)), 0, 1)
        diffuse_c, spec0, sheen_c = self._weighted_colors(dtype)
        fl, fv, fh = schlick_weight(ci), schlick_weight(co), schlick_weight(cos_d)
        rough = p["roughness"]
        fd90 = 0.5 + 2 * cos_d * cos_d * rough
        fd = mix(1.0, fd90, fl) * mix(1.0, fd90, fv)
        fss90 = cos_d * cos_d * rough
        fss = mix(1.0, fss90, fl) * mix(1.0, fss90, fv)
        # 1/(cos θl + cos θv) is finite for pairs above the horizon; the floor keeps it so in
        # float32, where the sum of two subnormal cosines has no finite reciprocal
        ss = 1.25 * (fss * (1 / np.maximum(ci + co, np.finfo(dtype).tiny) - 0.5) + 0.5)
        ax, ay = self.alphas
        spec = d_ggx(h, ax, ay) * g1_over_cos_ggx(wi_s, ax, ay) * g1_over_cos_ggx(wo_s, ax, ay) / 4
        a_c = CLEARCOAT_ROUGHNESS
        coat = (d_gtr1(h, clearcoat_alpha(p["clearcoat_gloss"])) * mix(0.04, 1.0, fh)
                * g1_over_cos_ggx(wi_s, a_c, a_c) * g1_over_cos_ggx(wo_s, a_c, a_c) / 4)
        f_spec = mix(spec0[None, :], 1.0, fh[:, None]) * spec[:, None]
        terms = {"diffuse": diffuse_c[None, :] * mix(fd, ss, p["subsurface"])[:, None],
                 "sheen": sheen_c[None, :] * fh[:, None],
                 "specular": f_spec,
                 "clearcoat": np.broadcast_to((0.25 * p["clearcoat"] * coat)[:, None],
                                              f_spec.shape)}
        return {k: np.where(mask[:, None], v, 0).astype(dtype) for k, v in terms.items()}

    def _kernel(self, dtype):
        from ..kernels.brdf import PRINCIPLED
        p = self._params
        return kernel_call(dtype, PRINCIPLED, self._weighted_colors(dtype),
                           (*self.alphas, p["subsurface"], p["roughness"],
                            0.25 * p["clearcoat"], clearcoat_alpha(p["clearcoat_gloss"]) ** 2))

    def _lobe_prior(self, wi):
        """Cosine, GGX visible normals and GTR1 (class docstring), with shares of their
        approximate albedos at θi."""
        p = self._params
        c, spec0, sheen_c = self.colors()
        fi = schlick_weight(np.clip(cos_theta(wi), 0, 1))
        diffuse = (1 - p["metallic"]) * (luminance(c) + p["sheen"] * luminance(sheen_c) * fi)
        spec = mix(luminance(spec0), 1.0, fi)
        coat = 0.25 * p["clearcoat"] * mix(0.04, 1.0, fi)
        lobes = [(COSINE, 0.0, 0.0), (GGX, *self.alphas),
                 (GTR1, clearcoat_alpha(p["clearcoat_gloss"]), 0.0)]
        return lobes, np.stack(np.broadcast_arrays(diffuse, spec, coat), axis=-1)
