"""The rasterizer's geometry: coverage with the top-left rule, closed meshes, the z-buffer,
perspective-correct interpolation, clipping, and the numba kernels against numpy."""

import numpy as np
import pytest

from brdfviz.raster.kernels import rasterize_numpy, rasterize_triangles, resolve, resolve_numpy
from brdfviz.raster.mesh import icosphere, uv_sphere, vertex_normals
from brdfviz.raster.transform import SUBPIXEL, face_of, prepare_triangles, winding_number
from brdfviz.brdf import make_brdf
from brdfviz.scene_file import scene_from_dict


def soup(x, y, z=None):
    """Prepared-triangle dict of screen-space triangles (T, 3) (no clipping)."""
    x, y = np.atleast_2d(np.asarray(x, float)), np.atleast_2d(np.asarray(y, float))
    z = np.zeros_like(x) if z is None else np.atleast_2d(np.asarray(z, float))
    n = len(x)
    return {"sx": x.copy(), "sy": y.copy(), "depth": z.copy(), "inv_w": np.ones_like(x),
            "clipped_face": np.zeros(0, dtype=np.int64), "bary": np.zeros((0, 3, 3)),
            "n_faces": n}


def exact_coverage(x, y, width, height):
    """Independent count: integer edge functions (coordinates x 512, exact) at every pixel
    centre, the top-left rule for centres on an edge; zero-area triangles cover nothing."""
    X = np.rint(np.asarray(x) * 512).astype(np.int64)
    Y = np.rint(np.asarray(y) * 512).astype(np.int64)
    assert np.array_equal(X, np.asarray(x) * 512) and np.array_equal(Y, np.asarray(y) * 512)
    area = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0])
    if area == 0:
        return np.zeros((height, width), dtype=bool)
    order = [0, 1, 2] if area > 0 else [0, 2, 1]
    X, Y = X[order], Y[order]
    px, py = np.meshgrid(np.arange(width) * 512 + 256, np.arange(height) * 512 + 256)
    inside = np.ones((height, width), dtype=bool)
    for k in range(3):
        xa, ya, xb, yb = X[k], Y[k], X[(k + 1) % 3], Y[(k + 1) % 3]
        e = (xb - xa) * (py - ya) - (yb - ya) * (px - xa)
        top_left = (yb - ya < 0) or (yb == ya and xb - xa > 0)
        inside &= (e > 0) | ((e == 0) & top_left)
    return inside


def test_single_triangle_covers_exactly_its_pixel_centres(rng):
    w, h = 20, 16
    for trial in range(300):
        # half-pixel grid: many pixel centres fall exactly on edges and vertices
        step = 0.5 if trial % 2 else 1 / SUBPIXEL
        # big triangles (edge walking) and narrow ones (the kernel tests their pixels directly)
        spread = (w + 6, h + 6) if trial % 3 else (3.5, rng.uniform(1, 8))
        x = np.round((rng.uniform(-3, w - 1) + rng.uniform(0, spread[0], 3)) / step) * step
        y = np.round((rng.uniform(-3, h - 1) + rng.uniform(0, spread[1], 3)) / step) * step
        _, ibuf, counts = rasterize_triangles(soup(x, y), w, h, cull=False, counts=True)
        want = exact_coverage(x, y, w, h)
        assert np.array_equal(counts == 1, want), (x, y)
        assert counts.max() <= 1 and np.array_equal(ibuf >= 0, want)


def test_pixel_centre_on_a_shared_edge_is_drawn_once():
    # a square of two triangles whose diagonal and sides pass through pixel centres
    x = [[0.5, 6.5, 6.5], [0.5, 6.5, 0.5]]
    y = [[0.5, 0.5, 6.5], [0.5, 6.5, 6.5]]
    _, _, counts = rasterize_triangles(soup(x, y), 8, 8, cull=False, counts=True)
    assert counts.max() == 1
    # top and left sides in, bottom and right out: columns and rows 0..5
    assert np.array_equal(counts[:6, :6], np.ones((6, 6))) and counts.sum() == 36
    # a fan of 8 triangles round a vertex at a pixel centre: that centre drawn exactly once
    c = np.array([4.5, 4.5])
    ang = np.arange(9) * np.pi / 4
    ring = c + 3 * np.stack([np.cos(ang), np.sin(ang)], -1)
    ring = np.round(ring * SUBPIXEL) / SUBPIXEL
    fx = [[c[0], ring[k, 0], ring[k + 1, 0]] for k in range(8)]
    fy = [[c[1], ring[k, 1], ring[k + 1, 1]] for k in range(8)]
    _, _, counts = rasterize_triangles(soup(fx, fy), 10, 10, cull=False, counts=True)
    assert counts.max() == 1 and counts[4, 4] == 1


def _camera(**kw):
    cam = {"width": 96, "height": 80, "eye": [0.3, 0.4, 4.0]}
    cam.update(kw)
    if cam.get("type", "perspective") == "perspective":
        cam.setdefault("fov_deg", 40)
    return scene_from_dict({"camera": cam}).camera


@pytest.mark.parametrize("mesh", [uv_sphere(24), uv_sphere(7), icosphere(2)],
                         ids=["uv24", "uv7", "ico2"])
@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
def test_closed_mesh_no_holes_no_double_draws(mesh, kind):
    extra = {"view_width": 2.6} if kind == "orthographic" else {}
    cam = _camera(type=kind, **extra)
    tris = prepare_triangles(cam, mesh.vertices, mesh.faces)
    _, ibuf, front = rasterize_triangles(tris, cam.width, cam.height, cull=True, counts=True)
    _, _, both = rasterize_triangles(tris, cam.width, cam.height, cull=False, counts=True)
    # a convex closed mesh: every pixel inside its outline is covered by exactly one front
    # face and one back face; outside by none; the silhouette edge is shared alike
    assert set(np.unique(both)) <= {0, 2}
    assert front.max() == 1 and np.array_equal(front == 1, both == 2)
    assert np.array_equal(ibuf >= 0, front == 1)
    assert 0.2 < front.mean() < 0.8                         # the mesh is in the picture


def test_numba_kernel_equals_numpy_reference(rng):
    w, h, n = 64, 48, 60
    x = np.round(rng.uniform(-10, w + 10, (n, 3)) * 4) / 4
    y = np.round(rng.uniform(-10, h + 10, (n, 3)) * 4) / 4
    z = rng.uniform(1, 2, (n, 3))
    tris = soup(x, y, z)
    for cull in (True, False):
        zb, ib, cnt = rasterize_triangles(tris, w, h, cull=cull, counts=True)
        zr, ir, cr = rasterize_numpy(tris, w, h, cull=cull)
        assert np.array_equal(cnt, cr) and np.array_equal(ib, ir)
        np.testing.assert_allclose(zb[ib >= 0], zr[ir >= 0], rtol=1e-12)
        assert np.all(np.isinf(zb[ib < 0]))
    # the depth test: overlapping triangles were drawn, and the nearest one won
    assert (cr > 1).sum() > 100
    over = cr > 1
    zmin = np.full((h, w), np.inf)                 # each triangle alone, then the minimum
    for t in range(n):
        zt, _, _ = rasterize_numpy(soup(x[t:t + 1], y[t:t + 1], z[t:t + 1]), w, h, cull=False)
        zmin = np.minimum(zmin, zt)
    np.testing.assert_allclose(zb[over], zmin[over], rtol=1e-12)


@pytest.mark.parametrize("cull", [True, False])
def test_scan_numpy_equals_the_kernel(cull, rng):
    """scan_numpy against the scan kernel, the z-buffer and the triangle buffer to the bit:
    narrow and wide triangles on a half-pixel grid (pixel centres on edges), overlapping ones
    with their own depth planes and with one shared plane (equal depths: the first stays),
    triangles across and beyond the image; and the budget, beyond which it declines."""
    from brdfviz.raster.kernels import raster_kernel
    from brdfviz.raster.twins import scan_numpy, setup_numpy
    w, h, n = 64, 48, 300
    x = np.round((rng.uniform(-10, w + 5, (n, 1)) + rng.uniform(0, 30, (n, 3))) * 2) / 2
    y = np.round((rng.uniform(-10, h + 5, (n, 1)) + rng.uniform(0, 20, (n, 3))) * 2) / 2
    x[::3] = x[::3, :1] + np.round(rng.uniform(0, 2.5, (len(x[::3]), 3)) * 2) / 2   # narrow
    z = rng.uniform(1, 2, (n, 3))
    z[n // 2:] = 1.25 + 0.01 * x[n // 2:] - 0.02 * y[n // 2:]      # one plane: equal depths
    arrays = [np.empty((n, 3)) for _ in range(3)] + [np.empty((n, 4), dtype=np.int64),
                                                      np.empty((n, 3))]
    setup_numpy(x, y, z, w, h, cull, *arrays)
    ox, oy, _, bounds, plane = arrays
    want = np.empty((h, w)), np.empty((h, w), dtype=np.int32), np.zeros((h, w), dtype=np.int64)
    raster_kernel(ox, oy, bounds, plane, *want, 3)
    got = np.full((h, w), np.nan), np.full((h, w), 7, dtype=np.int32)
    assert scan_numpy(ox, oy, bounds, plane, *got)
    assert (want[2] > 1).sum() > 200 and (want[1] >= 0).mean() > 0.5
    ties = want[2] > 1
    ties &= np.isin(want[1], np.arange(n // 2, n))
    assert ties.sum() > 50                          # pixels where equal depths competed
    np.testing.assert_array_equal(got[1], want[1])
    np.testing.assert_array_equal(got[0].view(np.uint64), want[0].view(np.uint64))
    big = np.tile([[0, h - 1, 0, w - 1]], (n, 1))   # every triangle's box the whole image
    assert not scan_numpy(ox, oy, big, plane, *got)
    np.testing.assert_array_equal(got[1], want[1])  # untouched


def test_bands_and_threads_do_not_change_the_picture():
    import numba
    mesh = uv_sphere(30)
    cam = _camera()
    tris = prepare_triangles(cam, mesh.vertices, mesh.faces)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        ref = rasterize_triangles(tris, cam.width, cam.height, bands=1)[1]
    finally:
        numba.set_num_threads(threads)
    for bands in (1, 2, 7, 80, 1000):
        assert np.array_equal(rasterize_triangles(tris, cam.width, cam.height, bands=bands)[1],
                              ref)


def _plane_quad(z_near=-1.0, z_far=-12.0):
    """A floor rectangle y = -1 receding from the camera: two triangles, CCW from above."""
    v = np.array([[-2, -1, z_near], [2, -1, z_near], [2, -1, z_far], [-2, -1, z_far]], float)
    return v, np.array([[0, 1, 2], [0, 2, 3]])


def _ray_plane(cam, pixels, y_plane=-1.0):
    from brdfviz.sphere import camera_rays
    o, d = camera_rays(cam)
    o, d = o.reshape(-1, 3)[pixels], d.reshape(-1, 3)[pixels]
    t = (y_plane - o[:, 1]) / d[:, 1]
    return o + t[:, None] * d


def test_perspective_correct_interpolation():
    cam = scene_from_dict({"camera": {"fov_deg": 60, "width": 64, "height": 48,
                                      "eye": [0, 0, 0], "target": [0, -0.3, -1]}}).camera
    v, f = _plane_quad()
    tris = prepare_triangles(cam, v, f)
    _, ibuf = rasterize_triangles(tris, cam.width, cam.height)
    pixels = np.flatnonzero(ibuf.ravel() >= 0)
    assert len(pixels) > 500
    tri = ibuf.ravel()[pixels]
    face, b = resolve(pixels, tri, tris, cam.width)
    assert np.array_equal(face, face_of(tris, tri))
    np.testing.assert_allclose(b, resolve_numpy(pixels, tri, tris, cam.width), atol=1e-12)
    assert np.all(b >= -1e-9) and np.allclose(b.sum(axis=1), 1)
    p = np.einsum("fk,fkc->fc", b, v[f[face_of(tris, tri)]])
    want = _ray_plane(cam, pixels)
    # the interpolated point is where the pixel's ray meets the plane (up to the 1/256-pixel
    # snapping of the vertices); screen-linear interpolation would be off by far more
    np.testing.assert_allclose(p, want, atol=2e-3 * np.abs(want).max())
    lam = np.stack([b[:, k] / tris["inv_w"][tri, k] for k in range(3)], -1)
    lam /= lam.sum(axis=1, keepdims=True)                  # the affine (wrong) barycentrics
    wrong = np.einsum("fk,fkc->fc", lam, v[f[face_of(tris, tri)]])
    assert np.abs(wrong - want).max() > 20 * np.abs(p - want).max()


def test_triangle_crossing_the_near_plane_is_clipped():
    cam = scene_from_dict({"camera": {"fov_deg": 60, "width": 64, "height": 48,
                                      "eye": [0, 0, 0], "target": [0, -0.3, -1]}}).camera
    v, f = _plane_quad(z_near=+3.0, z_far=-12.0)         # starts behind the camera
    tris = prepare_triangles(cam, v, f)
    assert len(tris["sx"]) > tris["n_faces"]              # something was clipped
    assert np.all(np.isfinite(tris["sx"])) and np.abs(tris["sx"]).max() < 2 ** 16
    _, ibuf, counts = rasterize_triangles(tris, cam.width, cam.height, counts=True)
    assert counts.max() == 1                               # the fans share edges exactly
    pixels = np.flatnonzero(ibuf.ravel() >= 0)
    tri = ibuf.ravel()[pixels]
    face, b = resolve(pixels, tri, tris, cam.width)
    assert np.array_equal(face, face_of(tris, tri))
    np.testing.assert_allclose(b, resolve_numpy(pixels, tri, tris, cam.width), atol=1e-12)
    p = np.einsum("fk,fkc->fc", b, v[f[face_of(tris, tri)]])
    want = _ray_plane(cam, pixels)
    np.testing.assert_allclose(p, want, atol=2e-3 * np.abs(want).max())
    # every pixel whose ray goes down (meets the floor ahead within the quad) is drawn
    hit = _ray_plane(cam, np.arange(cam.width * cam.height))
    from brdfviz.sphere import camera_rays
    d = camera_rays(cam)[1].reshape(-1, 3)
    inside = (d[:, 1] < 0) & (np.abs(hit[:, 0]) < 2) & (hit[:, 2] > -12)
    assert np.sum(inside != (ibuf.ravel() >= 0)) <= 0.02 * inside.sum()


def test_degenerate_offscreen_and_huge_triangles():
    cam = _camera()
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0],           # collinear: zero area
                  [0, 0, 0], [1e-9, 0, 0], [0, 1, 0],        # a sliver
                  [50, 50, 0], [51, 50, 0], [50, 51, 0],     # far off screen
                  [0, 0, 3.9999], [1, 0, 3.9999], [0, 1, 3.9999],   # just in front of the eye
                  [0, 0, 9], [1, 0, 9], [0, 1, 9],           # behind the eye
                  [-1e4, -1e4, -1], [1e4, -1e4, -1], [0, 1e4, -1]], float)  # huge
    f = np.arange(len(v)).reshape(-1, 3)
    tris = prepare_triangles(cam, v, f)
    assert np.all(np.isfinite(tris["sx"])) and np.all(np.abs(tris["sy"]) < 2 ** 16)
    zb, ib, counts = rasterize_triangles(tris, cam.width, cam.height, cull=False, counts=True)
    zr, ir, cr = rasterize_numpy(tris, cam.width, cam.height, cull=False)
    assert np.array_equal(counts, cr) and np.array_equal(ib, ir)
    faces = set(face_of(tris, np.unique(ib[ib >= 0])).tolist())
    assert 0 not in faces and 2 not in faces and 4 not in faces
    assert 5 in faces and (counts > 0).mean() > 0.9        # the huge one covers the view


def test_mesh_normals_and_winding():
    m = uv_sphere(16)
    assert np.allclose(np.linalg.norm(m.normals, axis=1), 1)
    ico = icosphere(2)            # computed normals of a mesh without duplicated vertices
    n = vertex_normals(ico.vertices, ico.faces)
    assert np.all(np.sum(n * ico.normals, axis=1) > 0.999)
    assert winding_number(m.vertices, m.faces, [0.1, 0.2, 0.3]) == pytest.approx(1)
    assert winding_number(m.vertices, m.faces, [3, 0, 0]) == pytest.approx(0, abs=1e-9)
    assert len(uv_sphere(46).faces) == 46 * 44


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
def test_vertex_stage_numba_equals_numpy(kind, rng):
    extra = {"view_width": 3.0} if kind == "orthographic" else {}
    cam = _camera(type=kind, eye=[0.2, 0.1, 1.5], **extra)      # close: some faces clip
    v = rng.uniform(-3, 3, (300, 3))
    f = rng.integers(0, 300, (500, 3))
    a = prepare_triangles(cam, v, f, backend="numba")
    b = prepare_triangles(cam, v, f, backend="numpy")
    assert a["n_faces"] == b["n_faces"] == 500 and len(a["clipped_face"]) > 0
    for key in ("sx", "sy", "depth", "inv_w", "clipped_face", "bary"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_vertex_stage_into_kept_arrays(rng):
    """With ``alloc`` the numba backend writes into the arrays it hands out (a scene keeps
    them from frame to frame), whatever they held before; a scene's ``triangles_and_pixels``
    still gives the caller arrays of its own."""
    from brdfviz.raster import RasterScene
    cam = _camera()                                  # 4 units away: no face is clipped
    v = rng.uniform(-1, 1, (300, 3))
    f = rng.integers(0, 300, (500, 3))
    kept = {}

    def alloc(name, shape, dtype):
        kept[name] = np.full(shape, 7, dtype=dtype)
        return kept[name]
    a = prepare_triangles(cam, v, f)
    b = prepare_triangles(cam, v, f, alloc=alloc)
    assert len(b["clipped_face"]) == 0 and b["sx"] is kept["sx"]
    for key in ("sx", "sy", "depth", "inv_w", "clipped_face", "bary"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    rs = RasterScene(scene_from_dict({"camera": {"width": 32, "height": 24},
                                      "objects": [{"type": "sphere", "material": "m"}],
                                      "materials": {"m": {"model": "lambert"}}}),
                     tessellation=8)
    first, second = rs.triangles_and_pixels()[0], rs.triangles_and_pixels()[0]
    assert not np.shares_memory(first["sx"], second["sx"])
    np.testing.assert_array_equal(first["sx"], second["sx"])


@pytest.mark.parametrize("cull", [True, False])
def test_setup_numpy_equals_the_kernel(cull, rng):
    """setup_numpy against setup_kernel: both windings, zero-area triangles (a repeated
    vertex, collinear vertices), triangles beyond every edge of the image and across it."""
    from brdfviz.raster.kernels import setup_kernel
    from brdfviz.raster.twins import setup_numpy
    x = np.round(rng.uniform(-40, 100, (400, 3)) * 256) / 256
    y = np.round(rng.uniform(-40, 90, (400, 3)) * 256) / 256
    z = rng.uniform(-1, 0, (400, 3))
    x[:20, 1], y[:20, 1] = x[:20, 0], y[:20, 0]                 # a repeated vertex
    x[20:40, 2], y[20:40, 2] = 2 * x[20:40, 1] - x[20:40, 0], 2 * y[20:40, 1] - y[20:40, 0]
    out, off = {}, {}
    for name, setup in (("kernel", setup_kernel), ("numpy", setup_numpy)):
        arrays = [np.full((400, 3), np.nan) for _ in range(3)] + \
            [np.zeros((400, 4), dtype=np.int64), np.full((400, 3), np.nan)]
        off[name] = setup(x, y, z, 64, 48, cull, *arrays)
        out[name] = arrays
    assert off == {"kernel": 0, "numpy": 0}
    bounds = out["kernel"][3]
    np.testing.assert_array_equal(out["numpy"][3][:, :2], bounds[:, :2])
    drawn = bounds[:, 0] <= bounds[:, 1]
    assert 50 < drawn.sum() < 400 and not drawn[:40].any()
    assert (bounds[drawn, 2] > bounds[drawn, 3]).any()          # rows, but columns off-image
    for a, b in zip(out["kernel"], out["numpy"]):
        np.testing.assert_array_equal(a[drawn].view(np.uint8), b[drawn].view(np.uint8))


def test_edges_of_extreme_slope_and_far_vertices(rng):
    """The scan's integer edge walk against the independent integer count: slivers whose
    vertices lie near the 2**16 px limit, so that their edges cross the image at slopes up to
    ~2**16 px per row (and as flat the other way), on the 1/256 grid; both windings."""
    w, h, far = 40, 30, 65535.0
    drawn = 0
    for trial in range(200):
        a = rng.uniform(-far, far, 2) if trial % 2 else rng.uniform(0, [w, h])
        b = rng.uniform(0, [w, h])
        c = b + rng.uniform(-3, 3, 2) if trial % 3 else -a + rng.uniform(-5, 5, 2)
        x = np.round(np.array([a[0], b[0], c[0]]) * SUBPIXEL) / SUBPIXEL
        y = np.round(np.array([a[1], b[1], c[1]]) * SUBPIXEL) / SUBPIXEL
        if np.abs(np.concatenate([x, y])).max() >= 2 ** 16:
            continue
        _, ibuf, counts = rasterize_triangles(soup(x, y), w, h, cull=False, counts=True)
        want = exact_coverage(x, y, w, h)
        assert np.array_equal(counts == 1, want) and counts.max() <= 1, (x, y)
        drawn += want.any()
    assert drawn > 100


def test_row_ranges_bound_the_drawn_pixels_and_the_next_clear(rng):
    """Scans into kept buffers with their row ranges: each range holds every pixel its scan
    drew (and no more than the triangles' spans, which a wide triangle's equal), and a scan
    after a larger one gives the buffers of a scan into fresh ones, bit for bit."""
    from brdfviz.raster.twins import SMALL_SPAN, all_rows
    w, h = 64, 48
    kept = np.empty((h, w)), np.empty((h, w), dtype=np.int32), all_rows(h, w)
    checked = 0
    for n, spread in ((40, 30), (6, 12), (1, 0), (0, 1), (25, 20), (8, 3)):
        x = np.round((rng.uniform(0, w - 10, (n, 1)) + rng.uniform(0, spread, (n, 3))) * 4) / 4
        y = np.round((rng.uniform(0, h - 8, (n, 1)) + rng.uniform(0, spread, (n, 3))) * 4) / 4
        if spread == 0:                             # one wide triangle
            x, y = np.array([[3.25, 40.5, 17.75]]), np.array([[2.5, 9.25, 30.0]])
        tris = soup(x, y, rng.uniform(1, 2, (n, 3)))
        zb, ib, cnt = rasterize_triangles(tris, w, h, cull=False, counts=True, buffers=kept)
        assert zb is kept[0] and ib is kept[1]
        fresh_z, fresh_i = rasterize_triangles(tris, w, h, cull=False)
        np.testing.assert_array_equal(ib, fresh_i)
        np.testing.assert_array_equal(zb.view(np.uint64), fresh_z.view(np.uint64))
        lo, hi = kept[2][:, 0], kept[2][:, 1]
        j = np.arange(w)
        inside = (j >= lo[:, None]) & (j < hi[:, None])
        assert np.all(cnt[~inside] == 0) and np.all(ib[~inside] == -1)
        # spans only (SMALL_SPAN columns or more): the ranges are the covered columns
        if np.all(np.ptp(x, axis=1) >= SMALL_SPAN + 3):
            checked += n > 0
            first = np.where(cnt.any(axis=1), np.argmax(cnt > 0, axis=1), w)
            last = np.where(cnt.any(axis=1), w - np.argmax(cnt[:, ::-1] > 0, axis=1), 0)
            np.testing.assert_array_equal(lo, first)
            np.testing.assert_array_equal(hi, last)
    assert checked >= 1 and (kept[2][:, 1] > kept[2][:, 0]).sum() > 10


def test_image_passes_within_the_row_ranges(rng):
    """The Gouraud and flat image passes given the scan's row ranges write what they write
    looking at every column, over an image that held anything (NaN) before, for a scan
    after a larger one."""
    from brdfviz.raster.kernels import flat_image_kernel, gouraud_image_kernel
    from brdfviz.raster.twins import all_rows
    w, h = 64, 48
    kept = np.empty((h, w)), np.empty((h, w), dtype=np.int32), all_rows(h, w)
    for n, spread in ((30, 15), (4, 30)):
        x = np.round((rng.uniform(0, w - 30, (n, 1)) + rng.uniform(0, spread, (n, 3))) * 4) / 4
        y = np.round((rng.uniform(0, h - 30, (n, 1)) + rng.uniform(0, spread, (n, 3))) * 4) / 4
        tris = soup(x, y, rng.uniform(1, 2, (n, 3)))
        _, ibuf = rasterize_triangles(tris, w, h, cull=False, buffers=kept)
    assert 0 < (kept[2][:, 1] > kept[2][:, 0]).sum() < h and (ibuf >= 0).sum() > 50
    faces = np.arange(3 * n).reshape(n, 3)
    for kernel, colour, args in (
            (gouraud_image_kernel, rng.uniform(0.1, 1, (3 * n, 3)),
             (tris["sx"], tris["sy"], tris["inv_w"], n, tris["bary"], tris["clipped_face"],
              faces)),
            (flat_image_kernel, rng.uniform(0.1, 1, (n, 3)), (n, tris["clipped_face"]))):
        got, want = (np.full((h * w, 3), np.nan, dtype=np.float32) for _ in range(2))
        kernel(ibuf, *args, colour, got, drawn=kept[2])
        kernel(ibuf, *args, colour, want)
        np.testing.assert_array_equal(got.view(np.uint32), want.view(np.uint32))
        assert np.array_equal(got.max(axis=1) > 0, (ibuf >= 0).reshape(-1))


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_vertices_off_the_grid_are_refused(backend):
    """The scan is exact on the 1/256 grid within 2**16 px only: a triangle drawn off it is
    refused, by the setup of either backend, with the number of such triangles."""
    from brdfviz.errors import ParameterError
    x, y = np.array([[1.0, 9.0, 1.0], [1.0, 9.0, 1.0]]), np.array([[1.0, 1.0, 9.0]] * 2)
    ok = rasterize_triangles(soup(x, y), 12, 12, cull=False, backend=backend)[1]
    assert (ok >= 0).sum() > 20
    for bad in (1.0 + 1 / 1024, 2.0 ** 16, np.nan):
        xb = x.copy()
        xb[:, 2] = bad
        with pytest.raises(ParameterError, match="2 triangles have a vertex off the 1/256"):
            rasterize_triangles(soup(xb, y), 12, 12, cull=False, backend=backend)
    xb = x.copy()
    xb[1] = [1.0 + 1 / 1024] * 3        # zero area: not drawn, so not refused
    assert np.array_equal(rasterize_triangles(soup(xb, y), 12, 12, cull=False,
                                              backend=backend)[1] >= 0, ok >= 0)
    xb[:, 2] = [1.0 + 1 / 1024, np.nan]   # culled (a back face) and not: NaN has no side
    with pytest.raises(ParameterError, match="^1 triangles have"):
        rasterize_triangles(soup(xb, y), 12, 12, cull=True, backend=backend)


PLASTIC = {"model": "sum", "components": [     # the default scene's material
    {"model": "lambert", "reflectance": [0.6, 0.08, 0.05]},
    {"model": "cook-torrance", "distribution": "ggx", "alpha": 0.15, "fresnel": "dielectric",
     "eta": 1.5}]}


@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_first_small_frame_takes_the_numpy_twins(monkeypatch, shading):
    """A RasterScene's first frame of a strategy in a small image runs the vertex stage, the
    setup, the scan, the fragments or points, the BRDF (the default scene's material here) and
    the image pass in numpy, the frames after it in numba: the same picture to the bit."""
    import brdfviz.raster.kernels as k
    from brdfviz.brdf.base import BRDF
    from brdfviz.raster import RasterScene
    scene = scene_from_dict({"camera": {"width": 64, "height": 48, "eye": [0.3, 0.2, 2.2]},
                             "objects": [{"type": "sphere", "material": "m"}],
                             "materials": {"m": PLASTIC},
                             "lights": [{"type": "point", "position": [-2, 2, 3],
                                         "intensity": 20}], "ambient": {"color": 0.05}})
    rs = RasterScene(scene, tessellation=24)
    calls = []
    for name in ("project_kernel", "classify_kernel", "setup_kernel", "raster_kernel",
                 "fragment_kernel", "point_kernel", "add_scatter_kernel", "gouraud_image_kernel",
                 "flat_image_kernel"):
        monkeypatch.setattr(k, name, lambda *a, _f=getattr(k, name), _n=name, **kw:
                            calls.append(_n) or _f(*a, **kw))
    monkeypatch.setattr(BRDF, "_numba", lambda self, *a, _f=BRDF._numba:
                        calls.append(self.name) or _f(self, *a))
    other = "flat" if shading != "flat" else "phong"
    first = rs.render(shading)
    rs.render(other)                    # another strategy's first frame: numpy too
    assert calls == [] and (first > 0).mean() > 0.3
    second = rs.render(shading)
    stage = {"phong": ["fragment_kernel"], "gouraud": ["point_kernel"],
             "flat": ["point_kernel"]}[shading]
    image = {"phong": [], "gouraud": ["gouraud_image_kernel"],
             "flat": ["flat_image_kernel"]}[shading]
    assert calls == ["project_kernel", "classify_kernel", "setup_kernel", "raster_kernel",
                     *stage, "lambert", "cook-torrance", "add_scatter_kernel", *image]
    np.testing.assert_array_equal(first.view(np.uint32), second.view(np.uint32))


def test_first_frame_beyond_the_numpy_scans_budget(monkeypatch):
    """A small first frame whose triangles' boxes exceed the numpy scan's budget: the numpy
    setup once, then numba's scan (no numpy scan written), and the picture of the second
    frame to the bit."""
    import brdfviz.raster.kernels as k
    import brdfviz.raster.twins as twins
    from brdfviz.raster import RasterScene
    scene = scene_from_dict({"camera": {"width": 64, "height": 48, "eye": [0.3, 0.2, 2.2]},
                             "objects": [{"type": "sphere", "material": "m"}],
                             "materials": {"m": PLASTIC},
                             "lights": [{"type": "point", "position": [-2, 2, 3],
                                         "intensity": 20}]})
    rs = RasterScene(scene, tessellation=24)
    calls = []
    monkeypatch.setattr(twins, "SCAN_CANDIDATES", 0)
    for module, name in ((twins, "setup_numpy"), (k, "setup_numpy"), (k, "raster_kernel")):
        monkeypatch.setattr(module, name, lambda *a, _f=getattr(module, name), _n=name:
                            calls.append(_n) or _f(*a))
    first = rs.render("phong")
    assert calls == ["setup_numpy", "setup_numpy", "raster_kernel"]   # twins', then kernels'
    assert (first > 0).mean() > 0.3
    np.testing.assert_array_equal(first.view(np.uint32), rs.render("phong").view(np.uint32))


@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_nothing_in_view_and_ambient_only(shading):
    """A camera looking away from the mesh draws a black image with every strategy (flat
    raised a shape mismatch when no face was drawn); with ambient light only, the ambient
    term everywhere the sphere is drawn. Numpy's first frame and numba's second agree."""
    from brdfviz.raster import RasterScene
    base = {"objects": [{"type": "sphere", "material": "m"}],
            "materials": {"m": {"model": "blinn-phong", "ka": 0.2}}}
    away = scene_from_dict({**base, "camera": {"width": 40, "height": 30, "eye": [0, 0, 3],
                                               "target": [0, 0, 6]},
                            "lights": [{"type": "point", "position": [0, 0, 5]}]})
    rs = RasterScene(away, tessellation=16)
    for _ in range(2):
        assert not rs.render(shading).any()
    ambient = scene_from_dict({**base, "camera": {"width": 40, "height": 30, "eye": [0, 0, 6]},
                               "ambient": {"color": 0.5}})
    rs = RasterScene(ambient, tessellation=16)
    first, second = rs.render(shading), rs.render(shading)
    drawn = first.max(axis=-1) > 0
    assert 0.2 < drawn.mean() < 0.9
    np.testing.assert_array_equal(first[drawn], np.float32(0.1))
    np.testing.assert_array_equal(first.view(np.uint32), second.view(np.uint32))


def test_point_and_image_twins_equal_the_kernels():
    """point_numpy, gouraud_image_numpy and flat_image_numpy against their kernels, to the
    bit: every kind of light, vertices and face centroids (a degenerate face among them,
    whose normal vanishes), the camera-up frame, clipped triangles in the image passes."""
    from brdfviz.raster import RasterScene
    from brdfviz.raster.kernels import flat_image_kernel, gouraud_image_kernel, point_kernel
    from brdfviz.raster.twins import flat_image_numpy, gouraud_image_numpy, point_numpy
    from brdfviz.raster.mesh import Mesh
    from test_lights_kernels import EVERY_LIGHT
    scene = scene_from_dict({"camera": {"width": 64, "height": 48, "eye": [0, 0, 0],
                                        "target": [0, -0.3, -1], "fov_deg": 60},
                             "materials": {"m": {"model": "lambert"}}, "lights": EVERY_LIGHT})
    v, f = _plane_quad(z_near=+3.0, z_far=-12.0)
    v = np.concatenate([v, [[0.5, -1, -2], [0.7, -1, -2]]])
    f = np.concatenate([f, [[4, 5, 4]]])                     # zero area
    n = np.tile([0.1, 1.0, 0.2], (6, 1)) / np.sqrt(1.05)
    rs = RasterScene(scene, meshes=[(Mesh(v, f, n), make_brdf("lambert"))])
    plan, cam = rs.plans[0], rs.camera
    table, intensity = plan.light_table()
    lit = table[:, 0] != 0
    for up in (np.zeros(3), cam.basis[1]):
        for faces in (np.zeros((0, 3), dtype=np.int64), f):
            m = len(faces) or len(v)
            want = [np.empty((m, 3)), np.empty((len(table), m, 3)),
                    np.empty((len(table), m, 3)), np.empty(m, dtype=bool)]
            point_kernel(v, n, faces, cam.eye, -cam.basis[2], up, True, table, intensity,
                         *want)
            got = point_numpy(v, n, faces, cam.eye, -cam.basis[2], up, True, plan.lights, 3)
            assert got[3].tolist() == want[3].tolist() == [True] * (m - 1) + [len(faces) == 0]
            # wo, wi, and e of the lights that are not directional (the kernel's only)
            for a, b in ((want[0], got[0]), (want[1], got[1]), (want[2][lit], got[2][lit])):
                np.testing.assert_array_equal(a.view(np.uint8), b.view(np.uint8))
    tris, ibuf = rs._raster()
    assert len(tris["clipped_face"]) > 0 and (ibuf >= 0).mean() > 0.2
    rng = np.random.default_rng(3)
    for kernel, twin, colour in (
            (gouraud_image_kernel, gouraud_image_numpy, rng.uniform(0, 1, (len(v), 3))),
            (flat_image_kernel, flat_image_numpy, rng.uniform(0, 1, (len(f), 3)))):
        args = ((ibuf, tris["sx"], tris["sy"], tris["inv_w"], tris["n_faces"], tris["bary"],
                 tris["clipped_face"], f, colour) if kernel is gouraud_image_kernel else
                (ibuf, tris["n_faces"], tris["clipped_face"], colour))
        want = np.full((ibuf.size, 3), np.nan, dtype=np.float32)
        got = np.full((ibuf.size, 3), np.nan, dtype=np.float32)
        kernel(*args, want)
        twin(*args, got)
        np.testing.assert_array_equal(want.view(np.uint32), got.view(np.uint32))


def test_first_frame_within_a_float32_ulp_where_the_numpy_brdf_differs():
    """Gold (Cook-Torrance with the conductor's Fresnel), whose numpy reference differs from
    its kernel in the last bits of float64 (rtol 1e-12 is what tests/test_kernels.py holds;
    1.3e-15 measured): the first frame (numpy) is the second (numba) within one float32 ulp."""
    from brdfviz.raster import RasterScene
    scene = scene_from_dict({"camera": {"width": 64, "height": 48, "eye": [0.3, 0.2, 3]},
                             "objects": [{"type": "sphere", "material": "m"}],
                             "materials": {"m": {"model": "cook-torrance", "alpha": 0.2,
                                                 "fresnel": "conductor",
                                                 "eta": [0.143036, 0.375307, 1.44205],
                                                 "k": [3.983, 2.38556, 1.60336]}},
                             "lights": [{"type": "point", "position": [-2, 2, 3],
                                         "intensity": 20},
                                        {"type": "directional", "direction": [1, 0, -1]}]})
    rs = RasterScene(scene, tessellation=24)
    first, second = rs.render(), rs.render()
    assert (first > 0).mean() > 0.3
    assert np.all(np.abs(first - second) <= np.spacing(np.maximum(first, second)))


def _fragments_both(rs):
    """The fragment pass of a RasterScene's frame by the kernel and by its numpy twin."""
    tris, ibuf = rs._raster()
    got = {b: [a.copy() for a in rs._phong_fragments(tris, ibuf, b)] for b in ("numba", "numpy")}
    return got, rs.plans[0].light_table()[0]


@pytest.mark.parametrize("case", ["perspective", "orthographic", "near-plane", "tangent-up",
                                  "no-normals"])
def test_fragment_numpy_equals_the_kernel(case):
    """fragment_numpy against the fragment kernel, to the bit: every kind of light, both
    cameras, triangles clipped at the near plane, the camera-up tangent frame (anisotropic
    materials) and a mesh whose vertex normals vanish (the face normals then)."""
    from brdfviz.raster import RasterScene
    from brdfviz.raster.mesh import Mesh
    from test_lights_kernels import EVERY_LIGHT
    cam = {"width": 64, "height": 48, "eye": [0.3, 0.2, 5]}
    if case == "orthographic":
        cam.update(type="orthographic", view_width=2.5)
    if case == "near-plane":
        cam.update(eye=[0, 0, 0], target=[0, -0.3, -1], fov_deg=60)
    scene = scene_from_dict({"camera": cam, "objects": [{"type": "sphere", "material": "m"}],
                             "materials": {"m": {"model": "lambert"}},
                             "lights": EVERY_LIGHT})
    meshes = None
    if case == "no-normals":
        m = uv_sphere(10)
        meshes = [(Mesh(m.vertices, m.faces, np.zeros_like(m.normals)), make_brdf("lambert"))]
    if case == "near-plane":                    # a floor from behind the camera to far ahead
        v, f = _plane_quad(z_near=+3.0, z_far=-12.0)
        n = np.tile([0.1, 1.0, 0.2], (4, 1)) / np.sqrt(1.05)
        meshes = [(Mesh(v, f, n), make_brdf("lambert"))]
    rs = RasterScene(scene, tessellation=12, meshes=meshes)
    if case == "tangent-up":
        rs.frame_up = np.asarray(rs.camera.basis[1], dtype=np.float64)
    got, table = _fragments_both(rs)
    tris = rs._raster()[0]
    if case == "near-plane":
        assert len(tris["clipped_face"]) > 0
    assert len(got["numba"][0]) > 300 and np.any(rs.frame_up) == (case == "tangent-up")
    lit = table[:, 0] != 0                      # the kernel leaves a directional light's e
    for i, (a, b) in enumerate(zip(got["numba"], got["numpy"])):
        if i == 4:
            a, b = a[lit], b[lit]
        assert a.dtype == b.dtype and a.shape == b.shape, i
        np.testing.assert_array_equal(a.view(np.uint8), b.view(np.uint8), err_msg=str(i))


class TestInBands:
    """kernels.in_bands: every index of range(n) in exactly one band, on several threads,
    and a band's error raised on the calling thread."""

    @staticmethod
    def _marker():
        import numba

        @numba.njit(nogil=True)
        def mark(lo, hi, out, seen):
            for i in range(lo, hi):
                out[i] += 1
            seen[lo] = hi - lo

        return mark

    @pytest.mark.parametrize("threads", [1, 2])
    @pytest.mark.parametrize("n, tasks", [(0, None), (1, None), (5, 3), (37, None), (37, 37),
                                          (37, 100), (1000, 7)])
    def test_every_index_once(self, threads, n, tasks):
        import numba

        from brdfviz.raster.kernels import in_bands
        mark = self._marker()
        out, seen = np.zeros(n, dtype=np.int64), np.zeros(n + 1, dtype=np.int64)
        before = numba.get_num_threads()
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        try:
            in_bands(mark, n, out, seen, tasks=tasks)
        finally:
            numba.set_num_threads(before)
        assert np.all(out == 1)
        assert seen.sum() == n
        if numba.config.NUMBA_NUM_THREADS == 1 or threads == 1 or n <= 1:
            assert seen[0] == n                  # one call over all of range(n)
        else:
            from brdfviz.kernels.brdf import BANDS_PER_THREAD
            assert np.count_nonzero(seen) == min(n, tasks or BANDS_PER_THREAD * threads)

    def test_a_band_error_is_raised_here(self):
        import numba

        from brdfviz.raster.kernels import in_bands

        def kernel(lo, hi):
            if lo <= 20 < hi:
                raise ValueError(f"band {lo}-{hi}")
        before = numba.get_num_threads()
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        try:
            with pytest.raises(ValueError, match="band"):
                in_bands(kernel, 40, tasks=8)
        finally:
            numba.set_num_threads(before)


def several_threads(monkeypatch):
    """Have a small test image take the paths of images of at least ``PARALLEL_PIXELS``
    pixels (several threads, the one-pass image writes)."""
    import brdfviz.raster.twins as tw
    monkeypatch.setattr(tw, "PARALLEL_PIXELS", 0)


def test_fragment_pass_serial_equals_parallel_bit_for_bit(monkeypatch):
    """The fragment pass on the calling thread (small images) and in bands of rows on two
    threads (large ones; one compiled function): the same fragments, wo, wi and irradiance,
    to the bit, with every kind of light."""
    import numba

    import brdfviz.raster.kernels as k
    import brdfviz.raster.twins as tw
    from brdfviz.raster import RasterScene
    from test_lights_kernels import EVERY_LIGHT
    scene = scene_from_dict({"camera": {"width": 64, "height": 48, "eye": [0.3, 0.2, 5]},
                             "objects": [{"type": "sphere", "material": "m"}],
                             "materials": {"m": {"model": "lambert"}},
                             "lights": EVERY_LIGHT})
    rs = RasterScene(scene, tessellation=12)
    tris, ibuf = rs._raster()
    bands = []
    monkeypatch.setattr(k, "_fragment_rows", lambda lo, hi, *a, _f=k._fragment_rows:
                        bands.append((lo, hi)) or _f(lo, hi, *a))
    got, threads = {}, numba.get_num_threads()
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    try:
        for name, limit in (("serial", ibuf.size + 1), ("parallel", 0)):
            monkeypatch.setattr(tw, "PARALLEL_PIXELS", limit)
            got[name] = [a.copy() for a in rs._phong_fragments(tris, ibuf)]
    finally:
        numba.set_num_threads(threads)
    if numba.config.NUMBA_NUM_THREADS > 1:       # one call, then bands covering every row
        rows = sorted(bands[1:])
        assert bands[0] == (0, 48) and len(rows) > 1 and rows[0][0] == 0 and rows[-1][1] == 48
        assert all(a[1] == b[0] for a, b in zip(rows, rows[1:]))
    assert len(got["serial"][0]) > 500
    for a, b in zip(got["serial"], got["parallel"]):
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a.view(np.uint8), b.view(np.uint8))
