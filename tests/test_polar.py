"""Polar plane slices: the directions of the plane, the sides (light right, mirror left),
values against f_r, the picture, and the polar CLI."""

import numpy as np
import pytest
from PIL import Image

from brdfviz import make_brdf
from brdfviz.plots.lobe import incident_direction
from brdfviz.plots.polar import plane_directions, polar_curve, polar_figure

from conftest import assert_one_line_error, ok, run


def test_plane_directions_signed_angle():
    psi, wo = plane_directions(30.0, samples=7)
    np.testing.assert_allclose(np.degrees(psi), [-90, -60, -30, 0, 30, 60, 90])
    np.testing.assert_allclose(wo[:, 2], np.cos(psi), atol=1e-15)
    assert wo[0, 2] == 0 and wo[-1, 2] == 0                     # exactly on the horizon
    az = np.degrees(np.arctan2(wo[:, 1], wo[:, 0]))
    np.testing.assert_allclose(az[4:], 30.0)                     # ψ > 0: the φo side
    np.testing.assert_allclose(az[:3], 30.0 - 180.0)             # ψ < 0: the opposite side


@pytest.mark.parametrize("phi_i", [0.0, 75.0])
def test_values_are_f_r_and_the_glossy_peak_is_on_the_mirror_side(phi_i):
    brdf = make_brdf("blinn-phong-normalized", reflectance=0.1, specular=0.8, n=400)
    psi, r = polar_curve(brdf, 40.0, phi_i)
    assert np.degrees(psi[np.argmax(r)]) == pytest.approx(-40.0, abs=0.1)
    _, wo = plane_directions(phi_i)
    np.testing.assert_allclose(r, brdf.f(incident_direction(40.0, phi_i), wo).mean(axis=1),
                               rtol=1e-9)
    # the opposite half-plane flips the side
    psi2, r2 = polar_curve(brdf, 40.0, phi_i, phi_i + 180.0)
    assert np.degrees(psi2[np.argmax(r2)]) == pytest.approx(40.0, abs=0.1)


def test_cos_and_log():
    brdf = make_brdf("lambert", reflectance=1.0)
    psi, r = polar_curve(brdf, 10.0, cos=True)
    np.testing.assert_allclose(r[1:-1], np.cos(psi[1:-1]) / np.pi, rtol=1e-12)
    _, rl = polar_curve(brdf, 10.0, log=True)
    np.testing.assert_allclose(rl[1:-1], np.log10(1 + 1 / np.pi), rtol=1e-12)


def test_figure_size_and_not_blank(tmp_path):
    from brdfviz.images import save_figure
    brdfs = [make_brdf("phong", p=20), make_brdf("phong-normalized", n=20)]
    fig = polar_figure(brdfs, ["a", "b"], 45.0, size=(600, 400))
    save_figure(fig, tmp_path / "p.png")
    img = np.asarray(Image.open(tmp_path / "p.png").convert("RGB"))
    assert img.shape == (400, 600, 3) and img.std() > 5


def test_polar_cli(tmp_path):
    out = tmp_path / "polar.png"
    res = ok("lobe", "phong", "-p", "p=20", "--polar", "--material", "phong-normalized n=20",
             "--material", "blinn-phong s=80", "--out", out, "--size", "500x400")
    assert "wrote" in res.output and "-45° from the normal" in res.output
    assert Image.open(out).size == (500, 400)
    res = ok("lobe", "phong", "--polar", "--phi-o", 90, "--out", out)
    assert_one_line_error(run("lobe", "phong", "--phi-o", 90, "--out", out), "--phi-o")
    assert_one_line_error(run("lobe", "phong", "--polar", "--phi-o", "nan", "--out", out),
                          "--phi-o")
