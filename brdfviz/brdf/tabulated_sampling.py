r"""Sampling a tabulated BRDF: a piecewise-constant density of the half vector over the
table's own θh bins, per incidence angle (the numpy reference; the numba twin is in
:mod:`brdfviz.kernels.sampling`).

For each of :data:`NODES` incidence angles θk = (k + 1/2) (π/2)/NODES (wi in the xz plane),
the half vectors h are binned in the table's θh bins (edges (j/nθh)² π/2, MERL's square-root
spacing, fine where highlights are) times :data:`PHI_CELLS` equal azimuth cells. A cell's
probability is proportional to its solid angle times the density in h that f_r cos θo asks
for, f_r(wi, wo) cos θo |dωo/dωh| = f_r cos θo 4 (wi·h) (Walter et al. 2007, eq. 14), the mean
over the channels, averaged over 2 x 2 points of the cell (0 where wo = 2 (wi·h) h - wi is
below the horizon). Within a cell, h is uniform in solid angle. This is pbrt's
``PiecewiseConstant2D`` (Pharr, Jakob & Humphreys, PBR 4th ed., Sec. A.5.5) on the
(cos θh, φh) cells: a marginal density over θh bins and a conditional one over φh.

A direction wi uses the node whose θ interval holds its θi, turned about the normal by its
azimuth φi (the table is isotropic). So that every direction where f_r > 0 can be drawn
(a cell whose points all miss a thin lobe, or a node's θk a little off θi), the sampling is a
defensive mixture (Hesterberg 1995) with cosine sampling of weight :data:`DEFENSIVE`:
p(wo) = ε cos θo/π + (1 - ε) p_cell(h) / (4 wo·h). u0 < ε picks the cosine part; u1 and u2
pick θh bin and φh cell and the point within them.

References
----------
Hesterberg, T. (1995). Weighted Average Importance Sampling and Defensive Mixture
Distributions. Technometrics 37(2), 185-194.
Walter, B. et al. (2007). Microfacet Models for Refraction through Rough Surfaces. EGSR.
Pharr, M., Jakob, W. & Humphreys, G. (2023). Physically Based Rendering, 4th ed.
"""

from dataclasses import dataclass

import numpy as np

from .. import warp
from ..geometry import cos_theta, dot, half_vector

NODES = 32          #: incidence angles with their own density
PHI_CELLS = 64      #: azimuth cells of the half vector
DEFENSIVE = 0.1     #: weight of the cosine part of the mixture
_SUB = 2            #: points per cell and axis when the density is built
HALF_PI = np.pi / 2


@dataclass(frozen=True, eq=False)
class TableDensity:
    """The piecewise-constant density of a tabulated model (module docstring): per node,
    the marginal pmf and cdf over θh bins (NODES, nθh), the conditional pmf and cdf over φh
    cells (NODES, nθh, PHI_CELLS), the density in h of each cell (same shape, 1/sr), and
    cos θh at the bin edges (nθh + 1,)."""

    cos_edges: np.ndarray
    pmf_theta: np.ndarray
    cdf_theta: np.ndarray
    pmf_phi: np.ndarray
    cdf_phi: np.ndarray
    density: np.ndarray
    defensive: float = DEFENSIVE


def build(model):
    """The :class:`TableDensity` of a :class:`~brdfviz.brdf.tabulated.Tabulated` model, from
    its own f_r (numba lookup)."""
    nh = model.dims[0]
    edges = (np.arange(nh + 1) / nh) ** 2 * HALF_PI
    cos_edges = np.cos(edges)
    cos_edges[-1] = 0.0
    theta_k = (np.arange(NODES) + 0.5) * HALF_PI / NODES
    s = (np.arange(_SUB) + 0.5) / _SUB
    # (nh, PHI_CELLS, SUB, SUB) points: cos θh and φh
    c = cos_edges[:-1, None, None, None] - s[None, None, :, None] * np.diff(-cos_edges)[:, None, None, None]
    phi = (np.arange(PHI_CELLS)[None, :, None, None] + s[None, None, None, :]) * (2 * np.pi / PHI_CELLS)
    c, phi = np.broadcast_arrays(c, phi)
    sin = np.sqrt(np.maximum(1 - c * c, 0))
    h = np.stack([sin * np.cos(phi), sin * np.sin(phi), c], axis=-1).reshape(-1, 3)
    solid = np.diff(-cos_edges)[:, None] * (2 * np.pi / PHI_CELLS) * np.ones(PHI_CELLS)
    density = np.empty((NODES, nh, PHI_CELLS))
    for k, t in enumerate(theta_k):
        wi = np.array([np.sin(t), 0.0, np.cos(t)])
        wo = warp.reflect_about(wi, h)
        ok = wo[:, 2] > 0
        v = np.zeros(len(h))
        f = model.f(np.broadcast_to(wi, (int(ok.sum()), 3)), wo[ok]).mean(axis=1)
        v[ok] = np.maximum(f, 0) * wo[ok, 2] * 4 * np.maximum(h[ok] @ wi, 0)
        v = v.reshape(nh, PHI_CELLS, _SUB * _SUB).mean(axis=2)
        mass = v * solid
        total = mass.sum()
        density[k] = v / total if total > 0 else 1 / (2 * np.pi)
    prob = density * solid
    pmf_theta = prob.sum(axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        pmf_phi = np.where(pmf_theta[..., None] > 0, prob / pmf_theta[..., None], 1 / PHI_CELLS)
    arrays = [cos_edges, pmf_theta, np.cumsum(pmf_theta, axis=1), pmf_phi,
              np.cumsum(pmf_phi, axis=2), density]
    arrays = [np.ascontiguousarray(a) for a in arrays]
    for a in arrays:
        a.setflags(write=False)
    return TableDensity(*arrays)


def _node(wi):
    theta = np.arctan2(np.sqrt(wi[:, 0] * wi[:, 0] + wi[:, 1] * wi[:, 1]), wi[:, 2])
    return np.minimum((theta / HALF_PI * NODES).astype(np.int64), NODES - 1)


def _azimuth(wi):
    """(cos φi, sin φi) of wi, (1, 0) on the normal."""
    rho = np.sqrt(wi[:, 0] * wi[:, 0] + wi[:, 1] * wi[:, 1])
    pos = rho > 0
    r = np.where(pos, rho, 1)
    return np.where(pos, wi[:, 0] / r, 1.0), np.where(pos, wi[:, 1] / r, 0.0)


def _pick(pmf, cdf, u):
    """(index, fraction within) per row: the first bin whose cdf exceeds u, else the last
    bin of positive probability (as lobes.choose); the fraction in [0, 1]."""
    j = (u[:, None] >= cdf).sum(axis=1)
    last = pmf.shape[1] - 1 - np.argmax((pmf > 0)[:, ::-1], axis=1)
    j = np.where(j >= pmf.shape[1], last, j)
    rows = np.arange(len(u))
    lower = np.where(j > 0, cdf[rows, np.maximum(j - 1, 0)], 0.0)
    p = pmf[rows, j]
    return j, np.clip((u - lower) / np.where(p > 0, p, 1), 0, 1)


def sample_numpy(d, wi, u):
    """(wo (N, 3), pdf (N,)) for prepared float64 rows (module docstring)."""
    k = _node(wi)
    jt, ft = _pick(d.pmf_theta[k], d.cdf_theta[k], u[:, 1])
    jp, fp = _pick(d.pmf_phi[k, jt], d.cdf_phi[k, jt], u[:, 2])
    c = d.cos_edges[jt] - ft * (d.cos_edges[jt] - d.cos_edges[jt + 1])
    phi = (jp + fp) * (2 * np.pi / PHI_CELLS)
    sin = np.sqrt(np.maximum(1 - c * c, 0))
    hx, hy = sin * np.cos(phi), sin * np.sin(phi)
    ca, sa = _azimuth(wi)
    h = np.stack([ca * hx - sa * hy, sa * hx + ca * hy, c], axis=-1)
    wo = warp.reflect_about(wi, h)
    cosine = (u[:, 0] < d.defensive) | (wi[:, 2] <= 0)
    wo[cosine] = warp.square_to_cosine_hemisphere(u[cosine, 1], u[cosine, 2])
    return wo, pdf_numpy(d, wi, wo)


def pdf_numpy(d, wi, wo):
    """p(wo | wi) of :func:`sample_numpy` for prepared float64 rows."""
    up_i, up_o = cos_theta(wi) > 0, cos_theta(wo) > 0
    out = np.where(up_o, wo[:, 2] / np.pi, 0.0)
    both = up_i & up_o
    a, b = wi[both], wo[both]
    h = half_vector(a, b)
    ca, sa = _azimuth(a)
    x, y = ca * h[:, 0] + sa * h[:, 1], ca * h[:, 1] - sa * h[:, 0]
    theta_h = np.arctan2(np.sqrt(x * x + y * y), h[:, 2])
    nh = d.pmf_theta.shape[1]
    j = np.minimum((np.sqrt(np.minimum(theta_h / HALF_PI, 1.0)) * nh).astype(np.int64), nh - 1)
    phi = np.arctan2(y, x)
    phi = np.where(phi < 0, phi + 2 * np.pi, phi)
    m = np.minimum((phi / (2 * np.pi) * PHI_CELLS).astype(np.int64), PHI_CELLS - 1)
    cos_d = dot(b, h)
    ph = d.density[_node(a), j, m]
    table = np.where(cos_d > 0, ph / np.where(cos_d > 0, 4 * cos_d, 1), 0.0)
    out[both] = d.defensive * out[both] + (1 - d.defensive) * table
    return out
