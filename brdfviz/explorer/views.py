r"""The explorer's 2D views as PNG bytes, each from the library function the command line uses:
the lit sphere (:func:`brdfviz.render_sphere`), the tessellated sphere
(:class:`brdfviz.raster.RasterScene`), the polar plot (:func:`brdfviz.plots.polar.polar_figure`),
the θh/θd slice (:mod:`brdfviz.plots.slice`) and the albedo curve
(:func:`brdfviz.plots.albedo.plot_albedo`), plus the numbers the page shows beside them.

The sphere's light (:class:`SphereLight`) is given in the camera's frame, as ``brdfviz sphere
--light-dirs`` takes it (:func:`brdfviz.sphere.light_direction`: θ from the view axis, φ from
the camera's right toward its up). A point or spot light sits at ``distance`` from the centre
of the sphere in that direction, a spot aimed at the centre, and its intensity is
``irradiance`` · distance², so that all three light types bring the same irradiance to the
centre of the sphere and switching between them changes the shape of the lighting, not its
strength. The sphere is the one of the default scene (``data/scenes/default.toml``: radius 1,
a perspective camera 5 units away) with its ambient light.

Examples
--------
>>> from brdfviz import make_brdf
>>> scene = sphere_scene(32)
>>> png, stats = sphere_png(scene, make_brdf("lambert", reflectance=0.8), SphereLight(theta=0))
>>> png[:8] == b"\x89PNG\r\n\x1a\n", len(stats["max"])
(True, 3)
"""

from dataclasses import dataclass, replace
import io
import math

import numpy as np

from ..errors import ParameterError

__all__ = ["SphereLight", "LIGHT_TYPES", "SHADINGS", "sphere_scene", "scene_lights",
           "sphere_png", "raster_png", "polar_png", "slice_png", "albedo_png", "albedo_curve",
           "join_albedo",
           "readout", "encode_png", "encode_jpeg", "srgb8", "figure_png", "drag_direction",
           "ALBEDO_THETA_DEG"]

LIGHT_TYPES = ("directional", "point", "spot")
#: the rasterizer's strategies as the page names them
SHADINGS = {"flat": "flat", "gouraud": "Gouraud", "phong": "per-pixel"}
ALBEDO_THETA_DEG = tuple(range(0, 90, 5)) + (89,)   #: incidence angles of the albedo curve
ALBEDO_ORDER = 8            #: quadrature order of the albedo curve (see albedo_curve)


@dataclass(frozen=True)
class SphereLight:
    """The light of the sphere views: ``kind`` (directional | point | spot), direction
    ``theta``, ``phi`` (degrees, camera frame), ``distance`` from the sphere's centre (point,
    spot), ``cone_deg`` and ``exponent`` (spot, the power falloff), ``irradiance`` at the
    centre (W/m²), ``exposure`` (stops, for the PNG)."""

    kind: str = "directional"
    theta: float = 40.0
    phi: float = 135.0
    distance: float = 4.0
    cone_deg: float = 10.0
    exponent: float = 2.0
    irradiance: float = math.pi
    exposure: float = 0.0


def sphere_scene(size=256):
    """The default scene with a ``size`` x ``size`` camera (its sphere's material is replaced
    per view, its lights by :func:`scene_lights`)."""
    from ..scene import default_scene_path
    from ..scene_file import load_scene
    scene = load_scene(default_scene_path())
    return replace(scene, camera=replace(scene.camera, width=int(size), height=int(size)))


def scene_lights(scene, light):
    """The one light (a :mod:`brdfviz.lights` object) that ``light`` describes."""
    from ..lights import Directional, Point, Spot
    from ..sphere import light_direction
    if light.kind not in LIGHT_TYPES:
        raise ParameterError(f"light type {light.kind!r} is not one of {', '.join(LIGHT_TYPES)}")
    toward = light_direction(scene.camera, light.theta, light.phi)
    if light.kind == "directional":
        return (Directional(direction=-toward, irradiance=light.irradiance),)
    center = np.asarray(scene.spheres[0].center, dtype=np.float64)
    position = center + light.distance * toward
    intensity = light.irradiance * light.distance ** 2
    if light.kind == "point":
        return (Point(position=position, intensity=intensity),)
    return (Spot(position=position, direction=-toward, intensity=intensity,
                 cone_deg=light.cone_deg, exponent=light.exponent),)


def drag_direction(x, y):
    """(θ, φ) in degrees of a light placed by a pointer at (x, y) in [0, 1]² of the sphere
    image (x to the right, y down): inside the sphere's disc the light is where its normal
    points (θ = 0 at the centre, 90° on the rim); outside it, θ goes on to 180° (behind the
    sphere) as the pointer moves out to twice the disc's radius.

    >>> drag_direction(0.5, 0.5), drag_direction(0.5 + 0.35, 0.5)
    ((0.0, 0.0), (90.0, 0.0))
    """
    disc = 0.35                         # the sphere's radius in image widths (default scene)
    u, v = (x - 0.5) / disc, (0.5 - y) / disc
    r = math.hypot(u, v)
    theta = math.degrees(math.asin(min(r, 1.0))) if r <= 1 else 90.0 + 90.0 * min(r - 1, 1.0)
    phi = math.degrees(math.atan2(v, u)) % 360 if r > 0 else 0.0
    return round(theta, 3), round(phi, 3)


# -- encoding -------------------------------------------------------------------------------
def encode_png(rgb8):
    """PNG bytes of an (H, W, 3) uint8 image (Pillow, fast compression)."""
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb8)).save(buf, format="PNG", compress_level=1)
    return buf.getvalue()


def encode_jpeg(rgb8, quality=95):
    """JPEG bytes of an (H, W, 3) uint8 image (Pillow, no chroma subsampling: 1-2 ms for the
    lobe's 560 x 440, against 15-20 ms for a PNG of it)."""
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb8)).save(buf, format="JPEG", quality=int(quality),
                                                     subsampling=0)
    return buf.getvalue()


def srgb8(image, scene, exposure):
    """:func:`brdfviz.images.encode_render` of a render of ``scene``, the same bytes, without
    colour-science's checks and scalings (two thirds of its time for a 256² RGB render): linear
    sRGB as float32, times 2**exposure, clipped to [0, 1], the sRGB OETF (IEC 61966-2-1, as
    ``colour.cctf_encoding``), rounded. A spectral scene goes through ``encode_render``."""
    from ..errors import InputError
    from ..images import encode_render
    a = np.asarray(image)
    if scene.bands is not None or a.ndim != 3 or a.shape[-1] != 3:
        return encode_render(image, scene, exposure)
    a = a.astype(np.float32).astype(np.float64)
    if np.isnan(a).any():
        raise InputError("linear_rgb has a NaN value; values must be numbers")
    a = np.clip(a * 2.0 ** float(exposure), 0.0, 1.0)
    v = np.where(a <= 0.0031308, a * 12.92, 1.055 * a ** (1 / 2.4) - 0.055)
    return np.rint(v * 255.0).astype(np.uint8)


def figure_png(fig, dpi=None):
    """PNG bytes of a matplotlib figure."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


# -- spheres --------------------------------------------------------------------------------
def _with(scene, brdf, light):
    sphere = replace(scene.spheres[0], brdf=brdf)
    return replace(scene, spheres=(sphere,), lights=scene_lights(scene, light))


def _stats(image):
    return {"max": [float(v) for v in image.reshape(-1, image.shape[-1]).max(axis=0)]}


def sphere_png(scene, brdf, light):
    """``(png, stats)``: the analytic lit sphere (:func:`brdfviz.render_sphere`) of ``brdf``
    under ``light``, 8-bit sRGB at ``light.exposure``; ``stats["max"]`` the largest radiance
    per channel (W/(m² sr))."""
    from ..sphere import render_sphere
    lit = _with(scene, brdf, light)
    image = render_sphere(lit)
    return encode_png(srgb8(image, lit, light.exposure)), _stats(image)


def raster_png(scene, brdf, light, shading="phong", tessellation=16):
    """``(png, stats)``: the sphere as a UV sphere of ``tessellation`` segments, rasterized with
    ``shading`` (flat | gouraud | phong, :mod:`brdfviz.raster`)."""
    from ..raster import RasterScene
    if shading not in SHADINGS:
        raise ParameterError(f"shading {shading!r} is not one of {', '.join(SHADINGS)}")
    lit = _with(scene, brdf, light)
    image = RasterScene(lit, tessellation=int(tessellation)).render(shading)
    return encode_png(srgb8(image, lit, light.exposure)), _stats(image)


# -- plots ----------------------------------------------------------------------------------
def polar_png(brdfs, labels, theta_i, phi_i=0.0, *, cos=False, log=False, size=(560, 440)):
    """The polar plot of the models in the plane of incidence."""
    from ..plots.polar import polar_figure
    fig = polar_figure(brdfs, labels, theta_i, phi_i, cos=cos, log=log, size=size, dpi=80)
    return figure_png(fig)


def slice_png(brdf, label, phi_d=90.0, *, resolution=128, size=(440, 380)):
    """The θh/θd slice of one model at ``phi_d`` degrees."""
    from ..plots.slice import half_diff_slice, slice_figure
    s = half_diff_slice(brdf, phi_d, resolution=resolution)
    return figure_png(slice_figure(s, label=label, size=size, dpi=70))


def albedo_curve(brdf, theta_deg=ALBEDO_THETA_DEG, order=ALBEDO_ORDER):
    """:func:`brdfviz.radiometry.albedo` (quadrature of ``order``) at ``theta_deg``, with the
    numpy references (the explorer keeps numba's kernels to one thread). The curve uses order
    8, a quarter of the default's evaluations, within 2e-7 of it for data/materials/plastic,
    gold and lecture-phong at 0-89°; the number shown beside
    the sphere (:func:`readout`) uses the default."""
    from ..radiometry import albedo
    return albedo(brdf, np.radians(np.asarray(theta_deg, dtype=np.float64)), order=order,
                  backend="numpy")


def join_albedo(parts):
    """One :class:`~brdfviz.radiometry.Albedo` of several computed at consecutive angles."""
    from ..radiometry import Albedo
    return Albedo(theta_i=np.concatenate([p.theta_i for p in parts]),
                  value=np.concatenate([p.value for p in parts]),
                  stderr=np.concatenate([p.stderr for p in parts]), method=parts[0].method,
                  evaluations=max(p.evaluations for p in parts))


def albedo_png(curves, theta_i=None, dpi=64):
    """The albedo curves ``[(label, Albedo), ...]`` with the white-furnace line and, at
    ``theta_i`` degrees, a mark of the current incidence angle."""
    from ..plots.albedo import plot_albedo
    fig = plot_albedo(curves)
    if theta_i is not None:
        fig.axes[0].axvline(theta_i, color="#f2a900", lw=1.2, ls=":", zorder=1)
    return figure_png(fig, dpi=dpi)


def readout(brdf, theta_i, phi_i=0.0):
    """The numbers shown beside the views for the light at (θi, φi) degrees: f_r toward the
    mirror direction and the directional albedo ρ(θi), one value per channel (the numpy
    references of the models)."""
    from ..plots.lobe import incident_direction
    from ..radiometry import albedo
    wi = incident_direction(theta_i, phi_i)
    mirror = np.array([-wi[0], -wi[1], wi[2]])
    from ..plots.lobe import evaluate_f
    f = evaluate_f(brdf, wi, mirror)                 # numpy, as albedo below (one thread
    rho = albedo(brdf, math.radians(theta_i), phi_i=math.radians(phi_i),   # runs numba)
                 backend="numpy").value[0]
    return {"f_mirror": [float(v) for v in f], "albedo": [float(v) for v in rho]}
