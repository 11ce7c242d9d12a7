"""3D lobes: the mesh geometry (radius = f_r at each vertex direction), the picture (size, not
blank, the glossy peak on the mirror side), the VTP file, several lobes, and bad input."""

import math
import tracemalloc

import numpy as np
import pytest
from PIL import Image

from brdfviz import make_brdf
from brdfviz.errors import ParameterError
from brdfviz.plots.lobe import (MIN_RESOLUTION, check_lobe_resolution, incident_direction,
                                lobe_grid, lobe_memory_bytes, lobe_mesh, reduce_channels)

from conftest import assert_one_line_error, ok, run

MODELS = {
    "lambert": ("lambert", {"reflectance": [0.8, 0.5, 0.2]}),
    "phong": ("phong", {"kd": 0.2, "ks": 0.5, "p": 30}),
    "blinn": ("blinn-phong-normalized", {"reflectance": 0.1, "specular": 0.8, "n": 300}),
    "ggx": ("cook-torrance", {"alpha": 0.2, "fresnel": "schlick", "f0": [0.9, 0.6, 0.3]}),
    "sum": ("sum", {"components": [{"model": "lambert", "reflectance": 0.3},
                                   {"model": "phong-normalized", "reflectance": 0,
                                    "specular": 0.5, "n": 50}]}),
}


def model(key):
    name, params = MODELS[key]
    return make_brdf(name, **params)


# -- geometry -----------------------------------------------------------------------------
@pytest.mark.parametrize("key", sorted(MODELS))
@pytest.mark.parametrize("theta_i", [0.0, 45.0, 89.0])
def test_vertex_radius_is_f_r_in_its_direction(key, theta_i):
    brdf = model(key)
    m = lobe_mesh(brdf, theta_i, 30.0, resolution=24)
    radius = np.linalg.norm(m.points, axis=1)
    # the direction of each vertex, recovered from the geometry alone, and f_r there from the
    # numba kernel (the mesh used the numpy reference)
    nonzero = radius > 1e-12 * radius.max()
    wo = m.points[nonzero] / radius[nonzero, None]
    np.testing.assert_allclose(wo, m.wo[nonzero], atol=1e-12)
    wi = incident_direction(theta_i, 30.0)
    f = brdf.f(wi, wo)
    np.testing.assert_allclose(radius[nonzero], f.mean(axis=1), rtol=1e-9)
    # where the radius is zero, so is f_r
    np.testing.assert_allclose(brdf.f(wi, m.wo[~nonzero]).mean(axis=1), 0, atol=1e-12)
    assert np.isfinite(m.points).all()


def test_grid_covers_the_hemisphere_with_the_pole_and_the_horizon():
    r = 16
    wo, faces = lobe_grid(r)
    assert wo.shape == (4 * r * r + 1, 3) and faces.shape == (8 * r * r - 4 * r, 3)
    np.testing.assert_allclose(np.linalg.norm(wo, axis=1), 1, atol=1e-15)
    assert (wo[0] == [0, 0, 1]).all()
    assert (wo[:, 2] >= 0).all() and (wo[-4 * r:, 2] == 0).all()        # the horizon ring
    assert faces.min() == 0 and faces.max() == len(wo) - 1
    a, b, c = wo[faces[:, 0]], wo[faces[:, 1]], wo[faces[:, 2]]
    normal = np.cross(b - a, c - a)
    assert (np.einsum("ij,ij->i", normal, a + b + c) > 0).all()        # all face outward
    area = 0.5 * np.linalg.norm(normal, axis=1).sum()
    assert 0.99 * 2 * np.pi < area < 2 * np.pi                          # inscribed: a bit less


def test_horizon_and_grazing_light_give_zero_not_nan():
    m = lobe_mesh(model("phong"), 45.0, resolution=8)
    assert (m.value[-32:] == 0).all()
    flat = lobe_mesh(model("phong"), 90.0, resolution=8)      # light exactly at the horizon
    assert (flat.value == 0).all() and np.isfinite(flat.points).all()
    with pytest.raises(ParameterError, match="theta_i"):
        lobe_mesh(model("phong"), float("nan"))


def test_cos_and_log_radii():
    brdf = model("ggx")
    plain = lobe_mesh(brdf, 30.0, resolution=12)
    cos = lobe_mesh(brdf, 30.0, resolution=12, cos=True)
    both = lobe_mesh(brdf, 30.0, resolution=12, cos=True, log=True)
    np.testing.assert_allclose(cos.value, plain.value * plain.wo[:, 2], rtol=1e-12)
    np.testing.assert_allclose(both.value, np.log10(1 + cos.value), rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(both.points, axis=1), both.value, rtol=1e-12)


def test_glossy_peak_at_the_mirror_direction():
    m = lobe_mesh(model("blinn"), 30.0, 40.0, resolution=90)
    peak = m.wo[np.argmax(m.value)]
    mirror = incident_direction(30.0, 220.0)
    assert math.degrees(math.acos(min(1.0, peak @ mirror))) <= 1.0 + 1e-9      # one grid step


def test_channels():
    f = np.array([[0.3, 0.6, 0.9]])
    assert reduce_channels(f, 1)[0] == 0.6
    from brdfviz.spectra import linear_srgb_to_xyz
    np.testing.assert_allclose(reduce_channels(f, "luminance"), linear_srgb_to_xyz(f)[:, 1])
    m = lobe_mesh(model("lambert"), 20.0, resolution=8, channel=0)
    np.testing.assert_allclose(m.value[:-32], 0.8 / np.pi)
    with pytest.raises(ParameterError, match="channel"):
        reduce_channels(f, 3)


def test_memory_estimate_bounds_the_real_peak_and_refuses_huge_grids():
    brdf = model("sum")
    tracemalloc.start()
    lobe_mesh(brdf, 45.0, resolution=100)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < lobe_memory_bytes(100)
    assert check_lobe_resolution(MIN_RESOLUTION) == MIN_RESOLUTION
    with pytest.raises(ParameterError, match="at least 8"):
        check_lobe_resolution(7)
    with pytest.raises(ParameterError, match="GB") as e:
        check_lobe_resolution(5000)
    largest = int(str(e.value).rsplit(" ", 1)[1])
    assert lobe_memory_bytes(largest) <= 2 * 1024 ** 3 < lobe_memory_bytes(largest + 1)


# -- pictures -----------------------------------------------------------------------------
VIRIDIS_TOP = np.array([253, 231, 37])


def test_png_size_not_blank_and_the_brightest_colour_on_the_mirror_side(tmp_path):
    out = tmp_path / "lobe.png"
    ok("lobe", "phong-normalized", "-p", "n=60", "-p", "reflectance=0.1", "-p", "specular=0.8",
       "--theta-i", 45, "--phi-i", 0, "--out", out, "--size", "480x360", "--resolution", 40)
    img = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert img.shape == (360, 480, 3)
    assert img.std() > 10
    # pixels of the hue of the colour map's maximum (lighting scales all channels alike, so
    # compare colours divided by their largest channel), left of the colour bar at 0.87 W
    scene = img[:, : int(0.84 * 480)]
    hue = scene / np.maximum(scene.max(axis=2, keepdims=True), 1)
    near_top = (np.abs(hue - VIRIDIS_TOP / VIRIDIS_TOP.max()).sum(axis=2) < 0.15) & \
        (scene.max(axis=2) > 120)
    cols = np.nonzero(near_top)[1]
    assert cols.size >= 10
    assert (cols < 480 / 2).mean() > 0.95      # the camera puts the mirror side on the left


def test_several_lobes_in_distinct_colours_and_the_mesh_file(tmp_path):
    import pyvista as pv
    png, vtp = tmp_path / "two.png", tmp_path / "two.vtp"
    result = ok("lobe", "phong-normalized", "-p", "n=20", "--material",
                "blinn-phong-normalized n=200 reflectance=0.2", "--resolution", 16, "--out",
                png, "--size", "320x240", "--mesh-out", vtp, "--json")
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert img.shape == (240, 320, 3)
    for color in ((31, 119, 180), (255, 127, 14)):          # the legend's two colours
        assert (np.abs(img - color).sum(axis=2) < 40).sum() >= 5, color
    mesh = pv.read(vtp)
    assert mesh.n_points == 2 * (4 * 16 * 16 + 1)
    assert set(np.unique(mesh.point_data["lobe"])) == {0, 1}
    first = mesh.point_data["lobe"] == 0
    expect = lobe_mesh(make_brdf("phong-normalized", n=20), 45.0, resolution=16)
    np.testing.assert_allclose(mesh.point_data["f_r"][first], expect.f, rtol=1e-12)
    np.testing.assert_allclose(mesh.points[first], expect.points, rtol=1e-6, atol=1e-7)
    assert list(mesh.field_data["labels"]) == ["phong-normalized n=20",
                                               "blinn-phong-normalized n=200 reflectance=0.2"]
    import json
    data = json.loads(result.output)
    assert [p["label"] for p in data["peaks"]] == list(mesh.field_data["labels"])


def test_sum_shows_its_combined_lobe():
    s = model("sum")
    parts = [lobe_mesh(c, 30.0, resolution=12) for c in s.params["components"]]
    whole = lobe_mesh(s, 30.0, resolution=12)
    np.testing.assert_allclose(whole.value, parts[0].value + parts[1].value, rtol=1e-12)


# -- bad input ----------------------------------------------------------------------------
@pytest.mark.parametrize("args, fragments", [
    (("--theta-i", 95), ("--theta-i", "[0, 90]")),
    (("--theta-i", -1), ("--theta-i",)),
    (("--resolution", 7), ("--resolution", "at least 8")),
    (("--resolution", 100000), ("--resolution", "GB")),
    (("--material", "phnog p=3"), ("--material", "did you mean 'phong'")),
    (("--material", "phong q=3"), ("--material", "unknown parameter 'q'")),
    (("--material", "'unclosed"), ("--material",)),
    (("--compare", "phong"), ("--compare was renamed --material",)),
    (("--polar", "--mesh-out", "x.vtp"), ("--mesh-out", "--polar")),
    ((), ("nothing to do", "--out")),
    (("--out", "x.jpg"), ("--out", ".png")),
    (("--size", "10"), ("--size", "WxH")),
    (("--channel", "alpha"), ("--channel",)),
])
def test_bad_input_is_one_line(args, fragments):
    extra = () if "--out" in args or "nothing to do" in fragments or "--mesh-out" in args \
        else ("--out", "never.png")
    assert_one_line_error(run("lobe", "phong", *args, *extra), *fragments)


def test_unwritable_output_fails_before_work(tmp_path):
    assert_one_line_error(run("lobe", "phong", "--out", tmp_path / "no" / "x.png"),
                          "does not exist")
    (tmp_path / "d.png").mkdir()
    assert_one_line_error(run("lobe", "phong", "--out", tmp_path / "d.png"), "is a directory")
    assert_one_line_error(run("lobe", "phong", "--polar", "--out", tmp_path / "no" / "p.png"),
                          "does not exist")


# -- albedo --out (several models through the same options as lobe) -------------------------
def test_albedo_plot_of_several_models(tmp_path):
    import json
    out = tmp_path / "albedo.png"
    data = json.loads(ok("albedo", "phong", "--material", "phong-normalized n=20",
                         "--material", "cook-torrance alpha=0.3", "--theta-i", "0,60",
                         "--out", out, "--json").output)
    assert [m["label"] for m in data["models"]] == ["phong", "phong-normalized n=20",
                                                   "cook-torrance alpha=0.3"]
    assert data["out"] == str(out)
    rho = np.array([m["albedo"] for m in data["models"]])[:, :, 0]
    assert rho[0, 0] > 1 > rho[1, 0] > rho[1, 1]       # the lecture's Phong gains energy
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.std() > 5 and min(img.shape[:2]) > 300
    single = json.loads(ok("albedo", "lambert", "-p", "reflectance=0.5", "--json").output)
    assert "models" not in single
    np.testing.assert_allclose(single["albedo"][0], 0.5, rtol=1e-12)
    assert_one_line_error(run("albedo", "phong", "--material", "lambrt", "--out", out),
                          "--material", "did you mean 'lambert'")
    assert_one_line_error(run("albedo", "phong", "--out", tmp_path / "no" / "a.png"),
                          "does not exist")
