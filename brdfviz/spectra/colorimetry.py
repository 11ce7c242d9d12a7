"""Colorimetry through colour-science: the 1 nm grid, CIE 1931 XYZ, linear and encoded sRGB, CIEDE2000.

The normalization is the one of :mod:`brdfviz.spectra`: a spectrum equal to 1 everywhere has
Y = 1.
"""

import functools
import math
import numbers

import numpy as np

from ..errors import InputError, ParameterError

LO_NM, HI_NM = 380.0, 780.0


#: The 1 nm reference grid, 380 ... 780 nm (401 samples).
WAVELENGTHS_NM = np.arange(380, 781, dtype=np.float64)
WAVELENGTHS_NM.setflags(write=False)


#: Most bands a :class:`Bands` may have (one per sample of the 1 nm grid).
MAX_BANDS = WAVELENGTHS_NM.size


#: The observer of every XYZ here.
OBSERVER = "CIE 1931 2 Degree Standard Observer"


@functools.lru_cache(maxsize=None)
def import_colour():
    """colour-science, imported on first use (~1.2 s) so that ``import brdfviz`` stays fast.

    Importing colour 0.4 sets numpy's ``legacy="1.13"`` print options for the whole process;
    they are put back, so arrays print the same before and after.
    """
    options = np.get_printoptions()
    import colour
    np.set_printoptions(**options)
    return colour


def cie():
    """colour-science and the fixed data: the 1 nm shape, the CMFs on it, the constant 1."""
    colour = import_colour()

    shape = colour.SpectralShape(LO_NM, HI_NM, 1)
    cmfs = colour.MSDS_CMFS[OBSERVER].copy().trim(shape)
    if cmfs.shape != shape:  # the CIE 1931 table is 1 nm from 360 to 830 nm
        cmfs = cmfs.align(shape)
    return colour, shape, cmfs, colour.sd_ones(shape)


@functools.lru_cache(maxsize=None)
def _srgb():
    """colour-science's sRGB colourspace with both matrices derived from its primaries and
    D65 white point (``normalised_primary_matrix``), so they are exact inverses and linear
    (1, 1, 1) is the D65 white (0.3127, 0.3290) with Y = 1."""
    colour = cie()[0]
    cs = colour.RGB_COLOURSPACES["sRGB"].copy()
    cs.use_derived_transformation_matrices(True)
    return cs


def xyz_integrate(values):
    """(..., 401) samples on the 1 nm grid -> (..., 3) XYZ, constant 1 -> Y = 1 (colour)."""
    colour, shape, cmfs, ones = cie()
    xyz = colour.sd_to_XYZ(values, cmfs=cmfs, illuminant=ones, method="Integration", shape=shape)
    return np.asarray(xyz, dtype=np.float64) / 100.0


def finite_array(x, name, last=None):
    """x as a float64 array with a last axis of length ``last``; NaN/inf -> InputError."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numeric, got {type(x).__name__}") from None
    if last is not None and (a.ndim == 0 or a.shape[-1] != last):
        raise InputError(f"{name} must have a last axis of length {last}, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise InputError(f"{name}: a value is NaN or infinite; values must be finite")
    return a


def samples_1nm(sd, name="spectrum"):
    """A spectral distribution (any shape) or (..., 401) samples -> (..., 401) float64."""
    colour = cie()[0]
    if isinstance(sd, colour.SpectralDistribution):
        shape = cie()[1]
        if sd.shape != shape:
            sd = sd.copy().align(shape)
        return finite_array(sd.values, name)
    return finite_array(sd, f"{name} (samples at 380, 381, ..., 780 nm)", last=MAX_BANDS)


def sd_to_xyz_1nm(radiance_sd):
    r"""CIE 1931 XYZ of a spectrum at 1 nm: the reference every approximation is held to.

    Parameters
    ----------
    radiance_sd : colour.SpectralDistribution or array_like, shape (..., 401)
        A spectrum (aligned to 380-780 nm at 1 nm by colour-science), or samples at
        380, 381, ..., 780 nm broadcasting over leading axes.

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        colour-science's ``sd_to_XYZ(..., method="Integration")`` over the 401 samples
        with the constant spectrum 1 as illuminant, divided by 100:
        :math:`X = \sum L \bar x / \sum \bar y` etc., so a spectrum equal to 1 has Y = 1.

    Raises
    ------
    InputError
        Non-finite samples, or a last axis other than 401.

    References
    ----------
    CIE 15:2004, Sec. 7.1 (1 nm summation); colour-science ``colour.sd_to_XYZ``.

    Examples
    --------
    >>> from brdfviz.spectra import light_spectrum
    >>> xyz = sd_to_xyz_1nm(light_spectrum("D65"))
    >>> (xyz / xyz.sum()).round(4).tolist()[:2]
    [0.3127, 0.3291]
    """
    v = samples_1nm(radiance_sd)
    return xyz_integrate(v).reshape(v.shape[:-1] + (3,))


def xyz_to_linear_srgb(xyz):
    """Linear sRGB (IEC 61966-2-1 primaries, D65 white) of CIE XYZ (Y = 1 is diffuse white).

    Parameters
    ----------
    xyz : array_like, shape (..., 3)

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        ``colour.XYZ_to_RGB(xyz, sRGB, apply_cctf_encoding=False)`` - what
        ``colour.XYZ_to_sRGB(xyz, apply_cctf_encoding=False)`` does (D65 in and out: no
        chromatic adaptation) - but with colour-science's sRGB colourspace set to use the
        matrices it derives from the sRGB primaries and white point
        (``use_derived_transformation_matrices``) instead of the 4-digit matrices printed in
        IEC 61966-2-1, which are not exact inverses (their product is off the identity by
        up to 3.5e-5). So this and :func:`linear_srgb_to_xyz` round-trip to ~1e-16 and
        (1, 1, 1) is exactly the D65 white. The two matrix pairs differ by < 2e-4.
        Values outside [0, 1] are kept (out of gamut or over white).

    References
    ----------
    IEC 61966-2-1:1999; colour-science ``colour.XYZ_to_RGB``, ``colour.XYZ_to_sRGB``,
    ``colour.normalised_primary_matrix``.

    Examples
    --------
    >>> xyz_to_linear_srgb([0.9505, 1.0, 1.089]).round(3).tolist()
    [1.0, 1.0, 1.0]
    """
    colour = cie()[0]
    a = finite_array(xyz, "xyz", last=3)
    return np.asarray(colour.XYZ_to_RGB(a, _srgb(), apply_cctf_encoding=False),
                      dtype=np.float64)


def linear_srgb_to_xyz(rgb):
    """CIE XYZ of linear sRGB; the inverse of :func:`xyz_to_linear_srgb`.

    Parameters
    ----------
    rgb : array_like, shape (..., 3)

    Returns
    -------
    numpy.ndarray, shape (..., 3), float64
        ``colour.RGB_to_XYZ(rgb, sRGB, apply_cctf_decoding=False)`` with the derived
        matrix (see :func:`xyz_to_linear_srgb`).

    References
    ----------
    IEC 61966-2-1:1999; colour-science ``colour.RGB_to_XYZ``, ``colour.sRGB_to_XYZ``.

    Examples
    --------
    >>> linear_srgb_to_xyz([1.0, 1.0, 1.0]).round(4).tolist()
    [0.9505, 1.0, 1.0891]
    """
    colour = cie()[0]
    a = finite_array(rgb, "rgb", last=3)
    return np.asarray(colour.RGB_to_XYZ(a, _srgb(), apply_cctf_decoding=False),
                      dtype=np.float64)


def encode_srgb8(linear_rgb, exposure=0.0):
    """8-bit sRGB of linear sRGB: ×2**exposure, clip to [0, 1], sRGB OETF, round.

    Parameters
    ----------
    linear_rgb : array_like
        Linear sRGB values of any shape (e.g. (H, W, 3)). +inf clips to 1 and -inf to 0.
    exposure : float, optional
        Exposure in stops: values are multiplied by ``2 ** exposure`` first.

    Returns
    -------
    numpy.ndarray, uint8, same shape
        ``round(255 * colour.cctf_encoding(clip(2**exposure * rgb, 0, 1), function="sRGB"))``,
        with the transfer function computed by :func:`srgb_transfer` (colour-science's
        arithmetic, bit for bit) so that writing a PNG does not import colour-science.

    Raises
    ------
    InputError
        A NaN value.
    ParameterError
        A non-finite exposure.

    References
    ----------
    IEC 61966-2-1:1999, Sec. 5.2 (the sRGB transfer function); colour-science
    ``colour.cctf_encoding``.

    Examples
    --------
    >>> encode_srgb8([0.0, 0.5, 1.0, 2.0]).tolist()
    [0, 188, 255, 255]
    >>> encode_srgb8([0.25], exposure=1).tolist()
    [188]
    """
    if isinstance(exposure, bool) or not isinstance(exposure, numbers.Real) \
            or not math.isfinite(exposure):
        raise ParameterError(f"exposure={exposure!r} is not a finite number (stops)")
    try:
        a = np.asarray(linear_rgb, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"linear_rgb must be numeric, got {type(linear_rgb).__name__}") from None
    if np.isnan(a).any():
        raise InputError("linear_rgb has a NaN value; values must be numbers")
    a = np.clip(a * 2.0 ** float(exposure), 0.0, 1.0)
    return np.rint(srgb_transfer(a) * 255.0).astype(np.uint8)


#: Linear values at or below this are encoded by the linear segment (IEC 61966-2-1, Sec. 5.2).
SRGB_LINEAR_BELOW = 0.0031308


def srgb_transfer(linear):
    r"""The sRGB transfer function (linear to encoded) of linear values in [0, 1], float64.

    .. math:: V = 12.92 L \ (L \le 0.0031308), \quad V = 1.055 L^{1/2.4} - 0.055 \ \text{else}

    The stand-in for colour-science's ``colour.cctf_encoding(L, function="sRGB")``
    (``eotf_inverse_sRGB``) on the path that writes PNG files: it is the same numpy arithmetic
    in the same order, so the values are equal bit for bit (the tests hold them equal over
    millions of values and every float32 step near the 8-bit rounding thresholds), but it
    spares a command that only writes a picture the import of colour-science (about 1 s: it
    imports matplotlib's pyplot). colour-science stays the reference and does every other
    colour computation.

    Parameters
    ----------
    linear : numpy.ndarray
        float64 values in [0, 1] (clipped by the caller: :func:`encode_srgb8`).

    Returns
    -------
    numpy.ndarray, float64, same shape
        Encoded values in [0, 1].

    References
    ----------
    IEC 61966-2-1:1999, Sec. 5.2; colour-science ``colour.models.eotf_inverse_sRGB``.

    Examples
    --------
    >>> srgb_transfer(np.array([0.0, 0.0031308, 0.18, 1.0])).round(6).tolist()
    [0.0, 0.04045, 0.461356, 1.0]
    """
    return np.where(linear <= SRGB_LINEAR_BELOW, linear * 12.92,
                    1.055 * linear ** (1 / 2.4) - 0.055)


def delta_e_2000(xyz_a, xyz_b, white=None):
    """CIEDE2000 colour difference of two XYZ colours, through CIELAB.

    Parameters
    ----------
    xyz_a, xyz_b : array_like, shape (..., 3)
        CIE XYZ (Y = 1 is diffuse white), broadcasting over leading axes.
    white : array_like, shape (..., 3), optional
        XYZ of the reference white for CIELAB (its Y sets the lightness scale). Default: the
        CIE D65 chromaticity of colour-science (0.3127, 0.3290) with Y = 1.

    Returns
    -------
    numpy.ndarray, shape (...), float64
        ``colour.delta_E(colour.XYZ_to_Lab(a, w), colour.XYZ_to_Lab(b, w), method="CIE 2000")``
        with w the white as CIE xyY.

    References
    ----------
    CIE 15:2004, Sec. 8.2.1 (CIELAB); CIE 142-2001 and Sharma, Wu & Dalal (2005) (CIEDE2000);
    colour-science ``colour.XYZ_to_Lab``, ``colour.delta_E``.

    Examples
    --------
    >>> white = linear_srgb_to_xyz([1.0, 1.0, 1.0])
    >>> float(delta_e_2000(white, white))
    0.0
    >>> round(float(delta_e_2000(white, 0.5 * white)), 2)
    15.28
    """
    colour = cie()[0]
    a = finite_array(xyz_a, "xyz_a", last=3)
    b = finite_array(xyz_b, "xyz_b", last=3)
    if white is None:
        illuminant = colour.CCS_ILLUMINANTS[OBSERVER]["D65"]
    else:
        w = finite_array(white, "white", last=3)
        if not (w[..., 1] > 0).all():
            raise InputError("white must have Y > 0")
        illuminant = colour.XYZ_to_xyY(w)
    lab_a = colour.XYZ_to_Lab(a, illuminant)
    lab_b = colour.XYZ_to_Lab(b, illuminant)
    return np.asarray(colour.delta_E(lab_a, lab_b, method="CIE 2000"), dtype=np.float64)
