r"""The scanline rasterizer (numba) and its plain numpy reference.

Input: screen-space triangles from :func:`brdfviz.raster.transform.prepare_triangles`, whose
vertices lie on a 1/256-pixel grid within 2**16 px of the origin, so that every edge function

.. math:: E_{ab}(p) = (x_b - x_a)(p_y - y_a) - (y_b - y_a)(p_x - x_a)

at a pixel centre p = (j + ½, i + ½) is computed exactly in float64 (Pineda 1988; 25-bit
factors, 51-bit products), and times 256² in int64. The setup refuses other vertices
(:func:`on_grid`).

Coverage (the definition both implementations follow): a triangle, wound so that its signed
area E_01(v_2) > 0 (y down), covers pixel (i, j) when every edge has E > 0 or E = 0 and the
edge is a *top* edge (horizontal, dy = 0 with dx > 0: the interior below it) or a *left* edge
(dy < 0: the interior to its right) — the top-left rule of Direct3D / OpenGL, so a pixel centre
on an edge shared by two triangles is drawn by exactly one of them. Triangles of zero area are
not drawn; with ``cull`` those wound clockwise on screen (counter-clockwise in world space seen
from the front) are kept and the others, back faces, dropped.

The numba kernel is a scanline rasterizer: for each triangle (but those spanning fewer than
``SMALL_SPAN`` pixel columns, whose few candidate pixels are tested directly), rows from the
first pixel centre at or below its top vertex to the last above its bottom vertex; on each row
each edge bounds the span from the left (dy < 0) or the right (dy > 0) at the first column
where its edge function changes sign, ceil(n / d) of integers (the edge function times 256²),
walked from row to row with Bresenham's error term (Wylie et al. 1967; Bresenham 1965): two
integer divisions per edge and triangle, none per row, no rounding, so the span is exactly the
covered pixels (it replaced a float crossing corrected by exact edge tests, and took the scan
of 2k and 20k triangles at 1024² on one thread from 1.6 to 1.2 and 3.6 to 2.4 ms). Along a
span the depth key (affine in screen space) is interpolated incrementally and tested against
the z-buffer (smaller is nearer; of equal depths the first triangle stays). Rows are cut into
bands, each written by one thread only.

Threads: the heavy kernels (scan conversion; the per-fragment passes, :func:`fragment_kernel`
and the fused kernels; the Gouraud / flat image pass; the Gouraud / flat points; resolving and
interpolating fragments; the first light's image pass) are serial numba functions of a range of
rows (or points) that release the GIL, run over bands by :func:`in_bands` on numba's thread
count: not ``parallel=True``, since numba's parallel lowering (outlining the ``prange`` body
into a gufunc and compiling that) took two thirds of their compile time, which a first
``brdfviz raster`` paid in full, and their serial bodies run as fast. The per-fragment passes
were ``prange`` loops until their serial bodies were made as fast: those had run 1.4-2.1x
slower, for two causes that numba's gufunc does not have. Their inlined row functions take
arrays, and numba's reference counting of them left an incref / decref pair in the row loops
that its pruning pass removes only after LLVM's vectorizer has run (so the loops ran scalar):
they are compiled without reference counting (``_nrt=False``), and take their scratch from the
caller. And LLVM assumed their array arguments might overlap:
:class:`~brdfviz.kernels.brdf.NoAliasCompiler` tells it they do not, as numba tells it for a
gufunc. The first fused frame of a 1024² image, every kernel cold, now takes 15 s against
25-27 s, the first fragment pass 3.6 against 6.3 s, and both run at least as fast (issue #13).
A small image's first frame of
each strategy (a one-off ``brdfviz raster``, 256²) runs none of these kernels but their numpy
twins (:mod:`brdfviz.raster.twins`: the same outputs bit for bit), so it neither compiles nor
loads them, nor imports numba. The light passes (vertices, setup, counting pixels,
scatter) run on the calling thread, since on a shared machine every parallel region can cost
a scheduling delay of its own. :class:`brdfviz.raster.RasterScene` renders images of fewer
than ``PARALLEL_PIXELS`` (:mod:`brdfviz.raster.twins`) pixels on one thread.

After rasterization, :func:`resolve_kernel` turns each covered pixel into a fragment: the
perspective-correct barycentric coordinates b_k = λ_k w_k / Σ λ_m w_m with w = 1/W (λ the
screen-space barycentrics from the edge functions; Heckbert & Moreton 1991), mapped back
through a clipped triangle's vertex barycentrics to the original face.

References
----------
Bresenham, J. E. (1965). Algorithm for computer control of a digital plotter. IBM Systems
Journal 4(1), 25-30 (the error term of an incremental line walk).
Wylie, C., Romney, G. W., Evans, D. C. & Erdahl, A. (1967). Half-tone Perspective Drawings by
Computer. AFIPS FJCC '67, 49-58 (scanline conversion with edge walking).
Pineda, J. (1988). A Parallel Algorithm for Polygon Rasterization. SIGGRAPH '88, 17-20.
Heckbert, P. & Moreton, H. (1991). Interpolation for Polygon Texture Mapping and Shading.
State of the Art in Computer Graphics, Springer, 101-111.
Microsoft. Direct3D 11 rasterization rules ("top-left rule").
"""

import hashlib
import math
import pathlib
from functools import partial

import numpy as np
from numba import get_num_threads, njit

from ..kernels import brdf as kb
from ..kernels.brdf import (
    COOK_TORRANCE,
    LAMBERT,
    OREN_NAYAR,
    PHONG,
    WARD,
    NoAliasCompiler,
    clamped_pow,
    cook_torrance_row,
    lambert_row,
    oren_nayar_row,
    phong_cosine,
    phong_put,
    principled_row,
    ward_row,
)
from ..kernels.lights import (
    DIRECTIONAL,
    SPOT,
    TINY,
    duff_frame,
    frame,
    irradiance,
    lights_into,
    local,
    spot_profile,
    tangent_frame,
    toward,
)
from . import twins
from .twins import SMALL_SPAN, SUBPIXEL, _covers_numpy, _edge_np, setup_numpy

#: digest of brdfviz/kernels/lights.py, whose functions are inlined here (numba's cache
#: watches this file only; see that module)
LIGHTS_DIGEST = "288199ec0f410d2f"

jit = partial(njit, cache=True, nogil=True, error_model="numpy")


def in_bands(kernel, n, *args, tasks=None):
    """Run ``kernel(lo, hi, *args)`` over range(n) in bands on ``numba.get_num_threads()``
    threads (:func:`brdfviz.kernels.brdf.in_bands`: one thread runs the kernel once over all
    of range(n)). ``kernel`` is a numba function compiled with ``nogil=True``; the bands must
    write disjoint parts of the outputs. An exception of a band is raised here."""
    kb.in_bands(kernel, n, *args, threads=get_num_threads(), tasks=tasks)


@jit(inline="always")
def _edge(xa, ya, xb, yb, px, py):
    return (xb - xa) * (py - ya) - (yb - ya) * (px - xa)


@jit(inline="always")
def on_grid(v):
    """Whether screen coordinate v is a multiple of 1/SUBPIXEL within 2**16 px of 0, as
    :func:`brdfviz.raster.transform.prepare_triangles` snaps and clips them: then the edge
    functions are exact, in float64 and in int64 (the module docstring)."""
    return abs(v) < 65536.0 and v * SUBPIXEL == math.floor(v * SUBPIXEL)


@jit(inline="always")
def _covers(e, dx, dy):
    """The top-left rule on one edge: strictly inside, or on a top or left edge."""
    return e > 0.0 or (e == 0.0 and (dy < 0.0 or (dy == 0.0 and dx > 0.0)))


@jit
def setup_kernel(sx, sy, depth, width, height, cull, ox, oy, oz, bounds, plane):
    """Per triangle: orientation (ox, oy, oz: vertices wound with positive area), culling, the
    pixel rows and columns it may cover (bounds: row0, row1, col0, col1; row0 > row1 = not
    drawn) and the depth plane (z at vertex 0, dz/dx, dz/dy). Returns the number of drawn
    triangles with a vertex off the scan's grid (:func:`on_grid`)."""
    off = 0
    for t in range(sx.shape[0]):
        x0, x1, x2 = sx[t, 0], sx[t, 1], sx[t, 2]
        y0, y1, y2 = sy[t, 0], sy[t, 1], sy[t, 2]
        z0, z1, z2 = depth[t, 0], depth[t, 1], depth[t, 2]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        bounds[t, 0], bounds[t, 1] = 1, 0
        if area == 0.0 or (cull and area > 0.0):
            continue
        if area < 0.0:                                   # wind with positive area
            x1, x2, y1, y2, z1, z2 = x2, x1, y2, y1, z2, z1
            area = -area
        off += not (on_grid(x0) and on_grid(x1) and on_grid(x2) and on_grid(y0)
                    and on_grid(y1) and on_grid(y2))
        ox[t, 0], ox[t, 1], ox[t, 2] = x0, x1, x2
        oy[t, 0], oy[t, 1], oy[t, 2] = y0, y1, y2
        oz[t, 0], oz[t, 1], oz[t, 2] = z0, z1, z2
        ymin, ymax = min(y0, y1, y2), max(y0, y1, y2)
        xmin, xmax = min(x0, x1, x2), max(x0, x1, x2)
        bounds[t, 0] = max(0, int(math.ceil(ymin - 0.5)))
        bounds[t, 1] = min(height - 1, int(math.ceil(ymax - 0.5)) - 1)
        bounds[t, 2] = max(0, int(math.ceil(xmin - 0.5)))
        bounds[t, 3] = min(width - 1, int(math.floor(xmax - 0.5)))
        plane[t, 0] = z0
        plane[t, 1] = ((z1 - z0) * (y2 - y0) - (z2 - z0) * (y1 - y0)) / area
        plane[t, 2] = ((x1 - x0) * (z2 - z0) - (x2 - x0) * (z1 - z0)) / area
    return off


@jit
def _ceil_div(n, d):
    """ceil(n / d) of int64 n and d > 0, exactly."""
    return -((-n) // d)


@jit
def _edge_walk(xa, ya, xb, yb, r0):
    """The edge a -> b's bound on the spans of rows r0, r0 + 1, ..., in integers (the
    vertices times SUBPIXEL: exact): (side, q, r, sq, sr, d). A left edge (dy < 0) covers
    columns j >= q, a right edge (dy > 0) columns j <= q - 1; per row q steps by sq, or by
    sq - 1 when the remainder r (0 <= r < d) reaches d (:func:`_walk_step`, Bresenham's
    error term). side 0: a horizontal edge, which keeps a row or empties it. This and the
    helpers below are not inlined by numba (``inline="always"`` took the scan kernel's
    compile from 2.3 to 4.0 s) but by LLVM, which runs them as fast."""
    X, Y = np.int64(xa * SUBPIXEL), np.int64(ya * SUBPIXEL)
    dx, dy = np.int64(xb * SUBPIXEL) - X, np.int64(yb * SUBPIXEL) - Y
    if dy == 0:
        return 0, np.int64(0), np.int64(0), np.int64(0), np.int64(0), np.int64(1)
    # the edge function at pixel centre (j + 1/2, i + 1/2), times SUBPIXEL**2:
    # E = dx (S i + S/2 - Y) - dy (S j + S/2 - X) = A(i) - S dy j
    half = SUBPIXEL // 2
    side = -1 if dy < 0 else 1
    d = side * SUBPIXEL * dy
    n = side * (dx * (SUBPIXEL * r0 + half - Y) - dy * (half - X))
    step = side * SUBPIXEL * dx
    q = _ceil_div(n, d)
    sq = _ceil_div(step, d)
    return side, q, q * d - n, sq, sq * d - step, d


@jit
def _walk_step(q, r, sq, sr, d):
    """The next row's (q, r) of :func:`_edge_walk`: q = ceil(n / d) as n grows by a
    constant, with r = q d - n."""
    r += sr
    if r >= d:
        return q + sq - 1, r - d
    return q + sq, r


@jit
def _bound(side, q, xa, ya, xb, yb, yc, lo, hi):
    """The span [lo, hi] narrowed by an edge of :func:`_edge_walk` at row centre yc."""
    if side < 0:
        return max(lo, q), hi
    if side > 0:
        return lo, min(hi, q - 1)
    if not _covers((xb - xa) * (yc - ya), xb - xa, 0.0):
        return lo, lo - 1
    return lo, hi


@jit(inline="always")
def _raster_triangle(t, r0, r1, ox, oy, bounds, plane, zbuf, ibuf, counts, count, drawn):
    c0, c1 = bounds[t, 2], bounds[t, 3]
    if c0 > c1:
        return
    xv0, xv1, xv2 = ox[t, 0], ox[t, 1], ox[t, 2]
    yv0, yv1, yv2 = oy[t, 0], oy[t, 1], oy[t, 2]
    za, dzdx, dzdy = plane[t, 0], plane[t, 1], plane[t, 2]
    if c1 - c0 < SMALL_SPAN:
        # a narrow triangle: each candidate pixel tested with the same exact edge rule
        # (cheaper than setting up the edge walk for a span of a pixel or two)
        for i in range(r0, r1 + 1):
            yc = i + 0.5
            drawn[i, 0], drawn[i, 1] = min(drawn[i, 0], c0), max(drawn[i, 1], c1 + 1)
            for j in range(c0, c1 + 1):
                xc = j + 0.5
                if (_covers(_edge(xv0, yv0, xv1, yv1, xc, yc), xv1 - xv0, yv1 - yv0)
                        and _covers(_edge(xv1, yv1, xv2, yv2, xc, yc), xv2 - xv1, yv2 - yv1)
                        and _covers(_edge(xv2, yv2, xv0, yv0, xc, yc), xv0 - xv2,
                                    yv0 - yv2)):
                    if count:
                        counts[i, j] += 1
                    z = za + dzdx * (xc - xv0) + dzdy * (yc - yv0)
                    if z < zbuf[i, j]:
                        zbuf[i, j] = z
                        ibuf[i, j] = t
        return
    # the three edges a -> b, walked in exact integers row by row
    s0, q0, m0, sq0, sr0, d0 = _edge_walk(xv0, yv0, xv1, yv1, r0)
    s1, q1, m1, sq1, sr1, d1 = _edge_walk(xv1, yv1, xv2, yv2, r0)
    s2, q2, m2, sq2, sr2, d2 = _edge_walk(xv2, yv2, xv0, yv0, r0)
    for i in range(r0, r1 + 1):
        yc = i + 0.5
        lo, hi = _bound(s0, q0, xv0, yv0, xv1, yv1, yc, c0, c1)
        lo, hi = _bound(s1, q1, xv1, yv1, xv2, yv2, yc, lo, hi)
        lo, hi = _bound(s2, q2, xv2, yv2, xv0, yv0, yc, lo, hi)
        q0, m0 = _walk_step(q0, m0, sq0, sr0, d0)
        q1, m1 = _walk_step(q1, m1, sq1, sr1, d1)
        q2, m2 = _walk_step(q2, m2, sq2, sr2, d2)
        if lo > hi:
            continue
        drawn[i, 0], drawn[i, 1] = min(drawn[i, 0], lo), max(drawn[i, 1], hi + 1)
        z = za + dzdx * (lo + 0.5 - xv0) + dzdy * (yc - yv0)
        for j in range(lo, hi + 1):          # the span
            if count:
                counts[i, j] += 1
            if z < zbuf[i, j]:
                zbuf[i, j] = z
                ibuf[i, j] = t
            z += dzdx


@jit(inline="always")
def _raster_band(band, n_bands, ox, oy, bounds, plane, zbuf, ibuf, counts, drawn):
    height, width = zbuf.shape
    count = counts.shape[0] > 0
    b0 = band * height // n_bands
    b1 = (band + 1) * height // n_bands - 1
    for i in range(b0, b1 + 1):                 # clear the band's rows where they were drawn
        for j in range(max(drawn[i, 0], 0), min(drawn[i, 1], width)):
            zbuf[i, j] = np.inf
            ibuf[i, j] = -1
        drawn[i, 0], drawn[i, 1] = width, 0
        if count:
            for j in range(width):
                counts[i, j] = 0
    for t in range(ox.shape[0]):
        r0, r1 = max(bounds[t, 0], b0), min(bounds[t, 1], b1)
        if r0 <= r1:
            _raster_triangle(t, r0, r1, ox, oy, bounds, plane, zbuf, ibuf, counts, count, drawn)


@jit
def _raster_bands(lo, hi, ox, oy, bounds, plane, zbuf, ibuf, counts, drawn, n_bands):
    for band in range(lo, hi):
        _raster_band(band, n_bands, ox, oy, bounds, plane, zbuf, ibuf, counts, drawn)


def raster_kernel(ox, oy, bounds, plane, zbuf, ibuf, counts, n_bands, drawn=None):
    """Scan-convert every triangle into the z-buffer ``zbuf`` (H, W) float64 (inf = empty)
    and the triangle buffer ``ibuf`` (H, W) int32 (-1 = empty); ``counts`` (H, W) int64, if
    not empty (0, 0), counts the triangles covering each pixel (depth test or not).

    ``drawn`` (H, 2) int64, the row ranges: outside columns drawn[i, 0] <= j < drawn[i, 1] row i
    of the buffers is empty. Only inside them are the buffers cleared first (None: all of
    them, :func:`brdfviz.raster.twins.all_rows`), and they are set to the columns this scan
    draws in (lo >= hi: none), which the next scan into the same buffers then clears. For a
    sphere that covers a third of the image that is a third of the 12 MB that a 1024² frame
    cleared (0.3-0.7 ms), and the fused kernels shade within them only. ``n_bands`` bands of
    rows, each a task of :func:`in_bands`."""
    drawn = twins.all_rows(*zbuf.shape) if drawn is None else drawn
    in_bands(_raster_bands, n_bands, ox, oy, bounds, plane, zbuf, ibuf, counts, drawn, n_bands,
             tasks=n_bands)


# -- fragments: perspective-correct barycentrics in the original face -----------------------

@jit(inline="always")
def _weights(i, j, t, sx, sy, inv_w):
    """(w0, w1, w2): the edge functions of pixel (i, j)'s centre opposite each vertex of
    screen triangle t, times that vertex's inv_w = 1/W; divided by their sum they are the
    perspective-correct barycentrics (Heckbert & Moreton 1991)."""
    px, py = j + 0.5, i + 0.5
    x0, x1, x2 = sx[t, 0], sx[t, 1], sx[t, 2]
    y0, y1, y2 = sy[t, 0], sy[t, 1], sy[t, 2]
    return (_edge(x1, y1, x2, y2, px, py) * inv_w[t, 0],
            _edge(x2, y2, x0, y0, px, py) * inv_w[t, 1],
            _edge(x0, y0, x1, y1, px, py) * inv_w[t, 2])


@jit(inline="always")
def _in_face(t, b0, b1, b2, n_faces, bary, clipped_face):
    """(face, b0, b1, b2): barycentrics in rasterized triangle t mapped to its original face —
    t itself below ``n_faces``, else a clipped triangle, through its vertices' barycentrics
    ``bary`` (C, 3, 3) in face ``clipped_face`` (C,)."""
    if t >= n_faces:
        c = t - n_faces
        return (clipped_face[c],
                b0 * bary[c, 0, 0] + b1 * bary[c, 1, 0] + b2 * bary[c, 2, 0],
                b0 * bary[c, 0, 1] + b1 * bary[c, 1, 1] + b2 * bary[c, 2, 1],
                b0 * bary[c, 0, 2] + b1 * bary[c, 1, 2] + b2 * bary[c, 2, 2])
    return t, b0, b1, b2


@jit(inline="always")
def _resolved(i, j, t, sx, sy, inv_w, n_faces, bary, clipped_face):
    """(face, b0, b1, b2) of pixel (i, j) drawn by triangle t: the original face and the
    perspective-correct barycentrics in it."""
    w0, w1, w2 = _weights(i, j, t, sx, sy, inv_w)
    s = w0 + w1 + w2
    return _in_face(t, w0 / s, w1 / s, w2 / s, n_faces, bary, clipped_face)


@jit
def _resolve_rows(lo, hi, pixels, tri, sx, sy, inv_w, n_faces, bary, clipped_face, width,
                  out_face, out):
    for f in range(lo, hi):
        p = pixels[f]
        out_face[f], out[f, 0], out[f, 1], out[f, 2] = _resolved(
            p // width, p % width, tri[f], sx, sy, inv_w, n_faces, bary, clipped_face)


def resolve_kernel(pixels, tri, sx, sy, inv_w, n_faces, bary, clipped_face, width, out_face, out):
    """The original face (``out_face``) and the perspective-correct barycentrics in it
    (``out``, (F, 3)) of the fragments at flat pixel indices ``pixels`` covered by the
    rasterized triangles ``tri`` (:func:`_resolved`)."""
    in_bands(_resolve_rows, pixels.shape[0], pixels, tri, sx, sy, inv_w, n_faces, bary,
             clipped_face, width, out_face, out)


def rasterize_triangles(tris, width, height, *, cull=True, counts=False, bands=None,
                        buffers=None, alloc=None, backend="numba"):
    """Run setup and the scanline kernel on prepared triangles.

    Parameters
    ----------
    tris : dict
        From :func:`brdfviz.raster.transform.prepare_triangles` (``sx, sy, depth`` (T, 3)).
    width, height : int
    cull : bool, optional
        Drop back faces (default).
    counts : bool, optional
        Also return the number of triangles covering each pixel.
    bands : int, optional
        Row bands processed in parallel (default 4 per numba thread).
    buffers : (zbuf, ibuf) or (zbuf, ibuf, drawn), optional
        Arrays of the right shape to reuse (they are overwritten and returned); with the row
        ranges ``drawn`` of the scan that last wrote them (:func:`raster_kernel`), which are
        updated, only the columns drawn then are cleared.
    alloc : callable, optional
        ``alloc(name, shape, dtype)`` -> an uninitialized array for the per-triangle setup
        (e.g. one kept from frame to frame; default ``numpy.empty``).
    backend : {"numba", "numpy"}, optional
        The per-triangle setup by :func:`setup_kernel` (default) or its twin
        :func:`brdfviz.raster.twins.setup_numpy` (the same outputs), then the scan by
        :func:`raster_kernel`. The numpy scan as well is
        :func:`brdfviz.raster.twins.raster_numpy`, which a small first frame tries before
        this (:meth:`brdfviz.raster.RasterScene._raster`).

    Returns
    -------
    zbuf : numpy.ndarray (H, W) float64, inf where empty
    ibuf : numpy.ndarray (H, W) int32, the triangle drawn (-1 where empty)
    counts : numpy.ndarray (H, W) int64, only with ``counts=True``
    """
    ox, oy, bounds, plane, zbuf, ibuf, drawn = twins.set_up(
        tris, width, height, cull, buffers, alloc,
        setup_numpy if backend == "numpy" else setup_kernel)
    cnt = np.empty((height, width) if counts else (0, 0), dtype=np.int64)
    if bands is None:
        bands = kb.BANDS_PER_THREAD * get_num_threads()
    bands = max(1, min(int(bands), height))
    raster_kernel(ox, oy, bounds, plane, zbuf, ibuf, cnt, bands, drawn)
    return (zbuf, ibuf, cnt) if counts else (zbuf, ibuf)


@jit
def collect_kernel(ibuf, row_start, pixels, tri):
    """The covered pixels of ``ibuf`` (H, W) in row-major order: flat indices and triangles
    (``row_start`` (H + 1,) from :func:`covered_per_row`'s prefix sum)."""
    width = ibuf.shape[1]
    for i in range(ibuf.shape[0]):
        k = row_start[i]
        for j in range(width):
            if ibuf[i, j] >= 0:
                pixels[k] = i * width + j
                tri[k] = ibuf[i, j]
                k += 1


@jit
def covered_per_row(ibuf, out):
    for i in range(ibuf.shape[0]):
        c = 0
        for j in range(ibuf.shape[1]):
            c += ibuf[i, j] >= 0
        out[i + 1] = c


def covered_pixels(ibuf, alloc=None):
    """(flat pixel indices, triangle) of the covered pixels, row-major (numba); ``alloc`` as
    in :func:`rasterize_triangles`."""
    alloc = alloc or (lambda name, shape, dtype: np.empty(shape, dtype=dtype))
    start = np.zeros(ibuf.shape[0] + 1, dtype=np.int64)
    covered_per_row(ibuf, start)
    np.cumsum(start, out=start)
    pixels = alloc("pixels", (start[-1],), np.int64)
    tri = alloc("tri", (start[-1],), np.int64)
    collect_kernel(ibuf, start, pixels, tri)
    return pixels, tri


# -- the numpy reference --------------------------------------------------------------------

def rasterize_numpy(tris, width, height, *, cull=True):
    """Plain numpy reference of :func:`rasterize_triangles`: for each triangle, the edge
    functions of every pixel centre in its bounding box (Pineda 1988) with the top-left rule,
    and the depth from the plane through its vertices. Returns (zbuf, ibuf, counts)."""
    sx, sy, depth = tris["sx"], tris["sy"], tris["depth"]
    zbuf = np.full((height, width), np.inf)
    ibuf = np.full((height, width), -1, dtype=np.int64)
    counts = np.zeros((height, width), dtype=np.int64)
    for t in range(sx.shape[0]):
        x, y, z = sx[t].copy(), sy[t].copy(), depth[t].copy()
        area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
        if area == 0 or (cull and area > 0):
            continue
        if area < 0:
            x[[1, 2]], y[[1, 2]], z[[1, 2]] = x[[2, 1]], y[[2, 1]], z[[2, 1]]
            area = -area
        j0 = max(0, int(np.floor(x.min())) - 1)
        j1 = min(width, int(np.ceil(x.max())) + 1)
        i0 = max(0, int(np.floor(y.min())) - 1)
        i1 = min(height, int(np.ceil(y.max())) + 1)
        if j0 >= j1 or i0 >= i1:
            continue
        px, py = np.meshgrid(np.arange(j0, j1) + 0.5, np.arange(i0, i1) + 0.5)
        inside = np.ones(px.shape, dtype=bool)
        for k in range(3):
            a, b = k, (k + 1) % 3
            dx, dy = x[b] - x[a], y[b] - y[a]
            inside &= _covers_numpy(dx * (py - y[a]) - dy * (px - x[a]), dx, dy)
        dzdx = ((z[1] - z[0]) * (y[2] - y[0]) - (z[2] - z[0]) * (y[1] - y[0])) / area
        dzdy = ((x[1] - x[0]) * (z[2] - z[0]) - (x[2] - x[0]) * (z[1] - z[0])) / area
        zz = z[0] + dzdx * (px - x[0]) + dzdy * (py - y[0])
        win = inside & (zz < zbuf[i0:i1, j0:j1])
        counts[i0:i1, j0:j1] += inside
        zbuf[i0:i1, j0:j1][win] = zz[win]
        ibuf[i0:i1, j0:j1][win] = t
    return zbuf, ibuf, counts


def resolve(pixels, tri, tris, width):
    """(faces (F,), barycentrics (F, 3)) of fragments (numba; see :func:`resolve_kernel`)."""
    out = np.empty((len(pixels), 3))
    face = np.empty(len(pixels), dtype=np.int64)
    resolve_kernel(np.ascontiguousarray(pixels, dtype=np.int64),
                   np.ascontiguousarray(tri, dtype=np.int64), tris["sx"], tris["sy"], tris["inv_w"],
                   tris["n_faces"], tris["bary"], tris["clipped_face"], width, face, out)
    return face, out


def resolve_numpy(pixels, tri, tris, width):
    """numpy reference of :func:`resolve`: barycentrics (F, 3) only."""
    px, py = pixels % width + 0.5, pixels // width + 0.5
    x, y, inv_w = tris["sx"][tri], tris["sy"][tri], tris["inv_w"][tri]
    lam = np.stack([_edge_np(x[:, 1], y[:, 1], x[:, 2], y[:, 2], px, py),
                    _edge_np(x[:, 2], y[:, 2], x[:, 0], y[:, 0], px, py),
                    _edge_np(x[:, 0], y[:, 0], x[:, 1], y[:, 1], px, py)], axis=-1)
    w = lam * inv_w
    b = w / w.sum(axis=1, keepdims=True)
    clipped = tri >= tris["n_faces"]
    if clipped.any():
        b[clipped] = np.einsum("fk,fkm->fm", b[clipped], tris["bary"][tri[clipped] -
                                                                       tris["n_faces"]])
    return b


# -- the vertex stage (numpy reference: brdfviz.raster.transform, backend="numpy") ----------

@jit
def project_kernel(v, eye, right, up, forward, hx, hy, perspective, planes, width, height,
                   subpixel, h, code, sxy):
    """Per vertex: clip coordinates h (V, 4) = (X, Y, W, z_c)
    (:func:`brdfviz.raster.transform.clip_coords`, same arithmetic in the same order), the
    outcode ``code`` (bit p set when outside plane p of ``planes`` (P, 5), c·(h, 1) < 0), and
    where W > 0 the snapped screen position, depth key and inv_w (``sxy`` (V, 4))."""
    half_w, half_h = width / 2, height / 2
    for i in range(v.shape[0]):
        dx, dy, dz = v[i, 0] - eye[0], v[i, 1] - eye[1], v[i, 2] - eye[2]
        xc = dx * right[0] + dy * right[1] + dz * right[2]
        yc = dx * up[0] + dy * up[1] + dz * up[2]
        zc = dx * forward[0] + dy * forward[1] + dz * forward[2]
        X, Y, W = xc / hx, yc / hy, (zc if perspective else 1.0)
        h[i, 0], h[i, 1], h[i, 2], h[i, 3] = X, Y, W, zc
        c = 0
        for p in range(planes.shape[0]):
            d = X * planes[p, 0] + Y * planes[p, 1] + W * planes[p, 2] + zc * planes[p, 3] \
                + planes[p, 4]
            if d < 0.0:
                c |= 1 << p
        code[i] = c
        if W > 0.0:
            qq = 1.0 / W
            sxy[i, 0] = math.floor((X * qq + 1.0) * half_w * subpixel + 0.5) / subpixel
            sxy[i, 1] = math.floor((1.0 - Y * qq) * half_h * subpixel + 0.5) / subpixel
            sxy[i, 2] = -qq if perspective else zc
            sxy[i, 3] = qq
        else:
            sxy[i, 0], sxy[i, 1], sxy[i, 2], sxy[i, 3] = 0.0, 0.0, 0.0, 1.0


@jit
def classify_kernel(code, sxy, faces, clip_mask, sx, sy, depth, inv_w, status):
    """Per face, from its vertices' outcodes: 0 = all outside one plane (dropped), 1 = inside
    every clip plane (screen coordinates gathered), 2 = crosses a clip plane (bits
    ``clip_mask``; to be clipped). Faces not 1 get zero coordinates (zero area)."""
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        st = 1
        if code[a] & code[b] & code[c]:
            st = 0
        elif (code[a] | code[b] | code[c]) & clip_mask:
            st = 2
        status[f] = st
        for k in range(3):
            if st == 1:
                i = faces[f, k]
                sx[f, k], sy[f, k] = sxy[i, 0], sxy[i, 1]
                depth[f, k], inv_w[f, k] = sxy[i, 2], sxy[i, 3]
            else:
                sx[f, k], sy[f, k], depth[f, k], inv_w[f, k] = 0.0, 0.0, 0.0, 1.0


# -- fragments: interpolation, view direction and local frame in one pass -------------------

@jit(inline="always")
def _face_normal(vertices, a, b, c):
    """(b - a) x (c - a), unnormalized, of the face with vertex indices a, b, c."""
    ux, uy, uz = (vertices[b, 0] - vertices[a, 0], vertices[b, 1] - vertices[a, 1],
                  vertices[b, 2] - vertices[a, 2])
    vx, vy, vz = (vertices[c, 0] - vertices[a, 0], vertices[c, 1] - vertices[a, 1],
                  vertices[c, 2] - vertices[a, 2])
    return uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx


@jit(inline="always")
def _directions(f, px, py, pz, nx, ny, nz, eye, back, up, perspective, table, intensity, out_wo,
                out_wi, out_e):
    """Point f at p with unit normal n: wo (toward ``eye``, or ``back`` for an orthographic
    camera) in the tangent frame :func:`brdfviz.kernels.lights.frame` (``out_wo[f]``), and
    every light of ``table`` there (:func:`brdfviz.kernels.lights.lights_into`: wi in that
    frame, ``out_wi[:, f]``, and the irradiance of the lights that are not directional,
    ``out_e[:, f]``)."""
    if perspective:
        vx, vy, vz = eye[0] - px, eye[1] - py, eye[2] - pz
        inv = 1.0 / math.sqrt(vx * vx + vy * vy + vz * vz)
        vx, vy, vz = vx * inv, vy * inv, vz * inv
    else:
        vx, vy, vz = back[0], back[1], back[2]
    sx, sy, sz, tx, ty, tz = frame(nx, ny, nz, up)
    out_wo[f, 0], out_wo[f, 1], out_wo[f, 2] = local(vx, vy, vz, sx, sy, sz, tx, ty, tz,
                                                     nx, ny, nz)
    lights_into(f, px, py, pz, sx, sy, sz, tx, ty, tz, nx, ny, nz, table, intensity, out_wi,
                out_e)


@jit(inline="always")
def _point_and_normal(i, j, t, sx, sy, inv_w, n_faces, bary, clipped_face, faces, vertices,
                      normals):
    """(p, m, |m|²) of pixel (i, j) drawn by triangle t: the point and the normal m
    interpolated with the perspective-correct barycentrics in the original face (the face
    normal where the interpolated one vanishes), m not yet normalized."""
    w0, w1, w2 = _weights(i, j, t, sx, sy, inv_w)
    inv_s = 1.0 / (w0 + w1 + w2)      # one division (:func:`_resolved` divides thrice)
    fc, b0, b1, b2 = _in_face(t, w0 * inv_s, w1 * inv_s, w2 * inv_s, n_faces, bary, clipped_face)
    i0, i1, i2 = faces[fc, 0], faces[fc, 1], faces[fc, 2]
    px = b0 * vertices[i0, 0] + b1 * vertices[i1, 0] + b2 * vertices[i2, 0]
    py = b0 * vertices[i0, 1] + b1 * vertices[i1, 1] + b2 * vertices[i2, 1]
    pz = b0 * vertices[i0, 2] + b1 * vertices[i1, 2] + b2 * vertices[i2, 2]
    mx = b0 * normals[i0, 0] + b1 * normals[i1, 0] + b2 * normals[i2, 0]
    my = b0 * normals[i0, 1] + b1 * normals[i1, 1] + b2 * normals[i2, 1]
    mz = b0 * normals[i0, 2] + b1 * normals[i1, 2] + b2 * normals[i2, 2]
    l2 = mx * mx + my * my + mz * mz
    if not l2 >= 1e-24:
        mx, my, mz = _face_normal(vertices, i0, i1, i2)
        l2 = mx * mx + my * my + mz * mz
    return px, py, pz, mx, my, mz, l2


@jit(inline="always")
def _fragment(f, i, j, t, sx, sy, inv_w, n_faces, bary, clipped_face, faces, vertices, normals,
              eye, back, up, perspective, table, intensity, out_wo, out_wi, out_e):
    """Fragment f: pixel (i, j) drawn by triangle t (see :func:`fragment_kernel`)."""
    px_, py_, pz_, mx, my, mz, l2 = _point_and_normal(i, j, t, sx, sy, inv_w, n_faces, bary,
                                                      clipped_face, faces, vertices, normals)
    inv = 1.0 / math.sqrt(l2)
    nx, ny, nz = mx * inv, my * inv, mz * inv
    _directions(f, px_, py_, pz_, nx, ny, nz, eye, back, up, perspective, table, intensity,
                out_wo, out_wi, out_e)


@jit(inline="always")
def _fragment_row(i, ibuf, row_start, sx, sy, inv_w, n_faces, bary, clipped_face, faces,
                  vertices, normals, eye, back, up, perspective, table, intensity, pixels, tri,
                  out_wo, out_wi, out_e):
    """The covered pixels of row i and their fragments (:func:`fragment_kernel`)."""
    width = ibuf.shape[1]
    f = row_start[i]
    for j in range(width):
        if ibuf[i, j] >= 0:
            pixels[f] = i * width + j
            tri[f] = ibuf[i, j]
            _fragment(f, i, j, tri[f], sx, sy, inv_w, n_faces, bary, clipped_face, faces,
                      vertices, normals, eye, back, up, perspective, table, intensity, out_wo,
                      out_wi, out_e)
            f += 1


@jit(_nrt=False, pipeline_class=NoAliasCompiler)
def _fragment_rows(lo, hi, ibuf, row_start, sx, sy, inv_w, n_faces, bary, clipped_face, faces,
                   vertices, normals, eye, back, up, perspective, table, intensity, pixels,
                   tri, out_wo, out_wi, out_e):
    for i in range(lo, hi):
        _fragment_row(i, ibuf, row_start, sx, sy, inv_w, n_faces, bary, clipped_face, faces,
                      vertices, normals, eye, back, up, perspective, table, intensity, pixels,
                      tri, out_wo, out_wi, out_e)


def fragment_kernel(ibuf, row_start, sx, sy, inv_w, n_faces, bary, clipped_face, faces, vertices,
                    normals, eye, back, up, perspective, table, intensity, pixels, tri, out_wo,
                    out_wi, out_e):
    """The covered pixels of the triangle buffer ``ibuf`` (H, W) in row-major order (flat
    indices ``pixels``, triangles ``tri``; ``row_start`` (H + 1,) from
    :func:`covered_per_row`'s prefix sum, as :func:`collect_kernel`) and their fragments: the
    perspective-correct barycentrics (as :func:`resolve_kernel`), the interpolated point and
    renormalized normal (the face normal where the interpolated one vanishes), wo (toward
    ``eye``, or ``back`` = -forward for an orthographic camera) in the tangent frame
    :func:`brdfviz.kernels.lights.frame` (``out_wo`` (F, 3)), and every light of ``table``
    (:meth:`brdfviz.shading.ShadingPlan.light_table`) there: wi in that frame (``out_wi``
    (K, F, 3)) and the irradiance of the point and spot lights (``out_e`` (K, F, C)). Buffers
    of fewer than :data:`PARALLEL_PIXELS` pixels on the calling thread, larger ones in bands
    of rows on numba's thread count (:func:`in_bands`; one compiled function either way)."""
    threads = 1 if ibuf.size < twins.PARALLEL_PIXELS else get_num_threads()
    kb.in_bands(_fragment_rows, ibuf.shape[0], ibuf, row_start, sx, sy, inv_w, n_faces, bary,
                clipped_face, faces, vertices, normals, eye, back, up, perspective, table,
                intensity, pixels, tri, out_wo, out_wi, out_e, threads=threads)


@jit
def scatter_kernel(image, pixels, values):
    """image[pixels[f]] = values[f] (float64 to the image's float32)."""
    for f in range(pixels.shape[0]):
        for c in range(values.shape[1]):
            image[pixels[f], c] = values[f, c]


@jit
def add_scatter_kernel(image, pixels, fc, e, base):
    """image[pixels[f]] = (image[pixels[f]] if ``base`` is empty (0,) else base) + fc[f] e[f]
    for (F, C) fc and e (F, C) or one (1, C) row for all; float32 image (H W, C)."""
    step = 0 if e.shape[0] == 1 else 1
    first = base.shape[0] > 0
    for f in range(pixels.shape[0]):
        r = f * step
        p = pixels[f]
        for c in range(fc.shape[1]):
            v = fc[f, c] * e[r, c]
            image[p, c] = (base[c] + v) if first else (image[p, c] + v)


@jit
def _first_light_rows(lo, hi, ibuf, drawn, row_start, fc, e, base, image):
    width, C = ibuf.shape[1], fc.shape[1]
    step = 0 if e.shape[0] == 1 else 1
    for i in range(lo, hi):
        f = row_start[i]
        a, b = row_range(drawn, i, width)
        zero_row(i, 0, a, width, C, image)
        zero_row(i, b, width, width, C, image)
        for j in range(a, b):
            p = np.uint64((i * width + j) * C)
            if ibuf[i, j] >= 0:
                r = f * step
                for c in range(C):
                    image[p + c] = base[c] + fc[f, c] * e[r, c]
                f += 1
            else:
                for c in range(C):
                    image[p + c] = 0.0


def first_light_image_kernel(ibuf, row_start, fc, e, base, image, drawn=None):
    """The whole image (H W, C) float32 in one pass over the triangle buffer ``ibuf``
    (H, W): base + fc[f] e[f] at the f-th covered pixel in row-major order (``row_start`` as
    :func:`fragment_kernel`; the same sum as :func:`add_scatter_kernel`'s first light), 0
    where no triangle is drawn (and outside the row ranges ``drawn``, as
    :func:`gouraud_image_kernel`). Rows in bands (:func:`in_bands`)."""
    drawn = twins.all_rows(*ibuf.shape) if drawn is None else drawn
    in_bands(_first_light_rows, ibuf.shape[0], ibuf, drawn, row_start, fc, e, base,
             flat_view(image))


@jit
def _interpolate_rows(lo, hi, values, faces, face, b, out):
    for f in range(lo, hi):
        i0, i1, i2 = faces[face[f], 0], faces[face[f], 1], faces[face[f], 2]
        for c in range(values.shape[1]):
            out[f, c] = b[f, 0] * values[i0, c] + b[f, 1] * values[i1, c] + b[f, 2] * values[i2, c]


def interpolate_kernel(values, faces, face, b, out):
    """out[f] = Σ_k b[f, k] values[faces[face[f], k]]: per-vertex values (V, C) at fragments."""
    in_bands(_interpolate_rows, face.shape[0], values, faces, face, b, out)


# -- Gouraud and flat: one pass over the triangle buffer writes the whole image --------------

@jit(inline="always")
def row_range(drawn, i, width):
    """Columns [a, b) of row i within the scan's row ranges ``drawn`` (:func:`raster_kernel`;
    a = b = width: none)."""
    a, b = max(drawn[i, 0], 0), min(drawn[i, 1], width)
    return (a, b) if a < b else (width, width)


@jit(inline="always")
def zero_row(i, lo, hi, width, C, image):
    """Columns lo..hi of image row i (of the image (H W C,), W = ``width``): 0."""
    for q in range((i * width + lo) * C, (i * width + hi) * C):
        image[np.uint64(q)] = 0.0


def flat_view(image):
    """The image (H W, C) as the (H W C,) view that the image passes write."""
    if not image.flags.c_contiguous:
        raise ValueError("the image must be C-contiguous")
    return image.reshape(-1)


@jit
def _gouraud_rows(lo, hi, ibuf, drawn, sx, sy, inv_w, n_faces, bary, clipped_face, faces,
                  colour, image):
    width, C = ibuf.shape[1], colour.shape[1]
    for i in range(lo, hi):
        a, b = row_range(drawn, i, width)
        zero_row(i, 0, a, width, C, image)
        zero_row(i, b, width, width, C, image)
        for j in range(a, b):
            p, t = np.uint64((i * width + j) * C), ibuf[i, j]
            if t < 0:
                for c in range(C):
                    image[p + c] = 0.0
                continue
            fc, b0, b1, b2 = _resolved(i, j, t, sx, sy, inv_w, n_faces, bary, clipped_face)
            i0, i1, i2 = faces[fc, 0], faces[fc, 1], faces[fc, 2]
            for c in range(C):
                image[p + c] = b0 * colour[i0, c] + b1 * colour[i1, c] + b2 * colour[i2, c]


def gouraud_image_kernel(ibuf, sx, sy, inv_w, n_faces, bary, clipped_face, faces, colour, image,
                         drawn=None):
    """The Gouraud image (H W, C) float32 from the triangle buffer ``ibuf`` (H, W): at each
    drawn pixel Σ_k b_k colour[faces[face, k]] (the per-vertex colours (V, C) interpolated with
    :func:`resolve_kernel`'s barycentrics, as :func:`interpolate_kernel`), 0 elsewhere, and
    outside the scan's row ranges ``drawn`` (:func:`raster_kernel`; None: every column) 0
    without a look at ``ibuf``. Rows in bands (:func:`in_bands`): resolve, interpolate and
    write in one pass."""
    drawn = twins.all_rows(*ibuf.shape) if drawn is None else drawn
    in_bands(_gouraud_rows, ibuf.shape[0], ibuf, drawn, sx, sy, inv_w, n_faces, bary,
             clipped_face, faces, colour, flat_view(image))


@jit
def _flat_rows(lo, hi, ibuf, drawn, n_faces, clipped_face, colour, image):
    width, C = ibuf.shape[1], colour.shape[1]
    for i in range(lo, hi):
        a, b = row_range(drawn, i, width)
        zero_row(i, 0, a, width, C, image)
        zero_row(i, b, width, width, C, image)
        for j in range(a, b):
            p, t = np.uint64((i * width + j) * C), ibuf[i, j]
            if t < 0:
                for c in range(C):
                    image[p + c] = 0.0
                continue
            fc = clipped_face[t - n_faces] if t >= n_faces else t
            for c in range(C):
                image[p + c] = colour[fc, c]


def flat_image_kernel(ibuf, n_faces, clipped_face, colour, image, drawn=None):
    """The flat image (H W, C) float32: the colour (F, C) of the original face of the triangle
    drawn at each pixel (``ibuf`` (H, W)), 0 where none is (and outside the row ranges
    ``drawn``, as :func:`gouraud_image_kernel`). Rows in bands (:func:`in_bands`)."""
    drawn = twins.all_rows(*ibuf.shape) if drawn is None else drawn
    in_bands(_flat_rows, ibuf.shape[0], ibuf, drawn, n_faces, clipped_face, colour,
             flat_view(image))


@jit
def _point_rows(lo, hi, vertices, normals, faces, eye, back, up, perspective, table, intensity,
                out_wo, out_wi, out_e, ok):
    by_face = faces.shape[0] > 0
    for f in range(lo, hi):
        if by_face:
            a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
            px = (vertices[a, 0] + vertices[b, 0] + vertices[c, 0]) / 3.0
            py = (vertices[a, 1] + vertices[b, 1] + vertices[c, 1]) / 3.0
            pz = (vertices[a, 2] + vertices[b, 2] + vertices[c, 2]) / 3.0
            mx, my, mz = _face_normal(vertices, a, b, c)
        else:
            px, py, pz = vertices[f, 0], vertices[f, 1], vertices[f, 2]
            mx, my, mz = normals[f, 0], normals[f, 1], normals[f, 2]
        l2 = mx * mx + my * my + mz * mz
        ok[f] = l2 > 0.0
        if l2 > 0.0:
            inv = 1.0 / math.sqrt(l2)
            nx, ny, nz = mx * inv, my * inv, mz * inv
        else:
            nx, ny, nz = 0.0, 0.0, 1.0
        _directions(f, px, py, pz, nx, ny, nz, eye, back, up, perspective, table, intensity,
                    out_wo, out_wi, out_e)


def point_kernel(vertices, normals, faces, eye, back, up, perspective, table, intensity, out_wo,
                 out_wi, out_e, ok):
    """Per point: the vertices with their normals (Gouraud; ``faces`` of shape (0, 3)) or
    the faces' centroids (a + b + c) / 3 with their normals (b - a) x (c - a) (flat): wo and
    the lights in the tangent frame of the unit normal (``out_wo``, ``out_wi``, ``out_e``) as
    :func:`fragment_kernel` does for fragments. ``ok`` is False where the normal vanishes
    (then n = (0, 0, 1)). Returns the number of those."""
    in_bands(_point_rows, faces.shape[0] if faces.shape[0] > 0 else vertices.shape[0],
             vertices, normals, faces, eye, back, up, perspective, table, intensity, out_wo,
             out_wi, out_e, ok)
    return int(ok.size - np.count_nonzero(ok))


# -- per pixel, fused: screen-space planes of the attributes -----------------------------------
# Over a triangle the edge functions are affine in the pixel centre, so each perspective-
# corrected attribute's numerator Σ_k E_k(p) w_k A_k and the denominator Σ_k E_k(p) w_k of the
# barycentrics (:func:`_weights`) are planes a + a_u u + a_v v in (u, v) = p - (x_0, y_0), and
# an attribute is their ratio (Heckbert & Moreton 1991, perspective-correct interpolation as a
# ratio of screen-space linear functions). The planes' origin o is vertex 0 clamped to the
# image: a clipped triangle's vertex 0 can lie thousands of pixels away, and from there the
# sums cancel (1e-12 relative where the floor of the tests recedes, against 1e-15 from o).
#: the columns of a triangle's row of planes: their origin o on screen, then (a, a_u, a_v) of the
#: denominator W and of the numerators of the point p and the normal m, then 1 where the
#: interpolated normal may vanish, else 0 (:func:`_may_vanish`)
_X0, _Y0, _W = 0, 1, 2
_MEND = 2 + 3 * 7
PLANE_COLUMNS = _MEND + 1


@jit(inline="always")
def _corner(t, k, col, n_faces, bary, clipped_face, faces, source):
    """Column ``col`` of a vertex attribute ``source`` (V, 3) at vertex k of rasterized
    triangle t: at a vertex of its face, or for a clipped triangle the face's attribute at
    that vertex's barycentrics (:func:`_in_face`'s map)."""
    if t < n_faces:
        return source[faces[t, k], col]
    c = t - n_faces
    fc = clipped_face[c]
    return (bary[c, k, 0] * source[faces[fc, 0], col] + bary[c, k, 1] * source[faces[fc, 1], col]
            + bary[c, k, 2] * source[faces[fc, 2], col])


@jit(inline="always")
def _corners(t, k, n_faces, bary, clipped_face, faces, source):
    """The three columns of ``source`` at vertex k of rasterized triangle t (:func:`_corner`)."""
    return (_corner(t, k, 0, n_faces, bary, clipped_face, faces, source),
            _corner(t, k, 1, n_faces, bary, clipped_face, faces, source),
            _corner(t, k, 2, n_faces, bary, clipped_face, faces, source))


@jit(inline="always")
def _may_vanish(ax, ay, az, bx, by, bz, cx, cy, cz):
    """False where the normal interpolated between corner normals a, b, c cannot fall below
    :func:`_point_and_normal`'s 1e-24 in squared length: they are pairwise at acute angles
    and each of squared length above 1e-22, since with convex weights β,
    |Σ β_k m_k|² >= Σ β_k² |m_k|² >= min |m_k|² / 3."""
    d01, d02, d12 = ax * bx + ay * by + az * bz, ax * cx + ay * cy + az * cz, \
        bx * cx + by * cy + bz * cz
    shortest = min(ax * ax + ay * ay + az * az, bx * bx + by * by + bz * bz,
                   cx * cx + cy * cy + cz * cz)
    return not (d01 > 0.0 and d02 > 0.0 and d12 > 0.0 and shortest > 1e-22)


@jit(inline="always")
def _put_plane(t, col, a0, a1, a2, c, u, v, out):
    """(Σ c_k a_k, Σ u_k a_k, Σ v_k a_k) into columns col.. of ``out[t]``."""
    out[t, col] = c[0] * a0 + c[1] * a1 + c[2] * a2
    out[t, col + 1] = u[0] * a0 + u[1] * a1 + u[2] * a2
    out[t, col + 2] = v[0] * a0 + v[1] * a1 + v[2] * a2


@jit
def _plane_rows(lo, hi, sx, sy, inv_w, n_faces, bary, clipped_face, faces, vertices, normals,
                bounds, width, height, out):
    for t in range(lo, hi):
        if bounds[t, 0] > bounds[t, 1] or bounds[t, 2] > bounds[t, 3]:
            for col in range(PLANE_COLUMNS):    # not drawn (culled, outside, no area)
                out[t, col] = 0.0
            continue
        x0, x1, x2 = sx[t, 0], sx[t, 1], sx[t, 2]
        y0, y1, y2 = sy[t, 0], sy[t, 1], sy[t, 2]
        q0, q1, q2 = inv_w[t, 0], inv_w[t, 1], inv_w[t, 2]
        ox, oy = min(max(x0, 0.0), width), min(max(y0, 0.0), height)   # on the grid: exact E
        c = (_edge(x1, y1, x2, y2, ox, oy) * q0, _edge(x2, y2, x0, y0, ox, oy) * q1,
             _edge(x0, y0, x1, y1, ox, oy) * q2)                       # E_k(o) w_k
        u = ((y1 - y2) * q0, (y2 - y0) * q1, (y0 - y1) * q2)           # ∂(E_k w_k)/∂u
        v = ((x2 - x1) * q0, (x0 - x2) * q1, (x1 - x0) * q2)           # ∂(E_k w_k)/∂v
        out[t, _X0], out[t, _Y0] = ox, oy
        _put_plane(t, _W, 1.0, 1.0, 1.0, c, u, v, out)
        for k, source in enumerate((vertices, normals)):
            ax, ay, az = _corners(t, 0, n_faces, bary, clipped_face, faces, source)
            bx, by, bz = _corners(t, 1, n_faces, bary, clipped_face, faces, source)
            cx, cy, cz = _corners(t, 2, n_faces, bary, clipped_face, faces, source)
            col = _W + 3 + 9 * k
            _put_plane(t, col, ax, bx, cx, c, u, v, out)
            _put_plane(t, col + 3, ay, by, cy, c, u, v, out)
            _put_plane(t, col + 6, az, bz, cz, c, u, v, out)
        out[t, _MEND] = 1.0 if _may_vanish(ax, ay, az, bx, by, bz, cx, cy, cz) else 0.0


def plane_kernel(sx, sy, inv_w, n_faces, bary, clipped_face, faces, vertices, normals, bounds,
                 width, height, out):
    """The screen-space planes (``out`` (T, :data:`PLANE_COLUMNS`)) of every rasterized
    triangle of :func:`brdfviz.raster.transform.prepare_triangles` for an image of ``width``
    x ``height`` pixels: their origin o (vertex 0 clamped to the image), then (a, a_u, a_v)
    of W = Σ_k E_k w_k and of Σ_k E_k w_k A_k for the point's and the vertex normal's three
    components A, so that at a pixel centre o + (u, v) an attribute is
    (a + a_u u + a_v v) / (a_W + a_W,u u + a_W,v v) — the perspective-correct interpolation
    of :func:`_point_and_normal`, regrouped (within 1e-14 of the attributes' scale, tested);
    last the mark of :func:`_may_vanish`. A triangle that the setup's ``bounds``
    (:func:`setup_kernel`) do not draw gets zeros. Fewer than
    :data:`brdfviz.kernels.brdf.PARALLEL_ROWS` triangles on the calling thread (a thread
    started for the call costs more than their planes)."""
    kb.in_bands(_plane_rows, sx.shape[0], sx, sy, inv_w, n_faces, bary, clipped_face, faces,
                vertices, normals, bounds, float(width), float(height), out)


# -- per pixel, fused: fragments, lights, BRDF and the image in one pass ----------------------
#: the digest of brdfviz/kernels/brdf.py, whose row functions the fused kernels inline: a
#: closure constant of each, so numba hashes it into the key of its cache
BRDF_DIGEST = hashlib.sha256(pathlib.Path(kb.__file__).read_bytes()).hexdigest()
#: columns of a row the fused kernel shades at a time: its scratch for them (~28 KB) fits a
#: core's L1 cache, where a whole row's (~170 KB at 1024 columns) did not; measured, it saved
#: about 3 % of the kernel's time (64 and 256 columns no more; issue #13)
FUSED_COLUMNS = 128
# the rows of the fused kernel's per-row scratch ``g`` (W columns each): point, normal (and
# its squared length before normalizing), the tangent frame, wo and wi in it, a light's
# angular factor and d² (which :func:`light_row` consumes; after it :func:`phong_lobes` puts
# the lobe's x and the lobe in those two rows)
_PX, _PY, _PZ, _NX, _NY, _NZ, _L2, _SX, _SY, _SZ, _TX, _TY, _TZ, _OX, _OY, _OZ, _IX, _IY, _IZ, \
    _S, _D2 = range(21)
SCRATCH_ROWS = 21


@jit(inline="always")
def _span_row(i, lo, hi, ibuf, planes, g, pix):
    """The point, the normal m (not normalized) and |m|² of the fragments of columns lo..hi of
    image row i into the scratch ``g`` from their triangles' planes (:func:`plane_kernel`),
    their columns into ``pix``; returns their number and whether a normal may have vanished
    there (:func:`_may_vanish`). Each run of pixels drawn by one triangle is a loop whose
    coefficients are uniform, so LLVM runs it on vector lanes."""
    n, j, mend = 0, lo, False
    while j < hi:
        t = ibuf[i, j]
        if t < 0:
            j += 1
            continue
        end = j + 1
        while end < hi and ibuf[i, end] == t:
            end += 1
        mend |= planes[t, _MEND] != 0.0
        v = i + 0.5 - planes[t, _Y0]
        x0 = planes[t, _X0]
        w, wu = planes[t, _W] + planes[t, _W + 2] * v, planes[t, _W + 1]
        c = _W + 3
        pa, pu = planes[t, c] + planes[t, c + 2] * v, planes[t, c + 1]
        qa, qu = planes[t, c + 3] + planes[t, c + 5] * v, planes[t, c + 4]
        ra, ru = planes[t, c + 6] + planes[t, c + 8] * v, planes[t, c + 7]
        ma, mu = planes[t, c + 9] + planes[t, c + 11] * v, planes[t, c + 10]
        na, nu = planes[t, c + 12] + planes[t, c + 14] * v, planes[t, c + 13]
        oa, ou = planes[t, c + 15] + planes[t, c + 17] * v, planes[t, c + 16]
        u0 = j + 0.5 - x0
        # an int32 count: AVX2 converts int32 lanes to float64, not int64 ones
        for k in range(np.int32(end - j)):
            u = u0 + k
            inv = 1.0 / (w + wu * u)
            f = np.uint64(n + k)    # unsigned: no test for a negative index per store
            mx, my, mz = (ma + mu * u) * inv, (na + nu * u) * inv, (oa + ou * u) * inv
            g[_PX, f], g[_PY, f], g[_PZ, f] = (pa + pu * u) * inv, (qa + qu * u) * inv, \
                (ra + ru * u) * inv
            g[_NX, f], g[_NY, f], g[_NZ, f] = mx, my, mz
            g[_L2, f] = mx * mx + my * my + mz * mz
            pix[f] = j + k
        n += end - j
        j = end
    return n, mend


@jit(inline="always")
def _frames(n, g, eye, back, up, perspective, isotropic):
    """The n fragments' unit normals, tangent frames (:func:`brdfviz.kernels.lights.frame`:
    Duff's for ``isotropic``, i.e. ``up`` = 0) and wo in them (toward ``eye``, or ``back``
    for an orthographic camera) into ``g``, from their points and normals."""
    for f in range(n):
        inv = 1.0 / math.sqrt(g[_L2, f])
        nx, ny, nz = g[_NX, f] * inv, g[_NY, f] * inv, g[_NZ, f] * inv
        if perspective:
            vx, vy, vz = eye[0] - g[_PX, f], eye[1] - g[_PY, f], eye[2] - g[_PZ, f]
            inv = 1.0 / math.sqrt(vx * vx + vy * vy + vz * vz)
            vx, vy, vz = vx * inv, vy * inv, vz * inv
        else:
            vx, vy, vz = back[0], back[1], back[2]
        if isotropic:
            ax, ay, az, bx, by, bz = duff_frame(nx, ny, nz)
        else:
            ax, ay, az, bx, by, bz = tangent_frame(nx, ny, nz, up)
        g[_OX, f], g[_OY, f], g[_OZ, f] = local(vx, vy, vz, ax, ay, az, bx, by, bz, nx, ny, nz)
        g[_NX, f], g[_NY, f], g[_NZ, f] = nx, ny, nz
        g[_SX, f], g[_SY, f], g[_SZ, f] = ax, ay, az
        g[_TX, f], g[_TY, f], g[_TZ, f] = bx, by, bz


@jit(inline="always")
def fragment_row(i, lo, hi, ibuf, planes, n_faces, clipped_face, faces, vertices, eye, back,
                 up, perspective, g, pix):
    """The fragments of columns lo..hi of image row i (as :func:`_fragment`, but interpolated
    through the planes of :func:`plane_kernel`) into the columns of the scratch ``g``
    (:data:`SCRATCH_ROWS`, at least hi - lo):
    point, unit normal, tangent frame and wo in it; their pixel columns into ``pix``. Returns
    their number. The loops after :func:`_span_row` (normals, view directions, frames) branch
    on uniform values only, so LLVM runs them on vector lanes; the normal that vanishes
    (the face normal instead, as :func:`_point_and_normal`) is mended in a scalar loop of its
    own. Inlined: called, as one compiled function for every BRDF, the fused frame ran no
    faster than the staged path (measured, issue #13)."""
    n, mend = _span_row(i, lo, hi, ibuf, planes, g, pix)
    if mend:
        for f in range(n):
            if not g[_L2, f] >= 1e-24:
                t = ibuf[i, pix[f]]
                fc = t if t < n_faces else clipped_face[t - n_faces]
                mx, my, mz = _face_normal(vertices, faces[fc, 0], faces[fc, 1], faces[fc, 2])
                g[_NX, f], g[_NY, f], g[_NZ, f] = mx, my, mz
                g[_L2, f] = mx * mx + my * my + mz * mz
    # the loop is written out for each camera and each frame so that it has no branch
    isotropic = up[0] == 0.0 and up[1] == 0.0 and up[2] == 0.0
    if perspective:
        if isotropic:
            _frames(n, g, eye, back, up, True, True)
        else:
            _frames(n, g, eye, back, up, True, False)
    elif isotropic:
        _frames(n, g, eye, back, up, False, True)
    else:
        _frames(n, g, eye, back, up, False, False)
    return n


@jit
def light_row(k, n, table, intensity, g, e):
    """Light k of ``table`` at the n fragments of the scratch ``g`` (:func:`fragment_row`), as
    :func:`brdfviz.kernels.lights.lights_into`: wi in their frames (``g``'s wi rows) and the
    irradiance per channel (``e`` (C, W); a directional light's is its row of
    ``intensity``). toward's common case runs on vector lanes, its rare cases (d² denormal,
    0 or overflowing) are redone by toward itself."""
    kind = table[k, 0]
    if kind == DIRECTIONAL:
        for f in range(n):
            g[_IX, f], g[_IY, f], g[_IZ, f] = table[k, 1], table[k, 2], table[k, 3]
        for c in range(e.shape[0]):
            ic = intensity[k, c]
            for f in range(n):
                e[c, f] = ic
    else:
        lx, ly, lz = table[k, 1], table[k, 2], table[k, 3]
        for f in range(n):
            dx, dy, dz = lx - g[_PX, f], ly - g[_PY, f], lz - g[_PZ, f]
            d2 = dx * dx + dy * dy + dz * dz
            r = math.sqrt(d2)
            g[_IX, f], g[_IY, f], g[_IZ, f], g[_D2, f] = dx / r, dy / r, dz / r, d2
        for f in range(n):
            d2 = g[_D2, f]
            if not (d2 >= TINY and d2 < np.inf):
                g[_IX, f], g[_IY, f], g[_IZ, f], g[_D2, f] = toward(
                    lx, ly, lz, g[_PX, f], g[_PY, f], g[_PZ, f])
        if kind == SPOT and table[k, 10] == 0.0 and table[k, 9] == 1.0:
            # the default spot (power falloff, exponent 1) with those as constants: the
            # profile's branches that call pow and acos drop out, and the loop runs on vector
            # lanes (the loop below, with them, does not: 0.7-0.9 ms of a 2k-triangle 1024²
            # frame on one thread)
            for f in range(n):
                g[_S, f] = spot_profile(
                    -(g[_IX, f] * table[k, 4] + g[_IY, f] * table[k, 5]
                      + g[_IZ, f] * table[k, 6]), table[k, 7], table[k, 8], 1.0, 0.0,
                    table[k, 11], table[k, 12])
        elif kind == SPOT:
            for f in range(n):
                g[_S, f] = spot_profile(
                    -(g[_IX, f] * table[k, 4] + g[_IY, f] * table[k, 5]
                      + g[_IZ, f] * table[k, 6]), table[k, 7], table[k, 8], table[k, 9],
                    table[k, 10], table[k, 11], table[k, 12])
        else:
            for f in range(n):
                g[_S, f] = 1.0
        for c in range(e.shape[0]):
            ic = intensity[k, c]
            for f in range(n):
                e[c, f] = irradiance(ic, g[_S, f], g[_D2, f])
    for f in range(n):
        g[_IX, f], g[_IY, f], g[_IZ, f] = local(g[_IX, f], g[_IY, f], g[_IZ, f], g[_SX, f],
                                                g[_SY, f], g[_SZ, f], g[_TX, f], g[_TY, f],
                                                g[_TZ, f], g[_NX, f], g[_NY, f], g[_NZ, f])


@jit(inline="always")
def phong_lobes(n, lobe, norm, exponent, g, live, T):
    """The Phong family's lobes N max(0, min(x, 1))^n (:func:`brdfviz.kernels.brdf.phong_row`)
    of the n fragments of ``g`` into its row ``_D2``, x^n computed only where x > 0 and both
    directions are above the horizon: elsewhere the lobe is 0, or
    :func:`~brdfviz.kernels.brdf.phong_put` makes the value 0 whatever it is, so the image is
    the same bit for bit. About half the fragments of a lit sphere have x <= 0 (R·wo in
    ``benchmarks/bench_raster.py``'s scene: 46 % with its directional light, 53 % with its
    point and spot lights), and x^n (:func:`~brdfviz.kernels.brdf.pow01`, in double-double)
    is most of the lobe's cost: the cosines that count are packed into ``live`` (2, W)
    (value, fragment) and raised in a loop of their own. The fused kernel's shading of that
    scene at 2k triangles took 0.2-0.7 ms less of a 6-7 ms frame on two threads (issue #13)."""
    for f in range(n):
        g[_S, f] = phong_cosine(lobe, g[_IX, f], g[_IY, f], g[_IZ, f], g[_OX, f], g[_OY, f],
                                g[_OZ, f], T)
    m = 0
    for f in range(n):                      # branch-free packing: every row is written
        x = g[_S, f]
        live[0, m], live[1, m] = x, f
        m += (x > 0.0) & (g[_IZ, f] > 0.0) & (g[_OZ, f] > 0.0)
    for q in range(m):
        live[0, q] = norm * clamped_pow(live[0, q], exponent, T)
    for f in range(n):
        g[_D2, f] = 0.0
    for q in range(m):
        g[_D2, np.uint64(live[1, q])] = live[0, q]


@jit(inline="always")
def add_row(first, n, C, fc, e, base, acc):
    """acc[c, f] = (base[c] if ``first`` else acc[c, f]) + fc[C f + c] e[c, f] in float32,
    the sums of :func:`first_light_image_kernel` and :func:`add_scatter_kernel`. C, the
    channels, is the caller's (a constant 3 where it is, for the loops over it)."""
    for c in range(C):
        for f in range(n):
            v = fc[C * f + c] * e[c, f]
            acc[c, f] = (base[c] + v) if first else (acc[c, f] + v)


@jit(inline="always")
def write_row(i, lo, hi, width, n, C, pix, acc, image):
    """Columns lo..hi of image row i (of the image (H W C,), W = ``width``): acc at the
    fragments' columns ``pix``, 0 elsewhere (C as :func:`add_row`)."""
    zero_row(i, lo, hi, width, C, image)
    row = i * width
    for f in range(n):
        for c in range(C):
            image[np.uint64((row + pix[f]) * C + c)] = acc[c, f]


def _fused(model, choice, form, three):
    # the closure holds numbers and a string only: numba hashes its cells into the key of its
    # cache (a dispatcher there, a row function, would give a new key in every process)
    digest = BRDF_DIGEST

    # no reference counting, so no array is allocated here: the scratch comes from the
    # caller, kernel() below (module docstring)
    @jit(_nrt=False, pipeline_class=NoAliasCompiler)
    def rows(lo, hi, ibuf, drawn, planes, n_faces, clipped_face, faces, vertices, eye, back,
             up, perspective, table, intensity, base, colours, scalars, image, g, pix, fc, e,
             acc, live):
        if digest == "":            # never true; it keeps the digest in the closure
            return
        width = ibuf.shape[1]
        C = 3 if three else base.shape[0]
        T = base.dtype.type
        tiny = T(np.finfo(base.dtype).tiny)
        s0, s1 = scalars[0], scalars[1]
        S = g.shape[1]
        for i in range(lo, hi):
            a, b = row_range(drawn, i, width)
            zero_row(i, 0, a, width, C, image)
            zero_row(i, b, width, width, C, image)
            for start in range(a, b, S):
                stop = min(start + S, b)
                n = fragment_row(i, start, stop, ibuf, planes, n_faces, clipped_face, faces,
                                 vertices, eye, back, up, perspective, g, pix)
                for k in range(table.shape[0]):
                    light_row(k, n, table, intensity, g, e)
                    if model == PHONG:
                        phong_lobes(n, choice, s0, s1, g, live, T)
                    for f in range(n):          # f_cos, the one loop compiled per BRDF
                        ix, iy, iz = g[_IX, f], g[_IY, f], g[_IZ, f]
                        ox, oy, oz = g[_OX, f], g[_OY, f], g[_OZ, f]
                        if model == LAMBERT:
                            lambert_row(fc, f, C, iz, oz, True, colours, T)
                        elif model == PHONG:
                            phong_put(fc, f, C, g[_D2, f], form, iz, oz, True, colours, tiny,
                                      T)
                        elif model == COOK_TORRANCE:
                            cook_torrance_row(fc, f, C, choice, form, ix, iy, iz, ox, oy, oz,
                                              True, colours, s0, s1, tiny, T)
                        elif model == OREN_NAYAR:
                            oren_nayar_row(fc, f, C, ix, iy, iz, ox, oy, oz, True, colours,
                                           s0, s1, tiny, T)
                        elif model == WARD:
                            ward_row(fc, f, C, ix, iy, iz, ox, oy, oz, True, colours, s0, s1,
                                     tiny, T)
                        else:
                            principled_row(fc, f, C, ix, iy, iz, ox, oy, oz, True, colours,
                                           scalars, tiny, T)
                    add_row(k == 0, n, C, fc, e, base, acc)
                if table.shape[0] == 0:
                    for c in range(C):
                        for f in range(n):
                            acc[c, f] = base[c]
                write_row(i, start, stop, width, n, C, pix, acc, image)

    def kernel(ibuf, drawn, planes, n_faces, clipped_face, faces, vertices, eye, back, up,
               perspective, table, intensity, base, colours, scalars, image):
        S, C = min(ibuf.shape[1], FUSED_COLUMNS), image.shape[1]

        def band(lo, hi, *args):    # a scratch of its own: each band may run on another thread
            rows(lo, hi, *args, np.empty((SCRATCH_ROWS, S)), np.empty(S, dtype=np.int64),
                 np.empty(C * S), np.empty((C, S)), np.empty((C, S), dtype=np.float32),
                 np.empty((2, S)))
        in_bands(band, ibuf.shape[0], ibuf, drawn, planes, n_faces, clipped_face, faces,
                 vertices, eye, back, up, perspective, table, intensity, base, colours, scalars,
                 flat_view(image))
    return kernel


#: (model, choice, form, three) -> the compiled fused kernel, made on first use
FUSED = {}


def fused_kernel(model, choice, form, three):
    """The fused per-pixel kernel ``kernel(ibuf, drawn, planes, n_faces, clipped_face, faces,
    vertices, eye, back, up, perspective, table, intensity, base, colours, scalars, image)``
    of one analytic BRDF variant (the ``model``, ``choice``, ``form`` of
    :func:`brdfviz.kernels.brdf.evaluate`; ``three``: C = 3): every pixel of the triangle
    buffer ``ibuf`` (H, W) gets the radiance base + Σ_k f_cos(wi_k, wo) E_k into the float32
    image (H W, C), 0 where nothing is drawn (outside the row ranges ``drawn`` of the scan,
    :func:`raster_kernel`, 0 without a look at ``ibuf``) — what :func:`fragment_kernel`,
    :func:`brdfviz.kernels.brdf.evaluate` per light and :func:`first_light_image_kernel` /
    :func:`add_scatter_kernel` compute, in one pass with no per-fragment arrays. The
    fragments come from the triangles' ``planes`` (:func:`plane_kernel`; the original faces
    and vertices only for a normal that vanishes), within a few float64 ulp of
    :func:`fragment_kernel`'s; after them the same arithmetic in the same order. Bands of
    rows on numba's thread count (:func:`in_bands`; each band has a scratch of its own, from
    Python: the compiled rows function allocates nothing, see the module docstring), each row
    in pieces of ``FUSED_COLUMNS`` columns: per piece :func:`fragment_row`, then per light
    :func:`light_row`, the BRDF's row function over the piece's fragments (for the Phong
    family after its lobes, :func:`phong_lobes`) and :func:`add_row`, and :func:`write_row`.
    :func:`light_row` is called, one compiled function shared by every variant; the others
    are inlined into each."""
    key = (int(model), int(choice), int(form), bool(three))
    if key not in FUSED:
        FUSED[key] = _fused(*key)
    return FUSED[key]
