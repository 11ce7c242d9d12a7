"""``brdfviz raster``: the scanline rasterizer, flat / Gouraud / per-pixel, and its comparison
against the exact sphere."""

import click

from .options import STOPS, Size, json_option, output_check

OUT_SUFFIXES = (".png", ".exr", ".npy")
SHADINGS = ("flat", "gouraud", "phong", "all")
DEFAULT_COMPARE = (12, 48)          # UV-sphere segments of the --compare rows by default


class Tessellations(click.ParamType):
    """``N`` or ``N,N,...``: UV-sphere segments, integers in [3, 4096]."""

    name = "N[,N...]"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        items = [item.strip() for item in str(value).split(",")]
        try:
            ns = tuple(int(item) for item in items)
        except ValueError:
            self.fail(f"{value!r} is not a list of integers; give UV-sphere segments, e.g. 32 "
                      f"or 8,16,32,64", param, ctx)
        bad = [n for n in ns if not 3 <= n <= 4096]
        if bad:
            self.fail(f"{bad[0]} is out of range; UV-sphere segments are integers in "
                      f"[3, 4096]", param, ctx)
        if len(ns) > 12:
            self.fail(f"{len(ns)} tessellations is too many; give at most 12", param, ctx)
        return ns


@click.command("raster", short_help="Scanline rasterizer: flat, Gouraud and per-pixel "
                                    "shading, compared with the exact sphere.")
@click.argument("scene_path", required=False, metavar="[SCENE.toml]")
@click.option("--shading", type=click.Choice(SHADINGS), default="phong", show_default=True,
              help="Once per triangle (flat), per vertex (gouraud), per pixel (phong), or all "
                   "three side by side in one image (flat | gouraud | phong).")
@click.option("--out", metavar="FILE.{png,exr,npy}",
              help="The render: .png 8-bit sRGB with the exposure; .exr float32 linear sRGB; "
                   ".npy float32 (H, W, C) linear radiance (with --shading all: (H, 3W, C)).")
@click.option("--tessellation", type=Tessellations(), metavar="N[,N...]",
              help="UV-sphere segments of the scene's spheres (and uv-sphere meshes); "
                   "default 128 for --out and 12,48 for --compare. A list gives one row of the "
                   "--compare figure per value.")
@click.option("--compare", "compare_out", metavar="OUT.png",
              help="The three strategies against the analytic sphere render: zooms on the "
                   "highlight, ΔE2000 and relative-error maps; the numbers are printed.")
@click.option("--samples", type=click.IntRange(1, 16), metavar="K",
              help="K x K samples per pixel (default: the scene's [render] samples).")
@click.option("--size", type=Size(), metavar="WxH",
              help="Image size in pixels instead of the camera's.")
@click.option("--exposure", type=STOPS, metavar="EV",
              help="Exposure in stops for PNG output (default: the scene's).")
@click.option("--no-cull", "no_cull", is_flag=True,
              help="Draw back faces too (default: culled).")
@json_option
def command(scene_path, shading, out, tessellation, compare_out, samples, size, exposure,
            no_cull, as_json):
    """Rasterize the objects of a scene file (spheres become UV spheres) with flat, Gouraud or
    per-pixel shading, through the scene's materials and lights.

    SCENE.toml defaults to the built-in data/scenes/default.toml. Images are linear
    radiance, row 0 at the top, the same camera and pixel centres as `brdfviz sphere`.

    \b
    Examples:
      brdfviz raster --shading all --tessellation 16 --out three.png
      brdfviz raster data/scenes/lecture-blinn.toml --shading gouraud --out g.exr
      brdfviz raster --compare cmp.png
      brdfviz raster --compare sweep.png --tessellation 8,16,32,64 --json
    """
    import time
    t_start = time.perf_counter()
    if out is None and compare_out is None:
        raise click.UsageError("nothing to write: give --out FILE.{png,exr,npy} and/or "
                               "--compare OUT.png")
    if out is not None and tessellation is not None and len(tessellation) > 1:
        raise click.BadParameter(f"{','.join(map(str, tessellation))}: --out renders one "
                                 f"tessellation; give one N, or use --compare for a sweep",
                                 param_hint="'--tessellation'")
    suffix = output_check(out, OUT_SUFFIXES, "--out")
    if suffix not in (None, ".png") and exposure is not None and compare_out is None:
        raise click.BadParameter(f"applies to PNG output only; {out} is linear",
                                 param_hint="'--exposure'")
    output_check(compare_out, (".png",), "--compare")

    from brdfviz.scene import default_scene_path
    from brdfviz.scene_file import load_scene, scene_with
    scene = scene_with(load_scene(default_scene_path() if scene_path is None else scene_path),
                       size=size, exposure=exposure)
    cam = scene.camera
    summary = {"scene": scene.source, "mode": scene.mode, "channels": scene.channels,
               "size": [cam.width, cam.height], "exposure": scene.exposure, "outputs": []}
    jobs = []
    if out is not None:
        jobs.append(_render(scene, shading, tessellation, samples, not no_cull, out, suffix,
                            summary))
    if compare_out is not None:
        jobs.append(_compare(scene, tessellation or DEFAULT_COMPARE, samples, compare_out,
                             summary))
    for write in jobs:
        write()
    summary["time_s"] = time.perf_counter() - t_start
    _report(summary, as_json)


def _render(scene, shading, tessellation, samples, cull, out, suffix, summary):
    import time
    import numpy as np
    from brdfviz.raster import RasterScene
    from brdfviz.images import image_writer
    n = tessellation[0] if tessellation else None
    rs = RasterScene(scene, tessellation=n, samples=samples, cull=cull)
    names = ("flat", "gouraud", "phong") if shading == "all" else (shading,)
    images, times = [], {}
    for name in names:
        t0 = time.perf_counter()
        images.append(rs.render(name))
        times[name] = time.perf_counter() - t0
    image = np.concatenate(images, axis=1)
    if len(names) > 1 and suffix == ".png":     # labels on the picture; .exr, .npy stay data
        from brdfviz.images import write_png_atomic
        from brdfviz.raster.compare import labelled_panels
        sheet = labelled_panels(images, names, scene)
        write, what = (lambda: write_png_atomic(out, sheet)), (
            f"8-bit sRGB, exposure {scene.exposure:+g} EV, each panel labelled")
    else:
        write, what = image_writer(out, suffix, image, scene)
    summary["outputs"].append({
        "path": out, "kind": "render", "shading": list(names), "format": suffix.lstrip("."),
        "size": [image.shape[1], image.shape[0]], "contents": what,
        "triangles": rs.triangles, "tessellation": n, "cull": cull,
        "render_s": times, "radiance": {"min": float(image.min()), "max": float(image.max())}})
    return write


def _compare(scene, tessellations, samples, path, summary):
    from brdfviz.images import save_figure
    from brdfviz.raster.compare import compare, comparison_figure
    result = compare(scene, tessellations, samples=samples)
    fig = comparison_figure(result, scene)
    rows = []
    for row in result["rows"]:
        for name, res in row["results"].items():
            rows.append({"tessellation": row["tessellation"], "triangles": row["triangles"],
                         "shading": name, **res["stats"], "render_s": res["time_s"]})
    summary["outputs"].append({"path": path, "kind": "comparison", "format": "png",
                               "tessellations": list(tessellations),
                               "analytic_render_s": result["reference_s"], "errors": rows})
    return lambda: save_figure(fig, path)


def _report(summary, as_json):
    from brdfviz_cli.output import echo_json, table
    if as_json:
        echo_json(summary)
        return
    for o in summary["outputs"]:
        if o["kind"] == "render":
            w, h = o["size"]
            ms = ", ".join(f"{k} {1e3 * v:.0f} ms" for k, v in o["render_s"].items())
            click.echo(f"wrote {o['path']}: {w}x{h} {' | '.join(o['shading'])}, "
                       f"{o['triangles']} triangles, {o['contents']} ({ms}; the first "
                       f"render includes loading numba's compiled kernels)")
            continue
        click.echo(f"wrote {o['path']}: comparison with the analytic sphere, tessellations "
                   f"{', '.join(map(str, o['tessellations']))}")
        header = ["segments", "triangles", "shading", "ΔE mean", "ΔE p95", "ΔE max",
                  "rel. err mean", "peak err", "highlight ΔE", "mismatch px", "ms"]
        body = [[str(r["tessellation"]), str(r["triangles"]), r["shading"],
                 f"{r.get('delta_e_mean', float('nan')):.3f}",
                 f"{r.get('delta_e_p95', float('nan')):.2f}",
                 f"{r.get('delta_e_max', float('nan')):.2f}",
                 f"{100 * r.get('relative_mean', float('nan')):.2f} %",
                 f"{100 * r.get('peak_error', float('nan')):+.1f} %",
                 f"{r.get('highlight_delta_e', float('nan')):.2f}",
                 f"{100 * r['coverage_mismatch']:.2f} %", f"{1e3 * r['render_s']:.0f}"]
                for r in o["errors"]]
        click.echo(table(header, body))
    click.echo(f"{summary['mode']} mode, {summary['channels']} channels, "
               f"{summary['size'][0]}x{summary['size'][1]}; {summary['time_s']:.2f} s in all")
