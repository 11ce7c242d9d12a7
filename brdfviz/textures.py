r"""Textures: a UV-mapped image as a spatially varying diffuse coefficient (and ambient k_a).

A :class:`Texture` holds a linear RGB image T (h, w, 3) in [0, 1]; at a fragment with texture
coordinates (u, v) (perspective-correctly interpolated, u across and v down the image, u
repeating and v clamped) it gives T(u, v) by bilinear filtering (Heckbert 1986, Sec. 3.1).
The value replaces the material's diffuse coefficient — ``kd`` of the lecture's models,
``reflectance`` of the physically based ones — and ``ka`` where the model has it. In a
``sum`` it replaces those of the first component that has ``kd`` or ``reflectance`` (the
diffuse lobe of e.g. Lambert + Cook-Torrance; the other components are left as they are).

Shading stays with :class:`brdfviz.shading.ShadingPlan`: the radiance of these models is
affine in that coefficient, channel by channel (c = c_l (k_d (L·n) + specular) + k_a c_a), so

.. math:: L(T) = L_0 + T \odot (L_1 - L_0)

with L_0, L_1 the radiance with the coefficient(s) set to 0 and to 1, each from the unchanged
shading code. :func:`textured_plans` checks that affinity numerically for the material and
refuses one where it fails. Per-vertex (Gouraud) and per-triangle (flat) strategies
interpolate or hold L_0 and L_1 and apply T per pixel (the usual "modulate" of a texture with
per-vertex lighting).

Only RGB scenes (3 channels). A scene file gives an object its texture with the key
``texture = "image.png"`` (:mod:`brdfviz.scene_file`); the Python API can also give one texture
to every object (``texture=`` of :func:`brdfviz.raster.rasterize`).

Texture coordinates of a sphere: those of :func:`brdfviz.raster.mesh.uv_sphere`, u = φ / 2π
(azimuth about +y, from +z toward +x) and v = θ / π (polar angle from +y), which
:func:`sphere_uv` computes from a unit normal.

References
----------
Catmull, E. (1974). A Subdivision Algorithm for Computer Display of Curved Surfaces. PhD
thesis, University of Utah (texture mapping).
Heckbert, P. S. (1986). Survey of Texture Mapping. IEEE CG&A 6(11), 56-67.

Examples
--------
>>> t = checker(4, 2)
>>> t.image.shape, t.sample(np.array([[0.25, 0.25], [0.75, 0.25]])).round(3).tolist()
((4, 4, 3), [[0.9, 0.9, 0.9], [0.1, 0.1, 0.1]])
>>> sphere_uv(np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]])).tolist()
[[0.0, 0.0], [0.25, 0.5], [0.5, 0.5]]
"""

import os
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import BrdfvizWarning, InputError, ParameterError
from .files import DATA_DIR
from .shading import ShadingPlan
from .spectra.colorimetry import import_colour

__all__ = ["Texture", "checker", "read_texture", "textured_plans", "diffuse_target",
           "sphere_uv", "SphereTexturePlan", "CHECKER_PATH"]

CHECKER_PATH = os.fspath(DATA_DIR / "textures" / "checker.png")


@dataclass(frozen=True, eq=False)
class Texture:
    """A linear RGB image (h, w, 3) float64 in [0, 1], sampled bilinearly at (u, v);
    ``source`` is the file it was read from (or "")."""

    image: np.ndarray
    source: str = ""

    def sample(self, uv):
        """T at texture coordinates uv (N, 2): u repeats, v is clamped; (N, 3)."""
        img = self.image
        h, w = img.shape[:2]
        x = np.asarray(uv[:, 0], dtype=np.float64) * w - 0.5
        y = np.clip(np.asarray(uv[:, 1], dtype=np.float64), 0, 1) * h - 0.5
        x0, y0 = np.floor(x), np.floor(y)
        fx, fy = (x - x0)[:, None], (y - y0)[:, None]
        x0 = x0.astype(np.int64)
        y0 = y0.astype(np.int64)
        xa, xb = x0 % w, (x0 + 1) % w
        ya, yb = np.clip(y0, 0, h - 1), np.clip(y0 + 1, 0, h - 1)
        top = img[ya, xa] * (1 - fx) + img[ya, xb] * fx
        bottom = img[yb, xa] * (1 - fx) + img[yb, xb] * fx
        return top * (1 - fy) + bottom * fy


def checker(size=256, squares=8, low=0.1, high=0.9):
    """A procedural checkerboard texture: ``squares`` x ``squares`` squares, grey ``high``
    in the top-left one and ``low`` in its neighbours (linear values)."""
    i, j = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    odd = ((i * squares // size) + (j * squares // size)) % 2
    grey = np.where(odd, low, high)
    return Texture(np.repeat(grey[:, :, None], 3, axis=2).astype(np.float64))


#: the most pixels of a texture image, checked from its header before it is decoded (a
#: 27 KB PNG can declare 15000 x 15000): 8192 x 4096
MAX_TEXTURE_PIXELS = 1 << 25


def read_texture(path):
    """A texture from an 8-bit sRGB image file (PNG, ...), decoded to linear with
    colour-science's sRGB transfer function (IEC 61966-2-1).

    The image's size is read from its header and checked against :data:`MAX_TEXTURE_PIXELS`
    before anything is decoded; whatever Pillow raises on a damaged file is one InputError.
    """
    import struct
    import zlib

    from PIL import Image
    path = os.fspath(path)
    what = f"texture file {path}"
    # Pillow's own errors on malformed files are not all OSError (SyntaxError, ValueError,
    # struct.error, zlib.error, EOFError, DecompressionBombError)
    damaged = (OSError, ValueError, SyntaxError, EOFError, struct.error, zlib.error,
               Image.DecompressionBombError)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")        # Pillow's warnings precede our error
            with Image.open(path) as im:
                w, h = im.size
                if w * h > MAX_TEXTURE_PIXELS:
                    raise InputError(f"{what} is {w} x {h} pixels; a texture has at most "
                                     f"{MAX_TEXTURE_PIXELS} pixels")
                rgb = np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0
    except FileNotFoundError:
        raise InputError(f"{what} does not exist") from None
    except IsADirectoryError:
        raise InputError(f"{what} is a directory; give a PNG or JPEG file") from None
    except damaged as e:
        text = " ".join(str(e).split())[:160] or type(e).__name__
        raise InputError(f"cannot read {what}: {text}") from None
    if rgb.ndim != 3 or rgb.shape[0] == 0 or rgb.shape[1] == 0:
        raise InputError(f"{what} has no pixels")
    colour = import_colour()
    return Texture(np.asarray(colour.cctf_decoding(rgb, function="sRGB"), dtype=np.float64),
                   path)


def sphere_uv(normals):
    """Texture coordinates (N, 2) of points of a sphere with unit outward ``normals`` (N, 3):
    u = φ / 2π in [0, 1) with φ = atan2(n_x, n_z), v = θ / π with θ = acos(n_y), the mapping
    of :func:`brdfviz.raster.mesh.uv_sphere`."""
    n = np.asarray(normals, dtype=np.float64)
    u = np.mod(np.arctan2(n[..., 0], n[..., 2]) / (2 * np.pi), 1.0)
    v = np.arccos(np.clip(n[..., 1], -1.0, 1.0)) / np.pi
    return np.stack([u, v], axis=-1)


def diffuse_target(brdf):
    """(component index or None, parameter names) that a texture replaces in ``brdf``:
    ``kd`` or ``reflectance`` (and ``ka`` if present) of the model, or of the first
    component of a ``sum`` that has one (index into its ``components``).

    Raises
    ------
    ParameterError
        Neither the model nor (for a sum) any component has kd or reflectance.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> diffuse_target(make_brdf("blinn-phong", kd=0.5))
    (None, ('kd', 'ka'))
    >>> diffuse_target(make_brdf("sum", components=[{"model": "phong", "ks": 0.2, "kd": 0},
    ...                                             {"model": "lambert"}]))
    (0, ('kd', 'ka'))
    """
    def keys(b):
        diffuse = next((k for k in ("kd", "reflectance") if k in b.params), None)
        return None if diffuse is None else (diffuse,) + (("ka",) if "ka" in b.params else ())
    if "components" in brdf.params:
        for i, c in enumerate(brdf.params["components"]):
            if keys(c) is not None:
                return i, keys(c)
    elif keys(brdf) is not None:
        return None, keys(brdf)
    raise ParameterError(f"a texture replaces kd or reflectance; the material {brdf.name} "
                         f"has neither (nor, for a sum, any of its components)")


def _with_coefficient(brdf, target, value):
    """``brdf`` with the texture's coefficients (``diffuse_target``) set to ``value``."""
    index, keys = target
    with warnings.catch_warnings():        # reflectance 1 beside a specular lobe: a sum > 1
        warnings.simplefilter("ignore", BrdfvizWarning)
        if index is None:
            return brdf.replace(**{k: value for k in keys})
        components = list(brdf.params["components"])
        components[index] = components[index].replace(**{k: value for k in keys})
        return brdf.replace(components=components)


def textured_plans(brdf, lights, ambient, channels, make=None):
    """(plan with the coefficients at 0, plan at 1) for a textured material (see module doc);
    ``make(brdf, lights, ambient)`` builds a plan (default :class:`brdfviz.shading.ShadingPlan`).

    Raises
    ------
    ParameterError
        Not RGB, no kd / reflectance, or a radiance that is not affine in it.

    Examples
    --------
    >>> from brdfviz import make_brdf
    >>> p0, p1 = textured_plans(make_brdf("lambert", reflectance=0.3), [], [0.1] * 3, 3)
    >>> p0.brdf.params["reflectance"].tolist(), p1.brdf.params["reflectance"].tolist()
    ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    """
    if channels != 3:
        raise ParameterError(f"textures are RGB; the scene has {channels} channels (spectral)")
    target = diffuse_target(brdf)
    keys = target[1]
    b0, b1, bh = (_with_coefficient(brdf, target, x) for x in (0.0, 1.0, 0.5))
    rng = np.random.default_rng(0)
    w = rng.normal(size=(2, 64, 3))
    w[..., 2] = np.abs(w[..., 2])
    w /= np.linalg.norm(w, axis=-1, keepdims=True)
    f0, f1, fh = (b.f_cos(w[0], w[1]) for b in (b0, b1, bh))
    if not np.allclose(fh, (f0 + f1) / 2, rtol=1e-9, atol=1e-12):
        raise ParameterError(f"the material {brdf.name} is not linear in {keys[0]}; a texture "
                             f"cannot replace it")
    make = ShadingPlan if make is None else make
    return make(b0, lights, ambient), make(b1, lights, ambient)


class SphereTexturePlan:
    """A textured sphere's plan for :mod:`brdfviz.sphere`: ``shade`` as
    :meth:`brdfviz.shading.ShadingPlan.shade`, with L = L_0 + T(u, v) (L_1 - L_0) at
    (u, v) = :func:`sphere_uv` of the unit outward normals (the rasterizer's UV-sphere mapping).

    Parameters
    ----------
    texture : Texture
    plans : (ShadingPlan, ShadingPlan)
        From :func:`textured_plans`.
    """

    def __init__(self, texture, plans):
        self.texture, (self.plan0, self.plan1) = texture, plans
        self.channels = self.plan0.channels

    def shade(self, points, normals, wo, tangents=None):
        l0 = self.plan0.shade(points, normals, wo, tangents)
        l1 = self.plan1.shade(points, normals, wo, tangents)
        return l0 + self.texture.sample(sphere_uv(normals)) * (l1 - l0)
