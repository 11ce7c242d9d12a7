r"""Directional albedo of a BRDF, by deterministic quadrature and by Monte Carlo.

The directional albedo (directional-hemispherical reflectance) for light arriving from wi is

.. math:: \rho(\theta_i, \phi_i) = \int_{H^2} f_r(w_i, w_o) \cos\theta_o \, d\omega_o ,

the fraction of the irradiance from wi that the surface reflects (Nicodemus et al. 1977,
eq. 29; Pharr, Jakob & Humphreys, *PBR* 4th ed., Sec. 4.3.2). It is at most 1 for a model
that conserves energy. The integrand is ``brdf.f(wi, wo)`` (f_r, without the cosine) times
cos θo. For the lecture's ``phong`` and ``blinn-phong``, whose f_r carries 1/cos θi
(``f_cos``/cos θi), this is the albedo of that f_r, which grows without bound toward grazing
incidence; :mod:`brdfviz.check` reports it.

Conventions
-----------
* ``theta_i`` is in radians, in [0, π/2]; wi = (sin θi cos φi, sin θi sin φi, cos θi).
* At θi = π/2 exactly, wi lies on the horizon, where every BRDF is zero by the convention of
  :meth:`brdfviz.brdf.base.BRDF.f` (zero when cos θ <= 0). The albedo there is therefore
  returned as exactly 0 without evaluating the BRDF. The limit θi -> π/2 can differ (it is
  1 for a white Lambertian surface): ask for ``numpy.nextafter(numpy.pi / 2, 0)`` to see it.

Quadrature (``method="quadrature"``)
------------------------------------
Spherical coordinates (θ', φ') centred on the mirror direction r = reflect(wi) about the
normal, with φ' = 0 toward the normal::

    wo = cos θ' r + sin θ' (cos φ' t1 + sin φ' t2),
    t1 = (cos θi cos φi, cos θi sin φi, sin θi),  t2 = (-sin φi, cos φi, 0),
    cos θo = cos θi cos θ' + sin θi sin θ' cos φ',   dω = sin θ' dθ' dφ'.

* θ' runs over composite Gauss-Legendre panels graded geometrically from the mirror
  direction, [0, w0], [w0, 2 w0], [2 w0, 4 w0], ... with w0 = 1e-7 rad, so a lobe of any width
  between 1e-7 rad and π is resolved without knowing it (no panel is wider than π/8). More
  panel ends sit where the integrand is not smooth in θ': π/2 - θi (rings start to be cut by
  the horizon), π/2 + θi (the last direction above it), and θi, 2θi, π/2, arccos(cos²θi)
  (where the curves below touch the rings, cross the horizon or each other).
* Each θ'-ring is integrated in φ' over exactly its arc above the horizon, |φ'| < φc with
  cos φc = -cos θi cos θ' / (sin θi sin θ') (the whole ring when that is below -1, none when
  above 1), so the horizon cut is never inside a quadrature cell. The arc is split at φ' = 0
  and ±π/2; when cos θi < 1/2 also at ±cos θi 4^j and ±(π - cos θi 4^j), because half-vector
  lobes (Blinn, microfacet, Ward) are narrower across the plane of incidence than along it
  by about cos θi, and so crowd toward φ' = 0 and φ' = π near grazing incidence; and where
  the ring crosses the curves cos θo = cos θi and φo = φi ± π/2, on which models written in
  the angles of wo switch branch (Oren-Nayar's max(θi, θo) and max(0, cos(φi - φo))).
* Anisotropic models (α_x != α_y; the ratio a = α_min/α_max is read from ``brdf.alphas``,
  from a sum's components, or taken as 1e-3 when a probe finds f not invariant under
  rotation about the normal) concentrate their lobe within about a of the ridges h_x = 0
  and h_y = 0, the planes wo_x = r_x and wo_y = r_y through the mirror direction. For
  a < 0.7 each ring is also split where it crosses them and at a/2 4^j on either side,
  which costs 1.5-3.5 times more evaluations.
* Every panel has ``order`` Gauss-Legendre points. Panels that end at the horizon or at one
  of the special θ' use them after Sidi's sin¹ substitution x = sin(π u / 2), which turns the
  half-integer power singularities found there (the arc length φc(θ') near the horizon,
  Ward's 1/sqrt(cos θo)) into smooth integrands.

Cost and accuracy (measured; ``Albedo.evaluations`` reports the count): for the default
``order`` = 16, 29,696 BRDF evaluations at normal incidence, about 47,000 at 30-60 degrees
and 100,000-130,000 at 80-89 degrees (all roughly proportional to order²); with the numpy
backend about 10 ms per angle at normal incidence and 40 ms at 89 degrees for GGX. With it
the albedo agrees with closed forms to 1e-11 at normal incidence for GGX α = 1e-2 and 1e-4,
normalized Phong n = 0 ... 1e6, exact-normalized Blinn-Phong and the lecture's Phong up to
p = 1e6, and for a white Lambertian at 0-89 degrees (1e-13); against a converged
high-order result it is within ~1e-8 for GGX, Beckmann, Blinn-Phong and Ward lobes at any
incidence up to 89 degrees, and within 1e-10 of scipy's dblquad for Oren-Nayar.
Anisotropic lobes are within 1e-10 for a = 1/4 and 1e-7 ... 4e-7 for a = 1/10 and 1/15
(the error grows as a shrinks; a below 1e-3 is not resolved). Microfacet lobes within 0.1
degree of grazing incidence are within about 1e-6 (GGX α = 0.01 at 89.9 degrees; 5e-9 at
order 24). Compare two orders to see the error of a case.

Monte Carlo (``method="mc"``)
-----------------------------
``sampling="model"`` (the default) draws wo from the model's own density
(:meth:`brdfviz.brdf.base.BRDF.sample`: cosine for diffuse terms, the lobe about the mirror
direction for Phong, half vectors for Blinn, visible normals for GGX, ... see
:mod:`brdfviz.brdf.lobes`), and each sample contributes its weight f_r cos θo / p. Where the
model's density follows f_r cos θo the weights vary little: for a GGX lobe with F = 1 they are
G1(wo) <= 1 whatever α. ``"cosine"`` (p = cos θo / π) and ``"uniform"`` (p = 1/(2π)) over the
hemisphere are the textbook baselines; ``"mixture"`` is the model-blind mixture below (the
method before the models had their own sampling). Measured (``brdfviz bench --only
sampling``, the variance of one sample at the worst of θi = 0, 30, 60, 80°): on a GGX lobe
of α = 0.01 the model's sampling needs about 3·10^4 times fewer samples than the mixture
for the same standard error, on normalized Phong of n = 10^4 about 8·10^3 times fewer.

``sampling="mixture"``: a one-sample mixture (Veach 1997, Sec. 9.2.4) of two densities with
weight 1/2 each:
cosine-weighted hemisphere sampling, p = cos θo / π (Malley's method, PBR 3rd ed.,
Sec. 13.6.3), and a "log-radial" density around the mirror direction, θ' log-uniform in
[1e-7, π] and φ' uniform, p = 1 / (2π ln(π/1e-7) θ' sin θ'). Each sample contributes
f_r cos θo / p_mix with the mixture density p_mix = (p_cos + p_log)/2 (the balance heuristic,
Veach 1997, Sec. 9.2.2); samples below the horizon contribute 0. The standard error reported
is std(contributions)/sqrt(N). The log-radial density puts the same number of samples into
every octave of θ', so lobes of any width get a bounded variance.

References
----------
Nicodemus, F. E., Richmond, J. C., Hsia, J. J., Ginsberg, I. W. & Limperis, T. (1977).
Geometrical Considerations and Nomenclature for Reflectance. NBS Monograph 160.
Davis, P. J. & Rabinowitz, P. (1984). Methods of Numerical Integration, 2nd ed. Academic
Press, Sec. 2.7 (Gauss-Legendre rules) and Sec. 2.9 (compound rules).
Sidi, A. (1993). A New Variable Transformation for Numerical Integration. In Numerical
Integration IV (H. Brass & G. Hämmerlin, eds.), ISNM 112, Birkhäuser, 359-373.
Veach, E. (1997). Robust Monte Carlo Methods for Light Transport Simulation. PhD thesis,
Stanford University, Ch. 9 (multiple importance sampling).
Pharr, M., Jakob, W. & Humphreys, G. (2016). Physically Based Rendering, 3rd ed.,
Sec. 13.6.3 (cosine-weighted hemisphere sampling).

Examples
--------
>>> import numpy as np
>>> from brdfviz import make_brdf
>>> from brdfviz.radiometry import albedo
>>> a = albedo(make_brdf("lambert", reflectance=0.8), np.radians([0, 60]), backend="numpy")
>>> a.value.round(10)
array([[0.8, 0.8, 0.8],
       [0.8, 0.8, 0.8]])
"""

import functools
import math
import numbers
from dataclasses import dataclass

import numpy as np

from . import warp
from .errors import InputError, ParameterError

__all__ = ["Albedo", "albedo", "albedo_quadrature", "albedo_mc", "DEFAULT_ORDER",
           "DEFAULT_SAMPLES", "METHODS", "SAMPLINGS"]

DEFAULT_ORDER = 16
DEFAULT_SAMPLES = 1 << 16
MAX_ORDER = 128
MAX_SAMPLES = 10 ** 8
METHODS = ("quadrature", "mc")
SAMPLINGS = ("model", "mixture", "cosine", "uniform")   #: Monte Carlo densities; the first is the default
THETA_MIN = 1e-7                # first θ' panel end (smallest lobe width resolved), rad
THETA_MAX_PANEL = math.pi / 8   # widest θ' panel, rad
PHI_RATIO = 4.0                 # grading of the φ' panels near grazing incidence
HORIZON_LEVELS = 2              # θ' panels graded (ratio 4) toward the horizon angles
MIN_ASPECT = 1e-3               # most anisotropic lobe (α_min/α_max) the φ' panels resolve
_LOG_RANGE = math.log(math.pi / THETA_MIN)
_CHUNK = 1 << 17                # directions per BRDF call (and per block of rings)
_HALF_PI = math.pi / 2


@dataclass(frozen=True, eq=False)
class Albedo:
    """Directional albedo at a set of incidence angles.

    Attributes
    ----------
    theta_i : numpy.ndarray
        Incidence angles θi, shape (N,), radians.
    value : numpy.ndarray
        ρ(θi) per channel, shape (N, C).
    stderr : numpy.ndarray
        Monte Carlo standard error of ``value``, shape (N, C); zeros for quadrature.
    method : str
        ``"quadrature"`` or ``"mc"``.
    evaluations : int
        BRDF evaluations per incidence angle (for quadrature, the largest over ``theta_i``:
        the panel layout depends on θi).
    """

    theta_i: np.ndarray
    value: np.ndarray
    stderr: np.ndarray
    method: str
    evaluations: int

    def __post_init__(self):
        for key in ("theta_i", "value", "stderr"):
            arr = np.array(getattr(self, key), dtype=np.float64)
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)


# -- validation -----------------------------------------------------------------------------

def _check_brdf(brdf):
    if not (callable(getattr(brdf, "f", None)) and isinstance(getattr(brdf, "channels", None),
                                                              numbers.Integral)):
        raise ParameterError(f"brdf must be a BRDF (e.g. brdfviz.make_brdf('lambert')), "
                             f"got {brdf!r}")


def _theta_array(theta_i):
    """θi as a validated 1-D float64 array."""
    raw = np.asarray(theta_i)
    if raw.dtype.kind not in "fiu" or raw.ndim > 1:
        raise InputError(f"theta_i={theta_i!r} must be a number or a 1-D array of numbers "
                         f"(incidence angles in radians, in [0, pi/2])")
    theta = np.atleast_1d(raw.astype(np.float64))
    if theta.size == 0:
        raise InputError("theta_i is empty; give at least one incidence angle in [0, pi/2] rad")
    bad = ~np.isfinite(theta)
    if bad.any():
        raise InputError(f"theta_i={theta[bad][0]} is not finite; incidence angles must be "
                         f"finite, in [0, pi/2] rad")
    out = (theta < 0) | (theta > _HALF_PI)
    if out.any():
        v = theta[out][0]
        hint = " (looks like degrees: use numpy.radians)" if 0 < v <= 90 else ""
        raise InputError(f"theta_i={v:g} rad is out of range; allowed [0, pi/2] = "
                         f"[0, {_HALF_PI:.6f}] rad{hint}")
    return theta


def _phi(phi_i):
    if (not isinstance(phi_i, numbers.Real) or isinstance(phi_i, bool)) and not (
            isinstance(phi_i, np.ndarray) and phi_i.ndim == 0 and phi_i.dtype.kind in "fiu"):
        raise InputError(f"phi_i={phi_i!r} must be a number (azimuth of wi in radians)")
    phi = float(phi_i)
    if not math.isfinite(phi):
        raise InputError(f"phi_i={phi} is not finite; give the azimuth of wi in radians")
    return phi


def _count(value, name, low, high, what):
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not ok and isinstance(value, float) and value.is_integer():
        ok, value = True, int(value)
    if not ok or not low <= value <= high:
        raise ParameterError(f"{name}={value!r} is not allowed; {name} ({what}) must be an "
                             f"integer in [{low}, {high:,}]")
    return int(value)


def _generator(seed):
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral)
                             or seed < 0):
        raise ParameterError(f"seed={seed!r} is not allowed; give a non-negative integer, None "
                             f"(fresh entropy) or a numpy.random.Generator")
    return np.random.default_rng(seed)


# -- geometry shared by both methods ---------------------------------------------------------

def _incidence_frame(theta, phi):
    """wi, the mirror direction r and the tangents t1 (toward the normal), t2 (horizontal).

    At θ = π/2 exactly cos θ is taken as 0 (wi on the horizon)."""
    c = 0.0 if theta == _HALF_PI else math.cos(theta)
    s = math.sin(theta)
    cp, sp = math.cos(phi), math.sin(phi)
    wi = np.array([s * cp, s * sp, c])
    r = np.array([-s * cp, -s * sp, c])
    t1 = np.array([c * cp, c * sp, s])
    t2 = np.array([-sp, cp, 0.0])
    return wi, r, t1, t2


def _directions(r, t1, t2, ct, st, cp, sp):
    """wo = cos θ' r + sin θ' (cos φ' t1 + sin φ' t2), shape (M, 3), for 1-D arrays of the
    four trig values."""
    a, b = st * cp, st * sp
    wo = np.empty((ct.size, 3))
    for k in range(3):
        wo[:, k] = ct * r[k] + a * t1[k] + b * t2[k]
    return wo


def _evaluate(brdf, wi, wo, backend):
    """f_r(wi, wo) cos θo for (M, 3) wo, in chunks; shape (M, C)."""
    out = np.empty((wo.shape[0], brdf.channels))
    for k in range(0, wo.shape[0], _CHUNK):
        part = wo[k:k + _CHUNK]
        f = np.asarray(brdf.f(wi, part, backend=backend), dtype=np.float64)
        out[k:k + _CHUNK] = f * np.maximum(part[:, 2], 0)[:, None]
    return out


# -- quadrature ------------------------------------------------------------------------------

@functools.lru_cache(maxsize=32)
def _rules(order):
    """Gauss-Legendre nodes and weights on [-1, 1], plain and after Sidi's sin¹ substitution
    x = sin(π u / 2) (points clustered toward both ends): ((x, w), (xs, ws)), read-only."""
    u, w = np.polynomial.legendre.leggauss(order)
    xs = np.sin(np.pi * u / 2)
    ws = w * (np.pi / 2) * np.cos(np.pi * u / 2)
    for a in (u, w, xs, ws):
        a.setflags(write=False)
    return (u, w), (xs, ws)


def _merge_near(edges, points, fraction):
    """Drop entries of ``edges`` closer to one of ``points`` than ``fraction`` of their value."""
    keep = np.ones(edges.size, bool)
    for p in points:
        keep &= np.abs(edges - p) >= fraction * edges
    return edges[keep]


def _theta_panels(theta):
    """Panel ends in θ' for incidence angle θ (< π/2), and which panels touch a special angle
    (those get the sin¹ substitution; the others plain Gauss-Legendre).

    Geometric from THETA_MIN with ratio 2, plus the special angles: π/2 - θ (rings start to
    be cut by the horizon), π/2 + θ (the last ring), and θ, 2θ, π/2, arccos(cos²θ), where the
    curves of :func:`_ring_breaks` touch the rings, cross the horizon or each other. A
    geometric end closer to a special angle than a quarter of its value is dropped, so no
    special angle lies just outside a panel. The panels beside the two horizon angles are
    graded toward them, and panels wider than THETA_MAX_PANEL are split."""
    t_end = _HALF_PI + theta
    special = [_HALF_PI - theta, t_end]
    if theta > 0:
        special += [theta, 2 * theta, _HALF_PI, math.acos(math.cos(theta) ** 2)]
    special = np.unique([s for s in special if 0 < s <= t_end])
    geo = THETA_MIN * 2.0 ** np.arange(64)
    geo = _merge_near(geo[geo < t_end], special, 0.25)
    edges = np.unique(np.concatenate([[0.0], geo, special]))
    # grade the panels next to the horizon angles toward them (ratio 4): masking terms have
    # a boundary layer of width ~α in cos θo there
    q = 4.0 ** -np.arange(1, HORIZON_LEVELS + 1)
    t_cross = _HALF_PI - theta
    extra = list(t_end - (t_end - edges[edges < t_end][-1]) * q)
    above = edges[edges > t_cross]
    if theta > 0 and above.size:
        extra += list(t_cross + (above[0] - t_cross) * q)
    edges = np.unique(np.concatenate([edges, extra]))
    parts = np.maximum(np.ceil(np.diff(edges) / THETA_MAX_PANEL), 1).astype(int)
    sing = np.isin(edges, special)
    sing = sing[1:] | sing[:-1]
    fine, fine_sing = [edges[:1]], []
    for lo, hi, n, s in zip(edges[:-1], edges[1:], parts, sing):
        fine.append(np.linspace(lo, hi, n + 1)[1:])
        fine_sing.append(np.full(n, s))
    return np.concatenate(fine), np.concatenate(fine_sing)


def _phi_panels(theta):
    """Panel ends on the half arc [0, π] of φ' (mirrored for negative φ'): 0, π/2, π and,
    when cos θ < 1/2, cos θ PHI_RATIO^j and π - cos θ PHI_RATIO^j (j >= 0) below π/3 and
    above 2π/3."""
    k = math.cos(theta)
    mid = [_HALF_PI]
    if k < 0.5:
        steps = k * float(PHI_RATIO) ** np.arange(64)
        steps = steps[steps < _HALF_PI / 1.5]
        mid = list(steps) + mid + list(np.pi - steps)
    return np.unique(np.array([0.0] + mid + [np.pi]))


def _ring_breaks(theta, tp):
    """φ' >= 0 where the rings θ' = ``tp`` cross the curves cos θo = cos θi (through the
    mirror direction and wi) and wo_xy · wi_xy = 0 (φo = φi ± π/2), on which models written
    in the angles of wo switch branch (Oren-Nayar's max(θi, θo) and max(0, cos(φi - φo)));
    0 where a ring does not cross them. Shape (rings, 2).

    On a ring, cos θo = cos θi means cos φ' = cot θi tan(θ'/2), and wo · (cos φi, sin φi, 0)
    = 0 means cos φ' = tan θi / tan θ'."""
    out = np.zeros((tp.size, 2))
    if theta <= 0:
        return out
    with np.errstate(all="ignore"):
        ck = math.cos(theta) / math.sin(theta) * np.tan(tp / 2)
        cx = math.tan(theta) / np.tan(tp)
    ok = (tp < 2 * theta) & (np.abs(ck) <= 1)
    out[ok, 0] = np.arccos(ck[ok])
    ok = (tp > theta) & (tp < np.pi - theta) & (np.abs(cx) <= 1)
    out[ok, 1] = np.arccos(cx[ok])
    return out


def _quadrature_one(brdf, theta, phi, order, backend, aspect=1.0):
    """Albedo at one incidence angle (< π/2): (value (C,), evaluations)."""
    wi, r, t1, t2 = _incidence_frame(theta, phi)
    (xg, wg), (xs, ws) = _rules(order)
    # θ' nodes and weights (with the sin θ' of dω)
    te, sing = _theta_panels(theta)
    x = np.where(sing[:, None], xs, xg)
    w = np.where(sing[:, None], ws, wg)
    c, h = (te[1:] + te[:-1]) / 2, (te[1:] - te[:-1]) / 2
    tp = (c[:, None] + h[:, None] * x).ravel()
    tw = (h[:, None] * w).ravel() * np.sin(tp)
    ct, st = np.cos(tp), np.sin(tp)
    # the arc of each ring above the horizon, |φ'| < φc, from
    # cos θo = cos θi cos θ' + sin θi sin θ' cos φ' > 0
    a = math.cos(theta) * ct
    b = math.sin(theta) * st
    with np.errstate(all="ignore"):
        ratio = np.where(b > 0, -a / np.where(b > 0, b, 1), np.where(a > 0, -np.inf, np.inf))
    phic = np.arccos(np.clip(ratio, -1, 1))
    keep = phic > 0
    tp, tw, ct, st, phic = tp[keep], tw[keep], ct[keep], st[keep], phic[keep]
    pe = _phi_panels(theta)
    per_ring = 2 * (pe.size + 2 + 4 * _ridge_widths(aspect).size) * order
    block = max(1, _CHUNK // per_ring)
    value, count = np.zeros(brdf.channels), 0
    for k in range(0, tp.size, block):
        part = slice(k, k + block)
        v, n = _rings(brdf, theta, wi, r, t1, t2, pe, tp[part], tw[part], ct[part], st[part],
                      phic[part], order, backend, aspect)
        value += v
        count += n
    return value, count


def _aspect(brdf, backend):
    """α_min/α_max of the model's lobes, in [MIN_ASPECT, 1] (1: isotropic).

    Read from ``brdf.alphas`` (microfacet and Ward models) or the components of a sum; a
    model without them that is not invariant under rotation about the normal (probed on 64
    fixed direction pairs) is taken as MIN_ASPECT."""
    components = getattr(brdf, "params", {}).get("components")
    if isinstance(components, (list, tuple)) and components:
        return min(_aspect(c, backend) for c in components)
    alphas = getattr(brdf, "alphas", None)
    if alphas is not None:
        ax, ay = (float(a) for a in alphas)
        return max(MIN_ASPECT, min(ax, ay) / max(ax, ay)) if max(ax, ay) > 0 else 1.0
    rng = np.random.default_rng(12345)
    wi = _probe_directions(rng, 64)
    wo = _probe_directions(rng, 64)
    c, s = math.cos(1.0), math.sin(1.0)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    a = np.asarray(brdf.f(wi, wo, backend=backend), dtype=np.float64)
    b = np.asarray(brdf.f(wi @ rot.T, wo @ rot.T, backend=backend), dtype=np.float64)
    same = np.abs(a - b) <= 1e-9 * np.maximum(np.abs(a), np.abs(b)) + 1e-300
    return 1.0 if np.all(same) else MIN_ASPECT


def _probe_directions(rng, n):
    z = rng.uniform(0.05, 1, n)
    phi = rng.uniform(-np.pi, np.pi, n)
    rho = np.sqrt(1 - z * z)
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=-1)


def _ridge_widths(aspect):
    """Offsets of the ridge panel ends from a crossing: 0, ±aspect/2 4^j below π/4 (none for
    aspect >= 0.7, where the plain φ' panels are accurate to ~1e-9)."""
    if aspect >= 0.7:
        return np.zeros(0)
    widths = [0.0]
    g = aspect / 2
    while g < np.pi / 4:
        widths += [g, -g]
        g *= 4
    return np.array(widths)


def _ridge_edges(r, t1, t2, tp, aspect):
    """Signed φ' panel ends around the crossings of the rings θ' = ``tp`` with the planes
    wo_x = r_x and wo_y = r_y through the mirror direction, where the half vector has
    h_x = 0 or h_y = 0: the ridges along which an anisotropic lobe (α_x != α_y) is
    concentrated, across a width of about α_min/α_max in φ'. Ends at the crossing and at
    ± aspect/2 4^j from it. Shape (rings, m), NaN where a ring has no crossing."""
    widths = _ridge_widths(aspect)
    if not widths.size:
        return np.full((tp.size, 0), np.nan)
    half = np.tan(tp / 2)
    out = []
    for k in (0, 1):
        amp, delta = math.hypot(t1[k], t2[k]), math.atan2(t2[k], t1[k])
        with np.errstate(all="ignore"):
            c = np.arccos(r[k] * half / amp) if amp > 0 else np.full(tp.size, np.nan)
        for sign in (1, -1):
            out.append((delta + sign * c)[:, None] + widths)
    return np.concatenate(out, axis=1)


def _split_halves(signed, phic):
    """Signed angles (rings, m) as panel ends on the two half arcs [0, φc]: (positive half,
    negative half), each with values outside [0, φc] (and NaN) moved to 0."""
    wrapped = np.mod(signed + np.pi, 2 * np.pi) - np.pi
    ok = np.isfinite(wrapped)
    pos = np.where(ok & (wrapped >= 0), wrapped, 0)
    neg = np.where(ok & (wrapped < 0), -wrapped, 0)
    return np.minimum(pos, phic[:, None]), np.minimum(neg, phic[:, None])


def _rings(brdf, theta, wi, r, t1, t2, pe, tp, tw, ct, st, phic, order, backend, aspect=1.0):
    """Sum over a block of θ'-rings of weight x f_r cos θo: (value (C,), evaluations)."""
    (xg, wg), (xs, ws) = _rules(order)
    rings = tp.size
    # φ' panels of each ring, clipped to its arc. A last panel shorter than half the one
    # before it is merged into that one, so the arc end is never just outside a panel.
    # Then the ring's own breaks (kept even when close to the arc end).
    base = np.minimum(pe[None, :], phic[:, None])
    j = (pe[None, 1:-1] < phic[:, None]).sum(axis=1)   # index of the last end below φc
    rows = np.nonzero(j > 0)[0]
    j = j[rows]
    short = (phic[rows] - pe[j]) < 0.5 * (pe[j] - pe[j - 1])
    base[rows[short], j[short]] = phic[rows[short]]
    base = np.concatenate([base, np.minimum(_ring_breaks(theta, tp), phic[:, None])], axis=1)
    pos, neg = _split_halves(_ridge_edges(r, t1, t2, tp, aspect), phic)
    value, count = 0.0, 0
    for sign, extra in ((1, pos), (-1, neg)):
        edges = np.sort(np.concatenate([base, extra], axis=1), axis=1)
        pc, ph = (edges[:, 1:] + edges[:, :-1]) / 2, (edges[:, 1:] - edges[:, :-1]) / 2
        # the panel that ends at the horizon gets the sin¹ substitution, the others plain
        at_end = ((edges[:, 1:] == phic[:, None]) & (ph > 0)
                  & (phic < np.pi)[:, None])[:, :, None]
        x = np.where(at_end, xs, xg)
        w = np.where(at_end, ws, wg)
        phi_nodes = (sign * (pc[:, :, None] + ph[:, :, None] * x)).reshape(rings, -1)
        weight = tw[:, None] * (ph[:, :, None] * w).reshape(rings, -1)
        use = weight > 0
        ring = np.broadcast_to(np.arange(rings)[:, None], use.shape)[use]
        p = phi_nodes[use]
        wo = _directions(r, t1, t2, ct[ring], st[ring], np.cos(p), np.sin(p))
        value = value + weight[use] @ _evaluate(brdf, wi, wo, backend)
        count += int(use.sum())
    return value, count


def albedo_quadrature(brdf, theta_i, phi_i=0.0, order=DEFAULT_ORDER, backend="numba"):
    """Directional albedo by composite Gauss-Legendre quadrature around the mirror direction.

    Parameters
    ----------
    brdf : brdfviz.brdf.base.BRDF
        The model (``brdf.f`` and ``brdf.channels`` are used).
    theta_i : float or array_like
        Incidence angle(s) θi in radians, finite, in [0, π/2]; scalar or 1-D.
    phi_i : float, optional
        Azimuth φi of wi in radians (matters for anisotropic models).
    order : int, optional
        Gauss-Legendre points per panel, in θ' and in φ' (1 ... 128). The cost grows as
        order²; see the module docstring for the panel layout and measured accuracy.
    backend : {"numba", "numpy"}, optional
        Passed to ``brdf.f``.

    Returns
    -------
    value : numpy.ndarray
        ρ(θi), shape (N, C).
    stderr : numpy.ndarray
        Zeros of shape (N, C) (the rule is deterministic).

    Notes
    -----
    The number of BRDF evaluations per angle is returned by :func:`albedo` as
    ``Albedo.evaluations``. At θi = π/2 the value is 0 (wi on the horizon).

    References
    ----------
    Davis & Rabinowitz (1984), Sec. 2.7 and 2.9; Sidi (1993). See the module docstring.

    Examples
    --------
    Normalized Phong with ρ_s = 1 reflects everything at normal incidence, for any exponent:

    >>> from brdfviz import make_brdf
    >>> m = make_brdf("phong-normalized", reflectance=0, specular=1, n=1e6)
    >>> value, stderr = albedo_quadrature(m, 0.0, backend="numpy")
    >>> bool(abs(value[0, 0] - 1) < 1e-10), float(stderr.max())
    (True, 0.0)
    """
    value, stderr, _ = _quadrature(brdf, theta_i, phi_i, order, backend)
    return value, stderr


def _quadrature(brdf, theta_i, phi_i, order, backend):
    _check_brdf(brdf)
    theta = _theta_array(theta_i)
    phi = _phi(phi_i)
    order = _count(order, "order", 1, MAX_ORDER, "Gauss-Legendre points per panel")
    value = np.zeros((theta.size, brdf.channels))
    evaluations = 0
    aspect = _aspect(brdf, backend) if np.any(theta < _HALF_PI) else 1.0
    for k, t in enumerate(theta):
        if t == _HALF_PI:
            continue
        value[k], n = _quadrature_one(brdf, float(t), phi, order, backend, aspect)
        evaluations = max(evaluations, n)
    return value, np.zeros_like(value), evaluations


# -- Monte Carlo -----------------------------------------------------------------------------

def _contributions(brdf, wi, r, t1, t2, u, sampling, backend):
    """f_r cos θo / p of the samples u (3, n) for one of :data:`SAMPLINGS`, shape (n, C)."""
    if sampling == "model":
        return brdf.sample(np.broadcast_to(wi, (u.shape[1], 3)), u.T, backend=backend)[1]
    if sampling in ("cosine", "uniform"):
        warped = (warp.square_to_cosine_hemisphere if sampling == "cosine"
                  else warp.square_to_uniform_hemisphere)
        wo = warped(u[1], u[2])
        fcos = _evaluate(brdf, wi, wo, backend)
        up = wo[:, 2] > 0
        pdf = warp.cosine_hemisphere_pdf(wo) if sampling == "cosine" else 1 / (2 * np.pi)
        return np.where(up[:, None], fcos / np.where(up, pdf, 1)[:, None], 0.0)
    return _mixture_contributions(brdf, wi, r, t1, t2, u, backend)


def _mc_one(brdf, theta, phi, samples, rng, backend, sampling="model"):
    """Mean and standard error of f cos θo / p at one incidence angle (< π/2)."""
    wi, r, t1, t2 = _incidence_frame(theta, phi)
    n_done, mean, m2 = 0, np.zeros(brdf.channels), np.zeros(brdf.channels)
    for start in range(0, samples, _CHUNK):
        n = min(_CHUNK, samples - start)
        u = rng.random((3, n))
        contrib = _contributions(brdf, wi, r, t1, t2, u, sampling, backend)
        # Chan et al. (1979) pairwise update of mean and sum of squared deviations
        c_mean = contrib.mean(axis=0)
        c_m2 = ((contrib - c_mean) ** 2).sum(axis=0)
        delta = c_mean - mean
        total = n_done + n
        mean = mean + delta * (n / total)
        m2 = m2 + c_m2 + delta ** 2 * (n_done * n / total)
        n_done = total
    std = np.sqrt(m2 / (n_done - 1))
    return mean, std / math.sqrt(n_done)


def _mixture_contributions(brdf, wi, r, t1, t2, u, backend):
    """f cos θo / p_mix of the cosine / log-radial mixture (module docstring)."""
    cosine = u[0] < 0.5
    # cosine-weighted hemisphere (Malley's method): a uniform point on the unit disk
    # lifted to the hemisphere
    rad, ang = np.sqrt(u[1]), 2 * np.pi * u[2]
    wo_cos = np.stack([rad * np.cos(ang), rad * np.sin(ang), np.sqrt(1 - u[1])], axis=-1)
    # log-radial around the mirror direction
    tq = THETA_MIN * np.exp(_LOG_RANGE * u[1])
    wo_log = _directions(r, t1, t2, np.cos(tq), np.sin(tq), np.cos(ang), np.sin(ang))
    wo = np.where(cosine[:, None], wo_cos, wo_log)
    # θ' of every sample (exact for the log-radial ones)
    x0, x1, x2 = wo @ r, wo @ t1, wo @ t2
    tp = np.where(cosine, np.arctan2(np.hypot(x1, x2), x0), tq)
    in_support = (tp >= THETA_MIN) & (tp < np.pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        p_log = np.where(in_support, 1 / (2 * np.pi * _LOG_RANGE * tp * np.sin(tp)), 0)
    p_cos = np.maximum(wo[:, 2], 0) / np.pi
    p_mix = 0.5 * (p_cos + p_log)
    fcos = _evaluate(brdf, wi, wo, backend)
    up = wo[:, 2] > 0                     # p_cos > 0 there, so p_mix > 0
    contrib = np.zeros_like(fcos)
    contrib[up] = fcos[up] / p_mix[up, None]
    return contrib


def albedo_mc(brdf, theta_i, phi_i=0.0, samples=DEFAULT_SAMPLES, seed=0, backend="numba",
              sampling="model"):
    """Directional albedo by Monte Carlo, with the model's own sampling or a fixed density.

    Parameters
    ----------
    brdf : brdfviz.brdf.base.BRDF
        The model.
    theta_i : float or array_like
        Incidence angle(s) θi in radians, finite, in [0, π/2]; scalar or 1-D.
    phi_i : float, optional
        Azimuth φi of wi in radians.
    samples : int, optional
        Samples (= BRDF evaluations) per incidence angle, 2 ... 10^8.
    seed : int, None or numpy.random.Generator, optional
        Seed of the ``numpy.random.default_rng`` generator; the same seed gives the same
        result. One generator is used for all angles, in order.
    backend : {"numba", "numpy"}, optional
        Passed to ``brdf.f`` (and ``brdf.sample``).
    sampling : {"model", "mixture", "cosine", "uniform"}, optional
        The density of wo (module docstring): the model's own ``sample`` (default), the
        cosine / log-radial mixture, cosine-weighted or uniform over the hemisphere.

    Returns
    -------
    value : numpy.ndarray
        The estimate of ρ(θi), shape (N, C).
    stderr : numpy.ndarray
        Its standard error std(contributions)/sqrt(samples), shape (N, C).

    References
    ----------
    Veach (1997), Sec. 9.2.2 and 9.2.4; PBR 3rd ed., Sec. 13.6.3. See the module docstring.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> m = make_brdf("cook-torrance", alpha=0.3)
    >>> value, stderr = albedo_mc(m, 0.5, samples=20000, backend="numpy")
    >>> exact, _ = albedo_quadrature(m, 0.5, backend="numpy")
    >>> bool(abs(value - exact).max() < 4 * stderr.max())
    True
    """
    value, stderr, _ = _mc(brdf, theta_i, phi_i, samples, seed, backend, sampling)
    return value, stderr


def _sampling(sampling, brdf):
    if not isinstance(sampling, str) or sampling.lower() not in SAMPLINGS:
        raise ParameterError(f"sampling={sampling!r} is not one of {' | '.join(SAMPLINGS)}")
    sampling = sampling.lower()
    if sampling == "model" and not callable(getattr(brdf, "sample", None)):
        raise ParameterError(f"sampling='model' needs a BRDF with a sample method; {brdf!r} "
                             f"has none (give sampling='mixture')")
    return sampling


def _mc(brdf, theta_i, phi_i, samples, seed, backend, sampling="model"):
    _check_brdf(brdf)
    sampling = _sampling(sampling, brdf)
    theta = _theta_array(theta_i)
    phi = _phi(phi_i)
    samples = _count(samples, "samples", 2, MAX_SAMPLES, "Monte Carlo samples per angle")
    rng = _generator(seed)
    value = np.zeros((theta.size, brdf.channels))
    stderr = np.zeros_like(value)
    for k, t in enumerate(theta):
        if t == _HALF_PI:
            continue
        value[k], stderr[k] = _mc_one(brdf, float(t), phi, samples, rng, backend, sampling)
    return value, stderr, samples


# -- front end -------------------------------------------------------------------------------

def albedo(brdf, theta_i, *, phi_i=0.0, method="quadrature", order=None, samples=None, seed=0,
           backend="numba", sampling=None):
    r"""Directional albedo ρ(θi) = ∫ f_r(wi, wo) cos θo dωo over the upper hemisphere.

    Parameters
    ----------
    brdf : brdfviz.brdf.base.BRDF
        The model, e.g. from :func:`brdfviz.make_brdf`.
    theta_i : float or array_like
        Incidence angle(s) θi in radians, finite, in [0, π/2]; a scalar or a 1-D array.
        At exactly π/2 the albedo is 0 (wi lies on the horizon, where f_r = 0).
    phi_i : float, optional
        Azimuth φi of wi in radians (only anisotropic models depend on it).
    method : {"quadrature", "mc"}, optional
        Deterministic quadrature around the mirror direction (default), or Monte Carlo
        (``"monte-carlo"`` is accepted as a synonym).
    order : int, optional
        Quadrature points per panel, 1 ... 128 (default :data:`DEFAULT_ORDER` = 16);
        only with ``method="quadrature"``.
    samples : int, optional
        Monte Carlo samples per angle, 2 ... 10^8 (default :data:`DEFAULT_SAMPLES` = 65536);
        only with ``method="mc"``.
    seed : int, None or numpy.random.Generator, optional
        Seed of the Monte Carlo generator (ignored by quadrature).
    backend : {"numba", "numpy"}, optional
        Passed to ``brdf.f``.
    sampling : {"model", "mixture", "cosine", "uniform"}, optional
        The Monte Carlo density (default ``"model"``: the model's own sampling); only with
        ``method="mc"``.

    Returns
    -------
    Albedo
        ``theta_i`` (N,), ``value`` (N, C), ``stderr`` (N, C; zeros for quadrature),
        ``method``, ``evaluations`` (BRDF evaluations per angle).

    Raises
    ------
    InputError
        ``theta_i`` or ``phi_i`` not finite, not numeric, empty, of more than one dimension,
        or ``theta_i`` outside [0, π/2].
    ParameterError
        Unknown ``method`` or ``sampling``, ``order``/``samples``/``sampling`` not valid or
        given for the other method, bad ``seed`` or ``backend``.

    References
    ----------
    Nicodemus et al. (1977), eq. 29; Davis & Rabinowitz (1984); Sidi (1993); Veach (1997),
    Ch. 9; PBR 3rd ed. Sec. 13.6.3 — see the module docstring for the methods.

    Examples
    --------
    >>> import numpy as np
    >>> from brdfviz import make_brdf
    >>> lecture = make_brdf("phong", kd=0.0, ks=1.0, p=10)
    >>> a = albedo(lecture, 0.0, backend="numpy")
    >>> bool(abs(a.value[0, 0] - 2 * np.pi / 12) < 1e-12)   # 2π/(p+2)
    True
    >>> a.method, a.evaluations
    ('quadrature', 29696)
    >>> mc = albedo(lecture, 0.0, method="mc", samples=10000, backend="numpy")
    >>> bool(abs(mc.value[0, 0] - a.value[0, 0]) < 4 * mc.stderr[0, 0])
    True
    """
    if not isinstance(method, str) or method.lower() not in METHODS + ("monte-carlo",):
        raise ParameterError(f"method={method!r} is not one of quadrature | mc")
    method = "mc" if method.lower() in ("mc", "monte-carlo") else "quadrature"
    if method == "quadrature":
        if samples is not None:
            raise ParameterError(f"samples={samples!r} applies to method='mc'; the quadrature "
                                 f"is set by order")
        if sampling is not None:
            raise ParameterError(f"sampling={sampling!r} applies to method='mc'; the "
                                 f"quadrature takes none")
        value, stderr, evaluations = _quadrature(
            brdf, theta_i, phi_i, DEFAULT_ORDER if order is None else order, backend)
    else:
        if order is not None:
            raise ParameterError(f"order={order!r} applies to method='quadrature'; Monte Carlo "
                                 f"is set by samples")
        value, stderr, evaluations = _mc(
            brdf, theta_i, phi_i, DEFAULT_SAMPLES if samples is None else samples, seed, backend,
            "model" if sampling is None else sampling)
    return Albedo(theta_i=_theta_array(theta_i), value=value, stderr=stderr, method=method,
                  evaluations=evaluations)
