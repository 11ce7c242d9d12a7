"""Frame time of brdfviz's scanline rasterizer against VTK's software OpenGL (Mesa llvmpipe).

    NUMBA_NUM_THREADS=2 python benchmarks/bench_raster.py [--size 1024] [--frames 15]
        [--triangles 2000,20000,200000] [--lights directional,point,spot[:F]] [--threads 2]
        [--cold] [--stages] [--clock wall|cpu] [--json out.json]

The same UV sphere (brdfviz.raster.mesh.uv_sphere: 2024, 19880 and 199808 triangles for the
default counts; exact vertex normals), camera (perspective, 32.5° field of view, 5 units
away: the sphere covers ~40 % of the image), resolution, light (one directional, point or
spot light: the point and spot 5 units away toward LIGHT_TOWARD, 1/d² falloff on both sides,
the spot aimed at the centre with a 30° cone and exponent 1, or F for a light ``spot:F``:
(cos θ)^1 takes no call to pow, any other exponent does, on both sides) and
material (the lecture's Phong model: kd, ks, exponent p, which is also VTK's lighting model)
in both. Per-pixel shading on both sides (VTK: interpolation "phong" with the mesh's normals;
VTK's "gouraud" gives the same pixels as its "phong", so our Gouraud and flat modes are
compared with our own per-pixel mode instead).

VTK runs off screen through EGL (``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow`` set before
VTK loads), anti-aliasing off, ``LP_NUM_THREADS`` = --threads; each timed frame is
``ren_win.Render()`` then ``ren_win.WaitForCompletion()`` (glFinish) before the clock stops.
Ours: ``RasterScene.render("phong")`` to a float32 (H, W, 3) radiance image, everything
included (projection, clipping, scan conversion, fragments, shading). Neither side's mesh
upload / tessellation is timed. Each figure is the median of --frames frames after two warm-up
frames, ours and VTK's timed in turn frame by frame (the machine is shared: a change of load
then hits both alike); the raster and shade columns split the timed per-pixel frame whose
sum of the two is the median (``RasterScene.render``'s ``timings``), one of the frames of the
total. numba's first-call time (cache load, or compilation when the cache is cold) is reported
apart, and ``--cold`` measures a full compilation in a fresh process with an empty numba cache
(two frames of a 256² image: the first runs numpy's twins, the second the kernels).

Also printed: the fraction of pixels that only one of the two renderers covers (a check that
both draw the same thing), and the load average before and after (the machine is shared).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from _common import call_times, in_turn_ms

FOV_DEG = 32.5
EYE = (0.0, 0.0, 5.0)
LIGHT_TOWARD = np.array([-1.0, 1.0, 1.0]) / np.sqrt(3)   # direction toward the light
MATERIAL = {"model": "phong", "kd": [0.5, 0.3, 0.2], "ks": 0.4, "p": 40}


LIGHT_DISTANCE = 5.0
SPOT_CONE_DEG = 30.0
# the point and spot lights' intensity over the directional light's irradiance: (distance to the
# nearest surface point)², so that all three light the sphere about alike. VTK's lights get the
# same ratio: with VTK's intensity 1 and 1/d², its 8-bit screenshot rounded the dim band by the
# terminator to black, and the coverage check counted 8.5 % of the pixels as drawn by only one
# renderer (0.2-0.4 % for the directional light)
NEAR2 = (LIGHT_DISTANCE - 1.0) ** 2


def spot_exponent(kind):
    """The exponent of a light ``spot`` (1) or ``spot:F`` (F)."""
    return float(kind.partition(":")[2] or 1)


def light(kind):
    """The benchmark's light of type ``kind`` as a scene-file table."""
    if kind == "directional":
        return {"type": "directional", "direction": (-LIGHT_TOWARD).tolist(), "irradiance": 2.5}
    at = {"position": (LIGHT_DISTANCE * LIGHT_TOWARD).tolist(), "intensity": 2.5 * NEAR2}
    if kind == "point":
        return {"type": "point", **at}
    return {"type": "spot", **at, "direction": (-LIGHT_TOWARD).tolist(),
            "cone_deg": SPOT_CONE_DEG, "exponent": spot_exponent(kind)}


def scene(size, kind="directional"):
    from brdfviz.scene_file import scene_from_dict
    return scene_from_dict({
        "camera": {"fov_deg": FOV_DEG, "width": size, "height": size, "eye": list(EYE)},
        "objects": [{"type": "sphere", "material": "m"}],
        "materials": {"m": MATERIAL},
        "lights": [light(kind)]}, "bench")


def ours(mesh, size, kind):
    """(RasterScene, first-call seconds, image) for the benchmark scene and mesh."""
    from brdfviz.raster import RasterScene
    sc = scene(size, kind)
    rs = RasterScene(sc, meshes=[(mesh, sc.materials["m"])], check_inside=False)
    t0 = time.perf_counter()
    image = rs.render("phong")
    return rs, time.perf_counter() - t0, image


def stage_ms(rs, frames):
    """Median ms of each stage of one frame of ``rs`` (a RasterScene already rendered once,
    so numba's compilation is out): vertex transform and clipping, scan conversion (setup
    and z-buffer), per pixel on the staged path: fragments (collecting the covered pixels,
    interpolation, frames), BRDF (f_cos of the first light), writes (a zeroed image and the
    scatter, or on several threads one pass writing every pixel); ``fused``: the one pass
    that replaces those three where the material has a fused kernel
    (``brdfviz.raster.kernels.fused_kernel``); per vertex / per face: the points' shading
    and the image pass. The stages are those of ``RasterScene._render``, called one by
    one."""
    import numba
    from brdfviz.raster import kernels as k, transform
    from brdfviz.shading import f_cos_into
    cam, plan = rs.camera, rs.plans[0]

    def med(fn):
        return 1e3 * float(np.median(call_times(fn, frames)))
    tris = transform.prepare_triangles(cam, rs.vertices, rs.faces, alloc=rs._scratch)
    out = {"vertex": med(lambda: transform.prepare_triangles(cam, rs.vertices, rs.faces,
                                                             alloc=rs._scratch)),
           "scan": med(lambda: k.rasterize_triangles(tris, cam.width, cam.height,
                                                     buffers=rs._buffers, alloc=rs._scratch))}
    ibuf = rs._buffers[1]
    out["fragments"] = med(lambda: rs._phong_fragments(tris, ibuf))
    pixels, _, wo, wi, e, start = rs._phong_fragments(tris, ibuf)
    fc = np.empty((len(wo), plan.channels))
    out["brdf"] = med(lambda: f_cos_into(plan, wi[0], wo, fc))
    table, intensity = plan.light_table()
    e, base = (intensity[:1] if table[0, 0] == 0 else e[0]), np.zeros(plan.channels)

    def write():                          # as RasterScene._render (one pass on 2+ threads)
        if numba.get_num_threads() > 1:
            image = np.empty((cam.width * cam.height, plan.channels), dtype=np.float32)
            k.first_light_image_kernel(ibuf, start, fc, e, base, image, drawn=rs._buffers[2])
        else:
            image = np.zeros((cam.width * cam.height, plan.channels), dtype=np.float32)
            k.add_scatter_kernel(image, pixels, fc, e, base)
    out["writes"] = med(write)
    fused = rs._fused("phong")
    if fused is not None:             # what the frame runs instead: one pass, raster to image
        kernel, colours, scalars = fused
        base = (np.zeros(plan.channels) if plan.ambient_term is None
                else np.ascontiguousarray(np.broadcast_to(plan.ambient_term, plan.channels)))
        image = np.empty((cam.width * cam.height, plan.channels), dtype=np.float32)
        out["fused"] = med(lambda: kernel(
            ibuf, rs._buffers[2], rs._planes(tris), tris["n_faces"], tris["clipped_face"], rs.faces,
            rs.vertices, cam.eye, -cam.basis[2], rs.frame_up, cam.type == "perspective", table,
            intensity, base, colours, scalars, image))
    image = np.empty((cam.width * cam.height, plan.channels), dtype=np.float32)
    for strategy in ("gouraud", "flat"):
        out[f"{strategy}_points"] = med(lambda: rs._colours(strategy, tris))
    colour = rs._colours("gouraud", tris)
    out["gouraud_image"] = med(lambda: k.gouraud_image_kernel(
        ibuf, tris["sx"], tris["sy"], tris["inv_w"], tris["n_faces"], tris["bary"],
        tris["clipped_face"], rs.faces, colour, image, drawn=rs._buffers[2]))
    return out


def median_frame(frames):
    """The ``timings`` of the frame whose raster + shade is the median of ``frames`` (the
    timed frames of the total): its two columns come from one frame, not from the medians of
    each or from a frame timed apart."""
    totals = [f["raster"] + f["shade"] for f in frames]
    return frames[int(np.argsort(totals)[(len(totals) - 1) // 2])]


def vtk_plotter(mesh, size, threads, kind="directional"):
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    os.environ["LP_NUM_THREADS"] = str(threads)
    import pyvista as pv
    poly = pv.PolyData.from_regular_faces(mesh.vertices, mesh.faces)
    poly.point_data["Normals"] = mesh.normals
    pl = pv.Plotter(off_screen=True, window_size=(size, size), lighting="none")
    pl.disable_anti_aliasing()
    pl.set_background("black")
    pl.add_mesh(poly, color=MATERIAL["kd"], ambient=0.0, diffuse=1.0,
                specular=MATERIAL["ks"], specular_power=MATERIAL["p"], smooth_shading=True,
                interpolation="phong")
    if kind == "directional":
        lamp = pv.Light(position=tuple(LIGHT_TOWARD), focal_point=(0, 0, 0),
                        light_type="scene light", positional=False)
    else:                               # 1/d² (VTK's quadratic attenuation), cone 90° = point
        lamp = pv.Light(position=tuple(LIGHT_DISTANCE * LIGHT_TOWARD), focal_point=(0, 0, 0),
                        light_type="scene light", positional=True,
                        cone_angle=90 if kind == "point" else SPOT_CONE_DEG,
                        exponent=1 if kind == "point" else spot_exponent(kind),
                        attenuation_values=(0, 0, 1), intensity=NEAR2)
    pl.add_light(lamp)
    pl.camera.position = EYE
    pl.camera.focal_point = (0, 0, 0)
    pl.camera.up = (0, 1, 0)
    pl.camera.view_angle = FOV_DEG          # vertical; the image is square
    pl.camera.clipping_range = (0.005, 100)
    return pl


def vtk(mesh, size, threads, kind):
    """(frame function, first-screenshot seconds, image, GL renderer string, close)."""
    pl = vtk_plotter(mesh, size, threads, kind)
    t0 = time.perf_counter()
    image = pl.screenshot(return_img=True)
    first = time.perf_counter() - t0
    win, cam = pl.ren_win, pl.camera

    def frame():
        cam.Modified()
        win.Render()
        win.WaitForCompletion()
    caps = win.ReportCapabilities().splitlines()
    gl = next((line.strip() for line in caps if "renderer" in line.lower()), "?")
    return frame, first, image, gl, pl.close


def cold_compile_s(size):
    """Seconds of the first two frames of a RasterScene in a fresh process with an empty numba
    cache: the first of a small image runs numpy's twins (brdfviz.raster.twins), the second
    numba's kernels, compiled."""
    here = os.path.dirname(os.path.abspath(__file__))
    code = ("import time, sys; sys.path[:0] = [%r, %r]; t = time.perf_counter(); "
            "from bench_raster import scene; from brdfviz.raster import RasterScene; "
            "rs = RasterScene(scene(%d), tessellation=32); rs.render('phong'); "
            "rs.render('phong'); print(time.perf_counter() - t)"
            % (os.path.dirname(here), here, size))
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--triangles", default="2000,20000,200000")
    ap.add_argument("--lights", default="directional,point,spot",
                    help="light types, one row each (spot:F: a spot of exponent F)")
    ap.add_argument("--threads", type=int, default=2, help="llvmpipe threads (LP_NUM_THREADS); "
                    "set NUMBA_NUM_THREADS for ours")
    ap.add_argument("--cold", action="store_true", help="also time a cold numba compilation")
    ap.add_argument("--stages", action="store_true", help="also time each stage of our frame")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="frame times in wall time, or in the process's CPU time (for a busy "
                    "machine; use with NUMBA_NUM_THREADS=1 --threads 1)")
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    for kind in args.lights.split(","):
        name, colon, exponent = kind.partition(":")
        try:
            ok = name in ("directional", "point", "spot") and (
                not colon or (name == "spot" and 0 <= float(exponent) <= 1e6))
        except ValueError:
            ok = False
        if not ok:
            ap.error(f"--lights: {kind!r} is not directional, point, spot or spot:F "
                     "(F an exponent in [0, 1e6])")
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import numba
    from brdfviz.raster.mesh import uv_sphere, uv_sphere_segments
    load0 = os.getloadavg()
    rows = []
    for n, kind in ((int(x), kind) for x in args.triangles.split(",")
                    for kind in args.lights.split(",")):
        mesh = uv_sphere(uv_sphere_segments(n))
        rs, first_o, img_o = ours(mesh, args.size, kind)
        frame_v, first_v, img_v, gl, close = vtk(mesh, args.size, args.threads, kind)
        frames = []                   # each per-pixel frame's timings (warm-up ones first)

        def phong():
            frames.append({})
            rs.render("phong", timings=frames[-1])
        ms_phong, ms_vtk, ms_gouraud, ms_flat = in_turn_ms(
            [phong, frame_v, lambda: rs.render("gouraud"), lambda: rs.render("flat")],
            args.frames, clock=time.process_time if args.clock == "cpu" else time.perf_counter)
        close()
        parts = median_frame(frames[-args.frames:])
        stages = stage_ms(rs, args.frames) if args.stages else None
        cover_o = img_o.max(axis=-1) > 0
        cover_v = img_v[..., :3].max(axis=-1) > 0
        mismatch = float(np.sum(cover_o != cover_v) / max(1, cover_o.sum()))
        rows.append({"triangles": len(mesh.faces), "light": kind,
                     "ours": {"phong": ms_phong, "gouraud": ms_gouraud, "flat": ms_flat,
                              "first_call_s": first_o,
                              "phong_parts_ms": {k: 1e3 * v for k, v in parts.items()}},
                     "vtk": {"phong": ms_vtk, "first_call_s": first_v, "gl_renderer": gl},
                     "ratio_ours_over_vtk": ms_phong / ms_vtk,
                     "coverage_mismatch": mismatch, "pixels": int(cover_o.sum()),
                     "stages_ms": stages})
    load1 = os.getloadavg()
    result = {"size": args.size, "frames": args.frames, "clock": args.clock,
              "numba_threads": numba.get_num_threads(),
              "llvmpipe_threads": args.threads, "load_before": load0, "load_after": load1,
              "rows": rows}
    if args.cold:
        result["cold_compile_s"] = cold_compile_s(256)
    print(f"{args.size}x{args.size}, per-pixel shading, median {args.clock} time of {args.frames} "
          f"interleaved frames; numba "
          f"threads {result['numba_threads']}, llvmpipe threads {args.threads} "
          f"({rows[0]['vtk']['gl_renderer']})")
    print(f"{'triangles':>10} {'light':>11} {'ours ms':>8} {'VTK ms':>8} {'ours/VTK':>9} {'(raster':>8} "
          f"{'shade)':>7} {'gouraud':>8} {'flat':>6} {'pixels':>8} {'cover diff':>10}")
    for r in rows:
        o = r["ours"]
        print(f"{r['triangles']:>10} {r['light']:>11} {o['phong']:8.1f} {r['vtk']['phong']:8.1f} "
              f"{r['ratio_ours_over_vtk']:9.2f} {o['phong_parts_ms']['raster']:8.1f} "
              f"{o['phong_parts_ms']['shade']:7.1f} {o['gouraud']:8.1f} {o['flat']:6.1f} "
              f"{r['pixels']:8d} {100 * r['coverage_mismatch']:9.2f}%")
    if args.stages:
        names = list(dict.fromkeys(n for r in rows for n in r["stages_ms"]))
        print("stages of our frame, median ms (phong: vertex + scan + fused, or on the staged "
              "path + fragments + brdf + writes; gouraud / flat: vertex + scan + points + "
              "image pass):")
        print(f"{'triangles':>10} {'light':>11} " + " ".join(f"{n:>{max(7, len(n))}}"
                                                              for n in names))
        for r in rows:
            print(f"{r['triangles']:>10} {r['light']:>11} " + " ".join(
                f"{r['stages_ms'].get(n, np.nan):>{max(7, len(n))}.1f}" for n in names))
    first_o = ", ".join(f"{r['ours']['first_call_s']:.2f} s" for r in rows)
    first_v = ", ".join(f"{r['vtk']['first_call_s']:.2f} s" for r in rows)
    print(f"first call (numba cache load or compile; not in the figures): {first_o}; VTK "
          f"first screenshot {first_v}")
    if args.cold:
        print(f"cold numba compilation (fresh process, empty cache, two 256x256 frames): "
              f"{result['cold_compile_s']:.1f} s")
    print(f"load average before {load0[0]:.2f}, after {load1[0]:.2f} (2 cores, shared)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)


if __name__ == "__main__":
    main()
