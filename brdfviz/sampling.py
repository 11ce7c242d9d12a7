r"""How well a model's own sampling fits it, for one incidence direction: the numbers behind
``brdfviz sample``.

:func:`study_sampling` draws N directions wo with :meth:`brdfviz.brdf.base.BRDF.sample` and
reports

* the chi² goodness-of-fit of the samples against :meth:`~brdfviz.brdf.base.BRDF.pdf`
  (:mod:`brdfviz.chi2`) on the (cos θo, φo) grid of the hemisphere and, when the samples
  crowd into a lobe, on a cap about that lobe (a cap about the mirror direction in the space
  of wo, or about the normal in the space of half vectors, whichever holds the lobe rounder,
  with 10 times the lobe's median angular radius; both chosen from a pilot run of other
  samples, so that the grid does not depend on the samples it tests; the pilot also points
  the hemisphere test's integration at lobes too thin for its rule, see
  :func:`brdfviz.chi2.integrate`);
* the Monte Carlo estimate of the directional albedo, mean(weight) ± its standard error,
  against the quadrature of :func:`brdfviz.radiometry.albedo`;
* the variance of the weights w = f_r cos θo / p and the efficiency E[w]²/E[w²], the
  effective sample size per sample (Kong 1992; Owen 2013, Sec. 9.3: the share of the samples
  that equal weights would need for the same variance; 1 when p is exactly proportional to
  f_r cos θo), of the channel mean;
* the sampled mass (the fraction of samples above the horizon) against the density's
  integral over the hemisphere.

References
----------
Kong, A. (1992). A Note on Importance Sampling using Standardized Weights. Tech. Rep. 348,
Dept. of Statistics, University of Chicago.
Owen, A. B. (2013). Monte Carlo Theory, Methods and Examples, Ch. 9 (importance sampling).

Examples
--------
>>> from brdfviz import make_brdf
>>> s = study_sampling(make_brdf("lambert", reflectance=0.5), 0.7, samples=20000)
>>> round(s.efficiency, 12), bool(s.hemisphere.p_value > 0.001), s.lobe is None
(1.0, True, True)
"""

from dataclasses import dataclass
import math

import numpy as np

from .chi2 import Cap, HEMISPHERE, fit_test, half_vector_density, to_half_vectors
from .errors import InputError, ParameterError
from .geometry import cross, dot, frame
from .radiometry import albedo

__all__ = ["SamplingStudy", "study_sampling", "lobe_cap", "DensityAsBRDF", "DEFAULT_SAMPLES"]

DEFAULT_SAMPLES = 100_000
PILOT = 20_000
LOBE_RADII = 10          # the lobe cap's half-angle, in median radii of the pilot's lobe
SHARP = math.radians(20)  # a lobe whose median radius is below a third of this gets its own test
RESOLVED = math.radians(0.5)  # a lobe cap below this is too thin for the hemisphere grid


@dataclass(frozen=True, eq=False)
class SamplingStudy:
    """The outcome of :func:`study_sampling` (module docstring). ``lobe`` is None when the
    samples do not crowd into a lobe; ``lobe_space`` is "wo" or "h". ``hemisphere`` is None
    when the lobe's cap is narrower than 0.5°, too thin for the hemisphere's grid (whose cells
    span several degrees) to integrate: the lobe's test speaks for the sampler then."""

    brdf: object
    wi: np.ndarray
    samples: int
    seed: int
    wo: np.ndarray
    weight: np.ndarray
    pdf: np.ndarray
    albedo: np.ndarray
    estimate: np.ndarray
    stderr: np.ndarray
    weight_variance: float
    efficiency: float
    sampled_mass: float
    pdf_mass: float
    hemisphere: object
    lobe: object
    lobe_space: str | None

    @property
    def p_value(self):
        """The smallest p-value of the tests made."""
        return min(t.p_value for t in (self.hemisphere, self.lobe) if t is not None)

    def as_dict(self):
        """Plain, JSON-able statistics (no sample arrays)."""
        def test(t):
            if t is None:
                return None
            return {"statistic": t.statistic, "dof": t.dof, "p_value": t.p_value,
                    "pooled_cells": t.pooled, "cap_axis": list(t.cap.axis),
                    "cap_deg": math.degrees(t.cap.theta_max)}
        theta, phi = _angles(self.wi)
        return {"theta_i_deg": theta, "phi_i_deg": phi, "samples": self.samples,
                "seed": self.seed, "albedo_quadrature": self.albedo.tolist(),
                "albedo_estimate": self.estimate.tolist(), "stderr": self.stderr.tolist(),
                "weight_variance": self.weight_variance, "efficiency": self.efficiency,
                "sampled_mass": self.sampled_mass, "pdf_mass": self.pdf_mass,
                "chi2_hemisphere": test(self.hemisphere),
                "p_value": self.p_value,
                "chi2_lobe": {**test(self.lobe), "space": self.lobe_space}
                if self.lobe is not None else None}


def _angles(wi):
    return (math.degrees(math.atan2(math.hypot(wi[0], wi[1]), wi[2])),
            math.degrees(math.atan2(wi[1], wi[0])) % 360)


def _draw(brdf, wi, n, rng):
    u = rng.random((n, 3))
    return brdf.sample(np.broadcast_to(wi, (n, 3)), u, with_pdf=True)


def _spread(w, axis):
    """(radius, roundness) of the lobe of unit vectors ``w`` about ``axis``: starting from the
    2 % of them closest to the axis, three times the median angle of those within three times
    the last radius (a lobe's samples hold it; a part spread over the hemisphere makes it
    grow, so that the diffuse part of a model does not count), and the ratio of the spreads
    of the two tangent coordinates of the lobe (1 for a round lobe); (inf, 0) when fewer
    than 50 samples lie within the radius."""
    s, t = frame(np.asarray(axis))
    c = cross(w, axis)
    ang = np.arctan2(np.sqrt(dot(c, c)), w @ axis)
    radius = float(np.quantile(ang, 0.02))
    for _ in range(3):
        near = ang <= 3 * radius
        if near.sum() < 50:
            return math.inf, 0.0
        radius = float(np.median(ang[near]))
    near = ang <= radius
    a, b = np.median(np.abs(w[near] @ s)), np.median(np.abs(w[near] @ t))
    lo, hi = sorted((a, b))
    return radius, (float(lo / hi) if hi > 0 else 1.0)


def lobe_cap(wi, wo):
    """(space, Cap) of the lobe test chosen from pilot samples ``wo`` (module docstring), or
    (None, None) when their median angle to the lobe's axis exceeds 20°."""
    wi = np.asarray(wi, dtype=np.float64)
    up = wo[wo[:, 2] > 0]
    if len(up) < 100:
        return None, None
    mirror = wi * np.array([-1.0, -1.0, 1.0])
    h = to_half_vectors(wi, up)
    normal = np.array([0.0, 0.0, 1.0])
    found = [(roundness, space, radius, axis) for space, (radius, roundness), axis in
             (("wo", _spread(up, mirror), mirror), ("h", _spread(h, normal), normal))
             if radius < SHARP / 3]
    if not found:
        return None, None
    _, space, radius, axis = max(found, key=lambda f: f[0])
    return space, Cap(tuple(axis), min(math.pi / 2, LOBE_RADII * max(radius, 1e-7)))


def study_sampling(brdf, theta_i, phi_i=0.0, samples=DEFAULT_SAMPLES, seed=0):
    """Draw ``samples`` directions from ``brdf.sample`` for the light at (θi, φi) (radians)
    and measure the fit (module docstring).

    Parameters
    ----------
    brdf : brdfviz.brdf.base.BRDF
    theta_i : float
        Incidence angle in radians, in [0, π/2).
    phi_i : float, optional
        Azimuth of wi in radians.
    samples : int, optional
        Samples, 1000 ... 10^7.
    seed : int, optional
        Seed of ``numpy.random.default_rng``; the pilot run uses seed + 1.

    Returns
    -------
    SamplingStudy
    """
    if not (isinstance(theta_i, (int, float)) and math.isfinite(theta_i)
            and 0 <= theta_i < math.pi / 2):
        raise InputError(f"theta_i={theta_i!r} must be an incidence angle in [0, pi/2) rad")
    if not (isinstance(phi_i, (int, float)) and math.isfinite(phi_i)):
        raise InputError(f"phi_i={phi_i!r} must be a finite azimuth in radians")
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1000 <= samples <= 10**7:
        raise ParameterError(f"samples={samples!r} must be an integer in [1000, 10,000,000]")
    st, ct = math.sin(theta_i), math.cos(theta_i)
    wi = np.array([st * math.cos(phi_i), st * math.sin(phi_i), ct])
    wo, weight, pdf = _draw(brdf, wi, samples, np.random.default_rng(seed))
    pilot, _, _ = _draw(brdf, wi, PILOT, np.random.default_rng(seed + 1))

    def density(w):
        return brdf.pdf(np.broadcast_to(wi, w.shape), w)

    space, cap = lobe_cap(wi, pilot)
    hemisphere = None
    if cap is None or cap.theta_max > RESOLVED:
        hemisphere = fit_test(wo, density, HEMISPHERE, res=(24, 48), pilot=pilot)
    lobe = None
    if space == "wo":
        lobe = fit_test(wo, density, cap, res=(16, 32))
    elif space == "h":
        lobe = fit_test(to_half_vectors(wi, wo), half_vector_density(density, wi), cap,
                        res=(16, 32))
    mean_w = weight.mean(axis=1)
    second = float(np.mean(mean_w ** 2))
    ref = albedo(brdf, theta_i, phi_i=phi_i)
    # ∫ pdf over the hemisphere: the chi² cells' (adaptive, so right for piecewise-constant
    # densities too), or where they do not resolve the lobe the quadrature about the mirror
    mass = (hemisphere.mass if hemisphere is not None
            else albedo(DensityAsBRDF(brdf), theta_i, phi_i=phi_i).value[0, 0])
    return SamplingStudy(
        brdf=brdf, wi=wi, samples=samples, seed=seed, wo=wo, weight=weight, pdf=pdf,
        albedo=ref.value[0], estimate=weight.mean(axis=0),
        stderr=weight.std(axis=0, ddof=1) / math.sqrt(samples),
        weight_variance=float(np.var(mean_w, ddof=1)),
        efficiency=float(np.mean(mean_w) ** 2 / second) if second > 0 else 1.0,
        sampled_mass=float(np.mean((wo[:, 2] > 0) & (pdf > 0))), pdf_mass=float(mass),
        hemisphere=hemisphere, lobe=lobe, lobe_space=space)


class DensityAsBRDF:
    """pdf(wi, wo) / cos θo of a model as a one-channel 'BRDF', so that radiometry's
    quadrature (graded about the mirror direction: lobes of any width) integrates the
    density over the hemisphere: ``albedo(DensityAsBRDF(m), θi)`` is ∫ pdf dωo."""

    channels = 1

    def __init__(self, brdf):
        self.brdf = brdf
        if hasattr(brdf, "alphas"):
            self.alphas = brdf.alphas

    def f(self, wi, wo, backend="numba"):
        wo = np.asarray(wo)
        c = wo[..., 2]
        p = self.brdf.pdf(np.broadcast_to(wi, wo.shape), wo, backend=backend)
        return np.where(c > 0, p / np.where(c > 0, c, 1), 0.0)[..., None]
