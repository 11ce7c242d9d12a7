r"""Local shading: the radiance a surface point reflects toward the viewer under a scene's lights.

For a point x with unit normal n, seen from the unit direction wo (toward the viewer),

.. math:: L(x, w_o) = \sum_i f_r(w_i, w_o)\, E_i(x) \cos\theta_i + k_a c_a,

where light i brings the irradiance E_i normal to w_i (``Light.illuminate``) and
f_r cos θi is the BRDF's ``f_cos``, zero below the horizon (so a light behind the surface adds
nothing). With the lecture's ``blinn-phong`` material, whose f_cos is k_d (n·L) + k_s (n·h)^s,
this is exactly the lecture's complete model
c = Σ_i c_li (k_d (L_i·n) + k_s (h_i·n)^s) + k_a c_a (R, G, B separate); with ``phong``
the same with (R·e)^p.

The ambient term
----------------
The lecture writes the ambient term k_a c_a. Its k_a is taken from the material
(:func:`ambient_coefficient`): the ``ka`` parameter of the lecture's models; else the diffuse
albedo ``reflectance`` of a physically based model (a Lambertian surface under uniform
radiance c_a reflects ρ_d c_a); for a ``sum``, the sum of its components' k_a; else 0.
Note that the lecture's models default to ka = 0: give ``ka`` to see the ambient light.

"Model only what a scene needs"
-------------------------------
A :class:`ShadingPlan` is built once per material and scene: it holds only the scene's lights
that bring any light (a light whose irradiance or intensity is 0 in every channel is left
out) and the ambient term only when the scene has an ambient light and k_a c_a is not 0.
:meth:`ShadingPlan.full` builds the plan that evaluates every term - every light type
(absent ones with intensity 0) and the ambient term - for timing the savings; both give the
same radiance to the last bit (a term left out adds exactly 0).

References
----------
Phong, B. T. (1975). Illumination for Computer Generated Pictures. CACM 18(6), 311-317.
Blinn, J. F. (1977). Models of Light Reflection for Computer Synthesized Pictures. SIGGRAPH
'77, 192-198.
Pharr, M., Jakob, W. & Humphreys, G. (2023). Physically Based Rendering, 4th ed., Sec. 4.3
(surface reflection: the reflection equation) and Ch. 12 (point, spot and distant lights).
Duff, T. et al. (2017). Building an Orthonormal Basis, Revisited. JCGT 6(1), 1-8.

Examples
--------
>>> from brdfviz import make_brdf
>>> from brdfviz.lights import make_light
>>> plan = ShadingPlan(make_brdf("lambert", reflectance=0.5),
...                    [make_light("directional", direction=[0, 0, -1], irradiance=np.pi)])
>>> plan.shade([[0, 0, 0.0]], [[0, 0, 1.0]], [[0, 0, 1.0]]).round(12).tolist()
[[0.5, 0.5, 0.5]]
"""

import numpy as np

from .brdf.base import BACKENDS, BRDF
from .errors import InputError, ParameterError
from .geometry import frame, normalize, to_local
from .lights import LIGHTS, Ambient, Directional, Point, Spot

__all__ = ["ShadingPlan", "ambient_coefficient", "light_color", "f_cos_into"]


def ambient_coefficient(brdf):
    """k_a of the ambient term k_a c_a for a material (see the module docstring).

    Parameters
    ----------
    brdf : brdfviz.brdf.base.BRDF

    Returns
    -------
    numpy.ndarray, shape (channels,), float64
        ``ka`` if the model has it; else ``reflectance`` (diffuse albedo ρ_d); for a ``sum``
        the sum over its components; else zeros.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> ambient_coefficient(make_brdf("blinn-phong", ka=0.1)).tolist()
    [0.1, 0.1, 0.1]
    >>> ambient_coefficient(make_brdf("lambert", reflectance=[0.5, 0.2, 0.1])).tolist()
    [0.5, 0.2, 0.1]
    """
    params = brdf.params
    if "ka" in params:
        return np.array(params["ka"], dtype=np.float64)
    if "reflectance" in params:
        return np.array(params["reflectance"], dtype=np.float64)
    if "components" in params:
        return sum(ambient_coefficient(c) for c in params["components"])
    return np.zeros(brdf.channels)


def light_color(light):
    """The colour parameter of a light: irradiance, intensity or (ambient) color, (C,)."""
    for key in ("irradiance", "intensity", "color"):
        if key in light.params:
            return np.asarray(light.params[key], dtype=np.float64)
    raise ParameterError(f"{type(light).__name__} has no irradiance, intensity or color")


def _split_lights(lights, ambient):
    """(non-ambient lights, ambient colour or None): Ambient objects in ``lights`` add to it."""
    if isinstance(ambient, Ambient):
        ambient = light_color(ambient)
    elif ambient is not None:
        ambient = np.asarray(ambient, dtype=np.float64).reshape(-1)
    rest = []
    for light in lights:
        if isinstance(light, Ambient):
            c = light_color(light)
            ambient = c if ambient is None else ambient + c
        else:
            rest.append(light)
    return tuple(rest), ambient


class ShadingPlan:
    """The terms one material needs under one set of lights, ready to shade many points.

    Parameters
    ----------
    brdf : brdfviz.brdf.base.BRDF
        The material.
    lights : sequence of brdfviz.lights.Light, optional
        The scene's lights (an ``Ambient`` among them is added to ``ambient``).
    ambient : array_like of shape (channels,) or brdfviz.lights.Ambient or None, optional
        The ambient light c_a; None when the scene has none.
    backend : {"numba", "numpy"}, optional
        The BRDF evaluation: fused numba kernels (default) or the numpy reference.

    Attributes
    ----------
    brdf, backend
    lights : tuple
        The lights that are evaluated (those bringing any light, in the scene's order).
    ambient_term : numpy.ndarray of shape (channels,) or None
        k_a c_a, or None when it is not evaluated.
    channels : int

    Raises
    ------
    ParameterError
        Lights, ambient or material with different channel counts, or an unknown backend.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> from brdfviz.lights import make_light
    >>> m = make_brdf("lambert")
    >>> ShadingPlan(m, [make_light("point", intensity=0.0)], None).terms
    ()
    >>> ShadingPlan.full(m, [make_light("point")], None).terms
    ('point', 'directional', 'spot', 'ambient')
    """

    def __init__(self, brdf, lights=(), ambient=None, *, backend="numba"):
        self._setup(brdf, lights, ambient, backend, every_term=False)

    @classmethod
    def full(cls, brdf, lights=(), ambient=None, *, backend="numba"):
        """The plan that evaluates every term: the given lights (even of zero power), a light
        of intensity 0 of each type not among them, and the ambient term (c_a = 0 when
        ``ambient`` is None). Same radiance as ``ShadingPlan(...)``, more work."""
        plan = cls.__new__(cls)
        plan._setup(brdf, lights, ambient, backend, every_term=True)
        return plan

    def _setup(self, brdf, lights, ambient, backend, every_term):
        if backend not in BACKENDS:
            raise ParameterError(f"backend={backend!r} is not one of {', '.join(BACKENDS)}")
        lights, ambient = _split_lights(lights, ambient)
        c = brdf.channels
        for light in lights:
            if light.channels != c:
                raise ParameterError(f"a {light.name} light has {light.channels} channels and "
                                     f"the material {brdf.name} {c}; they must agree")
        if ambient is not None and ambient.size not in (1, c):
            raise ParameterError(f"the ambient light has {ambient.size} channels and the "
                                 f"material {brdf.name} {c}; they must agree")
        term = None if ambient is None else ambient_coefficient(brdf) * ambient
        if every_term:
            have = {light.name for light in lights}
            zero = np.zeros(c)
            extra = [LIGHTS[k](**{"irradiance" if k == "directional" else "intensity": zero})
                     for k in ("directional", "point", "spot") if k not in have]
            lights = lights + tuple(extra)
            term = np.zeros(c) if term is None else term
        else:
            lights = tuple(light for light in lights if np.any(light_color(light) != 0))
            term = term if term is not None and np.any(term != 0) else None
        self.brdf, self.backend, self.channels = brdf, backend, c
        self.lights, self.ambient_term = lights, term

    @property
    def terms(self):
        """Names of the evaluated terms, in order (light types, then "ambient")."""
        return tuple(light.name for light in self.lights) + \
            (("ambient",) if self.ambient_term is not None else ())

    def light_table(self):
        """The lights as the numba kernels take them (:mod:`brdfviz.kernels.lights`): a
        (K, 13) float64 table, one row per light of :attr:`lights` (kind; wi of a directional
        light or the position; a spot's axis, cos θ_max, cos θ_beam, exponent, falloff index,
        cone and beam in degrees), and the (K, C) intensities or irradiances.

        Examples
        --------
        >>> from brdfviz import make_brdf
        >>> from brdfviz.lights import make_light
        >>> plan = ShadingPlan(make_brdf("lambert"), [make_light("point", position=[1, 2, 3])])
        >>> table, intensity = plan.light_table()
        >>> table[0, :4].tolist(), intensity.tolist()
        ([1.0, 1.0, 2.0, 3.0], [[1.0, 1.0, 1.0]])
        """
        from .kernels.lights import COLUMNS, DIRECTIONAL, FALLOFFS, POINT, SPOT
        table = np.zeros((len(self.lights), len(COLUMNS)))
        intensity = np.zeros((len(self.lights), self.channels))
        for row, e, light in zip(table, intensity, self.lights):
            e[:] = light_color(light)
            if isinstance(light, Directional):
                row[:4] = DIRECTIONAL, *light._wi
                continue
            if not isinstance(light, (Point, Spot)):
                raise ParameterError(f"the numba kernels have no twin of the {light.name} light")
            row[:4] = SPOT if isinstance(light, Spot) else POINT, *light.position
            if isinstance(light, Spot):
                row[4:] = (*light._axis, np.cos(np.radians(light.cone_deg)),
                           np.cos(np.radians(light.beam)), light.exponent,
                           FALLOFFS.index(light.falloff), light.cone_deg, light.beam)
        return table, intensity

    def shade(self, points, normals, wo, tangents=None):
        """Reflected radiance at world-space points toward the viewer.

        Parameters
        ----------
        points : array_like, shape (..., 3)
            Surface points (world space), finite.
        normals : array_like, shape (..., 3)
            Surface normals (normalized here; zero length is an error).
        wo : array_like, shape (..., 3)
            Directions toward the viewer (normalized here; zero length is an error).
        tangents : array_like, shape (..., 3), optional
            First tangent of the local frame (anisotropic materials): projected onto the
            tangent plane and normalized; where that is zero, and when not given, the frame of
            :func:`brdfviz.geometry.frame` (Duff et al. 2017). Isotropic materials do not
            depend on it.

        Returns
        -------
        numpy.ndarray, shape (..., channels), float64
            Σ_i f_cos(wi_i, wo) E_i + k_a c_a, with directions in the local frame (s, t, n).
            The shapes of the inputs broadcast.

        Raises
        ------
        InputError
            Malformed shapes, non-finite values, zero-length normals or view directions.

        Examples
        --------
        >>> from brdfviz import make_brdf
        >>> from brdfviz.lights import make_light
        >>> plan = ShadingPlan(make_brdf("lambert", reflectance=1.0),
        ...                    [make_light("point", position=[0, 0, 2], intensity=4 * np.pi)])
        >>> plan.shade([0, 0, 0.0], [0, 0, 1.0], [0, 0, 1.0]).round(12).tolist()   # E = I/d²
        [1.0, 1.0, 1.0]
        """
        p, n, v, shape = _prepare(points, normals, wo, tangents)
        s, t = frame(n, None if tangents is None else
                     np.broadcast_to(_as_float(tangents, "tangents"), shape + (3,)).reshape(-1, 3))
        wo_l = to_local(v, s, t, n)
        out = np.zeros((p.shape[0], self.channels))
        for light in self.lights:
            wi, e = light.illuminate(p)
            out += self.brdf.f_cos(to_local(wi, s, t, n), wo_l, backend=self.backend) * e
        if self.ambient_term is not None:
            out += self.ambient_term
        return out.reshape(shape + (self.channels,))


def f_cos_into(plan, wi, wo, out=None):
    """``plan.brdf.f_cos(wi, wo)`` (N, C) float64 of a :class:`ShadingPlan` for C-contiguous
    float64 (N, 3) local directions, into ``out`` (reused if of that shape): the BRDF's numba
    kernel called directly, without ``f_cos``'s input preparation and fresh output, when the
    model has the base class's evaluation (for a plan of backend "numba", or "auto" in the
    fused paths, which have loaded numba)."""
    brdf, shape = plan.brdf, (len(wo), plan.channels)
    if out is None or out.shape != shape:
        out = np.empty(shape)
    if (plan.backend != "numpy" and type(brdf)._evaluate is BRDF._evaluate
            and type(brdf).f_cos is BRDF.f_cos and wi.dtype == wo.dtype == np.float64
            and wi.flags.c_contiguous and wo.flags.c_contiguous and len(wi) == len(wo)):
        try:
            brdf._numba(wi, wo, True, out)
            return out
        except NotImplementedError:
            pass
    out[...] = brdf.f_cos(wi, wo, backend=plan.backend)
    return out


def _as_float(a, name):
    a = np.asarray(a)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise InputError(f"{name} must have a last axis of length 3 (x, y, z), got shape {a.shape}")
    if a.dtype.kind not in "fiu":
        raise InputError(f"{name} must be numeric, got dtype {a.dtype}")
    a = a.astype(np.float64, copy=False)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} has a NaN or infinite component; give finite values")
    return a


def _prepare(points, normals, wo, tangents):
    """Flat (N, 3) points, unit normals and unit wo, and the broadcast leading shape."""
    p = _as_float(points, "points")
    n = _as_float(normals, "normals")
    v = _as_float(wo, "wo")
    try:
        shape = np.broadcast_shapes(p.shape, n.shape, v.shape,
                                    *(() if tangents is None else (np.shape(tangents),)))[:-1]
    except ValueError:
        raise InputError(f"points {p.shape}, normals {n.shape} and wo {v.shape} do not "
                         f"broadcast") from None
    flat = [np.broadcast_to(a, shape + (3,)).reshape(-1, 3) for a in (p, n, v)]
    return flat[0], normalize(flat[1], "normals"), normalize(flat[2], "wo"), shape
