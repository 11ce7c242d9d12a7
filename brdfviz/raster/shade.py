r"""The lecture's three shading strategies on rasterized fragments, all through one
:class:`brdfviz.shading.ShadingPlan` (the shading maths is written once, in brdfviz.shading).

* ``flat`` — once per triangle: the radiance at the centroid with the face normal
  (b - a) x (c - a), given to every pixel of the triangle (Bouknight 1970). Facets show.
* ``gouraud`` — once per vertex: the radiance at each vertex with its vertex normal, the
  colours interpolated across the triangle (Gouraud 1971). A highlight smaller than a triangle
  that falls between vertices is smeared or missed.
* ``phong`` — once per pixel: position and normal interpolated (perspective-correctly, like
  every attribute here), the normal renormalized, the full model evaluated per pixel
  (Phong 1975).

A fragment is (face, barycentric coordinates b in that face), from
:func:`brdfviz.raster.kernels.resolve`. :func:`shade_phong` goes through
``ShadingPlan.shade`` and is the reference, as are :func:`shade_gouraud` and
:func:`shade_flat`; the renderer uses fused paths that the tests hold equal to them: per
pixel, interpolation, view direction, local frame and every light's direction and
irradiance (directional, point, spot: :mod:`brdfviz.kernels.lights`) in one numba pass over
the triangle buffer (:func:`brdfviz.raster.kernels.fragment_kernel`), then the BRDF per light
written into the image (:func:`shade_into`) — or, for one analytic material in an image of
at least ``FUSED_PIXELS`` pixels, all of that and the BRDF's row function in one pass with no
per-fragment arrays (:func:`fused_phong`, :func:`brdfviz.raster.kernels.fused_kernel`, which
interpolates through screen-space planes, :func:`brdfviz.raster.kernels.plane_kernel`: within
a few float64 ulp of the fragment kernel, the same float32 image in the tests); per vertex
and per face, the same for the vertices or face centroids the scan conversion may draw
(:func:`shade_points`), then one pass over the triangle buffer that interpolates or copies
the colours
(:func:`brdfviz.raster.kernels.gouraud_image_kernel`, ``flat_image_kernel``). The view
direction wo is toward the eye (perspective) or -forward (orthographic). Anisotropic materials get the tangent camera-up x n, as
:mod:`brdfviz.sphere` does, so a tessellated sphere and the analytic one share their frame;
isotropic ones (:func:`isotropic`), whose radiance does not depend on the frame, get the
cheaper frame of Duff et al. (2017) (:func:`frame_up`).

References
----------
Bouknight, W. J. (1970). A Procedure for Generation of Three-Dimensional Half-Toned Computer
Graphics Presentations. CACM 13(9), 527-536.
Gouraud, H. (1971). Continuous Shading of Curved Surfaces. IEEE Trans. Computers C-20(6),
623-629.
Phong, B. T. (1975). Illumination for Computer Generated Pictures. CACM 18(6), 311-317.
Duff, T., Burgess, J., Christensen, P., Hery, C., Kensler, A., Liani, M. & Villemin, R.
(2017). Building an Orthonormal Basis, Revisited. JCGT 6(1), 1-8.
"""

import numpy as np

from ..errors import ParameterError
from ..shading import f_cos_into
from .twins import add_scatter_numpy, point_numpy

__all__ = ["STRATEGIES", "shade_flat", "shade_gouraud", "shade_phong", "shade_fragments",
           "shade_local", "shade_into", "shade_points", "view_directions",
           "frame_up", "fused_phong"]

STRATEGIES = ("flat", "gouraud", "phong")


def view_directions(camera, points):
    """Unit directions toward the viewer at world points (N, 3)."""
    if camera.type == "perspective":
        wo = camera.eye - points
        return wo / np.linalg.norm(wo, axis=1)[:, None]
    return np.broadcast_to(-camera.basis[2], points.shape)


def _tangents(camera, normals):
    up = camera.basis[1]
    return np.cross(np.broadcast_to(up, normals.shape), normals)


def _interpolate(values, faces, bary):
    """Σ_k b_k values[faces[:, k]]: (F, ...) from per-vertex values."""
    out = bary[:, 0, None] * values[faces[:, 0]]
    out += bary[:, 1, None] * values[faces[:, 1]]
    out += bary[:, 2, None] * values[faces[:, 2]]
    return out


def _shade(plan, camera, points, normals):
    return plan.shade(points, normals, view_directions(camera, points),
                      _tangents(camera, normals))


def shade_flat(mesh, plan, camera, face, bary=None):
    """Radiance (F, C) of fragments of ``face``: one evaluation per distinct face, at its
    centroid with its face normal."""
    used = np.zeros(len(mesh.faces), dtype=bool)
    used[face] = True
    which = np.flatnonzero(used)
    tri = mesh.vertices[mesh.faces[which]]                       # (U, 3, 3)
    centroid = tri.mean(axis=1)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    colour = np.zeros((len(mesh.faces), plan.channels))
    colour[which] = _shade(plan, camera, centroid, normal)
    return colour[face]


def shade_gouraud(mesh, plan, camera, face, bary):
    """Radiance (F, C): the vertices of the faces drawn are shaded with their vertex normals,
    the colours interpolated with the fragments' barycentrics."""
    used_faces = np.zeros(len(mesh.faces), dtype=bool)
    used_faces[face] = True
    used = np.zeros(len(mesh.vertices), dtype=bool)
    used[mesh.faces[used_faces].ravel()] = True
    which = np.flatnonzero(used)
    colour = np.zeros((len(mesh.vertices), plan.channels))
    colour[which] = _shade(plan, camera, mesh.vertices[which], mesh.normals[which])
    from .kernels import interpolate_kernel
    out = np.empty((len(face), plan.channels))
    interpolate_kernel(colour, mesh.faces, np.ascontiguousarray(face, dtype=np.int64),
                       np.ascontiguousarray(bary, dtype=np.float64), out)
    return out


def shade_phong(mesh, plan, camera, face, bary):
    """Radiance (F, C): position and normal interpolated per fragment and the normal
    renormalized (where the interpolated normal vanishes, the face normal), shaded per pixel."""
    f = mesh.faces[face]
    points = _interpolate(mesh.vertices, f, bary)
    normals = _interpolate(mesh.normals, f, bary)
    small = np.einsum("ij,ij->i", normals, normals) < 1e-24
    if small.any():
        v = mesh.vertices[f[small]]
        normals[small] = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    return _shade(plan, camera, points, normals)


_SHADERS = {"flat": shade_flat, "gouraud": shade_gouraud, "phong": shade_phong}


def shade_fragments(strategy, mesh, plan, camera, face, bary):
    """Radiance (F, C) of fragments (face indices into ``mesh.faces``, barycentrics (F, 3))
    with the strategy ``flat``, ``gouraud`` or ``phong``."""
    try:
        shader = _SHADERS[strategy]
    except (KeyError, TypeError):
        raise ParameterError(f"shading={strategy!r} is not one of {', '.join(STRATEGIES)}") \
            from None
    return shader(mesh, plan, camera, face, bary)


def shade_local(plan, wi, e, wo_local, *, backend="numba"):
    """Σ_i f_cos(wi_i, wo) E_i + k_a c_a (N, C) float64 of points whose wo and lights are in
    their tangent frames (:func:`brdfviz.raster.kernels.fragment_kernel`): :func:`shade_into`
    into a fresh array."""
    out = np.empty((len(wo_local), plan.channels))
    shade_into(out, np.arange(len(wo_local)), plan, wi, e, wo_local, backend=backend)
    return out


def frame_up(plans, camera):
    """The ``up`` the fragment kernels build tangent frames from: the camera's up (tangent
    up x n, as :mod:`brdfviz.sphere`) when a material of ``plans`` may be anisotropic
    (``BRDF.isotropic`` False: tabulated tables too, whose bins could flip with a rounding),
    else (0, 0, 0): the cheaper frame of Duff et al. (2017)
    (:func:`brdfviz.kernels.lights.frame`)."""
    if all(p.brdf.isotropic for p in plans if p is not None):
        return np.zeros(3)
    return np.asarray(camera.basis[1], dtype=np.float64)


def shade_points(plan, camera, vertices, normals, faces=None, *, backend="numba"):
    """Radiance (N, C) float64 as ``ShadingPlan.shade`` with the tangents camera-up x n
    (:func:`_shade`) through the fused kernels (:func:`brdfviz.raster.kernels.point_kernel`,
    :func:`shade_into`): at the vertices with their normals (Gouraud), or with ``faces`` at
    the faces' centroids with their face normals (flat). Points whose normal vanishes
    (degenerate faces, never drawn) get 0. ``backend`` "numpy": the kernel's twin
    :func:`brdfviz.raster.twins.point_numpy` and the BRDF's numpy reference."""
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    normals = np.ascontiguousarray(normals, dtype=np.float64)
    faces = np.zeros((0, 3), dtype=np.int64) if faces is None else \
        np.ascontiguousarray(faces, dtype=np.int64)
    n = len(faces) if len(faces) else len(vertices)
    right, up, forward = camera.basis
    eye, perspective = np.asarray(camera.eye, dtype=np.float64), camera.type == "perspective"
    if backend == "numpy":
        wo, wi, e, ok = point_numpy(vertices, normals, faces, eye, -forward, up, perspective,
                                    plan.lights, plan.channels)
    else:
        from .kernels import point_kernel
        table, intensity = plan.light_table()
        wo, wi = np.empty((n, 3)), np.empty((len(table), n, 3))
        e = np.empty((len(table), n, plan.channels))
        ok = np.empty(n, dtype=np.bool_)
        point_kernel(vertices, normals, faces, eye, -forward, up, perspective, table,
                     intensity, wo, wi, e, ok)
    out = shade_local(plan, wi, e, wo, backend=backend)
    out[~ok] = 0.0
    return out


def shade_into(image, pixels, plan, wi, e, wo_local, *, fc=None, rows=None, backend="numba"):
    """Write Σ_i f_cos(wi_i, wo) E_i + k_a c_a (as :meth:`ShadingPlan.shade`) of fragments
    into the float32 image rows ``pixels`` (the one light loop of the fused paths). ``wi``
    (K, F, 3) and ``e`` (K, F, C) are the lights of :meth:`ShadingPlan.light_table` in the
    fragments' frames, from the fragment kernel (``e[k]`` is not read for a directional
    light: its irradiance is the table's). ``fc``, an (F, C) float64 array, is reused for
    the BRDF values (:func:`f_cos_into`). ``image`` may also be (F, C) float64 with
    ``pixels`` = arange(F). ``rows`` = (ibuf, row_start, drawn), when ``pixels`` are all the
    covered pixels of the triangle buffer ibuf in row-major order (from the fragment kernel),
    has the first light write the whole (uninitialized) image, 0 where nothing is drawn
    (:func:`brdfviz.raster.kernels.first_light_image_kernel`, within the scan's row ranges
    ``drawn``), instead of scattering into a zeroed one. ``backend`` "numpy": the BRDF's
    numpy reference and :func:`brdfviz.raster.twins.add_scatter_numpy` (a first frame's,
    which compiles no kernel; ``rows`` then only zeroes the image first)."""
    base = (np.zeros(plan.channels) if plan.ambient_term is None
            else np.asarray(plan.ambient_term, dtype=np.float64).reshape(-1))
    base = np.ascontiguousarray(np.broadcast_to(base, (plan.channels,)), dtype=np.float64)
    if backend == "numpy":              # e[k] of a directional light: its irradiance too
        if rows is not None:
            image[...] = 0.0
        for k in range(len(plan.lights)):
            add_scatter_numpy(image, pixels, plan.brdf.f_cos(wi[k], wo_local, backend="numpy"),
                              e[k], base if k == 0 else base[:0])
        if not plan.lights:
            image[pixels] = base
        return
    from ..kernels.lights import DIRECTIONAL
    from .kernels import add_scatter_kernel, first_light_image_kernel, scatter_kernel
    table, intensity = plan.light_table()
    for k in range(len(table)):
        ek = intensity[k:k + 1] if table[k, 0] == DIRECTIONAL else e[k]
        fc = f_cos_into(plan, wi[k], wo_local, fc)
        if k == 0 and rows is not None:
            first_light_image_kernel(rows[0], rows[1], fc, ek, base, image, drawn=rows[2])
        else:
            add_scatter_kernel(image, pixels, fc, ek, base if k == 0 else base[:0])
    if not len(table) and rows is not None:
        first_light_image_kernel(rows[0], rows[1], np.zeros((len(pixels), plan.channels)),
                                 np.zeros((1, plan.channels)), base, image, drawn=rows[2])
    elif not len(table):
        scatter_kernel(image, pixels, np.ascontiguousarray(np.broadcast_to(
            base, (len(pixels), plan.channels))))


def fused_phong(plan):
    """``(kernel, colours, scalars)`` of the fused per-pixel kernel
    (:func:`brdfviz.raster.kernels.fused_kernel`) for a plan whose material is one analytic
    model evaluated by :func:`brdfviz.kernels.brdf.evaluate` (what :func:`f_cos_into` calls
    for it), or None (a sum, a table, the numpy backend: :func:`shade_into` then)."""
    from ..brdf.base import BRDF
    from ..kernels.brdf import evaluate
    from .kernels import fused_kernel
    brdf = plan.brdf
    if (plan.backend == "numpy" or type(brdf)._evaluate is not BRDF._evaluate
            or type(brdf).f_cos is not BRDF.f_cos or type(brdf)._numba is not BRDF._numba):
        return None
    try:
        kernel, (model, choice, form, colours, scalars) = brdf._kernel(np.dtype(np.float64))
    except NotImplementedError:
        return None
    if kernel is not evaluate:
        return None
    return (fused_kernel(model, choice, form, plan.channels == 3), colours,
            tuple(float(x) for x in scalars))
