"""Study ``albedo``: quadrature order and Monte Carlo sample count against the error of the
directional albedo, for a diffuse, a glossy and a very sharp lobe.

Each lobe's albedo ρ(θi) = ∫ f_r cos θo dωo (Nicodemus et al. 1977, eq. 29) is computed by
:func:`brdfviz.radiometry.albedo` at θi = 0, 30, 60, 80 and 89 degrees (the last two are where
the horizon cuts the lobe and half-vector lobes crowd toward the plane of incidence), with
every quadrature order and every Monte Carlo sample count of the settings. The error of a
setting is the largest relative error over the angles; for Monte Carlo the root mean square
of that over several seeds (one run's error is a random number). The time is the median time
per incidence angle.

References, computed in the same run: the Lambertian lobe's albedo is ρ at every θi < 90°
(closed form). The others have none; their reference is the quadrature at a much higher order
(96 in the full run, 48 in the quick one), and its own accuracy is bounded by its distance
to a lower order (64, 32): that distance is the study's error floor (errors below it cannot
be told apart).

References
----------
Nicodemus, F. E. et al. (1977). Geometrical Considerations and Nomenclature for Reflectance.
NBS Monograph 160, eq. 29.
"""

import time

import numpy as np

from ..brdf import make_brdf
from ..radiometry import DEFAULT_ORDER, DEFAULT_SAMPLES, albedo
from .timing import interleaved_times

TITLE = "Albedo integration: quadrature order and Monte Carlo samples"
#: (key, label, model, parameters, closed-form albedo or None)
LOBES = (
    ("diffuse", "diffuse: Lambert ρ = 0.8", "lambert", {"reflectance": 0.8}, 0.8),
    ("glossy", "glossy: GGX α = 0.3", "cook-torrance", {"alpha": 0.3}, None),
    ("sharp", "very sharp: GGX α = 0.01", "cook-torrance", {"alpha": 0.01}, None),
)
SETTINGS = {
    "quick": {"theta_deg": (0, 30, 60, 80, 89), "orders": (2, 4, 8, 16, 24),
              "samples": (1 << 8, 1 << 10, 1 << 12, 1 << 14, 1 << 16), "seeds": 2,
              "reference_order": 48, "check_order": 32, "repeat": 3,
              "lobes": ("diffuse", "glossy", "sharp")},
    "full": {"theta_deg": (0, 30, 60, 80, 89), "orders": (2, 3, 4, 6, 8, 12, 16, 24, 32, 48),
             "samples": tuple(1 << k for k in range(8, 19, 2)), "seeds": 3,
             "reference_order": 96, "check_order": 64, "repeat": 5,
             "lobes": ("diffuse", "glossy", "sharp")},
}
FLOOR = 1e-14           # rounding of a sum of ~1e5 terms, relative


def steps(s):
    """Steps of :func:`run` (for the progress bar)."""
    return len(s["lobes"]) * (1 + len(set(s["orders"]) | {DEFAULT_ORDER})
                              + len(set(s["samples"]) | {DEFAULT_SAMPLES}))


def _relative(value, ref):
    return float(np.max(np.abs(value - ref) / np.abs(ref)))


def run(s, tick):
    """Run the study with settings ``s``; ``tick(label)`` after each step."""

    # the defaults are always measured, whatever the settings
    orders = sorted(set(s["orders"]) | {DEFAULT_ORDER})
    counts = sorted(set(s["samples"]) | {DEFAULT_SAMPLES})
    theta = np.radians(np.asarray(s["theta_deg"], dtype=float))
    n_angles = theta.size
    panels = []
    for key, label, name, params, exact in LOBES:
        if key not in s["lobes"]:
            continue
        brdf = make_brdf(name, **params)
        if exact is not None:
            ref = np.full((n_angles, brdf.channels), exact)
            floor, ref_text = FLOOR, f"closed form ρ(θi) = {exact:g}"
        else:
            ref = albedo(brdf, theta, order=s["reference_order"]).value
            check = albedo(brdf, theta, order=s["check_order"]).value
            unc = _relative(check, ref)
            floor = max(FLOOR, unc)
            ref_text = (f"quadrature of order {s['reference_order']} (its distance to order "
                        f"{s['check_order']}: {unc:.1e}, the error floor)")
        tick(f"{key}: reference")
        # every order timed in turns (rounds), so a burst of load on a shared machine
        # slows them alike instead of the one measured at that moment
        times, results = interleaved_times(
            {order: (lambda order=order: albedo(brdf, theta, order=order)) for order in orders},
            s["repeat"])
        rows = []
        for order in orders:
            a = results[order]
            rows.append({"setting": f"quadrature, order {order}", "series": "quadrature",
                         "knob": order, "time_s": times[order] / n_angles,
                         "error": _relative(a.value, ref), "evaluations": a.evaluations})
            tick(f"{key}: quadrature order {order}")
        # Monte Carlo: each seed's run is a timing sample; the counts run in turns per seed
        errs, stderr, mc_times = ({n: [] for n in counts} for _ in range(3))
        for seed in range(s["seeds"]):
            for n in counts:
                t0 = time.perf_counter()            # (the kernels are compiled by now)
                a = albedo(brdf, theta, method="mc", samples=n, seed=seed)
                mc_times[n].append(time.perf_counter() - t0)
                errs[n].append(_relative(a.value, ref))
                stderr[n].append(float(np.max(a.stderr / np.abs(ref))))
        for n in counts:
            rows.append({"setting": f"Monte Carlo, {n} samples", "series": "Monte Carlo",
                         "knob": n, "time_s": float(np.median(mc_times[n])) / n_angles,
                         "error": float(np.sqrt(np.mean(np.square(errs[n])))),
                         "evaluations": n, "stderr": float(np.mean(stderr[n]))})
            tick(f"{key}: Monte Carlo {n} samples")
        # the default method is quadrature; Monte Carlo's default count is judged among the
        # Monte Carlo settings (it applies once a user has chosen method="mc")
        defaults = [f"quadrature, order {DEFAULT_ORDER}",
                    {"setting": f"Monte Carlo, {DEFAULT_SAMPLES} samples",
                     "within": "Monte Carlo"}]
        panels.append({"name": label, "key": key, "reference": ref_text, "floor": floor,
                       "rows": rows, "defaults": defaults})
    return {
        "title": TITLE,
        "description": (
            "Directional albedo ρ(θi) by `brdfviz.radiometry.albedo` at θi = "
            f"{', '.join(f'{x:g}' for x in s['theta_deg'])}°: composite Gauss-Legendre "
            "quadrature around the mirror direction (knob: points per panel, `order`) and "
            "Monte Carlo with the model's own sampling, the default (knob: `samples`; the "
            "`sampling` study compares the strategies). Error: the "
            "largest relative error over the angles (Monte Carlo: RMS over "
            f"{s['seeds']} seeds). Time: median per incidence angle (quadrature: of "
            f"{s['repeat']} rounds timing every order in turn; Monte Carlo: of the seeds' "
            "runs), numba kernels. The "
            "default is quadrature of order `radiometry.DEFAULT_ORDER`; Monte Carlo's "
            "default sample count `DEFAULT_SAMPLES` is judged among the Monte Carlo "
            "settings (it applies once a user asks for method='mc')."),
        "time_per": "per incidence angle",
        "error_label": "largest relative error of ρ(θi)",
        "columns": [("evaluations", "BRDF evaluations per angle", "{:d}"),
                    ("stderr", "Monte Carlo standard error (relative, mean)", "{:.2g}")],
        "panels": panels,
    }
