"""The demo's measurement-and-fit section: a noisy emulated measurement of a glossy plastic,
exported as MERL and CSV, read back, and two analytic models fitted to it.

Files written by :func:`demo_fit` (``brdfviz demo OUTDIR``):

- ``plastic_measured.binary``: the MERL file (90 x 90 x 180 bins, 3 channels, 34,992,012
  bytes) of GGX Cook-Torrance α = 0.15 with Schlick's Fresnel f0 = 0.04 over a Lambertian
  base ρd = (0.5, 0.2, 0.1), measured with 2 % multiplicative sensor noise, seed 2026.
- ``plastic_measured.csv``: the same material and instrument on a coarser 30 x 30 x 60
  half/difference grid (54,000 rows; a CSV of all MERL bins would be ~250 MB).
- ``fit.json``: both fits (parameters, errors, ΔE2000 of lit spheres, evaluations, time,
  every start) on the MERL file as read back.
- ``fit_lobes.png``: the table samples near the plane of incidence at θi = 15, 45, 70°
  against the two fitted lobes and the measured model
  (:func:`brdfviz.plots.fit.plot_fit`), with a line saying why the Blinn-Phong fit's peaks
  are too high at small θi and too low at grazing (:func:`_why_blinn_phong_misses`).
- ``fit_spheres.png``: a sphere lit from the upper right front, with a dim fill light from
  the lower left front so the whole disc shows, rendered with the table
  (trilinear lookup) and with each fit, side by side, with their ΔE2000 against the table
  under the first light alone
  (:func:`brdfviz.gonio.fit.sphere_renders`, :func:`brdfviz.gonio.fit.sphere_delta_e`).

The fits use :func:`brdfviz.gonio.fit.fit_table` with the default cube-root metric on
10,000 random valid bins, 3 starts each.
"""

import json
import os
import textwrap

from ..brdf import brdf_from_dict
from ..brdf.tabulated import Tabulated
from ..files import jsonable, write_text_atomic
from ..gonio import Instrument, measure
from ..gonio.fit import fit_table, sphere_delta_e, sphere_renders
from ..images import encode_render, save_figure, write_png_atomic
from ..plots.contact import contact_sheet
from ..plots.fit import plot_fit
from ..tables import read_table, write_table

#: the material measured (a red plastic)
MATERIAL = {"model": "cook-torrance", "distribution": "ggx", "alpha": 0.15,
            "fresnel": "schlick", "f0": 0.04, "reflectance": [0.5, 0.2, 0.1]}
NOISE = 0.02                #: relative sensor noise
SEED = 2026                 #: of the measurement and of the fit's subsample
CSV_DIMS = (30, 30, 60)     #: the CSV table's half/difference grid
#: the models fitted: (name, fixed parameters)
FITS = (("cook-torrance", {"fresnel": "schlick"}), ("blinn-phong-normalized", {}))
FIT_SAMPLES = 10_000
FIT_STARTS = 3
SPHERE_SIZE = 200           #: pixels per side of the fit_spheres.png tiles
FILL = 0.2                  #: the fill light of fit_spheres.png, a fraction of the key light


def demo_fit(outdir):
    """Write the files of the module docstring into ``outdir``; their README rows."""
    import numpy as np

    truth = brdf_from_dict(MATERIAL, "fit demo")
    merl = os.path.join(outdir, "plastic_measured.binary")
    csv = os.path.join(outdir, "plastic_measured.csv")
    write_table(measure(truth, Instrument(noise=NOISE), seed=SEED), merl)
    write_table(measure(truth, Instrument(dims=CSV_DIMS, noise=NOISE), seed=SEED), csv)

    table = read_table(merl)
    reference = Tabulated.from_table(table, lookup="trilinear")
    fits, results = [], []
    for name, fixed in FITS:
        fit = fit_table(table, name, fixed=fixed, starts=FIT_STARTS, samples=FIT_SAMPLES,
                        seed=SEED)
        entry = fit.summary()
        entry["delta_e"] = sphere_delta_e(reference, fit.brdf)
        fits.append(fit)
        results.append(entry)
    csv_rows = int(np.count_nonzero(read_table(csv).valid))
    summary = {"material": MATERIAL, "noise": NOISE, "seed": SEED,
               "merl": {"path": os.path.basename(merl), "valid": int(table.valid.sum()),
                        "bins": len(table)},
               "csv": {"path": os.path.basename(csv), "dims": list(CSV_DIMS),
                       "valid": csv_rows},
               "fits": results}
    js = os.path.join(outdir, "fit.json")
    write_text_atomic(js, json.dumps(jsonable(summary), indent=2, ensure_ascii=False) + "\n")

    png = os.path.join(outdir, "fit_lobes.png")
    labels = [f"{f.model}: {_short(f)}" for f in fits]
    fig = plot_fit(table, list(zip(labels, (f.brdf for f in fits))), truth=truth,
                   title=f"Emulated measurement of a red plastic (GGX α = 0.15, Schlick f0 = "
                         f"0.04, ρd = (0.5, 0.2, 0.1); {NOISE:.0%} noise, MERL grid) against "
                         f"two fitted models\n{_why_blinn_phong_misses(truth, fits[1].brdf)}")
    save_figure(fig, png)

    spheres = os.path.join(outdir, "fit_spheres.png")
    scene, images = sphere_renders([reference] + [f.brdf for f in fits], size=SPHERE_SIZE,
                                   fill=FILL)
    labels = ["the table (trilinear lookup)"] + [
        f"{e['model']} fit\nΔE2000 mean {e['delta_e']['mean']:.2f}, max "
        f"{e['delta_e']['max']:.1f}" for e in results]
    write_png_atomic(spheres, contact_sheet(
        [encode_render(img.astype(np.float32), scene) for img in images], labels, columns=3,
        title="The measured plastic and its two fits on a lit sphere",
        subtitle=f"a white directional light from the upper right front (35° from the "
                 f"view axis), E = π W/m², and a fill light of {FILL:.0%} of it from the lower "
                 f"left front, in the ambient's place (a table has no k_a); orthographic view, "
                 f"exposure 0. ΔE2000 under the first light alone, over the lit pixels, "
                 f"against the table's sphere"))

    ct, bp = results
    return [
        (merl, f"MERL file of an emulated measurement of a red GGX plastic (α = 0.15, f0 = "
               f"0.04, ρd = (0.5, 0.2, 0.1)) with {NOISE:.0%} sensor noise, seed {SEED}"),
        (csv, f"the same material and instrument on a {'x'.join(map(str, CSV_DIMS))} "
              f"half/difference grid, as CSV (header with units, model, instrument, seed)"),
        (js, "cook-torrance and blinn-phong-normalized fitted to the MERL file: parameters, "
             "errors, ΔE2000 of lit spheres (table vs fit), evaluations, time, every start"),
        (png, f"table samples near the plane of incidence against the fitted lobes: "
              f"cook-torrance relative error {ct['errors']['relative']:.1%} (the noise), "
              f"ΔE2000 mean {ct['delta_e']['mean']:.2f}; blinn-phong-normalized "
              f"{bp['errors']['relative']:.0%}, ΔE2000 mean {bp['delta_e']['mean']:.2f}"),
        (spheres, "a lit sphere rendered with the table and with each fit, with their "
                  "ΔE2000 against the table"),
    ]


def _mirror_peak(brdf, theta_deg):
    """f_r (mean of the channels) at the mirror direction for light at θi in degrees."""
    import numpy as np
    t = np.radians(theta_deg)
    wi = np.array([np.sin(t), 0.0, np.cos(t)])
    return float(np.mean(brdf.f(wi, wi * [-1.0, -1.0, 1.0])))


def _why_blinn_phong_misses(truth, blinn_phong, low=15.0, high=70.0):
    """One line for the figure: why the fitted Blinn-Phong peaks are off, with the numbers.

    Not a bug of the fit (a Blinn-Phong table is recovered to 1e-3, tests/test_fit.py) nor of
    the normalization: Blinn-Phong's lobe has one height at every θi, while the plastic's
    highlight rises toward grazing incidence (Fresnel, and the 1/(4 cos θi cos θo) of the
    microfacet model); fitted over all θi, the one height settles between the two.
    """
    ratios = [_mirror_peak(blinn_phong, t) / _mirror_peak(truth, t) for t in (low, high)]
    rise = _mirror_peak(truth, high) / _mirror_peak(truth, low)
    return textwrap.fill(
        f"Why Blinn-Phong peaks {ratios[0]:.1f}× too high at θi = {low:g}° and "
        f"{ratios[1]:.2f}× at {high:g}°: its highlight has one height at every θi, the "
        f"plastic's rises {rise:.0f}× from {low:g}° to {high:g}° (Fresnel, "
        f"1/(4 cos θi cos θo)); fitted over all θi it settles in between (the model's limit, "
        f"not a fitting error)",
        160)


def _short(fit):
    """The fitted shape parameter and the relative error, for a legend."""
    p = fit.params
    shape = f"α = {p['alpha']:.4f}" if "alpha" in p else f"n = {p['n']:.1f}"
    return f"{shape}, cbrt-cos error {fit.errors['metric']:.3g}"
