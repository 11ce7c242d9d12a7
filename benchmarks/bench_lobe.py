"""Seconds and memory for a 1000 x 800 3D lobe PNG, VTK start-up included.

    python benchmarks/bench_lobe.py [--repeat 5] [--resolution 90] [--json out.json]

1. ``brdfviz lobe ... --out lobe.png --size 1000x800`` as a fresh subprocess, ``repeat``
   times: wall time from process start to exit (Python, numpy, pyvista and VTK imports, the
   off-screen OpenGL probe, the mesh, the render and the PNG), median and min, and the
   largest resident memory of those processes (``resource.getrusage(RUSAGE_CHILDREN)``,
   ru_maxrss). The issue's aim: under 2 s.
2. The same picture in this process once everything is loaded: the mesh
   (:func:`brdfviz.plots.lobe.lobe_mesh`) and the render (:func:`render_lobes`) separately,
   median of ``repeat`` after a warm-up, without and with super-sampled anti-aliasing.
3. For scale, ``python -c pass`` and ``python -c "import pyvista.plotting"`` as
   subprocesses (the interpreter and pyvista's import alone).

Timings on a shared machine depend on its load; the load average is printed before and after.
"""

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

MODEL = ["phong-normalized", "-p", "n=40", "-p", "reflectance=0.2", "-p", "specular=0.6"]


def run_timed(args, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - t)
    return statistics.median(times), min(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--resolution", type=int, default=90)
    ap.add_argument("--json", metavar="FILE")
    a = ap.parse_args()
    exe = os.path.join(os.path.dirname(sys.executable), "brdfviz")
    out = {"load_before": os.getloadavg(), "resolution": a.resolution, "repeat": a.repeat}
    with tempfile.TemporaryDirectory() as tmp:
        png = os.path.join(tmp, "lobe.png")
        cmd = [exe, "lobe", *MODEL, "--resolution", str(a.resolution), "--out", png,
               "--size", "1000x800"]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)        # warm disk caches
        rss0 = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        med, best = run_timed(cmd, a.repeat)
        rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        out["cli_s"] = {"median": med, "min": best}
        out["cli_max_rss_mb"] = max(rss, rss0) / 1024
        out["python_pass_s"] = run_timed([sys.executable, "-c", "pass"], a.repeat)[0]
        out["import_pyvista_plotting_s"] = run_timed(
            [sys.executable, "-c", "import pyvista.plotting"], a.repeat)[0]

        from brdfviz import make_brdf
        from brdfviz.plots.lobe import lobe_mesh, render_lobes
        brdf = make_brdf("phong-normalized", n=40, reflectance=0.2, specular=0.6)

        def median(fn):
            fn()
            ts = []
            for _ in range(a.repeat):
                t = time.perf_counter()
                fn()
                ts.append(time.perf_counter() - t)
            return statistics.median(ts)

        mesh = lobe_mesh(brdf, 45.0, resolution=a.resolution)
        out["in_process_s"] = {
            "mesh": median(lambda: lobe_mesh(brdf, 45.0, resolution=a.resolution)),
            "render": median(lambda: render_lobes([mesh], ["x"], size=(1000, 800))),
            "render_ssaa": median(lambda: render_lobes([mesh], ["x"], size=(1000, 800),
                                                       anti_aliasing=True)),
        }
    out["load_after"] = os.getloadavg()
    print(f"load average before: {out['load_before'][0]:.2f}")
    print(f"brdfviz lobe --out 1000x800 PNG (subprocess, VTK start-up included), resolution "
          f"{a.resolution}: median {out['cli_s']['median']:.2f} s, min "
          f"{out['cli_s']['min']:.2f} s over {a.repeat}; aim < 2 s: "
          f"{'met' if out['cli_s']['median'] < 2 else 'NOT met'}")
    print(f"  peak resident memory of those processes: {out['cli_max_rss_mb']:.0f} MB")
    print(f"  for scale: python -c pass {out['python_pass_s']:.2f} s, import pyvista.plotting "
          f"{out['import_pyvista_plotting_s']:.2f} s")
    p = out["in_process_s"]
    print(f"in process (everything loaded): mesh {1e3 * p['mesh']:.1f} ms, render + screenshot "
          f"{1e3 * p['render']:.0f} ms, with SSAA {1e3 * p['render_ssaa']:.0f} ms")
    print(f"load average after: {out['load_after'][0]:.2f}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
