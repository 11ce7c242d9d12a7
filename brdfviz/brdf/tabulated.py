"""A measured (tabulated) isotropic BRDF: lookup in a half/difference grid, MERL included.

Any table :func:`brdfviz.read_table` reads becomes a model usable wherever an analytic one
is (eval, albedo, check, lobe, slice, sphere, raster): a MERL ``.binary`` file, or our CSV and
NPZ tables at any grid resolution.

Lookup (Matusik et al. 2003's parameterization): a pair (wi, wo) is turned into Rusinkiewicz's
(θh, θd, φd) (1998, Sec. 3), φd folded into [0, π) by reciprocity (φd -> φd + π), then into
continuous bin coordinates u = sqrt(θh / (π/2)) nθh, v = θd / (π/2) nθd, w = φd / π nφd:

- ``nearest``: the bin containing (u, v, w), MERL's own ``BRDFRead.cpp`` indexing
  (each index truncated and clamped to its range).
- ``trilinear``: linear interpolation in index space between bin *centres* (where the values
  were written, u = i + 0.5): θh and θd clamped at the first and last centre (constant beyond),
  φd periodic with period π (the last bin neighbours the first: φd = π is φd = 0 by
  reciprocity). Empty bins (no valid measurement) take no part: the weights of the valid
  corners are renormalised to sum to 1, and a point with no valid corner gets 0, so an empty
  neighbour never drags a value towards -1 or 0. (A point above the horizon whose eight
  surrounding centres are all empty, in a sliver at most a bin wide along the horizon, gets 0.)

Both give 0 where either direction is at or below the horizon. The model is isotropic: φh is
ignored. ``sample`` and ``pdf`` use a piecewise-constant density of the half vector over the
table's θh bins (:mod:`brdfviz.brdf.tabulated_sampling`).

Tables that are not on a half/difference grid (the ``regular``, ``anisotropic`` and
``directions`` patterns of :mod:`brdfviz.gonio`) are resampled when loaded onto a
half/difference grid (90 x 90 x 180 unless ``dims`` is given to :meth:`Tabulated.from_table`),
by :func:`resample`: a regular or anisotropic table is interpolated at each bin centre in its
own angular grid (multilinear, θ clamped, φ periodic, empty samples renormalised away); a
scattered (``directions``) table gives each bin centre the inverse-distance-squared mean of its
8 nearest valid samples in bin units of (u, v, w), w periodic (``scipy.spatial.cKDTree``).
The result is isotropic: an anisotropic table is sampled at φh = 0. Bins whose centre lies
below the horizon stay empty.

:func:`lookup_numpy` is the numpy reference of the numba kernel in
:mod:`brdfviz.kernels.tabulated` (the tests hold them equal).

References
----------
Matusik, W., Pfister, H., Brand, M. & McMillan, L. (2003). A Data-Driven Reflectance Model.
ACM Trans. Graph. 22(3), 759-769.
Rusinkiewicz, S. (1998). A New Change of Variables for Efficient BRDF Representation. EGWR.
"""

import math
import os

import numpy as np

from ..errors import ParameterError
from ..geometry import both_above, cartesian_to_spherical, cos_theta, to_half_diff
from ..tables import read_table
from ..tables.grid import MERL_DIMS, bin_centres
from .registry import register
from .base import BRDF, Param
from .tabulated_sampling import build, pdf_numpy, sample_numpy

LOOKUPS = ("nearest", "trilinear")
NEIGHBOURS = 8                      # samples per bin when resampling a scattered table
HALF_PI = math.pi / 2
#: φd within this of π is taken as 0 (φd and φd + π agree): at a mirror pair φd is 0 or π
#: only by the sign of a rounding error (sin 180° = 1.2e-16), which must not pick the bin
PHI_D_TIE = 1e-12
#: θh at most this is taken as 0: at the mirror pair the half vector is the normal but for
#: rounding, whose direction (φh) would turn φd anywhere; there φh = 0, so φd = φi (folded)
THETA_H_TIE = 1e-12


# -- the numpy reference ------------------------------------------------------------------------
def bin_coordinates(wi, wo):
    """(u, v, w, above): continuous bin coordinates of (N, 3) pairs (in units of the grid's
    resolution, before scaling: u = sqrt(θh/(π/2)), v = θd/(π/2), w = φd/π in [0, 1]) and the
    mask of pairs with both directions above the horizon (the others are computed as the pair
    (n, n)). Same operations as the kernel."""
    above = both_above(wi, wo)
    n = np.array([0.0, 0.0, 1.0])
    wi = np.where(above[:, None], wi, n).astype(np.float64)
    wo = np.where(above[:, None], wo, n).astype(np.float64)
    theta_h, _, theta_d, phi_d = to_half_diff(wi, wo)
    at_normal = theta_h <= THETA_H_TIE                     # the mirror pair's tie (see above)
    theta_h = np.where(at_normal, 0.0, theta_h)
    phi_d = np.where(at_normal, np.arctan2(wi[:, 1], wi[:, 0]), phi_d)
    phi_d = np.where(phi_d < 0, phi_d + np.pi, phi_d)      # reciprocity: φd and φd + π agree
    phi_d = np.where(phi_d > np.pi - PHI_D_TIE, 0.0, phi_d)  # the tie at φd = 0 ≡ π
    return (np.sqrt(np.minimum(theta_h / HALF_PI, 1.0)), np.minimum(theta_d / HALF_PI, 1.0),
            np.minimum(phi_d / np.pi, 1.0), above)


def lookup_numpy(wi, wo, values, valid, dims, trilinear):
    """f_r of (N, 3) pairs from a grid: ``values`` (nθh·nθd·nφd, C) and ``valid`` in MERL
    order (see the module docstring)."""
    nh, nd, nf = dims
    u, v, w, above = bin_coordinates(wi, wo)
    u, v, w = u * nh, v * nd, w * nf
    if not trilinear:
        i = np.minimum(u.astype(np.int64), nh - 1)
        j = np.minimum(v.astype(np.int64), nd - 1)
        k = np.minimum(w.astype(np.int64), nf - 1)
        idx = k + nf * (j + nd * i)
        ok = valid[idx] & above
        return np.where(ok[:, None], values[idx], 0.0)
    i0, i1, fu = _axis(u, nh)
    j0, j1, fv = _axis(v, nd)
    wc = w - 0.5
    k0f = np.floor(wc)
    fw = wc - k0f
    k0 = k0f.astype(np.int64) % nf
    k1 = (k0 + 1) % nf
    acc = np.zeros((len(u), values.shape[1]))
    wsum = np.zeros(len(u))
    for a, wa in ((i0, 1 - fu), (i1, fu)):
        for b, wb in ((j0, 1 - fv), (j1, fv)):
            for c, wc_ in ((k0, 1 - fw), (k1, fw)):
                idx = c + nf * (b + nd * a)
                wt = np.where(valid[idx], wa * wb * wc_, 0.0)
                acc += wt[:, None] * values[idx]
                wsum += wt
    ok = above & (wsum > 0)
    return np.where(ok[:, None], acc / np.where(ok, wsum, 1.0)[:, None], 0.0)


def _axis(x, n):
    """Lower and upper centre index and the fraction between them, clamped at both ends."""
    if n == 1:
        z = np.zeros(len(x), dtype=np.int64)
        return z, z, np.zeros(len(x))
    c = np.clip(x - 0.5, 0.0, n - 1.0)
    i0 = np.minimum(np.floor(c).astype(np.int64), n - 2)
    return i0, i0 + 1, c - i0


def lookup_kernel(wi, wo, cosine, out, values, valid, nh, nd, nf, trilinear):
    """The numba twin of :func:`lookup_numpy` (:func:`brdfviz.kernels.tabulated.lookup_kernel`),
    imported on first use so that importing the models does not load numba."""
    from ..kernels.tabulated import lookup_kernel as kernel
    return kernel(wi, wo, cosine, out, values, valid, nh, nd, nf, trilinear)


# -- resampling tables of other patterns --------------------------------------------------------
def _axis_of(q, x, period=None):
    """(i0, i1, fraction) of queries ``q`` between the sorted sample coordinates ``x``:
    clamped at both ends, or periodic with ``period`` (x in [0, period))."""
    n = len(x)
    if n == 1:
        z = np.zeros(len(q), dtype=np.int64)
        return z, z, np.zeros(len(q))
    if period is not None:
        xe = np.append(x, x[0] + period)
        q = np.mod(q - x[0], period) + x[0]
        i1 = np.clip(np.searchsorted(xe, q, side="right"), 1, n)
        i0 = i1 - 1
        f = np.clip((q - xe[i0]) / (xe[i1] - xe[i0]), 0, 1)
        return i0, i1 % n, f
    i1 = np.clip(np.searchsorted(x, q, side="right"), 1, n - 1)
    i0 = i1 - 1
    f = np.clip((q - x[i0]) / (x[i1] - x[i0]), 0, 1)
    return i0, i1, f


def _multilinear(values, valid, shape, axes):
    """Multilinear interpolation on a grid of ``shape`` (row-major ``values`` (n, C) and
    ``valid``), the weights of valid corners renormalised (0 where none is valid)."""
    import itertools
    acc = np.zeros((len(axes[0][0]), values.shape[1]))
    wsum = np.zeros(len(axes[0][0]))
    for corner in itertools.product((0, 1), repeat=len(axes)):
        idx, wt = 0, 1.0
        for (i0, i1, f), c, n in zip(axes, corner, shape):
            idx = idx * n + (i1 if c else i0)
            wt = wt * (f if c else 1 - f)
        wt = np.where(valid[idx], wt, 0.0)
        acc += wt[:, None] * values[idx]
        wsum += wt
    ok = wsum > 0
    return np.where(ok[:, None], acc / np.where(ok, wsum, 1.0)[:, None], 0.0), ok


def _angles(w):
    theta, phi = cartesian_to_spherical(w)
    return np.degrees(theta), np.mod(np.degrees(phi), 360.0)


def _unique(x):
    return np.unique(np.round(x, 9))


def resample(table, dims):
    """(values, valid) on a (nθh, nθd, nφd) half/difference grid of the bin centres, from a
    table of another pattern.

    ``regular`` and ``anisotropic`` tables are interpolated in their own angular grid
    (multilinear in θi, θo and φo - φi, or θi, φi, θo, φo; θ clamped at the outer samples,
    φ periodic; empty samples renormalised away as in the trilinear lookup). ``directions``
    (scattered) tables: the inverse-distance-squared mean of the :data:`NEIGHBOURS` nearest
    valid samples in bin units of (u, v, w), w periodic (``scipy.spatial.cKDTree``).
    """
    wi, wo = bin_centres(dims)
    above = both_above(wi, wo)
    if not table.valid.any():
        raise ParameterError("tabulated: the table has no valid samples to resample")
    if table.grid in ("regular", "anisotropic"):
        values, ok = _resample_angular(table, wi[above], wo[above])
    else:
        values, ok = _resample_scattered(table, wi[above], wo[above], dims)
    out = np.zeros((len(wi), table.channels))
    valid = np.zeros(len(wi), dtype=bool)
    out[above] = values
    valid[above] = ok
    return out, valid


def _resample_angular(table, wi, wo):
    t_i, p_i = _angles(table.wi)
    t_o, p_o = _angles(table.wo)
    th_i, th_o = _unique(t_i), _unique(t_o)
    q_ti, q_pi = _angles(wi)
    q_to, q_po = _angles(wo)
    if table.grid == "regular":
        ph = _unique(p_o)
        shape = (len(th_i), len(th_o), len(ph))
        axes = [_axis_of(q_ti, th_i), _axis_of(q_to, th_o),
                _axis_of(np.mod(q_po - q_pi, 360.0), ph, 360.0)]
    else:
        ph_i, ph_o = _unique(p_i), _unique(p_o)
        shape = (len(th_i), len(ph_i), len(th_o), len(ph_o))
        axes = [_axis_of(q_ti, th_i), _axis_of(q_pi, ph_i, 360.0), _axis_of(q_to, th_o),
                _axis_of(q_po, ph_o, 360.0)]
    if int(np.prod(shape)) != len(table):
        raise ParameterError(f"tabulated: a {table.grid} table of {len(table)} rows is not a "
                             f"full grid of {' x '.join(map(str, shape))} angles")
    return _multilinear(table.value, table.valid, shape, axes)


def _resample_scattered(table, wi, wo, dims):
    from scipy.spatial import cKDTree
    nh, nd, nf = dims
    ok = table.valid
    u, v, w, up = bin_coordinates(table.wi[ok], table.wo[ok])
    pts = np.column_stack([u[up] * nh, v[up] * nd, np.mod(w[up] * nf, nf)])
    vals = table.value[ok][up]
    if len(pts) == 0:
        raise ParameterError("tabulated: the table has no valid samples above the horizon")
    tree = cKDTree(pts, boxsize=[3.0 * nh, 3.0 * nd, float(nf)])
    cu, cv, cw, _ = bin_coordinates(wi, wo)
    centres = np.column_stack([cu * nh, cv * nd, np.mod(cw * nf, nf)])
    k = min(NEIGHBOURS, len(pts))
    dist, idx = tree.query(centres, k=k, workers=-1)
    if k == 1:
        dist, idx = dist[:, None], idx[:, None]
    wt = 1.0 / np.maximum(dist, 1e-9) ** 2
    values = np.einsum("nk,nkc->nc", wt, vals[idx]) / wt.sum(axis=1)[:, None]
    return values, np.ones(len(wi), dtype=bool)


# -- the model ----------------------------------------------------------------------------------
_CACHE = {}


def _grid_of_file(path):
    """(values, valid, dims, meta) of the table file ``path``, cached by path, size and mtime."""
    st = os.stat(path) if os.path.exists(path) else None
    key = (os.path.abspath(path), st and st.st_size, st and st.st_mtime_ns)
    if key not in _CACHE:
        table = read_table(path)
        if len(_CACHE) > 4:
            _CACHE.clear()
        _CACHE[key] = _grid_of_table(table, None)
    return _CACHE[key]


def _grid_of_table(table, dims):
    if table.grid == "merl" and (dims is None or tuple(dims) == tuple(table.dims)):
        values = np.ascontiguousarray(np.where(table.valid[:, None], table.value, 0.0))
        valid = np.ascontiguousarray(table.valid)
        dims = tuple(table.dims)
    else:
        dims = tuple(dims) if dims is not None else MERL_DIMS
        values, valid = resample(table, dims)
    values.setflags(write=False)
    valid.setflags(write=False)
    return values, valid, dims, dict(table.meta)


@register
class Tabulated(BRDF):
    r"""A measured BRDF, f_r looked up in a table of (θh, θd, φd) bins (Matusik et al. 2003).

    f_r(wi, wo) = T[bin(θh, θd, φd)] (nearest) or the trilinear interpolation between bin
    centres (see :mod:`brdfviz.brdf.tabulated`), Rusinkiewicz's (1998) half/difference angles.
    ``path`` is required: a MERL ``.binary`` file or one of our ``.csv`` or ``.npz`` tables.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> from brdfviz.gonio import Instrument, measure
    >>> table = measure(make_brdf("lambert", reflectance=0.5), Instrument(dims=(8, 8, 16)), seed=0)
    >>> m = Tabulated.from_table(table)
    >>> m.f([0.3, 0, 0.95393920141694566], [0, 0, 1.0]).round(6)
    array([0.159155, 0.159155, 0.159155])
    """

    name = "tabulated"
    PARAMS = (
        Param("path", None, "-", kind="path", doc="table file: MERL .binary, .csv or .npz"),
        Param("lookup", "trilinear", "-", kind="choice", choices=LOOKUPS,
              doc="nearest bin or trilinear between bin centres"),
    )

    def __init__(self, path=None, lookup="trilinear"):
        super().__init__(path=path, lookup=lookup)
        if self._params["path"] is None:
            raise ParameterError("tabulated: give path=FILE, a table (MERL .binary, .csv or "
                                 ".npz)")
        self._set(_grid_of_file(self._params["path"]))

    def _set(self, grid):
        self._values, self._valid, self._dims, self.meta = grid
        self._channels = self._values.shape[1]

    @classmethod
    def from_table(cls, table, lookup="trilinear", dims=None):
        """The model of a :class:`~brdfviz.gonio.Table` in memory (no file); ``dims`` resamples
        it onto another half/difference grid (see the module docstring)."""
        self = cls.__new__(cls)
        self._params = {"path": None,
                        "lookup": cls.PARAMS[1].validate(lookup, cls.name)}
        self._set(_grid_of_table(table, dims))
        return self

    @property
    def dims(self):
        """The grid resolution (nθh, nθd, nφd)."""
        return self._dims

    @property
    def grid(self):
        """(values (n, C), valid (n,)) of the bins in MERL order (read-only)."""
        return self._values, self._valid

    def replace(self, **changes):
        if "path" in changes and changes["path"] != self._params["path"]:
            return type(self)(**{**self._params, **changes})
        new = type(self).__new__(type(self))
        new._params = {**self._params,
                       **{k: p.validate(changes[k], self.name) for p in self.PARAMS
                          for k in [p.name] if k in changes}}
        unknown = set(changes) - {p.name for p in self.PARAMS}
        if unknown:
            raise ParameterError(f"tabulated: unknown parameter {sorted(unknown)[0]!r}; "
                                 f"parameters are path, lookup")
        new._set((self._values, self._valid, self._dims, self.meta))
        return new

    def __eq__(self, other):
        return (type(self) is type(other) and self._params == other._params
                and self._dims == other._dims and np.array_equal(self._values, other._values)
                and np.array_equal(self._valid, other._valid))

    def __hash__(self):
        return hash((type(self), self._params["path"], self._params["lookup"], self._dims))

    def _numpy(self, wi, wo, cosine):
        f = lookup_numpy(wi, wo, self._values, self._valid, self._dims,
                         self._params["lookup"] == "trilinear").astype(wi.dtype)
        return f * np.maximum(cos_theta(wi), 0)[:, None] if cosine else f

    # sampling: a piecewise-constant density over the table's bins (brdf.tabulated_sampling)
    def _table_density(self):
        d = self.__dict__.get("_density")
        if d is None:
            d = self.__dict__["_density"] = build(self)
        return d

    def _sample_raw(self, wi, u, backend):
        d = self._table_density()
        if backend == "numpy":
            return sample_numpy(d, wi, u)
        from ..kernels.sampling import table_sample
        wo, pdf = np.empty_like(wi), np.empty(len(wi))
        table_sample(wi, u, d, wo, pdf)
        return wo, pdf

    def _pdf_raw(self, wi, wo, backend):
        d = self._table_density()
        if backend == "numpy":
            return pdf_numpy(d, wi, wo)
        from ..kernels.sampling import table_pdf
        pdf = np.empty(len(wi))
        table_pdf(wi, wo, d, pdf)
        return pdf

    def _kernel(self, dtype):
        nh, nd, nf = self._dims
        return lookup_kernel, (self._values, self._valid, nh, nd, nf,
                               self._params["lookup"] == "trilinear")
