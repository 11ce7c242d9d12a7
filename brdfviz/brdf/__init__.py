"""BRDF models, registered by name and built from plain parameters or dicts.

One module per family; :mod:`~brdfviz.brdf.registry` holds the registry and the spec checker,
:mod:`~brdfviz.brdf.base` the interface every model shares. The model modules are imported when
a name is first looked up (:data:`~brdfviz.brdf.registry.MODULES` lists them in order).

>>> from brdfviz.brdf import make_brdf
>>> make_brdf("lambert", reflectance=0.3).channels
3
"""

from .base import BRDF, Param  # noqa: F401
from .registry import (BRDF_MODELS, brdf_from_dict, check_spec, make_brdf,  # noqa: F401
                       model_class, register)
