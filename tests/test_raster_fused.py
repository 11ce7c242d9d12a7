"""The fused per-pixel kernel (fragments, lights, BRDF and image in one pass) against the
staged path it replaces (fragment kernel, the BRDF kernel per light, the image writes): the
same image bit for bit, for each model family, every light type, both cameras, triangles
clipped at the near plane and the hard cases of the fragments (a vanishing vertex normal, a
light too far for d²). The fused kernel interpolates through screen-space planes
(``plane_kernel``), the staged path through barycentrics: the same sums regrouped, which
differ in float64 by a few ulp (held below) and have given the same float32 image here."""

import dataclasses

import numpy as np
import pytest

from brdfviz.raster import RasterScene
from brdfviz.raster.kernels import PLANE_COLUMNS, plane_kernel, resolve
from brdfviz.raster.kernels import _MEND as MEND    # marks a normal that may vanish
from brdfviz.raster.mesh import Mesh, icosphere
from brdfviz.scene_file import scene_from_dict
from test_lights_kernels import EVERY_LIGHT
from test_raster import _plane_quad, several_threads

MODELS = {
    "lambert": {"model": "lambert", "reflectance": [0.6, 0.3, 0.1]},
    "phong-normalized": {"model": "phong-normalized", "reflectance": 0.3, "specular": 0.4,
                         "n": 60},
    "blinn-phong": {"model": "blinn-phong", "kd": [0.5, 0.3, 0.2], "ks": 0.4, "s": 40},
    # a low exponent: x^p of small x > 0 is not negligible, so a lobe skipped wrongly shows
    "phong-low": {"model": "phong", "kd": 0.3, "ks": 0.6, "p": 1.5},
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


LIGHTS = {l["type"] + l.get("falloff", ""): l for l in EVERY_LIGHT}
# the default spot (power falloff, exponent 1), which the fused kernel runs apart
LIGHTS["spot-default"] = {"type": "spot", "position": [1, 2, 4], "direction": [-0.2, -0.4, -1],
                          "intensity": 40, "cone_deg": 20}


@pytest.mark.parametrize("light", list(LIGHTS))
def test_each_light_alone(light):
    spec = LIGHTS[light]
    rs = RasterScene(_scene(MODELS["lambert"], [spec], {"eye": [0, 0, 5]}), tessellation=12)
    fused, staged = _both(rs)
    v = fused.max(axis=-1)[rs._buffers[1] >= 0]
    assert (v > 2 * v.min()).mean() > 0.02          # lit beyond the ambient term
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


@pytest.mark.parametrize("material", ["blinn-phong", "sum"])
@pytest.mark.parametrize("parallel", [False, True])
def test_frames_after_a_larger_one_are_as_a_fresh_scenes(parallel, material, monkeypatch):
    """A frame's scan clears only the columns that the frame before drew (its row ranges),
    and the fused kernel (or for a sum the staged path, whose first light writes the image
    on several threads) shades within this frame's only, 0 outside: a mesh that shrinks,
    moves and grows from frame to frame (its vertices moved in place: the per-pixel paths
    read the scene's) gives each frame the image of a fresh scene, bit for bit."""
    if parallel:
        several_threads(monkeypatch)
    spec = MODELS["blinn-phong"] if material != "sum" else {
        "model": "sum", "components": [{"model": "lambert", "reflectance": 0.2},
                                       MODELS["phong-normalized"]]}
    scene = _scene(spec, EVERY_LIGHT[:2], {"eye": [0, 0, 5]})
    mesh = icosphere(2)
    rs = RasterScene(scene, meshes=[(mesh, scene.materials["m"])])
    assert (rs._fused("phong") is None) == (material == "sum")
    drawn = []
    for scale, shift in ((1.0, 0.0), (0.4, 0.5), (0.3, -0.7), (0.9, 0.1), (1.2, 0.0)):
        moved = dataclasses.replace(mesh, vertices=mesh.vertices * scale + [shift, shift / 3, 0])
        rs.vertices[:] = moved.vertices
        got = rs.render("phong")
        fresh = RasterScene(scene, meshes=[(moved, scene.materials["m"])]).render("phong")
        drawn.append((got.max(axis=-1) > 0).sum())
        np.testing.assert_array_equal(_bits(got), _bits(fresh))
    assert drawn[1] < drawn[0] / 4 and drawn[4] > drawn[3] > drawn[2]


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


def _floor_through_the_near_plane():
    """A RasterScene of a floor from behind the camera to far ahead: faces clipped at the
    near plane, every light."""
    scene = scene_from_dict({"camera": {"width": 64, "height": 48, "eye": [0, 0, 0],
                                        "target": [0, -0.3, -1], "fov_deg": 60},
                             "materials": {"m": MODELS["phong-normalized"]},
                             "lights": EVERY_LIGHT})
    v, f = _plane_quad(z_near=+3.0, z_far=-12.0)
    n = np.tile([0.1, 1.0, 0.2], (4, 1)) / np.sqrt(1.05)
    return RasterScene(scene, meshes=[(Mesh(v, f, n), scene.materials["m"])])


def test_clipped_triangles():
    rs = _floor_through_the_near_plane()
    fused, staged = _both(rs)
    assert len(rs._raster()[0]["clipped_face"]) > 0 and (fused > 0).mean() > 0.2
    np.testing.assert_array_equal(_bits(fused), _bits(staged))


@pytest.mark.parametrize("case", ["perspective", "orthographic", "near-plane"])
def test_planes_interpolate_as_the_barycentrics(case):
    """Each covered pixel's point and normal from its triangle's planes (evaluated here in
    numpy) against the barycentric interpolation of resolve (face, b) in the original face:
    within 1e-14 of the attributes' scale (measured: 1.6e-15 at most)."""
    if case == "near-plane":
        rs = _floor_through_the_near_plane()
    else:
        camera = ({"type": "orthographic", "view_width": 2.6, "eye": [0, 0.5, 5]}
                  if case == "orthographic" else {"eye": [0.4, 0.3, 5]})
        rs = RasterScene(_scene(MODELS["lambert"], EVERY_LIGHT, camera), tessellation=14)
    tris, ibuf = rs._raster()
    planes = np.full((len(tris["sx"]), PLANE_COLUMNS), np.nan)   # every row gets written
    plane_kernel(tris["sx"], tris["sy"], tris["inv_w"], tris["n_faces"], tris["bary"],
                 tris["clipped_face"], rs.faces, rs.vertices, rs.normals,
                 rs._scratch("setup_bounds", (len(planes), 4), np.int64), ibuf.shape[1],
                 ibuf.shape[0], planes)
    assert np.isfinite(planes).all()
    i, j = np.nonzero(ibuf >= 0)
    t = ibuf[i, j]
    assert len(t) > 1000 and (case != "near-plane" or (t >= tris["n_faces"]).any())
    P = planes[t]
    u, v = j + 0.5 - P[:, 0], i + 0.5 - P[:, 1]
    value = P[:, 2:MEND].reshape(-1, 7, 3)       # W, then the point's and normal's numerators
    value = value[:, :, 0] + value[:, :, 1] * u[:, None] + value[:, :, 2] * v[:, None]
    got = value[:, 1:] / value[:, :1]
    face, b = resolve(i * ibuf.shape[1] + j, t, tris, ibuf.shape[1])
    corners = rs.faces[face]
    for a, attribute in ((0, rs.vertices), (3, rs.normals)):
        want = np.einsum("fk,fkc->fc", b, attribute[corners])
        scale = np.abs(attribute).max()
        assert np.abs(got[:, a:a + 3] - want).max() <= 1e-14 * scale, a
    assert not planes[t, MEND].any()             # smooth normals: none may vanish


def test_triangles_whose_normal_may_vanish_are_marked():
    """The planes' last column: 1 for a face with a zero vertex normal or corner normals at
    an obtuse angle (whose interpolation can pass through 0), 0 for the others, face by face
    (vertex 0 is in faces 0 and 2, vertex 3 in face 1 only)."""
    v = np.array([[-1, -1, 0], [1, -1, 0], [0, 1, 0], [1, 1, 0]], float)
    f = np.array([[0, 1, 2], [1, 3, 2], [0, 1, 2]])
    up, tilted = [0, 0, 1], np.array([0.6, 0, 0.8])
    for normals, want in (([up, up, up, up], [0, 0, 0]),
                          ([[0, 0, 0], up, up, up], [1, 0, 1]),
                          ([up, up, up, -tilted], [0, 1, 0]),
                          ([up, -tilted, tilted, up], [1, 1, 1]),
                          ([up, tilted, up, tilted], [0, 0, 0])):
        n = np.asarray(normals, float)
        planes = np.empty((3, PLANE_COLUMNS))
        sx = np.array([[0, 10, 5], [10, 12, 5], [0, 10, 5]], float)
        sy = np.array([[0, 0, 8], [0, 8, 8], [0, 0, 8]], float)
        plane_kernel(sx, sy, np.ones((3, 3)), 3, np.zeros((0, 3, 3)),
                     np.zeros(0, dtype=np.int64), f, v, n, np.tile([0, 15, 0, 15], (3, 1)),
                     16, 16, planes)
        assert planes[:, MEND].tolist() == want, normals
