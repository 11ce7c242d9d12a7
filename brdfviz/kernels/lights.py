r"""numba twins of the lights of :mod:`brdfviz.lights` and of the local frame, for the fused
shading passes (:mod:`brdfviz.raster.kernels`, :mod:`brdfviz.kernels.sphere`).

A scene's lights are one table (:meth:`brdfviz.shading.ShadingPlan.light_table`): a row of
:data:`COLUMNS` floats per light and its intensity (or irradiance) per channel. At a point
p, :func:`light_at` gives the unit direction wi toward the light, the angular factor s
(a spot's profile, else 1) and d² (0 for a directional light), and :func:`irradiance` the
irradiance E_c = min(I_c s / d², MAX_POWER) (0 where d = 0) of :func:`brdfviz.lights.inverse_square`
— the same arithmetic in the same order as the numpy reference, which the tests hold equal
to the last bit: the rescaled directions of :func:`brdfviz.lights._toward` where d² is 0,
denormal or infinite, pbrt-v4's smoothstep, Mitsuba 3's linear falloff.

:func:`toward` and :func:`spot_profile`, which hold the rare branches, are called (with
scalars: a cheap call) rather than inlined, since numba's ``inline="always"`` copies a body
into every caller at its IR level, whose passes then dominate the compile time.

numba's cache checks only the file of a cached function, and these functions are compiled
into their callers: the callers' modules carry the digest :data:`DIGEST_NOTE` of this file
(``LIGHTS_DIGEST``), which ``tests/test_lights_kernels.py`` holds equal to this file's, so an
edit here fails the tests until the callers' files change too (and their cached machine code
with them).

References
----------
Pharr, M., Jakob, W. & Humphreys, G. (2023). Physically Based Rendering, 4th ed., Sec. 12.1
(point and spot lights: I/d², SmoothStep falloff) and Sec. 12.4 (distant lights).
Jakob, W. et al. (2022). Mitsuba 3, ``spot`` emitter (linear falloff in the angle).
Duff, T. et al. (2017). Building an Orthonormal Basis, Revisited. JCGT 6(1), 1-8.
"""

import math
from functools import partial

import numpy as np
from numba import njit

jit = partial(njit, cache=True, nogil=True, error_model="numpy")

#: the columns of a light's row in the table
COLUMNS = ("kind", "x", "y", "z", "axis_x", "axis_y", "axis_z", "cos_max", "cos_beam",
           "exponent", "falloff", "cone_deg", "beam_deg")
#: kinds (x, y, z: wi for a directional light, the position for the others) and falloffs
DIRECTIONAL, POINT, SPOT = 0.0, 1.0, 2.0
FALLOFFS = ("power", "smoothstep", "linear")
#: as :data:`brdfviz.lights.MAX_POWER` (the kernels floor sits below the lights)
MAX_POWER = 1e15
DIGEST_NOTE = "sha256 of this file's bytes, first 16 hex digits"
TINY = float(np.finfo(np.float64).tiny)
RAD_TO_DEG = 180.0 / math.pi      # numpy's degrees: x * (180 / pi)


@jit
def toward(lx, ly, lz, px, py, pz):
    """(wx, wy, wz, d²): unit direction from p to the light at l and the squared distance,
    as :func:`brdfviz.lights._toward` (wi = 0, d² = 0 for a light at p; where d² is denormal
    or overflows, d is scaled by its largest component before squaring)."""
    dx, dy, dz = lx - px, ly - py, lz - pz
    d2 = dx * dx + dy * dy + dz * dz
    if d2 >= TINY and d2 < np.inf:
        r = math.sqrt(d2)
        return dx / r, dy / r, dz / r, d2
    m = max(abs(dx), abs(dy), abs(dz))
    if m == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    ux, uy, uz = dx / m, dy / m, dz / m
    u2 = ux * ux + uy * uy + uz * uz                   # in [1, 3]
    r = math.sqrt(u2)
    return ux / r, uy / r, uz / r, m * m * u2


@jit(inline="always")
def _clip01(x):
    return min(max(x, 0.0), 1.0)


@jit
def spot_profile(cos_theta, cos_max, cos_beam, exponent, falloff, cone_deg, beam_deg):
    """The angular factor of :meth:`brdfviz.lights.Spot.profile` at cos θ to the axis
    (``falloff`` the index of :data:`FALLOFFS`)."""
    if falloff == 0.0:                                 # power: (cos θ)^f inside the cone
        if cos_theta > cos_max and cos_theta > 0.0:
            # (cos θ)^1 is cos θ exactly: the default exponent needs no call to pow
            return cos_theta if exponent == 1.0 else cos_theta ** exponent
        return 0.0
    if falloff == 1.0:                                 # smoothstep(cos θ_max, cos θ_beam)
        t = _clip01((cos_theta - cos_max) / (cos_beam - cos_max))
        return t * t * (3.0 - 2.0 * t)
    if not cos_theta > cos_max:                        # linear in θ from beam to cone
        return 0.0
    theta = math.acos(min(max(cos_theta, -1.0), 1.0)) * RAD_TO_DEG
    return _clip01((cone_deg - theta) / (cone_deg - beam_deg))


@jit(inline="always")
def light_at(table, k, px, py, pz):
    """(wx, wy, wz, s, d²) of light k of ``table`` at p: wi toward it, its angular factor s
    (1 but for a spot) and d² (0 for a directional light, whose E is its irradiance)."""
    if table[k, 0] == DIRECTIONAL:
        return table[k, 1], table[k, 2], table[k, 3], 1.0, 0.0
    wx, wy, wz, d2 = toward(table[k, 1], table[k, 2], table[k, 3], px, py, pz)
    s = 1.0
    if table[k, 0] == SPOT:
        s = spot_profile(-(wx * table[k, 4] + wy * table[k, 5] + wz * table[k, 6]),
                         table[k, 7], table[k, 8], table[k, 9], table[k, 10], table[k, 11],
                         table[k, 12])
    return wx, wy, wz, s, d2


@jit(inline="always")
def irradiance(intensity, s, d2):
    """E = min(I s / d², MAX_POWER), 0 at d² = 0 (:func:`brdfviz.lights.inverse_square`)."""
    if d2 > 0.0:
        return min(intensity * s / d2, MAX_POWER)
    return 0.0


# -- the local frame --------------------------------------------------------------------------

@jit(inline="always")
def duff_frame(nx, ny, nz):
    """(s, t) of the unit normal n: Duff et al. (2017), "Building an Orthonormal Basis,
    Revisited", JCGT 6(1), Listing 3 (:func:`brdfviz.geometry.frame`)."""
    sign = 1.0 if nz >= 0.0 else -1.0
    a = -1.0 / (sign + nz)
    b = nx * ny * a
    return 1.0 + sign * nx * nx * a, sign * b, -sign * nx, b, sign + ny * ny * a, -ny


@jit(inline="always")
def tangent_frame(nx, ny, nz, up):
    """(s, t) for the tangent up x n projected on the tangent plane and normalized, t = n x s;
    where that vanishes, Duff's frame (:func:`brdfviz.geometry.frame` with a tangent)."""
    gx, gy, gz = up[1] * nz - up[2] * ny, up[2] * nx - up[0] * nz, up[0] * ny - up[1] * nx
    tl2 = gx * gx + gy * gy + gz * gz
    d = gx * nx + gy * ny + gz * nz
    gx, gy, gz = gx - d * nx, gy - d * ny, gz - d * nz
    g2 = gx * gx + gy * gy + gz * gz
    if g2 > 1e-24 * tl2:
        inv = 1.0 / math.sqrt(g2)
        sx, sy, sz = gx * inv, gy * inv, gz * inv
        return sx, sy, sz, ny * sz - nz * sy, nz * sx - nx * sz, nx * sy - ny * sx
    return duff_frame(nx, ny, nz)


@jit(inline="always")
def frame(nx, ny, nz, up):
    """(s, t) of the unit normal n: :func:`tangent_frame` for the tangent up x n; for ``up``
    = (0, 0, 0) (no preferred tangent: an isotropic material, whose f_cos does not depend on
    the frame's rotation about n) :func:`duff_frame`, which needs no square root."""
    if not (up[0] == 0.0 and up[1] == 0.0 and up[2] == 0.0):
        return tangent_frame(nx, ny, nz, up)
    return duff_frame(nx, ny, nz)


@jit(inline="always")
def local(wx, wy, wz, sx, sy, sz, tx, ty, tz, nx, ny, nz):
    """Direction w in the frame (s, t, n): (w·s, w·t, w·n)."""
    return (wx * sx + wy * sy + wz * sz, wx * tx + wy * ty + wz * tz,
            wx * nx + wy * ny + wz * nz)


@jit(inline="always")
def lights_into(f, px, py, pz, sx, sy, sz, tx, ty, tz, nx, ny, nz, table, intensity, out_wi,
                out_e):
    """Every light of ``table`` at point f (p, frame (s, t, n)): wi in the frame
    (``out_wi[k, f]``) and, for the lights that are not directional, the irradiance
    (``out_e[k, f]``, C channels; a directional light's is its row of ``intensity``)."""
    for k in range(table.shape[0]):
        wx, wy, wz, s, d2 = light_at(table, k, px, py, pz)
        out_wi[k, f, 0], out_wi[k, f, 1], out_wi[k, f, 2] = local(wx, wy, wz, sx, sy, sz,
                                                                  tx, ty, tz, nx, ny, nz)
        if table[k, 0] != DIRECTIONAL:
            for c in range(intensity.shape[1]):
                out_e[k, f, c] = irradiance(intensity[k, c], s, d2)


@jit
def lights_kernel(table, intensity, points, out_wi, out_e):
    """World wi (K, N, 3) and E (K, N, C) of every light at points (N, 3): the twin of
    ``Light.illuminate`` (a directional light's E is its irradiance everywhere)."""
    for f in range(points.shape[0]):
        for k in range(table.shape[0]):
            wx, wy, wz, s, d2 = light_at(table, k, points[f, 0], points[f, 1], points[f, 2])
            out_wi[k, f, 0], out_wi[k, f, 1], out_wi[k, f, 2] = wx, wy, wz
            for c in range(intensity.shape[1]):
                out_e[k, f, c] = intensity[k, c] if table[k, 0] == DIRECTIONAL else \
                    irradiance(intensity[k, c], s, d2)
