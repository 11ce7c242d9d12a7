"""``brdfviz sphere``: images (PNG, EXR, NPY), contact sheets, GIFs, and every kind of bad input.

Renders are small (tens of pixels) so the whole file runs in a few seconds once numba's cache
is warm."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import assert_one_line_error, ok, run

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "data" / "scenes"
MATERIALS = ROOT / "data" / "materials"

# A Lambertian sphere under one directional light from the upper right front; the image is
# wider than tall so that rows and columns cannot be swapped unnoticed.
SCENE = """
[camera]
type = "orthographic"
view_width = 3.0
width = 64
height = 48

[[objects]]
type = "sphere"
material = "grey"

[materials.grey]
model = "lambert"
reflectance = 0.5

[[lights]]
type = "directional"
direction = [-1, -1, -1]        # travels from the upper right front into the scene
irradiance = 3.0
"""


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    return path


@pytest.fixture
def out(tmp_path):
    """An empty directory for the outputs (so a test can check that nothing was left)."""
    d = tmp_path / "out"
    d.mkdir()
    return d


def quadrants(image):
    """Mean of the top-right and of the bottom-left quarter of an (H, W, ...) image."""
    h, w = image.shape[:2]
    a = np.asarray(image, dtype=float)
    return a[: h // 2, w // 2:].mean(), a[h // 2:, : w // 2].mean()


# -- start-up and help ----------------------------------------------------------------------
def test_import_brdfviz_exposes_scene_and_render_lazily():
    code = ("import sys, brdfviz\n"
            "eager = [m for m in ('numba', 'colour', 'matplotlib', 'PIL', 'OpenEXR') "
            "if m in sys.modules]\n"
            "assert callable(brdfviz.load_scene) and callable(brdfviz.render_sphere)\n"
            "assert 'load_scene' in dir(brdfviz) and 'render_sphere' in brdfviz.__all__\n"
            "from brdfviz import load_scene, render_sphere\n"
            "import brdfviz.scene_file, brdfviz.sphere\n"
            "assert load_scene is brdfviz.scene_file.load_scene\n"
            "assert render_sphere is brdfviz.sphere.render_sphere\n"
            "print('EAGER:' + ','.join(eager))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert res.stdout.strip().splitlines()[-1] == "EAGER:"


def test_sphere_help_has_examples_and_imports_nothing_heavy():
    code = ("import sys\n"
            "from brdfviz_cli.main import cli\n"
            "for args in (['--help'], ['sphere', '--help']):\n"
            "    try:\n"
            "        cli(args)\n"
            "    except SystemExit as e:\n"
            "        assert e.code == 0, e.code\n"
            "heavy = [m for m in ('numpy', 'numba', 'matplotlib', 'PIL', 'brdfviz') "
            "if m in sys.modules]\n"
            "print('HEAVY:' + ','.join(heavy))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert res.stdout.strip().splitlines()[-1] == "HEAVY:"
    assert "sphere" in res.stdout
    text = ok("sphere", "--help").output
    assert "Examples:" in text and "brdfviz sphere --out sphere.png" in text
    for flag in ("--out", "--samples", "--size", "--exposure", "--light-dirs", "--sweep",
                 "--fps", "--material", "-p", "--json"):
        assert flag in text


# -- single renders -------------------------------------------------------------------------
def test_png_npy_exr_size_dtype_orientation(scene, out):
    for ext in ("png", "npy", "exr"):
        ok("sphere", scene, "--out", out / f"r.{ext}")
    png = np.asarray(Image.open(out / "r.png"))
    npy = np.load(out / "r.npy")
    import OpenEXR
    exr_file = OpenEXR.File(str(out / "r.exr"), separate_channels=True)
    channels = exr_file.channels()
    assert sorted(channels) == ["B", "G", "R"]
    exr = np.stack([channels[c].pixels for c in "RGB"], axis=-1)

    assert png.shape == (48, 64, 3) and png.dtype == np.uint8
    assert npy.shape == (48, 64, 3) and npy.dtype == np.float32
    assert exr.shape == (48, 64, 3) and exr.dtype == np.float32
    np.testing.assert_array_equal(exr, npy)          # RGB scene: EXR is the linear render
    for image in (png, npy, exr):                   # lit from the top right: row 0 at the top
        top_right, bottom_left = quadrants(image)
        assert top_right > 3 * bottom_left
    assert npy[0, 0].tolist() == [0, 0, 0]          # the background
    # the lit pole: ρ/π E cos θ with the normal toward the light, seen head-on by the camera
    assert np.isclose(npy.max(), 0.5 / np.pi * 3.0, rtol=0.02)
    assert sorted(p.name for p in out.iterdir()) == ["r.exr", "r.npy", "r.png"]  # no temp left


def test_default_scene_json_summary(out):
    data = json.loads(ok("sphere", "--size", "40x30", "--samples", "2", "--out",
                         out / "d.npy", "--json").output)
    image = np.load(out / "d.npy")
    assert data["scene"].endswith("default.toml") and image.shape == (30, 40, 3)
    assert data["size"] == [40, 30] and data["samples"] == 2 and data["mode"] == "rgb"
    assert data["radiance"]["min"] == float(image.min())
    assert data["radiance"]["max"] == pytest.approx(float(image.max()))
    assert data["time_s"]["render"] > 0 and data["outputs"][0]["format"] == "npy"


def test_text_summary(scene, out):
    text = ok("sphere", scene, "--out", out / "r.png").output
    assert text.startswith(f"wrote {out / 'r.png'}: 64x48 render")
    assert "rgb mode" in text and "radiance 0 .. " in text


def test_material_override_every_sphere(scene, out):
    ok("sphere", scene, "--out", out / "a.npy")
    ok("sphere", scene, "lambert", "-p", "reflectance=0.25", "--out", out / "b.npy")
    ok("sphere", "--scene", scene, "--material", MATERIALS / "clay.toml", "--out",
       out / "c.npy")
    a, b, c = (np.load(out / f"{k}.npy") for k in "abc")
    np.testing.assert_allclose(b, a / 2, rtol=1e-6, atol=1e-7)     # f_r is linear in ρ
    assert not np.allclose(c, a)
    three = SCENES / "three-lights.toml"
    ok("sphere", three, "lambert", "--size", "48x24", "--samples", "1", "--out", out / "t.npy")
    t = np.load(out / "t.npy")
    import dataclasses
    from brdfviz import load_scene, make_brdf, render_sphere
    ref = load_scene(three)
    ref = dataclasses.replace(
        ref, camera=dataclasses.replace(ref.camera, width=48, height=24),
        spheres=tuple(dataclasses.replace(s, brdf=make_brdf("lambert")) for s in ref.spheres))
    assert len(ref.spheres) == 3
    np.testing.assert_array_equal(t, render_sphere(ref, samples=1))


def test_spectral_scene_npy_has_bands_and_png_exr_are_srgb(out):
    cc = SCENES / "colorchecker-spectral.toml"
    args = ("sphere", cc, "--size", "80x24", "--samples", "1")
    ok(*args, "--out", out / "s.npy")
    ok(*args, "--out", out / "s.exr")
    ok(*args, "--out", out / "s.png")
    bands = np.load(out / "s.npy")
    assert bands.shape == (24, 80, 16) and bands.dtype == np.float32
    import OpenEXR
    ch = OpenEXR.File(str(out / "s.exr"), separate_channels=True).channels()
    exr = np.stack([ch[c].pixels for c in "RGB"], axis=-1)
    from brdfviz import load_scene
    from brdfviz.images import to_linear_srgb
    from brdfviz.spectra import encode_srgb8
    scene = load_scene(cc)
    np.testing.assert_allclose(exr, to_linear_srgb(bands, scene), rtol=1e-6, atol=1e-7)
    png = np.asarray(Image.open(out / "s.png"))
    np.testing.assert_array_equal(png, encode_srgb8(to_linear_srgb(bands, scene),
                                                    scene.exposure))
    # an RGB material override becomes a spectrum (a grey one a constant)
    ok(*args, "lambert", "-p", "reflectance=0.5", "--out", out / "g.npy")
    grey = np.load(out / "g.npy")
    assert grey.shape == (24, 80, 16)


def test_exposure_flag_and_scene_default(scene, tmp_path, out):
    ok("sphere", scene, "--out", out / "e0.png")
    ok("sphere", scene, "--exposure", "1", "--out", out / "e1.png")
    bright = tmp_path / "bright.toml"
    bright.write_text(SCENE + "\n[render]\nexposure = 1\n")
    ok("sphere", bright, "--out", out / "s1.png")
    e0, e1, s1 = (np.asarray(Image.open(out / f"{k}.png"), dtype=int) for k in ("e0", "e1", "s1"))
    assert e1.mean() > e0.mean() + 5 and (e1 >= e0).all()
    np.testing.assert_array_equal(s1, e1)


# -- contact sheets -------------------------------------------------------------------------
def tiles_of(sheet_png):
    """The tiles of a contact sheet, found as the connected pure-black regions (the tiles'
    background; text and the sheet are never that dark), row by row."""
    from scipy import ndimage
    a = np.asarray(Image.open(sheet_png).convert("RGB"))
    labels, n = ndimage.label(a.max(axis=-1) < 4)
    boxes = sorted(ndimage.find_objects(labels), key=lambda s: (s[0].start, s[1].start))
    return [a[box] for box in boxes]


def test_sweep_contact_sheet(out):
    result = ok("sphere", "--sweep", "6", "--size", "48x48", "--out", out / "sheet.png",
                "--json")
    data = json.loads(result.output)
    assert data["outputs"][0]["tiles"] == 6
    assert data["light_dirs_deg"] == [[60.0, 60.0 * k] for k in range(6)]
    tiles = tiles_of(out / "sheet.png")
    assert len(tiles) == 6
    assert all(t.shape == (48, 48, 3) for t in tiles)
    assert all(t.max() > 100 for t in tiles)                     # lit, not blank
    assert len({t.tobytes() for t in tiles}) == 6                # every tile differs
    assert [p.name for p in out.iterdir()] == ["sheet.png"]


def test_light_dirs_contact_sheet_directions(scene, out):
    ok("sphere", scene, "lambert", "--light-dirs", "90,0; 90,180; 90,90;", "--out",
       out / "dirs.png")
    right, left, top = tiles_of(out / "dirs.png")     # 2 columns: (right, left), (top)
    for tile in (right, left, top):
        assert tile.shape == (48, 64, 3)
    w, h = 64, 48
    assert right[:, w // 2:].mean() > 5 * right[:, : w // 2].mean()
    assert left[:, : w // 2].mean() > 5 * left[:, w // 2:].mean()
    assert top[: h // 2].mean() > 5 * top[h // 2:].mean()


def test_contact_sheet_library_layout():
    from brdfviz.plots.contact import contact_sheet
    tiles = [np.full((20, 30, 3), 40 * i, np.uint8) for i in range(5)]
    sheet = contact_sheet(tiles, [f"tile {i}" for i in range(5)], title="t", columns=2,
                          min_width=0)
    assert sheet.dtype == np.uint8 and sheet.ndim == 3
    assert sheet.shape[1] >= 2 * 30 and sheet.shape[0] >= 3 * 20
    with pytest.raises(ValueError):
        contact_sheet([tiles[0], np.zeros((5, 5, 3), np.uint8)])


# -- animations -----------------------------------------------------------------------------
def test_animate_default_36_frames(out):
    ok("sphere", "--size", "32x32", "--out", out / "spin.gif")
    gif = Image.open(out / "spin.gif")
    assert gif.n_frames == 36 and gif.size == (32, 32) and gif.info.get("loop") == 0


def test_animate_sweep_frames_and_the_sheet_of_the_same_sweep(out):
    data = json.loads(ok("sphere", "--sweep", "5", "--size", "40x40", "--out", out / "s.gif",
                         "--fps", "10", "--json").output)
    ok("sphere", "--sweep", "5", "--size", "40x40", "--out", out / "s.png")
    gif = Image.open(out / "s.gif")
    assert gif.n_frames == 5 and gif.info["duration"] == 100
    frames = []
    for i in range(gif.n_frames):
        gif.seek(i)
        frames.append(np.asarray(gif.convert("RGB")))
    assert len({f.tobytes() for f in frames}) == 5 and all(f.max() > 100 for f in frames)
    assert [o["kind"] for o in data["outputs"]] == ["animation"]
    assert len(tiles_of(out / "s.png")) == 5


# -- bad input: one line, exit 2, nothing written -------------------------------------------
BAD = [
    (("--light-dirs", "30,0;60", "--out", "{out}/x.png"), ("--light-dirs", "THETA,PHI")),
    (("--light-dirs", "30;0", "--out", "{out}/x.png"), ("--light-dirs", "THETA,PHI")),
    (("--light-dirs", "a,b", "--out", "{out}/x.png"), ("--light-dirs", "'a,b'")),
    (("--light-dirs", "200,0", "--out", "{out}/x.png"), ("θ=200", "[0, 180]")),
    (("--light-dirs", "-1,0", "--out", "{out}/x.png"), ("θ=-1", "[0, 180]")),
    (("--light-dirs", "nan,0", "--out", "{out}/x.png"), ("finite",)),
    (("--light-dirs", "0,0;;0,0", "--out", "{out}/x.png"), ("empty",)),
    (("--light-dirs", ";".join(["0,0"] * 400), "--out", "{out}/x.png"), ("at most 360",)),
    (("--sweep", "0", "--out", "{out}/x.png"), ("--sweep", "[1, 360]")),
    (("--sweep", "100000", "--out", "{out}/x.png"), ("--sweep", "[1, 360]")),
    (("--sweep", "x", "--out", "{out}/x.png"), ("--sweep",)),
    (("--sweep", "300", "--size", "1024x1024", "--out", "{out}/x.png"), ("pixels", "--size")),
    (("--sweep", "3", "--light-dirs", "0,0", "--out", "{out}/x.png"), ("not both",)),
    (("--sweep", "3", "--sweep-theta", "190", "--out", "{out}/x.png"), ("--sweep-theta",)),
    (("--size", "0x10", "--out", "{out}/x.png"), ("--size", "[1, 16384]")),
    (("--size", "64", "--out", "{out}/x.png"), ("--size", "WxH")),
    (("--size", "axb", "--out", "{out}/x.png"), ("--size", "WxH")),
    (("--size", "20000x20", "--out", "{out}/x.png"), ("--size",)),
    (("--samples", "0", "--out", "{out}/x.png"), ("--samples",)),
    (("--samples", "17", "--out", "{out}/x.png"), ("--samples",)),
    (("--exposure", "nan", "--out", "{out}/x.png"), ("--exposure", "finite")),
    (("--exposure", "1", "--out", "{out}/x.npy"), ("--exposure", "PNG")),
    (("--out", "{out}/x.jpg"), ("x.jpg", ".png, .exr, .npy, .gif")),
    (("--out", "{out}/x"), ("unknown image type", ".png, .exr, .npy, .gif")),
    (("--sweep", "4", "--out", "{out}/x.exr"), ("contact sheet", "PNG")),
    (("--animate", "{out}/x.gif"), ("--animate was renamed --out FILE.gif",)),
    (("--out", "{out}/x.mp4"), ("--out", ".gif")),
    (("--out", "{out}/missing/x.png"), ("cannot write", "does not exist")),
    (("--out", "{out}"), ("unknown image type",)),
    (("--out", "{out}/missing/x.gif"), ("cannot write", "does not exist")),
    ((), ("missing option", "--out")),
    (("--material", str(MATERIALS / "gold.toml"), "--material", str(MATERIALS / "clay.toml"),
      "--out", "{out}/x.npy"), ("2 materials", "PNG sheet")),
    (("--material", str(MATERIALS / "gold.toml"), "lambert", "--out", "{out}/x.gif"),
     ("2 materials",)),
    (("lamber", "--out", "{out}/x.png"), ("unknown model 'lamber'", "lambert")),
    (("lambert", "-p", "reflectance=2", "--out", "{out}/x.png"), ("reflectance=2",)),
    (("-p", "reflectance=0.5", "--out", "{out}/x.png"), ("no material", "--material")),
    (("--material", "{out}/none.toml", "--out", "{out}/x.png"), ("none.toml", "does not exist")),
    (("{out}/none.toml", "--out", "{out}/x.png"), ("scene file", "none.toml", "does not exist")),
    (("a.toml", "b.toml", "--out", "{out}/x.png"), ("two scene files",)),
    ((str(SCENES / "colorchecker-spectral.toml"), "--material", str(MATERIALS / "gold.toml"),
      "--out", "{out}/x.png"), ("eta", "spectral")),
]


@pytest.mark.parametrize("args, fragments", BAD, ids=[" ".join(a)[:60] for a, _ in BAD])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(out, args, fragments):
    result = run("sphere", *[a.replace("{out}", str(out)) for a in args])
    assert_one_line_error(result, *fragments)
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("text, fragments", [
    ("[camera]\nfov_deg = 200\n", ("bad.toml", "camera.fov_deg", "(0, 180)")),
    ("[camera]\nwidht = 10\n", ("bad.toml", "widht")),
    ("[[objects]]\ntype = \"sphere\"\nmaterial = \"nope\"\n", ("bad.toml", "material", "nope")),
    ("[render]\nsamples = 99\n", ("bad.toml", "render.samples")),
    ("[camera\n", ("bad.toml", "not valid toml", "line 1")),
])
def test_bad_scene_file(tmp_path, out, text, fragments):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert_one_line_error(run("sphere", bad, "--out", out / "x.png"), *fragments)
    assert list(out.iterdir()) == []


def test_image_writers_refuse_bad_arrays_and_leave_nothing(tmp_path):
    from brdfviz.errors import InputError
    from brdfviz.images import write_exr_atomic, write_gif_atomic, write_png_atomic
    with pytest.raises(InputError, match="uint8"):
        write_png_atomic(tmp_path / "a.png", np.zeros((4, 4, 3), np.float32))
    with pytest.raises(InputError, match="shape"):
        write_exr_atomic(tmp_path / "a.exr", np.zeros((4, 4, 2), np.float32))
    with pytest.raises(InputError, match="no frames"):
        write_gif_atomic(tmp_path / "a.gif", [])
    with pytest.raises(InputError, match="differ in size"):
        write_gif_atomic(tmp_path / "a.gif", [np.zeros((4, 4, 3), np.uint8),
                                              np.zeros((5, 4, 3), np.uint8)])
    assert list(tmp_path.iterdir()) == []
    write_png_atomic(tmp_path / "g.png", np.arange(12, dtype=np.uint8).reshape(3, 4))
    assert np.asarray(Image.open(tmp_path / "g.png")).tolist() == \
        np.arange(12).reshape(3, 4).tolist()


# -- the demo's sphere figures --------------------------------------------------------------
def test_demo_sphere_figures(tmp_path):
    from brdfviz import demo
    written = []
    demo.demo_sweep_sheets(tmp_path, written)
    demo.demo_lights(tmp_path, written)
    demo.demo_rgb_vs_spectral(tmp_path, written)
    assert [Path(p).name for p in written] == ["sweep_lambert.png", "sweep_glossy.png",
                                               "lights.png", "rgb_vs_spectral.png"]
    for name in ("sweep_lambert.png", "sweep_glossy.png"):
        tiles = tiles_of(tmp_path / name)
        assert len(tiles) == 16 and len({t.tobytes() for t in tiles}) == 16
        assert all(t.max() > 60 for t in tiles)
    assert len(tiles_of(tmp_path / "lights.png")) == 3
    _, rgb, spec, de, hit = demo.rgb_and_spectral()
    assert rgb.shape == spec.shape == (120, 400, 3) and hit.any()
    assert 0 < np.nanmean(de) < 3                 # 16 bands against RGB: a small difference
