"""The command line: every command through click's CliRunner, every kind of bad input, and the
file helpers of brdfviz.files and brdfviz.materials that the commands rely on."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from brdfviz import make_brdf
from brdfviz.errors import InputError
from brdfviz.materials import load_material
from brdfviz.files import read_directions_npy, write_npy_atomic, write_text_atomic
from conftest import assert_one_line_error, ok, run

ROOT = Path(__file__).resolve().parents[1]
MATERIALS = ROOT / "data" / "materials"
COMMANDS = ("models", "eval", "albedo", "check", "demo")


# -- start-up ---------------------------------------------------------------------------------
def test_importing_the_cli_and_help_imports_no_heavy_modules():
    code = (
        "import sys\n"
        "from brdfviz_cli.main import cli\n"
        "for args in (['--help'], ['eval', '--help'], ['albedo', '--help'], ['models', '-h']):\n"
        "    try:\n"
        "        cli(args)\n"
        "    except SystemExit as e:\n"
        "        assert e.code == 0, e.code\n"
        "heavy = [m for m in ('numpy', 'numba', 'scipy', 'matplotlib', 'brdfviz') if m in sys.modules]\n"
        "print('HEAVY:' + ','.join(heavy))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    heavy = out.stdout.strip().splitlines()[-1]
    assert heavy == "HEAVY:", f"imported at start-up: {heavy}"


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help_with_an_example(command):
    result = ok(command, "--help")
    assert "Example" in result.output
    assert f"brdfviz {command}" in result.output


def test_group_help_lists_the_commands():
    result = ok("--help")
    for command in COMMANDS:
        assert command in result.output


def test_no_arguments_shows_the_help():
    result = run()
    assert "Usage:" in result.output and "Commands:" in result.output
    assert "Traceback" not in result.output


# -- models -----------------------------------------------------------------------------------
def test_models_table():
    out = ok("models").output
    for name in ("lambert", "phong", "phong-normalized", "cook-torrance", "oren-nayar", "sum"):
        assert f"\n{name}: " in "\n" + out
    assert "reflectance  0.5" in out and "[0, 1] per channel" in out
    assert "ggx | beckmann" in out and "degrees" in out


def test_models_json():
    data = json.loads(ok("models", "--json").output)
    models = {m["name"]: m for m in data["models"]}
    ct = {p["name"]: p for p in models["cook-torrance"]["parameters"]}
    assert ct["alpha"]["default"] == 0.1 and ct["alpha"]["low"] == 1e-5
    assert ct["distribution"]["choices"] == ["ggx", "beckmann"]
    assert {p["name"] for p in models["oren-nayar"]["parameters"]} == {"reflectance", "sigma"}
    assert models["oren-nayar"]["parameters"][1]["unit"] == "degrees"


# -- eval -------------------------------------------------------------------------------------
def test_eval_single_pair_lambert():
    out = ok("eval", "lambert", "-p", "reflectance=1", "--wi", "0,0", "--wo", "45,90").output
    assert "f_r [1/sr]" in out and "0.31831" in out


def test_eval_single_pair_json_matches_the_library():
    data = json.loads(ok("eval", "cook-torrance", "-p", "alpha=0.3", "-p", "fresnel=schlick",
                         "-p", "f0=0.9,0.6,0.3", "--wi", "30,0", "--wo", "30,180",
                         "--json").output)
    m = make_brdf("cook-torrance", alpha=0.3, fresnel="schlick", f0=[0.9, 0.6, 0.3])
    wi, wo = np.array(data["wi"]["xyz"]), np.array(data["wo"]["xyz"])
    np.testing.assert_allclose(wi, [0.5, 0, math.sqrt(3) / 2], atol=1e-15)
    np.testing.assert_allclose(data["f_r"], m.f(wi, wo), rtol=1e-12)
    np.testing.assert_allclose(data["f_r_cos_theta_i"], m.f_cos(wi, wo), rtol=1e-12)
    assert data["channels"] == ["R", "G", "B"] and data["model"]["alpha"] == 0.3


def test_eval_directions_writes_f_r_of_normalized_directions(tmp_path):
    rng = np.random.default_rng(3)
    pairs = rng.normal(size=(50, 6))
    pairs[:, 2] = np.abs(pairs[:, 2]) + 0.1          # wi above the horizon, wo anywhere
    np.save(tmp_path / "in.npy", pairs)
    out = tmp_path / "f.npy"
    result = ok("eval", "oren-nayar", "-p", "sigma=30", "--directions", tmp_path / "in.npy",
                "--out", out)
    assert "50 direction pairs" in result.output
    f = np.load(out)
    wi = pairs[:, :3] / np.linalg.norm(pairs[:, :3], axis=1, keepdims=True)
    wo = pairs[:, 3:] / np.linalg.norm(pairs[:, 3:], axis=1, keepdims=True)
    assert f.shape == (50, 3) and f.dtype == np.float64
    np.testing.assert_allclose(f, make_brdf("oren-nayar", sigma=30).f(wi, wo), rtol=1e-12)
    assert (f[wo[:, 2] <= 0] == 0).all()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.npy", "in.npy"]   # no temp left


def test_eval_directions_float32_stays_float32(tmp_path):
    np.save(tmp_path / "in.npy", np.array([[0, 0, 2, 0, 0, 3]], dtype=np.float32))
    ok("eval", "lambert", "--directions", tmp_path / "in.npy", "--out", tmp_path / "o.npy",
       "--json")
    f = np.load(tmp_path / "o.npy")
    assert f.dtype == np.float32 and f.shape == (1, 3)


def test_material_file_and_p_override():
    gold = MATERIALS / "gold.toml"
    a = json.loads(ok("eval", "--material", gold, "--wi", "20,0", "--wo", "20,180",
                      "--json").output)
    b = json.loads(ok("eval", "--material", gold, "-p", "alpha=0.5",
                      "--wi", "20,0", "--wo", "20,180", "--json").output)
    assert a["model"]["alpha"] == 0.2 and b["model"]["alpha"] == 0.5
    assert a["model"]["eta"] == b["model"]["eta"] == [0.143036, 0.375307, 1.44205]
    assert a["f_r"][0] > a["f_r"][2]                     # gold reflects red more than blue
    assert b["f_r"][0] < a["f_r"][0]                     # rougher: a lower mirror peak


def test_sum_warning_is_one_line_and_not_an_error(tmp_path):
    p = tmp_path / "bright.toml"
    p.write_text('model = "sum"\n[[components]]\nmodel = "lambert"\nreflectance = 0.8\n'
                 '[[components]]\nmodel = "lambert"\nreflectance = 0.5\n')
    result = run("eval", "--material", p, "--wi", "0,0", "--wo", "0,0")
    assert result.exit_code == 0, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("brdfviz: warning: sum:"), result.stderr
    assert "1.3 > 1" in lines[0]


# -- albedo -----------------------------------------------------------------------------------
def test_albedo_quadrature_lambert():
    data = json.loads(ok("albedo", "lambert", "-p", "reflectance=0.8,0.5,0.2",
                         "--theta-i", "0,30,60,80", "--json").output)
    assert data["theta_i_deg"] == [0, 30, 60, 80] and data["method"] == "quadrature"
    np.testing.assert_allclose(data["albedo"], [[0.8, 0.5, 0.2]] * 4, rtol=1e-9)
    assert np.all(np.array(data["stderr"]) == 0)


def test_albedo_table_text():
    out = ok("albedo", "lambert", "-p", "reflectance=0.8", "--theta-i", "0,45").output
    assert "θi [deg]" in out and "ρ R" in out and "0.8" in out
    assert "±" not in out


def test_albedo_monte_carlo_has_standard_error():
    args = ("albedo", "lambert", "-p", "reflectance=0.8", "--theta-i", "0,60", "--method", "mc",
            "--mc-samples", "20000", "--seed", "7", "--json")
    data = json.loads(ok(*args, "--sampling", "mixture").output)
    value, err = np.array(data["albedo"]), np.array(data["stderr"])
    assert data["method"] == "mc" and data["sampling"] == "mixture"
    assert np.all(err > 0) and np.all(err < 0.05)
    assert np.all(np.abs(value - 0.8) < 6 * err)
    again = json.loads(ok(*args, "--sampling", "mixture").output)
    assert again["albedo"] == data["albedo"]                     # the seed fixes the result
    # the default, Lambert's own (cosine) sampling, has weights ρ: no error at all
    model = json.loads(ok(*args).output)
    assert model["sampling"] == "model" and np.array(model["stderr"]).max() < 1e-12
    np.testing.assert_allclose(model["albedo"], 0.8, rtol=1e-11)
    out = ok("albedo", "lambert", "--method", "mc", "--mc-samples", "1000").output
    assert "±" in out and "standard error" in out


def test_albedo_of_the_lecture_phong_exceeds_one_at_grazing():
    data = json.loads(ok("albedo", "--material", MATERIALS / "lecture-phong.toml",
                         "--theta-i", "0,89", "--json").output)
    assert data["albedo"][0][0] < 1 < data["albedo"][1][0]


# -- check ------------------------------------------------------------------------------------
def test_check_prints_the_report_and_exits_0():
    result = ok("check", "lambert", "-p", "reflectance=0.5")
    assert "lambert" in result.output.splitlines()[0]
    assert "energy" in result.output and "reciprocity" in result.output
    assert "FAIL" not in result.output


def test_check_json():
    data = json.loads(ok("check", "lambert", "--json").output)
    assert data["model"] == {"model": "lambert", "reflectance": [0.5, 0.5, 0.5]}
    assert data["report"]["passed"] is True
    assert {row["name"] for row in data["report"]["rows"]} >= {"reciprocity", "energy"}


def test_check_strict_exit_status():
    # the lecture's Phong reflects more than it receives at grazing incidence
    assert run("check", "phong").exit_code == 0
    result = run("check", "phong", "--strict")
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    assert run("check", "lambert", "--strict").exit_code == 0


# -- bad input: one line on stderr, exit status 2 ---------------------------------------------
PAIR = ("--wi", "30,0", "--wo", "30,180")


@pytest.mark.parametrize("args, fragments", [
    (("eval", "lamber", *PAIR), ("unknown model 'lamber'", "did you mean 'lambert'", "phong")),
    (("eval", "lambert", "--wi", "1e308,0", "--wo", "30,180"), ("--wi", "out of range",
                                                                 "θ in [0, 180]")),
    (("eval", "lambert", "--wi", "30,0", "--wo", "30,-360.5"), ("--wo", "φ in [-360, 360]")),
    (("eval", "cook-torance", *PAIR), ("did you mean 'cook-torrance'",)),
    (("eval", "lambert", "-p", "albedo=0.3", *PAIR), ("-p: lambert: unknown parameter 'albedo'",
                                                      "parameters are reflectance")),
    (("eval", "cook-torrance", "-p", "alpah=0.3", *PAIR), ("did you mean 'alpha'",)),
    (("eval", "lambert", "-p", "reflectance=abc", *PAIR), ("-p", "'abc' is not a number")),
    (("eval", "lambert", "-p", "reflectance=0.1,x,0.3", *PAIR), ("'x' is not a number",)),
    (("eval", "lambert", "-p", "reflectance=nan", *PAIR), ("reflectance", "not finite")),
    (("eval", "lambert", "-p", "reflectance=inf", *PAIR), ("reflectance", "not finite")),
    (("eval", "cook-torrance", "-p", "alpha=nan", *PAIR), ("alpha", "not finite")),
    (("eval", "cook-torrance", "-p", "alpha=-0.1", *PAIR), ("alpha=-0.1", "out of range")),
    (("eval", "phong", "-p", "p=-3", *PAIR), ("p=-3", "out of range")),
    (("eval", "lambert", "-p", "reflectance=1.5", *PAIR), ("reflectance=1.5", "[0, 1]")),
    (("eval", "phong-normalized", "-p", "reflectance=0.6", "-p", "specular=0.6", *PAIR),
     ("reflectance + specular", "1.2 > 1")),
    (("eval", "cook-torrance", "-p", "alpha=0.1,0.2", *PAIR),
     ("-p: cook-torrance: alpha=[0.1, 0.2] is not a number", "[1e-05, 10]")),
    (("eval", "cook-torrance", "-p", "distribution=phong", *PAIR), ("distribution", "ggx")),
    (("eval", "lambert", "-p", "reflectance", *PAIR), ("NAME=VALUE",)),
    (("eval", "lambert", "-p", "=3", *PAIR), ("NAME=VALUE",)),
    (("eval", "sum", "-p", "components=1", *PAIR), ("--material",)),
    (("eval", "lambert", "--wi", "30", "--wo", "0,0"), ("--wi", "THETA,PHI")),
    (("eval", "lambert", "--wi", "a,b", "--wo", "0,0"), ("--wi", "THETA,PHI")),
    (("eval", "lambert", "--wi", "nan,0", "--wo", "0,0"), ("--wi", "finite")),
    (("eval", "lambert", "--wi", "30,0"), ("--wo",)),
    (("eval", "lambert"), ("--wi", "--directions")),
    (("eval", *PAIR), ("no material", "MODEL", "--material")),
    (("eval", "lambert", "--wi", "0,0", "--wo", "0,0", "--directions", "x.npy", "--out", "y.npy"),
     ("not both",)),
    (("eval", "lambert", "--directions", "x.npy"), ("--out",)),
    (("eval", "lambert", "--bogus"), ("--bogus",)),
    (("frobnicate",), ("frobnicate",)),
    (("albedo", "lambert", "--theta-i", "0,95"), ("--theta-i", "[0, 90]")),
    (("albedo", "lambert", "--theta-i", "0,a"), ("--theta-i",)),
    (("albedo", "lambert", "--theta-i", "-5"), ("--theta-i",)),
    (("albedo", "lambert", "--method", "mc", "--mc-samples", "0"), ("--mc-samples",)),
    (("albedo", "lambert", "--mc-samples", "100"), ("--mc-samples", "--method mc")),
    (("albedo", "lambert", "--method", "mc", "--order", "8"), ("--order",)),
    (("albedo", "lambert", "--sampling", "model"), ("--sampling", "--method mc")),
    (("albedo", "lambert", "--method", "simpson"), ("--method", "quadrature")),
    (("check", "lambert", "-p", "reflectance=-1"), ("reflectance=-1", "out of range")),
    (("check", "warp"), ("unknown model",)),
    (("gonio", "lambert", "-p", "reflectance=0.1,0.2,0.3,0.4", "--out", "x.binary"),
     ("x.binary: a MERL .binary file holds 3 channels; the model has 4",)),
])
def test_bad_input_is_one_line_and_exit_2(args, fragments):
    assert_one_line_error(run(*args), *fragments)


@pytest.fixture
def bad_files(tmp_path):
    def npy(name, array):
        np.save(tmp_path / name, array)
        return tmp_path / name
    files = {
        "shape": npy("shape.npy", np.zeros((4, 5))),
        "vector": npy("vector.npy", np.zeros(6)),
        "dtype": npy("dtype.npy", np.ones((4, 6), dtype=np.int64)),
        "complex": npy("complex.npy", np.ones((4, 6), dtype=np.complex128)),
        "zero_wi": npy("zero_wi.npy", np.array([[0, 0, 1, 0, 0, 1], [0, 0, 0, 0, 0, 1.0]])),
        "zero_wo": npy("zero_wo.npy", np.array([[0, 0, 1, 0, 0, 0.0]])),
        "nan": npy("nan.npy", np.array([[0, 0, 1, 0, 0, 1], [0, 0, np.nan, 0, 0, 1]])),
        "text": tmp_path / "text.npy",
        "npz": tmp_path / "pairs.npz",
    }
    files["text"].write_text("wi and wo\n")
    np.savez(files["npz"], a=np.zeros((2, 6)))
    return tmp_path, files


@pytest.mark.parametrize("key, fragments", [
    ("shape", ("shape.npy", "shape (4, 5)", "(N, 6)")),
    ("vector", ("vector.npy", "shape (6,)")),
    ("dtype", ("dtype.npy", "dtype int64", "float")),
    ("complex", ("complex.npy", "complex128")),
    ("zero_wi", ("zero_wi.npy", "row 1", "wi has zero length")),
    ("zero_wo", ("zero_wo.npy", "row 0", "wo has zero length")),
    ("nan", ("nan.npy", "row 1", "nan")),
    ("text", ("text.npy", "not a readable .npy")),
    ("npz", ("pairs.npz", ".npz")),
])
def test_bad_directions_file(bad_files, key, fragments):
    tmp_path, files = bad_files
    result = run("eval", "lambert", "--directions", files[key], "--out", tmp_path / "out.npy")
    assert_one_line_error(result, *fragments)
    assert not (tmp_path / "out.npy").exists()


def test_missing_directions_file(tmp_path):
    assert_one_line_error(run("eval", "lambert", "--directions", tmp_path / "none.npy", "--out",
                              tmp_path / "o.npy"), "none.npy", "does not exist")


@pytest.mark.parametrize("target, fragments", [
    ("missing/dir/out.npy", ("cannot write", "does not exist")),
    (".", ("cannot write", "directory")),
    ("plain.txt/out.npy", ("cannot write", "not a directory")),
])
def test_unwritable_output(tmp_path, target, fragments):
    np.save(tmp_path / "in.npy", np.array([[0, 0, 1, 0, 0, 1.0]]))
    (tmp_path / "plain.txt").write_text("x")
    result = run("eval", "lambert", "--directions", tmp_path / "in.npy", "--out", tmp_path / target)
    assert_one_line_error(result, *fragments)


def test_unwritable_demo_directory(tmp_path):
    (tmp_path / "plain.txt").write_text("x")
    assert_one_line_error(run("demo", "--out", tmp_path / "plain.txt"), "plain.txt")
    assert_one_line_error(run("demo", "--out", tmp_path / "plain.txt" / "sub"), "plain.txt")


@pytest.mark.parametrize("text, fragments", [
    (None, ("does not exist",)),
    ('model = "lambert"\nreflectance = \n', ("not valid TOML", "line 2")),
    ("reflectance = 0.5\n", ("model is missing", "'model' key naming one of lambert")),
    ("model = 3\n", ("model=3 must be a string",)),
    ('model = "lamber"\n', ("did you mean 'lambert'",)),
    ('model = "lambert"\ncolour = 0.5\n', ("unknown parameter 'colour'", "reflectance")),
    ('model = "lambert"\nreflectance = "grey"\n', ("reflectance='grey' is not a number",)),
    ('model = "lambert"\nreflectance = nan\n', ("not finite",)),
    ('model = "cook-torrance"\nalpha = -1\n', ("alpha=-1", "out of range")),
    ('model = "sum"\n', ("[[components]]",)),
    ('model = "sum"\n[[components]]\nreflectance = 0.5\n', ("components[0]", "'model'")),
    ('model = "sum"\n[[components]]\nmodel = "lambert"\nalbedo = 1\n',
     ("components[0]", "unknown parameter 'albedo'")),
])
def test_bad_material_file(tmp_path, text, fragments):
    path = tmp_path / "m.toml"
    if text is not None:
        path.write_text(text)
    line = assert_one_line_error(run("eval", "--material", path, *PAIR), *fragments)
    assert "m.toml" in line


def test_model_and_a_material_file_are_two_materials():
    """MODEL and --material are two materials; a command that shades one says so."""
    assert_one_line_error(run("eval", "lambert", "--material", MATERIALS / "gold.toml", *PAIR),
                          "eval takes one material, got 2", "MODEL, --material")


def test_bad_p_over_a_material_file():
    assert_one_line_error(run("albedo", "--material", MATERIALS / "plastic.toml",
                              "-p", "reflectance=0.5"),
                          "-p: sum: unknown parameter 'reflectance'; parameters are components")


# -- one check of a spec, wherever it was written -------------------------------------------------
# Each problem as the TOML lines of a material (the components of a sum as [[HEAD.components]]
# tables), and the message as (key the message is placed at, or None for the table; the rest).
SPEC_PROBLEMS = {
    "bad model": (['model = "lamber"'],
                  ("model", ": unknown model 'lamber' (did you mean 'lambert'?); models are: "
                            "lambert, phong")),
    "bad component": (['model = "sum"', "[[{head}components]]", "reflectance = 0.5"],
                      ("components[0].model", " is missing; a component needs a 'model' key "
                                              "naming one of lambert")),
    "unknown parameter": (['model = "lambert"', "albedo = 0.5"],
                          (None, ": lambert: unknown parameter 'albedo'; parameters are "
                                 "reflectance")),
    "bad value": (['model = "lambert"', "reflectance = 2"],
                  (None, ": lambert: reflectance=2 is out of range; allowed [0, 1] (1)")),
}


def _spec_source(kind, tmp_path, lines):
    """(command line, file, key of the material in it) for a material written in ``kind``."""
    if kind == "material file":
        path = tmp_path / "m.toml"
        path.write_text("\n".join(lines).format(head="") + "\n")
        return ("eval", "--material", path, *PAIR), path, ""
    if kind == "scene file":
        path = tmp_path / "scene.toml"
        path.write_text('[[objects]]\ntype = "sphere"\nmaterial = "m"\n[materials.m]\n'
                        + "\n".join(lines).format(head="materials.m.") + "\n")
        return ("sphere", path, "--out", tmp_path / "x.png"), path, "materials.m"
    path = tmp_path / "campaign.toml"
    path.write_text("[campaign]\nseed = 1\n[[materials]]\n"
                    + "\n".join(lines).format(head="materials.") + "\n")
    return ("campaign", path, "--out", tmp_path / "out"), path, "materials[0]"


@pytest.mark.parametrize("kind", ["material file", "scene file", "campaign file"])
@pytest.mark.parametrize("problem", sorted(SPEC_PROBLEMS))
def test_a_bad_spec_gets_the_same_message_in_every_file(tmp_path, kind, problem):
    lines, (key, text) = SPEC_PROBLEMS[problem]
    args, path, table = _spec_source(kind, tmp_path, lines)
    place = ".".join(k for k in (table, key) if k)
    expected = f"{path}: {place}{text}" if place else f"{path}{text}"
    line = assert_one_line_error(run(*args))
    assert line.startswith(f"brdfviz: error: {expected}"), line
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, message", [
    (("lamber",), "unknown model 'lamber' (did you mean 'lambert'?); models are: lambert, "),
    (("sum", "-p", "components=1"), "components cannot be given with -p; write a material "
                                    "file with [[components]] tables"),
    (("lambert", "-p", "albedo=0.5"), "-p: lambert: unknown parameter 'albedo'; parameters "
                                      "are reflectance"),
    (("lambert", "-p", "reflectance=2"), "-p: lambert: reflectance=2 is out of range; allowed "
                                         "[0, 1] (1)"),
])
def test_a_bad_spec_from_the_command_line(args, message):
    line = assert_one_line_error(run("eval", *args, *PAIR))
    assert message in line


@pytest.mark.parametrize("file_text, flags, expected", [
    # a -p value is named as coming from -p, a value of the file as coming from the file
    ('model = "cook-torrance"\nalpha = 0.2\n', ("-p", "alpha=-1"),
     "-p: cook-torrance: alpha=-1 is out of range"),
    ('model = "cook-torrance"\nalpha = -1\n', ("-p", "f0=0.5"),
     "{path}: cook-torrance: alpha=-1 is out of range"),
    ('model = "cook-torrance"\n', ("-p", "alpah=0.1"),
     "-p: cook-torrance: unknown parameter 'alpah' (did you mean 'alpha'?)"),
    # a check across parameters names both places
    ('model = "phong-normalized"\nreflectance = 0.6\n', ("-p", "specular=0.6"),
     "{path} with -p: phong-normalized: reflectance + specular = 1.2 > 1"),
])
def test_p_over_a_material_file_names_where_the_bad_value_is(tmp_path, file_text, flags,
                                                              expected):
    path = tmp_path / "m.toml"
    path.write_text(file_text)
    line = assert_one_line_error(run("eval", "--material", path, *flags, *PAIR))
    assert expected.format(path=path) in line


def test_a_p_value_is_checked_once_by_the_model(monkeypatch):
    from brdfviz.params import Param
    calls = []
    validate = Param.validate

    def counting(self, value, where):
        calls.append((self.name, value))
        return validate(self, value, where)
    monkeypatch.setattr(Param, "validate", counting)
    ok("eval", "cook-torrance", "-p", "alpha=0.3", "-p", "f0=0.5,0.6,0.7", *PAIR)
    assert calls.count(("alpha", 0.3)) == 1 and calls.count(("f0", [0.5, 0.6, 0.7])) == 1


def test_a_material_spec_is_named_in_its_error(tmp_path):
    line = assert_one_line_error(run("albedo", "lambert", "--material", "phong p=-3"))
    assert "'--material': 'phong p=-3': phong: p=-3 is out of range; allowed [0, 1e+06]" in line
    assert "-p" not in line


def test_convert_to_merl_needs_three_channels(tmp_path):
    from brdfviz.gonio import Instrument, measure
    from brdfviz.tables import write_table
    four = make_brdf("lambert", reflectance=[0.1, 0.2, 0.3, 0.4])
    write_table(measure(four, Instrument(grid="regular", step_deg=45), seed=0), tmp_path / "t.npz")
    assert_one_line_error(run("convert", tmp_path / "t.npz", "--out", tmp_path / "t.binary"),
                          "a MERL file holds 3 channels; the table has 4")
    assert not (tmp_path / "t.binary").exists()


class TestCheckSpec:
    def test_value(self):
        from brdfviz.brdf import check_spec
        spec = {"model": "sum", "components": [{"model": "Lambert", "reflectance": 0.5},
                                               make_brdf("phong")]}
        assert check_spec(spec).name == "sum"
        assert check_spec({"model": "Cook-Torrance", "alpha": "not checked"}).name == \
            "cook-torrance"

    def test_places_and_error_class(self):
        from brdfviz.brdf import check_spec
        from brdfviz.scene_file import SceneError
        from brdfviz.tomlcheck import Place
        at = Place("s.toml", error=SceneError)["materials"]["m"]
        with pytest.raises(SceneError, match=r"^s\.toml: materials\.m\.components\[1\]: "
                                             r"ward: unknown parameter 'alfa' \(did you mean "
                                             r"'alpha'\?\)"):
            check_spec({"model": "sum", "components": [{"model": "lambert"},
                                                       {"model": "ward", "alfa": 1}]}, at)
        with pytest.raises(SceneError, match=r"^s\.toml: materials\.m=3 must be a table"):
            check_spec(3, at)
        with pytest.raises(SceneError, match=r"^s\.toml: materials\.m\.components=\[\]; a "
                                             r"sum needs one or more \[\[components\]\]"):
            check_spec({"model": "sum", "components": []}, at)
        with pytest.raises(SceneError, match=r"^-p: lambert: unknown parameter 'kd'"):
            check_spec({"model": "lambert", "kd": 1}, at,
                       origins={"kd": Place("-p", error=SceneError)})

    def test_nan(self):
        # values are the model's to check: a NaN passes the structure check, not the build
        from brdfviz.brdf import brdf_from_dict, check_spec
        from brdfviz.errors import ParameterError
        spec = {"model": "lambert", "reflectance": float("nan")}
        assert check_spec(spec).name == "lambert"
        with pytest.raises(ParameterError, match=r"^m\.toml: lambert: reflectance=nan is not "
                                                 r"finite"):
            brdf_from_dict(spec, "m.toml")


# -- materials and files ---------------------------------------------------------------------
@pytest.mark.parametrize("path", sorted(MATERIALS.glob("*.toml")), ids=lambda p: p.name)
def test_example_materials_load(path):
    m = load_material(path)
    assert m.channels == 3
    f = m.f([0.3, 0.0, 0.95393920141694566], [-0.3, 0.0, 0.95393920141694566])
    assert np.all(np.isfinite(f)) and np.all(f > 0)


def test_gold_eta_k_are_mitsubas_au_preset():
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    params = mi.traverse(mi.load_dict({"type": "conductor", "material": "Au"}))
    gold = load_material(MATERIALS / "gold.toml")
    np.testing.assert_allclose(gold.eta, list(params["eta.value"]), rtol=1e-5)
    np.testing.assert_allclose(gold.k, list(params["k.value"]), rtol=1e-5)


def test_to_dict_round_trips():
    m = load_material(MATERIALS / "plastic.toml")
    d = m.to_dict()
    assert d["model"] == "sum" and d["components"][0]["model"] == "lambert"
    from brdfviz import brdf_from_dict
    assert brdf_from_dict(d) == m


def test_read_directions_npy_normalizes_tiny_and_huge_vectors(tmp_path):
    a = np.array([[1e-200, 0, 1e-200, 0, 0, 3e300]])
    np.save(tmp_path / "d.npy", a)
    wi, wo = read_directions_npy(tmp_path / "d.npy")
    np.testing.assert_allclose(wi, [[math.sqrt(0.5), 0, math.sqrt(0.5)]], rtol=1e-15)
    np.testing.assert_allclose(wo, [[0, 0, 1]])


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    target = tmp_path / "t.txt"
    write_text_atomic(target, "old\n")
    with pytest.raises(TypeError):
        write_text_atomic(target, None)                  # fails while writing
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["t.txt"]
    with pytest.raises(InputError, match="cannot write"):
        write_npy_atomic(tmp_path / "no" / "x.npy", np.zeros((2, 3)))
    write_npy_atomic(tmp_path / "table", np.ones((2, 3)))    # no .npy suffix is added
    assert np.load(tmp_path / "table").shape == (2, 3)
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(tmp_path / "table").st_mode & 0o777 == 0o666 & ~umask   # not mkstemp's 0600


# -- one vocabulary: renamed options, instrument keys, tables as materials, fit --out ---------------
@pytest.mark.parametrize("args, fragments", [
    (("albedo", "lambert", "--theta", "0,45"), ("--theta was renamed --theta-i",)),
    (("albedo", "lambert", "--method", "mc", "--samples", "10"),
     ("--samples was renamed --mc-samples",)),
    (("albedo", "lambert", "--plot", "a.png"), ("--plot was renamed --out",)),
    (("albedo", "lambert", "--compare", "phong"), ("--compare was renamed --material",)),
    (("eval", "lambert", "--dirs", "x.npy", "--out", "y.npy"), ("--dirs was renamed --directions",)),
    (("fit", "t.npz", "--model", "ward"), ("--model was renamed MODEL", "brdfviz fit TABLE MODEL")),
    (("fit", "t.npz", "ward", "--samples", "10"), ("--samples was renamed --subsample",)),
    (("fit", "t.npz", "ward", "--plot", "f.png"), ("--plot was renamed --plot-out",)),
    (("gonio", "lambert", "--quantize", "12bit", "--out", "x.csv"),
     ("--quantize was renamed --quantization STEP or --bits N",)),
    (("gonio", "lambert", "--saturate", "5", "--out", "x.csv"),
     ("--saturate was renamed --saturation",)),
    (("sphere", "--animate", "x.gif"), ("--animate was renamed --out FILE.gif",)),
    (("raster", "--compare", "c.png"), ("--compare was renamed --compare-out",)),
    (("lobe", "lambert", "--compare", "phong"), ("--compare was renamed --material",)),
    (("demo", "outdir"), ("--out DIR", "brdfviz demo --out outdir")),
    (("convert", "a.npz", "b.csv"), ("--out", "brdfviz convert a.npz --out b.csv")),
])
def test_a_renamed_option_names_its_replacement(tmp_path, monkeypatch, args, fragments):
    monkeypatch.chdir(tmp_path)         # nothing is written, wherever the old name pointed
    assert_one_line_error(run(*args), *fragments)
    assert list(tmp_path.iterdir()) == []


def test_every_instrument_flag_is_its_file_key(tmp_path):
    """gonio's instrument flags are the keys of an instrument file (with - for _), and a file
    with those keys measures the same table as the flags."""
    import dataclasses
    from brdfviz.gonio import Instrument
    from brdfviz.tables import read_table
    from brdfviz_cli.gonio import SETTINGS, command
    fields = {f.name for f in dataclasses.fields(Instrument)}
    flags = {o for p in command.params for o in p.opts}
    for key, *_ in SETTINGS:
        assert key in fields and "--" + key.replace("_", "-") in flags, key
    settings = {"step_deg": 30, "noise": 0.05, "bits": 8, "saturation": 2.0}
    (tmp_path / "lab.toml").write_text('grid = "regular"\n' + "".join(
        f"{k} = {v}\n" for k, v in settings.items()))
    ok("gonio", "lambert", "--instrument", tmp_path / "lab.toml", "--seed", "3",
       "--out", tmp_path / "a.npz")
    ok("gonio", "lambert", "--grid", "regular", "--seed", "3", "--out", tmp_path / "b.npz",
       *(a for k, v in settings.items() for a in ("--" + k.replace("_", "-"), v)))
    a, b = read_table(tmp_path / "a.npz"), read_table(tmp_path / "b.npz")
    assert len(a) == len(b) == 3 * 3 * 12 and np.array_equal(a.value, b.value)
    levels = np.unique(a.value) / (2.0 / 255)      # an 8-bit ADC over [0, 2]: whole levels
    assert np.allclose(levels, np.round(levels))


@pytest.fixture(scope="module")
def plastic_table(tmp_path_factory):
    """A small noise-free regular table of a glossy Cook-Torrance, as .npz."""
    from brdfviz.gonio import Instrument, measure
    from brdfviz.tables import write_table
    path = tmp_path_factory.mktemp("tables") / "plastic.npz"
    brdf = make_brdf("cook-torrance", alpha=0.25, fresnel="schlick", f0=[0.9, 0.6, 0.3])
    write_table(measure(brdf, Instrument(grid="regular", step_deg=10), seed=0), path)
    return path, brdf


def test_a_table_is_a_material_wherever_a_model_is(plastic_table):
    path, _ = plastic_table
    pair = ("--wi", "30,0", "--wo", "40,180", "--json")
    ref = json.loads(ok("eval", "tabulated", "-p", f"path={path}", *pair).output)["f_r"]
    assert np.max(ref) > 0
    for args in (("eval", path), ("eval", "--material", path)):
        assert json.loads(ok(*args, *pair).output)["f_r"] == ref
    rows = json.loads(ok("albedo", "--material", path, "lambert", "--theta-i", "0,60",
                         "--json").output)
    assert [m["label"] for m in rows["models"]] == ["plastic.npz (tabulated)", "lambert"] or \
        [m["label"] for m in rows["models"]] == ["lambert", "plastic.npz (tabulated)"]
    assert_one_line_error(run("eval", path.with_suffix(".csv"), *pair), "plastic.csv")


def test_fit_out_is_a_material_every_command_takes(plastic_table, tmp_path):
    path, truth = plastic_table
    fitted = tmp_path / "fitted.toml"
    summary = json.loads(ok("fit", path, "cook-torrance", "-p", "fresnel=schlick", "--starts",
                            "1", "--subsample", "3000", "--no-delta-e", "--out", fitted,
                            "--json").output)
    (fit,) = summary["fits"]
    assert fit["out"] == str(fitted)
    text = fitted.read_text()
    comments = [line for line in text.splitlines() if line.startswith("#")]
    assert comments[0] == f"# cook-torrance fitted to {path} by brdfviz fit"
    assert any(f"RMS {fit['errors']['rms']:.4g} 1/sr" in line for line in comments)
    brdf = load_material(fitted)
    assert brdf.to_dict() == make_brdf("cook-torrance", **{
        k: v for k, v in fit["params"].items() if k != "model"}).to_dict()
    assert brdf.alpha == pytest.approx(truth.alpha, rel=1e-3)     # noise-free: recovered
    pair = ("--wi", "20,0", "--wo", "35,180", "--json")
    f_file = json.loads(ok("eval", "--material", fitted, *pair).output)["f_r"]
    wi, wo = (np.array([math.sin(math.radians(t)) * c, 0, math.cos(math.radians(t))])
              for t, c in ((20, 1), (35, -1)))
    assert np.allclose(f_file, brdf.f(wi, wo), rtol=1e-12)
    r = json.loads(ok("sphere", "--material", fitted, "--size", "32x32", "--out",
                      tmp_path / "s.png", "--json").output)
    assert r["radiance"]["max"] > 0
    assert_one_line_error(run("fit", path, "ward", "--out", tmp_path / "f.json"), "--out",
                          "FILE.toml")


def test_fit_names_the_choices_it_held_at_their_defaults(plastic_table):
    """A choice neither -p nor --material set is held at the model's default; the output
    says so and lists the others (a Cook-Torrance with the default fresnel=none cannot fit a
    plastic), and says nothing of the choices the user made."""
    path, _ = plastic_table
    common = ("--starts", "1", "--subsample", "2000", "--no-delta-e")
    text = ok("fit", path, "cook-torrance", *common).output
    (line,) = [x for x in text.splitlines() if x.startswith("  defaults, not chosen:")]
    assert "distribution=ggx (or beckmann)" in line
    assert "fresnel=none (or schlick, dielectric, conductor)" in line
    chosen = ok("fit", path, "cook-torrance", "-p", "fresnel=schlick", *common, "--json")
    (fit,) = json.loads(chosen.output)["fits"]
    assert fit["default_choices"] == {"distribution": ["beckmann"]}
    both = ok("fit", path, "cook-torrance", "-p", "fresnel=schlick", "-p", "distribution=ggx",
              *common).output
    assert "defaults, not chosen" not in both
    assert "defaults, not chosen" not in ok("fit", path, "lambert", *common).output


def _png(path):
    from PIL import Image
    return np.asarray(Image.open(path).convert("RGB"))


def _find(patch, image):
    """Whether ``patch`` occurs in ``image`` exactly (both uint8 RGB)."""
    from numpy.lib.stride_tricks import sliding_window_view
    h, w, _ = patch.shape
    windows = sliding_window_view(image, (h, w, 3))[..., 0, :, :, :]
    return bool(np.any(np.all(windows == patch, axis=(-3, -2, -1))))


@pytest.mark.parametrize("command", ["sphere", "raster"])
def test_several_materials_make_one_labelled_sheet_under_the_same_light(command, tmp_path):
    """Each tile of the sheet is the picture of that material alone, under the scene's light."""
    gold, clay = MATERIALS / "gold.toml", MATERIALS / "clay.toml"
    size = ("--size", "40x40")
    r = json.loads(ok(command, "--material", gold, "--material", clay, *size, "--out",
                      tmp_path / "sheet.png", "--json").output)
    assert r["outputs"][0]["tiles"] == 2
    sheet = _png(tmp_path / "sheet.png")
    patches = []
    for m in (gold, clay):
        ok(command, "--material", m, *size, "--out", tmp_path / f"{m.stem}.png")
        patches.append(_png(tmp_path / f"{m.stem}.png")[12:28, 12:28])
        assert _find(patches[-1], sheet), m.name
    assert not np.array_equal(*patches)
    # the labels: dark text on the light caption strip below the tiles
    assert sheet.shape[0] > 40 + 20 and (sheet < 100).any()
    assert_one_line_error(run(command, "--material", gold, "--material", clay, *size,
                              "--out", tmp_path / "x.npy"), "2 materials make a PNG sheet")


def test_sphere_on_a_scene_of_meshes_only_says_so(tmp_path):
    scene = tmp_path / "meshes.toml"
    scene.write_text('[camera]\neye = [0, 0, 5]\nwidth = 16\nheight = 16\n[[objects]]\n'
                     'type = "mesh"\nshape = "icosphere"\nmaterial = "m"\n[materials.m]\n'
                     'model = "lambert"\n[[lights]]\ntype = "directional"\n')
    assert_one_line_error(run("sphere", scene, "--out", tmp_path / "x.png"), "no spheres",
                          "1 mesh", "brdfviz raster")
    assert not (tmp_path / "x.png").exists()
    ok("raster", scene, "--out", tmp_path / "r.png")
