"""The README cannot drift: every command it shows runs, in order, in one directory, and prints
what the README shows (timings excepted); its Python runs; its scene-file section names every
key a scene file takes and its example loads; its model list and defaults are the code's.

Run as a script (``python tests/test_readme.py``) to print each shown output next to the one
the command prints now."""

import os
import re
import shlex
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.M | re.S)


def blocks(lang):
    """The bodies of the README's fenced blocks of ``lang``, with their line numbers."""
    return [(README[:m.start()].count("\n") + 1, m.group(2)) for m in FENCE.finditer(README)
            if m.group(1) == lang]


def section(title):
    """The text of the README section ``## title`` (to the next ``## ``)."""
    start = README.index(f"\n## {title}\n")
    end = README.find("\n## ", start + 1)
    return README[start:end if end > 0 else None]


def transcript():
    """[(line, command, shown output lines or None when nothing is shown), ...] of every
    ``$ command`` in the README's text blocks, in order."""
    steps = []
    for line, body in blocks("text"):
        for k, text in enumerate(body.splitlines()):
            if text.startswith("$ ") and re.search(r" \[[A-Z-]", text):
                steps.append([line + 1 + k, None, []])     # a synopsis, not a command
            elif text.startswith("$ "):
                steps.append([line + 1 + k, text[2:], []])
            elif steps and steps[-1][0] >= line:
                steps[-1][2].append(text)
    for step in steps:                      # a blank line ends the output shown
        while step[2] and not step[2][-1].strip():
            step[2].pop()
    return [(n, cmd, shown or None) for n, cmd, shown in steps if cmd is not None]


# -- timings are not compared: they are masked, and so are the widths of table columns ----------
TIMING = re.compile(r"\d+(\.\d+)?\s*(ms|s|tables/s)\b")


def normalized(lines):
    out, drop_last = [], False
    for text in lines:
        tokens = TIMING.sub("<t>", text).split()
        if tokens and tokens[-1] == "ms":          # a table whose last column is a timing
            drop_last = True
        elif drop_last and tokens and tokens[-1].isdigit():
            tokens = tokens[:-1]
        else:
            drop_last = False
        out.append(" ".join(tokens))
    return out


def same(shown, printed):
    """Whether the printed lines are the shown ones; a shown ``...`` ends a shown prefix."""
    shown = normalized(shown)
    printed = normalized(printed)
    if shown and shown[-1] == "...":
        return printed[:len(shown) - 1] == shown[:-1]
    return printed == shown


# -- running the transcript ------------------------------------------------------------------------
def run_step(command, state):
    """(exit status, printed lines) of one README command, run in the current directory."""
    from conftest import run
    words = shlex.split(command)
    if words[0] == "brdfviz":
        result = run(*words[1:])
        if result.exception is not None and not isinstance(result.exception, SystemExit):
            raise result.exception
        state["status"] = result.exit_code
        return result.exit_code, result.output.splitlines()
    if words == ["echo", "$?"]:
        return 0, [str(state["status"])]
    if words[0] == "head" and words[1].startswith("-"):
        return 0, Path(words[2]).read_text().splitlines()[:int(words[1][1:])]
    if words[0].endswith("python") and words[1] == "-c":
        exec(compile(words[2], "<README>", "exec"), {})
        return 0, []
    raise AssertionError(f"the README runs {words[0]!r}, which this test does not know")


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A directory with the repository's data/ in it, as the README's commands expect."""
    here = tmp_path_factory.mktemp("readme")
    (here / "data").symlink_to(ROOT / "data")
    old = os.getcwd()
    os.chdir(here)
    yield here
    os.chdir(old)


def outputs():
    """[(line, command, shown, status, printed), ...] of the whole README, run in order."""
    state = {"status": 0}
    got = []
    for line, command, shown in transcript():
        status, printed = run_step(command, state)
        got.append((line, command, shown, status, printed))
    return got


def test_every_readme_command_prints_what_the_readme_shows(workdir):
    steps = transcript()
    assert len(steps) > 25 and any(c.startswith("brdfviz fit") for _, c, _ in steps)
    failures = []
    for line, command, shown, status, printed in outputs():
        errors = bool(shown) and shown[0].startswith("brdfviz: error:")
        if errors != (status == 2) or (not errors and status not in (0, 1)):
            failures.append(f"README.md:{line}: {command}: exit status {status}\n"
                            + "\n".join(printed))
        elif shown is not None and not same(shown, printed):
            failures.append(f"README.md:{line}: {command}\nshown:\n" + "\n".join(shown)
                            + "\nprinted now:\n" + "\n".join(printed))
    assert not failures, "\n\n".join(failures)
    for name in ("f.npy", "sphere.png", "sheet.png", "gold.gif", "lobe.png", "polar.png",
                 "albedo.png", "slice.png", "plastic.npz", "measured.png", "fitted.toml",
                 "fit.png", "pair.png", "cmp.png", "bench/report.md", "camp/manifest.json"):
        assert (workdir / name).stat().st_size > 0, name


def test_the_readme_python_runs(workdir):
    (code_line, code), = blocks("python")
    exec(compile(code, f"README.md:{code_line}", "exec"), {})
    from PIL import Image
    for name in ("polar.png", "lobe.png", "three.png"):
        assert np.asarray(Image.open(workdir / name).convert("L")).std() > 5, name
    from brdfviz import load_material
    fitted = load_material(workdir / "fitted.toml")
    assert fitted.name == "cook-torrance" and fitted.alpha == pytest.approx(0.2, rel=0.1)


# -- the sections that describe the code ---------------------------------------------------------
def test_the_scene_file_section_names_every_key_and_its_example_loads(tmp_path):
    from brdfviz import scene_file
    from brdfviz.lights import LIGHTS
    from brdfviz.scene_file import load_scene, scene_with
    from brdfviz.sphere import render_sphere
    text = section("Scene files")
    keys = {*scene_file.TOP_KEYS, *scene_file.CAMERA_KEYS, *scene_file.SPHERE_KEYS,
            *scene_file.MESH_KEYS, *scene_file.RENDER_KEYS, *scene_file.SPECTRUM_KEYS, "file"}
    for cls in LIGHTS.values():
        keys |= {p.name for p in cls.PARAMS}
        assert f"`{cls.name}`" in text, cls.name
    missing = sorted(k for k in keys if f"`{k}`" not in text and f"[{k}" not in text)
    assert not missing, f"keys of a scene file the README does not name: {missing}"
    (example_line, example), = [b for b in blocks("toml") if "[[lights]]" in b[1]]
    (tmp_path / "scenes").mkdir()
    (tmp_path / "materials").symlink_to(ROOT / "data" / "materials")
    path = tmp_path / "scenes" / "example.toml"
    path.write_text(example)
    scene = load_scene(path)
    assert sorted(type(light).name for light in scene.lights) == ["directional", "point", "spot"]
    assert scene.spheres[0].brdf.alpha == 0.3          # the override of the file's 0.2
    image = render_sphere(scene_with(scene, size=(24, 24)), samples=1)
    assert image.max() > 0.1


def test_every_model_is_in_the_readme():
    from brdfviz import BRDF_MODELS
    missing = [name for name in BRDF_MODELS if name.replace("-normalized", "") not in README
               and f"`{name}`" not in README]
    assert not missing


def test_defaults_the_readme_and_docstrings_state_are_the_code_s():
    from brdfviz.raster import rasterize
    from brdfviz.raster.mesh import DEFAULT_TESSELLATION, scene_meshes
    assert f"segments, default {DEFAULT_TESSELLATION})" in section("A tour of the command line")
    for f in (rasterize, scene_meshes):
        said = re.findall(r"\(default\s+:data:`[\w.]*DEFAULT_TESSELLATION`, (\d+)\)", f.__doc__)
        assert said == [str(DEFAULT_TESSELLATION)], f.__name__


def test_the_front_door_is_lazy_and_offers_every_name():
    import subprocess
    code = ("import sys, brdfviz\n"
            "heavy = [m for m in ('numba', 'colour', 'matplotlib', 'scipy', 'pyvista') "
            "if m in sys.modules]\n"
            "print(','.join(heavy))\n"
            "for name in brdfviz.__all__:\n"
            "    getattr(brdfviz, name)\n"
            "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout.splitlines()
    assert out == ["", "ok"], out
    import brdfviz
    text = section("From Python")
    assert not [n for n in brdfviz._LAZY if f"`{n}`" not in text and n not in (
        "scene_from_dict", "render_light_sweep", "load_instrument")]


if __name__ == "__main__":                      # print what the README shows against now
    sys.path.insert(0, str(Path(__file__).parent))
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "data").symlink_to(ROOT / "data")
        os.chdir(d)
        for line, command, shown, status, printed in outputs():
            mark = "ok" if shown is None or same(shown, printed) else "DIFFERS"
            print(f"--- README.md:{line} [{mark}] status {status}: $ {command}")
            if mark != "ok":
                print("\n".join(printed))


def test_the_constants_docstrings_state_are_the_code_s():
    """Every ':data:`NAME` = VALUE' in a brdfviz docstring is the module's NAME."""
    import importlib
    import pkgutil
    import re

    import brdfviz
    stated = 0
    for info in pkgutil.walk_packages(brdfviz.__path__, "brdfviz."):
        module = importlib.import_module(info.name)
        text = open(module.__file__, encoding="utf-8").read()
        for name, value in re.findall(r":data:`~?([\w.]+)` = ([-+\d.e]+)\b", text):
            assert getattr(module, name.rsplit(".", 1)[-1]) == float(value), (info.name, name)
            stated += 1
    assert stated >= 2
