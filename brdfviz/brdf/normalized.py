"""Energy-normalized Phong and Blinn-Phong lobes with a Lambertian base."""

import numpy as np

from ..geometry import both_above
from .registry import register
from .base import Param
from .phong import HALF, MIRROR, CosineLobe

_RHO_D = Param("reflectance", 0.5, "1", 0, 1, "color", doc="diffuse albedo ρ_d")
_RHO_S = Param("specular", 0.5, "1", 0, 1, "color", doc="specular reflectance ρ_s")
_N = Param("n", 20.0, "1", 0, 1e6, doc="lobe exponent n")


def blinn_phong_normalization(n, kind):
    """Normalization N(n) of the lobe N cos^n θh.

    ``"approximate"``: (n + 8)/(8π) (Akenine-Möller, Haines & Hoffman, Real-Time Rendering
    3rd ed., eq. 7.49). ``"exact"``: (n + 2)(n + 4) / (8π (2^(-n/2) + n)), which makes the
    directional albedo at normal incidence exactly ρ_s (Giesen 2009, "The Blinn-Phong
    normalization zoo").
    """
    if kind == "approximate":
        return (n + 8) / (8 * np.pi)
    return (n + 2) * (n + 4) / (8 * np.pi * (2 ** (-n / 2) + n))


class Normalized(CosineLobe):
    """f_r = ρ_d/π + ρ_s N lobe where both directions are above the horizon; ρ_d + ρ_s <= 1."""

    EXPONENT = "n"
    ENERGY_LIMITED = ("reflectance", "specular")

    def _f_numpy(self, wi, wo):
        rho_d, rho_s = self._color("reflectance", wi.dtype), self._color("specular", wi.dtype)
        f = rho_d / np.pi + rho_s * (self.norm * self.lobe(wi, wo))[:, None]
        return np.where(both_above(wi, wo)[:, None], f, 0).astype(wi.dtype)

    def _kernel_colours(self, dtype):
        return self._color_over_pi("reflectance", dtype), self._color("specular", dtype)

    def _lobe_albedos(self, cos_i):
        """ρ_d, and about ρ_s cos θi^(n/(n+1)) for the Phong lobe (ρ_s cos θr for a sharp lobe
        about the mirror direction r, horizon aside; ρ_s at n = 0) or ρ_s cos θi^(2n/(n+1))
        for the Blinn lobe (a sharp lobe reflects ρ_s cos²θi: cos θo and the Jacobian 4 wo·h
        are both about cos θi; n = 0 is Lambertian)."""
        n = self._params["n"]
        power = n / (n + 1) if self.LOBE == MIRROR else 2 * n / (n + 1)
        return np.mean(self.reflectance), np.mean(self.specular) * cos_i ** power


@register
class PhongNormalized(Normalized):
    r"""Modified (normalized) Phong, f_r = ρ_d/π + ρ_s (n + 2)/(2π) max(0, cos α)^n.

    α is the angle between wo and the mirror direction of wi. Lafortune, E. P. & Willems, Y. D.
    (1994). Using the Modified Phong Reflectance Model for Physically Based Rendering.
    Tech. Rep. CW197, KU Leuven, eq. (6). Reciprocal, and energy conserving when
    ρ_d + ρ_s <= 1 (the albedo at normal incidence is exactly ρ_d + ρ_s).

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> m = make_brdf("phong-normalized", reflectance=0.0, specular=1.0, n=0)
    >>> m.f([0, 0, 1.0], [0, 0, 1.0], backend="numpy").round(6)   # 1/π: a uniform lobe
    array([0.31831, 0.31831, 0.31831])
    """

    name = "phong-normalized"
    PARAMS = (_RHO_D, _RHO_S, _N)

    @property
    def norm(self):
        """(n + 2)/(2π) in 1/sr (Lafortune & Willems 1994, eq. 6)."""
        return (self._params["n"] + 2) / (2 * np.pi)


@register
class BlinnPhongNormalized(Normalized):
    r"""Normalized Blinn-Phong, f_r = ρ_d/π + ρ_s N(n) (h·n)^n.

    Blinn (1977) with the normalization N(n) of :func:`blinn_phong_normalization`:
    ``exact`` (default) is Giesen's (2009) closed form that gives albedo ρ_s at normal
    incidence, so ρ_d + ρ_s <= 1 conserves energy; ``approximate`` is (n + 8)/(8π)
    (Real-Time Rendering 3rd ed., eq. 7.49), which reflects up to 7 % more than ρ_s
    (1.068 ρ_s at n = 5, 1.061 ρ_s at n = 20; ``brdfviz check`` shows it).
    Reciprocal (h is symmetric in wi and wo).

    Examples
    --------
    Off the peak the lobe falls as (h·n)^n; here (h·n)² = 0.9 and n = 2:

    >>> m = BlinnPhongNormalized(reflectance=0.0, specular=1.0, n=2, normalization="approximate")
    >>> bool(np.allclose(m.f([0, 0, 1.0], [0.6, 0, 0.8]), m.norm * 0.9))
    True
    """

    name = "blinn-phong-normalized"
    LOBE = HALF
    PARAMS = (_RHO_D, _RHO_S, _N,
              Param("normalization", "exact", "-", kind="choice",
                    choices=("exact", "approximate"), doc="exact at normal incidence, or (n+8)/8π"))

    @property
    def norm(self):
        """The lobe's normalization N(n) in 1/sr."""
        return blinn_phong_normalization(self._params["n"], self._params["normalization"])
