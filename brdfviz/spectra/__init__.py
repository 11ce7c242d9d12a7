r"""RGB and spectral colour: light and reflectance spectra, wavelength bands, XYZ, sRGB, ΔE2000.

A BRDF's colour parameters hold one value per channel (:attr:`brdfviz.brdf.base.BRDF.channels`):
3 in RGB mode, or ``n`` in spectral mode, one per wavelength band of a :class:`Bands`. This module
turns spectra into those channel values and rendered channels back into colour. **All
colorimetry goes through colour-science** (``colour``): spectral data, interpolation, the CIE
1931 2° colour-matching functions (CMFs), illuminants, Planck's law, XYZ <-> sRGB, the sRGB
transfer function, chromatic adaptation, CIELAB and CIEDE2000. What is written here is the
bookkeeping: which grid, which bands, which normalization.

The reference grid
------------------
Every spectrum is brought to the 1 nm grid 380, 381, ..., 780 nm (401 samples,
:data:`WAVELENGTHS_NM`) with ``SpectralDistribution.align``, i.e. with the interpolator the data
carries (colour-science: linear for the CIE illuminants, as CIE 15:2004 recommends for the D
series; Sprague (1880) for the 5 nm ColorChecker data, as CIE 167:2005 recommends; linear for a
CSV file) and constant extrapolation. 380-780 nm is the range of the CIE 15:2004 illuminant
tables for the fluorescent lamps and of the ColorChecker data; the CMFs there hold all but
~0.01 % of the luminance of an equal-energy spectrum.

Normalization (one, used everywhere)
------------------------------------
Tristimulus values are integrated on that grid by colour-science's ``"Integration"`` method
(a sum over the 1 nm samples times Δλ = 1 nm) with the constant spectrum 1 as the
"illuminant", and divided by 100, so that

.. math:: X = \frac{\sum_\lambda L(\lambda)\,\bar x(\lambda)}{\sum_\lambda \bar y(\lambda)},
          \quad Y = \frac{\sum_\lambda L(\lambda)\,\bar y(\lambda)}{\sum_\lambda \bar y(\lambda)},
          \quad Z = \ldots

(:func:`sd_to_xyz_1nm`): a spectrum equal to 1 everywhere has Y = 1. Light spectra
(:func:`light_spectrum`) are scaled to Y = 1 in this sense, so a scene's scalar irradiance or
intensity multiplies a spectrum of unit luminance, and a white (ρ = 1) Lambertian surface
facing a light of irradiance E = π reflects radiance of Y = 1: the diffuse white of XYZ, Lab
and sRGB.

Bands
-----
:class:`Bands` splits [lo, hi] (default [380, 780] nm) into ``n`` equal bands. The 1 nm sample
at λ stands for the interval [λ - ½, λ + ½] nm; a band's weight on a sample is the length of
their overlap, the outer edges at 380 and 780 nm taking in the half nanometre beyond them, so
that the weights of every sample add up to 1 over the bands. Then

* :func:`band_values` is the weighted mean of a spectrum in each band (a constant stays that
  constant), and
* :func:`bands_to_xyz` weights band j by the band-integrated CMFs, computed by colour-science
  as the XYZ (above normalization) of the band's weight function, so ``bands_to_xyz`` of
  all ones is exactly the 1 nm XYZ of the constant 1: Y = 1.

An N-band render multiplies band means (ρ_j E_j), which is exact for a constant spectrum and
approximate otherwise; :func:`spectral_errors` measures by how much.

RGB mode
--------
Three channels that are linear sRGB (IEC 61966-2-1 primaries and D65 white).
:func:`rgb_of_reflectance` and :func:`rgb_of_light` give the triples a spectral material or
light stands for; :func:`encode_srgb8` writes images. Its transfer function
(:func:`~brdfviz.spectra.colorimetry.srgb_transfer`) repeats colour-science's arithmetic bit
for bit, so that writing a PNG does not import colour-science; the tests hold the two equal.

References
----------
CIE 15:2004. *Colorimetry*, 3rd ed. Commission Internationale de l'Éclairage, Vienna.
ISBN 978-3-901906-33-6 (Sec. 7.1: tristimulus values as sums over 1 nm or 5 nm data;
Sec. 7.2.1.1: linear interpolation of illuminant D; Sec. 8.2.1: CIELAB; Appendix E:
Planck's law with c2 = 1.4388e-2 m K).
CIE 167:2005. *Recommended Practice for Tabulating Spectral Data for Use in Colour
Computations* (Sprague interpolation of 5 nm data).
IEC 61966-2-1:1999. *Multimedia systems and equipment - Colour measurement and
management - Part 2-1: Default RGB colour space - sRGB*.
CIE 142-2001. *Improvement to Industrial Colour-Difference Evaluation* (CIEDE2000); Sharma, G.,
Wu, W. & Dalal, E. N. (2005). The CIEDE2000 color-difference formula: implementation notes,
supplementary test data, and mathematical observations. *Color Res. Appl.* 30(1), 21-30.
Ohta, N. (1997). *The basis of color reproduction engineering*. Corona-sha, Japan
(the "ColorChecker N Ohta" reflectances).
Mansencal, T., Mauderer, M., Parsons, M. et al. *Colour* (colour-science), version 0.4.7.
Zenodo, doi:10.5281/zenodo.3757045. https://www.colour-science.org

The package: :mod:`~brdfviz.spectra.colorimetry` (the 1 nm grid, XYZ, sRGB, ΔE2000),
:mod:`~brdfviz.spectra.bands` (:class:`Bands`), :mod:`~brdfviz.spectra.sources` (light and
reflectance spectra) and :mod:`~brdfviz.spectra.recovery` (RGB to spectra); the names below
are theirs, gathered here.

Examples
--------
>>> from brdfviz.spectra import Bands, light_spectrum, band_values, bands_to_xyz
>>> bands = Bands.from_n(16)
>>> d65 = light_spectrum({"illuminant": "D65"})
>>> xyz = bands_to_xyz(band_values(d65, bands), bands)
>>> [round(float(v), 3) for v in xyz / xyz.sum()][:2]     # the D65 chromaticity (x, y)
[0.313, 0.329]
"""

from .bands import Bands, band_values, bands_to_xyz
from .colorimetry import (
                          MAX_BANDS,
                          OBSERVER,
                          WAVELENGTHS_NM,
                          delta_e_2000,
                          encode_srgb8,
                          import_colour,
                          linear_srgb_to_xyz,
                          sd_to_xyz_1nm,
                          xyz_to_linear_srgb,
)
from .recovery import rgb_to_bands
from .sources import (
                          COLORCHECKER,
                          TEMPERATURE_RANGE_K,
                          illuminant_names,
                          light_spectrum,
                          patch_names,
                          reflectance_spectrum,
                          rgb_of_light,
                          rgb_of_reflectance,
)

__all__ = [
    "WAVELENGTHS_NM", "MAX_BANDS", "TEMPERATURE_RANGE_K", "OBSERVER", "COLORCHECKER",
    "Bands", "light_spectrum", "reflectance_spectrum", "illuminant_names", "patch_names",
    "band_values", "bands_to_xyz", "sd_to_xyz_1nm", "xyz_to_linear_srgb",
    "linear_srgb_to_xyz", "encode_srgb8", "delta_e_2000", "rgb_of_reflectance",
    "rgb_of_light", "rgb_to_bands", "import_colour",
]
