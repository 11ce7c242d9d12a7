"""Study ``sampling``: the Monte Carlo directional albedo with uniform, cosine-weighted,
mixture (cosine / log-radial) and the model's own sampling, error against time, on broad and
sharp lobes.

For each lobe, :func:`brdfviz.radiometry.albedo` with ``method="mc"`` runs at every sample
count of the settings with each ``sampling``, at θi = 0, 30, 60 and 80 degrees, with several
seeds; the time is the median per incidence angle. The error of a setting is its expected
error, the largest over the angles and channels of the relative root-mean-square error of one
estimate: for an unbiased estimator that is the standard error σ/√n, estimated from the
samples of all seeds, which scatters far less than one realized error (the realized error of
one run is a single draw of it: with it, whether 16,384 samples beat 65,536 was a coin toss,
and the default's place on the front with it). The realized error, the root mean square over
the seeds, is kept beside it (``realized_error``); where it exceeds :data:`Z_LIMIT` standard
errors at some angle the samples missed part of the weights' tail (uniform or cosine
directions on a sharp lobe find the lobe too rarely for σ to be measured), and the setting's
error is the realized one instead. The reference is the quadrature of order 96 (quick: 32;
its distance to order 64, quick: 24, is the error floor). The library's default, model
sampling with ``DEFAULT_SAMPLES``, is ringed. The notes give, per strategy, the samples
(= BRDF evaluations) it needs for a 1 % relative standard error at the worst angle,
(σ/0.01)² with σ the relative standard deviation of one sample's contribution, measured at
the largest count: how many fewer evaluations the model's sampling needs than the old fixed
mixture. (For weights with a heavy tail, a lobe that rarely sends samples where f_r is
large, σ measured on finitely many samples is an underestimate.)

References
----------
Veach, E. (1997). Robust Monte Carlo Methods for Light Transport Simulation. PhD thesis,
Stanford University, Ch. 2 and 9.
"""

import math
import time

import numpy as np

TITLE = "Monte Carlo albedo: uniform, cosine, mixture and the model's own sampling"
#: (key, label, model, parameters)
LOBES = (
    ("broad", "broad: Oren-Nayar σ = 30° + GGX α = 0.5, F = Schlick", "sum",
     {"components": [{"model": "oren-nayar", "reflectance": 0.6, "sigma": 30},
                     {"model": "cook-torrance", "alpha": 0.5, "fresnel": "schlick"}]}),
    ("glossy", "glossy: principled, roughness 0.3, clearcoat 0.5", "principled",
     {"roughness": 0.3, "clearcoat": 0.5}),
    ("sharp", "sharp: GGX α = 0.01", "cook-torrance", {"alpha": 0.01}),
    ("very sharp", "very sharp: normalized Phong n = 10^4, ρd = 0.2, ρs = 0.8",
     "phong-normalized", {"reflectance": 0.2, "specular": 0.8, "n": 1e4}),
)
SAMPLINGS = ("uniform", "cosine", "mixture", "model")
SETTINGS = {
    "quick": {"theta_deg": (0, 30, 60, 80), "samples": (1 << 8, 1 << 11, 1 << 14),
              "seeds": 1, "reference_order": 32, "check_order": 24,
              "lobes": ("broad", "glossy", "sharp", "very sharp"), "samplings": SAMPLINGS},
    "full": {"theta_deg": (0, 30, 60, 80), "samples": tuple(1 << k for k in range(8, 20, 2)),
             "seeds": 4, "reference_order": 96, "check_order": 64,
             "lobes": ("broad", "glossy", "sharp", "very sharp"), "samplings": SAMPLINGS},
}
TARGET = 0.01           # the error of the notes' "samples for a 1 % error"
FLOOR = 1e-14
Z_LIMIT = 4.0           # realized errors beyond this many standard errors: σ is not measured


def steps(s):
    """Steps of :func:`run` (for the progress bar)."""
    from ..radiometry import DEFAULT_SAMPLES
    counts = set(s["samples"]) | {DEFAULT_SAMPLES}
    return len(s["lobes"]) * (1 + len(s["samplings"]) * len(counts))


def expected_error(values, stderrs, ref):
    """The setting's error (module docstring) and its realized error from the seeds'
    estimates ``values`` and standard errors ``stderrs`` (S, N, C) of one setting against the
    reference ``ref`` (N, C)."""
    scale = np.abs(ref)
    realized = np.sqrt(np.mean(np.square(values - ref), axis=0)) / scale
    se = np.sqrt(np.mean(np.square(stderrs), axis=0)) / scale
    missed = np.any(realized > Z_LIMIT * se)
    return float(np.max(realized if missed else se)), float(np.max(realized))


def run(s, tick):
    """Run the study with settings ``s``; ``tick(label)`` after each step."""
    from ..brdf import make_brdf
    from ..radiometry import DEFAULT_SAMPLES, albedo

    counts = sorted(set(s["samples"]) | {DEFAULT_SAMPLES})
    theta = np.radians(np.asarray(s["theta_deg"], dtype=float))
    panels, notes = [], []
    for key, label, name, params in LOBES:
        if key not in s["lobes"]:
            continue
        brdf = make_brdf(name, **params)
        ref = albedo(brdf, theta, order=s["reference_order"]).value
        check = albedo(brdf, theta, order=s["check_order"]).value
        floor = max(FLOOR, float(np.max(np.abs(check - ref) / np.abs(ref))))
        tick(f"{key}: reference")
        albedo(brdf, theta[:1], method="mc", samples=256)      # compile the kernels untimed
        rows, sigma = [], {}
        for sampling in s["samplings"]:
            for n in counts:
                values, stderrs, times = [], [], []
                for seed in range(s["seeds"]):
                    t0 = time.perf_counter()
                    a = albedo(brdf, theta, method="mc", samples=n, seed=seed,
                               sampling=sampling)
                    times.append(time.perf_counter() - t0)
                    values.append(a.value)
                    stderrs.append(a.stderr)
                    if n == counts[-1]:
                        sigma.setdefault(sampling, []).append(
                            float(np.max(a.stderr * math.sqrt(n) / np.abs(ref))))
                error, realized = expected_error(np.array(values), np.array(stderrs), ref)
                rows.append({"setting": f"{sampling}, {n} samples", "series": sampling,
                             "knob": n, "time_s": float(np.median(times)) / theta.size,
                             "error": error, "realized_error": realized, "evaluations": n})
                tick(f"{key}: {sampling} {n}")
        needed = {sm: (float(np.mean(v)) / TARGET) ** 2 for sm, v in sigma.items()}
        text = ", ".join(f"{sm} {v:,.0f}" for sm, v in needed.items())
        if needed.get("model", 0) > 0 and "mixture" in needed:
            text += f" (the mixture needs {needed['mixture'] / needed['model']:.3g} x the model's)"
        notes.append(f"{label}: samples for a {TARGET:.0%} standard error: {text}")
        panels.append({"name": label, "key": key, "floor": floor, "rows": rows,
                       "reference": f"quadrature of order {s['reference_order']} (its distance "
                                    f"to order {s['check_order']}: {floor:.1e}, the floor)",
                       "defaults": [f"model, {DEFAULT_SAMPLES} samples"],
                       "samples_for_1_percent": needed,
                       "sigma_per_sample": {k: float(np.mean(v)) for k, v in sigma.items()}})
    return {
        "title": TITLE,
        "description": (
            "Directional albedo ρ(θi) by `brdfviz.radiometry.albedo(method='mc')` at θi = "
            f"{', '.join(f'{x:g}' for x in s['theta_deg'])}° with each `sampling`: uniform "
            "and cosine-weighted directions over the hemisphere, the model-blind cosine / "
            "log-radial mixture (the method before the models sampled themselves), and the "
            "model's own `sample` (the default). Knob: samples per angle. Error: the expected "
            "error of one estimate, the largest relative standard error σ/√n over the angles "
            f"and channels, σ measured on the samples of {s['seeds']} seed(s); the realized "
            "error (RMS over the seeds) is its own column, and is the error where it exceeds "
            f"{Z_LIMIT:g} standard errors (weights with a tail the samples missed). Time: "
            "median per incidence angle, numba kernels. The "
            "default, model sampling with `radiometry.DEFAULT_SAMPLES`, is ringed."),
        "time_per": "per incidence angle",
        "error_label": "expected relative error of ρ(θi)",
        "columns": [("realized_error", "realized error (RMS over the seeds)", "{:.3g}"),
                    ("evaluations", "BRDF evaluations per angle", "{:d}")],
        "panels": panels,
        "notes": notes,
    }
