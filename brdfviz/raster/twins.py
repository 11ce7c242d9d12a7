r"""The numpy twins of the rasterizer's kernels (:mod:`brdfviz.raster.kernels`), and the image
sizes that choose between the two.

A :class:`brdfviz.raster.RasterScene`'s first frame of a strategy in an image of fewer than
:data:`PARALLEL_PIXELS` pixels runs these instead of the kernels (its
:meth:`~brdfviz.raster.RasterScene._backend`): the triangle setup (:func:`setup_numpy`), the
scan (:func:`scan_numpy`), the fragments (:func:`fragment_numpy`) or points
(:func:`point_numpy`), and the image passes (:func:`gouraud_image_numpy`,
:func:`flat_image_numpy`, :func:`add_scatter_numpy`): the same arithmetic in the same order as
the kernels, on every triangle, pixel or point at once, so the same outputs bit for bit, which
the tests hold. This module does not import numba, so that frame, which a one-off ``brdfviz
raster`` renders, neither compiles nor loads a kernel, nor starts numba (a third of a second
here); the frames after it, which a reused scene renders, take the kernels.
"""

import numpy as np

from .. import geometry
from ..errors import ParameterError
from ..geometry import cross, dot

#: vertices are snapped to 1/SUBPIXEL pixel (8 sub-pixel bits; :mod:`.transform`), the grid on
#: which the scan is exact (:func:`brdfviz.raster.kernels.on_grid`)
SUBPIXEL = 256
SMALL_SPAN = 3       # triangles spanning fewer pixel columns are tested pixel by pixel
PARALLEL_PIXELS = 1 << 18   # smaller images (or fragment counts) run on the calling thread
#: images of fewer pixels take the staged per-pixel path: the fused kernel is one more compiled
#: function per BRDF (~10 s on this machine against ~8 s for the staged kernels it replaces,
#: most of which other commands compile too), and saves ~1-3 ms a frame there
FUSED_PIXELS = PARALLEL_PIXELS


def set_up(tris, width, height, cull, buffers, alloc, setup):
    """The triangle setup of prepared triangles by ``setup`` (:func:`setup_numpy` or
    :func:`brdfviz.raster.kernels.setup_kernel`) into arrays from ``alloc`` (as
    :func:`brdfviz.raster.kernels.rasterize_triangles`), and the buffers to scan into
    (``buffers`` if of the image's shape, else new) with their row ranges (those of
    ``buffers``, else every column): (ox, oy, bounds, plane, zbuf, ibuf, drawn)."""
    sx, sy, depth = tris["sx"], tris["sy"], tris["depth"]
    if len(sx) >= 2 ** 31:
        raise ParameterError(f"{len(sx)} triangles: at most 2**31 - 1 can be drawn")
    n = sx.shape[0]
    alloc = alloc or (lambda name, shape, dtype: np.empty(shape, dtype=dtype))
    ox, oy, oz = (alloc(f"setup_{k}", (n, 3), np.float64) for k in "xyz")
    bounds = alloc("setup_bounds", (n, 4), np.int64)
    plane = alloc("setup_plane", (n, 3), np.float64)
    off = setup(sx, sy, depth, width, height, bool(cull), ox, oy, oz, bounds, plane)
    if off:
        raise ParameterError(
            f"{off} triangles have a vertex off the 1/{SUBPIXEL}-pixel grid or beyond 2**16 px "
            f"of the origin, where the scan is not exact: prepare_triangles snaps and clips them")
    if buffers is not None and buffers[0].shape == (height, width):
        zbuf, ibuf = buffers[:2]
        drawn = buffers[2] if len(buffers) > 2 else None
    else:
        zbuf = np.empty((height, width))
        ibuf = np.empty((height, width), dtype=np.int32)    # triangle indices < 2**31
        drawn = None
    return ox, oy, bounds, plane, zbuf, ibuf, all_rows(height, width) if drawn is None else drawn


def all_rows(height, width):
    """Row ranges (:func:`brdfviz.raster.kernels.raster_kernel`) that hold every column, as
    for buffers of any content."""
    drawn = np.empty((height, 2), dtype=np.int64)
    drawn[:, 0], drawn[:, 1] = 0, width
    return drawn


def raster_numpy(tris, width, height, cull, buffers, alloc):
    """:func:`set_up` with :func:`setup_numpy`, then :func:`scan_numpy`: (zbuf, ibuf) as
    :func:`brdfviz.raster.kernels.rasterize_triangles` gives them (the row ranges of
    ``buffers``, if given, set to every column); None beyond the scan's budget."""
    ox, oy, bounds, plane, zbuf, ibuf, drawn = set_up(tris, width, height, cull, buffers,
                                                      alloc, setup_numpy)
    if not scan_numpy(ox, oy, bounds, plane, zbuf, ibuf):
        return None
    drawn[:, 0], drawn[:, 1] = 0, width         # it wrote every pixel
    return zbuf, ibuf


def setup_numpy(sx, sy, depth, width, height, cull, ox, oy, oz, bounds, plane):
    """numpy twin of :func:`brdfviz.raster.kernels.setup_kernel`: the same arithmetic in the same
    order on every triangle at once (the same outputs bit for bit; ``ox``, ``oy``, ``oz`` and
    ``plane`` also for the triangles not drawn, which the kernel leaves as they were), for
    :meth:`brdfviz.raster.RasterScene`'s first frame of a small image, which then compiles (or
    loads) no kernel for it. Returns the kernel's count of drawn triangles off the grid."""
    x0, y0, z0 = sx[:, 0], sy[:, 0], depth[:, 0]
    area = (sx[:, 1] - x0) * (sy[:, 2] - y0) - (sx[:, 2] - x0) * (sy[:, 1] - y0)
    flip = (area < 0.0)[:, None]                          # wind with positive area
    back = area > 0.0                     # culled, as by the kernel (NaN: neither side)
    for o, a in ((ox, sx), (oy, sy), (oz, depth)):
        o[:, 0] = a[:, 0]
        o[:, 1:] = np.where(flip, a[:, :0:-1], a[:, 1:])
    area = np.abs(area)
    with np.errstate(invalid="ignore", divide="ignore"):   # area 0: not drawn (bounds 1, 0)
        bounds[:, 0] = np.maximum(0, np.ceil(oy.min(axis=1) - 0.5))
        bounds[:, 1] = np.minimum(height - 1, np.ceil(oy.max(axis=1) - 0.5) - 1)
        bounds[:, 2] = np.maximum(0, np.ceil(ox.min(axis=1) - 0.5))
        bounds[:, 3] = np.minimum(width - 1, np.floor(ox.max(axis=1) - 0.5))
        plane[:, 0] = z0
        plane[:, 1] = ((oz[:, 1] - z0) * (oy[:, 2] - y0) - (oz[:, 2] - z0) * (oy[:, 1] - y0)) / area
        plane[:, 2] = ((ox[:, 1] - x0) * (oz[:, 2] - z0) - (ox[:, 2] - x0) * (oz[:, 1] - z0)) / area
    skip = (area == 0.0) | (bool(cull) & back)
    bounds[skip, 0], bounds[skip, 1] = 1, 0
    with np.errstate(invalid="ignore"):
        grid = [(np.abs(v) < 65536.0) & (v * SUBPIXEL == np.floor(v * SUBPIXEL)) for v in (sx, sy)]
    return int((~(grid[0] & grid[1]).all(axis=1) & ~skip).sum())


#: the numpy scan's budget (:func:`scan_numpy`): candidate pixels, the drawn triangles'
#: bounding boxes summed, per pixel of the image; beyond it numba's scan runs instead
SCAN_CANDIDATES = 8


def scan_numpy(ox, oy, bounds, plane, zbuf, ibuf):
    """numpy twin of :func:`brdfviz.raster.kernels.raster_kernel` (without ``counts``): the same
    z-buffer and triangle buffer bit for bit, for :class:`brdfviz.raster.RasterScene`'s first frame
    of a small image, which then compiles (or loads) no scan kernel. Every pixel centre of each
    drawn triangle's bounding box is tested with the exact edge functions and the top-left rule (the
    pixels of the kernel's spans); the depth is the kernel's: from the plane at each
    pixel of a narrow triangle (fewer than ``SMALL_SPAN`` columns), and for the others at a span's
    first pixel, then ``z += dz/dx`` pixel by pixel in the same order; the nearest stays, of equal
    depths the first triangle. Returns False, and writes nothing, when the candidate pixels exceed
    :data:`SCAN_CANDIDATES` per image pixel."""
    height, width = zbuf.shape
    r0, r1, c0, c1 = bounds[:, 0], bounds[:, 1], bounds[:, 2], bounds[:, 3]
    drawn = np.flatnonzero((r0 <= r1) & (c0 <= c1))
    cols = c1[drawn] - c0[drawn] + 1
    size = (r1[drawn] - r0[drawn] + 1) * cols
    total = int(size.sum())
    if total > SCAN_CANDIDATES * zbuf.size:
        return False
    t = np.repeat(drawn, size)
    loc = np.arange(total) - np.repeat(np.cumsum(size) - size, size)
    cols = np.repeat(cols, size)
    i, j = r0[t] + loc // cols, c0[t] + loc % cols
    xc, yc = j + 0.5, i + 0.5
    x, y = ox[t], oy[t]
    inside = np.ones(total, dtype=bool)
    for a, b in ((0, 1), (1, 2), (2, 0)):
        dx, dy = x[:, b] - x[:, a], y[:, b] - y[:, a]
        inside &= _covers_numpy(_edge_np(x[:, a], y[:, a], x[:, b], y[:, b], xc, yc), dx, dy)
    keep = np.flatnonzero(inside)
    t, i, j, xc, yc, x0, y0 = t[keep], i[keep], j[keep], xc[keep], yc[keep], x[keep, 0], y[keep, 0]
    dzdx = plane[t, 1]
    z = plane[t, 0] + dzdx * (xc - x0) + plane[t, 2] * (yc - y0)
    # a wide triangle's span: each pixel after its first is the one before plus dz/dx (the
    # covered pixels of a row are contiguous, in order of j here)
    cont = np.zeros(len(t), dtype=bool)
    cont[1:] = (c1[t[1:]] - c0[t[1:]] >= SMALL_SPAN) & (t[1:] == t[:-1]) & (i[1:] == i[:-1])
    begin = np.flatnonzero(~cont)
    pos = np.arange(len(t)) - begin[np.cumsum(~cont) - 1]
    order = np.argsort(pos, kind="stable")
    edges = np.searchsorted(pos[order], np.arange(pos.max(initial=0) + 2))
    for k in range(1, len(edges) - 1):
        at = order[edges[k]:edges[k + 1]]
        z[at] = z[at - 1] + dzdx[at]
    ok = z < np.inf                                  # as the kernel's test against inf
    t, z, i, j = t[ok], z[ok], i[ok], j[ok]
    p = i * width + j
    o = np.lexsort((t, z, p))                        # by pixel, the nearest, the first
    first = np.ones(len(o), dtype=bool)
    first[1:] = p[o[1:]] != p[o[:-1]]
    o = o[first]
    zbuf.fill(np.inf)
    ibuf.fill(-1)
    zbuf[i[o], j[o]] = z[o]
    ibuf[i[o], j[o]] = t[o]
    return True


def _covers_numpy(e, dx, dy):
    return (e > 0) | ((e == 0) & ((dy < 0) | ((dy == 0) & (dx > 0))))


def _edge_np(xa, ya, xb, yb, px, py):
    return (xb - xa) * (py - ya) - (yb - ya) * (px - xa)


def _resolved_numpy(ibuf, sx, sy, inv_w, n_faces, bary, clipped_face, one_division):
    """numpy twin of :func:`brdfviz.raster.kernels._resolved` (``one_division``: of
    :func:`brdfviz.raster.kernels._point_and_normal`'s weights times one reciprocal) at every drawn
    pixel of ``ibuf``: (flat pixel indices, triangles, original faces, barycentrics (F, 3))."""
    flat = ibuf.ravel()
    pixels = np.flatnonzero(flat >= 0)
    tri = flat[pixels].astype(np.int64)
    width = ibuf.shape[1]
    px, py = pixels % width + 0.5, pixels // width + 0.5
    x, y, iw = sx[tri], sy[tri], inv_w[tri]
    w = np.stack([_edge_np(x[:, 1], y[:, 1], x[:, 2], y[:, 2], px, py) * iw[:, 0],   # _weights
                  _edge_np(x[:, 2], y[:, 2], x[:, 0], y[:, 0], px, py) * iw[:, 1],
                  _edge_np(x[:, 0], y[:, 0], x[:, 1], y[:, 1], px, py) * iw[:, 2]], axis=1)
    s = w[:, 0] + w[:, 1] + w[:, 2]
    b = w * (1.0 / s)[:, None] if one_division else w / s[:, None]
    face = tri.copy()
    clipped = np.flatnonzero(tri >= n_faces)                          # _in_face
    if len(clipped):
        c = tri[clipped] - n_faces
        face[clipped] = clipped_face[c]
        bc, m = b[clipped], bary[c]
        b[clipped] = (bc[:, 0, None] * m[:, 0] + bc[:, 1, None] * m[:, 1]
                      + bc[:, 2, None] * m[:, 2])
    return pixels, tri, face, b


def _interpolated(values, f, b):
    """Σ_k b_k values[f[:, k]] summed in the kernels' order."""
    return (b[:, 0, None] * values[f[:, 0]] + b[:, 1, None] * values[f[:, 1]]
            + b[:, 2, None] * values[f[:, 2]])


def fragment_numpy(ibuf, sx, sy, inv_w, n_faces, bary, clipped_face, faces, vertices, normals,
                   eye, back, up, perspective, lights, channels):
    """numpy twin of :func:`brdfviz.raster.kernels.fragment_kernel`, the same arithmetic in the same
    order on every fragment at once (the same outputs bit for bit), with the lights' own numpy code
    (``Light.illuminate`` of each of ``lights``, the lights of the kernel's ``table`` in its order,
    which :mod:`brdfviz.kernels.lights` is the twin of): for :class:`brdfviz.raster.RasterScene`'s
    first frame of a small image, which then compiles (or loads) no fragment kernel. Returns
    (pixels, tri, wo (F, 3), wi (K, F, 3), e (K, F, C)); ``e[k]`` of a directional light is its
    irradiance (the kernel leaves it unwritten: :func:`brdfviz.raster.shade.shade_into` reads the
    table's)."""
    pixels, tri, face, b = _resolved_numpy(ibuf, sx, sy, inv_w, n_faces, bary, clipped_face,
                                           True)
    f = faces[face]
    p, m = _interpolated(vertices, f, b), _interpolated(normals, f, b)
    l2 = dot(m, m)
    small = ~(l2 >= 1e-24)             # the face normal where the interpolated one vanishes
    if small.any():
        v = vertices[f[small]]
        m[small] = cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        l2[small] = dot(m[small], m[small])
    n = m * (1.0 / np.sqrt(l2))[:, None]
    return (pixels, tri, *_directions_numpy(p, n, eye, back, up, perspective, lights,
                                            channels))


def point_numpy(vertices, normals, faces, eye, back, up, perspective, lights, channels):
    """numpy twin of :func:`brdfviz.raster.kernels.point_kernel` (bit for bit; the lights as in
    :func:`fragment_numpy`): (wo, wi, e, ok) at the vertices or the faces' centroids."""
    if len(faces):
        v = vertices[faces]
        p = (v[:, 0] + v[:, 1] + v[:, 2]) / 3.0
        m = cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    else:
        p, m = vertices, normals
    l2 = dot(m, m)
    ok = l2 > 0.0
    n = np.where(ok[:, None], m * (1.0 / np.sqrt(np.where(ok, l2, 1.0)))[:, None],
                 np.array([0.0, 0.0, 1.0]))
    return (*_directions_numpy(p, n, eye, back, up, perspective, lights, channels), ok)


def _directions_numpy(p, n, eye, back, up, perspective, lights, channels):
    """numpy twin of :func:`brdfviz.raster.kernels._directions` at points p (N, 3) with unit normals
    n: (wo (N, 3), wi (K, N, 3), e (K, N, C)) in the tangent frames."""
    if perspective:
        v = eye - p
        v = v * (1.0 / np.sqrt(dot(v, v)))[:, None]
    else:
        v = np.broadcast_to(back, p.shape)
    s, t = _frame_numpy(n, up)
    wo = np.stack([dot(v, s), dot(v, t), dot(v, n)], axis=1)
    wi = np.empty((len(lights), len(p), 3))
    e = np.empty((len(lights), len(p), channels))
    for k, light in enumerate(lights):
        w, e[k] = light.illuminate(p)
        wi[k, :, 0], wi[k, :, 1], wi[k, :, 2] = dot(w, s), dot(w, t), dot(w, n)
    return wo, wi, e


def _frame_numpy(n, up):
    """numpy twin of :func:`brdfviz.kernels.lights.frame` on unit normals (N, 3)."""
    if not np.any(up):
        return geometry.frame(n)                 # Duff et al.'s, the same arithmetic
    g = cross(np.broadcast_to(up, n.shape), n)   # tangent_frame
    tl2 = dot(g, g)
    g = g - dot(g, n)[:, None] * n
    g2 = dot(g, g)
    ok = g2 > 1e-24 * tl2
    s = g * (1.0 / np.sqrt(np.where(ok, g2, 1.0)))[:, None]
    t = cross(n, s)
    if not ok.all():
        s[~ok], t[~ok] = geometry.frame(n[~ok])
    return s, t


def add_scatter_numpy(image, pixels, fc, e, base):
    """numpy twin of :func:`brdfviz.raster.kernels.add_scatter_kernel` (the same sums, in float64,
    stored as float32)."""
    v = fc * e
    image[pixels] = (base + v) if base.shape[0] > 0 else (image[pixels] + v)


def gouraud_image_numpy(ibuf, sx, sy, inv_w, n_faces, bary, clipped_face, faces, colour,
                        image):
    """numpy twin of :func:`brdfviz.raster.kernels.gouraud_image_kernel` (bit for bit)."""
    pixels, _, face, b = _resolved_numpy(ibuf, sx, sy, inv_w, n_faces, bary, clipped_face,
                                         False)
    image[...] = 0.0
    image[pixels] = _interpolated(colour, faces[face], b)


def flat_image_numpy(ibuf, n_faces, clipped_face, colour, image):
    """numpy twin of :func:`brdfviz.raster.kernels.flat_image_kernel`."""
    flat = ibuf.ravel()
    pixels = np.flatnonzero(flat >= 0)
    t = flat[pixels].astype(np.int64)
    clipped = t >= n_faces
    t[clipped] = clipped_face[t[clipped] - n_faces]
    image[...] = 0.0
    image[pixels] = colour[t]
