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

from .lights import frame, lights_into, local

#: digest of brdfviz/kernels/lights.py, whose functions are inlined here (numba's cache
#: watches this file only; see that module)
LIGHTS_DIGEST = "288199ec0f410d2f"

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


# -- the fused pass of brdfviz.sphere: rays, hits, frames and lights ---------------------------

@jit(inline="always")
def _camera_ray(eye, basis, hx, hy, perspective, width, height, i, j, ox, oy):
    """Origin and unit direction of the ray through (j + ox, i + oy) in pixel units, with the
    arithmetic of :func:`brdfviz.sphere.camera_rays` (``basis`` rows: right, up, forward)."""
    x = hx * (2.0 * (j + ox) / width - 1.0)
    y = hy * (1.0 - 2.0 * (i + oy) / height)
    if perspective:
        inv = 1.0 / math.sqrt(1.0 + x * x + y * y)
        x, y = x * inv, y * inv
        return (eye[0], eye[1], eye[2], x * basis[0, 0] + y * basis[1, 0] + inv * basis[2, 0],
                x * basis[0, 1] + y * basis[1, 1] + inv * basis[2, 1],
                x * basis[0, 2] + y * basis[1, 2] + inv * basis[2, 2])
    return (eye[0] + x * basis[0, 0] + y * basis[1, 0], eye[1] + x * basis[0, 1] + y * basis[1, 1],
            eye[2] + x * basis[0, 2] + y * basis[1, 2], basis[2, 0], basis[2, 1], basis[2, 2])


@jit(parallel=True)
def hits_kernel(eye, basis, hx, hy, perspective, width, height, row0, offsets, centers, radii,
                t_out, idx_out, count):
    """The nearest hits (``t_out``, ``idx_out``; :func:`_nearest`) of the camera rays of the
    rows row0, row0 + 1, ... (``count.shape[1]`` of them; per pixel one ray per sub-pixel
    offset of ``offsets`` (S, 2), rays in (row, column, offset) order), and ``count`` (M, R):
    the hits of sphere m on row r. Rows in parallel."""
    s = offsets.shape[0]
    for r in prange(count.shape[1]):
        for m in range(count.shape[0]):
            count[m, r] = 0
        for j in range(width):
            for a in range(s):
                ox, oy, oz, dx, dy, dz = _camera_ray(eye, basis, hx, hy, perspective, width,
                                                     height, row0 + r, j, offsets[a, 0],
                                                     offsets[a, 1])
                n = (r * width + j) * s + a
                t_out[n], idx_out[n] = _nearest(ox, oy, oz, dx, dy, dz, centers, radii)
                if idx_out[n] >= 0:
                    count[idx_out[n], r] += 1


@jit(parallel=True)
def shade_setup_kernel(eye, basis, hx, hy, perspective, width, height, row0, offsets, centers,
                       radii, t, idx, cursor, up, table, intensity, out_ray, out_wo, out_wi, out_e):
    """For the hits of :func:`hits_kernel` (``t``, ``idx``), sphere by sphere and row by row
    (hit f of sphere m on row r at ``cursor[m, r]``, which counts up from the exclusive
    prefix sum of its ``count``): the ray (``out_ray``), wo = -d and every light of ``table``
    (:func:`brdfviz.kernels.lights.lights_into`) in the frame of the unit normal
    (x - c) / r (:func:`brdfviz.kernels.lights.frame` with ``up``), as :func:`brdfviz.sphere`
    passes them to ``ShadingPlan.shade``. Rows in parallel."""
    s = offsets.shape[0]
    for r in prange(cursor.shape[1]):
        for j in range(width):
            for a in range(s):
                n = (r * width + j) * s + a
                m = idx[n]
                if m < 0:
                    continue
                f = cursor[m, r]
                cursor[m, r] += 1
                out_ray[f] = n
                ox, oy, oz, dx, dy, dz = _camera_ray(eye, basis, hx, hy, perspective, width,
                                                     height, row0 + r, j, offsets[a, 0],
                                                     offsets[a, 1])
                tn, rm = t[n], radii[m]
                px, py, pz = ox + tn * dx, oy + tn * dy, oz + tn * dz
                nx = (ox - centers[m, 0] + tn * dx) / rm
                ny = (oy - centers[m, 1] + tn * dy) / rm
                nz = (oz - centers[m, 2] + tn * dz) / rm
                inv = math.sqrt(nx * nx + ny * ny + nz * nz)
                nx, ny, nz = nx / inv, ny / inv, nz / inv
                sx, sy, sz, tx, ty, tz = frame(nx, ny, nz, up)
                out_wo[f, 0], out_wo[f, 1], out_wo[f, 2] = local(-dx, -dy, -dz, sx, sy, sz,
                                                                 tx, ty, tz, nx, ny, nz)
                lights_into(f, px, py, pz, sx, sy, sz, tx, ty, tz, nx, ny, nz, table,
                            intensity, out_wi, out_e)


@jit
def accumulate_kernel(radiance, ray, fc, e, ambient, last):
    """radiance[ray[f]] += fc[f] e[f] (``e`` (F, C) or one row (1, C) for all), and then, when
    ``last``, + ``ambient`` (C,): the sum of ``ShadingPlan.shade`` in its order. On the
    calling thread: a light pass, where waking the threads would cost more on a busy machine
    than it saves."""
    step = 0 if e.shape[0] == 1 else 1
    for f in prange(ray.shape[0]):
        n = ray[f]
        for c in range(fc.shape[1]):
            radiance[n, c] += fc[f, c] * e[f * step, c]
            if last:
                radiance[n, c] += ambient[c]
