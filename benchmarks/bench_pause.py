"""Calls that follow a pause: the library's band threads (``brdfviz.kernels.brdf.in_bands``)
on one and on two threads, on a quiet machine and with a busy loop on one core.

    NUMBA_NUM_THREADS=2 python benchmarks/bench_pause.py [--size 1024] [--triangles 2000,20000]
        [--n 1000000] [--calls 25] [--pauses 0,0.05] [--conditions quiet,busy] [--json out.json]

A user who pauses between calls (an interactive session, a script that renders now and then)
meets threads that slept: the scheduler may wake a band thread on a core another thread holds,
and the call then runs on one core (``brdfviz.kernels.brdf._band_threads`` says what was seen
and why its threads are bound to a CPU each). Rows, each the median and 90th percentile of
``--calls`` calls, each call ``pause`` seconds after the one before:

- ``raster Nk``: ``RasterScene.render("phong")`` of ``benchmarks/bench_raster.py``'s sphere of
  N triangles under its point light, size² pixels (the fused kernel);
- ``ggx f32``: ``model.f`` of ``benchmarks/bench_busy.py``'s Cook-Torrance GGX (Schlick) on
  ``--n`` float32 pairs, the launch
  forced to every numba thread and to one (the peer of the same run: their ratio is the gain
  of the second thread).

``busy`` starts a ``while True: pass`` process for its rows and ends it after. No figure is
asserted anywhere; run it alone on a shared machine.
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np


def times_ms(fn, calls, pause):
    """(median, 90th percentile) ms of ``calls`` calls of ``fn``, ``pause`` s apart, after two
    untimed calls."""
    fn(), fn()
    out = []
    for _ in range(calls):
        if pause:
            time.sleep(pause)
        t0 = time.perf_counter()
        fn()
        out.append(1e3 * (time.perf_counter() - t0))
    return float(np.median(out)), float(np.percentile(out, 90))


def cases(args):
    """{row name: function} of every row."""
    import bench_eval
    import bench_raster as br
    from brdfviz import make_brdf
    from brdfviz.bench.precision import directions
    from brdfviz.kernels import brdf as kb
    from brdfviz.raster.mesh import uv_sphere, uv_sphere_segments
    out = {}
    for n in args.triangles:
        rs = br.ours(uv_sphere(uv_sphere_segments(n)), args.size, "point")[0]
        out[f"raster {n // 1000}k"] = lambda rs=rs: rs.render("phong")
    rng = np.random.default_rng(1)
    wi, wo = (directions(args.n, rng).astype(np.float32) for _ in range(2))
    model = make_brdf("cook-torrance", **bench_eval.PEER[0][1])     # bench_busy's model
    from numba import get_num_threads

    def ggx(threads):
        def fn():
            choose = kb.launch_choice
            kb.launch_choice = lambda rows: {"parallel": True, "threads": threads, "chunk": 0}
            try:
                model.f(wi, wo, backend="numba")
            finally:
                kb.launch_choice = choose
        return fn
    out[f"ggx f32, {get_num_threads()} threads"] = ggx(get_num_threads())
    out["ggx f32, 1 thread"] = ggx(1)
    return out


def parse_lists(ap, args):
    """(triangle counts, pauses) from the comma-separated options; ``ap.error`` (one line,
    exit 2) for a value that is not one, and for bad conditions, sizes and counts."""
    def numbers(option, text, kind, name, least):
        out = []
        for part in text.split(","):
            try:
                value = kind(part)
            except ValueError:
                value = None
            if value is None or not value >= least:
                ap.error(f"--{option}: {part!r} is not {name} >= {least:g}")
            out.append(value)
        return out
    for condition in args.conditions.split(","):
        if condition not in ("quiet", "busy"):
            ap.error(f"--conditions: {condition!r} is not quiet or busy")
    for option, value, least in (("size", args.size, 16), ("n", args.n, 1),
                                 ("calls", args.calls, 1)):
        if value < least:
            ap.error(f"--{option}: {value} is below {least}")
    return (numbers("triangles", args.triangles, int, "an integer", 1),
            numbers("pauses", args.pauses, float, "a number of seconds", 0))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--triangles", default="2000,20000")
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--calls", type=int, default=25)
    ap.add_argument("--pauses", default="0,0.05")
    ap.add_argument("--conditions", default="quiet,busy")
    ap.add_argument("--json")
    args = ap.parse_args()
    args.triangles, pauses = parse_lists(ap, args)
    conditions = args.conditions.split(",")
    fns = cases(args)
    rows = []
    for condition in conditions:
        hog = None
        if condition == "busy":
            hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
            time.sleep(0.5)
        try:
            for pause in pauses:
                for name, fn in fns.items():
                    med, p90 = times_ms(fn, args.calls, pause)
                    rows.append({"condition": condition, "pause_s": pause, "case": name,
                                 "median_ms": med, "p90_ms": p90})
        finally:
            if hog is not None:
                hog.kill()
                hog.wait()
    print(f"{'condition':9} {'pause s':>7}  {'case':24} {'median ms':>9} {'p90 ms':>7}")
    for r in rows:
        print(f"{r['condition']:9} {r['pause_s']:7.2f}  {r['case']:24} {r['median_ms']:9.2f} "
              f"{r['p90_ms']:7.2f}")
    for condition in conditions:
        for pause in pauses:
            got = {r["case"]: r["median_ms"] for r in rows
                   if r["condition"] == condition and r["pause_s"] == pause}
            one = got.pop("ggx f32, 1 thread")
            many = next(v for k, v in got.items() if k.startswith("ggx"))
            print(f"{condition}, pause {pause:g} s: ggx f32 on all threads at "
                  f"{one / many:.2f}x the one-thread rate")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rows": rows}, fh, indent=1)


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    main()
