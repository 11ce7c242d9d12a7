"""Tabulated BRDFs in and out: MERL ``.binary``, our CSV and NPZ, chosen by the file's suffix.

``write_table(table, path)`` and ``read_table(path)`` are the API; both formats of ours hold
the same arrays and metadata, so every format converts to every other without loss (MERL only
holds the 90 x 90 x 180 grid, 3 channels, no truth).

CSV (text, one sample a row)::

    # brdfviz table 1
    # units: {"f_r": "1/sr, without the cosine", "angles": "degrees"}
    # frame: "the surface's local frame: normal +z; theta from +z, phi from +x toward +y"
    # convention: "wi points toward the light, wo toward the viewer, both away from the surface"
    # grid: "merl"
    # dims: [90, 90, 180]              (or steps_deg: [dtheta, dphi] of an angular grid)
    # channels: ["R", "G", "B"]
    # model: "cook-torrance"          (then params, instrument, seed, ...: every meta key)
    theta_i,phi_i,theta_o,phi_o,R,G,B[,truth_R,...][,stored_R,stored_G,stored_B],valid
    ...

Every header value is JSON. Numbers are written with Python's ``repr`` (the shortest text
that reads back to the same float64), so reading a CSV back gives the very same values;
directions are recomputed from the grid for a MERL-grid table or an angular grid with its
steps (bit for bit), else from the angles (to rounding). A ``units`` header other than ours
(angles in degrees, f_r in 1/sr) is an error. ``stored_*`` columns carry a MERL file's own numbers (see
:attr:`Table.stored`). A CSV without ``#`` lines (another tool's) is read as a ``directions``
table if it has the columns above; ``valid`` is optional there, and without it a sample with
a negative value is empty (MERL's convention). A sample marked valid with a negative f_r is
an error.

NPZ (``numpy.savez_compressed`` layout: a zip of deflated ``.npy`` arrays): ``header``, a JSON
string with the same keys as the CSV's (units of f_r and unit vectors), ``wi``, ``wo``,
``value``, ``valid`` and optionally ``truth`` and ``stored``; the directions of a grid and the
values of a MERL file's numbers are left out, as they follow from the header
(:mod:`brdfviz.tables.npz`). Read without pickle, every size checked before decompressing.

Limits (:mod:`brdfviz.tables.table`), checked by every reader before it allocates and by every
writer: at most :data:`MAX_ROWS` samples, :data:`MAX_CHANNELS` channels, f_r finite in [0,
:data:`MAX_VALUE`] 1/sr.

Writing is streamed chunk by chunk through a *sink* (:func:`open_sink`), the path that
``brdfviz.gonio.write_measurement`` uses for tables larger than memory; every file goes to a
temporary name and is renamed when complete (:func:`brdfviz.files.atomic_output`).

The package: :mod:`~brdfviz.tables.table` (the :class:`Table` every reader returns and every
writer takes), :mod:`~brdfviz.tables.grid` (the half/difference grid), :mod:`~brdfviz.tables.merl`,
:mod:`~brdfviz.tables.csv` and :mod:`~brdfviz.tables.npz` (one format each); this module picks
the format by suffix.

Examples
--------
>>> import pathlib, tempfile, numpy as np
>>> from brdfviz.tables import Table
>>> w = np.array([[0.0, 0.0, 1.0]])
>>> t = Table(w, w, np.array([[0.1, 0.2, 0.3]]), np.array([True]), meta={"seed": 7})
>>> path = pathlib.Path(tempfile.mkdtemp()) / "t.csv"
>>> write_table(t, path)
>>> back = read_table(path)
>>> back.value.tolist(), back.meta["seed"], back.grid
([[0.1, 0.2, 0.3]], 7, 'directions')
"""

import contextlib
import os

import numpy as np

from ..errors import InputError
from .grid import MERL_DIMS
from .table import (GRIDS, MAX_CHANNELS, MAX_ROWS, MAX_VALUE, Table, TableSpec, check_size,
                    check_values)

# The format modules (csv, merl, npz) and the atomic files of ..files are imported by the
# functions that read and write them: what asks only for FORMATS or the Table (a material's
# suffix check, a table's angle ranges) does not import json, zipfile and tempfile.

__all__ = ["FORMATS", "GRIDS", "MAX_CHANNELS", "MAX_ROWS", "MAX_VALUE", "MERL_DIMS", "Table",
           "TableSpec", "open_sink", "read_table", "table_format", "write_table"]

FORMATS = {".binary": "merl", ".csv": "csv", ".npz": "npz"}


def table_format(path, what="table file"):
    """``"merl"``, ``"csv"`` or ``"npz"`` from the suffix of ``path``, else an InputError."""
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in FORMATS:
        shown = repr(suffix) if suffix else "(none)"
        raise InputError(f"{what} {os.fspath(path)}: unknown table type {shown}; allowed: "
                         f"{', '.join(FORMATS)} (MERL binary, CSV, NPZ)")
    return FORMATS[suffix]


# -- reading ------------------------------------------------------------------------------------
def read_table(path):
    """The table in the file ``path`` (``.binary`` MERL, ``.csv``, ``.npz``) as a
    :class:`~brdfviz.tables.Table`; a malformed file is an :class:`InputError` naming it."""
    fmt = table_format(path)
    if fmt == "merl":
        from .merl import read_merl
        return read_merl(path)
    path = os.fspath(path)
    if not os.path.exists(path):
        raise InputError(f"table file {path} does not exist")
    if os.path.isdir(path):
        raise InputError(f"table file {path} is a directory; give a {', '.join(FORMATS)} file")
    if fmt == "csv":
        from .csv import read_csv
        return read_csv(path)
    from .npz import read_npz
    return read_npz(path)


class _MerlSink:
    def __init__(self, fh, spec, path):
        from .merl import MerlWriter
        self.writer = MerlWriter(fh)

    def write(self, start, wi, wo, value, valid, truth=None, stored=None):
        from .merl import to_stored
        self.writer.write(start, to_stored(value, valid) if stored is None else stored)

    def close(self):
        pass


class _CheckedSink:
    """A format's sink behind the writers' checks: every chunk's f_r and truth finite in [0,
    MAX_VALUE] (so nothing is written that the readers refuse)."""

    def __init__(self, sink, path):
        self.sink, self.what = sink, f"cannot write {os.fspath(path)}"

    def write(self, start, wi, wo, value, valid, truth=None, stored=None):
        if not np.isfinite(value).all():
            raise InputError(f"{self.what}: f_r has NaN or infinite values (in rows from "
                             f"{start + 1})")
        check_values(self.what, "f_r", value, rows=valid, first=start + 1)
        if truth is not None:
            check_values(self.what, "the noise-free f_r", truth, first=start + 1)
        self.sink.write(start, wi, wo, value, valid, truth, stored)


@contextlib.contextmanager
def open_sink(path, spec):
    """A context manager yielding a sink for a table described by ``spec`` (a
    :class:`TableSpec`), written to ``path`` atomically: call ``sink.write(start, wi, wo, value,
    valid, truth=None, stored=None)`` for consecutive chunks of rows. A table beyond the size
    limits is refused before anything is written; a chunk whose f_r is not finite or beyond
    :data:`MAX_VALUE` is an error (and no file is left)."""
    from ..files import atomic_output
    from .csv import CsvSink
    from .merl import check_merl_table
    from .npz import NpzSink
    fmt = table_format(path, "--out")
    check_size(f"cannot write {os.fspath(path)}: the table", spec.n, spec.channels)
    if fmt == "merl":
        check_merl_table(spec, path)          # before a temporary file is made
    with atomic_output(path, "w" if fmt == "csv" else "wb") as fh:
        if fmt == "csv":
            sink = CsvSink(fh, spec)
        elif fmt == "merl":
            sink = _MerlSink(fh, spec, path)
        else:
            sink = NpzSink(fh, spec, path)
        try:
            yield _CheckedSink(sink, path)
            sink.close()
        finally:
            if hasattr(sink, "discard"):
                sink.discard()


def write_table(table, path, *, chunk=1 << 17):
    """Write ``table`` to ``path``; the suffix picks the format (``.binary`` MERL, ``.csv``,
    ``.npz``). Atomic: a failure leaves no file (and an old file in place)."""
    from .merl import stored_of
    table_format(path, "output table")
    if table.stored is not None and stored_of(table) is not table.stored:
        # the values changed since the table was read: its MERL numbers no longer apply
        table = Table(table.wi, table.wo, table.value, table.valid, table.grid, table.truth,
                      table.meta, table.dims, None)
    with open_sink(path, TableSpec.of(table)) as sink:
        for start in range(0, len(table), chunk):
            s = slice(start, start + chunk)
            sink.write(start, table.wi[s], table.wo[s], table.value[s], table.valid[s],
                       None if table.truth is None else table.truth[s],
                       None if table.stored is None else table.stored[s])
