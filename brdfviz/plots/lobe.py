r"""3D BRDF lobes: for a fixed light direction wi, the surface r(wo) = f_r(wi, wo) wo.

The lecture's picture "given a light direction, plot the BRDF over the sphere of directions"
(the BRDF Explorer's 3D plot, Burley 2012). :func:`lobe_mesh` is the geometry, pure numpy:
a hemisphere of view directions wo on a UV grid in (θo, φo), each vertex moved to distance
r = f_r(wi, wo) from the origin along wo (or r = f_r cos θo, or log10(1 + r) as in the BRDF
Explorer's log mode). :class:`LobeFigure` draws one or more such meshes with pyvista
(coloured by r with a colour bar, or in distinct colours with a legend), arrows for the
normal, the light and the mirror direction, a ground disc, and a camera placed
deterministically so that the plane of incidence is seen face on (the light on the right, the
mirror direction on the left). An anisotropic lobe (:func:`is_isotropic` is False) depends on
where the light is about the surface's tangent x: it gets an arrow along x and a camera at a
fixed azimuth and a higher elevation (:data:`ANISOTROPIC_CAMERA_PHI_DEG`,
:data:`ANISOTROPIC_ELEVATION_DEG`) whatever φi, so that turning the light
shows the lobe turning against the brushing direction instead of the view turning with it.
:func:`render_lobes` returns the picture as an (H, W, 3) uint8
array; :func:`write_lobes_vtp` writes the geometry with its f_r values for ParaView;
:class:`LobeWindow` is the interactive window with sliders.

The grid (``resolution`` = R): the pole θo = 0 as one vertex, then R rings θo = k·90°/R,
k = 1..R, of 4R azimuths φo = j·90°/R each, so steps are equal in θo and φo. The last ring is
the horizon, where f_r = 0 by convention (a direction at or below the horizon reflects
nothing), so the lobe closes at the origin. Faces are triangles with outward normals.

A BRDF has C channels; the radius needs one number per direction. ``channel`` chooses it:
``"mean"`` (the default: the mean of the channels), ``"luminance"`` (Y of linear sRGB
through :func:`brdfviz.spectra.linear_srgb_to_xyz`, RGB models only) or a channel index.

References
----------
Burley, B. (2012). BRDF Explorer. Walt Disney Animation Studios,
https://github.com/wdas/brdf (the 3D lobe plot and its log10(1 + f) mode).
Rusinkiewicz, S. (1998). A New Change of Variables for Efficient BRDF Representation.

Examples
--------
>>> from brdfviz import make_brdf
>>> m = lobe_mesh(make_brdf("lambert", reflectance=0.5), 30.0, resolution=8)
>>> m.points.shape, m.faces.shape, m.f.shape
((257, 3), (480, 3), (257, 3))
>>> float(np.linalg.norm(m.points[0])) == float(m.f[0].mean())     # the pole: r = f_r
True
"""

import math
from dataclasses import dataclass

import numpy as np

from ..brdf.base import BRDF
from ..errors import InputError, ParameterError
from ..files import atomic_path, check_writable
from ..spectra.colorimetry import linear_srgb_to_xyz
from .contact import font_path
from .vtk import import_pyvista, pyvista_module

__all__ = ["LobeMesh", "lobe_mesh", "lobe_grid", "incident_direction", "reduce_channels",
           "lobe_memory_bytes", "evaluate_f", "check_lobe_resolution", "lobe_polydata",
           "camera_for", "is_isotropic", "LobeFigure", "render_lobes", "write_lobes_vtp",
           "LobeWindow",
           "slider_params", "MIN_RESOLUTION", "MAX_LOBE_BYTES", "LOBE_COLORS", "value_title"]

MIN_RESOLUTION = 8
MAX_LOBE_BYTES = 2 * 1024 ** 3          #: refuse lobes whose estimated memory exceeds this
#: distinct colours of overlaid lobes (matplotlib's tab10)
LOBE_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
               "#17becf", "#bcbd22", "#7f7f7f")


@dataclass(frozen=True)
class LobeMesh:
    """A lobe surface: ``points`` (V, 3) = ``value`` · ``wo``; ``faces`` (F, 3) vertex
    indices; ``wo`` (V, 3) the unit view directions; ``f`` (V, C) f_r(wi, wo) in 1/sr;
    ``value`` (V,) the radius (f_r of the chosen channel, times cos θo with ``cos``, then
    log10(1 + ·) with ``log``); ``wi`` (3,) the light direction."""

    points: np.ndarray
    faces: np.ndarray
    wo: np.ndarray
    f: np.ndarray
    value: np.ndarray
    wi: np.ndarray
    cos: bool = False
    log: bool = False
    channel: object = "mean"
    isotropic: bool = True      #: :func:`is_isotropic` of the model


def _unit(theta_deg, phi_deg):
    """Unit vectors from degrees, with z exactly 0 at θ = 90° (cos(π/2) is 6e-17 in floats,
    which would put a grazing direction just above the horizon)."""
    theta = np.radians(np.asarray(theta_deg, dtype=np.float64))
    phi = np.radians(np.asarray(phi_deg, dtype=np.float64))
    z = np.where(np.asarray(theta_deg) == 90, 0.0, np.cos(theta))
    s = np.sin(theta)
    return np.stack(np.broadcast_arrays(s * np.cos(phi), s * np.sin(phi), z), axis=-1)


def incident_direction(theta_i_deg, phi_i_deg=0.0):
    """wi (3,) toward the light from θi, φi in degrees; θi must be in [0, 90].

    >>> incident_direction(90, 0).tolist()
    [1.0, 0.0, 0.0]
    """
    for name, v in (("theta_i", theta_i_deg), ("phi_i", phi_i_deg)):
        if not math.isfinite(v):
            raise ParameterError(f"{name}={v} is not finite; give degrees")
    if not 0 <= theta_i_deg <= 90:
        raise ParameterError(f"theta_i={theta_i_deg:g} is out of range; the light is above the "
                             f"surface: θi in [0, 90] degrees")
    return _unit(float(theta_i_deg), float(phi_i_deg))


def lobe_grid(resolution):
    """The UV grid of view directions and its triangles: ``(wo (V, 3), faces (F, 3))``.

    V = 4R² + 1 (the pole, then R rings of 4R azimuths, the last ring on the horizon with
    z = 0 exactly), F = 8R² - 4R; triangles are ordered so that their normals point out of
    the unit hemisphere.

    >>> wo, faces = lobe_grid(8)
    >>> wo.shape, faces.shape, float(wo[0, 2]), float(np.abs(wo[-32:, 2]).max())
    ((257, 3), (480, 3), 1.0, 0.0)
    """
    r = check_lobe_resolution(resolution)
    m = 4 * r
    step = 90.0 / r
    theta = np.repeat(np.arange(1, r + 1) * step, m)
    phi = np.tile(np.arange(m) * step, r)
    wo = np.concatenate([[[0.0, 0.0, 1.0]], _unit(theta, phi)])
    j = np.arange(m)
    jn = (j + 1) % m
    fan = np.stack([np.zeros(m, np.int64), 1 + j, 1 + jn], axis=1)
    k = np.arange(r - 1)[:, None]
    a, b = 1 + k * m + j, 1 + k * m + jn              # ring k (inner)
    c, d = a + m, b + m                               # ring k + 1 (outer)
    quads = np.concatenate([np.stack([a, c, d], -1).reshape(-1, 3),
                            np.stack([a, d, b], -1).reshape(-1, 3)])
    return wo, np.concatenate([fan, quads]).astype(np.int64)


def lobe_memory_bytes(resolution, channels=3):
    """Estimated peak bytes of a lobe at ``resolution``: per vertex the directions, the
    broadcast light direction, f_r, the radius, the points and pyvista/VTK's copies (points,
    normals, scalars), per triangle its indices in numpy and in VTK, times 2 for temporaries.

    >>> lobe_memory_bytes(90) < 50e6 < lobe_memory_bytes(1000)
    True
    """
    r = int(resolution)
    vertices, faces = 4 * r * r + 1, 8 * r * r - 4 * r
    return 2 * (vertices * (17 + channels) * 8 + faces * 7 * 8)


def check_lobe_resolution(resolution, channels=3, limit=MAX_LOBE_BYTES):
    """``resolution`` as an int if it is at least :data:`MIN_RESOLUTION` and its estimated
    memory (:func:`lobe_memory_bytes`) is within ``limit``, else a :class:`ParameterError`."""
    if isinstance(resolution, bool) or not float(resolution).is_integer():
        raise ParameterError(f"resolution={resolution!r} is not a whole number of rings")
    r = int(resolution)
    if r < MIN_RESOLUTION:
        raise ParameterError(f"resolution={r} is too coarse; give at least {MIN_RESOLUTION} "
                             f"rings from the pole to the horizon")
    need = lobe_memory_bytes(r, channels)
    if need > limit:
        lo, hi = MIN_RESOLUTION, r                      # the largest allowed, by bisection
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if lobe_memory_bytes(mid, channels) <= limit else (lo, mid)
        largest = lo
        raise ParameterError(f"resolution={r} would need about {need / 1e9:.1f} GB "
                             f"({4 * r * r + 1} vertices); the limit is {limit / 1e9:.1f} GB, "
                             f"so give at most {largest}")
    return r


def reduce_channels(f, channel="mean"):
    """One value per direction from f_r of shape (..., C).

    ``"mean"``: the mean of the channels; ``"luminance"``: Y of linear sRGB (three channels
    only; :func:`brdfviz.spectra.linear_srgb_to_xyz`); an int: that channel.

    >>> reduce_channels(np.array([[1.0, 2.0, 6.0]])).tolist()
    [3.0]
    >>> reduce_channels(np.array([[1.0, 2.0, 6.0]]), 2).tolist()
    [6.0]
    """
    f = np.asarray(f, dtype=np.float64)
    channels = f.shape[-1]
    if channel == "mean":
        return f.mean(axis=-1)
    if channel == "luminance":
        if channels != 3:
            raise ParameterError(f"channel=luminance needs 3 (R, G, B) channels; this model "
                                 f"has {channels}; give mean or a channel index")
        return np.maximum(linear_srgb_to_xyz(f)[..., 1], 0.0)
    if isinstance(channel, (int, np.integer)) and not isinstance(channel, bool):
        if not 0 <= channel < channels:
            raise ParameterError(f"channel={channel} is out of range; this model has channels "
                                 f"0..{channels - 1}")
        return f[..., int(channel)]
    raise ParameterError(f"channel={channel!r} is not mean, luminance or a channel index")


def evaluate_f(brdf, wi, wo):
    """f_r(wi, wo) as float64, with the numpy reference for the library's models (exact, and
    fast enough for a picture: it spares the numba start-up, a third of a second) and
    ``brdf.f`` as it is for any other object with an ``f``."""
    if isinstance(brdf, BRDF):
        try:
            return np.asarray(brdf.f(wi, wo, backend="numpy"), dtype=np.float64)
        except NotImplementedError:          # a model with a kernel only
            pass
    return np.asarray(brdf.f(wi, wo), dtype=np.float64)


def lobe_mesh(brdf, theta_i, phi_i=0.0, *, resolution=90, cos=False, log=False,
              channel="mean"):
    r"""The lobe of ``brdf`` lit from (θi, φi): vertices f_r(wi, wo) wo over the hemisphere.

    Parameters
    ----------
    brdf : BRDF
        Any model with ``f(wi, wo)`` (analytic or tabulated).
    theta_i, phi_i : float
        The light direction in degrees; θi in [0, 90].
    resolution : int
        R rings from the pole to the horizon (see the module docstring); at least 8.
    cos : bool
        Radius f_r cos θo (the reflected radiance per unit irradiance) instead of f_r.
    log : bool
        Radius log10(1 + r) (the BRDF Explorer's log plot) instead of r.
    channel : "mean" | "luminance" | int
        How the channels become one radius (:func:`reduce_channels`).

    Returns
    -------
    LobeMesh
        ``points = value[:, None] * wo`` exactly; ``f`` the full (V, C) f_r.

    References
    ----------
    Burley (2012), BRDF Explorer (3D plot, log10(1 + f)).

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> m = lobe_mesh(make_brdf("lambert", reflectance=1.0), 0, resolution=8, cos=True)
    >>> bool(np.allclose(m.value, m.wo[:, 2] / np.pi))   # f_r cos θo: a sphere through 0
    True
    """
    wi = incident_direction(theta_i, phi_i)
    wo, faces = lobe_grid(check_lobe_resolution(resolution, brdf.channels))
    f = evaluate_f(brdf, wi, wo)
    if not np.all(np.isfinite(f)):
        raise InputError(f"{brdf.name}: f_r is not finite for some directions at θi = "
                         f"{theta_i:g}°")
    value = reduce_channels(f, channel)
    if cos:
        value = value * wo[:, 2]
    if log:
        value = np.log10(1.0 + value)
    return LobeMesh(points=value[:, None] * wo, faces=faces, wo=wo, f=f, value=value, wi=wi,
                    cos=bool(cos), log=bool(log), channel=channel,
                    isotropic=is_isotropic(brdf))


def is_isotropic(brdf, pairs=64, seed=0):
    """True when f_r is unchanged by turning both directions about the normal.

    The model's own ``isotropic`` when it says True; otherwise (False means "unknown" there)
    tested: ``pairs`` seeded random direction pairs above the horizon, turned by 37° and 113°,
    agree to 1e-6 relative (a table interpolated on the half/difference grid passes, a
    brushed Ward or GGX lobe fails).

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> is_isotropic(make_brdf("phong", p=20)), is_isotropic(make_brdf("ward", alpha_x=0.1,
    ...                                                                 alpha_y=0.4))
    (True, False)
    """
    if brdf.isotropic:
        return True
    rng = np.random.default_rng(seed)
    wi, wo = (_unit(rng.uniform(0, 85, pairs), rng.uniform(0, 360, pairs)) for _ in range(2))
    f = evaluate_f(brdf, wi, wo)
    for turn in (37.0, 113.0):
        c, sn = math.cos(math.radians(turn)), math.sin(math.radians(turn))
        rot = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])
        if not np.allclose(evaluate_f(brdf, wi @ rot.T, wo @ rot.T), f, rtol=1e-6,
                           atol=1e-12 * max(1.0, float(np.abs(f).max()))):
            return False
    return True


def value_title(cos=False, log=False, channel="mean", channels=3):
    """What the radius (and colour) of a lobe shows, for colour bars and titles."""
    q = "f_r cos θo" if cos else "f_r"
    if channels > 1:
        name = "RGB"[channel] if channels == 3 and isinstance(channel, int) else channel
        which = {"mean": "mean of channels", "luminance": "luminance Y"}.get(
            channel, f"channel {name}")
        q = f"{q} ({which})"
    return f"log10(1 + {q} [1/sr])" if log else f"{q} [1/sr]"


# -- pyvista ------------------------------------------------------------------------------------
def lobe_polydata(pv, mesh):
    """A ``pyvista.PolyData`` of ``mesh`` with point arrays ``value`` (V,), ``f_r`` (V, C) and
    ``wo`` (V, 3)."""
    faces = np.hstack([np.full((len(mesh.faces), 1), 3, np.int64), mesh.faces]).ravel()
    poly = pv.PolyData(np.ascontiguousarray(mesh.points), faces)
    poly.point_data["value"] = mesh.value
    poly.point_data["f_r"] = mesh.f
    poly.point_data["wo"] = mesh.wo
    return poly


def write_lobes_vtp(meshes, labels, path):
    """Write lobes as one VTK PolyData file (``.vtp``, readable by ParaView and pyvista),
    atomically. Point arrays: ``f_r`` (V, C) in 1/sr, ``value`` (the radius), ``wo``,
    ``lobe`` (the index of the lobe of each point); field data ``labels`` and ``wi``."""
    import os
    check_writable(path)
    if os.path.splitext(os.fspath(path))[1].lower() != ".vtp":
        raise InputError(f"--mesh-out {os.fspath(path)}: give a .vtp file name (VTK PolyData)")
    pv = pyvista_module()   # writing a file needs no OpenGL window
    parts = []
    for k, mesh in enumerate(meshes):
        poly = lobe_polydata(pv, mesh)
        poly.point_data["lobe"] = np.full(poly.n_points, k, np.int32)
        parts.append(poly)
    merged = parts[0] if len(parts) == 1 else parts[0].append_polydata(*parts[1:])
    merged.field_data["labels"] = np.array([str(s) for s in labels])
    merged.field_data["wi"] = np.asarray(meshes[0].wi)[None, :]
    # VTK writes by file name: a temporary file beside the target, renamed over it
    with atomic_path(path, ".vtp") as tmp:
        merged.save(tmp, binary=True)
    return path


def _font_file():
    """DejaVu Sans (matplotlib's font, with Greek letters) for VTK text; None: VTK's Arial."""
    return font_path(False)


FONT = _font_file()
ARROW_COLORS = {"normal": "#222222", "light": "#f2a900", "mirror": "#7f7f7f",
                "tangent": "#c2185b"}
BACKGROUND = "white"
CMAP = "viridis"
VIEW_ANGLE_DEG = 30.0                   #: the camera's vertical field of view
ELEVATION_DEG = 20.0                    #: of the camera above the ground disc
#: the camera's azimuth for anisotropic lobes, fixed so it does not turn with φi: the tangent
#: x points to the right and a little away from the viewer, y to the left and away; seen
#: edge on only at φi = 67.5° and 247.5°
ANISOTROPIC_CAMERA_PHI_DEG = -22.5
ANISOTROPIC_ELEVATION_DEG = 40.0        #: higher: the lobe's footprint on the ground shows


def camera_for(points, phi_i_deg, view_angle_deg=VIEW_ANGLE_DEG, elevation_deg=ELEVATION_DEG,
               aspect=1.25):
    """A deterministic camera ``(position, focal_point, up)`` that sees ``points`` (N, 3).

    The camera looks at the plane of incidence face on from ``elevation_deg`` above the
    ground, from the side where the light direction (azimuth φi) is on the right of the image
    and its mirror direction on the left. The focal point is on the normal axis (so the
    normal is the vertical centre line of the image) at half the height of the points; the
    distance makes the bounding sphere of the points about the focal point fit the field of
    view (the narrower of the vertical ``view_angle_deg`` and the horizontal one given
    ``aspect`` = width/height).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    zc = 0.5 * float(p[:, 2].max(initial=0.0) + min(float(p[:, 2].min(initial=0.0)), 0.0))
    focal = np.array([0.0, 0.0, zc])
    radius = float(np.sqrt(((p - focal) ** 2).sum(axis=1)).max(initial=0.0)) or 1.0
    phi, e = math.radians(phi_i_deg), math.radians(elevation_deg)
    d = np.array([math.sin(phi) * math.cos(e), -math.cos(phi) * math.cos(e), math.sin(e)])
    half = math.radians(view_angle_deg) / 2
    half = min(half, math.atan(math.tan(half) * aspect))
    dist = 1.02 * radius / math.sin(half)
    return (tuple(focal + dist * d), tuple(focal), (0.0, 0.0, 1.0))


class LobeFigure:
    """A pyvista plotter showing lobes (see the module docstring); :meth:`update` replaces the
    lobes (and the light) in place, :meth:`screenshot` renders and returns the picture.

    Parameters
    ----------
    meshes : sequence of LobeMesh
        The lobes, all for the same light direction.
    labels : sequence of str
        One per lobe: the legend (several lobes) or the title (one).
    phi_i : float
        The light's azimuth in degrees (places the camera).
    size : (int, int)
        Width and height in pixels.
    interactive : bool
        An on-screen window (needs a display) instead of an off-screen one.
    anti_aliasing : bool
        Super-sampling (smoother edges; about 0.3 s more per picture here) or none.
    title : str, optional
        A line of text at the top left; default: what the radius shows and the light angles.
    strip : float
        A fraction of the height kept at the bottom for widgets (:class:`LobeWindow`).
    opacity : sequence of float, optional
        Of each lobe when there are several (default 0.55 each).
    """

    def __init__(self, meshes, labels, *, phi_i=0.0, size=(1000, 800), interactive=False,
                 anti_aliasing=False, title=None, strip=0.0, opacity=None):
        if len(meshes) != len(labels) or not meshes:
            raise ParameterError("give one label per lobe and at least one lobe")
        self.pv = import_pyvista(interactive=interactive)
        self.size = (int(size[0]), int(size[1]))
        self.view_h = max(1, round(self.size[1] * (1 - strip)))    # pixels of the 3D view
        self.phi_i = float(phi_i)
        self.labels = [str(s) for s in labels]
        self._title = title
        self.opacity = [0.55] * len(meshes) if opacity is None else list(opacity)
        if strip > 0:           # a bottom row for widgets (LobeWindow), the scene above it
            pl = self.pv.Plotter(off_screen=not interactive, window_size=list(self.size),
                                 shape=(2, 1), row_weights=[1 - strip, strip], border=False)
            pl.subplot(1, 0)
            pl.set_background("#f2f2f2")
            pl.subplot(0, 0)
        else:
            pl = self.pv.Plotter(off_screen=not interactive, window_size=list(self.size))
        pl.set_background(BACKGROUND)
        if anti_aliasing:
            pl.enable_anti_aliasing("ssaa")
        else:
            pl.disable_anti_aliasing()
        if len(meshes) > 1:
            pl.enable_depth_peeling()
        self.plotter = pl
        self._decor = []
        self.update(meshes)

    # -- contents ---------------------------------------------------------------------------
    def update(self, meshes, title=None):
        """Show ``meshes`` (replacing the lobes shown) and redraw the arrows, disc, camera
        and title for them."""
        pl, pv = self.plotter, self.pv
        if title is not None:
            self._title = title
        meshes = list(meshes)
        if len(meshes) != len(self.labels):
            raise ParameterError(f"give {len(self.labels)} lobes, one per label")
        scale = max(float(np.max(m.value, initial=0.0)) for m in meshes)
        self.scale = scale if scale > 0 else 1.0
        w, h = self.size[0], self.view_h
        self.polys = [lobe_polydata(pv, m) for m in meshes]
        if len(meshes) > 1:
            size = max(8, h // 60)
            step = 2.4 * size
            for k, (poly, label) in enumerate(zip(self.polys, self.labels)):
                color = LOBE_COLORS[k % len(LOBE_COLORS)]
                pl.add_mesh(poly, color=color, opacity=self.opacity[k], smooth_shading=True,
                            specular=0.2,
                            name=f"lobe{k}", reset_camera=False)
                pl.add_text(f"— {label}", position=(12, h - 3.2 * step - k * step),
                            font_size=size, name=f"legend{k}", color=color, font_file=FONT)
        else:
            m = meshes[0]
            pl.add_mesh(self.polys[0], scalars="value", cmap=CMAP,
                        clim=[0.0, self.scale], smooth_shading=True, specular=0.2,
                        show_scalar_bar=True, scalar_bar_args=self._bar_args(m), name="lobe0",
                        reset_camera=False)
            q = "f_r cos θo" if m.cos else "f_r"
            bar = f"log10(1 + {q})\n{q} in 1/sr" if m.log else f"{q}\nin 1/sr"
            text = pl.add_text(bar, position=(w - 6, 0.80 * h), font_size=max(8, h // 75),
                               color="black", name="bar_title", font_file=FONT)
            text.GetTextProperty().SetJustificationToRight()
        self.meshes = meshes
        self.anisotropic = not all(m.isotropic for m in meshes)
        self._decorate(meshes[0].wi)

    def _bar_args(self, m):
        h = self.view_h
        return {"title": "", "vertical": True,
                "position_x": 0.87, "position_y": 0.1, "width": 0.055, "height": 0.68,
                "color": "black", "fmt": "%.3g", "n_labels": 6, "unique_bar": True,
                "title_font_size": max(10, h // 50), "label_font_size": max(9, h // 60)}

    def _decorate(self, wi):
        pl, pv = self.plotter, self.pv
        for name in self._decor:
            pl.remove_actor(name, render=False)
        self._decor = []
        s = self.scale
        pts = np.concatenate([m.points for m in self.meshes])
        reach = max(float(np.hypot(pts[:, 0], pts[:, 1]).max(initial=0.0)), 1e-300)
        length = 1.2 * s
        mirror = np.array([-wi[0], -wi[1], wi[2]])
        radius = max(1.1 * reach, 0.9 * length)
        arrows = [("normal", np.array([0.0, 0.0, 1.0]), length, "n"),
                  ("light", np.asarray(wi), length, "light"),
                  ("mirror", mirror, length, "mirror")]
        if self.anisotropic:        # the brushing direction: along the ground, to its edge
            arrows.append(("tangent", np.array([1.0, 0.0, 0.0]), radius, "tangent x"))
        tips = []
        for key, d, size, text in arrows:
            thin = key in ("mirror", "tangent")
            arrow = pv.Arrow(start=(0, 0, 0), direction=d, scale=size, tip_length=0.12,
                             tip_radius=0.035 * length / size,
                             shaft_radius=(0.007 if thin else 0.012) * length / size)
            pl.add_mesh(arrow, color=ARROW_COLORS[key], name=f"arrow_{key}", smooth_shading=True,
                        reset_camera=False)
            self._decor.append(f"arrow_{key}")
            tips.append((text, 1.07 * size * d))
        disc = pv.Disc(center=(0, 0, -1e-3 * s), inner=0, outer=radius, normal=(0, 0, 1),
                       r_res=1, c_res=120)
        # seen from higher up (anisotropic) the disc faces the head light: dim it to stay grey
        pl.add_mesh(disc, color="#d9d9d9", name="ground", reset_camera=False, ambient=0.3,
                    diffuse=0.55 if self.anisotropic else 1.0)
        self._decor.append("ground")
        phi = math.radians(self.phi_i)
        u = np.array([math.cos(phi), math.sin(phi), 0.0]) * radius
        line = pv.Line(-u + [0, 0, 1e-4 * s], u + [0, 0, 1e-4 * s])
        pl.add_mesh(line, color="#999999", line_width=1, name="plane", reset_camera=False)
        self._decor.append("plane")
        h = self.view_h
        pl.add_point_labels(np.array([t[1] for t in tips]), [t[0] for t in tips],
                            font_size=max(10, h // 45), text_color="black", shape=None,
                            show_points=False, always_visible=True, name="tips",
                            reset_camera=False)
        self._decor.append("tips")
        pl.add_text(self._title_text(wi), position="upper_left", font_size=max(8, h // 70),
                    font_file=FONT,
                    color="black", name="title")
        self._decor.append("title")
        corners = np.concatenate([pts, np.array([t[1] for t in tips]),
                                  [[radius, 0, 0], [-radius, 0, 0], [0, radius, 0],
                                   [0, -radius, 0]]])
        phi, elevation = ((ANISOTROPIC_CAMERA_PHI_DEG, ANISOTROPIC_ELEVATION_DEG)
                          if self.anisotropic else (self.phi_i, ELEVATION_DEG))
        pos, focal, up = camera_for(corners, phi, elevation_deg=elevation,
                                    aspect=self.size[0] / self.view_h)
        pl.camera.view_angle = VIEW_ANGLE_DEG
        pl.camera_position = [pos, focal, up]
        pl.reset_camera_clipping_range()

    def _title_text(self, wi):
        theta = math.degrees(math.atan2(math.hypot(wi[0], wi[1]), wi[2]))
        m = self.meshes[0]
        head = self._title or (self.labels[0] if len(self.meshes) == 1 else
                               f"{len(self.meshes)} lobes")
        view = ("; anisotropic: the camera stays put as φi turns" if self.anisotropic else "")
        return (f"{head}\nradius: {value_title(m.cos, m.log, m.channel, m.f.shape[-1])}; "
                f"light at θi = {theta:.4g}°, φi = {self.phi_i:.4g}°{view}")

    # -- output -----------------------------------------------------------------------------
    def screenshot(self):
        """Render now and return the picture, (H, W, 3) uint8, row 0 at the top."""
        self.plotter.render()
        img = self.plotter.screenshot(return_img=True)
        return np.ascontiguousarray(np.asarray(img)[:, :, :3], dtype=np.uint8)

    def close(self):
        self.plotter.close()


def render_lobes(meshes, labels, *, phi_i=0.0, size=(1000, 800), anti_aliasing=False,
                 title=None, opacity=None):
    """The lobes as an off-screen picture, (H, W, 3) uint8 (see :class:`LobeFigure`)."""
    fig = LobeFigure(meshes, labels, phi_i=phi_i, size=size, anti_aliasing=anti_aliasing,
                     title=title, opacity=opacity)
    try:
        return fig.screenshot()
    finally:
        fig.close()


# -- the interactive window -------------------------------------------------------------------
def slider_params(brdf, prefix=""):
    """``[(name, param), ...]``: the parameters of ``brdf`` a slider can move: scalars and
    colours with a finite range (a colour moves as one value, its mean; see
    :meth:`LobeWindow.set_value`), and those of each component of a sum as ``c1.name``..."""
    comps = brdf.params.get("components") if brdf.name == "sum" else None
    if comps:
        out = []
        for i, c in enumerate(comps):
            out += slider_params(c, f"{prefix}c{i + 1}.")
        return out
    return [(prefix + p.name, p) for p in getattr(brdf, "PARAMS", ())
            if p.kind in ("scalar", "color") and p.low is not None and p.high is not None]


def _log_slider(p):
    """True for a parameter spanning more than three decades (an exponent): its slider moves
    log10(1 + x)."""
    return p.high > 1000 * max(p.low, 1.0)


def _get(brdf, path):
    if "." in path:
        head, rest = path.split(".", 1)
        return _get(brdf.params["components"][int(head[1:]) - 1], rest)
    return brdf.params[path]


def _set(brdf, path, value):
    """A copy of ``brdf`` with the parameter at ``path`` (``name`` or ``c2.name``) set."""
    if "." in path:
        head, rest = path.split(".", 1)
        comps = list(brdf.params["components"])
        i = int(head[1:]) - 1
        comps[i] = _set(comps[i], rest, value)
        return brdf.replace(components=comps)
    return brdf.replace(**{path: value})


class LobeWindow:
    """An interactive lobe window: :class:`LobeFigure` in an X window plus slider widgets for
    θi and each parameter of each model (:func:`slider_params`).

    ``sliders`` maps a slider's name (``theta_i``, ``m1.alpha``, ``m2.c1.reflectance``...)
    to its VTK widget. :meth:`set_value` does what dragging a slider does (moves the widget,
    rebuilds the lobes, re-renders), so tests and scripts can drive the window;
    :meth:`screenshot` returns the current picture and :meth:`show` hands the window to the
    user (it returns when the window is closed). A value the model refuses (e.g. ρd + ρs > 1
    of a normalized lobe) keeps the previous model and shows why at the bottom left.
    """

    def __init__(self, brdfs, labels, *, theta_i=45.0, phi_i=0.0, resolution=64, cos=False,
                 log=False, channel="mean", size=(1000, 800)):
        self.brdfs = list(brdfs)
        self.theta_i, self.phi_i = float(theta_i), float(phi_i)
        self.options = {"resolution": resolution, "cos": cos, "log": log, "channel": channel}
        self.sliders, self._apply, self._ready = {}, {}, False
        items = [("theta_i", "theta_i [deg]", 0.0, 90.0, self.theta_i, False)]  # VTK's font
        for k, brdf in enumerate(self.brdfs):
            for path, p in slider_params(brdf):
                value = float(np.mean(_get(brdf, path)))
                log10 = _log_slider(p)
                title = f"m{k + 1} {path}" + (" [log10(1 + x)]" if log10 else "")
                lo, hi = (math.log10(1 + p.low), math.log10(1 + p.high)) if log10 else \
                    (p.low, p.high)
                items.append((f"m{k + 1}.{path}", title, lo, hi,
                              math.log10(1 + value) if log10 else value, log10))
        columns = 3 if len(items) > 6 else 2 if len(items) > 2 else 1
        rows = -(-len(items) // columns)
        row_h = 62 / size[1]                      # 62 pixels per row of sliders
        strip = min(0.6, rows * row_h + 0.01)
        self.figure = LobeFigure(self._meshes(), labels, phi_i=phi_i, size=size,
                                 interactive=True, strip=strip)
        self.plotter = self.figure.plotter
        self.plotter.subplot(1, 0)
        width = 0.9 / columns
        for i, (name, title, lo, hi, value, log10) in enumerate(items):
            self._apply[name] = log10
            col, row = i % columns, i // columns
            x0 = 0.05 + col * (width + 0.02)
            y = 1 - (row + 0.4) / rows           # the strip's own normalized coordinates; the
            #                                      title hangs below the bar
            widget = self.plotter.add_slider_widget(
                lambda v, n=name: self._changed(n, v), [lo, hi], value=value, title=title,
                pointa=(x0, y), pointb=(x0 + width - 0.04, y), style="modern",
                title_height=0.22 / rows, fmt="%.3g", interaction_event="end",
                color="black", slider_width=0.12 / rows, tube_width=0.04 / rows)
            widget.GetRepresentation().SetLabelHeight(0.16 / rows)
            self.sliders[name] = widget
        self.message = ""
        self._ready = True          # pyvista calls each callback once as it adds the slider
        self.plotter.subplot(0, 0)

    def _meshes(self):
        return [lobe_mesh(b, self.theta_i, self.phi_i, **self.options) for b in self.brdfs]

    def _changed(self, name, slider_value):
        if not self._ready:
            return
        value = 10 ** float(slider_value) - 1 if self._apply[name] else float(slider_value)
        self.message = ""
        if name == "theta_i":
            self.theta_i = min(max(value, 0.0), 90.0)
        else:
            k, path = name.split(".", 1)
            k = int(k[1:]) - 1
            old = _get(self.brdfs[k], path)
            if isinstance(old, np.ndarray):
                mean = float(np.mean(old))
                value = old * (value / mean) if mean > 0 else np.full_like(old, value)
                value = [float(v) for v in value]
            try:
                self.brdfs[k] = _set(self.brdfs[k], path, value)
            except ParameterError as e:
                self.message = f"not applied: {e}"
        self.figure.update(self._meshes())
        self.plotter.add_text(self.message, position="lower_left", font_size=9,
                              color="#b00000", name="message", font_file=FONT)
        self.plotter.render()

    def set_value(self, name, value):
        """Move the slider ``name`` to ``value`` (in parameter units, e.g. degrees for
        ``theta_i``) and update the window as a drag of the slider would."""
        if name not in self.sliders:
            raise ParameterError(f"no slider {name!r}; sliders are {', '.join(self.sliders)}")
        v = math.log10(1 + value) if self._apply[name] else float(value)
        self.sliders[name].GetRepresentation().SetValue(v)
        self._changed(name, self.sliders[name].GetRepresentation().GetValue())

    def open(self):
        """Open the window without handing it to the user (returns at once), so that
        :meth:`set_value` and :meth:`screenshot` can drive it."""
        self.plotter.show(title="brdfviz lobe", auto_close=False, interactive_update=True)

    def screenshot(self):
        """The window's current picture, (H, W, 3) uint8 (open it first)."""
        return self.figure.screenshot()

    def show(self):
        """Open the window for the user; returns when it is closed."""
        self.plotter.show(title="brdfviz lobe")

    def close(self):
        self.figure.close()
