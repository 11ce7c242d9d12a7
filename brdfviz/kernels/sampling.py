"""numba kernels of the models' sampling: the twins of :mod:`brdfviz.brdf.lobes` (the mixture of
lobes of the analytic models) and of the tabulated model's piecewise-constant density
(:mod:`brdfviz.brdf.tabulated_sampling`), the same operations in the same order (the tests
hold them equal).

:func:`mixture_sample` ``(wi, u, kinds, params, probs, wo, pdf)`` fills wo (N, 3) and its
density pdf (N,) from float64 (N, 3) wi and samples u; :func:`mixture_pdf` ``(wi, wo, kinds,
params, probs, pdf)`` the density alone; :func:`table_sample` and :func:`table_pdf` the same for
a :class:`~brdfviz.brdf.tabulated_sampling.TableDensity`. Sampling computes in float64.

Each driver is one serial ``nogil`` loop over a band of rows, compiled once (the first time it
is used), run over bands on several threads by :func:`brdfviz.kernels.brdf.in_bands` from
``PARALLEL_ROWS`` rows on, with its inputs writeable (:func:`~brdfviz.kernels.brdf.writable`),
so that one signature serves every caller (issue #13: a ``prange`` and a serial variant of
each had been compiled, the former 2-6x longer, and a read-only input made another); sampling
or only the density is a runtime argument, a
branch per row beside the warps' transcendental functions; ``lobe_sample`` and ``lobe_pdf``
are out of line, compiled once instead of at each call site; and the microfacet helpers
(``half_vector``, ``normal_distribution``, ``g1_over_cos``,
``gtr1_distribution``) are that module's. numba's ``cache=True`` only watches the file of the
cached function, so each kernel here holds the SHA-256 of ``kernels/brdf.py`` as a closure
constant: numba hashes a closure's constants into the key of its cache, so a change to those
helpers recompiles these kernels too instead of leaving stale machine code behind.
"""

import hashlib
import math
import pathlib

import numpy as np

from . import brdf as kb
from .brdf import (BECKMANN, GGX, g1_over_cos, gtr1_distribution, half_vector, in_bands, jit,
                   load3, normal_distribution, writable)

PARALLEL_ROWS = 1 << 12       # sampling costs more per row than evaluating: threads pay sooner
COSINE, PHONG, BLINN, GGX_VISIBLE, BECKMANN_SLOPES, GTR1 = range(6)   # brdf.lobes kinds
TWO_PI = 2 * math.pi
HALF_PI = math.pi / 2
ONE_BELOW = float(np.nextafter(1.0, 0.0))      # warp.ONE_BELOW
F8 = np.float64
#: the digest of the helpers' file, part of every kernel's cache key (module docstring)
HELPERS_DIGEST = hashlib.sha256(pathlib.Path(kb.__file__).read_bytes()).hexdigest()


# ---- warps (brdfviz.warp, one direction at a time) -------------------------------------------

@jit(inline="always")
def polar(sin_t, cos_t, u2):
    phi = TWO_PI * u2
    return sin_t * math.cos(phi), sin_t * math.sin(phi), cos_t


@jit(inline="always")
def cosine_hemisphere(u1, u2):
    """warp.square_to_cosine_hemisphere (Malley's method)."""
    return polar(math.sqrt(u1), math.sqrt(max(1 - u1, 0.0)), u2)


@jit(inline="always")
def power_cosine(u1, u2, n):
    """warp.square_to_power_cosine: cos θ = u1^(1/(n+1)), sin²θ = -expm1(2 ln(u1)/(n+1))."""
    e = math.log(u1) / (n + 1) if u1 > 0 else -math.inf
    return polar(math.sqrt(-math.expm1(2 * e)), math.exp(e), u2)


@jit(inline="always")
def power_cosine_pdf(c, n):
    """warp.power_cosine_pdf: (n+1)/(2π) max(0, min(c, 1))^n, 0 where c <= 0."""
    c = min(max(c, 0.0), 1.0)
    return (n + 1) / TWO_PI * c ** n if c > 0 else 0.0


@jit(inline="always")
def about_axis(x, y, z, ax, ay, az):
    """warp.about_axis: (x, y, z) in the frame of geometry.frame(axis) (Duff et al. 2017)."""
    sign = 1.0 if az >= 0 else -1.0
    a = -1 / (sign + az)
    b = ax * ay * a
    sx, sy, sz = 1 + sign * ax * ax * a, sign * b, -sign * ax
    tx, ty, tz = b, sign + ay * ay * a, -ay
    return (x * sx + y * tx + z * ax, x * sy + y * ty + z * ay, x * sz + y * tz + z * az)


@jit(inline="always")
def ggx_visible(ix, iy, iz, u1, u2, ax, ay):
    """warp.square_to_ggx_visible (Heitz 2018, Listing 1)."""
    vx, vy, vz = ax * ix, ay * iy, iz
    r = math.sqrt(vx * vx + vy * vy + vz * vz)
    vx, vy, vz = vx / r, vy / r, vz / r
    lensq = vx * vx + vy * vy
    if lensq > 0:
        inv = 1 / math.sqrt(lensq)
        t1x, t1y = -vy * inv, vx * inv
    else:
        t1x, t1y = 1.0, 0.0
    t2x, t2y, t2z = -vz * t1y, vz * t1x, vx * t1y - vy * t1x       # v × t1 (t1z = 0)
    rr, phi = math.sqrt(u1), TWO_PI * u2
    a, b = rr * math.cos(phi), rr * math.sin(phi)
    s = 0.5 * (1 + vz)
    b = (1 - s) * math.sqrt(max(1 - a * a, 0.0)) + s * b
    c = math.sqrt(max(1 - a * a - b * b, 0.0))
    nx = a * t1x + b * t2x + c * vx
    ny = a * t1y + b * t2y + c * vy
    nz = b * t2z + c * vz
    hx, hy, hz = ax * nx, ay * ny, max(nz, 0.0)
    r = math.sqrt(hx * hx + hy * hy + hz * hz)
    return hx / r, hy / r, hz / r


@jit(inline="always")
def beckmann_slopes(u1, u2, ax, ay):
    """warp.square_to_beckmann: Gaussian slopes (Walter et al. 2007, eqs. 28-29)."""
    r = math.sqrt(-math.log1p(-min(u1, ONE_BELOW)))
    phi = TWO_PI * u2
    sx, sy = ax * r * math.cos(phi), ay * r * math.sin(phi)
    scale = 1 / math.sqrt(1 + sx * sx + sy * sy)
    return -sx * scale, -sy * scale, scale


@jit(inline="always")
def gtr1_normal(u1, u2, alpha):
    """warp.square_to_gtr1 (Burley 2012, App. B, eq. 2)."""
    a2 = alpha * alpha
    x = math.exp((1 - u1) * math.log(a2))
    cos2 = -math.expm1((1 - u1) * math.log(a2)) / (1 - a2)
    sin2 = (x - a2) / (1 - a2)
    return polar(math.sqrt(min(max(sin2, 0.0), 1.0)), math.sqrt(min(max(cos2, 0.0), 1.0)), u2)


@jit(inline="always")
def reflect_about(ix, iy, iz, hx, hy, hz):
    """warp.reflect_about: wo = 2 (wi·h) h - wi."""
    d = ix * hx + iy * hy + iz * hz
    return 2 * d * hx - ix, 2 * d * hy - iy, 2 * d * hz - iz


# ---- one lobe ----------------------------------------------------------------------------------

@jit
def lobe_sample(kind, p0, p1, ix, iy, iz, u1, u2):
    """lobes.lobe_sample for one direction above the horizon."""
    if kind == COSINE:
        return cosine_hemisphere(u1, u2)
    if kind == PHONG:
        x, y, z = power_cosine(u1, u2, p0)
        return about_axis(x, y, z, -ix, -iy, iz)
    if kind == BLINN:
        hx, hy, hz = power_cosine(u1, u2, p0)
    elif kind == GGX_VISIBLE:
        hx, hy, hz = ggx_visible(ix, iy, iz, u1, u2, p0, p1)
    elif kind == BECKMANN_SLOPES:
        hx, hy, hz = beckmann_slopes(u1, u2, p0, p1)
    else:
        hx, hy, hz = gtr1_normal(u1, u2, p0)
    return reflect_about(ix, iy, iz, hx, hy, hz)


@jit
def lobe_pdf(kind, p0, p1, ix, iy, iz, ox, oy, oz):
    """lobes.lobe_pdf for one pair above the horizon."""
    if kind == COSINE:
        return oz / math.pi
    if kind == PHONG:
        return power_cosine_pdf(iz * oz - ix * ox - iy * oy, p0)
    hx, hy, hz = half_vector(ix, iy, iz, ox, oy, oz, F8)
    if kind == GGX_VISIBLE:
        return (normal_distribution(GGX, hx, hy, hz, p0, p1, math.pi * p0 * p1, F8)
                * g1_over_cos(GGX, ix, iy, iz, p0, p1, 0.0, F8) / 4)
    cos_d = ox * hx + oy * hy + oz * hz
    if kind == BLINN:
        ph = power_cosine_pdf(hz, p0)
    elif kind == BECKMANN_SLOPES:
        ph = normal_distribution(BECKMANN, hx, hy, hz, p0, p1, math.pi * p0 * p1, F8) * hz
    else:
        ph = gtr1_distribution(hx, hy, hz, p0 * p0, F8) * hz
    return ph / (4 * cos_d) if cos_d > 0 else 0.0


@jit(inline="always")
def mixture_density(kinds, params, probs, r, ix, iy, iz, ox, oy, oz):
    """lobes.pdf_mixture of one row r."""
    if not oz > 0:
        return 0.0
    if not iz > 0:
        return oz / math.pi
    total = 0.0
    for k in range(len(kinds)):
        pk = probs[r, k]
        if pk > 0:
            total += pk * lobe_pdf(kinds[k], params[k, 0], params[k, 1], ix, iy, iz, ox, oy, oz)
    return total


@jit(inline="always")
def choose(probs, r, u0):
    """lobes.choose of one row r."""
    acc, last = 0.0, 0
    for k in range(probs.shape[1]):
        acc += probs[r, k]
        if probs[r, k] > 0:
            last = k
        if u0 < acc:
            return k
    return last


# ---- the tabulated model's density (brdf.tabulated_sampling) -----------------------------------

@jit(inline="always")
def table_node(ix, iy, iz, nodes):
    """tabulated_sampling._node."""
    theta = math.atan2(math.sqrt(ix * ix + iy * iy), iz)
    return min(int(theta / HALF_PI * nodes), nodes - 1)


@jit(inline="always")
def azimuth(ix, iy):
    """tabulated_sampling._azimuth: (cos φi, sin φi), (1, 0) on the normal."""
    rho = math.sqrt(ix * ix + iy * iy)
    return (ix / rho, iy / rho) if rho > 0 else (1.0, 0.0)


@jit(inline="always")
def pick(pmf, cdf, u):
    """tabulated_sampling._pick of one row: (index, fraction)."""
    n = len(pmf)
    j = 0
    while j < n and u >= cdf[j]:
        j += 1
    if j >= n:
        j = n - 1
        while j > 0 and not pmf[j] > 0:
            j -= 1
    lower = cdf[j - 1] if j > 0 else 0.0
    p = pmf[j]
    return j, min(max((u - lower) / (p if p > 0 else 1.0), 0.0), 1.0)


@jit(inline="always")
def table_density(density, eps, ix, iy, iz, ox, oy, oz):
    """tabulated_sampling.pdf_numpy of one pair."""
    if not oz > 0:
        return 0.0
    if not iz > 0:
        return oz / math.pi
    nodes, nh, cells = density.shape
    hx, hy, hz = half_vector(ix, iy, iz, ox, oy, oz, F8)
    ca, sa = azimuth(ix, iy)
    x, y = ca * hx + sa * hy, ca * hy - sa * hx
    theta_h = math.atan2(math.sqrt(x * x + y * y), hz)
    j = min(int(math.sqrt(min(theta_h / HALF_PI, 1.0)) * nh), nh - 1)
    phi = math.atan2(y, x)
    if phi < 0:
        phi = phi + TWO_PI
    m = min(int(phi / TWO_PI * cells), cells - 1)
    cos_d = ox * hx + oy * hy + oz * hz
    ph = density[table_node(ix, iy, iz, nodes), j, m]
    table = ph / (4 * cos_d) if cos_d > 0 else 0.0
    return eps * (oz / math.pi) + (1 - eps) * table


@jit(inline="always")
def table_direction(ix, iy, iz, u1, u2, cos_edges, pmf_t, cdf_t, pmf_p, cdf_p, nodes, cells):
    """tabulated_sampling.sample_numpy's table part for one direction above the horizon."""
    k = table_node(ix, iy, iz, nodes)
    jt, ft = pick(pmf_t[k], cdf_t[k], u1)
    jp, fp = pick(pmf_p[k, jt], cdf_p[k, jt], u2)
    c = cos_edges[jt] - ft * (cos_edges[jt] - cos_edges[jt + 1])
    phi = (jp + fp) * (TWO_PI / cells)
    s = math.sqrt(max(1 - c * c, 0.0))
    hx, hy = s * math.cos(phi), s * math.sin(phi)
    ca, sa = azimuth(ix, iy)
    return reflect_about(ix, iy, iz, ca * hx - sa * hy, sa * hx + ca * hy, c)


# ---- the kernels: a driver for the mixture and one for the table ---------------------------------

def _mixture_kernel():
    digest = HELPERS_DIGEST         # a closure constant: in the cache key (module docstring)

    @jit
    def kernel(first, last, wi, second, kinds, params, probs, wo, pdf, sampling):
        """Rows first..last - 1. Sampling: second = u, fill wo and pdf; else second = wo,
        fill pdf."""
        if digest == "":            # never true; it keeps the digest in the closure
            return 0
        a, s = wi.reshape(-1), second.reshape(-1)
        for r in range(first, last):
            ix, iy, iz = load3(a, r)
            if sampling:
                u0, u1, u2 = load3(s, r)
                if iz > 0:
                    k = choose(probs, r, u0)
                    ox, oy, oz = lobe_sample(kinds[k], params[k, 0], params[k, 1],
                                             ix, iy, iz, u1, u2)
                else:
                    ox, oy, oz = cosine_hemisphere(u1, u2)
                wo[r, 0], wo[r, 1], wo[r, 2] = ox, oy, oz
            else:
                ox, oy, oz = load3(s, r)
            pdf[r] = mixture_density(kinds, params, probs, r, ix, iy, iz, ox, oy, oz)
        return 0
    return kernel


def _table_kernel():
    digest = HELPERS_DIGEST

    @jit
    def kernel(first, last, wi, second, cos_edges, pmf_t, cdf_t, pmf_p, cdf_p, density, eps,
               wo, pdf, sampling):
        """As the mixture's driver, for the TableDensity's arrays and defensive share ε."""
        if digest == "":
            return 0
        a, s = wi.reshape(-1), second.reshape(-1)
        nodes, cells = density.shape[0], density.shape[2]
        for r in range(first, last):
            ix, iy, iz = load3(a, r)
            if sampling:
                u0, u1, u2 = load3(s, r)
                if u0 < eps or not iz > 0:
                    ox, oy, oz = cosine_hemisphere(u1, u2)
                else:
                    ox, oy, oz = table_direction(ix, iy, iz, u1, u2, cos_edges, pmf_t,
                                                 cdf_t, pmf_p, cdf_p, nodes, cells)
                wo[r, 0], wo[r, 1], wo[r, 2] = ox, oy, oz
            else:
                ox, oy, oz = load3(s, r)
            pdf[r] = table_density(density, eps, ix, iy, iz, ox, oy, oz)
        return 0
    return kernel


_MIXTURE, _TABLE = _mixture_kernel(), _table_kernel()
#: the ``wo`` of a density-only call, which the drivers do not write (one signature for both)
_NO_WO = np.empty((0, 3))


def mixture_sample(wi, u, kinds, params, probs, wo, pdf):
    """lobes.sample_mixture: fill wo (N, 3) and pdf (N,) (all arrays float64 and C-contiguous,
    kinds int64 (K,), params (K, 2), probs (N, K))."""
    in_bands(_MIXTURE, len(wi), *map(writable, (wi, u, kinds, params, probs)), wo, pdf, True,
             parallel_rows=PARALLEL_ROWS)


def mixture_pdf(wi, wo, kinds, params, probs, pdf):
    """lobes.pdf_mixture: fill pdf (N,)."""
    in_bands(_MIXTURE, len(wi), *map(writable, (wi, wo, kinds, params, probs)), _NO_WO, pdf,
             False, parallel_rows=PARALLEL_ROWS)


def _table_args(d):
    return (*map(writable, (d.cos_edges, d.pmf_theta, d.cdf_theta, d.pmf_phi, d.cdf_phi,
                            d.density)), float(d.defensive))


def table_sample(wi, u, d, wo, pdf):
    """tabulated_sampling.sample_numpy with the TableDensity ``d``: fill wo and pdf."""
    in_bands(_TABLE, len(wi), writable(wi), writable(u), *_table_args(d), wo, pdf, True,
             parallel_rows=PARALLEL_ROWS)


def table_pdf(wi, wo, d, pdf):
    """tabulated_sampling.pdf_numpy: fill pdf."""
    in_bands(_TABLE, len(wi), writable(wi), writable(wo), *_table_args(d), _NO_WO, pdf, False,
             parallel_rows=PARALLEL_ROWS)
