"""numba kernel of :class:`brdfviz.brdf.tabulated.Tabulated`: the twin of its numpy reference
``lookup_numpy`` (the same operations in the same order; the tests hold them equal).

The kernel and the helpers it calls live in this one module, since numba's ``cache=True`` only
watches the file of the cached function. It is one serial ``nogil`` loop over a band of rows,
run over bands on several threads by :func:`brdfviz.kernels.brdf.in_bands` (the calling thread
alone below that module's ``PARALLEL_ROWS``), its directions writeable (``writable``), so one
signature serves every caller: a ``prange`` variant had compiled in 4-5 s against the serial
loop's 1.3 s, both had been compiled, and read-only directions made a third (issue #13). (The
table's own arrays are read-only, always.)
"""

import math

import numpy as np
from numba import njit

from .brdf import in_bands, writable

HALF_PI = math.pi / 2
jit = njit(cache=True, nogil=True, error_model="numpy", inline="always")


@jit
def _coords(ix, iy, iz, ox, oy, oz):
    """tabulated.bin_coordinates of one pair above the horizon (geometry.to_half_diff's θh, θd
    and φd, φd folded into [0, π)): (u, v, w) in [0, 1]."""
    sx, sy, sz = ix + ox, iy + oy, iz + oz
    m = max(max(abs(sx), abs(sy)), sz)
    sx, sy, sz = sx / m, sy / m, sz / m
    r = math.sqrt(sx * sx + sy * sy + sz * sz)
    hx, hy, hz = sx / r, sy / r, sz / r
    rho = math.sqrt(hx * hx + hy * hy)
    if rho <= 1e-12:                      # tabulated.THETA_H_TIE: h is the normal, φh = 0
        rho = 0.0
    cp, sp = (hx / rho, hy / rho) if rho > 0 else (1.0, 0.0)
    xp = cp * ix + sp * iy
    yp = cp * iy - sp * ix
    dx = hz * xp - rho * iz
    dz = rho * xp + hz * iz
    theta_h = math.atan2(rho, hz)
    theta_d = math.atan2(math.sqrt(dx * dx + yp * yp), dz)
    phi_d = math.atan2(yp, dx)
    if phi_d < 0:
        phi_d = phi_d + math.pi
    if phi_d > math.pi - 1e-12:           # tabulated.PHI_D_TIE: φd = π is φd = 0
        phi_d = 0.0
    return (math.sqrt(min(theta_h / HALF_PI, 1.0)), min(theta_d / HALF_PI, 1.0),
            min(phi_d / math.pi, 1.0))


@jit
def _axis(x, n):
    """tabulated._axis of one coordinate."""
    if n == 1:
        return 0, 0, 0.0
    c = min(max(x - 0.5, 0.0), n - 1.0)
    i0 = min(int(math.floor(c)), n - 2)
    return i0, i0 + 1, c - i0


@njit(cache=True, nogil=True, error_model="numpy")
def _band(first, last, wi, wo, cosine, out, values, valid, nh, nd, nf, trilinear):
    """Rows first..last - 1 of lookup_kernel."""
    C = out.shape[1]
    bad = 0
    acc = np.empty(C)
    for r in range(first, last):
        ix, iy, iz = float(wi[r, 0]), float(wi[r, 1]), float(wi[r, 2])
        ox, oy, oz = float(wo[r, 0]), float(wo[r, 1]), float(wo[r, 2])
        for c in range(C):
            out[r, c] = 0
        if not (math.isfinite(ix) and math.isfinite(iy) and math.isfinite(iz)
                and math.isfinite(ox) and math.isfinite(oy) and math.isfinite(oz)):
            bad += 1    # counted and raised by the caller; a NaN must not reach an index
            continue
        if not (iz > 0 and oz > 0):
            continue
        u, v, w = _coords(ix, iy, iz, ox, oy, oz)
        u, v, w = u * nh, v * nd, w * nf
        scale = iz if cosine else 1.0
        if not trilinear:
            idx = min(int(w), nf - 1) + nf * (min(int(v), nd - 1)
                                              + nd * min(int(u), nh - 1))
            if valid[idx]:
                for c in range(C):
                    out[r, c] = values[idx, c] * scale
            continue
        i0, i1, fu = _axis(u, nh)
        j0, j1, fv = _axis(v, nd)
        wc = w - 0.5
        k0f = math.floor(wc)
        fw = wc - k0f
        k0 = int(k0f) % nf
        k1 = (k0 + 1) % nf
        wsum = 0.0
        for c in range(C):
            acc[c] = 0.0
        for a in range(2):
            ia, wa = (i0, 1 - fu) if a == 0 else (i1, fu)
            for b in range(2):
                jb, wb = (j0, 1 - fv) if b == 0 else (j1, fv)
                for q in range(2):
                    kq, wq = (k0, 1 - fw) if q == 0 else (k1, fw)
                    idx = kq + nf * (jb + nd * ia)
                    if valid[idx]:
                        wt = wa * wb * wq
                        wsum += wt
                        for c in range(C):
                            acc[c] += wt * values[idx, c]
        if wsum > 0:
            for c in range(C):
                out[r, c] = acc[c] / wsum * scale
    return bad


def lookup_kernel(wi, wo, cosine, out, values, valid, nh, nd, nf, trilinear):
    """Fill ``out`` (N, C) with the table's f_r (times cos θi when ``cosine``) at the (N, 3)
    pairs, as ``lookup_numpy`` does; returns the count of rows with a non-finite component.

    The loop computes in float64 whatever the directions' dtype (the table is float64), so
    float32 directions are widened (exactly) and the float64 result rounded to ``out``'s
    dtype once, as the loop's own store into a float32 ``out`` rounded it: the same values,
    bit for bit, from the one float64 signature (a float32 one compiled in 1.1 s more, for
    the stability table of the demo and the tests; issue #13)."""
    if out.dtype != np.float64:
        full = np.empty(out.shape)
        bad = lookup_kernel(wi.astype(np.float64), wo.astype(np.float64), cosine, full,
                            values, valid, nh, nd, nf, trilinear)
        out[...] = full
        return bad
    return in_bands(_band, len(wi), writable(wi), writable(wo), cosine, out, values, valid,
                    nh, nd, nf, trilinear)
