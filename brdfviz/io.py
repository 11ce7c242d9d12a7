"""Files in and out: TOML materials, arrays of directions, atomic writing, the models table.

Everything written goes to a temporary name in the target's directory and is renamed over the
target only when complete (``os.replace``), so a failure never leaves a half-written file.
Every problem with a file is a :class:`~brdfviz.errors.InputError` whose message names the
file (and the key or row) and what is allowed.

A material file is one TOML table: ``model = "<name>"`` and that model's parameters (angles in
degrees, colours as a number or ``[r, g, b]``). A ``sum`` has an array of ``[[components]]``
tables, each a material of its own::

    model = "sum"

    [[components]]
    model = "lambert"
    reflectance = [0.5, 0.1, 0.1]

    [[components]]
    model = "cook-torrance"
    alpha = 0.15
    fresnel = "dielectric"
    eta = 1.5
"""

import contextlib
import json
import math
import os
import tempfile

from .errors import InputError, ParameterError

__all__ = [
    "atomic_output", "check_writable", "load_material", "material_dict", "model_catalog",
    "format_model_table", "read_directions_npy", "read_material", "write_bytes_atomic",
    "write_json_atomic", "write_npy_atomic", "write_text_atomic", "write_png_atomic",
    "write_exr_atomic", "write_gif_atomic", "image_suffix",
]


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


def _write_atomic(path, mode, write):
    with atomic_output(path, mode) as fh:
        try:
            write(fh)
        except OSError as e:
            raise InputError(f"cannot write {os.fspath(path)}: {_reason(e)}") from None


def write_text_atomic(path, text):
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    _write_atomic(path, "w", lambda fh: fh.write(text))


def write_bytes_atomic(path, data):
    """Write ``data`` to ``path`` atomically."""
    _write_atomic(path, "wb", lambda fh: fh.write(data))


def write_json_atomic(path, obj):
    """Write ``obj`` as indented JSON (non-finite numbers as null) to ``path`` atomically."""
    write_text_atomic(path, json.dumps(jsonable(obj), indent=2, ensure_ascii=False) + "\n")


def write_npy_atomic(path, array):
    """Write an array (e.g. an (N, C) table of f_r) as ``.npy`` to ``path`` atomically.

    The name is used as given (numpy's habit of appending ``.npy`` does not apply).
    """
    import numpy as np
    array = np.asarray(array)
    _write_atomic(path, "wb", lambda fh: np.save(fh, array, allow_pickle=False))


# -- images -------------------------------------------------------------------------------------
def image_suffix(path, allowed, what="--out"):
    """The lower-case suffix of ``path`` (e.g. ``".png"``) if it is one of ``allowed``, else an
    :class:`InputError` naming ``path``, ``what`` (the flag or key) and the allowed suffixes.

    >>> image_suffix("a/render.PNG", (".png", ".exr"))
    '.png'
    >>> image_suffix("x.jpg", (".png", ".exr", ".npy"))
    Traceback (most recent call last):
    ...
    brdfviz.errors.InputError: --out x.jpg: unknown image type '.jpg'; allowed: .png, .exr, .npy
    """
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in allowed:
        shown = repr(suffix) if suffix else "(none)"
        raise InputError(f"{what} {os.fspath(path)}: unknown image type {shown}; allowed: "
                         f"{', '.join(allowed)}")
    return suffix


def _image_array(image, path, *, dtype_kind, channels=(3,), what):
    import numpy as np
    a = np.asarray(image)
    if a.ndim == 2 and 1 in channels:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[2] not in channels or a.shape[0] < 1 or a.shape[1] < 1:
        raise InputError(f"cannot write {os.fspath(path)}: the image has shape {a.shape}; "
                         f"expected (H, W, {' or '.join(map(str, channels))}) {what}")
    if a.dtype.kind not in dtype_kind:
        raise InputError(f"cannot write {os.fspath(path)}: the image has dtype {a.dtype}; "
                         f"expected {what}")
    return a


def write_png_atomic(path, rgb8, *, compress_level=3):
    """Write an 8-bit image, (H, W, 3) RGB or (H, W) grey uint8, as PNG (Pillow) atomically.

    Row 0 is the top of the image. The pixel values are written as they are: encode linear
    radiance first (:func:`brdfviz.spectra.encode_srgb8`). ``compress_level`` is zlib's
    (0-9; 3 is fast and within ~25 % of the smallest file for renders).
    """
    import numpy as np
    from PIL import Image
    a = _image_array(rgb8, path, dtype_kind="u", channels=(1, 3), what="uint8 values")
    if a.dtype != np.uint8:
        raise InputError(f"cannot write {os.fspath(path)}: the image has dtype {a.dtype}; "
                         f"expected uint8 (encode it with brdfviz.spectra.encode_srgb8)")
    img = Image.fromarray(np.ascontiguousarray(a[:, :, 0] if a.shape[2] == 1 else a))
    _write_atomic(path, "wb", lambda fh: img.save(fh, format="PNG",
                                                   compress_level=compress_level))


def write_exr_atomic(path, linear_rgb, *, compression="zip"):
    """Write a linear (H, W, 3) image as OpenEXR atomically: float32 channels R, G, B, one
    scanline part, row 0 at the top (increasing y), ZIP (or ``"none"``) compression.

    Values are stored as they are (linear; negative and >1 values kept), in float32.
    """
    import numpy as np
    import OpenEXR
    a = _image_array(linear_rgb, path, dtype_kind="fiu", channels=(3,),
                     what="linear float values")
    a = a.astype(np.float32, copy=False)
    modes = {"zip": OpenEXR.ZIP_COMPRESSION, "none": OpenEXR.NO_COMPRESSION}
    if compression not in modes:
        raise ParameterError(f"compression={compression!r} is not one of {', '.join(modes)}")
    header = {"compression": modes[compression], "type": OpenEXR.scanlineimage}
    channels = {name: np.ascontiguousarray(a[:, :, c]) for c, name in enumerate("RGB")}

    def write(fh):
        try:
            OpenEXR.File(header, channels).write(fh)
        except (RuntimeError, ValueError) as e:
            raise InputError(f"cannot write {os.fspath(path)}: OpenEXR: {e}") from None
    _write_atomic(path, "wb", write)


def write_gif_atomic(path, frames, *, duration_ms=80, loop=0):
    """Write 8-bit RGB frames ((H, W, 3) uint8 each, all the same size) as an animated GIF
    (Pillow) atomically. ``loop=0`` loops for ever; ``duration_ms`` is the time per frame.

    Each frame gets its own adaptive 256-colour palette. Pillow merges consecutive frames
    that are identical (their durations add up), so a GIF has fewer frames than given only
    if some were equal.
    """
    import numpy as np
    from PIL import Image
    frames = [_image_array(f, path, dtype_kind="u", channels=(3,), what="uint8 RGB frames")
              for f in frames]
    if not frames:
        raise InputError(f"cannot write {os.fspath(path)}: no frames")
    if any(f.shape != frames[0].shape for f in frames):
        raise InputError(f"cannot write {os.fspath(path)}: the frames differ in size")
    images = [Image.fromarray(np.ascontiguousarray(f, dtype=np.uint8)) for f in frames]
    _write_atomic(path, "wb", lambda fh: images[0].save(
        fh, format="GIF", save_all=True, append_images=images[1:], duration=duration_ms,
        loop=loop, disposal=1))


def jsonable(obj):
    """``obj`` with numpy arrays and scalars, tuples and BRDFs turned into plain JSON values;
    non-finite floats become None (JSON has no NaN)."""
    from .brdf.base import BRDF
    if isinstance(obj, BRDF):
        return jsonable(material_dict(obj))
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        return jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


# -- materials ----------------------------------------------------------------------------------
def read_material(path):
    """The TOML table of a material file as a dict (``model`` plus parameters), unbuilt.

    Checks the file and its ``model`` key (and the ``[[components]]`` of a sum); parameter
    values are checked when the model is built (see :func:`load_material`). Use this to
    change values before building, as ``brdfviz ... --material FILE -p NAME=VALUE`` does.
    """
    path = os.fspath(path)
    spec = read_toml(path, "material file")
    _check_spec(spec, path)
    return spec


def _check_spec(spec, where):
    from .brdf import BRDF_MODELS
    if "model" not in spec:
        raise InputError(f"{where}: missing key 'model'; a material names one of "
                         f"{', '.join(BRDF_MODELS)}")
    if not isinstance(spec["model"], str):
        raise InputError(f"{where}: key 'model' must be a string naming one of "
                         f"{', '.join(BRDF_MODELS)}, got {spec['model']!r}")
    from .brdf import model_class
    try:
        model_class(spec["model"])
    except ParameterError as e:
        raise ParameterError(f"{where}: {e}") from None
    if spec["model"].lower() == "sum":
        comps = spec.get("components")
        if not isinstance(comps, list) or not comps or not all(isinstance(c, dict) for c in comps):
            raise InputError(f"{where}: a 'sum' material needs one or more [[components]] "
                             f"tables, each with its own 'model' key")
        for i, c in enumerate(comps):
            _check_spec(c, f"{where}: components[{i}]")


def load_material(path):
    """The BRDF described by the material file ``path``.

    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "grey.toml"
    >>> _ = p.write_text('model = "lambert"\\nreflectance = 0.25\\n')
    >>> load_material(p).reflectance
    array([0.25, 0.25, 0.25])
    """
    from .brdf import brdf_from_dict
    path = os.fspath(path)
    return brdf_from_dict(read_material(path), where=path)


def material_dict(brdf):
    """A model as a plain dict ``{"model": name, **params}`` (colours as lists, the components
    of a sum as a list of such dicts): what a material file holds, JSON- and TOML-ready."""
    import numpy as np
    out = {"model": brdf.name}
    for key, value in brdf.params.items():
        if key == "components":
            value = [material_dict(c) for c in value]
        elif isinstance(value, np.ndarray):
            value = [float(v) for v in value]
        out[key] = value
    return out


# -- arrays of directions -----------------------------------------------------------------------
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
        try:
            arr = np.load(path, allow_pickle=False)
        except (ValueError, EOFError) as e:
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


# -- the models table ---------------------------------------------------------------------------
def _param_range(p):
    if p.kind == "list":
        return "non-empty list of models"
    text = p.range
    if p.kind == "color":
        text += " per channel"
    elif p.kind == "optional":
        text += " or none"
    elif p.kind == "vector":
        text = "x,y,z"
    return text


def model_catalog():
    """Every registered model with its parameters, as plain dicts (what ``brdfviz models
    --json`` prints): name, summary, and per parameter name, default, unit, range, kind,
    choices and meaning."""
    from .brdf import BRDF_MODELS
    out = []
    for name, cls in BRDF_MODELS.items():
        first_paragraph = (cls.__doc__ or "").strip().split("\n\n")[0]
        out.append({
            "name": name,
            "summary": " ".join(first_paragraph.split()),
            "parameters": [{
                "name": p.name, "default": jsonable(p.default), "unit": p.unit,
                "range": _param_range(p), "kind": p.kind, "choices": list(p.choices),
                "low": p.low, "high": p.high, "doc": p.doc,
            } for p in cls.PARAMS],
        })
    return out


def _param_rows(p):
    return (p["name"], _default_text_from(p), p["unit"], p["range"], p["doc"])


def _default_text_from(p):
    d = p["default"]
    if p["kind"] == "list":
        return "(none)"
    if d is None:
        return "none"
    if isinstance(d, float):
        return f"{d:g}"
    return str(d)


_HEADER = ("parameter", "default", "unit", "range", "meaning")


def format_model_table(catalog=None, style="text"):
    """The models and their parameters as aligned plain text (``style="text"``) or as
    Markdown (``style="markdown"``), one block per model."""
    catalog = model_catalog() if catalog is None else catalog
    if style not in ("text", "markdown"):
        raise ParameterError(f"style={style!r} is not one of text, markdown")
    blocks = []
    for m in catalog:
        rows = [_param_rows(p) for p in m["parameters"]]
        if style == "markdown":
            lines = [f"### `{m['name']}`", "", m["summary"], "",
                     "| " + " | ".join(_HEADER) + " |", "|" + "---|" * len(_HEADER)]
            lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
        else:
            widths = [max(len(r[i]) for r in rows + [_HEADER]) for i in range(len(_HEADER))]
            lines = [f"{m['name']}: {m['summary']}"]
            for row in [_HEADER] + rows:
                lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
        blocks.append("\n".join(lines))
    head = "# brdfviz models\n\n" if style == "markdown" else ""
    return head + "\n\n".join(blocks) + "\n"
