"""``brdfviz raster``: outputs, the comparison, and bad input (exit 2, one line)."""

import json

import numpy as np
import pytest

from brdfviz.raster.mesh import DEFAULT_TESSELLATION
from conftest import assert_one_line_error, ok, run


def _png(path):
    from PIL import Image
    return np.asarray(Image.open(path))


def test_all_side_by_side_png_and_npy(tmp_path):
    out = tmp_path / "all.png"
    r = ok("raster", "--shading", "all", "--tessellation", "12", "--size", "96x64", "--out", out)
    assert "flat | gouraud | phong" in r.output
    img = _png(out)
    assert img.shape == (64, 288, 3)
    panels = [img[:, k * 96:(k + 1) * 96].astype(int) for k in range(3)]
    assert all(p.max() > 100 for p in panels)                # not blank
    assert np.abs(panels[0] - panels[2]).max() > 20 and np.abs(panels[1] - panels[2]).max() > 20
    npy = tmp_path / "p.npy"
    r = ok("raster", "--size", "40x30", "--out", npy, "--json")
    summary = json.loads(r.output)
    a = np.load(npy)
    assert a.shape == (30, 40, 3) and a.dtype == np.float32 and a.max() > 0
    assert summary["outputs"][0]["shading"] == ["phong"]
    n = DEFAULT_TESSELLATION          # UV sphere: 2N(N/2 - 1) triangles
    assert summary["outputs"][0]["triangles"] == 2 * n * (n // 2 - 1)


def test_compare_prints_numbers_and_writes_the_figure(tmp_path):
    out = tmp_path / "cmp.png"
    r = ok("raster", "--compare-out", out, "--tessellation", "8,32", "--size", "128x128",
           "--json")
    summary = json.loads(r.output)
    rows = summary["outputs"][0]["errors"]
    assert [(e["tessellation"], e["shading"]) for e in rows] == [
        (n, s) for n in (8, 32) for s in ("flat", "gouraud", "phong")]
    by = {(e["tessellation"], e["shading"]): e for e in rows}
    for s in ("flat", "gouraud", "phong"):
        assert by[(32, s)]["delta_e_mean"] < by[(8, s)]["delta_e_mean"]
    assert by[(32, "phong")]["delta_e_mean"] < by[(32, "gouraud")]["delta_e_mean"] \
        < by[(32, "flat")]["delta_e_mean"]
    img = _png(out)
    assert img.shape[0] > img.shape[1] > 800 and img.std() > 10     # 6 rows of 4 panels
    r = ok("raster", "--compare-out", tmp_path / "c2.png", "--tessellation", "10", "--size",
           "64x64")
    assert "ΔE mean" in r.output and "gouraud" in r.output


SCENE = """
[camera]
eye = {eye}
width = 32
height = 24
[[objects]]
type = "mesh"
{mesh}
material = "m"
[materials.m]
model = "lambert"
[[lights]]
type = "directional"
"""


def _scene(tmp_path, mesh, eye="[0, 0, 5]"):
    p = tmp_path / "s.toml"
    p.write_text(SCENE.format(mesh=mesh, eye=eye))
    return p


def test_mesh_files_good_and_bad(tmp_path):
    (tmp_path / "tri.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n")
    ok("raster", _scene(tmp_path, 'path = "tri.obj"'), "--out", tmp_path / "t.png")
    assert _png(tmp_path / "t.png").max() > 50
    (tmp_path / "empty.obj").write_text("")
    assert_one_line_error(run("raster", _scene(tmp_path, 'path = "empty.obj"'), "--out",
                              tmp_path / "x.png"), "empty.obj", "empty")
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n")
    assert_one_line_error(run("raster", _scene(tmp_path, 'path = "nan.obj"'), "--out",
                              tmp_path / "x.png"), "nan.obj", "NaN")
    (tmp_path / "bad.ply").write_text("not a ply file\n")
    assert_one_line_error(run("raster", _scene(tmp_path, 'path = "bad.ply"'), "--out",
                              tmp_path / "x.png"), "bad.ply")
    assert_one_line_error(run("raster", _scene(tmp_path, 'path = "missing.obj"'), "--out",
                              tmp_path / "x.png"), "missing.obj")
    assert not (tmp_path / "x.png").exists()


def test_camera_inside_the_mesh(tmp_path):
    scene = _scene(tmp_path, 'shape = "icosphere"\nscale = 2', eye="[0, 0.5, 1]")
    assert_one_line_error(run("raster", scene, "--out", tmp_path / "x.png"), "inside")


@pytest.mark.parametrize("args, fragments", [
    (["--size", "0x10"], ["--size", "0x10"]),
    (["--tessellation", "2"], ["--tessellation", "[3, 4096]"]),
    (["--tessellation", "8,x"], ["--tessellation"]),
    (["--tessellation", "8,16"], ["--tessellation", "--compare-out"]),
    (["--shading", "smooth"], ["--shading"]),
    (["--samples", "0"], ["--samples"]),
])
def test_bad_flags(tmp_path, args, fragments):
    assert_one_line_error(run("raster", *args, "--out", tmp_path / "x.png"), *fragments)


def test_nothing_to_write_and_bad_outputs(tmp_path):
    assert_one_line_error(run("raster"), "nothing to write")
    assert_one_line_error(run("raster", "--out", tmp_path / "x.jpg"), ".jpg")
    assert_one_line_error(run("raster", "--compare-out", tmp_path / "x.npy"), "--compare-out")
    assert_one_line_error(run("raster", "--compare", tmp_path / "c.png"),
                          "--compare was renamed --compare-out")
    scene = _scene(tmp_path, 'shape = "icosphere"')
    assert_one_line_error(run("raster", scene, "--compare-out", tmp_path / "c.png"), "sphere")


@pytest.mark.parametrize("shading", ["phong", "all"])
def test_a_small_render_imports_no_numba(tmp_path, shading):
    """A one-off ``brdfviz raster`` of a small image (the default scene's 256²) runs numpy's
    twins of the kernels (brdfviz.raster.twins) and never imports numba: a fresh process."""
    import subprocess
    import sys
    code = ("import sys; from brdfviz_cli.main import cli; "
            "cli.main(sys.argv[1:], prog_name='brdfviz', standalone_mode=False); "
            "print('numba' in sys.modules)")
    out = tmp_path / "r.png"
    r = subprocess.run([sys.executable, "-c", code, "raster", "--shading", shading,
                        "--tessellation", "24", "--out", str(out)], capture_output=True,
                       text=True, check=True, timeout=120)
    assert r.stdout.strip().splitlines()[-1] == "False"
    assert _png(out).max() > 100
