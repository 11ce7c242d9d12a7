"""Wall-clock timing for the studies: the median of repeated calls after a warm-up call.

The first call is not timed (numba compiles or loads its cache, colour-science and scipy
build their tables). A call shorter than ``min_seconds`` is repeated in a loop and the loop's
time divided, as :mod:`timeit` does, so that short operations are not dominated by the
clock's resolution. The median, not the mean, is reported: on a shared machine a few calls
are slowed by other processes and the median ignores them.

Examples
--------
>>> t, value = median_time(lambda: sum(range(1000)), repeat=3)
>>> value, t > 0
(499500, True)
"""

import time

import numpy as np

__all__ = ["median_time", "interleaved_times", "machine"]


def median_time(fn, repeat=5, min_seconds=2e-3):
    """(median seconds per call of ``fn()``, the result of the warm-up call).

    Parameters
    ----------
    fn : callable
        Called with no arguments.
    repeat : int, optional
        Timed samples (at least 1).
    min_seconds : float, optional
        A sample loops over ``fn`` until it lasts at least this long.
    """
    loops, out = _loops(fn, min_seconds)
    samples = []
    for _ in range(max(1, int(repeat))):
        t0 = time.perf_counter()
        for _ in range(loops):
            fn()
        samples.append((time.perf_counter() - t0) / loops)
    return float(np.median(samples)), out


def _loops(fn, min_seconds):
    """(calls per sample so that a sample lasts >= min_seconds, the result of the first)."""
    t0 = time.perf_counter()
    out = fn()
    first = time.perf_counter() - t0
    if first >= min_seconds:
        return 1, out
    t0 = time.perf_counter()
    fn()
    once = max(time.perf_counter() - t0, 1e-9)
    return max(1, int(np.ceil(min_seconds / once))), out


def interleaved_times(fns, repeat=5, min_seconds=2e-3, pause=0.0):
    """Median seconds per call of each of ``fns`` ({key: callable}), measured in rounds.

    Each callable is called once untimed (the warm-up), then ``repeat`` rounds time every
    callable once in turn, so that a change of the machine's load during the measurement
    slows every setting alike instead of the ones measured at that moment. ``pause`` seconds
    of sleep come before each timed turn: the worker threads of numba and of Dr.Jit (Mitsuba 3)
    spin for a while after a parallel call and take the cores from the next one.

    Returns
    -------
    (dict, dict)
        {key: median seconds per call}, {key: the result of the warm-up call}.

    Examples
    --------
    >>> t, out = interleaved_times({"a": lambda: 1, "b": lambda: 2}, repeat=3)
    >>> sorted(t), out
    (['a', 'b'], {'a': 1, 'b': 2})
    """
    loops, outs = {}, {}
    for key, fn in fns.items():
        loops[key], outs[key] = _loops(fn, min_seconds)
    samples = {key: [] for key in fns}
    for _ in range(max(1, int(repeat))):
        for key, fn in fns.items():
            if pause:
                time.sleep(pause)
            t0 = time.perf_counter()
            for _ in range(loops[key]):
                fn()
            samples[key].append((time.perf_counter() - t0) / loops[key])
    return {key: float(np.median(v)) for key, v in samples.items()}, outs


def machine():
    """What the timings ran on: CPU, core count, numba threads, versions, load average."""
    import os
    import platform
    import sys
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(line.split(":", 1)[1].strip() for line in fh
                       if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    info = {"cpu": cpu, "cpus": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "platform": sys.platform,
            "load_average": [round(x, 2) for x in os.getloadavg()]}
    try:
        import numba
        from ..kernels import cores     # it chooses numba's layer before the threads start
        info["numba"] = numba.__version__
        info["numba_layer"] = "{} (chosen by {})".format(*cores.layer())
        info["numba_threads"] = numba.get_num_threads()
    except ImportError:                                     # pragma: no cover
        pass
    return info
