"""Light sources: directional, point, spot and ambient, registered by name.

Every light (but ambient) has ``illuminate(points) -> (wi, E)``: the unit direction from each
point toward the light and the irradiance E (..., C) the light brings on a surface
perpendicular to wi. The radiance a surface reflects toward wo is then f_r(wi, wo) E cos θi.

Units: a directional light's ``irradiance`` is in W/m² normal to the beam; a point or spot
light's ``intensity`` is in W/sr, so E = I / d². A ``direction`` is the way the light travels
(from the light into the scene), as in pbrt-v4 and Mitsuba 3.
"""

import difflib

import numpy as np

from .errors import InputError, ParameterError
from .params import Param, Parametrized

LIGHTS = {}
#: the largest intensity (W/sr), irradiance or ambient light (W/m²): with f_r at most
#: brdfviz.tables.MAX_VALUE (1e20 1/sr) every rendered radiance stays finite in float32
MAX_POWER = 1e15


def register(cls):
    LIGHTS[cls.name] = cls
    return cls


def make_light(name, **params):
    """Build the light registered as ``name`` (directional, point, spot, ambient)."""
    if name not in LIGHTS:
        near = difflib.get_close_matches(str(name), LIGHTS, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ";"
        raise ParameterError(f"unknown light type {name!r}{hint} types are: {', '.join(LIGHTS)}")
    return LIGHTS[name](**params)


def _points(points):
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 0 or p.shape[-1] != 3:
        raise InputError(f"points must have a last axis of length 3, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError("a shading point has a NaN or infinite coordinate; points must be finite")
    return p


def _unit(v, where, key):
    n = np.linalg.norm(v)
    if n == 0:
        raise ParameterError(f"{where}: {key} must not be the zero vector")
    return v / n


class Light(Parametrized):
    """Base of the lights; subclasses implement ``illuminate``."""

    def illuminate(self, points):
        raise NotImplementedError


def _toward(position, points):
    """Unit directions from ``points`` to ``position`` and the squared distances.

    A point light at the shaded point itself (d = 0) has no direction and would bring infinite
    irradiance; we give it wi = 0 and E = 0 there (it lights nothing it sits on), so shading
    stays finite and the light's effect on every other point is unchanged.
    """
    d = position - points
    with np.errstate(over="ignore", under="ignore"):
        d2 = np.sum(d * d, axis=-1)
    safe = np.where(d2 > 0, d2, 1)
    wi = np.where((d2 > 0)[..., None], d / np.sqrt(safe)[..., None], 0)
    odd = ~((d2 >= np.finfo(np.float64).tiny) & (d2 < np.inf))
    if odd.any():
        # d² denormal (a light 1e-160 away: its square root has lost digits), 0 or inf (1e200
        # away): scale by the largest component before squaring, for these rows only
        m = np.max(np.abs(d[odd]), axis=-1, keepdims=True)
        u = d[odd] / np.where(m > 0, m, 1)
        u2 = np.sum(u * u, axis=-1, keepdims=True)          # in [1, 3] where m > 0
        with np.errstate(over="ignore", under="ignore"):
            d2[odd] = (m * m * u2)[..., 0]
        wi[odd] = np.where(m > 0, u / np.sqrt(np.where(m > 0, u2, 1)), 0)
    return wi, d2


def inverse_square(intensity, d2):
    """The inverse-square law E = I / d² (W/m²), 0 where d² = 0, at most :data:`MAX_POWER`.

    ``d2`` broadcasts against ``intensity`` (give it a trailing axis for channels). At d = 0
    the light sits on the point and lights nothing there (see :func:`_toward`); a light closer
    than sqrt(I / MAX_POWER) (3·10⁻⁸ m for I = 1 W/sr) gives the irradiance of that distance,
    because I / d² would otherwise grow past every float32 (and, below d ~ 1e-146, every
    float64) value however finite the scene, and the largest irradiance a light may have is
    MAX_POWER anyway.

    >>> inverse_square(np.array([4.0]), np.array([[4.0], [0.0], [1e-40]])).ravel().tolist()
    [1.0, 0.0, 1000000000000000.0]
    """
    with np.errstate(over="ignore", divide="ignore"):
        e = np.minimum(intensity / np.where(d2 > 0, d2, 1), MAX_POWER)
    return np.where(d2 > 0, e, 0)


@register
class Directional(Light):
    r"""A light at infinity: wi = -direction everywhere, E = irradiance.

    =========  =========  ======  ============  ==================================
    parameter  default    unit    range         meaning
    =========  =========  ======  ============  ==================================
    direction  (0,0,-1)   -       non-zero      way the light travels
    irradiance 1          W/m²    [0, 1e15]     irradiance normal to the beam
    =========  =========  ======  ============  ==================================
    """

    name = "directional"
    PARAMS = (Param("direction", (0.0, 0.0, -1.0), "-", kind="vector", doc="way the light travels"),
              Param("irradiance", 1.0, "W/m²", 0, MAX_POWER, "color", doc="irradiance normal to the beam"))

    def _validate(self):
        self._wi = -_unit(self.direction, self.name, "direction")

    def illuminate(self, points):
        p = _points(points)
        wi = np.broadcast_to(self._wi, p.shape)
        return wi, np.broadcast_to(self.irradiance, p.shape[:-1] + (self.channels,))


@register
class Point(Light):
    r"""An isotropic point light with inverse-square falloff: E = I / d².

    =========  =======  =====  ==========  =================================
    parameter  default  unit   range       meaning
    =========  =======  =====  ==========  =================================
    position   (0,0,5)  m      finite      where the light is
    intensity  1        W/sr   [0, 1e15]   radiant intensity
    =========  =======  =====  ==========  =================================

    A point light at the shaded point brings nothing there (see :func:`_toward`).
    """

    name = "point"
    PARAMS = (Param("position", (0.0, 0.0, 5.0), "m", kind="vector", doc="light position"),
              Param("intensity", 1.0, "W/sr", 0, MAX_POWER, "color", doc="radiant intensity"))

    def illuminate(self, points):
        wi, d2 = _toward(self.position, _points(points))
        return wi, inverse_square(self.intensity, d2[..., None])


def smoothstep(a, b, x):
    """pbrt-v4's SmoothStep: 0 below a, 1 above b, 3t² - 2t³ between (t = (x - a)/(b - a))."""
    t = np.clip((x - a) / (b - a), 0, 1)
    return t * t * (3 - 2 * t)


@register
class Spot(Light):
    r"""A spot light: a point light whose intensity depends on the angle θ to its axis.

    falloff = ``power`` (default, the lecture): E = I (cos θ)^f / d² where cos θ > cos θ_max
    and 0 where cos θ <= cos θ_max, so a point exactly on the cone's edge is dark.
    ``smoothstep`` (pbrt-v4 SpotLight::I): I smoothstep(cos θ_max, cos θ_beam, cos θ).
    ``linear`` (Mitsuba 3 spot): 1 inside the beam, then linear in the angle θ from 1 at
    beam_deg to 0 at cone_deg. cos θ = -L·d, with L toward the light and d the spot direction.

    =========  =========  =======  ===========================  ==========================
    parameter  default    unit     range                        meaning
    =========  =========  =======  ===========================  ==========================
    position   (0,0,5)    m        finite                       where the light is
    direction  (0,0,-1)   -        non-zero                     axis (way the light travels)
    intensity  1          W/sr     [0, 1e15]                    intensity on the axis
    cone_deg   30         degrees  (0, 180)                     θ_max, the cut-off
    exponent   1          1        [0, 1e6]                     f (power falloff)
    falloff    power      -        power | smoothstep | linear  the angular profile
    beam_deg   None       degrees  [0, cone_deg), None = 3/4    full-intensity half-angle
                                   of cone_deg                  (smoothstep, linear)
    =========  =========  =======  ===========================  ==========================
    """

    name = "spot"
    PARAMS = (Param("position", (0.0, 0.0, 5.0), "m", kind="vector", doc="light position"),
              Param("direction", (0.0, 0.0, -1.0), "-", kind="vector", doc="axis, way the light travels"),
              Param("intensity", 1.0, "W/sr", 0, MAX_POWER, "color", doc="intensity on the axis"),
              Param("cone_deg", 30.0, "degrees", 1e-6, 179.999, doc="cut-off angle θ_max"),
              Param("exponent", 1.0, "1", 0, 1e6, doc="exponent f of the power falloff"),
              Param("falloff", "power", "-", kind="choice", choices=("power", "smoothstep", "linear"),
                    doc="angular profile"),
              Param("beam_deg", None, "degrees", 0, 179.999, "optional",
                    doc="full-intensity half-angle (default 3/4 of cone_deg)"))

    def _validate(self):
        self._axis = _unit(self.direction, self.name, "direction")
        if self.beam_deg is not None and self.beam_deg >= self.cone_deg:
            raise ParameterError(f"spot: beam_deg={self.beam_deg:g} must be below cone_deg="
                                 f"{self.cone_deg:g}")

    @property
    def beam(self):
        """Half-angle of full intensity in degrees (3/4 of the cone when not given, as Mitsuba 3)."""
        return 0.75 * self.cone_deg if self.beam_deg is None else self.beam_deg

    def profile(self, cos_theta):
        """The angular factor (0 to 1) at cos θ to the axis."""
        cos_max = np.cos(np.radians(self.cone_deg))
        inside = cos_theta > cos_max
        if self.falloff == "power":
            c = np.where(inside, cos_theta, 0)
            return np.where(inside & (c > 0), np.maximum(c, 0) ** self.exponent, 0)
        if self.falloff == "smoothstep":
            return smoothstep(cos_max, np.cos(np.radians(self.beam)), cos_theta)
        theta = np.degrees(np.arccos(np.clip(cos_theta, -1, 1)))
        return np.where(inside, np.clip((self.cone_deg - theta) / (self.cone_deg - self.beam), 0, 1), 0)

    def illuminate(self, points):
        wi, d2 = _toward(self.position, _points(points))
        cos_theta = -np.sum(wi * self._axis, axis=-1)
        return wi, inverse_square(self.intensity * self.profile(cos_theta)[..., None],
                                  d2[..., None])


@register
class Ambient(Light):
    r"""The lecture's ambient term: a surface reflects k_a c_a whatever its orientation.

    =========  =======  =====  =========  ======================
    parameter  default  unit   range      meaning
    =========  =======  =====  =========  ======================
    color      0        W/m²   [0, 1e15]  ambient light c_a
    =========  =======  =====  =========  ======================
    """

    name = "ambient"
    PARAMS = (Param("color", 0.0, "W/m²", 0, MAX_POWER, "color", doc="ambient light c_a"),)

    def illuminate(self, points):
        p = _points(points)
        return np.zeros_like(p), np.broadcast_to(self.color, p.shape[:-1] + (self.channels,))
