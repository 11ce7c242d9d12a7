"""The sampling and principled section of ``brdfviz demo``.

Files written by :func:`demo_sampling`:

- ``sampling_principled.png``: ``brdfviz sample`` of a clear-coated principled material at
  θi = 60°: the sampled directions, the model's pdf and f_r cos θo / albedo side by side in an
  equal-area projection, over the hemisphere and zoomed into the lobe, with the chi²
  p-values and the efficiency of the weights.
- ``sampling_ggx_grazing.png``: the same for a sharp GGX lobe (α = 0.02) with a Lambertian
  base at θi = 80°, where visible-normal sampling keeps the weights near constant.
- ``principled_lobes.png``: the principled BRDF in the plane of incidence at θi = 45° (log
  scale), a metallic sweep (0 ... 1 at roughness 0.3) beside a roughness sweep (0.2 ... 0.8,
  dielectric).
- ``principled_spheres.png``: principled spheres, metallic 0, 0.5, 1 (rows) against roughness
  0.05 ... 1 (columns), one orange base colour, lit by a key, a fill and a rim light.
"""

import math
import os

from ..brdf import make_brdf
from ..images import encode_render, save_figure, write_png_atomic
from ..plots.contact import contact_sheet, figure_tile
from ..plots.polar import polar_figure
from ..plots.sampling import sampling_figure
from ..sampling import study_sampling
from ..scene_file import scene_from_dict
from ..sphere import render_sphere

BASE = [0.8, 0.35, 0.1]                 #: linear base colour of the demo's principled spheres
METALLIC = (0.0, 0.5, 1.0)              #: rows of principled_spheres.png
ROUGHNESS = (0.05, 0.25, 0.5, 0.75, 1.0)  #: columns
TILE = 128
LIGHTS = (  # a key, a fill and a rim light: metals need more than one to show their colour
    {"type": "directional", "direction": [-1.0, -1.0, -1.6], "irradiance": 2.4},
    {"type": "directional", "direction": [1.0, 0.2, -1.0], "irradiance": 0.6},
    {"type": "directional", "direction": [0.3, -1.0, 0.6], "irradiance": 1.2},
)


def principled_spheres(size=TILE):
    """The tiles (RGB uint8) and labels of principled_spheres.png (module docstring)."""
    tiles, labels = [], []
    for metallic in METALLIC:
        for rough in ROUGHNESS:
            material = {"model": "principled", "base_color": BASE, "metallic": metallic,
                        "roughness": rough}
            scene = scene_from_dict({
                "camera": {"type": "orthographic", "view_width": 2.3, "width": size,
                           "height": size},
                "objects": [{"type": "sphere", "material": "m"}],
                "materials": {"m": material}, "lights": list(LIGHTS),
                "ambient": {"color": 0.03}}, "principled demo")
            tiles.append(encode_render(render_sphere(scene), scene))
            labels.append(f"metallic {metallic:g}, roughness {rough:g}")
    return tiles, labels


def demo_sampling(outdir):
    """Write the files of the module docstring into ``outdir``; ``[(path, description)]``."""
    rows = []
    cases = (
        ("sampling_principled.png", 60.0, "principled",
         {"roughness": 0.3, "clearcoat": 0.6, "clearcoat_gloss": 0.8},
         "principled, roughness 0.3, clearcoat 0.6 (gloss 0.8), base colour the BRDF "
         "Explorer's", "a mixture of cosine, GGX visible normals and GTR1 half vectors"),
        ("sampling_ggx_grazing.png", 80.0, "cook-torrance",
         {"alpha": 0.02, "reflectance": 0.3},
         "Cook-Torrance GGX α = 0.02, F = 1, + Lambert ρd = 0.3",
         "cosine for the diffuse part and GGX visible normals (Heitz 2018)"),
    )
    for name, theta, model, params, label, how in cases:
        study = study_sampling(make_brdf(model, **params), math.radians(theta))
        path = os.path.join(outdir, name)
        save_figure(sampling_figure(study, label=label), path)
        rows.append((path, f"`brdfviz sample` of {label} at θi = {theta:g}°: {how}; sampled "
                           f"directions beside the pdf and f_r cos θo / albedo, equal-area "
                           f"projection, hemisphere and lobe, chi² p = {study.p_value:.2g}, "
                           f"efficiency {study.efficiency:.3f}"))

    sweeps = (("metallic", [0.0, 0.25, 0.5, 0.75, 1.0], {"roughness": 0.3}),
              ("roughness", [0.2, 0.35, 0.5, 0.65, 0.8], {}))
    panels, names = [], []
    for key, values, fixed in sweeps:
        brdfs = [make_brdf("principled", base_color=BASE, **fixed, **{key: v}) for v in values]
        fig = polar_figure(brdfs, [f"{key} {v:g}" for v in values], 45.0, log=True,
                           size=(760, 560),
                           title=f"principled, {key} sweep"
                                 f"{' at roughness 0.3' if key == 'metallic' else ''}: "
                                 f"log10(1 + f_r) in the plane of incidence, θi = 45°")
        panels.append(figure_tile(fig))
        names.append(f"{key} {values[0]:g} ... {values[-1]:g}")
    sheet = contact_sheet(panels, names, columns=2,
                          title="The Disney principled BRDF (Burley 2012) in the plane of "
                                "incidence",
                          subtitle=f"base colour {BASE} (linear); metallic trades the diffuse "
                                   "term for a base-coloured specular lobe, roughness widens "
                                   "the GGX lobe (α = roughness²) and raises the diffuse "
                                   "retro-reflection")
    path = os.path.join(outdir, "principled_lobes.png")
    write_png_atomic(path, sheet)
    rows.append((path, "principled lobes in the plane of incidence at θi = 45°: metallic and "
                       "roughness sweeps (log10(1 + f_r))"))

    tiles, labels = principled_spheres()
    sheet = contact_sheet(tiles, labels, columns=len(ROUGHNESS),
                          title="Principled spheres: metallic (rows) against roughness "
                                "(columns)",
                          subtitle=f"base colour {BASE} (linear), specular 0.5, the other "
                                   "parameters at the BRDF Explorer's defaults; a key, a fill "
                                   "and a rim directional light, ambient 0.03; analytic "
                                   "sphere, 1 sample per pixel, exposure 0")
    path = os.path.join(outdir, "principled_spheres.png")
    write_png_atomic(path, sheet)
    rows.append((path, "principled spheres, metallic 0, 0.5, 1 against roughness 0.05 ... 1"))
    return rows
