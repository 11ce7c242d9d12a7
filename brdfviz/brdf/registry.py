"""The registry of BRDF models: each registered by name (:func:`register`), built from plain
parameters (:func:`make_brdf`) or from a spec dict, whose structure :func:`check_spec` checks
once for every reader (material files, scenes, campaigns, ``-p`` flags).

The models register themselves when their module is imported, and their modules are imported
on first use: looking a name up imports the modules of :data:`MODULES` in order until one has
registered it, so that a command that builds one model imports only what it needs (``brdfviz
eval cook-torrance`` neither the tables nor the principled model); listing the names imports
them all. The names are written once, as each class's ``name``.

>>> "cook-torrance" in BRDF_MODELS, BRDF_MODELS["lambert"].__name__
(True, 'Lambert')
"""

import difflib
import importlib
from collections.abc import Mapping

from ..errors import ParameterError
from ..params import ParameterValueError, unknown_parameter
from ..tomlcheck import Place
from .base import BRDF, document_parameters

#: the modules of :mod:`brdfviz.brdf` that define models, in the order ``brdfviz models`` lists
#: them (and the demo's table of models)
MODULES = ("lambert", "phong", "normalized", "microfacet", "oren_nayar", "ward", "sum",
           "tabulated", "principled")


class Registry(Mapping):
    """name -> model class, in the order of :data:`MODULES` (models registered from elsewhere
    follow, in the order they were registered). A lookup imports the model modules in order
    until the name is found, iterating imports them all."""

    def __init__(self):
        self._classes = {}
        self._loaded = 0            # MODULES[:_loaded] are imported

    def _load_next(self):
        i = self._loaded
        importlib.import_module(f"{__package__}.{MODULES[i]}")
        self._loaded = max(self._loaded, i + 1)

    def __getitem__(self, name):
        while name not in self._classes and self._loaded < len(MODULES):
            self._load_next()
        return self._classes[name]

    def __contains__(self, name):
        try:
            self[name]
        except (KeyError, TypeError):
            return False
        return True

    def __iter__(self):
        while self._loaded < len(MODULES):
            self._load_next()
        place = {f"{__package__}.{m}": i for i, m in enumerate(MODULES)}
        order = sorted(enumerate(self._classes.values()),
                       key=lambda ic: (place.get(ic[1].__module__, len(MODULES)), ic[0]))
        return iter([cls.name for _, cls in order])

    def __len__(self):
        return sum(1 for _ in self)

    def __repr__(self):
        return f"{type(self).__name__}({', '.join(self)})"


BRDF_MODELS = Registry()


def register(cls):
    """Class decorator: make a model available to :func:`make_brdf` under ``cls.name``, its
    docstring completed with the table of its parameters."""
    BRDF_MODELS._classes[cls.name] = cls
    cls.__doc__ = document_parameters(cls)
    return cls


def model_class(name):
    """The model class registered as ``name``, or a :class:`ParameterError` naming the nearest."""
    if isinstance(name, str) and name.lower() in BRDF_MODELS:
        return BRDF_MODELS[name.lower()]
    near = difflib.get_close_matches(str(name).lower(), BRDF_MODELS, n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else ""
    raise ParameterError(f"unknown model {name!r}{hint}; models are: {', '.join(BRDF_MODELS)}")


def make_brdf(name, **params):
    """Build the model registered as ``name`` with the given parameters."""
    return model_class(name)(**params)


def check_spec(spec, where="material", *, what="a material", origins=None):
    """The model class of the spec ``spec``, once its structure is checked.

    A spec is a dict: ``model`` (a registered name) and that model's parameters by name, as a
    material file, a scene's ``[materials.NAME]`` table, a campaign's ``[[materials]]`` or
    ``-p`` flags give them; a sum's ``components`` is a non-empty list of specs (or of BRDFs).
    This is the one check of that structure: ``spec`` is a dict, ``model`` names a registered
    model, every other key is one of its parameters (both with a "did you mean"), and each
    component is a spec. Values are not checked here: the model checks each one, once, when it
    is built (:func:`brdf_from_dict`).

    Parameters
    ----------
    spec : dict
    where : str or brdfviz.tomlcheck.Place, optional
        Where the spec was written: a file, a key in a file or a flag. Every message starts
        with it ("" for none); a :class:`~brdfviz.tomlcheck.Place` also gives the key (``materials.m.model``)
        and the error class (a :class:`~brdfviz.errors.ParameterError` subclass) to raise.
    what : str, optional
        What the spec is, for the message about a missing ``model`` (``"a [[sample]] group"``).
    origins : dict, optional
        ``{parameter: where}`` for parameters written somewhere else than ``where`` (``-p``
        over a material file): their messages name that place.

    Returns
    -------
    type
        The registered model class.

    Raises
    ------
    ParameterError
        Or ``where``'s error class: one line naming the place, the bad key and what is allowed.

    Examples
    --------
    >>> check_spec({"model": "lambert", "reflectance": 0.5}).name
    'lambert'
    >>> check_spec({"model": "lambert", "reflectence": 0.5}, "m.toml")
    Traceback (most recent call last):
    ...
    brdfviz.errors.ParameterError: m.toml: lambert: unknown parameter 'reflectence' (did you \
mean 'reflectance'?); parameters are reflectance
    """
    at, origins = _place(where), origins or {}
    if not isinstance(spec, dict):
        text = f"{spec!r} must be a table (model = ... and its parameters)"
        raise at.error(f"={text}") if at.key else at.error_class(f"{at}: {text}")
    model = spec.get("model")
    if model is None:
        raise at["model"].error(f" is missing; {what} needs a 'model' key naming one of "
                                f"{', '.join(BRDF_MODELS)}")
    if not isinstance(model, str):
        raise at["model"].error(f"={model!r} must be a string naming one of "
                                f"{', '.join(BRDF_MODELS)}")
    try:
        cls = model_class(model)
    except ParameterError as e:
        raise at["model"].error(f": {e}") from None
    names = [p.name for p in cls.PARAMS]
    for key in spec:
        if key != "model" and key not in names:
            place = _place(origins.get(key, at))
            raise place.error_class(_at(place, unknown_parameter(cls.name, key, names)))
    for p in _list_params(cls):
        items = spec.get(p.name)
        if not (isinstance(items, (list, tuple)) and items
                and all(isinstance(c, (dict, BRDF)) for c in items)):
            got = " is missing" if items is None else f"={items!r}"
            raise at[p.name].error(f"{got}; a {cls.name} needs one or more [[{p.name}]] tables, "
                                   f"each with its own 'model' key")
        for i, c in enumerate(items):
            if isinstance(c, dict):
                check_spec(c, at[p.name][i], what="a component")
    return cls


def brdf_from_dict(spec, where="material", *, what="a material", origins=None, convert=None):
    """Build a model from its spec (a dict with a ``model`` key and its parameters).

    The structure is checked by :func:`check_spec`, the values by the model as it is built;
    every message names ``where`` (or the place ``origins`` gives the bad parameter).

    Parameters
    ----------
    spec : dict
    where, what, origins : optional
        See :func:`check_spec`.
    convert : callable, optional
        ``convert(cls, spec, at)`` returns the spec of model class ``cls`` written at the
        place ``at`` with its values converted (a scene's colour names and spectra into channel
        values); it is applied to the spec and to each component's, after the check and before
        the model is built.

    Returns
    -------
    BRDF

    Examples
    --------
    >>> brdf_from_dict({"model": "lambert", "reflectance": 0.25}).reflectance
    array([0.25, 0.25, 0.25])
    >>> brdf_from_dict({"model": "lambert", "reflectance": 2}, "m.toml")
    Traceback (most recent call last):
    ...
    brdfviz.errors.ParameterError: m.toml: lambert: reflectance=2 is out of range; \
allowed [0, 1] (1)
    """
    cls = check_spec(spec, where, what=what, origins=origins)
    return _build(cls, spec, _place(where), origins or {}, convert)


def _place(where):
    return where if isinstance(where, Place) else Place(str(where))


def _at(place, text):
    """``text`` prefixed with ``place`` (an empty place: unprefixed)."""
    return f"{place}: {text}" if str(place) else str(text)


def _list_params(cls):
    """The parameters of ``cls`` that hold models (a sum's ``components``)."""
    return [p for p in cls.PARAMS if p.kind == "list"]


def _build(cls, spec, at, origins, convert):
    """The model of the checked ``spec`` (see :func:`brdf_from_dict`)."""
    if convert is not None:
        spec = convert(cls, spec, at)
    params = {k: v for k, v in spec.items() if k != "model"}
    for p in _list_params(cls):
        params[p.name] = [c if isinstance(c, BRDF) else
                          _build(model_class(c["model"]), c, at[p.name][i], {}, convert)
                          for i, c in enumerate(params[p.name])]
    try:
        return cls(**params)
    except ParameterError as e:
        param = e.param if isinstance(e, ParameterValueError) else None
        place = _place(origins.get(param, at))
        raise place.error_class(_at(place, e)) from None
