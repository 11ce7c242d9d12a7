"""Cook-Torrance microfacet reflection with GGX or Beckmann normals and separable Smith masking.

f_r = F(wi·h) D(h) G1(wi) G1(wo) / (4 cos θi cos θo) + ρ_d/π
(Walter, Marschner, Li & Torrance 2007, "Microfacet Models for Refraction through Rough
Surfaces", EGSR, eq. 20, with the separable Smith G of eq. 23). The masking is written as
G1(w)/cos θ, which stays finite at grazing angles where G1 and cos θ both go to zero.

References
----------
Heitz, E. (2018). Sampling the GGX Distribution of Visible Normals. JCGT 7(4), 1-13.
Jakob, W. (2014). An Improved Visible Normal Sampling Routine for the Beckmann Distribution.
Technical note, ETH Zürich.
Walter, B., Marschner, S. R., Li, H. & Torrance, K. E. (2007). Microfacet Models for
Refraction through Rough Surfaces. EGSR.
"""

import numpy as np

from ..geometry import both_above, cos_theta, dot, half_vector
from .registry import register
from .base import Anisotropic, Param, kernel_call

DISTRIBUTIONS = ("ggx", "beckmann")
FRESNELS = ("none", "schlick", "dielectric", "conductor")
SQRT_PI = np.sqrt(np.pi)


def d_ggx(h, alpha_x, alpha_y):
    """Anisotropic GGX (Trowbridge-Reitz) normal distribution of unit half vectors.

    D = 1 / (π αx αy (hx²/αx² + hy²/αy² + hz²)²): Walter et al. 2007 eq. 33 written in
    Cartesian form (Heitz 2014, "Understanding the Masking-Shadowing Function", eq. 85), which
    has no tan θ and so no division by cos θh.
    """
    q = (h[:, 0] / alpha_x) ** 2 + (h[:, 1] / alpha_y) ** 2 + h[:, 2] ** 2
    return 1 / (np.pi * alpha_x * alpha_y * q * q)


def d_beckmann(h, alpha_x, alpha_y):
    """Anisotropic Beckmann distribution, D = exp(-tan²θh (cos²φ/αx² + sin²φ/αy²)) /
    (π αx αy cos⁴θh) (Walter et al. 2007 eq. 25; Heitz 2014 eq. 84).

    Written with the slopes t = h_xy/hz and 1/cos⁴θh = (1 + t²)² for unit h. Where exp(-e)
    underflows to 0 the result is 0 exactly; elsewhere e < 746 bounds t² by 746 α², so the
    product is finite even for grazing h (where the cos⁴ form would give 0/0).
    """
    tx, ty = h[:, 0] / h[:, 2], h[:, 1] / h[:, 2]
    e = np.exp(-((tx / alpha_x) ** 2 + (ty / alpha_y) ** 2))
    t2 = tx * tx + ty * ty
    return np.where(e > 0, e * (1 + t2) ** 2, 0) / (np.pi * alpha_x * alpha_y)


def d_gtr1(h, alpha):
    """Burley's GTR1 (Berry) distribution of unit half vectors, D = (α² - 1) /
    (π ln(α²) (1 + (α² - 1) cos²θh)), 0 < α < 1 (Burley 2012, "Physically-Based Shading at
    Disney", App. B, eq. 4): the clearcoat lobe of :mod:`brdfviz.brdf.principled`.

    1 + (α² - 1) cos²θh is written sin²θh + α² cos²θh = hx² + hy² + α² hz², which does not
    cancel near the normal (1 - cos²θh loses all digits of sin²θh ~ α² in float32)."""
    a2 = alpha * alpha
    return (a2 - 1) / (np.pi * np.log(a2) * (h[:, 0] ** 2 + h[:, 1] ** 2 + a2 * h[:, 2] ** 2))


def _projected_alpha(w, alpha_x, alpha_y):
    """sqrt(αx² wx² + αy² wy²) = α(φ) sin θ, the roughness seen along w times sin θ."""
    return np.sqrt((alpha_x * w[:, 0]) ** 2 + (alpha_y * w[:, 1]) ** 2)


def g1_over_cos_ggx(w, alpha_x, alpha_y):
    """G1(w)/cos θ for GGX: 2 / (cos θ + sqrt(cos²θ + α² sin²θ)).

    Smith G1 = 1/(1 + Λ), Λ = (-1 + sqrt(1 + α² tan²θ))/2 (Walter et al. 2007 eq. 34;
    Heitz 2014 eq. 86), multiplied through by cos θ.
    """
    c = w[:, 2]
    s = _projected_alpha(w, alpha_x, alpha_y)
    return 2 / (c + np.sqrt(c * c + s * s))


def g1_over_cos_beckmann(w, alpha_x, alpha_y):
    """G1(w)/cos θ for Beckmann with the exact Λ (Walter et al. 2007 eq. 27 without the
    rational approximation; Heitz 2014 eq. 80):

    Λ = (erf(a) - 1)/2 + exp(-a²)/(2 a √π), a = 1/(α tan θ), so
    cos θ (1 + Λ) = cos θ (1 + erf(a))/2 + α sin θ exp(-a²)/(2√π),
    which has no division by a (finite at grazing, where a -> 0, and at the pole, a -> ∞).
    """
    from scipy.special import erf  # here, not at the top: scipy takes 0.2 s to import
    c = w[:, 2]
    s = _projected_alpha(w, alpha_x, alpha_y)
    a = c / np.maximum(s, np.finfo(w.dtype).tiny)
    return 1 / (c * (1 + erf(a)) / 2 + s * np.exp(-a * a) / w.dtype.type(2 * SQRT_PI))


def fresnel_schlick(c, f0):
    """Schlick (1994) eq. 24: F = f0 + (1 - f0)(1 - cos)^5."""
    m = 1 - c
    m2 = m * m
    return f0 + (1 - f0) * (m2 * m2 * m)


def fresnel_dielectric(c, eta):
    """Unpolarized Fresnel reflectance of a dielectric of relative index η at cos θ = c
    (Walter et al. 2007 eq. 22); total internal reflection (g² < 0) gives 1."""
    g2 = eta * eta - 1 + c * c
    g = np.sqrt(np.maximum(g2, 0))
    a = (g - c) / (g + c)
    b = (c * (g + c) - 1) / (c * (g - c) + 1)
    return np.where(g2 > 0, 0.5 * a * a * (1 + b * b), 1)


def fresnel_conductor(c, eta, k):
    """Unpolarized Fresnel reflectance of a conductor with complex index η + ik at cos θ = c
    (Pharr, Jakob & Humphreys, PBR 4th ed., Sec. 9.5, FrComplex: eqs. 9.9-9.10 with complex
    Snell's law)."""
    n = eta + 1j * k
    sin2_t = (1 - c * c) / (n * n)
    cos_t = np.sqrt(1 - sin2_t)
    r_parl = (n * c - cos_t) / (n * c + cos_t)
    r_perp = (c - n * cos_t) / (c + n * cos_t)
    return (np.abs(r_parl) ** 2 + np.abs(r_perp) ** 2) / 2


@register
class CookTorrance(Anisotropic):
    r"""Microfacet reflection, f_r = F D G1(wi) G1(wo) / (4 cos θi cos θo) + ρ_d/π.

    Cook & Torrance (1982) in the form of Walter et al. (2007), eq. 20, with the separable
    Smith masking-shadowing G = G1(wi) G1(wo) (eq. 23). ``alpha`` is the raw microfacet α
    (the RMS slope for Beckmann), not a perceptual roughness. ``fresnel`` picks F: none
    (F = 1), schlick (from ``f0``), dielectric (exact, from ``eta``) or conductor (exact, from
    ``eta`` and ``k``).

    The diffuse term is added without energy coupling, so ρ_d + the specular albedo can
    exceed 1; ``brdfviz check`` reports it.

    Sampling (``sample``, ``pdf``) mixes cosine-weighted directions for ρ_d/π with the
    specular lobe: GGX by its distribution of visible normals (Heitz 2018, anisotropic too),
    Beckmann by D(h) cos θh in slope space (Walter et al. 2007, eqs. 28-29), not by its
    visible normals (those need a numerical inversion, Jakob 2014); see
    :mod:`brdfviz.brdf.lobes`.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> m = make_brdf("cook-torrance", alpha=0.5)
    >>> float(m.f([0, 0, 1.0], [0, 0, 1.0], backend="numpy")[0]).__round__(6)  # 1/(4 π α²)
    0.31831
    """

    name = "cook-torrance"
    PARAMS = (
        Param("distribution", "ggx", "-", kind="choice", choices=DISTRIBUTIONS,
              doc="microfacet normal distribution"),
        Param("alpha", 0.1, "1", 1e-5, 10, doc="roughness α of both tangent axes"),
        Param("alpha_x", None, "1", 1e-5, 10, "optional", doc="α along x (default alpha)"),
        Param("alpha_y", None, "1", 1e-5, 10, "optional", doc="α along y (default alpha)"),
        Param("fresnel", "none", "-", kind="choice", choices=FRESNELS, doc="Fresnel term"),
        Param("f0", 0.04, "1", 0, 1, "color", doc="Schlick reflectance at normal incidence"),
        Param("eta", 1.5, "1", 1e-3, 10, "color", doc="index of refraction (real part)"),
        Param("k", 0.0, "1", 0, 20, "color", doc="extinction coefficient (conductor)"),
        Param("reflectance", 0.0, "1", 0, 1, "color", doc="diffuse albedo ρ_d"),
    )

    def fresnel_term(self, c, dtype):
        """F(cos θd) per channel, shape (N, C)."""
        kind = self._params["fresnel"]
        c = c[:, None]
        if kind == "none":
            return np.ones((c.shape[0], self.channels), dtype)
        if kind == "schlick":
            return fresnel_schlick(c, self._color("f0", dtype))
        if kind == "dielectric":
            return fresnel_dielectric(c, self._color("eta", dtype))
        return fresnel_conductor(c, self._color("eta", dtype), self._color("k", dtype))

    def _f_numpy(self, wi, wo):
        dtype = wi.dtype
        ax, ay = (dtype.type(a) for a in self.alphas)
        mask = both_above(wi, wo)
        # Outside the mask (a direction at or below the horizon) substitute the normal so the
        # formulas see no 0/0; those entries are zeroed at the end.
        n = np.array([0, 0, 1], dtype)
        wi_s = np.where(mask[:, None], wi, n)
        wo_s = np.where(mask[:, None], wo, n)
        h = half_vector(wi_s, wo_s)
        beckmann = self._params["distribution"] == "beckmann"
        d = (d_beckmann if beckmann else d_ggx)(h, ax, ay)
        g1 = g1_over_cos_beckmann if beckmann else g1_over_cos_ggx
        spec = d * g1(wi_s, ax, ay) * g1(wo_s, ax, ay) / 4
        cos_d = np.clip(dot(wi_s, h), 0, 1)
        f = self.fresnel_term(cos_d, dtype) * spec[:, None] + self._color("reflectance", dtype) / np.pi
        return np.where(mask[:, None], f, 0).astype(dtype)

    def _lobe_prior(self, wi):
        """Cosine for ρ_d/π and the specular lobe: GGX by its visible normals (Heitz 2018),
        Beckmann by D(h) cos θh in slope space (Walter et al. 2007, eqs. 28-29; its visible
        normals need a numerical inversion, Jakob 2014). Prior shares ρ_d and the mean Fresnel
        term at cos θi (which the specular albedo follows)."""
        from .lobes import BECKMANN, COSINE, GGX
        kind = BECKMANN if self._params["distribution"] == "beckmann" else GGX
        c = np.clip(cos_theta(wi), 0, 1)
        if self._params["fresnel"] == "schlick":       # linear in f0: its mean's F is F's mean
            spec = fresnel_schlick(c, float(np.mean(self.f0)))
        elif self._params["fresnel"] == "none":
            spec = np.ones(len(wi))
        else:
            spec = self.fresnel_term(c, np.dtype(np.float64)).mean(axis=1)
        diffuse = np.full(len(wi), float(np.mean(self.reflectance)))
        return [(COSINE, 0.0, 0.0), (kind, *self.alphas)], np.stack([diffuse, spec], axis=-1)

    def _kernel(self, dtype):
        from ..kernels.brdf import COOK_TORRANCE
        p = self._params
        return kernel_call(dtype, COOK_TORRANCE,
                           [self._color("f0", dtype), self._color("eta", dtype),
                            self._color("k", dtype), self._color_over_pi("reflectance", dtype)],
                           self.alphas, choice=DISTRIBUTIONS.index(p["distribution"]),
                           form=FRESNELS.index(p["fresnel"]))
