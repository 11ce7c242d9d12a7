r"""The explorer's material editor, without any web code: a material is a plain dict (what a
material file holds, :meth:`brdfviz.brdf.base.BRDF.to_dict`), its controls are built from the
model's declared parameters (:class:`brdfviz.params.Param`), and an edit is a path and a value.

Controls follow a parameter's ``kind`` and range:

* ``choice``: a menu of its choices;
* ``color`` with range [0, 1] (reflectances, ``kd``, ``ks``, ``f0``): a colour picker, whose
  8-bit sRGB value becomes linear through colour-science's sRGB decoding (IEC 61966-2-1);
* ``color`` with another range (the optical constants ``eta`` and ``k``): one slider per
  channel;
* ``scalar``: a slider, on a log scale where the range spans three decades or more
  (:func:`slider_scale`: log10 x when the low end is positive, log10(1 + x) when it is 0, so
  an exponent in [0, 1e6] moves evenly across decades);
* ``optional`` (``alpha_x``, ``alpha_y``): a switch (derived, or set) and a slider;
* ``path`` (a table of the ``tabulated`` model): a menu of the start-up directory's tables;
* ``list`` (the components of a ``sum``): each component's controls under a header, with its
  own model menu, and buttons to add or remove a component.

A path names a parameter: ``alpha``, ``eta.1`` (the green channel of ``eta``), ``c2.alpha``
(the second component of a sum), ``c2.model``. :func:`apply_edit` returns a new material dict,
or raises the library's :class:`~brdfviz.errors.ParameterError` when the model refuses it
(e.g. ρd + ρs > 1 of a normalized lobe); the caller keeps the previous material then.

Examples
--------
>>> spec = default_spec("cook-torrance")
>>> [c["path"] for c in controls(spec)][:4]
['model', 'distribution', 'alpha', 'alpha_x']
>>> c = controls(spec)[2]
>>> c["type"], c["scale"], c["min"], c["max"]
('slider', 'log', -5.0, 1.0)
>>> apply_edit(spec, "alpha", -1.0)["alpha"]         # a slider position: log10 alpha
0.1
"""

import functools
import math

import numpy as np

from ..errors import ParameterError

__all__ = ["SLIDER_STEPS", "slider_scale", "to_slider", "from_slider", "slider_value",
           "hex_of_linear", "linear_of_hex", "default_spec", "switch_model", "controls",
           "apply_edit", "add_component", "remove_component", "build", "table_model",
           "material_toml",
           "DEFAULT_SUM"]

SLIDER_STEPS = 400          #: positions of a slider between its ends
DECADES = 3                 #: a range spanning this many decades gets a log slider
LN10 = math.log(10)
#: the components a new ``sum`` starts with: a diffuse base under a glossy coat
DEFAULT_SUM = ({"model": "lambert", "reflectance": 0.5},
               {"model": "cook-torrance", "alpha": 0.15, "fresnel": "dielectric", "eta": 1.5})


# -- sliders ------------------------------------------------------------------------------------
def slider_scale(low, high):
    """``"log"`` (the slider moves log10 x), ``"log1p"`` (log10(1 + x)) or ``"linear"``.

    >>> slider_scale(1e-5, 10), slider_scale(0, 1e6), slider_scale(0, 90)
    ('log', 'log1p', 'linear')
    """
    if low > 0 and high / low >= 10 ** DECADES:
        return "log"
    if low == 0 and high >= 10 ** DECADES:
        return "log1p"
    return "linear"


def to_slider(scale, x):
    """A value as a slider position on ``scale``."""
    if scale == "log":
        return math.log10(x)
    return math.log1p(x) / LN10 if scale == "log1p" else x     # log1p: exact for small x


def from_slider(scale, s):
    """A slider position on ``scale`` as a value (the inverse of :func:`to_slider`)."""
    if scale == "log":
        return 10 ** s
    return math.expm1(s * LN10) if scale == "log1p" else s


def slider_value(control, position):
    """The parameter value of a slider ``control`` at ``position``, clamped to the slider's
    ends and rounded to 6 significant digits (a slider cannot be placed more finely)."""
    s = min(max(float(position), control["min"]), control["max"])
    v = from_slider(control["scale"], s)
    v = float(f"{v:.6g}")
    return min(max(v, control["low"]), control["high"])


def _slider(path, label, p, value, low=None, high=None):
    low = p.low if low is None else low
    high = p.high if high is None else high
    scale = slider_scale(low, high)
    lo, hi = to_slider(scale, low), to_slider(scale, high)
    return {"path": path, "type": "slider", "label": label, "unit": p.unit, "doc": p.doc,
            "scale": scale, "min": lo, "max": hi, "step": (hi - lo) / SLIDER_STEPS,
            "low": low, "high": high, "pos": to_slider(scale, value), "text": f"{value:.6g}"}


# -- colours ------------------------------------------------------------------------------------
def hex_of_linear(rgb):
    """``#rrggbb`` of linear sRGB values in [0, 1] (8-bit sRGB through colour-science).

    >>> hex_of_linear([1.0, 0.5, 0.0])
    '#ffbc00'
    """
    return _hex(tuple(float(v) for v in np.broadcast_to(np.asarray(rgb, np.float64), (3,))))


@functools.lru_cache(maxsize=1024)
def _hex(rgb):
    from ..spectra.colorimetry import encode_srgb8
    r, g, b = (int(v) for v in encode_srgb8(np.asarray(rgb, dtype=np.float64)))
    return f"#{r:02x}{g:02x}{b:02x}"


def linear_of_hex(text):
    """Linear sRGB values (3,) of ``#rrggbb``: colour-science's sRGB decoding (EOTF).

    >>> [round(v, 4) for v in linear_of_hex("#ffbc00")]
    [1.0, 0.5029, 0.0]
    """
    if not isinstance(text, str) or len(text) != 7 or text[0] != "#":
        raise ParameterError(f"colour {text!r} is not #rrggbb")
    try:
        code = [int(text[i:i + 2], 16) / 255 for i in (1, 3, 5)]
    except ValueError:
        raise ParameterError(f"colour {text!r} is not #rrggbb") from None
    from ..spectra.colorimetry import import_colour
    colour = import_colour()
    lin = colour.cctf_decoding(np.array(code), function="sRGB")
    return [float(f"{v:.6g}") for v in np.clip(lin, 0.0, 1.0)]


# -- material dicts -----------------------------------------------------------------------------
def _cls(name):
    from ..brdf import model_class
    return model_class(name)


def default_spec(model):
    """The material dict of ``model`` with its declared defaults (a ``sum``: :data:`DEFAULT_SUM`;
    ``tabulated`` has no default table, so give :func:`switch_model` a path)."""
    cls = _cls(model)
    if cls.name == "sum":
        return {"model": "sum", "components": [dict(c) for c in DEFAULT_SUM]}
    spec = {"model": cls.name}
    for p in cls.PARAMS:
        d = p.default
        spec[p.name] = list(d) if isinstance(d, tuple) else d
    return spec


def switch_model(spec, model, table=None):
    """``spec`` turned into ``model``: its defaults, with the values of parameters of the same
    name carried over where the new model accepts them; ``table`` is the path a
    ``tabulated`` model needs."""
    new = default_spec(model)
    if new["model"] == "tabulated":
        if table is None:
            raise ParameterError("tabulated: choose a table from the start-up directory")
        new["path"] = table
        return new
    if new["model"] == "sum":
        return new
    known = {p.name: p for p in _cls(new["model"]).PARAMS}
    for key, value in spec.items():
        if key in known and key != "model":
            trial = {**new, key: value}
            try:
                build(trial)
            except ParameterError:
                continue
            new = trial
    return new


def build(spec):
    """The BRDF of a material dict (:func:`brdfviz.brdf.brdf_from_dict`), with each table read
    once (:func:`table_model`) however often its material is edited."""
    from ..brdf import brdf_from_dict
    if spec.get("model") == "tabulated" and set(spec) <= {"model", "path", "lookup"} \
            and spec.get("path") is not None:
        return table_model(spec["path"]).replace(lookup=spec.get("lookup", "trilinear"))
    if spec.get("model") == "sum" and isinstance(spec.get("components"), list):
        parts = [build(c) if isinstance(c, dict) else c for c in spec["components"]]
        return brdf_from_dict({**spec, "components": parts}, where="explorer")
    return brdf_from_dict(spec, where="explorer")


def table_model(path):
    """The ``tabulated`` model of the table file ``path``, read again only when the file
    changes (its size or modification time)."""
    import os
    st = os.stat(path)
    return _table_model(os.fspath(path), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=4)
def _table_model(path, mtime_ns, size):
    from ..brdf import make_brdf
    return make_brdf("tabulated", path=path)


def controls(spec, prefix="", tables=None):
    """The controls of the material dict ``spec`` as a list of plain dicts (JSON-ready), each
    with ``path``, ``type`` (header | select | slider | color | optional | table | add) and
    ``label``; see the module docstring. ``tables`` (name -> absolute path) are the tables
    offered to a ``tabulated`` model's ``path``."""
    tables = tables or {}
    cls = _cls(spec["model"])
    models = [m for m in _model_names() if m != "tabulated" or tables]
    out = [{"path": prefix + "model", "type": "select", "label": "model", "items": models,
            "value": cls.name, "unit": "", "doc": (cls.__doc__ or "").strip().split("\n")[0]}]
    if cls.name == "sum":
        comps = spec.get("components", [])
        for i, c in enumerate(comps):
            out.append({"path": f"{prefix}c{i + 1}", "type": "header",
                        "label": f"component {i + 1}: {c['model']}",
                        "removable": len(comps) > 1})
            out += controls(c, f"{prefix}c{i + 1}.", tables)
        out.append({"path": prefix + "components", "type": "add", "label": "add a component"})
        return out
    for p in cls.PARAMS:
        out += _param_controls(spec, p, prefix, tables)
    return out


def _param_controls(spec, p, prefix, tables):
    """The controls of one parameter ``p`` of the material dict ``spec``."""
    value = spec.get(p.name, p.default)
    path = prefix + p.name
    if p.kind == "choice":
        return [{"path": path, "type": "select", "label": p.name, "items": list(p.choices),
                 "value": value, "unit": p.unit, "doc": p.doc}]
    if p.kind == "path":
        return [{"path": path, "type": "table", "label": "table", "items": list(tables),
                 "value": _table_name(value, tables), "unit": "", "doc": p.doc}]
    if p.kind == "color":
        rgb = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,))
        text = ", ".join(f"{v:.4g}" for v in rgb)
        if p.low == 0 and p.high == 1:
            return [{"path": path, "type": "color", "label": p.name, "unit": p.unit,
                     "doc": p.doc, "hex": hex_of_linear(rgb), "text": text}]
        return [_slider(f"{path}.{k}", f"{p.name} {ch}", p, float(rgb[k]))
                for k, ch in enumerate("RGB")]
    if p.kind == "optional":
        base = spec.get(p.name.split("_")[0], p.low) if value is None else value
        c = _slider(path, p.name, p, float(base))
        c.update(type="optional", enabled=value is not None,
                 text=f"{value:.6g}" if value is not None else "derived")
        return [c]
    if p.kind == "scalar":
        return [_slider(path, p.name, p, float(value))]
    return []


def _table_name(path, tables):
    """The name under which ``tables`` (name -> absolute path) lists ``path``, or None."""
    import os
    if path is None:
        return None
    path = os.path.abspath(os.fspath(path))
    return next((name for name, full in tables.items() if full == path), None)


def _model_names():
    from ..brdf import BRDF_MODELS
    return list(BRDF_MODELS)


def _split(path):
    """``c2.alpha`` -> (1, 'alpha'); ``alpha`` -> (None, 'alpha')."""
    head, dot, rest = path.partition(".")
    if dot and head[:1] == "c" and head[1:].isdigit():
        return int(head[1:]) - 1, rest
    return None, path


def _component(spec, index, path):
    comps = spec.get("components")
    if spec.get("model") != "sum" or not isinstance(comps, list) or not 0 <= index < len(comps):
        raise ParameterError(f"explorer: no component for {path!r}")
    return comps


def _find(spec, path, tables):
    """The control at ``path`` of a model that is not a sum (the controls are the only edits
    accepted); only that parameter's controls are made."""
    if path == "model":
        return controls(spec, tables=tables)[0]
    for p in _cls(spec["model"]).PARAMS:
        if path == p.name or path.startswith(p.name + "."):
            for c in _param_controls(spec, p, "", tables):
                if c["path"] == path:
                    return c
    raise ParameterError(f"explorer: {spec['model']} has no control {path!r}")


def apply_edit(spec, path, value, tables=None, resolve=None):
    """A new material dict with the control at ``path`` set to ``value``, checked by building
    the model (a :class:`ParameterError` when it refuses).

    ``value`` is what the page sends: a slider position, a menu item, ``#rrggbb``, ``True`` /
    ``False`` / a slider position for an optional parameter, a table name (turned into its
    path by ``resolve``, which must refuse names outside the table directory; ``tables`` is
    the listing, name -> absolute path).
    """
    tables = tables or {}
    index, rest = _split(path)
    if index is not None:
        comps = list(_component(spec, index, path))
        comps[index] = apply_edit(comps[index], rest, value, tables, resolve)
        new = {**spec, "components": comps}
        build(new)
        return new
    control = _find(spec, path, tables)
    kind = control["type"]
    if kind == "select" and path == "model":
        if value not in control["items"]:
            raise ParameterError(f"explorer: model {value!r} is not one of "
                                 f"{', '.join(control['items'])}")
        first = next(iter(tables), None)
        table = resolve(first) if value == "tabulated" and first and resolve else None
        new = switch_model(spec, value, table)
    elif kind == "select":
        if value not in control["items"]:
            raise ParameterError(f"explorer: {path}={value!r} is not one of "
                                 f"{' | '.join(control['items'])}")
        new = {**spec, path: value}
    elif kind == "table":
        if resolve is None or value not in tables:
            raise ParameterError(f"explorer: {value!r} is not a table of the start-up directory")
        new = {**spec, path: resolve(value)}
    elif kind == "color":
        new = {**spec, path: linear_of_hex(value)}
    elif kind == "optional":
        if isinstance(value, bool):
            new = {**spec, path: slider_value(control, control["pos"]) if value else None}
        else:
            new = {**spec, path: slider_value(control, _number(value, path))}
    elif kind == "slider":
        v = slider_value(control, _number(value, path))
        name, dot, channel = path.partition(".")
        if dot:
            rgb = [float(x) for x in np.broadcast_to(np.asarray(spec.get(name), float), (3,))]
            rgb[int(channel)] = v
            new = {**spec, name: rgb}
        else:
            new = {**spec, path: v}
    else:
        raise ParameterError(f"explorer: {path!r} is not an editable control")
    build(new)
    return new


def _number(value, path):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"explorer: {path}={value!r} is not a finite number")
    return float(value)


def add_component(spec, prefix=""):
    """A sum with one more component (a Lambertian one)."""
    if spec.get("model") != "sum":
        raise ParameterError("explorer: only a sum has components")
    new = {**spec, "components": list(spec["components"]) + [{"model": "lambert",
                                                               "reflectance": 0.2}]}
    build(new)
    return new


def remove_component(spec, path):
    """A sum without the component ``path`` (``c2``); the last one cannot be removed."""
    index, rest = _split(path + ".x")
    comps = list(_component(spec, -1 if index is None else index, path))
    if len(comps) < 2:
        raise ParameterError("explorer: a sum keeps at least one component")
    del comps[index]
    new = {**spec, "components": comps}
    build(new)
    return new


# -- TOML ---------------------------------------------------------------------------------------
def _toml_value(v):
    import json
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)   # a JSON string is a TOML basic string
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    return repr(float(v))


def material_toml(spec, header=None):
    """The text of a material file for the material dict ``spec`` (``None`` values, the
    derived optional parameters, are left out); ``brdfviz.materials.read_material`` reads it back.

    >>> print(material_toml({"model": "lambert", "reflectance": [0.5, 0.5, 0.25]}), end="")
    model = "lambert"
    reflectance = [0.5, 0.5, 0.25]
    """
    lines = [f"# {line}" for line in (header or "").splitlines()]
    lines += _toml_table(spec)
    return "\n".join(lines) + "\n"


def _toml_table(spec, head=None, prefix=""):
    out = [] if head is None else ["", head]
    for key, value in spec.items():
        if key != "components" and value is not None:
            out.append(f"{key} = {_toml_value(value)}")
    for c in spec.get("components", ()) or ():
        out += _toml_table(c, f"[[{prefix}components]]", f"{prefix}components.")
    return out
