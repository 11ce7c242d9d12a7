"""Options and click types shared by the commands, declared once, and the materials they describe.

The vocabulary (the README's "One vocabulary" table): ``[MODEL]`` (a model name or a table
file), repeated ``-p NAME=VALUE`` and repeated ``--material SPEC`` are the materials of every
command that shades (:func:`material_options`, :func:`build_materials`); ``--out`` is the file
every command writes (``--NAME-out`` a second one); ``--json`` prints machine-readable
output; an option that was renamed stays as a hidden trap that stops with one line naming
its replacement (:func:`renamed`). Only click is imported here; the library is imported when
a command runs.
"""

import functools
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
def renamed(old, new, detail="", *, flag=False):
    """A hidden option ``old`` (a name this command no longer has) that stops the command with
    one line naming what replaced it: ``OLD was renamed NEW[: DETAIL]``. It is eager, so the
    line comes before any other complaint about the arguments."""
    def refuse(ctx, param, value):
        if value not in (None, False, ()):
            raise click.UsageError(f"{old} was renamed {new}" + (f": {detail}" if detail else ""),
                                   ctx)
    name = "renamed_" + old.lstrip("-").replace("-", "_")     # never a live option's name
    return click.option(old, name, hidden=True, expose_value=False, is_eager=True,
                        callback=refuse, is_flag=flag, multiple=not flag)


class _Hidden(click.Argument):
    """A positional argument not shown in the usage line."""

    def get_usage_pieces(self, ctx):
        return []


def legacy_argument(message):
    """A hidden positional argument kept only to refuse it with ``message(value, params)``
    (``params``: the arguments before it), e.g. the old ``demo OUTDIR``, now ``--out DIR``;
    processed before the options it replaced, so the line names the new option instead of
    "missing --out"."""
    def refuse(ctx, param, value):
        if value is not None:
            raise click.UsageError(message(value, ctx.params), ctx)
    return click.argument("legacy", required=False, cls=_Hidden, expose_value=False,
                          callback=refuse)


MATERIAL_HELP = ("A material, repeatable: a material file (FILE.toml), a table (FILE.binary, "
                 ".csv or .npz: the tabulated model), or a quoted 'MODEL NAME=VALUE ...'; a "
                 "file may be followed by NAME=VALUE overrides ('gold.toml alpha=0.3').")
PARAM_HELP = ("A parameter of the first material (MODEL, else the first --material), "
              "repeatable; it overrides that material's value. VALUE is a number, r,g,b (one "
              "per channel) or a word (distribution=ggx); 'none' resets an optional one. See "
              "'brdfviz models'.")


COMPARE_RENAMED = ("--material", "give each further material as --material FILE or "
                   "--material 'MODEL NAME=VALUE ...'")


def material_options(many, compare=COMPARE_RENAMED):
    """Add ``[MODEL]``, ``-p/--param NAME=VALUE`` and ``--material SPEC`` (both repeatable)
    and the trap of the old ``--compare`` (:func:`renamed`; ``compare`` is (new name,
    detail)). ``many``: the command draws several materials side by side (MODEL is the
    first, then each ``--material``); else it takes one, and a second is an error
    (:func:`build_materials`)."""
    def decorate(f):
        f = renamed("--compare", *compare)(f)
        f = click.option("--material", "materials", multiple=True, metavar="SPEC",
                         help=MATERIAL_HELP + (" Each one is drawn beside the others." if many
                                               else " One material."))(f)
        f = click.option("-p", "--param", "params", multiple=True, type=NameValue(),
                         help=PARAM_HELP)(f)
        f = click.argument("model", required=False, metavar="[MODEL]")(f)
        return f
    return decorate


def model_options(f):
    """:func:`material_options` of a command that shades one material, for a command whose
    function takes the ``--material`` values as ``material`` (pass them to
    :func:`build_model`)."""
    @functools.wraps(f)
    def command(*args, materials=(), **kwargs):
        return f(*args, material=materials, **kwargs)
    return material_options(many=False)(command)


def build_model(model, params, material, what="this command"):
    """:func:`build_material` of MODEL, ``-p`` and ``material`` (the ``--material`` values of
    :func:`model_options`, or one path, or None)."""
    if material is None or isinstance(material, (str, os.PathLike)):
        material = () if material is None else (os.fspath(material),)
    return build_material(model, params, tuple(material), what)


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


def output_check(path, allowed, flag="--out"):
    """Check an output path now (suffix, writable directory) so no work is wasted; returns
    its suffix (None for no path)."""
    if path is None:
        return None
    from brdfviz.files import check_writable
    from brdfviz.images import image_suffix
    suffix = image_suffix(path, allowed, what=flag)
    check_writable(path)
    return suffix


def looks_like_scene(text):
    """A positional argument of ``sphere`` / ``raster`` is a scene file when it ends in
    ``.toml`` (or names an existing file that is not a table); else it is the MODEL."""
    from brdfviz.materials import is_table_path
    if is_table_path(text):
        return False
    return text.lower().endswith(".toml") or os.path.isfile(text)


def scene_and_model(first, second, scene_opt):
    """(scene path or None for the default, MODEL or None) from ``[SCENE.toml] [MODEL]`` and
    ``--scene``: the first argument is the scene if it names one (:func:`looks_like_scene`),
    else it is the MODEL."""
    if scene_opt is not None:
        if first is not None and looks_like_scene(first):
            raise click.UsageError(f"two scene files: {first} and --scene {scene_opt}; give one")
        if second is not None:
            raise click.UsageError(f"unexpected argument {second!r}: with --scene the only "
                                   f"argument is MODEL")
        return scene_opt, first
    if first is not None and second is not None and looks_like_scene(second):
        raise click.UsageError(f"two scene files: {first} and {second}; give one (then MODEL)")
    if first is None or looks_like_scene(first):
        return first, second
    if second is not None:
        raise click.UsageError(f"{first!r} is not a scene file (.toml) and {second!r} follows "
                               f"it; give [SCENE.toml] [MODEL]")
    return None, first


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


def _spec_of_head(head):
    """The unbuilt material of a MODEL or --material head: a table file, a material file, or a
    model name; and whether it came from a file."""
    from brdfviz.materials import is_table_path, read_material
    if is_table_path(head) or head.lower().endswith(".toml") or os.path.isfile(head):
        return read_material(head), True
    from brdfviz.brdf import model_class
    return {"model": model_class(head).name}, False


def _material(head, params, where_head):
    """(label, BRDF) of a head (a model name, a material file or a table) with ``params``,
    ``(name, text, flag)`` triples written at ``flag``, over its values; messages name
    ``where_head`` for the head's own values."""
    from brdfviz.brdf import brdf_from_dict, model_class
    spec, from_file = _spec_of_head(head)
    cls = model_class(spec["model"])
    known = {p.name: p for p in cls.PARAMS}
    given = {name: parse_value(known.get(name), text) for name, text, _ in params}
    origins = {name: flag for name, _, flag in params}
    flags = " and ".join(dict.fromkeys(flag for _, _, flag in params if flag))
    if from_file:
        where = f"{where_head} with {flags}" if flags else where_head
        origins = {**dict.fromkeys(spec, where_head), **origins}
    else:
        where = flags or where_head
    brdf = brdf_from_dict({**spec, **given}, where, origins=origins)
    name = os.path.basename(head) + f" ({spec['model']})" if from_file else spec["model"]
    return " ".join([name, *(f"{n}={v}" for n, v, _ in params)]), brdf


def parse_material(spec, extra=(), flag="--material"):
    """``(label, brdf)`` of one ``--material`` value: a file (material or table) or a model
    name, optionally followed by NAME=VALUE overrides in the same (quoted) value, then the
    ``extra`` ``-p`` pairs. A problem is a click.BadParameter naming the value, or the
    library's error naming the file."""
    from brdfviz.errors import BrdfvizError
    text = str(spec)
    if os.path.isfile(text):
        tokens = [text]                 # a path with spaces in it is a path
    else:
        try:
            tokens = shlex.split(text)
        except ValueError as e:
            raise click.BadParameter(f"{text!r}: {e}", param_hint=f"'{flag}'") from None
    if not tokens:
        raise click.BadParameter("an empty material; give FILE.toml, a table or "
                                 "'MODEL NAME=VALUE ...'", param_hint=f"'{flag}'")
    head, rest = tokens[0], tokens[1:]
    try:
        params = [(*NameValue().convert(t, None, None), "") for t in rest]   # placed below
        return _material(head, [*params, *((n, v, "-p") for n, v in extra)], head)
    except click.UsageError as e:
        raise click.BadParameter(f"{text!r}: {e.format_message()}",
                                 param_hint=f"'{flag}'") from None
    except BrdfvizError as e:
        if os.path.isfile(head) and not rest:
            raise                       # the file's own error names the file
        raise click.BadParameter(f"{text!r}: {e}", param_hint=f"'{flag}'") from None


def build_materials(model, params, materials, *, many=True, what="this command"):
    """``[(label, brdf), ...]``: MODEL with ``-p`` (or, without MODEL, the first
    ``--material`` with ``-p`` over it), then each (further) ``--material``.

    ``many`` False: exactly one is allowed (a second is a UsageError). Bad models, values and
    files raise the library's errors or click.BadParameter, naming the flag or the file.
    """
    from brdfviz.brdf import BRDF_MODELS
    out = []
    if model is not None:
        out.append(_model_argument(model, params))
    elif not materials:
        raise click.UsageError(f"no material: give MODEL (one of {', '.join(BRDF_MODELS)}, or "
                               f"a table FILE.binary/.csv/.npz) or --material FILE")
    for i, spec in enumerate(materials):
        out.append(parse_material(spec, params if model is None and i == 0 else ()))
    if not many and len(out) > 1:
        given = (["MODEL"] if model is not None else []) + ["--material"] * len(materials)
        raise click.UsageError(f"{what} takes one material, got {len(out)} "
                               f"({', '.join(given)}); give MODEL or one --material")
    return out


def build_material(model, params, materials, what="this command"):
    """The one BRDF of MODEL / ``-p`` / ``--material`` (:func:`build_materials`)."""
    return build_materials(model, params, materials, many=False, what=what)[0][1]


def _model_argument(model, params):
    """(label, brdf) of the MODEL argument: a model name or a table file, with ``-p``."""
    from brdfviz.brdf import BRDF_MODELS
    from brdfviz.errors import ParameterError
    from brdfviz.materials import is_table_path
    if not is_table_path(model) and model.lower() not in BRDF_MODELS:
        if model.lower().endswith(".toml") or os.path.isfile(model):
            raise click.UsageError(f"MODEL {model!r} is a file: give a material file with "
                                   f"--material {model}; MODEL is a model name or a table "
                                   f"(.binary, .csv, .npz)")
    try:
        return _material(model, [(n, v, "-p") for n, v in params], model)
    except ParameterError as e:
        if "unknown model" in str(e):
            raise ParameterError(f"{e}; or a table file (.binary, .csv, .npz)") from None
        raise
