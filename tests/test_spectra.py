"""brdfviz.spectra: bands, light and reflectance spectra, XYZ, sRGB and ΔE2000 (colour-science)."""

import subprocess
import sys

import numpy as np
import pytest

from brdfviz.spectra import import_colour  # noqa: E402

colour = import_colour()  # keeps numpy print options as they were

from brdfviz.errors import InputError, ParameterError  # noqa: E402
from brdfviz.spectra import (  # noqa: E402
    MAX_BANDS, WAVELENGTHS_NM, Bands, band_values, bands_to_xyz, delta_e_2000, encode_srgb8,
    illuminant_names, light_spectrum, linear_srgb_to_xyz, patch_names, reflectance_spectrum,
    rgb_of_light, rgb_of_reflectance, sd_to_xyz_1nm, xyz_to_linear_srgb,
)
from brdfviz.bench.spectral import spectral_errors  # noqa: E402

D65_XY = (0.3127, 0.3290)
PATCHES = ["dark skin", "blue sky", "foliage", "purple", "yellow green", "orange yellow",
           "red", "green", "blue"]


def xy(xyz):
    xyz = np.asarray(xyz)
    return xyz[..., :2] / xyz.sum(axis=-1, keepdims=True)


# -- white point -----------------------------------------------------------------------------

@pytest.mark.parametrize("n, tol", [(8, 2.5e-3), (16, 1e-3), (81, 1e-3)])
def test_white_patch_under_d65_with_bands(n, tol):
    # Equal-width bands: 8 bands (50 nm) are off by 1.9e-3 in x and y (measured), so they get
    # a wider tolerance; 16 bands by 4e-4, 81 bands by 3e-5.
    bands = Bands.from_n(n)
    d65 = light_spectrum({"illuminant": "D65"})
    white = reflectance_spectrum(1.0)
    xyz = bands_to_xyz(band_values(white, bands) * band_values(d65, bands), bands)
    np.testing.assert_allclose(xy(xyz), D65_XY, atol=tol)
    assert xyz[1] == pytest.approx(1.0, abs=5e-3)


def test_white_patch_under_d65_at_1nm():
    d65 = light_spectrum({"illuminant": "D65"})
    xyz = sd_to_xyz_1nm(reflectance_spectrum(1.0).values * d65.values)
    assert xyz[1] == pytest.approx(1.0, abs=1e-12)
    # exactly colour-science's own 1 nm integration of D65 over the same range ...
    shape = colour.SpectralShape(380, 780, 1)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().trim(shape)
    ref = colour.sd_to_XYZ(colour.SDS_ILLUMINANTS["D65"].copy().align(shape), cmfs,
                           method="Integration")
    np.testing.assert_allclose(xy(xyz), colour.XYZ_to_xy(ref), atol=1e-12)
    # ... which is the 4-digit tabulated D65 chromaticity to 6e-5 (the tables are rounded)
    np.testing.assert_allclose(xy(xyz), D65_XY, atol=1e-4)
    np.testing.assert_allclose(xy(xyz), colour.CCS_ILLUMINANTS[
        "CIE 1931 2 Degree Standard Observer"]["D65"], atol=1e-4)


# -- light spectra ---------------------------------------------------------------------------

@pytest.mark.parametrize("spec", [{"illuminant": "D65"}, {"illuminant": "a"}, {"illuminant": "D50"},
                                  {"illuminant": "F2"}, {"illuminant": "F11"},
                                  {"illuminant": "FL11"}, "D65", {"temperature_K": 3200},
                                  {"temperature_K": 500}, {"temperature_K": 25000}])
def test_light_spectra_have_unit_luminance(spec):
    s = light_spectrum(spec)
    assert s.shape == colour.SpectralShape(380, 780, 1)
    assert sd_to_xyz_1nm(s)[1] == pytest.approx(1.0, rel=1e-12)
    assert (s.values >= 0).all()


def test_f_names_are_cie_2004_aliases():
    np.testing.assert_array_equal(light_spectrum({"illuminant": "F11"}).values,
                                  light_spectrum({"illuminant": "FL11"}).values)
    assert "D65" in illuminant_names()


def test_blackbody_chromaticity_matches_colour_science():
    s = light_spectrum({"temperature_K": 6504})
    ref = colour.sd_to_XYZ(colour.sd_blackbody(6504, colour.SpectralShape(380, 780, 1)),
                           colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy()
                           .trim(colour.SpectralShape(380, 780, 1)), method="Integration")
    np.testing.assert_allclose(xy(sd_to_xyz_1nm(s)), colour.XYZ_to_xy(ref), atol=1e-12)


def test_light_spectrum_errors():
    with pytest.raises(ParameterError, match=r"'D66'.*did you mean 'D65'"):
        light_spectrum({"illuminant": "D66"})
    with pytest.raises(ParameterError, match=r"'nonsense'.*D65"):
        light_spectrum({"illuminant": "nonsense"})
    with pytest.raises(ParameterError, match=r"temperature_K=100 .*\[500, 25000\] K"):
        light_spectrum({"temperature_K": 100})
    with pytest.raises(ParameterError, match=r"temperature_K=30000"):
        light_spectrum({"temperature_K": 30000})
    with pytest.raises(ParameterError, match=r"temperature_K=nan"):
        light_spectrum({"temperature_K": float("nan")})
    with pytest.raises(ParameterError, match=r"temperature_K='hot'"):
        light_spectrum({"temperature_K": "hot"})
    with pytest.raises(ParameterError, match=r"unknown light spectrum key 'kelvin'"):
        light_spectrum({"kelvin": 3000})
    with pytest.raises(ParameterError, match=r"scene.toml: lights\[0\]: illuminant='D66'"):
        light_spectrum({"illuminant": "D66"}, where="scene.toml: lights[0]")


# -- reflectance spectra ---------------------------------------------------------------------

def test_patches_by_name_case_insensitive():
    assert len(patch_names()) == 24
    a = reflectance_spectrum("Dark Skin")
    b = reflectance_spectrum({"patch": "dark skin"})
    np.testing.assert_array_equal(a.values, b.values)
    ref = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["dark skin"]
    np.testing.assert_allclose(a[ref.wavelengths], ref.values, atol=1e-12)  # 5 nm nodes kept
    assert reflectance_spectrum("NEUTRAL 8 (.23 D)").name == "neutral 8 (.23 D)"


def test_reflectance_spectrum_errors(tmp_path):
    with pytest.raises(ParameterError, match=r"'dark skim'.*did you mean 'dark skin'"):
        reflectance_spectrum("dark skim")
    with pytest.raises(ParameterError, match=r"'zebra'.*patches include"):
        reflectance_spectrum({"patch": "zebra"})
    with pytest.raises(ParameterError, match=r"constant=1.5 .*\[0, 1\]"):
        reflectance_spectrum(1.5)
    with pytest.raises(ParameterError, match=r"unknown reflectance spectrum key 'colour'"):
        reflectance_spectrum({"colour": 0.5})


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_reflectance_csv(tmp_path):
    p = write(tmp_path, "r.csv", "wavelength_nm,reflectance\n# comment\n\n400, 0.2\n500,0.6\n"
                                 "700,0.4\n")
    r = reflectance_spectrum(str(p))
    assert r[400] == pytest.approx(0.2) and r[450] == pytest.approx(0.4)   # linear
    assert r[600] == pytest.approx(0.5) and r[380] == pytest.approx(0.2)   # held
    assert r[780] == pytest.approx(0.4)
    q = write(tmp_path, "noheader.csv", "400,0.2\n500,0.6\n700,0.4\n")
    np.testing.assert_array_equal(reflectance_spectrum({"csv": q}).values, r.values)
    np.testing.assert_array_equal(reflectance_spectrum(q).values, r.values)


@pytest.mark.parametrize("text, match", [
    ("wavelength_nm,reflectance\n400,0.2\n450,abc\n", r"bad.csv, line 3: .*not two numbers"),
    ("400,0.2\n500,1.2\n", r"bad.csv, line 2: reflectance '1.2' is out of range; allowed \[0, 1\]"),
    ("400,0.2\n500,nan\n", r"bad.csv, line 2: reflectance 'nan'"),
    ("500,0.2\n400,0.3\n", r"bad.csv, line 2: wavelength 400 nm is not greater"),
    ("400,0.2,1\n", r"bad.csv, line 1: expected 2 columns"),
    ("400,0.2\n", r"bad.csv: has 1 data rows"),
    ("100,0.2\n200,0.3\n", r"bad.csv: wavelengths 100-200 nm do not overlap"),
])
def test_bad_csv(tmp_path, text, match):
    p = write(tmp_path, "bad.csv", text)
    with pytest.raises(InputError, match=match):
        reflectance_spectrum(str(p))


def test_missing_csv(tmp_path):
    with pytest.raises(InputError, match=r"cannot read reflectance file .*nope.csv"):
        reflectance_spectrum(str(tmp_path / "nope.csv"))


# -- bands -----------------------------------------------------------------------------------

def test_bands():
    b = Bands.from_n(4)
    assert b == Bands(4) and hash(b) == hash(Bands(4, 380, 780))
    np.testing.assert_array_equal(b.edges, [380, 480, 580, 680, 780])
    np.testing.assert_array_equal(b.centres, [430, 530, 630, 730])
    np.testing.assert_allclose(b.weights.sum(axis=0), 1.0)       # every sample is shared out
    np.testing.assert_allclose(b.weights.sum(axis=1), [100.5, 100, 100, 100.5])
    assert Bands.from_n(MAX_BANDS).n == 401


@pytest.mark.parametrize("kw, match", [
    (dict(n=0), r"n=0 is out of range; allowed integers in \[1, 401\]"),
    (dict(n=402), r"n=402 is out of range"),
    (dict(n=2.5), r"n=2.5 is not an integer"),
    (dict(n=True), r"n=True is not an integer"),
    (dict(n=4, lo=300), r"lo=300"),
    (dict(n=4, lo=600, hi=500), r"lo=600, hi=500"),
    (dict(n=4, hi=float("nan")), r"hi=nan"),
])
def test_bad_bands(kw, match):
    with pytest.raises(ParameterError, match=match):
        Bands(**kw)


@pytest.mark.parametrize("bands", [Bands(1), Bands(3), Bands(7), Bands(81), Bands(401),
                                   Bands(5, 400, 700.5)])
def test_band_values_of_a_constant(bands):
    np.testing.assert_allclose(band_values(reflectance_spectrum(0.37), bands), 0.37, rtol=1e-13)
    v = band_values(np.full((2, 3, MAX_BANDS), 2.5), bands)
    assert v.shape == (2, 3, bands.n)
    np.testing.assert_allclose(v, 2.5, rtol=1e-13)


def test_band_values_are_band_means():
    ramp = WAVELENGTHS_NM.copy()       # λ itself: the mean of a band is its centre
    b = Bands(4)
    np.testing.assert_allclose(band_values(ramp, b)[1:3], b.centres[1:3], rtol=1e-13)


@pytest.mark.parametrize("n", [1, 3, 4, 16, 81, 401])
def test_bands_to_xyz_of_ones(n):
    b = Bands(n)
    xyz = bands_to_xyz(np.ones(n), b)
    assert xyz[1] == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(xyz, sd_to_xyz_1nm(np.ones(MAX_BANDS)), atol=1e-12)
    assert bands_to_xyz(np.ones((4, 2, n)), b).shape == (4, 2, 3)


def test_bands_to_xyz_bad_input():
    b = Bands(8)
    with pytest.raises(InputError, match="NaN or infinite"):
        bands_to_xyz([1, 1, 1, np.nan, 1, 1, 1, 1], b)
    with pytest.raises(InputError, match="last axis of length 8"):
        bands_to_xyz(np.ones(7), b)
    with pytest.raises(ParameterError, match="Bands"):
        bands_to_xyz(np.ones(8), 8)
    with pytest.raises(InputError, match="NaN or infinite"):
        sd_to_xyz_1nm(np.full(MAX_BANDS, np.inf))


def test_sd_to_xyz_1nm_forms_agree():
    r = reflectance_spectrum("blue sky")
    a = sd_to_xyz_1nm(r)
    np.testing.assert_array_equal(sd_to_xyz_1nm(r.values), a)
    stacked = sd_to_xyz_1nm(np.stack([r.values, 2 * r.values])[None])
    assert stacked.shape == (1, 2, 3)
    np.testing.assert_allclose(stacked[0, 1], 2 * a, rtol=1e-13)
    # a 5 nm spectrum is aligned to 1 nm first
    five = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["blue sky"]
    np.testing.assert_allclose(sd_to_xyz_1nm(five), a, rtol=1e-13)


def test_more_bands_are_more_accurate():
    rows = spectral_errors(PATCHES, ["D65", "A"], [4, 8, 16, 81], rgb=False)
    mean = {}
    for n in (4, 8, 16, 81):
        mean[n] = np.mean([r["delta_e"] for r in rows if r["channels"] == n])
    assert mean[16] < mean[4]
    assert mean[4] > mean[8] > mean[16] > mean[81]
    assert mean[81] < 0.1


# -- sRGB, ΔE ------------------------------------------------------------------------------

def test_encode_srgb8():
    np.testing.assert_array_equal(encode_srgb8([0.0, 1.0, 0.5]), [0, 255, 188])
    assert encode_srgb8(np.zeros((2, 2, 3))).dtype == np.uint8
    x = np.linspace(0, 0.5, 50)
    np.testing.assert_array_equal(encode_srgb8(x, exposure=1), encode_srgb8(2 * x))
    np.testing.assert_array_equal(encode_srgb8(x, exposure=-2), encode_srgb8(x / 4))
    np.testing.assert_array_equal(encode_srgb8([-1.0, 7.0, np.inf, -np.inf]), [0, 255, 255, 0])
    with pytest.raises(InputError, match="NaN"):
        encode_srgb8([0.2, np.nan])
    with pytest.raises(ParameterError, match="exposure"):
        encode_srgb8([0.2], exposure=np.nan)


def test_srgb_transfer_equals_colour_science(rng):
    """The stand-in that spares a PNG the import of colour-science gives colour-science's
    values bit for bit: on a dense grid, at random, on both sides of the linear segment's end,
    and at every float32 step next to each 8-bit rounding threshold (where one ulp could move
    a pixel by one level)."""
    from brdfviz.spectra.colorimetry import SRGB_LINEAR_BELOW, srgb_transfer

    def ref(x):
        return np.asarray(colour.cctf_encoding(x, function="sRGB"), dtype=np.float64)

    # the linear values whose encodings are k + 1/2 levels, and float32 steps around them
    mid = colour.cctf_decoding((np.arange(255) + 0.5) / 255, function="sRGB")
    steps = np.arange(-64, 65, dtype=np.float32)
    near = (mid.astype(np.float32)[:, None] + steps * np.spacing(mid.astype(np.float32))[:, None])
    edge = np.nextafter(SRGB_LINEAR_BELOW, [0.0, 1.0])
    for x in (np.linspace(0, 1, 1_000_001), rng.uniform(0, 1, 200_000),
              np.concatenate([edge, [0.0, SRGB_LINEAR_BELOW, 1.0], np.geomspace(1e-300, 1, 999)]),
              near.astype(np.float64).ravel().clip(0, 1)):
        got = srgb_transfer(x)
        assert got.dtype == np.float64
        np.testing.assert_array_equal(got, ref(x))
        np.testing.assert_array_equal(np.rint(got * 255), np.rint(ref(x) * 255))
    np.testing.assert_array_equal(srgb_transfer(rng.uniform(0, 1, (4, 5, 3))).shape, (4, 5, 3))


def test_writing_a_png_does_not_import_colour(tmp_path):
    code = ("import sys, numpy as np\n"
            "from brdfviz.spectra import encode_srgb8\n"
            "from brdfviz.images import write_png_atomic\n"
            f"write_png_atomic({str(tmp_path / 'a.png')!r}, encode_srgb8(np.full((4, 4, 3), 0.5)))\n"
            "print('colour' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    assert (tmp_path / "a.png").stat().st_size > 0


def test_srgb_round_trip(rng):
    rgb = rng.uniform(-0.2, 1.5, (5, 7, 3))
    np.testing.assert_allclose(xyz_to_linear_srgb(linear_srgb_to_xyz(rgb)), rgb, atol=1e-12)
    xyz = rng.uniform(0, 1, (11, 3))
    np.testing.assert_allclose(linear_srgb_to_xyz(xyz_to_linear_srgb(xyz)), xyz, atol=1e-12)
    with pytest.raises(InputError, match="last axis of length 3"):
        xyz_to_linear_srgb(np.ones(4))


def test_delta_e_2000(rng):
    a = rng.uniform(0.05, 0.9, (6, 3))
    b = rng.uniform(0.05, 0.9, (6, 3))
    d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    ref = colour.delta_E(colour.XYZ_to_Lab(a, d65), colour.XYZ_to_Lab(b, d65), method="CIE 2000")
    np.testing.assert_allclose(delta_e_2000(a, b), ref, rtol=1e-12)
    white = sd_to_xyz_1nm(light_spectrum("A"))
    w_ref = colour.XYZ_to_xyY(white)
    ref = colour.delta_E(colour.XYZ_to_Lab(a, w_ref), colour.XYZ_to_Lab(b, w_ref),
                         method="CIE 2000")
    np.testing.assert_allclose(delta_e_2000(a, b, white), ref, rtol=1e-12)
    assert delta_e_2000(white, white, white) == pytest.approx(0, abs=1e-9)
    # the white's Y sets the scale: a white of Y = 2 makes Y = 1 a mid-grey, not white
    assert delta_e_2000(white, 2 * white, 2 * white) > 10
    assert delta_e_2000(a, b, np.broadcast_to(white, (6, 3))).shape == (6,)


# -- RGB mode --------------------------------------------------------------------------------

def test_rgb_of_reflectance():
    np.testing.assert_allclose(rgb_of_reflectance(1.0), 1.0, atol=1e-12)
    np.testing.assert_allclose(rgb_of_reflectance(0.3), 0.3, atol=1e-12)
    cyan = rgb_of_reflectance("cyan", clip=False)
    assert cyan[0] < 0                                  # out of the sRGB gamut ...
    assert rgb_of_reflectance("cyan")[0] == 0           # ... clipped by default
    red = rgb_of_reflectance("red")
    assert red[0] > 3 * red[1] and red[0] > 3 * red[2]


def test_rgb_of_light():
    np.testing.assert_allclose(rgb_of_light("D65"), 1.0, atol=1e-3)
    a = rgb_of_light({"illuminant": "A"})
    assert a[0] > 1 > a[1] > a[2]
    # luminance 1: the Y row of the sRGB matrix applied to the triple
    assert linear_srgb_to_xyz(a)[1] == pytest.approx(1.0, abs=1e-12)


def test_spectral_errors_rows():
    rows = spectral_errors(["red", {"constant": 0.5}], ["D65", {"temperature_K": 3000}, "E"],
                           [4])
    assert len(rows) == 3 * (2 + 2)
    assert set(rows[0]) == {"illuminant", "patch", "mode", "channels", "delta_e"}
    assert {r["illuminant"] for r in rows} == {"D65", "3000 K", "E"}
    grey = [r for r in rows if r["patch"] == "0.5"]
    # a grey under a flat light is exact with any bands; in RGB mode under any light to 1e-6
    assert all(r["delta_e"] < 1e-9 for r in grey if r["mode"] == "bands"
               and r["illuminant"] == "E")
    assert all(r["delta_e"] < 1e-6 for r in grey if r["mode"] == "rgb")
    d65_rgb = [r for r in rows if r["illuminant"] == "D65" and r["mode"] == "rgb"]
    assert all(r["delta_e"] < 0.01 for r in d65_rgb)    # RGB is exact under its own white


def test_import_brdfviz_does_not_import_colour():
    code = "import sys, brdfviz, brdfviz.spectra; print('colour' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
