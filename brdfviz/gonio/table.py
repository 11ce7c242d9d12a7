"""A tabulated BRDF: measured (or emulated) samples f_r(wi, wo) per channel, with their grid."""

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError

#: the sampling patterns a table can come from
GRIDS = ("merl", "regular", "anisotropic", "directions")
#: the half/difference grid of a MERL ``.binary`` file: nθh, nθd, nφd
MERL_DIMS = (90, 90, 180)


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

    def __post_init__(self):
        n = len(self.value)
        if self.grid not in GRIDS:
            raise InputError(f"table grid {self.grid!r} is not one of {', '.join(GRIDS)}")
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
