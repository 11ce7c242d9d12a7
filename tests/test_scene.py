"""Scene files: the schema, every bad-scene error naming the file and the key, colours in RGB
and spectral mode."""

from pathlib import Path

import numpy as np
import pytest

from brdfviz import InputError, ParameterError
from brdfviz.spectra import rgb_to_bands
from brdfviz.scene_file import SceneError, load_scene, scene_from_dict
from brdfviz.scene import default_scene_path, unit_light
from brdfviz.images import to_linear_srgb

SCENES = Path(__file__).resolve().parent.parent / "data" / "scenes"

GOOD = """
[camera]
type = "perspective"
eye = [0, 0, 5]
target = [0, 0, 0]
up = [0, 1, 0]
fov_deg = 30
width = 64
height = 48

[[objects]]
type = "sphere"
center = [0, 0, 0]
radius = 1
material = "plastic"

[materials.plastic]
model = "blinn-phong"
kd = [0.5, 0.2, 0.1]
ks = 0.3
s = 40

[[lights]]
type = "point"
position = [2, 2, 3]
intensity = [10, 10, 10]

[ambient]
color = [0.02, 0.02, 0.02]
"""


def write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_design_example_loads(tmp_path):
    scene = load_scene(write(tmp_path, GOOD))
    cam = scene.camera
    assert (cam.type, cam.width, cam.height, cam.fov_deg) == ("perspective", 64, 48, 30.0)
    right, up, forward = cam.basis
    np.testing.assert_allclose([right, up, forward], [[1, 0, 0], [0, 1, 0], [0, 0, -1]],
                               atol=1e-15)
    (sphere,) = scene.spheres
    assert sphere.radius == 1 and sphere.material == "plastic"
    assert sphere.brdf.name == "blinn-phong" and sphere.brdf.params["s"] == 40
    (light,) = scene.lights
    assert light.name == "point" and light.intensity.tolist() == [10, 10, 10]
    assert scene.ambient.tolist() == [0.02] * 3
    assert (scene.mode, scene.bands, scene.samples, scene.exposure, scene.channels) == \
        ("rgb", None, 1, 0.0, 3)
    assert scene.source == str(tmp_path / "scene.toml") and scene.meshes == ()


def test_defaults_and_empty_scene():
    scene = scene_from_dict({})
    assert scene.camera.eye.tolist() == [0, 0, 5] and scene.camera.fov_deg == 30
    assert scene.spheres == () and scene.lights == () and scene.ambient is None


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.toml")), ids=lambda p: p.name)
def test_shipped_scenes_load(path):
    scene = load_scene(path)
    assert scene.spheres and scene.channels == (3 if scene.mode == "rgb" else scene.bands.n)


def test_default_scene():
    scene = load_scene(default_scene_path())
    assert (scene.camera.width, scene.camera.height) == (256, 256)
    assert len(scene.spheres) == 1 and scene.spheres[0].radius == 1
    assert [light.name for light in scene.lights] == ["point"]
    assert scene.ambient is not None and 0 < scene.ambient.max() < 0.1


def test_orthographic_camera():
    scene = scene_from_dict({"camera": {"type": "orthographic", "view_width": 4, "width": 20,
                                        "height": 10}})
    assert scene.camera.view_width == 4 and scene.camera.fov_deg is None
    assert scene.camera.half_extent == (2.0, 1.0)


def test_render_table():
    scene = scene_from_dict({"render": {"mode": "spectral", "bands": 8, "samples": 3,
                                        "exposure": -1.5}})
    assert (scene.mode, scene.bands.n, scene.samples, scene.exposure, scene.channels) == \
        ("spectral", 8, 3, -1.5, 8)


def test_mesh_kept_not_drawn(tmp_path):
    (tmp_path / "m.obj").write_text("v 0 0 0\n")
    scene = load_scene(write(tmp_path, GOOD + """
[[objects]]
type = "mesh"
shape = "icosphere"
resolution = 2
material = "plastic"

[[objects]]
type = "mesh"
path = "m.obj"
scale = 2
material = "plastic"
"""))
    assert len(scene.spheres) == 1 and len(scene.meshes) == 2
    a, b = scene.meshes
    assert (a["shape"], a["resolution"], a["path"]) == ("icosphere", 2, None)
    assert b["path"] == str((tmp_path / "m.obj").resolve()) and b["scale"] == 2
    assert b["brdf"] is scene.materials["plastic"]


def test_material_file_with_overrides(tmp_path):
    (tmp_path / "grey.toml").write_text('model = "lambert"\nreflectance = 0.25\n')
    scene = scene_from_dict({"materials": {"g": {"file": "grey.toml", "reflectance": 0.5},
                                           "h": {"file": "grey.toml"}}},
                            "s.toml", base_dir=tmp_path)
    assert scene.materials["g"].reflectance.tolist() == [0.5] * 3
    assert scene.materials["h"].reflectance.tolist() == [0.25] * 3


def test_ambient_light_in_lights_adds_to_ambient():
    scene = scene_from_dict({"lights": [{"type": "ambient", "color": 0.1}],
                             "ambient": {"color": [0.1, 0.2, 0.3]}})
    assert scene.lights == ()
    np.testing.assert_allclose(scene.ambient, [0.2, 0.3, 0.4])


# -- every bad scene names the file and the key ----------------------------------------------

CAMERA = "[camera]\n"
SPHERE = '[[objects]]\ntype = "sphere"\nmaterial = "m"\n'
MATERIAL = '[materials.m]\nmodel = "lambert"\n'

BAD = [
    # (TOML text, substrings the message must contain)
    ("[cameras]\n", ["cameras", "is not a known key", "'camera'"]),
    (CAMERA + "fov = 30\n", ["camera.fov", "fov_deg"]),
    (CAMERA + "fov_deg = 200\n", ["camera.fov_deg=200 is out of range (0, 180)"]),
    (CAMERA + "fov_deg = 0\n", ["camera.fov_deg=0 is out of range"]),
    (CAMERA + "fov_deg = 180\n", ["camera.fov_deg=180 is out of range"]),
    (CAMERA + "fov_deg = nan\n", ["camera.fov_deg=nan is not finite"]),
    (CAMERA + 'fov_deg = "wide"\n', ["camera.fov_deg='wide' is not a number"]),
    (CAMERA + "eye = [0, 5]\n", ["camera.eye=[0, 5] must be 3 numbers"]),
    (CAMERA + "eye = [0, 0, inf]\n", ["camera.eye", "non-finite"]),
    (CAMERA + 'eye = [0, "a", 5]\n', ["camera.eye", "3 numbers"]),
    (CAMERA + "eye = [1, 2, 3]\ntarget = [1, 2, 3]\n", ["camera.target", "eye"]),
    (CAMERA + "up = [0, 0, 2]\n", ["camera.up", "parallel to the view direction"]),
    (CAMERA + "up = [0, 0, 0]\n", ["camera.up", "zero vector"]),
    (CAMERA + "width = 0\n", ["camera.width=0 is out of range"]),
    (CAMERA + "height = 20000\n", ["camera.height=20000 is out of range", "16384"]),
    (CAMERA + "width = 16384\nheight = 16384\n", ["camera.width", "pixels", "at most"]),
    (CAMERA + "width = 64.5\n", ["camera.width=64.5 is not a whole number"]),
    (CAMERA + "width = true\n", ["camera.width=True is not"]),
    (CAMERA + 'type = "fisheye"\n', ["camera.type='fisheye' is not one of perspective"]),
    (CAMERA + "view_width = 3\n",
     ["camera.view_width is not used by a perspective camera", "fov_deg"]),
    (CAMERA + 'type = "orthographic"\nfov_deg = 30\n',
     ["camera.fov_deg is not used by an orthographic camera"]),
    (CAMERA + 'type = "orthographic"\nview_width = -1\n', ["camera.view_width=-1 is out of"]),
    ('camera = 3\n', ["camera=3 must be a table"]),
    (SPHERE + "radius = 0\n" + MATERIAL, ["objects[0].radius=0 is out of range (0, 1e+12]"]),
    (SPHERE + "radius = -2\n" + MATERIAL,
     ["objects[0].radius=-2 is out of range"]),
    ('[[objects]]\ntype = "sphere"\nmaterial = "m"\ncentre = [0, 0, 0]\n' + MATERIAL,
     ["objects[0].centre is not a known key", "'center'"]),
    ('[[objects]]\ntype = "sphere"\nmaterial = "m"\ncenter = [0, 0]\n' + MATERIAL,
     ["objects[0].center=[0, 0] must be 3 numbers"]),
    ('[[objects]]\ntype = "cube"\n', ["objects[0].type='cube' is not one of sphere | mesh"]),
    ('[[objects]]\nmaterial = "m"\n' + MATERIAL, ["objects[0].type=None is not one of"]),
    (SPHERE.replace('"m"', '"gold"') + MATERIAL + '[materials.red]\nmodel = "lambert"\n',
     ["objects[0].material='gold' is not defined", "defined materials are m, red"]),
    ('[[objects]]\ntype = "sphere"\nmaterial = "m"\n',
     ["objects[0].material='m' is not defined", "none (add a [materials.NAME] table)"]),
    ('[[objects]]\ntype = "sphere"\n' + MATERIAL, ["objects[0] needs a material", "m"]),
    ('[objects]\ntype = "sphere"\n', ["objects must be an array of tables", "[[objects]]"]),
    ('[[objects]]\ntype = "mesh"\nmaterial = "m"\n' + MATERIAL,
     ["objects[0] needs exactly one of path", "shape"]),
    ('[[objects]]\ntype = "mesh"\nmaterial = "m"\npath = "nope.obj"\n' + MATERIAL,
     ["objects[0].path='nope.obj'", "does not exist"]),
    ('[[objects]]\ntype = "mesh"\nmaterial = "m"\npath = "x.stl"\n' + MATERIAL,
     ["objects[0].path='x.stl' is not a .obj or .ply file"]),
    ('[[objects]]\ntype = "mesh"\nmaterial = "m"\nshape = "icosphere"\nresolution = 9\n'
     + MATERIAL, ["objects[0].resolution=9 is out of range", "[0, 8]"]),
    ('[materials.m]\nmodel = "lambert"\nreflectance = 2\n',
     ["materials.m", "reflectance=2", "out of range"]),
    ('[materials.m]\nmodel = "lambert"\nroughness = 2\n',
     ["materials.m", "unknown parameter 'roughness'"]),
    ('[materials.m]\nmodel = "lamber"\n', ["materials.m.model", "did you mean 'lambert'"]),
    ('[materials.m]\nreflectance = 0.5\n', ["materials.m.model is missing",
                                              "needs a 'model' key naming one of lambert"]),
    ('[materials]\nm = 3\n', ["materials.m=3 must be a table"]),
    ('[materials.m]\nfile = "missing.toml"\n', ["materials.m.file='missing.toml'",
                                                  "does not exist"]),
    ('[materials.m]\nmodel = "lambert"\nreflectance = "not a patch"\n',
     ["materials.m.reflectance", "'not a patch' is not a ColorChecker"]),
    ('[materials.m]\nmodel = "cook-torrance"\neta = "blue sky"\n',
     ["materials.m.eta='blue sky'", "only for reflectance parameters"]),
    ('[materials.m]\nmodel = "lambert"\nreflectance = [0.1, 0.2]\n',
     ["materials.m.reflectance=[0.1, 0.2] has 2 values"]),
    ('[[lights]]\ntype = "laser"\n', ["lights[0].type='laser' is not one of"]),
    ('[[lights]]\ntype = "point"\nintensity = -1\n', ["lights[0]", "intensity=-1", "range"]),
    ('[[lights]]\ntype = "point"\nposition = [0, 0]\n', ["lights[0]", "position"]),
    ('[[lights]]\ntype = "point"\ncolour = 1\n', ["lights[0].colour is not a known key"]),
    ('[[lights]]\ntype = "spot"\ncone_deg = 200\n', ["lights[0]", "cone_deg=200"]),
    ('[[lights]]\ntype = "directional"\ndirection = [0, 0, 0]\n',
     ["lights[0]", "direction must not be the zero vector"]),
    ('[[lights]]\ntype = "point"\nspectrum = "D66"\n', ["lights[0].spectrum",
                                                         "did you mean 'D65'"]),
    ('[[lights]]\ntype = "point"\nspectrum = 65\n', ["lights[0].spectrum=65 is not the name"]),
    ('[[lights]]\ntype = "point"\ntemperature_K = 100\n', ["lights[0].temperature_K",
                                                            "out of range"]),
    ('[[lights]]\ntype = "point"\nspectrum = "A"\ntemperature_K = 3000\n',
     ["lights[0].temperature_K and spectrum are both given"]),
    ('[[lights]]\ntype = "point"\nspectrum = "A"\nintensity = [1, 2, 3]\n',
     ["lights[0].intensity=[1, 2, 3] must be one number", "spectrum"]),
    ('[lights]\ntype = "point"\n', ["lights must be an array of tables"]),
    ('[ambient]\ncolour = 0.1\n', ["ambient.colour is not a known key", "'color'"]),
    ('[ambient]\ncolor = -0.1\n', ["ambient", "color=-0.1", "out of range"]),
    ('[render]\nmode = "hdr"\n', ["render.mode='hdr' is not one of rgb | spectral"]),
    ('[render]\nbands = 1\n', ["render.bands=1 is out of range", "[2, 401]"]),
    ('[render]\nbands = 500\n', ["render.bands=500 is out of range"]),
    ('[render]\nsamples = 0\n', ["render.samples=0 is out of range", "[1, 16]"]),
    ('[render]\nsamples = 2.5\n', ["render.samples=2.5 is not an integer"]),
    ('[render]\nexposure = inf\n', ["render.exposure=inf is not finite"]),
    ('[render]\ngamma = 2.2\n', ["render.gamma is not a known key"]),
    ('[render]\nmode = "spectral"\n[materials.m]\nmodel = "cook-torrance"\neta = [1.5, 1.4, 1.3]\n',
     ["materials.m.eta=[1.5, 1.4, 1.3] is an RGB triple", "spectral mode"]),
]


@pytest.mark.parametrize("text, parts", BAD, ids=[str(i) for i in range(len(BAD))])
def test_bad_scene_names_file_and_key(tmp_path, text, parts):
    path = write(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        load_scene(path)
    message = str(info.value)
    assert isinstance(info.value, SceneError), message
    assert message.startswith(f"{path}: "), message
    assert "\n" not in message
    for part in parts:
        assert part in message, message


def test_toml_syntax_error_names_file_and_line(tmp_path):
    path = write(tmp_path, "[camera]\nwidth = 64\nheight 48\n")
    with pytest.raises(InputError, match=r"scene\.toml is not valid TOML: .*line 3") as info:
        load_scene(path)
    assert "\n" not in str(info.value)


def test_missing_and_directory(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_scene(tmp_path / "nope.toml")
    with pytest.raises(InputError, match="is a directory"):
        load_scene(tmp_path)


def test_bad_csv_names_its_file(tmp_path):
    (tmp_path / "r.csv").write_text("wavelength_nm,reflectance\n400,0.5\n500,7\n")
    path = write(tmp_path, '[materials.m]\nmodel = "lambert"\nreflectance = "r.csv"\n')
    with pytest.raises(InputError, match=r"materials\.m\.reflectance.*r\.csv, line 3"):
        load_scene(path)


# -- colours ----------------------------------------------------------------------------------

def test_rgb_mode_patch_csv_and_light_spectrum(tmp_path):
    from brdfviz.spectra import rgb_of_light, rgb_of_reflectance
    (tmp_path / "flat.csv").write_text("wavelength_nm,reflectance\n380,0.3\n780,0.3\n")
    scene = load_scene(write(tmp_path, """
[materials.a]
model = "lambert"
reflectance = "blue sky"
[materials.b]
model = "lambert"
reflectance = "flat.csv"
[[lights]]
type = "point"
intensity = 10
spectrum = "A"
[[lights]]
type = "directional"
irradiance = 2
temperature_K = 3200
"""))
    np.testing.assert_allclose(scene.materials["a"].reflectance, rgb_of_reflectance("blue sky"))
    np.testing.assert_allclose(scene.materials["b"].reflectance, 0.3, atol=1e-12)
    np.testing.assert_allclose(scene.lights[0].intensity, 10 * rgb_of_light("A"))
    np.testing.assert_allclose(scene.lights[1].irradiance,
                               2 * rgb_of_light({"temperature_K": 3200}))


def test_spectral_mode_channels_everywhere(tmp_path):
    from brdfviz.spectra import Bands, band_values, light_spectrum, reflectance_spectrum
    scene = load_scene(write(tmp_path, """
[render]
mode = "spectral"
bands = 12
[materials.plain]
model = "lambert"
reflectance = 0.4
[materials.patch]
model = "lambert"
reflectance = "red"
[materials.rgb]
model = "lambert"
reflectance = [0.3, 0.3, 0.3]
[materials.coat]
model = "sum"
[[materials.coat.components]]
model = "lambert"
[[materials.coat.components]]
model = "cook-torrance"
fresnel = "dielectric"
[[lights]]
type = "point"
intensity = 5
spectrum = "D50"
[[lights]]
type = "directional"
irradiance = 2
[ambient]
color = [0.1, 0.1, 0.1]
"""))
    bands = Bands.from_n(12)
    assert scene.channels == 12 and scene.bands == bands
    m = scene.materials
    assert all(b.channels == 12 for b in m.values())
    np.testing.assert_allclose(m["plain"].reflectance, 0.4)
    np.testing.assert_allclose(m["patch"].reflectance,
                               band_values(reflectance_spectrum("red"), bands))
    np.testing.assert_allclose(m["rgb"].reflectance, 0.3, rtol=1e-12)   # grey stays flat
    d65 = band_values(light_spectrum("D65"), bands)
    np.testing.assert_allclose(scene.lights[0].intensity,
                               5 * band_values(light_spectrum("D50"), bands))
    np.testing.assert_allclose(scene.lights[1].irradiance, 2 * d65, rtol=1e-9)   # a number: D65
    np.testing.assert_allclose(scene.ambient, 0.1 * d65, rtol=1e-9)
    np.testing.assert_allclose(unit_light(scene), d65)


def test_rgb_recovery_round_trip():
    # Mallett & Yuksel's basis under D65 gives back the sRGB colour (up to the band error)
    from brdfviz.spectra import Bands, bands_to_xyz, xyz_to_linear_srgb
    bands = Bands.from_n(40)
    rgb = np.array([[0.8, 0.2, 0.1], [0.1, 0.5, 0.9], [1, 1, 1]])
    light = rgb_to_bands(rgb, bands, kind="light")
    np.testing.assert_allclose(xyz_to_linear_srgb(bands_to_xyz(light, bands)), rgb, atol=0.01)
    refl = rgb_to_bands(rgb, bands)
    assert refl.min() >= 0 and refl.max() <= 1 + 1e-12


def test_to_linear_srgb():
    rgb = scene_from_dict({})
    image = np.random.default_rng(1).random((3, 4, 3))
    np.testing.assert_array_equal(to_linear_srgb(image, rgb), image.astype(np.float32))
    spectral = scene_from_dict({"render": {"mode": "spectral", "bands": 8}})
    out = to_linear_srgb(np.ones((2, 2, 8)), spectral)                # equal energy E
    assert out.shape == (2, 2, 3) and out.dtype == np.float32
    with pytest.raises(InputError, match="8 channels"):
        to_linear_srgb(image, spectral)


# -- a loaded scene, changed: scene_with ------------------------------------------------------

class TestSceneWith:
    def test_value(self):
        from brdfviz import make_brdf
        from brdfviz.scene_file import scene_with
        scene = load_scene(default_scene_path())
        clay = make_brdf("lambert", reflectance=[0.6, 0.3, 0.2])
        s = scene_with(scene, size=(40, 20), exposure=1.5, material=clay)
        assert (s.camera.width, s.camera.height, s.exposure) == (40, 20, 1.5)
        assert all(x.brdf is clay and x.material == "--material/-p" for x in s.spheres)
        assert s.camera.eye.tolist() == scene.camera.eye.tolist() and s.lights == scene.lights
        assert scene_with(scene) is scene

    def test_spectral_material_is_what_a_scene_file_makes_of_it(self):
        from brdfviz import make_brdf
        from brdfviz.scene_file import scene_with
        scene = load_scene(SCENES / "colorchecker-spectral.toml")
        n = scene.bands.n
        spec = {"model": "sum", "components": [
            {"model": "lambert", "reflectance": [0.6, 0.3, 0.2]},
            {"model": "cook-torrance", "alpha": 0.2, "fresnel": "schlick", "f0": 0.04}]}
        s = scene_with(scene, material=make_brdf("sum", components=spec["components"]))
        brdf = s.spheres[0].brdf
        assert brdf.channels == n
        # the same material written into the scene file: the same spectra, bit for bit
        same = scene_from_dict({"render": {"mode": "spectral", "bands": n},
                                "materials": {"m": spec}}).materials["m"]
        assert brdf == same
        grey = scene_with(scene, material=make_brdf("lambert", reflectance=0.5)).spheres[0].brdf
        np.testing.assert_array_equal(grey.reflectance, np.full(n, 0.5))   # a constant

    def test_a_material_of_other_channels_is_refused(self):
        from brdfviz import make_brdf
        from brdfviz.scene_file import scene_with
        scene = load_scene(SCENES / "colorchecker-spectral.toml")
        with pytest.raises(SceneError, match=r"^--material/-p: reflectance=\[.*\] has 5 values; "
                                             r"give one number or \[r, g, b\].*is spectral"):
            scene_with(scene, material=make_brdf("lambert", reflectance=np.linspace(.1, .5, 5)))

    def test_optical_constants_are_not_colours(self):
        from brdfviz import make_brdf
        from brdfviz.scene_file import scene_with
        scene = load_scene(SCENES / "colorchecker-spectral.toml")
        gold = make_brdf("cook-torrance", fresnel="conductor", eta=[0.2, 0.4, 1.4],
                         k=[3.6, 2.4, 1.8])
        with pytest.raises(SceneError, match=r"^--material/-p: eta=\[0.2, 0.4, 1.4\] is an RGB "
                                             r"triple.*the scene .* is spectral"):
            scene_with(scene, material=gold)


def _stated_defaults():
    """(table, object type, key, default) from the lines ``key = ...  # ... default X`` of
    scene_file's docstring, the scene-file reference ("(default X)" of one case is left out:
    the mesh's resolution has one per shape)."""
    import ast
    import re

    from brdfviz import scene_file
    table = kind = None
    stated = []
    for line in scene_file.__doc__.splitlines():
        s = line.strip()
        if s.startswith("["):
            table, kind = s.split("]")[0].strip("[]"), None
        elif m := re.match(r'type = "(\w+)"', s):
            kind = m.group(1)
        elif m := re.match(r"(\w+) = [^#]*#.*(?<!\()default (\[[^\]]*\]|[-\d.]+)", s):
            stated.append((table, kind, m.group(1), ast.literal_eval(m.group(2))))
    return stated


def test_the_defaults_scene_file_states_are_the_loader_s(tmp_path):
    stated = _stated_defaults()
    assert len(stated) >= 9, stated         # the parser found the reference's lines
    loaded = {}
    for camera in ("perspective", "orthographic"):
        path = tmp_path / f"{camera}.toml"
        path.write_text(f'[camera]\ntype = "{camera}"\n[[objects]]\ntype = "sphere"\n'
                        'material = "m"\n[[objects]]\ntype = "mesh"\nshape = "uv-sphere"\n'
                        'material = "m"\n[materials.m]\nmodel = "lambert"\n')
        loaded[camera] = load_scene(path)
    for table, kind, key, default in stated:
        if table == "camera":
            scene = loaded["orthographic" if key == "view_width" else "perspective"]
            value = getattr(scene.camera, key)
        elif kind == "sphere":
            value = getattr(loaded["perspective"].spheres[0], key)
        else:
            value = loaded["perspective"].meshes[0][key]
        np.testing.assert_array_equal(value, default, err_msg=f"[{table}] {kind} {key}")
