"""Study ``threads``: numba's threads on a quiet and on a busy machine, and the crossover of
the numpy references and the numba kernels against the number of pairs per call.

Threads: Cook-Torrance GGX (Schlick) f_r in float32 on ``n`` direction pairs, the issue's
throughput case, with each threading layer numba has here (``workqueue``, the library's,
``omp``, also with GNU OpenMP's passive wait, and ``tbb`` when the ``tbb`` package is
installed; the report names the layer of the process that ran the study), on one thread
and on all threads, with numba's static schedule (chunk size 0) and with dynamic chunks of a
few of the kernels' blocks (``numba.set_parallel_chunksize``), and the library's own choice
(:func:`brdfviz.kernels.cores.launch_choice`: the thread count and chunk size it takes, and how
often it took each thread count over its calls). Each
layer runs in a fresh process (numba picks its layer once per process), first on the quiet machine and
then with a busy loop (a ``python -c "while 1: pass"`` process this study starts and ends) on
one core, so one core is taken as on a shared machine. The figure is evaluations per second
(median of repeated calls after a warm-up call, the settings timed in turns, :data:`PAUSE`
apart: numba's workers spin a while after a call, and a launch that follows at once finds
them on the cores and reuses the library's last reading of the free cores, which a
program that calls now and then does not); the busy rows are read against the one-thread
row of the same layer measured beside them. The kernel now runs its bands on threads of ours
(:func:`brdfviz.kernels.brdf.in_bands`), not in a parallel region of numba's, so the layers
and the chunk sizes differ by the noise only; the rows still compare one thread, all threads
and the library's choice, quiet and busy.

Crossover: per call of N pairs (float64, the library's default dtype), the numpy reference and
the loaded numba kernel, warm (median of repeated calls), for a few models; the warm crossover
is the first N from which numba is no slower. ``benchmarks/bench_startup.py --only crossover``
adds the cold side (numba's start-up in a fresh process).
"""

import json
import os
import subprocess
import sys
import time

import numpy as np

from .timing import interleaved_times

TITLE = "numba threads on a quiet and a busy machine; numpy against numba per call"
SETTINGS = {
    "quick": {"n": 1 << 18, "repeat": 3, "chunks": (0, 4), "busy": True,
              "crossover_models": ("lambert", "cook-torrance ggx schlick"),
              "crossover_top": 16},
    "full": {"n": 1_000_000, "repeat": 7, "chunks": (0, 1, 4, 16), "busy": True,
             "crossover_models": ("lambert", "phong", "cook-torrance ggx schlick",
                                  "cook-torrance beckmann schlick", "ward"),
             "crossover_top": 20},
}
GGX = dict(distribution="ggx", alpha=0.3, fresnel="schlick", f0=(0.9, 0.6, 0.3))
BUSY = "while 1: pass"
#: seconds of sleep before each timed call (as ``benchmarks/bench_eval.py``'s peer rows)
PAUSE = 0.05

#: the child's script: argv = layer, n, repeat, chunks (comma-separated), the model's
#: parameters (JSON), pause; prints JSON rows
_CHILD = r"""
import json, sys
import numba
numba.config.THREADING_LAYER = sys.argv[1]
import numpy as np
from brdfviz import make_brdf
from brdfviz.bench.precision import directions
from brdfviz.bench.timing import interleaved_times
from brdfviz.kernels import brdf as kb
n, repeat, pause = int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[6])
chunks = [int(c) for c in sys.argv[4].split(",")]
m = make_brdf("cook-torrance", **json.loads(sys.argv[5]))
rng = np.random.default_rng(7)
wi, wo = (directions(n, rng).astype(np.float32) for _ in range(2))
out = np.empty((n, 3), np.float32)
_, (model, choice, form, colours, scalars) = m._kernel(wi.dtype)
kernel = kb.kernel_of(model, True, choice, form)
top = numba.config.NUMBA_NUM_THREADS
def run(threads, chunk):
    def call():
        numba.set_num_threads(threads)
        with numba.parallel_chunksize(chunk):
            kernel(wi, wo, False, out, colours, scalars)
    return call
fns = {}
fns["1 thread"] = run(1, 0)
for chunk in chunks if top > 1 else ():
    fns[f"{top} threads, chunk {chunk}"] = run(top, chunk)
numba.set_num_threads(top)
picks, choose = {}, kb.launch_choice
def counted(rows):          # the thread counts the library takes, call by call
    launch = choose(rows)
    picks[launch["threads"]] = picks.get(launch["threads"], 0) + 1
    return launch
kb.launch_choice = counted
fns["library"] = lambda: m._numba(wi, wo, False, out)
times, _ = interleaved_times(fns, repeat=repeat, pause=pause)
print(json.dumps({"layer": numba.threading_layer(), "threads": top,
                  "rates": {k: n / t for k, t in times.items()},
                  "library": {**choose(n), "picks": picks}}))
"""


def layers():
    """(label, layer, environment) of the threading layers to measure: workqueue, the one the
    library runs (:data:`brdfviz.kernels.cores.LAYER`), omp (numba's default here: GNU
    OpenMP's default wait, threads spin a while, then sleep), omp with
    ``OMP_WAIT_POLICY=PASSIVE`` (threads sleep at once, a wake-up per launch), and tbb if its
    package imports. The child sets numba's layer before it imports brdfviz, which then keeps
    it (a user's choice wins)."""
    from ..kernels.cores import LAYER
    out = [(f"{LAYER} (the library's)", LAYER, {}),
           ("omp", "omp", {}),
           ("omp, passive wait", "omp", {"OMP_WAIT_POLICY": "PASSIVE"})]
    try:
        import tbb  # noqa: F401
        out.append(("tbb", "tbb", {}))
    except ImportError:
        pass
    return out


def steps(settings):
    return len(layers()) * (2 if settings["busy"] else 1) + len(settings["crossover_models"])


def _child(layer, env, settings):
    p = subprocess.run([sys.executable, "-c", _CHILD, layer, str(settings["n"]),
                        str(settings["repeat"]), ",".join(map(str, settings["chunks"])),
                        json.dumps(GGX), str(PAUSE)], capture_output=True, text=True,
                       timeout=900,
                       env={**os.environ, **env})
    if p.returncode != 0:
        return {"error": p.stderr.strip().splitlines()[-1:]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def thread_rows(settings, tick):
    """One row per (layer, condition, setting): evaluations per second."""
    rows = []
    for condition in ("quiet", "busy") if settings["busy"] else ("quiet",):
        busy = (subprocess.Popen([sys.executable, "-c", BUSY]) if condition == "busy"
                else None)
        try:
            for label, layer, env in layers():
                load = os.getloadavg()[0]
                res = _child(layer, env, settings)
                tick(f"{label}, {condition}")
                if "error" in res or res["layer"] != layer:
                    note = " ".join(res.get("error", [f"numba took {res.get('layer')}"]))
                    rows.append({"layer": label, "condition": condition, "setting": "-",
                                 "rate": None, "note": note, "load": load})
                    continue
                one = res["rates"]["1 thread"]
                for key, rate in res["rates"].items():
                    rows.append({"layer": label, "condition": condition, "setting": key,
                                 "rate": rate, "vs_one_thread": rate / one, "load": load,
                                 "library": res["library"] if key == "library" else None})
        finally:
            if busy is not None:
                busy.kill()
                busy.wait()
    return rows


def crossover_rows(settings, tick):
    """Per model: seconds per call of numpy and numba against N, and the warm crossover."""
    from ..brdf import make_brdf
    from .precision import MODELS, directions
    rng = np.random.default_rng(0)
    ns = [1 << k for k in range(0, settings["crossover_top"] + 1, 2)]
    pairs = {n: (directions(n, rng), directions(n, rng)) for n in ns}
    rows = []
    for label, name, params in MODELS:
        if label not in settings["crossover_models"]:
            continue
        m = make_brdf(name, **params)
        per = {}
        for n in ns:
            wi, wo = pairs[n]
            fns = {b: (lambda b=b: m.f(wi, wo, backend=b)) for b in ("numpy", "numba")}
            per[n], _ = interleaved_times(fns, repeat=settings["repeat"])
        cross = next((n for n in ns if per[n]["numba"] <= per[n]["numpy"]), None)
        rows.append({"model": label, "n": ns, "numpy_s": [per[n]["numpy"] for n in ns],
                     "numba_s": [per[n]["numba"] for n in ns], "warm_crossover": cross})
        tick(label)
    return rows


def run(settings, tick):
    t0 = time.perf_counter()
    threads = thread_rows(settings, tick)
    cross = crossover_rows(settings, tick)
    layer, chosen_by = cores_layer()
    return {"title": TITLE, "kind": "threads", "description": __doc__.split("\n\n", 1)[1],
            "threads": threads, "crossover": cross, "layer": layer, "chosen_by": chosen_by,
            "verdict": verdict(threads), "wall_s": time.perf_counter() - t0}


def cores_layer():
    """(numba's layer in this process, who chose it), :func:`brdfviz.kernels.cores.layer`."""
    from ..kernels.cores import layer
    return layer()


def verdict(rows):
    """Whether the library's choice, in the library's layer, stays at or above the one-thread
    rate in every condition measured (within 10 %, the timing noise of a shared machine)."""
    label = layers()[0][0]
    mine = [r for r in rows if r["setting"] == "library" and r["rate"] and r["layer"] == label]
    if not mine:
        return "no measurement"
    worst = min(mine, key=lambda r: r["vs_one_thread"])
    ok = worst["vs_one_thread"] >= 0.9
    return (f"library {'never' if ok else 'IS'} slower than one thread "
            f"(worst {worst['vs_one_thread']:.2f}x, {worst['layer']} {worst['condition']})")
