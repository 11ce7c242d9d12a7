"""The terms microfacet models are made of: normal distributions D (GGX, Beckmann, Burley's
GTR1), Smith's masking G1(w)/cos θ, and the Fresnel forms (Schlick, dielectric, conductor).

Pure functions of unit half vectors or cosines, array in, array out; the models in
:mod:`brdfviz.brdf.microfacet` and :mod:`brdfviz.brdf.principled` and the sampling lobes of
:mod:`brdfviz.brdf.lobes` use them. Each cites the paper and equation it follows.

References
----------
Burley, B. (2012). Physically-Based Shading at Disney. SIGGRAPH Course Notes, App. B.
Heitz, E. (2014). Understanding the Masking-Shadowing Function in Microfacet-Based BRDFs.
JCGT 3(2).
Pharr, M., Jakob, W. & Humphreys, G. (2023). Physically Based Rendering, 4th ed., Sec. 9.5.
Schlick, C. (1994). An Inexpensive BRDF Model for Physically-based Rendering. CGF 13(3).
Walter, B., Marschner, S. R., Li, H. & Torrance, K. E. (2007). Microfacet Models for
Refraction through Rough Surfaces. EGSR.
"""

import numpy as np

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
