"""Start-up, first runs and compile budget: what a user waits for before the first answer.

    python benchmarks/bench_startup.py [--quick] [--only PART[,PART]] [--repeat R]
                                       [--cold-repeat R] [--commands WORD[,WORD]]
                                       [--clone demo,test] [--json FILE]

Parts (all by default, in this order):

- ``imports``: ``python -X importtime -c "import M"`` for brdfviz, the command line
  (``brdfviz_cli.main``), numba, colour-science, pyvista and matplotlib (its pyplot), each in
  a fresh process: the median cumulative import time and the modules that cost most.
- ``commands``: the wall time of each command as a user runs it (a fresh process from start
  to exit, output to /dev/null): ``python -c pass`` and ``brdfviz --help`` (the peers;
  also the imports of numpy, as numpy starts and with the one OpenBLAS thread of ``eval``,
  its floor, and of pyvista's plotting, the floor of a 3D picture), one
  pair with ``eval``, the default ``sphere``, a 3D ``lobe`` PNG and the default ``raster``.
  *Warm*: the median of ``repeat`` runs after one untimed run, with numba's cache filled;
  *cold*: ``cold-repeat`` runs each with a fresh, empty ``NUMBA_CACHE_DIR``. The commands
  are timed in turns, so a change of load hits them alike. ``--commands eval,numpy`` times
  only the commands whose names hold one of the words, with the two peers (a short run for one
  row: ``--quick --only commands --commands eval,numpy``). With ``--only commands`` and not
  ``--quick``, also: which kernels the cold runs compile and how long each takes.
- ``crossover``: the numpy references against the numba kernels, per call, against the number
  of direction pairs N: warm (kernel loaded, median of repeated calls) and with numba's
  start-up counted (a fresh process that imports numba and loads the kernel from the cache,
  as a command's single call does). The cold crossover is the N from which one call in a
  fresh process is faster with numba; the budget ``brdfviz.brdf.base.NUMPY_BELOW`` of
  ``backend="auto"`` (numpy rows per process before it moves to numba, numba at once when
  numba is already imported) is chosen well below it: the table shows what the budget costs
  in numpy time against numba's start-up.
- ``compile``: ``brdfviz demo`` with an empty numba cache and then with the cache it filled,
  each in a fresh process that records numba's compile events, as does every Python process
  it starts (a ``sitecustomize`` on their path: the stability study's worker compiles the
  float32 variants of every model): the demo's parts run one after another in that process,
  not in one spawned process per core. The number of compiled variants (signatures of the
  dispatchers after the demo, over the processes), compile time per kernel, cache hits, the
  variants compiled in more than one process, and both wall times. Only with ``--only
  compile`` under ``--quick`` (the cold demo compiles for minutes).
- ``peers``: the issue's rows that have a peer, each measured in this process in turns with
  it: GGX f_r in float32 on 10^6 pairs (the target row of ``bench_eval.py``) against Mitsuba 3
  llvm ``roughconductor``, on the machine as found and with one more core busy, ours also on
  one thread; the
  per-pixel raster frame at 1024² for 2k, 20k and 200k triangles (``bench_raster.py``'s mesh,
  camera and material) under one directional, point or spot light against VTK/llvmpipe; the
  analytic sphere at 512² (``bench_sphere.py``'s three-light scene) against Mitsuba 3 llvm's
  ``direct`` integrator at 1 spp. The workloads and the timing in turns are those scripts'
  own functions, imported.
- ``rows``: the issue's table from the parts run: the figures measured before (at 00416d0),
  now and the goal.

``--clone demo,test`` also clones this repository (its committed HEAD) into a temporary
directory and times ``make demo`` and/or ``make test`` there as on a fresh machine: a new
``.venv``, pip from the local wheel cache, numba's cache beside the fresh sources. This takes
minutes and is not part of the default run.

Children run with the environment of this process, except that ``PYTHONDONTWRITEBYTECODE`` is
removed (a user's Python writes ``.pyc`` files; without them every start-up recompiles the
sources) and ``NUMBA_CACHE_DIR`` is set as described. Each figure is a median; the machine is
shared, so read them against the peers measured in the same run, and the load average, printed
before and after each part.
"""

import argparse
import contextlib
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from _common import in_turn_ms

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BIN = os.path.dirname(sys.executable)
BRDFVIZ = os.path.join(BIN, "brdfviz")
PARTS = ("imports", "commands", "crossover", "compile", "peers", "rows")

#: name -> (arguments after the executable, whether it is a brdfviz command); {out} is a file
#: name in a temporary directory
COMMANDS = {
    "python -c pass": ([sys.executable, "-c", "pass"], False),
    "brdfviz --help": (["--help"], True),
    "python -c 'import numpy'": ([sys.executable, "-c", "import numpy"], False),
    # eval starts OpenBLAS with one thread (brdfviz_cli.eval.EvalCommand): its floor
    "python -c 'import numpy', 1 BLAS thread": (
        [sys.executable, "-c", "import os; os.environ['OPENBLAS_NUM_THREADS'] = '1'; "
                               "import numpy"], False),
    "python -c 'import pyvista.plotting'": ([sys.executable, "-c", "import pyvista.plotting"],
                                            False),
    "eval (one pair)": (["eval", "cook-torrance", "-p", "alpha=0.3", "-p", "fresnel=schlick",
                         "-p", "f0=0.9", "--wi", "30,0", "--wo", "30,180"], True),
    "sphere --out s.png": (["sphere", "--out", "{out}/s.png"], True),
    "lobe 3D PNG": (["lobe", "phong-normalized", "-p", "n=40", "--theta-i", "45", "--out",
                     "{out}/lobe.png"], True),
    "raster --out r.png": (["raster", "--out", "{out}/r.png"], True),
}
COLD = ("eval (one pair)", "sphere --out s.png", "lobe 3D PNG", "raster --out r.png")
LIGHT_KINDS = ("directional", "point", "spot")    # the raster peer rows, one per light type
IMPORTS = ("brdfviz", "brdfviz_cli.main", "numba", "colour", "pyvista", "matplotlib.pyplot")

#: the issue's table at 00416d0 on this machine: row -> (before, goal)
BEFORE = {
    "make demo (fresh clone)": ("6 min 10 s (~1.5 min pip, ~4 min numba, 89 variants)",
                                "<= 3 min"),
    "make test (fresh clone)": ("5 min 50 s", "< 5 min 50 s"),
    "first run, empty cache: raster / sphere / eval": ("47.6 / 20.2 / 7.6 s", "each <= 10 s"),
    "compiling everything the demo uses": ("~4 min", "<= 60 s"),
    "warm eval / brdfviz --help": ("1.3 s, 7.8x", "<= 2x"),
    "warm sphere --out s.png": ("2.9 s", "<= 1.0 s"),
    "warm lobe 3D PNG": ("2.8 s", "<= 1.5 s"),
}


# -- helpers --------------------------------------------------------------------------------
def child_env(cache_dir=None, **extra):
    """This process's environment for a child: bytecode written, numba's cache at
    ``cache_dir`` (None: numba's default, beside the sources)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.pop("NUMBA_CACHE_DIR", None)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    env.update(extra)
    return env


def load():
    return os.getloadavg()[0]


def say_load(when):
    la = os.getloadavg()
    print(f"  load average {when}: {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}", flush=True)
    return la[0]


def argv_of(name, out):
    args, is_brdfviz = COMMANDS[name]
    args = [a.replace("{out}", out) for a in args]
    return [BRDFVIZ, *args] if is_brdfviz else args


def wall(argv, env, cwd=None, check=True):
    """Seconds from start to exit of a child (stdout and stderr to /dev/null)."""
    t = time.perf_counter()
    p = subprocess.run(argv, env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True)
    dt = time.perf_counter() - t
    if check and p.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({p.returncode}): {p.stderr[-2000:]}")
    return dt


def med(xs):
    return statistics.median(xs) if xs else float("nan")


def fmt_s(x):
    return f"{x:.2f} s" if x < 60 else f"{int(x // 60)} min {x % 60:.0f} s"


def table(header, rows):
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = "  ".join("-" * w for w in widths)
    out = ["  ".join(str(c).ljust(w) for c, w in zip(header, widths)), line]
    out += ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)) for r in rows]
    return "\n".join("  " + x.rstrip() for x in out)


# -- imports --------------------------------------------------------------------------------
def import_times(module, env):
    """(cumulative seconds, [(self seconds, name), ...] largest first) of importing
    ``module`` in a fresh process, from ``-X importtime``."""
    p = subprocess.run([sys.executable, "-X", "importtime", "-c", f"import {module}"], env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, check=True)
    total, selfs = 0.0, []
    for line in p.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|(\s*)(\S+)", line)
        if not m:
            continue
        self_us, cum_us, name = int(m[1]), int(m[2]), m[4]
        selfs.append((self_us / 1e6, name))
        if name == module and len(m[3]) == 1:
            total = cum_us / 1e6
    return total, sorted(selfs, reverse=True)[:4]


def part_imports(args, env, result, tmp):
    print("\n## imports (python -X importtime, fresh processes; median cumulative time)")
    say_load("before")
    for module in IMPORTS:
        import_times(module, env)                        # writes bytecode, warms the disk
    runs = {m: [] for m in IMPORTS}
    for _ in range(args.repeat):
        for m in IMPORTS:
            runs[m].append(import_times(m, env))
    rows, out = [], {}
    for m in IMPORTS:
        totals = [r[0] for r in runs[m]]
        mid = sorted(runs[m], key=lambda r: r[0])[len(runs[m]) // 2]
        top = ", ".join(f"{n} {1e3 * s:.0f}" for s, n in mid[1][:3])
        rows.append((m, f"{1e3 * med(totals):.0f} ms", top))
        out[m] = {"median_s": med(totals), "runs_s": totals,
                  "largest_self_ms": [(n, 1e3 * s) for s, n in mid[1]]}
    print(table(("module", "import", "largest own times (ms)"), rows))
    say_load("after")
    result["imports"] = out


# -- commands -------------------------------------------------------------------------------
PEERS = ("python -c pass", "brdfviz --help")


def chosen_commands(words):
    """The names of :data:`COMMANDS` to time: all, or the peers and those whose name holds
    one of ``words``."""
    if not words:
        return tuple(COMMANDS)
    return tuple(n for n in COMMANDS if n in PEERS or any(w in n for w in words))


def part_commands(args, env, result, tmp):
    print("\n## commands (fresh processes, start to exit)")
    la0 = say_load("before")
    warm_cache = os.path.join(tmp, "numba-warm")
    out = os.path.join(tmp, "out")
    os.makedirs(out, exist_ok=True)
    wenv = child_env(warm_cache)
    names = chosen_commands(args.commands)
    for name in names:                             # fills the warm cache, writes bytecode
        wall(argv_of(name, out), wenv)
    warm = {n: [] for n in names}
    for _ in range(args.repeat):
        for n in names:
            warm[n].append(wall(argv_of(n, out), wenv))
    cold = {n: [] for n in COLD if n in names}
    for k in range(args.cold_repeat):
        for n in cold:
            d = tempfile.mkdtemp(prefix="numba-cold-", dir=tmp)
            cold[n].append(wall(argv_of(n, out), child_env(d)))
            shutil.rmtree(d, ignore_errors=True)
    la1 = say_load("after")
    help_s, pass_s = med(warm["brdfviz --help"]), med(warm["python -c pass"])
    rows = []
    for n in names:
        w = med(warm[n])
        c = f"{med(cold[n]):.2f} s" if n in cold else ""
        rows.append((n, f"{w:.3f} s", f"{w / help_s:.2f}", f"{w / pass_s:.2f}", c))
    print(table(("command", "warm", "/ --help", "/ python", "cold (empty cache)"), rows))
    result["commands"] = {"warm_s": warm, "cold_s": cold, "load": [la0, la1],
                          "warm_median_s": {n: med(v) for n, v in warm.items()},
                          "cold_median_s": {n: med(v) for n, v in cold.items()}}
    if not args.quick and args.only and "commands" in args.only:
        print("\n  what the cold runs compile (one more cold run each, with compile events "
              "recorded, so these are not timings of the command):")
        result["commands"]["compiled"] = {}
        for n in cold:
            d = tempfile.mkdtemp(prefix="numba-cold-", dir=tmp)
            stats = compile_stats(argv_of(n, out)[1:], child_env(d), tmp)
            shutil.rmtree(d, ignore_errors=True)
            result["commands"]["compiled"][n] = stats
            print(f"  {n}: {stats['variants']} variants compiled in {stats['compile_s']:.1f} s "
                  f"(of {stats['wall_s']:.1f} s)")
            for k in stats["kernels"][:6]:
                print(f"      {k['seconds']:6.2f} s  {k['variants']} x {k['name']}")


# -- crossover ------------------------------------------------------------------------------
_FIRST_CALL = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
from brdfviz.brdf import make_brdf
from brdfviz.bench.precision import MODELS
label = sys.argv[1]
name, params = [(m[1], m[2]) for m in MODELS if m[0] == label][0]
m = make_brdf(name, **params)
wi = np.array([[0.0, 0.6, 0.8]]); wo = np.array([[0.0, -0.6, 0.8]])
t1 = time.perf_counter(); m.f(wi, wo, backend="numpy")
t2 = time.perf_counter(); m.f(wi, wo, backend="numba")
t3 = time.perf_counter()
print(json.dumps({"numpy_first": t2 - t1, "numba_first": t3 - t2, "brdfviz": t1 - t0,
                  "numba_loaded": "numba" in sys.modules}))
"""


def part_crossover(args, env, result, tmp):
    import numpy as np
    sys.path.insert(0, ROOT)
    from brdfviz.bench.precision import MODELS, directions
    from brdfviz.brdf import make_brdf
    from brdfviz.brdf.base import NUMPY_BELOW

    print("\n## crossover: numpy reference against numba kernel, one call of N pairs (float64)")
    la0 = say_load("before")
    models = MODELS[:10] if not args.quick else [MODELS[i] for i in (0, 2, 5, 6, 8)]
    top = 21 if not args.quick else 20
    ns = [1 << k for k in range(0, top + 1, 2)]
    rng = np.random.default_rng(0)
    pairs = {n: (directions(n, rng), directions(n, rng)) for n in ns}
    cache = os.path.join(tmp, "numba-warm")
    rows, out = [], {}
    for label, name, params in models:
        m = make_brdf(name, **params)
        per = {"numpy": {}, "numba": {}}
        for n in ns:
            wi, wo = pairs[n]
            reps = max(3, min(50, int(3e5 / n)))
            for backend in ("numpy", "numba"):
                m.f(wi, wo, backend=backend)
            ts = {"numpy": [], "numba": []}
            for _ in range(reps):                   # in turns: load changes hit both alike
                for backend in ("numpy", "numba"):
                    t = time.perf_counter()
                    m.f(wi, wo, backend=backend)
                    ts[backend].append(time.perf_counter() - t)
            for backend in ts:
                per[backend][n] = med(ts[backend])
        firsts = []
        for k in range(1 + max(1, args.cold_repeat)):   # the first fills the cache
            p = subprocess.run([sys.executable, "-c", _FIRST_CALL, label],
                               env=child_env(cache), capture_output=True, text=True,
                               check=True, cwd=ROOT)
            if k:
                firsts.append(json.loads(p.stdout.strip().splitlines()[-1]))
        once = med([f["numba_first"] for f in firsts]) - per["numba"][1]
        once_np = max(0.0, med([f["numpy_first"] for f in firsts]) - per["numpy"][1])
        warm_x = next((n for n in ns if per["numba"][n] <= per["numpy"][n]), None)
        cold_x = crossing(ns, [per["numpy"][n] + once_np for n in ns],
                          [per["numba"][n] + once for n in ns])
        out[label] = {"numpy_s": per["numpy"], "numba_s": per["numba"], "numba_start_s": once,
                      "warm_crossover": warm_x, "cold_crossover": cold_x}
        rows.append((label, f"{1e6 * per['numpy'][1]:.0f} / {1e6 * per['numba'][1]:.0f}",
                     f"{1e9 * per['numpy'][ns[-1]] / ns[-1]:.0f} / "
                     f"{1e9 * per['numba'][ns[-1]] / ns[-1]:.0f}",
                     f"{once:.2f} s", "1" if warm_x == 1 else str(warm_x),
                     "never" if cold_x is None else f"{cold_x:,.0f}"))
    la1 = say_load("after")
    print(table(("model", "N=1 µs numpy/numba", f"ns/pair N={ns[-1]:,}", "numba start",
                 "warm crossover", "cold crossover"), rows))
    colds = [v["cold_crossover"] for v in out.values() if v["cold_crossover"] is not None]
    budget = [NUMPY_BELOW * v["numpy_s"][ns[-1]] / ns[-1] for v in out.values()]
    starts = [v["numba_start_s"] for v in out.values()]
    print(f"  median cold crossover {med(colds):,.0f} pairs "
          f"({len(out) - len(colds)} of {len(out)} models beyond {ns[-1]:,}); "
          f"brdfviz.brdf.base.NUMPY_BELOW = {NUMPY_BELOW:,} rows, "
          f"{min(budget):.2f}-{max(budget):.2f} s of numpy work against a numba start of "
          f"{min(starts):.2f}-{max(starts):.2f} s")
    print("  warm crossover: the first N at which the loaded kernel is as fast as numpy; "
          "numba start: a fresh process's first numba call (import, cache load) less a warm "
          "call")
    result["crossover"] = {"models": out, "median_cold": med(colds), "NUMPY_BELOW": NUMPY_BELOW,
                           "load": [la0, la1]}


def crossing(ns, a, b):
    """The N (interpolated in log-log) at which a, rising faster, first reaches b; None when it
    does not on the grid."""
    import math
    for k, n in enumerate(ns):
        if a[k] >= b[k]:
            if k == 0:
                return float(n)
            # log(a/b) is linear in log N between the grid points
            d0, d1 = math.log(a[k - 1] / b[k - 1]), math.log(a[k] / b[k])
            t = d0 / (d0 - d1) if d0 != d1 else 1.0
            return math.exp(math.log(ns[k - 1]) + t * (math.log(n) - math.log(ns[k - 1])))
    return None


# -- compile budget -------------------------------------------------------------------------
#: sitecustomize.py of the recording runs: every Python process started with it on its path
#: (the command and the processes it spawns, such as the stability study's worker and the
#: parallel demo's) records numba's compile events and, at exit, writes them and its
#: dispatchers' signatures to a file of its own in BENCH_STARTUP_OUT
_SITE = r"""
import atexit, gc, importlib.abc, importlib.machinery, json, os, sys, time
stack, spans = [], []
def listen():
    from numba.core import event
    class Listener(event.Listener):
        def on_start(self, ev):
            stack.append((ev.data["dispatcher"], time.perf_counter(), [0.0]))
        def on_end(self, ev):
            d, t0, inner = stack.pop()
            dt = time.perf_counter() - t0
            spans.append((d, dt, dt - inner[0]))
            if stack:
                stack[-1][2][0] += dt
    event.register("numba:compile", Listener())
class AfterNumba(importlib.abc.MetaPathFinder):
    # registers the listener right after the command imports numba (if it does), so that the
    # command runs as it would: backend="auto" reads whether numba is imported
    def find_spec(self, name, path, target=None):
        if name != "numba":
            return None
        sys.meta_path.remove(self)
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        run = spec.loader.exec_module
        def exec_module(module):
            run(module)
            listen()
        spec.loader.exec_module = exec_module
        return spec
def name(d):
    f = d.py_func
    label = f"{f.__module__}.{f.__qualname__}"
    cells = [c.cell_contents for c in (f.__closure__ or ())]
    simple = [c for c in cells if isinstance(c, (bool, int, float, str))]
    funcs = [getattr(c, "__name__", "") for c in cells if callable(c)]
    return label + (f"[{','.join(map(str, funcs + simple))}]" if cells else "")
def dump():
    kernels, sigs = {}, {}
    if "numba" in sys.modules:
        from numba.core.dispatcher import Dispatcher
        for d, dt, own in spans:
            k = kernels.setdefault(name(d), {"seconds": 0.0, "own_seconds": 0.0, "events": 0})
            k["seconds"] += dt; k["own_seconds"] += own; k["events"] += 1
        for d in gc.get_objects():
            if isinstance(d, Dispatcher) and d.signatures:
                st = d.stats
                sigs[name(d)] = {"signatures": [str(s) for s in d.signatures],
                                 "cache_hits": sum(st.cache_hits.values()),
                                 "cache_misses": sum(st.cache_misses.values()),
                                 "missed": [str(s) for s, c in st.cache_misses.items() if c]}
    path = os.path.join(os.environ["BENCH_STARTUP_OUT"], f"stats-{os.getpid()}.json")
    json.dump({"kernels": kernels, "dispatchers": sigs, "wall_s": time.perf_counter() - T0,
               "main": os.environ.get("BENCH_STARTUP_MAIN") == str(os.getpid())},
              open(path, "w"))
if os.environ.get("BENCH_STARTUP_OUT"):
    T0 = time.perf_counter()
    sys.meta_path.insert(0, AfterNumba())
    atexit.register(dump)
"""
#: the recorded command, with _SITE on the path
_RECORD = r"""
import os, sys
os.environ["BENCH_STARTUP_MAIN"] = str(os.getpid())
if os.environ.get("BENCH_STARTUP_ONE_PROCESS"):
    # the demo's parts in this process, one after another (a part's own worker processes,
    # such as the stability study's, still record through _SITE)
    import brdfviz.demo
    brdfviz.demo.default_jobs = lambda: 1
from brdfviz_cli.main import cli
sys.argv = ["brdfviz", *sys.argv[1:]]
cli.main(sys.argv[1:], prog_name="brdfviz", standalone_mode=False)
"""


def compile_stats(cli_args, env, tmp):
    """Compile events and dispatcher signatures of one brdfviz run (in a fresh process) and of
    the Python processes it starts, summed over the processes: a variant's seconds are those
    of every process that compiled it, and ``twice`` lists the variants (dispatcher and
    signature) compiled, a cache miss, in more than one process."""
    out = tempfile.mkdtemp(prefix="compile-stats-", dir=tmp)
    site = os.path.join(out, "site")
    os.mkdir(site)
    with open(os.path.join(site, "sitecustomize.py"), "w") as fh:
        fh.write(_SITE)
    path = os.pathsep.join(p for p in (site, env.get("PYTHONPATH")) if p)
    env = dict(env, BENCH_STARTUP_OUT=out, PYTHONPATH=path)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", _RECORD, *cli_args], env=env, check=True,
                   stdout=subprocess.DEVNULL, cwd=tmp)
    wall_s = time.perf_counter() - t
    runs = []
    for f in sorted(os.listdir(out)):
        if f.startswith("stats-"):
            with open(os.path.join(out, f)) as fh:
                runs.append(json.load(fh))
    seconds, disp = {}, {}
    for raw in runs:
        for k, v in raw["kernels"].items():
            s = seconds.setdefault(k, {"seconds": 0.0, "inclusive_s": 0.0})
            s["seconds"] += v["own_seconds"]
            s["inclusive_s"] += v["seconds"]
        for k, v in raw["dispatchers"].items():
            d = disp.setdefault(k, {"signatures": set(), "cache_hits": 0, "cache_misses": 0,
                                    "missed": {}})
            d["signatures"].update(v["signatures"])
            d["cache_hits"] += v["cache_hits"]
            d["cache_misses"] += v["cache_misses"]
            for sig in v["missed"]:
                d["missed"][sig] = d["missed"].get(sig, 0) + 1
    kernels = []
    for k, v in seconds.items():
        d = disp.get(k, {"signatures": (), "cache_hits": 0, "cache_misses": 0})
        kernels.append({"name": k, **v, "variants": len(d["signatures"]),
                        "cache_hits": d["cache_hits"], "cache_misses": d["cache_misses"]})
    kernels.sort(key=lambda k: -k["seconds"])
    misses = sum(d["cache_misses"] for d in disp.values())
    variants = sum(len(d["signatures"]) for d in disp.values())
    return {"wall_s": wall_s, "processes": len(runs), "variants": variants,
            "dispatchers": len(disp), "compile_s": sum(k["seconds"] for k in kernels),
            "cache_hits": sum(d["cache_hits"] for d in disp.values()),
            "cache_misses": misses,
            "twice": sorted(f"{k}{sig}" for k, d in disp.items()
                            for sig, n in d["missed"].items() if n > 1),
            "kernels": kernels}


def part_compile(args, env, result, tmp):
    print("\n## compile budget: brdfviz demo, empty numba cache, then the cache it filled")
    la0 = say_load("before")
    cache = tempfile.mkdtemp(prefix="numba-demo-", dir=tmp)
    one = {"BENCH_STARTUP_ONE_PROCESS": "1"}    # its parts one after another (see _RECORD)
    cold = compile_stats(["demo", "--out", os.path.join(tmp, "demo-cold")],
                         child_env(cache, **one), tmp)
    warm = compile_stats(["demo", "--out", os.path.join(tmp, "demo-warm")],
                         child_env(cache, **one), tmp)
    plain = wall([BRDFVIZ, "demo", "--out", os.path.join(tmp, "demo-plain")], child_env(cache))
    la1 = say_load("after")
    print(f"  cold: {fmt_s(cold['wall_s'])}, {cold['variants']} compiled variants in "
          f"{cold['dispatchers']} dispatchers, {cold['compile_s']:.0f} s compiling "
          f"({cold['cache_misses']} cache misses) in {cold['processes']} processes")
    if cold["twice"]:
        print(f"  compiled in more than one process: {', '.join(cold['twice'])}")
    print(f"  warm: {fmt_s(warm['wall_s'])} with compile events recorded, {fmt_s(plain)} "
          f"without; {warm['compile_s']:.1f} s loading {warm['cache_hits']} variants from "
          f"the cache, {warm['cache_misses']} misses")
    rows = [(f"{k['seconds']:.2f}", str(k["variants"]), k["name"]) for k in cold["kernels"]]
    print(table(("compile s", "variants", "kernel"), rows))
    result["compile"] = {"cold": cold, "warm": warm, "warm_plain_s": plain, "load": [la0, la1]}


# -- fresh clones ---------------------------------------------------------------------------
def part_clone(targets, result, tmp):
    print("\n## fresh clone: make " + " / make ".join(targets))
    out = {}
    for target in targets:
        la0 = say_load("before")
        d = os.path.join(tmp, f"clone-{target}")
        subprocess.run(["git", "clone", "-q", ROOT, d], check=True)
        env = child_env(None)
        env.pop("VIRTUAL_ENV", None)
        env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                      if not p.startswith(BIN))
        t = time.perf_counter()
        p = subprocess.run(["make", target], cwd=d, env=env, capture_output=True, text=True)
        total = time.perf_counter() - t
        la1 = say_load("after")
        pip = _stamp_time(d, ".venv/.created", ".venv/.installed-test" if target == "test"
                          else ".venv/.installed")
        tail = p.stdout.strip().splitlines()[-1:] if p.stdout.strip() else []
        out[target] = {"seconds": total, "returncode": p.returncode, "set_up_s": pip,
                       "last_line": tail[0] if tail else "", "load": [la0, la1]}
        print(f"  make {target}: {fmt_s(total)} (exit {p.returncode}); of it .venv and pip "
              f"{fmt_s(pip) if pip else '?'}; {tail[0] if tail else ''}")
        shutil.rmtree(d, ignore_errors=True)
    result["clone"] = out


def _stamp_time(d, first, last):
    try:
        a = os.path.getmtime(os.path.join(d, first))
        b = os.path.getmtime(os.path.join(d, last))
        venv = os.path.getctime(os.path.join(d, ".venv"))
        return b - min(a, venv)
    except OSError:
        return None


# -- the table: the peer rows --------------------------------------------------------
# The rows measured against a peer in this process, with the other benchmarks' own functions:
# the workload of bench_eval (its models, brdfviz.bench.precision's directions), the mesh,
# camera, material and VTK set-up of bench_raster, the three-light scene of bench_sphere, and
# in_turn_ms, which times functions in turns (a change of load hits all).

def _benchmarks():
    if HERE not in sys.path:
        sys.path.insert(0, HERE)
    if ROOT not in sys.path:
        sys.path.insert(1, ROOT)
    import bench_eval
    import bench_raster
    import bench_sphere
    return bench_eval, bench_raster, bench_sphere


def _mitsuba(variant="llvm_ad_rgb"):
    """(mitsuba, drjit) with ``variant`` set, or None when that variant does not load here."""
    try:
        import drjit as dr
        import mitsuba as mi
        mi.set_variant(variant)
    except (ImportError, AttributeError, RuntimeError) as e:
        print(f"  Mitsuba 3 {variant} unavailable: {e}")
        return None
    return mi, dr


class _BusyCore:
    """A child process spinning on one core while the block runs (the issue's busy rows)."""

    def __enter__(self):
        self.p = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        time.sleep(0.5)
        return self

    def __exit__(self, *exc):
        self.p.kill()
        self.p.wait()


def _with_threads(n, fn):
    """``fn`` run with ``n`` numba threads (restored afterwards)."""
    import numba

    def run():
        before = numba.get_num_threads()
        numba.set_num_threads(n)
        try:
            return fn()
        finally:
            numba.set_num_threads(before)
    return run


def rows_ggx(n, frames):
    """bench_eval's target row (Cook-Torrance GGX, Schlick, float32, ``n`` pairs) against
    Mitsuba 3 llvm ``roughconductor`` GGX of the same α on the same pairs: evaluations per
    second, on the machine as found (``load`` says how busy) and with one more core kept busy;
    ours with the default threads and with one."""
    import numpy as np
    bench_eval, bench_raster, _ = _benchmarks()
    from brdfviz import make_brdf
    from brdfviz.bench.precision import directions
    label, dtype = bench_eval.TARGET[:2]
    _, name, params = next(m for m in bench_eval.models() if m[0] == label)
    model = make_brdf(name, **params)
    rng = np.random.default_rng(12345)
    wi, wo = (np.ascontiguousarray(directions(n, rng), dtype=dtype) for _ in range(2))
    fns = {"ours": lambda: model.f(wi, wo), "ours, 1 thread": _with_threads(1, lambda: model.f(wi, wo))}
    peer = bench_eval.mitsuba_eval(wi, wo)     # roughconductor GGX, alpha 0.3, gold's eta, k
    if peer is not None:
        fns["Mitsuba 3 llvm"] = peer
    out = {}
    for load_name, busy in (("as found", False), ("other core busy", True)):
        with _BusyCore() if busy else contextlib.nullcontext():
            la = load()
            ms = in_turn_ms(list(fns.values()), frames)
        out[load_name] = {"load": la, **{k: n / (t / 1e3) for k, t in zip(fns, ms)}}
    return {"label": f"{label} {dtype}", "n": n, "alpha": params["alpha"], **out}


def rows_raster(size, triangles, frames):
    """Per-pixel raster frames of bench_raster's scene (mesh, camera, material, lights) with
    one directional, point or spot light, each timed in turn with VTK/llvmpipe drawing the
    same mesh under the same light (VTK's frame time depends on the light type): ms per
    frame, ours and VTK's, for each light type."""
    import numpy as np
    _, bench_raster, _ = _benchmarks()
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    from brdfviz.raster.mesh import uv_sphere, uv_sphere_segments
    out = []
    for count in triangles:
        mesh = uv_sphere(uv_sphere_segments(count))
        row = {"triangles": len(mesh.faces), "load": load()}
        for kind in LIGHT_KINDS:
            rs, _, _ = bench_raster.ours(mesh, size, kind)
            frame_v, _, _, row["gl"], close = bench_raster.vtk(mesh, size, 2, kind)
            row[f"{kind}_ms"], row[f"{kind}_vtk_ms"] = in_turn_ms(
                [lambda rs=rs: rs.render("phong"), frame_v], frames)
            close()
        out.append(row)
    return {"size": size, "rows": out, "np": np.__version__}


def rows_sphere(size, frames):
    """bench_sphere's three-light Cook-Torrance sphere against Mitsuba 3 llvm's ``direct``
    integrator at 1 spp (one emitter sample per light) on the same scene as
    :func:`brdfviz.export.mitsuba_scene_xml` writes it; Mitsuba has no ambient term, only the
    linear spot falloff and no Schlick Fresnel, so its scene drops the ambient light, its spot
    is linear and its Fresnel the nearest conductor's (``approximate=True``): the same work
    per pixel, slightly different values."""
    import dataclasses
    _, bench_raster, bench_sphere = _benchmarks()
    from brdfviz.export import mitsuba_scene_xml
    from brdfviz.lights import Spot
    from brdfviz.sphere import render_sphere
    scene = bench_sphere.three_light_scene(size)
    fns = {"ours": lambda: render_sphere(scene)}
    m = _mitsuba()
    if m is not None:
        mi, dr = m
        lights = tuple(lt.replace(falloff="linear") if isinstance(lt, Spot) else lt
                       for lt in scene.lights)
        peer_scene = dataclasses.replace(scene, ambient=None, lights=lights)
        ms = mi.load_string(mitsuba_scene_xml(peer_scene, spp=1, approximate=True))

        def peer():
            image = mi.render(ms, spp=1)
            dr.eval(image)
            dr.sync_thread()
        fns["Mitsuba 3 llvm direct, 1 spp"] = peer
    la = load()
    times = in_turn_ms(list(fns.values()), frames, pause=bench_sphere.PAUSE)
    return {"size": size, "load": la, **{f"{k} ms": t for k, t in zip(fns, times)}}


def part_peers(args, env, result, tmp):
    print("\n## the peer rows (this process, timed in turns with the peer)")
    la0 = say_load("before")
    n, frames = (10 ** 5, 5) if args.quick else (10 ** 6, 15)
    ggx = rows_ggx(n, frames)
    rows = []
    for name in ("as found", "other core busy"):
        r = ggx[name]
        peer = r.get("Mitsuba 3 llvm")
        rows.append((ggx["label"], name, f"{r['load']:.2f}", f"{r['ours'] / 1e6:.0f} M/s",
                     f"{r['ours, 1 thread'] / 1e6:.0f} M/s",
                     f"{peer / 1e6:.0f} M/s" if peer else "-",
                     f"{r['ours'] / peer:.2f}x" if peer else "-"))
    print(f"  f_r of {n:,} pairs, median of {frames}:")
    print(table(("model", "machine", "load", "ours", "ours 1 thread", "Mitsuba 3 llvm",
                 "ours / Mitsuba"), rows))
    size = 256 if args.quick else 1024
    ras = rows_raster(size, (2000,) if args.quick else (2000, 20000, 200000), frames)
    rows = [(str(r["triangles"]), f"{r['load']:.2f}",
             *(f"{r[k + '_ms']:.1f} / {r[k + '_vtk_ms']:.1f} ({r[k + '_ms'] / r[k + '_vtk_ms']:.2f}x)"
               for k in LIGHT_KINDS)) for r in ras["rows"]]
    print(f"  per-pixel raster {size}², ms per frame (ours / VTK), median of {frames}; "
          f"VTK: {ras['rows'][0]['gl']}")
    print(table(("triangles", "load", *(f"{k}: ours / VTK" for k in LIGHT_KINDS)), rows))
    sph = rows_sphere(256 if args.quick else 512, frames)
    ours = sph["ours ms"]
    peer = sph.get("Mitsuba 3 llvm direct, 1 spp ms")
    print(f"  analytic sphere {sph['size']}², Cook-Torrance, three lights (+ ambient for ours): "
          f"ours {ours:.1f} ms, Mitsuba 3 llvm direct 1 spp "
          + (f"{peer:.1f} ms: {ours / peer:.2f}x" if peer else "unavailable")
          + f" (load {sph['load']:.2f})")
    say_load("after")
    result["peers"] = {"ggx": ggx, "raster": ras, "sphere": sph}


# -- the table ----------------------------------------------------------------------
def part_rows(result):
    print("\n## the issue's table: before (00416d0) / now (this run) / goal")
    rows = []
    cmd = result.get("commands")
    comp = result.get("compile")
    clone = result.get("clone", {})
    peers = result.get("peers")
    for target in ("demo", "test"):
        key = f"make {target} (fresh clone)"
        c = clone.get(target)
        now = (f"{fmt_s(c['seconds'])} (set-up {fmt_s(c['set_up_s'])})" if c and c["set_up_s"]
               else fmt_s(c["seconds"]) if c else "run with --clone demo,test")
        if target == "demo" and comp:
            now += f"; {comp['cold']['variants']} variants"
        rows.append((key, *BEFORE[key][:1], now, BEFORE[key][1]))
    if cmd:
        c, w = cmd["cold_median_s"], cmd["warm_median_s"]
    if cmd and all(n in c for n in COLD):
        rows.append(("first run, empty cache: raster / sphere / eval",
                     BEFORE["first run, empty cache: raster / sphere / eval"][0],
                     f"{c['raster --out r.png']:.1f} / {c['sphere --out s.png']:.1f} / "
                     f"{c['eval (one pair)']:.1f} s (lobe {c['lobe 3D PNG']:.1f} s)",
                     "each <= 10 s"))
    if comp:
        rows.append(("compiling everything the demo uses",
                     BEFORE["compiling everything the demo uses"][0],
                     f"{comp['cold']['compile_s']:.0f} s of a {fmt_s(comp['cold']['wall_s'])} "
                     f"cold demo (warm {fmt_s(comp['warm_plain_s'])}); "
                     f"{comp['cold']['variants']} variants", "<= 60 s"))
    if cmd:
        h, p = w["brdfviz --help"], w["python -c pass"]
        if "eval (one pair)" in w:
            e = w["eval (one pair)"]
            rows.append(("warm eval / brdfviz --help", "1.3 s, 7.8x",
                         f"{e:.2f} s, {e / h:.2f}x (--help {h:.2f} s, python {p:.2f} s)",
                         "<= 2x"))
        for key, name, goal in (("warm sphere --out s.png", "sphere --out s.png", 1.0),
                                ("warm lobe 3D PNG", "lobe 3D PNG", 1.5)):
            if name in w:
                rows.append((key, BEFORE[key][0], f"{w[name]:.2f} s ({w[name] / h:.1f}x "
                                                  f"--help, {w[name] / p:.1f}x python)",
                             f"<= {goal} s"))
    if peers:
        g = peers["ggx"]
        for name, before, goal in (("as found", "quiet: 287 M/s vs 453 M/s (0.63x)", ">= 1.0x"),
                                   ("other core busy", "43-62 M/s (1 thread 139), Mitsuba 439",
                                    ">= 0.8x, never below 1 thread")):
            r = g[name]
            peer = r.get("Mitsuba 3 llvm")
            rows.append((f"GGX f_r float32 {g['n']:.0e} pairs vs Mitsuba 3 llvm, {name}", before,
                         f"{r['ours'] / 1e6:.0f} M/s (1 thread {r['ours, 1 thread'] / 1e6:.0f})"
                         + (f" vs {peer / 1e6:.0f} M/s ({r['ours'] / peer:.2f}x)" if peer else ""),
                         goal))
        for r in peers["raster"]["rows"]:
            rows.append((f"per-pixel raster {peers['raster']['size']}², {r['triangles']} tri., "
                         f"point light vs VTK", "79.8 vs 44 ms (1.81x) at 19.6k",
                         f"{r['point_ms']:.1f} vs {r['point_vtk_ms']:.1f} ms "
                         f"({r['point_ms'] / r['point_vtk_ms']:.2f}x; directional "
                         f"{r['directional_ms'] / r['directional_vtk_ms']:.2f}x, spot "
                         f"{r['spot_ms'] / r['spot_vtk_ms']:.2f}x)", "<= 0.5x"))
        s = peers["sphere"]
        peer = s.get("Mitsuba 3 llvm direct, 1 spp ms")
        rows.append((f"analytic sphere {s['size']}² vs Mitsuba 3 direct 1 spp", "86 vs 20 ms (4.6x)",
                     f"{s['ours ms']:.1f}" + (f" vs {peer:.1f} ms ({s['ours ms'] / peer:.2f}x)"
                                              if peer else " ms"), "<= 1.0x"))
    else:
        rows.append(("GGX / raster / sphere against their peers", "see the issue",
                     "run with --only ...,peers", "see the issue"))
    print(table(("row", "before", "now", "goal"), rows))
    result["rows"] = rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="fewer repeats and models, no cold demo (a few minutes)")
    ap.add_argument("--only", help=f"comma-separated parts of: {', '.join(PARTS)}")
    ap.add_argument("--repeat", type=int, help="warm runs per command (default 7, quick 3)")
    ap.add_argument("--cold-repeat", type=int,
                    help="runs with an empty numba cache per command (default 2, quick 1)")
    ap.add_argument("--commands", metavar="WORD[,WORD]",
                    help="time only the commands whose names hold one of the words (and the "
                         "peers python -c pass and brdfviz --help), e.g. eval,numpy")
    ap.add_argument("--clone", default="", help="also time make demo and/or make test in a "
                    "fresh clone: demo, test or demo,test")
    ap.add_argument("--json", metavar="FILE", help="also write every figure as JSON")
    args = ap.parse_args()
    args.only = tuple(p for p in (args.only or "").split(",") if p) or None
    for p in args.only or ():
        if p not in PARTS:
            ap.error(f"--only {p}: not one of {', '.join(PARTS)}")
    args.commands = tuple(w for w in (args.commands or "").split(",") if w)
    for w in args.commands:
        if not [n for n in chosen_commands((w,)) if n not in PEERS]:
            ap.error(f"--commands {w}: no command's name holds it; names: {', '.join(COMMANDS)}")
    args.repeat = args.repeat or (3 if args.quick else 7)
    args.cold_repeat = args.cold_repeat or (1 if args.quick else 2)
    clone = tuple(t for t in args.clone.split(",") if t)
    for t in clone:
        if t not in ("demo", "test"):
            ap.error(f"--clone {t}: give demo, test or demo,test")
    parts = args.only or PARTS
    if args.quick and not args.only:
        parts = tuple(p for p in parts if p != "compile")
    env = child_env()
    result = {"load_before": os.getloadavg(), "quick": args.quick, "repeat": args.repeat,
              "cold_repeat": args.cold_repeat, "python": sys.version.split()[0]}
    print(f"bench_startup: {'quick' if args.quick else 'full'} run, {args.repeat} warm and "
          f"{args.cold_repeat} cold runs; load average {os.getloadavg()[0]:.2f}; "
          f"{os.cpu_count()} cores")
    if "PYTHONDONTWRITEBYTECODE" in os.environ:
        print("  (PYTHONDONTWRITEBYTECODE is set here; the children run without it, as a "
              "user's Python does)")
    with tempfile.TemporaryDirectory(prefix="bench-startup-") as tmp:
        if "commands" not in parts and "crossover" in parts:     # the crossover needs a cache
            os.makedirs(os.path.join(tmp, "out"), exist_ok=True)
            wall(argv_of("eval (one pair)", os.path.join(tmp, "out")),
                 child_env(os.path.join(tmp, "numba-warm")))
        for part, fn in (("imports", part_imports), ("commands", part_commands),
                         ("crossover", part_crossover), ("compile", part_compile),
                         ("peers", part_peers)):
            if part in parts:
                fn(args, env, result, tmp)
        if clone:
            part_clone(clone, result, tmp)
        if "rows" in parts:
            part_rows(result)
    result["load_after"] = os.getloadavg()
    print(f"\nload average before {result['load_before'][0]:.2f}, after "
          f"{result['load_after'][0]:.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=1, default=str)


if __name__ == "__main__":
    main()
