"""What the commands do, as functions: the pictures of ``brdfviz lobe``, ``slice`` and
``albedo`` and the writing of any image or figure, for use from Python.

Each function takes materials as the commands do: a BRDF, a material file (``.toml``) or a
table (``.binary``, ``.csv``, ``.npz``), or a list of them for the pictures that overlay
several; a picture comes back (an (H, W, 3) uint8 image or a matplotlib figure) and
:func:`write_image` writes any of them. They are offered on the front door, imported on first
use: ``brdfviz.plot_lobe``, ``brdfviz.plot_polar``, ``brdfviz.plot_slice``,
``brdfviz.plot_albedo``, ``brdfviz.write_image`` (see ``brdfviz.__init__``, whose other
names, ``measure``, ``fit_table``, ``albedo`` and the rest, are the library's own functions).

Examples
--------
>>> import brdfviz
>>> fig = brdfviz.plot_polar(["data/materials/gold.toml",
...                           brdfviz.make_brdf("phong-normalized", n=40)], theta_i=30)
>>> [text.get_text() for text in fig.axes[0].get_legend().get_texts()]
['gold.toml (cook-torrance)', 'phong-normalized']
"""

import os

import numpy as np

from .errors import InputError
from .images import image_suffix, image_writer, save_figure, write_gif_atomic, write_png_atomic
from .materials import load_material, read_material

__all__ = ["materials_of", "plot_albedo", "plot_lobe", "plot_polar", "plot_slice",
           "write_image"]


def materials_of(materials, labels=None):
    """``[(label, brdf), ...]`` of a material or a list of them: BRDFs (labelled by their
    model) or paths of material files and tables (labelled by their file name and model),
    or ``labels`` when given.

    >>> from brdfviz import make_brdf
    >>> [label for label, _ in materials_of([make_brdf("lambert"), "data/materials/clay.toml"])]
    ['lambert', 'clay.toml (oren-nayar)']
    """
    items = list(materials) if isinstance(materials, (list, tuple)) else [materials]
    if not items:
        raise InputError("no material: give a BRDF, a material file or a table")
    out = []
    for m in items:
        if isinstance(m, (str, os.PathLike)):
            out.append((f"{os.path.basename(os.fspath(m))} ({read_material(m)['model']})",
                        load_material(m)))
        else:
            out.append((m.name, m))
    if labels is not None:
        labels = list(labels)
        if len(labels) != len(out):
            raise InputError(f"{len(labels)} labels for {len(out)} materials")
        out = [(label, b) for label, (_, b) in zip(labels, out)]
    return out


def plot_lobe(materials, theta_i=45.0, phi_i=0.0, *, labels=None, cos=False, log=False,
              channel="mean", resolution=90, size=(1000, 800)):
    """The 3D lobe picture of ``brdfviz lobe``: f_r(wi, wo) as the radius in each direction wo
    for a light from (θi, φi) in degrees, one coloured lobe per material, rendered off
    screen by VTK.

    Parameters
    ----------
    materials : BRDF, path or list of them
        See :func:`materials_of`.
    theta_i, phi_i : float, optional
        The light's direction in degrees (θi from the normal).
    labels : list of str, optional
        The legend's names (default: :func:`materials_of`'s).
    cos, log : bool, optional
        Plot f_r cos θo; plot log10(1 + value).
    channel : {"mean", "luminance"} or int, optional
        Which value of a coloured f_r is plotted.
    resolution : int, optional
        Rings from the pole to the horizon (at least 8).
    size : (int, int), optional
        Width and height of the picture in pixels.

    Returns
    -------
    numpy.ndarray, (H, W, 3) uint8
    """
    from .plots.lobe import lobe_mesh, render_lobes
    pairs = materials_of(materials, labels)
    meshes = [lobe_mesh(b, theta_i, phi_i, resolution=resolution, cos=cos, log=log,
                        channel=channel) for _, b in pairs]
    return render_lobes(meshes, [label for label, _ in pairs], phi_i=phi_i, size=tuple(size))


def plot_polar(materials, theta_i=45.0, phi_i=0.0, phi_o=None, *, labels=None, cos=False,
               log=False, channel="mean", size=(1000, 800)):
    """The polar plot of ``brdfviz lobe --polar``: f_r of each material in the plane through
    the normal at azimuth ``phi_o`` (default ``phi_i``: the plane of incidence), for a light
    from (θi, φi) in degrees. Parameters as :func:`plot_lobe`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .plots.polar import polar_figure
    pairs = materials_of(materials, labels)
    return polar_figure([b for _, b in pairs], [label for label, _ in pairs], theta_i, phi_i,
                        phi_o, cos=cos, log=log, channel=channel, size=tuple(size))


def plot_slice(material, phi_d=90.0, *, phi_h=0.0, resolution=256, channel="mean",
               floor=1e-4, size=(900, 760), label=None):
    """The θh/θd image of ``brdfviz slice``: f_r over the half and difference angles at the
    difference azimuth ``phi_d`` (and ``phi_h``, for anisotropic models), in degrees, on a
    log colour scale down to ``floor`` times the maximum, ``resolution`` pixels a side.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .plots.slice import half_diff_slice, slice_figure
    (name, brdf), = materials_of(material, None if label is None else [label])
    s = half_diff_slice(brdf, phi_d, resolution=resolution, phi_h=phi_h)
    return slice_figure(s, label=name, channel=channel, size=tuple(size), floor=floor)


def plot_albedo(materials, theta_i=tuple(range(90)), *, labels=None, method="quadrature",
                samples=None, seed=0):
    """The albedo curves of ``brdfviz albedo --out``: ρ(θi) of each material at the
    incidence angles ``theta_i`` (degrees), by quadrature or Monte Carlo (``samples`` per
    angle, ``seed``), with the white-furnace line ρ = 1.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .plots.albedo import plot_albedo as figure
    from .radiometry import albedo
    radians = np.radians(np.asarray(theta_i, dtype=float))
    curves = [(label, albedo(b, radians, method=method, samples=samples, seed=seed))
              for label, b in materials_of(materials, labels)]
    return figure(curves, title=f"Directional albedo ρ(θi) ({method})")


def write_image(path, image, *, scene=None, exposure=None):
    """Write a picture or a render to ``path`` (atomically), by its suffix.

    Parameters
    ----------
    path : str or os.PathLike
    image : matplotlib figure, numpy.ndarray or list of arrays
        A figure (:func:`plot_polar`, ...): saved in the suffix's format (``.png``,
        ``.pdf``, ``.svg``). An (H, W, 3) uint8 image (:func:`plot_lobe`): a ``.png``. A
        float (H, W, C) render (:func:`brdfviz.render_sphere`, :func:`brdfviz.rasterize`):
        ``.npy`` float32 linear radiance, ``.exr`` float32 linear sRGB or ``.png`` 8-bit
        sRGB, as ``brdfviz sphere --out`` writes it. A list of (H, W, 3) uint8 frames: a
        looping ``.gif``.
    scene : brdfviz.scene.Scene, optional
        The scene of a render: its exposure and, for a spectral render, its bands (a render
        without a scene is taken as linear sRGB).
    exposure : float, optional
        Stops for an 8-bit encoding of a render (default the scene's, or 0).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import brdfviz
    >>> image = brdfviz.render_sphere(brdfviz.load_scene("data/scenes/default.toml"))
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> write_image(out / "s.png", image, exposure=1)
    >>> write_image(out / "s.npy", image)
    >>> sorted(p.name for p in out.iterdir())
    ['s.npy', 's.png']
    """
    if hasattr(image, "savefig"):
        save_figure(image, path)
        return
    if isinstance(image, (list, tuple)):
        image_suffix(path, (".gif",), what="write_image: frames to")
        write_gif_atomic(path, list(image))
        return
    a = np.asarray(image)
    if a.dtype == np.uint8:
        image_suffix(path, (".png",), what="write_image: an 8-bit image to")
        write_png_atomic(path, a)
        return
    suffix = image_suffix(path, (".png", ".exr", ".npy"), what="write_image: a render to")
    if scene is None:
        if a.ndim != 3 or a.shape[-1] != 3:
            raise InputError(f"write_image: a render of shape {a.shape} is not linear sRGB "
                             f"(H, W, 3); give the scene of a spectral render")
        scene = _LinearSrgb()
    write, _ = image_writer(path, suffix, a, scene, exposure)
    write()


class _LinearSrgb:
    """What :mod:`brdfviz.images` needs of a scene, for a render in linear sRGB."""

    channels, bands, exposure = 3, None, 0.0

