"""Our CSV table format: one sample a row, a JSON header in ``#`` lines (see :mod:`brdfviz.tables`)."""

import io as _io
import json
import warnings

import numpy as np

from ..errors import InputError
from ..files import jsonable
from ..geometry import cartesian_to_spherical
from .merl import check_stored
from .table import MAX_CHANNELS, MAX_ROWS, assemble, channel_names, check_size, check_units, header_of

CSV_MAGIC = "brdfviz table 1"


DIRECTION_COLUMNS = ("theta_i", "phi_i", "theta_o", "phi_o")


#: longest header or column line read (characters)
MAX_LINE = 1 << 20


def read_csv(path):
    what = f"CSV table {path}"
    header, names, start = {}, None, 0
    try:
        with open(path, encoding="utf-8-sig") as fh:     # a byte-order mark is not a column
            while names is None:
                line = fh.readline(MAX_LINE + 1)
                if not line:
                    break
                start += 1
                if len(line) > MAX_LINE:
                    raise InputError(f"{what}: line {start} is longer than {MAX_LINE} "
                                     f"characters; is it a CSV table?")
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
                except (json.JSONDecodeError, RecursionError):
                    raise InputError(f"{what}: line {start}: the value of header key "
                                     f"{key.strip()[:40]!r} is not JSON: {value.strip()[:60]!r}") from None
            if names is None:
                raise InputError(f"{what} has no column line; expected "
                                 f"{','.join(DIRECTION_COLUMNS)},<channels...>,valid")
            _check_columns(names, what)
            check_units(what, header, angles=True)
            try:
                with warnings.catch_warnings():     # numpy's "no data" warning: we say it below
                    warnings.simplefilter("ignore")
                    data = np.loadtxt(fh, delimiter=",", dtype=np.float64, ndmin=2,
                                      max_rows=MAX_ROWS + 1)
            except (ValueError, TypeError, OverflowError) as e:
                raise InputError(f"{what}: {' '.join(str(e).split())[:200]} (every row needs "
                                 f"{len(names)} numbers: {','.join(names)[:200]})") from None
    except UnicodeDecodeError:
        raise InputError(f"{what} is not UTF-8 text; is it a CSV file?") from None
    except OSError as e:
        raise InputError(f"{what} cannot be read: {e.strerror or e}") from None
    if data.size == 0:
        raise InputError(f"{what} has no rows of samples")
    if len(data) > MAX_ROWS:
        raise InputError(f"{what} has more than {MAX_ROWS} rows of samples; at most "
                         f"{MAX_ROWS} are read")
    if data.shape[1] != len(names):
        raise InputError(f"{what} has {data.shape[1]} numbers a row but {len(names)} column "
                         f"names ({','.join(names)[:200]})")
    bad = ~np.isfinite(data)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise InputError(f"{what}: row {r + 1} (line {start + 1 + r}), column {names[c]!r} is "
                         f"{data[r, c]}; every number must be finite ({int(bad.sum())} such)")
    col = {n: data[:, i] for i, n in enumerate(names)}
    channels = [n for n in names[4:] if not n.startswith(("truth_", "stored_")) and n != "valid"]
    check_size(what, len(data), len(channels))
    if "channels" in header and header["channels"] != channels:
        raise InputError(f"{what}: the header names channels {str(header['channels'])[:100]} "
                         f"but the columns are {channels}")
    for prefix in ("truth_", "stored_"):
        got = [n for n in names if n.startswith(prefix)]
        want = [prefix + c for c in channels] if prefix == "truth_" else ["stored_R", "stored_G", "stored_B"]
        if got and got != want:
            raise InputError(f"{what}: columns {','.join(got)[:100]} should be {','.join(want)[:100]}")
    value = np.column_stack([col[c] for c in channels])
    truth = np.column_stack([col["truth_" + c] for c in channels]) if "truth_" + channels[0] in col else None
    stored = np.column_stack([col[f"stored_{c}"] for c in "RGB"]) if "stored_R" in col else None
    if stored is not None:
        check_stored(what, stored)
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
    return assemble(what, header, value, valid, truth, stored,
                     [col[c] for c in DIRECTION_COLUMNS])


def _check_columns(names, what):
    if len(names) > 2 * MAX_CHANNELS + 8:
        raise InputError(f"{what}: {len(names)} columns; a table has at most "
                         f"{MAX_CHANNELS} channels")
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
        raise InputError(f"{what}: column(s) {', '.join(sorted(dup))[:100]} appear twice")


class CsvSink:
    def __init__(self, fh, spec):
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
