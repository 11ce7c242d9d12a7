"""How a parallel kernel launch runs: on how many of numba's threads, in which chunks.

A launch takes as many threads as other processes leave cores free (:func:`free_cores`), and
one thread when they hold every core but one: a thread whose core another process holds waits
for the scheduler's time slice, and two threads then ran at 0.01-0.7x the rate of one
(``brdfviz bench --only threads``; issue #13).

The free cores are read from the machine's idle time, not from a count of runnable threads.
Over a window of at least :data:`WINDOW` seconds, the CPU time the other processes took is the
machine's (``os.cpu_count()`` times the window, less the idle time that ``/proc/uptime`` sums
over every CPU) less this process's own (``time.process_time()``: every thread of this
process, numba's spinning workers and Dr.Jit's among them). A reading is two clock calls and
one read of a two-number file, whatever the number of threads in this process: 18 us at best
here, 65-88 us at load 4, at most one per :data:`WINDOW`. The count it replaced,
``/proc/loadavg``'s runnable threads less those of this process that
``/proc/self/task/*/stat`` showed running, cost 35 us in a process with two threads, 185-243 us
once Mitsuba's were in it (load 1.5-2.4) and 594-1053 us at load 4 beside the 65-88 us above;
it read the state of one moment, and was taken again by every launch more than 20 ms after
the last, so a benchmark that pauses 50 ms between calls paid for it every call (issue #13).

The idle time is exact (the kernel's idle accounting, not ticks) and printed in hundredths of a
second summed over all CPUs, so a window of 0.1 s places the others' use within 0.1 core;
I/O wait counts as taken, which errs toward one thread. Where ``/proc/uptime`` is missing
(not Linux), every core counts as free.

numba's threading layer is ``workqueue`` (:data:`LAYER`, set when this module is imported,
before numba starts its threads; a user's ``NUMBA_THREADING_LAYER`` or
``NUMBA_THREADING_LAYER_PRIORITY``, or ``numba.config.THREADING_LAYER`` set in code, wins;
code that starts numba's threads itself imports this module first). Under numba's default
here, GNU OpenMP, calls that pause between them while the thread count changes (as the
library's do: small calls on one thread, large ones on two, a user who pauses) ran two
threads slower than one. Measured on this 2-core machine, shared (load 1.3-2.1), in fresh
processes, the two-thread rate as a multiple of the one-thread rate:

- GGX float32 on 10^6 pairs, the kernel called directly, 1 and 2 threads alternating 50 ms
  apart (6 processes each, load 1.3-1.5): omp 0.69-0.94 in 5 of 6 (1.72 in one);
  ``GOMP_SPINCOUNT=0`` 0.97-1.11 (no loss, no gain: the woken worker shares the caller's
  core); ``GOMP_SPINCOUNT=20000`` 0.82-1.14; workqueue 1.71-1.77 in all 6 (its caller
  sleeps while a worker runs on each core). At load 2.0: omp 0.68-0.81 in all 6,
  ``OMP_WAIT_POLICY=passive`` 0.64-1.04, workqueue 0.96-1.78;
- ``benchmarks/bench_busy.py --repeat 21`` (``model.f`` as users call it; 2 threads taken):
  the library at 1.68x one thread under workqueue against 0.85x under omp (load 2.0); with a
  busy loop on one core (1 thread taken) 1.27x against 0.83x (the second one-thread row:
  1.19x and 0.90x, the noise);
- the renders, old and new in turns (load 1.8-3.0, so within the machine's noise): the
  analytic sphere 512² (``benchmarks/bench_sphere.py``) 13.5 against 13.3 ms; the
  rasterizer's 1024² frames (``NUMBA_NUM_THREADS=2 benchmarks/bench_raster.py``), ours over
  VTK's: 0.62-1.74 against 0.52-0.84 at 2k-20k triangles in two pairs of runs (VTK itself
  faster beside workqueue), 0.36-0.74 against 0.38-0.73 at 200k; with 20k triangles and
  ``--stages`` at load 2.8-3.0, 20.1 and 26.4 ms against 29.1 and 28.2 ms.

A one-thread launch costs more under workqueue, since the work goes to a worker while the
caller waits: ``model.f`` of Cook-Torrance GGX in float64 on the numba backend took
120-165 us for one pair against 48-69 us under omp, and 218-288 us against 133-178 us for
8000 pairs (3 processes each). numba's cache serves both layers (a kernel compiled under one
loads under the other), and a cold compile takes as long (GGX: 3.9 s under both).
workqueue aborts the process when two threads launch parallel kernels at once, even on one
thread each, so every parallel launch holds one lock (:func:`guard`: :func:`launched` takes
it); under the layers that allow it (omp, tbb) there is none. Two threads that launch at once
then take turns (the explorer runs every numba kernel on one thread anyway).

Since the measurements above, no kernel of brdfviz runs a parallel region of numba's: the
BRDF kernels, the rasterizer's passes and the analytic sphere's are serial functions that
:func:`brdfviz.kernels.brdf.in_bands` runs in bands on threads of ours, bound to a CPU each,
as many as a launch's ``threads`` (``brdfviz.kernels.brdf`` says why). The layer and the
chunk size therefore change nothing of brdfviz's own; a launch still holds the lock
(:func:`launched`: launches of two threads take turns), which is now needed only by a
user's own parallel numba code that takes it too. The thread study (``brdfviz bench --only
threads``) times the BRDF kernel under each layer, so its layer rows now differ by the noise
only.
"""

import os
import threading
from contextlib import contextmanager, nullcontext
from time import monotonic, process_time

import numba
from numba import get_num_threads, set_num_threads, set_parallel_chunksize, threading_layer

PARALLEL_ROWS = 1 << 14  # below this many rows a kernel runs on the calling thread
#: blocks per chunk of a parallel launch: threads take chunks as they finish, so a thread that
#: shares its core with another process takes fewer (``brdfviz bench --only threads``)
CHUNK = 4
#: seconds: the shortest window over which the others' CPU time is averaged; launches closer
#: than this to the last reading take its verdict, so readings take under 0.1 % of the time
WINDOW = 0.1
#: numba's threading layer in brdfviz's processes, unless the user chose one (:func:`choose_layer`)
LAYER = "workqueue"
#: what says the user chose numba's layer: these variables in the environment
USER_LAYER = ("NUMBA_THREADING_LAYER", "NUMBA_THREADING_LAYER_PRIORITY")


def choose_layer(environ=os.environ, config=numba.config):
    """Make :data:`LAYER` numba's threading layer, unless the user chose one (a variable of
    :data:`USER_LAYER` in ``environ``, or ``config.THREADING_LAYER`` set in code) or numba's
    threads already run (its layer is then fixed). Returns who chose: ``"brdfviz"``,
    ``"user"`` or ``"started"``. Called once, when this module is imported; the module
    docstring says why workqueue."""
    from numba.np.ufunc import parallel
    if any(name in environ for name in USER_LAYER) or config.THREADING_LAYER != "default":
        return "user"
    if getattr(parallel, "_is_initialized", False):
        return "started"
    config.THREADING_LAYER = LAYER
    return "brdfviz"


#: who chose numba's layer in this process (:func:`choose_layer`)
CHOSEN_BY = choose_layer()
#: held by every parallel launch under the workqueue layer; re-entrant, since a rasterizer frame
#: (:meth:`brdfviz.raster.RasterScene.render`) runs :func:`launched` passes on the same thread
_LOCK = threading.RLock()
_GUARD = []


def guard():
    """What a parallel launch holds while it runs: the process's one lock under numba's
    workqueue layer, which aborts the process when two threads launch at once (even on one
    thread each: measured), and a null context under the layers that allow it (omp, tbb).
    The first call starts numba's threads, which fixes the layer."""
    if not _GUARD:
        get_num_threads()                   # starts numba's threads: the layer is fixed
        _GUARD.append(_LOCK if threading_layer() == "workqueue" else nullcontext())
    return _GUARD[0]


def layer():
    """(numba's threading layer in this process, who chose it: :data:`CHOSEN_BY`); starts
    numba's threads if they were not running."""
    guard()
    return threading_layer(), CHOSEN_BY


def snapshot():
    """(seconds of ``time.monotonic``, idle CPU seconds of the machine summed over its CPUs,
    CPU seconds of this process); the idle time None where ``/proc/uptime`` cannot be read."""
    now, own = monotonic(), process_time()
    try:
        fd = os.open("/proc/uptime", os.O_RDONLY)
        try:
            idle = float(os.read(fd, 64).split()[1])
        finally:
            os.close(fd)
    except (OSError, ValueError, IndexError):
        idle = None
    return now, idle, own


def cores_free_between(before, after, cpus):
    """Cores the other processes left free between two :func:`snapshot` readings, rounded to
    the nearest whole core and at least 1: ``cpus`` less the CPU seconds per second that were
    neither idle nor this process's. ``cpus`` where either reading has no idle time or the
    window is empty.

    Examples
    --------
    >>> cores_free_between((0.0, 10.0, 1.0), (1.0, 11.0, 1.1), 2)   # another process: 0.9 cores
    1
    >>> cores_free_between((0.0, 10.0, 1.0), (1.0, 11.0, 2.0), 2)   # this process: 1 core
    2
    """
    (t0, idle0, own0), (t1, idle1, own1) = before, after
    if idle0 is None or idle1 is None or t1 <= t0:
        return cpus
    window = t1 - t0
    others = cpus - (idle1 - idle0) / window - (own1 - own0) / window
    return max(1, min(cpus, round(cpus - others)))


#: the last reading and its verdict; until a window has passed since the import, one thread: a
#: launch of 20-32k rows on two threads of a loaded machine ran at 0.02x the rate of one
#: (twice here, load 3-4), on one thread of a quiet machine at 0.5x
_last = [snapshot(), 1]


def free_cores():
    """Cores other processes left free over the last :data:`WINDOW` seconds or more (at least
    1; the module docstring says how it is read): read afresh when the last reading is at least
    :data:`WINDOW` old, else that reading's verdict. The first window starts when this module
    is imported (a command loads or compiles its kernel in that time); a launch closer to that
    than :data:`WINDOW` takes one thread."""
    last, verdict = _last
    if monotonic() - last[0] >= WINDOW:
        now = snapshot()
        verdict = cores_free_between(last, now, os.cpu_count() or 1)
        _last[:] = now, verdict
    return verdict


def launch_choice(rows):
    """How a kernel runs ``rows`` rows: ``{"parallel": bool, "threads": int, "chunk": int}``.
    Below :data:`PARALLEL_ROWS` on the calling thread alone (``"parallel"`` false: no worker is
    woken, no reading taken); from there on as many of numba's threads as :func:`free_cores`
    finds free, in dynamic chunks of :data:`CHUNK` blocks, and on one thread when other
    processes hold every core but this one. Every launch runs the one compiled variant of a
    kernel, on that many threads (:mod:`brdfviz.kernels.brdf`)."""
    if rows < PARALLEL_ROWS:
        return {"parallel": False, "threads": 1, "chunk": 0}
    threads = min(get_num_threads(), free_cores())
    return {"parallel": True, "threads": threads, "chunk": CHUNK if threads > 1 else 0}


@contextmanager
def launched(launch):
    """Within: the parallel kernels of this thread run as ``launch`` of :func:`launch_choice`
    says (its thread count and chunk size), alone in the process where the layer needs it
    (:func:`guard`); both are restored after. Every parallel pass that takes its threads
    from :func:`launch_choice` runs inside this."""
    with guard():
        before = get_num_threads()
        set_num_threads(launch["threads"])     # numba's thread count is per calling thread
        chunk = set_parallel_chunksize(launch["chunk"])   # (cheaper than numba's context manager)
        try:
            yield
        finally:
            set_parallel_chunksize(chunk)
            set_num_threads(before)
