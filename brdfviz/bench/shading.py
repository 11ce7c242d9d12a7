"""Study ``shading``: flat, Gouraud and per-pixel (Phong) shading at 8 ... 256 UV-sphere
segments — milliseconds per frame against the error relative to the analytic sphere.

The scene is the built-in default (a red plastic sphere — Lambert under a GGX α = 0.15
dielectric coat — under one point light and ambient light). The reference is
:func:`brdfviz.sphere.render_sphere` of the same scene (exact ray-sphere intersection and
per-pixel shading), rendered in the same run with the same samples per pixel. Each setting
is :class:`brdfviz.raster.RasterScene` built once (the tessellation, listed apart as "setup")
and its ``render(shading)`` timed per frame.

Two errors, two panels, both from :func:`brdfviz.raster.compare.error_maps` (the measure of
``brdfviz raster --compare-out``):

* mean ΔE2000 over the pixels both images draw: CIE XYZ -> CIELAB (D65 white of Y = 1) ->
  CIEDE2000, through :mod:`brdfviz.spectra` (colour-science);
* peak-highlight error: |Y_max / Y_max,ref - 1|, the relative error of the brightest pixel's
  luminance — what Gouraud shading loses when the highlight falls between vertices.

References
----------
Gouraud, H. (1971). Continuous Shading of Curved Surfaces. IEEE Trans. Computers C-20(6).
Phong, B. T. (1975). Illumination for Computer Generated Pictures. CACM 18(6), 311-317.
CIE 142-2001 (CIEDE2000); Sharma, Wu & Dalal (2005), Color Res. Appl. 30(1).
"""

from ..scene import default_scene_path
from ..scene_file import load_scene
from ..sphere import render_sphere
from . import NotAvailable
from .timing import interleaved_times, median_time

TITLE = "Shading strategy × tessellation against the analytic sphere"
SETTINGS = {
    "quick": {"size": 256, "tessellations": (8, 16, 32, 64, 128, 256),
              "strategies": ("flat", "gouraud", "phong"), "samples": 1, "repeat": 5},
    "full": {"size": 512, "tessellations": (8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256),
             "strategies": ("flat", "gouraud", "phong"), "samples": 1, "repeat": 5},
}


def steps(s):
    """Steps of :func:`run`."""
    try:
        _, _, shading, tess = _raster()
    except NotAvailable:
        return 1
    return 1 + len(set(s["tessellations"]) | {tess}) * len(set(s["strategies"]) | {shading})


def _raster():
    try:
        from ..raster import RasterScene, rasterize
        from ..raster.compare import error_maps
        from ..raster.mesh import DEFAULT_TESSELLATION
    except ImportError as e:
        raise NotAvailable(f"the rasterizer (brdfviz.raster: RasterScene, rasterize, "
                           f"compare.error_maps, mesh.DEFAULT_TESSELLATION) cannot be "
                           f"imported: {e}") from None
    import inspect
    shading = inspect.signature(rasterize).parameters["shading"].default
    return RasterScene, error_maps, shading, DEFAULT_TESSELLATION


def run(s, tick):
    """Run the study with settings ``s``; ``tick(label)`` after each step."""
    import dataclasses
    import time
    RasterScene, error_maps, default_shading, default_tess = _raster()
    scene = load_scene(default_scene_path())
    scene = dataclasses.replace(scene, samples=s["samples"], camera=dataclasses.replace(
        scene.camera, width=s["size"], height=s["size"]))
    t_ref, ref = median_time(lambda: render_sphere(scene), s["repeat"])
    tick("analytic reference")
    # the default is always measured, whatever the settings
    tessellations = sorted(set(s["tessellations"]) | {default_tess})
    strategies = [x for x in ("flat", "gouraud", "phong")
                  if x in s["strategies"] or x == default_shading]
    scenes, setups = {}, {}
    for n in tessellations:
        t0 = time.perf_counter()
        scenes[n] = RasterScene(scene, tessellation=n)
        setups[n] = time.perf_counter() - t0
    keys = [(shading, n) for shading in strategies for n in tessellations]
    times, images = interleaved_times(
        {k: (lambda k=k: scenes[k[1]].render(k[0])) for k in keys}, s["repeat"],
        min_seconds=0.02)
    de_rows, peak_rows = [], []
    for shading, n in keys:
        stats = error_maps(images[(shading, n)], ref, scene)[2]
        de, peak = stats["delta_e_mean"], abs(stats["peak_error"])
        base = {"setting": f"{shading}, {n} segments", "series": shading, "knob": n,
                "time_s": times[(shading, n)], "triangles": scenes[n].triangles,
                "setup_s": setups[n]}
        de_rows.append({**base, "error": de, "peak_error": peak})
        peak_rows.append({**base, "error": peak, "mean_delta_e": de})
        tick(f"{shading}, {n} segments")
    default = f"{default_shading}, {default_tess} segments"
    common = {"reference": f"render_sphere of the same scene ({t_ref * 1e3:.1f} ms per frame)",
              "defaults": [default]}
    notes = []
    finer = {r["knob"]: r for r in de_rows if r["series"] == default_shading}
    if default_tess in finer and 2 * default_tess in finer:
        a, b = finer[default_tess], finer[2 * default_tess]
        notes.append(
            f"{default_shading} shading at {default_tess} segments takes "
            f"{a['time_s'] * 1e3:.1f} ms per frame with mean ΔE2000 {a['error']:.3f}; at "
            f"{2 * default_tess} segments {b['time_s'] * 1e3:.1f} ms with {b['error']:.3f}: "
            "per-pixel shading's time is set by the pixels, not the triangles, until the "
            "triangles approach the pixels in number. The default tessellation is the "
            "rasterizer's (`brdfviz.raster.mesh.DEFAULT_TESSELLATION`).")
    return {
        "notes": notes,
        "title": TITLE,
        "description": (
            f"The default scene at {s['size']}² pixels ({s['samples']}² samples per pixel), "
            "rasterized as a UV sphere of N segments (2N(N/2 - 1) triangles) with each "
            "strategy; `RasterScene.render` timed per frame (median of "
            f"{s['repeat']} rounds, the settings timed in turns). The default is "
            f"`rasterize`'s (shading {default_shading!r}, "
            f"`brdfviz.raster.mesh.DEFAULT_TESSELLATION` = {default_tess}). The analytic "
            f"reference takes {t_ref * 1e3:.1f} ms per frame."),
        "time_per": "per frame",
        "error_label": "error",
        "joint": True,
        "columns": [("triangles", "triangles", "{:d}"), ("setup_s", "setup (s)", "{:.3f}")],
        "panels": [{"name": "mean ΔE2000", "key": "delta_e", "floor": 1e-3, "rows": de_rows,
                    "error_label": "mean ΔE2000", **common},
                   {"name": "peak-highlight error", "key": "peak", "floor": 1e-4,
                    "rows": peak_rows, "error_label": "relative error of the peak luminance",
                    **common}],
        "reference_ms": t_ref * 1e3,
    }
