"""BRDF models, registered by name and built from plain parameters or dicts.

One module per family; :mod:`~brdfviz.brdf.registry` holds the registry and the spec checker,
:mod:`~brdfviz.brdf.base` the interface every model shares.

>>> from brdfviz.brdf import make_brdf
>>> make_brdf("lambert", reflectance=0.3).channels
3
"""

from .base import BRDF, Param  # noqa: F401
from .registry import (BRDF_MODELS, brdf_from_dict, check_spec, make_brdf,  # noqa: F401
                       model_class, register)

# the registry lists the models in this order (``brdfviz models``, the demo's models table) (``brdfviz models``, the demo's models table)
from . import lambert, phong, normalized, microfacet, oren_nayar, ward, sum, tabulated  # noqa: E402,F401,I001
from . import principled  # noqa: E402,F401
