"""brdfviz: BRDF and light models, their pictures, an emulated gonioreflectometer and a
scanline rasterizer, on one numeric core.

>>> import brdfviz
>>> m = brdfviz.make_brdf("cook-torrance", alpha=0.2, fresnel="schlick", f0=0.9)
>>> m.f([0, 0, 1.0], [0, 0, 1.0]).shape
(3,)

What the commands do is one name away, each imported on first use (so ``import brdfviz``
loads neither numba, colour-science nor matplotlib):

- materials: ``make_brdf``, ``load_material`` (a material file or a table), ``write_material``;
- numbers: ``albedo`` (``brdfviz albedo``), ``check_brdf`` (``brdfviz check``);
- pictures: ``plot_lobe``, ``plot_polar`` (``brdfviz lobe [--polar]``), ``plot_slice``
  (``brdfviz slice``), ``plot_albedo`` (``brdfviz albedo --out``), and ``write_image``, which
  writes any of them or a render (PNG, EXR, NPY, GIF); ``encode_srgb8`` for 8-bit sRGB;
- scenes: ``load_scene``, ``scene_from_dict``, ``render_sphere``, ``render_light_sweep``
  (``brdfviz sphere``), ``rasterize`` (``brdfviz raster``);
- the BRDF Explorer in a browser or a notebook: ``explore`` (``brdfviz.explorer``);
- tables: ``read_table``, ``write_table`` (``brdfviz convert``), ``Instrument``,
  ``load_instrument``, ``measure`` (``brdfviz gonio``), ``fit_table`` (``brdfviz fit``).

>>> fig = brdfviz.plot_polar([m, "data/materials/clay.toml"], theta_i=30)
>>> [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
['cook-torrance', 'clay.toml (oren-nayar)']
"""

from .brdf import BRDF_MODELS, brdf_from_dict, make_brdf  # noqa: F401
from .errors import BrdfvizError, BrdfvizWarning, InputError, ParameterError  # noqa: F401
from .version import __version__  # noqa: F401

#: attribute -> module of the names imported on first use (see the module docstring)
_LAZY = {"load_material": ".materials", "write_material": ".materials",
         "albedo": ".radiometry", "check_brdf": ".check",
         "plot_lobe": ".api", "plot_polar": ".api", "plot_slice": ".api", "plot_albedo": ".api",
         "write_image": ".api", "encode_srgb8": ".spectra.colorimetry",
         "load_scene": ".scene_file", "scene_from_dict": ".scene_file", "render_sphere": ".sphere",
         "render_light_sweep": ".sphere", "rasterize": ".raster",
         "read_table": ".tables", "write_table": ".tables", "Instrument": ".gonio.instrument",
         "load_instrument": ".gonio.instrument", "measure": ".gonio.measure",
         "fit_table": ".gonio.fit", "explore": ".explorer"}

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
