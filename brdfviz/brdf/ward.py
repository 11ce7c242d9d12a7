"""Ward's isotropic and anisotropic Gaussian lobe."""

import numpy as np

from ..geometry import both_above, cos_theta
from .registry import register
from .base import Anisotropic, Param, kernel_call
from .lobes import BECKMANN, COSINE


@register
class Ward(Anisotropic):
    r"""Ward (1992) elliptical Gaussian, f_r = ρ_d/π + ρ_s exp(-tan²θh (cos²φh/αx² +
    sin²φh/αy²)) / (4π αx αy sqrt(cos θi cos θo)).

    Ward, G. J. (1992). Measuring and Modeling Anisotropic Reflection. SIGGRAPH '92, 265-272,
    eq. (5) (eq. (4) when αx = αy). The exponent is evaluated from the unnormalized half
    vector wi + wo, since tan²θh cos²φh = hx²/hz² does not depend on its length. The original
    normalization is kept; it is not exactly energy conserving at grazing angles for large α,
    which ``brdfviz check`` reports.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> m = make_brdf("ward", reflectance=0.0, specular=1.0, alpha=0.5)
    >>> m.f([0, 0, 1.0], [0, 0, 1.0], backend="numpy").round(6)   # 1/(4 π α²)
    array([0.31831, 0.31831, 0.31831])
    """

    name = "ward"
    PARAMS = (Param("reflectance", 0.5, "1", 0, 1, "color", doc="diffuse albedo ρ_d"),
              Param("specular", 0.2, "1", 0, 1, "color", doc="specular reflectance ρ_s"),
              Param("alpha", 0.1, "1", 1e-5, 1, doc="slope standard deviation, both axes"),
              Param("alpha_x", None, "1", 1e-5, 1, "optional", doc="α along x (default alpha)"),
              Param("alpha_y", None, "1", 1e-5, 1, "optional", doc="α along y (default alpha)"))
    ENERGY_LIMITED = ("reflectance", "specular")

    def _f_numpy(self, wi, wo):
        dtype = wi.dtype
        ax, ay = (dtype.type(a) for a in self.alphas)
        mask = both_above(wi, wo)
        tiny = np.finfo(dtype).tiny
        h = wi + wo
        # tan θh cos φh = hx/hz, divided before squaring so that grazing pairs (hz tiny)
        # overflow to an exponent of inf (lobe 0) rather than 0/0.
        hz = np.maximum(h[:, 2], tiny)
        exponent = (h[:, 0] / hz / ax) ** 2 + (h[:, 1] / hz / ay) ** 2
        # sqrt of each cosine apart (their product underflows float32 below cos ~ 1e-19), and
        # at least sqrt(tiny) so that 1/(α² root) stays finite for α down to 1e-5
        root = np.maximum(np.sqrt(np.maximum(cos_theta(wi), 0)) * np.sqrt(np.maximum(cos_theta(wo), 0)),
                          np.sqrt(tiny))
        lobe = np.exp(-exponent) / (4 * np.pi * ax * ay * root)
        f = (self._color("reflectance", dtype) / np.pi
             + self._color("specular", dtype) * lobe[:, None])
        return np.where(mask[:, None], f, 0).astype(dtype)

    def _lobe_prior(self, wi):
        """Cosine for ρ_d/π and half vectors of density exp(-tan²θh (cos²φh/αx² +
        sin²φh/αy²)) / (π αx αy cos³θh) (Walter 2005, "Notes on the Ward BRDF", eqs. 6-9;
        the BECKMANN lobe), with prior shares ρ_d and ρ_s."""
        return ([(COSINE, 0.0, 0.0), (BECKMANN, *self.alphas)],
                [float(np.mean(self.reflectance)), float(np.mean(self.specular))])

    def _kernel(self, dtype):
        from ..kernels.brdf import WARD
        return kernel_call(dtype, WARD, [self._color_over_pi("reflectance", dtype),
                                         self._color("specular", dtype)], self.alphas)
