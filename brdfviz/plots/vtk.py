"""Headless and interactive VTK: choose the OpenGL window class before pyvista renders.

VTK (through pyvista) needs an OpenGL context. With no display it must be told which
off-screen window class to use, through the environment variable
``VTK_DEFAULT_OPENGL_WINDOW``, which VTK reads each time it creates a render window:

- ``vtkEGLRenderWindow``: EGL, Debian packages ``libegl1 libegl-mesa0 libgl1-mesa-dri``;
- ``vtkOSOpenGLRenderWindow``: OSMesa, Debian package ``libosmesa6`` (the fallback).

A class whose libraries cannot be loaded makes the process crash (a segmentation fault)
instead of raising, so :func:`window_class` tries each candidate once in a short subprocess
(a 8 x 8 off-screen render), keeps the first that works for the rest of the process, and
raises a :class:`~brdfviz.errors.BrdfvizError` naming the Debian packages when none does. A
class set by the user in ``VTK_DEFAULT_OPENGL_WINDOW`` is tried first. The probe can run
while the caller does other work (:func:`start_probe`; :func:`import_pyvista` imports pyvista
while it runs); it takes about 0.4 s here.

Interactive use (a window with widgets) needs an X display: :func:`display_available` opens
and closes a connection to ``$DISPLAY`` with Xlib (no VTK involved), and
:func:`import_pyvista` with ``interactive=True`` selects ``vtkXOpenGLRenderWindow``.

Everyone who renders with VTK calls :func:`import_pyvista` (not ``import pyvista``).

pyvista imports matplotlib's pyplot when it starts (for a colour cycle and its matplotlib
charts, neither of which a lobe uses): 0.15-0.2 s of every 3D picture, measured.
:func:`import_pyvista` therefore puts a stand-in for ``matplotlib.pyplot`` in ``sys.modules``
first (:class:`DeferredModule`): it imports the real pyplot the first time anyone reads an
attribute of it, so every use of pyplot still works, later and through pyvista alike.

Pitfalls (measured): ``Plotter.screenshot()`` renders only on its first call, so call
``render()`` after changing the scene; multisampling adds a fixed cost per frame
(``disable_anti_aliasing()`` removes it); VTK's "gouraud" and "phong" interpolation give the
same pixels.

Examples
--------
>>> PACKAGES["vtkOSOpenGLRenderWindow"]
'libosmesa6'
>>> window_class() in OFFSCREEN_CLASSES     # doctest: +SKIP
True
"""

import importlib
import importlib.util
import os
import subprocess
import sys
import types

from ..errors import BrdfvizError

__all__ = ["OFFSCREEN_CLASSES", "PACKAGES", "X_CLASS", "DeferredModule", "defer_import",
           "display_available", "import_pyvista", "pyvista_module", "start_probe",
           "window_class"]

#: the off-screen window classes, in the order they are tried
OFFSCREEN_CLASSES = ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow")
#: the on-screen class for interactive windows
X_CLASS = "vtkXOpenGLRenderWindow"
#: Debian packages each class needs
PACKAGES = {"vtkEGLRenderWindow": "libegl1 libegl-mesa0 libgl1-mesa-dri",
            "vtkOSOpenGLRenderWindow": "libosmesa6",
            X_CLASS: "libgl1 libglx-mesa0 libx11-6"}
ENV = "VTK_DEFAULT_OPENGL_WINDOW"
PROBE_TIMEOUT_S = 60

# the probe: create a window of the class in the environment, render 8 x 8 off screen, report
_PROBE = """
from vtkmodules.vtkRenderingCore import vtkRenderWindow, vtkRenderer
import vtkmodules.vtkRenderingOpenGL2
w = vtkRenderWindow()
w.SetOffScreenRendering(1)
w.AddRenderer(vtkRenderer())
w.SetSize(8, 8)
w.Render()
print(w.GetClassName())
"""

_chosen = None          # the class that worked in this process
_pending = {}           # class -> Popen of a probe started by start_probe


def _candidates():
    user = os.environ.get(ENV)
    first = (user,) if user and user in PACKAGES and user != X_CLASS else ()
    return first + tuple(c for c in OFFSCREEN_CLASSES if c not in first)


def _spawn(cls):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env[ENV] = cls
    return subprocess.Popen([sys.executable, "-c", _PROBE], env=env, stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def start_probe():
    """Start probing the first off-screen candidate in the background (returns at once), so
    that a later :func:`window_class` only waits for what is left of it."""
    if _chosen is None and not _pending:
        cls = _candidates()[0]
        _pending[cls] = _spawn(cls)


def _probe(cls):
    """(works, reason) of rendering with window class ``cls`` in a subprocess."""
    proc = _pending.pop(cls, None) or _spawn(cls)
    try:
        out, err = proc.communicate(timeout=PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return False, f"no answer within {PROBE_TIMEOUT_S} s"
    if proc.returncode == 0 and out.strip() == cls:
        return True, ""
    if proc.returncode == 0:
        return False, f"VTK made a {out.strip() or 'different'} window instead"
    if proc.returncode < 0:
        return False, f"the process died of signal {-proc.returncode}"
    last = [line for line in err.splitlines() if line.strip()]
    return False, last[-1].strip() if last else f"exit status {proc.returncode}"


def window_class():
    """The off-screen OpenGL window class that works here (probed once per process).

    Returns
    -------
    str
        ``"vtkEGLRenderWindow"`` or ``"vtkOSOpenGLRenderWindow"`` (or the user's choice in
        ``VTK_DEFAULT_OPENGL_WINDOW`` if it works).

    Raises
    ------
    BrdfvizError
        No candidate can render; the message names each class, why it failed and the Debian
        packages to install.
    """
    global _chosen
    if _chosen is None:
        failures = []
        for cls in _candidates():
            works, reason = _probe(cls)
            if works:
                _chosen = cls
                break
            failures.append(f"{cls} ({reason}; needs {PACKAGES[cls]})")
        else:
            raise BrdfvizError(
                "no off-screen OpenGL for VTK: " + "; ".join(failures) + ". Install the "
                "Debian packages with: apt-get install " +
                " ".join(PACKAGES[c] for c in OFFSCREEN_CLASSES))
    return _chosen


def display_available():
    """True if ``$DISPLAY`` is set and an X server answers there (checked with Xlib's
    ``XOpenDisplay``, which returns NULL rather than crashing)."""
    if not os.environ.get("DISPLAY"):
        return False
    import ctypes
    import ctypes.util
    name = ctypes.util.find_library("X11")
    if name is None:
        return False
    try:
        xlib = ctypes.CDLL(name)
    except OSError:
        return False
    xlib.XOpenDisplay.restype = ctypes.c_void_p
    xlib.XOpenDisplay.argtypes = [ctypes.c_char_p]
    xlib.XCloseDisplay.argtypes = [ctypes.c_void_p]
    handle = xlib.XOpenDisplay(None)
    if not handle:
        return False
    xlib.XCloseDisplay(handle)
    return True


class DeferredModule(types.ModuleType):
    """A stand-in in ``sys.modules`` for a module not imported yet: reading any attribute it
    does not have imports the real module (which then replaces it in ``sys.modules`` and on
    its parent package) and returns the real attribute; later reads go on to the real one."""

    def __getattr__(self, attr):
        name = self.__name__
        if sys.modules.get(name) is self:
            del sys.modules[name]
        return getattr(importlib.import_module(name), attr)


def defer_import(name):
    """Put a :class:`DeferredModule` for ``name`` (a submodule, e.g. ``"matplotlib.pyplot"``)
    in ``sys.modules`` and on its parent package, unless it is imported already or cannot be
    found; returns True if it did.

    Examples
    --------
    >>> import subprocess, sys
    >>> code = ("import sys; from brdfviz.plots.vtk import defer_import; "
    ...         "print(defer_import('matplotlib.pyplot'), 'matplotlib.figure' in sys.modules); "
    ...         "import matplotlib.pyplot as plt; print(plt.Figure.__name__, "
    ...         "type(sys.modules['matplotlib.pyplot']).__name__)")
    >>> print(subprocess.run([sys.executable, "-c", code], capture_output=True,
    ...                      text=True).stdout.strip())
    True False
    Figure module
    """
    if name in sys.modules:
        return False
    parent, _, child = name.rpartition(".")
    package = importlib.import_module(parent)
    spec = importlib.util.find_spec(name)
    if spec is None:
        return False
    stub = DeferredModule(name)
    stub.__spec__, stub.__file__, stub.__package__ = spec, spec.origin, parent
    sys.modules[name] = stub
    setattr(package, child, stub)
    return True


def pyvista_module():
    """The pyvista module, imported with matplotlib's pyplot deferred (see the module
    docstring), and no OpenGL set up: enough to build and write meshes, not to render."""
    if "pyvista" not in sys.modules:
        defer_import("matplotlib.pyplot")
    import pyvista
    return pyvista


def import_pyvista(interactive=False):
    """The pyvista module, with VTK set up to render off screen (or, with
    ``interactive=True``, in an X window).

    Parameters
    ----------
    interactive : bool
        False: select the probed off-screen class (:func:`window_class`) and set
        ``pyvista.OFF_SCREEN``. True: check that an X display answers and select
        ``vtkXOpenGLRenderWindow``.

    Returns
    -------
    module
        ``pyvista``. The window class applies to every render window created after the
        call, so off-screen and interactive plotters can follow each other in one process
        (call this before creating each).

    Raises
    ------
    BrdfvizError
        No working off-screen class (see :func:`window_class`), or ``interactive=True``
        without a display.
    """
    if interactive:
        if not display_available():
            shown = os.environ.get("DISPLAY")
            where = f"DISPLAY={shown} does not answer" if shown else "DISPLAY is not set"
            raise BrdfvizError(f"no display for an interactive window ({where}); write a "
                               f"picture with --out FILE.png instead")
        os.environ[ENV] = X_CLASS
    else:
        start_probe()   # VTK reads ENV when it makes a window, not at import: import meanwhile
    pyvista = pyvista_module()
    tools = _plotting_tools()   # every caller renders; imported before the probe's answer too
    if not interactive:
        os.environ[ENV] = window_class()
    pyvista.OFF_SCREEN = not interactive
    if hasattr(tools, "SUPPORTS_PLOTTING"):
        tools.SUPPORTS_PLOTTING = True      # see _plotting_tools
    return pyvista


def _plotting_tools():
    """``pyvista.plotting.tools`` (None if it is missing), where pyvista caches whether it can
    render, ``SUPPORTS_PLOTTING``, which :func:`import_pyvista` sets once the probe (or the
    display check) has shown it: otherwise its first Plotter asks ``xset -q`` and, without
    xset, makes an OpenGL window to find out (0.2-0.4 s of every picture, measured)."""
    try:
        from pyvista.plotting import tools
    except ImportError:
        return None
    return tools
