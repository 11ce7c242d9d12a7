"""Files in and out, with nothing of brdfviz but its errors: atomic writing, reading, TOML,
JSON, output directories and arrays of directions.

Everything written goes to a temporary name in the target's directory and is renamed over the
target only when complete (``os.replace``), so a failure never leaves a half-written file.
Every problem with a file is a :class:`~brdfviz.errors.InputError` whose message names the
file (and the key or row) and what is allowed.
"""

import contextlib
import json
import math
import os
import tokenize
import warnings
from pathlib import Path

from .errors import InputError

__all__ = [
    "DATA_DIR", "atomic_output", "atomic_path", "check_writable", "jsonable", "output_directory", "read_directions_npy",
    "read_toml", "reading", "write_atomic", "write_bytes_atomic", "write_json_atomic",
    "write_npy_atomic", "write_text_atomic",
]


#: the example scenes, materials, textures and campaigns shipped with brdfviz (``data/``)
DATA_DIR = Path(__file__).resolve().parent.parent / "data"


# -- atomic writing -----------------------------------------------------------------------------
def _reason(e):
    return (getattr(e, "strerror", None) or str(e)).rstrip(".")


@contextlib.contextmanager
def reading(what, suffix):
    """Turn an :class:`OSError` raised while reading the file ``what`` (its kind and path, e.g.
    "MERL file x.binary") into one :class:`InputError` line: it does not exist, it is a
    directory (give a ``suffix`` file) or it cannot be read, and why.

    Examples
    --------
    >>> with reading("scene file /nonexistent/s.toml", ".toml"):
    ...     open("/nonexistent/s.toml")
    Traceback (most recent call last):
    ...
    brdfviz.errors.InputError: scene file /nonexistent/s.toml does not exist
    """
    try:
        yield
    except FileNotFoundError:
        raise InputError(f"{what} does not exist") from None
    except IsADirectoryError:
        raise InputError(f"{what} is a directory; give a {suffix} file") from None
    except OSError as e:
        raise InputError(f"{what} cannot be read: {_reason(e)}") from None


def read_toml(path, what):
    """The TOML file at ``path`` as a dict; a missing, unreadable or malformed file is one
    :class:`InputError` line naming ``what`` (e.g. "scene file"), the path and the reason."""
    import tomllib
    path = os.fspath(path)
    with reading(f"{what} {path}", ".toml"), open(path, "rb") as fh:
        try:
            return tomllib.load(fh)
        except UnicodeDecodeError:
            raise InputError(f"{what} {path} is not UTF-8 text (TOML files are UTF-8)") from None
        except tomllib.TOMLDecodeError as e:
            raise InputError(f"{what} {path} is not valid TOML: "
                             f"{' '.join(str(e).split())}") from None


def output_directory(path, what="--out"):
    """Create the directory ``path`` if needed and check that it can be written; its path as
    a str. A file in the way, a directory that cannot be made or written is one
    :class:`InputError` line naming ``what``."""
    path = os.fspath(path)
    try:
        os.makedirs(path, exist_ok=True)
    except FileExistsError:
        raise InputError(f"{what} {path}: it exists and is not a directory") from None
    except OSError as e:
        raise InputError(f"{what} {path}: cannot create the directory: {_reason(e)}") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise InputError(f"{what} {path}: the directory is not writable")
    return path


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def check_writable(path):
    """Raise :class:`InputError` now if ``path`` cannot be written (its directory is missing
    or not writable, or ``path`` is a directory), before any work is done for it."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise InputError(f"cannot write {path}: it is a directory; give a file name")
    if not os.path.isdir(directory):
        what = "is not a directory" if os.path.exists(directory) else "does not exist"
        raise InputError(f"cannot write {path}: the directory {directory} {what}")
    if not os.access(directory, os.W_OK | os.X_OK):
        raise InputError(f"cannot write {path}: the directory {directory} is not writable")


@contextlib.contextmanager
def atomic_output(path, mode="wb"):
    """Context manager yielding a file object whose contents become ``path`` on success.

    The data goes to a hidden temporary file in the same directory, is flushed and synced,
    and is then renamed over ``path``; on any error the temporary file is removed and
    ``path`` is left as it was. OS errors are raised as :class:`InputError` naming ``path``.
    """
    path = os.fspath(path)
    check_writable(path)
    directory = os.path.dirname(os.path.abspath(path))
    import tempfile     # here: a command that writes nothing does not import it (random, shutil)
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{os.path.basename(path)}.",
                                   suffix=".part")
    except OSError as e:
        raise InputError(f"cannot write {path}: {_reason(e)}") from None
    done = False
    try:
        text = {} if "b" in mode else {"encoding": "utf-8", "newline": ""}
        with os.fdopen(fd, mode, **text) as fh:
            yield fh
            try:
                fh.flush()
                os.fsync(fh.fileno())
            except OSError as e:
                raise InputError(f"cannot write {path}: {_reason(e)}") from None
        try:
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, path)
        except OSError as e:
            raise InputError(f"cannot write {path}: {_reason(e)}") from None
        done = True
    finally:
        if not done:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


@contextlib.contextmanager
def atomic_path(path, suffix=""):
    """Context manager yielding the name of a temporary file beside ``path``, for writers that
    write by name (VTK, which picks the format from ``suffix``); on success it becomes ``path`` with the mode the umask gives (as
    :func:`atomic_output`), on any error it is removed."""
    path = os.fspath(path)
    check_writable(path)
    directory = os.path.dirname(os.path.abspath(path))
    import tempfile     # here, as in atomic_output
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{os.path.basename(path)}.",
                                   suffix=suffix or ".part")
        os.close(fd)
    except OSError as e:
        raise InputError(f"cannot write {path}: {_reason(e)}") from None
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as e:
        raise InputError(f"cannot write {path}: {_reason(e)}") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def write_atomic(path, mode, write):
    """Call ``write(fh)`` on a file object opened in ``mode`` whose contents become ``path`` on
    success (:func:`atomic_output`); an OSError while writing is an InputError naming ``path``."""
    with atomic_output(path, mode) as fh:
        try:
            write(fh)
        except OSError as e:
            raise InputError(f"cannot write {os.fspath(path)}: {_reason(e)}") from None


def write_text_atomic(path, text):
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    write_atomic(path, "w", lambda fh: fh.write(text))


def write_bytes_atomic(path, data):
    """Write ``data`` to ``path`` atomically."""
    write_atomic(path, "wb", lambda fh: fh.write(data))


def write_json_atomic(path, obj):
    """Write ``obj`` as indented JSON (non-finite numbers as null) to ``path`` atomically."""
    write_text_atomic(path, json.dumps(jsonable(obj), indent=2, ensure_ascii=False) + "\n")


def write_npy_atomic(path, array):
    """Write an array (e.g. an (N, C) table of f_r) as ``.npy`` to ``path`` atomically.

    The name is used as given (numpy's habit of appending ``.npy`` does not apply).
    """
    import numpy as np
    array = np.asarray(array)
    write_atomic(path, "wb", lambda fh: np.save(fh, array, allow_pickle=False))


def jsonable(obj):
    """``obj`` with numpy arrays and scalars, tuples and models turned into plain JSON values;
    non-finite floats become None (JSON has no NaN). An object with a ``to_dict()`` method (a
    BRDF: :meth:`brdfviz.brdf.base.BRDF.to_dict`) becomes that dict."""
    if callable(getattr(obj, "to_dict", None)):
        return jsonable(obj.to_dict())
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        return jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj

# -- arrays of directions -----------------------------------------------------------------------
#: the most rows of a directions file (as many as a table may have)
MAX_DIRECTIONS = 1 << 25


def _check_npy_size(path, columns, max_rows, what):
    """An InputError if the ``.npy`` header at ``path`` declares more than ``max_rows`` rows of
    ``columns`` or more data than the file holds, read from the header before any data (an
    archive or a damaged header is left to :func:`numpy.load` to name)."""
    import numpy as np
    with open(path, "rb") as fh:
        try:
            version = np.lib.format.read_magic(fh)
            read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                    else np.lib.format.read_array_header_2_0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                shape, _, dtype = read(fh, max_header_size=10000)
        except (ValueError, SyntaxError, TypeError, EOFError, OverflowError,
                tokenize.TokenError):
            return
        start = fh.tell()
    if len(shape) != 2 or shape[1] != columns:
        return                                  # named by the shape check after loading
    if shape[0] > max_rows:
        raise InputError(f"{what} declares {shape[0]} rows; at most {max_rows} are read")
    if os.path.getsize(path) < start + shape[0] * columns * dtype.itemsize:
        raise InputError(f"{what} is truncated: its header declares {shape[0]} rows of "
                         f"{columns}, more than the file holds")


def read_directions_npy(path):
    """Direction pairs from an (N, 6) float ``.npy``: wi x y z, then wo x y z, local frame.

    Returns ``(wi, wo)``, two (N, 3) arrays of unit vectors (float32 stays float32, other
    float types become float64). A file that is not a ``.npy``, another shape, a non-float
    dtype, a NaN or infinite value or a zero-length direction is an :class:`InputError`
    naming the file (and the first bad row).
    """
    import numpy as np
    path = os.fspath(path)
    with reading(f"directions file {path}", ".npy"):
        _check_npy_size(path, 6, MAX_DIRECTIONS, f"directions file {path}")
        try:
            with warnings.catch_warnings():     # the header parser's on a damaged header
                warnings.simplefilter("ignore")
                arr = np.load(path, allow_pickle=False)
        except (ValueError, EOFError, SyntaxError, TypeError, OverflowError,
                tokenize.TokenError) as e:            # what numpy's header parser raises
            raise InputError(f"directions file {path} is not a readable .npy array "
                             f"({' '.join(str(e).split()) or type(e).__name__})") from None
    if not isinstance(arr, np.ndarray):
        with contextlib.suppress(Exception):
            arr.close()
        raise InputError(f"directions file {path} is an .npz archive; give one (N, 6) .npy array")
    expect = "an (N, 6) float array: wi x y z, then wo x y z per row"
    if arr.dtype.names is not None or arr.dtype.kind != "f":
        raise InputError(f"directions file {path} has dtype {arr.dtype}; expected {expect} "
                         f"(float32 or float64)")
    if arr.ndim != 2 or arr.shape[1] != 6:
        raise InputError(f"directions file {path} has shape {arr.shape}; expected {expect}")
    dtype = np.float32 if arr.dtype == np.float32 else np.float64
    a = np.asarray(arr, dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(a).all(axis=1))
    if bad.size:
        raise InputError(f"directions file {path}: row {bad[0]} has a NaN or infinite value "
                         f"({bad.size} such rows); directions must be finite")
    out = []
    for name, w in (("wi", a[:, :3]), ("wo", a[:, 3:])):
        scale = np.abs(w).max(axis=1)
        zero = np.flatnonzero(scale == 0)
        if zero.size:
            raise InputError(f"directions file {path}: row {zero[0]}: {name} has zero length "
                             f"({zero.size} such rows); give non-zero direction vectors")
        w = w / scale[:, None]                   # no underflow in the squares below
        w = w / np.sqrt(np.einsum("ij,ij->i", w, w))[:, None]
        out.append(np.ascontiguousarray(w, dtype=dtype))
    return out[0], out[1]

