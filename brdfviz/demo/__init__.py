"""A tour of what the toolkit can do so far, written to a directory (``brdfviz demo --out DIR``).

Files written:

- ``models.md`` and ``models.json``: every model with its parameters, defaults, units, ranges.
- ``albedo.csv``: directional albedo ρ(θi) by quadrature for the demo models at
  θi = 0, 1, ..., 89 degrees, in *wide* format: the first column ``theta_i_deg``, then one
  column per model and channel named ``<key>_R``, ``<key>_G``, ``<key>_B`` (keys below).
- ``albedo.png``: the same curves against incidence angle with the white-furnace line ρ = 1.
- ``sweep_lambert.png`` and ``sweep_glossy.png``: the lecture's contact sheet, a Lambertian and
  a glossy (the lecture's Phong) sphere under one directional light per tile, θ = 30, 60, 90,
  120° from the view axis (rows) and φ = 0, 90, 180, 270° about it (columns).
- ``lights.png``: one plastic sphere under a directional, a point and a spot light from the
  same side, each alone (three renders side by side, labelled).
- ``rgb_vs_spectral.png``: ``data/scenes/colorchecker-spectral.toml`` rendered in RGB mode and in
  spectral mode (16 bands), and the CIEDE2000 difference between them per pixel.
- ``README.md``: this list, the exact parameters of every curve and how they were computed.

:func:`run_demo` runs the parts in one process per core (:data:`PARTS`; the bench section as
one task per study), so that on a first run the processes compile their kernels side by side;
the files are the same as from one process, only the bench's timings differ.
"""

import math
import os

from ..brdf import make_brdf
from ..files import DATA_DIR, jsonable, output_directory, write_text_atomic
from ..images import encode_render, save_figure, to_linear_srgb, write_png_atomic
from ..materials import format_model_table, model_catalog
from ..plots.albedo import plot_albedo
from ..plots.contact import contact_sheet, direction_label, grid_directions, sweep_tiles
from ..radiometry import albedo
from ..scene_file import scene_from_dict
from ..spectra.bands import bands_to_xyz
from ..spectra.colorimetry import delta_e_2000, encode_srgb8, linear_srgb_to_xyz
from ..sphere import render_sphere

#: (key, legend label, model name, parameters) of the curves in albedo.csv / albedo.png
DEMO_MODELS = (
    ("phong", "lecture Phong  kd=0.2 ks=0.5 p=20", "phong", {"kd": 0.2, "ks": 0.5, "p": 20}),
    ("phong_normalized", "Phong normalized  ρd=0.5 ρs=0.4 n=20", "phong-normalized",
     {"reflectance": 0.5, "specular": 0.4, "n": 20}),
    ("ct_ggx", "Cook-Torrance GGX α=0.3, F=1", "cook-torrance",
     {"distribution": "ggx", "alpha": 0.3}),
    ("ct_ggx_plastic", "Cook-Torrance GGX α=0.3, Schlick f0=0.04 + ρd=0.5", "cook-torrance",
     {"distribution": "ggx", "alpha": 0.3, "fresnel": "schlick", "f0": 0.04,
      "reflectance": 0.5}),
    ("oren_nayar", "Oren-Nayar  ρ=0.8 σ=30°", "oren-nayar", {"reflectance": 0.8, "sigma": 30}),
    ("lambert", "Lambert  ρd=0.8", "lambert", {"reflectance": 0.8}),
)

THETA_DEG = tuple(range(90))


def demo_albedo(theta_deg=THETA_DEG, method="quadrature"):
    """``[(key, label, brdf, Albedo), ...]`` for :data:`DEMO_MODELS` at ``theta_deg``."""
    import numpy as np
    theta = np.radians(np.asarray(theta_deg, dtype=float))
    out = []
    for key, label, name, params in DEMO_MODELS:
        brdf = make_brdf(name, **params)
        out.append((key, label, brdf, albedo(brdf, theta, method=method)))
    return out


def albedo_csv(results):
    """Wide CSV text: ``theta_i_deg`` then ``<key>_<channel>`` columns (see module doc)."""
    import numpy as np
    theta = np.degrees(results[0][3].theta_i)
    header, columns = ["theta_i_deg"], [theta]
    for key, _, brdf, alb in results:
        value = np.asarray(alb.value).reshape(len(theta), -1)
        names = "RGB" if value.shape[1] == 3 else [f"ch{i}" for i in range(value.shape[1])]
        for c in range(value.shape[1]):
            header.append(f"{key}_{names[c]}")
            columns.append(value[:, c])
    rows = [",".join(header)]
    for i in range(len(theta)):
        rows.append(",".join(f"{col[i]:.10g}" for col in columns))
    return "\n".join(rows) + "\n"


# -- lit spheres ----------------------------------------------------------------------------

SWEEP_THETAS = (30, 60, 90, 120)        #: rows of the sweep sheets, degrees from the view axis
SWEEP_PHIS = (0, 90, 180, 270)          #: columns: from the right, top, left, bottom
SWEEP_TILE = 160                        #: pixels per side of a sweep tile
#: (file, title, material) of the sweep sheets
SWEEP_SHEETS = (
    ("sweep_lambert.png", "Lambertian sphere, ρd = 0.8, lit from different directions",
     {"model": "lambert", "reflectance": 0.8}),
    ("sweep_glossy.png", "Glossy sphere (the lecture's Phong: kd = (0.12, 0.1, 0.08), "
                         "ks = 0.25, p = 40) lit from different directions",
     {"model": "phong", "kd": [0.12, 0.1, 0.08], "ks": 0.25, "p": 40, "ka": [0.4, 0.35, 0.3]}),
)
SWEEP_IRRADIANCE = math.pi              #: W/m²: a white Lambertian facing the light gives 1
SCENES_DIR = os.fspath(DATA_DIR / "scenes")
MATERIALS_DIR = os.fspath(DATA_DIR / "materials")


def _sphere_scene(material, size, *, lights=(), ambient=0.03, samples=2):
    d = {"camera": {"type": "orthographic", "view_width": 2.3, "width": size, "height": size},
         "objects": [{"type": "sphere", "material": "m"}],
         "materials": {"m": material}, "lights": list(lights),
         "render": {"samples": samples}}
    if ambient:
        d["ambient"] = {"color": ambient}
    return scene_from_dict(d, "demo", base_dir=SCENES_DIR)


def demo_sweep_sheets(outdir, written):
    """Write the two sweep contact sheets (see the module docstring)."""
    dirs = grid_directions(SWEEP_THETAS, SWEEP_PHIS)
    for name, title, material in SWEEP_SHEETS:
        scene = _sphere_scene(material, SWEEP_TILE)
        tiles, _ = sweep_tiles(scene, dirs, irradiance=SWEEP_IRRADIANCE)
        sheet = contact_sheet(
            tiles, [direction_label(t, p) for t, p in dirs], title=title, columns=len(SWEEP_PHIS),
            subtitle=f"one directional light per tile, E = π W/m² (white); rows θ = "
                     f"{', '.join(map(str, SWEEP_THETAS))}° from the view axis, columns φ = "
                     f"{', '.join(map(str, SWEEP_PHIS))}° (from the right, top, left, bottom); "
                     f"ambient c_a = 0.03; orthographic camera, 2 x 2 samples per pixel, "
                     f"exposure 0")
        path = os.path.join(outdir, name)
        write_png_atomic(path, sheet)
        written.append(path)


#: the three lights of lights.png: all from the upper right front, as bright at the centre
LIGHT_DIR = (1 / math.sqrt(3), 1 / math.sqrt(3), 1 / math.sqrt(3))
LIGHT_DISTANCE = 2.5                    #: of the point and spot light from the centre
LIGHT_IRRADIANCE = math.pi              #: W/m² at the sphere's centre for all three


def demo_lights(outdir, written):
    """Write lights.png: one sphere under a directional, a point and a spot light."""
    position = [LIGHT_DISTANCE * c for c in LIGHT_DIR]
    toward = [-c for c in LIGHT_DIR]
    intensity = LIGHT_IRRADIANCE * LIGHT_DISTANCE ** 2
    cases = [
        ({"type": "directional", "direction": toward, "irradiance": LIGHT_IRRADIANCE},
         "directional light\nE = π W/m² from (1, 1, 1)\nparallel rays: half the sphere lit"),
        ({"type": "point", "position": position, "intensity": intensity},
         f"point light, I = {intensity:.3g} W/sr\nat {LIGHT_DISTANCE:g} (1, 1, 1)/√3: "
         f"E = I cos θ / d²\nnear side brighter, less than half lit"),
        ({"type": "spot", "position": position, "direction": toward, "intensity": intensity,
          "cone_deg": 22, "exponent": 20},
         f"spot light, the same point light\naimed at the centre: I (−L·d)^20\n"
         f"cut off at θmax = 22°"),
    ]
    material = {"file": os.path.join(MATERIALS_DIR, "plastic.toml")}
    tiles, labels = [], []
    for light, label in cases:
        scene = _sphere_scene(material, 256, lights=[light], ambient=0.02)
        tiles.append(encode_render(render_sphere(scene), scene))
        labels.append(label)
    sheet = contact_sheet(tiles, labels, columns=3,
                          title="Directional, point and spot light on the same sphere",
                          subtitle="red plastic (data/materials/plastic.toml: Lambert ρd = "
                                   "(0.6, 0.08, 0.05) + GGX α = 0.15, η = 1.5); each light "
                                   "brings E = π W/m² at the sphere's centre from the upper "
                                   "right front; ambient 0.02; exposure 0")
    path = os.path.join(outdir, "lights.png")
    write_png_atomic(path, sheet)
    written.append(path)


def rgb_and_spectral(path=None):
    """The colorchecker scene rendered in RGB mode and in spectral mode, as linear sRGB, and
    the CIEDE2000 per pixel: ``(scene_spectral, rgb_image, spectral_as_srgb, delta_e, hit)``.

    The RGB-mode scene is the same file with ``[render] mode = "rgb"`` (patch names become
    :func:`brdfviz.spectra.rgb_of_reflectance`, light spectra :func:`rgb_of_light`). ΔE2000 is
    between the XYZ of the two renders (D65 white of Y = 1), at pixels either render hits.
    """
    import tomllib

    import numpy as np
    path = path or os.path.join(SCENES_DIR, "colorchecker-spectral.toml")
    with open(path, "rb") as fh:
        d = tomllib.load(fh)
    base = os.path.dirname(path)
    spectral = scene_from_dict(d, path, base_dir=base)
    d_rgb = {**d, "render": {k: v for k, v in d.get("render", {}).items() if k != "bands"}}
    d_rgb["render"]["mode"] = "rgb"
    rgb = scene_from_dict(d_rgb, f"{path} (mode = rgb)", base_dir=base)
    img_rgb = render_sphere(rgb)
    img_spec = render_sphere(spectral)
    hit = (img_rgb.max(axis=-1) > 0) | (img_spec.max(axis=-1) > 0)
    de = delta_e_2000(linear_srgb_to_xyz(img_rgb), bands_to_xyz(img_spec, spectral.bands))
    de = np.where(hit, de, np.nan)
    return spectral, img_rgb, to_linear_srgb(img_spec, spectral), de, hit


def demo_rgb_vs_spectral(outdir, written):
    """Write rgb_vs_spectral.png (see the module docstring)."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    scene, rgb, spec, de, hit = rgb_and_spectral()
    cam = scene.camera
    fig = Figure(figsize=(8.0, 7.4), dpi=120, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1)
    ev = scene.exposure
    for ax, img, text in ((axes[0], rgb, "RGB mode: 3 channels, linear sRGB (patch "
                                          "reflectances and light spectra reduced to RGB)"),
                          (axes[1], spec, f"spectral mode: {scene.bands.n} bands of "
                                          f"{scene.bands.widths[0]:g} nm, then CIE XYZ, then "
                                          f"linear sRGB")):
        ax.imshow(encode_srgb8(img, ev))
        ax.set_title(text, fontsize=9)
        ax.set_axis_off()
    ax = axes[2]
    import matplotlib
    cmap = matplotlib.colormaps["magma"].with_extremes(bad="black")
    im = ax.imshow(de, cmap=cmap, vmin=0, interpolation="nearest")
    fig.colorbar(im, ax=ax, shrink=0.9, label="ΔE2000")
    half = cam.view_width / 2                     # orthographic: world x of the columns
    xs = np.array([(sp.center[0] / half + 1) / 2 * cam.width for sp in scene.spheres])
    owner = np.argmin(np.abs((np.arange(cam.width) + 0.5)[:, None] - xs[None, :]), axis=1)
    names = []
    for i, sp in enumerate(scene.spheres):        # each column goes to the nearest sphere
        vals = de[:, owner == i][hit[:, owner == i]]
        names.append(f"{sp.material}: mean {np.mean(vals):.2f}, max {np.max(vals):.2f}"
                     if vals.size else sp.material)
    ticks = xs
    ax.set_xticks(ticks, names, fontsize=8)
    ax.set_yticks([])
    ax.tick_params(length=0)
    for spine in ax.spines.values():
        spine.set_visible(False)
    all_de = de[hit]
    ax.set_title(f"CIEDE2000 between them per pixel: mean {np.mean(all_de):.2f}, "
                 f"95th percentile {np.percentile(all_de, 95):.2f}, max {np.max(all_de):.2f}",
                 fontsize=9)
    fig.suptitle(f"RGB against spectral rendering: {os.path.basename(scene.source)}\n"
                 f"ColorChecker patches under a D65 key light and a 3200 K fill; exposure "
                 f"{ev:+g} EV", fontsize=10)
    path = os.path.join(outdir, "rgb_vs_spectral.png")
    save_figure(fig, path)
    written.append(path)


#: demo sections added by later issues: ``(module, function)``; each function takes the output
#: directory and returns ``[(path, description), ...]`` for the files it wrote (README rows)
SECTIONS = (
    (".fit", "demo_fit"),
    (".lobes", "demo_lobes"),
    (".bench", "demo_bench"),
    (".raster", "demo_raster"),
    (".sampling", "demo_sampling"),
)


def run_sections(outdir, sections=SECTIONS):
    """Run each of ``sections`` (see :data:`SECTIONS`) into ``outdir``; their README rows."""
    import importlib
    rows = []
    for module, function in sections:
        rows += getattr(importlib.import_module(module, __package__), function)(outdir)
    return rows


def _readme(curves, written, rows=()):
    lines = ["# brdfviz demo", "",
             "Written by `brdfviz demo` (`brdfviz.demo.run_demo`).", "",
             "| file | contents |", "|---|---|",
             "| models.md, models.json | every model, its parameters, defaults, units, ranges |",
             "| albedo.csv | directional albedo ρ(θi), θi = 0..89°, wide format: `theta_i_deg`, "
             "then `<key>_R`, `<key>_G`, `<key>_B` per model |",
             "| albedo.png | the same curves with the white-furnace line ρ = 1 |",
             "| sweep_lambert.png, sweep_glossy.png | a Lambertian and a glossy (lecture "
             "Phong) sphere under one directional light per tile, θ = 30..120° (rows), "
             "φ = 0..270° (columns) |",
             "| lights.png | one plastic sphere under a directional, a point and a spot light "
             "from the same side, each bringing E = π W/m² at its centre |",
             "| rgb_vs_spectral.png | data/scenes/colorchecker-spectral.toml in RGB mode and "
             "in spectral mode (16 bands), and their CIEDE2000 per pixel |",
             *(f"| {os.path.basename(path)} | {text} |" for path, text in rows), "",
             "## Curves", "",
             "| key | label | model and parameters (all values, defaults included) | "
             "method | BRDF evaluations per angle (max) |", "|---|---|---|---|---|"]
    lines += curves
    lines += ["", "ρ(θi) = ∫ f_r(wi, wo) cos θo dωo over the upper hemisphere: the fraction of "
              "light arriving from θi that is reflected. A model that conserves energy stays at "
              "or below 1 (the white-furnace test); the lecture's Phong divides its specular term "
              "by cos θi and so exceeds 1 towards grazing incidence.", ""]
    return "\n".join(lines)


def _curve_rows(results):
    """The README's table rows of the albedo curves of :func:`demo_albedo`."""
    lines = []
    for key, label, brdf, alb in results:
        params = ", ".join(f"{k}={_short(v)}" for k, v in brdf.to_dict().items()
                           if k != "model")
        lines.append(f"| `{key}` | {label} | `{brdf.name}`: {params} | {alb.method} | "
                     f"{alb.evaluations} |")
    return lines


def _short(v):
    if isinstance(v, list) and v and all(x == v[0] for x in v):
        v = v[0]
    return f"{v:g}" if isinstance(v, float) else str(v)


def demo_core(outdir, written):
    """Write models.md, models.json, albedo.csv and albedo.png; the README's curve rows."""
    import json

    def put(name, text):
        path = os.path.join(outdir, name)
        write_text_atomic(path, text)
        written.append(path)

    catalog = model_catalog()
    put("models.md", format_model_table(catalog, style="markdown"))
    put("models.json", json.dumps(jsonable({"models": catalog}), indent=2, ensure_ascii=False)
        + "\n")
    results = demo_albedo()
    put("albedo.csv", albedo_csv(results))
    fig = plot_albedo([(label, alb) for _, label, _, alb in results],
                      title="Directional albedo against incidence angle: the white-furnace test\n"
                            "(quadrature, θi = 0, 1, ..., 89°)")
    png = os.path.join(outdir, "albedo.png")
    save_figure(fig, png)
    written.append(png)
    return _curve_rows(results)


#: the parts of the demo in the order of its files: the functions of this module that take the
#: output directory and the list of paths written, then the :data:`SECTIONS`
PARTS = ("demo_core", "demo_sweep_sheets", "demo_lights", "demo_rgb_vs_spectral", *SECTIONS)
#: the order in which the parallel demo's processes start its tasks (the parts, the bench
#: section as one task per study: ``bench:<study>``): the longest first, as measured on a first
#: run (empty numba cache, where compiling their kernels takes most of the time), so that the
#: last tasks to start are short ones and the processes finish together; except the stability
#: study, last: it evaluates every model's kernels (in a process of its own) and, started third,
#: compiled some of them at the same time as the other tasks did (on two first runs under load,
#: one variant compiled twice, 9 s, and three, 59 s), where last it finds all of them in
#: numba's cache (it then takes 3.6 s)
LONGEST_FIRST = ("bench:precision", "demo_core", "bench:shading",
                 "bench:albedo", ".fit", ".sampling", "bench:sampling", "demo_lights", ".lobes",
                 "demo_rgb_vs_spectral", "bench:spectral", "bench:tabulated",
                 "demo_sweep_sheets", ".raster", "bench:plan", "bench:stability")


def run_part(part, outdir):
    """Run one of :data:`PARTS` into ``outdir``: ``(paths written, README rows, curve rows)``."""
    import importlib
    if isinstance(part, tuple):
        rows = getattr(importlib.import_module(part[0], __package__), part[1])(outdir)
        return [path for path, _ in rows], rows, []
    written = []
    curves = globals()[part](outdir, written)
    return written, [], curves or []


def default_jobs():
    """Processes for :func:`run_demo`: one per core this process may use, at most four."""
    return max(1, min(4, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                      else os.cpu_count() or 1))


def run_demo(outdir, jobs=None):
    """Write the demo files (see the module docstring) into ``outdir``, creating it.

    The parts (:data:`PARTS`) run in ``jobs`` processes at once (default
    :func:`default_jobs`; 1: one after another in this process). They share numba's cache, so
    on a first run with an empty cache each process compiles the kernels of its parts while
    the others compile theirs. Every part computes the same values either way; only the
    demo's bench section, which times, sees the other processes' load. The processes are
    spawned, so a script that calls this with ``jobs`` above 1 needs the usual
    ``if __name__ == "__main__":`` guard of multiprocessing (the ``brdfviz`` command has it).

    Returns the list of paths written, in the order of :data:`PARTS`. Each file is written
    atomically.
    """
    outdir = output_directory(outdir, "demo directory")
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs <= 1:
        done = [run_part(part, outdir) for part in PARTS]
    else:
        done = _run_parallel(outdir, jobs)
    written, rows, curves = [], [], []
    for w, r, c in done:
        written += w
        rows += r
        curves += c
    path = os.path.join(outdir, "README.md")
    write_text_atomic(path, _readme(curves, written, rows))
    return written + [path]


def _run_parallel(outdir, jobs):
    """The parts in ``jobs`` fresh processes (spawned: numba's threads and a forked parent do
    not mix), the bench section as one task per study put together here; the tasks start in
    the order of :data:`LONGEST_FIRST`. Results in :data:`PARTS` order, as :func:`run_part`."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from .bench import DEMO_STUDIES, bench_study, write_bench
    bench = (".bench", "demo_bench")
    tasks = {_name(p): (run_part, p, outdir) for p in PARTS if p != bench}
    if bench in PARTS:
        tasks.update({f"bench:{s}": (bench_study, s) for s in DEMO_STUDIES})
    order = [k for k in LONGEST_FIRST if k in tasks] + [k for k in tasks if k not in LONGEST_FIRST]
    with ProcessPoolExecutor(max_workers=min(jobs, len(order)),
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {k: pool.submit(*tasks[k]) for k in order}
        done = {k: f.result() for k, f in futures.items()}
    out = []
    for p in PARTS:
        if p == bench:
            rows = write_bench(outdir, [done[f"bench:{s}"] for s in DEMO_STUDIES])
            out.append(([path for path, _ in rows], rows, []))
        else:
            out.append(done[_name(p)])
    return out


def _name(part):
    return part if isinstance(part, str) else part[0]
