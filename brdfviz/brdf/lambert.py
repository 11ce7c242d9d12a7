"""Lambert's ideal diffuse reflector."""

import numpy as np

from ..geometry import both_above
from .registry import register
from .base import BRDF, Param, kernel_call
from .lobes import COSINE


@register
class Lambert(BRDF):
    r"""Ideal diffuse reflection, f_r = ρ_d / π.

    Lambert, J. H. (1760). Photometria, and e.g. Pharr, Jakob & Humphreys, *Physically Based
    Rendering* 4th ed., Sec. 9.2, eq. (9.6). The directional albedo is ρ_d at every incidence.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> make_brdf("lambert", reflectance=1.0).f([0, 0, 1.0], [0, 0, 1.0], backend="numpy").round(6)
    array([0.31831, 0.31831, 0.31831])
    """

    name = "lambert"
    isotropic = True
    PARAMS = (Param("reflectance", 0.5, "1", 0, 1, "color", doc="diffuse albedo ρ_d"),)

    def _f_numpy(self, wi, wo):
        rho = self._color("reflectance", wi.dtype)
        return np.where(both_above(wi, wo)[:, None], rho / np.pi, 0).astype(wi.dtype)

    def _lobe_prior(self, wi):
        """Cosine-weighted sampling: the weight is ρ_d exactly."""
        return [(COSINE, 0.0, 0.0)], [float(np.mean(self.reflectance))]

    def _kernel(self, dtype):
        from ..kernels.brdf import LAMBERT
        return kernel_call(dtype, LAMBERT, [self._color_over_pi("reflectance", dtype)])
