r"""From world space to the screen: view, projection, clipping in homogeneous space, viewport.

The camera is :class:`brdfviz.scene.Camera` with the pixel convention of
:mod:`brdfviz.sphere` (the analytic renderer), so both draw the same thing at the same pixel:

* view: x_c = (p - eye)·right, y_c = (p - eye)·up, z_c = (p - eye)·forward (depth);
* projection to homogeneous clip coordinates h = (X, Y, W, z_c) with X = x_c / h_x,
  Y = y_c / h_y, W = z_c (perspective; h_x = tan(fov/2), h_y = h_x H / W) or W = 1
  (orthographic; h_x = view_width / 2). X / W and Y / W are in [-1, 1] on the image;
* viewport: s_x = (X / W + 1) W_px / 2, s_y = (1 - Y / W) H_px / 2 (row 0 at the top), so the
  centre of pixel (i, j) is (j + ½, i + ½) as in ``render_sphere``. 1/W (perspective) is affine
  in screen space, and so is the depth key: -1/z_c (perspective) or z_c (orthographic),
  smaller nearer.

Clipping (Sutherland & Hodgman 1974, in homogeneous space as Blinn & Newell 1978) is against
the near plane z_c >= ``near`` and a guard band |X / W|, |Y / W| <= ``GUARD_PX`` pixels' worth,
which keeps every screen coordinate below 2**16 px so the rasterizer's edge functions are exact
on its 1/256-pixel grid. Triangles wholly outside any plane of the view (or the near plane) are
dropped; the few others that cross a clipping plane are cut into a fan of triangles, each
vertex carrying its barycentric coordinates in the original triangle, so attributes are still
interpolated from the original vertices.

References
----------
Sutherland, I. E. & Hodgman, G. W. (1974). Reentrant Polygon Clipping. CACM 17(1), 32-42.
Blinn, J. F. & Newell, M. E. (1978). Clipping Using Homogeneous Coordinates. SIGGRAPH '78,
245-251.
Van Oosterom, A. & Strackee, J. (1983). The Solid Angle of a Plane Triangle. IEEE Trans.
Biomedical Engineering BME-30(2), 125-126.

Examples
--------
>>> from brdfviz.scene_file import scene_from_dict
>>> cam = scene_from_dict({"camera": {"fov_deg": 90, "width": 4, "height": 4}}).camera
>>> sx, sy, depth, inv_w = screen(cam, clip_coords(cam, [[0, 0, 0.0], [8, 8, -3]]))
>>> [(a.round(9) + 0).tolist() for a in (sx, sy, inv_w)]   # the target at the centre, then a corner
[[2.0, 4.0], [2.0, 0.0], [0.2, 0.125]]
"""

import math

import numpy as np

from ..errors import InputError
from .twins import SUBPIXEL         # vertices are snapped to 1/SUBPIXEL pixel

__all__ = ["view_coords", "clip_coords", "screen", "near_distance", "prepare_triangles",
           "face_of", "check_outside",
           "winding_number", "GUARD_PX", "SUBPIXEL"]

GUARD_PX = 1 << 15         #: the guard band: screen coordinates stay in (-2**16, 2**16)
NEAR_FRACTION = 1e-3       #: the near plane at this fraction of |target - eye|


def near_distance(camera):
    """Distance of the near plane: ``NEAR_FRACTION`` |target - eye|."""
    return NEAR_FRACTION * float(np.linalg.norm(camera.target - camera.eye))


def view_coords(camera, points):
    """(N, 3) camera coordinates (x right, y up, z forward = depth) of world points (N, 3)."""
    d = np.asarray(points, dtype=np.float64) - camera.eye
    return np.stack([d[:, 0] * e[0] + d[:, 1] * e[1] + d[:, 2] * e[2] for e in camera.basis],
                    axis=-1)


def clip_coords(camera, points):
    """(N, 4) homogeneous clip coordinates (X, Y, W, z_c) of world points (see module doc)."""
    v = view_coords(camera, points)
    hx, hy = camera.half_extent
    w = v[:, 2] if camera.type == "perspective" else np.ones(len(v))
    return np.stack([v[:, 0] / hx, v[:, 1] / hy, w, v[:, 2]], axis=-1)


def screen(camera, h):
    """(s_x, s_y, depth, inv_w) of clip coordinates h (..., 4) with W > 0: the viewport transform,
    the depth key (smaller nearer) and inv_w = 1/W, all affine in screen space."""
    h = np.asarray(h, dtype=np.float64)
    inv_w = 1.0 / h[..., 2]
    sx = (h[..., 0] * inv_w + 1.0) * (camera.width / 2)
    sy = (1.0 - h[..., 1] * inv_w) * (camera.height / 2)
    depth = -inv_w if camera.type == "perspective" else h[..., 3]
    return sx, sy, depth, inv_w


def _planes(camera, near):
    """Clip planes as (4,) vectors c, inside where c·h >= 0; then the view planes (reject only)."""
    gx = 1 + 2 * GUARD_PX / camera.width
    gy = 1 + 2 * GUARD_PX / camera.height
    mx, my = 1 + 2 / camera.width, 1 + 2 / camera.height       # one pixel beyond the edge
    clip = [(0, 0, 0, 1.0, -near)]
    clip += [(-1, 0, gx, 0, 0), (1, 0, gx, 0, 0), (0, -1, gy, 0, 0), (0, 1, gy, 0, 0)]
    view = [(-1, 0, mx, 0, 0), (1, 0, mx, 0, 0), (0, -1, my, 0, 0), (0, 1, my, 0, 0)]
    return np.array(clip), np.array(view)


def _distance(h, plane):
    """c·(h, 1), in the order the numba kernel sums."""
    return h[..., 0] * plane[0] + h[..., 1] * plane[1] + h[..., 2] * plane[2] \
        + h[..., 3] * plane[3] + plane[4]


def _clip_polygon(h, bary, planes):
    """Sutherland-Hodgman: the polygon (h (n, 4), bary (n, 3)) cut by each plane in turn."""
    for plane in planes:
        if len(h) == 0:
            break
        d = _distance(h, plane)
        out_h, out_b = [], []
        for k in range(len(h)):
            k1 = (k + 1) % len(h)
            if d[k] >= 0:
                out_h.append(h[k])
                out_b.append(bary[k])
            if (d[k] >= 0) != (d[k1] >= 0):
                t = d[k] / (d[k] - d[k1])
                out_h.append(h[k] + t * (h[k1] - h[k]))
                out_b.append(bary[k] + t * (bary[k1] - bary[k]))
        h, bary = np.array(out_h).reshape(-1, 4), np.array(out_b).reshape(-1, 3)
    return h, bary


def prepare_triangles(camera, vertices, faces, near=None, *, backend="numba", alloc=None):
    """Screen-space triangles for the rasterizer: culled to the view, clipped, snapped.

    Parameters
    ----------
    camera : brdfviz.scene.Camera
    vertices : numpy.ndarray, (V, 3) world space
    faces : numpy.ndarray, (F, 3) int
    near : float, optional
        Near-plane distance (default :func:`near_distance`).
    backend : {"numba", "numpy"}, optional
        The vertex stage in :mod:`brdfviz.raster.kernels` (default) or this module's numpy.
    alloc : callable, optional
        ``alloc(name, shape, dtype)`` -> an uninitialized array for the numba backend's
        per-vertex and per-face arrays (default ``numpy.empty``): a scene that renders frame
        after frame keeps them (:meth:`brdfviz.raster.RasterScene._scratch`), since fresh
        ones cost page faults on first touch whenever the allocator has given their memory
        back to the system (measured at 200k triangles with VTK in the same process: 2.6-3.4
        thousand faults per frame, the vertex stage and scan 20-21 ms instead of 12.5 ms;
        issue #13).

    Returns
    -------
    dict
        ``sx, sy, depth, inv_w`` (T, 3) float64 (s_x, s_y snapped to 1/SUBPIXEL pixel): the first
        ``n_faces`` = F rows are the faces themselves (all zero, so of zero area and not drawn,
        for a face outside the view or crossing a clip plane); then the triangles cut from the
        faces that cross a clip plane, with ``clipped_face`` (T - F,) their face and ``bary``
        (T - F, 3, 3) row k = the barycentric coordinates of their vertex k in that face.
    """
    near = near_distance(camera) if near is None else float(near)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    clip_planes, view_planes = _planes(camera, near)
    planes = np.ascontiguousarray(np.concatenate([clip_planes, view_planes]))
    n = len(faces)
    if backend == "numba":
        from . import kernels      # here: the numpy backend runs without numba (raster.twins)
        right, up, forward = camera.basis
        hx, hy = camera.half_extent
        alloc = alloc or (lambda name, shape, dtype: np.empty(shape, dtype=dtype))
        h = alloc("vertex_h", (len(vertices), 4), np.float64)
        code = alloc("vertex_code", (len(vertices),), np.int64)
        sxy = alloc("vertex_sxy", (len(vertices), 4), np.float64)
        kernels.project_kernel(vertices, camera.eye, right, up, forward, hx, hy,
                               camera.type == "perspective", planes, camera.width,
                               camera.height, float(SUBPIXEL), h, code, sxy)
        sx, sy, depth, inv_w = (alloc(name, (n, 3), np.float64)
                                for name in ("sx", "sy", "depth", "inv_w"))
        status = alloc("face_status", (n,), np.int8)
        kernels.classify_kernel(code, sxy, faces, (1 << len(clip_planes)) - 1, sx, sy, depth,
                                inv_w, status)
    else:
        h = clip_coords(camera, vertices)
        out = np.stack([_distance(h, plane) < 0 for plane in planes])[:, faces]   # (P, F, 3)
        count = out.sum(axis=2)
        status = np.where((count == 3).any(axis=0), 0,
                          np.where((count[:len(clip_planes)] > 0).any(axis=0), 2, 1))
        with np.errstate(divide="ignore", invalid="ignore"):    # W <= 0: not kept
            sx, sy, depth, inv_w = (a[faces] for a in screen(camera, h))
            sx, sy = _snap(sx), _snap(sy)
        bad = status != 1
        sx[bad], sy[bad], depth[bad], inv_w[bad] = 0.0, 0.0, 0.0, 1.0
    extra_h, extra_b, extra_f = [], [], []
    eye3 = np.eye(3)
    for f in np.flatnonzero(status == 2):
        ph, pb = _clip_polygon(h[faces[f]], eye3, clip_planes)
        for k in range(1, len(ph) - 1):                      # a fan
            extra_h.append(ph[[0, k, k + 1]])
            extra_b.append(pb[[0, k, k + 1]])
            extra_f.append(f)
    if extra_h:
        ex, ey, ed, eq = screen(camera, np.array(extra_h))
        sx, sy = np.concatenate([sx, _snap(ex)]), np.concatenate([sy, _snap(ey)])
        depth, inv_w = np.concatenate([depth, ed]), np.concatenate([inv_w, eq])
    return {"sx": sx, "sy": sy, "depth": depth, "inv_w": inv_w, "n_faces": n,
            "clipped_face": np.array(extra_f, dtype=np.int64),
            "bary": np.array(extra_b, dtype=np.float64).reshape(-1, 3, 3)}


def _snap(x):
    """To the 1/SUBPIXEL grid (half up, as the numba kernel)."""
    return np.floor(x * SUBPIXEL + 0.5) / SUBPIXEL


def face_of(tris, tri):
    """The original face of each rasterized triangle index ``tri``."""
    tri = np.asarray(tri, dtype=np.int64)
    n = tris["n_faces"]
    return np.where(tri < n, tri, tris["clipped_face"][np.maximum(tri - n, 0)]
                    if len(tris["clipped_face"]) else tri)


def winding_number(vertices, faces, point):
    """Generalized winding number of a closed triangle mesh about a point: Σ Ω_f / 4π with the
    signed solid angles Ω_f of Van Oosterom & Strackee (1983); ±1 inside, 0 outside.

    Examples
    --------
    >>> from brdfviz.raster.mesh import icosphere
    >>> m = icosphere(1)
    >>> round(winding_number(m.vertices, m.faces, [0, 0, 0.2]), 6), round(winding_number(m.vertices, m.faces, [0, 0, 3]), 6)
    (1.0, 0.0)
    """
    a, b, c = (vertices[faces[:, k]] - np.asarray(point, dtype=np.float64) for k in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb
           + np.einsum("ij,ij->i", b, c) * la)
    return float(np.sum(2 * np.arctan2(num, den)) / (4 * math.pi))


def check_outside(camera, mesh):
    """InputError if the camera's eye is inside the closed mesh (winding number above ½):
    with back faces culled it would see nothing of it."""
    w = winding_number(mesh.vertices, mesh.faces, camera.eye)
    if abs(w) > 0.5:
        raise InputError(f"the camera eye {camera.eye.tolist()} is inside the mesh "
                         f"{mesh.name} (winding number {w:.2f}); move the camera outside it")
