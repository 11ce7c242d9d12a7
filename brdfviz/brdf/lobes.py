r"""Sampling a mixture of lobes: every analytic model's ``sample`` and ``pdf`` (the numpy
reference here; the numba twin is :mod:`brdfviz.kernels.sampling`, held equal by the tests).

A model describes its sampling as a few *lobes*, each a kind and two numbers:

==========  =================  =====================================================  ==========
kind        numbers            density of wo (both directions above the horizon)      samples
==========  =================  =====================================================  ==========
COSINE      -                  cos θo / π                                             wo
PHONG       n                  (n+1)/(2π) max(0, r·wo)^n, r the mirror of wi          wo about r
BLINN       n                  (n+1)/(2π) (h·n)^n / (4 wo·h)                          h
GGX         αx, αy             D(h) G1(wi) / (4 cos θi), visible normals              h
BECKMANN    αx, αy             D(h) cos θh / (4 wo·h)                                 h
GTR1        α                  D_GTR1(h) cos θh / (4 wo·h)                            h
==========  =================  =====================================================  ==========

with the warps of :mod:`brdfviz.warp`, D and G1 of :mod:`brdfviz.brdf.microfacet`, h the half
vector of (wi, wo) and dωh/dωo = 1/(4 wo·h) (Walter et al. 2007, eq. 14). The GGX density is
the visible-normal density G1(wi) (wi·h) D(h)/cos θi (Heitz & d'Eon 2014, eq. 2) times that
Jacobian, wi·h = wo·h. Beckmann's D cos θh is also the density Walter (2005) gives for
sampling Ward's lobe, so Ward uses BECKMANN.

**The mixture.** Per row, lobe k is chosen with probability c_k(wi) by the first component of
the sample u (the first k whose cumulative probability exceeds u0; a lobe of probability 0 is
never chosen); u1 and u2 drive its warp. The density is the one-sample mixture Σ_k c_k p_k(wo)
(Veach 1997, Sec. 9.2.4, the balance heuristic): one density whatever lobe drew wo.

**The lobe probabilities** c_k minimize the variance of the weight f_r cos θo / Σ c_k p_k, the
Monte Carlo estimator of the albedo (He & Owen 2014: the second moment ∫ g²/q dω of
g = f_r cos θo against q = Σ c_k p_k is convex in c). Each model gives a *prior* share, the
approximate albedo of each lobe at θi (its Fresnel term, ρ_d, ρ_s, ...); :func:`tune_mixture`
then estimates the second moment from :data:`PILOT` pilot directions drawn from the prior
mixture made defensive (half of it equal shares, so that every lobe is seen) at each of
:data:`NODES` incidence angles cos θi = (j + 1/2)/NODES, and minimizes it by the
multiplicative fixed-point iteration c_k ← c_k m_k / M (m_k = -∂M/∂c_k; Σ c_k m_k = M, so the
optimum, where the active m_k are equal, is its fixed point). The result is mixed with 2 % of
the prior (a lobe the pilot never saw keeps a share) and interpolated linearly in cos θi. The
prior alone gives each lobe its share of the albedo, which is best only when every lobe is
sampled in exact proportion to its term; it is not when two lobes overlap (a broad GGX lobe
over a diffuse one at normal incidence, where visible normals send 20 % of their samples below
the horizon and cosine sampling alone is nearly exact) or when a lobe's sampling loses mass
(a normalized Phong lobe near grazing incidence). The pilot uses a fixed seed, so the
probabilities, and with them ``sample`` and ``pdf``, are deterministic; they are computed once
per model, with the numpy reference.

Conventions, shared by every model: wo at or below the horizon has density 0 (its weight is
0); a half-vector lobe whose h faces away from wi (wi·h <= 0) reflects wi to below the
horizon. For wi at or below the horizon (where f_r = 0) the cosine lobe is used.

References
----------
Walter, B. (2005). Notes on the Ward BRDF. Tech. Rep. PCG-05-06, Cornell University.
Walter, B. et al. (2007). Microfacet Models for Refraction through Rough Surfaces. EGSR.
Heitz, E. & d'Eon, E. (2014). Importance Sampling Microfacet-Based BSDFs using the
Distribution of Visible Normals. Computer Graphics Forum 33(4).
He, H. Y. & Owen, A. B. (2014). Optimal mixture weights in multiple importance sampling.
arXiv:1411.3954.
Veach, E. (1997). Robust Monte Carlo Methods for Light Transport Simulation. PhD thesis,
Stanford University.

Examples
--------
>>> import numpy as np
>>> wi = np.array([[0.0, 0.0, 1.0]])
>>> m = Mixture([COSINE], np.zeros((1, 2)), np.ones((1, 1)))
>>> wo, pdf = m.sample(wi, np.array([[0.5, 0.36, 0.25]]), "numpy")
>>> wo.round(12), pdf.round(6)
(array([[0. , 0.6, 0.8]]), array([0.254648]))
"""

from dataclasses import dataclass

import numpy as np

from .. import warp
from ..geometry import cos_theta, dot, half_vector
from .facets import d_beckmann, d_ggx, d_gtr1, g1_over_cos_ggx

COSINE, PHONG, BLINN, GGX, BECKMANN, GTR1 = range(6)
KINDS = ("cosine", "phong", "blinn", "ggx", "beckmann", "gtr1")
NODES = 16          #: incidence angles of the lobe probabilities, cos θi = (j + 1/2)/NODES
PILOT = 2048        #: pilot directions per node
ITERATIONS = 60     #: of the fixed-point iteration
PRIOR_SHARE = 0.02  #: of the prior kept in the tuned probabilities
PILOT_SEED = 20140717


@dataclass(frozen=True, eq=False)
class Mixture:
    """Lobes ``kinds`` (K,) with numbers ``params`` (K, 2), chosen with probabilities
    ``probs`` (N, K) per row (module docstring)."""

    kinds: np.ndarray
    params: np.ndarray
    probs: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "kinds", np.ascontiguousarray(self.kinds, dtype=np.int64))
        object.__setattr__(self, "params", np.ascontiguousarray(
            np.asarray(self.params, dtype=np.float64).reshape(len(self.kinds), 2)))
        object.__setattr__(self, "probs", np.ascontiguousarray(self.probs, dtype=np.float64))

    def sample(self, wi, u, backend):
        """(wo (N, 3), density (N,)) for (N, 3) float64 wi and samples u in [0, 1] (u0 picks
        the lobe, u1 and u2 drive its warp)."""
        if backend == "numpy":
            return sample_mixture(self, wi, u)
        from ..kernels.sampling import mixture_sample
        wo, pdf = np.empty_like(wi), np.empty(len(wi))
        mixture_sample(wi, u, self.kinds, self.params, self.probs, wo, pdf)
        return wo, pdf

    def pdf(self, wi, wo, backend):
        """Σ_k c_k p_k(wo), (N,)."""
        if backend == "numpy":
            return pdf_mixture(self, wi, wo)
        from ..kernels.sampling import mixture_pdf
        pdf = np.empty(len(wi))
        mixture_pdf(wi, wo, self.kinds, self.params, self.probs, pdf)
        return pdf


def choose(probs, u0):
    """Index of the chosen lobe per row: the first k with u0 < Σ_{j<=k} probs_j, or the last
    lobe of positive probability (u0 = 1, or a cumulative sum that rounds below 1)."""
    cdf = np.cumsum(probs, axis=1)
    hit = u0[:, None] < cdf
    last = probs.shape[1] - 1 - np.argmax((probs > 0)[:, ::-1], axis=1)
    return np.where(hit.any(axis=1), np.argmax(hit, axis=1), last)


def lobe_sample(kind, p, wi, u1, u2):
    """wo of lobe ``kind`` with numbers ``p`` for (M, 3) wi above the horizon."""
    if kind == COSINE:
        return warp.square_to_cosine_hemisphere(u1, u2)
    if kind == PHONG:
        r = wi * np.array([-1.0, -1.0, 1.0])
        return warp.about_axis(warp.square_to_power_cosine(u1, u2, p[0]), r)
    if kind == BLINN:
        h = warp.square_to_power_cosine(u1, u2, p[0])
    elif kind == GGX:
        h = warp.square_to_ggx_visible(wi, u1, u2, p[0], p[1])
    elif kind == BECKMANN:
        h = warp.square_to_beckmann(u1, u2, p[0], p[1])
    else:
        h = warp.square_to_gtr1(u1, u2, p[0])
    return warp.reflect_about(wi, h)


def lobe_pdf(kind, p, wi, wo):
    """Density of lobe ``kind`` at wo for (M, 3) pairs both above the horizon (the caller
    masks the others)."""
    if kind == COSINE:
        return cos_theta(wo) / np.pi
    if kind == PHONG:
        return warp.power_cosine_pdf(wi[:, 2] * wo[:, 2] - wi[:, 0] * wo[:, 0]
                                     - wi[:, 1] * wo[:, 1], p[0])
    h = half_vector(wi, wo)
    if kind == GGX:
        return d_ggx(h, p[0], p[1]) * g1_over_cos_ggx(wi, p[0], p[1]) / 4
    cos_d = dot(wo, h)
    if kind == BLINN:
        ph = warp.power_cosine_pdf(cos_theta(h), p[0])
    elif kind == BECKMANN:
        ph = d_beckmann(h, p[0], p[1]) * cos_theta(h)
    else:
        ph = d_gtr1(h, p[0]) * cos_theta(h)
    return np.where(cos_d > 0, ph / np.where(cos_d > 0, 4 * cos_d, 1), 0.0)


def lobe_pdfs(kinds, params, wi, wo):
    """(N, K) densities of each lobe at wo for (N, 3) pairs both above the horizon."""
    with np.errstate(all="ignore"):
        return np.stack([lobe_pdf(k, p, wi, wo) for k, p in zip(kinds, params)], axis=-1)


def pdf_mixture(m, wi, wo):
    """Σ_k c_k p_k(wo) of the :class:`Mixture` ``m``, (N,): 0 where wo is at or below the
    horizon; cos θo/π where wi is (the cosine lobe used there)."""
    up_i, up_o = cos_theta(wi) > 0, cos_theta(wo) > 0
    both = up_i & up_o
    out = np.zeros(len(wi))
    a, b = wi[both], wo[both]
    with np.errstate(all="ignore"):
        for k, kind in enumerate(m.kinds):
            pk = m.probs[both, k]
            if np.any(pk > 0):
                out[both] += np.where(pk > 0, pk * lobe_pdf(kind, m.params[k], a, b), 0.0)
    down = ~up_i & up_o
    out[down] = cos_theta(wo[down]) / np.pi
    return out


def sample_mixture(m, wi, u):
    """(wo (N, 3), density (N,)) of the :class:`Mixture` ``m`` (see :meth:`Mixture.sample`)."""
    wo = np.empty((len(wi), 3))
    up = cos_theta(wi) > 0
    k = np.where(up, choose(m.probs, u[:, 0]), -1)
    with np.errstate(all="ignore"):
        for j, kind in enumerate(m.kinds):
            sel = k == j
            if sel.any():
                wo[sel] = lobe_sample(kind, m.params[j], wi[sel], u[sel, 1], u[sel, 2])
        down = k == -1
        wo[down] = warp.square_to_cosine_hemisphere(u[down, 1], u[down, 2])
    return wo, pdf_mixture(m, wi, wo)


def normalized(weights):
    """Rows of non-negative weights (..., K) divided by their sum; equal shares where a row
    sums to 0."""
    w = np.asarray(weights, dtype=np.float64)
    total = w.sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, w / np.where(total > 0, total, 1), 1.0 / w.shape[-1])


# -- the lobe probabilities --------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Selection:
    """A model's lobes (``kinds`` (K,), ``params`` (K, 2)) and their probabilities ``probs``
    (NODES, K) at the incidence nodes ``cos_nodes`` (module docstring)."""

    kinds: np.ndarray
    params: np.ndarray
    cos_nodes: np.ndarray
    probs: np.ndarray

    def mixture(self, wi):
        """The :class:`Mixture` for (N, 3) float64 wi: the probabilities interpolated
        linearly in cos θi (held at the end nodes beyond them)."""
        c = np.clip(cos_theta(wi), 0, 1)
        if self.probs.shape[1] == 1:
            probs = np.ones((len(wi), 1))
        elif np.all(c == c[0]):     # one incidence (Monte Carlo albedo): interpolate once
            row = [np.interp(c[0], self.cos_nodes, col) for col in self.probs.T]
            probs = np.broadcast_to(np.array(row), (len(wi), len(row)))
        else:
            probs = np.stack([np.interp(c, self.cos_nodes, col) for col in self.probs.T], -1)
        return Mixture(self.kinds, self.params, probs)


def tune_mixture(model, lobes, prior):
    """The :class:`Selection` of ``model`` from its ``lobes`` [(kind, p0, p1), ...] and the
    ``prior(wi)`` shares, (N, K) for (N, 3) wi (module docstring): lobes whose prior share is 0
    at every node are left out."""
    kinds = np.array([lobe[0] for lobe in lobes], dtype=np.int64)
    params = np.array([lobe[1:] for lobe in lobes], dtype=np.float64).reshape(-1, 2)
    nodes = (np.arange(NODES) + 0.5) / NODES
    wi_nodes = np.stack([np.sqrt(1 - nodes ** 2), np.zeros(NODES), nodes], axis=-1)
    shares = np.broadcast_to(np.asarray(prior(wi_nodes), dtype=np.float64),
                             (NODES, len(kinds)))
    keep = np.any(shares > 0, axis=0)
    if not keep.any():            # nothing reflected: the first lobe (cosine) for every wi
        keep[0] = True
    kinds, params, shares = kinds[keep], params[keep], normalized(shares[:, keep])
    if len(kinds) == 1:
        return Selection(kinds, params, nodes, np.ones((NODES, 1)))
    probs = np.stack([_optimal_shares(model, kinds, params, wi, s)
                      for wi, s in zip(wi_nodes, shares)])
    return Selection(kinds, params, nodes, (1 - PRIOR_SHARE) * probs + PRIOR_SHARE * shares)


def _optimal_shares(model, kinds, params, wi, prior):
    """The shares c (K,) minimizing the second moment of f cos θo / Σ c_k p_k at one wi,
    estimated from pilot directions of the defensive prior mixture (module docstring)."""
    k = len(kinds)
    pilot = 0.5 * prior + 0.5 / k
    n = PILOT
    rng = np.random.default_rng(PILOT_SEED)
    wi_rows = np.ascontiguousarray(np.broadcast_to(wi, (n, 3)))
    mix = Mixture(kinds, params, np.broadcast_to(pilot, (n, k)))
    wo, q0 = sample_mixture(mix, wi_rows, rng.random((n, 3)))
    up = (cos_theta(wo) > 0) & (q0 > 0)
    if not up.any():
        return prior
    wo, q0 = wo[up], q0[up]
    with np.errstate(all="ignore"):
        g = model._numpy(wi_rows[:len(wo)], wo, False).mean(axis=1) * cos_theta(wo)
    dens = lobe_pdfs(kinds, params, wi_rows[:len(wo)], wo)         # (M, K)
    a = np.where(np.isfinite(g), g, 0.0) ** 2 / q0                  # g² / q0
    if not np.any(a > 0):
        return prior
    c = prior.copy()
    for _ in range(ITERATIONS):
        q = dens @ c
        r = np.where(q > 0, a / np.where(q > 0, q, 1) ** 2, 0.0)   # g² / (q0 q²)
        grad = r @ dens                                             # -∂M/∂c_k (times n)
        total = c @ grad                                            # M (times n)
        if not total > 0:
            break
        c = c * grad / total
        c /= c.sum()
    return c
