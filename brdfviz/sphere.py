r"""Analytic lit spheres: ray casting of a scene's spheres, shaded by :mod:`brdfviz.shading`.

For each pixel a camera ray (perspective: from the eye through the pixel; orthographic:
parallel to the view direction, from the pixel's point on the plane through the eye) is
intersected exactly with every sphere (:mod:`brdfviz.kernels.sphere`, the stable quadratic of
Haines et al. 2019); the nearest hit gives the point x, the normal n = (x - c)/r and
wo = -d, which :class:`brdfviz.shading.ShadingPlan` shades. Rays that hit nothing are 0 (the
background). A scene's meshes are not drawn here (they are for the rasterizer).

With the numba backend one pass makes the rays and their nearest hits
(:func:`brdfviz.kernels.sphere.hits_kernel`, vectorized), a second the hits' frames, wo and
every light's wi and irradiance (:func:`brdfviz.kernels.sphere.shade_setup_kernel`, the
lights' twins of :mod:`brdfviz.kernels.lights`); then the BRDF kernel runs per sphere and
light, and one pass sums the lights into the rays' radiance: the same arithmetic as
``ShadingPlan.shade`` on the numpy glue of ``backend="numpy"`` (the reference; textured
spheres take it too), which the tests hold it to within 1e-6 (the images are the same to
the bit). The BRDF is not inside the per-pixel pass: a scalar row function there ran at half
the rate of the BRDF's vectorized kernel, and it would compile a pass per material variant
(10-12 s each) where the BRDF kernels are shared with every other caller.

Image conventions: (H, W, C) float32 linear radiance (C = 3 in RGB mode, the number of
bands in spectral mode), row 0 at the top, x to the right. Pixel (i, j) (row i, column j)
covers [j, j + 1] x [i, i + 1] in pixel units; its centre maps to
u = 2 (j + ½)/W - 1 (right) and v = 1 - 2 (i + ½)/H (up) on the image plane, which spans
u·tan(fov/2) and v·tan(fov/2)·H/W at unit distance (perspective; square pixels) or
u·view_width/2 and v·(view_width/2)·H/W (orthographic).

Anti-aliasing: ``samples = k`` averages k x k samples per pixel, one at the centre of each of
the k x k equal strata of the pixel (regular, deterministic stratification), so a silhouette
pixel gets the fraction of its samples that hit.

Tangent frame: anisotropic materials get the tangent along the sphere's lines of latitude
about the camera's up axis (s ∝ up x n, as pbrt's ∂p/∂φ about the sphere's axis), so a
brushed highlight has no seam; at the two poles, Duff et al.'s frame.

References
----------
Haines, E., Günther, J. & Akenine-Möller, T. (2019). Precision Improvements for Ray/Sphere
Intersection. *Ray Tracing Gems*, ch. 7, 87-94.
Pharr, M., Jakob, W. & Humphreys, G. (2023). *Physically Based Rendering*, 4th ed.,
Sec. 5.1-5.2 (cameras) and Sec. 6.2 (spheres).

Examples
--------
>>> from brdfviz.scene_file import scene_from_dict
>>> scene = scene_from_dict({
...     "camera": {"type": "orthographic", "view_width": 2, "width": 4, "height": 4},
...     "objects": [{"type": "sphere", "radius": 1, "material": "white"}],
...     "materials": {"white": {"model": "lambert", "reflectance": 1.0}},
...     "lights": [{"type": "directional", "direction": [0, 0, -1], "irradiance": 3.14159}]})
>>> image = render_sphere(scene)
>>> image.shape, image.dtype
((4, 4, 3), dtype('float32'))
>>> image[:2, :, 0].astype(float).round(2).tolist()   # ρ/π E n·l; n·l = sqrt(1 - u² - v²)
[[0.0, 0.61, 0.61, 0.0], [0.61, 0.94, 0.94, 0.61]]
"""

import math
import numbers
import threading

import numpy as np

from .brdf.base import auto_backend
from .errors import ParameterError
from .geometry import cross, dot
from .lights import Directional, inverse_square
from .scene import check_samples, unit_light
from .shading import ShadingPlan, f_cos_into, light_color
from .textures import SphereTexturePlan, textured_plans

__all__ = ["render_sphere", "render_light_sweep", "light_direction", "sweep_irradiance",
           "plane_coordinates", "camera_rays", "pixel_offsets", "intersect_spheres",
           "intersect_numpy"]

CHUNK_RAYS = 1 << 19        # rays traced and shaded at a time (bounds memory: ~200 B per ray)
#: each thread's scratch arrays of the numba passes (:func:`_scratch`)
_SCRATCH = threading.local()


def _scratch(name, shape, dtype=np.float64):
    """An uninitialized array of ``shape`` for a numba pass of this thread, cut from a buffer
    that it keeps from frame to frame (and grows when a frame needs more). A 512² frame with
    three lights needs ~70 MB of scratch; allocated afresh for each frame, that memory went
    back to the system in between and its page faults on first touch took half of the frame
    (25-30 ms against 13-14 ms with the memory kept, bench_sphere.py, issue #13). The cost:
    up to ~200 B per ray of a chunk (:data:`CHUNK_RAYS`) stays allocated per rendering
    thread."""
    n, dtype = math.prod(shape), np.dtype(dtype)
    pool = _SCRATCH.__dict__
    buf = pool.get((name, dtype))
    if buf is None or buf.size < n:
        buf = pool[name, dtype] = np.empty(max(n, 1), dtype)
    return buf[:n].reshape(shape)


# -- camera rays ----------------------------------------------------------------------------

def pixel_offsets(samples):
    """(k², 2) sub-pixel offsets (x, y) in (0, 1): the centres of k x k equal strata.

    Examples
    --------
    >>> pixel_offsets(2).tolist()
    [[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]]
    """
    k = check_samples(samples)
    c = (np.arange(k) + 0.5) / k
    x, y = np.meshgrid(c, c)
    return np.stack([x.ravel(), y.ravel()], axis=-1)


def plane_coordinates(camera, samples=1, rows=None):
    """Where the camera's rays cross the image plane: ``x`` (W, k²) = hx u for each column
    and sample, ``y`` (len(rows), k²) = hy v for each row and sample (the module docstring's
    u and v of the samples of :func:`pixel_offsets`; hx, hy the camera's half extent).

    Examples
    --------
    >>> from brdfviz.scene_file import scene_from_dict
    >>> cam = scene_from_dict({"camera": {"type": "orthographic", "view_width": 4,
    ...                                   "width": 2, "height": 2}}).camera
    >>> [a.tolist() for a in plane_coordinates(cam)]     # pixel centres at ±1 (half of 2)
    [[[-1.0], [1.0]], [[1.0], [-1.0]]]
    """
    rows = range(camera.height) if rows is None else rows
    off = pixel_offsets(samples)
    hx, hy = camera.half_extent
    u = 2 * (np.arange(camera.width)[:, None] + off[None, :, 0]) / camera.width - 1    # (W, S)
    v = 1 - 2 * (np.asarray(rows)[:, None] + off[None, :, 1]) / camera.height          # (h, S)
    return hx * u, hy * v


def camera_rays(camera, samples=1, rows=None):
    """Origins and unit directions of the camera's rays (see the module docstring).

    Parameters
    ----------
    camera : brdfviz.scene.Camera
    samples : int, optional
        k: k x k rays per pixel (:func:`pixel_offsets`).
    rows : range, optional
        Pixel rows to make rays for (default all, ``range(camera.height)``).

    Returns
    -------
    origins, directions : numpy.ndarray, shape (len(rows), W, k², 3), float64
        Directions are unit vectors.

    Examples
    --------
    >>> from brdfviz.scene_file import scene_from_dict
    >>> cam = scene_from_dict({"camera": {"fov_deg": 90, "width": 2, "height": 2}}).camera
    >>> o, d = camera_rays(cam)
    >>> (d[0, 1, 0] * np.sqrt(1.5)).round(12).tolist()   # top right: (½, ½, -1) normalized
    [0.5, 0.5, -1.0]
    """
    xs, ys = plane_coordinates(camera, samples, rows)
    right, up, forward = camera.basis
    x, y = xs[None, :, :], ys[:, None, :]                                             # (h, W, S)
    shape = (ys.shape[0], camera.width, xs.shape[1], 3)
    out = np.empty(shape)
    if camera.type == "perspective":
        # |forward + x right + y up|² = 1 + x² + y² (an orthonormal basis)
        inv = 1 / np.sqrt(1 + x * x + y * y)
        x, y = x * inv, y * inv
        for c in range(3):                 # one component at a time: long inner loops
            out[..., c] = x * right[c] + y * up[c] + inv * forward[c]
        return np.broadcast_to(camera.eye, shape), out
    for c in range(3):
        out[..., c] = camera.eye[c] + x * right[c] + y * up[c]
    return out, np.broadcast_to(forward, shape)


# -- intersection ---------------------------------------------------------------------------

def intersect_numpy(origins, directions, centers, radii):
    """numpy reference of :func:`brdfviz.kernels.sphere.intersect_kernel` (same formulas; the
    dot products of :func:`brdfviz.geometry.dot` add in the kernel's order, so both round alike).

    Parameters
    ----------
    origins, directions : numpy.ndarray, shape (N, 3)
        Rays; directions of unit length.
    centers : numpy.ndarray, shape (M, 3)
    radii : numpy.ndarray, shape (M,)

    Returns
    -------
    t : numpy.ndarray, shape (N,)
        Distance to the nearest hit (inf for a miss).
    index : numpy.ndarray of int64, shape (N,)
        The sphere hit (-1 for a miss); of equal distances, the first sphere.
    """
    best_t = np.full(len(origins), np.inf)
    best = np.full(len(origins), -1, dtype=np.int64)
    for m, (c, r) in enumerate(zip(centers, radii)):
        f = origins - c
        b = dot(f, directions)
        line = f - b[:, None] * directions
        disc = r * r - dot(line, line)
        cc = dot(f, f) - r * r
        q = -(b + np.copysign(np.sqrt(np.maximum(disc, 0)), b))
        ok = (disc >= 0) & (q != 0)
        t0, t1 = cc / np.where(ok, q, 1), q
        near, far = np.minimum(t0, t1), np.maximum(t0, t1)
        t = np.where(near > 0, near, far)
        better = ok & (t > 0) & (t < best_t)
        best_t = np.where(better, t, best_t)
        best = np.where(better, m, best)
    return best_t, best


def intersect_spheres(origins, directions, centers, radii, *, backend="numba"):
    """Nearest ray-sphere hits: the numba kernel (default) or :func:`intersect_numpy`.

    Parameters and returns as :func:`intersect_numpy`; arrays are converted to C-contiguous
    float64.

    Examples
    --------
    >>> t, i = intersect_spheres([[0, 0, 5.0], [3, 0, 5]], [[0, 0, -1.0], [0, 0, -1]],
    ...                          [[0, 0, 0.0]], [1.0])
    >>> t.tolist(), i.tolist()
    ([4.0, inf], [0, -1])
    """
    args = [np.ascontiguousarray(a, dtype=np.float64).reshape(shape) for a, shape in
            ((origins, (-1, 3)), (directions, (-1, 3)), (centers, (-1, 3)), (radii, (-1,)))]
    if backend == "auto":        # as BRDF.f's "auto": numpy until numba pays (NUMPY_BELOW)
        backend = auto_backend(len(args[0]))
    if backend == "numpy":
        return intersect_numpy(*args)
    if backend != "numba":
        raise ParameterError(f"backend={backend!r} is not one of auto, numba, numpy")
    from .kernels.sphere import intersect_kernel   # here: the numpy path does not load numba
    return intersect_kernel(*args)


# -- rendering ------------------------------------------------------------------------------


def _plans(scene, lights, every_term, backend):
    """One ShadingPlan per sphere of the scene, under ``lights`` and the scene's ambient."""
    make = ShadingPlan.full if every_term else ShadingPlan
    plans = [make(s.brdf, lights, scene.ambient, backend=backend) for s in scene.spheres]
    for m, s in enumerate(scene.spheres):
        if getattr(s, "texture", None) is not None:      # brdfviz.textures, UV-mapped
            plans[m] = SphereTexturePlan(s.texture, textured_plans(
                s.brdf, lights, scene.ambient, scene.channels,
                lambda b, li, a: make(b, li, a, backend=backend)))
    return plans


def _hits(scene, samples, rows, backend):
    """What the rays of ``rows`` hit: (indices of the hit rays, sphere index, points, normals,
    wo, tangents), all but the first for hit rays only."""
    o, d = camera_rays(scene.camera, samples, rows)
    o, d = o.reshape(-1, 3), d.reshape(-1, 3)
    centers = np.array([s.center for s in scene.spheres])
    radii = np.array([s.radius for s in scene.spheres])
    t, idx = intersect_spheres(o, d, centers, radii, backend=backend)
    sel = np.flatnonzero(idx >= 0)
    idx, o, d, t = idx[sel], o[sel], d[sel], t[sel]
    points = o + t[:, None] * d
    normals = (o - centers[idx] + t[:, None] * d) / radii[idx][:, None]
    tangents = cross(scene.camera.basis[1], normals)
    return sel, idx, points, normals, -d, tangents


def _render(scene, samples, plan_sets, backend):
    """Images (H, W, C) float32, one per list of per-sphere plans in ``plan_sets``."""
    cam, k = scene.camera, check_samples(samples)
    images = [np.zeros((cam.height, cam.width, scene.channels), np.float32) for _ in plan_sets]
    if not scene.spheres:
        return images
    if backend == "auto":
        backend = auto_backend(cam.width * cam.height * k * k)
    fused = backend == "numba" and all(isinstance(p, ShadingPlan) for plans in plan_sets
                                       for p in plans)
    step = max(1, CHUNK_RAYS // (cam.width * k * k))
    for start in range(0, cam.height, step):
        rows = range(start, min(start + step, cam.height))
        radiances = (_fused_chunk if fused else _numpy_chunk)(scene, k, rows, plan_sets, backend)
        for image, radiance in zip(images, radiances):
            radiance = radiance.reshape(len(rows), cam.width, k * k, scene.channels)
            image[rows.start:rows.stop] = radiance[:, :, 0] if k == 1 else radiance.mean(axis=2)
    return images


def _numpy_chunk(scene, k, rows, plan_sets, backend):
    """Radiance (rays, C) per plan set of the rays of ``rows``: :func:`_hits` and
    ``plan.shade`` per sphere (the reference; textured spheres)."""
    sel, idx, points, normals, wo, tangents = _hits(scene, k, rows, backend)
    groups = [(m, np.flatnonzero(idx == m)) for m in range(len(scene.spheres))]
    out = []
    for plans in plan_sets:
        radiance = np.zeros((len(rows) * scene.camera.width * k * k, scene.channels))
        for m, g in groups:
            if g.size:
                radiance[sel[g]] = plans[m].shade(points[g], normals[g], wo[g], tangents[g])
        out.append(radiance)
    return out


def _fused_chunk(scene, k, rows, plan_sets, backend):
    """As :func:`_numpy_chunk` in numba: one pass for rays and nearest hits, one per plan
    set for the hits' frames, wo and lights (sphere by sphere, so each sphere's hits are one
    slice), then per sphere the BRDF kernel per light and one sum of the lights into the
    rays' radiance (:mod:`brdfviz.kernels.sphere`)."""
    from .kernels.brdf import launch_choice, launched
    from .kernels.sphere import hits_kernel, shade_setup_kernel, sum_kernel

    cam, c = scene.camera, scene.channels
    n_rays = len(rows) * cam.width * k * k
    centers = np.array([s.center for s in scene.spheres], dtype=np.float64)
    radii = np.array([s.radius for s in scene.spheres], dtype=np.float64)
    args = (np.asarray(cam.eye, dtype=np.float64), np.asarray(cam.basis, dtype=np.float64),
            cam.type == "perspective", *plane_coordinates(cam, k, rows), centers, radii)
    t, idx = _scratch("t", (n_rays,)), _scratch("idx", (n_rays,), np.int64)
    count = np.empty((len(centers), len(rows)), dtype=np.int64)
    launch = launch_choice(n_rays)
    with launched(launch):
        hits_kernel(*args, t, idx, count)
    first = (np.cumsum(count.ravel()) - count.ravel()).reshape(count.shape)
    n_hits = int(count.sum())
    out = []
    for plans in plan_sets:
        anisotropic = not all(p.brdf.isotropic for p in plans)
        up = np.asarray(cam.basis[1] if anisotropic else np.zeros(3), dtype=np.float64)
        table, intensity = plans[0].light_table()
        ray, wo = _scratch("ray", (n_hits,), np.int64), _scratch("wo", (n_hits, 3))
        wi, e = _scratch("wi", (len(table), n_hits, 3)), _scratch("e", (len(table), n_hits, c))
        with launched(launch):
            shade_setup_kernel(*args, t, idx, first.copy(), up, table, intensity, ray, wo, wi,
                               e)
        radiance = np.zeros((n_rays, c))
        fc = _scratch("fc", (len(table), n_hits, c))
        for m, plan in enumerate(plans):
            lo, hi = int(first[m, 0]), int(first[m, 0] + count[m].sum())
            ambient = np.zeros(c) if plan.ambient_term is None else \
                np.ascontiguousarray(np.broadcast_to(plan.ambient_term, (c,)), dtype=np.float64)
            for j in range(len(table)):
                f_cos_into(plan, wi[j, lo:hi], wo[lo:hi], fc[j, lo:hi])
            sum_kernel(radiance, ray, fc, e, table, intensity, ambient, lo, hi)
        out.append(radiance)
    return out


def render_sphere(scene, *, samples=None, lights=None, every_term=False, backend="auto"):
    """Render a scene's spheres: linear radiance, (H, W, C) float32, row 0 at the top.

    Parameters
    ----------
    scene : brdfviz.scene.Scene
    samples : int, optional
        k for k x k stratified samples per pixel (default ``scene.samples``), in [1, 16].
    lights : sequence of brdfviz.lights.Light, optional
        Lights to use instead of the scene's (its ambient light is kept).
    every_term : bool, optional
        Shade with :meth:`ShadingPlan.full` (every light type and the ambient term, for
        timing what the plan saves; the image is the same).
    backend : {"auto", "numba", "numpy"}, optional
        numba kernels, the numpy references, or (default) "auto", which takes numpy for a
        small scene in a process that has not loaded numba and numba from there on
        (:data:`brdfviz.brdf.base.NUMPY_BELOW`); for both the intersection and the BRDF.

    Returns
    -------
    numpy.ndarray, shape (H, W, C), float32
        Σ_i f_r E_i cos θi + k_a c_a per hit sample (:mod:`brdfviz.shading`), averaged over
        each pixel's samples; 0 where no sphere is hit. Meshes are not drawn.

    Raises
    ------
    ParameterError
        ``samples`` not an integer in [1, 16], an unknown backend, or lights whose channel
        count differs from the scene's.

    Examples
    --------
    >>> from brdfviz.scene import default_scene_path
    >>> from brdfviz.scene_file import load_scene
    >>> image = render_sphere(load_scene(default_scene_path()))
    >>> image.shape, bool(np.isfinite(image).all()), float(image[0, 0, 0])
    ((256, 256, 3), True, 0.0)
    """
    k = scene.samples if samples is None else samples
    use = scene.lights if lights is None else tuple(lights)
    return _render(scene, k, [_plans(scene, use, every_term, backend)], backend)[0]


def light_direction(camera, theta_deg, phi_deg):
    """Unit world direction toward a light given in the camera's frame.

    θ is the angle from the direction toward the camera (θ = 0: the light is behind the
    camera, a head-on light; θ = 90°: a side light; θ = 180°: a back light), φ the angle
    about that axis from the camera's right axis toward its up axis (φ = 0: from the right,
    φ = 90°: from above)::

        L = sin θ cos φ right + sin θ sin φ up + cos θ (-forward)

    Parameters
    ----------
    camera : brdfviz.scene.Camera
    theta_deg, phi_deg : float
        Degrees, finite.

    Returns
    -------
    numpy.ndarray, shape (3,)

    Examples
    --------
    >>> from brdfviz.scene_file import scene_from_dict
    >>> cam = scene_from_dict({}).camera             # at z = 5 looking down -z, up = +y
    >>> light_direction(cam, 90, 90).round(12).tolist(), light_direction(cam, 0, 0).tolist()
    ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
    """
    for name, v in (("theta_deg", theta_deg), ("phi_deg", phi_deg)):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise ParameterError(f"light direction: {name}={v!r} is not a finite number "
                                 f"(degrees)")
    right, up, forward = camera.basis
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return math.sin(t) * math.cos(p) * right + math.sin(t) * math.sin(p) * up \
        - math.cos(t) * forward


def sweep_irradiance(scene):
    """Irradiance (C,) of the directional light of :func:`render_light_sweep`.

    The scene's first light's: a directional light's ``irradiance``; for a point or spot
    light, the irradiance its axis brings at the first sphere's centre (I/d², or at the
    camera's target when there is no sphere), so the sweep is about as bright as the scene;
    with no light, a white light of 1 (:func:`brdfviz.scene.unit_light`).

    Examples
    --------
    >>> from brdfviz.scene import default_scene_path
    >>> from brdfviz.scene_file import load_scene
    >>> sweep_irradiance(load_scene(default_scene_path())).round(4).tolist()  # 100 / 34
    [2.9412, 2.9412, 2.9412]
    """
    if not scene.lights:
        return unit_light(scene)
    light = scene.lights[0]
    color = light_color(light)
    if "position" not in light.params:
        return color
    at = scene.spheres[0].center if scene.spheres else scene.camera.target
    d2 = float(np.sum((np.asarray(light.position) - at) ** 2))
    return inverse_square(color, d2) if d2 > 0 else color


def render_light_sweep(scene, light_dirs, *, samples=None, irradiance=None, backend="numba"):
    """The scene under one directional light per direction: the lecture's contact sheet.

    Each image replaces the scene's lights by one directional light arriving from
    :func:`light_direction` (θ, φ) (camera frame, degrees) with the irradiance
    :func:`sweep_irradiance` (or ``irradiance``); the scene's ambient light is kept. The
    spheres are intersected once for all the images.

    Parameters
    ----------
    scene : brdfviz.scene.Scene
    light_dirs : sequence of (float, float)
        (θ, φ) pairs in degrees.
    samples : int, optional
        As :func:`render_sphere`.
    irradiance : float or array_like of shape (C,), optional
        Irradiance of every light (default :func:`sweep_irradiance`); a number is a white
        light of that strength (times :func:`brdfviz.scene.unit_light`).
    backend : {"numba", "numpy"}, optional

    Returns
    -------
    list of numpy.ndarray, each (H, W, C) float32

    Examples
    --------
    >>> from brdfviz.scene import default_scene_path
    >>> from brdfviz.scene_file import load_scene
    >>> images = render_light_sweep(load_scene(default_scene_path()), [(0, 0), (90, 0)])
    >>> len(images), bool(images[1][128, 64, 0] < images[1][128, 192, 0])   # lit from the right
    (2, True)
    """
    try:
        dirs = [(t, p) for t, p in light_dirs]
    except (TypeError, ValueError):
        raise ParameterError(f"light_dirs must be a list of (theta_deg, phi_deg) pairs, got "
                             f"{light_dirs!r}") from None
    if irradiance is None:
        e = sweep_irradiance(scene)
    elif isinstance(irradiance, numbers.Real) and not isinstance(irradiance, bool):
        e = float(irradiance) * unit_light(scene)
    else:
        e = irradiance
    plan_sets = []
    for theta, phi in dirs:
        light = Directional(direction=-light_direction(scene.camera, theta, phi), irradiance=e)
        plan_sets.append(_plans(scene, (light,), False, backend))
    k = scene.samples if samples is None else samples
    return _render(scene, k, plan_sets, backend) if plan_sets else []
