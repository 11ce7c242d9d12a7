"""Oren-Nayar rough diffuse reflection (the qualitative model)."""

import numpy as np

from ..geometry import both_above, cos_theta
from .registry import register
from .base import BRDF, Param, kernel_call
from .lobes import COSINE


def oren_nayar_ab(sigma_deg):
    """A = 1 - 0.5 σ²/(σ² + 0.33), B = 0.45 σ²/(σ² + 0.09), σ in radians
    (Oren & Nayar 1994, eq. 30)."""
    s2 = np.radians(sigma_deg) ** 2
    return 1 - 0.5 * s2 / (s2 + 0.33), 0.45 * s2 / (s2 + 0.09)


@register
class OrenNayar(BRDF):
    r"""Qualitative Oren-Nayar model, f_r = ρ/π (A + B max(0, cos(φi - φo)) sin α tan β).

    Oren, M. & Nayar, S. K. (1994). Generalization of Lambert's Reflectance Model.
    SIGGRAPH '94, 239-246, eq. (30), α = max(θi, θo), β = min(θi, θo). We use the identity
    cos(φi - φo) sin α tan β = (wi_xy · wo_xy) / max(cos θi, cos θo), which needs no angles
    and is finite at normal incidence where φ is undefined. σ = 0 gives Lambert.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> m = make_brdf("oren-nayar", reflectance=1.0, sigma=0)
    >>> m.f([0, 0, 1.0], [0.6, 0, 0.8], backend="numpy").round(6)
    array([0.31831, 0.31831, 0.31831])
    """

    name = "oren-nayar"
    isotropic = True
    PARAMS = (Param("reflectance", 0.5, "1", 0, 1, "color", doc="facet albedo ρ"),
              Param("sigma", 20.0, "degrees", 0, 90, doc="facet slope standard deviation σ"))

    def _f_numpy(self, wi, wo):
        a, b = (wi.dtype.type(x) for x in oren_nayar_ab(self._params["sigma"]))
        mask = both_above(wi, wo)
        xy = np.maximum(wi[:, 0] * wo[:, 0] + wi[:, 1] * wo[:, 1], 0)
        c_max = np.maximum(np.maximum(cos_theta(wi), cos_theta(wo)), np.finfo(wi.dtype).tiny)
        f = self._color("reflectance", wi.dtype) / np.pi * (a + b * (xy / c_max))[:, None]
        return np.where(mask[:, None], f, 0).astype(wi.dtype)

    def _lobe_prior(self, wi):
        """Cosine-weighted sampling: the weight is ρ (A + B max(0, cos(φi - φo)) sin α tan β),
        at most ρ (A + B)."""
        return [(COSINE, 0.0, 0.0)], [float(np.mean(self.reflectance))]

    def _kernel(self, dtype):
        from ..kernels.brdf import OREN_NAYAR
        return kernel_call(dtype, OREN_NAYAR, [self._color_over_pi("reflectance", dtype)],
                           oren_nayar_ab(self._params["sigma"]))
