"""The fused per-pixel kernel (fragments, lights, BRDF and image in one pass) against the
staged path it replaces (fragment kernel, the BRDF kernel per light, the image writes): the
same image bit for bit, for each model family, every light type, both cameras and the hard
cases of the fragments (a vanishing vertex normal, a light too far for d²)."""

import dataclasses

import numpy as np
import pytest

from brdfviz.raster import RasterScene
from brdfviz.raster.mesh import icosphere
from brdfviz.scene_file import scene_from_dict
from test_lights_kernels import EVERY_LIGHT
from test_raster import several_threads

MODELS = {
    "lambert": {"model": "lambert", "reflectance": [0.6, 0.3, 0.1]},
    "phong-normalized": {"model": "phong-normalized", "reflectance": 0.3, "specular": 0.4,
                         "n": 60},
    "beckmann-conductor": {"model": "cook-torrance", "distribution": "beckmann",
                           "alpha_x": 0.1, "alpha_y": 0.3, "fresnel": "conductor",
                           "eta": [0.2, 0.4, 1.4], "k": [3.6, 2.6, 2.3]},
    "principled": {"model": "principled", "metallic": 0.3, "clearcoat": 0.6,
                   "anisotropic": 0.5, "sheen": 0.4, "subsurface": 0.5},
}


def _scene(material, lights, camera):
    camera = {"width": 72, "height": 60, **camera}
    camera.setdefault("view_width" if camera.get("type") == "orthographic" else "fov_deg", 32.5)
    return scene_from_dict({"camera": camera,
                            "objects": [{"type": "sphere", "material": "m"}],
                            "materials": {"m": material}, "lights": lights,
                            "ambient": {"color": [0.02, 0.03, 0.04]}})


@pytest.fixture(autouse=True)
def fused_at_every_size(monkeypatch):
    import brdfviz.raster.twins
    monkeypatch.setattr(brdfviz.raster.twins, "FUSED_PIXELS", 0)


def _both(rs):
    """(fused image, staged image) of a RasterScene."""
    assert rs._fused("phong") is not None
    fused = rs.render("phong")
    rs._fused_phong = None                       # the staged path
    return fused, rs.render("phong")


def _bits(a):
    return a.view(np.uint32)


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("camera", [{"eye": [0.4, 0.3, 5]},
                                    {"type": "orthographic", "view_width": 2.6,
                                     "eye": [0, 0.5, 5]}], ids=["perspective", "orthographic"])
@pytest.mark.parametrize("parallel", [False, True])
def test_fused_equals_the_staged_path_bit_for_bit(name, camera, parallel, monkeypatch):
    if parallel:                                 # several threads and the one-pass writes
        several_threads(monkeypatch)
    rs = RasterScene(_scene(MODELS[name], EVERY_LIGHT, camera), tessellation=14)
    fused, staged = _both(rs)
    assert (fused > 0).mean() > 0.3
    np.testing.assert_array_equal(_bits(fused), _bits(staged))


@pytest.mark.parametrize("light", [l["type"] + l.get("falloff", "") for l in EVERY_LIGHT])
def test_each_light_alone(light):
    spec = next(l for l in EVERY_LIGHT if l["type"] + l.get("falloff", "") == light)
    rs = RasterScene(_scene(MODELS["lambert"], [spec], {"eye": [0, 0, 5]}), tessellation=12)
    fused, staged = _both(rs)
    assert fused.max() > 0
    np.testing.assert_array_equal(_bits(fused), _bits(staged))


def test_no_light_is_the_ambient_term_alone():
    rs = RasterScene(_scene(MODELS["lambert"], [], {"eye": [0, 0, 5]}), tessellation=12)
    fused, staged = _both(rs)
    covered = rs._buffers[1] >= 0
    want = np.float32(0.6 * 0.02), np.float32(0.3 * 0.03), np.float32(0.1 * 0.04)
    assert np.all(fused[covered] == want) and np.all(fused[~covered] == 0)
    np.testing.assert_array_equal(_bits(fused), _bits(staged))


def test_hard_fragments():
    """Vertex normals that vanish (the face normal is used), and a point light so far that
    d² overflows (toward's rescaled branch; E = 0): as the staged path."""
    mesh = icosphere(2)
    normals = mesh.normals.copy()
    normals[mesh.vertices[:, 1] > 0.3] = 0.0     # a cap of faces whose normals all vanish
    mesh = dataclasses.replace(mesh, normals=normals)
    far = {"type": "point", "position": [1e200, 1e200, 1e200], "intensity": 1.0}
    scene = _scene(MODELS["phong-normalized"], [EVERY_LIGHT[0], far], {"eye": [0, 0, 5]})
    rs = RasterScene(scene, meshes=[(mesh, scene.materials["m"])])
    fused, staged = _both(rs)
    assert np.isfinite(fused).all() and (fused > 0).mean() > 0.2
    cap = rs.vertices[rs.faces][:, :, 1].min(axis=1) > 0.3
    drawn_cap = cap[rs._buffers[1][rs._buffers[1] >= 0]]
    assert drawn_cap.sum() > 50                  # fragments lit with face normals
    np.testing.assert_array_equal(_bits(fused), _bits(staged))


def test_small_images_take_the_staged_path(monkeypatch):
    import brdfviz.raster.twins
    monkeypatch.setattr(brdfviz.raster.twins, "FUSED_PIXELS", 72 * 60 + 1)
    rs = RasterScene(_scene(MODELS["lambert"], EVERY_LIGHT[:1], {"eye": [0, 0, 5]}),
                     tessellation=12)
    assert rs._fused("phong") is None and rs.render("phong").max() > 0


def test_a_sum_takes_the_staged_path():
    sum_ = {"model": "sum", "components": [{"model": "lambert", "reflectance": 0.2},
                                           MODELS["phong-normalized"]]}
    rs = RasterScene(_scene(sum_, EVERY_LIGHT[:1], {"eye": [0, 0, 5]}), tessellation=12)
    assert rs._fused("phong") is None
    assert rs.render("phong").max() > 0
