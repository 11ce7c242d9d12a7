r"""Contact sheets and animations of lit spheres: one material under many light directions.

The lecture shows a Lambertian sphere lit from different directions side by side; this module
makes that picture for any scene. :func:`sweep_tiles` renders the scene under one directional
light per (θ, φ) (:func:`brdfviz.sphere.render_light_sweep`, which intersects the spheres once
per batch of directions) and encodes each image as 8-bit sRGB
(:func:`brdfviz.images.to_linear_srgb` for spectral scenes, then
:func:`brdfviz.spectra.encode_srgb8` with the exposure); :func:`contact_sheet` lays tiles out
in a labelled grid under a title; :func:`label_frame` stamps a caption on an animation frame.
Write the results with :func:`brdfviz.images.write_png_atomic` and
:func:`brdfviz.images.write_gif_atomic`.

Directions are the camera-frame angles of :func:`brdfviz.sphere.light_direction`: θ from the
direction toward the camera (0: head-on, 90°: from the side, 180°: from behind), φ about the
view axis from the camera's right toward its up (0: from the right, 90°: from above).

Text is drawn with Pillow in DejaVu Sans (the font matplotlib ships, found without importing
matplotlib), which has the Greek letters; sheets are composed in numpy. No display is needed.

Examples
--------
>>> import numpy as np
>>> tiles = [np.full((32, 32, 3), v, np.uint8) for v in (0, 128, 255)]
>>> sheet = contact_sheet(tiles, ["a", "b", "c"], title="three greys", columns=3)
>>> sheet.dtype, sheet.shape[2], sheet.shape[1] >= 3 * 32
(dtype('uint8'), 3, True)
>>> ring_directions(4)
[(60.0, 0.0), (60.0, 90.0), (60.0, 180.0), (60.0, 270.0)]
"""

import functools
import math
import os
import time

import numpy as np

from ..images import encode_render
from ..sphere import render_light_sweep

__all__ = ["ring_directions", "grid_directions", "direction_label",
           "sweep_tiles", "contact_sheet", "label_frame", "font", "SWEEP_FLOATS"]

#: Most float32 values a batch of sweep images may hold at once (256 MB); more directions
#: are rendered in several batches, each encoded to 8 bits before the next.
SWEEP_FLOATS = 1 << 26
WHITE, INK, GREY_INK = (255, 255, 255), (20, 20, 20), (90, 90, 90)


# -- directions -----------------------------------------------------------------------------

def ring_directions(n, theta_deg=60.0):
    """``n`` directions (θ, φ) in degrees on a ring about the view axis: θ fixed, φ = 360° k/n
    for k = 0 ... n-1 (starting from the right, turning toward the top).

    >>> ring_directions(3, 45)
    [(45.0, 0.0), (45.0, 120.0), (45.0, 240.0)]
    """
    return [(float(theta_deg), 360.0 * k / n) for k in range(int(n))]


def grid_directions(thetas_deg, phis_deg):
    """Every (θ, φ) of ``thetas_deg`` x ``phis_deg``, row by row (θ the row, φ the column)."""
    return [(float(t), float(p)) for t in thetas_deg for p in phis_deg]


def _deg(x):
    text = f"{x:.1f}".rstrip("0").rstrip(".")
    return "0" if text == "-0" else text


def direction_label(theta_deg, phi_deg):
    """A tile caption such as ``θ 60°  φ 22.5°``.

    >>> direction_label(60, 22.5)
    'θ 60°  φ 22.5°'
    """
    return f"θ {_deg(theta_deg)}°  φ {_deg(phi_deg)}°"


# -- rendering and encoding -----------------------------------------------------------------


def sweep_tiles(scene, light_dirs, *, samples=None, exposure=None, irradiance=None,
                max_floats=SWEEP_FLOATS):
    """The scene under one directional light per direction, each image encoded to 8 bits.

    Parameters
    ----------
    scene : brdfviz.scene.Scene
    light_dirs : sequence of (float, float)
        (θ, φ) in degrees (:func:`brdfviz.sphere.light_direction`).
    samples : int, optional
        k x k samples per pixel (default ``scene.samples``).
    exposure : float, optional
        Stops (default ``scene.exposure``).
    irradiance : optional
        As :func:`brdfviz.sphere.render_light_sweep` (default: the scene's first light's, see
        :func:`brdfviz.sphere.sweep_irradiance`).
    max_floats : int, optional
        Directions are rendered in batches holding at most this many float32 values.

    Returns
    -------
    tiles : list of numpy.ndarray, each (H, W, 3) uint8
    stats : dict
        ``min`` and ``max`` of the linear radiance over every channel and image (the raw
        channels: bands for a spectral scene), ``render_s`` and ``encode_s`` (seconds).
    """
    dirs = [(float(t), float(p)) for t, p in light_dirs]
    cam = scene.camera
    per_image = cam.width * cam.height * scene.channels
    batch = max(1, min(len(dirs), max_floats // max(per_image, 1)))
    tiles, lo, hi, t_render, t_encode = [], math.inf, -math.inf, 0.0, 0.0
    for start in range(0, len(dirs), batch):
        t0 = time.perf_counter()
        images = render_light_sweep(scene, dirs[start:start + batch], samples=samples,
                                    irradiance=irradiance)
        t1 = time.perf_counter()
        stack = np.stack(images)
        lo, hi = min(lo, float(stack.min())), max(hi, float(stack.max()))
        tiles.extend(encode_render(stack, scene, exposure))
        t_encode += time.perf_counter() - t1
        t_render += t1 - t0
    if not dirs:
        lo = hi = 0.0
    return tiles, {"min": lo, "max": hi, "render_s": t_render, "encode_s": t_encode}


# -- text -----------------------------------------------------------------------------------

def font_path(bold=False):
    """DejaVu Sans from matplotlib's data directory, found without importing matplotlib."""
    import importlib.util
    spec = importlib.util.find_spec("matplotlib")
    if spec is None or not spec.submodule_search_locations:
        return None
    name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
    for root in spec.submodule_search_locations:
        path = os.path.join(root, "mpl-data", "fonts", "ttf", name)
        if os.path.isfile(path):
            return path
    return None


@functools.lru_cache(maxsize=32)
def font(size, bold=False):
    """A Pillow font of ``size`` pixels: DejaVu Sans (with θ, φ, ρ ...), else Pillow's own."""
    from PIL import ImageFont
    path = font_path(bold)
    if path is not None:
        return ImageFont.truetype(path, size)
    return ImageFont.load_default(size=size)


def _text_width(text, f):
    return f.getlength(text)


def _line_height(f):
    ascent, descent = f.getmetrics()
    return ascent + descent


def _wrap(text, f, width):
    """Lines of ``text`` no wider than ``width`` pixels (greedy, at spaces; a word longer than
    the width gets a line of its own)."""
    lines = []
    for paragraph in str(text).split("\n"):
        line = ""
        for word in paragraph.split(" "):
            trial = f"{line} {word}" if line else word
            if line and _text_width(trial, f) > width:
                lines.append(line)
                line = word
            else:
                line = trial
        lines.append(line)
    return lines


# -- sheets and frames ----------------------------------------------------------------------

def figure_tile(fig):
    """A matplotlib figure drawn into an (H, W, 3) uint8 RGB array: a tile for
    :func:`contact_sheet` (drawn on the figure's own canvas, Agg for the figures of
    :mod:`brdfviz.plots`)."""
    fig.canvas.draw()
    return np.ascontiguousarray(np.asarray(fig.canvas.buffer_rgba())[:, :, :3])


def contact_sheet(tiles, labels=None, *, title=None, subtitle=None, columns=None, pad=None,
                  min_width=560, background=WHITE, ink=INK):
    """Tiles in a labelled grid under a title, as one (H, W, 3) uint8 image.

    Parameters
    ----------
    tiles : sequence of numpy.ndarray
        (h, w, 3) uint8 images, all the same size.
    labels : sequence of str, optional
        One caption per tile, drawn centred under it (``\\n`` starts a new line).
    title, subtitle : str, optional
        Drawn at the top (bold, then regular), wrapped to the sheet's width.
    columns : int, optional
        Tiles per row (default ⌈√n⌉; 16 tiles: 4 x 4).
    pad : int, optional
        Pixels between tiles and around the grid (default from the tile size).
    min_width : int, optional
        The sheet is at least this wide (the grid is centred), so a title fits.

    Returns
    -------
    numpy.ndarray, (H, W, 3) uint8
    """
    from PIL import Image, ImageDraw
    tiles = [np.asarray(t) for t in tiles]
    if not tiles:
        raise ValueError("contact_sheet needs at least one tile")
    h, w = tiles[0].shape[:2]
    if any(t.shape != tiles[0].shape or t.dtype != np.uint8 or t.ndim != 3 or t.shape[2] != 3
           for t in tiles):
        raise ValueError("contact_sheet: tiles must all be (h, w, 3) uint8 of one size")
    if labels is not None and len(labels) != len(tiles):
        raise ValueError("contact_sheet: one label per tile")
    n = len(tiles)
    cols = max(1, min(n, columns or math.ceil(math.sqrt(n))))
    rows = math.ceil(n / cols)
    side = min(h, w)
    pad = max(4, round(side / 24)) if pad is None else pad
    f_label = font(int(np.clip(round(side / 14), 11, 20)))
    label_lines = [str(s).split("\n") for s in labels] if labels else []
    label_w = max((_text_width(line, f_label) for lines in label_lines for line in lines),
                  default=0)
    cell_w = max(w, math.ceil(label_w) + 4)
    n_lines = max((len(lines) for lines in label_lines), default=0)
    label_h = (n_lines * (_line_height(f_label) + 1) + pad // 2) if labels else 0
    grid_w = cols * cell_w + (cols + 1) * pad
    width = max(grid_w, min_width)
    f_title = font(int(np.clip(round(width / 48), 13, 22)), bold=True)
    f_sub = font(int(np.clip(round(width / 64), 11, 16)))
    head = []
    for text, f, color in ((title, f_title, ink), (subtitle, f_sub, GREY_INK)):
        if text:
            head += [(line, f, color) for line in _wrap(text, f, width - 2 * pad)]
    head_h = sum(_line_height(f) + 2 for _, f, _ in head) + (pad if head else 0)
    height = head_h + rows * (h + label_h) + (rows + 1) * pad
    sheet = np.empty((height, width, 3), np.uint8)
    sheet[:] = background
    x0 = (width - grid_w) // 2 + pad
    y0 = head_h + pad
    for i, tile in enumerate(tiles):
        r, c = divmod(i, cols)
        x = x0 + c * (cell_w + pad) + (cell_w - w) // 2
        y = y0 + r * (h + label_h + pad)
        sheet[y:y + h, x:x + w] = tile
    img = Image.fromarray(sheet)
    draw = ImageDraw.Draw(img)
    y = pad // 2 + 2
    for line, f, color in head:
        draw.text((pad, y), line, font=f, fill=color)
        y += _line_height(f) + 2
    for i, lines in enumerate(label_lines):
        r, c = divmod(i, cols)
        cx = x0 + c * (cell_w + pad) + cell_w / 2
        y = y0 + r * (h + label_h + pad) + h + pad // 4
        for line in lines:
            draw.text((cx - _text_width(line, f_label) / 2, y), line, font=f_label, fill=ink)
            y += _line_height(f_label) + 1
    return np.asarray(img)


def label_frame(frame, text):
    """``frame`` ((H, W, 3) uint8) with ``text`` on a dark band at its bottom-left corner."""
    from PIL import Image, ImageDraw
    img = Image.fromarray(np.ascontiguousarray(frame, dtype=np.uint8))
    f = font(int(np.clip(round(min(img.size) / 16), 9, 20)))
    draw = ImageDraw.Draw(img)
    m = max(2, round(min(img.size) / 64))
    tw, th = _text_width(text, f), _line_height(f)
    draw.rectangle([0, img.size[1] - th - 2 * m, tw + 2 * m, img.size[1]], fill=(0, 0, 0))
    draw.text((m, img.size[1] - th - m), text, font=f, fill=(235, 235, 235))
    return np.asarray(img)
