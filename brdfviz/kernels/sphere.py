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
from numba import get_num_threads, njit

from .brdf import NoAliasCompiler, in_bands
from .lights import DIRECTIONAL, frame, lights_into, local

#: digest of brdfviz/kernels/lights.py, whose functions are inlined here (numba's cache
#: watches this file only; see that module)
LIGHTS_DIGEST = "288199ec0f410d2f"

jit = partial(njit, cache=True, nogil=True, error_model="numpy")


@jit(inline="always")
def _sphere_hit(ox, oy, oz, dx, dy, dz, cx, cy, cz, r):
    """(t, hit) of one ray and the sphere (c, r): the distance of the hit the module docstring
    describes and whether there is one. Without branches (sqrt of max(Δ, 0), whose value only
    counts where Δ >= 0), so that a loop of it over rays vectorizes."""
    fx, fy, fz = ox - cx, oy - cy, oz - cz
    b = fx * dx + fy * dy + fz * dz
    lx, ly, lz = fx - b * dx, fy - b * dy, fz - b * dz
    disc = r * r - (lx * lx + ly * ly + lz * lz)
    c = (fx * fx + fy * fy + fz * fz) - r * r
    q = -(b + math.copysign(math.sqrt(max(disc, 0.0)), b))
    t0, t1 = c / q, q
    near, far = min(t0, t1), max(t0, t1)
    t = near if near > 0.0 else far
    return t, (disc >= 0.0) & (q != 0.0) & (t > 0.0)


@jit(inline="always")
def _nearest(ox, oy, oz, dx, dy, dz, centers, radii):
    """(t, index) of the nearest hit of one ray, (inf, -1) for a miss."""
    best_t, best = np.inf, -1
    for m in range(radii.shape[0]):
        t, hit = _sphere_hit(ox, oy, oz, dx, dy, dz, centers[m, 0], centers[m, 1],
                             centers[m, 2], radii[m])
        if hit and t < best_t:
            best_t, best = t, m
    return best_t, best


@jit(_nrt=False, pipeline_class=NoAliasCompiler)
def _intersect_rows(lo, hi, origins, directions, centers, radii, t_out, idx_out):
    for i in range(lo, hi):
        t_out[i], idx_out[i] = _nearest(origins[i, 0], origins[i, 1], origins[i, 2],
                                        directions[i, 0], directions[i, 1], directions[i, 2],
                                        centers, radii)


def intersect_kernel(origins, directions, centers, radii):
    """Nearest hits of (N, 3) float64 rays (unit directions) with (M, 3) centres, (M,) radii:
    below :data:`brdfviz.kernels.cores.PARALLEL_ROWS` rays on the calling thread, else in
    bands on the threads :func:`brdfviz.kernels.brdf.launch_choice` gives
    (:func:`brdfviz.kernels.brdf.in_bands`).

    Returns ``(t, index)``: (N,) float64 distances (inf for a miss) and (N,) int64 sphere
    indices (-1 for a miss).
    """
    n = origins.shape[0]
    t = np.empty(n)
    idx = np.empty(n, dtype=np.int64)
    in_bands(_intersect_rows, n, origins, directions, centers, radii, t, idx)
    return t, idx


# -- the fused pass of brdfviz.sphere: rays, hits, frames and lights ---------------------------

@jit(inline="always")
def _camera_ray(eye, basis, perspective, x, y):
    """Origin and unit direction of the ray through the image-plane point (x, y) (``hx u``
    and ``hy v`` of :func:`brdfviz.sphere.plane_coordinates`), with the arithmetic of
    :func:`brdfviz.sphere.camera_rays` (``basis`` rows: right, up, forward)."""
    if perspective:
        inv = 1.0 / math.sqrt(1.0 + x * x + y * y)
        x, y = x * inv, y * inv
        return (eye[0], eye[1], eye[2], x * basis[0, 0] + y * basis[1, 0] + inv * basis[2, 0],
                x * basis[0, 1] + y * basis[1, 1] + inv * basis[2, 1],
                x * basis[0, 2] + y * basis[1, 2] + inv * basis[2, 2])
    return (eye[0] + x * basis[0, 0] + y * basis[1, 0], eye[1] + x * basis[0, 1] + y * basis[1, 1],
            eye[2] + x * basis[0, 2] + y * basis[1, 2], basis[2, 0], basis[2, 1], basis[2, 2])


@jit(_nrt=False, pipeline_class=NoAliasCompiler)
def _hits_rows(lo, hi, eye, basis, perspective, xs, ys, centers, radii, t_out, idx_out, count,
               ray):
    width, s = xs.shape[0], xs.shape[1]
    size = width * s
    for r in range(lo, hi):
        for a in range(s):
            y = ys[r, a]
            for j in range(width):
                q = j * s + a
                ray[0, q], ray[1, q], ray[2, q], ray[3, q], ray[4, q], ray[5, q] = \
                    _camera_ray(eye, basis, perspective, xs[j, a], y)
        # views of the row's rays, indexed from 0: indexed as t_out[r * size + q], whose sign
        # LLVM cannot prove (numba wraps negative indices), the pass took 4.4 ms against 2.0
        best_t, best = t_out[r * size:(r + 1) * size], idx_out[r * size:(r + 1) * size]
        for q in range(size):
            best_t[q], best[q] = np.inf, -1
        for m in range(radii.shape[0]):
            cx, cy, cz, rm = centers[m, 0], centers[m, 1], centers[m, 2], radii[m]
            for q in range(size):
                t, hit = _sphere_hit(ray[0, q], ray[1, q], ray[2, q], ray[3, q], ray[4, q],
                                     ray[5, q], cx, cy, cz, rm)
                better = hit & (t < best_t[q])
                best_t[q] = t if better else best_t[q]
                best[q] = m if better else best[q]
        for m in range(count.shape[0]):
            count[m, r] = 0
        for q in range(size):
            if best[q] >= 0:
                count[best[q], r] += 1


def hits_kernel(eye, basis, perspective, xs, ys, centers, radii, t_out, idx_out, count):
    """The nearest hits (``t_out``, ``idx_out``: distance and sphere, inf and -1 for a miss;
    of equal distances the first sphere) of the camera rays of a chunk of rows: ray (r, j, a)
    of row r, column j and sub-pixel sample a goes through the image-plane point
    (``xs[j, a]``, ``ys[r, a]``), rays in (row, column, sample) order; and ``count`` (M, R):
    the hits of sphere m on row r. Rows in bands on numba's current thread count
    (:func:`brdfviz.kernels.brdf.in_bands`; :func:`brdfviz.kernels.brdf.launched` sets it),
    each band with a scratch of its own for a row's rays; in a row, the rays are made and then
    intersected sphere by sphere in loops without branches, which LLVM vectorizes (the loop
    of :func:`_nearest` over spheres inside a loop over rays does not; 3-5x faster, the same
    numbers). This pass and :func:`shade_setup_kernel` were ``prange`` loops; serial, in
    bands, a 512² frame of ``benchmarks/bench_sphere.py`` took 19.6-20.2 ms against
    20.1-22.0 ms, its passes 16.4-16.6 against 18.2-19.5 ms (issue #13)."""
    size = xs.shape[0] * xs.shape[1]

    def band(lo, hi, *args):        # a scratch of its own: each band may run on another thread
        _hits_rows(lo, hi, *args, np.empty((6, size)))
    in_bands(band, ys.shape[0], eye, basis, perspective, xs, ys, centers, radii, t_out,
             idx_out, count, threads=get_num_threads())


@jit(_nrt=False, pipeline_class=NoAliasCompiler)
def _shade_setup_rows(lo, hi, eye, basis, perspective, xs, ys, centers, radii, t, idx, cursor,
                      up, table, intensity, out_ray, out_wo, out_wi, out_e):
    width, s = xs.shape[0], xs.shape[1]
    for r in range(lo, hi):
        for j in range(width):
            for a in range(s):
                n = (r * width + j) * s + a
                m = idx[n]
                if m < 0:
                    continue
                f = cursor[m, r]
                cursor[m, r] += 1
                out_ray[f] = n
                ox, oy, oz, dx, dy, dz = _camera_ray(eye, basis, perspective, xs[j, a],
                                                     ys[r, a])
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


def shade_setup_kernel(eye, basis, perspective, xs, ys, centers, radii, t, idx, cursor, up,
                       table, intensity, out_ray, out_wo, out_wi, out_e):
    """For the hits of :func:`hits_kernel` (``t``, ``idx``), sphere by sphere and row by row
    (hit f of sphere m on row r at ``cursor[m, r]``, which counts up from the exclusive
    prefix sum of its ``count``): the ray (``out_ray``), wo = -d and every light of ``table``
    (:func:`brdfviz.kernels.lights.lights_into`) in the frame of the unit normal
    (x - c) / r (:func:`brdfviz.kernels.lights.frame` with ``up``), as :func:`brdfviz.sphere`
    passes them to ``ShadingPlan.shade``. Rows in bands as :func:`hits_kernel`'s."""
    in_bands(_shade_setup_rows, ys.shape[0], eye, basis, perspective, xs, ys, centers, radii, t,
             idx, cursor, up, table, intensity, out_ray, out_wo, out_wi, out_e,
             threads=get_num_threads())


@jit
def sum_kernel(radiance, ray, fc, e, table, intensity, ambient, lo, hi):
    """radiance[ray[f]] = Σ_k fc[k, f] E_k + ``ambient`` (C,) for the hits f in [lo, hi) of
    one sphere: E_k is ``e[k, f]``, or light k's row of ``intensity`` for a directional light;
    the sum of ``ShadingPlan.shade`` in its order. On the calling thread: a light pass, where
    waking the threads would cost more on a busy machine than it saves."""
    for f in range(lo, hi):
        n = ray[f]
        for c in range(radiance.shape[1]):
            acc = 0.0
            for k in range(table.shape[0]):
                acc += fc[k, f, c] * (intensity[k, c] if table[k, 0] == DIRECTIONAL
                                      else e[k, f, c])
            radiance[n, c] = acc + ambient[c]
