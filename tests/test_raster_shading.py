"""The three shading strategies: against ShadingPlan, the analytic sphere, each other at the
vertices; meshes from files; supersampling; several objects."""

import dataclasses

import numpy as np
import pytest

from brdfviz.raster import RasterScene, rasterize
from brdfviz.raster.compare import compare
from brdfviz.raster.mesh import Mesh, icosphere, read_mesh
from brdfviz.raster.shade import shade_flat, shade_gouraud, shade_phong
from brdfviz.scene import default_scene_path
from brdfviz.scene_file import load_scene, scene_from_dict
from brdfviz.sphere import render_sphere
from test_lights_kernels import EVERY_LIGHT
from test_raster import several_threads


def _scene(material, lights, *, camera=None, ambient=None, objects=None):
    d = {"camera": camera or {"fov_deg": 32.5, "width": 96, "height": 80},
         "objects": objects or [{"type": "sphere", "material": "m"}],
         "materials": {"m": material}, "lights": lights}
    if ambient is not None:
        d["ambient"] = {"color": ambient}
    return scene_from_dict(d)


ANISO = {"model": "ward", "reflectance": 0.3, "specular": 0.2, "alpha_x": 0.1, "alpha_y": 0.4}
LIGHTS = EVERY_LIGHT


@pytest.mark.parametrize("material", [ANISO, {"model": "blinn-phong", "kd": 0.3, "ks": 0.5,
                                               "s": 80, "ka": 0.2}], ids=["ward", "blinn"])
@pytest.mark.parametrize("parallel", [False, True])
def test_fused_per_pixel_path_equals_shading_plan(material, parallel, monkeypatch):
    if parallel:                                        # several threads on a small image
        several_threads(monkeypatch)
    scene = _scene(material, LIGHTS, ambient=0.05)
    rs = RasterScene(scene, tessellation=20)
    fast = rs.render("phong")
    pixels, face, bary, _ = rs.fragments()
    ref = shade_phong(rs.meshes[0], rs.plans[0], rs.camera, face, bary)
    want = np.zeros((rs.camera.height * rs.camera.width, 3))
    want[pixels] = ref
    want = want.reshape(fast.shape)
    assert (fast > 0).mean() > 0.3
    np.testing.assert_allclose(fast, want, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("material", [ANISO, {"model": "blinn-phong", "kd": 0.3, "ks": 0.5,
                                               "s": 80, "ka": 0.2}], ids=["ward", "blinn"])
@pytest.mark.parametrize("strategy", ["gouraud", "flat"])
@pytest.mark.parametrize("parallel", [False, True])
def test_fused_vertex_and_face_paths_equal_shading_plan(material, strategy, parallel,
                                                        monkeypatch):
    # the renderer's one-pass Gouraud / flat images against shade_gouraud / shade_flat
    # (ShadingPlan.shade at the vertices / centroids), two objects (one colour table)
    if parallel:
        several_threads(monkeypatch)
    objects = [{"type": "sphere", "material": "m"},
               {"type": "sphere", "center": [1.2, 0.3, 0.5], "radius": 0.4, "material": "m"}]
    rs = RasterScene(_scene(material, LIGHTS, ambient=0.05, objects=objects), tessellation=20)
    fast = rs.render(strategy)
    pixels, face, bary, _ = rs.fragments()
    want = np.zeros((rs.camera.height * rs.camera.width, 3))
    shader = shade_gouraud if strategy == "gouraud" else shade_flat
    owner = np.searchsorted(rs.face_offset, face, side="right") - 1
    assert set(owner.tolist()) == {0, 1}
    for m, mesh in enumerate(rs.meshes):
        sel = owner == m
        want[pixels[sel]] = shader(mesh, rs.plans[m], rs.camera, face[sel] - rs.face_offset[m],
                                   bary[sel])
    want = want.reshape(fast.shape)
    assert (fast > 0).mean() > 0.3
    np.testing.assert_allclose(fast, want, rtol=1e-6, atol=1e-7)


def test_gouraud_equals_per_pixel_at_the_vertices():
    # function level: fragments sitting on the vertices (unit barycentrics)
    scene = load_scene(default_scene_path())
    rs = RasterScene(scene, tessellation=16)
    mesh, plan = rs.meshes[0], rs.plans[0]
    face = np.repeat(np.arange(0, len(mesh.faces), 7), 3)
    bary = np.tile(np.eye(3), (len(face) // 3, 1))
    g = shade_gouraud(mesh, plan, rs.camera, face, bary)
    p = shade_phong(mesh, plan, rs.camera, face, bary)
    np.testing.assert_allclose(g, p, rtol=1e-12, atol=1e-15)
    # end to end: an orthographic camera with 1-unit pixels and a bumpy grid whose vertices
    # project onto pixel centres; the pixel at each vertex is the same in both images
    n = 9
    j, i = np.meshgrid(np.arange(n), np.arange(n))
    x, y = j * 4 + 0.5 - 20, 20 - (i * 4 + 0.5)
    z = 0.3 * np.sin(x / 3) * np.cos(y / 5)
    v = np.stack([x, y, z], -1).reshape(-1, 3)
    a = (i[:-1, :-1] * n + j[:-1, :-1]).ravel()
    faces = np.concatenate([np.stack([a, a + n, a + n + 1], 1), np.stack([a, a + n + 1, a + 1], 1)])
    # (a, a + n, a + n + 1): down then right in y-up: counter-clockwise seen from +z
    normals = np.stack([-0.3 * np.cos(x / 3) * np.cos(y / 5) / 3,
                        0.3 * np.sin(x / 3) * np.sin(y / 5) / 5, np.ones_like(x)], -1)
    normals = (normals / np.linalg.norm(normals, axis=-1, keepdims=True)).reshape(-1, 3)
    grid = Mesh(v, faces, normals)
    material = {"model": "blinn-phong", "kd": 0.4, "ks": 0.6, "s": 200}
    scene = _scene(material, [{"type": "point", "position": [3, 5, 30], "intensity": 900}],
                   camera={"type": "orthographic", "view_width": 40, "width": 40,
                           "height": 40, "eye": [0, 0, 50]})
    pairs = [(grid, scene.materials["m"])]
    img_g = rasterize(scene, "gouraud", meshes=pairs)
    img_p = rasterize(scene, "phong", meshes=pairs)
    assert (img_p.max(axis=-1) > 0).mean() > 0.6             # the 32 x 32 px grid
    rows, cols = (i * 4).ravel(), (j * 4).ravel()
    inside = (rows < 40) & (cols < 40)
    np.testing.assert_allclose(img_g[rows[inside], cols[inside]],
                               img_p[rows[inside], cols[inside]], rtol=2e-6, atol=1e-7)
    assert np.abs(img_g - img_p).max() > 1e-3                # and they differ in between


def test_flat_is_constant_per_triangle_and_uses_face_normals():
    scene = load_scene(default_scene_path())
    rs = RasterScene(scene, tessellation=10)
    pixels, face, bary, _ = rs.fragments()
    c = shade_flat(rs.meshes[0], rs.plans[0], rs.camera, face)
    for f in np.unique(face)[:20]:
        values = c[face == f]
        assert np.all(values == values[0])
    # a mesh whose vertex normals are its face normals: flat = phong at the centroid
    m = rs.meshes[0]
    tri = m.vertices[m.faces[face]]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    flat_mesh = Mesh(tri.reshape(-1, 3), np.arange(3 * len(face)).reshape(-1, 3),
                     np.repeat(fn / np.linalg.norm(fn, axis=1)[:, None], 3, axis=0))
    centroid = np.full((len(face), 3), 1 / 3)
    p = shade_phong(flat_mesh, rs.plans[0], rs.camera, np.arange(len(face)), centroid)
    np.testing.assert_allclose(c, p, rtol=1e-10, atol=1e-14)


def test_per_pixel_converges_to_the_analytic_sphere(capsys):
    scene = load_scene(default_scene_path())
    out = compare(scene, [8, 16, 32, 64, 128], ["phong", "gouraud"])
    curve = [(r["tessellation"], r["triangles"], r["results"]["phong"]["stats"],
              r["results"]["gouraud"]["stats"]) for r in out["rows"]]
    with capsys.disabled():
        print("\nper-pixel vs analytic sphere (default scene, 256x256):")
        for n, t, p, g in curve:
            print(f"  {n:4d} segments {t:6d} tris: phong ΔE mean {p['delta_e_mean']:.4f} "
                  f"rel {100 * p['relative_mean']:.3f} %  |  gouraud ΔE mean "
                  f"{g['delta_e_mean']:.4f} peak {100 * g['peak_error']:+.1f} %")
    de = [p["delta_e_mean"] for _, _, p, _ in curve]
    assert all(b <= 1.1 * a for a, b in zip(de, de[1:]))
    assert de[-1] < 0.05 * de[0] and de[-1] < 0.05
    # the lecture's point: Gouraud loses a highlight smaller than its triangles
    assert curve[1][3]["peak_error"] < -0.3 and abs(curve[1][2]["peak_error"]) < 0.1


def test_lambert_matches_the_sphere_closely():
    scene = _scene({"model": "lambert", "reflectance": 0.7},
                   [{"type": "directional", "direction": [-1, -1, -2], "irradiance": 3.0}],
                   ambient=0.05)
    ref = render_sphere(scene)
    img = rasterize(scene, "phong", tessellation=256)
    both = (ref.max(-1) > 0) & (img.max(-1) > 0)
    rel = np.abs(img[both] - ref[both]).max(-1) / ref[both].max(-1)
    assert np.median(rel) < 1e-3 and np.sum(both) > 0.95 * np.sum(ref.max(-1) > 0)


def test_supersampling_averages_the_finer_image():
    scene = dataclasses.replace(load_scene(default_scene_path()), samples=2)
    img = rasterize(scene, "phong", tessellation=24)
    fine_scene = dataclasses.replace(scene, samples=1, camera=dataclasses.replace(
        scene.camera, width=512, height=512))
    fine = rasterize(fine_scene, "phong", tessellation=24)
    assert img.shape == (256, 256, 3)
    np.testing.assert_allclose(img, fine.reshape(256, 2, 256, 2, 3).mean(axis=(1, 3)),
                               rtol=1e-5, atol=1e-6)
    # the same strata as render_sphere: the mean error is small (as at k = 1)
    ref = render_sphere(scene)
    assert np.abs(img - ref).mean() < 0.01


def test_spectral_scene_and_several_objects(tmp_path):
    path = default_scene_path().parent / "colorchecker-spectral.toml"
    scene = load_scene(path)
    img = rasterize(scene, "gouraud", tessellation=16)
    assert img.shape[-1] == scene.channels > 3 and np.isfinite(img).all() and img.max() > 0
    # a sphere, an icosphere mesh and an OBJ file, each with its material, in one z-buffer
    ico = icosphere(1)
    obj = tmp_path / "ico.obj"
    obj.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in ico.vertices)
                   + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in ico.faces))
    read = read_mesh(obj)
    np.testing.assert_allclose(read.vertices, ico.vertices, atol=1e-6)
    assert np.array_equal(read.faces, ico.faces)
    assert np.all(np.sum(read.normals * ico.normals, axis=1) > 0.98)
    d = {"camera": {"fov_deg": 50, "width": 120, "height": 60},
         "objects": [{"type": "sphere", "center": [-1.2, 0, 0], "radius": 0.8, "material": "a"},
                     {"type": "mesh", "shape": "icosphere", "resolution": 2,
                      "center": [1.2, 0, 0], "scale": 0.8, "material": "b"},
                     {"type": "mesh", "path": str(obj), "center": [0, 0, -3], "scale": 2,
                      "material": "a"}],
         "materials": {"a": {"model": "lambert", "reflectance": [0.8, 0.1, 0.1]},
                       "b": {"model": "lambert", "reflectance": [0.1, 0.1, 0.8]}},
         "lights": [{"type": "directional", "direction": [0, 0, -1], "irradiance": 3}]}
    img = rasterize(scene_from_dict(d, base_dir=tmp_path), "phong", tessellation=32)
    left, right = img[30, 20], img[30, 100]
    assert left[0] > 5 * left[2] and right[2] > 5 * right[0]
    assert img[30, 60, 0] > 0                               # the OBJ behind, between them


def test_texture_is_a_spatially_varying_kd():
    from brdfviz.errors import ParameterError
    from brdfviz.textures import CHECKER_PATH, Texture, read_texture
    lights = [{"type": "point", "position": [-3, 3, 4], "intensity": 60}]
    base = {"model": "blinn-phong", "ks": 0.3, "s": 60}
    textured = _scene({**base, "kd": 0.9, "ka": 0.9}, lights, ambient=0.1)
    flat_grey = _scene({**base, "kd": [0.2, 0.5, 0.7], "ka": [0.2, 0.5, 0.7]}, lights,
                       ambient=0.1)
    const = Texture(np.broadcast_to([0.2, 0.5, 0.7], (4, 4, 3)).copy())
    for shading in ("flat", "gouraud", "phong"):
        a = rasterize(textured, shading, tessellation=24, texture=const)
        b = rasterize(flat_grey, shading, tessellation=24)
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    # the checker: both of its colours show on the sphere, the red squares red
    img = rasterize(textured, "phong", tessellation=24, texture=CHECKER_PATH)
    lit = img[img.max(-1) > 0.05]
    ratio = lit[:, 1] / lit[:, 0]
    assert (ratio < 0.3).mean() > 0.2 and (ratio > 0.8).mean() > 0.2
    t = read_texture(CHECKER_PATH)
    assert t.image.shape == (256, 256, 3) and 0 <= t.image.min() and t.image.max() <= 1
    # what a texture cannot do
    with pytest.raises(ParameterError, match="texture coordinates"):
        rasterize(textured, meshes=[(icosphere(1), textured.materials["m"])], texture=const)


@pytest.mark.parametrize("spec, expected", [
    ({"model": "lambert"}, True), ({"model": "phong"}, True), ({"model": "oren-nayar"}, True),
    ({"model": "blinn-phong-normalized"}, True),
    ({"model": "cook-torrance", "alpha": 0.2}, True),
    ({"model": "cook-torrance", "alpha_x": 0.1, "alpha_y": 0.3}, False),
    ({"model": "ward", "alpha_x": 0.2, "alpha_y": 0.2}, True),
    ({"model": "ward", "alpha_x": 0.3}, False),      # α_y defaults to α = 0.1
    ({"model": "sum", "components": [{"model": "lambert", "reflectance": 0.2},
                                     {"model": "ward", "alpha_x": 0.1, "alpha_y": 0.3}]}, False),
])
def test_isotropy_picks_the_tangent_frame(spec, expected):
    # isotropic models may take any tangent frame (the cheap one, up = 0); an anisotropic one
    # keeps camera-up x n so the rasterizer agrees with the analytic sphere
    from brdfviz import brdf_from_dict, load_scene
    from brdfviz.raster.shade import frame_up
    from brdfviz.scene import default_scene_path
    from brdfviz.shading import ShadingPlan
    brdf = brdf_from_dict(spec)
    assert brdf.isotropic is expected
    # numerically: a rotation of both directions about the normal changes f exactly when not
    rng = np.random.default_rng(3)
    wi, wo = (np.abs(rng.normal(size=(200, 3))) for _ in range(2))
    wi, wo = (w / np.linalg.norm(w, axis=1, keepdims=True) for w in (wi, wo))
    c, s = np.cos(0.7), np.sin(0.7)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    changed = not np.allclose(brdf.f(wi, wo), brdf.f(wi @ rot.T, wo @ rot.T), rtol=1e-9)
    assert changed is not expected
    camera = load_scene(default_scene_path()).camera
    up = frame_up([ShadingPlan(brdf, ())], camera)
    assert (np.linalg.norm(up) > 0) is not expected
