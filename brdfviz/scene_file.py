r"""Scene files: TOML in, a validated, immutable :class:`brdfviz.scene.Scene` out.

A scene file (read with the standard library's :mod:`tomllib`) has these tables; every key is
optional unless marked, and any other key is an error that names the file and the key::

    [camera]
    type = "perspective"          # or "orthographic"
    eye = [0, 0, 5]               # default [0, 0, 5]
    target = [0, 0, 0]            # default [0, 0, 0]
    up = [0, 1, 0]                # default [0, 1, 0]; not parallel to target - eye
    fov_deg = 30                  # perspective only: horizontal field of view, (0, 180); default 30
    view_width = 3                # orthographic only: world units across the image; default 3
    width = 256                   # pixels, 1 ... 16384 (and at most 2**26 pixels in all)
    height = 256

    [[objects]]                   # any number
    type = "sphere"               # required: "sphere" or "mesh"
    center = [0, 0, 0]            # default [0, 0, 0]
    radius = 1                    # > 0, default 1
    material = "plastic"          # required: a name defined under [materials]
    texture = "checker.png"       # optional, RGB mode only: an image (PNG or JPEG, 8-bit
                                  # sRGB), relative to the scene file, as a spatially varying
                                  # kd / reflectance (and ka); see Textures below

    [[objects]]
    type = "mesh"                 # for the rasterizer; the analytic sphere renderer ignores it
    path = "bunny.obj"            # .obj or .ply, relative to the scene file; or instead:
    shape = "icosphere"           # "uv-sphere" | "icosphere"
    resolution = 3                # uv-sphere: segments in [3, 4096] (default 32);
                                  # icosphere: subdivisions in [0, 8] (default 3)
    center = [0, 0, 0]            # default [0, 0, 0]
    scale = 1                     # > 0, default 1
    material = "plastic"          # required
    texture = "checker.png"       # optional, as for a sphere (the mesh needs texture
                                  # coordinates: a uv-sphere shape, or an OBJ with vt)

    [materials.plastic]           # a table per material: brdf_from_dict's dict
    model = "blinn-phong"         # required (unless `file` gives it)
    kd = [0.5, 0.2, 0.1]
    file = "../materials/x.toml"  # optional: a material file (brdfviz.materials), relative to the
                                  # scene file; the other keys of the table override its keys

    [[lights]]                    # any number
    type = "point"                # required: directional | point | spot (| ambient, added to
                                  # [ambient])
    position = [2, 2, 3]          # ... the light's parameters (brdfviz.lights)
    intensity = 10                # a number or [r, g, b]
    spectrum = "D65"              # optional: a CIE illuminant colour-science knows, or
    temperature_K = 3200          # optional: a blackbody; either one, with a scalar
                                  # irradiance / intensity / color

    [ambient]
    color = [0.02, 0.02, 0.02]    # c_a; `spectrum` / `temperature_K` allowed as for lights

    [render]
    mode = "rgb"                  # or "spectral"
    bands = 16                    # spectral mode: wavelength bands over 380-780 nm, [2, 401]
    samples = 1                   # k: k x k sub-pixel samples per pixel, [1, 16]
    exposure = 0                  # stops, for the PNG encoding (the CLI applies it)

Angles are in degrees. ``meshes`` are validated and kept (as dicts) for the rasterizer;
:func:`brdfviz.sphere.render_sphere` draws the spheres only.

Textures
--------
An object's ``texture`` is read when the scene is loaded (a missing or unreadable image is
an error naming the key and the file) into a :class:`brdfviz.textures.Texture`, kept
on the :class:`Sphere` or mesh dict. The rasterizer (``brdfviz raster``) uses it in place of
the material's diffuse coefficient: ``kd`` or ``reflectance``, and ``ka`` if the model has
it; for a ``sum``, those of its first component that has ``kd`` or ``reflectance`` (the
diffuse lobe); a material with neither is an error. The image is UV-mapped: u across the
image (repeating), v down it; a sphere (a UV sphere in the rasterizer) has u = azimuth / 2π
about +y and v = polar angle / π from +y (:func:`brdfviz.textures.sphere_uv`), so the
image's top row is the north pole. The analytic renderer (:func:`brdfviz.sphere.
render_sphere`: ``brdfviz sphere`` and the reference of ``brdfviz raster --compare-out``)
textures its spheres the same way, at the exact (u, v) of each hit point
(:class:`brdfviz.textures.SphereTexturePlan`); the rasterizer interpolates (u, v)
across the triangles, so the two converge with the tessellation.

Colours
-------
*RGB mode* (3 channels, linear sRGB): a material's colour parameter is a number or
``[r, g, b]``; a reflectance-like parameter (a colour parameter whose range is [0, 1]:
``reflectance``, ``specular``, ``kd``, ``ks``, ``ka``, ``f0``) may also be a ColorChecker patch
name (``"blue sky"``) or a ``.csv`` file of ``wavelength_nm,reflectance`` (relative to the
scene file), which becomes :func:`brdfviz.spectra.rgb_of_reflectance` of it. A light with
``spectrum`` or ``temperature_K`` gets its scalar times :func:`brdfviz.spectra.rgb_of_light`.

*Spectral mode* (``bands`` channels, the band means of :class:`brdfviz.spectra.Bands`): every
colour parameter becomes ``bands`` values (defaults included, so the model has that many
channels).

* Materials: a number is a constant spectrum; a patch name or CSV gives
  :func:`brdfviz.spectra.band_values` of that reflectance; an ``[r, g, b]`` triple of a
  reflectance-like parameter is turned into a spectrum by Mallett & Yuksel's (2019) sRGB basis
  (colour-science's ``colour.recovery``), ρ(λ) = r B_r(λ) + g B_g(λ) + b B_b(λ), renormalized
  so that B_r + B_g + B_b = 1 exactly (then [c, c, c] is the constant c, as a number is).
  A triple of another colour parameter (the optical constants ``eta`` and ``k``) is refused:
  they are not colours; give one number, constant over wavelength.
* Lights (``irradiance``, ``intensity``, ambient ``color``): with ``spectrum`` /
  ``temperature_K`` the scalar times :func:`brdfviz.spectra.light_spectrum` (Y = 1). Without,
  a number or ``[r, g, b]`` is a linear sRGB colour as in RGB mode, and its spectrum is the
  Mallett-Yuksel spectrum of the triple times D65 (scaled to Y = 1), as Mitsuba 3 does for an
  RGB emitter: so a number c is c times D65, the same white as [c, c, c] in RGB mode, and a
  scene looks the same in both modes (up to the band error). For an equal-energy light write
  ``spectrum = "E"``.

References
----------
Mallett, I. & Yuksel, C. (2019). Spectral Primary Decomposition for Rendering with sRGB
Reflectance. Eurographics Symposium on Rendering - DL-only and Industry Track.
doi:10.2312/sr.20191216 (colour-science: ``colour.recovery.RGB_to_sd_Mallett2019``).
Jakob, W. et al. Mitsuba 3 documentation, "Spectra" (RGB emitters times the D65 spectrum).

Examples
--------
>>> scene = scene_from_dict({
...     "camera": {"type": "orthographic", "view_width": 2.5, "width": 8, "height": 6},
...     "objects": [{"type": "sphere", "material": "grey"}],
...     "materials": {"grey": {"model": "lambert", "reflectance": 0.5}},
...     "lights": [{"type": "directional", "direction": [0, 0, -1], "irradiance": 3.0}]})
>>> scene.camera.width, scene.camera.height, scene.channels, len(scene.spheres)
(8, 6, 3, 1)
>>> scene_from_dict({"camera": {"fov_deg": 200}}, "scene.toml")
Traceback (most recent call last):
...
brdfviz.scene_file.SceneError: scene.toml: camera.fov_deg=200 is out of range (0, 180) degrees
"""

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .brdf import brdf_from_dict
from .errors import InputError, ParameterError
from .files import read_toml
from .lights import LIGHTS, Ambient
from .materials import read_material
from .scene import (
    DEFAULT_BANDS,
    MAX_PIXELS,
    MAX_SAMPLES,
    MAX_SIDE,
    Camera,
    Scene,
    Sphere,
)
from .spectra.bands import Bands, band_values
from .spectra.recovery import rgb_to_bands
from .spectra.sources import (
    light_spectrum,
    reflectance_spectrum,
    rgb_of_light,
    rgb_of_reflectance,
)
from .textures import diffuse_target, read_texture
from .tomlcheck import MAX_COORDINATE, Place, choice, file, integer, number, table, vector

__all__ = ["SceneError", "load_scene", "scene_from_dict", "scene_with"]

MIN_BANDS = 2               # a model with one colour value has 3 channels (params.Parametrized)
MAX_EXPOSURE = 64           # stops: 2**64 is far beyond any display, and finite
MAX_SCALE = 1e6             # a mesh's scale: its coordinates (at most MAX_COORDINATE) stay finite
MESH_SHAPES = {"uv-sphere": (3, 4096, 32), "icosphere": (0, 8, 3)}   # low, high, default


class SceneError(ParameterError):
    """A scene file (or dict) is malformed; the message names the file and the key."""


# -- the scene ------------------------------------------------------------------------------


# -- reading --------------------------------------------------------------------------------


def load_scene(path):
    """Read and validate a TOML scene file.

    Parameters
    ----------
    path : str or os.PathLike
        The file. Relative paths inside it (CSV reflectances, material files, meshes) are
        relative to its directory.

    Returns
    -------
    Scene

    Raises
    ------
    InputError
        The file does not exist, cannot be read, or is not valid TOML (one line naming the
        file, the line and the column).
    SceneError
        Any problem with its content (a :class:`~brdfviz.errors.ParameterError`), naming the
        file and the key.

    Examples
    --------
    >>> from brdfviz.scene import default_scene_path
    >>> scene = load_scene(default_scene_path())
    >>> scene.camera.width, scene.mode, [type(l).__name__ for l in scene.lights]
    (256, 'rgb', ['Point'])
    """
    path = os.fspath(path)
    data = read_toml(path, "scene file")
    return scene_from_dict(data, path, base_dir=os.path.dirname(os.path.abspath(path)))


TOP_KEYS = ("camera", "objects", "materials", "lights", "ambient", "render")


def scene_from_dict(d, where="scene", *, base_dir=None):
    """Validate a scene given as a dict (a parsed TOML file) and build it.

    Parameters
    ----------
    d : dict
        The tables of the module docstring.
    where : str, optional
        The name errors give as the file (``load_scene`` passes the path).
    base_dir : str or os.PathLike, optional
        Directory that relative paths are relative to (default: the working directory).

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        Unknown keys, wrong types, vectors of the wrong length, non-finite numbers, values out
        of range, a camera that looks nowhere, undefined materials, ... (naming ``where`` and
        the key).
    InputError
        A file the scene refers to (CSV, material, mesh) is missing or malformed.
    """
    at = Place(str(where), error=SceneError)
    d = table(d, at, TOP_KEYS, what="a scene")
    mode, bands, samples, exposure = _render(d.get("render", {}), at["render"])
    colours = _Colours(mode, bands, Path(base_dir) if base_dir is not None else Path.cwd())
    camera = _camera(d.get("camera", {}), at["camera"])
    materials = _materials(d.get("materials", {}), at["materials"], colours)
    spheres, meshes = _objects(d.get("objects", []), at["objects"], materials, colours)
    lights, ambient = _lights(d.get("lights", []), at["lights"], colours)
    if "ambient" in d:
        ambient = _add(ambient, _ambient(d["ambient"], at["ambient"], colours))
    channels = 3 if bands is None else bands.n
    return Scene(camera=camera, spheres=spheres, meshes=meshes, lights=lights, ambient=ambient,
                 mode=mode, bands=bands, samples=samples, exposure=exposure, channels=channels,
                 source=str(where), materials=materials)


def _add(a, b):
    return b if a is None else a + b


# -- [render] and [camera] ------------------------------------------------------------------

RENDER_KEYS = ("mode", "bands", "samples", "exposure")


def _render(d, at):
    """(mode, Bands or None, samples, exposure) of the [render] table."""
    d = table(d, at, RENDER_KEYS)
    mode = choice(d.get("mode", "rgb"), at["mode"], ("rgb", "spectral"))
    n = integer(d.get("bands", DEFAULT_BANDS), at["bands"], MIN_BANDS, 401)
    samples = integer(d.get("samples", 1), at["samples"], 1, MAX_SAMPLES)
    exposure = number(d.get("exposure", 0.0), at["exposure"], -MAX_EXPOSURE, MAX_EXPOSURE,
                      unit="stops")
    bands = None
    if mode == "spectral":
        bands = Bands.from_n(n)
    return mode, bands, samples, exposure


CAMERA_KEYS = ("type", "eye", "target", "up", "fov_deg", "view_width", "width", "height")


def _camera(d, at):
    d = table(d, at, CAMERA_KEYS)
    kind = choice(d.get("type", "perspective"), at["type"], ("perspective", "orthographic"))
    own, other = ("fov_deg", "view_width") if kind == "perspective" else ("view_width", "fov_deg")
    if other in d:
        article = "an" if kind == "orthographic" else "a"
        raise at[other].error(f" is not used by {article} {kind} camera, which takes {own}")
    eye = vector(d.get("eye", [0.0, 0.0, 5.0]), at["eye"])
    target = vector(d.get("target", [0.0, 0.0, 0.0]), at["target"])
    up = vector(d.get("up", [0.0, 1.0, 0.0]), at["up"])
    view = target - eye
    if not np.any(view):
        raise at["target"].error(f"={target.tolist()} is the camera's eye; the camera needs a "
                                 f"target other than its position")
    if not np.any(up):
        raise at["up"].error("=[0, 0, 0] is the zero vector; give the image's up direction")
    sin = np.linalg.norm(np.cross(view / np.linalg.norm(view), up / np.linalg.norm(up)))
    if not sin > 1e-9:
        raise at["up"].error(f"={up.tolist()} is parallel to the view direction target - eye "
                             f"= {view.tolist()}; give an up direction across it")
    fov = view_width = None
    if kind == "perspective":
        fov = number(d.get("fov_deg", 30.0), at["fov_deg"], 0, 180, open_low=True,
                      open_high=True, unit="degrees")
    else:
        view_width = number(d.get("view_width", 3.0), at["view_width"], 0, MAX_COORDINATE,
                            open_low=True, unit="world units")
    width = integer(d.get("width", 256), at["width"], 1, MAX_SIDE, "a whole number of pixels")
    height = integer(d.get("height", 256), at["height"], 1, MAX_SIDE, "a whole number of pixels")
    if width * height > MAX_PIXELS:
        raise at["width"].error(f" x height = {width} x {height} is {width * height} pixels; "
                                f"at most {MAX_PIXELS} (8192 x 8192) are allowed")
    return Camera(kind, eye, target, up, fov, view_width, width, height)


# -- colours: RGB and spectral --------------------------------------------------------------


def _reflectance_like(p):
    return p.kind == "color" and p.low == 0 and p.high == 1


@dataclass(frozen=True)
class _Colours:
    """How colour values of a scene become channel values (RGB or spectral)."""

    mode: str
    bands: object
    base: Path

    def _spectrum_of(self, v, at):
        if v.lower().endswith(".csv") and not os.path.isabs(v):
            v = str(self.base / v)
        try:
            return reflectance_spectrum(v, where=str(at))
        except ParameterError as e:
            raise SceneError(str(e)) from None

    def material(self, p, v, parent):
        """The value of colour parameter ``p`` (given as ``v``) of the material at ``parent``,
        for the model to validate."""
        at = parent[p.name]
        if isinstance(v, str):
            if not _reflectance_like(p):
                raise at.error(f"={v!r}: a patch name or .csv file is allowed only for "
                               f"reflectance parameters (range [0, 1]); give a number"
                               f"{'' if self.mode == 'spectral' else ' or [r, g, b]'}")
            sd = self._spectrum_of(v, at)
            if self.mode == "rgb":
                return rgb_of_reflectance(sd).tolist()
            return np.clip(band_values(sd, self.bands), 0.0, 1.0)
        if isinstance(v, (list, tuple)) and len(v) not in (1, 3):
            raise at.error(f"={v!r} has {len(v)} values; give one number or [r, g, b]"
                           f"{' (or a patch name or .csv file)' if _reflectance_like(p) else ''}")
        if self.mode == "rgb":
            return v
        # spectral: check the user's value as the model would, then expand it to n bands
        try:
            value = p.validate(v, str(parent))
        except ParameterError as e:
            raise SceneError(str(e)) from None
        if value.size == 1:
            return np.full(self.bands.n, float(value[0]))
        if not _reflectance_like(p):
            raise at.error(f"={v!r} is an RGB triple; in spectral mode {p.name} takes one "
                           f"number (constant over wavelength): optical constants are not "
                           f"colours and are not recovered from RGB")
        return np.clip(rgb_to_bands(value, self.bands), 0.0, 1.0)

    def convert(self, cls, spec, at):
        """The spec of model ``cls`` at ``at`` with its colour parameters in channel values
        (see the module doc); :func:`brdfviz.brdf.brdf_from_dict` calls it on a material and
        on each of its components."""
        out = dict(spec)
        for p in cls.PARAMS:
            if p.kind == "color" and (p.name in spec or self.mode == "spectral"):
                out[p.name] = self.material(p, spec.get(p.name, p.default), at)
        return out

    def light(self, p, v, parent, spectrum):
        """The value of colour parameter ``p`` (given as ``v``) of the light at ``parent``;
        ``spectrum`` is (place, light spec) or None."""
        at = parent[p.name]
        if isinstance(v, (list, tuple)) and len(v) not in (1, 3):
            raise at.error(f"={v!r} has {len(v)} values; give one number or [r, g, b]")
        if spectrum is None and self.mode == "rgb":
            return v
        try:
            value = p.validate(v, str(parent))
        except ParameterError as e:
            raise SceneError(str(e)) from None
        if spectrum is not None:
            if value.size != 1:
                raise at.error(f"={v!r} must be one number when the light has a spectrum or "
                               f"temperature_K (the spectrum gives the colour)")
            try:
                sd = light_spectrum(spectrum[1], where=str(spectrum[0]))
            except ParameterError as e:
                raise SceneError(str(e)) from None
            shape = rgb_of_light(sd) if self.mode == "rgb" else band_values(sd, self.bands)
            return float(value[0]) * shape
        rgb = np.broadcast_to(value, (3,))
        return rgb_to_bands(rgb, self.bands, kind="light")


# -- [materials] ----------------------------------------------------------------------------

def _materials(d, at, colours):
    if not isinstance(d, dict):
        raise at.error(f"={d!r} must be a table of materials ([materials.NAME])")
    return {name: _material(spec, at[name], colours) for name, spec in d.items()}


def _material(spec, at, colours):
    if isinstance(spec, dict) and "file" in spec:
        spec = dict(spec)
        path = file(spec.pop("file"), at["file"], colours.base, (".toml",))
        try:
            spec = {**read_material(path), **spec}
        except (InputError, ParameterError) as e:
            raise SceneError(f"{at}: {e}") from None
    return brdf_from_dict(spec, at, convert=colours.convert)


# -- [[objects]] ----------------------------------------------------------------------------

SPHERE_KEYS = ("type", "center", "radius", "material", "texture")
MESH_KEYS = ("type", "path", "shape", "resolution", "center", "scale", "material", "texture")
TEXTURE_SUFFIXES = (".png", ".jpg", ".jpeg")


def _array_of_tables(v, at, name):
    if isinstance(v, dict) or not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
        raise at.error(f" must be an array of tables, written [[{name}]]")
    return v


def _objects(v, at, materials, colours):
    spheres, meshes = [], []
    for i, obj in enumerate(_array_of_tables(v, at, "objects")):
        o_at = at[i]
        kind = choice(obj.get("type"), o_at["type"], ("sphere", "mesh"))
        if kind == "sphere":
            spheres.append(_sphere(obj, o_at, materials, colours))
        else:
            meshes.append(_mesh(obj, o_at, materials, colours))
    return tuple(spheres), tuple(meshes)


def _texture(obj, at, brdf, colours):
    """The object's ``texture`` (see the module doc) read into a Texture, or None."""
    if "texture" not in obj:
        return None
    at = at["texture"]
    v = obj["texture"]
    if colours.mode != "rgb":
        raise at.error(f"={v!r}: textures are RGB; this scene's [render] mode is "
                       f"{colours.mode}")
    path = file(v, at, colours.base, TEXTURE_SUFFIXES)
    try:
        diffuse_target(brdf)
        return read_texture(path)
    except (InputError, ParameterError) as e:
        raise at.error(f"={v!r}: {e}") from None


def _material_ref(obj, at, materials):
    name = obj.get("material")
    defined = ", ".join(materials) if materials else "none (add a [materials.NAME] table)"
    if name is None:
        raise at.error(f" needs a material; defined materials are {defined}")
    if not isinstance(name, str) or name not in materials:
        raise at["material"].error(f"={name!r} is not defined; defined materials are {defined}")
    return name


def _sphere(obj, at, materials, colours):
    table(obj, at, SPHERE_KEYS)
    name = _material_ref(obj, at, materials)
    center = vector(obj.get("center", [0.0, 0.0, 0.0]), at["center"])
    radius = number(obj.get("radius", 1.0), at["radius"], 0, MAX_COORDINATE, open_low=True,
                    unit="world units")
    return Sphere(center, radius, materials[name], name,
                  _texture(obj, at, materials[name], colours))


def _mesh(obj, at, materials, colours):
    base = colours.base
    table(obj, at, MESH_KEYS)
    name = _material_ref(obj, at, materials)
    if ("path" in obj) == ("shape" in obj):
        raise at.error(" needs exactly one of path (an .obj or .ply file) or shape "
                       "(uv-sphere | icosphere)")
    path = shape = resolution = None
    if "path" in obj:
        if "resolution" in obj:
            raise at["resolution"].error(" is for a mesh given by shape, not by path")
        path = str(file(obj["path"], at["path"], base, (".obj", ".ply")).resolve())
    else:
        shape = choice(obj["shape"], at["shape"], tuple(MESH_SHAPES))
        low, high, default = MESH_SHAPES[shape]
        resolution = integer(obj.get("resolution", default), at["resolution"], low, high)
    return {"type": "mesh", "path": path, "shape": shape, "resolution": resolution,
            "center": vector(obj.get("center", [0.0, 0.0, 0.0]), at["center"]),
            "scale": number(obj.get("scale", 1.0), at["scale"], 0, MAX_SCALE, open_low=True),
            "material": name, "brdf": materials[name],
            "texture": _texture(obj, at, materials[name], colours)}


# -- [[lights]] and [ambient] ---------------------------------------------------------------

SPECTRUM_KEYS = ("spectrum", "temperature_K")


def _light_spectrum(d, at):
    """(at, spec) of a light's spectrum key, or None."""
    given = [k for k in SPECTRUM_KEYS if k in d]
    if len(given) > 1:
        raise at["temperature_K"].error(" and spectrum are both given; give one of them")
    if not given:
        return None
    key = given[0]
    v = d[key]
    if key == "spectrum":
        if not isinstance(v, str):
            raise at[key].error(f"={v!r} is not the name of a CIE illuminant (e.g. \"D65\")")
        return at[key], v
    return at[key], {"temperature_K": v}


def _light_params(d, at, cls, colours, skip=("type",)):
    """The light's parameters with its colour in channel values, checked for unknown keys."""
    names = [p.name for p in cls.PARAMS]
    table(d, at, (*skip, *names, *SPECTRUM_KEYS))
    spectrum = _light_spectrum(d, at)
    params = {k: v for k, v in d.items() if k in names}
    for p in cls.PARAMS:
        needed = p.name in d or spectrum is not None or colours.mode == "spectral"
        if p.kind == "color" and needed:
            params[p.name] = colours.light(p, d.get(p.name, p.default), at, spectrum)
    return params


def _build_light(cls, params, at):
    try:
        return cls(**params)
    except ParameterError as e:
        raise SceneError(f"{at}: {e}") from None


def _lights(v, at, colours):
    lights, ambient = [], None
    for i, d in enumerate(_array_of_tables(v, at, "lights")):
        l_at = at[i]
        kind = choice(d.get("type"), l_at["type"], tuple(LIGHTS))
        cls = LIGHTS[kind]
        light = _build_light(cls, _light_params(d, l_at, cls, colours), l_at)
        if kind == "ambient":
            ambient = _add(ambient, np.array(light.color))
        else:
            lights.append(light)
    return tuple(lights), ambient


def _ambient(d, at, colours):
    if not isinstance(d, dict):
        raise at.error(f"={d!r} must be a table ([ambient] with color = ...)")
    light = _build_light(Ambient, _light_params(d, at, Ambient, colours, skip=()), at)
    return np.array(light.color)


# -- a loaded scene, changed --------------------------------------------------------------------

def scene_with(scene, *, size=None, exposure=None, material=None, name="--material/-p"):
    """``scene`` with the image size, the exposure and/or the material of every object changed.

    Parameters
    ----------
    scene : Scene
    size : (int, int), optional
        The camera's width and height in pixels.
    exposure : float, optional
        Stops, for the PNG encoding.
    material : BRDF, optional
        An RGB model for every sphere and mesh, named ``name``. In a spectral scene its
        colours are first turned into spectra as a scene file's would be (see the module doc):
        an ``[r, g, b]`` reflectance becomes its Mallett-Yuksel spectrum, a grey one a constant.

    Returns
    -------
    Scene
        A new scene (``scene`` itself when nothing changes).

    Raises
    ------
    SceneError
        The material cannot be made spectral (e.g. an RGB triple of optical constants),
        naming ``name``.

    Examples
    --------
    >>> from brdfviz.brdf import make_brdf
    >>> from brdfviz.scene import default_scene_path
    >>> s = scene_with(load_scene(default_scene_path()), size=(32, 16),
    ...                material=make_brdf("lambert", reflectance=0.5))
    >>> s.camera.width, s.camera.height, {x.material for x in s.spheres}
    (32, 16, {'--material/-p'})
    """
    changes = {}
    if size is not None:
        changes["camera"] = dataclasses.replace(scene.camera, width=size[0], height=size[1])
    if exposure is not None:
        changes["exposure"] = float(exposure)
    if material is not None:
        if scene.mode == "spectral":
            material = _spectral_material(material, scene, name)
        changes["spheres"] = tuple(dataclasses.replace(s, brdf=material, material=name)
                                   for s in scene.spheres)
        changes["meshes"] = tuple({**m, "brdf": material, "material": name}
                                  for m in scene.meshes)
    return dataclasses.replace(scene, **changes) if changes else scene


def _spectral_material(brdf, scene, name):
    """The RGB model ``brdf`` with its colours turned into ``scene``'s bands."""
    at = Place(name, error=SceneError)
    colours = _Colours("spectral", scene.bands, Path.cwd())
    try:
        return brdf_from_dict(_grey_as_number(brdf.to_dict()), at, convert=colours.convert)
    except ParameterError as e:
        raise SceneError(f"{e} (the scene {scene.source} is spectral, so the material's "
                         f"colours are turned into spectra)") from None


def _grey_as_number(value):
    """A model dict with each colour of equal channels as one number (a constant spectrum)."""
    if isinstance(value, dict):
        return {k: _grey_as_number(v) for k, v in value.items()}
    if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        return [_grey_as_number(v) for v in value]
    if isinstance(value, list) and value and all(v == value[0] for v in value):
        return value[0]
    return value
