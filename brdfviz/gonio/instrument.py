"""The emulated gonioreflectometer: its sampling pattern and its instrument effects.

An :class:`Instrument` is plain settings (the names of the ``brdfviz gonio`` flags and of the
keys of an instrument TOML file, angles in degrees). Every effect is off by default.

Sampling patterns (``grid``):

- ``"merl"``: the half/difference grid of :mod:`brdfviz.tables.grid` at ``dims`` (nθh, nθd,
  nφd; MERL's 90, 90, 180 by default), one sample at each bin centre: 3D, enough for
  isotropic materials.
- ``"regular"``: a regular angular grid for isotropic materials (:mod:`brdfviz.tables.grid`):
  θi and θo at the centres of steps of ``step_theta_deg`` over [0, 90) (so never grazing,
  never at the pole's singular azimuth), φi = 0 (the light arm stays in one plane), φo = 0,
  ``step_phi_deg``, ... < 360. Row order θi slowest, then θo, then φo.
- ``"anisotropic"``: the same with φi also stepped over [0, 360): 4D, for anisotropic
  materials. Row order θi, φi, θo, φo.
- ``"directions"``: the direction pairs of an (N, 6) ``.npy`` file (``directions``; wi x y z
  then wo x y z per row, :func:`brdfviz.files.read_directions_npy`).

Effects, in the order they act (each seeded by the measurement's seed):

1. ``jitter_deg``: each arm points off its nominal direction by an angle whose two tangent
   components are normal with this standard deviation (misalignment and jitter); the table
   records the nominal directions, as a real instrument does, so this is an error.
2. ``aperture_deg``: the source and the detector see cones of this half-angle; the reading is
   the mean of f_r over ``aperture_samples`` direction pairs uniform in the two cones' solid
   angles.
3. ``max_theta_deg``: samples whose nominal θi or θo exceeds it are invalid (as are those
   below the horizon).
4. ``noise`` (relative, multiplicative) and ``dark`` (absolute, additive, 1/sr): Gaussian
   sensor noise, value · (1 + noise·N(0,1)) + dark·N(0,1), then clipped at 0 (a reading
   with its dark level subtracted is not negative in a table).
5. ``saturation``: readings above it (1/sr) are clipped to it and marked invalid.
6. ``quantization`` (a step in 1/sr) or ``bits`` (an ADC of 2**bits levels over
   [0, saturation]): readings are rounded to the nearest level.

Examples
--------
>>> inst = Instrument(grid="regular", step_deg=30, noise=0.01)
>>> inst.steps, pattern_size(inst)
((30.0, 30.0), 108)
>>> Instrument(noise=-1)
Traceback (most recent call last):
...
brdfviz.errors.ParameterError: instrument: noise=-1 is out of range [0, 10]
"""

import dataclasses
import numbers
import os

import numpy as np

from ..errors import InputError, ParameterError
from ..files import read_directions_npy, read_toml
from ..tables.grid import MERL_DIMS, angular_directions, angular_size, bin_centres
from ..tomlcheck import Place, choice, integer, number, table

PATTERNS = ("merl", "regular", "anisotropic", "directions")
MAX_DIM = 4096


@dataclasses.dataclass(frozen=True)
class Instrument:
    """Settings of the emulated gonioreflectometer (see the module docstring)."""

    grid: str = "merl"
    step_deg: float = 5.0
    step_theta_deg: float | None = None
    step_phi_deg: float | None = None
    dims: tuple = MERL_DIMS
    directions: str | None = None
    noise: float = 0.0
    dark: float = 0.0
    jitter_deg: float = 0.0
    aperture_deg: float = 0.0
    aperture_samples: int = 16
    max_theta_deg: float = 90.0
    quantization: float = 0.0
    bits: int = 0
    saturation: float | None = None

    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _check(f.name, getattr(self, f.name), "instrument"))
        if self.grid == "directions" and self.directions is None:
            raise ParameterError("instrument: grid='directions' needs directions=FILE.npy "
                                 "((N, 6): wi x y z, wo x y z per row)")
        if self.bits and self.saturation is None:
            raise ParameterError(f"instrument: bits={self.bits} needs a saturation level (the "
                                 f"full scale of the ADC, in 1/sr)")
        if self.bits and self.quantization:
            raise ParameterError("instrument: give quantization (a step) or bits, not both")

    @property
    def steps(self):
        """(Δθ, Δφ) in degrees of the regular and anisotropic grids."""
        return (self.step_deg if self.step_theta_deg is None else self.step_theta_deg,
                self.step_deg if self.step_phi_deg is None else self.step_phi_deg)

    @property
    def merl_grid(self):
        """True when the pattern is MERL's own grid (90 x 90 x 180 half/difference bins): the
        one a MERL .binary file holds."""
        return self.grid == "merl" and tuple(self.dims) == MERL_DIMS

    @property
    def quantum(self):
        """The quantization step in 1/sr (0: none)."""
        if self.bits:
            return self.saturation / (2 ** self.bits - 1)
        return self.quantization

    def as_dict(self):
        """The settings as plain JSON-able values (what table metadata records)."""
        d = dataclasses.asdict(self)
        d["dims"] = list(d["dims"])
        return d

    def record(self):
        """The settings in effect, as a table's metadata records them: those of
        :meth:`as_dict` without the ones the pattern does not use (the steps of an angular
        grid as (Δθ, Δφ) after any ``step_theta_deg``/``step_phi_deg``, ``dims`` of the MERL
        grid only, ``directions`` of a directions pattern only). It loads back as the same
        instrument (:func:`instrument_from_dict`).

        Examples
        --------
        >>> r = Instrument(grid="regular", step_theta_deg=15, step_phi_deg=10).record()
        >>> r["step_theta_deg"], r["step_phi_deg"], "step_deg" in r, "dims" in r
        (15.0, 10.0, False, False)
        """
        d = self.as_dict()
        if self.grid in ("regular", "anisotropic"):
            d["step_theta_deg"], d["step_phi_deg"] = self.steps
        else:
            del d["step_theta_deg"], d["step_phi_deg"]
        del d["step_deg"]
        if self.grid != "merl":
            del d["dims"]
        if self.grid != "directions":
            del d["directions"]
        return d


#: key -> (kind, low, high) of the checks; degrees and 1/sr as the module doc says
_RULES = {
    "grid": ("choice", PATTERNS, None),
    "step_deg": ("number", 1e-3, 90.0),
    "step_theta_deg": ("optional", 1e-3, 90.0),
    "step_phi_deg": ("optional", 1e-3, 360.0),
    "dims": ("dims", 1, MAX_DIM),
    "directions": ("path", None, None),
    "noise": ("number", 0.0, 10.0),
    "dark": ("number", 0.0, None),
    "jitter_deg": ("number", 0.0, 30.0),
    "aperture_deg": ("number", 0.0, 45.0),
    "aperture_samples": ("integer", 1, 4096),
    "max_theta_deg": ("number", 0.0, 90.0),
    "quantization": ("number", 0.0, None),
    "bits": ("integer", 0, 32),
    "saturation": ("optional", 0.0, None),
}


def _check(key, v, where):
    """The value ``v`` of the setting ``key`` checked by its rule, or a ParameterError naming
    ``where`` and the key."""
    kind, low, high = _RULES[key]
    at = Place(where)[key]
    if kind == "choice":
        return choice(v, at, low)
    if kind == "path":
        if v is None:
            return None
        if not isinstance(v, (str, os.PathLike)) or not os.fspath(v):
            raise at.error(f"={v!r} is not a file name")
        return os.fspath(v)
    if kind == "dims":
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if not (isinstance(v, (list, tuple)) and len(v) == 3
                and all(isinstance(x, numbers.Integral) and not isinstance(x, bool) for x in v)):
            raise at.error(f"={v!r} is not three integers nθh, nθd, nφd (e.g. [90, 90, 180])")
        if not all(low <= x <= high for x in v):
            raise at.error(f"={v!r} is out of range; each of nθh, nθd, nφd is in "
                           f"[{low}, {high}]")
        return tuple(int(x) for x in v)
    if kind == "integer":
        return integer(v, at, low, high)
    if kind == "optional" and v is None:
        return None
    if key == "saturation":
        return number(v, at, low, high, open_low=True, unit="1/sr")
    return number(v, at, low, high)


def instrument_from_dict(d, where="instrument", *, base_dir=None):
    """An :class:`Instrument` from a dict of settings (an instrument TOML table); unknown keys
    and bad values are errors naming the key and ``where``. A relative ``directions`` path is
    taken relative to ``base_dir``."""
    if not isinstance(d, dict):
        raise InputError(f"{where}: an instrument is a table of settings, got {d!r}")
    table(d, Place(where, error=InputError), list(_RULES), what="an instrument")
    values = {k: _check(k, v, where) for k, v in d.items()}
    if values.get("directions") and base_dir is not None and not os.path.isabs(values["directions"]):
        values["directions"] = os.path.join(base_dir, values["directions"])
    try:
        return Instrument(**values)
    except ParameterError as e:
        raise ParameterError(str(e).replace("instrument:", f"{where}:", 1)) from None


def load_instrument(path):
    """The :class:`Instrument` of the TOML file ``path`` (keys as the module docstring's
    settings; angles in degrees).

    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "i.toml"
    >>> _ = p.write_text('grid = "regular"\\nstep_deg = 10\\nnoise = 0.02\\n')
    >>> load_instrument(p).noise
    0.02
    """
    path = os.fspath(path)
    return instrument_from_dict(read_toml(path, "instrument file"), path,
                                base_dir=os.path.dirname(os.path.abspath(path)))


# -- sampling patterns --------------------------------------------------------------------------
def pattern_size(inst):
    """The number of samples of the instrument's pattern."""
    if inst.grid == "merl":
        return inst.dims[0] * inst.dims[1] * inst.dims[2]
    if inst.grid == "directions":
        return len(_directions_file(inst.directions)[0])
    return angular_size(inst.grid, inst.steps)


_DIRECTIONS = {}


def _directions_file(path):
    key = (os.path.abspath(path), os.path.getmtime(path) if os.path.exists(path) else None)
    if key not in _DIRECTIONS:
        wi, wo = read_directions_npy(path)
        _DIRECTIONS.clear()
        _DIRECTIONS[key] = (np.asarray(wi, np.float64), np.asarray(wo, np.float64))
    return _DIRECTIONS[key]


def pattern_directions(inst, start, stop):
    """The nominal (wi, wo) of samples ``start``..``stop`` of the pattern, each (n, 3)."""
    if inst.grid == "merl":
        return bin_centres(inst.dims, start, stop)
    if inst.grid == "directions":
        wi, wo = _directions_file(inst.directions)
        return wi[start:stop], wo[start:stop]
    return angular_directions(inst.grid, inst.steps, start, stop)
