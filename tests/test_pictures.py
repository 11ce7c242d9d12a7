"""The pictures of issue 15 read as they should: every curve visible, legends next to what
they explain, colours that mean one thing, labelled panels, arrows drawn."""

import numpy as np
import pytest
from matplotlib.colors import to_rgb

from brdfviz import make_brdf


def _pixels(fig):
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


def _near(img, color, tol=40):
    """Pixels within ``tol`` (per channel, 0-255) of a matplotlib colour."""
    want = np.round(255 * np.asarray(to_rgb(color))).astype(int)
    return np.all(np.abs(img - want) <= tol, axis=-1)


# -- polar: coincident curves and the legend ---------------------------------------------------
class TestPolarFigure:
    MODELS = (("phong", {"p": 20}), ("phong-normalized", {"n": 20}), ("blinn-phong", {"s": 80}))

    def figure(self):
        from brdfviz.plots.polar import polar_figure
        brdfs = [make_brdf(m, **p) for m, p in self.MODELS]
        labels = ["phong p=20", "phong-normalized n=20", "blinn-phong s=80"]
        return polar_figure(brdfs, labels, 45.0, samples=721)

    def test_coincidence_is_found_by_value(self):
        from brdfviz.plots.polar import COINCIDENT, coincident_with, polar_curve
        curves = [polar_curve(make_brdf(m, **p), 45.0, samples=721) for m, p in self.MODELS]
        top = max(float(r.max()) for _, r in curves)
        assert coincident_with(curves, 0, top) is None
        assert coincident_with(curves, 1, top) is None          # the normalized lobe differs
        j, d = coincident_with(curves, 2, top)                  # Blinn s = 4p on Phong p
        assert j == 0
        assert d == pytest.approx(np.max(np.abs(curves[2][1] - curves[0][1])) / top)
        assert 0 < d <= COINCIDENT

    def test_the_covered_curve_is_marked_and_named_in_the_legend(self):
        fig = self.figure()
        ax = fig.axes[0]
        texts = [t.get_text() for t in ax.get_legend().get_texts()]
        assert texts[0] == "phong p=20" and texts[1] == "phong-normalized n=20"
        assert texts[2].startswith("blinn-phong s=80") and "○: on phong p=20" in texts[2]
        lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
        assert [ln.get_marker() for ln in lines] == ["None", "None", "o"]
        img = _pixels(fig)
        legend = ax.get_legend().get_window_extent(fig.canvas.get_renderer())
        plot = img[:int(img.shape[0] - legend.y1)]            # above the legend: the curves
        from brdfviz.plots.lobe import LOBE_COLORS
        assert _near(plot, LOBE_COLORS[2]).sum() > 300        # the top curve and its markers
        # the covered curve shows on both sides of the thinner one drawn on it
        assert _near(plot, LOBE_COLORS[0], tol=30).sum() > 300

    def test_the_legend_sits_under_the_drawing(self):
        fig = self.figure()
        fig.canvas.draw()
        ax = fig.axes[0]
        renderer = fig.canvas.get_renderer()
        legend = ax.get_legend().get_window_extent(renderer)
        drawing = ax.get_window_extent(renderer)
        height = fig.bbox.height
        assert legend.y1 <= drawing.y0 + 2                   # below the plot, not on it
        assert drawing.y0 - legend.y1 < 0.03 * height        # and with no gap between them


# -- albedo: model colours are not channel colours ---------------------------------------------
def test_albedo_model_colours_differ_from_the_channels():
    from brdfviz.plots.albedo import CHANNEL_COLORS, MODEL_COLORS, plot_albedo
    from brdfviz.radiometry import albedo
    theta = np.radians([0.0, 30.0, 60.0])
    coloured = make_brdf("lambert", reflectance=[0.7, 0.5, 0.3])
    grey = [make_brdf("lambert", reflectance=0.5), make_brdf("phong-normalized", n=20)]
    curves = [("rgb", albedo(coloured, theta))] + [
        (f"grey{k}", albedo(b, theta)) for k, b in enumerate(grey)]
    fig = plot_albedo(curves)
    colours = {ln.get_label(): to_rgb(ln.get_color()) for ln in fig.axes[0].get_lines()}
    channels = [colours[f"rgb ({c})"] for c in "RGB"]
    assert channels == [to_rgb(c) for c in CHANNEL_COLORS]
    for k in range(len(grey)):
        c = np.asarray(colours[f"grey{k}"])
        # far from every channel colour (not merely another shade of it)
        assert min(np.abs(c - np.asarray(ch)).sum() for ch in channels) > 0.3
    for m in MODEL_COLORS:             # the whole palette, not only the first entries
        assert min(np.abs(np.asarray(to_rgb(m)) - to_rgb(ch)).sum()
                   for ch in CHANNEL_COLORS) > 0.3, m


# -- raster --shading all: a label on each panel -----------------------------------------------
def test_raster_all_panels_are_labelled(tmp_path):
    from PIL import Image
    from conftest import ok
    png, npy = tmp_path / "all.png", tmp_path / "all.npy"
    args = ("raster", "--shading", "all", "--tessellation", "12", "--size", "200x120")
    assert "labelled" in ok(*args, "--out", png).output
    ok(*args, "--out", npy)
    img = np.asarray(Image.open(png)).astype(int)
    data = np.load(npy)
    assert img.shape == (120, 600, 3) and data.shape == (120, 600, 3)    # data unlabelled
    from brdfviz.images import encode_render
    from brdfviz.scene import default_scene_path
    from brdfviz.scene_file import load_scene
    plain = encode_render(data, load_scene(default_scene_path())).astype(int)
    changed = np.any(img != plain, axis=-1)
    band = slice(120 - 20, 120)                     # label_frame's dark band: ~1/6 of 120 px
    for k in range(3):
        panel = changed[:, 200 * k:200 * (k + 1)]
        assert not panel[:band.start].any()         # the render itself is untouched
        text = img[band, 200 * k:200 * k + 150]
        light = np.all(text > 180, axis=-1)         # the label's light grey on black
        assert light.sum() > 40, k
    # different words on the three panels: the bands differ from each other
    bands = [img[band, 200 * k:200 * k + 150] for k in range(3)]
    assert np.abs(bands[0] - bands[1]).sum() > 0 and np.abs(bands[1] - bands[2]).sum() > 0


def test_labelled_panels_short_names_when_narrow():
    from brdfviz.raster.compare import labelled_panels
    from brdfviz.scene import default_scene_path
    from brdfviz.scene_file import load_scene
    scene = load_scene(default_scene_path())
    black = np.zeros((64, 96, 3))
    narrow = labelled_panels([black], ["gouraud"], scene)
    wide = labelled_panels([np.zeros((64, 400, 3))], ["gouraud"], scene)
    ink = lambda im: np.flatnonzero(np.any(im > 100, axis=(0, 2)))      # noqa: E731
    assert ink(narrow).size and ink(narrow).max() < 96 - 2    # "Gouraud" fits in 96 px
    assert ink(wide).max() > ink(narrow).max() + 20           # "Gouraud (per vertex)" longer


# -- the comparison figure: text large against the picture's width ----------------------------
def test_comparison_figure_text_is_readable_at_its_width():
    import dataclasses
    from matplotlib.text import Text
    from brdfviz.raster.compare import compare, comparison_figure
    from brdfviz.scene import default_scene_path
    from brdfviz.scene_file import load_scene
    scene = load_scene(default_scene_path())
    scene = dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, width=48,
                                                                  height=48))
    fig = comparison_figure(compare(scene, [6, 12], samples=1), scene)
    img = _pixels(fig)
    width = img.shape[1]
    texts = [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]
    assert len(texts) > 30                      # titles, row labels, colour-bar ticks ...
    sizes_px = [t.get_fontsize() * fig.dpi / 72 for t in texts]
    # shown 1000 px wide (a page, a laptop screen), no text is smaller than ~12 px
    assert min(sizes_px) / width * 1000 >= 12, min(sizes_px) / width
    titles = [ax.get_title() for ax in fig.axes]
    for s in ("flat (per triangle)", "Gouraud (per vertex)", "Phong (per pixel)",
              "analytic sphere"):
        assert sum(t.startswith(s) for t in titles) == 2          # one per tessellation
    assert sum(t.startswith("ΔE2000 ") for t in titles) == 6
    assert img.std() > 20                                          # not blank


# -- fit_spheres.png: a fill light shows the whole disc; fit_lobes.png says why ----------------
def test_sphere_renders_fill_lights_the_whole_disc():
    from brdfviz.gonio.fit import sphere_renders
    lambert = make_brdf("lambert", reflectance=1.0)
    n = 41
    _, (key,) = sphere_renders([lambert], size=n)
    _, (both,) = sphere_renders([lambert], size=n, fill=0.2)
    y, x = (np.mgrid[0:n, 0:n] + 0.5) / n * 2.2 - 1.1              # view_width 2.2
    inside = x ** 2 + y ** 2 < 0.95 ** 2
    lum = lambda im: im.max(axis=-1)                                # noqa: E731
    assert np.sum(lum(key)[inside] == 0) > 40        # the key alone leaves a dark crescent
    assert np.all(lum(both)[inside] > 0)             # with the fill every visible point is lit
    assert np.all(both >= key - 1e-12)               # the fill only adds
    # a Lambertian sphere: the fill adds 0.2 of the key's light where both reach (linearity)
    _, (fill_only,) = sphere_renders([lambert], size=n, light={
        "type": "directional", "direction": [1.0, 1.0, -2.0], "irradiance": 0.2 * np.pi})
    np.testing.assert_allclose(both, key + fill_only, atol=1e-6)


def test_fit_figure_says_why_blinn_phong_misses():
    from brdfviz.demo.fit import MATERIAL, _mirror_peak, _why_blinn_phong_misses
    from brdfviz.brdf import brdf_from_dict
    truth = brdf_from_dict(MATERIAL, "test")
    bp = make_brdf("blinn-phong-normalized", reflectance=[0.55, 0.24, 0.13], specular=0.15,
                   n=120)
    # the Blinn-Phong lobe has one height at the mirror whatever θi; the plastic's rises
    assert _mirror_peak(bp, 15) == pytest.approx(_mirror_peak(bp, 70), rel=1e-9)
    assert _mirror_peak(truth, 70) > 10 * _mirror_peak(truth, 15)
    text = _why_blinn_phong_misses(truth, bp)
    ratio = _mirror_peak(bp, 15) / _mirror_peak(truth, 15)
    assert f"{ratio:.1f}× too high at θi = 15°" in text.replace("\n", " ")
    assert "not a fitting error" in text.replace("\n", " ")


# -- anisotropic lobes: a tangent arrow and a camera that stays put -------------------------
def _view_direction(fig):
    """Unit vector from the focal point to the camera of a LobeFigure."""
    cam = fig.plotter.camera_position
    d = np.asarray(cam.position) - np.asarray(cam.focal_point)
    return d / np.linalg.norm(d)


class TestAnisotropicLobe:
    WARD = {"alpha_x": 0.1, "alpha_y": 0.4}

    def test_isotropy_is_told_by_turning_the_directions(self):
        from brdfviz.plots.lobe import is_isotropic
        assert is_isotropic(make_brdf("phong", p=20))            # says "unknown", is isotropic
        assert is_isotropic(make_brdf("ward", alpha=0.2))
        assert is_isotropic(make_brdf("cook-torrance", alpha_x=0.3, alpha_y=0.3))
        assert not is_isotropic(make_brdf("ward", **self.WARD))
        assert not is_isotropic(make_brdf("cook-torrance", alpha_x=0.1, alpha_y=0.5))
        # a small anisotropy is still seen
        assert not is_isotropic(make_brdf("ward", alpha_x=0.2, alpha_y=0.21))

    def figure(self, name, phi_i, **params):
        from brdfviz.plots.lobe import LobeFigure, lobe_mesh
        mesh = lobe_mesh(make_brdf(name, **params), 45.0, phi_i, resolution=16)
        return LobeFigure([mesh], [name], phi_i=phi_i, size=(320, 256))

    def _tangent_pixels(self, img):
        from brdfviz.plots.lobe import ARROW_COLORS
        return _near(img, ARROW_COLORS["tangent"], tol=45).sum()

    def test_tangent_arrow_and_fixed_camera(self):
        cams, counts = [], []
        for phi in (0.0, 90.0):
            fig = self.figure("ward", phi, **self.WARD)
            try:
                img = fig.screenshot().astype(int)
                cams.append(_view_direction(fig))
                counts.append(self._tangent_pixels(img))
            finally:
                fig.close()
        np.testing.assert_allclose(cams[0], cams[1], atol=1e-12)  # the view does not turn
        assert min(counts) > 30                  # the arrow is drawn (none without it: < 5)

    def test_isotropic_lobe_keeps_its_turning_camera_and_no_arrow(self):
        cams = []
        for phi in (0.0, 90.0):
            fig = self.figure("ward", phi, alpha=0.2)
            try:
                img = fig.screenshot().astype(int)
                cams.append(_view_direction(fig))
                assert self._tangent_pixels(img) < 5
            finally:
                fig.close()
        # the camera turns with the light, 90° about the normal
        turned = np.array([-cams[0][1], cams[0][0], cams[0][2]])
        np.testing.assert_allclose(cams[1], turned, atol=1e-12)
