"""The grids of tables: the Rusinkiewicz half/difference grid of MERL tables, at any resolution
(nθh, nθd, nφd), and the angular grids of the emulated gonioreflectometer.

Bin i of θh covers θh/(π/2) in [(i/nθh)², ((i+1)/nθh)²) (a square-root mapping that puts more
bins near the specular peak); bins of θd and φd are uniform over [0, π/2) and [0, π) (φd and
φd + π are the same by reciprocity). A bin's direction pair is its centre in index space:
θh = ((i + 0.5)/nθh)² π/2, θd = (j + 0.5)/nθd · π/2, φd = (k + 0.5)/nφd · π, with φh = 0. Bins
are in file order, index = φd + nφd·(θd + nθd·θh).

The angular grids (``regular``, ``anisotropic``) have steps (Δθ, Δφ) in degrees: θi and θo
at the centres of the steps over [0°, 90°) (so never grazing, never at the pole's singular
azimuth), φo = 0, Δφ, ... below 360°, and φi = 0 (``regular``, isotropic materials) or stepped
as φo (``anisotropic``). Rows are θi slowest, then φi (anisotropic), θo, φo.

References
----------
Matusik, W., Pfister, H., Brand, M. & McMillan, L. (2003). A Data-Driven Reflectance Model.
ACM Trans. Graph. 22(3), 759-769.
Rusinkiewicz, S. (1998). A New Change of Variables for Efficient BRDF Representation. EGWR.

Examples
--------
>>> wi, wo = bin_centres((2, 2, 4))
>>> wi.shape, bool(np.allclose(np.linalg.norm(wo, axis=1), 1))
((16, 3), True)
"""

import functools
import math

import numpy as np

from ..geometry import spherical_to_cartesian

#: the half/difference grid of a MERL ``.binary`` file: nθh, nθd, nφd
MERL_DIMS = (90, 90, 180)


def centre_angles(dims, start=0, stop=None):
    """(θh, θd, φd) of the centres of bins ``start``..``stop`` of a (nθh, nθd, nφd) grid, in
    file order (index = φd + nφd·(θd + nθd·θh)); see the module docstring."""
    nh, nd, nf = dims
    stop = nh * nd * nf if stop is None else stop
    idx = np.arange(start, stop)
    i, rest = np.divmod(idx, nd * nf)
    j, k = np.divmod(rest, nf)
    theta_h = ((i + 0.5) / nh) ** 2 * (np.pi / 2)
    return theta_h, (j + 0.5) / nd * (np.pi / 2), (k + 0.5) / nf * np.pi


def bin_centres(dims=MERL_DIMS, start=0, stop=None):
    """(wi, wo), each (n, 3): the directions of the centres of bins ``start``..``stop``.

    The directions :func:`brdfviz.geometry.from_half_diff` gives the angles of
    :func:`centre_angles` (with φh = 0): wi = rot_y(θh) d and wo its mirror about
    h = (sin θh, 0, cos θh), computed from sines and cosines per axis broadcast over the rows
    of θh the range touches (~10x faster than the general transform).
    """
    nh, nd, nf = dims
    row = nd * nf
    stop = nh * row if stop is None else stop
    i0, i1 = start // row, -(-stop // row)
    theta_h = ((np.arange(i0, i1) + 0.5) / nh) ** 2 * (np.pi / 2)
    theta_d = (np.arange(nd) + 0.5) / nd * (np.pi / 2)
    phi_d = (np.arange(nf) + 0.5) / nf * np.pi
    sh, ch = np.sin(theta_h)[:, None, None], np.cos(theta_h)[:, None, None]
    sd = np.sin(theta_d)[None, :, None]
    cd = np.cos(theta_d)[None, :, None]
    dx, dy = sd * np.cos(phi_d)[None, None, :], sd * np.sin(phi_d)[None, None, :]
    shape = (i1 - i0, nd, nf)
    wi = np.empty(shape + (3,))
    wi[..., 0] = ch * dx + sh * cd
    wi[..., 1] = dy
    wi[..., 2] = -sh * dx + ch * cd
    hw = 2 * (wi[..., 0] * sh + wi[..., 2] * ch)
    wo = np.empty_like(wi)
    wo[..., 0] = hw * sh - wi[..., 0]
    wo[..., 1] = -wi[..., 1]
    wo[..., 2] = hw * ch - wi[..., 2]
    lo, hi = start - i0 * row, stop - i0 * row
    return wi.reshape(-1, 3)[lo:hi], wo.reshape(-1, 3)[lo:hi]


@functools.lru_cache(maxsize=4)
def grid_directions(dims=MERL_DIMS):
    """:func:`bin_centres` of the whole grid, computed once per resolution (read-only)."""
    wi, wo = bin_centres(tuple(dims))
    for a in (wi, wo):
        a.setflags(write=False)
    return wi, wo


# -- angular grids ------------------------------------------------------------------------------
ANGULAR_GRIDS = ("regular", "anisotropic")


def angular_axes(steps):
    """(θ, φ) in radians of the angular grid of steps (Δθ, Δφ) degrees (module docstring)."""
    step_theta, step_phi = steps
    nt = max(1, int(math.floor(90.0 / step_theta + 1e-9)))
    nf = max(1, int(math.ceil(360.0 / step_phi - 1e-9)))
    return (np.radians((np.arange(nt) + 0.5) * step_theta),
            np.radians(np.arange(nf) * step_phi))


def angular_size(grid, steps):
    """The number of rows of the ``"regular"`` or ``"anisotropic"`` grid of ``steps``."""
    nt, nf = (len(a) for a in angular_axes(steps))
    return nt * nt * nf * (nf if grid == "anisotropic" else 1)


def angular_directions(grid, steps, start=0, stop=None):
    """(wi, wo), each (n, 3): rows ``start``..``stop`` of the ``"regular"`` or
    ``"anisotropic"`` grid of ``steps`` (Δθ, Δφ) degrees, in the module docstring's order.

    Examples
    --------
    >>> wi, wo = angular_directions("regular", (45, 90))
    >>> wi.shape, np.degrees(np.arccos(wo[:4, 2])).round(6).tolist()
    ((16, 3), [22.5, 22.5, 22.5, 22.5])
    """
    th, ph = angular_axes(steps)
    stop = angular_size(grid, steps) if stop is None else stop
    idx = np.arange(start, stop)
    nt, nf = len(th), len(ph)
    idx, k_po = np.divmod(idx, nf)
    idx, k_to = np.divmod(idx, nt)
    if grid == "anisotropic":
        idx, k_pi = np.divmod(idx, nf)
        phi_i = ph[k_pi]
    else:
        phi_i = np.zeros(len(idx))
    return spherical_to_cartesian(th[idx], phi_i), spherical_to_cartesian(th[k_to], ph[k_po])
