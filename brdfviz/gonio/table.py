"""A tabulated BRDF: measured (or emulated) samples f_r(wi, wo) per channel, with their grid."""

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError

#: the sampling patterns a table can come from
GRIDS = ("merl", "regular", "anisotropic", "directions")


@dataclass(frozen=True, eq=False)
class Table:
    """Samples of a BRDF as an emulated or real gonioreflectometer records them.

    Attributes
    ----------
    wi, wo : ndarray, shape (N, 3), float64
        Unit directions toward the light and the viewer in the local frame (n = +z), as the
        instrument's arms actually pointed (after jitter), one row per sample.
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
    """

    wi: np.ndarray
    wo: np.ndarray
    value: np.ndarray
    valid: np.ndarray
    grid: str = "directions"
    truth: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        n = len(self.value)
        if self.grid not in GRIDS:
            raise InputError(f"table grid {self.grid!r} is not one of {', '.join(GRIDS)}")
        shapes = {"wi": (n, 3), "wo": (n, 3), "valid": (n,)}
        if self.truth is not None:
            shapes["truth"] = self.value.shape
        if self.value.ndim != 2 or any(getattr(self, k).shape != s for k, s in shapes.items()):
            raise InputError("table arrays disagree in shape: " + ", ".join(
                f"{k} {getattr(self, k).shape}" for k in ("wi", "wo", "value", "valid")))

    @property
    def channels(self):
        """The number of channels C."""
        return self.value.shape[1]

    def __len__(self):
        return len(self.value)
