"""The emulated gonioreflectometer and tabulated BRDFs: instrument settings and effects,
measurement (in memory or streamed to a file), and tables in MERL ``.binary``, CSV and NPZ.

>>> from brdfviz import make_brdf
>>> from brdfviz.gonio import Instrument, measure
>>> table = measure(make_brdf("lambert"), Instrument(dims=(4, 4, 8)), seed=0)
>>> len(table), table.grid, table.dims
(128, 'merl', (4, 4, 8))
"""

from .table import GRIDS, MERL_DIMS, Table  # noqa: F401
from .instrument import Instrument, instrument_from_dict, load_instrument  # noqa: F401
from .measure import estimate, measure, write_measurement  # noqa: F401
from .io import read_table, write_table  # noqa: F401
from .fit import FitResult, fit_table  # noqa: F401
