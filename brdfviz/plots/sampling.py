r"""The picture of a model's sampling (``brdfviz sample``): where its samples fall, beside
the density it claims and the density it should have.

Three disks per row, in Lambert's azimuthal equal-area projection of a cap of directions
(Snyder 1987, Sec. 24): a point at angle θ' from the cap's axis and azimuth φ' lies at radius
sqrt((1 - cos θ')/(1 - cos θmax)) in the direction φ', so that equal areas of the disk are
equal solid angles (2 (1 - cos θmax) sr per unit area) and a density in 1/sr is a density of
the picture. The first row is the upper hemisphere seen from above (x to the right, y up; the
light's direction an orange dot, its mirror direction a white cross): (1) the histogram of
the sampled directions as a density (counts / (N solid angle of the pixel)), (2) the
sampler's density ``pdf(wi, wo)``, (3) the density sampling should follow,
f_r(wi, wo) cos θo / ρ(θi) (ρ the directional albedo, so that it integrates to 1; the weights
f_r cos θo / pdf are constant, ρ, where (2) equals (3)). A second row zooms into the lobe's
cap chosen by :func:`brdfviz.sampling.lobe_cap`, in wo or half-vector space (there the
densities of h: pdf(wo) 4 (wi·h)). All panels of a row share one logarithmic colour scale.

References
----------
Snyder, J. P. (1987). Map Projections: A Working Manual. USGS Professional Paper 1395.

Examples
--------
>>> from brdfviz import make_brdf
>>> from brdfviz.sampling import study_sampling
>>> fig = sampling_figure(study_sampling(make_brdf("lambert"), 0.5, samples=2000),
...                       resolution=32)
>>> len(fig.axes)
4
"""

import math
import textwrap

import numpy as np

from ..chi2 import HEMISPHERE, cap_coordinates, cap_directions, to_half_vectors

__all__ = ["sampling_figure", "disk_images"]


def _disk(resolution):
    """Pixel centres (X, Y) on [-1, 1]² and the mask of the unit disk."""
    c = (np.arange(resolution) + 0.5) / resolution * 2 - 1
    x, y = np.meshgrid(c, -c)            # row 0 at the top: y up
    return x, y, x * x + y * y < 1


def _project(w, cap):
    x, y, inside = cap_coordinates(w, cap)
    r = np.sqrt(np.minimum(x, 1))
    return r * np.cos(2 * math.pi * y), r * np.sin(2 * math.pi * y), inside


def disk_images(study, cap, space="wo", resolution=160):
    """(sampled, pdf, target) densities (resolution, resolution) on the equal-area disk of
    ``cap`` (NaN outside it and below the horizon), in ``space`` "wo" or "h" (module
    docstring)."""
    brdf, wi = study.brdf, study.wi
    X, Y, disk = _disk(resolution)
    r2 = np.where(disk, X * X + Y * Y, 0.0)
    w = cap_directions(r2, np.mod(np.arctan2(Y, X) / (2 * math.pi), 1), cap).reshape(-1, 3)
    if space == "h":
        d = w @ wi
        wo = 2 * d[:, None] * w - wi
        jac = 4 * np.maximum(d, 0)
        points = to_half_vectors(wi, study.wo)
    else:
        wo, jac, points = w, np.ones(len(w)), study.wo
    ok = disk.ravel() & (wo[:, 2] > 0) & (jac > 0)
    wi_b = np.broadcast_to(wi, wo.shape)
    pdf = np.where(ok, brdf.pdf(wi_b, wo) * jac, np.nan)
    rho = float(np.mean(study.albedo))
    fcos = brdf.f(wi_b, wo).mean(axis=1) * np.maximum(wo[:, 2], 0)
    target = np.where(ok, fcos / rho * jac if rho > 0 else 0.0, np.nan)
    px, py, inside = _project(points, cap)
    use = inside & (points[:, 2] > 0)
    counts, _, _ = np.histogram2d(-py[use], px[use], bins=resolution, range=[[-1, 1], [-1, 1]])
    pixel = 2 * cap.one_minus_cos * (2 / resolution) ** 2
    sampled = np.where(ok.reshape(resolution, resolution), counts / (study.samples * pixel),
                       np.nan)
    shape = (resolution, resolution)
    return sampled, pdf.reshape(shape), target.reshape(shape)


def _title(study, label):
    d = study.as_dict()
    tests = []
    for key, name in (("chi2_hemisphere", "hemisphere"), ("chi2_lobe", "lobe")):
        t = d[key]
        if t is not None:
            tests.append(f"{name} p = {t['p_value']:.3g} ({t['dof']} dof)")
    if d["chi2_hemisphere"] is None:
        tests.append("hemisphere: lobe below its grid")
    est, ref = np.mean(study.estimate), np.mean(study.albedo)
    head = "\n".join(textwrap.wrap(label, 140))
    return (f"{head}\nθi = {d['theta_i_deg']:.4g}°, φi = {d['phi_i_deg']:.4g}°, "
            f"{study.samples:,} samples: χ² {', '.join(tests)}; efficiency E[w]²/E[w²] = "
            f"{study.efficiency:.4g}, Var w = {study.weight_variance:.3g}\n"
            f"albedo: mean weight {est:.6g} ± {np.mean(study.stderr):.2g}, quadrature "
            f"{ref:.6g}; sampled mass {study.sampled_mass:.6f}, ∫pdf {study.pdf_mass:.6f}")


def sampling_figure(study, *, label="", size=(1500, 600), dpi=100, resolution=160,
                    floor=1e-4):
    """The figure of a :class:`brdfviz.sampling.SamplingStudy` (module docstring): a
    :class:`matplotlib.figure.Figure`, one row for the hemisphere and one more for the lobe's
    cap when the study found a lobe. ``floor``: the bottom of each row's log colour scale as
    a fraction of its largest density."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    rows = [("hemisphere (upper, seen from above), density of wo", HEMISPHERE, "wo")]
    if study.lobe is not None:
        cap, space = study.lobe.cap, study.lobe_space
        what = "wo about the mirror direction" if space == "wo" else \
            "half vectors h about the normal"
        rows.append((f"the lobe: a cap of {math.degrees(cap.theta_max):.3g}° of {what}, "
                     f"density of {'wo' if space == 'wo' else 'h'}", cap, space))
    w, h = size
    fig = Figure(figsize=(w / dpi, h / dpi * len(rows) + 0.5), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    subs = np.atleast_1d(fig.subfigures(len(rows), 1))
    cmap = matplotlib.colormaps["magma"].with_extremes(bad="white", under="black")
    names = ("sampled directions: counts / (N dω)", "pdf(wi, wo) of sample()",
             "f_r cos θo / ρ(θi): what pdf should be")
    for sub, (text, cap, space) in zip(subs, rows):
        row = sub.subplots(1, 3)
        images = disk_images(study, cap, space, resolution)
        top = max(float(np.nanmax(images[1], initial=0)), float(np.nanmax(images[2], initial=0)))
        top = top if top > 0 else 1.0
        norm = LogNorm(vmin=top * floor, vmax=top)
        for ax, image, name in zip(row, images, names):
            im = ax.imshow(np.where(np.isnan(image), np.nan, np.maximum(image, top * floor * 0.5)),
                           extent=(-1, 1, -1, 1), cmap=cmap, norm=norm, interpolation="nearest")
            ax.add_patch(matplotlib.patches.Circle((0, 0), 1, fill=False, lw=0.8, color="0.4"))
            ax.set_title(name, fontsize=9)
            ax.set_axis_off()
            if space == "wo" and cap is HEMISPHERE:
                for wdir, style in ((study.wi, dict(marker="o", color="orange", ms=6)),
                                    (study.wi * [-1, -1, 1], dict(marker="x", color="white",
                                                                   ms=7, mew=1.5))):
                    x, y, _ = _project(wdir[None, :], cap)
                    ax.plot(x, y, linestyle="none", **style)
        bar = sub.colorbar(im, ax=list(row), shrink=0.85, extend="min")
        bar.set_label("density [1/sr], log scale", fontsize=9)
        sub.suptitle(text + ("; light: orange dot, mirror direction: white cross"
                             if cap is HEMISPHERE else ""), fontsize=9, x=0.02, ha="left")
    fig.suptitle(_title(study, label), fontsize=10)
    return fig
