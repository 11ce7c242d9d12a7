"""Helpers shared by the benchmark scripts (each run as ``python benchmarks/bench_*.py``,
which puts this folder first on ``sys.path``)."""

import time

import numpy as np


def call_times(fn, repeat, warmup=1):
    """Wall-clock seconds of each of ``repeat`` calls of ``fn()``, after ``warmup`` untimed
    calls (numba compilation, caches)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def in_turn_ms(fns, repeat, pause=0.0, clock=time.perf_counter):
    """Median ms per call of each function, called in turn (so a change in the machine's load
    hits all alike) after two warm-up rounds, each timed call ``pause`` seconds after the one
    before: numba's and Dr.Jit's (Mitsuba 3's) worker threads spin for a while after a call,
    and back to back the call after Mitsuba's sphere took 23-26 ms for a frame that takes
    14-16 ms after a pause (load 1.25). ``clock`` may be ``time.process_time`` (CPU time of
    the whole process, VTK's llvmpipe threads included: on a busy machine it leaves out the
    waits for a core, which round wall times up to the scheduler's time slices; meaningful
    with one thread on each side)."""
    for _ in range(2):
        for fn in fns:
            fn()
    times = [[] for _ in fns]
    for _ in range(repeat):
        for fn, t in zip(fns, times):
            if pause:
                time.sleep(pause)
            t0 = clock()
            fn()
            t.append(clock() - t0)
    return [1e3 * float(np.median(t)) for t in times]
