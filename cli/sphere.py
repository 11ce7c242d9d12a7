"""``brdfviz sphere``: render a scene's spheres, a contact sheet of light directions, or a GIF."""

import math
import os

import click

from .options import (STOPS, Size, build_materials, json_option, material_options, output_check,
                      renamed, scene_and_model)

OUT_SUFFIXES = (".png", ".exr", ".npy", ".gif")
MAX_SWEEP = 360                 # directions of a sheet or frames of an animation
ANIMATE_FRAMES = 36             # a .gif without --sweep / --light-dirs: φ = 0, 10, ..., 350
DEFAULT_RING_THETA = 60.0


class LightDirs(click.ParamType):
    """``THETA,PHI;THETA,PHI;...`` in degrees, θ in [0, 180], φ any finite number."""

    name = "THETA,PHI;..."

    def convert(self, value, param, ctx):
        if isinstance(value, list):
            return value
        text = str(value).strip()
        items = [item.strip() for item in text.split(";")]
        if len(items) > 1 and items[-1] == "":
            items.pop()                     # a trailing ';' is allowed
        if not text or any(item == "" for item in items):
            self.fail(f"{value!r} has an empty direction; write THETA,PHI pairs in degrees "
                      f"separated by ';', e.g. \"0,0;60,90;90,180\"", param, ctx)
        dirs = []
        for item in items:
            parts = [p.strip() for p in item.split(",")]
            try:
                theta, phi = (float(p) for p in parts) if len(parts) == 2 else (None, None)
            except ValueError:
                theta = None
            if theta is None:
                self.fail(f"{item!r} is not THETA,PHI (two numbers in degrees); write pairs "
                          f"separated by ';', e.g. \"0,0;60,90;90,180\"", param, ctx)
            if not (math.isfinite(theta) and math.isfinite(phi)):
                self.fail(f"{item!r} has a NaN or infinite angle; give finite degrees",
                          param, ctx)
            if not 0 <= theta <= 180:
                self.fail(f"θ={theta:g} in {item!r} is out of range; θ is the angle from the "
                          f"view axis, in [0, 180] degrees", param, ctx)
            dirs.append((theta, phi))
        if len(dirs) > MAX_SWEEP:
            self.fail(f"{len(dirs)} directions is too many; give at most {MAX_SWEEP}",
                      param, ctx)
        return dirs


@click.command("sphere", short_help="Render lit spheres: an image, a sheet of materials or "
                                    "light directions, or a GIF.")
@click.argument("scene_arg", required=False, metavar="[SCENE.toml]")
@material_options(many=True)
@click.option("--scene", "scene_opt", metavar="SCENE.toml",
              help="The scene file (the same as giving SCENE.toml as the first argument).")
@click.option("--out", "out", required=True, metavar="FILE.{png,exr,npy,gif}",
              help="Where to write. .png: 8-bit sRGB with --exposure; .exr: float32 linear "
                   "R, G, B (linear sRGB, also for spectral scenes); .npy: float32 (H, W, C) "
                   "linear radiance, the raw channels (C bands for a spectral scene); .gif: a "
                   "looping animation of the light going round. With several materials, "
                   "--sweep or --light-dirs: a PNG contact sheet.")
@click.option("--samples", type=click.IntRange(1, 16), metavar="K",
              help="K x K stratified samples per pixel (anti-aliasing); default: the scene's "
                   "[render] samples.")
@click.option("--size", type=Size(), metavar="WxH",
              help="Image (or tile) size in pixels instead of the camera's width and height.")
@click.option("--exposure", type=STOPS, metavar="EV",
              help="Exposure in stops for PNG and GIF output (x 2**EV before sRGB encoding); "
                   "default: the scene's [render] exposure.")
@click.option("--light-dirs", "light_dirs", type=LightDirs(), metavar="THETA,PHI;...",
              help="A contact sheet: one tile per directional light from (θ, φ) in degrees: θ "
                   "from the view axis (0 head-on, 90 from the side, 180 from behind), φ about "
                   "it from the camera's right (0) toward its up (90).")
@click.option("--sweep", type=int, metavar="N",
              help=f"A contact sheet of N lights on a ring about the view axis: θ = "
                   f"--sweep-theta, φ = 0, 360/N, ... degrees (N in [1, {MAX_SWEEP}]).")
@click.option("--sweep-theta", "sweep_theta", type=float, default=DEFAULT_RING_THETA,
              show_default=True, metavar="DEG",
              help="θ of the --sweep ring (and of the ring of a .gif), in [0, 180].")
@click.option("--fps", type=click.FloatRange(1, 100), default=12.5, show_default=True,
              metavar="FPS",
              help="Frames per second of a .gif.")
@renamed("--animate", "--out FILE.gif",
         f"a looping animation: {ANIMATE_FRAMES} frames of the light going round, or one per "
         f"direction of --sweep / --light-dirs")
@json_option
def command(scene_arg, model, params, materials, scene_opt, out, samples, size, exposure,
            light_dirs, sweep, sweep_theta, fps, as_json):
    """Render the spheres of a scene file as an image, a contact sheet or an animation.

    SCENE.toml defaults to the built-in data/scenes/default.toml. MODEL -p NAME=VALUE or
    --material replaces the material of every sphere (in a spectral scene its colours are
    turned into spectra as a scene file's [r, g, b] would be); MODEL may be a table
    (.binary, .csv, .npz). Several materials (MODEL and each --material) make a PNG sheet
    of one labelled tile per material under the same light. Images are linear radiance,
    row 0 at the top; PNG and GIF are sRGB-encoded with the exposure.

    With --sweep N or --light-dirs the scene's lights are replaced by one directional light
    per tile, of the irradiance of the scene's first light (its ambient light is kept), and
    --out is a PNG contact sheet of labelled tiles (a row per material), or a .gif of one
    frame per direction.

    \b
    Examples:
      brdfviz sphere --out sphere.png
      brdfviz sphere data/scenes/three-lights.toml --samples 3 --out three.exr
      brdfviz sphere lambert -p reflectance=0.8 --sweep 16 --size 256x256 --out sheet.png
      brdfviz sphere --material data/materials/gold.toml --light-dirs "0,0;60,90;90,180" --out g.png
      brdfviz sphere --material data/materials/gold.toml --material data/materials/clay.toml \\
          --out pair.png
      brdfviz sphere plastic.binary --out measured.png
      brdfviz sphere data/scenes/colorchecker-spectral.toml --out cc.npy --json
      brdfviz sphere phong -p kd=0.15 -p ks=0.3 -p p=50 --out spin.gif
    """
    import time
    t_start = time.perf_counter()

    scene_path, model = scene_and_model(scene_arg, model, scene_opt)
    if light_dirs is not None and sweep is not None:
        raise click.UsageError("give --sweep N or --light-dirs, not both")
    if sweep is not None and not 1 <= sweep <= MAX_SWEEP:
        raise click.BadParameter(f"{sweep} is not a number of directions in [1, {MAX_SWEEP}]",
                                 param_hint="'--sweep'")
    if not (math.isfinite(sweep_theta) and 0 <= sweep_theta <= 180):
        raise click.BadParameter(f"{sweep_theta:g} is not an angle from the view axis in "
                                 f"[0, 180] degrees", param_hint="'--sweep-theta'")
    suffix = output_check(out, OUT_SUFFIXES, "--out")
    animate = suffix == ".gif"
    sheet = (light_dirs is not None or sweep is not None) and not animate
    if sheet and suffix != ".png":
        raise click.BadParameter(f"{out}: a contact sheet (--sweep / --light-dirs) is "
                                 f"written as PNG (or .gif, an animation); give a .png file",
                                 param_hint="'--out'")
    if exposure is not None and suffix not in (".png", ".gif"):
        raise click.BadParameter(f"applies to PNG and GIF output only; {out} is linear "
                                 f"{suffix.lstrip('.').upper()} (scale it yourself)",
                                 param_hint="'--exposure'")

    base, overrides = _scene(scene_path, model, params, materials, size)
    several = len(overrides) > 1
    if several and suffix != ".png":
        raise click.BadParameter(f"{out}: {len(overrides)} materials make a PNG sheet, side by "
                                 f"side under the same light; give a .png file",
                                 param_hint="'--out'")
    from brdfviz.scene_file import scene_with
    scenes = [scene_with(base, material=b) for _, b in overrides] or [base]
    ev = base.exposure if exposure is None else exposure
    k = base.samples if samples is None else samples
    dirs = light_dirs
    if sweep is not None or (animate and not dirs):
        from brdfviz.plots.contact import ring_directions
        dirs = ring_directions(sweep or ANIMATE_FRAMES, sweep_theta)
    cam = base.camera
    count = len(scenes) * (len(dirs) if dirs else 1)
    from brdfviz.scene import MAX_PIXELS
    if count * cam.width * cam.height > MAX_PIXELS:
        raise click.UsageError(f"{count} images of {cam.width}x{cam.height} are "
                               f"{count * cam.width * cam.height} pixels; at most {MAX_PIXELS} "
                               f"are allowed: use a smaller --size or fewer directions")

    described = [_described(b, base) for _, b in overrides]
    summary = {"scene": base.source, "mode": base.mode, "channels": base.channels,
               "size": [cam.width, cam.height], "samples": k, "exposure": ev,
               "material": (described[0] if len(described) == 1 else described or None),
               "outputs": []}
    if animate:
        write, stats = _animation(scenes[0], k, dirs, out, ev, fps, summary)
    elif sheet or several:
        write, stats = _sheet(scenes, [lab for lab, _ in overrides], k, dirs, out, ev,
                              described, summary)
    else:
        write, stats = _render(scenes[0], k, out, suffix, ev, summary)
    write()                             # everything is rendered before anything is written
    summary["light_dirs_deg"] = [list(d) for d in dirs] if dirs else None
    summary["radiance"] = {"min": stats["min"], "max": stats["max"], "unit": "W/(m² sr)"}
    summary["time_s"] = {"render": stats["render_s"], "total": time.perf_counter() - t_start}
    _report(summary, as_json)


def _scene(path, model, params, materials, size):
    """The scene (resized) and the replacing materials [(label, BRDF), ...] (none: the scene's
    own), built before the scene is read so that their errors come first. A scene without
    spheres is an error; one with meshes too, a warning (they are the rasterizer's)."""
    import warnings
    from brdfviz.errors import BrdfvizWarning
    from brdfviz.scene import default_scene_path
    from brdfviz.scene_file import load_scene, scene_with

    overrides = []
    if model is not None or materials or params:
        overrides = build_materials(model, params, materials)
    scene = scene_with(load_scene(default_scene_path() if path is None else path), size=size)
    meshes = len(scene.meshes)
    if not scene.spheres:
        raise click.UsageError(f"{scene.source} has no spheres to ray-cast"
                               + (f"; its {meshes} mesh object(s) are drawn by 'brdfviz raster'"
                                  if meshes else ""))
    if meshes:
        warnings.warn(BrdfvizWarning(f"{scene.source}: its {meshes} mesh object(s) are not "
                                     f"drawn; 'brdfviz sphere' ray-casts the spheres only "
                                     f"('brdfviz raster' draws both)"))
    return scene, overrides


def _described(brdf, scene):
    """The text of a replacing material: its model and parameters (and the bands it became)."""
    from brdfviz_cli.output import describe
    text = describe(brdf)
    if scene.mode == "spectral":
        text += f" (as {scene.channels} spectral bands)"
    return text


def _render(scene, k, out, suffix, ev, summary):
    """(write, stats) of a single render to ``out``."""
    import time
    from brdfviz.sphere import render_sphere
    from brdfviz.images import image_writer
    t0 = time.perf_counter()
    image = render_sphere(scene, samples=k)
    t_render = time.perf_counter() - t0
    write, what = image_writer(out, suffix, image, scene, ev)
    cam = scene.camera
    summary["outputs"].append({"path": out, "kind": "render", "format": suffix.lstrip("."),
                               "size": [cam.width, cam.height], "contents": what})
    return write, {"min": float(image.min()), "max": float(image.max()), "render_s": t_render}


def _title(scene, described):
    if len(described) == 1:
        return f"material: {described[0]}"
    if described:
        return f"{len(described)} materials, under the same light"
    from brdfviz_cli.output import describe
    names = {}
    for s in scene.spheres:
        names.setdefault(s.material, s.brdf)
    if len(names) == 1 and scene.mode == "rgb":
        (name, brdf), = names.items()
        return f"material {name}: {describe(brdf)}"
    return "materials: " + ", ".join(f"{n} ({b.name})" for n, b in names.items())


def _subtitle(scene, ev):
    import numpy as np
    from brdfviz.sphere import sweep_irradiance
    e = np.asarray(sweep_irradiance(scene), dtype=float)
    if scene.mode == "rgb":
        strength = (f"{e[0]:.3g}" if np.allclose(e, e[0]) else
                    ",".join(f"{x:.3g}" for x in e)) + " W/m²"
    else:
        from brdfviz.spectra import bands_to_xyz
        strength = (f"of the first light's spectrum (Y = "
                    f"{float(bands_to_xyz(e, scene.bands)[1]):.3g})")
    return (f"{os.path.basename(scene.source)}: one directional light per tile, irradiance "
            f"{strength}; θ from the view axis, φ from the camera's right toward its up; "
            f"exposure {ev:+g} EV")


def _columns(dirs, materials):
    """Columns of a sheet: a row per material of a direction each; several materials under
    the scene's lights side by side (up to 6 a row); else the contact sheet's own layout."""
    if materials == 1:
        return None
    return len(dirs) if dirs else min(materials, 6)


def _sheet(scenes, labels, k, dirs, out, ev, described, summary):
    """(write, stats) of a contact sheet to ``out``: a row of tiles per scene (one per
    material), one tile per direction of ``dirs`` (None: the scene's own lights)."""
    import time
    from brdfviz.images import encode_render, write_png_atomic
    from brdfviz.plots.contact import contact_sheet, direction_label, sweep_tiles
    from brdfviz.sphere import render_sphere
    tiles, captions = [], []
    stats = {"min": math.inf, "max": -math.inf, "render_s": 0.0}
    for scene, label in zip(scenes, labels or [None]):
        head = [label] if label and len(scenes) > 1 else []
        if dirs:
            row, st = sweep_tiles(scene, dirs, samples=k, exposure=ev)
            captions += ["\n".join(head + [direction_label(t, p)]) for t, p in dirs]
        else:
            t0 = time.perf_counter()
            image = render_sphere(scene, samples=k)
            st = {"min": float(image.min()), "max": float(image.max()),
                  "render_s": time.perf_counter() - t0}
            row = [encode_render(image, scene, ev)]
            captions += head
        tiles += row
        stats = {"min": min(stats["min"], st["min"]), "max": max(stats["max"], st["max"]),
                 "render_s": stats["render_s"] + st["render_s"]}
    subtitle = _subtitle(scenes[0], ev) if dirs else (
        f"{os.path.basename(scenes[0].source)}: the scene's lights; exposure {ev:+g} EV")
    sheet = contact_sheet(tiles, captions or None, title=_title(scenes[0], described),
                          subtitle=subtitle, columns=_columns(dirs, len(scenes)))
    summary["outputs"].append({"path": out, "kind": "contact sheet", "format": "png",
                               "size": [sheet.shape[1], sheet.shape[0]], "tiles": len(tiles),
                               "contents": f"8-bit sRGB, exposure {ev:+g} EV"})
    return (lambda: write_png_atomic(out, sheet)), stats


def _animation(scene, k, dirs, path, ev, fps, summary):
    """(write, stats) of a GIF of one frame per direction of ``dirs``."""
    from brdfviz.images import write_gif_atomic
    from brdfviz.plots.contact import direction_label, label_frame, sweep_tiles
    tiles, stats = sweep_tiles(scene, dirs, samples=k, exposure=ev)
    frames = [label_frame(t, direction_label(th, ph)) for t, (th, ph) in zip(tiles, dirs)]
    cam = scene.camera
    summary["outputs"].append({"path": path, "kind": "animation", "format": "gif",
                               "size": [cam.width, cam.height], "frames": len(frames),
                               "contents": f"8-bit sRGB, exposure {ev:+g} EV, {fps:g} fps, "
                                           f"looping"})
    return (lambda: write_gif_atomic(path, frames, duration_ms=round(1000 / fps))), stats


def _report(summary, as_json):
    from brdfviz_cli.output import echo_json
    if as_json:
        echo_json(summary)
        return
    r = summary["radiance"]
    for o in summary["outputs"]:
        w, h = o["size"]
        if o["kind"] == "render":
            what = f"{w}x{h} render, {o['contents']}"
        elif o["kind"] == "contact sheet":
            what = (f"contact sheet of {o['tiles']} tiles of {summary['size'][0]}x"
                    f"{summary['size'][1]} ({w}x{h} px), {o['contents']}")
        else:
            what = f"{o['frames']} frames of {w}x{h}, {o['contents']}"
        click.echo(f"wrote {o['path']}: {what}")
    click.echo(f"{summary['mode']} mode, {summary['channels']} channels, "
               f"{summary['samples']}x{summary['samples']} samples per pixel; radiance "
               f"{r['min']:.4g} .. {r['max']:.4g} W/(m² sr); rendered in "
               f"{summary['time_s']['render']:.2f} s ({summary['time_s']['total']:.2f} s in all)")
