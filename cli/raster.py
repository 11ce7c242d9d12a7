"""``brdfviz raster``: the scanline rasterizer, flat / Gouraud / per-pixel, and its comparison
against the exact sphere."""

import os

import click

from .options import (STOPS, Size, build_materials, json_option, material_options, output_check,
                      scene_and_model)

OUT_SUFFIXES = (".png", ".exr", ".npy")
SHADINGS = ("flat", "gouraud", "phong", "all")
DEFAULT_COMPARE = (12, 48)          # UV-sphere segments of the --compare-out rows by default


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
@click.argument("scene_arg", required=False, metavar="[SCENE.toml]")
@material_options(many=True, compare=(
    "--compare-out", "the figure of the strategies against the exact sphere, --compare-out "
    "OUT.png (a further material is --material SPEC)"))
@click.option("--scene", "scene_opt", metavar="SCENE.toml",
              help="The scene file (the same as giving SCENE.toml as the first argument).")
@click.option("--shading", type=click.Choice(SHADINGS), default="phong", show_default=True,
              help="Once per triangle (flat), per vertex (gouraud), per pixel (phong), or all "
                   "three side by side in one image (flat | gouraud | phong).")
@click.option("--out", metavar="FILE.{png,exr,npy}",
              help="The render: .png 8-bit sRGB with the exposure; .exr float32 linear sRGB; "
                   ".npy float32 (H, W, C) linear radiance (with --shading all: (H, 3W, C)). "
                   "Several materials: a PNG sheet, a row per material.")
@click.option("--tessellation", type=Tessellations(), metavar="N[,N...]",
              help="UV-sphere segments of the scene's spheres (and uv-sphere meshes); "
                   "default 128 for --out and 12,48 for --compare-out. A list gives one row of "
                   "the --compare-out figure per value.")
@click.option("--compare-out", "compare_out", metavar="OUT.png",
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
def command(scene_arg, model, params, materials, scene_opt, shading, out, tessellation,
            compare_out, samples, size, exposure, no_cull, as_json):
    """Rasterize the objects of a scene file (spheres become UV spheres) with flat, Gouraud or
    per-pixel shading, through the scene's materials and lights.

    SCENE.toml defaults to the built-in data/scenes/default.toml. MODEL -p NAME=VALUE or
    --material replaces the material of every object (MODEL may be a table: .binary, .csv,
    .npz); several materials make a PNG sheet, a row per material, under the same light.
    Images are linear radiance, row 0 at the top, the same camera and pixel centres as
    `brdfviz sphere`.

    \b
    Examples:
      brdfviz raster --shading all --tessellation 16 --out three.png
      brdfviz raster data/scenes/lecture-blinn.toml --shading gouraud --out g.exr
      brdfviz raster --material data/materials/gold.toml --material data/materials/clay.toml \\
          --shading all --out pair.png
      brdfviz raster --compare-out cmp.png
      brdfviz raster --compare-out sweep.png --tessellation 8,16,32,64 --json
    """
    import time
    t_start = time.perf_counter()
    scene_path, model = scene_and_model(scene_arg, model, scene_opt)
    if out is None and compare_out is None:
        raise click.UsageError("nothing to write: give --out FILE.{png,exr,npy} and/or "
                               "--compare-out OUT.png")
    if out is not None and tessellation is not None and len(tessellation) > 1:
        raise click.BadParameter(f"{','.join(map(str, tessellation))}: --out renders one "
                                 f"tessellation; give one N, or use --compare-out for a sweep",
                                 param_hint="'--tessellation'")
    suffix = output_check(out, OUT_SUFFIXES, "--out")
    if suffix not in (None, ".png") and exposure is not None and compare_out is None:
        raise click.BadParameter(f"applies to PNG output only; {out} is linear",
                                 param_hint="'--exposure'")
    output_check(compare_out, (".png",), "--compare-out")
    overrides = []
    if model is not None or materials or params:
        overrides = build_materials(model, params, materials)
    if len(overrides) > 1 and compare_out is not None:
        raise click.UsageError(f"--compare-out compares one material with the exact sphere; "
                               f"{len(overrides)} are given")
    if len(overrides) > 1 and suffix not in (None, ".png"):
        raise click.BadParameter(f"{out}: {len(overrides)} materials make a PNG sheet, side by "
                                 f"side under the same light; give a .png file",
                                 param_hint="'--out'")

    from brdfviz.scene import default_scene_path
    from brdfviz.scene_file import load_scene, scene_with
    scene = scene_with(load_scene(default_scene_path() if scene_path is None else scene_path),
                       size=size, exposure=exposure)
    scenes = [scene_with(scene, material=b) for _, b in overrides] or [scene]
    cam = scene.camera
    summary = {"scene": scene.source, "mode": scene.mode, "channels": scene.channels,
               "size": [cam.width, cam.height], "exposure": scene.exposure, "outputs": []}
    if overrides:
        from brdfviz_cli.output import describe
        texts = [describe(b) for _, b in overrides]
        summary["material"] = texts[0] if len(texts) == 1 else texts
    jobs = []
    if out is not None and len(scenes) > 1:
        jobs.append(_sheet(scenes, [lab for lab, _ in overrides], shading, tessellation,
                           samples, not no_cull, out, summary))
    elif out is not None:
        jobs.append(_render(scenes[0], shading, tessellation, samples, not no_cull, out,
                            suffix, summary))
    if compare_out is not None:
        jobs.append(_compare(scenes[0], tessellation or DEFAULT_COMPARE, samples, compare_out,
                             summary))
    for write in jobs:
        write()
    summary["time_s"] = time.perf_counter() - t_start
    _report(summary, as_json)


def _renders(scene, shading, tessellation, samples, cull):
    """(images, seconds per strategy, RasterScene) of one scene."""
    import time
    from brdfviz.raster import RasterScene
    n = tessellation[0] if tessellation else None
    rs = RasterScene(scene, tessellation=n, samples=samples, cull=cull)
    names = ("flat", "gouraud", "phong") if shading == "all" else (shading,)
    images, times = [], {}
    for name in names:
        t0 = time.perf_counter()
        images.append(rs.render(name))
        times[name] = time.perf_counter() - t0
    return images, times, rs


def _render(scene, shading, tessellation, samples, cull, out, suffix, summary):
    import numpy as np
    from brdfviz.images import image_writer
    images, times, rs = _renders(scene, shading, tessellation, samples, cull)
    names = list(times)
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
        "path": out, "kind": "render", "shading": names, "format": suffix.lstrip("."),
        "size": [image.shape[1], image.shape[0]], "contents": what,
        "triangles": rs.triangles, "tessellation": tessellation[0] if tessellation else None,
        "cull": cull, "render_s": times,
        "radiance": {"min": float(image.min()), "max": float(image.max())}})
    return write


def _sheet(scenes, labels, shading, tessellation, samples, cull, out, summary):
    """A PNG contact sheet: a row per scene (material), a labelled tile per strategy."""
    from brdfviz.images import encode_render, write_png_atomic
    from brdfviz.plots.contact import contact_sheet
    tiles, captions, times, lo, hi = [], [], {}, float("inf"), -float("inf")
    for scene, label in zip(scenes, labels):
        images, t, rs = _renders(scene, shading, tessellation, samples, cull)
        tiles += [encode_render(im, scene) for im in images]
        captions += [f"{label}\n{name}" for name in t]
        times[label] = t
        lo = min([lo] + [float(im.min()) for im in images])
        hi = max([hi] + [float(im.max()) for im in images])
    names = list(times[labels[0]])
    sheet = contact_sheet(tiles, captions, columns=len(names),
                          title=f"{len(scenes)} materials, {' | '.join(names)} shading, "
                                f"{rs.triangles} triangles",
                          subtitle=f"{os.path.basename(scenes[0].source)}: the scene's lights; "
                                   f"exposure {scenes[0].exposure:+g} EV")
    summary["outputs"].append({
        "path": out, "kind": "sheet", "shading": names, "format": "png",
        "size": [sheet.shape[1], sheet.shape[0]], "tiles": len(tiles),
        "contents": f"8-bit sRGB, exposure {scenes[0].exposure:+g} EV",
        "triangles": rs.triangles, "tessellation": tessellation[0] if tessellation else None,
        "cull": cull, "render_s": times, "radiance": {"min": lo, "max": hi}})
    return lambda: write_png_atomic(out, sheet)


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
        if o["kind"] == "sheet":
            w, h = o["size"]
            click.echo(f"wrote {o['path']}: {w}x{h} sheet of {o['tiles']} tiles "
                       f"({len(o['render_s'])} materials x {' | '.join(o['shading'])}), "
                       f"{o['triangles']} triangles each, {o['contents']}")
            continue
        if o["kind"] == "render":
            w, h = o["size"]
            ms = ", ".join(f"{k} {1e3 * v:.0f} ms" for k, v in o["render_s"].items())
            click.echo(f"wrote {o['path']}: {w}x{h} {' | '.join(o['shading'])}, "
                       f"{o['triangles']} triangles, {o['contents']} ({ms}; from 512x512 "
                       f"pixels up, the first render includes loading numba's kernels)")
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
