"""Evaluations of f_r per second: the numpy references against the numba kernels.

    python benchmarks/bench_eval.py [--n 1000000] [--repeat 5] [--json out.json]
                                    [--threads T] [--asm] [--peer-only]

For each model, ``model.f`` on n random direction pairs (upper hemisphere) in float64 and
float32, with ``backend="numpy"`` and with the default numba backend: the median of ``repeat``
timed calls after one warm-up call (so compilation is not timed), and the float32 relative
error against float64. The models, directions, timing and error measure are those of
``brdfviz bench --only precision`` (:mod:`brdfviz.bench.precision`); this script adds the
numpy-against-numba ratio, the issue's throughput target, the GGX peer (Mitsuba 3's
roughconductor in its ``llvm_ad_rgb`` variant on the same float32 pairs, timed in turns with
brdfviz's Cook-Torrance GGX, see :data:`PEER`) and, with ``--asm``, the SIMD
registers of the compiled kernels (every kernel is compiled afresh in a temporary numba cache
for that, which takes a few minutes). ``--peer-only`` runs the GGX peer alone (a short run).
Timings on a shared machine depend on its load; the load average is printed before and after.
"""

import argparse
import json
import os
import re
import sys
import tempfile
from collections import Counter

import numpy as np

TARGET = ("cook-torrance ggx schlick", "float32", 2.5e8, 10.0)  # evaluations/s, times numpy
#: the GGX peer: Mitsuba 3's roughconductor (GGX, α = 0.3, a conductor's Fresnel term) in its
#: llvm_ad_rgb variant, against brdfviz's Cook-Torrance GGX with the same α and Fresnel term
#: and with Schlick's (the TARGET row); the goal is at least Mitsuba's rate (issue #13 item 5)
#: seconds between two timed turns of the peer rows (worker threads of the call before spin)
PAUSE = 0.05
GOLD = dict(eta=(0.2, 0.4, 1.4), k=(3.6, 2.4, 1.8))
PEER = (("cook-torrance ggx schlick", dict(distribution="ggx", alpha=0.3, fresnel="schlick",
                                           f0=(0.9, 0.6, 0.3))),
        ("cook-torrance ggx conductor", dict(distribution="ggx", alpha=0.3, fresnel="conductor",
                                             **GOLD)))


def models():
    """(label, registry name, parameters) of the ten models: those of ``brdfviz bench``'s
    precision study (:data:`brdfviz.bench.precision.MODELS`) without its two extreme ones."""
    from brdfviz.bench.precision import MODELS
    return MODELS[:10]


def float32_errors(model, wi, wo):
    """float32 f against float64 f: (on the same float32-rounded directions, which measures the
    kernel's arithmetic; on the unrounded directions, which adds the rounding of the inputs),
    by :func:`brdfviz.bench.precision.relative_error`."""
    from brdfviz.bench.precision import relative_error
    wi32, wo32 = wi.astype(np.float32), wo.astype(np.float32)
    f32 = model.f(wi32, wo32)
    same = model.f(wi32.astype(np.float64), wo32.astype(np.float64))
    return (relative_error(f32, same, np.float32),
            relative_error(f32, model.f(wi, wo), np.float32))


def mitsuba_eval(wi, wo):
    """A callable that evaluates Mitsuba 3's roughconductor GGX on the float32 pairs (JIT
    compiled by its first call): ``bsdf.eval`` (f_r cos θ toward the light, Mitsuba's wo) in the
    ``llvm_ad_rgb`` variant, its inputs already on Dr.Jit's side, each call traced, launched and
    waited for, as a renderer calls it. None when Mitsuba or its LLVM back end is missing."""
    try:
        import drjit as dr
        import mitsuba as mi
        mi.set_variant("llvm_ad_rgb")
    except (ImportError, AttributeError, ValueError):
        return None
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": "ggx", "alpha": 0.3,
                         "eta": {"type": "rgb", "value": list(GOLD["eta"])},
                         "k": {"type": "rgb", "value": list(GOLD["k"])}})
    vec = lambda w: mi.Vector3f(*(mi.Float(np.ascontiguousarray(w[:, j], np.float32))
                                  for j in range(3)))
    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.sh_frame = mi.Frame3f(mi.Normal3f(0, 0, 1))
    si.wi = vec(wo)              # Mitsuba's wi points to the viewer: brdfviz's wo
    light = vec(wi)
    dr.eval(si, light)
    ctx = mi.BSDFContext()

    def call():
        value = bsdf.eval(ctx, si, light)
        dr.eval(value)
        dr.sync_thread()
        return value
    return call


def peer_rates(wi64, wo64, repeat):
    """Evaluations per second of the GGX rows of :data:`PEER` (float32, numba) and of Mitsuba's
    roughconductor on the same pairs, timed in turns (:func:`brdfviz.bench.timing.
    interleaved_times`, :data:`PAUSE` apart); and the largest relative difference of brdfviz's conductor row from
    Mitsuba's value divided by cos θi."""
    from brdfviz import make_brdf
    from brdfviz.bench.timing import interleaved_times
    wi, wo = wi64.astype(np.float32), wo64.astype(np.float32)
    fns = {label: (lambda m=make_brdf("cook-torrance", **p): m.f(wi, wo, backend="numba"))
           for label, p in PEER}
    peer = mitsuba_eval(wi, wo)
    if peer is not None:
        fns["mitsuba 3 llvm roughconductor ggx"] = peer
    times, outs = interleaved_times(fns, repeat=repeat, pause=PAUSE)
    rates = {k: len(wi) / t for k, t in times.items()}
    diff = None
    if peer is not None:
        mine = outs["cook-torrance ggx conductor"].astype(np.float64)
        theirs = np.array(outs["mitsuba 3 llvm roughconductor ggx"], dtype=np.float64).T
        theirs = theirs / wi64[:, 2:3]
        big = np.abs(mine) > 1e-6 * np.abs(mine).max()
        diff = float(np.max(np.abs(theirs - mine)[big] / np.abs(mine[big])))
    return rates, diff


def simd_summary():
    """For every compiled kernel, its floating-point arithmetic instructions counted by kind:
    packed (ps/pd) by register width, and scalar (ss/sd)."""
    from numba.core.dispatcher import Dispatcher
    pattern = re.compile(r"^\s+v(?:add|sub|mul|div|sqrt|max|min)(ps|pd|ss|sd)\s+(.*)$", re.M)
    rows = []
    for name, mod in sorted(sys.modules.items()):
        if not name.startswith("brdfviz.kernels."):
            continue
        for table in vars(mod).values():
            if not isinstance(table, dict):
                continue
            for key, d in table.items():
                if not isinstance(d, Dispatcher):
                    continue
                for sig, asm in d.inspect_asm().items():
                    c = Counter()
                    for kind, operands in pattern.findall(asm):
                        width = "zmm" if "zmm" in operands else "ymm" if "ymm" in operands else "xmm"
                        c[f"{kind}-{width}" if kind in ("ps", "pd") else kind] += 1
                    dtype = next(t for t in sig if hasattr(t, "dtype")).dtype  # (lo, hi, wi, ...)
                    rows.append((name.split(".")[-1], key, str(dtype), dict(c)))
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=1_000_000, help="direction pairs (default 1e6)")
    parser.add_argument("--repeat", type=int, default=5, help="timed calls per case (default 5)")
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    parser.add_argument("--threads", type=int, help="numba threads (default: one per core)")
    parser.add_argument("--peer-only", action="store_true",
                        help="only the GGX rows against Mitsuba 3 (no table of models)")
    parser.add_argument("--asm", action="store_true",
                        help="compile afresh in a temporary numba cache and report SIMD use")
    args = parser.parse_args(argv)
    if args.asm:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="brdfviz-bench-")
    import numba
    from brdfviz.kernels.cores import layer     # chooses numba's layer before its threads start
    from brdfviz import make_brdf
    from brdfviz.bench.precision import directions, rate
    from brdfviz.bench.timing import machine
    cpu_name = machine()["cpu"]
    if args.threads:
        numba.set_num_threads(args.threads)

    rng = np.random.default_rng(12345)
    wi64, wo64 = directions(args.n, rng), directions(args.n, rng)
    load_before = os.getloadavg()
    print(f"n = {args.n}, median of {args.repeat}; numba {numba.__version__} with "
          f"{numba.get_num_threads()} threads, numpy {np.__version__}; {cpu_name}, "
          f"{os.cpu_count()} cpus; load average {load_before[0]:.2f}")
    head = (f"{'model':31} {'dtype':7} {'numpy ev/s':>10} {'numba ev/s':>10} {'numba/numpy':>11}"
            f" {'f32 error':>9} {'with input rounding':>19}")
    print(head)
    print("-" * len(head))
    results = []
    for label, name, params in () if args.peer_only else models():
        model = make_brdf(name, **params)
        for dtype in (np.float64, np.float32):
            wi, wo = wi64.astype(dtype), wo64.astype(dtype)
            r_np, r_nb = (rate(model, wi, wo, backend, args.repeat)
                          for backend in ("numpy", "numba"))
            err = float32_errors(model, wi64, wo64) if dtype is np.float32 else (None, None)
            results.append(dict(model=label, dtype=np.dtype(dtype).name, numpy=r_np, numba=r_nb,
                                ratio=r_nb / r_np, f32_error=err[0],
                                f32_error_input_rounding=err[1]))
            e = "" if err[0] is None else f" {err[0]:9.1e} {err[1]:19.1e}"
            print(f"{label:31} {np.dtype(dtype).name:7} {r_np:10.3e} {r_nb:10.3e} "
                  f"{r_nb / r_np:11.1f}{e}", flush=True)
    load_after = os.getloadavg()
    from brdfviz.kernels.brdf import launch_choice
    launch = launch_choice(args.n)
    rates, diff = peer_rates(wi64, wo64, args.repeat)
    load_peer = os.getloadavg()
    mitsuba = rates.get("mitsuba 3 llvm roughconductor ggx")
    print(f"\nGGX float32 against Mitsuba 3 (llvm_ad_rgb), the same {args.n} pairs, in turns; "
          f"load average {load_peer[0]:.2f}; brdfviz's launch before the run: {launch}:")
    for key, r in rates.items():
        versus = f" {r / mitsuba:6.2f}x Mitsuba" if mitsuba else ""
        print(f"  {key:36} {r:10.3e} ev/s{versus}")
    if diff is not None:
        print(f"  largest relative difference of the conductor row from Mitsuba / cos θi: "
              f"{diff:.1e}")
    label, dtype, target_rate, target_ratio = TARGET
    row = next((r for r in results if r["model"] == label and r["dtype"] == dtype), None)
    met = row is not None and row["numba"] >= target_rate and row["ratio"] >= target_ratio
    if row is not None:
        print(f"\ntarget, {label} in {dtype}: >= {target_rate:.2g} ev/s and >= "
              f"{target_ratio:g}x numpy; got {row['numba']:.3e} ev/s, {row['ratio']:.1f}x: "
              f"{'met' if met else 'NOT met'}")
    print(f"numba threading layer {'{} (chosen by {})'.format(*layer())}; load average "
          f"{load_before[0]:.2f} before, {load_after[0]:.2f} after (each busy cpu adds 1)")
    out = dict(n=args.n, repeat=args.repeat, threads=numba.get_num_threads(), cpu=cpu_name,
               numba=numba.__version__, numpy=np.__version__, load=[load_before, load_after],
               results=results, target_met=met, peer=rates, peer_difference=diff,
               peer_load=load_peer, peer_launch=launch, layer=layer())
    if args.asm:
        print("\nfloating-point instructions of the compiled kernels (packed ps/pd by register):")
        rows = simd_summary()
        for module, key, dtype, counts in rows:
            print(f"  {module:11} {str(key):28} {dtype:8} {counts}")
        out["simd"] = [dict(module=m, variant=str(k), dtype=d, counts=c) for m, k, d, c in rows]
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
