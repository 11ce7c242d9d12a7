r"""Flat, Gouraud and per-pixel shading against the exact sphere: error maps and the figure.

For a scene with spheres, :func:`compare` rasterizes the spheres tessellated as UV spheres
of each resolution with each strategy, renders the analytic image
(:func:`brdfviz.sphere.render_sphere`, same camera, same pixel centres, same samples) and
measures, at the pixels both draw:

* ΔE2000 (:func:`brdfviz.spectra.delta_e_2000`, colour-science) between the two renders'
  CIE XYZ, after the scene's exposure (what the PNGs show), white D65 with Y = 1;
* the relative radiance error |Y - Y_ref| / max(Y_ref, 1 % of the largest Y_ref), Y the
  luminance (the floor keeps the unlit side from dividing by ~0);
* the peak-highlight error: the brightest pixel's luminance against the analytic one's,
  max Y / max Y_ref - 1 (negative: the highlight is dimmed or missed);
* the highlight's mean ΔE, over the pixels where Y_ref is at least half its maximum;
* the coverage mismatch: pixels only one of the two draws (the polygon outline inside the
  circle), as a fraction of the analytic sphere's pixels.

:func:`comparison_figure` draws one column per strategy and one for the analytic sphere,
and per tessellation three rows: the renders (each with a zoom on the highlight), the ΔE2000
maps and the relative-error maps, with shared colour bars.
"""

import time

import numpy as np

from ..errors import ParameterError
from ..images import encode_render
from ..spectra.bands import bands_to_xyz
from ..spectra.colorimetry import delta_e_2000, linear_srgb_to_xyz
from ..sphere import render_sphere
from . import STRATEGIES, RasterScene

__all__ = ["compare", "error_maps", "comparison_figure", "luminance_and_xyz",
           "labelled_panels", "SHADING_LABELS"]

#: what each strategy is called on the pictures: (full, short for narrow panels)
SHADING_LABELS = {"flat": ("flat (per triangle)", "flat"),
                  "gouraud": ("Gouraud (per vertex)", "Gouraud"),
                  "phong": ("Phong (per pixel)", "Phong")}
NARROW = 160                #: panels narrower than this (pixels) get the short label


def luminance_and_xyz(image, scene):
    """CIE XYZ (H, W, 3) of a render at the scene's exposure, and its Y."""
    scale = 2.0 ** scene.exposure
    xyz = (linear_srgb_to_xyz(image * scale) if scene.mode == "rgb"
           else bands_to_xyz(image * scale, scene.bands))
    return xyz, xyz[..., 1]


def error_maps(image, reference, scene):
    """Per-pixel ΔE2000 and relative radiance error of ``image`` against ``reference`` and the
    summary numbers (see the module docstring). Maps are NaN where either render is empty.

    Returns
    -------
    (delta_e (H, W), relative (H, W), stats dict)
    """
    xyz, y = luminance_and_xyz(image, scene)
    xyz_r, y_r = luminance_and_xyz(reference, scene)
    drawn = np.any(image != 0, axis=-1)
    ref = np.any(reference != 0, axis=-1)
    both = drawn & ref
    de = np.full(y.shape, np.nan)
    rel = np.full(y.shape, np.nan)
    stats = {"pixels": int(both.sum()), "coverage_mismatch": float(np.sum(drawn != ref)
                                                                    / max(1, ref.sum()))}
    if not both.any():
        return de, rel, stats
    de[both] = delta_e_2000(xyz[both], xyz_r[both])
    peak = float(y_r[ref].max())
    floor = max(0.01 * peak, 1e-300)
    rel[both] = np.abs(y[both] - y_r[both]) / np.maximum(y_r[both], floor)
    high = both & (y_r >= 0.5 * peak)
    stats.update(delta_e_mean=float(de[both].mean()), delta_e_max=float(de[both].max()),
                 delta_e_p95=float(np.percentile(de[both], 95)),
                 relative_mean=float(rel[both].mean()),
                 peak_error=float(y[drawn].max() / peak - 1) if peak > 0 else 0.0,
                 highlight_delta_e=float(de[high].mean()) if high.any() else float("nan"))
    return de, rel, stats


def compare(scene, tessellations=(16,), shadings=STRATEGIES, *, samples=None):
    """Rasterize and measure (see the module docstring).

    Parameters
    ----------
    scene : brdfviz.scene.Scene
        With at least one sphere; its meshes are left out (they have no analytic render).
    tessellations : sequence of int
        UV-sphere segments.
    shadings : sequence of str
    samples : int, optional
        k x k samples per pixel for all renders (default the scene's).

    Returns
    -------
    dict
        ``reference`` (H, W, C), ``reference_s``, and ``rows``: per tessellation a dict with
        ``tessellation``, ``triangles`` and ``results``: per strategy ``image``,
        ``delta_e``, ``relative`` (maps), ``stats`` and ``time_s`` (of a second render, so
        numba's compilation or cache load is not in it).

    Examples
    --------
    >>> from brdfviz.scene import default_scene_path
    >>> from brdfviz.scene_file import load_scene
    >>> out = compare(load_scene(default_scene_path()), [8, 32], ["phong"])
    >>> e = [r["results"]["phong"]["stats"]["delta_e_mean"] for r in out["rows"]]
    >>> bool(e[1] < e[0])
    True
    """
    import dataclasses
    if not scene.spheres:
        raise ParameterError(f"{scene.source}: the comparison needs a sphere (type = "
                             f"\"sphere\" under [[objects]]): it is what has an exact render")
    scene = dataclasses.replace(scene, meshes=())
    t0 = time.perf_counter()
    reference = render_sphere(scene, samples=samples)
    out = {"reference": reference, "reference_s": time.perf_counter() - t0, "rows": []}
    for n in tessellations:
        rs = RasterScene(scene, tessellation=n, samples=samples)
        results = {}
        for shading in shadings:
            # warm-up, not timed: numba's cache load, and before it a small image's first
            # frame (numpy's twins: RasterScene._backend); the timed frame is numba's
            for _ in range(2 if rs._backend(shading) == "numpy" else 1):
                rs.render(shading)
            t0 = time.perf_counter()
            image = rs.render(shading)
            elapsed = time.perf_counter() - t0
            de, rel, stats = error_maps(image, reference, scene)
            results[shading] = {"image": image, "delta_e": de, "relative": rel,
                                "stats": stats, "time_s": elapsed}
        out["rows"].append({"tessellation": int(n), "triangles": rs.triangles,
                            "results": results})
    return out


def labelled_panels(images, shadings, scene):
    """Renders side by side as one 8-bit sRGB image (H, n·W, 3), each with its strategy's
    name stamped at its bottom-left corner (the PNG of ``brdfviz raster --shading all``).

    >>> import numpy as np
    >>> from brdfviz.scene import default_scene_path
    >>> from brdfviz.scene_file import load_scene
    >>> black = np.zeros((64, 96, 3))
    >>> labelled_panels([black, black], ["flat", "phong"], load_scene(default_scene_path())).shape
    (64, 192, 3)
    """
    from ..plots.contact import label_frame
    panels = []
    for image, shading in zip(images, shadings):
        full, short = SHADING_LABELS.get(shading, (shading, shading))
        text = full if image.shape[1] >= NARROW else short
        panels.append(label_frame(encode_render(image, scene), text))
    return np.concatenate(panels, axis=1)


def _zoom_box(reference, scene):
    """(row0, row1, col0, col1) of a square about the analytic highlight."""
    _, y = luminance_and_xyz(reference, scene)
    h, w = y.shape
    i, j = np.unravel_index(np.argmax(y), y.shape)
    half = max(8, min(h, w) // 10)
    i0 = int(np.clip(i - half, 0, max(0, h - 2 * half)))
    j0 = int(np.clip(j - half, 0, max(0, w - 2 * half)))
    return i0, min(h, i0 + 2 * half), j0, min(w, j0 + 2 * half)


def comparison_figure(result, scene, *, title=None):
    """The comparison figure (matplotlib Figure) of :func:`compare`'s result.

    One column per strategy and one for the analytic sphere; per tessellation three rows: the
    renders (each with a zoom on the highlight), the ΔE2000 maps and the relative-error maps,
    the colour bars of the two map rows in the analytic column. Few columns keep the text
    large against the width of the picture, so it stays readable when the picture is shown
    scaled down to a page or a screen.
    """
    import os

    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    rows = result["rows"]
    shadings = list(rows[0]["results"])
    ref = result["reference"]
    box = _zoom_box(ref, scene)
    ncols = len(shadings) + 1
    aspect = ref.shape[0] / ref.shape[1]
    side = 2.3                                   # inches per panel
    fig = Figure(figsize=(side * ncols + 0.6, (side * aspect + 0.75) * 3 * len(rows) + 1.0),
                 dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.array(fig.subplots(3 * len(rows), ncols, squeeze=False))
    for ax in axes.flat:
        ax.set_xticks([])
        ax.set_yticks([])
    de_max = max(float(np.nanpercentile(r["results"][s]["delta_e"], 99.5))
                 for r in rows for s in shadings if np.isfinite(r["results"][s]["delta_e"]).any())
    de_max = max(de_max, 1.0)
    cmap_de = matplotlib.colormaps["magma"].with_extremes(bad="#202020")
    cmap_rel = matplotlib.colormaps["viridis"].with_extremes(bad="#202020")
    font = {"fontsize": 11}
    for r, row in enumerate(rows):
        top, de_row, rel_row = axes[3 * r], axes[3 * r + 1], axes[3 * r + 2]
        images = [(SHADING_LABELS.get(s, (s,))[0], row["results"][s]["image"])
                  for s in shadings] + [("analytic sphere", ref)]
        for c, (label, img) in enumerate(images):
            ax = top[c]
            rgb8 = encode_render(img, scene)
            ax.imshow(rgb8, interpolation="nearest")
            i0, i1, j0, j1 = box
            ax.add_patch(Rectangle((j0 - 0.5, i0 - 0.5), j1 - j0, i1 - i0, fill=False,
                                   ec="#40c0ff", lw=1.0))
            inset = ax.inset_axes([0.6, 0.0, 0.4, 0.4])
            inset.imshow(rgb8[i0:i1, j0:j1], interpolation="nearest")
            inset.set_xticks([])
            inset.set_yticks([])
            for spine in inset.spines.values():
                spine.set_edgecolor("#40c0ff")
            if c < len(shadings):
                res = row["results"][shadings[c]]
                ax.set_title(f"{label}\npeak {100 * res['stats'].get('peak_error', 0):+.0f} %,"
                             f" {1e3 * res['time_s']:.0f} ms", **font)
            else:
                ax.set_title(f"{label}\n(exact, ray cast)", **font)
        top[0].set_ylabel(f"{row['tessellation']} segments\n{row['triangles']} triangles",
                          fontsize=12)
        for k, s in enumerate(shadings):
            res = row["results"][s]
            st = res["stats"]
            im_de = de_row[k].imshow(res["delta_e"], cmap=cmap_de, vmin=0, vmax=de_max,
                                     interpolation="nearest")
            de_row[k].set_title(f"ΔE2000 {s}\nmean {st.get('delta_e_mean', np.nan):.2f}, "
                                f"max {st.get('delta_e_max', np.nan):.1f}", **font)
            im_rel = rel_row[k].imshow(100 * res["relative"], cmap=cmap_rel, vmin=0, vmax=50,
                                       interpolation="nearest")
            rel_row[k].set_title(f"rel. error {s}\nmean "
                                 f"{100 * st.get('relative_mean', np.nan):.1f} %", **font)
        de_row[0].set_ylabel("ΔE2000", fontsize=12)
        rel_row[0].set_ylabel("|Y − Y_exact| / Y_exact", fontsize=12)
        for ax, im, label in ((de_row[-1], im_de, "ΔE2000"),
                              (rel_row[-1], im_rel, "relative radiance error (%)")):
            ax.set_axis_off()           # the analytic column holds the maps' colour bars
            cax = ax.inset_axes([0.08, 0.04, 0.1, 0.92])
            cb = fig.colorbar(im, cax=cax, extend="max")
            cb.set_label(label, fontsize=11)
            cb.ax.tick_params(labelsize=10)
    fig.suptitle(title or f"Flat vs Gouraud vs per-pixel shading of "
                          f"{os.path.basename(scene.source)}:\ntessellated UV spheres against "
                          f"the exact sphere (inset: the highlight, boxed)", fontsize=14)
    return fig
