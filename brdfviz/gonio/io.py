"""Tables in and out: MERL ``.binary``, our CSV and NPZ, chosen by the file's suffix.

``write_table(table, path)`` and ``read_table(path)`` are the API; both formats of ours hold
the same arrays and metadata, so every format converts to every other without loss (MERL only
holds the 90 x 90 x 180 grid, 3 channels, no truth).

CSV (text, one sample a row)::

    # brdfviz table 1
    # units: "angles in degrees: theta from the normal, phi from +x toward +y; f_r in 1/sr, no cosine"
    # grid: "merl"
    # dims: [90, 90, 180]
    # channels: ["R", "G", "B"]
    # model: "cook-torrance"          (then params, instrument, seed, ...: every meta key)
    theta_i,phi_i,theta_o,phi_o,R,G,B[,truth_R,...][,stored_R,stored_G,stored_B],valid
    ...

Every header value is JSON. Numbers are written with Python's ``repr`` (the shortest text
that reads back to the same float64), so reading a CSV back gives the very same values;
directions are recomputed from the grid for a MERL-grid table (bit for bit), else from the
angles (to rounding). ``stored_*`` columns carry a MERL file's own numbers (see
:attr:`Table.stored`). A CSV without ``#`` lines (another tool's) is read as a ``directions``
table if it has the columns above; ``valid`` is optional there, and without it a sample with
a negative value is empty (MERL's convention). A sample marked valid with a negative f_r is
an error.

NPZ (``numpy.savez`` layout, uncompressed): arrays ``wi``, ``wo``, ``value``, ``valid`` and
optionally ``truth`` and ``stored``, plus ``header``, a JSON string with the grid, dims and
metadata. Loaded without pickle.

Writing is streamed chunk by chunk through a *sink* (:func:`open_sink`), the path that
``brdfviz.gonio.write_measurement`` uses for tables larger than memory; every file goes to a
temporary name and is renamed when complete (:func:`brdfviz.io.atomic_output`).

Examples
--------
>>> import pathlib, tempfile, numpy as np
>>> from brdfviz.gonio import Table
>>> w = np.array([[0.0, 0.0, 1.0]])
>>> t = Table(w, w, np.array([[0.1, 0.2, 0.3]]), np.array([True]), meta={"seed": 7})
>>> path = pathlib.Path(tempfile.mkdtemp()) / "t.csv"
>>> write_table(t, path)
>>> back = read_table(path)
>>> back.value.tolist(), back.meta["seed"], back.grid
([[0.1, 0.2, 0.3]], 7, 'directions')
"""

import contextlib
import io as _io
import json
import os
import tempfile
import zipfile

import numpy as np

from ..errors import InputError
from .merl import (MERL_DIMS, MerlWriter, check_merl_table, grid_directions, read_merl,
                   stored_of, to_stored)
from .table import GRIDS, Table

FORMATS = {".binary": "merl", ".csv": "csv", ".npz": "npz"}
CSV_MAGIC = "brdfviz table 1"
UNITS = "angles in degrees: theta from the normal, phi from +x toward +y; f_r in 1/sr, no cosine"
DIRECTION_COLUMNS = ("theta_i", "phi_i", "theta_o", "phi_o")


def table_format(path, what="table file"):
    """``"merl"``, ``"csv"`` or ``"npz"`` from the suffix of ``path``, else an InputError."""
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in FORMATS:
        shown = repr(suffix) if suffix else "(none)"
        raise InputError(f"{what} {os.fspath(path)}: unknown table type {shown}; allowed: "
                         f"{', '.join(FORMATS)} (MERL binary, CSV, NPZ)")
    return FORMATS[suffix]


def channel_names(table_or_c):
    c = table_or_c if isinstance(table_or_c, int) else table_or_c.channels
    return ["R", "G", "B"] if c == 3 else [f"ch{i}" for i in range(c)]


# -- reading ------------------------------------------------------------------------------------
def read_table(path):
    """The table in the file ``path`` (``.binary`` MERL, ``.csv``, ``.npz``) as a
    :class:`~brdfviz.gonio.Table`; a malformed file is an :class:`InputError` naming it."""
    fmt = table_format(path)
    if fmt == "merl":
        return read_merl(path)
    path = os.fspath(path)
    if not os.path.exists(path):
        raise InputError(f"table file {path} does not exist")
    if os.path.isdir(path):
        raise InputError(f"table file {path} is a directory; give a {', '.join(FORMATS)} file")
    return (_read_csv if fmt == "csv" else _read_npz)(path)


def _directions_from_angles(cols):
    from ..geometry import spherical_to_cartesian
    t_i, p_i, t_o, p_o = (np.radians(c) for c in cols)
    return spherical_to_cartesian(t_i, p_i), spherical_to_cartesian(t_o, p_o)


def _read_csv(path):
    what = f"CSV table {path}"
    header, names, start = {}, None, 0
    try:
        with open(path, encoding="utf-8") as fh:
            for line in fh:
                start += 1
                text = line.strip()
                if not text:
                    continue
                if not text.startswith("#"):
                    names = [n.strip() for n in text.split(",")]
                    break
                body = text[1:].strip()
                if body == CSV_MAGIC or ":" not in body:
                    continue
                key, _, value = body.partition(":")
                try:
                    header[key.strip()] = json.loads(value)
                except json.JSONDecodeError:
                    raise InputError(f"{what}: line {start}: the value of header key "
                                     f"{key.strip()!r} is not JSON: {value.strip()[:60]!r}") from None
            if names is None:
                raise InputError(f"{what} has no column line; expected "
                                 f"{','.join(DIRECTION_COLUMNS)},<channels...>,valid")
            _check_columns(names, what)
            try:
                data = np.loadtxt(fh, delimiter=",", dtype=np.float64, ndmin=2)
            except ValueError as e:
                raise InputError(f"{what}: {' '.join(str(e).split())[:200]} (every row needs "
                                 f"{len(names)} numbers: {','.join(names)})") from None
    except UnicodeDecodeError:
        raise InputError(f"{what} is not UTF-8 text; is it a CSV file?") from None
    except OSError as e:
        raise InputError(f"{what} cannot be read: {e.strerror or e}") from None
    if data.size == 0:
        raise InputError(f"{what} has no rows of samples")
    if data.shape[1] != len(names):
        raise InputError(f"{what} has {data.shape[1]} numbers a row but {len(names)} column "
                         f"names ({','.join(names)})")
    bad = ~np.isfinite(data)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise InputError(f"{what}: row {r + 1} (line {start + 1 + r}), column {names[c]!r} is "
                         f"{data[r, c]}; every number must be finite ({int(bad.sum())} such)")
    col = {n: data[:, i] for i, n in enumerate(names)}
    channels = [n for n in names[4:] if not n.startswith(("truth_", "stored_")) and n != "valid"]
    if "channels" in header and header["channels"] != channels:
        raise InputError(f"{what}: the header names channels {header['channels']} but the "
                         f"columns are {channels}")
    for prefix in ("truth_", "stored_"):
        got = [n for n in names if n.startswith(prefix)]
        want = [prefix + c for c in channels] if prefix == "truth_" else ["stored_R", "stored_G", "stored_B"]
        if got and got != want:
            raise InputError(f"{what}: columns {','.join(got)} should be {','.join(want)}")
    value = np.column_stack([col[c] for c in channels])
    truth = np.column_stack([col["truth_" + c] for c in channels]) if "truth_" + channels[0] in col else None
    stored = np.column_stack([col[f"stored_{c}"] for c in "RGB"]) if "stored_R" in col else None
    if "valid" in col:
        v = col["valid"]
        if not np.isin(v, (0, 1)).all():
            r = np.flatnonzero(~np.isin(v, (0, 1)))[0]
            raise InputError(f"{what}: row {r + 1}: valid={v[r]:g}; valid is 0 or 1")
        valid = v == 1
    elif header:
        raise InputError(f"{what}: missing column 'valid' (1 for a valid measurement, else 0)")
    else:                               # another tool's CSV: negative marks empty, as in MERL
        valid = (value >= 0).all(axis=1)
        value = np.where(valid[:, None], value, 0.0)
    return _assemble(what, header, value, valid, truth, stored,
                     [col[c] for c in DIRECTION_COLUMNS])


def _check_columns(names, what):
    missing = [c for c in DIRECTION_COLUMNS if c not in names]
    if missing or names[:4] != list(DIRECTION_COLUMNS):
        raise InputError(f"{what}: missing column(s) {', '.join(missing) or 'in order'}; the "
                         f"first columns are {','.join(DIRECTION_COLUMNS)} (degrees), then one "
                         f"per channel")
    rest = [n for n in names[4:] if not n.startswith(("truth_", "stored_")) and n != "valid"]
    if not rest:
        raise InputError(f"{what}: no channel columns after {','.join(DIRECTION_COLUMNS)}")
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise InputError(f"{what}: column(s) {', '.join(sorted(dup))} appear twice")


def _assemble(what, header, value, valid, truth, stored, angles=None, wi=None, wo=None):
    grid = header.get("grid", "directions")
    if grid not in GRIDS:
        raise InputError(f"{what}: grid {grid!r} is not one of {', '.join(GRIDS)}")
    dims = None
    if grid == "merl":
        dims = header.get("dims", list(MERL_DIMS))
        if (not isinstance(dims, list) or len(dims) != 3
                or not all(isinstance(d, int) and d >= 1 for d in dims)):
            raise InputError(f"{what}: dims {dims!r} is not three positive integers")
        dims = tuple(dims)
        if dims[0] * dims[1] * dims[2] != len(value):
            raise InputError(f"{what}: a merl grid of dims {dims} has "
                             f"{dims[0] * dims[1] * dims[2]} bins, but the file has "
                             f"{len(value)} rows")
        wi, wo = grid_directions(dims)
    elif wi is None:
        wi, wo = _directions_from_angles(angles)
    if stored is not None and stored.shape[1] != 3:
        raise InputError(f"{what}: stored MERL numbers need 3 channels")
    negative = valid & (value < 0).any(axis=1)
    if negative.any():
        r = np.flatnonzero(negative)[0]
        raise InputError(f"{what}: sample {r + 1} is marked valid but has a negative f_r "
                         f"{value[r].min():g} ({int(negative.sum())} such); f_r >= 0")
    meta = {k: v for k, v in header.items() if k not in ("grid", "dims")}
    return Table(np.ascontiguousarray(wi), np.ascontiguousarray(wo),
                 np.ascontiguousarray(value), valid, grid, truth, meta, dims, stored)


NPZ_REQUIRED = ("wi", "wo", "value", "valid", "header")


def _read_npz(path):
    what = f"NPZ table {path}"
    try:
        with np.load(path, allow_pickle=False) as z:
            if not hasattr(z, "files"):
                raise InputError(f"{what} is a single .npy array, not an .npz archive")
            missing = [k for k in NPZ_REQUIRED if k not in z.files]
            if missing:
                raise InputError(f"{what} lacks the array(s) {', '.join(missing)}; a table NPZ "
                                 f"holds {', '.join(NPZ_REQUIRED)} (and optionally truth, stored)")
            arrays = {k: z[k] for k in z.files}
    except InputError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:
        raise InputError(f"{what} is not a readable .npz archive "
                         f"({' '.join(str(e).split())[:160] or type(e).__name__})") from None
    try:
        header = json.loads(str(arrays["header"]))
        if not isinstance(header, dict):
            raise ValueError
    except ValueError:
        raise InputError(f"{what}: 'header' is not a JSON object") from None
    n = len(arrays["value"]) if arrays["value"].ndim else 0
    for k, shape in (("value", None), ("wi", (n, 3)), ("wo", (n, 3)), ("valid", (n,)),
                     ("truth", None), ("stored", (n, 3))):
        if k not in arrays:
            continue
        a = arrays[k]
        kind = "b" if k == "valid" else "f"
        if a.dtype.kind != kind or a.ndim != (1 if k == "valid" else 2) or (
                shape is not None and a.shape != shape) or (k == "truth" and a.shape != arrays["value"].shape):
            raise InputError(f"{what}: array {k!r} has shape {a.shape} and dtype {a.dtype}; "
                             f"expected {'bool' if kind == 'b' else 'float'} of shape "
                             f"{shape or ('(N, C)' if k == 'value' else arrays['value'].shape)}")
        if kind == "f" and not np.isfinite(a).all():
            raise InputError(f"{what}: array {k!r} has NaN or infinite values")
    if n == 0:
        raise InputError(f"{what} has no samples")
    f64 = {k: np.asarray(arrays[k], dtype=np.float64) if k in arrays else None
           for k in ("wi", "wo", "value", "truth", "stored")}
    return _assemble(what, header, f64["value"], arrays["valid"].astype(bool), f64["truth"],
                     f64["stored"], wi=f64["wi"], wo=f64["wo"])


# -- writing ------------------------------------------------------------------------------------
def header_of(table_like):
    """The header dict of a table: grid, dims, channels, units, then its metadata."""
    h = {"units": UNITS, "grid": table_like.grid}
    if table_like.grid == "merl":
        h["dims"] = list(table_like.dims)
    h["channels"] = table_like.meta.get("channels") or channel_names(table_like.channels)
    for k, v in table_like.meta.items():
        if k not in h and k not in ("format",):
            h[k] = v
    return h


class TableSpec:
    """What a sink needs to know before the first chunk: n, channels, grid, dims, meta and
    which optional arrays (truth, stored) come."""

    def __init__(self, n, channels, grid, dims=None, meta=None, truth=False, stored=False):
        self.n, self.channels, self.grid = n, channels, grid
        self.dims = tuple(dims) if dims is not None else (MERL_DIMS if grid == "merl" else None)
        self.meta, self.truth, self.stored = dict(meta or {}), truth, stored

    @classmethod
    def of(cls, table):
        return cls(len(table), table.channels, table.grid, table.dims, table.meta,
                   table.truth is not None, table.stored is not None)


class _CsvSink:
    def __init__(self, fh, spec):
        from ..io import jsonable
        self.fh, self.spec = fh, spec
        h = jsonable(header_of(spec))
        names = h["channels"]
        if len(names) != spec.channels:
            names = channel_names(spec.channels)
            h["channels"] = names
        lines = [f"# {CSV_MAGIC}"] + [f"# {k}: {json.dumps(v, ensure_ascii=False)}"
                                      for k, v in h.items()]
        cols = list(DIRECTION_COLUMNS) + names
        if spec.truth:
            cols += ["truth_" + c for c in names]
        if spec.stored:
            cols += ["stored_R", "stored_G", "stored_B"]
        fh.write("\n".join(lines + [",".join(cols + ["valid"])]) + "\n")

    def write(self, start, wi, wo, value, valid, truth=None, stored=None):
        from ..geometry import cartesian_to_spherical
        t_i, p_i = cartesian_to_spherical(wi)
        t_o, p_o = cartesian_to_spherical(wo)
        parts = [np.degrees(np.column_stack([t_i, p_i, t_o, p_o])), value]
        if self.spec.truth:
            parts.append(truth)
        if self.spec.stored:
            parts.append(stored)
        rows = np.column_stack(parts).tolist()
        flags = valid.tolist()
        out = _io.StringIO()
        for r, v in zip(rows, flags):
            out.write(",".join(map(repr, r)))
            out.write(",1\n" if v else ",0\n")
        self.fh.write(out.getvalue())

    def close(self):
        pass


class _MerlSink:
    def __init__(self, fh, spec, path):
        self.writer = MerlWriter(fh)

    def write(self, start, wi, wo, value, valid, truth=None, stored=None):
        self.writer.write(start, to_stored(value, valid) if stored is None else stored)

    def close(self):
        pass


class _NpzSink:
    """Spills each array into a temporary ``.npy`` memory map beside the target (so only a
    chunk is in memory), then copies them into the zip archive at the end."""

    def __init__(self, fh, spec, path):
        self.fh, self.spec = fh, spec
        self.dir = tempfile.mkdtemp(prefix=f".{os.path.basename(os.fspath(path))}.",
                                    dir=os.path.dirname(os.path.abspath(os.fspath(path))))
        n, c = spec.n, spec.channels
        shapes = {"wi": ((n, 3), "<f8"), "wo": ((n, 3), "<f8"), "value": ((n, c), "<f8"),
                  "valid": ((n,), "|b1")}
        if spec.truth:
            shapes["truth"] = ((n, c), "<f8")
        if spec.stored:
            shapes["stored"] = ((n, 3), "<f8")
        self.maps = {k: np.lib.format.open_memmap(os.path.join(self.dir, k + ".npy"), "w+",
                                                  dtype=dt, shape=shape)
                     for k, (shape, dt) in shapes.items()}

    def write(self, start, wi, wo, value, valid, truth=None, stored=None):
        stop = start + len(value)
        for k, a in (("wi", wi), ("wo", wo), ("value", value), ("valid", valid),
                     ("truth", truth), ("stored", stored)):
            if k in self.maps:
                self.maps[k][start:stop] = a

    def close(self):
        from ..io import jsonable
        header = json.dumps(jsonable(header_of(self.spec)), ensure_ascii=False)
        with zipfile.ZipFile(self.fh, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
            for k, m in self.maps.items():
                m.flush()
                zf.write(os.path.join(self.dir, k + ".npy"), k + ".npy")
            buf = _io.BytesIO()
            np.save(buf, np.array(header), allow_pickle=False)
            zf.writestr("header.npy", buf.getvalue())
        self.maps = {}

    def discard(self):
        self.maps = {}
        import shutil
        shutil.rmtree(self.dir, ignore_errors=True)


@contextlib.contextmanager
def open_sink(path, spec):
    """A context manager yielding a sink for a table described by ``spec`` (a
    :class:`TableSpec`), written to ``path`` atomically: call ``sink.write(start, wi, wo, value,
    valid, truth=None, stored=None)`` for consecutive chunks of rows."""
    fmt = table_format(path, "--out")
    from ..io import atomic_output
    if fmt == "merl":
        check_merl_table(spec, path)          # before a temporary file is made
    with atomic_output(path, "w" if fmt == "csv" else "wb") as fh:
        if fmt == "csv":
            sink = _CsvSink(fh, spec)
        elif fmt == "merl":
            sink = _MerlSink(fh, spec, path)
        else:
            sink = _NpzSink(fh, spec, path)
        try:
            yield sink
            sink.close()
        finally:
            if hasattr(sink, "discard"):
                sink.discard()


def write_table(table, path, *, chunk=1 << 17):
    """Write ``table`` to ``path``; the suffix picks the format (``.binary`` MERL, ``.csv``,
    ``.npz``). Atomic: a failure leaves no file (and an old file in place)."""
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
