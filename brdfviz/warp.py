r"""Warps: maps from the unit square to directions, with the density each produces.

Each ``square_to_*`` function takes arrays ``u1``, ``u2`` of uniform numbers in [0, 1] (any
shape, broadcast together) and returns unit vectors (last axis 3) in the local frame
(n = +z); the matching ``*_pdf`` gives the density of the result in solid angle (1/sr). These
are the building blocks of every model's ``sample`` (numpy reference; the numba kernels of
:mod:`brdfviz.kernels.sampling` repeat them operation for operation). Microfacet warps return
the microfacet normal h; a model turns it into wo = 2 (wi·h) h - wi, whose density is the
density of h divided by 4 (wo·h) (Walter et al. 2007, eq. 14).

The names follow Mitsuba 3's ``mitsuba.warp`` module. The formulas:

* cosine hemisphere, p = cos θ / π: Malley's method, a uniform point on the disk (r = sqrt(u1),
  φ = 2π u2) lifted to the hemisphere (Pharr, Jakob & Humphreys, PBR 4th ed., Sec. A.5.3);
* uniform hemisphere, p = 1/(2π): cos θ = u1 (PBR 4th ed., Sec. A.5.2);
* power cosine about +z, p = (n + 1)/(2π) cos^n θ: cos θ = u1^(1/(n+1)) (Lafortune & Willems
  1994, Sec. 4; the Phong and Blinn lobes), with sin²θ = -expm1(2 ln(u1)/(n+1)) so that
  n up to 10^6 keeps its digits;
* GGX visible normals of a direction wi (Heitz 2018, "Sampling the GGX Distribution of Visible
  Normals", JCGT 7(4), Listing 1): h distributed as G1(wi) max(0, wi·h) D(h) / cos θi
  (Heitz & d'Eon 2014, eq. 2), anisotropic;
* Beckmann normals in slope space (Walter et al. 2007, eqs. 28-29, written for anisotropy
  as in Walter 2005, "Notes on the Ward BRDF", eqs. 6-7): h distributed as D(h) cos θh, the
  slopes a 2D Gaussian (x̃, ỹ) = sqrt(-ln(1 - u1)) (αx cos 2πu2, αy sin 2πu2);
* GTR1 normals (Burley 2012, "Physically-Based Shading at Disney", App. B, eq. 2):
  cos²θh = (1 - α^(2(1-u1)))/(1 - α²), h distributed as D_GTR1(h) cos θh.

References
----------
Lafortune, E. P. & Willems, Y. D. (1994). Using the Modified Phong Reflectance Model for
Physically Based Rendering. Tech. Rep. CW197, KU Leuven.
Walter, B. (2005). Notes on the Ward BRDF. Tech. Rep. PCG-05-06, Cornell University.
Walter, B., Marschner, S. R., Li, H. & Torrance, K. E. (2007). Microfacet Models for Refraction
through Rough Surfaces. EGSR, 195-206.
Burley, B. (2012). Physically-Based Shading at Disney. SIGGRAPH Course: Practical
Physically-Based Shading in Film and Game Production.
Heitz, E. & d'Eon, E. (2014). Importance Sampling Microfacet-Based BSDFs using the Distribution
of Visible Normals. Computer Graphics Forum 33(4), 103-112.
Heitz, E. (2018). Sampling the GGX Distribution of Visible Normals. JCGT 7(4), 1-13.
Pharr, M., Jakob, W. & Humphreys, G. (2023). Physically Based Rendering, 4th ed., App. A.5.

Examples
--------
>>> import numpy as np
>>> w = square_to_cosine_hemisphere(np.array([0.0, 0.36]), np.array([0.0, 0.25]))
>>> w.round(12)
array([[0. , 0. , 1. ],
       [0. , 0.6, 0.8]])
>>> cosine_hemisphere_pdf(w).round(6)
array([0.31831 , 0.254648])
"""

import numpy as np

from .geometry import dot, frame

__all__ = ["square_to_cosine_hemisphere", "cosine_hemisphere_pdf",
           "square_to_uniform_hemisphere", "uniform_hemisphere_pdf",
           "square_to_power_cosine", "power_cosine_pdf", "about_axis",
           "square_to_ggx_visible", "square_to_beckmann", "square_to_gtr1", "reflect_about"]

TWO_PI = 2 * np.pi
ONE_BELOW = float(np.nextafter(1.0, 0.0))


def _stack(x, y, z):
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def _polar(sin_theta, cos_theta, u2):
    phi = TWO_PI * np.asarray(u2, dtype=np.float64)
    return _stack(sin_theta * np.cos(phi), sin_theta * np.sin(phi), cos_theta)


def square_to_cosine_hemisphere(u1, u2):
    """Cosine-weighted directions, p = cos θ / π (Malley's method): r = sqrt(u1), φ = 2π u2."""
    u1 = np.asarray(u1, dtype=np.float64)
    return _polar(np.sqrt(u1), np.sqrt(np.maximum(1 - u1, 0)), u2)


def cosine_hemisphere_pdf(w):
    """cos θ / π above the horizon, 0 at and below it."""
    return np.maximum(np.asarray(w)[..., 2], 0) / np.pi


def square_to_uniform_hemisphere(u1, u2):
    """Uniform directions on the upper hemisphere, p = 1/(2π): cos θ = u1."""
    u1 = np.asarray(u1, dtype=np.float64)
    return _polar(np.sqrt(np.maximum(1 - u1 * u1, 0)), u1, u2)


def uniform_hemisphere_pdf(w):
    """1/(2π) above the horizon, 0 at and below it."""
    return np.where(np.asarray(w)[..., 2] > 0, 1 / TWO_PI, 0.0)


def square_to_power_cosine(u1, u2, n):
    """Directions about +z with p = (n + 1)/(2π) cos^n θ: cos θ = u1^(1/(n+1)).

    Lafortune & Willems (1994), Sec. 4. sin²θ = -expm1(2 ln(u1)/(n + 1)) keeps its digits for
    exponents up to 10^6 (1 - cos²θ would cancel); u1 = 0 gives the horizon.
    """
    u1 = np.asarray(u1, dtype=np.float64)
    with np.errstate(divide="ignore"):
        e = np.log(u1) / (n + 1)             # -inf at u1 = 0: cos θ = 0, sin θ = 1
    return _polar(np.sqrt(-np.expm1(2 * e)), np.exp(e), u2)


def power_cosine_pdf(c, n):
    """(n + 1)/(2π) max(0, min(c, 1))^n, 0 where c <= 0 (also for n = 0), c = cos θ."""
    c = np.clip(np.asarray(c, dtype=np.float64), 0, 1)
    return np.where(c > 0, (n + 1) / TWO_PI * c ** n, 0.0)


def about_axis(local, axis):
    """Local directions (z along ``axis``) turned into the frame whose z is ``axis`` (unit
    vectors, broadcast), with the tangents of :func:`brdfviz.geometry.frame`."""
    s, t = frame(axis)
    return local[..., :1] * s + local[..., 1:2] * t + local[..., 2:3] * axis


def square_to_ggx_visible(wi, u1, u2, alpha_x, alpha_y):
    """GGX microfacet normals visible from ``wi`` (unit, upper hemisphere), Heitz (2018)
    Listing 1: the hemisphere configuration of wi stretched by (αx, αy), a point on the
    projected disk of visible normals, unstretched. Returns unit h with h_z >= 0."""
    wi = np.asarray(wi, dtype=np.float64)
    u1, u2 = np.asarray(u1, dtype=np.float64), np.asarray(u2, dtype=np.float64)
    v = np.stack([alpha_x * wi[..., 0], alpha_y * wi[..., 1], wi[..., 2]], axis=-1)
    v = v / np.sqrt(np.sum(v * v, axis=-1))[..., None]
    lensq = v[..., 0] ** 2 + v[..., 1] ** 2
    pos = lensq > 0
    inv = np.where(pos, 1 / np.sqrt(np.where(pos, lensq, 1)), 0)
    t1 = np.stack([np.where(pos, -v[..., 1] * inv, 1), np.where(pos, v[..., 0] * inv, 0),
                   np.zeros_like(lensq)], axis=-1)
    t2 = np.cross(v, t1)
    r, phi = np.sqrt(u1), TWO_PI * u2
    a, b = r * np.cos(phi), r * np.sin(phi)
    s = 0.5 * (1 + v[..., 2])
    b = (1 - s) * np.sqrt(np.maximum(1 - a * a, 0)) + s * b
    c = np.sqrt(np.maximum(1 - a * a - b * b, 0))
    nh = a[..., None] * t1 + b[..., None] * t2 + c[..., None] * v
    h = np.stack([alpha_x * nh[..., 0], alpha_y * nh[..., 1], np.maximum(nh[..., 2], 0)],
                 axis=-1)
    return h / np.sqrt(np.sum(h * h, axis=-1))[..., None]


def square_to_beckmann(u1, u2, alpha_x, alpha_y):
    """Beckmann microfacet normals with density D(h) cos θh: Gaussian slopes
    (x̃, ỹ) = sqrt(-ln(1 - u1)) (αx cos 2πu2, αy sin 2πu2), h = (-x̃, -ỹ, 1)/|·|
    (Walter et al. 2007, eqs. 28-29; Walter 2005, eqs. 6-7 for αx != αy)."""
    # u1 = 1 would give an infinite slope; the largest double below 1 gives |slope| < 6.1 α
    r = np.sqrt(-np.log1p(-np.minimum(np.asarray(u1, dtype=np.float64), ONE_BELOW)))
    phi = TWO_PI * np.asarray(u2, dtype=np.float64)
    sx, sy = alpha_x * r * np.cos(phi), alpha_y * r * np.sin(phi)
    scale = 1 / np.sqrt(1 + sx * sx + sy * sy)
    return _stack(-sx * scale, -sy * scale, scale)


def square_to_gtr1(u1, u2, alpha):
    """GTR1 microfacet normals with density D_GTR1(h) cos θh (Burley 2012, App. B, eq. 2):
    cos²θh = (1 - α^(2(1-u1)))/(1 - α²), φ = 2π u2; 0 < α < 1."""
    a2 = alpha * alpha
    x = np.exp((1 - np.asarray(u1, dtype=np.float64)) * np.log(a2))
    cos2 = -np.expm1((1 - np.asarray(u1, dtype=np.float64)) * np.log(a2)) / (1 - a2)
    sin2 = (x - a2) / (1 - a2)
    return _polar(np.sqrt(np.clip(sin2, 0, 1)), np.sqrt(np.clip(cos2, 0, 1)), u2)


def reflect_about(wi, h):
    """wo = 2 (wi·h) h - wi: the mirror of wi about the microfacet normal h."""
    return 2 * dot(wi, h)[..., None] * h - wi
