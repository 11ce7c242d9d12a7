r"""Pearson's chi² goodness-of-fit test of a direction sampler against its density, as
Mitsuba 3's ``chi2`` module does for its BSDFs.

Directions drawn by a sampler are counted in the cells of a grid over a *cap*: the directions
within θmax of an axis, with coordinates x = (1 - cos θ')/(1 - cos θmax) and y = φ'/(2π)
(θ', φ' about the axis, φ' in the tangent frame of :func:`brdfviz.geometry.frame`). The cells
of a regular grid in (x, y) have equal solid angles, dω = 2π (1 - cos θmax) dx dy. The upper
hemisphere with the normal as axis (θmax = 90°) is the (cos θo, φo) grid; a cap about a
lobe's axis (the mirror direction) with a small θmax resolves a lobe of any width. Samples
outside the cap or not above the horizon fall into one more cell, the *remainder*.

Half-vector lobes (Blinn, microfacets, Ward) are round in the space of half vectors but,
toward grazing incidence, squeezed across the plane of incidence in the space of wo (by
about cos θi), too thin for any grid about the mirror direction. Such samplers are tested in
half-vector space instead: :func:`to_half_vectors` maps the samples wo to h = (wi + wo)/|wi + wo|
(a bijection from the upper hemisphere), and :func:`half_vector_density` the density,
p_h(h) = p(wo) |dωo/dωh| = p(wo) 4 (wi·h) with wo = 2 (wi·h) h - wi (Walter et al. 2007,
eq. 14); any bijection of the sphere keeps the test valid.

The expected count of a cell is N times the density integrated over it, by a Gauss-Legendre
rule of ``sub`` x ``sub`` points per cell; the remainder expects N times one minus the sum of
the others (so the total mass of the density over the upper hemisphere, the sampled mass, is
tested too). Cells expecting fewer than ``min_expected`` samples are pooled into one cell (and
that pool, if it still expects too few, into the smallest other cell). A sample in a cell whose
expected count is 0 fails the test outright (p = 0). The statistic Σ (O - E)²/E has, under the
hypothesis that the sampler draws from the density, a chi² distribution with (cells - 1)
degrees of freedom; the p-value is its survival function (``scipy.stats.chi2.sf``). Running
T tests at an overall significance α, each one is rejected below the Šidák-corrected level
1 - (1 - α)^(1/T) (Šidák 1967).

References
----------
Pearson, K. (1900). On the criterion that a given system of deviations from the probable ...
Philosophical Magazine 50(302), 157-175.
Šidák, Z. (1967). Rectangular Confidence Regions for the Means of Multivariate Normal
Distributions. J. Amer. Statist. Assoc. 62(318), 626-633.
Jakob, W. et al. (2022). Mitsuba 3 renderer, ``mitsuba.chi2`` (the test's design: a histogram
on the sphere against the integrated density, low cells pooled, Šidák's correction).

Examples
--------
Cosine-weighted directions against their own density, and against a wrong one:

>>> import numpy as np
>>> from brdfviz.warp import square_to_cosine_hemisphere, uniform_hemisphere_pdf
>>> u = np.random.default_rng(0).random((2, 20000))
>>> w = square_to_cosine_hemisphere(u[0], u[1])
>>> cos_pdf = lambda d: np.maximum(d[..., 2], 0) / np.pi
>>> bool(fit_test(w, cos_pdf, res=(8, 16)).p_value > 0.01)
True
>>> fit_test(w, uniform_hemisphere_pdf, res=(8, 16)).p_value < 1e-12
True
"""

from dataclasses import dataclass
import math

import numpy as np

from .errors import ParameterError
from .geometry import frame

__all__ = ["Cap", "HEMISPHERE", "cap_coordinates", "cap_directions", "histogram",
           "integrate", "pooled_chi2", "sidak", "fit_test", "FitTest", "to_half_vectors",
           "half_vector_density"]


@dataclass(frozen=True)
class Cap:
    """Directions within ``theta_max`` (radians, in (0, π]) of the unit vector ``axis``."""

    axis: tuple = (0.0, 0.0, 1.0)
    theta_max: float = math.pi / 2

    def __post_init__(self):
        a = np.asarray(self.axis, dtype=np.float64)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or abs(np.linalg.norm(a) - 1) > 1e-9:
            raise ParameterError(f"Cap axis {self.axis!r} must be a finite unit vector")
        if not 0 < self.theta_max <= math.pi:
            raise ParameterError(f"Cap theta_max={self.theta_max!r} must be in (0, pi]")
        object.__setattr__(self, "axis", tuple(float(x) for x in a))

    @property
    def one_minus_cos(self):
        """1 - cos θmax, written as 2 sin²(θmax/2) so that tiny caps keep their digits."""
        return 2 * math.sin(self.theta_max / 2) ** 2

    @property
    def solid_angle(self):
        """2π (1 - cos θmax) sr."""
        return 2 * math.pi * self.one_minus_cos


HEMISPHERE = Cap()


def _frame(cap):
    a = np.asarray(cap.axis)
    s, t = frame(a)
    return s, t, a


def cap_coordinates(w, cap):
    """(x, y, inside) of directions ``w`` (..., 3): x = (1 - cos θ')/(1 - cos θmax), y = φ'/(2π)
    in [0, 1), inside where x <= 1 (a direction on the axis has x = 0)."""
    s, t, a = _frame(cap)
    w = np.asarray(w, dtype=np.float64)
    p, q = w @ s, w @ t
    # 1 - cos θ' = |w - a|²/2 for unit w: no cancellation near the axis
    d = w - a
    one_minus = 0.5 * np.sum(d * d, axis=-1)
    x = one_minus / cap.one_minus_cos
    y = np.mod(np.arctan2(q, p) / (2 * math.pi), 1.0)
    return x, y, x <= 1


def cap_directions(x, y, cap):
    """Directions (..., 3) at cap coordinates (x, y) (inverse of :func:`cap_coordinates`)."""
    s, t, a = _frame(cap)
    one_minus = np.asarray(x, dtype=np.float64) * cap.one_minus_cos
    cos_t = 1 - one_minus
    sin_t = np.sqrt(np.maximum(one_minus * (2 - one_minus), 0))
    phi = 2 * math.pi * np.asarray(y, dtype=np.float64)
    return ((sin_t * np.cos(phi))[..., None] * s + (sin_t * np.sin(phi))[..., None] * t
            + cos_t[..., None] * a)


def histogram(wo, cap, res):
    """Counts (nx, ny) of directions above the horizon and inside ``cap`` on a ``res`` =
    (nx, ny) grid, and the count of the others (the remainder)."""
    wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)
    x, y, inside = cap_coordinates(wo, cap)
    use = inside & (wo[:, 2] > 0)
    nx, ny = res
    i = np.minimum((x[use] * nx).astype(np.int64), nx - 1)
    j = np.minimum((y[use] * ny).astype(np.int64), ny - 1)
    counts = np.bincount(i * ny + j, minlength=nx * ny).reshape(nx, ny).astype(np.float64)
    return counts, float(len(wo) - use.sum())


def _horizon_arc(cos_t, sin_t, cap):
    """(start, length) in φ' of the arc of the ring θ' above the horizon (z > 0); the whole
    ring is (0, 2π), none is (0, 0). The ring's z is cos θ' a_z + sin θ' R cos(φ' - δ) with
    R = |(s_z, t_z)| and δ its angle (s, t the cap's tangents)."""
    s, t, a = _frame(cap)
    big_r, delta = math.hypot(s[2], t[2]), math.atan2(t[2], s[2])
    base = cos_t * a[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(sin_t * big_r > 0, -base / (sin_t * big_r), np.where(base > 0, -2.0, 2.0))
    half = np.arccos(np.clip(kappa, -1, 1))
    start = np.where(kappa <= -1, 0.0, delta - half)
    length = np.where(kappa <= -1, 2 * math.pi, np.where(kappa >= 1, 0.0, 2 * half))
    return start, length


def _rect_integrals(pdf, cap, x0, x1, p0, p1, sub):
    """∫ pdf dω over the rectangles [x0, x1] x [p0, p1] (x and φ', arrays (R,)) above the
    horizon: ``sub`` Gauss-Legendre nodes in x and, per node, ``sub`` in φ' over the part of
    [p0, p1] on the arc above the horizon (so the horizon never cuts a rule's interval)."""
    g, gw = np.polynomial.legendre.leggauss(sub)
    g, gw = (g + 1) / 2, gw / 2
    x = x0[:, None] + (x1 - x0)[:, None] * g                               # (R, sub)
    one_minus = x * cap.one_minus_cos
    cos_t, sin_t = 1 - one_minus, np.sqrt(np.maximum(one_minus * (2 - one_minus), 0))
    start, length = _horizon_arc(cos_t, sin_t, cap)
    phis, weights = [], []
    for shift in (0.0, 2 * math.pi):   # the arc lies in (-2π, 2π]; the cells in [0, 2π]
        a = np.maximum(p0[:, None], start + shift)
        span = np.maximum(np.minimum(p1[:, None], start + length + shift) - a, 0)
        phis.append(a[..., None] + span[..., None] * g)                    # (R, sub, sub)
        weights.append(span[..., None] * gw)
    phi, wphi = np.stack(phis, axis=2), np.stack(weights, axis=2)          # (R, sub, 2, sub)
    xs = np.broadcast_to(x[:, :, None, None], phi.shape)
    w = cap_directions(xs.ravel(), (phi / (2 * math.pi)).ravel(), cap)
    values = np.asarray(pdf(w), dtype=np.float64).reshape(phi.shape)
    inner = np.sum(values * wphi, axis=(2, 3))                             # (R, sub)
    return (inner @ gw) * (x1 - x0) * cap.one_minus_cos


def integrate(pdf, cap, res, sub=5, tol=1e-7, max_depth=8, pilot=None, chunk=1 << 14):
    """∫ pdf dω over each cell of the (nx, ny) grid on ``cap`` above the horizon, adaptively:
    a cell's rule (:func:`_rect_integrals`) is compared with the sum of the rules on its four
    quarters, and the quarters are refined in turn until the two agree to ``tol`` (absolute,
    in units of probability) or ``max_depth`` halvings. ``pdf`` maps (M, 3) directions to (M,)
    densities (1/sr).

    ``pilot``: directions drawn from the density independently of the ones to be tested. A
    lobe narrower than a rule's nodes can hide between them, where both rules agree on 0; a
    cell holding more pilot samples than its integral allows (beyond 3 standard deviations and
    3 samples) is refined further, up to ``max_depth`` + 16 halvings, until it does not."""
    nx, ny = res
    xe, pe = np.arange(nx + 1) / nx, 2 * math.pi * np.arange(ny + 1) / ny
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    i, j = i.ravel(), j.ravel()
    owner = np.arange(nx * ny)
    x0, x1, p0, p1 = xe[i], xe[i + 1], pe[j], pe[j + 1]
    hint = _Hint(pilot, cap, res) if pilot is not None and len(pilot) else None

    def rules(x0, x1, p0, p1):
        return np.concatenate([_rect_integrals(pdf, cap, x0[k:k + chunk], x1[k:k + chunk],
                                               p0[k:k + chunk], p1[k:k + chunk], sub)
                               for k in range(0, len(x0), chunk)])

    coarse = rules(x0, x1, p0, p1)
    out = np.zeros(nx * ny)
    last = max_depth + (16 if hint is not None else 0)
    for depth in range(last + 1):
        xm, pm = (x0 + x1) / 2, (p0 + p1) / 2
        cx0 = np.stack([x0, x0, xm, xm], axis=1).ravel()
        cx1 = np.stack([xm, xm, x1, x1], axis=1).ravel()
        cp0 = np.stack([p0, pm, p0, pm], axis=1).ravel()
        cp1 = np.stack([pm, p1, pm, p1], axis=1).ravel()
        quarters = rules(cx0, cx1, cp0, cp1)
        fine = quarters.reshape(-1, 4).sum(axis=1)
        done = (np.abs(fine - coarse) <= tol) | (depth >= max_depth)
        if hint is not None:
            done &= ~hint.hidden(i, j, depth, fine) | (depth == last)
        np.add.at(out, owner[done], fine[done])
        refine = np.repeat(~done, 4)
        if not refine.any():
            break
        owner = np.repeat(owner, 4)[refine]
        i = (2 * i[:, None] + np.array([0, 0, 1, 1])).ravel()[refine]
        j = (2 * j[:, None] + np.array([0, 1, 0, 1])).ravel()[refine]
        x0, x1, p0, p1, coarse = cx0[refine], cx1[refine], cp0[refine], cp1[refine], quarters[refine]
    return out.reshape(nx, ny)


class _Hint:
    """Pilot samples located in the cells of every refinement level of :func:`integrate`."""

    def __init__(self, pilot, cap, res):
        pilot = np.asarray(pilot, dtype=np.float64).reshape(-1, 3)
        x, y, inside = cap_coordinates(pilot, cap)
        use = inside & (pilot[:, 2] > 0)
        self.x, self.y, self.n, self.res = x[use], y[use], len(pilot), res

    def hidden(self, i, j, depth, mass):
        """Which cells (i, j) of level ``depth`` hold more pilot samples than ``mass`` (their
        integral) allows."""
        nx, ny = (r * 2 ** depth for r in self.res)
        keys = (np.minimum((self.x * nx).astype(np.int64), nx - 1) * ny
                + np.minimum((self.y * ny).astype(np.int64), ny - 1))
        uniq, counts = np.unique(keys, return_counts=True)
        if not len(uniq):
            return np.zeros(len(i), dtype=bool)
        cells = i.astype(np.int64) * ny + j
        k = np.minimum(np.searchsorted(uniq, cells), len(uniq) - 1)
        seen = np.where(uniq[k] == cells, counts[k], 0)
        expected = self.n * np.maximum(mass, 0)
        return seen > expected + 3 * np.sqrt(expected) + 3


def pooled_chi2(observed, expected, min_expected=5.0):
    """(statistic, degrees of freedom, p-value, pooled cells) of Pearson's test with the
    cells expecting fewer than ``min_expected`` pooled (module docstring). ``observed`` and
    ``expected`` are arrays of equal size whose sums agree."""
    from scipy.stats import chi2
    o = np.asarray(observed, dtype=np.float64).ravel()
    e = np.asarray(expected, dtype=np.float64).ravel()
    if np.any((e <= 0) & (o > 0)):
        return math.inf, 0, 0.0, 0
    low = e < min_expected
    cells_o, cells_e = list(o[~low]), list(e[~low])
    pool_o, pool_e = float(o[low].sum()), float(e[low].sum())
    if pool_e > 0 or pool_o > 0:
        if pool_e < min_expected and cells_e:
            k = int(np.argmin(cells_e))
            cells_o[k] += pool_o
            cells_e[k] += pool_e
        else:
            cells_o.append(pool_o)
            cells_e.append(pool_e)
    o, e = np.array(cells_o), np.array(cells_e)
    if len(o) < 2:
        return 0.0, 0, 1.0, int(low.sum())
    stat = float(np.sum((o - e) ** 2 / e))
    dof = len(o) - 1
    return stat, dof, float(chi2.sf(stat, dof)), int(low.sum())


def sidak(alpha, tests):
    """The per-test significance 1 - (1 - α)^(1/T) that keeps the chance of any false
    rejection among T independent tests at α (Šidák 1967).

    >>> round(sidak(0.01, 100), 8)
    0.0001005
    """
    return -math.expm1(math.log1p(-alpha) / tests)


@dataclass(frozen=True)
class FitTest:
    """The outcome of :func:`fit_test`: ``statistic``, ``dof``, ``p_value``, ``samples``,
    ``pooled`` (cells pooled), ``observed`` and ``expected`` counts (nx, ny) on the ``cap``,
    the remainder's ``observed_rest`` and ``expected_rest``, and ``mass``: the density's
    integral over the cap's cells (above the horizon)."""

    statistic: float
    dof: int
    p_value: float
    samples: int
    pooled: int
    observed: np.ndarray
    expected: np.ndarray
    observed_rest: float
    expected_rest: float
    mass: float
    cap: Cap


def fit_test(wo, pdf, cap=HEMISPHERE, res=(32, 64), sub=5, min_expected=5.0, tol=None,
             pilot=None):
    """Pearson's chi² test of sampled directions ``wo`` (N, 3) against the density ``pdf``
    (a function of (M, 3) directions, 0 at and below the horizon), on a ``res`` grid over
    ``cap`` plus the remainder cell (module docstring). The cells are integrated by
    :func:`integrate` to ``tol`` (default 0.02 / N: a fiftieth of a sample), refined where the
    independent ``pilot`` samples (if given) find mass the rules do not.

    Returns
    -------
    FitTest
    """
    wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)
    n = len(wo)
    observed, rest = histogram(wo, cap, res)
    mass_cells = integrate(pdf, cap, res, sub, 0.02 / n if tol is None else tol, pilot=pilot)
    expected = n * mass_cells
    expected_rest = max(n - float(expected.sum()), 0.0)
    stat, dof, p, pooled = pooled_chi2(np.append(observed.ravel(), rest),
                                       np.append(expected.ravel(), expected_rest), min_expected)
    return FitTest(stat, dof, p, n, pooled, observed, expected, rest, expected_rest,
                   float(mass_cells.sum()), cap)


def to_half_vectors(wi, wo):
    """h = (wi + wo)/|wi + wo| of samples (N, 3) for one wi (3,); samples not above the
    horizon become -z (outside every cap of the upper hemisphere: the remainder)."""
    wo = np.asarray(wo, dtype=np.float64)
    s = wo + np.asarray(wi, dtype=np.float64)
    h = s / np.sqrt(np.sum(s * s, axis=-1))[..., None]
    return np.where((wo[..., 2] > 0)[..., None], h, np.array([0.0, 0.0, -1.0]))


def half_vector_density(pdf, wi):
    """The density of h (1/sr) of a sampler of wo with density ``pdf`` (a function of (M, 3)
    wo) for one wi (3,): pdf(2 (wi·h) h - wi) 4 (wi·h), 0 where wi·h <= 0."""
    wi = np.asarray(wi, dtype=np.float64)

    def density(h):
        d = h @ wi
        wo = 2 * d[:, None] * h - wi
        return np.where(d > 0, np.asarray(pdf(wo)) * 4 * np.maximum(d, 0), 0.0)
    return density

