"""Fitting analytic models to tables: recovery, noise, several starts, the plot, the CLI.

Tables are small half/difference grids measured with the emulated gonioreflectometer
(brdfviz.gonio.measure), so every fit here takes well under a second or two."""

import json

import numpy as np
import pytest

from conftest import assert_one_line_error, ok, run

from brdfviz import make_brdf
from brdfviz.errors import InputError, ParameterError
from brdfviz.gonio import Instrument, measure
from brdfviz.tables.table import Table
from brdfviz.tables import write_table
from brdfviz.gonio.fit import fit_errors, fit_table, metric_transform, sphere_delta_e

DIMS = (24, 24, 48)
PLASTIC = dict(alpha=0.15, fresnel="schlick", f0=0.04, reflectance=[0.5, 0.2, 0.1])


def table_of(model, noise=0.0, seed=1, dims=DIMS, truth=False, **params):
    return measure(make_brdf(model, **params), Instrument(dims=dims, noise=noise), seed=seed,
                   truth=truth)


@pytest.fixture(scope="module")
def plastic():
    return table_of("cook-torrance", **PLASTIC)


# -- recovery of the parameters from noise-free tables --------------------------------------
@pytest.mark.parametrize("model, params, fixed", [
    ("cook-torrance", PLASTIC, {"fresnel": "schlick"}),
    ("cook-torrance", dict(distribution="beckmann", alpha=0.3, reflectance=[0.1, 0.3, 0.2]),
     {"distribution": "beckmann"}),
    ("blinn-phong-normalized", dict(reflectance=[0.5, 0.2, 0.1], specular=[0.3, 0.25, 0.2],
                                    n=150), {}),
    ("phong-normalized", dict(reflectance=0.2, specular=0.6, n=40), {}),
    ("ward", dict(reflectance=[0.3, 0.3, 0.5], specular=0.1, alpha=0.12), {}),
    ("oren-nayar", dict(reflectance=[0.7, 0.5, 0.3], sigma=30), {}),
])
def test_noise_free_fit_recovers_the_parameters(model, params, fixed):
    table = table_of(model, **params)
    fit = fit_table(table, model, fixed=fixed, starts=1, samples=8000)
    truth = make_brdf(model, **params)
    for name in fit.free:
        want = np.broadcast_to(np.asarray(truth.params[name], float), np.shape(fit.params[name]))
        np.testing.assert_allclose(fit.params[name], want, rtol=1e-3, atol=1e-6, err_msg=name)
    assert fit.errors["relative"] < 1e-4
    assert fit.samples == 8000 and fit.errors["samples"] == np.count_nonzero(table.valid)


def test_alpha_is_recovered_to_1e3_from_every_start(plastic):
    fit = fit_table(plastic, "cook-torrance", fixed={"fresnel": "schlick"}, starts=3,
                    samples=6000)
    assert len(fit.starts) == 3
    for s in fit.starts:           # alpha = 0.02, 0.13, 0.8: all find the one minimum
        assert s["params"]["alpha"] == pytest.approx(0.15, rel=1e-3), s
    assert fit.params["alpha"] == pytest.approx(0.15, rel=1e-3)


def test_parameters_that_change_nothing_are_not_fitted(plastic):
    # fresnel = none: f0, eta and k leave f unchanged; schlick: eta and k do
    none = fit_table(plastic, "cook-torrance", starts=1, samples=2000)
    assert none.free == ("alpha", "reflectance")
    schlick = fit_table(plastic, "cook-torrance", fixed={"fresnel": "schlick"}, starts=1,
                        samples=2000)
    assert schlick.free == ("alpha", "f0", "reflectance")
    fixed = fit_table(plastic, "cook-torrance", fixed={"fresnel": "schlick", "f0": 0.04},
                      starts=1, samples=2000)
    assert fixed.free == ("alpha", "reflectance") and fixed.params["alpha"] == \
        pytest.approx(0.15, rel=1e-3)


def test_energy_limited_models_fit_at_the_limit():
    # ρd + ρs = 1 exactly: every trial must stay valid (the fit would raise otherwise)
    table = table_of("blinn-phong-normalized", reflectance=0.7, specular=0.3, n=80)
    fit = fit_table(table, "blinn-phong-normalized", starts=1, samples=2000)
    total = fit.params["reflectance"] + fit.params["specular"]
    assert np.all(total <= 1 + 1e-12)
    np.testing.assert_allclose(fit.params["specular"], 0.3, rtol=1e-3)


def test_bounds_are_honoured(plastic):
    fit = fit_table(plastic, "cook-torrance", fixed={"fresnel": "schlick"},
                    bounds={"alpha": (0.2, 0.5)}, starts=1, samples=3000)
    assert 0.2 <= fit.params["alpha"] <= 0.5
    assert fit.params["alpha"] == pytest.approx(0.2, abs=1e-6)   # the minimum lies below
    assert fit.bounds["alpha"] == [0.2, 0.5]
    with pytest.raises(ParameterError, match="does not overlap"):
        fit_table(plastic, "cook-torrance", bounds={"alpha": (20, 30)})


# -- noise ----------------------------------------------------------------------------------
@pytest.mark.parametrize("rel", [0.01, 0.05])
def test_fitted_error_matches_the_noise_level(rel):
    table = table_of("cook-torrance", noise=rel, seed=7, truth=True, **PLASTIC)
    fit = fit_table(table, "cook-torrance", fixed={"fresnel": "schlick"}, starts=1,
                    samples=None)
    # value = f (1 + rel N(0,1)): the relative L2 residual of a good fit is rel itself ...
    assert 0.85 * rel < fit.errors["relative"] < 1.15 * rel
    # ... and the metric that of the noise alone, cbrt(f cos (1 + rel N)) - cbrt(f cos)
    rows = table.valid
    ci = table.wi[rows, 2][:, None]
    noise_only = (metric_transform(table.value[rows] * ci)
                  - metric_transform(table.truth[rows] * ci))
    assert fit.errors["metric"] <= np.sqrt(np.mean(noise_only ** 2))      # least squares
    assert fit.errors["metric"] > 0.95 * np.sqrt(np.mean(noise_only ** 2))
    # the fit is much closer to the noise-free values than the noisy samples are
    assert fit.errors["relative_truth"] < 0.2 * rel
    assert fit.params["alpha"] == pytest.approx(0.15, rel=5 * rel / 10)
    np.testing.assert_allclose(fit.params["reflectance"], [0.5, 0.2, 0.1], rtol=rel / 2)


def test_same_seed_same_fit_other_seed_other_subsample(plastic):
    a = fit_table(plastic, "lambert", samples=500, seed=3)
    b = fit_table(plastic, "lambert", samples=500, seed=3)
    c = fit_table(plastic, "lambert", samples=500, seed=4)
    assert np.array_equal(a.params["reflectance"], b.params["reflectance"])
    assert not np.array_equal(a.params["reflectance"], c.params["reflectance"])


# -- several starts -------------------------------------------------------------------------
def test_several_starts_find_the_global_minimum_where_one_does_not():
    # The exact dielectric Fresnel term of η and 1/η agree at normal incidence, and η = 1
    # (F = 0) is a ridge between them: a start below 1 stays below.
    params = dict(alpha=0.2, fresnel="dielectric", eta=1.5, reflectance=0.3)
    table = table_of("cook-torrance", **params)
    fixed = {"fresnel": "dielectric"}
    one = fit_table(table, "cook-torrance", fixed=fixed, starts=[{"eta": 0.6}], samples=1500)
    assert np.all(one.params["eta"] < 1) and one.errors["metric"] > 0.05
    many = fit_table(table, "cook-torrance", fixed=fixed, starts=4, samples=1500)
    np.testing.assert_allclose(many.params["eta"], 1.5, rtol=1e-3)
    assert many.params["alpha"] == pytest.approx(0.2, rel=1e-3)
    assert many.errors["metric"] < 1e-6
    metrics = [s["metric"] for s in many.starts]
    assert len(metrics) == 4 and many.best == int(np.argmin(metrics))
    assert max(metrics) > 0.05           # some starts did end in the other basin
    assert many.evaluations == sum(s["evaluations"] for s in many.starts)


def test_identical_starts_are_run_once(plastic):
    fit = fit_table(plastic, "lambert", starts=5, samples=500)   # no shape parameter
    assert len(fit.starts) == 1


# -- metrics and errors ---------------------------------------------------------------------
def test_metric_transforms():
    x = np.array([-8.0, 0.0, 1e-9, 27.0])
    np.testing.assert_allclose(metric_transform(x, "cbrt-cos"), [-2, 0, 1e-3, 3])
    np.testing.assert_allclose(metric_transform(x, "log-cos"), np.sign(x) * np.log1p(abs(x)))
    np.testing.assert_array_equal(metric_transform(x, "linear-cos"), x)
    with pytest.raises(ParameterError, match="metric"):
        metric_transform(x, "l2")


@pytest.mark.parametrize("metric", ["log-cos", "linear-cos"])
def test_other_metrics_recover_noise_free_parameters(plastic, metric):
    fit = fit_table(plastic, "cook-torrance", fixed={"fresnel": "schlick"}, metric=metric,
                    starts=1, samples=6000)
    assert fit.params["alpha"] == pytest.approx(0.15, rel=1e-3)


def test_fit_errors_against_independent_sums():
    rng = np.random.default_rng(5)
    wi = np.tile([[0.6, 0.0, 0.8]], (4, 1))
    wo = np.array([[0, 0, 1.0], [-0.6, 0, 0.8], [0.0, 0.6, 0.8], [0.8, 0, 0.6]])
    value = rng.uniform(0.1, 0.3, (4, 3))
    table = Table(wi, wo, value, np.array([True, True, True, False]))
    m = make_brdf("lambert", reflectance=0.5)
    e = fit_errors(table, m)
    diff = 0.5 / np.pi - value[:3]
    assert e["rms"] == pytest.approx(np.sqrt(np.mean(diff ** 2)))
    assert e["relative"] == pytest.approx(np.linalg.norm(diff) / np.linalg.norm(value[:3]))
    r = np.cbrt(0.5 / np.pi * 0.8) - np.cbrt(value[:3] * 0.8)
    assert e["metric"] == pytest.approx(np.sqrt(np.mean(r ** 2)))
    assert e["samples"] == 3


def test_bad_input_to_fit_table(plastic):
    with pytest.raises(ParameterError, match="unknown model"):
        fit_table(plastic, "cook-torrence")
    with pytest.raises(ParameterError, match="no parameter 'beta'"):
        fit_table(plastic, "ward", fixed={"beta": 1})
    with pytest.raises(ParameterError, match="metric"):
        fit_table(plastic, "ward", metric="l1")
    with pytest.raises(ParameterError, match="starts"):
        fit_table(plastic, "ward", starts=0)
    with pytest.raises(ParameterError, match="nothing|no parameter left"):
        fit_table(plastic, "lambert", fixed={"reflectance": 0.5})
    w = plastic.wi[:3]
    with pytest.raises(InputError, match="no valid samples"):
        fit_table(Table(w, w, np.ones((3, 3)), np.zeros(3, bool)), "lambert")
    value = np.ones((3, 3))
    value[1, 2] = np.nan
    with pytest.raises(InputError, match="NaN"):
        fit_table(Table(w, w, value, np.ones(3, bool)), "lambert")


# -- ΔE of rendered spheres -----------------------------------------------------------------
def test_sphere_delta_e():
    a = make_brdf("cook-torrance", **PLASTIC)
    same = sphere_delta_e(a, a, size=24)
    assert same["mean"] == 0 and same["max"] == 0 and same["pixels"] > 100
    near = sphere_delta_e(a, a.replace(alpha=0.16), size=24)
    far = sphere_delta_e(a, a.replace(alpha=0.4), size=24)
    assert 0 < near["mean"] < far["mean"] and far["max"] > 1


# -- the plot -------------------------------------------------------------------------------
def test_plot_is_not_blank_and_samples_lie_near_the_plane(plastic):
    from brdfviz.plots.fit import MAX_DEVIATION_DEG, plane_samples, plot_fit
    rows, s, dev, theta = plane_samples(plastic, 45)
    assert len(rows) > 50 and np.all(dev <= MAX_DEVIATION_DEG)
    theta_i = np.degrees(np.arccos(plastic.wi[rows, 2]))
    assert abs(theta - 45) < 1 and np.all(np.abs(theta_i - theta) <= MAX_DEVIATION_DEG + 1e-9)
    assert np.degrees(s).min() < -60 and np.degrees(s).max() > 60     # spread along it
    # a Blinn-Phong lobe's brightest sample near the plane is at the mirror, θo = +θi
    lobe = table_of("blinn-phong-normalized", reflectance=0.1, specular=0.5, n=300)
    rows_l, s_l, _, _ = plane_samples(lobe, 45)
    peak = np.argmax(lobe.value[rows_l].mean(axis=1))
    assert np.degrees(s_l[peak]) == pytest.approx(45, abs=2 * MAX_DEVIATION_DEG)
    fit = fit_table(plastic, "blinn-phong-normalized", starts=1, samples=2000)
    fig = plot_fit(plastic, [fit], theta_i_deg=(20, 60), truth=make_brdf("cook-torrance",
                                                                         **PLASTIC))
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    assert len(fig.axes) == 4
    assert img.std() > 20 and len(np.unique(img.reshape(-1, 3), axis=0)) > 200
    red = (img[..., 0] > 150) & (img[..., 1] < 90) & (img[..., 2] < 90)
    assert red.sum() > 200                  # the fitted line (first colour) is drawn


# -- the command line -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def noisy_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("fit") / "plastic.npz"
    write_table(table_of("cook-torrance", noise=0.02, seed=3, **PLASTIC), path)
    return path


def test_cli_fit_json(noisy_file, tmp_path):
    png = tmp_path / "fit.png"
    res = ok("fit", noisy_file, "cook-torrance", "lambert", "-p", "fresnel=schlick",
             "--starts", "2", "--subsample", "5000", "--json", "--plot-out", png)
    out = json.loads(res.stdout)
    ct, lam = out["fits"]
    assert ct["model"] == "cook-torrance" and ct["params"]["fresnel"] == "schlick"
    assert ct["params"]["alpha"] == pytest.approx(0.15, rel=0.03)
    assert 0.015 < ct["errors"]["relative"] < 0.025          # the 2 % noise
    assert ct["samples"] == 5000 and len(ct["starts"]) == 2
    assert out["table"]["valid"] == ct["errors"]["samples"]
    assert lam["errors"]["metric"] > 5 * ct["errors"]["metric"]
    assert ct["delta_e"]["mean"] < lam["delta_e"]["mean"]
    assert png.stat().st_size > 10_000


def test_cli_fit_text(noisy_file):
    res = ok("fit", noisy_file, "ward", "--starts", "1", "--subsample", "3000",
             "--no-delta-e")
    text = res.stdout
    assert "ward" in text and "alpha" in text and "relative" in text and "ΔE2000" not in text


def test_cli_bad_input(noisy_file, tmp_path):
    assert_one_line_error(run("fit", noisy_file, "cook-torrence"), "unknown model",
                          "cook-torrance")
    assert_one_line_error(run("fit", tmp_path / "missing.npz", "ward"), "does not exist")
    garbage = tmp_path / "garbage.binary"
    garbage.write_bytes(b"\x00" * 100)
    assert_one_line_error(run("fit", garbage, "ward"), "garbage.binary")
    assert_one_line_error(run("fit", tmp_path / "t.txt", "ward"), "t.txt")
    empty = tmp_path / "empty.npz"
    w = np.array([[0, 0, 1.0], [0.6, 0, 0.8]])
    write_table(Table(w, w, np.zeros((2, 3)), np.zeros(2, bool)), empty)
    assert_one_line_error(run("fit", empty, "lambert"), "no valid samples")
    assert_one_line_error(run("fit", noisy_file, "ward", "-p", "beta=1"), "beta")
    assert_one_line_error(run("fit", noisy_file, "ward", "-p", "alpha=-1"), "alpha")
    assert_one_line_error(run("fit", noisy_file, "ward", "--bound", "alpha=1"), "--bound")
    assert_one_line_error(run("fit", noisy_file, "ward", "--plot-out", tmp_path / "x.jpg"),
                          "--plot-out")
    assert_one_line_error(run("fit", noisy_file, "ward", "--plot-out",
                              tmp_path / "nodir" / "x.png"), "does not exist")
    assert_one_line_error(run("fit", noisy_file, "ward", "--out", tmp_path / "x.json"),
                          "--out", "toml")
    assert_one_line_error(run("fit", noisy_file), "no model to fit", "MODEL")
    assert_one_line_error(run("fit", noisy_file, noisy_file), "is a table")
    assert not (tmp_path / "x.jpg").exists()
