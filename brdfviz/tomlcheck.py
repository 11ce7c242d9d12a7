"""Checks of plain values read from TOML files (scenes, campaigns, instruments).

Every check takes the value and its :class:`Place` (the file and a dotted key such as
``lights[0].intensity``) and returns the value converted, or raises the place's error class
(a :class:`~brdfviz.errors.ParameterError` or a subclass) with one line that names the file,
the key, the bad value and what is allowed: ``FILE: KEY=VALUE <what is wrong>; allowed ...``.

This module sits below every reader of TOML (``scene.py``, ``gonio/``), so it imports only
:mod:`brdfviz.errors`, the standard library and numpy.

Examples
--------
>>> at = Place("scene.toml")
>>> number(0.5, at["camera"]["fov_deg"], 0.0, 180.0, open_low=True)
0.5
>>> number(200, at["camera"]["fov_deg"], 0.0, 180.0, open_low=True)
Traceback (most recent call last):
...
brdfviz.errors.ParameterError: scene.toml: camera.fov_deg=200 is out of range (0, 180]
"""

import difflib
import math
import numbers
import os
from pathlib import Path

from .errors import ParameterError

__all__ = ["Place", "is_number", "did_you_mean", "table", "number", "integer", "vector", "choice",
           "file"]


class Place:
    """A place in a TOML file: the file, a dotted key and the error class to raise there.

    Examples
    --------
    >>> at = Place("s.toml")["lights"][0]["intensity"]
    >>> str(at)
    's.toml: lights[0].intensity'
    >>> at.error("=-1 is out of range")
    ParameterError('s.toml: lights[0].intensity=-1 is out of range')
    """

    def __init__(self, file, key="", error=ParameterError):
        self.file, self.key, self.error_class = file, key, error

    def __getitem__(self, name):
        if isinstance(name, int):
            return Place(self.file, f"{self.key}[{name}]", self.error_class)
        return Place(self.file, f"{self.key}.{name}" if self.key else str(name), self.error_class)

    def error(self, text):
        """The error "FILE: KEY<text>" (``text`` starts with '=', ':' or a space)."""
        return self.error_class(f"{self.file}: {self.key}{text}")

    def __str__(self):
        return f"{self.file}: {self.key}" if self.key else str(self.file)


def is_number(v):
    """True for an int or float (not a bool).

    Examples
    --------
    >>> is_number(2), is_number(2.5), is_number(True), is_number("2")
    (True, True, False, False)
    """
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def did_you_mean(v, choices):
    """" (did you mean 'x'?)" for the choice closest to ``v``, or "" if none is close.

    Examples
    --------
    >>> did_you_mean("bnads", ("mode", "bands"))
    " (did you mean 'bands'?)"
    """
    near = difflib.get_close_matches(str(v), list(choices), n=1)
    return f" (did you mean {near[0]!r}?)" if near else ""


def table(d, at, allowed, what=None):
    """``d`` if it is a dict with only ``allowed`` keys, else an error naming the key.

    ``what`` names the table in messages where ``at`` has no key (the file's top level, e.g.
    "a scene"); nested tables are named ``[key]``.

    Examples
    --------
    >>> table({"mode": "rgb"}, Place("s.toml")["render"], ("mode", "bands"))
    {'mode': 'rgb'}
    >>> table({"bnads": 3}, Place("s.toml")["render"], ("mode", "bands"))
    Traceback (most recent call last):
    ...
    brdfviz.errors.ParameterError: s.toml: render.bnads is not a known key (did you mean \
'bands'?); [render] takes mode, bands
    """
    if not isinstance(d, dict):
        if not at.key:
            raise at.error_class(f"{at.file}: must be a TOML table")
        raise at.error(f"={d!r} must be a table ({what or f'[{at.key}]'})")
    for key in d:
        if key not in allowed:
            place = f"[{at.key}]" if at.key else (what or "the file")
            raise at[key].error(f" is not a known key{did_you_mean(key, allowed)}; {place} takes "
                                f"{', '.join(allowed)}")
    return d


def number(v, at, low=None, high=None, *, open_low=False, open_high=False, unit=""):
    """A finite float within the given bounds (open or closed; None: unbounded).

    Examples
    --------
    >>> number(3, Place("s.toml")["r"], 0.0, open_low=True)
    3.0
    >>> number(float("nan"), Place("s.toml")["r"], 0.0, unit="1/sr")
    Traceback (most recent call last):
    ...
    brdfviz.errors.ParameterError: s.toml: r=nan is not finite; allowed [0, inf) 1/sr
    """
    u = f" {unit}" if unit else ""
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    left = "(" if open_low or low is None else "["
    right = ")" if open_high or high is None else "]"
    allowed = f"{left}{lo}, {hi}{right}{u}"
    if not is_number(v):
        raise at.error(f"={v!r} is not a number; allowed {allowed}")
    x = float(v)
    if not math.isfinite(x):
        raise at.error(f"={v!r} is not finite; allowed {allowed}")
    if (low is not None and (x < low or (open_low and x == low))) or \
            (high is not None and (x > high or (open_high and x == high))):
        raise at.error(f"={v!r} is out of range {allowed}")
    return x


def integer(v, at, low, high, what="an integer"):
    """An int in [low, high] (a bool or a float is not one).

    Examples
    --------
    >>> integer(4, Place("s.toml")["samples"], 1, 16)
    4
    >>> integer(2.5, Place("s.toml")["samples"], 1, 16)
    Traceback (most recent call last):
    ...
    brdfviz.errors.ParameterError: s.toml: samples=2.5 is not an integer; allowed integers in \
[1, 16]
    """
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise at.error(f"={v!r} is not {what}; allowed integers in [{low}, {high}]")
    if not low <= v <= high:
        raise at.error(f"={v!r} is out of range; allowed integers in [{low}, {high}]")
    return int(v)


#: the largest |coordinate| of a position in a file (world units): beyond it the squares of
#: the renderers' geometry would overflow
MAX_COORDINATE = 1e12


def vector(v, at):
    """Three finite numbers, each at most :data:`MAX_COORDINATE` in magnitude, as a read-only
    float64 array of shape (3,).

    Examples
    --------
    >>> vector([0, 0, 1], Place("s.toml")["up"])
    array([0., 0., 1.])
    """
    import numpy as np
    if not (isinstance(v, (list, tuple)) and len(v) == 3 and all(is_number(x) for x in v)):
        raise at.error(f"={v!r} must be 3 numbers [x, y, z]")
    a = np.array(v, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise at.error(f"={v!r} has a non-finite component; give 3 finite numbers [x, y, z]")
    if np.abs(a).max() > MAX_COORDINATE:
        raise at.error(f"={v!r} has a component beyond {MAX_COORDINATE:g} in magnitude; give 3 "
                       f"numbers in [-{MAX_COORDINATE:g}, {MAX_COORDINATE:g}]")
    a.setflags(write=False)
    return a


def choice(v, at, choices):
    """One of ``choices`` (case-insensitive, returned in lower case), with a "did you mean".

    Examples
    --------
    >>> choice("RGB", Place("s.toml")["mode"], ("rgb", "spectral"))
    'rgb'
    >>> choice("spectra", Place("s.toml")["mode"], ("rgb", "spectral"))
    Traceback (most recent call last):
    ...
    brdfviz.errors.ParameterError: s.toml: mode='spectra' is not one of rgb | spectral (did \
you mean 'spectral'?)
    """
    if not isinstance(v, str) or v.lower() not in choices:
        hint = did_you_mean(str(v).lower(), choices)
        raise at.error(f"={v!r} is not one of {' | '.join(choices)}{hint}")
    return v.lower()


def file(v, at, base, suffixes=None):
    """The existing file named by the string ``v`` (relative to the directory ``base``) as a
    :class:`~pathlib.Path`; ``suffixes`` (lower case, e.g. ``(".obj",)``) restricts its kind.

    Examples
    --------
    >>> file("nope.obj", Place("s.toml")["path"], "/nonexistent", (".obj",))
    Traceback (most recent call last):
    ...
    brdfviz.errors.ParameterError: s.toml: path='nope.obj': the file /nonexistent/nope.obj does \
not exist
    """
    if not isinstance(v, str) or not v:
        raise at.error(f"={v!r} is not a file name")
    if suffixes and not v.lower().endswith(tuple(suffixes)):
        raise at.error(f"={v!r} is not a {' or '.join(suffixes)} file")
    p = Path(v) if os.path.isabs(v) else Path(base) / v
    if not p.is_file():
        raise at.error(f"={v!r}: the file {p} does not exist")
    return p
