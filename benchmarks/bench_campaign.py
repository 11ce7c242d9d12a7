"""Campaign throughput: tables per second serially and on 1 and 2 Dask workers, and the
per-task cost of scheduling.

    python benchmarks/bench_campaign.py [--repeat 3] [--merl-tasks 6] [--json out.json]

Cases (each a campaign run into a fresh directory; the median of ``repeat`` runs, the
executors interleaved so that they share the machine's load alike; numba compilation and the
LocalClusters' start are not timed: every executor runs a warm-up campaign first):

- ``merl``: GGX Cook-Torrance plastics with 2 % noise on the full MERL grid (1,458,000 bins,
  35 MB of float64 per table), no fit: generation and storage bound.
- ``fit``: the same materials on a regular 5° grid (23,328 samples) with a Cook-Torrance fit
  (1 start, 5,000 samples) of every table: compute bound.
- ``tiny``: 400 tasks of a 16-sample grid, no fit: what is left is the cost per task of the
  campaign machinery (store writes, bookkeeping) and, on Dask, of scheduling. Also a bare
  ``client.map`` of 2,000 no-op tasks: the scheduler's own round trip per task here.

Tables per second count tables measured, stored (and fitted); ``speed-up`` is against the
serial run of the same case in the same process; ``MB/s`` is the float64 table data produced
per second (before Zarr's compression). ``CPU ms/task`` is the CPU time of the driver process
(which also hosts the LocalCluster's scheduler) and the workers per task, ``driver ms`` the
driver's part, and ``idle t/s`` = min(workers / worker CPU per task, 1 / driver CPU per task):
the tables per second if every worker and the driver had a core to themselves, which is what
the wall-clock figures approach on an idle machine. The machine is shared: the load average
is printed before and after.
"""

import argparse
import json
import os
import statistics
import sys
import tempfile
import time

# the serial runs use one core, as each worker does (numba and OpenBLAS, before numpy loads)
for _name in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

from brdfviz.gonio.campaign import campaign_from_dict                   # noqa: E402
from brdfviz.gonio.campaign_run import run_campaign, start_local_cluster   # noqa: E402


def campaign(kind, tasks, seed=1):
    instrument = {"merl": {"grid": "merl", "noise": 0.02},
                  "fit": {"grid": "regular", "step_deg": 5, "noise": 0.02},
                  "tiny": {"grid": "regular", "step_deg": 45, "noise": 0.02}}[kind]
    fits = [{"model": "cook-torrance", "fixed": {"distribution": "ggx", "fresnel": "schlick"},
             "starts": 1, "samples": 5000}] if kind == "fit" else []
    realizations = 2 if tasks % 2 == 0 else 1
    return campaign_from_dict({
        "campaign": {"name": kind, "seed": seed, "realizations": realizations},
        "instrument": instrument,
        "sample": [{"model": "cook-torrance", "count": tasks // realizations,
                    "distribution": "ggx", "fresnel": "schlick",
                    "alpha": {"log_uniform": [0.05, 0.5]}, "f0": {"uniform": [0.03, 0.06]},
                    "reflectance": {"uniform": [0.1, 0.5]}}],
        "fits": fits, "output": {"chunk_bins": 1 << 17}}, f"{kind}.toml")


def cpu_seconds(client):
    """CPU seconds used so far by this process (driver and scheduler) and by the client's
    worker processes, as an array (driver, workers)."""
    import numpy as np
    own = time.process_time()
    return np.array([own, sum(client.run(time.process_time).values()) if client else 0.0])


def timed_run(c, client):
    """(wall seconds, CPU seconds of driver and workers) of one run into a fresh directory."""
    with tempfile.TemporaryDirectory(dir=os.environ.get("BENCH_TMP")) as out:
        cpu = cpu_seconds(client)
        t = time.perf_counter()
        summary = run_campaign(c, out, client=client)
        wall = time.perf_counter() - t
        cpu = cpu_seconds(client) - cpu
    assert summary["tasks_run"] == len(c.tasks())
    return wall, cpu


EXECUTORS = ("serial", "1 worker", "2 workers")


def noop(i):
    return i


def scheduler_round_trip(client, n=2000):
    client.gather(client.map(noop, range(200), pure=False))            # warm-up
    t = time.perf_counter()
    futures = client.map(noop, range(n), pure=False)
    client.gather(futures)
    return (time.perf_counter() - t) / n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--merl-tasks", type=int, default=6)
    ap.add_argument("--fit-tasks", type=int, default=12)
    ap.add_argument("--tiny-tasks", type=int, default=400)
    ap.add_argument("--json", metavar="OUT.json")
    args = ap.parse_args(argv)
    cases = {"merl": campaign("merl", args.merl_tasks), "fit": campaign("fit", args.fit_tasks),
             "tiny": campaign("tiny", args.tiny_tasks)}
    print(f"load average before: {os.getloadavg()[0]:.2f}; cores: {os.cpu_count()}")
    results = {}
    clients, clusters = {"serial": None}, []
    try:
        for executor in EXECUTORS[1:]:
            t = time.perf_counter()
            cluster, clients[executor] = start_local_cluster(int(executor[0]))
            clusters.append(cluster)
            results[(executor, "start")] = time.perf_counter() - t
        for executor, client in clients.items():        # warm-up: compile, import, cache
            for kind in cases:
                timed_run(campaign(kind, 2 if kind != "tiny" else 4, seed=0), client)
        walls = {}
        for _ in range(args.repeat):                     # interleaved: the load is shared alike
            for kind, c in cases.items():
                for executor, client in clients.items():
                    walls.setdefault((executor, kind), []).append(timed_run(c, client))
        results.update({k: statistics.median(w for w, _ in v) for k, v in walls.items()})
        cpus = {k: [statistics.median(c[j] for _, c in v) for j in (0, 1)]
                for k, v in walls.items()}
        for executor in EXECUTORS[1:]:
            results[(executor, "round trip")] = scheduler_round_trip(clients[executor])
    finally:
        for executor in EXECUTORS[1:]:
            if clients.get(executor) is not None:
                clients[executor].close()
        for cluster in clusters:
            cluster.close()
    print(f"{'case':<6} {'tasks':>5} {'executor':<10} {'wall s':>8} {'tables/s':>9} "
          f"{'ms/task':>8} {'speed-up':>8} {'MB/s':>7} {'CPU ms/task':>11} "
          f"{'driver ms':>9} {'idle t/s':>8}")
    rows = []
    for kind, c in cases.items():
        n = len(c.tasks())
        from brdfviz.gonio.instrument import pattern_size
        mb = pattern_size(c.instrument) * 3 * 8 / 1e6          # one float64 RGB table
        base = results[("serial", kind)]
        for executor in EXECUTORS:
            wall = results[(executor, kind)]
            driver, workers = (c / n for c in cpus[(executor, kind)])
            cpu = driver + workers
            k = 1 if executor == "serial" else int(executor[0])
            # tables/s with a core of its own for each worker and for the driver
            ideal = 1 / driver if executor == "serial" else min(k / workers, 1 / driver)
            row = {"case": kind, "tasks": n, "executor": executor, "wall_s": wall,
                   "cpu_s_per_task": cpu, "driver_cpu_s_per_task": driver,
                   "idle_tables_per_s": ideal,
                   "tables_per_s": n / wall, "ms_per_task": 1e3 * wall / n,
                   "speedup": base / wall, "table_mb_per_s": n * mb / wall}
            rows.append(row)
            print(f"{kind:<6} {n:>5} {executor:<10} {wall:8.3f} {n / wall:9.2f} "
                  f"{1e3 * wall / n:8.2f} {base / wall:8.2f} {n * mb / wall:7.1f} "
                  f"{1e3 * cpu:11.1f} {1e3 * driver:9.1f} {ideal:8.2f}")
    tiny_n = len(cases["tiny"].tasks())
    for executor in ("1 worker", "2 workers"):
        over = (results[(executor, "tiny")] - results[("serial", "tiny")]) / tiny_n
        rt = results[(executor, "round trip")]
        print(f"{executor}: cluster start {results[(executor, 'start')]:.2f} s; campaign "
              f"overhead vs serial {1e3 * over:+.2f} ms/task; bare client.map round trip "
              f"{1e3 * rt:.2f} ms/task ({1 / rt:.0f} tasks/s)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"rows": rows, "extra": {f"{k[0]} {k[1]}": v for k, v in results.items()
                                               if k[1] in ("start", "round trip")}}, fh,
                      indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
