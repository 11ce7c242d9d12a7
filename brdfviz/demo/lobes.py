"""The lobe section of ``brdfviz demo``: the lecture's lobes in 3D, a polar comparison of the
Phong family, and a θh/θd slice of Cook-Torrance.

Files written by :func:`demo_lobes`:

- ``lobes_lecture.png``: 3D lobes at θi = 45° of the lecture's diffuse (Lambert), glossy
  (Phong and Blinn-Phong) and near-mirror (GGX, α = 0.03) materials, and of their sum
  overlaid on its components (log10(1 + f_r) for the last two, whose peaks are 100 times
  higher than the rest).
- ``polar_phong_family.png``: f_r in the plane of incidence of the lecture's Phong and
  Blinn-Phong and their normalized forms (Lafortune & Willems 1994; Blinn-Phong with the exact
  normalization), at θi = 30° and 70°: in this plane Blinn-Phong with s = 4p nearly
  coincides with Phong with p; the normalized lobes are taller (they integrate to their
  specular reflectance), the lecture's grow as 1/cos θi.
- ``slice_cook_torrance.png``: the θh/θd image at φd = 90° and at φd = 0° of a plastic-like
  Cook-Torrance (GGX α = 0.2, Schlick f0 = 0.04, ρd = 0.5).
"""

import os

from ..brdf import make_brdf
from ..images import write_png_atomic
from ..plots.contact import contact_sheet, figure_tile
from ..plots.lobe import lobe_mesh, render_lobes
from ..plots.polar import polar_figure
from ..plots.slice import half_diff_slice, slice_figure

#: (label, model, params, log) of the tiles of lobes_lecture.png
LECTURE_LOBES = (
    ("diffuse: lambert ρd = 0.8", "lambert", {"reflectance": 0.8}, False),
    ("glossy: the lecture's Phong, kd = 0, ks = 0.5, p = 20", "phong",
     {"kd": 0.0, "ks": 0.5, "p": 20}, False),
    ("glossy: the lecture's Blinn-Phong, kd = 0, ks = 0.5, s = 80", "blinn-phong",
     {"kd": 0.0, "ks": 0.5, "s": 80}, False),
    ("near-mirror: Cook-Torrance GGX α = 0.03, F = 1 (log10(1 + f_r))", "cook-torrance",
     {"alpha": 0.03}, True),
)
THETA_I = 45.0
TILE = (640, 512)


def demo_lobes(outdir):
    """Write the files of the module docstring into ``outdir``; ``[(path, description)]``."""

    rows = []
    # 1. the lecture's lobes and their sum
    tiles, labels = [], []
    models = []
    for label, name, params, log in LECTURE_LOBES:
        brdf = make_brdf(name, **params)
        models.append(brdf)
        mesh = lobe_mesh(brdf, THETA_I, resolution=120, log=log)
        tiles.append(render_lobes([mesh], [label], size=TILE, anti_aliasing=True,
                                  title=label))
        labels.append(label)
    parts = [make_brdf("lambert", reflectance=0.5), make_brdf("blinn-phong", kd=0, ks=0.3, s=80),
             make_brdf("cook-torrance", alpha=0.03, fresnel="schlick", f0=0.04)]
    total = make_brdf("sum", components=parts)
    names = ["sum", "lambert ρd = 0.5", "blinn-phong ks = 0.3, s = 80",
             "GGX α = 0.03, Schlick f0 = 0.04"]
    meshes = [lobe_mesh(b, THETA_I, resolution=120, log=True) for b in [total, *parts]]
    tiles.append(render_lobes(meshes, names, size=TILE, anti_aliasing=True,
                              title="their sum (log10(1 + f_r)): lobes add up",
                              opacity=[0.3, 1.0, 1.0, 1.0]))
    labels.append("sum = lambert 0.5 + blinn-phong (ks 0.3, s 80) + GGX α 0.03 (f0 0.04),\n"
                  "overlaid on its three components; log10(1 + f_r)")
    tiles.append(render_lobes([lobe_mesh(total, THETA_I, resolution=120, log=True)],
                              ["the sum alone"], size=TILE, anti_aliasing=True,
                              title="the sum alone, coloured by log10(1 + f_r)"))
    labels.append("the sum alone, coloured by value")
    sheet = contact_sheet(
        tiles, labels, columns=2,
        title=f"BRDF lobes at θi = {THETA_I:g}°: radius f_r(wi, wo) in each direction wo",
        subtitle="light on the right (orange arrow), mirror direction on the left (grey), "
                 "normal up; ground disc = the surface; colour = the radius, in 1/sr (or "
                 "log10(1 + f_r)); resolution 120 rings (57,601 directions)")
    path = os.path.join(outdir, "lobes_lecture.png")
    write_png_atomic(path, sheet)
    rows.append((path, "3D lobes at θi = 45° of the lecture's diffuse, glossy (Phong, Blinn) "
                       "and near-mirror materials and of their sum"))

    # 2. polar comparison of the Phong family
    family = [("phong  ks = 1, p = 20 (lecture)", make_brdf("phong", kd=0, ks=1, p=20)),
              ("blinn-phong  ks = 1, s = 80 (lecture)", make_brdf("blinn-phong", kd=0, ks=1, s=80)),
              ("phong-normalized  ρs = 1, n = 20",
               make_brdf("phong-normalized", reflectance=0, specular=1, n=20)),
              ("blinn-phong-normalized  ρs = 1, n = 80 (exact)",
               make_brdf("blinn-phong-normalized", reflectance=0, specular=1, n=80))]
    panels = []
    for theta in (30.0, 70.0):
        fig = polar_figure([b for _, b in family], [lab for lab, _ in family], theta,
                           size=(800, 560), title=f"θi = {theta:g}°: f_r [1/sr] in the plane "
                                                  f"of incidence")
        panels.append(figure_tile(fig))
    sheet = contact_sheet(panels, ["light at 30°", "light at 70°: the lecture's forms grow "
                                                   "as 1/cos θi, the horizon cuts the lobes"],
                          columns=2, title="Phong, Blinn-Phong and their normalized forms",
                          subtitle="in the plane of incidence Blinn-Phong with s = 4p nearly "
                                   "coincides with Phong with exponent p (h·n = cos(α/2)); the "
                                   "lecture's forms have height ks/cos θi, the normalized ones "
                                   "integrate to ρs = 1 at normal incidence (Lafortune & "
                                   "Willems 1994; Blinn-Phong: exact normalization, Giesen 2009)")
    path = os.path.join(outdir, "polar_phong_family.png")
    write_png_atomic(path, sheet)
    rows.append((path, "polar plot in the plane of incidence of phong, blinn-phong and their "
                       "normalized forms at θi = 30° and 70°"))

    # 3. θh/θd slices of Cook-Torrance
    ct = make_brdf("cook-torrance", alpha=0.2, fresnel="schlick", f0=0.04, reflectance=0.5)
    label = "Cook-Torrance GGX α = 0.2, Schlick f0 = 0.04, ρd = 0.5"
    panels = [figure_tile(slice_figure(half_diff_slice(ct, phi_d, resolution=256),
                                       label=label, size=(760, 640)))
              for phi_d in (90.0, 0.0)]
    sheet = contact_sheet(panels, ["φd = 90°", "φd = 0° (upper right: below the horizon)"],
                          columns=2, title="Cook-Torrance over the half/difference angles",
                          subtitle="specular peak along θh = 0, Fresnel rise toward θd = "
                                   "90°; log colour scale in 1/sr")
    path = os.path.join(outdir, "slice_cook_torrance.png")
    write_png_atomic(path, sheet)
    rows.append((path, "θh/θd slices at φd = 90° and 0° of a plastic-like Cook-Torrance "
                       "(GGX α = 0.2, f0 = 0.04, ρd = 0.5)"))
    return rows
