"""A tabulated BRDF: measured (or emulated) samples f_r(wi, wo) per channel, with their grid."""

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..geometry import spherical_to_cartesian
from .grid import ANGULAR_GRIDS, MERL_DIMS, angular_directions, angular_size, grid_directions

#: the sampling patterns a table can come from
GRIDS = ("merl", "regular", "anisotropic", "directions")

# Limits of what a table file may hold, checked by every reader before it allocates and by
# every writer (nothing is written that could not be read back):
#: rows (samples): 23 times the MERL grid's 1,458,000
MAX_ROWS = 1 << 25
#: channels (RGB, or the wavelength bands of a spectral table)
MAX_CHANNELS = 1024
#: rows x channels of one array: 1 GiB of float64
MAX_CELLS = 1 << 27
#: the angles a table's columns (and ``brdfviz eval --wi/--wo``) take, degrees: θ from the
#: normal (beyond 90°: below the horizon), φ once round either way
THETA_RANGE_DEG = (0.0, 180.0)
PHI_RANGE_DEG = (-360.0, 360.0)
#: the largest f_r (1/sr): no measured BRDF comes near, and it keeps every product in
#: rendering (x light x 1/d²) and the MERL numbers (f_r / scale) finite
MAX_VALUE = 1e20


@dataclass(frozen=True, eq=False)
class Table:
    """Samples of a BRDF as an emulated or real gonioreflectometer records them.

    Attributes
    ----------
    wi, wo : ndarray, shape (N, 3), float64
        Unit directions toward the light and the viewer in the local frame (n = +z), one row
        per sample: the instrument's nominal directions (where it meant its arms to point).
        Jitter and misalignment (``brdfviz.gonio.Instrument.jitter_deg``) move the arms away
        from them unknown to the instrument, as in a real one, so they are measurement error.
    value : ndarray, shape (N, C), float64
        The measured f_r in 1/sr (no cosine), per channel. Meaningful where ``valid``.
    valid : ndarray, shape (N,), bool
        False for samples with no valid measurement (below the horizon, beyond the grazing
        limit, saturated, or an empty MERL bin).
    grid : str
        One of :data:`GRIDS`. For ``"merl"`` the rows are the 1,458,000 MERL bins in file
        order (index = φd + 180·(θd + 90·θh)) and wi/wo are the bin centres.
    truth : ndarray, shape (N, C), or None
        The noise-free f_r at the same samples, when it was asked for.
    meta : dict
        Plain JSON-able metadata: ``model``, ``params``, ``instrument``, ``seed``, ``units``,
        ``channels`` (names), and anything a reader found in a file's header.
    dims : tuple of 3 ints, or None
        For ``grid="merl"``: the half/difference grid resolution (nθh, nθd, nφd), whose product
        is N; (90, 90, 180) for a MERL file (the default when None), coarser or finer in memory
        and in NPZ/CSV files. Unused by the other grids.
    stored : ndarray, shape (N, 3), or None
        The numbers exactly as a MERL ``.binary`` file holds them (f_r / scale per channel,
        negative in empty bins), kept by the readers so that a MERL file read and written again,
        directly or through NPZ or CSV, is the same bytes: multiplying by 1/1500 and dividing
        again changes the last bit of about one value in seven. Writers use it only while it
        still agrees with ``value`` and ``valid``.
    steps : (float, float), or None
        For ``grid="regular"`` or ``"anisotropic"``: the steps (Δθ, Δφ) in degrees of the
        angular grid (:func:`brdfviz.tables.grid.angular_directions`) whose directions wi/wo
        are, when known (a measurement records it); then files need not store the directions.
    """

    wi: np.ndarray
    wo: np.ndarray
    value: np.ndarray
    valid: np.ndarray
    grid: str = "directions"
    truth: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    dims: tuple | None = None
    stored: np.ndarray | None = None
    steps: tuple | None = None

    def __post_init__(self):
        n = len(self.value)
        if self.grid not in GRIDS:
            raise InputError(f"table grid {self.grid!r} is not one of {', '.join(GRIDS)}")
        if self.steps is not None:
            steps = tuple(float(s) for s in self.steps)
            if self.grid not in ANGULAR_GRIDS or angular_size(self.grid, steps) != n:
                raise InputError(f"a {self.grid}-grid table of {n} rows cannot have the angular "
                                 f"steps {steps}")
            object.__setattr__(self, "steps", steps)
        if self.grid == "merl":
            dims = MERL_DIMS if self.dims is None else tuple(int(d) for d in self.dims)
            if len(dims) != 3 or min(dims) < 1 or dims[0] * dims[1] * dims[2] != n:
                raise InputError(f"a merl-grid table of {n} rows cannot have dims {dims}; "
                                 f"nθh·nθd·nφd must equal the number of rows")
            object.__setattr__(self, "dims", dims)
        shapes = {"wi": (n, 3), "wo": (n, 3), "valid": (n,)}
        if self.truth is not None:
            shapes["truth"] = self.value.shape
        if self.stored is not None:
            shapes["stored"] = (n, 3)
        if self.value.ndim != 2 or any(getattr(self, k).shape != s for k, s in shapes.items()):
            raise InputError("table arrays disagree in shape: " + ", ".join(
                f"{k} {getattr(self, k).shape}" for k in ("value", *shapes)))

    @property
    def channels(self):
        """The number of channels C."""
        return self.value.shape[1]

    def __len__(self):
        return len(self.value)


def channel_names(table_or_c):
    """R, G, B for three channels, else ch0, ch1, ... (of a table or a channel count)."""
    c = table_or_c if isinstance(table_or_c, int) else table_or_c.channels
    return ["R", "G", "B"] if c == 3 else [f"ch{i}" for i in range(c)]


#: what a table file's header says about its numbers and directions (CSV files hold angles,
#: NPZ files unit vectors)
UNITS_CSV = {"f_r": "1/sr, without the cosine", "angles": "degrees"}
UNITS_NPZ = {"f_r": "1/sr, without the cosine", "wi, wo": "unit vectors"}
FRAME = "the surface's local frame: normal +z; theta from +z, phi from +x toward +y"
CONVENTION = "wi points toward the light, wo toward the viewer, both away from the surface"
#: the units header of files written before the header said more (still read)
LEGACY_UNITS = "angles in degrees: theta from the normal, phi from +x toward +y; f_r in 1/sr, no cosine"
#: header keys that describe the file rather than the table (not kept in Table.meta)
FILE_KEYS = ("grid", "dims", "steps_deg", "values")
UNIT_VECTOR_TOLERANCE = 1e-6


def check_units(what, header, angles):
    """An InputError unless the header's ``units`` (if any) are ours: f_r in 1/sr and, for a
    file of angles (``angles`` True), angles in degrees."""
    if "units" not in header:
        return
    units = header["units"]
    if units == LEGACY_UNITS:
        return
    ok = isinstance(units, dict) and str(units.get("f_r", "")).startswith("1/sr")
    if angles:
        ok = ok and units.get("angles") == "degrees"
    if not ok:
        want = UNITS_CSV if angles else UNITS_NPZ
        raise InputError(f"{what}: its header says units {str(units)[:120]!r}; this format "
                         f"holds {'angles in degrees and ' if angles else ''}f_r in 1/sr "
                         f"({want}); convert the file to these units")


def check_values(what, name, a, low=0.0, high=MAX_VALUE, rows=None, first=1):
    """An InputError naming the first element of ``a`` (N, C) outside [low, high] (finite),
    its sample (numbered from ``first``) and the count; ``rows`` limits the check to those
    rows (a bool mask)."""
    a = np.asarray(a)
    ok = np.isfinite(a) & (a <= high) & (a >= low)
    if rows is not None:
        ok |= ~rows.reshape((-1,) + (1,) * (a.ndim - 1))
    if ok.all():
        return
    r = int(np.flatnonzero(~ok.reshape(len(a), -1).all(axis=1))[0])
    x = np.asarray(a[r]).reshape(-1)[~ok[r].reshape(-1)][0]
    marked = " is marked valid but" if rows is not None else ""
    sign = " (negative)" if x < 0 else ""
    raise InputError(f"{what}: sample {r + first}{marked} has {name} {float(x):g}{sign}; allowed "
                     f"finite values in [{low:g}, {high:g}] ({int((~ok).sum())} such)")


def check_size(what, rows, channels):
    """An InputError unless a table of ``rows`` x ``channels`` is within the limits."""
    if not 1 <= channels <= MAX_CHANNELS:
        raise InputError(f"{what} has {channels} channels; a table has 1 to {MAX_CHANNELS}")
    if rows > MAX_ROWS or rows * channels > MAX_CELLS:
        raise InputError(f"{what} has {rows} samples x {channels} channels; at most "
                         f"{MAX_ROWS} samples and {MAX_CELLS} numbers per array are read")


def _directions_from_angles(what, cols):
    names = ("theta_i", "phi_i", "theta_o", "phi_o")
    for name, c in zip(names, cols):
        low, high = THETA_RANGE_DEG if name.startswith("theta") else PHI_RANGE_DEG
        bad = ~((c >= low) & (c <= high))
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            raise InputError(f"{what}: row {r + 1}: {name}={c[r]:g} is out of range [{low:g}, "
                             f"{high:g}] degrees ({int(bad.sum())} such)")
    t_i, p_i, t_o, p_o = (np.radians(c) for c in cols)
    return spherical_to_cartesian(t_i, p_i), spherical_to_cartesian(t_o, p_o)


def _check_unit(what, name, w):
    length = np.sqrt(np.einsum("ij,ij->i", w, w))
    bad = ~(np.abs(length - 1) <= UNIT_VECTOR_TOLERANCE)
    if bad.any():
        r = int(np.flatnonzero(bad)[0])
        raise InputError(f"{what}: {name} of sample {r + 1} has length {length[r]:g}; "
                         f"directions are unit vectors ({int(bad.sum())} such)")


def _steps_of(what, header, grid, n):
    steps = header.get("steps_deg")
    if steps is None:
        return None
    if (grid not in ANGULAR_GRIDS or not isinstance(steps, list) or len(steps) != 2
            or not all(isinstance(s, (int, float)) and not isinstance(s, bool) for s in steps)
            or not (1e-3 <= steps[0] <= 90 and 1e-3 <= steps[1] <= 360)):
        raise InputError(f"{what}: steps_deg {str(steps)[:60]} is not two angular steps "
                         f"[dtheta in [0.001, 90], dphi in [0.001, 360]] of a regular or "
                         f"anisotropic grid")
    size = angular_size(grid, steps)
    if size != n:
        raise InputError(f"{what}: a {grid} grid of steps {steps} degrees has {size} samples, "
                         f"but the file has {n}")
    return tuple(float(s) for s in steps)


def assemble(what, header, value, valid, truth, stored, angles=None, wi=None, wo=None):
    """The Table of a file's arrays and header, checked: grid and dims (or steps) against the
    number of rows, directions (unit vectors, or angles in range), f_r finite, in [0,
    MAX_VALUE] where valid. Directions of a grid are recomputed from it (bit for bit)."""
    grid = header.get("grid", "directions")
    if grid not in GRIDS:
        raise InputError(f"{what}: grid {str(grid)[:40]!r} is not one of {', '.join(GRIDS)}")
    n = len(value)
    dims = steps = None
    if grid == "merl":
        dims = header.get("dims", list(MERL_DIMS))
        if (not isinstance(dims, list) or len(dims) != 3
                or not all(isinstance(d, int) and not isinstance(d, bool) and d >= 1 for d in dims)):
            raise InputError(f"{what}: dims {str(dims)[:60]} is not three positive integers")
        dims = tuple(dims)
        if dims[0] * dims[1] * dims[2] != n:
            raise InputError(f"{what}: a merl grid of dims {dims} has "
                             f"{dims[0] * dims[1] * dims[2]} bins, but the file has "
                             f"{n} rows")
        wi, wo = grid_directions(dims)
    else:
        steps = _steps_of(what, header, grid, n)
        if angles is not None:
            wi, wo = _directions_from_angles(what, angles)
        if wi is None and steps is None:
            raise InputError(f"{what} has no directions: neither wi, wo nor a grid they "
                             f"follow")
        if wi is not None:
            _check_unit(what, "wi", wi)
            _check_unit(what, "wo", wo)
        if steps is not None:
            gi, go = angular_directions(grid, steps)
            if wi is not None and not (np.abs(gi - wi).max() <= 1e-9 and
                                       np.abs(go - wo).max() <= 1e-9):
                raise InputError(f"{what}: its directions are not those of the {grid} grid "
                                 f"of steps {list(steps)} degrees its header names")
            wi, wo = gi, go
    check_values(what, "f_r", value, rows=valid)
    if truth is not None:
        check_values(what, "the noise-free f_r", truth)
    if stored is not None and stored.shape[1] != 3:
        raise InputError(f"{what}: stored MERL numbers need 3 channels")
    meta = {k: v for k, v in header.items() if k not in FILE_KEYS}
    return Table(np.ascontiguousarray(wi), np.ascontiguousarray(wo),
                 np.ascontiguousarray(value), valid, grid, truth, meta, dims, stored, steps)


# -- writing ------------------------------------------------------------------------------------
def header_of(table_like, units=UNITS_CSV):
    """The header dict of a table: units, frame, convention, grid, dims or steps, channels,
    then its metadata."""
    h = {"units": units, "frame": FRAME, "convention": CONVENTION, "grid": table_like.grid}
    if table_like.grid == "merl":
        h["dims"] = list(table_like.dims)
    if getattr(table_like, "steps", None) is not None:
        h["steps_deg"] = list(table_like.steps)
    h["channels"] = table_like.meta.get("channels") or channel_names(table_like.channels)
    for k, v in table_like.meta.items():
        if k not in h and k not in ("format",) + FILE_KEYS:
            h[k] = v
    return h


class TableSpec:
    """What a sink needs to know before the first chunk: n, channels, grid, dims, meta and
    which optional arrays (truth, stored) come."""

    def __init__(self, n, channels, grid, dims=None, meta=None, truth=False, stored=False,
                 steps=None):
        self.n, self.channels, self.grid = n, channels, grid
        self.dims = tuple(dims) if dims is not None else (MERL_DIMS if grid == "merl" else None)
        self.meta, self.truth, self.stored = dict(meta or {}), truth, stored
        self.steps = None if steps is None else tuple(float(s) for s in steps)

    @classmethod
    def of(cls, table):
        return cls(len(table), table.channels, table.grid, table.dims, table.meta,
                   table.truth is not None, table.stored is not None, table.steps)
