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
from .base import Anisotropic, Param, kernel_call
from .facets import (d_beckmann, d_ggx, fresnel_conductor, fresnel_dielectric, fresnel_schlick,
                     g1_over_cos_beckmann, g1_over_cos_ggx)
from .lobes import BECKMANN, COSINE, GGX
from .registry import register

DISTRIBUTIONS = ("ggx", "beckmann")
FRESNELS = ("none", "schlick", "dielectric", "conductor")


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
        fresnel, f0 = p["fresnel"], self._color("f0", dtype)
        if fresnel == "none":   # Schlick's term with f0 = 1 is 1 + 0 (1 - c)^5 = 1 exactly:
            fresnel, f0 = "schlick", np.ones_like(f0)   # one compiled variant fewer
        return kernel_call(dtype, COOK_TORRANCE,
                           [f0, self._color("eta", dtype),
                            self._color("k", dtype), self._color_over_pi("reflectance", dtype)],
                           self.alphas, choice=DISTRIBUTIONS.index(p["distribution"]),
                           form=FRESNELS.index(fresnel))
