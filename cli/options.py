"""Options and click types shared by the commands, declared once, and the models they describe.

``@model_options`` adds ``[MODEL]``, repeated ``-p NAME=VALUE`` and ``--material FILE.toml``;
``@models_options`` the same for several models (``--material`` repeated, ``--compare``);
``@json_option`` adds ``--json``. :func:`build_model` turns the flags into a BRDF: the file's
table (if any) first, then each ``-p`` over it, checked once, by the library, as it builds the
model. Only click is imported here; the library is imported when a command runs.
"""

import math
import os
import re
import shlex

import click


# -- click types ---------------------------------------------------------------------------------
class NameValue(click.ParamType):
    """``NAME=VALUE`` kept as two strings; VALUE is interpreted once the model is known."""

    name = "NAME=VALUE"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        name, sep, text = str(value).partition("=")
        name, text = name.strip(), text.strip()
        if not sep or not name or not text:
            self.fail(f"{value!r} is not NAME=VALUE; write e.g. -p alpha=0.3, "
                      f"-p reflectance=0.8,0.2,0.1 or -p distribution=ggx", param, ctx)
        if not name.replace("_", "").isalnum():
            self.fail(f"{name!r} is not a parameter name (letters, digits and _)", param, ctx)
        return name, text


class NumberList(click.ParamType):
    """A comma-separated list of finite numbers, e.g. ``0,30,60,80`` (``count`` fixes its length)."""

    def __init__(self, count=None, what="numbers", example="0,30,60"):
        self.count, self.what, self.example = count, what, example
        self.name = what

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        items = [item.strip() for item in str(value).split(",")]
        try:
            numbers = tuple(float(item) for item in items)
        except ValueError:
            self.fail(f"{value!r} is not {self.what}; expected e.g. {self.example}", param, ctx)
        if self.count is not None and len(numbers) != self.count:
            self.fail(f"{value!r} has {len(numbers)} value(s); expected {self.what}, "
                      f"e.g. {self.example}", param, ctx)
        if not all(math.isfinite(x) for x in numbers):
            self.fail(f"{value!r} has a NaN or infinite value; give finite numbers", param, ctx)
        return numbers


class Finite(click.ParamType):
    """A finite float (``what`` names it in the message, e.g. "angle in degrees")."""

    name = "float"

    def __init__(self, what="number"):
        self.what = what

    def convert(self, value, param, ctx):
        try:
            x = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(x):
            self.fail(f"{x} is not a finite {self.what}", param, ctx)
        return x


ANGLE = Finite("angle in degrees")
STOPS = Finite("number of stops")


class Incidence(Finite):
    """An incidence angle θi in degrees: in [0, 90], or [0, 90) where the light may not lie on
    the horizon (``horizon=False``)."""

    def __init__(self, horizon=True):
        super().__init__("angle in degrees")
        self.horizon = horizon
        self.range = "[0, 90]" if horizon else "[0, 90)"

    def convert(self, value, param, ctx):
        x = super().convert(value, param, ctx)
        if not (0 <= x <= 90 if self.horizon else 0 <= x < 90):
            why = ("the light is above the surface" if self.horizon else
                   "at 90 the light is on the horizon")
            self.fail(f"{x:g} is not an incidence angle; give degrees in {self.range} ({why})",
                      param, ctx)
        return x


class Size(click.ParamType):
    """``WxH`` in pixels, e.g. ``512x256``."""

    name = "WxH"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", str(value))
        if not m:
            self.fail(f"{value!r} is not WxH; give width and height in pixels, e.g. 512x256",
                      param, ctx)
        from brdfviz.scene import MAX_PIXELS, MAX_SIDE
        w, h = int(m.group(1)), int(m.group(2))
        if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
            self.fail(f"{value!r}: width and height must be in [1, {MAX_SIDE}] pixels",
                      param, ctx)
        if w * h > MAX_PIXELS:
            self.fail(f"{value!r} is {w * h} pixels; at most {MAX_PIXELS} are allowed",
                      param, ctx)
        return w, h


class Channel(click.ParamType):
    """mean | luminance | R | G | B | an index."""

    name = "CHANNEL"

    def convert(self, value, param, ctx):
        if not isinstance(value, str):
            return value
        text = value.strip().lower()
        if text in ("mean", "luminance"):
            return text
        if text in ("r", "g", "b"):
            return "rgb".index(text)
        if text.isdigit():
            return int(text)
        self.fail(f"{value!r} is not mean, luminance, R, G, B or a channel index", param, ctx)


# -- options -------------------------------------------------------------------------------------
COMPARE_HELP = ("Another model to overlay, repeatable: a quoted spec 'MODEL NAME=VALUE ...' "
                "(e.g. --compare \"blinn-phong-normalized n=200 reflectance=0.2\") or a "
                "material file, optionally with NAME=VALUE overrides (--compare "
                "\"gold.toml alpha=0.3\").")


def model_options(f):
    """Add ``[MODEL]``, ``-p/--param NAME=VALUE`` (repeated) and ``--material FILE.toml``."""
    f = click.option("--material", "material", metavar="FILE.toml",
                     help="Read the model and its parameters from a TOML material file "
                          "(model = \"...\" plus parameters; a sum has [[components]] tables). "
                          "-p values override the file's.")(f)
    f = click.option("-p", "--param", "params", multiple=True, type=NameValue(),
                     help="A model parameter, repeatable. VALUE is a number, r,g,b (one number "
                          "per channel) or a word (e.g. distribution=ggx, fresnel=schlick); "
                          "'none' resets an optional one. See 'brdfviz models'.")(f)
    f = click.argument("model", required=False, metavar="[MODEL]")(f)
    return f


def models_options(f):
    """Add ``[MODEL]``, ``-p NAME=VALUE`` (repeated), ``--material FILE.toml`` (repeated) and
    ``--compare SPEC`` (repeated); :func:`build_models` turns them into labelled BRDFs."""
    f = click.option("--compare", "compares", multiple=True, metavar="SPEC",
                     help=COMPARE_HELP)(f)
    f = click.option("--material", "materials", multiple=True, metavar="FILE.toml",
                     help="A TOML material file (model = \"...\" plus parameters; a sum has "
                          "[[components]] tables), repeatable: the first is the main model "
                          "(-p values override its values; MODEL, if given, must agree with "
                          "it), every further file one more model.")(f)
    f = click.option("-p", "--param", "params", multiple=True, type=NameValue(),
                     help="A parameter of the main model, repeatable. VALUE is a number, "
                          "r,g,b or a word (e.g. distribution=ggx). See 'brdfviz models'.")(f)
    f = click.argument("model", required=False, metavar="[MODEL]")(f)
    return f


def incidence_options(horizon=True):
    """Add ``--theta-i DEG`` (default 45; in [0, 90], or [0, 90) with ``horizon=False``) and
    ``--phi-i DEG`` (default 0): the direction of the light."""
    theta = Incidence(horizon)

    def add(f):
        f = click.option("--phi-i", "phi_i", type=ANGLE, default=0.0, show_default=True,
                         metavar="DEG", help="Light direction: azimuth.")(f)
        return click.option("--theta-i", "theta_i", type=theta, default=45.0,
                            show_default=True, metavar="DEG",
                            help=f"Light direction: angle from the normal, in {theta.range}.")(f)
    return add


def json_option(f):
    """Add ``--json`` (machine-readable output on stdout)."""
    return click.option("--json", "as_json", is_flag=True,
                        help="Print JSON instead of a table.")(f)


def output_check(path, allowed, flag):
    """Check an output path now (suffix, writable directory) so no work is wasted; returns
    its suffix (None for no path)."""
    if path is None:
        return None
    from brdfviz.files import check_writable
    from brdfviz.images import image_suffix
    suffix = image_suffix(path, allowed, what=flag)
    check_writable(path)
    return suffix


# -- -p values and the models they describe ------------------------------------------------------
def _number(name, item, param, text):
    try:
        return float(item)
    except ValueError:
        raise click.BadParameter(f"{name}={text}: {item!r} is not a number; {name} takes "
                                 f"{_takes(param)}", param_hint="'-p'") from None


def _takes(param):
    if param.kind == "vector":
        return "three numbers x,y,z"
    if param.kind == "color":
        return f"a number or one number per channel (r,g,b) in {param.range}"
    if param.kind == "optional":
        return f"a number in {param.range} or none"
    return f"a number in {param.range}"


def parse_value(param, text):
    """The Python value of ``-p NAME=TEXT`` for the library parameter ``param``: a number, a
    list of numbers (``r,g,b``, ``x,y,z``), None for ``none`` (an optional one) or the word
    itself (a choice, a path, or a name the model does not have: ``param`` None). Only text
    that is no value at all is refused here; the model checks the value when it is built."""
    if param is None or param.kind in ("choice", "path"):
        return text
    name = param.name
    if param.kind == "list":
        raise click.BadParameter(f"{name} cannot be given with -p; write a material file with "
                                 f"[[components]] tables and pass --material FILE.toml",
                                 param_hint="'-p'")
    if param.kind == "optional" and text.lower() == "none":
        return None
    if "," in text or param.kind == "vector":
        return [_number(name, item.strip(), param, text) for item in text.split(",")]
    return _number(name, text, param, text)


def build_model(model, params, material, flag="-p"):
    """The BRDF described by ``MODEL``, ``-p`` values and ``--material`` (see the module doc).

    Raises click.UsageError / click.BadParameter for misuse of the flags and the library's
    ParameterError / InputError for bad models, values and files, naming the file or ``flag``.
    """
    return _model(model, params, material, flag)[1]


def _model(model, params, material, flag):
    """(the model's name as given, the BRDF) of :func:`build_model`."""
    from brdfviz.brdf import BRDF_MODELS, brdf_from_dict, model_class

    if material is not None:
        from brdfviz.materials import read_material
        spec = read_material(material)
        cls = model_class(spec["model"])
        if model is not None and model_class(model) is not cls:
            raise click.UsageError(f"MODEL {model!r} disagrees with model = {spec['model']!r} "
                                   f"in {material}; give the model once (or drop MODEL)")
    elif model is None:
        raise click.UsageError(f"no model: give MODEL (one of {', '.join(BRDF_MODELS)}) or "
                               f"--material FILE.toml")
    else:
        cls = model_class(model)
        spec = {"model": cls.name}
    known = {p.name: p for p in cls.PARAMS}
    given = {name: parse_value(known.get(name), text) for name, text in params}
    origins = dict.fromkeys(given, flag)
    if material is None:
        where = flag
    else:
        where = f"{material} with {flag}" if given and flag else material
        origins = {**dict.fromkeys(spec, material), **origins}
    return spec["model"], brdf_from_dict({**spec, **given}, where, origins=origins)


def _label(name, params, material):
    """A short legend label: the model (or file) and the parameters that were given."""
    head = name if material is None else f"{os.path.basename(os.fspath(material))} ({name})"
    return " ".join([head, *(f"{n}={v}" for n, v in params)]).strip()


def parse_compare(spec):
    """``(label, brdf)`` of one ``--compare`` spec: 'MODEL NAME=VALUE ...' or
    'FILE.toml NAME=VALUE ...'. Every problem is a click.BadParameter naming the spec."""
    from brdfviz.errors import BrdfvizError
    try:
        tokens = shlex.split(spec)
    except ValueError as e:
        raise click.BadParameter(f"{spec!r}: {e}", param_hint="'--compare'") from None
    if not tokens:
        raise click.BadParameter("an empty spec; give 'MODEL NAME=VALUE ...' or FILE.toml",
                                 param_hint="'--compare'")
    head, rest = tokens[0], tokens[1:]
    is_file = head.lower().endswith(".toml") or os.path.isfile(head)
    try:
        params = [NameValue().convert(t, None, None) for t in rest]
        model, material = (None, head) if is_file else (head, None)
        name, brdf = _model(model, params, material, flag="")
        return _label(model or name, params, material), brdf
    except click.UsageError as e:
        raise click.BadParameter(f"{spec!r}: {e.format_message()}",
                                 param_hint="'--compare'") from None
    except BrdfvizError as e:
        raise click.BadParameter(f"{spec!r}: {e}", param_hint="'--compare'") from None


def build_models(model, params, materials, compares):
    """``[(label, brdf), ...]``: the main model (MODEL, -p and the first --material, as
    :func:`build_model`), then each further --material, then each --compare."""
    first = materials[0] if materials else None
    name, brdf = _model(model, params, first, "-p")
    out = [(_label(model or name, params, first), brdf)]
    for path in materials[1:]:
        name, brdf = _model(None, (), path, "-p")
        out.append((_label(name, (), path), brdf))
    for spec in compares:
        out.append(parse_compare(spec))
    return out
