"""Our NPZ table format: a zip of ``.npy`` arrays plus a JSON ``header`` (see :mod:`brdfviz.tables`).

Members, each a ``.npy`` array, deflate-compressed, in this order: ``header`` (a JSON string),
``wi``, ``wo`` (N, 3), ``value`` (N, C), ``valid`` (N,), optionally ``truth`` (N, C) and
``stored`` (N, 3). What a grid determines is not stored:

- the directions of a grid table: a ``merl`` table's are its bins' centres (``dims``), an
  angular table's those of its steps (``steps_deg``, when the header has them), recomputed
  bit for bit on reading;
- ``value`` and ``valid`` of a table read from a MERL file (the header says ``"values":
  "stored"``): f_r = stored x scale where every channel is >= 0, else empty, exactly as
  :func:`brdfviz.tables.merl.read_merl` computes them.

The reader checks before it decompresses: the zip's central directory (at most
:data:`MAX_MEMBERS` members), each member's name, then its ``.npy`` header (dtype, shape, the
size limits of :mod:`brdfviz.tables.table`, agreement of the shapes), and that the member's
declared size is what that header needs; only then is the data read, never more than that.
Written files are byte for byte reproducible: every member has the same time stamp (1980-01-01)
and attributes, and the arrays come in a fixed order. Arrays are spilled while writing into
anonymous temporary files beside the target, which vanish with the process whatever ends it.
"""

import json
import os
import struct
import tempfile
import tokenize
import warnings
import zipfile
import zlib

import numpy as np

from ..errors import InputError
from ..files import jsonable, reading
from .grid import ANGULAR_GRIDS, angular_directions
from .merl import MERL_SCALE, check_stored
from .table import UNITS_NPZ, assemble, check_size, check_units, header_of

#: the arrays a table NPZ may hold, in the order they are written
NPZ_ARRAYS = ("header", "wi", "wo", "value", "valid", "truth", "stored")
MAX_MEMBERS = 16
MAX_CENTRAL_DIRECTORY = 1 << 16        # bytes
MAX_HEADER_CHARS = 1 << 20             # characters of the JSON header
#: the header's word that value and valid are those of the stored MERL numbers
VALUES_FROM_STORED = "stored"
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


# -- reading ------------------------------------------------------------------------------------
def read_npz(path):
    what = f"NPZ table {path}"
    with reading(what, ".npz"):
        size = os.path.getsize(path)
        with open(path, "rb") as fh:
            _check_container(fh, size, what)
            try:
                with zipfile.ZipFile(fh) as zf:
                    header, arrays = _read_members(zf, what)
            except InputError:
                raise
            except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, ValueError,
                    NotImplementedError, RuntimeError, zlib.error, struct.error) as e:
                raise InputError(f"{what} is not a readable .npz archive "
                                 f"({' '.join(str(e).split())[:160] or type(e).__name__})") from None
    return _table(what, header, arrays)


def _check_container(fh, size, what):
    """An InputError unless the file looks like a zip with a small central directory."""
    start = fh.read(6)
    if start == b"\x93NUMPY":
        raise InputError(f"{what} is a single .npy array, not an .npz archive of a table's "
                         f"arrays")
    if not start.startswith(b"PK"):
        raise InputError(f"{what} is not an .npz archive (a zip of .npy arrays): it starts "
                         f"with {start[:4]!r}")
    tail = min(size, 22 + 65535)
    fh.seek(size - tail)
    data = fh.read(tail)
    at = data.rfind(b"PK\x05\x06")
    if at < 0 or at + 22 > len(data):
        raise InputError(f"{what} is not a readable .npz archive (no zip directory at its end; "
                         f"truncated?)")
    entries, cd_size = struct.unpack("<HI", data[at + 10:at + 16])
    if (entries == 0xFFFF or cd_size == 0xFFFFFFFF) and at >= 20 and \
            data[at - 20:at - 16] == b"PK\x06\x07":     # zip64: its own end record
        offset = struct.unpack("<Q", data[at - 12:at - 4])[0]
        if offset + 56 <= size:
            fh.seek(offset)
            rec = fh.read(56)
            if rec[:4] == b"PK\x06\x06":
                entries, cd_size = struct.unpack("<QQ", rec[32:48])
    if entries > MAX_MEMBERS or cd_size > MAX_CENTRAL_DIRECTORY:
        raise InputError(f"{what} holds {entries} members ({cd_size} bytes of zip directory); "
                         f"a table NPZ holds at most {len(NPZ_ARRAYS)} arrays")
    fh.seek(0)


def _read_header(f, name, what):
    """(shape, fortran_order, dtype) of the ``.npy`` member ``f``, read from its header only."""
    try:
        version = np.lib.format.read_magic(f)
        with warnings.catch_warnings():     # the header parser's, on a damaged header
            warnings.simplefilter("ignore")
            if version == (1, 0):
                return np.lib.format.read_array_header_1_0(f, max_header_size=10000)
            if version == (2, 0):
                return np.lib.format.read_array_header_2_0(f, max_header_size=10000)
    except (ValueError, SyntaxError, TypeError, OverflowError, tokenize.TokenError) as e:
        raise InputError(f"{what}: member {name!r} is not a .npy array "
                         f"({' '.join(str(e).split())[:100]})") from None
    raise InputError(f"{what}: member {name!r} is a .npy array of version {version}; "
                     f"versions 1.0 and 2.0 are read")


def _expect(name, shape, dtype):
    """The kind of array ``name`` must be, or None when (shape, dtype) is right."""
    if name == "header":
        ok = dtype.kind == "U" and shape == () and dtype.itemsize <= 4 * MAX_HEADER_CHARS
        return None if ok else f"a JSON text (a 0-d string of at most {MAX_HEADER_CHARS} characters)"
    if name == "valid":
        return None if dtype.kind == "b" and len(shape) == 1 else "bool of shape (N,)"
    ok = dtype.kind == "f" and dtype.itemsize in (4, 8) and len(shape) == 2 and dtype.names is None
    return None if ok else "float32 or float64 of shape (N, " + (
        "C)" if name in ("value", "truth") else "3)")


def _read_members(zf, what):
    """The header dict and the arrays of an open table NPZ, every size checked first."""
    infos = zf.infolist()
    members = {}
    for info in infos:
        name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
        if name not in NPZ_ARRAYS:
            raise InputError(f"{what}: unknown member {info.filename[:60]!r}; a table NPZ "
                             f"holds {', '.join(a + '.npy' for a in NPZ_ARRAYS)}")
        if name in members:
            raise InputError(f"{what}: member {info.filename!r} appears twice")
        members[name] = info
    if "header" not in members:
        raise InputError(f"{what} has no 'header' array; a table NPZ holds "
                         f"{', '.join(NPZ_ARRAYS)} (truth, stored optional)")
    headers = {}
    for name, info in members.items():
        with zf.open(info) as f:
            shape, fortran, dtype = _read_header(f, name, what)
            headers[name] = (shape, fortran, dtype, f.tell())
        expected = _expect(name, shape, dtype)
        if expected:
            raise InputError(f"{what}: array {name!r} has shape {shape} and dtype {dtype}; "
                             f"expected {expected}")
    rows = {k: h[0][0] for k, h in headers.items() if k != "header"}
    if rows:
        n = rows.get("valid", rows.get("stored", next(iter(rows.values()))))
        # channels from value (or truth): its second axis, or its first if it is (C, N),
        # so that a transposed value array is blamed, not the arrays that agree with it
        shape = next((headers[k][0] for k in ("value", "truth") if k in headers), (n, 3))
        c = shape[0] if shape[1] == n and shape[0] != n else shape[1]
        check_size(what, n, c)
        want = {"wi": (n, 3), "wo": (n, 3), "value": (n, c), "valid": (n,), "truth": (n, c),
                "stored": (n, 3)}
        wrong = [k for k in rows if headers[k][0] != want[k]]
        if wrong:
            shapes = ", ".join(f"{k} {headers[k][0]}" for k in NPZ_ARRAYS if k in rows)
            hint = ("; is it transposed?" if any(headers[k][0][::-1] == want[k] for k in wrong)
                    else "")
            raise InputError(f"{what}: array {wrong[0]!r} has shape {headers[wrong[0]][0]}, "
                             f"but the table has {n} samples"
                             f"{' of ' + str(c) + ' channels' if 'value' in rows else ''} "
                             f"({shapes}){hint}")
    arrays = {}
    for name, (shape, fortran, dtype, offset) in headers.items():
        nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if members[name].file_size != offset + nbytes:
            raise InputError(f"{what}: member {name!r} holds {members[name].file_size} bytes, "
                             f"but its array needs {offset + nbytes}; the file is damaged")
        arrays[name] = _read_data(zf, members[name], offset, shape, fortran, dtype, what)
    try:
        header = json.loads(str(arrays.pop("header")[()]))
    except (ValueError, RecursionError):
        header = None
    if not isinstance(header, dict):
        raise InputError(f"{what}: 'header' is not a JSON object")
    return header, arrays


def _read_data(zf, info, offset, shape, fortran, dtype, what):
    a = np.empty(shape, dtype=dtype, order="F" if fortran else "C")
    view = memoryview(a.reshape(-1, order="A").view(np.uint8)) if a.size else memoryview(b"")
    with zf.open(info) as f:
        f.read(offset)
        got = 0
        while got < len(view):
            k = f.readinto(view[got:])
            if not k:
                raise InputError(f"{what}: member {info.filename!r} ends early; the file is "
                                 f"damaged")
            got += k
    return a


def _table(what, header, arrays):
    check_units(what, header, angles=False)
    source = header.get("values")
    if source is not None and source != VALUES_FROM_STORED:
        raise InputError(f"{what}: header 'values' is {str(source)[:40]!r}; the only one "
                         f"known is {VALUES_FROM_STORED!r} (f_r = stored MERL numbers x scale)")
    need = ["stored"] if source else ["value", "valid"]
    grid = header.get("grid", "directions")
    if not (grid == "merl" or (grid in ANGULAR_GRIDS and "steps_deg" in header)):
        need += ["wi", "wo"]
    missing = [k for k in need if k not in arrays]
    if missing:
        raise InputError(f"{what} lacks the array(s) {', '.join(missing)}; a table NPZ holds "
                         f"{', '.join(NPZ_ARRAYS[1:5])} (and optionally truth, stored)")
    f64 = {k: np.asarray(arrays[k], dtype=np.float64) if k in arrays else None
           for k in ("wi", "wo", "value", "truth", "stored")}
    for k, a in f64.items():
        if a is not None and not np.isfinite(a).all():
            raise InputError(f"{what}: array {k!r} has NaN or infinite values")
    stored = f64["stored"]
    if stored is not None:
        check_stored(what, stored)
    if source:
        valid = (stored >= 0).all(axis=1)
        value = np.where(valid[:, None], stored * MERL_SCALE, 0.0)
    else:
        value, valid = f64["value"], arrays["valid"].astype(bool)
    if len(value) == 0:
        raise InputError(f"{what} has no samples")
    if len(value) != len(valid):
        raise InputError(f"{what}: value has {len(value)} rows, valid {len(valid)}")
    return assemble(what, header, value, valid, f64["truth"], stored, wi=f64["wi"], wo=f64["wo"])


# -- writing ------------------------------------------------------------------------------------
class NpzSink:
    """Spills each array into an anonymous temporary file beside the target (so only a chunk
    is in memory), then compresses them into the zip archive at the end, leaving out what the
    grid or the stored MERL numbers determine (see the module docstring)."""

    def __init__(self, fh, spec, path):
        self.fh, self.spec = fh, spec
        self.directory = os.path.dirname(os.path.abspath(os.fspath(path)))
        n, c = spec.n, spec.channels
        shapes = {"value": ((n, c), "<f8"), "valid": ((n,), "|b1")}
        if spec.grid != "merl":
            shapes.update(wi=((n, 3), "<f8"), wo=((n, 3), "<f8"))
        if spec.truth:
            shapes["truth"] = ((n, c), "<f8")
        if spec.stored:
            shapes["stored"] = ((n, 3), "<f8")
        self.files, self.maps = {}, {}
        for k, (shape, dt) in shapes.items():
            self.files[k] = tempfile.TemporaryFile(dir=self.directory, prefix=".brdfviz-npz-")
            self.maps[k] = np.memmap(self.files[k], dtype=dt, mode="w+", shape=shape) \
                if n else np.zeros(shape, dt)
        self.on_grid = spec.grid in ANGULAR_GRIDS and spec.steps is not None
        self.from_stored = bool(spec.stored)

    def write(self, start, wi, wo, value, valid, truth=None, stored=None):
        stop = start + len(value)
        for k, a in (("wi", wi), ("wo", wo), ("value", value), ("valid", valid),
                     ("truth", truth), ("stored", stored)):
            if k in self.maps:
                self.maps[k][start:stop] = a
        if self.on_grid:
            gi, go = angular_directions(self.spec.grid, self.spec.steps, start, stop)
            self.on_grid = np.array_equal(gi, wi) and np.array_equal(go, wo)
        if self.from_stored:
            ok = (stored >= 0).all(axis=1)
            self.from_stored = (np.array_equal(ok, valid) and np.array_equal(
                np.where(ok[:, None], stored * MERL_SCALE, 0.0), value))

    def close(self):
        header = header_of(self.spec, UNITS_NPZ)
        skip = set()
        if self.spec.grid in ANGULAR_GRIDS and "steps_deg" in header:
            if self.on_grid:
                skip |= {"wi", "wo"}
            else:
                del header["steps_deg"]     # the directions are not that grid's after all
        if self.from_stored:
            header["values"] = VALUES_FROM_STORED
            skip |= {"value", "valid"}
        text = json.dumps(jsonable(header), ensure_ascii=False)
        arrays = {"header": np.array(text), **self.maps}
        with zipfile.ZipFile(self.fh, "w", zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
            for k in NPZ_ARRAYS:
                if k not in arrays or k in skip:
                    continue
                a = arrays[k]
                if isinstance(a, np.memmap):
                    a.flush()
                info = zipfile.ZipInfo(k + ".npy", date_time=ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.create_system = 3              # Unix, whatever the platform
                info.external_attr = 0o644 << 16
                with zf.open(info, "w", force_zip64=a.nbytes > (1 << 30)) as out:
                    np.lib.format.write_array(out, a, allow_pickle=False)
        self.discard()

    def discard(self):
        self.maps = {}
        for f in self.files.values():
            f.close()
        self.files = {}
