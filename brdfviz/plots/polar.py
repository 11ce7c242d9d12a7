r"""Flatland BRDF slices: f_r(wi, wo) for wo in one plane through the normal, as a polar plot.

The lecture's 2D lobe picture. The plane contains the normal and the azimuth φo (by default
φo = φi: the plane of incidence). A view direction in it is given by its signed angle ψ from
the normal: ψ > 0 on the φo side, ψ < 0 on the opposite side (azimuth φo + 180°), so
wo(ψ) = (sin|ψ| cos φ, sin|ψ| sin φ, cos ψ). The plot draws ψ from the normal (up) with
positive ψ to the right, and r = f_r (or f_r cos θo, or log10(1 + r)) as the distance from
the origin, for one or more models overlaid with a legend. In the plane of incidence the
light wi is at ψ = +θi (right) and the mirror direction at ψ = -θi (left), as in the 3D lobe
(:mod:`brdfviz.plots.lobe`).

Drawn with matplotlib's object-oriented API on an Agg canvas (no pyplot, no display).

References
----------
Burley, B. (2012). BRDF Explorer, https://github.com/wdas/brdf (its polar "plot" view).

Examples
--------
>>> from brdfviz import make_brdf
>>> psi, r = polar_curve(make_brdf("lambert", reflectance=0.5), 30.0, samples=5)
>>> np.degrees(psi).tolist()
[-90.0, -45.0, 0.0, 45.0, 90.0]
>>> r.round(4).tolist()                            # ρ/π inside, 0 at the horizon
[0.0, 0.1592, 0.1592, 0.1592, 0.0]
"""

import math

import numpy as np

from ..errors import ParameterError
from .lobe import (
    LOBE_COLORS,
    _unit,
    evaluate_f,
    incident_direction,
    reduce_channels,
    value_title,
)

__all__ = ["POLAR_SAMPLES", "plane_directions", "polar_curve", "polar_figure"]

POLAR_SAMPLES = 1801                    #: samples of ψ in [-90°, 90°]: 0.1° apart
STYLES = ("-", "--", "-.", ":")         #: line styles, so that equal curves stay visible
#: a curve within this fraction of the plot's radius of an earlier one is drawn on it, with
#: markers and a note in the legend (1 %: a few pixels, too close to tell the lines apart)
COINCIDENT = 0.01


def plane_directions(phi_o_deg, samples=POLAR_SAMPLES):
    """(ψ (N,) radians in [-π/2, π/2], wo (N, 3)) of the plane through the normal at azimuth
    φo (degrees); z is exactly 0 at ψ = ±90°."""
    if samples < 3:
        raise ParameterError(f"samples={samples} is too few; give at least 3")
    psi_deg = np.linspace(-90.0, 90.0, int(samples))
    phi = np.where(psi_deg >= 0, phi_o_deg, phi_o_deg + 180.0)
    return np.radians(psi_deg), _unit(np.abs(psi_deg), phi)


def polar_curve(brdf, theta_i, phi_i=0.0, phi_o=None, *, cos=False, log=False,
                channel="mean", samples=POLAR_SAMPLES):
    """(ψ, r) of ``brdf`` lit from (θi, φi) in degrees, for wo in the plane at azimuth
    ``phi_o`` (default φi). r is f_r of ``channel`` (:func:`~brdfviz.plots.lobe.reduce_channels`)
    in 1/sr, times cos θo with ``cos``, then log10(1 + r) with ``log``."""
    wi = incident_direction(theta_i, phi_i)
    psi, wo = plane_directions(phi_i if phi_o is None else phi_o, samples)
    r = reduce_channels(evaluate_f(brdf, wi, wo), channel)
    if cos:
        r = r * wo[:, 2]
    if log:
        r = np.log10(1.0 + r)
    return psi, r


def _same_plane(phi_i, phi_o):
    """+1 if the azimuths agree (mod 360), -1 if opposite, 0 otherwise."""
    d = (phi_o - phi_i) % 360.0
    if min(d, 360.0 - d) < 1e-9:
        return 1
    if abs(d - 180.0) < 1e-9:
        return -1
    return 0


def polar_figure(brdfs, labels, theta_i, phi_i=0.0, phi_o=None, *, cos=False, log=False,
                 channel="mean", size=(1000, 800), dpi=100, title=None,
                 samples=POLAR_SAMPLES):
    """A polar plot of one or more BRDFs in one plane (see the module docstring).

    Parameters
    ----------
    brdfs, labels : sequences
        The models and their legend labels.
    theta_i, phi_i : float
        The light direction in degrees.
    phi_o : float, optional
        The azimuth of the plane, degrees (default φi: the plane of incidence).
    cos, log, channel
        As in :func:`polar_curve`.
    size : (int, int)
        Width and height in pixels (at ``dpi``).

    Returns
    -------
    matplotlib.figure.Figure
        Save it with :func:`brdfviz.plots.albedo.save_figure`.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    if len(brdfs) != len(labels) or not brdfs:
        raise ParameterError("give one label per model and at least one model")
    phi_o = phi_i if phi_o is None else float(phi_o)
    w, h = size
    fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    curves = [polar_curve(b, theta_i, phi_i, phi_o, cos=cos, log=log, channel=channel,
                          samples=samples) for b in brdfs]
    top = max(float(r.max()) for _, r in curves)
    ticks = [t for t in MaxNLocator(5).tick_values(0, top if top > 0 else 1.0) if t > 0]
    top = max(ticks[-1], top)
    # the frame: half circles at the radial ticks, rays every 15 degrees (ψ from the normal)
    arc = np.radians(np.linspace(-90, 90, 361))
    for t in ticks:
        edge = t == ticks[-1]
        ax.plot(t * np.sin(arc), t * np.cos(arc), color="black" if edge else "#dddddd",
                lw=0.9 if edge else 0.6, zorder=0)
        for sign in (-1, 1):
            ax.text(sign * t, -0.015 * top, f"{t:g}", ha="center", va="top", fontsize=8)
    for a in range(-90, 91, 15):
        ar = math.radians(a)
        ax.plot([0, top * math.sin(ar)], [0, top * math.cos(ar)], color="#dddddd", lw=0.6,
                zorder=0)
        ax.text(1.05 * top * math.sin(ar), 1.05 * top * math.cos(ar), f"{abs(a)}°",
                ha="center", va="center", fontsize=8, color="#555555")
    ax.plot([-top, top], [0, 0], color="black", lw=0.9, zorder=0)
    quantity = value_title(cos, log, channel, brdfs[0].channels)
    ax.text(0, -0.075 * top, quantity, ha="center", va="top", fontsize=9)

    def ray(angle, text, style, color):
        x, y = top * math.sin(angle), top * math.cos(angle)
        ax.plot([0, x], [0, y], style, color=color, lw=1.6, zorder=1)
        ax.text(1.13 * x, 1.13 * y, text, ha="center", va="center", fontsize=10, color=color)

    ray(0.0, "n", "-", "#222222")
    side = _same_plane(phi_i, phi_o)
    ti = math.radians(theta_i)
    if side:
        ray(side * ti, "light ωi", "-", "#e69a00")
        ray(-side * ti, "mirror", "--", "#7f7f7f")
        plane = ("the plane of incidence" if side == 1 else
                 "the plane of incidence (φo = φi + 180°: the light on the left)")
    else:
        plane = (f"the plane at φo = {phi_o:g}° (the light, at φi = {phi_i:g}°, is out of "
                 f"this plane)")
    noted = False
    for k, ((psi, r), label) in enumerate(zip(curves, labels)):
        same = coincident_with(curves, k, top)
        marks = {}
        if same is not None:        # drawn over an earlier curve: open markers and a note
            noted = True
            j, d = same
            label = f"{label}  (○: on {labels[j]}, within {_percent(d)} of the radius)"
            # thinner than the line under it, so that one shows on both sides
            marks = {"lw": 0.9, "marker": "o", "markevery": 0.035, "mfc": "white", "ms": 5.5,
                     "mew": 1.2}
        ax.plot(r * np.sin(psi), r * np.cos(psi), STYLES[k % len(STYLES)],
                color=LOBE_COLORS[k % len(LOBE_COLORS)], label=label, zorder=2 + k,
                **({"lw": 2.2} | marks))
    ax.set_aspect("equal")
    ax.set_xlim(-1.2 * top, 1.2 * top)
    ax.set_ylim(-0.13 * top, 1.2 * top)
    ax.set_axis_off()
    ax.set_title(title or f"{quantity} in {plane}\nlight at θi = {theta_i:g}°, "
                          f"φi = {phi_i:g}°; angles: θo from the normal, the φo = "
                          f"{phi_o % 360:g}° side on the right", fontsize=10)
    # under the drawing, not at the bottom of the figure: the equal aspect leaves the spare
    # height above and below the whole, not between the plot and its legend
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), fontsize=9, framealpha=0.9,
              ncols=1 if len(brdfs) < 3 or noted else 2)
    return fig


def coincident_with(curves, k, top, tolerance=COINCIDENT):
    """(j, d) of the first curve j < k that curve k lies on, d = max |r_k − r_j| / ``top`` at
    most ``tolerance``; None when there is none. ``curves`` are (ψ, r) pairs on one grid."""
    r = curves[k][1]
    for j in range(k):
        d = float(np.max(np.abs(r - curves[j][1]))) / top
        if d <= tolerance:
            return j, d
    return None


def _percent(x):
    return f"{100 * x:.2g} %"
