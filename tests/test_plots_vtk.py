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
