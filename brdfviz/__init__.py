"""brdfviz: BRDF and light models, their pictures, an emulated gonioreflectometer and a
scanline rasterizer, on one numeric core.

>>> import brdfviz
>>> m = brdfviz.make_brdf("cook-torrance", alpha=0.2, fresnel="schlick", f0=0.9)
>>> m.f([0, 0, 1.0], [0, 0, 1.0]).shape
(3,)

``load_scene`` and ``render_sphere`` are imported on first use (``brdfviz.scene_file`` and
``brdfviz.sphere``), so ``import brdfviz`` loads neither numba nor colour-science; so is
``explore`` (``brdfviz.explorer``: the BRDF Explorer in a browser or a notebook).
"""

from .brdf import BRDF_MODELS, brdf_from_dict, make_brdf  # noqa: F401
from .errors import BrdfvizError, BrdfvizWarning, InputError, ParameterError  # noqa: F401
from .version import __version__  # noqa: F401

#: attribute -> module of the names imported on first use (see the module docstring)
_LAZY = {"load_scene": ".scene_file", "scene_from_dict": ".scene_file", "render_sphere": ".sphere",
         "render_light_sweep": ".sphere", "rasterize": ".raster",
         "read_table": ".tables", "write_table": ".tables", "explore": ".explorer"}

__all__ = ["BrdfvizError", "BrdfvizWarning", "InputError", "ParameterError", "BRDF_MODELS",
           "brdf_from_dict", "make_brdf", *_LAZY]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'brdfviz' has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
