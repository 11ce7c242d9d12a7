"""Milliseconds per lit-sphere frame: numba against numpy, and the contact sheet.

    python benchmarks/bench_sphere.py [--size 512] [--sheet-size 256] [--repeat 5]
                                      [--threads T] [--no-mitsuba] [--stages] [--no-sheet]
                                      [--json out.json]

1. A size x size sphere (Cook-Torrance GGX with Schlick Fresnel over a diffuse base) under
   three lights (directional, point, spot) and ambient light, with the default numba kernels
   (intersection and BRDF) and with the numpy references (``backend="numpy"``, passed through
   :class:`brdfviz.shading.ShadingPlan`), and the intersection alone for each. The peer:
   Mitsuba 3's ``llvm_ad_rgb`` variant rendering the same scene with its ``direct``
   integrator at 1 sample per pixel, 3 emitter samples (one per light on average) and no BSDF
   samples, ``roughplastic`` GGX (alpha 0.2) for the material, no ambient term (Mitsuba has
   none); its JIT warmed by one render, each timed render converted to a numpy array (so
   the kernel has run). Ours and Mitsuba's are timed in turn, each call 50 ms after the one
   before (:func:`in_turn_ms`: worker threads that still spin from the call before slow
   the next). Dr.Jit needs libLLVM 16 or newer (Debian 12: ``apt-get install
   libllvm19``); ``DRJIT_LIBLLVM_PATH`` is set to the newest ``libLLVM-NN.so`` found when
   unset.
2. The lecture's contact sheet: the default scene at sheet-size² under 16 directional lights
   (``render_light_sweep``, which intersects once), against 16 separate ``render_sphere``
   calls; rendering only (no PNG encoding). Then the whole contact sheet as ``brdfviz sphere
   --sweep 16 --out sheet.png`` makes it: render, sRGB encoding (colour-science), the labelled
   sheet (``brdfviz.plots.contact``) and the PNG written to a temporary directory.

``--stages`` also times each pass of our numba frame (:func:`stage_ms`): the hits, the setup
(frames, wo and the lights), the BRDF kernel (every light), the sum of the lights and the rest
(numpy glue, Python). ``--no-sheet`` leaves out part 2.

The shading plan ("model only what a scene needs") against the plan that evaluates every
term is ``brdfviz bench --only plan`` (:mod:`brdfviz.bench.plan`).

Each time is the median of ``repeat`` calls after one warm-up call (numba compiles on first
use; ``cache=True`` keeps later runs fast). Timings on a shared machine depend on its load; the
load average is printed before and after. A busy core slows the parallel numba kernels most
(the thread waiting for a core decides the time of every parallel loop); ``--threads 1``
measures one core.
"""

import argparse
import json
import os
import platform
import time

import numpy as np
from _common import in_turn_ms

PAUSE = 0.05    # seconds between two timed calls of in_turn_ms


def median_ms(fn, repeat):
    """(median, min) wall time of ``fn()`` in ms over ``repeat`` calls after one warm-up call,
    and the warm-up call's result."""
    out = fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return (1e3 * float(np.median(times)), 1e3 * float(np.min(times))), out


def three_light_scene(size):
    from brdfviz.scene_file import scene_from_dict
    return scene_from_dict({
        "camera": {"eye": [0, 0, 5], "fov_deg": 32.5, "width": size, "height": size},
        "objects": [{"type": "sphere", "radius": 1, "material": "ct"}],
        "materials": {"ct": {"model": "cook-torrance", "distribution": "ggx", "alpha": 0.2,
                             "fresnel": "schlick", "f0": [0.9, 0.6, 0.3],
                             "reflectance": [0.2, 0.1, 0.05]}},
        "lights": [{"type": "directional", "direction": [-1, -1, -1], "irradiance": 2.0},
                   {"type": "point", "position": [-3, 3, 4], "intensity": 60},
                   {"type": "spot", "position": [0, 4, 2], "direction": [0, -1, -0.5],
                    "intensity": 80, "cone_deg": 25, "exponent": 4}],
        "ambient": {"color": 0.03}}, "bench")


def mitsuba_render(size):
    """A function rendering :func:`three_light_scene`'s peer in Mitsuba 3 llvm (see the
    module docstring), or None when Mitsuba or its LLVM backend is missing."""
    import glob
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        found = sorted(glob.glob("/usr/lib/*/libLLVM-[1-9][0-9].so"))
        found = [f for f in found if int(f.rsplit("-", 1)[1][:2]) >= 16]
        if found:
            os.environ["DRJIT_LIBLLVM_PATH"] = found[-1]
    try:
        import mitsuba as mi
        mi.set_variant("llvm_ad_rgb")
    except (ImportError, AttributeError, RuntimeError) as err:
        print(f"# no Mitsuba 3 llvm peer: {err}")
        return None
    look = mi.ScalarTransform4f().look_at
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 3, "bsdf_samples": 0},
        "sensor": {"type": "perspective", "fov": 32.5, "fov_axis": "x",
                   "to_world": look(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": size, "height": size,
                            "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 1}},
        "sphere": {"type": "sphere", "radius": 1.0,
                   "bsdf": {"type": "roughplastic", "distribution": "ggx", "alpha": 0.2,
                            "diffuse_reflectance": {"type": "rgb", "value": [0.2, 0.1, 0.05]}}},
        "sun": {"type": "directional", "direction": [-1, -1, -1],
                "irradiance": {"type": "rgb", "value": 2.0}},
        "point": {"type": "point", "position": [-3, 3, 4],
                  "intensity": {"type": "rgb", "value": 60.0}},
        "spot": {"type": "spot", "to_world": look(origin=[0, 4, 2], target=[0, 3, 1.5],
                                                  up=[0, 0, 1]),
                 "cutoff_angle": 25.0, "intensity": {"type": "rgb", "value": 80.0}}})
    seed = iter(range(1 << 30))
    return lambda: np.array(mi.render(scene, spp=1, seed=next(seed)))


def stage_ms(scene, repeat):
    """Median ms of each pass of one numba frame of ``scene`` (rendered once before, so that
    numba's compilation is out): every call of the kernels of :mod:`brdfviz.kernels.sphere`
    that :func:`brdfviz.sphere.render_sphere` makes, and of the BRDF through
    :func:`brdfviz.shading.f_cos_into`, timed where it is made; "rest" is the frame less
    those."""
    import brdfviz.sphere as sphere
    from brdfviz.kernels import sphere as kernels
    names = {"hits": (kernels, "hits_kernel"), "setup": (kernels, "shade_setup_kernel"),
             "brdf": (sphere, "f_cos_into"), "sum": (kernels, "sum_kernel")}
    spent = dict.fromkeys(names, 0.0)
    saved = {name: getattr(module, attr) for name, (module, attr) in names.items()}

    def timed(name, fn):
        def call(*args):
            t = time.perf_counter()
            try:
                return fn(*args)
            finally:
                spent[name] += time.perf_counter() - t
        return call
    rows = []
    try:
        for name, (module, attr) in names.items():
            setattr(module, attr, timed(name, saved[name]))
        sphere.render_sphere(scene, backend="numba")
        for _ in range(repeat):
            spent.update(dict.fromkeys(names, 0.0))
            t = time.perf_counter()
            sphere.render_sphere(scene, backend="numba")
            total = time.perf_counter() - t
            rows.append({**spent, "rest": total - sum(spent.values()), "frame": total})
    finally:
        for name, (module, attr) in names.items():
            setattr(module, attr, saved[name])
    return {k: 1e3 * float(np.median([r[k] for r in rows])) for k in rows[0]}


def sheet_directions():
    """16 light directions (θ, φ) in degrees: head-on, then rings at 30°, 60° and 90°."""
    return [(0.0, 0.0)] + [(30.0, p) for p in range(0, 360, 72)] + \
        [(60.0, p) for p in range(0, 360, 72)] + [(90.0, p) for p in range(0, 360, 72)]


def intersect_only(scene, backend):
    from brdfviz.sphere import camera_rays, intersect_spheres
    o, d = camera_rays(scene.camera)
    o, d = np.ascontiguousarray(o.reshape(-1, 3)), np.ascontiguousarray(d.reshape(-1, 3))
    centers = np.array([s.center for s in scene.spheres])
    radii = np.array([s.radius for s in scene.spheres])
    return lambda: intersect_spheres(o, d, centers, radii, backend=backend)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=512, help="image side of part 1")
    ap.add_argument("--sheet-size", type=int, default=256, help="image side of the sheet")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, help="numba threads (default: one per core)")
    ap.add_argument("--no-mitsuba", action="store_true", help="skip the Mitsuba 3 llvm peer")
    ap.add_argument("--stages", action="store_true", help="also time each pass of our frame")
    ap.add_argument("--no-sheet", action="store_true", help="skip part 2 (the contact sheet)")
    ap.add_argument("--json", help="also write the rows to this JSON file")
    args = ap.parse_args(argv)

    import numba
    from brdfviz.kernels.cores import layer    # chooses numba's layer before its threads start
    if args.threads:
        numba.set_num_threads(args.threads)
    from brdfviz.scene import default_scene_path
    from brdfviz.scene_file import load_scene
    from brdfviz.sphere import render_light_sweep, render_sphere
    import dataclasses

    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"numba {numba.__version__} ({numba.get_num_threads()} threads, "
          f"{'{} layer, chosen by {}'.format(*layer())}), load average {os.getloadavg()[0]:.2f}")
    rows = []

    def row(part, case, ms, note=""):
        rows.append(dict(part=part, case=case, ms=ms[0], min_ms=ms[1], note=note))

    # 1. numba against numpy
    scene = three_light_scene(args.size)
    n = f"{args.size}²"
    peer = None if args.no_mitsuba else mitsuba_render(args.size)
    if peer is not None:                     # ours and Mitsuba's in turn: the same load
        t_numba, t_mi = ((t, float("nan")) for t in in_turn_ms(
            [lambda: render_sphere(scene), peer], args.repeat, pause=PAUSE))
        img_numba = render_sphere(scene)
    else:
        t_numba, img_numba = median_ms(lambda: render_sphere(scene), args.repeat)
    t_numpy, img_numpy = median_ms(lambda: render_sphere(scene, backend="numpy"), args.repeat)
    err = float(np.max(np.abs(img_numba - img_numpy)) / np.max(img_numpy))
    row("frame", f"{n}, Cook-Torrance, 3 lights + ambient: numba", t_numba)
    if peer is not None:
        row("frame", f"{n}, Mitsuba 3 llvm direct, 1 spp, 3 emitter samples", t_mi,
            f"ours / Mitsuba = {t_numba[0] / t_mi[0]:.2f}")
    row("frame", f"{n}, Cook-Torrance, 3 lights + ambient: numpy", t_numpy,
        f"{t_numpy[0] / t_numba[0]:.1f}x numba's time; max |diff| / max = {err:.1e}")
    for backend in ("numba", "numpy"):
        t, _ = median_ms(intersect_only(scene, backend), args.repeat)
        row("frame", f"{n}, intersection only: {backend}", t)
    if args.stages:
        stages = stage_ms(scene, args.repeat)
        row("frame", f"{n}, numba: the passes of one frame", (stages["frame"], float("nan")),
            ", ".join(f"{k} {v:.1f}" for k, v in stages.items() if k != "frame"))
    if args.no_sheet:
        return report(rows, args)

    # 2. the contact sheet
    default = load_scene(default_scene_path())
    sheet = dataclasses.replace(default, camera=dataclasses.replace(
        default.camera, width=args.sheet_size, height=args.sheet_size))
    dirs = sheet_directions()
    t_sweep, images = median_ms(lambda: render_light_sweep(sheet, dirs), args.repeat)
    from brdfviz.lights import make_light
    from brdfviz.sphere import light_direction, sweep_irradiance
    e = sweep_irradiance(sheet)
    lights = [make_light("directional", direction=-light_direction(sheet.camera, t, p),
                         irradiance=e) for t, p in dirs]
    t_each, separate = median_ms(lambda: [render_sphere(sheet, lights=[lt]) for lt in lights],
                                 args.repeat)
    same = all(np.array_equal(a, b) for a, b in zip(images, separate))
    s = f"{args.sheet_size}²"
    row("sheet", f"16 directions at {s}: render_light_sweep", t_sweep,
        f"{t_sweep[0] / 16:.1f} ms per image")
    row("sheet", f"16 directions at {s}: 16 x render_sphere", t_each,
        f"identical images: {same}")
    import tempfile
    from brdfviz.images import write_png_atomic
    from brdfviz.plots.contact import contact_sheet, direction_label, sweep_tiles

    def sheet_png(path):
        tiles, _ = sweep_tiles(sheet, dirs)
        write_png_atomic(path, contact_sheet(tiles, [direction_label(t, p) for t, p in dirs],
                                             title="bench", subtitle="contact sheet"))
    with tempfile.TemporaryDirectory() as tmp:
        t_png, _ = median_ms(lambda: sheet_png(os.path.join(tmp, "sheet.png")), args.repeat)
    row("sheet", f"16 directions at {s}: contact sheet including PNG", t_png,
        "render + sRGB encoding + labels + PNG file")

    return report(rows, args)


def report(rows, args):
    """Print the rows (and write them to ``--json``); returns them."""
    width = max(len(r["case"]) for r in rows)
    print(f"{'case'.ljust(width)}  {'median ms':>9}  {'min ms':>7}  note")
    for r in rows:
        low = "-" if np.isnan(r["min_ms"]) else f"{r['min_ms']:.1f}"
        print(f"{r['case'].ljust(width)}  {r['ms']:9.1f}  {low:>7}  {r['note']}")
    print(f"# load average {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return rows


if __name__ == "__main__":
    main()
