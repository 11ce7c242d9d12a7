"""Material files, tables as materials, and the catalogue of models.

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

A table file (MERL ``.binary``, ``.csv`` or ``.npz``) is a material too: the ``tabulated``
model of that file (:func:`read_material` gives ``{"model": "tabulated", "path": FILE}``), so
wherever a material file is taken a measured table is. :func:`write_material` writes a
material file (with comments, e.g. a fit's provenance) that :func:`load_material` reads back
to the same model.
"""

import json
import math
import numbers
import os
import re

from .brdf import BRDF_MODELS, brdf_from_dict, check_spec
from .errors import ParameterError
from .files import jsonable, read_toml, write_text_atomic
from .tables import FORMATS as TABLE_SUFFIXES

__all__ = ["format_model_table", "is_table_path", "load_material", "material_toml",
           "model_catalog", "read_material", "write_material"]


# -- materials ----------------------------------------------------------------------------------
def is_table_path(path):
    """True when ``path`` names a table file by its suffix (``.binary``, ``.csv``, ``.npz``):
    a material that is the ``tabulated`` model of that file.

    >>> is_table_path("plastic.binary"), is_table_path("gold.toml"), is_table_path("ggx")
    (True, False, False)
    """
    return os.path.splitext(os.fspath(path))[1].lower() in TABLE_SUFFIXES


def read_material(path):
    """The material in the file ``path`` as a dict (``model`` plus parameters), unbuilt.

    A TOML material file gives its table; a table file (:func:`is_table_path`) gives
    ``{"model": "tabulated", "path": path}``. The structure (the ``model`` key, the parameter
    names, the ``[[components]]`` of a sum) is checked by :func:`brdfviz.brdf.check_spec`;
    the values are checked when the model is built (see :func:`load_material`). Use this to
    change values before building, as ``brdfviz ... --material FILE -p NAME=VALUE`` does.

    >>> read_material("plastic.binary")
    {'model': 'tabulated', 'path': 'plastic.binary'}
    """
    path = os.fspath(path)
    if is_table_path(path):
        return {"model": "tabulated", "path": path}
    spec = read_toml(path, "material file")
    check_spec(spec, path)
    return spec


def load_material(path):
    """The BRDF described by the material file (or table file) ``path``.

    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "grey.toml"
    >>> _ = p.write_text('model = "lambert"\\nreflectance = 0.25\\n')
    >>> load_material(p).reflectance
    array([0.25, 0.25, 0.25])
    """
    path = os.fspath(path)
    return brdf_from_dict(read_material(path), where=path)


# -- writing ------------------------------------------------------------------------------------
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _toml_value(v, where):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        if not math.isfinite(v):
            raise ParameterError(f"{where}={v!r} is not finite; a material file holds finite "
                                 f"numbers")
        return repr(float(v))       # the shortest text that reads back to the same float
    if isinstance(v, (str, os.PathLike)):
        return json.dumps(os.fspath(v), ensure_ascii=False)    # a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, where) for x in v) + "]"
    raise ParameterError(f"{where}={v!r} cannot be written to a material file")


def _toml_table(spec, prefix, lines):
    spec = jsonable(spec)
    for key, value in spec.items():
        if key == "components" or value is None:    # None: an optional parameter left unset
            continue
        if not _BARE_KEY.fullmatch(key):
            raise ParameterError(f"{key!r} is not a parameter name")
        lines.append(f"{key} = {_toml_value(value, prefix + key)}")
    for i, component in enumerate(spec.get("components") or ()):
        lines += ["", f"[[{prefix}components]]"]
        _toml_table(component, f"{prefix}components.", lines)


def material_toml(material, comments=()):
    """The text of a material file for ``material`` (a BRDF or its dict), ``comments`` first,
    each line as a ``#`` comment. Floats are written in their shortest exact form, so
    :func:`load_material` of the text gives the same model; unset optional parameters are left
    out (they are unset when read back).

    >>> from brdfviz.brdf import make_brdf
    >>> print(material_toml(make_brdf("lambert", reflectance=[0.5, 0.25, 0.1]), ["grey-ish"]))
    # grey-ish
    model = "lambert"
    reflectance = [0.5, 0.25, 0.1]
    <BLANKLINE>
    """
    spec = material.to_dict() if hasattr(material, "to_dict") else dict(material)
    check_spec(spec, "material")
    lines = [f"# {line}".rstrip() for text in comments for line in str(text).splitlines()]
    _toml_table(spec, "", lines)
    return "\n".join(lines) + "\n"


def write_material(path, material, comments=()):
    """Write ``material`` (a BRDF or its dict) as the material file ``path`` (atomically),
    with ``comments`` as ``#`` lines at the top (:func:`material_toml`)."""
    path = os.fspath(path)
    if not path.lower().endswith(".toml"):
        raise ParameterError(f"{path}: a material file is .toml")
    write_text_atomic(path, material_toml(material, comments))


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
