"""A sum of BRDFs: lobes that add up."""

import warnings

import numpy as np

from ..errors import BrdfvizWarning, ParameterError
from .registry import brdf_from_dict, register
from .base import BRDF, Param
from .lobes import choose, normalized


ALBEDO_NODES = 16       # cos θi = (k + 1/2)/16 of the component albedo table
ALBEDO_SAMPLES = 512    # samples per node (a fixed seed: the table is deterministic)
DEFENSIVE = 0.01        # share of the mean albedo added to every component's


@register
class Sum(BRDF):
    r"""f_r = Σ_k f_k, the components evaluated on the same directions and added.

    ``components`` is a non-empty list of models, or of dicts with a ``model`` key. All
    components must have the same number of channels. When the components' ``reflectance``
    and ``specular`` parameters add up to more than 1 a :class:`BrdfvizWarning` is issued (the
    sum may then reflect more than it receives) rather than an error, since lobes that clip at
    the horizon can add up to less. Lobes without such parameters (a Cook-Torrance specular
    lobe) are not counted, so no warning is no proof: ``brdfviz check`` measures the albedo.

    Sampling (``sample``, ``pdf``) is one mixture of the components' lobes (Veach 1997,
    Sec. 9.2.4), their prior shares the components' and the probabilities tuned as for any
    model (:mod:`brdfviz.brdf.lobes`). A sum with a component that has no lobes (a table)
    mixes the components' own sampling instead, component k chosen with probability
    proportional to its directional albedo at cos θi plus 1 % of the components' mean albedo
    (so that no component goes unsampled); the albedos are estimated once per model from each
    component's sampling, :data:`ALBEDO_SAMPLES` samples at each of :data:`ALBEDO_NODES`
    incidence angles (cos θi = (k + 1/2)/16), and interpolated linearly in cos θi.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> m = make_brdf("sum", components=[{"model": "lambert", "reflectance": 0.25},
    ...                                  {"model": "lambert", "reflectance": 0.25}])
    >>> m.f([0, 0, 1.0], [0, 0, 1.0], backend="numpy").round(6)
    array([0.159155, 0.159155, 0.159155])
    """

    name = "sum"
    PARAMS = (Param("components", (), "-", kind="list", doc="models to add"),)

    @property
    def isotropic(self):
        """Every component is."""
        return all(c.isotropic for c in self.params["components"])

    def __init__(self, components=()):
        if not isinstance(components, (list, tuple)) or not components:
            raise ParameterError("sum: components must be a non-empty list of models")
        built = []
        for i, c in enumerate(components):
            built.append(c if isinstance(c, BRDF) else brdf_from_dict(c, f"sum: components[{i}]"))
        channels = {c.channels for c in built}
        if len(channels) > 1:
            raise ParameterError(f"sum: components have different channel counts {sorted(channels)}")
        self._params = {"components": tuple(built)}
        self._channels = channels.pop()
        total = sum(np.asarray(c.params.get("reflectance", 0.0)) + np.asarray(c.params.get("specular", 0.0))
                    for c in built)
        if np.any(total > 1):
            warnings.warn(f"sum: the components' reflectances add up to {np.max(total):g} > 1; "
                          f"the sum may reflect more energy than it receives", BrdfvizWarning,
                          stacklevel=3)

    def replace(self, **changes):
        return Sum(**{**self._params, **changes})

    def _numpy(self, wi, wo, cosine):
        return sum(c._numpy(wi, wo, cosine) for c in self._params["components"])

    def _numba(self, wi, wo, cosine, out):
        components = self._params["components"]
        components[0]._numba(wi, wo, cosine, out)
        part = np.empty_like(out)
        for c in components[1:]:
            c._numba(wi, wo, cosine, part)
            out += part

    # -- sampling: one mixture of the components' lobes, or of the components ------------------
    @property
    def _lobed(self):
        """Every component describes its sampling as lobes (no table among them)."""
        return all(getattr(c, "_lobed", True) and type(c)._lobe_prior is not BRDF._lobe_prior
                   for c in self._params["components"])

    def _lobe_prior(self, wi):
        lobes, shares = [], []
        for c in self._params["components"]:
            own, s = c._lobe_prior(wi)
            lobes += own
            shares.append(np.broadcast_to(np.asarray(s, dtype=np.float64), (len(wi), len(own))))
        return lobes, np.concatenate(shares, axis=1)

    def _sample_raw(self, wi, u, backend):
        if self._lobed:
            return super()._sample_raw(wi, u, backend)
        probs = self.component_probabilities(wi)
        k = choose(probs, u[:, 0])
        rows = np.arange(len(wi))
        start = (np.cumsum(probs, axis=1) - probs)[rows, k]
        u = u.copy()
        u[:, 0] = np.clip((u[:, 0] - start) / probs[rows, k], 0, 1)   # reused by the component
        wo = np.empty_like(wi)
        for j, c in enumerate(self._params["components"]):
            sel = k == j
            if sel.any():
                wo[sel] = c._sample_raw(wi[sel], np.ascontiguousarray(u[sel]), backend)[0]
        return wo, self._component_pdf(wi, wo, backend, probs)

    def _pdf_raw(self, wi, wo, backend):
        if self._lobed:
            return super()._pdf_raw(wi, wo, backend)
        return self._component_pdf(wi, wo, backend, self.component_probabilities(wi))

    def _component_pdf(self, wi, wo, backend, probs):
        return sum(probs[:, j] * c._pdf_raw(wi, wo, backend)
                   for j, c in enumerate(self._params["components"]))

    def _albedo_table(self):
        """(cos θi nodes, (nodes, K) albedo estimates), computed on first use."""
        table = self.__dict__.get("_albedo")
        if table is None:
            nodes = (np.arange(ALBEDO_NODES) + 0.5) / ALBEDO_NODES
            wi = np.stack([np.sqrt(1 - nodes ** 2), np.zeros_like(nodes), nodes], axis=-1)
            u = np.random.default_rng(0).random((ALBEDO_SAMPLES, 3))
            wi_all = np.repeat(wi, ALBEDO_SAMPLES, axis=0)
            u_all = np.tile(u, (ALBEDO_NODES, 1))
            cols = []
            for c in self._params["components"]:
                _, w = c.sample(wi_all, u_all, backend="numpy")
                cols.append(w.mean(axis=1).reshape(ALBEDO_NODES, ALBEDO_SAMPLES).mean(axis=1))
            table = self.__dict__["_albedo"] = (nodes, np.stack(cols, axis=-1))
        return table

    def component_probabilities(self, wi):
        """(N, K) probabilities of choosing each component for (N, 3) wi, for a sum with a
        table among its components (class docstring)."""
        nodes, albedo = self._albedo_table()
        c = np.clip(np.asarray(wi, dtype=np.float64)[:, 2], 0, 1)
        a = np.stack([np.interp(c, nodes, albedo[:, k]) for k in range(albedo.shape[1])], -1)
        return normalized(a + DEFENSIVE * a.mean(axis=1, keepdims=True))
