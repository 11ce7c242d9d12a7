r"""Fitting analytic BRDF models to tables of measured (or emulated) samples.

:func:`fit_table` finds the parameters p of a registered model that minimize

.. math:: E(p) = \sqrt{\frac{1}{M} \sum_{k, c} r_{kc}(p)^2}, \qquad
          r_{kc} = T\big(f_p(w_{i,k}, w_{o,k})_c \cos\theta_{i,k}\big)
                 - T\big(f_{\mathrm{tab},kc} \cos\theta_{i,k}\big)

over the table's valid samples k and channels c (M terms), with the transform T of the
``metric``:

``"cbrt-cos"`` (default)
    T(x) = x^(1/3): the cube root of the cosine-weighted BRDF (Ngan et al. 2005). The cosine
    takes away the weight of grazing incidence, where f_r of many models and tables is large
    and unreliable, and the cube root compresses the highlight's dynamic range so that the
    tails and the diffuse part count as much as the peak.
``"log-cos"``
    T(x) = sign(x) log(1 + |x|): Löw et al.'s (2012) log metric, log(1 + f_r cos θi) (odd in
    x so that a noisy negative sample stays finite).
``"linear-cos"``
    T(x) = x: plain least squares on f_r cos θi (dominated by the highlight; for comparison).

Parameters
----------
Every ``scalar`` and ``color`` parameter of the model is fitted unless fixed; ``choice``,
``optional`` (e.g. ``alpha_x``) and list parameters are fixed, from ``fixed`` or their
defaults. A colour parameter has one free value **per channel**; scalar parameters are shared
by all channels, and all channels are fitted together. Parameters that do not change the
model's values at all for the other settings (``f0`` when ``fresnel = "none"``, ``eta`` with
Schlick's Fresnel) are found by a probe and fixed at their start value; the probe is made at
the start and at the middle of every range, so that a parameter whose effect another one
gates (the principled model's ``clearcoat_gloss`` while ``clearcoat`` starts at 0) is fitted. Bounds are each
parameter's declared range (:class:`brdfviz.params.Param`), narrowed by ``bounds``; models that
refuse ρ_d + ρ_s > 1 are fitted in the coordinates (ρ_d, u) with ρ_s = u (1 − ρ_d), u in
[0, 1], so every trial model is valid. Parameters whose range spans many decades (α, the
exponent n, η) are optimized in log coordinates.

The optimizer is :func:`scipy.optimize.least_squares` (trust-region reflective, box bounds,
forward-difference Jacobian). Several starts (``starts``) are log-spaced over
:data:`START_RANGES` (α, the exponents n, p, s, σ and η, all together: start k takes the
k-th value of each; the principled model's roughness too); each start's result is reported
and the lowest E wins. The problem is
multi-modal e.g. for the exact dielectric Fresnel term: η and 1/η give the same reflectance
at normal incidence, and η = 1 (F = 0) is a ridge between the two basins, so a start at
η < 1 stays there.

References
----------
Ngan, A., Durand, F. & Matusik, W. (2005). Experimental Analysis of BRDF Models.
Eurographics Symposium on Rendering, 117-126 (fitting error on the cube root of
f_r cos θi).
Löw, J., Kronander, J., Ynnerman, A. & Unger, J. (2012). BRDF Models for Accurate and
Efficient Rendering of Glossy Surfaces. ACM Trans. Graph. 31(1), 9 (the log(1 + f_r cos θi)
metric).
Branch, M. A., Coleman, T. F. & Li, Y. (1999). A Subspace, Interior, and Conjugate Gradient
Method for Large-Scale Bound-Constrained Minimization Problems. SIAM J. Sci. Comput. 21(1),
1-23 (the trust-region reflective method of ``least_squares``).

Examples
--------
>>> import numpy as np
>>> from brdfviz import make_brdf
>>> from brdfviz.geometry import spherical_to_cartesian
>>> from brdfviz.tables import Table
>>> rng = np.random.default_rng(1)
>>> wi = spherical_to_cartesian(np.arccos(rng.uniform(0.05, 1, 2000)), rng.uniform(0, 6.3, 2000))
>>> wo = spherical_to_cartesian(np.arccos(rng.uniform(0.05, 1, 2000)), rng.uniform(0, 6.3, 2000))
>>> truth = make_brdf("ward", reflectance=0.3, specular=0.1, alpha=0.2)
>>> table = Table(wi, wo, truth.f(wi, wo), np.ones(2000, bool))
>>> fit = fit_table(table, "ward", starts=1)
>>> round(float(fit.params["alpha"]), 6), fit.free
(0.2, ('reflectance', 'specular', 'alpha'))
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..brdf import model_class
from ..errors import InputError, ParameterError
from ..files import jsonable
from ..scene_file import scene_from_dict
from ..spectra.colorimetry import delta_e_2000, linear_srgb_to_xyz
from ..sphere import render_sphere
from ..tables.table import Table

__all__ = ["METRICS", "START_RANGES", "DEFAULT_SAMPLES", "FitResult", "fit_table",
           "metric_transform", "fit_errors", "sphere_renders", "sphere_delta_e"]

METRICS = ("cbrt-cos", "log-cos", "linear-cos")

#: (low, high) of the log-spaced start values of the shape parameters, in their units
START_RANGES = {"alpha": (0.02, 0.8), "n": (3.0, 3000.0), "sigma": (5.0, 60.0),
                "eta": (0.5, 2.5), "p": (3.0, 3000.0), "s": (3.0, 3000.0),
                "roughness": (0.1, 0.8)}

#: valid samples used by default (a random subset when a table has more; the errors are
#: reported on all valid samples)
DEFAULT_SAMPLES = 50_000

#: a parameter whose declared range spans at least this ratio is optimized in log coordinates
_LOG_SPAN = 1e3
_CHUNK = 1 << 17            # samples per chunk of fit_errors


def metric_transform(x, metric="cbrt-cos"):
    """T(x) of the fitting metric (see the module docstring) applied to f_r cos θi values.

    Parameters
    ----------
    x : array_like
        Cosine-weighted BRDF values f_r cos θi (any shape; noisy values may be negative).
    metric : {"cbrt-cos", "log-cos", "linear-cos"}

    Returns
    -------
    numpy.ndarray
        x^(1/3) (real cube root), sign(x) log(1 + |x|), or x.

    Examples
    --------
    >>> metric_transform([8.0, -1.0, 0.0]).tolist()
    [2.0, -1.0, 0.0]
    >>> metric_transform([np.e - 1], "log-cos").round(12).tolist()
    [1.0]
    """
    x = np.asarray(x, dtype=np.float64)
    if metric == "cbrt-cos":
        return np.cbrt(x)
    if metric == "log-cos":
        return np.sign(x) * np.log1p(np.abs(x))
    if metric == "linear-cos":
        return x
    raise ParameterError(f"metric={metric!r} is not one of {', '.join(METRICS)}")


# -- the parameter vector -------------------------------------------------------------------

@dataclass(frozen=True)
class _Coord:
    """One coordinate of the optimizer's vector: parameter ``name`` (channel ``channel`` of a
    colour, or None) in coordinates ``kind`` ("linear", "log", "log1p" or "share": the u of
    ρ_s = u (1 − ρ_d)), with bounds ``lo``, ``hi`` in the parameter's own units."""

    name: str
    channel: int | None
    kind: str
    lo: float
    hi: float

    def to_x(self, v):
        if self.kind == "log":
            return math.log(v)
        if self.kind == "log1p":
            return math.log1p(v)
        return v

    def from_x(self, x):
        if self.kind == "log":
            v = math.exp(x)
        elif self.kind == "log1p":
            v = math.expm1(x)
        else:
            v = x
        return min(max(v, self.lo), self.hi)        # exp(log(v)) may round past a bound

    @property
    def bounds(self):
        return self.to_x(self.lo), self.to_x(self.hi)


def _energy_coupled(cls):
    """True for models that refuse ρ_d + ρ_s > 1 (their
    :attr:`~brdfviz.brdf.base.BRDF.ENERGY_LIMITED` names reflectance and specular)."""
    return set(cls.ENERGY_LIMITED) == {"reflectance", "specular"}


def _base_values(cls, fixed, channels):
    """Every parameter's value: ``fixed`` or the default, each validated on its own (the
    checks across parameters run on every trial model), colours with ``channels`` values."""
    out = {}
    for p in cls.PARAMS:
        v = p.validate(fixed.get(p.name, p.default), f"{cls.name} (fit)")
        if p.kind == "color":
            if v.size not in (1, channels):
                raise ParameterError(f"{cls.name}: {p.name} has {v.size} values; the table has "
                                     f"{channels} channels (give 1 or {channels})")
            v = np.broadcast_to(v, (channels,)).copy()
        out[p.name] = v
    return out


def _kind(p, lo, hi):
    if lo > 0 and hi / lo >= _LOG_SPAN:
        return "log"
    if lo == 0 and hi >= _LOG_SPAN:
        return "log1p"
    return "linear"


class _Space:
    """The map between a model's parameters and the optimizer's vector x."""

    def __init__(self, cls, channels, fixed, bounds, inactive=()):
        self.cls, self.channels = cls, channels
        params = {p.name: p for p in cls.PARAMS}
        for name in list(fixed) + list(bounds):
            if name not in params:
                raise ParameterError(f"{cls.name} has no parameter {name!r}; its parameters "
                                     f"are {', '.join(params)}")
        self.base = _base_values(cls, fixed, channels)
        self.free = tuple(p.name for p in cls.PARAMS if p.kind in ("scalar", "color")
                          and p.name not in fixed and p.name not in inactive)
        share = _energy_coupled(cls) and {"reflectance", "specular"} <= set(self.free)
        self.coords = []
        for name in self.free:
            p = params[name]
            lo = -math.inf if p.low is None else float(p.low)
            hi = math.inf if p.high is None else float(p.high)
            if name in bounds:
                lo, hi = self._user_bounds(p, bounds[name], lo, hi)
            kind = _kind(p, lo, hi)
            if p.kind == "scalar":
                self.coords.append(_Coord(name, None, kind, lo, hi))
                continue
            for c in range(channels):
                c_hi = hi
                if _energy_coupled(cls) and name in ("reflectance", "specular") and not share:
                    other = "specular" if name == "reflectance" else "reflectance"
                    c_hi = min(hi, 1.0 - float(np.broadcast_to(self.base[other], (channels,))[c]))
                if share and name == "specular":
                    self.coords.append(_Coord(name, c, "share", 0.0, 1.0))
                else:
                    self.coords.append(_Coord(name, c, kind, lo, max(lo, c_hi)))

    @staticmethod
    def _user_bounds(p, given, lo, hi):
        try:
            b_lo, b_hi = (float(v) for v in given)
        except (TypeError, ValueError):
            raise ParameterError(f"bounds[{p.name!r}]={given!r} is not (low, high)") from None
        new_lo, new_hi = max(lo, b_lo), min(hi, b_hi)
        if math.isnan(b_lo) or math.isnan(b_hi) or new_lo > new_hi:
            raise ParameterError(f"bounds[{p.name!r}]=({b_lo:g}, {b_hi:g}) does not overlap "
                                 f"{p.name}'s range {p.range}")
        return new_lo, new_hi

    @property
    def lower(self):
        return np.array([c.bounds[0] for c in self.coords])

    @property
    def upper(self):
        return np.array([c.bounds[1] for c in self.coords])

    def values(self, x):
        """The model's parameters (the fixed ones included) at the vector ``x``."""
        out = dict(self.base)
        colors = {}
        for coord, xi in zip(self.coords, x):
            if coord.channel is None:
                out[coord.name] = coord.from_x(float(xi))
            else:
                colors.setdefault(coord.name, np.zeros(self.channels))[coord.channel] = \
                    coord.from_x(float(xi))
        if "specular" in colors and any(c.kind == "share" for c in self.coords):
            colors["specular"] = colors["specular"] * (1 - colors["reflectance"])
        out.update(colors)
        return out

    def model(self, x):
        return self.cls(**self.values(x))

    def vector(self, values):
        """x for parameter values (a dict; missing ones from the base), inside the bounds."""
        v = {**self.base, **values}
        x = []
        for coord in self.coords:
            if coord.kind == "share":
                rho_d = float(np.broadcast_to(v["reflectance"], (self.channels,))[coord.channel])
                rho_s = float(np.broadcast_to(v["specular"], (self.channels,))[coord.channel])
                value = rho_s / (1 - rho_d) if rho_d < 1 else 0.0
            elif coord.channel is None:
                value = float(v[coord.name])
            else:
                value = float(np.broadcast_to(v[coord.name], (self.channels,))[coord.channel])
            x.append(coord.to_x(min(max(value, coord.lo), coord.hi)))
        return np.clip(np.array(x, dtype=float), self.lower, self.upper)


def _start_values(space, starts):
    """The start vectors: ``starts`` (an int: log-spaced over START_RANGES, or a list of
    dicts of start values), duplicates removed."""
    if isinstance(starts, (int, np.integer)) and not isinstance(starts, bool):
        if not 1 <= starts <= 100:
            raise ParameterError(f"starts={starts} is not a number of starts in [1, 100]")
        shape = {c.name: c for c in space.coords if c.name in START_RANGES}.values()
        dicts = []
        for k in range(starts):
            d = {}
            if starts > 1:
                for c in shape:
                    lo, hi = START_RANGES[c.name]
                    lo, hi = max(lo, c.lo), min(hi, c.hi)
                    if lo > 0 and hi > lo:
                        d[c.name] = lo * (hi / lo) ** (k / (starts - 1))
                    else:
                        d[c.name] = lo + (hi - lo) * k / (starts - 1)
            dicts.append(d)
    elif isinstance(starts, (list, tuple)) and starts and all(isinstance(d, dict) for d in starts):
        dicts = [dict(d) for d in starts]
        for d in dicts:
            for name in d:
                if name not in space.base:
                    raise ParameterError(f"starts: {space.cls.name} has no parameter {name!r}")
    else:
        raise ParameterError(f"starts={starts!r} is not a number of starts or a list of dicts "
                             f"of start values")
    vectors, seen = [], set()
    for d in dicts:
        x = space.vector(d)
        key = tuple(np.round(x, 12))
        if key not in seen:
            seen.add(key)
            vectors.append(x)
    return vectors


# -- evaluation -----------------------------------------------------------------------------

def _f_cos(brdf, wi, wo, channels):
    out = brdf.f_cos(wi, wo)
    return out[:, :channels] if out.shape[1] != channels and channels == 1 else out


def _probe_inactive(space, wi, wo, x0):
    """Names of free parameters whose change leaves f_r cos θi unchanged at ``x0``."""
    ref = _f_cos(space.model(x0), wi, wo, space.channels)
    lo, hi = space.lower, space.upper
    inactive = []
    for name in space.free:
        idx = [j for j, c in enumerate(space.coords) if c.name == name]
        x = x0.copy()
        for j in idx:           # a quarter of the range toward its far side
            far = hi[j] if hi[j] - x[j] >= x[j] - lo[j] else lo[j]
            span = far - x[j] if math.isfinite(far) else 1.0
            x[j] = x[j] + 0.25 * span
        if np.array_equal(_f_cos(space.model(x), wi, wo, space.channels), ref):
            inactive.append(name)
    return inactive


def fit_errors(table, brdf, metric="cbrt-cos", rows=None):
    """The errors of ``brdf`` against the table's valid samples (or ``rows`` of them).

    Parameters
    ----------
    table : brdfviz.tables.Table
    brdf : brdfviz.brdf.base.BRDF
    metric : str, optional
        The metric of :func:`metric_transform`.
    rows : array of int, optional
        Indices of the samples to use (default: every valid sample).

    Returns
    -------
    dict
        ``metric`` (E of the module docstring), ``rms`` (RMS of f_fit − f_tab, 1/sr),
        ``rms_per_channel``, ``relative`` (‖f_fit − f_tab‖₂ / ‖f_tab‖₂), ``samples``;
        and ``rms_truth`` / ``relative_truth`` against the noise-free values when the table
        has them.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> from brdfviz.tables import Table
    >>> wi = np.array([[0, 0, 1.0]]); m = make_brdf("lambert", reflectance=0.5)
    >>> fit_errors(Table(wi, wi, m.f(wi, wi), np.ones(1, bool)), m)["rms"]
    0.0
    """
    rows = np.flatnonzero(table.valid) if rows is None else np.asarray(rows)
    c = table.channels
    sums = {k: np.zeros(c) for k in ("r2", "d2", "t2", "dt2", "tt2")}
    for start in range(0, len(rows), _CHUNK):          # chunks: bounded memory for MERL
        part = rows[start:start + _CHUNK]
        wi, wo = table.wi[part], table.wo[part]
        ci = np.maximum(wi[:, 2], 0)[:, None]
        f = brdf.f(wi, wo)[:, :c]
        fc = _f_cos(brdf, wi, wo, c) if brdf.COSINE_FORM else f * ci   # f_cos exact at grazing
        tab = table.value[part]
        r = metric_transform(fc, metric) - metric_transform(tab * ci, metric)
        d = f - tab
        sums["r2"] += _sq(r)
        sums["d2"] += _sq(d)
        sums["t2"] += _sq(tab)
        if table.truth is not None:
            truth = table.truth[part]
            sums["dt2"] += _sq(f - truth)
            sums["tt2"] += _sq(truth)
    n = max(len(rows), 1)
    out = {"metric": float(np.sqrt(sums["r2"].sum() / (n * c))),
           "rms": float(np.sqrt(sums["d2"].sum() / (n * c))),
           "rms_per_channel": np.sqrt(sums["d2"] / n).tolist(),
           "relative": _relative(sums["d2"].sum(), sums["t2"].sum()), "samples": int(len(rows))}
    if table.truth is not None:
        out["rms_truth"] = float(np.sqrt(sums["dt2"].sum() / (n * c)))
        out["relative_truth"] = _relative(sums["dt2"].sum(), sums["tt2"].sum())
    return out


def _sq(a):
    """Σ a² over the rows, per column."""
    return np.einsum("ij,ij->j", a, a)


def _relative(diff2, ref2):
    """sqrt(Σ (f − ref)²) / sqrt(Σ ref²) from the two sums."""
    if ref2 > 0:
        return math.sqrt(diff2 / ref2)
    return 0.0 if diff2 == 0 else math.inf


# -- the fit --------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class FitResult:
    """The outcome of :func:`fit_table`.

    Attributes
    ----------
    model : str
        The registered model name.
    brdf : brdfviz.brdf.base.BRDF
        The fitted model (best start).
    params : dict
        Its parameters (fixed ones included; colours as arrays of one value per channel).
    free : tuple of str
        The parameters that were fitted.
    metric : str
    errors : dict
        :func:`fit_errors` of the fit on **all** valid samples of the table.
    samples : int
        Valid samples used by the optimizer (a random subset when the table had more).
    evaluations : int
        Model evaluations on those samples, Jacobian included, over all starts.
    time_s : float
        Wall time of the fit (all starts), seconds.
    starts : list of dict
        One per start: ``start`` and ``params`` (parameter values), ``metric`` (E on the fit
        samples), ``evaluations``, ``status`` and ``message`` of least_squares.
    best : int
        Index of the best start.
    bounds : dict
        name -> (low, high) of every fitted parameter.
    """

    model: str
    brdf: object
    params: dict
    free: tuple
    metric: str
    errors: dict
    samples: int
    evaluations: int
    time_s: float
    starts: list
    best: int
    bounds: dict = field(default_factory=dict)

    def summary(self):
        """A plain, JSON-able dict of the result (the BRDF as its material dict)."""
        return jsonable({"model": self.model, "params": self.brdf.to_dict(),
                         "free": list(self.free), "metric": self.metric,
                         "errors": self.errors, "samples": self.samples,
                         "evaluations": self.evaluations, "time_s": self.time_s,
                         "best_start": self.best, "starts": self.starts,
                         "bounds": self.bounds})


def _subsample(table, samples, seed):
    valid = np.flatnonzero(table.valid)
    if valid.size == 0:
        raise InputError("the table has no valid samples to fit (every sample is marked "
                         "invalid)")
    if samples is not None:
        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
            raise ParameterError(f"samples={samples!r} is not a positive number of samples "
                                 f"(or None for all)")
        if samples < valid.size:
            rng = np.random.default_rng(seed)
            valid = np.sort(rng.choice(valid, size=samples, replace=False))
    return valid


def _check_table(table):
    if not isinstance(table, Table):
        raise InputError(f"fit_table needs a brdfviz.tables.Table, got {type(table).__name__}")
    if all(np.isfinite(a).all() for a in (table.value, table.wi, table.wo)):
        return
    finite = (np.isfinite(table.value).all(axis=1) & np.isfinite(table.wi).all(axis=1)
              & np.isfinite(table.wo).all(axis=1))
    if np.any(table.valid & ~finite):
        raise InputError("the table has a NaN or infinite value or direction in a valid "
                         "sample; mark such samples invalid")


def fit_table(table, model, *, metric="cbrt-cos", starts=3, samples=DEFAULT_SAMPLES, seed=0,
              fixed=None, bounds=None, max_evaluations=None):
    """Fit an analytic model to a table (see the module docstring for the method).

    Parameters
    ----------
    table : brdfviz.tables.Table
        The samples; only ``valid`` ones are used.
    model : str
        A registered model name (``brdfviz models``), e.g. ``"cook-torrance"``.
    metric : {"cbrt-cos", "log-cos", "linear-cos"}, optional
        The residual transform T (module docstring).
    starts : int or list of dict, optional
        The number of starts, log-spaced over :data:`START_RANGES` for α, n, σ and η (1: the
        model's defaults), or explicit start values, e.g. ``[{"alpha": 0.5}]``.
    samples : int or None, optional
        At most this many valid samples, drawn at random with ``seed`` (None: all).
    seed : int, optional
        Seed of the subsample.
    fixed : dict, optional
        Parameters held at given values (choices such as ``distribution`` and ``fresnel``
        go here too).
    bounds : dict, optional
        name -> (low, high) narrowing a parameter's declared range.
    max_evaluations : int, optional
        Cap on least_squares' function evaluations per start (default 100 per coordinate).

    Returns
    -------
    FitResult

    Raises
    ------
    ParameterError
        Unknown model, parameter, metric or bounds; a model with nothing to fit.
    InputError
        A table with no valid samples, or with non-finite valid samples.

    References
    ----------
    Ngan et al. (2005); Löw et al. (2012) (module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> from brdfviz import make_brdf
    >>> from brdfviz.tables import Table
    >>> rng = np.random.default_rng(0)
    >>> from brdfviz.geometry import spherical_to_cartesian
    >>> w = spherical_to_cartesian(np.arccos(rng.uniform(0.1, 1, (2, 500))),
    ...                            rng.uniform(0, 6.3, (2, 500)))
    >>> lam = make_brdf("lambert", reflectance=[0.2, 0.4, 0.6])
    >>> fit = fit_table(Table(w[0], w[1], lam.f(w[0], w[1]), np.ones(500, bool)), "lambert")
    >>> fit.params["reflectance"].round(9).tolist(), fit.errors["rms"] < 1e-12
    ([0.2, 0.4, 0.6], True)
    """
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    cls = model_class(model)
    if metric not in METRICS:
        raise ParameterError(f"metric={metric!r} is not one of {', '.join(METRICS)}")
    if cls.name in ("sum", "tabulated"):
        raise ParameterError(f"{cls.name} cannot be fitted: give a model with scalar and colour "
                             f"parameters (e.g. cook-torrance, blinn-phong-normalized, ward)")
    _check_table(table)
    fixed, bounds = dict(fixed or {}), dict(bounds or {})
    rows = _subsample(table, samples, seed)
    wi = np.ascontiguousarray(table.wi[rows])
    wo = np.ascontiguousarray(table.wo[rows])
    ci = np.maximum(wi[:, 2], 0)[:, None]
    target = metric_transform(table.value[rows] * ci, metric)
    channels = table.channels

    space = _Space(cls, channels, fixed, bounds)
    if not space.coords:
        raise ParameterError(f"{cls.name} has no parameter left to fit (all are fixed)")
    probe = rows[:: max(1, len(rows) // 2000)]
    start = _start_values(space, 1)[0]
    middle = np.where(np.isfinite(space.lower + space.upper), (space.lower + space.upper) / 2,
                      start)
    inactive = [name for name in _probe_inactive(space, table.wi[probe], table.wo[probe], start)
                if name in _probe_inactive(space, table.wi[probe], table.wo[probe], middle)]
    if inactive:
        space = _Space(cls, channels, fixed, bounds, inactive)
        if not space.coords:
            raise ParameterError(f"{cls.name}: no parameter changes the model's values; "
                                 f"nothing to fit")
    x_starts = _start_values(space, starts)

    count = [0]

    def residual(x):
        count[0] += 1
        return (metric_transform(_f_cos(space.model(x), wi, wo, channels), metric)
                - target).ravel()

    lo, hi = space.lower, space.upper
    n = len(space.coords)
    results = []
    for x0 in x_starts:
        before = count[0]
        sol = least_squares(residual, x0, bounds=(lo, hi), method="trf", x_scale="jac",
                            ftol=1e-12, xtol=1e-12, gtol=1e-12,
                            max_nfev=max_evaluations or 100 * max(n, 2))
        e = float(np.sqrt(np.mean(sol.fun ** 2)))
        results.append((e, sol, x0, count[0] - before))
    best = int(np.argmin([r[0] for r in results]))
    brdf = space.model(results[best][1].x)
    per_start = [{"start": _public(space.values(x0), space.free),
                  "params": _public(space.values(sol.x), space.free), "metric": e,
                  "evaluations": evals, "status": int(sol.status), "message": sol.message}
                 for e, sol, x0, evals in results]
    errors = fit_errors(table, brdf, metric)
    return FitResult(model=cls.name, brdf=brdf, params=brdf.params, free=space.free,
                     metric=metric, errors=errors, samples=int(len(rows)),
                     evaluations=count[0], time_s=time.perf_counter() - t0, starts=per_start,
                     best=best, bounds=_bounds(space))


def _public(values, free):
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in values.items()
            if k in free}


def _bounds(space):
    out = {}
    for c in space.coords:
        lo, hi = (0.0, 1.0) if c.kind == "share" else (c.lo, c.hi)
        if c.name not in out:
            out[c.name] = [lo, hi]
        else:
            out[c.name] = [min(out[c.name][0], lo), max(out[c.name][1], hi)]
    return out


# -- colour difference of rendered spheres --------------------------------------------------

#: the sphere of :func:`sphere_delta_e`: lit by one directional light from the upper right
#: front, 35° from the view axis (the light travels along -(1, 1, 2)/√6), of irradiance
#: π W/m², orthographic view
SPHERE_LIGHT = {"type": "directional", "direction": [-1.0, -1.0, -2.0], "irradiance": math.pi}


def sphere_renders(brdfs, *, size=96, light=None, fill=0.0):
    """The lit sphere of :func:`sphere_delta_e` rendered with each of ``brdfs``.

    ``fill`` > 0 adds a second directional light of ``fill`` times the key light's irradiance,
    mirrored across the view axis (from the lower left front for the default key), for
    pictures: with it every visible point is lit, so the whole disc shows and the sphere does
    not read as the egg-shaped lit part alone. It plays the ambient term's role, which a
    table cannot have (its k_a is unknown, :func:`brdfviz.shading.ambient_coefficient`).

    Returns ``(scene, images)``: the scene (for :func:`brdfviz.plots.contact.encode_render`)
    and one (size, size, 3) float64 linear sRGB image per BRDF.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> scene, (img,) = sphere_renders([make_brdf("lambert", reflectance=1.0)], size=33)
    >>> round(float(img[16, 16].max()), 3)      # lit at 35.3° from the normal: cos = 2/√6
    0.816
    """
    import dataclasses
    for b in brdfs:
        if b.channels != 3:
            raise ParameterError(f"sphere_renders: {b.name} has {b.channels} channels; the "
                                 f"sphere is rendered in RGB (3 channels)")
    light = dict(SPHERE_LIGHT if light is None else light)
    lights = [light]
    if fill > 0:
        x, y, z = light["direction"]
        lights.append({"type": "directional", "direction": [-x, -y, z],
                       "irradiance": (fill * np.asarray(light["irradiance"], float)).tolist()})
    scene = scene_from_dict({
        "camera": {"type": "orthographic", "view_width": 2.2, "width": size, "height": size},
        "objects": [{"type": "sphere", "material": "m"}],
        "materials": {"m": {"model": "lambert"}}, "lights": lights}, "sphere_renders")
    images = []
    for b in brdfs:
        s = dataclasses.replace(scene, spheres=tuple(dataclasses.replace(sp, brdf=b)
                                                     for sp in scene.spheres))
        images.append(render_sphere(s).astype(np.float64))
    return scene, images


def sphere_delta_e(reference, fitted, *, size=96, light=None):
    """CIEDE2000 between two BRDFs rendered on the same lit sphere.

    Both are rendered with :func:`brdfviz.sphere.render_sphere` (:func:`sphere_renders`: RGB
    mode, linear sRGB, a white directional light of irradiance π W/m², so a white Lambertian
    facing it has radiance 1 = diffuse white) and compared per lit pixel in CIE XYZ
    (:func:`brdfviz.spectra.linear_srgb_to_xyz`, :func:`brdfviz.spectra.delta_e_2000`, D65
    white of Y = 1; highlights above white stay above it, not clipped).

    Parameters
    ----------
    reference, fitted : brdfviz.brdf.base.BRDF
        E.g. the ``tabulated`` model of a table and the fitted model (3 channels each).
    size : int, optional
        Image width and height in pixels.
    light : dict, optional
        A light table of a scene (default :data:`SPHERE_LIGHT`).

    Returns
    -------
    dict
        ``mean``, ``p95``, ``max`` ΔE2000 over the sphere's lit pixels, ``pixels``, ``size`` and
        the ``light``.

    References
    ----------
    CIE 142-2001; Sharma, Wu & Dalal (2005), the CIEDE2000 formula.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> a = make_brdf("lambert", reflectance=0.5)
    >>> sphere_delta_e(a, a, size=16)["max"]
    0.0
    """
    light = dict(SPHERE_LIGHT if light is None else light)
    _, images = sphere_renders([reference, fitted], size=size, light=light)
    # the lit pixels of the sphere (unlit ones are black in both and would dilute the mean)
    hit = np.maximum(images[0].max(axis=-1), images[1].max(axis=-1)) > 0
    de = delta_e_2000(linear_srgb_to_xyz(images[0][hit]), linear_srgb_to_xyz(images[1][hit]))
    return {"mean": float(np.mean(de)), "p95": float(np.percentile(de, 95)),
            "max": float(np.max(de)), "pixels": int(hit.sum()), "size": size, "light": light}
