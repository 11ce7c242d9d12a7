"""The lecture's Phong and Blinn(-Phong) models, exactly as written on the slides.

Both are defined per unit light radiance, c = c_l (k_d (n·L) + k_s (R·e)^p): the cosine
multiplies only the diffuse term. As BRDFs they therefore carry 1/(n·L) on the specular term,
which makes them neither reciprocal nor energy conserving; ``brdfviz check`` shows both.

:class:`CosineLobe` is the part these models share with their normalized versions
(:mod:`brdfviz.brdf.normalized`): the lobe max(0, min(x, 1))^n of x = R·wo or h·n.
"""

import numpy as np

from ..geometry import both_above, cos_theta, half_vector
from .registry import register
from .base import BRDF, Param, clamped_pow, kernel_call
from .lobes import BLINN, COSINE, PHONG

_KD = Param("kd", 0.5, "1/sr", 0, 1, "color", doc="diffuse BRDF constant k_d (f_r = k_d, no 1/π)")
_KS = Param("ks", 0.5, "1", 0, 1, "color", doc="specular coefficient k_s")
_KA = Param("ka", 0.0, "1", 0, 1, "color", doc="ambient coefficient k_a (used by shading: k_a c_a)")

MIRROR, HALF = "mirror", "half"   # the lobe's x: R·wo (Phong) or h·n (Blinn)


def reflect_dot(wi, wo):
    """R·e with R = 2 (L·n) n - L the mirror of wi about n = +z, e = wo."""
    return wi[:, 2] * wo[:, 2] - wi[:, 0] * wo[:, 0] - wi[:, 1] * wo[:, 1]


class CosineLobe(BRDF):
    """A diffuse term and a lobe max(0, min(x, 1))^n scaled by a normalization N: the shared
    body of the lecture's models and their normalized versions.

    x is R·wo (``LOBE = MIRROR``, Phong 1975) or h·n (``LOBE = HALF``, Blinn 1977); n is the
    parameter named by ``EXPONENT``. Subclasses say how the lobe and the diffuse term combine
    (the lecture's cosine form, or a BRDF).
    """

    isotropic = True
    LOBE = MIRROR
    EXPONENT = "p"

    @property
    def norm(self):
        """The lobe's normalization N in 1/sr (1 for the lecture's models)."""
        return 1.0

    def lobe(self, wi, wo):
        """max(0, min(x, 1))^n of (N, 3) pairs (unnormalized: without N)."""
        x = reflect_dot(wi, wo) if self.LOBE == MIRROR else cos_theta(half_vector(wi, wo))
        return clamped_pow(x, self._params[self.EXPONENT])

    def _kernel_colours(self, dtype):
        """The kernel's (diffuse, specular) rows."""
        raise NotImplementedError

    def _lobe_albedos(self, cos_i):
        """(diffuse, lobe): the approximate albedos of the two terms at cos θi (N,)."""
        raise NotImplementedError

    def _lobe_prior(self, wi):
        """Cosine for the diffuse term and the cos^n lobe: about the mirror direction for
        Phong (Lafortune & Willems 1994, Sec. 4), of the half vector for Blinn; prior shares
        the two terms' approximate albedos (:meth:`_lobe_albedos`)."""
        kind = BLINN if self.LOBE == HALF else PHONG
        diffuse, lobe = self._lobe_albedos(np.maximum(cos_theta(wi), 1e-12))
        shares = np.stack(np.broadcast_arrays(np.asarray(diffuse, float), lobe), axis=-1)
        return [(COSINE, 0.0, 0.0), (kind, float(self._params[self.EXPONENT]), 0.0)], shares

    def _kernel(self, dtype):
        from ..kernels import brdf as k
        return kernel_call(dtype, k.PHONG, self._kernel_colours(dtype),
                           (self.norm, self._params[self.EXPONENT]),
                           choice=k.HALF if self.LOBE == HALF else k.MIRROR,
                           form=k.LECTURE if self.COSINE_FORM else k.NORMALIZED)


class Lecture(CosineLobe):
    """The lecture's form: f_cos = k_d max(cos θi, 0) + k_s lobe where both directions are
    above the horizon, f_r = f_cos / cos θi. The ambient term k_a c_a belongs to the shading."""

    COSINE_FORM = True

    def _f_cos_numpy(self, wi, wo):
        kd, ks = self._color("kd", wi.dtype), self._color("ks", wi.dtype)
        fc = kd * np.maximum(cos_theta(wi), 0)[:, None] + ks * self.lobe(wi, wo)[:, None]
        return np.where(both_above(wi, wo)[:, None], fc, 0).astype(wi.dtype)

    def _kernel_colours(self, dtype):
        return self._color("kd", dtype), self._color("ks", dtype)

    def _lobe_albedos(self, cos_i):
        """f_r = k_d + k_s lobe / cos θi: the diffuse term reflects π k_d; the Phong lobe
        k_s 2π cos θr/((n + 2) cos θi) = k_s 2π/(n + 2) (a lobe about the mirror direction r,
        cos θr = cos θi, horizon aside); the Blinn lobe about k_s 8π/(n + 8)
        cos θi^((n - 8)/(n + 8)), exact for n = 0 (π/cos θi) and as n -> ∞ (8π cos θi / n,
        the Jacobian 4 wo·h of the half vector giving one more cos θi). Since f_r carries
        1/cos θi, so does the weight: sampling f_r cos θo, not f_cos."""
        n = self._params[self.EXPONENT]
        lobe = (np.full(len(cos_i), 2 * np.pi / (n + 2)) if self.LOBE == MIRROR
                else 8 * np.pi / (n + 8) * cos_i ** ((n - 8) / (n + 8)))
        return np.pi * np.mean(self.kd), np.mean(self.ks) * lobe


@register
class Phong(Lecture):
    r"""The lecture's Phong model: c = c_l (k_d (L·n) + k_s (R·e)^p), R = 2 (L·n) n - L.

    Phong, B. T. (1975). Illumination for Computer Generated Pictures. CACM 18(6), 311-317,
    eq. (1), as written in the lecture. Here f_cos = k_d cos θi + k_s max(0, R·wo)^p and
    f_r = f_cos / cos θi. The ambient term k_a c_a belongs to the shading, not to f_r.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> m = make_brdf("phong", kd=0.2, ks=0.5, p=10)
    >>> m.f_cos([0, 0, 1.0], [0, 0, 1.0], backend="numpy").round(6)   # k_d + k_s at the mirror
    array([0.7, 0.7, 0.7])
    """

    name = "phong"
    PARAMS = (_KD, _KS, _KA, Param("p", 20.0, "1", 0, 1e6, doc="Phong exponent p"))


@register
class BlinnPhong(Lecture):
    r"""The lecture's Blinn model: c = c_l (k_d (L·n) + k_s (h·n)^s), h = (L + e)/|L + e|.

    Blinn, J. F. (1977). Models of Light Reflection for Computer Synthesized Pictures.
    SIGGRAPH '77, 192-198, as written in the lecture. f_cos = k_d cos θi + k_s (h·n)^s and
    f_r = f_cos / cos θi.

    Examples
    --------
    At grazing incidence f_cos keeps the specular term while f_r, divided by cos θi = 0.1,
    grows tenfold:

    >>> wi, wo = [0.99498743710662, 0, 0.1], [-0.99498743710662, 0, 0.1]   # h = n
    >>> m = BlinnPhong(kd=0.0, ks=0.5, s=10)
    >>> m.f_cos(wi, wo, backend="numpy").round(6), m.f(wi, wo, backend="numpy").round(6)
    (array([0.5, 0.5, 0.5]), array([5., 5., 5.]))
    """

    name = "blinn-phong"
    LOBE = HALF
    EXPONENT = "s"
    PARAMS = (_KD, _KS, _KA, Param("s", 40.0, "1", 0, 1e6, doc="Blinn exponent s"))
