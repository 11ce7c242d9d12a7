"""θh/θd slices: directions through from_half_diff, validity, values, the picture, the CLI."""

import json

import numpy as np
import pytest
from PIL import Image

from brdfviz import make_brdf
from brdfviz.errors import ParameterError
from brdfviz.geometry import from_half_diff, to_half_diff
from brdfviz.plots.slice import half_diff_slice

from conftest import assert_one_line_error, ok, run


def test_slice_values_are_f_r_of_the_half_diff_pairs():
    brdf = make_brdf("cook-torrance", alpha=0.25, fresnel="schlick", f0=0.5, reflectance=0.2)
    s = half_diff_slice(brdf, 30.0, resolution=16)
    th, td = np.meshgrid(s.theta_h, s.theta_d)
    wi, wo = from_half_diff(th, 0.0, td, np.radians(30.0))
    np.testing.assert_allclose(s.valid, (wi[..., 2] > 0) & (wo[..., 2] > 0))
    np.testing.assert_allclose(s.f[s.valid], brdf.f(wi, wo)[s.valid], rtol=1e-9)
    assert (s.f[~s.valid] == 0).all() and (~s.valid).any()
    # the pairs really have these half/difference angles
    got = to_half_diff(wi[s.valid], wo[s.valid])
    np.testing.assert_allclose(got[0], th[s.valid], atol=1e-9)
    np.testing.assert_allclose(got[2], td[s.valid], atol=1e-9)


def test_validity_by_phi_d():
    lam = make_brdf("lambert", reflectance=0.5)
    assert half_diff_slice(lam, 90.0, resolution=32).valid.all()
    v0 = half_diff_slice(lam, 0.0, resolution=32)
    th, td = np.meshgrid(v0.theta_h, v0.theta_d)
    off = v0.valid != (th + td < np.pi / 2)
    assert np.all(np.abs(th + td - np.pi / 2)[off] < 1e-12)     # only ties on the boundary
    assert (~v0.valid).sum() > 0.4 * v0.valid.size
    with pytest.raises(ParameterError):
        half_diff_slice(lam, 0.0, resolution=1)


def test_specular_peak_along_theta_h_zero():
    brdf = make_brdf("blinn-phong-normalized", reflectance=0.0, specular=1.0, n=500)
    s = half_diff_slice(brdf, 90.0, resolution=64)
    value = s.f.mean(axis=2)
    assert (value.argmax(axis=1) == 0).all()            # every θd row peaks at θh = 0


def test_slice_cli(tmp_path):
    out = tmp_path / "s.png"
    data = json.loads(ok("slice", "cook-torrance", "-p", "alpha=0.2", "--phi-d", 0,
                         "--resolution", 64, "--out", out, "--size", "450x380",
                         "--json").output)
    assert data["max_at_deg"]["theta_h"] < 2
    assert 0.45 < data["valid_fraction"] < 0.55
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.shape == (380, 450, 3) and img.std() > 10
    assert_one_line_error(run("slice", "lambert", "--out", tmp_path / "x" / "s.png"),
                          "does not exist")
    assert_one_line_error(run("slice", "lambert", "--out", out, "--phi-d", "inf"), "--phi-d")
    assert_one_line_error(run("slice", "lambert", "--out", out, "--resolution", 1),
                          "--resolution")
    assert_one_line_error(run("slice", "lmbert", "--out", out), "did you mean 'lambert'")
