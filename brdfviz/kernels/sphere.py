r"""numba kernel of the ray-sphere intersection of :mod:`brdfviz.sphere` (nearest of many spheres).

For a ray o + t d with unit d and a sphere (c, r), f = o - c, b = f·d and c' = f·f - r², the
roots of t² + 2 b t + c' = 0 are computed in the stable form of Haines et al. (2019):

.. math:: \Delta = r^2 - \lVert f - b\,d \rVert^2, \qquad
          q = -\bigl(b + \operatorname{sign}(b)\sqrt{\Delta}\bigr), \qquad
          t_0 = c'/q, \quad t_1 = q

(Δ is the discriminant b² - c' computed from the distance of the line to the centre, which
avoids the cancellation of b² - c' for small spheres seen from far; the two roots avoid the
cancellation of -b ± √Δ, the form of Press et al.'s *Numerical Recipes* that the chapter
uses). The hit is the smaller positive root (the far one when
the origin is inside the sphere); a ray with Δ < 0, q = 0 or no positive root misses. Of several
spheres the nearest hit wins (ties: the first sphere).

The numpy reference is :func:`brdfviz.sphere.intersect_numpy`; the tests hold both equal.

References
----------
Haines, E., Günther, J. & Akenine-Möller, T. (2019). Precision Improvements for Ray/Sphere
Intersection. In *Ray Tracing Gems*, ch. 7, 87-94. Apress. doi:10.1007/978-1-4842-4427-2_7.
"""

import math
from functools import partial

import numpy as np
from numba import njit, prange

jit = partial(njit, cache=True, nogil=True, error_model="numpy")
PARALLEL_ROWS = 1 << 14   # below this many rays the serial kernel runs (waking threads costs more)


@jit(inline="always")
def _nearest(ox, oy, oz, dx, dy, dz, centers, radii):
    """(t, index) of the nearest hit of one ray, (inf, -1) for a miss."""
    best_t, best = np.inf, -1
    for m in range(radii.shape[0]):
        fx, fy, fz = ox - centers[m, 0], oy - centers[m, 1], oz - centers[m, 2]
        r = radii[m]
        b = fx * dx + fy * dy + fz * dz
        lx, ly, lz = fx - b * dx, fy - b * dy, fz - b * dz
        disc = r * r - (lx * lx + ly * ly + lz * lz)
        if disc < 0.0:
            continue
        c = (fx * fx + fy * fy + fz * fz) - r * r
        q = -(b + math.copysign(math.sqrt(disc), b))
        if q == 0.0:
            continue
        t0, t1 = c / q, q
        near, far = min(t0, t1), max(t0, t1)
        t = near if near > 0.0 else far
        if t > 0.0 and t < best_t:
            best_t, best = t, m
    return best_t, best


@jit
def _serial(origins, directions, centers, radii, t_out, idx_out):
    for i in range(origins.shape[0]):
        t_out[i], idx_out[i] = _nearest(origins[i, 0], origins[i, 1], origins[i, 2],
                                        directions[i, 0], directions[i, 1], directions[i, 2],
                                        centers, radii)


@jit(parallel=True)
def _parallel(origins, directions, centers, radii, t_out, idx_out):
    for i in prange(origins.shape[0]):
        t_out[i], idx_out[i] = _nearest(origins[i, 0], origins[i, 1], origins[i, 2],
                                        directions[i, 0], directions[i, 1], directions[i, 2],
                                        centers, radii)


def intersect_kernel(origins, directions, centers, radii):
    """Nearest hits of (N, 3) float64 rays (unit directions) with (M, 3) centres, (M,) radii.

    Returns ``(t, index)``: (N,) float64 distances (inf for a miss) and (N,) int64 sphere
    indices (-1 for a miss).
    """
    n = origins.shape[0]
    t = np.empty(n)
    idx = np.empty(n, dtype=np.int64)
    kernel = _parallel if n >= PARALLEL_ROWS else _serial
    kernel(origins, directions, centers, radii, t, idx)
    return t, idx
