"""Headless VTK: the window class is probed once in a subprocess and cached, a crashing or
failing class becomes a clear error naming the Debian packages, no display is detected."""

import pytest

from brdfviz.errors import BrdfvizError
from brdfviz.plots import vtk as bv

from conftest import assert_one_line_error, run


@pytest.fixture
def fresh(monkeypatch):
    """The module's cache emptied for one test (and restored after)."""
    monkeypatch.setattr(bv, "_chosen", None)
    monkeypatch.setattr(bv, "_pending", {})
    return bv


def test_a_working_class_is_found_and_cached(fresh, monkeypatch):
    cls = fresh.window_class()
    assert cls in fresh.OFFSCREEN_CLASSES
    monkeypatch.setattr(fresh, "_spawn", lambda c: pytest.fail("probed twice"))
    assert fresh.window_class() == cls


def test_started_probe_is_used(fresh):
    fresh.start_probe()
    assert len(fresh._pending) == 1
    assert fresh.window_class() in fresh.OFFSCREEN_CLASSES
    assert not fresh._pending


def test_crashing_classes_become_one_clear_error(fresh, monkeypatch):
    # a class that cannot load kills its process (SIGSEGV): the probe survives and says so
    monkeypatch.setattr(fresh, "_PROBE", "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)")
    with pytest.raises(BrdfvizError) as e:
        fresh.window_class()
    text = str(e.value)
    assert "signal 11" in text
    for package in ("libegl1", "libegl-mesa0", "libgl1-mesa-dri", "libosmesa6"):
        assert package in text
    assert "\n" not in text


def test_other_failures_name_the_reason(fresh, monkeypatch):
    monkeypatch.setattr(fresh, "_PROBE", "raise SystemExit('no EGL device here')")
    with pytest.raises(BrdfvizError, match="no EGL device here"):
        fresh.window_class()


def test_import_pyvista_selects_the_class():
    import os
    pv = bv.import_pyvista()
    assert os.environ[bv.ENV] == bv.window_class() and pv.OFF_SCREEN
    from pyvista.plotting import tools      # the probe's answer spares pyvista its own check
    assert tools.SUPPORTS_PLOTTING is True
    plotter = pv.Plotter(off_screen=True, window_size=[16, 16])
    assert plotter.render_window.GetClassName() == bv.window_class()
    plotter.close()


def test_no_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    assert not bv.display_available()
    with pytest.raises(BrdfvizError, match="DISPLAY is not set.*--out"):
        bv.import_pyvista(interactive=True)
    monkeypatch.setenv("DISPLAY", ":9876")           # nothing listens there
    assert not bv.display_available()
    line = assert_one_line_error(run("lobe", "phong", "--interactive"), "no display")
    assert "--out" in line


_RENDER = """
import sys, numpy as np
if sys.argv[1] == "pyplot-first":
    import matplotlib.pyplot
from brdfviz import make_brdf
from brdfviz.plots.lobe import lobe_mesh, render_lobes
m = lobe_mesh(make_brdf("phong-normalized", n=40), 45.0, resolution=16)
image = render_lobes([m], ["phong"], size=(160, 120))
np.save(sys.argv[2], image)
print(type(sys.modules["matplotlib.pyplot"]).__name__, "matplotlib.figure" in sys.modules)
"""


def test_a_lobe_renders_without_pyplot_and_the_same_pixels(tmp_path):
    """pyvista imports pyplot at start-up; import_pyvista defers it, and the picture is the same
    as with pyplot imported first (byte for byte)."""
    import subprocess
    import sys

    import numpy as np
    images, said = [], []
    for mode in ("deferred", "pyplot-first"):
        path = tmp_path / f"{mode}.npy"
        done = subprocess.run([sys.executable, "-c", _RENDER, mode, str(path)],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        said.append(done.stdout.split())
        images.append(np.load(path))
    assert said == [["DeferredModule", "False"], ["module", "True"]]
    assert images[0].shape == (120, 160, 3) and images[0].std() > 1      # not blank
    np.testing.assert_array_equal(images[0], images[1])


_DEFERRED = """
import sys
from brdfviz.plots.vtk import defer_import
assert defer_import("matplotlib.pyplot") and not defer_import("matplotlib.pyplot")
assert not defer_import("matplotlib.no_such_module")
import matplotlib
stub = matplotlib.pyplot
assert "matplotlib.figure" not in sys.modules
from matplotlib.pyplot import Figure          # the first read imports the real module
import matplotlib.pyplot as plt
assert plt is sys.modules["matplotlib.pyplot"] is matplotlib.pyplot is not stub
assert stub.Figure is plt.Figure is Figure and stub.rcParams is plt.rcParams
print("ok")
"""


def test_a_deferred_module_imports_the_real_one_on_first_use():
    import subprocess
    import sys
    done = subprocess.run([sys.executable, "-c", _DEFERRED], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and done.stdout.split() == ["ok"], done.stderr
    assert not bv.defer_import("brdfviz.plots.vtk")     # imported already: left alone
