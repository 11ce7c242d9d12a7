"""GGX float32 on a quiet and on a busy machine: the library's launch choice against forced
launches and Mitsuba 3, in the same process and the same turns.

    python benchmarks/bench_busy.py [--n 1000000] [--repeat 15] [--conditions quiet,busy]
                                    [--no-peer] [--json out.json]

The issue's busy row (issue #13 item 3: at least 0.8x Mitsuba under the same load, never below
one thread). Per condition, in a fresh process (``busy``: with a ``while 1: pass`` process this
script starts and ends, which holds a core as another user's job does), the rows of
:data:`benchmarks.bench_eval.PEER`'s Cook-Torrance GGX (Schlick) in float32 on ``n`` pairs are
timed in turns, :data:`benchmarks.bench_eval.PAUSE` apart (medians, after a warm-up call):

- ``1 thread`` and ``1 thread, again``: ``model.f`` with the launch forced to one thread (two
  rows, before and after the library's: their ratio is the noise of the measurement);
- ``library``: ``model.f`` as a user calls it (the launch of :func:`brdfviz.kernels.cores.
  launch_choice`, which reads the free cores);
- ``all threads``: the launch forced to every numba thread in the library's dynamic chunks;
- Mitsuba 3's roughconductor GGX in ``llvm_ad_rgb`` on the same pairs (``bench_eval.mitsuba_eval``).

It prints the rates, the library's against one thread and against Mitsuba, the thread counts
the library took over its calls and the load average before and after. Run it under the
benchmark lock of a shared machine.
"""

import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def measure(n, repeat, peer):
    """{row: evaluations per second} and the library's thread counts ({threads: calls})."""
    import numpy as np
    import bench_eval
    from numba import get_num_threads
    from brdfviz import make_brdf
    from brdfviz.bench.precision import directions
    from brdfviz.bench.timing import interleaved_times
    from brdfviz.kernels import brdf as kb
    rng = np.random.default_rng(12345)
    wi, wo = (directions(n, rng).astype(np.float32) for _ in range(2))
    model = make_brdf("cook-torrance", **bench_eval.PEER[0][1])
    choose, picks = kb.launch_choice, {}

    def call(launch=None):
        def fn():
            def chosen(rows):
                if launch is not None:
                    return launch
                out = choose(rows)
                picks[out["threads"]] = picks.get(out["threads"], 0) + 1
                return out
            kb.launch_choice = chosen      # what kernels.brdf.evaluate calls
            try:
                return model.f(wi, wo, backend="numba")
            finally:
                kb.launch_choice = choose
        return fn
    top = get_num_threads()
    one = {"parallel": True, "threads": 1, "chunk": 0}
    # the library between the two forced one-thread rows: a row's place in the turn (after
    # Mitsuba's, or after the all-threads row) is then on both sides of it
    fns = {"1 thread": call(one), "library": call(), "1 thread, again": call(one),
           "all threads": call({"parallel": True, "threads": top,
                                "chunk": kb.CHUNK if top > 1 else 0})}
    mitsuba = bench_eval.mitsuba_eval(wi, wo) if peer else None
    if mitsuba is not None:
        fns["mitsuba 3 llvm"] = mitsuba
    times, _ = interleaved_times(fns, repeat=repeat, pause=bench_eval.PAUSE)
    return {k: n / t for k, t in times.items()}, picks


def child(args):
    """One condition in this process; prints a JSON line."""
    sys.path.insert(0, HERE)
    busy = (subprocess.Popen([sys.executable, "-c", "while 1: pass"])
            if args.condition == "busy" else None)
    try:
        if busy is not None:
            time.sleep(0.3)            # the loop holds its core
        load = os.getloadavg()[0]
        rates, picks = measure(args.n, args.repeat, not args.no_peer)
        from brdfviz.kernels.cores import layer
        print(json.dumps({"condition": args.condition, "rates": rates, "picks": picks,
                          "load": [load, os.getloadavg()[0]], "layer": layer()}))
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=1_000_000, help="direction pairs (default 1e6)")
    parser.add_argument("--repeat", type=int, default=15, help="timed turns (default 15)")
    parser.add_argument("--conditions", default="quiet,busy", help="quiet, busy or both")
    parser.add_argument("--no-peer", action="store_true", help="without Mitsuba 3")
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    parser.add_argument("--condition", help=argparse.SUPPRESS)      # the child's
    args = parser.parse_args(argv)
    if args.condition:
        return child(args)
    results = []
    for condition in args.conditions.split(","):
        if condition not in ("quiet", "busy"):
            parser.error(f"unknown condition {condition!r}")
        cmd = [sys.executable, os.path.abspath(__file__), "--condition", condition,
               "--n", str(args.n), "--repeat", str(args.repeat)] + ["--no-peer"] * args.no_peer
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=900, check=True)
        res = json.loads(p.stdout.strip().splitlines()[-1])
        results.append(res)
        r = res["rates"]
        print(f"{condition}: load average {res['load'][0]:.2f} before, {res['load'][1]:.2f} "
              f"after; numba's {res['layer'][0]} layer (chosen by {res['layer'][1]}); the "
              f"library took {res['picks']} (threads: calls)")
        for key, rate in r.items():
            mitsuba = r.get("mitsuba 3 llvm")
            versus = f" {rate / mitsuba:6.2f}x Mitsuba" if mitsuba else ""
            print(f"  {key:16} {rate:10.3e} ev/s {rate / r['1 thread']:6.2f}x one thread"
                  f"{versus}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)
    return results


if __name__ == "__main__":
    main()
