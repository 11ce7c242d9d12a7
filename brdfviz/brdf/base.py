"""The interface every BRDF shares, parameter validation and the evaluation plumbing.

A model subclasses :class:`BRDF`, declares its parameters in ``PARAMS`` and implements
``_f_numpy`` (the readable numpy reference) and ``_kernel`` (a numba kernel and its arguments).
The plumbing here prepares directions once (dtype, broadcasting, finiteness) for both. The
vector helpers the formulas use (``cos_theta``, ``both_above``, ``half_vector``, ...) live in
:mod:`brdfviz.geometry`.
"""

import sys

import numpy as np

from ..errors import InputError, ParameterError
from ..geometry import cos_theta
from ..params import Param, Parametrized  # noqa: F401  (Param is part of this module's API)
from .lobes import tune_mixture

BACKENDS = ("auto", "numba", "numpy")

#: ``backend="auto"`` (the default of :meth:`BRDF.f` and :meth:`BRDF.f_cos`) takes the numba
#: kernel whenever numba is already imported in the process (a loaded kernel is as fast as the
#: numpy reference at one row and 4-15x faster at 10^6: ``benchmarks/bench_startup.py --only
#: crossover``). Until then it takes the numpy reference while the rows evaluated with numpy
#: in this process, this call's included, stay below this budget, and numba from there on.
#: numba's start-up in a fresh process (import and loading the kernel from its cache) costs
#: 1.1-3.8 s here, as long as the numpy references take for 3-20 million rows; a budget of
#: 2^19 rows of numpy work (0.07-0.5 s) is well below that, so a command that evaluates a
#: handful of values, or one 512^2 picture, never loads numba, and a process that keeps
#: evaluating (a fit, a notebook) pays at most that much numpy time before it moves to the
#: kernels for good. The backends agree to 1e-12 (tests/test_kernels.py), so which one a call
#: took can change its result by no more than that.
NUMPY_BELOW = 1 << 19
_numpy_rows = 0     # rows evaluated by "auto" with the numpy reference in this process


def auto_backend(rows):
    """The backend ``backend="auto"`` takes for a call of ``rows`` direction pairs (see
    :data:`NUMPY_BELOW`); counts the rows it gives to numpy."""
    global _numpy_rows
    if "numba" in sys.modules or _numpy_rows + rows >= NUMPY_BELOW:
        return "numba"
    _numpy_rows += rows
    return "numpy"


def prepare_directions(wi, wo):
    """Directions as two C-contiguous (N, 3) arrays of one float dtype, and the leading shape.

    float32 when both inputs are float32, else float64. Shapes broadcast; a last axis other
    than 3 or a non-finite component is an :class:`InputError`.
    """
    wi, wo = np.asarray(wi), np.asarray(wo)
    for name, w in (("wi", wi), ("wo", wo)):
        if w.ndim == 0 or w.shape[-1] != 3:
            raise InputError(f"{name} must have a last axis of length 3 (x, y, z), got shape {w.shape}")
        if w.dtype.kind not in "fiu":
            raise InputError(f"{name} must be numeric, got dtype {w.dtype}")
    dtype = np.float32 if wi.dtype == np.float32 and wo.dtype == np.float32 else np.float64
    if wi.shape != wo.shape:
        try:
            wi, wo = np.broadcast_arrays(wi, wo)
        except ValueError:
            raise InputError(f"wi of shape {wi.shape} and wo of shape {wo.shape} do not broadcast") from None
    shape = wi.shape[:-1]
    wi = np.ascontiguousarray(wi.reshape(-1, 3), dtype=dtype)
    wo = np.ascontiguousarray(wo.reshape(-1, 3), dtype=dtype)
    return wi, wo, shape


def raise_non_finite():
    raise InputError("a direction has a NaN or infinite component; directions must be finite")


class BRDF(Parametrized):
    """Base of every model: ``f``, ``f_cos``, ``params``, ``replace``, ``channels``.

    Subclasses set ``name`` and ``PARAMS`` and implement ``_f_numpy(wi, wo)`` and
    ``_kernel(dtype)``; models whose natural form carries the cosine (the lecture's) implement
    ``_f_cos_numpy`` and set ``COSINE_FORM = True`` instead.
    """

    name = "brdf"
    COSINE_FORM = False
    #: The parameters whose sum, per channel, the model keeps at most 1, so that it never
    #: reflects more than it receives: checked on construction (a larger sum is refused) and
    #: kept by fitting. () when the model promises no such bound.
    ENERGY_LIMITED = ()
    #: True when f_r is unchanged by rotating both directions about the normal, so that any
    #: tangent frame gives the same value (the rasterizer then builds a cheaper one); False
    #: when unknown. A model whose isotropy depends on its parameters makes this a property.
    isotropic = False

    def _validate(self):
        """Refuse parameters whose :attr:`ENERGY_LIMITED` sum exceeds 1 in some channel."""
        if not self.ENERGY_LIMITED:
            return
        total = sum(self._params[k] for k in self.ENERGY_LIMITED)
        if np.any(total > 1 + 1e-12):
            raise ParameterError(f"{self.name}: {' + '.join(self.ENERGY_LIMITED)} = "
                                 f"{total.max():g} > 1 would reflect more energy than arrives; "
                                 f"keep their sum at most 1 (use 'sum' or the lecture's models "
                                 f"to study energy gain)")

    # -- evaluation -------------------------------------------------------------------------
    def f(self, wi, wo, *, backend="auto"):
        """f_r(wi, wo) in 1/sr, shape (..., channels), zero when either direction is not above
        the horizon (cos θ <= 0). Directions are unit vectors in the local frame (n = +z).
        ``backend``: "numba" (the kernel), "numpy" (the reference) or "auto": the numpy
        reference for the first few calls of a process that has not imported numba, the
        kernel from there on (:data:`NUMPY_BELOW`)."""
        return self._evaluate(wi, wo, False, backend)

    def f_cos(self, wi, wo, *, backend="auto"):
        """f_r(wi, wo) cos θi: the radiance reflected per unit irradiance normal to wi
        (``backend`` as for :meth:`f`)."""
        return self._evaluate(wi, wo, True, backend)

    def _evaluate(self, wi, wo, cosine, backend):
        _check_backend(backend)
        wi, wo, shape = prepare_directions(wi, wo)
        if backend == "auto":
            backend = auto_backend(len(wi))
        if backend == "numpy":
            if not (np.isfinite(wi).all() and np.isfinite(wo).all()):
                raise_non_finite()
            # masked branches may overflow or divide by zero; np.where discards those values
            with np.errstate(all="ignore"):
                out = self._numpy(wi, wo, cosine)
        else:
            out = np.empty((wi.shape[0], self.channels), dtype=wi.dtype)
            self._numba(wi, wo, cosine, out)
        return out.reshape(shape + (self.channels,))

    def _numpy(self, wi, wo, cosine):
        """numpy reference, (N, 3) directions in, (N, C) out."""
        ci = cos_theta(wi)
        if self.COSINE_FORM:
            fc = self._f_cos_numpy(wi, wo)
            if cosine:
                return fc
            # f = f_cos / cos θi; below the smallest normal cos θi we divide by it instead, so
            # f stays finite at grazing incidence (f_cos itself is exact there).
            tiny = np.finfo(wi.dtype).tiny
            return fc / np.maximum(ci, tiny)[:, None]
        f = self._f_numpy(wi, wo)
        return f * np.maximum(ci, 0)[:, None] if cosine else f

    def _numba(self, wi, wo, cosine, out):
        """Fill ``out`` with the numba kernel; raises on non-finite input."""
        kernel, args = self._kernel(wi.dtype)
        if kernel(wi, wo, cosine, out, *args):
            raise_non_finite()

    def _kernel(self, dtype):
        raise NotImplementedError(f"{self.name} has no numba kernel")

    def _f_numpy(self, wi, wo):
        raise NotImplementedError

    def _f_cos_numpy(self, wi, wo):
        raise NotImplementedError

    def to_dict(self):
        """The model as a plain dict ``{"model": name, **params}`` (colours as lists of floats,
        the components of a sum as such dicts): what a material file holds, JSON- and
        TOML-ready, and what :func:`brdfviz.brdf.brdf_from_dict` builds back.

        >>> from brdfviz.brdf import make_brdf
        >>> make_brdf("lambert", reflectance=0.25).to_dict()
        {'model': 'lambert', 'reflectance': [0.25, 0.25, 0.25]}
        """
        out = {"model": self.name}
        for key, value in self.params.items():
            if key == "components":
                value = [c.to_dict() for c in value]
            elif isinstance(value, np.ndarray):
                value = [float(v) for v in value]
            out[key] = value
        return out

    # -- sampling ---------------------------------------------------------------------------
    def sample(self, wi, u, *, backend="numba", with_pdf=False):
        """Draw wo for wi from the model's own density p(wo | wi) and weigh it.

        Parameters
        ----------
        wi : array_like
            Directions toward the light, (..., 3), local frame (n = +z), unit length.
        u : array_like
            Uniform numbers in [0, 1], (..., 3), broadcast with wi: u[..., 0] picks a lobe of
            the model's mixture (pbrt-v4's ``uc``), u[..., 1:] drive that lobe's warp (its
            ``u``). Give e.g. ``numpy.random.default_rng(seed).random((N, 3))``.
        backend : {"numba", "numpy"}, optional
            The numba kernels or their numpy reference (held equal by the tests).
        with_pdf : bool, optional
            Also return the density.

        Returns
        -------
        wo : numpy.ndarray
            (..., 3) unit directions toward the viewer; some may lie below the horizon.
        weight : numpy.ndarray
            (..., C): f_r(wi, wo) cos θo / p(wo), the Monte Carlo estimate of the directional
            albedo from one sample; 0 where wo is at or below the horizon or p(wo) = 0.
        pdf : numpy.ndarray
            (...) p(wo) in 1/sr, as :meth:`pdf` gives it (only with ``with_pdf``).

        Notes
        -----
        Sampling computes in float64 (float32 input is promoted). For wi at or below the
        horizon (f_r = 0) wo is cosine-distributed and its weight 0. See
        :mod:`brdfviz.brdf.lobes` for the lobes of each model and their densities.

        Examples
        --------
        >>> from brdfviz.brdf import make_brdf
        >>> wo, weight = make_brdf("lambert", reflectance=0.5).sample([0, 0, 1.0], [0.5, 0.36, 0.25])
        >>> wo.round(12), weight
        (array([0. , 0.6, 0.8]), array([0.5, 0.5, 0.5]))
        """
        _check_backend(backend)
        wi, u, shape = prepare_samples(wi, u)
        wo, pdf = self._sample_raw(wi, u, backend)
        weight = sample_weight(self._f_raw(wi, wo, backend), wo, pdf)
        out = (wo.reshape(shape + (3,)), weight.reshape(shape + (self.channels,)))
        return out + (pdf.reshape(shape),) if with_pdf else out

    def pdf(self, wi, wo, *, backend="numba"):
        """p(wo | wi) in 1/sr of :meth:`sample`, shape (...): 0 where wo is at or below the
        horizon (such samples weigh 0), cos θo / π where wi is. Over the upper hemisphere it
        integrates to the fraction of samples that land above the horizon (at most 1)."""
        _check_backend(backend)
        wi, wo, shape = prepare_directions(wi, wo)
        wi, wo = wi.astype(np.float64, copy=False), wo.astype(np.float64, copy=False)
        if not (np.isfinite(wi).all() and np.isfinite(wo).all()):
            raise_non_finite()
        return self._pdf_raw(wi, wo, backend).reshape(shape)

    def _f_raw(self, wi, wo, backend):
        """f_r of prepared (N, 3) float64 pairs (no cosine)."""
        if backend == "numpy":
            with np.errstate(all="ignore"):
                return self._numpy(wi, wo, False)
        out = np.empty((wi.shape[0], self.channels))
        self._numba(wi, wo, False, out)
        return out

    def _lobe_prior(self, wi):
        """The model's sampling lobes and their prior shares for (N, 3) float64 wi:
        ``([(kind, p0, p1), ...], shares)``, shares (N, K) or (K,), the approximate albedo of
        each lobe (see :mod:`brdfviz.brdf.lobes`, which tunes them). The lobes must not depend
        on wi."""
        raise NotImplementedError(f"{self.name} has no sampling")

    def _lobes(self, wi):
        """The :class:`~brdfviz.brdf.lobes.Mixture` of the model's sampling for (N, 3)
        float64 wi: its lobes with the probabilities tuned once per model."""
        selection = self.__dict__.get("_selection")
        if selection is None:
            lobes, _ = self._lobe_prior(np.array([[0.0, 0.0, 1.0]]))
            selection = tune_mixture(self, lobes, lambda w: self._lobe_prior(w)[1])
            self.__dict__["_selection"] = selection
        return selection.mixture(wi)

    def _sample_raw(self, wi, u, backend):
        """(wo (N, 3), pdf (N,)) for prepared float64 rows."""
        return self._lobes(wi).sample(wi, u, backend)

    def _pdf_raw(self, wi, wo, backend):
        """pdf (N,) for prepared float64 rows."""
        return self._lobes(wi).pdf(wi, wo, backend)

    # helpers for subclasses: parameters as arrays of the working dtype
    def _color(self, key, dtype):
        return np.asarray(self._params[key], dtype=dtype)

    def _color_over_pi(self, key, dtype):
        """A reflectance divided by π (ρ_d/π of the Lambertian term), in the working dtype."""
        return self._color(key, dtype) / dtype.type(np.pi)


def _check_backend(backend):
    if backend not in BACKENDS:
        raise ParameterError(f"backend={backend!r} is not one of {', '.join(BACKENDS)}")


def prepare_samples(wi, u):
    """wi and u as C-contiguous float64 (N, 3) arrays and the leading shape; a last axis other
    than 3, a non-finite direction or a u outside [0, 1] is an :class:`InputError`."""
    u_arr = np.asarray(u)
    if u_arr.ndim == 0 or u_arr.shape[-1] != 3:
        raise InputError(f"u must have a last axis of length 3 (lobe choice, then two numbers "
                         f"for the warp), got shape {u_arr.shape}")
    wi, u, shape = prepare_directions(wi, u_arr)
    wi, u = wi.astype(np.float64, copy=False), u.astype(np.float64, copy=False)
    if not np.isfinite(wi).all():
        raise_non_finite()
    if not (np.all(u >= 0) and np.all(u <= 1)):
        raise InputError("u must hold numbers in [0, 1] (uniform samples), got a value outside "
                         "or NaN")
    return wi, u, shape


def sample_weight(f, wo, pdf):
    """f_r cos θo / pdf per channel, 0 where wo is not above the horizon or pdf = 0. A ratio
    that overflows (a density that underflows where f_r does not, far in a lobe's tail)
    counts as 0 rather than inf: such a sample has probability ~0."""
    ok = (cos_theta(wo) > 0) & (pdf > 0)
    with np.errstate(all="ignore"):
        w = f * np.where(ok, cos_theta(wo), 0)[:, None] / np.where(ok, pdf, 1)[:, None]
    return np.where(np.isfinite(w), w, 0.0)


def kernel_call(dtype, model, colours, scalars=(0, 0), choice=0, form=0):
    """``(kernel, args)`` of an analytic model for :meth:`BRDF._kernel`: the one kernel of
    :func:`brdfviz.kernels.brdf.evaluate`, with the model's ``colours`` (a list of per-channel
    arrays) and two ``scalars`` in ``dtype`` (see that module for what each model passes)."""
    from ..kernels.brdf import evaluate  # here: importing the models does not load numba
    rows = np.ascontiguousarray(np.stack([np.asarray(c, dtype=dtype) for c in colours]))
    return evaluate, (model, choice, form, rows, tuple(dtype.type(x) for x in scalars))


def clamped_pow(x, p):
    """max(0, min(x, 1))^p, with 0^0 taken as 0 (no lobe behind), so exponents from 0 to 10^6
    neither overflow (x is at most 1 for unit vectors, up to rounding) nor light the back."""
    x = np.clip(x, 0, 1)
    return np.where(x > 0, x ** np.asarray(p, dtype=x.dtype), 0)


class Anisotropic(BRDF):
    """A model with a roughness ``alpha`` and optional ``alpha_x``, ``alpha_y`` along the
    tangents (None: ``alpha``); isotropic when the two are equal."""

    @property
    def isotropic(self):
        """α_x = α_y: the lobe is the same in every azimuth."""
        ax, ay = self.alphas
        return ax == ay

    @property
    def alphas(self):
        """(α_x, α_y) after defaulting each to ``alpha``."""
        p = self._params
        return (p["alpha"] if p["alpha_x"] is None else p["alpha_x"],
                p["alpha"] if p["alpha_y"] is None else p["alpha_y"])


# -- the parameter table of each model's docstring -------------------------------------------

def _default_text(p):
    if p.kind == "list":
        return "(none)"
    if p.default is None:
        return "none"
    return f"{p.default:g}" if isinstance(p.default, float) else str(p.default)


def parameter_table(params):
    """The parameters as a reST simple table (parameter, default, unit, range, meaning).

    Examples
    --------
    >>> print(parameter_table((Param("n", 20.0, "1", 0, 1e6, doc="lobe exponent n"),)))
    =========  =======  ====  ==========  ===============
    parameter  default  unit  range       meaning
    =========  =======  ====  ==========  ===============
    n          20       1     [0, 1e+06]  lobe exponent n
    =========  =======  ====  ==========  ===============
    """
    rows = [("parameter", "default", "unit", "range", "meaning")]
    rows += [(p.name, _default_text(p), p.unit, p.range, p.doc) for p in params]
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    rule = "  ".join("=" * w for w in widths)
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    return "\n".join([rule, lines[0], rule, *lines[1:], rule])


def document_parameters(cls):
    """``cls.__doc__`` with the table of ``cls.PARAMS`` (and the energy bound, if any)
    inserted before its Examples section: the docstring's table made from the declarations,
    so the two cannot disagree (used by :func:`brdfviz.brdf.register`)."""
    doc = cls.__doc__
    if not doc:
        return doc
    block = parameter_table(cls.PARAMS)
    if cls.ENERGY_LIMITED:
        block += (f"\n\n{' + '.join(cls.ENERGY_LIMITED)} > 1 is refused: the model would "
                  f"reflect more than it receives.")
    at = doc.find("\n    Examples\n    --------")
    at = len(doc.rstrip()) if at < 0 else at
    indented = "\n".join(("    " + line).rstrip() for line in block.split("\n"))
    return f"{doc[:at].rstrip()}\n\n{indented}\n{doc[at:]}"
