"""Directions, local frames and the Rusinkiewicz half/difference parameterization.

The one home of the vector helpers the rest of the package uses. The local shading frame has
the normal n = +z. Every function takes arrays whose last axis has length 3 (or angles of any
shape), broadcasts over the leading axes and computes in the input's floating dtype (float32
stays float32; integers become float64). Angles are radians.

Sums over the three components are written x + y + z in that order (:func:`dot`), the order
of the numba kernels' scalar code, so a numpy reference and its kernel round alike.

References
----------
Rusinkiewicz, S. (1998). A New Change of Variables for Efficient BRDF Representation. In
Rendering Techniques '98 (Proc. EGWR), 11-22.
Duff, T. et al. (2017). Building an Orthonormal Basis, Revisited. JCGT 6(1), 1-8.
Pharr, M., Jakob, W. & Humphreys, G. (2023). Physically Based Rendering, 4th ed., Sec. 3.3
(vectors), 3.8 (spherical geometry) and 9.1 (the BSDF's local frame).
"""

import numpy as np

from .errors import InputError

Z = np.array([0.0, 0.0, 1.0])

#: |v|² strictly inside these bounds: squaring the components neither underflows nor
#: overflows, so v/|v| needs no rescaling (per dtype)
_SAFE_SQUARES = {np.float64: (1e-280, 1e280), np.float32: (1e-30, 1e30)}


def _float(a):
    a = np.asarray(a)
    return a if a.dtype in (np.float32, np.float64) else a.astype(np.float64)


# -- the local frame: one-liners ----------------------------------------------------------

def cos_theta(w):
    """cos θ of directions in the local frame: their z component.

    Examples
    --------
    >>> cos_theta(np.array([[0.6, 0.0, 0.8], [1.0, 0.0, 0.0]])).tolist()
    [0.8, 0.0]
    """
    return np.asarray(w)[..., 2]


def both_above(wi, wo):
    """True where both directions lie strictly above the horizon (cos θ > 0 each).

    The test every BRDF applies before its formula: f_r is zero when either direction is at
    or below the horizon. Unlike the sign of cos θi cos θo it cannot underflow to a false 0.

    Examples
    --------
    >>> both_above([[0, 0, 1.0], [0, 0, 1.0]], [[1.0, 0, 1e-200], [1.0, 0, 0]]).tolist()
    [True, False]
    """
    return (cos_theta(wi) > 0) & (cos_theta(wo) > 0)


def same_hemisphere(wi, wo):
    """True where both directions lie on the same side of the surface (z of equal sign).

    Examples
    --------
    >>> same_hemisphere([0, 0, -1.0], [0.6, 0, -0.8]), same_hemisphere([0, 0, 1.0], [1.0, 0, 0])
    (np.True_, np.False_)
    """
    return cos_theta(wi) * cos_theta(wo) > 0


# -- vectors ------------------------------------------------------------------------------

def dot(a, b):
    """a·b over the last axis, summed (ax bx + ay by) + az bz (the kernels' order).

    Examples
    --------
    >>> dot([[1.0, 2.0, 3.0], [0.0, 1.0, 0.0]], [4.0, 5.0, 6.0]).tolist()
    [32.0, 5.0]
    """
    p = np.asarray(a) * np.asarray(b)     # the products in one pass, then two adds: faster
    out = p[..., 0] + p[..., 1]           # than np.einsum on (N, 3) rows (5x at 2^16 rows,
    out += p[..., 2]                      # 1.2x at 2^20), and in a fixed order
    return out


def cross(a, b):
    """a × b over the last axis (component arithmetic: faster than ``np.cross`` on rows).

    Examples
    --------
    >>> cross([1.0, 0.0, 0.0], [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).tolist()
    [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]
    """
    a, b = np.asarray(a), np.asarray(b)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _max_abs(v):
    """max(|x|, |y|, |z|) (column-wise: much faster than a reduction over the last axis)."""
    return np.maximum(np.maximum(np.abs(v[..., 0]), np.abs(v[..., 1])), np.abs(v[..., 2]))


def normalize(v, name="direction"):
    """Unit vectors along ``v``.

    v/|v|; a vector so short or so long that its squared length would underflow or overflow
    is first divided by its largest component, so every finite non-zero vector gets a unit
    result.

    Parameters
    ----------
    v : array_like, shape (..., 3)
    name : str, optional
        What ``v`` holds, for the error message.

    Returns
    -------
    numpy.ndarray, shape (..., 3)

    Raises
    ------
    InputError
        A vector of zero length, or a NaN or infinite component.

    Examples
    --------
    >>> normalize([3.0, 0.0, 4.0])
    array([0.6, 0. , 0.8])
    >>> normalize([[3e-300, 0.0, 4e-300]]).round(12).tolist()
    [[0.6, 0.0, 0.8]]
    """
    v = _float(v)
    with np.errstate(over="ignore"):                   # a huge vector: rescaled below
        l2 = dot(v, v)
    low, high = _SAFE_SQUARES[v.dtype.type]
    if np.all((l2 > low) & (l2 < high)):                 # fails for NaN: checked below
        return v / np.sqrt(l2)[..., None]
    if not np.all(np.isfinite(v)):
        raise InputError(f"{name} has a NaN or infinite component; give finite values")
    m = _max_abs(v)
    if np.any(m == 0):
        raise InputError(f"{name}: {int(np.sum(m == 0))} vector(s) of zero length; "
                         f"{name} must be non-zero")
    v = v / m[..., None]
    return v / np.sqrt(dot(v, v))[..., None]


def cos_sin(angle):
    """(cos, sin) of angles in radians, exactly 0 and ±1 at the multiples of π/2 within 8π.

    An angle given in degrees reaches these exactly (90°, 180°, ...), where floating point
    gives cos(π/2) = 6e-17 and sin(π) = 1.2e-16: θ = 90° would lie above the horizon and
    φ = 180° off the plane of φ = 0. An angle within a few ulps of k π/2 is taken as k π/2.

    Examples
    --------
    >>> [float(x) for x in cos_sin(np.radians(90.0))], [float(x) for x in cos_sin(np.pi)]
    ([0.0, 1.0], [-1.0, 0.0])
    """
    a = _float(angle)
    c, s = np.cos(a), np.sin(a)
    q = np.rint(a / (np.pi / 2))
    on = (np.abs(a - q * (np.pi / 2)) <= 4 * np.finfo(a.dtype).eps * np.abs(a)) & (np.abs(q) <= 16)
    if np.any(on):
        k = np.mod(q, 4).astype(np.int64)
        c = np.where(on, np.array([1, 0, -1, 0], a.dtype)[k], c)
        s = np.where(on, np.array([0, 1, 0, -1], a.dtype)[k], s)
    return c, s


def spherical_to_cartesian(theta, phi):
    """Unit vector from polar angle θ (from +z) and azimuth φ (from +x toward +y).

    Exact at the quadrant angles (:func:`cos_sin`): θ = π/2 is on the horizon (z = 0).

    Examples
    --------
    >>> spherical_to_cartesian(np.pi / 2, 0.0)
    array([1., 0., 0.])
    >>> spherical_to_cartesian(np.radians(30.0), np.pi)[1]
    np.float64(0.0)
    """
    theta, phi = np.broadcast_arrays(_float(theta), _float(phi))
    cos_t, sin_t = cos_sin(theta)
    cos_p, sin_p = cos_sin(phi)
    return np.stack([sin_t * cos_p, sin_t * sin_p, cos_t], axis=-1)


def cartesian_to_spherical(w):
    """(θ, φ) of unit vectors; φ in (-π, π], θ in [0, π].

    θ uses atan2 of the transverse length and z, which stays accurate near the poles where
    arccos(z) loses half its digits.

    Examples
    --------
    >>> [float(x) for x in cartesian_to_spherical([0.0, -1.0, 0.0])] == [np.pi / 2, -np.pi / 2]
    True
    """
    w = _float(w)
    rho = np.hypot(w[..., 0], w[..., 1])
    return np.arctan2(rho, w[..., 2]), np.arctan2(w[..., 1], w[..., 0])


def reflect(w, n=Z):
    """Mirror direction of ``w`` about ``n``: 2 (w·n) n - w (both pointing away from the surface).

    Examples
    --------
    >>> reflect([0.6, 0.0, 0.8]).tolist()
    [-0.6, 0.0, 0.8]
    """
    w = _float(w)
    n = np.asarray(n, dtype=w.dtype)
    return 2 * dot(w, n)[..., None] * n - w


def half_vector(wi, wo):
    """Unit half vector h = (wi + wo)/|wi + wo|.

    The sum is divided by its largest component before it is normalized, so two nearly
    opposite grazing directions, whose sum is shorter than the square root of the smallest
    float, still give a unit vector. Where wi = -wo there is no half vector; we return the
    normal, the limit of h for two directions that approach opposite grazing directions from
    above the surface (the only way wi = -wo can happen for a reflection).

    Examples
    --------
    >>> half_vector([0.6, 0.0, 0.8], [-0.6, 0.0, 0.8]).tolist()
    [0.0, 0.0, 1.0]
    >>> half_vector([1.0, 1e-170, 0.0], [-1.0, 0.0, 1e-170]).round(12).tolist()
    [0.0, 0.707106781187, 0.707106781187]
    """
    s = _float(wi) + _float(wo)
    m = _max_abs(s)
    ok = m > 0
    s = np.where(ok[..., None], s / np.where(ok, m, 1)[..., None], Z.astype(s.dtype))
    return s / np.sqrt(dot(s, s))[..., None]


# -- frames -------------------------------------------------------------------------------

def frame(n, tangent=None):
    """Orthonormal tangents (s, t) with s × t = n for unit normals ``n``.

    Without ``tangent``: the frame of Duff et al. (2017), Listing 3, continuous everywhere
    but at n = -z and free of square roots. With ``tangent`` (anisotropic materials): s is
    the tangent projected onto the tangent plane and normalized, t = n × s; where that
    projection is (nearly) zero, |g| <= 1e-12 |tangent|, Duff's frame again.

    Parameters
    ----------
    n : array_like, shape (..., 3)
        Unit normals.
    tangent : array_like, shape (..., 3), optional
        A preferred first tangent per normal (need not be unit or perpendicular).

    Returns
    -------
    s, t : numpy.ndarray, shape (..., 3)

    Examples
    --------
    >>> s, t = frame([0.0, 0.0, 1.0])
    >>> (s + 0.0).tolist(), (t + 0.0).tolist()
    ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    >>> s, t = frame([[0.0, 0.0, 1.0]], tangent=[[1.0, 1.0, 5.0]])
    >>> (s * np.sqrt(2)).round(12).tolist(), (t * np.sqrt(2)).round(12).tolist()
    ([[1.0, 1.0, 0.0]], [[-1.0, 1.0, 0.0]])
    """
    n = _float(n)
    if tangent is not None:
        return _frame_along(n, _float(tangent))
    x, y, z = n[..., 0], n[..., 1], n[..., 2]
    sign = np.where(z >= 0, 1.0, -1.0).astype(n.dtype)
    a = -1 / (sign + z)
    b = x * y * a
    s = np.stack([1 + sign * x * x * a, sign * b, -sign * x], axis=-1)
    t = np.stack([b, sign + y * y * a, -y], axis=-1)
    return s, t


def _frame_along(n, tangent):
    """:func:`frame` with a preferred tangent (see there)."""
    g = tangent - dot(tangent, n)[..., None] * n
    l2 = dot(g, g)
    ok = l2 > 1e-24 * dot(tangent, tangent)              # |g| > 1e-12 |tangent|
    s = g / np.sqrt(np.where(ok, l2, 1))[..., None]
    t = cross(n, s)
    if not ok.all():
        bad = ~ok
        s[bad], t[bad] = frame(np.broadcast_to(n, s.shape)[bad])
    return s, t


def to_local(v, s, t, n):
    """World vectors ``v`` in the frame (s, t, n): (v·s, v·t, v·n).

    One vector for all rows (a single (3,) vector, or one broadcast along the leading axes,
    such as a directional light's wi) is three matrix-vector products.

    Examples
    --------
    >>> n = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    >>> s, t = frame(n)
    >>> (to_local([0.0, 0.0, 1.0], s, t, n) + 0.0).tolist()
    [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]]
    """
    v, n = _float(v), _float(n)
    out = np.empty(np.broadcast_shapes(v.shape, n.shape), dtype=np.result_type(v, n))
    if v.ndim == 1 or not any(v.strides[:-1]):
        w = np.ascontiguousarray(v[(0,) * (v.ndim - 1)])
        out[..., 0], out[..., 1], out[..., 2] = s @ w, t @ w, n @ w
        return out
    out[..., 0] = dot(v, s)
    out[..., 1] = dot(v, t)
    out[..., 2] = dot(v, n)
    return out


def from_local(v, s, t, n):
    """Inverse of :func:`to_local`: v_x s + v_y t + v_z n.

    Examples
    --------
    >>> n = np.array([1.0, 0.0, 0.0])
    >>> s, t = frame(n)
    >>> (from_local([0.0, 0.0, 1.0], s, t, n) + 0.0).tolist()
    [1.0, 0.0, 0.0]
    """
    v = _float(v)
    return v[..., :1] * s + v[..., 1:2] * t + v[..., 2:3] * np.asarray(n, dtype=v.dtype)


# -- the half/difference parameterization -------------------------------------------------

def _rotate_z(w, angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * w[..., 0] - s * w[..., 1], s * w[..., 0] + c * w[..., 1], w[..., 2]], axis=-1)


def _rotate_y(w, angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * w[..., 0] + s * w[..., 2], w[..., 1], -s * w[..., 0] + c * w[..., 2]], axis=-1)


def to_half_diff(wi, wo):
    """Rusinkiewicz (1998) coordinates (θh, φh, θd, φd) of direction pairs.

    h = :func:`half_vector`, and the difference vector is wi in the frame where h is the
    pole: d = rot_y(-θh) rot_z(-φh) wi (Rusinkiewicz 1998, Sec. 3). The rotations take their
    sines and cosines from h itself (sin θh = |h_xy|, cos φh = h_x/|h_xy|, ...), so no angle
    is taken to a sine and back; where h is the normal, φh = 0. θh in [0, π], θd in [0, π],
    φh and φd in (-π, π].

    Examples
    --------
    >>> wi = spherical_to_cartesian(0.3, 0.1); wo = spherical_to_cartesian(0.5, 2.0)
    >>> np.allclose(np.concatenate(from_half_diff(*to_half_diff(wi, wo))), np.concatenate([wi, wo]))
    True
    >>> [round(float(x), 12) for x in to_half_diff([0.6, 0.0, 0.8], [-0.6, 0.0, 0.8])]
    [0.0, 0.0, 0.643501108793, 0.0]
    """
    wi, wo = _float(wi), _float(wo)
    h = half_vector(wi, wo)
    hx, hy, hz = h[..., 0], h[..., 1], h[..., 2]
    sin_h = np.sqrt(hx * hx + hy * hy)                              # sin θh
    off_pole = sin_h > 0
    cos_p = np.where(off_pole, hx / np.where(off_pole, sin_h, 1), 1.0)   # cos φh
    sin_p = np.where(off_pole, hy / np.where(off_pole, sin_h, 1), 0.0)   # sin φh
    x = cos_p * wi[..., 0] + sin_p * wi[..., 1]                     # rot_z(-φh) wi
    y = cos_p * wi[..., 1] - sin_p * wi[..., 0]
    dx = hz * x - sin_h * wi[..., 2]                                # rot_y(-θh)
    dz = sin_h * x + hz * wi[..., 2]
    # φh = 0 wherever the rotation took h as the pole, also where |h_xy|² underflows to 0
    # while h_x or h_y does not (atan2 of those would turn d by φh, undoing nothing)
    return (np.arctan2(sin_h, hz), np.where(off_pole, np.arctan2(hy, hx), 0.0),
            np.arctan2(np.sqrt(dx * dx + y * y), dz), np.arctan2(y, dx))


def from_half_diff(theta_h, phi_h, theta_d, phi_d):
    """Inverse of :func:`to_half_diff`: the directions (wi, wo).

    Examples
    --------
    >>> wi, wo = from_half_diff(0.0, 0.0, 0.5, 0.0)
    >>> bool(np.allclose(wi, spherical_to_cartesian(0.5, 0.0))), bool(np.allclose(wo, reflect(wi)))
    (True, True)
    """
    h = spherical_to_cartesian(theta_h, phi_h)
    d = spherical_to_cartesian(theta_d, phi_d)
    theta_h, phi_h = np.broadcast_arrays(_float(theta_h), _float(phi_h))
    wi = _rotate_z(_rotate_y(d, theta_h), phi_h)
    return wi, reflect(wi, h)
