"""Helpers shared by the benchmark scripts (each run as ``python benchmarks/bench_*.py``,
which puts this folder first on ``sys.path``)."""

import time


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
