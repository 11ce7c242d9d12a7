"""Measuring a BRDF with the emulated gonioreflectometer, in memory or streamed to a file.

Samples are generated in chunks; the random numbers of each block of :data:`RNG_BLOCK`
samples come from their own generator, ``numpy.random.default_rng([seed, block])``, so the
table does not depend on the chunk size and the in-memory :func:`measure` and the streaming
:func:`write_measurement` give the same numbers for the same seed.

Examples
--------
>>> from brdfviz import make_brdf
>>> from brdfviz.gonio import Instrument
>>> t = measure(make_brdf("lambert", reflectance=0.5), Instrument(grid="regular", step_deg=45),
...             seed=1)
>>> len(t), t.grid, bool(np.allclose(t.value, 0.5 / np.pi))
(32, 'regular', True)
"""

import dataclasses
import os
import secrets
import time

import numpy as np

from ..brdf.tabulated import Tabulated
from ..errors import InputError
from ..geometry import frame
from ..tables import open_sink, table_format
from ..tables.grid import ANGULAR_GRIDS, MERL_DIMS, grid_directions
from ..tables.merl import MERL_BYTES
from ..tables.table import Table, TableSpec
from .instrument import Instrument, pattern_directions, pattern_size

RNG_BLOCK = 1 << 16                 # samples per random generator
CHUNK = 1 << 18                     # samples per chunk (a multiple of RNG_BLOCK)
APERTURE_PAIRS = 1 << 20            # aperture direction pairs evaluated at a time
#: rough costs for the time estimate, measured on a 2-core VM (benchmarks/bench_gonio.py):
#: seconds per BRDF evaluation (with the instrument's work), per CSV number, per byte written
COST_EVAL, COST_CSV_NUMBER, COST_BYTE = 6e-8, 8e-7, 2e-9


def new_seed():
    """A fresh random seed (recorded in the table, so any run can be repeated)."""
    return secrets.randbits(63)


def _jitter(w, sigma, rng):
    """Unit vectors ``w`` tilted by an angle whose two tangent components are N(0, σ²)."""
    a = rng.normal(0.0, sigma, (len(w), 2))
    r = np.hypot(a[:, 0], a[:, 1])
    s, t = frame(w)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(r > 0, np.sin(r) / np.where(r > 0, r, 1), 1.0)
    v = np.cos(r)[:, None] * w + k[:, None] * (a[:, :1] * s + a[:, 1:] * t)
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _cone(w, half_angle, u):
    """Directions uniform in solid angle in the cone of ``half_angle`` about each ``w``, from
    uniforms ``u`` of shape (K, n, 2): cos θ' uniform in [cos a, 1], φ' uniform."""
    s, t = frame(w)
    c = 1 - u[..., 0] * (1 - np.cos(half_angle))
    sn = np.sqrt(np.maximum(1 - c * c, 0))
    phi = 2 * np.pi * u[..., 1]
    v = (c[..., None] * w + (sn * np.cos(phi))[..., None] * s
         + (sn * np.sin(phi))[..., None] * t)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def measure_block(brdf, inst, wi0, wo0, rng, truth=False):
    """One block of samples: (value, valid, truth or None) at nominal directions (n, 3)."""
    n = len(wi0)
    f_true = brdf.f(wi0, wo0) if truth or not _perturbs(inst) else None
    wi, wo = wi0, wo0
    if inst.jitter_deg > 0:
        sigma = np.radians(inst.jitter_deg)
        wi, wo = _jitter(wi0, sigma, rng), _jitter(wo0, sigma, rng)
    if inst.aperture_deg > 0:
        k, a = inst.aperture_samples, np.radians(inst.aperture_deg)
        batch = max(1, APERTURE_PAIRS // max(n, 1))    # pairs in memory at a time
        value = 0
        for k0 in range(0, k, batch):
            kb = min(batch, k - k0)
            ci = _cone(wi, a, rng.random((kb, n, 2)))
            co = _cone(wo, a, rng.random((kb, n, 2)))
            value = value + brdf.f(ci, co).sum(axis=0)
        value = value / k
    elif f_true is not None and wi is wi0:
        value = f_true
    else:
        value = brdf.f(wi, wo)
    limit = np.cos(np.radians(inst.max_theta_deg))
    valid = (wi0[:, 2] > 0) & (wo0[:, 2] > 0)
    if inst.max_theta_deg < 90:
        valid &= (wi0[:, 2] >= limit) & (wo0[:, 2] >= limit)
    if inst.noise > 0:
        value = value * (1 + inst.noise * rng.standard_normal(value.shape))
    if inst.dark > 0:
        value = value + inst.dark * rng.standard_normal(value.shape)
    if inst.noise > 0 or inst.dark > 0:
        value = np.maximum(value, 0)
    if inst.saturation is not None:
        over = (value > inst.saturation).any(axis=1)
        value = np.minimum(value, inst.saturation)
        valid &= ~over
    q = inst.quantum
    if q > 0:
        value = np.round(value / q) * q
    value = np.where(valid[:, None], value, 0.0)
    return value, valid, f_true if truth else None


def _perturbs(inst):
    return inst.jitter_deg > 0 or inst.aperture_deg > 0


def generate(brdf, inst, seed, *, truth=False, chunk=CHUNK):
    """Yield ``(start, wi, wo, value, valid, truth)`` for consecutive chunks of the pattern."""
    chunk = max(RNG_BLOCK, chunk // RNG_BLOCK * RNG_BLOCK)
    n = pattern_size(inst)
    random = inst.noise > 0 or inst.dark > 0 or _perturbs(inst)
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        wi, wo = pattern_directions(inst, start, stop)
        if not random:                  # nothing random: the whole chunk in one go
            value, valid, t = measure_block(brdf, inst, wi, wo, None, truth)
            yield start, wi, wo, value, valid, t
            continue
        parts = []
        for b0 in range(start, stop, RNG_BLOCK):
            b1 = min(b0 + RNG_BLOCK, stop)
            rng = np.random.default_rng([seed, b0 // RNG_BLOCK])
            parts.append(measure_block(brdf, inst, wi[b0 - start:b1 - start],
                                       wo[b0 - start:b1 - start], rng, truth))
        if len(parts) == 1:
            value, valid, t = parts[0]
        else:
            value = np.concatenate([p[0] for p in parts])
            valid = np.concatenate([p[1] for p in parts])
            t = np.concatenate([p[2] for p in parts]) if truth else None
        yield start, wi, wo, value, valid, t


def table_meta(brdf, inst, seed):
    """The metadata a measured table records."""
    names = ["R", "G", "B"] if brdf.channels == 3 else [f"ch{i}" for i in range(brdf.channels)]
    return {"model": brdf.name, "params": brdf.to_dict(), "instrument": inst.record(),
            "seed": seed, "channels": names}


def measure(brdf, instrument=None, *, seed=None, truth=False):
    """Measure ``brdf`` with ``instrument`` (default: the MERL grid, no effects) in memory.

    Parameters
    ----------
    brdf : BRDF
    instrument : Instrument, optional
    seed : int, optional
        Seeds every random effect; None draws one (recorded in ``meta["seed"]``).
    truth : bool
        Also record the noise-free f_r at the nominal directions (``Table.truth``).

    Returns
    -------
    Table
        ``grid`` is the instrument's; rows in pattern order. Empty (invalid) samples hold 0.
    """
    inst = Instrument() if instrument is None else instrument
    seed = new_seed() if seed is None else int(seed)
    n, c = pattern_size(inst), brdf.channels
    value = np.empty((n, c))
    valid = np.empty(n, dtype=bool)
    tr = np.empty((n, c)) if truth else None
    for start, _, _, v, ok, t in generate(brdf, inst, seed, truth=truth):
        value[start:start + len(v)] = v
        valid[start:start + len(v)] = ok
        if truth:
            tr[start:start + len(v)] = t
    if inst.grid == "merl":
        wi, wo = grid_directions(inst.dims)
    else:
        wi, wo = pattern_directions(inst, 0, n)
    return Table(wi, wo, value, valid, inst.grid, tr, table_meta(brdf, inst, seed),
                 inst.dims if inst.grid == "merl" else None, steps=_steps(inst))


def _steps(inst):
    """The angular steps a table of the instrument's pattern records (None off those grids)."""
    return inst.steps if inst.grid in ANGULAR_GRIDS else None


def on_merl_grid(table, lookup="trilinear"):
    """``table`` on MERL's grid (90 x 90 x 180 half/difference bins), as a MERL .binary file
    holds it: ``table`` itself if it is on that grid, else the noise-free measurement of its
    tabulated model (:meth:`brdfviz.brdf.tabulated.Tabulated.from_table` with ``lookup``) at
    the grid's bin centres, its ``meta`` recording ``resampled_from`` and ``lookup``."""
    if table.grid == "merl" and tuple(table.dims) == MERL_DIMS:
        return table
    if table.channels != 3:
        raise InputError(f"a MERL file holds 3 channels; the table has {table.channels}")
    out = measure(Tabulated.from_table(table, lookup=lookup), Instrument(grid="merl"), seed=0)
    return dataclasses.replace(out, meta={**table.meta, "resampled_from": table.grid,
                                          "lookup": lookup})


def estimate(brdf, inst, fmt, *, truth=False):
    """``{"samples", "bytes", "disk_bytes", "seconds"}``: the output's size, the disk space
    needed while writing it and a rough time for writing the instrument's table of ``brdf``
    as ``fmt`` (``"merl"``, ``"csv"``, ``"npz"``)."""
    n, c = pattern_size(inst), brdf.channels
    columns = c * (2 if truth else 1)
    evals = n * (inst.aperture_samples if inst.aperture_deg > 0 else 1) * (2 if truth and _perturbs(inst) else 1)
    spill = 0
    if fmt == "merl":
        size = MERL_BYTES
    elif fmt == "npz":
        # at most the arrays stored, uncompressed (deflate makes it smaller: about 0.7 of
        # that for noisy float64); a grid's directions are not stored (tables.npz)
        stored_directions = 0 if inst.grid in ("merl",) + ANGULAR_GRIDS else 6
        size = n * (8 * (stored_directions + columns) + 1) + 2048
        # the arrays spilled beside it while writing (directions too, off the MERL grid)
        spill = n * (8 * ((0 if inst.grid == "merl" else 6) + columns) + 1)
    else:
        size = n * (19 * (4 + columns) + 3) + 1024
    seconds = evals * COST_EVAL + (size + spill) * COST_BYTE
    if fmt == "csv":
        seconds += n * (4 + columns) * COST_CSV_NUMBER
    return {"samples": n, "bytes": size, "disk_bytes": size + spill, "seconds": seconds}


def check_output(brdf, inst, path, *, truth=False):
    """The format of the table file ``path`` (``"merl"``, ``"csv"``, ``"npz"``: its suffix) if
    the table of ``brdf`` measured by ``inst`` can be written there, else an
    :class:`InputError` now, before any work: a MERL .binary file holds 3 channels on MERL's
    grid and no noise-free truth."""
    fmt = table_format(path, "--out")
    if fmt == "merl":
        path = os.fspath(path)
        if not inst.merl_grid:
            raise InputError(f"{path}: a MERL .binary file holds the 90,90,180 half/difference "
                             f"grid; measure on the merl grid at its default dims (--grid merl, "
                             f"no --dims), or write .csv/.npz")
        if truth:
            raise InputError(f"{path}: a MERL .binary file has no room for the noise-free truth "
                             f"(--truth); write .csv or .npz")
        if brdf.channels != 3:
            raise InputError(f"{path}: a MERL .binary file holds 3 channels; the model has "
                             f"{brdf.channels}")
    return fmt


def check_feasible(est, path, *, max_seconds=3600.0):
    """An :class:`InputError` (with the estimate) if the output would not fit on the disk of
    ``path`` or would take longer than ``max_seconds``."""
    import shutil
    directory = os.path.dirname(os.path.abspath(os.fspath(path)))
    free = shutil.disk_usage(directory).free if os.path.isdir(directory) else None
    need = est.get("disk_bytes", est["bytes"])
    text = (f"{est['samples']} samples, about {est['bytes'] / 1e6:.4g} MB "
            f"({need / 1e6:.4g} MB on disk while writing) and {est['seconds']:.3g} s")
    if free is not None and need * 1.05 > free:
        raise InputError(f"{os.fspath(path)} would not fit: {text}, but only {free / 1e6:.4g} "
                         f"MB are free in {directory}; use a coarser grid (or --force)")
    if est["seconds"] > max_seconds:
        raise InputError(f"{os.fspath(path)} would take absurdly long: {text} (more than "
                         f"{max_seconds:g} s); use a coarser grid or fewer aperture samples "
                         f"(or --force)")


def write_measurement(brdf, instrument, path, *, seed=None, truth=False, chunk=CHUNK,
                      progress=None):
    """Measure ``brdf`` and stream the table to ``path`` (``.binary``, ``.csv``, ``.npz``)
    chunk by chunk, never holding the whole table; atomic (an error or an interrupt leaves
    no file).

    ``progress``, if given, is called with the number of samples done after each chunk.
    Returns a summary dict: path, format, samples, valid, seed, bytes, seconds.
    """
    inst = Instrument() if instrument is None else instrument
    seed = new_seed() if seed is None else int(seed)
    fmt = check_output(brdf, inst, path, truth=truth)
    t0 = time.perf_counter()
    n = pattern_size(inst)
    spec = TableSpec(n, brdf.channels, inst.grid, inst.dims if inst.grid == "merl" else None,
                     table_meta(brdf, inst, seed), truth=truth, steps=_steps(inst))
    valid = 0
    with open_sink(path, spec) as sink:
        for start, wi, wo, value, ok, t in generate(brdf, inst, seed, truth=truth, chunk=chunk):
            sink.write(start, wi, wo, value, ok, t)
            valid += int(ok.sum())
            if progress is not None:
                progress(start + len(value))
    return {"path": os.fspath(path), "format": fmt, "samples": n, "valid": valid, "seed": seed,
            "bytes": os.path.getsize(path), "seconds": time.perf_counter() - t0}
