"""Directional albedo against incidence angle, with the white-furnace line at ρ = 1.

Drawn with matplotlib's object-oriented API on an Agg canvas (no pyplot, no display, no
global backend switch), so it works on headless machines and inside other programs.
"""

import numpy as np

CHANNEL_COLORS = ("#c0392b", "#27ae60", "#2e6fd1")      # R, G, B lines of a coloured curve
#: colours of grey curves (one line per model): none of them red, green or blue, so that no
#: model reads as a channel of a coloured one
MODEL_COLORS = ("#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f",
                "#f0c000", "#5a3c8c", "#b85c00")


def _channel_label(i, channels):
    return "RGB"[i] if channels == 3 else f"ch{i}"


def plot_albedo(curves, *, title="Directional albedo ρ(θi)", ylim=None, furnace=True):
    """A figure of ρ(θi) for several models.

    ``curves`` is a sequence of ``(label, albedo)`` where ``albedo`` has ``theta_i`` (1-D,
    radians), ``value`` and ``stderr`` (both (N, C)), like the result of
    :func:`brdfviz.radiometry.albedo`. A model whose channels are equal is drawn as one line;
    otherwise one line per channel. A non-zero standard error is drawn as a ±2σ band. Values
    above the top of the axes (the lecture's Phong grows without bound at grazing incidence)
    are clipped and their maximum written at the edge; the top is at most 1.6, or higher
    where a curve would otherwise be entirely above it. Returns a
    :class:`matplotlib.figure.Figure`; save it with :func:`save_figure`.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 5.2), dpi=150, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    styles = ("-", "--", "-.", ":")
    palette = MODEL_COLORS
    peaks, lows = [], []
    for k, (label, alb) in enumerate(curves):
        theta = np.degrees(np.asarray(alb.theta_i, dtype=float))
        value = np.atleast_2d(np.asarray(alb.value, dtype=float).reshape(len(theta), -1))
        err = np.zeros_like(value) if alb.stderr is None else \
            np.asarray(alb.stderr, dtype=float).reshape(value.shape)
        channels = value.shape[1]
        grey = np.allclose(value, value[:, :1], rtol=1e-9, atol=0)
        lines = [(0, label, palette[k % len(palette)])] if grey else [
            (c, f"{label} ({_channel_label(c, channels)})",
             CHANNEL_COLORS[c] if channels == 3 else palette[(k + c) % len(palette)])
            for c in range(channels)]
        for c, text, color in lines:
            ax.plot(theta, value[:, c], styles[k % len(styles)], color=color, lw=1.8, label=text)
            if np.any(err[:, c] > 0):
                ax.fill_between(theta, value[:, c] - 2 * err[:, c], value[:, c] + 2 * err[:, c],
                                color=color, alpha=0.2, lw=0)
            peaks.append((float(np.nanmax(value[:, c])), float(theta[np.nanargmax(value[:, c])]),
                          color))
            lows.append(float(np.nanmin(value[:, c])))
    top = max([p[0] for p in peaks] + [1.0])
    if ylim is None:       # clip growth toward grazing, but keep every curve partly in view
        ylim = (0.0, min(max(1.1, top * 1.05), max([1.6] + [1.15 * v for v in lows])))
    ax.set_ylim(*ylim)
    if furnace:
        ax.axhline(1.0, color="black", lw=1.3, zorder=1,
                   label="ρ = 1: white furnace (all light reflected)")
        ax.axhspan(1.0, ylim[1], color="#d62728", alpha=0.06, lw=0, zorder=0)
        ax.text(0.01, 1.0, " ρ > 1: more light reflected than received (energy gain)",
                transform=ax.get_yaxis_transform(), ha="left", va="bottom", fontsize=8,
                color="#8b1a1a")
    for peak, at, color in peaks:
        if peak > ylim[1]:
            ax.annotate(f"↑ {peak:.3g} at {at:.0f}°", xy=(at, ylim[1]), xytext=(-4, -4),
                        textcoords="offset points", ha="right", va="top", fontsize=8, color=color)
    ax.set_xlim(0, 90)
    ax.set_xticks(np.arange(0, 91, 15))
    ax.set_xlabel("incidence angle θi [degrees from the normal]")
    ax.set_ylabel("directional albedo ρ(θi) = ∫ f_r cos θo dωo  (dimensionless)")
    ax.set_title(title)
    ax.grid(True, color="#dddddd", lw=0.6)
    ax.legend(loc="best", fontsize=8, framealpha=0.9)
    return fig

