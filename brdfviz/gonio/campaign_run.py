r"""Running a campaign: one task per (material, realization), serially or on Dask, into one
chunked Zarr store that a killed run resumes from.

Layout of ``OUT/campaign.zarr`` (Zarr v3; M materials, R realizations, N bins, C channels)::

    wi, wo            (N, 3)        float64  nominal directions of the grid's samples
    truth             (M, N, C)     float64  the noise-free f_r at them (Table.truth of
                                             realization 0's measurement)
    measured          (M, R, N, C)  float64  the emulated measurement, f_r in 1/sr
    valid             (M, R, N)     bool     its valid samples
    fit/<name>/params (M, R, P)     float64  fitted parameters (attribute ``columns``)
    fit/<name>/stats  (M, R, 8)     float64  metric, rms, relative, rms_truth, relative_truth,
                                             samples, evaluations, time_s
    timings           (M, R, 3)     float64  measure, fit and write seconds
    done              (M, R)        bool     completion, written after everything else

The bulk arrays are chunked (1, 1, chunk_bins, C): every chunk belongs to one task, so
concurrent writers never share a chunk; the small per-task arrays (fits, timings, done) are
written by the driving process only, after the task's bulk data is stored, several tasks per
write (on Dask, each batch that ``as_completed`` hands over; serially, at most
:data:`FLUSH_S` seconds late). A task counts as finished when ``done`` says so and its bulk
chunks exist: re-running the same campaign into the same directory skips those and redoes
the rest (a killed run loses nothing that was marked done; a task finished in the last
:data:`FLUSH_S` s of a killed serial run is simply redone, to the same bits). Arrays are
filled with NaN (False) until written; a fit that fails (e.g. a table with no valid samples)
leaves NaN in its rows and is listed in the run's ``fit_errors``. ``OUT/manifest.json`` (parameters,
seeds, fit results, timings, versions, the campaign file) is written atomically at the end of
every run, from the store, so it also describes tasks finished by earlier runs.

Determinism: a task's result depends on the campaign and its index only
(:func:`brdfviz.gonio.campaign.task_seeds`), so the arrays are bit-identical whatever the
number of workers or the order of completion.

Examples
--------
>>> import tempfile
>>> from brdfviz.gonio.campaign import campaign_from_dict
>>> c = campaign_from_dict({"campaign": {"seed": 3, "realizations": 2},
...     "instrument": {"grid": "regular", "step_deg": 45, "noise": 0.01},
...     "materials": [{"model": "lambert", "reflectance": 0.5}]}, "doc.toml")
>>> out = tempfile.mkdtemp()
>>> summary = run_campaign(c, out)
>>> summary["tasks_run"], summary["tasks_skipped"]
(2, 0)
>>> run_campaign(c, out)["tasks_skipped"]
2
"""

import math
import os
import shutil
import time
from dataclasses import dataclass

from ..brdf import brdf_from_dict, model_class
from ..errors import BrdfvizError, InputError
from ..tables import write_table
from ..version import __version__
from .campaign import task_seeds
from .campaign_manifest import (
    MANIFEST,
    STAT_COLUMNS,
    STORE,
    TIMING_COLUMNS,
    write_manifest,
)
from .fit import fit_table
from .instrument import pattern_directions, pattern_size
from .measure import measure

__all__ = ["run_campaign", "plan_campaign", "start_local_cluster", "disk_estimate",
           "run_task"]

_SMALL_CHUNK = 1024
#: thread counts a worker process limits to one: numba's kernels and the BLAS under scipy's
#: least_squares (OpenBLAS threads make a fit several times slower on a busy 2-core machine)
THREAD_VARIABLES = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                    "MKL_NUM_THREADS")
#: seconds the driver may hold finished tasks' small results before writing them (serial runs
#: of tiny tasks; on Dask, every batch that as_completed returns is written at once)
FLUSH_S = 0.25


# -- the plan: grid, sizes, the store's arrays --------------------------------------------------

@dataclass(frozen=True)
class Job:
    """What every task of a campaign shares (sent to the workers once)."""

    store: str
    fingerprint: str
    instrument: object
    fits: tuple
    export: tuple
    export_dir: str
    seed: int
    names: tuple
    specs: tuple


@dataclass(frozen=True)
class Grid:
    """The sampling pattern of a campaign: N bins, C channels, nominal (N, 3) directions."""

    name: str
    bins: int
    channels: int
    wi: object
    wo: object


def plan_campaign(campaign):
    """The :class:`Grid` of a campaign (its instrument's pattern, its materials' channels)."""
    inst = campaign.instrument
    n = pattern_size(inst)
    wi, wo = pattern_directions(inst, 0, n)
    return Grid(inst.grid, n, campaign.materials[0].channels, wi, wo)


def fit_columns(model, channels):
    """The column names of ``fit/<name>/params``: every scalar parameter of ``model``, and
    each colour parameter once per channel (``f0[0]``, ``f0[1]``, ...)."""
    cols = []
    for p in model_class(model).PARAMS:
        if p.kind == "scalar":
            cols.append(p.name)
        elif p.kind == "color":
            cols += [f"{p.name}[{c}]" for c in range(channels)]
    return tuple(cols)


def _bytes_per_task(bins, channels, export, realization):
    n = bins * channels * 8 + bins                      # measured + valid
    if realization == 0:
        n += bins * channels * 8                        # truth
    per_table = {"npz": bins * (6 + 2 * channels) * 8 + bins, "binary": 12 + 3 * 8 * bins,
                 "csv": bins * (4 + 2 * channels) * 25}
    return n + sum(per_table[e] for e in export)


def disk_estimate(campaign, bins, channels, tasks):
    """Upper bound (bytes) of what ``tasks`` write: bins × channels × 8 bytes per table and
    array, Zarr's compression ignored, exports included."""
    return sum(_bytes_per_task(bins, channels, campaign.export, t.realization)
               for t in tasks) + 64 * 1024


def _free_bytes(path):
    path = os.path.abspath(path)
    while not os.path.exists(path):
        path = os.path.dirname(path)
    return shutil.disk_usage(path).free


def _gb(n):
    return f"{n / 1e9:.3g} GB"


def _create_store(campaign, path, grid):
    import numpy as np
    import zarr
    M, R, N, C = len(campaign.materials), campaign.realizations, grid.bins, grid.channels
    cb = min(campaign.chunk_bins, N)
    cm, cr = min(M, _SMALL_CHUNK), min(R, _SMALL_CHUNK)
    root = zarr.open_group(path, mode="w", attributes={
        "brdfviz_version": __version__, "campaign": campaign.name,
        "fingerprint": campaign.fingerprint(), "seed": campaign.seed,
        "materials": [m.name for m in campaign.materials], "realizations": R, "bins": N,
        "channels": C, "grid": grid.name,
        "instrument": campaign.identity()["instrument"]})
    with zarr.config.set({"array.write_empty_chunks": True}):
        def array(name, shape, chunks, dtype, fill, **attrs):
            return root.create_array(name, shape=shape, chunks=chunks, dtype=dtype,
                                     fill_value=fill, attributes=attrs)
        for name in ("wi", "wo"):
            array(name, (N, 3), (cb, 3), "f8", np.nan)[:] = getattr(grid, name)
        array("truth", (M, N, C), (1, cb, C), "f8", np.nan)
        array("measured", (M, R, N, C), (1, 1, cb, C), "f8", np.nan, units="1/sr")
        array("valid", (M, R, N), (1, 1, cb), "bool", False)
        for f in campaign.fits:
            cols = fit_columns(f.model, C)
            array(f"fit/{f.name}/params", (M, R, len(cols)), (cm, cr, len(cols)), "f8", np.nan,
                  columns=list(cols), model=f.model)
            array(f"fit/{f.name}/stats", (M, R, len(STAT_COLUMNS)),
                  (cm, cr, len(STAT_COLUMNS)), "f8", np.nan, columns=list(STAT_COLUMNS))
        array("timings", (M, R, len(TIMING_COLUMNS)), (cm, cr, len(TIMING_COLUMNS)), "f8",
              np.nan, columns=list(TIMING_COLUMNS))
        array("done", (M, R), (cm, cr), "bool", False)
    return root


def _open_store(campaign, path):
    """The existing store at ``path`` if it holds this campaign, else an InputError."""
    import zarr
    try:
        root = zarr.open_group(path, mode="r+")
        fingerprint = root.attrs.get("fingerprint")
        root["done"]
    except Exception as e:             # noqa: BLE001 - anything unreadable is "not ours"
        raise InputError(f"{path} exists but is not a readable campaign store ({e}); give "
                         f"another --out or remove it") from None
    if fingerprint != campaign.fingerprint():
        raise InputError(f"{path} holds another campaign ({root.attrs.get('campaign')!r}, "
                         f"different materials, instrument, seed or fits); give another --out "
                         f"or remove it to start again")
    return root


def _bulk_arrays(realization):
    return ["measured", "valid"] + (["truth"] if realization == 0 else [])


def _chunks_present(root, path, task):
    """Do all the bulk chunks task ``task`` writes exist in the store at ``path``?"""
    for name in _bulk_arrays(task.realization):
        a = root[name]
        lead = (task.material,) if name == "truth" else (task.material, task.realization)
        for b in range(a.cdata_shape[len(lead)]):
            coords = lead + (b,) + (0,) * (a.ndim - len(lead) - 1)
            if not os.path.exists(os.path.join(path, name, a.metadata.encode_chunk_key(coords))):
                return False
    return True


def _pending(campaign, root, path):
    import numpy as np
    done = np.asarray(root["done"][:])
    return [t for t in campaign.tasks()
            if not (done[t.material, t.realization] and _chunks_present(root, path, t))]


# -- one task -----------------------------------------------------------------------------------

def run_task(job, task):
    """Measure, store and fit one (material, realization): the unit of work on a worker.

    Writes the task's own chunks of the bulk arrays (and its export files), then returns its
    fit results and timings for the driver to record. Deterministic in (campaign, index).
    """
    import numpy as np
    import zarr
    t0 = time.perf_counter()
    seed, fit_seeds = task_seeds_of(job, task)
    brdf = brdf_from_dict(job.specs[task.material])
    table = measure(brdf, job.instrument, seed=seed, truth=True)
    t1 = time.perf_counter()
    m, r = task.material, task.realization
    with zarr.config.set({"array.write_empty_chunks": True}):
        arrays = _bulk(job)
        arrays["measured"][m, r] = table.value
        arrays["valid"][m, r] = table.valid
        if r == 0:
            arrays["truth"][m] = table.truth
    for suffix in job.export:
        write_table(table, os.path.join(job.export_dir,
                                        f"{job.names[m]}.r{r}.{suffix}"))
    t2 = time.perf_counter()
    fits = {}
    for spec, fit_seed in zip(job.fits, fit_seeds):
        try:
            result = fit_table(table, spec.model, seed=fit_seed, **spec.options)
        except BrdfvizError as e:
            fits[spec.name] = {"error": str(e)}
            continue
        fits[spec.name] = {"params": _param_row(result.params, spec.model, table.channels),
                           "stats": _stat_row(result), "free": list(result.free)}
    t3 = time.perf_counter()
    return {"index": task.index, "material": m, "realization": r, "fits": fits,
            "timings": [t1 - t0, t3 - t2, t2 - t1], "pid": os.getpid()}


_BULK = {}


def _bulk(job):
    """The store's bulk arrays, opened once per process and campaign (their metadata does not
    change during a run)."""
    key = (job.store, job.fingerprint)
    if key not in _BULK:
        import zarr
        root = zarr.open_group(job.store, mode="r+")
        _BULK.clear()
        _BULK[key] = {n: root[n] for n in ("measured", "valid", "truth")}
    return _BULK[key]


def task_seeds_of(job, task):
    return task_seeds(job.seed, task.index, len(job.fits))


def _param_row(params, model, channels):
    import numpy as np
    row = []
    for p in model_class(model).PARAMS:
        if p.kind == "scalar":
            row.append(float(params[p.name]))
        elif p.kind == "color":
            row += np.broadcast_to(params[p.name], (channels,)).astype(float).tolist()
    return row


def _stat_row(result):
    e = result.errors
    return [float(e.get("metric", math.nan)), float(e.get("rms", math.nan)),
            float(e.get("relative", math.nan)), float(e.get("rms_truth", math.nan)),
            float(e.get("relative_truth", math.nan)), float(result.samples),
            float(result.evaluations), float(result.time_s)]


class _Recorder:
    """Stores finished tasks' small results (fits, timings) and then their ``done`` marks,
    several tasks per Zarr write: :meth:`add` buffers a result and writes the buffer when the
    last write is more than ``flush_s`` old, :meth:`flush` writes it now."""

    def __init__(self, root, job, errors, flush_s=FLUSH_S):
        self.job, self.errors, self.flush_s = job, errors, flush_s
        names = ["timings", "done"] + [f"fit/{f.name}/{k}" for f in job.fits
                                       for k in ("params", "stats")]
        self.arrays = {n: root[n] for n in names}
        self.pending, self.last = [], -math.inf

    def add(self, result):
        self.pending.append(result)
        if time.perf_counter() - self.last >= self.flush_s:
            self.flush()

    def _set(self, name, rows, values):
        import numpy as np
        m = np.array([r["material"] for r in rows])
        r = np.array([r["realization"] for r in rows])
        a = self.arrays[name]
        if a.ndim == 3:
            k = np.arange(a.shape[2])[None]
            a.set_coordinate_selection((m[:, None], r[:, None], k), np.asarray(values))
        else:
            a.set_coordinate_selection((m, r), values)

    def flush(self):
        import zarr
        rows, self.pending = self.pending, []
        if not rows:
            return
        with zarr.config.set({"array.write_empty_chunks": True}):
            for spec in self.job.fits:
                ok = [r for r in rows if "error" not in r["fits"][spec.name]]
                self.errors += [{"index": r["index"], "fit": spec.name,
                                 "error": r["fits"][spec.name]["error"]}
                                for r in rows if "error" in r["fits"][spec.name]]
                for k in ("params", "stats"):
                    if ok:
                        self._set(f"fit/{spec.name}/{k}", ok,
                                  [r["fits"][spec.name][k] for r in ok])
            self._set("timings", rows, [r["timings"] for r in rows])
            self._set("done", rows, True)            # last: the mark follows the data
        self.last = time.perf_counter()


# -- execution ----------------------------------------------------------------------------------

def start_local_cluster(workers):
    """A ``dask.distributed`` LocalCluster of ``workers`` single-threaded worker processes
    (numba and BLAS limited to one thread each by :data:`THREAD_VARIABLES`, so N workers on N
    cores do not oversubscribe; distributed starts them by spawn, so no worker inherits
    numba's threads through a fork) and a Client on it: ``(cluster, client)``; close both when
    done."""
    import logging

    import signal
    import threading

    from distributed import Client, LocalCluster
    # The worker processes are stopped by this one (a signal here closes the cluster), not by
    # the Ctrl-C a terminal sends the whole process group, which would end each mid-import
    # with a traceback: they are started with SIGINT ignored, which they inherit.
    main = threading.current_thread() is threading.main_thread()
    before = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.CRITICAL,
                               env={name: "1" for name in THREAD_VARIABLES})
    finally:
        if main:
            signal.signal(signal.SIGINT, before)
    return cluster, Client(cluster)


def run_campaign(campaign, out, *, client=None, progress=None, force=False, retries=2):
    """Run (or resume) a campaign into the directory ``out``.

    Parameters
    ----------
    campaign : brdfviz.gonio.campaign.Campaign
    out : str or os.PathLike
        The output directory (created): ``campaign.zarr``, ``manifest.json``, ``export/``.
    client : distributed.Client, optional
        Run the tasks on this Dask cluster (``client.map`` with ``retries``; tasks of a
        worker that dies are rescheduled by the scheduler). Default: serially, in-process.
    progress : callable, optional
        Called as ``progress(done, total)`` after every finished task (and once at start).
    force : bool, optional
        Run even when the disk estimate exceeds the free space.
    retries : int, optional
        Retries of a task that raised (on Dask).

    Returns
    -------
    dict
        The run's summary: tasks total/run/skipped/failed, wall time, tables per second,
        the estimate, paths (also stored in the manifest's ``runs``).

    Raises
    ------
    InputError
        ``out`` holds another campaign, the disk is too small (with the estimate), or tasks
        failed (after the rest were stored; re-running retries them).
    """
    out = os.fspath(out)
    path = os.path.join(out, STORE)
    if os.path.exists(out) and not os.path.isdir(out):
        raise InputError(f"--out {out} is a file; give a directory")
    start = time.time()
    t_start = time.perf_counter()
    exists = os.path.exists(path)
    root = _open_store(campaign, path) if exists else None
    grid = plan_campaign(campaign)
    tasks = _pending(campaign, root, path) if exists else campaign.tasks()
    need = disk_estimate(campaign, grid.bins, grid.channels, tasks)
    free = _free_bytes(out)
    if need > free and not force:
        raise InputError(f"campaign {campaign.name!r} needs up to {_gb(need)} for {len(tasks)} "
                         f"tables of {grid.bins} bins × {grid.channels} channels "
                         f"(compression ignored), but only {_gb(free)} are free under {out}; "
                         f"free some space, choose another --out, or give --force")
    os.makedirs(out, exist_ok=True)
    if root is None:                  # built under a temporary name, then renamed: atomic
        import zarr
        partial = f"{path}.part-{os.getpid()}"
        shutil.rmtree(partial, ignore_errors=True)
        _create_store(campaign, partial, grid)
        os.rename(partial, path)
        root = zarr.open_group(path, mode="r+")
    export_dir = os.path.join(out, "export")
    if campaign.export:
        os.makedirs(export_dir, exist_ok=True)
    job = Job(store=os.path.abspath(path), fingerprint=campaign.fingerprint(),
              instrument=campaign.instrument,
              fits=campaign.fits,
              export=campaign.export, export_dir=export_dir, seed=campaign.seed,
              names=tuple(m.name for m in campaign.materials),
              specs=tuple(m.spec for m in campaign.materials))
    total = len(campaign.tasks())
    skipped = total - len(tasks)
    if progress:
        progress(skipped, total)
    fit_errors, failed = [], []
    recorder = _Recorder(root, job, fit_errors)
    count = [skipped]

    def finished(results):
        for result in results:
            recorder.add(result)
        if client is not None:
            recorder.flush()
        count[0] += len(results)
        if progress:
            progress(count[0], total)

    try:
        if client is None:
            for t in tasks:
                finished([run_task(job, t)])
        else:
            failed = _run_on_dask(client, job, tasks, finished, retries)
    finally:
        recorder.flush()
    wall = time.perf_counter() - t_start
    summary = {"campaign": campaign.name, "out": out, "store": path, "tasks": total,
               "tasks_run": len(tasks) - len(failed), "tasks_skipped": skipped,
               "tasks_failed": len(failed), "failed": failed, "fit_errors": fit_errors,
               "wall_s": wall, "tables_per_s": (len(tasks) - len(failed)) / wall if wall else 0.0,
               "estimate_bytes": need, "free_bytes": free, "bins": grid.bins,
               "channels": grid.channels, "started": _iso(start), "executor":
               _executor(client)}
    summary["manifest"] = write_manifest(campaign, out, root, summary)
    if failed:
        first = failed[0]
        raise InputError(f"{len(failed)} of {len(tasks)} tasks failed (first: material "
                         f"{first['material']!r} realization {first['realization']}: "
                         f"{first['error']}); the other results are stored in {path}; run the "
                         f"same command again to retry the failed tasks")
    return summary


def _executor(client):
    if client is None:
        return {"kind": "serial"}
    try:
        workers = len(client.scheduler_info(n_workers=-1).get("workers", {}))
    except TypeError:
        workers = len(client.scheduler_info().get("workers", {}))
    return {"kind": "dask", "scheduler": client.scheduler.address, "workers": workers}


def _iso(t):
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))


def _run_on_dask(client, job, tasks, finished, retries):
    """Submit every task, record each result as it arrives; return the failures."""
    from distributed import as_completed
    if not tasks:
        return []
    job_future = client.scatter(job, broadcast=True, hash=False)
    futures = client.map(run_task, [job_future] * len(tasks), tasks, retries=retries,
                         pure=False, key=[f"brdfviz-campaign-{job.seed}-{t.index}-"
                                          f"{os.getpid()}-{time.time_ns()}" for t in tasks])
    by_key = {f.key: t for f, t in zip(futures, tasks)}
    failed = []
    try:
        for batch in as_completed(futures).batches():
            results = []
            for future in batch:
                if future.status == "error":
                    t = by_key[future.key]
                    failed.append({"index": t.index, "material": job.names[t.material],
                                   "realization": t.realization,
                                   "error": " ".join(str(future.exception()).split())})
                else:
                    results.append(future.result())
                future.release()
            finished(results)
    finally:
        client.cancel(futures)
    return failed
