"""The scene a renderer draws: camera, spheres, meshes, lights, ambient light and render mode.

A :class:`Scene` is validated and immutable; :mod:`brdfviz.scene_file` builds one from a TOML
file or a dict (:func:`brdfviz.scene_file.load_scene`, :func:`~brdfviz.scene_file.scene_from_dict`),
:func:`brdfviz.sphere.render_sphere` and :func:`brdfviz.raster.rasterize` draw it.
"""

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError, ParameterError
from .geometry import cross
from .files import DATA_DIR
from .spectra.bands import band_values
from .spectra.sources import light_spectrum

__all__ = ["Camera", "Sphere", "Scene", "default_scene_path", "unit_light", "check_samples",
           "MAX_SIDE", "MAX_PIXELS", "MAX_SAMPLES", "DEFAULT_BANDS"]

MAX_SIDE = 16384            #: largest image width or height, pixels


MAX_PIXELS = 1 << 26        #: largest width x height (8192²): a float32 RGB image of 768 MB


MAX_SAMPLES = 16            #: largest k of the k x k sub-pixel samples


DEFAULT_BANDS = 16          #: bands of spectral mode when [render] does not say


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole (perspective) or orthographic camera.

    Attributes
    ----------
    type : str
        ``"perspective"`` or ``"orthographic"``.
    eye, target, up : numpy.ndarray, shape (3,)
        Position, the point looked at, and the up hint (not parallel to ``target - eye``).
    fov_deg : float or None
        Horizontal field of view of a perspective camera, degrees in (0, 180).
    view_width : float or None
        Width of the view of an orthographic camera in world units (the height is
        ``view_width * height / width``: square pixels).
    width, height : int
        Image size in pixels.
    """

    type: str
    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov_deg: float | None
    view_width: float | None
    width: int
    height: int

    @property
    def basis(self):
        """Unit (right, up, forward) vectors: forward toward the target, right = forward x up
        (x to the right in the image), up = right x forward (row 0 at the top)."""
        # geometry.cross and x @ x: np.cross and np.linalg.norm's arithmetic, bit for bit,
        # without their overhead (~50 us a call, twice in each raster frame)
        forward = self.target - self.eye
        forward = forward / math.sqrt(forward @ forward)
        right = cross(forward, self.up)
        right = right / math.sqrt(right @ right)
        return right, cross(right, forward), forward

    @property
    def half_extent(self):
        """(half width, half height) of the image plane: at unit distance (tan of the half
        fields of view) for a perspective camera, in world units for an orthographic one."""
        half = (math.tan(math.radians(self.fov_deg) / 2) if self.type == "perspective"
                else self.view_width / 2)
        return half, half * self.height / self.width


@dataclass(frozen=True, eq=False)
class Sphere:
    """A sphere of the scene: ``center`` (3,), ``radius`` > 0, its ``brdf``, material name
    and ``texture`` (a :class:`brdfviz.textures.Texture`, or None)."""

    center: np.ndarray
    radius: float
    brdf: object
    material: str
    texture: object = None


@dataclass(frozen=True, eq=False)
class Scene:
    """A validated scene (see the module docstring for the file format).

    Attributes
    ----------
    camera : Camera
    spheres : tuple of Sphere
    meshes : tuple of dict
        Validated mesh objects for the rasterizer: keys ``type`` ("mesh"), ``path`` (absolute,
        or None), ``shape`` (or None), ``resolution`` (or None), ``center``, ``scale``,
        ``material`` (name), ``brdf`` and ``texture`` (a Texture, or None).
    lights : tuple of brdfviz.lights.Light
        Directional, point and spot lights (ambient light is in ``ambient``).
    ambient : numpy.ndarray of shape (channels,) or None
        The ambient light c_a, None when the scene has none.
    mode : str
        ``"rgb"`` or ``"spectral"``.
    bands : brdfviz.spectra.Bands or None
        The wavelength bands of spectral mode (None in RGB mode).
    samples : int
        k of the k x k sub-pixel samples.
    exposure : float
        Exposure in stops for encoding (e.g. :func:`brdfviz.spectra.encode_srgb8`).
    channels : int
        3 in RGB mode, ``bands.n`` in spectral mode.
    source : str
        The file it was read from (or the ``where`` given to :func:`scene_from_dict`).
    materials : dict
        Material name -> BRDF, every material defined (used or not).
    """

    camera: Camera
    spheres: tuple
    meshes: tuple
    lights: tuple
    ambient: np.ndarray | None
    mode: str
    bands: object
    samples: int
    exposure: float
    channels: int
    source: str
    materials: dict = field(default_factory=dict)


def default_scene_path():
    """Path of the built-in default scene, ``data/scenes/default.toml`` of the source tree.

    Raises
    ------
    InputError
        The file is not there (brdfviz installed without its data directory).

    Examples
    --------
    >>> default_scene_path().name
    'default.toml'
    """
    path = DATA_DIR / "scenes" / "default.toml"
    if not path.is_file():
        raise InputError(f"the default scene {path} is missing; brdfviz was installed without "
                         f"its data directory")
    return path


def unit_light(scene):
    """Channel values of a white light of unit strength in the scene's mode: (1, 1, 1) in RGB
    mode, D65 of luminance Y = 1 in spectral mode (what a light's number 1 means).

    Examples
    --------
    >>> from brdfviz.scene_file import load_scene
    >>> unit_light(load_scene(default_scene_path())).tolist()
    [1.0, 1.0, 1.0]
    """
    if scene.bands is None:
        return np.ones(3)
    return band_values(light_spectrum("D65"), scene.bands)


def check_samples(samples):
    """``samples`` (k of the k x k sub-pixel samples) as an int, or a ParameterError."""
    if isinstance(samples, bool) or not isinstance(samples, numbers.Integral) \
            or not 1 <= samples <= MAX_SAMPLES:
        raise ParameterError(f"samples={samples!r} is not an integer in [1, {MAX_SAMPLES}] "
                             f"(k for k x k samples per pixel)")
    return int(samples)
