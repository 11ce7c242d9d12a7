"""``brdfviz explore``: the material editor, the table directory and the views without a
browser, then the running application in headless Chromium (Debian's ``chromium``, driven by
Playwright; no browser is downloaded): sliders, menus, tables, downloads, refused paths, the
loopback socket and the page's console."""

import base64
import io
import json
import math
import os
import queue
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from brdfviz import make_brdf
from brdfviz.brdf import BRDF_MODELS, brdf_from_dict
from brdfviz.errors import InputError, ParameterError
from brdfviz.explorer import controls as ctl
from brdfviz.explorer import materials_from_args
from brdfviz.explorer.tables import PathRefused, TableDirectory
from brdfviz.explorer import views

from conftest import assert_one_line_error, run

ROOT = Path(__file__).resolve().parents[1]
MATERIALS = ROOT / "data" / "materials"


# -- the material editor --------------------------------------------------------------------------
class TestSliderScale:
    def test_value(self):
        assert ctl.slider_scale(1e-5, 10) == "log"            # alpha: six decades
        assert ctl.slider_scale(0, 1e6) == "log1p"            # exponents from 0
        assert ctl.slider_scale(0, 1) == "linear"
        assert ctl.slider_scale(1e-3, 10) == "log"
        assert ctl.slider_scale(0, 90) == "linear"

    def test_round_trip(self):
        for scale in ("log", "log1p", "linear"):
            for x in (1e-5, 0.1, 1.0, 37.0, 1e6):
                s = ctl.to_slider(scale, x)
                assert math.isclose(ctl.from_slider(scale, s), x, rel_tol=1e-12)

    def test_ends_and_nan(self):
        c = ctl.controls(ctl.default_spec("cook-torrance"))[2]
        assert c["path"] == "alpha"
        assert ctl.slider_value(c, -99) == 1e-5 and ctl.slider_value(c, 99) == 10
        with pytest.raises(ParameterError, match="finite"):
            ctl.apply_edit(ctl.default_spec("cook-torrance"), "alpha", float("nan"))


class TestControls:
    @pytest.mark.parametrize("model", [m for m in BRDF_MODELS if m not in ("sum", "tabulated")])
    def test_every_parameter(self, model):
        """One control per declared parameter (three for a colour outside [0, 1])."""
        spec = ctl.default_spec(model)
        cs = {c["path"]: c for c in ctl.controls(spec)}
        for p in BRDF_MODELS[model].PARAMS:
            if p.kind == "color" and not (p.low == 0 and p.high == 1):
                assert {f"{p.name}.{k}" for k in range(3)} <= set(cs)
                assert cs[f"{p.name}.0"]["type"] == "slider"
                continue
            c = cs[p.name]
            expected = {"choice": "select", "color": "color", "scalar": "slider",
                        "optional": "optional"}[p.kind]
            assert c["type"] == expected, (p.name, c)
            if p.kind == "choice":
                assert c["items"] == list(p.choices)
            if p.kind in ("scalar", "optional"):
                assert c["low"] == p.low and c["high"] == p.high and c["unit"] == p.unit
                assert c["scale"] == ctl.slider_scale(p.low, p.high)

    def test_sum_and_table(self, tmp_path):
        spec = ctl.default_spec("sum")
        paths = [c["path"] for c in ctl.controls(spec)]
        assert paths[:3] == ["model", "c1", "c1.model"] and "c2.alpha" in paths
        assert paths[-1] == "components"
        assert "tabulated" not in ctl.controls(spec)[0]["items"]    # no table directory
        listing = {"t.csv": str(tmp_path / "t.csv")}
        assert "tabulated" in ctl.controls(spec, tables=listing)[0]["items"]

    def test_colour_picker(self):
        """The picker's sRGB becomes linear through colour-science's sRGB decoding."""
        from brdfviz.spectra import import_colour
        colour = import_colour()
        new = ctl.apply_edit(ctl.default_spec("lambert"), "reflectance", "#80c0ff")
        want = colour.cctf_decoding(np.array([128, 192, 255]) / 255, function="sRGB")
        np.testing.assert_allclose(new["reflectance"], want, rtol=1e-5)
        assert ctl.hex_of_linear(want) == "#80c0ff"
        with pytest.raises(ParameterError, match="#rrggbb"):
            ctl.apply_edit(ctl.default_spec("lambert"), "reflectance", "red")


class TestApplyEdit:
    def test_value(self):
        spec = ctl.apply_edit(ctl.default_spec("phong-normalized"), "n", math.log10(1 + 200))
        assert spec["n"] == 200.0
        spec = ctl.apply_edit(ctl.default_spec("cook-torrance"), "eta.1", 0.0)   # log10 1
        assert spec["eta"] == [1.5, 1.0, 1.5]
        assert ctl.build(spec).eta.tolist() == [1.5, 1.0, 1.5]

    def test_refused(self):
        """ρd + ρs > 1 of a normalized lobe: the model refuses, the caller keeps the old."""
        spec = {"model": "phong-normalized", "reflectance": 0.5, "specular": 0.4, "n": 20.0}
        with pytest.raises(ParameterError):
            ctl.apply_edit(spec, "specular", "#ffffff")
        with pytest.raises(ParameterError, match="no control"):
            ctl.apply_edit(spec, "path", "x.csv")
        with pytest.raises(ParameterError, match="not one of"):
            ctl.apply_edit(spec, "model", "nonsense")

    def test_optional_and_switch(self):
        spec = ctl.apply_edit(ctl.default_spec("ward"), "alpha_x", True)
        assert spec["alpha_x"] == pytest.approx(0.1)
        spec = ctl.apply_edit(spec, "alpha_x", math.log10(0.3))
        assert spec["alpha_x"] == pytest.approx(0.3) and ctl.build(spec).alpha_x == spec["alpha_x"]
        assert ctl.apply_edit(spec, "alpha_x", False)["alpha_x"] is None
        moved = ctl.apply_edit({"model": "lambert", "reflectance": [0.6, 0.1, 0.1]}, "model",
                               "oren-nayar")
        assert moved["model"] == "oren-nayar" and moved["reflectance"] == [0.6, 0.1, 0.1]

    def test_components(self):
        spec = ctl.apply_edit(ctl.default_spec("sum"), "c2.alpha", math.log10(0.4))
        assert spec["components"][1]["alpha"] == pytest.approx(0.4)
        more = ctl.add_component(spec)
        assert len(more["components"]) == 3 and ctl.build(more).channels == 3
        fewer = ctl.remove_component(more, "c1")
        assert [c["model"] for c in fewer["components"]] == ["cook-torrance", "lambert"]
        with pytest.raises(ParameterError, match="at least one"):
            ctl.remove_component({"model": "sum", "components": [{"model": "lambert"}]}, "c1")


class TestMaterialToml:
    @pytest.mark.parametrize("spec", [ctl.default_spec(m) for m in BRDF_MODELS
                                      if m != "tabulated"] +
                             [tomllib.loads((MATERIALS / f).read_text())
                              for f in ("gold.toml", "plastic.toml", "brushed-metal.toml")])
    def test_round_trip(self, spec):
        text = ctl.material_toml(spec, header="a header\nof two lines")
        back = tomllib.loads(text)
        assert brdf_from_dict(back) == ctl.build(spec)

    def test_file(self, tmp_path):
        from brdfviz.materials import load_material
        p = tmp_path / "m.toml"
        spec = ctl.apply_edit(ctl.default_spec("cook-torrance"), "fresnel", "schlick")
        p.write_text(ctl.material_toml(spec))
        assert load_material(p) == ctl.build(spec)


class TestTableDirectory:
    @pytest.fixture
    def tree(self, tmp_path):
        root = tmp_path / "tables"
        (root / "sub" / "deeper").mkdir(parents=True)
        for name in ("a.csv", "sub/b.npz", "sub/deeper/c.binary", "notes.txt", ".hidden.csv"):
            (root / name).write_text("x")
        (tmp_path / "secret.csv").write_text("outside")
        os.symlink(tmp_path / "secret.csv", root / "link.csv")
        os.symlink(root / "a.csv", root / "alias.csv")          # inside: allowed
        return root

    def test_value(self, tree):
        d = TableDirectory(tree)
        assert d.names() == ["a.csv", "alias.csv", "sub/b.npz", "sub/deeper/c.binary"]
        assert d.resolve("sub/b.npz") == str(tree / "sub" / "b.npz")

    @pytest.mark.parametrize("name", ["../secret.csv", "link.csv", "notes.txt", ".hidden.csv",
                                      "/etc/passwd", "sub/../../secret.csv", "", None, 3,
                                      "sub/b.npz\x00"])
    def test_refused(self, tree, name):
        with pytest.raises(PathRefused, match="not a table of the explorer's directory"):
            TableDirectory(tree).resolve(name)

    def test_missing(self, tmp_path):
        with pytest.raises(InputError, match="does not exist"):
            TableDirectory(tmp_path / "nope")
        with pytest.raises(PathRefused):
            TableDirectory(None).resolve("a.csv")
        assert TableDirectory(None).names() == []


# -- views ----------------------------------------------------------------------------------------
class TestViews:
    def test_drag_direction(self):
        assert views.drag_direction(0.5, 0.5) == (0.0, 0.0)
        assert views.drag_direction(0.85, 0.5) == (90.0, 0.0)         # the rim, on the right
        assert views.drag_direction(0.5, 0.15) == (90.0, 90.0)        # the rim, at the top
        assert views.drag_direction(0.5, 0.5 + 0.7) == (180.0, 270.0)  # behind, from below
        theta, phi = views.drag_direction(0.5 + 0.35 * math.sin(math.radians(30)), 0.5)
        assert (theta, phi) == pytest.approx((30.0, 0.0))

    @pytest.mark.parametrize("kind", views.LIGHT_TYPES)
    def test_same_irradiance(self, kind):
        """Every light type brings ``irradiance`` to the sphere's centre, from the same side."""
        scene = views.sphere_scene(16)
        light = views.SphereLight(kind=kind, theta=35, phi=120, distance=3.0, irradiance=2.0)
        (lit,) = views.scene_lights(scene, light)
        wi, e = lit.illuminate(np.zeros((1, 3)))
        np.testing.assert_allclose(e, 2.0, rtol=1e-12)
        from brdfviz.sphere import light_direction
        np.testing.assert_allclose(wi[0], light_direction(scene.camera, 35, 120), atol=1e-12)

    def test_sphere_is_render_sphere(self):
        """The sphere view is the library's render, encoded as the CLI encodes it."""
        from dataclasses import replace
        from PIL import Image
        from brdfviz.images import encode_render
        from brdfviz.sphere import render_sphere
        scene = views.sphere_scene(48)
        brdf = make_brdf("cook-torrance", alpha=0.3, fresnel="schlick", f0=0.9)
        light = views.SphereLight(kind="spot", exposure=1.0)
        png, stats = views.sphere_png(scene, brdf, light)
        shown = np.asarray(Image.open(io.BytesIO(png)))
        lit = replace(scene, spheres=(replace(scene.spheres[0], brdf=brdf),),
                      lights=views.scene_lights(scene, light))
        image = render_sphere(lit)
        np.testing.assert_array_equal(shown, encode_render(image, lit, 1.0))
        assert stats["max"] == pytest.approx(image.reshape(-1, 3).max(axis=0).tolist())
        assert shown.std() > 10                                      # not blank

    def test_srgb8_is_encode_render(self):
        """The explorer's sRGB encoding gives encode_render's bytes: a dense sweep of [0, 1.2]
        (every rounding boundary of the 8-bit code is crossed), the OETF's knee, ends, inf
        and tiny values, at several exposures; a NaN is refused as encode_render refuses it."""
        from brdfviz.images import encode_render
        scene = views.sphere_scene(8)
        rng = np.random.default_rng(3)
        values = np.concatenate([np.linspace(0.0, 1.2, 300_000), [0.0031308, 0.0031309, -1.0,
                                 np.inf, -np.inf, 1e-300, 5e-324, 1.0, 0.5], rng.random(30) ** 4])
        image = np.resize(values, (len(values) // 3, 1, 3))
        for ev in (0.0, 1.0, -2.5, 8.0):
            np.testing.assert_array_equal(views.srgb8(image, scene, ev),
                                          encode_render(image, scene, ev))
        bad = image.copy()
        bad[0, 0, 1] = np.nan
        with pytest.raises(InputError, match="NaN"):
            views.srgb8(bad, scene, 0.0)

    def test_raster_strategies_differ(self):
        from PIL import Image
        scene = views.sphere_scene(64)
        brdf = make_brdf("phong", kd=0.2, ks=0.6, p=80)
        pngs = {s: np.asarray(Image.open(io.BytesIO(
            views.raster_png(scene, brdf, views.SphereLight(), s, 8)[0]))).astype(int)
            for s in views.SHADINGS}
        assert np.abs(pngs["flat"] - pngs["phong"]).mean() > 1
        assert np.abs(pngs["gouraud"] - pngs["phong"]).mean() > 0.1

    def test_readout(self):
        r = views.readout(make_brdf("lambert", reflectance=0.3), 60.0)
        assert r["f_mirror"] == pytest.approx([0.3 / math.pi] * 3, rel=1e-12)
        assert r["albedo"] == pytest.approx([0.3] * 3, rel=1e-10)


class TestCoreFree:
    def test_value(self, monkeypatch):
        """Side by side below the number of cores less a half, unless the variable says."""
        from brdfviz.explorer.app import core_free
        monkeypatch.delenv("BRDFVIZ_EXPLORE_OVERLAP", raising=False)
        monkeypatch.setattr(os, "cpu_count", lambda: 2)
        for load, free in ((0.3, True), (1.49, True), (1.5, False), (7.0, False)):
            monkeypatch.setattr(os, "getloadavg", lambda: (load, 0.0, 0.0))
            assert core_free() is free, load
            for forced in ("0", "1"):
                monkeypatch.setenv("BRDFVIZ_EXPLORE_OVERLAP", forced)
                assert core_free() is (forced == "1")
            monkeypatch.setenv("BRDFVIZ_EXPLORE_OVERLAP", "yes")     # not 0 or 1: the load
            assert core_free() is free
            monkeypatch.delenv("BRDFVIZ_EXPLORE_OVERLAP")


class TestLiveLobe:
    def test_normals_and_frames(self):
        from brdfviz.explorer.lobe3d import frame_matrix, vertex_normals
        from brdfviz.plots.lobe import lobe_grid
        wo, faces = lobe_grid(16)
        n = vertex_normals(wo, faces)                  # the unit hemisphere: n = wo inside
        inner = wo[:, 2] > 0.2
        assert np.abs(np.einsum("ij,ij->i", n[inner], wo[inner]) - 1).max() < 2e-3
        d = np.array([0.6, 0.0, 0.8])
        m = frame_matrix(d, 2.0, (1, 2, 3))
        np.testing.assert_allclose(m @ [1, 0, 0, 1], [2.2, 2.0, 4.6, 1.0], atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(m[:3, :3]), 8.0)

    @pytest.mark.parametrize("cos,log", [(False, False), (True, False), (False, True)])
    def test_live_mesh_is_lobe_mesh(self, cos, log, tmp_path):
        """The explorer's lobe (the models' kernels, the grid kept) is the library's lobe_mesh
        (numpy references) to rounding, for a sum, a table and a model at grazing light; a
        resolution below the minimum is refused as lobe_mesh refuses it."""
        from brdfviz.explorer.lobe3d import live_lobe_mesh
        from brdfviz.materials import load_material
        from brdfviz.plots.lobe import lobe_mesh
        from brdfviz.gonio import Instrument, measure
        from brdfviz.tables import write_table
        write_table(measure(make_brdf("cook-torrance", alpha=0.3, reflectance=0.3),
                            Instrument(dims=(8, 8, 16)), seed=0), tmp_path / "t.npz")
        table = make_brdf("tabulated", path=str(tmp_path / "t.npz"))
        for brdf, theta, phi in ((load_material(MATERIALS / "plastic.toml"), 45.0, 0.0),
                                 (table, 30.0, 40.0),
                                 (make_brdf("ward", alpha=0.05), 89.0, 200.0),
                                 (make_brdf("ward", alpha_x=0.1, alpha_y=0.4), 50.0, 30.0)):
            a = live_lobe_mesh(brdf, theta, phi, resolution=24, cos=cos, log=log)
            b = lobe_mesh(brdf, theta, phi, resolution=24, cos=cos, log=log)
            np.testing.assert_array_equal(a.faces, b.faces)
            np.testing.assert_allclose(a.f, b.f, rtol=1e-12, atol=1e-300)
            np.testing.assert_allclose(a.points, b.points, rtol=1e-12, atol=1e-300)
            np.testing.assert_allclose(a.value, b.value, rtol=1e-12, atol=1e-300)
            assert (a.cos, a.log, a.channel, a.isotropic) == (b.cos, b.log, b.channel,
                                                              b.isotropic)
            np.testing.assert_array_equal(a.wi, b.wi)
        with pytest.raises(ParameterError):
            live_lobe_mesh(make_brdf("lambert"), 45.0, resolution=4)

    def test_update_in_place(self):
        from brdfviz.explorer.lobe3d import LiveLobe
        from brdfviz.plots.lobe import lobe_mesh
        b = make_brdf("phong-normalized", reflectance=0.2, specular=0.6, n=40)
        live = LiveLobe((240, 200))
        try:
            live.update([lobe_mesh(b, 30, resolution=16)], ["a"])
            first = live.screenshot().astype(int)
            actors = len(live.plotter.renderer.actors)
            live.update([lobe_mesh(b, 70, resolution=16)], ["a"])
            second = live.screenshot().astype(int)
            np.testing.assert_array_equal(live.frame(), second)     # the page's picture
            assert len(live.plotter.renderer.actors) == actors      # nothing added
            assert np.abs(first - second).mean() > 1 and first.std() > 10
            live.plotter.camera.azimuth = 40                         # the user turns the view
            turned = np.array(live.plotter.camera.position)
            live.update([lobe_mesh(b, 70, resolution=16)], ["a"])
            d = np.array(live.plotter.camera.position) - live.plotter.camera.focal_point
            t = turned - live.plotter.camera.focal_point
            assert np.dot(d, t) / np.linalg.norm(d) / np.linalg.norm(t) > 0.9999
        finally:
            live.close()


# -- the command line -----------------------------------------------------------------------------
class TestCommand:
    def test_help_lists_explore(self):
        r = run("--help")
        assert "explore" in r.output

    def test_missing_directory(self, tmp_path):
        assert_one_line_error(run("explore", "--no-browser", "--tables", tmp_path / "nope"),
                              "--tables", "does not exist")

    def test_port_in_use(self):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            s.listen()
            port = s.getsockname()[1]
            assert_one_line_error(run("explore", "--no-browser", "--port", port),
                                  "--port", f"127.0.0.1:{port}")

    def test_bad_materials(self, tmp_path):
        assert_one_line_error(run("explore", "--no-browser", "nonsense-model"), "unknown model")
        assert_one_line_error(run("explore", "--no-browser", tmp_path / "x.toml"), "x.toml")
        assert_one_line_error(run("explore", "--no-browser", "lambert", "ward", "phong"),
                              "3 materials")

    def test_materials_from_args(self, tmp_path):
        specs = materials_from_args([MATERIALS / "gold.toml", "ward"])
        assert specs[0]["fresnel"] == "conductor" and specs[1] == ctl.default_spec("ward")
        with pytest.raises(InputError, match="does not exist"):
            materials_from_args([tmp_path / "t.binary"])


# -- the application in a browser -----------------------------------------------------------------
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--disable-extensions",
                 "--disable-default-apps", "--no-default-browser-check", "--mute-audio"]
SCREENSHOT = ROOT / "out" / "explore.png"
TIMEOUT_MS = 30000
#: the first draw: on a fresh clone the server compiles numba's kernels first (minutes, busy)
FIRST_DRAW_MS = 900000
#: any later draw: on a fresh clone a draw may compile a kernel first too (a table's, another
#: model's: 20-40 s each under load, while `make test`'s other worker runs the demo)
DRAW_MS = 300000


def _needs_browser():
    pytest.importorskip("playwright", reason="Playwright is a test extra (pip install -e '.[test]')")
    if not os.path.exists(CHROMIUM):
        pytest.skip("Debian's chromium is missing (apt-get install chromium; make test does it)")


def _brdfviz():
    exe = Path(sys.executable).with_name("brdfviz")
    return [str(exe)] if exe.exists() else [sys.executable, "-c",
                                             "from brdfviz_cli.main import cli; cli()"]


def _lines(stream, q):
    for line in stream:
        q.put(line)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The command running on 127.0.0.1 (a free port) with a table directory."""
    _needs_browser()
    from brdfviz.gonio import Instrument, measure
    from brdfviz.tables import write_table
    root = tmp_path_factory.mktemp("explore")
    tables = root / "tables"
    tables.mkdir()
    rough = measure(make_brdf("cook-torrance", alpha=0.3, reflectance=0.3),
                    Instrument(dims=(8, 8, 16)), seed=0)
    write_table(rough, tables / "rough.npz")
    write_table(rough, tables / "rough.csv")
    write_table(measure(make_brdf("lambert", reflectance=0.5), Instrument(), seed=0),
                tables / "lambert.binary")
    (root / "secret.csv").write_text(Path(tables / "rough.csv").read_text())
    os.symlink(root / "secret.csv", tables / "link.csv")
    # the sphere drawn beside the lobe's render whatever the load (the notebook's server
    # below draws it after the lobe)
    proc = subprocess.Popen(_brdfviz() + ["explore", "--no-browser", "--tables", str(tables),
                                          str(MATERIALS / "plastic.toml")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, BRDFVIZ_EXPLORE_OVERLAP="1"))
    out = queue.Queue()
    threading.Thread(target=_lines, args=(proc.stdout, out), daemon=True).start()
    url, deadline = None, time.monotonic() + 120
    seen = []
    while url is None and time.monotonic() < deadline and proc.poll() is None:
        try:
            line = out.get(timeout=0.5)
        except queue.Empty:
            continue
        seen.append(line)
        m = re.match(r"open (http://\S+)", line)
        url = m.group(1) if m else None
    if url is None:
        proc.kill()
        pytest.fail(f"brdfviz explore did not print its URL: {seen} {proc.stderr.read()}")
    yield {"url": url, "port": int(re.search(r":(\d+)/", url).group(1)), "proc": proc,
           "tables": tables, "root": root, "stdout": seen}
    proc.terminate()
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="module")
def browser(site, tmp_path_factory):
    from playwright.sync_api import sync_playwright
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(profile), executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True,
            accept_downloads=True, viewport={"width": 1680, "height": 1400})
        page = context.new_page()
        problems = []
        page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}")
                if m.type in ("error", "warning") else None)
        page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
        page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url}"))
        page.on("response", lambda r: problems.append(f"HTTP {r.status}: {r.url}")
                if r.status >= 400 else None)
        page.set_default_timeout(TIMEOUT_MS)
        page.goto(site["url"])
        _idle(page, FIRST_DRAW_MS)
        yield page, problems
        context.close()


def _idle(page, timeout=DRAW_MS):
    """Wait until the server has drawn every view it was asked for (``timeout`` in ms)."""
    page.wait_for_timeout(250)              # the page's messages reach the server
    page.wait_for_function("() => window.trame && window.trame.state && "
                           "window.trame.state.get('busy') === false", timeout=timeout)


def _state(page, name):
    return page.evaluate("(n) => window.trame.state.get(n)", name)


def _image(page, view):
    """The pixels of an image view, (H, W, 3), decoded from what the page shows."""
    from PIL import Image
    src = page.get_attribute(f"#view-{view}", "src")
    assert src and src.startswith("data:image/png;base64,"), (view, (src or "")[:40])
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1]))))[..., :3]


def _lobe(page):
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(page.locator("#view-lobe").screenshot())))[..., :3]


def _changed(a, b):
    return a.shape != b.shape or np.abs(a.astype(int) - b).mean() > 0.5


def _until(fn, timeout=20.0):
    deadline = time.monotonic() + timeout
    while True:
        value = fn()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(0.1)


def _numbers(page, ident):
    text = page.inner_text(f"#{ident}")
    return [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text.split("1/sr")[0])]


def _press(page, slider_id, key, times):
    """Press ``key`` ``times`` on the thumb of the Vuetify slider ``slider_id``, as a user
    moving it with the keyboard does."""
    thumb = page.locator(f"[id='{slider_id}']").locator(
        "xpath=ancestor::div[contains(@class,'v-slider')][1]//div[@role='slider']")
    thumb.focus()
    for _ in range(times):
        page.keyboard.press(key)


def _pick(page, select_id, item):
    """Choose ``item`` from the Vuetify menu of the select ``select_id``."""
    page.locator(f"[id='{select_id}']").click(force=True)
    page.get_by_role("option", name=item, exact=True).click()


def _check_readouts(page, key, brdf, theta_i=None, phi_i=None):
    """The f_r and albedo the page shows are the library's, to the 6 digits shown (rounding
    to 6 significant digits moves a value by at most 5e-6 of itself)."""
    from brdfviz.plots.lobe import incident_direction
    from brdfviz.radiometry import albedo
    theta_i = _state(page, "theta_i") if theta_i is None else theta_i
    phi_i = _state(page, "phi_i") if phi_i is None else phi_i
    wi = incident_direction(theta_i, phi_i)
    f = brdf.f(wi, np.array([-wi[0], -wi[1], wi[2]]))
    rho = albedo(brdf, math.radians(theta_i), phi_i=math.radians(phi_i)).value[0]
    np.testing.assert_allclose(_numbers(page, f"read-{key}-f"), f, rtol=5e-6, atol=1e-300)
    np.testing.assert_allclose(_numbers(page, f"read-{key}-albedo"), rho, rtol=5e-6)


class TestBrowser:
    """One server and one page for the class; the tests run in order and build on each other."""

    def test_page_loads(self, site, browser):
        page, problems = browser
        _idle(page)
        for view in ("sphere_a", "raster", "polar", "slice_a", "albedo"):
            img = _image(page, view)
            assert img.std() > 5, view                        # not blank
        lobe = _lobe(page)
        assert lobe.std() > 5 and abs(lobe.shape[0] - 440) <= 2 and abs(lobe.shape[1] - 560) <= 2
        assert page.inner_text("#label-a").startswith("lambert + cook-torrance")
        assert "127.0.0.1" in site["stdout"][0]
        assert not problems, problems

    def test_listens_on_loopback_only(self, site):
        """Read the bound addresses of the server's listening sockets (no traffic sent)."""
        import psutil
        conns = [c for c in psutil.Process(site["proc"].pid).net_connections(kind="inet")
                 if c.status == psutil.CONN_LISTEN]
        assert conns, "no listening socket"
        assert {c.laddr.ip for c in conns} == {"127.0.0.1"}
        assert site["port"] in {c.laddr.port for c in conns}

    def test_slider_moves_lobe_and_polar(self, browser):
        page, problems = browser
        page.click("#tab-light")
        before_lobe, before_polar = _lobe(page), _image(page, "polar")
        _press(page, "theta_i", "ArrowRight", 30)
        _idle(page)
        assert _state(page, "theta_i") == 60
        assert page.inner_text("#val-theta_i").startswith("θi = 60")
        assert _changed(before_polar, _image(page, "polar"))
        assert _until(lambda: _changed(before_lobe, _lobe(page)))
        from brdfviz.materials import load_material
        _check_readouts(page, "a", load_material(MATERIALS / "plastic.toml"), 60, 0)
        assert not problems, problems

    def test_pick_another_model(self, browser):
        page, problems = browser
        page.click("#tab-a")
        before = {v: _image(page, v) for v in ("sphere_a", "slice_a", "albedo")}
        before_lobe = _lobe(page)
        _pick(page, "a-model", "lambert")
        _idle(page)
        assert page.inner_text("#label-a").startswith("lambert")
        for view, img in before.items():
            assert _changed(img, _image(page, view)), view
        assert _until(lambda: _changed(before_lobe, _lobe(page)))
        r = _numbers(page, "read-a-f")
        assert r == pytest.approx([0.5 / math.pi] * 3, rel=2e-6)   # f_r = ρ/π, closed form
        assert _numbers(page, "read-a-albedo") == pytest.approx([0.5] * 3, rel=2e-6)
        _pick(page, "a-model", "cook-torrance")
        _idle(page)
        _press(page, "a-alpha", "ArrowRight", 20)
        _idle(page)
        alpha = float(page.inner_text("[id='val-a-alpha']"))
        c = next(c for c in _state(page, "ctl_a") if c["path"] == "alpha")
        assert alpha == ctl.slider_value(c, _state(page, "pos_a")["alpha"])  # where it stands
        assert alpha == pytest.approx(0.1 * 10 ** (20 * c["step"]), rel=0.05)
        # the Lambertian's reflectance carries over to Cook-Torrance's diffuse term
        assert _state(page, "vals_a")["reflectance"] == "0.5, 0.5, 0.5"
        _check_readouts(page, "a", make_brdf("cook-torrance", alpha=alpha, reflectance=0.5))
        assert not problems, problems

    def test_refused_value_keeps_model(self, browser):
        page, problems = browser
        page.evaluate("window.trame.trigger('on_control', ['a', 'alpha', 1e9])")
        _idle(page)
        assert _state(page, "vals_a")["alpha"] == "10"        # clamped to the range's end
        assert page.inner_text("[id='val-a-alpha']") == "10"
        page.evaluate("window.trame.trigger('on_control', ['a', 'nothere', 1])")
        _idle(page)
        assert "no control" in page.inner_text("#msg-a")
        assert not problems, problems

    def test_load_tables(self, site, browser):
        page, problems = browser
        before = _image(page, "sphere_a")
        for name in ("rough.npz", "lambert.binary"):
            _pick(page, "table-a", name)
            page.click("#load-a")
            _idle(page)
            assert page.inner_text("#label-a") == f"table {name}"
            assert _changed(before, _image(page, "sphere_a"))
            before = _image(page, "sphere_a")
            table = make_brdf("tabulated", path=str(site["tables"] / name))
            _check_readouts(page, "a", table)
        # the measured Lambertian: f_r = ρ/π at the mirror direction, to the table's accuracy
        assert _numbers(page, "read-a-f") == pytest.approx([0.5 / math.pi] * 3, rel=1e-6)
        assert not problems, problems

    def test_refuses_paths_outside(self, site, browser):
        """Through the page: names outside the directory, a link out of it, absolute paths;
        through HTTP: the static server's traversal; nothing is read or shown."""
        page, problems = browser
        label = page.inner_text("#label-a")
        assert "link.csv" not in _state(page, "table_names")
        for name in ("../secret.csv", "link.csv", str(site["root"] / "secret.csv"),
                     "/etc/passwd", "rough.npz/../../secret.csv"):
            page.evaluate("(n) => window.trame.trigger('load_table', ['a', n])", name)
            _idle(page)
            assert page.inner_text("#notice").startswith("refused:"), name
            assert page.inner_text("#label-a") == label
        page.evaluate("window.trame.trigger('on_control', ['a', 'path', '../secret.csv'])")
        _idle(page)
        assert page.inner_text("#label-a") == label
        import http.client
        for path in ("/../../../../etc/passwd", "/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
                     "/..%2f..%2f..%2fetc%2fpasswd", "/static/../../secret.csv"):
            conn = http.client.HTTPConnection("127.0.0.1", site["port"], timeout=10)
            conn.request("GET", path)
            r = conn.getresponse()
            body = r.read()
            conn.close()
            assert r.status in (400, 403, 404), (path, r.status)
            assert b"root:" not in body and b"theta_i" not in body
        problems.clear()                    # the refusals above are expected, not page errors

    def test_save_material_and_png(self, browser, tmp_path):
        page, problems = browser
        _pick(page, "a-model", "ward")
        _idle(page)
        with page.expect_download() as info:
            page.click("#save-a")
        path = tmp_path / "m.toml"
        info.value.save_as(path)
        from brdfviz.materials import load_material
        assert info.value.suggested_filename == "material_a.toml"
        assert load_material(path) == make_brdf("ward")
        with page.expect_download() as info:
            page.click("#png-sphere_a")
        png = tmp_path / "sphere.png"
        info.value.save_as(png)
        from PIL import Image
        np.testing.assert_array_equal(np.asarray(Image.open(png))[..., :3],
                                      _image(page, "sphere_a"))
        with page.expect_download() as info:
            page.click("#png-lobe")
        info.value.save_as(tmp_path / "lobe.png")
        assert np.asarray(Image.open(tmp_path / "lobe.png")).std() > 5
        assert not problems, problems

    def test_light_types_and_drag(self, browser):
        page, problems = browser
        page.click("#tab-light")
        before = _image(page, "sphere_a")
        box = page.locator("#view-sphere_a").bounding_box()
        page.mouse.move(box["x"] + 0.75 * box["width"], box["y"] + 0.5 * box["height"])
        page.mouse.down()
        page.mouse.move(box["x"] + 0.80 * box["width"], box["y"] + 0.45 * box["height"], steps=4)
        page.mouse.up()
        theta, phi = views.drag_direction(0.80, 0.45)
        assert _until(lambda: abs(_state(page, "light_theta") - theta) < 1), \
            (_state(page, "light_theta"), theta)
        assert _state(page, "light_phi") == pytest.approx(phi, abs=2)
        _idle(page)
        assert _changed(before, _image(page, "sphere_a"))
        for kind in ("point", "spot"):
            before = _image(page, "sphere_a")
            _pick(page, "light_kind", kind)
            _idle(page)
            assert _changed(before, _image(page, "sphere_a")), kind
        before = _image(page, "sphere_a")
        _press(page, "light_cone", "ArrowRight", 10)
        _idle(page)
        assert _state(page, "light_cone") == 15
        assert _changed(before, _image(page, "sphere_a"))
        assert not problems, problems

    def test_tessellation_and_shading(self, browser):
        page, problems = browser
        before = _image(page, "raster")
        _pick(page, "shading", "flat")
        _idle(page)
        flat = _image(page, "raster")
        assert _changed(before, flat)
        _press(page, "tessellation", "ArrowRight", 8)
        _idle(page)
        assert _state(page, "tessellation") == 24
        assert _changed(flat, _image(page, "raster"))
        assert not problems, problems

    def test_compare_and_screenshot(self, browser):
        page, problems = browser
        before_lobe, before_albedo = _lobe(page), _image(page, "albedo")
        page.locator("[id='compare']").check(force=True)
        _idle(page)
        assert _image(page, "sphere_b").std() > 5 and _image(page, "slice_b").std() > 5
        assert _until(lambda: _changed(before_lobe, _lobe(page)))
        assert _changed(before_albedo, _image(page, "albedo"))
        assert " lobes" in _state(page, "lobe_info")[1] or len(_state(page, "lobe_info")) == 2
        _check_readouts(page, "b", make_brdf("cook-torrance"))
        SCREENSHOT.parent.mkdir(exist_ok=True)
        page.screenshot(path=str(SCREENSHOT), full_page=True)
        assert not problems, problems


def test_notebook_explore(browser, monkeypatch):
    """``brdfviz.explore(...)``: the server in a thread, the handle an iframe of its page (the
    sphere drawn after the lobe, as on a busy machine)."""
    import brdfviz
    monkeypatch.setenv("BRDFVIZ_EXPLORE_OVERLAP", "0")
    handle = brdfviz.explore("lambert", str(MATERIALS / "gold.toml"), port=0)
    try:
        html = handle._repr_html_()
        assert html.startswith("<iframe") and "127.0.0.1" in html and "secret=" in html
        assert handle.explorer.bound_addresses()[0][0] == "127.0.0.1"
        page = browser[0].context.new_page()
        try:
            page.set_content(html)
            frame = page.frame_locator("iframe")
            frame.locator("#label-a").wait_for(timeout=TIMEOUT_MS)
            assert frame.locator("#label-a").inner_text().startswith("lambert")
            inner = page.frames[-1]
            inner.wait_for_function("() => (document.querySelector('#view-sphere_b')?.src || "
                                    "'').startsWith('data:image/png')", timeout=TIMEOUT_MS)
            assert inner.evaluate("window.trame.state.get('label_b')").startswith(
                "cook-torrance")
        finally:
            page.close()
    finally:
        handle.stop()
