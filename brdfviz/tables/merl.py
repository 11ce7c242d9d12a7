"""The MERL half/difference grid and the MERL ``.binary`` file format.

A MERL file (Matusik, Pfister, Brand & McMillan 2003) holds an isotropic BRDF on a grid of the
Rusinkiewicz (1998) half/difference angles: a header of three little-endian int32 (90, 90, 180),
then 3 × 1,458,000 float64, all red, then all green, then all blue. The index of a bin is
φd + 180·(θd + 90·θh) (φd fastest); the stored number times the channel's scale (1/1500,
1.15/1500, 1.66/1500) is f_r in 1/sr, and a negative number marks a bin without a valid
measurement. Bin i of θh covers θh/(π/2) in [(i/90)², ((i+1)/90)²) (a square-root mapping
that puts more bins near the specular peak), bins of θd and φd are uniform over [0, π/2) and
[0, π) (φd and φd + π are the same by reciprocity). Written bins hold the BRDF at the bin's
centre in index space: θh = ((i + 0.5)/90)² π/2, θd = (j + 0.5)/90 · π/2, φd = (k + 0.5)/180 · π.

The same grid at other resolutions (:mod:`brdfviz.tables.grid`) serves in memory and in
NPZ/CSV tables.

References
----------
Matusik, W., Pfister, H., Brand, M. & McMillan, L. (2003). A Data-Driven Reflectance Model.
ACM Trans. Graph. 22(3), 759-769; the MERL BRDF database reader ``BRDFRead.cpp``.
Rusinkiewicz, S. (1998). A New Change of Variables for Efficient BRDF Representation. EGWR.

"""

import os
import struct

import numpy as np

from ..errors import InputError
from ..files import reading
from .grid import MERL_DIMS, grid_directions
from .table import Table, check_values

#: stored number × scale = f_r, per channel (red, green, blue)
MERL_SCALE = np.array([1.0 / 1500, 1.15 / 1500, 1.66 / 1500])
MERL_BINS = MERL_DIMS[0] * MERL_DIMS[1] * MERL_DIMS[2]        # 1,458,000
HEADER_BYTES = 12
MERL_BYTES = HEADER_BYTES + 3 * 8 * MERL_BINS                # 34,992,012
EMPTY = -1.0                                                 # what we store in an empty bin


def to_stored(value, valid, scale=MERL_SCALE):
    """The numbers a MERL file stores for f_r ``value`` (n, 3): f_r / scale, or -1 in empty
    bins. (Reading multiplies by the scale again; that returns f_r to within an ulp, exactly
    for most values: the products x·scale do not reach every float64, so no file can.)"""
    return np.where(valid[:, None], np.asarray(value, dtype=np.float64) / scale, EMPTY)


def stored_of(table):
    """The MERL numbers of a table: its own ``stored`` while that agrees with its values and
    validity (a table read from a MERL file), else :func:`to_stored`."""
    if table.stored is not None:
        s = table.stored
        if np.array_equal((s >= 0).all(axis=1), table.valid) and np.array_equal(
                np.where(table.valid[:, None], s * MERL_SCALE, 0),
                np.where(table.valid[:, None], table.value, 0)):
            return s
    return to_stored(table.value, table.valid)


def check_stored(what, stored):
    """An InputError unless MERL numbers ``stored`` (n, 3) are finite and, in valid bins (>= 0
    in every channel), times the scale at most the table limit MAX_VALUE."""
    bad = ~np.isfinite(stored).all(axis=1)
    if bad.any():
        b = np.flatnonzero(bad)
        raise InputError(f"{what} is garbled: {b.size} bins hold NaN or infinite numbers "
                         f"(first: bin {b[0]}); MERL values are finite")
    valid = (stored >= 0).all(axis=1)
    check_values(what, "f_r (a stored MERL number x its scale)",
                 np.where(valid[:, None], stored, 0) * MERL_SCALE, rows=valid)


def check_merl_table(table, path):
    """An :class:`InputError` unless ``table`` can be written as a MERL file."""
    if table.grid != "merl" or tuple(table.dims) != MERL_DIMS:
        raise InputError(f"cannot write {os.fspath(path)} as MERL .binary: the table is on a "
                         f"{table.grid} grid{' of ' + str(table.dims) if table.grid == 'merl' else ''}"
                         f"; MERL files hold the 90 x 90 x 180 half/difference grid "
                         f"(resample with 'brdfviz convert' or measure with --grid merl)")
    if table.channels != 3:
        raise InputError(f"cannot write {os.fspath(path)} as MERL .binary: the table has "
                         f"{table.channels} channels; MERL files hold 3 (R, G, B)")


class MerlWriter:
    """Write a MERL file chunk by chunk into the open binary file ``fh``.

    The file is sized once (header plus three planes); each chunk of bins is then written into
    the three planes at their offsets (three seeks per chunk), so no plane has to be held whole.
    """

    def __init__(self, fh):
        self.fh = fh
        fh.write(struct.pack("<3i", *MERL_DIMS))
        fh.truncate(MERL_BYTES)

    def write(self, start, stored):
        stored = np.asarray(stored, dtype="<f8")
        for c in range(3):
            self.fh.seek(HEADER_BYTES + 8 * (c * MERL_BINS + start))
            self.fh.write(np.ascontiguousarray(stored[:, c]).tobytes())


def read_merl(path):
    """The MERL ``.binary`` file at ``path`` as a :class:`Table` on the MERL grid.

    ``value`` is stored × scale (0 in empty bins), ``valid`` marks the bins non-negative in
    every channel,
    ``stored`` keeps the file's numbers. A missing, truncated, oversized or garbled file, or a
    header other than (90, 90, 180), is an :class:`InputError` naming the file.
    """
    path = os.fspath(path)
    what = f"MERL file {path}"
    with reading(what, ".binary"):
        size = os.path.getsize(path)
        with open(path, "rb") as fh:
            header = fh.read(HEADER_BYTES)
            if len(header) < HEADER_BYTES:
                raise InputError(f"{what} is truncated: {size} bytes, shorter than its 12-byte "
                                 f"header; a MERL file has {MERL_BYTES} bytes")
            dims = struct.unpack("<3i", header)
            if dims != MERL_DIMS:
                raise InputError(f"{what} has header dimensions {dims[0]}, {dims[1]}, {dims[2]}; "
                                 f"a MERL file has 90, 90, 180 (is it a MERL .binary file?)")
            if size != MERL_BYTES:
                kind = "truncated" if size < MERL_BYTES else "oversized"
                raise InputError(f"{what} is {kind}: {size} bytes; a MERL file has exactly "
                                 f"{MERL_BYTES} (12-byte header + 3 x 1458000 float64)")
            data = np.fromfile(fh, dtype="<f8", count=3 * MERL_BINS)
    if len(data) != 3 * MERL_BINS:
        raise InputError(f"{what} is truncated while reading; a MERL file has {MERL_BYTES} bytes")
    stored = data.astype(np.float64).reshape(3, MERL_BINS).T
    check_stored(what, stored)
    valid = (stored >= 0).all(axis=1)          # a bin negative in any channel is empty
    wi, wo = grid_directions(MERL_DIMS)
    value = np.where(valid[:, None], stored * MERL_SCALE, 0.0)
    return Table(wi, wo, value, valid, "merl", meta={
        "format": "merl", "units": "f_r in 1/sr", "channels": ["R", "G", "B"],
        "source": os.path.basename(path)}, dims=MERL_DIMS, stored=stored)
