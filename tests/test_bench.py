"""brdfviz bench: the studies measure real runs (errors fall as the knobs rise, float64 matches
the reference), the report has every study, the plots are not blank, the Pareto helper,
and bad input through the CLI."""

import json
import os

import numpy as np
import pytest

from brdfviz.bench import STUDIES, annotate, run_bench, select_studies, study_settings
from brdfviz.bench.pareto import dominated_by, pareto_front, position
from brdfviz.errors import ParameterError

from conftest import assert_one_line_error, run

#: tiny settings: every study in a few seconds
TINY = {
    "shading": {"size": 48, "tessellations": (8, 32), "repeat": 1},
    "tabulated": {"dims": ((8, 8, 16), (16, 16, 32)), "n": 4000, "repeat": 1},
    "albedo": {"theta_deg": (0, 60, 89), "orders": (2, 4, 8), "samples": (256, 4096),
               "seeds": 2, "reference_order": 24, "check_order": 16, "repeat": 1},
    "spectral": {"bands": (3, 4, 16, 81), "patches": 6, "width": 40, "height": 12,
                 "repeat": 1},
    "precision": {"n": 2000, "repeat": 1,
                  "models": ("lambert", "cook-torrance ggx schlick", "ward",
                             "phong-normalized n = 1e6")},
    "sampling": {"theta_deg": (0, 80), "samples": (256, 4096), "seeds": 2,
                 "reference_order": 16, "check_order": 8, "lobes": ("broad", "sharp")},
    "threads": {"n": 1 << 15, "repeat": 1, "chunks": (0,), "busy": False,
                "crossover_models": ("lambert",), "crossover_top": 4},
    "plan": {"size": 32, "repeat": 1},
    "stability": {},
}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    steps = []
    rep = run_bench(out, quick=True, settings=TINY,
                    progress=lambda done, total, label: steps.append((done, total, label)))
    rep["_steps"] = steps
    rep["_out"] = out
    return rep


def study(report, name):
    s = report["studies"][name]
    if s["status"] == "failed":
        pytest.fail(f"{name} failed: {s['traceback']}")
    if s["status"] != "ok":
        pytest.skip(f"{name}: {s['reason']}")
    return s


def panel(s, key):
    return next(p for p in s["panels"] if p["key"] == key)


def errors_by(rows, series):
    rows = [r for r in rows if r["series"] == series]
    return [r["error"] for r in sorted(rows, key=lambda r: r["knob"])]


# -- the report ------------------------------------------------------------------------------

def test_report_has_every_study(report):
    out = report["_out"]
    doc = json.loads((out / "report.json").read_text())
    assert list(doc["studies"]) == list(STUDIES)
    md = (out / "report.md").read_text()
    for name, s in doc["studies"].items():
        assert s["status"] in ("ok", "not available"), (name, s.get("traceback"))
        assert f"(`{name}`)" in md
        if s["status"] != "ok":
            assert "Not available yet" in md and s["reason"]
    assert doc["meta"]["mode"] == "quick"


def test_progress_reaches_the_end(report):
    steps = report["_steps"]
    done = [d for d, _, _ in steps]
    assert done == sorted(done) and done[-1] == steps[-1][1]


def test_plots_are_not_blank(report):
    from PIL import Image
    for name, s in report["studies"].items():
        path = report["_out"] / f"{name}.png"
        if s["status"] != "ok" or s.get("kind") in ("table", "threads"):   # tables, no plot
            assert not path.exists()
            continue
        img = np.asarray(Image.open(path).convert("L"), dtype=float)
        assert img.shape[0] > 300 and img.shape[1] > 500
        assert img.std() > 5, name                       # more than a blank page
        assert (img < 100).mean() > 0.005, name           # there are dark marks: points, text


def test_every_default_is_found_and_judged(report):
    for name, s in report["studies"].items():
        if s["status"] != "ok" or s.get("kind") in ("table", "threads"):   # no knob panels
            continue
        for p in s["panels"]:
            assert p["verdicts"], (name, p["name"])
            for v in p["verdicts"]:
                assert v["position"] in ("on", "near", "off")
                assert any(r["setting"] == v["default"] for r in p["rows"])
            assert all(r["position"] in ("on", "near", "off") for r in p["rows"])
            assert any(r["position"] == "on" for r in p["rows"]), (name, p["name"], p["rows"])
            bad = [r for r in p["rows"] if not (r["time_s"] > 0 and r["error"] >= 0)]
            assert not bad, (name, p["name"], bad)


# -- the studies measure what they say -------------------------------------------------------

def test_albedo_errors_fall_as_the_knobs_rise(report):
    s = study(report, "albedo")
    for p in s["panels"]:
        quad = errors_by(p["rows"], "quadrature")
        assert all(a > b for a, b in zip(quad, quad[1:])), (p["name"], quad)
        mc = errors_by(p["rows"], "Monte Carlo")
        # Lambert's own (cosine) sampling has weights ρ: its error is rounding, at every count
        assert mc[-1] < mc[0] or max(mc) < 1e-11, (p["name"], mc)
    diffuse = panel(s, "diffuse")
    assert "closed form" in diffuse["reference"]
    # order 8 integrates a Lambertian lobe to ~1e-8 at these angles (measured: 1.1e-8)
    assert errors_by(diffuse["rows"], "quadrature")[-1] < 1e-6


def test_albedo_reference_is_the_closed_form_for_lambert():
    """The study's diffuse reference is ρ; the quadrature converges to it independently."""
    from brdfviz import make_brdf
    from brdfviz.radiometry import albedo
    a = albedo(make_brdf("lambert", reflectance=0.8), np.radians([0, 60, 89]), order=24)
    assert np.allclose(a.value, 0.8, rtol=1e-12)


def test_spectral_errors_fall_with_more_bands(report):
    s = study(report, "spectral")
    assert [p["key"] for p in s["panels"]] == ["A", "D65", "F11"]
    for p in s["panels"]:
        bands = errors_by(p["rows"], "bands")
        assert bands[0] > bands[1] > bands[2], (p["name"], bands)
        assert all(r["max_delta_e"] >= r["error"] for r in p["rows"])
    # RGB mode is exact for a white patch (its reflectance is computed under D65)
    d65 = panel(s, "D65")
    rgb = next(r for r in d65["rows"] if r["series"] == "RGB")
    assert rgb["white_delta_e"] < 1e-6


def test_precision_float64_matches_the_reference(report):
    s = study(report, "precision")
    assert len(s["panels"]) == len(TINY["precision"]["models"])
    for p in s["panels"]:
        rows = {r["setting"]: r for r in p["rows"]}
        f64, f32 = rows["numba float64"], rows["numba float32"]
        assert f64["error"] <= 1e-12, (p["name"], f64)
        assert f32["random_error"] > f64["random_error"]
        if "1e6" not in p["name"]:                   # cos^1e6 amplifies float32 rounding
            assert f32["random_error"] < 1e-4, (p["name"], f32)
        assert p["verdicts"][0]["default"] == "numba float64"


def test_plan_images_are_identical_and_faster(report):
    s = study(report, "plan")
    for p in s["panels"]:
        plan, full = p["rows"]
        assert plan["identical"] and full["identical"]
        assert plan["error"] == 0 and full["error"] == 0
        assert len(plan["terms"].split(", ")) < len(full["terms"].split(", "))


def test_shading_errors_fall_with_tessellation(report):
    s = study(report, "shading")
    for key in ("delta_e", "peak"):
        p = panel(s, key)
        for strategy in ("flat", "gouraud", "phong"):
            e = errors_by(p["rows"], strategy)
            assert e[-1] < e[0], (key, strategy, e)
    de = panel(s, "delta_e")
    coarse = {r["series"]: r["error"] for r in de["rows"] if r["knob"] == 32}
    assert coarse["phong"] < coarse["flat"]            # per pixel beats once per triangle
    assert s["joint_verdicts"] and s["joint_verdicts"][0]["objectives"][0] == "time"


def test_tabulated_error_falls_with_resolution(report):
    s = study(report, "tabulated")
    p = panel(s, "time")
    for lookup in ("nearest", "trilinear"):
        e = errors_by(p["rows"], lookup)
        assert e[-1] < e[0], (lookup, e)
    sizes = sorted({r["bytes"] for r in p["rows"]})
    assert sizes[1] == pytest.approx(8 * sizes[0], rel=0.01)   # 2x in each of 3 dimensions


def test_sampling_study(report):
    """The model's own sampling beats the model-blind mixture at every count on the sharp
    lobe, every strategy's error falls with the samples, and the default is on the front
    on every lobe."""
    s = study(report, "sampling")
    sharp = panel(s, "sharp")
    for strategy in ("uniform", "cosine", "mixture", "model"):
        e = errors_by(sharp["rows"], strategy)
        assert len(e) == 3 and e[-1] < e[0], (strategy, e)
    model, mixture = errors_by(sharp["rows"], "model"), errors_by(sharp["rows"], "mixture")
    assert all(a < b / 10 for a, b in zip(model, mixture)), (model, mixture)
    for p in s["panels"]:
        assert p["verdicts"][0]["position"] == "on", (p["name"], p["verdicts"])
        for r in p["rows"]:
            # model sampling measures its σ: its realized errors are a few standard errors
            if r["series"] == "model":
                assert r["realized_error"] < 4 * r["error"], r
    uniform = errors_by(sharp["rows"], "uniform")
    assert uniform[0] > 0.3, uniform     # 256 uniform directions all but miss a GGX α = 0.01 lobe
    need = sharp["samples_for_1_percent"]
    assert need["model"] * 100 < need["mixture"], need
    assert any("samples for a 1% standard error" in n for n in s["notes"])


def test_threads_study(report):
    """The thread study: a rate per setting and layer (one thread, all threads, the library's
    choice), each setting measured beside the one-thread row; the crossover table per N."""
    s = study(report, "threads")
    rows = [r for r in s["threads"] if r["rate"] is not None]
    assert {r["layer"] for r in rows} >= {"workqueue (the library's)", "omp"}
    from brdfviz.kernels.cores import layer
    assert (s["layer"], s["chosen_by"]) == layer()      # this process's (tests/test_cores.py
    #                                                     holds the layer a fresh one takes)
    for layer in {r["layer"] for r in rows}:
        mine = {r["setting"]: r for r in rows if r["layer"] == layer}
        assert "library" in mine and mine["1 thread"]["vs_one_thread"] == 1.0
        assert all(r["rate"] > 0 for r in mine.values())
        choice = mine["library"]["library"]     # one thread when other processes hold the cores
        assert choice["parallel"] is True and choice["threads"] >= 1
    (cross,) = s["crossover"]
    assert cross["model"] == "lambert" and cross["n"] == [1, 4, 16]
    assert all(t > 0 for t in cross["numpy_s"] + cross["numba_s"])
    md = (report["_out"] / "report.md").read_text()
    assert "× one thread" in md and "crossover" in md and s["verdict"] in md
    assert f"numba's `{s['layer']}` threading layer (chosen by {s['chosen_by']})" in md


def test_stability_table(report):
    s = study(report, "stability")
    from brdfviz.brdf import BRDF_MODELS
    assert [(r["model"], r["backend"]) for r in s["rows"]] == \
        [(m, b) for m in BRDF_MODELS for b in ("numba", "numpy")]
    for r in s["rows"]:
        assert list(r["cells"]) == s["cases"]
        for case, cell in r["cells"].items():
            assert cell["status"] in ("ok", "error", "fail", "n/a")
            assert cell["text"].startswith({"ok": "finite", "error": "error:", "fail": "FAIL",
                                             "n/a": "n/a"}[cell["status"]])
        # NaN input is refused with the library's own error, never returned
        if r["model"] != "tabulated":
            assert r["cells"]["NaN input"]["status"] == "error", r
        if r["model"] in ("phong", "blinn-phong", "phong-normalized"):
            assert r["cells"]["exponent 1e6"]["status"] == "ok", r
        if r["model"] in ("cook-torrance", "ward"):
            assert r["cells"]["α = 1e-5"]["status"] == "ok", r
        if r["model"] == "lambert":
            assert r["cells"]["exponent 1e6"]["status"] == "n/a"
    assert s["counts"]["ok"] > 0


def test_stability_cell_fails_on_a_silent_nan():
    """A model that returns NaN for a hard input fails its cell (the check is not vacuous)."""
    from brdfviz import make_brdf
    from brdfviz.bench import stability
    good = make_brdf("lambert")

    class Broken:
        def f(self, wi, wo, backend="numba"):
            out = good.f(wi, wo, backend=backend)
            return np.where(np.asarray(wi)[..., 2:3] == 0, np.nan, out)

        f_cos = f

    sets = stability.direction_sets()
    wi, wo = sets["grazing (cos θ = 0)"]
    assert stability._directions_cell([("lambert", good)], wi, wo, "numpy")["status"] == "ok"
    cell = stability._directions_cell([("broken", Broken())], wi, wo, "numpy")
    assert cell["status"] == "fail" and "non-finite" in cell["text"]


# -- the Pareto helper -----------------------------------------------------------------------

def test_pareto_front_on_hand_made_points():
    t = [1.0, 2.0, 3.0, 2.5, 4.0]
    e = [1e-1, 1e-3, 1e-6, 1e-2, 1e-6]
    assert pareto_front(t, e).tolist() == [True, True, True, False, False]
    assert dominated_by(3, t, e) == [1]                 # 2.0 s / 1e-3 beats 2.5 s / 1e-2
    assert dominated_by(4, t, e) == [2]                 # same error, 1.33x faster
    assert [position(i, t, e) for i in range(5)] == ["on", "on", "on", "off", "off"]


def test_pareto_floor_and_margins():
    # below the floor two errors are equal: the faster point wins
    assert pareto_front([1.0, 2.0], [1e-15, 1e-17], floor=1e-14).tolist() == [True, False]
    assert pareto_front([1.0, 2.0], [1e-15, 1e-17]).tolist() == [True, True]
    # 10 % slower at the same error: near, not off
    assert position(1, [1.0, 1.1], [1e-3, 1e-3]) == "near"
    # 5 % slower but 4x more accurate beats the point (timing noise is not an alibi)
    assert position(0, [1.0, 1.05], [4e-3, 1e-3]) == "off"
    assert position(0, [1.0, 1.05], [1.5e-3, 1e-3]) == "on"
    # equal errors (two exact settings, or both at the floor) within the timing noise: the
    # faster is on the front, the slower near it; equal is not "2x more accurate"
    assert [position(i, [1.0, 1.05], [0.0, 0.0]) for i in (0, 1)] == ["on", "near"]
    assert [position(i, [1.0, 1.05], [1e-17, 1e-16], floor=1e-15) for i in (0, 1)] == \
        ["on", "near"]
    # several errors: better in one, worse in another is no domination
    assert position(0, [2.0, 1.0], [[1e-3, 1e-6], [1e-4, 1e-2]]) == "on"
    with pytest.raises(ParameterError):
        pareto_front([1.0, np.nan], [1.0, 1.0])


def test_annotate_judges_a_default_within_its_series():
    rows = [{"setting": "fast", "series": "a", "time_s": 1.0, "error": 1e-6},
            {"setting": "slow", "series": "b", "time_s": 5.0, "error": 1e-3},
            {"setting": "slower", "series": "b", "time_s": 9.0, "error": 1e-4}]
    s = {"panels": [{"rows": rows, "floor": 0.0,
                     "defaults": ["slow", {"setting": "slower", "within": "b"}]}]}
    annotate(s)
    v = {x["default"]: x for x in s["panels"][0]["verdicts"]}
    assert v["slow"]["position"] == "off" and v["slow"]["dominated_by"] == ["fast"]
    assert v["slower"]["position"] == "on" and v["slower"]["within"] == "b"


# -- settings and the command line -----------------------------------------------------------

def test_select_and_settings():
    assert select_studies(None) == list(STUDIES)
    assert select_studies(["plan", "albedo"]) == ["albedo", "plan"]   # the report's order
    with pytest.raises(ParameterError, match="unknown study 'nope'"):
        select_studies("albedo,nope")
    with pytest.raises(ParameterError, match="unknown setting"):
        study_settings("albedo", overrides={"order": 3})
    assert study_settings("plan", quick=True)["size"] < study_settings("plan")["size"]


def test_cli_lists_the_library_studies():
    from brdfviz_cli.bench import STUDY_NAMES
    assert tuple(STUDY_NAMES) == tuple(STUDIES)


def test_cli_bad_only(tmp_path):
    assert_one_line_error(run("bench", "--only", "albedo,speed", "--out", tmp_path / "b"),
                          "unknown study 'speed'", "albedo")
    assert not (tmp_path / "b").exists()


def test_cli_bad_out(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    assert_one_line_error(run("bench", "--only", "plan", "--out", f), "not a directory")


def test_cli_runs_one_study(tmp_path):
    result = run("bench", "--quick", "--only", "plan", "--out", tmp_path / "b", "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert list(doc["studies"]) == ["plan"]
    assert os.path.exists(tmp_path / "b" / "plan.png")
    assert "plan: " in result.stderr                   # the progress went to stderr


def test_a_missing_subject_is_reported_not_faked(tmp_path, monkeypatch):
    from brdfviz.bench import NotAvailable, shading

    def missing():
        raise NotAvailable("the rasterizer is not in the library yet")
    monkeypatch.setattr(shading, "_raster", missing)
    rep = run_bench(tmp_path, only="shading", settings={"shading": TINY["shading"]})
    s = rep["studies"]["shading"]
    assert s["status"] == "not available" and "rasterizer" in s["reason"]
    assert "Not available yet:** the rasterizer" in (tmp_path / "report.md").read_text()
    assert not (tmp_path / "shading.png").exists()


def test_a_stop_signal_turned_into_an_error_stops_the_bench(tmp_path, monkeypatch):
    """A stop signal taken while an extension module initialises comes back as that
    module's ImportError, raised from the interrupt: the bench stops (the CLI's one line,
    exit 2) instead of reporting a failed study and running on."""
    from brdfviz.bench import plan

    def interrupted(s, tick):
        try:
            raise KeyboardInterrupt("SIGTERM")
        except KeyboardInterrupt as stop:
            raise ImportError("initialization failed") from stop
    monkeypatch.setattr(plan, "run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_bench(tmp_path, only="plan,stability",
                  settings={"stability": {"models": ("lambert",)}})
    assert not (tmp_path / "report.md").exists()


def test_a_failing_study_keeps_the_others(tmp_path, monkeypatch):
    from brdfviz.bench import plan

    def broken(s, tick):
        raise ZeroDivisionError("boom")
    monkeypatch.setattr(plan, "run", broken)
    rep = run_bench(tmp_path, only="plan,stability",
                    settings={"stability": {"models": ("lambert",)}})
    assert rep["studies"]["plan"]["status"] == "failed"
    assert "ZeroDivisionError: boom" in rep["studies"]["plan"]["reason"]
    assert rep["studies"]["stability"]["status"] == "ok"
    assert "**Failed:** ZeroDivisionError: boom" in (tmp_path / "report.md").read_text()
    result = run("bench", "--only", "plan", "--out", tmp_path / "cli", "--quiet")
    assert result.exit_code == 1
    assert "study plan failed: ZeroDivisionError: boom" in result.stderr
    assert (tmp_path / "cli" / "report.md").exists()
