"""Lit spheres: closed forms per pixel, the cameras checked independently, occlusion,
anti-aliasing, the numba intersection against numpy, hard cases, spectral white."""

import numpy as np
import pytest

from brdfviz import ParameterError
from test_lights_kernels import EVERY_LIGHT
from brdfviz.scene import default_scene_path
from brdfviz.scene_file import load_scene, scene_from_dict
from brdfviz.images import to_linear_srgb
from brdfviz.sphere import (camera_rays, intersect_numpy, intersect_spheres, light_direction,
                            pixel_offsets, render_light_sweep, render_sphere, sweep_irradiance)


def ortho_scene(objects, materials, lights=(), ambient=None, width=40, height=30,
                view_width=2.4, **render):
    d = {"camera": {"type": "orthographic", "eye": [0, 0, 5], "view_width": view_width,
                    "width": width, "height": height},
         "objects": list(objects), "materials": materials, "lights": list(lights),
         "render": render}
    if ambient is not None:
        d["ambient"] = {"color": ambient}
    return scene_from_dict(d, "test.toml")


def pixel_centres(width, height, view_width):
    """World (x, y) of the pixel centres of the orthographic camera at z = 5 looking down -z,
    computed from the pixel grid alone (row 0 at the top, x to the right)."""
    j, i = np.meshgrid(np.arange(width), np.arange(height))
    half_w, half_h = view_width / 2, view_width / 2 * height / width
    x = ((j + 0.5) / width * 2 - 1) * half_w
    y = (1 - (i + 0.5) / height * 2) * half_h
    return x, y


def front_of_unit_sphere(x, y):
    """Hit mask, points and normals of the unit sphere at the origin seen along -z."""
    r2 = x * x + y * y
    assert np.min(np.abs(r2 - 1)) > 1e-9            # no pixel centre on the silhouette itself
    hit = r2 < 1
    z = np.sqrt(np.where(hit, 1 - r2, 0))
    n = np.stack([x, y, z], axis=-1)
    return hit, n


LAMBERT = {"m": {"model": "lambert", "reflectance": 0.8}}
UNIT = {"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}


def test_orthographic_lambert_directional_closed_form():
    direction = np.array([-0.3, -0.5, -1.0])
    scene = ortho_scene([UNIT], LAMBERT, [{"type": "directional", "direction": direction.tolist(),
                                           "irradiance": 2.0}])
    image = render_sphere(scene)
    assert image.shape == (30, 40, 3) and image.dtype == np.float32
    hit, n = front_of_unit_sphere(*pixel_centres(40, 30, 2.4))
    l = -direction / np.linalg.norm(direction)
    expected = np.where(hit, 0.8 / np.pi * 2.0 * np.maximum(n @ l, 0), 0)
    np.testing.assert_allclose(image[..., 1], expected, rtol=2e-6, atol=1e-7)
    assert np.count_nonzero(hit) > 500 and np.count_nonzero(hit & (expected == 0)) > 20


def test_point_light_inverse_square_per_pixel():
    position, intensity = np.array([0.5, 1.0, 2.0]), 3.0
    scene = ortho_scene([UNIT], LAMBERT, [{"type": "point", "position": position.tolist(),
                                           "intensity": intensity}])
    image = render_sphere(scene)[..., 0]
    hit, n = front_of_unit_sphere(*pixel_centres(40, 30, 2.4))
    to_light = position - n                               # unit sphere: the point is n
    d2 = np.sum(to_light ** 2, axis=-1)
    cos = np.sum(n * to_light, axis=-1) / np.sqrt(d2)
    expected = np.where(hit, 0.8 / np.pi * intensity / d2 * np.maximum(cos, 0), 0)
    np.testing.assert_allclose(image, expected, rtol=2e-6, atol=1e-7)


def test_point_light_far_and_near_sphere():
    # the same sphere moved away from a point light at the camera: radiance at the nearest
    # pixel falls as 1/d²
    def centre_value(z):
        scene = scene_from_dict({
            "camera": {"type": "orthographic", "eye": [0, 0, 10], "view_width": 0.5,
                       "width": 5, "height": 5},
            "objects": [{"type": "sphere", "center": [0, 0, z], "radius": 1, "material": "m"}],
            "materials": LAMBERT,
            "lights": [{"type": "point", "position": [0, 0, 10], "intensity": 50}]})
        return float(render_sphere(scene)[2, 2, 0])
    near, far = centre_value(5.0), centre_value(-3.0)      # distances 4 and 12 to the surface
    assert near == pytest.approx(0.8 / np.pi * 50 / 16, rel=1e-6)
    assert near / far == pytest.approx(9.0, rel=1e-6)


def test_spot_cone_edge_in_a_render():
    cone = 20.0
    position = np.array([0.0, 0.0, 2.0])
    scene = ortho_scene([UNIT], {"m": {"model": "lambert", "reflectance": 0.5}},
                        [{"type": "spot", "position": position.tolist(), "direction": [0, 0, -1],
                          "cone_deg": cone, "exponent": 0, "intensity": 4.0}],
                        ambient=[0.05, 0.05, 0.05], width=61, height=61)
    image = render_sphere(scene)[..., 0]
    hit, n = front_of_unit_sphere(*pixel_centres(61, 61, 2.4))
    to_point = n - position
    cos = -to_point[..., 2] / np.linalg.norm(to_point, axis=-1)     # angle to the axis (0,0,-1)
    edge = np.cos(np.radians(cone))
    outside, inside = hit & (cos < edge - 1e-9), hit & (cos > edge + 1e-9)
    assert outside.sum() > 100 and inside.sum() > 100
    np.testing.assert_array_equal(image[outside], np.float32(0.5 * 0.05))   # ambient only
    assert np.all(image[inside] > 0.5 * 0.05 + 1e-3)
    assert np.all(image[~hit] == 0)


def look_at(eye, target, up=(0, 1, 0)):
    """The camera basis written out: right = forward x up, up' = right x forward."""
    f = np.subtract(target, eye, dtype=float)
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    return r, np.cross(r, f), f


def test_perspective_corner_rays_match_tan_half_fov():
    scene = scene_from_dict({"camera": {"eye": [1, 2, 8], "target": [0, 0, 0], "fov_deg": 60,
                                        "width": 8, "height": 6}})
    _, d = camera_rays(scene.camera)
    r, u, f = look_at([1, 2, 8], [0, 0, 0])
    t = np.tan(np.radians(30))
    for (i, j), (sx, sy) in {(0, 0): (-1, 1), (0, 7): (1, 1), (5, 0): (-1, -1),
                             (5, 7): (1, -1)}.items():
        local = np.array([d[i, j, 0] @ r, d[i, j, 0] @ u, d[i, j, 0] @ f])
        expected = np.array([sx * (1 - 1 / 8) * t, sy * (1 - 1 / 6) * t * 6 / 8, 1.0])
        np.testing.assert_allclose(local, expected / np.linalg.norm(expected), rtol=1e-12)


def test_perspective_pixel_sees_a_tiny_sphere():
    # a tiny sphere placed on the ray through the centre of pixel (row 20, column 70) is seen
    # by that pixel only
    eye, width, height, fov = np.array([1.0, 2.0, 8.0]), 101, 81, 50.0
    r, u, f = look_at(eye, [0, 0, 0])
    t = np.tan(np.radians(fov / 2))
    x = (2 * (70 + 0.5) / width - 1) * t
    y = (1 - 2 * (20 + 0.5) / height) * t * height / width
    point = eye + 6.0 * (f + x * r + y * u) / np.linalg.norm(f + x * r + y * u)
    scene = scene_from_dict({
        "camera": {"eye": eye.tolist(), "target": [0, 0, 0], "fov_deg": fov, "width": width,
                   "height": height},
        "objects": [{"type": "sphere", "center": point.tolist(), "radius": 0.004,
                     "material": "m"}],
        "materials": LAMBERT, "ambient": {"color": 1.0}})
    image = render_sphere(scene)[..., 0]
    assert list(zip(*np.nonzero(image))) == [(20, 70)]
    assert image[20, 70] == pytest.approx(0.8)


def test_spheres_occlude_in_any_order():
    front = {"type": "sphere", "center": [0.3, 0, 1.5], "radius": 0.5, "material": "a"}
    back = {"type": "sphere", "center": [0, 0, -1], "radius": 1, "material": "b"}
    materials = {"a": {"model": "lambert", "reflectance": [1, 0, 0]},
                 "b": {"model": "lambert", "reflectance": [0, 1, 0]}}
    x, y = pixel_centres(40, 30, 2.4)
    in_front = (x - 0.3) ** 2 + y ** 2 < 0.25
    in_back = x ** 2 + y ** 2 < 1
    for objects in ([front, back], [back, front]):
        image = render_sphere(ortho_scene(objects, materials, ambient=0.5))
        np.testing.assert_array_equal(image[..., 0], np.where(in_front, 0.5, 0).astype(np.float32))
        np.testing.assert_array_equal(image[..., 1],
                                      np.where(in_back & ~in_front, 0.5, 0).astype(np.float32))
    assert (in_front & in_back).sum() > 50 and (in_back & ~in_front).sum() > 50


def test_supersampling_silhouette():
    scene = ortho_scene([UNIT], LAMBERT, ambient=1.0, width=32, height=32, view_width=2.5)
    one = render_sphere(scene)[..., 0]
    aa = render_sphere(scene, samples=4)[..., 0]
    value = np.float32(0.8)
    assert set(np.unique(one)) <= {0, value}
    edge = (aa > 0) & (aa < value)
    assert edge.sum() > 40                                        # the silhouette ring
    assert np.all((aa >= 0) & (aa <= value))
    np.testing.assert_allclose(aa * 16 / value, np.round(aa * 16 / value), atol=1e-5)
    # covered fraction: the disc's area in pixels (2 x 2.5/32 world units a pixel side)
    area = np.pi / (2.5 / 32) ** 2
    assert aa.sum() / value == pytest.approx(area, rel=0.01)
    np.testing.assert_array_equal(aa[16, 16], value)
    assert np.all(aa[0, :] == 0)


def test_pixel_offsets_stratify():
    off = pixel_offsets(3)
    assert off.shape == (9, 2)
    assert sorted(set(off[:, 0].round(12))) == pytest.approx([1 / 6, 0.5, 5 / 6])
    with pytest.raises(ParameterError, match="samples"):
        pixel_offsets(0)
    with pytest.raises(ParameterError, match="samples"):
        render_sphere(scene_from_dict({}), samples=2.5)


def random_rays(rng, n):
    o = rng.normal(scale=3, size=(n, 3))
    o[: n // 5] = rng.normal(scale=0.3, size=(n // 5, 3))       # some start inside a sphere
    d = rng.normal(size=(n, 3))
    return o, d / np.linalg.norm(d, axis=1, keepdims=True)


def test_numba_intersection_equals_numpy(rng):
    centers = np.array([[0, 0, 0.0], [1.5, 0, 0], [0, -2, 1], [0.2, 0.1, 0]])
    radii = np.array([1.0, 0.5, 1.5, 0.25])
    for n in (1000, 40000):                                       # serial and parallel kernels
        o, d = random_rays(rng, n)
        t1, i1 = intersect_spheres(o, d, centers, radii)
        t2, i2 = intersect_numpy(o, d, centers, radii)
        np.testing.assert_array_equal(i1, i2)
        np.testing.assert_allclose(t1, t2, rtol=1e-12, atol=1e-14)   # same arithmetic, order
        assert 0.2 < np.mean(i1 >= 0) < 0.9 and np.all(np.isinf(t1[i1 < 0]))
        hit = i1 >= 0
        p = o[hit] + t1[hit, None] * d[hit]
        np.testing.assert_allclose(np.linalg.norm(p - centers[i1[hit]], axis=1), radii[i1[hit]],
                                   rtol=1e-12)


def test_intersection_cases():
    c, r = np.array([[0, 0, 0.0]]), np.array([1.0])
    o = np.array([[0, 0, 5.0], [0, 0, 0], [0, 0, -5], [0, 1, 5], [0, 2, 5], [0, 0, 1]])
    d = np.array([[0, 0, -1.0], [0, 0, -1], [0, 0, -1], [0, 0, -1], [0, 0, -1], [0, 0, 1]])
    for backend in ("numba", "numpy"):
        t, i = intersect_spheres(o, d, c, r, backend=backend)
        # front hit; from the centre the far side; behind the ray; grazing; a miss; leaving
        # the surface (the root t = 0 is not a hit)
        assert t.tolist() == [4.0, 1.0, np.inf, 5.0, np.inf, np.inf]
        assert i.tolist() == [0, 0, -1, 0, -1, -1]


def test_small_far_sphere_is_precise():
    # Haines et al.'s discriminant: a 1 mm sphere 10 km away is still hit where it is
    c, r = np.array([[0, 0, -1e4]]), np.array([1e-3])
    offsets = np.linspace(-0.9e-3, 0.9e-3, 41)
    o = np.stack([offsets, 0.3 * offsets, np.zeros_like(offsets)], axis=-1)
    d = np.broadcast_to([0, 0, -1.0], o.shape)
    for backend in ("numba", "numpy"):
        t, i = intersect_spheres(o, d, c, r, backend=backend)
        assert np.all(i == 0)
        p = o + t[:, None] * d
        np.testing.assert_allclose(np.linalg.norm(p - c, axis=1), 1e-3, rtol=1e-6)


@pytest.mark.parametrize("camera", [
    {"fov_deg": 40, "width": 37, "height": 23},
    {"type": "orthographic", "view_width": 3.0, "width": 37, "height": 23},
    {"eye": [0.1, 0.2, 0.3], "target": [0, 0, -1], "fov_deg": 100, "width": 37, "height": 23}],
    ids=["perspective", "orthographic", "inside"])
@pytest.mark.parametrize("samples", [1, 3])
def test_hits_pass_equals_camera_rays_and_numpy(camera, samples):
    # the vectorized hits pass of the fused render (rays from the plane coordinates,
    # sphere by sphere without branches) against camera_rays + intersect_numpy: two equal
    # spheres (ties go to the first), a small sphere in front, a camera inside a sphere
    from brdfviz.kernels.sphere import hits_kernel
    from brdfviz.sphere import plane_coordinates
    cam = scene_from_dict({"camera": camera}).camera
    centers = np.array([[0, 0, 0.0], [0, 0, 0], [0.6, 0.4, 0.9], [-1.5, -0.5, -1]])
    radii = np.array([1.0, 1.0, 0.2, 0.8])
    rows = range(3, 20)
    xs, ys = plane_coordinates(cam, samples, rows)
    t = np.empty(len(rows) * cam.width * samples ** 2)
    idx = np.empty(t.shape, dtype=np.int64)
    count = np.empty((len(radii), len(rows)), dtype=np.int64)
    hits_kernel(np.asarray(cam.eye, dtype=float), np.asarray(cam.basis, dtype=float),
                cam.type == "perspective", xs, ys, centers, radii, t, idx, count)
    o, d = camera_rays(cam, samples, rows)
    t_ref, idx_ref = intersect_numpy(o.reshape(-1, 3), d.reshape(-1, 3), centers, radii)
    np.testing.assert_array_equal(idx, idx_ref)
    np.testing.assert_array_equal(t, t_ref)             # the same arithmetic: the same bits
    per_row = idx.reshape(len(rows), -1)
    np.testing.assert_array_equal(count, [(per_row == m).sum(axis=1) for m in range(4)])
    assert count[1].sum() == 0 and count[0].sum() > 0
    if "eye" in camera:                                 # from inside: the far wall, always
        assert np.all(idx == 0)
    else:
        assert count[2].sum() > 0 and count[3].sum() > 0 and (idx < 0).any()


def test_point_light_on_the_surface_no_nan():
    # the centre pixel (odd size) sees exactly (0, 0, 1), where the light sits
    scene = ortho_scene([UNIT], {"m": {"model": "cook-torrance", "alpha": 0.1,
                                       "reflectance": 0.5, "fresnel": "schlick", "f0": 0.5}},
                        [{"type": "point", "position": [0, 0, 1], "intensity": 1.0},
                         {"type": "spot", "position": [1, 0, 0], "direction": [0, 0, -1]}],
                        ambient=0.1, width=21, height=21, view_width=2.0)
    for samples in (1, 3):
        image = render_sphere(scene, samples=samples)
        assert np.all(np.isfinite(image))
    image = render_sphere(scene)
    assert image[10, 10, 0] == pytest.approx(0.05)                 # ambient only at the light


def test_light_sweep_convention_and_closed_form():
    scene = ortho_scene([UNIT], LAMBERT, [{"type": "directional", "irradiance": 2.0}],
                        width=41, height=41)
    head_on, right, above = render_light_sweep(scene, [(0, 0), (90, 0), (90, 90)])
    hit, n = front_of_unit_sphere(*pixel_centres(41, 41, 2.4))
    np.testing.assert_allclose(head_on[..., 0], np.where(hit, 0.8 / np.pi * 2 * n[..., 2], 0),
                               rtol=2e-6, atol=1e-7)
    np.testing.assert_allclose(right[..., 0], np.where(hit, 0.8 / np.pi * 2 * np.maximum(
        n[..., 0], 0), 0), rtol=2e-6, atol=1e-7)
    assert right[20, 35, 0] > 0 and right[20, 5, 0] == 0            # x to the right
    assert above[5, 20, 0] > 0 and above[35, 20, 0] == 0            # row 0 at the top
    cam = scene.camera
    np.testing.assert_allclose(light_direction(cam, 30, 45),
                               [np.sin(np.radians(30)) / np.sqrt(2)] * 2
                               + [np.cos(np.radians(30))], rtol=1e-12)


def test_light_sweep_matches_render_with_lights():
    from brdfviz.lights import make_light
    scene = load_scene(default_scene_path())
    (image,) = render_light_sweep(scene, [(40, 120)])
    light = make_light("directional", direction=-light_direction(scene.camera, 40, 120),
                       irradiance=sweep_irradiance(scene))
    np.testing.assert_array_equal(image, render_sphere(scene, lights=[light]))
    assert render_light_sweep(scene, []) == []
    with pytest.raises(ParameterError, match="light_dirs"):
        render_light_sweep(scene, [1, 2])
    with pytest.raises(ParameterError, match="theta_deg"):
        render_light_sweep(scene, [(np.nan, 0)])


def test_every_term_and_numpy_backend_give_the_same_image():
    scene = load_scene(default_scene_path())
    image = render_sphere(scene)
    np.testing.assert_array_equal(render_sphere(scene, every_term=True), image)
    np.testing.assert_allclose(render_sphere(scene, backend="numpy"), image, rtol=1e-5,
                               atol=1e-7)


def test_default_scene_render():
    scene = load_scene(default_scene_path())
    image = render_sphere(scene)
    assert image.shape == (256, 256, 3) and np.all(np.isfinite(image))
    covered = np.mean(image.max(axis=-1) > 0)
    assert covered == pytest.approx(np.pi * 0.35 ** 2, rel=0.05)   # diameter 70 % of the width
    assert 0.3 < image[..., 0].max() < 3 and np.all(image[0, 0] == 0)
    lit, dark = image[80, 80, 0], image[180, 180, 0]                # up-left lit, down-right not
    assert lit > 5 * dark > 0


def test_meshes_are_not_drawn():
    scene = scene_from_dict({"objects": [{"type": "mesh", "shape": "uv-sphere", "material": "m"}],
                             "materials": LAMBERT, "ambient": {"color": 1.0}})
    assert not render_sphere(scene).any()


def test_spectral_flat_white_patch_is_d65_white():
    # a white Lambertian surface facing a D65 light of irradiance π reflects Y = 1, D65 white
    scene = scene_from_dict({
        "camera": {"type": "orthographic", "eye": [0, 0, 5], "view_width": 0.1, "width": 3,
                   "height": 3},
        "objects": [{"type": "sphere", "center": [0, 0, -1000], "radius": 1000,
                     "material": "white"}],
        "materials": {"white": {"model": "lambert", "reflectance": 1.0}},
        "lights": [{"type": "directional", "direction": [0, 0, -1], "irradiance": np.pi,
                    "spectrum": "D65"}],
        "render": {"mode": "spectral", "bands": 16}})
    from brdfviz.spectra import bands_to_xyz
    image = render_sphere(scene)
    assert image.shape == (3, 3, 16)
    xyz = bands_to_xyz(image.astype(np.float64), scene.bands)
    assert xyz[1, 1, 1] == pytest.approx(1.0, abs=2e-3)
    xy = xyz[1, 1, :2] / xyz[1, 1].sum()
    np.testing.assert_allclose(xy, [0.3127, 0.3290], atol=1e-3)
    rgb = to_linear_srgb(image, scene)
    np.testing.assert_allclose(rgb[1, 1], [1, 1, 1], atol=5e-3)
    np.testing.assert_allclose(rgb, np.broadcast_to(rgb[1, 1], rgb.shape), atol=1e-4)  # flat


def test_spectral_and_rgb_renders_agree_on_grey():
    base = {"camera": {"type": "orthographic", "view_width": 2.4, "width": 16, "height": 16},
            "objects": [UNIT], "materials": {"m": {"model": "lambert", "reflectance": 0.5}},
            "lights": [{"type": "point", "position": [1, 2, 3], "intensity": 20}],
            "ambient": {"color": 0.05}}
    rgb = render_sphere(scene_from_dict(base))
    spectral_scene = scene_from_dict({**base, "render": {"mode": "spectral", "bands": 24}})
    spectral = to_linear_srgb(render_sphere(spectral_scene), spectral_scene)
    np.testing.assert_allclose(spectral, rgb, rtol=0.01, atol=1e-3)


def test_light_sweep_spectral_scalar_irradiance():
    scene = scene_from_dict({
        "camera": {"type": "orthographic", "view_width": 2.4, "width": 9, "height": 9},
        "objects": [UNIT], "materials": LAMBERT, "render": {"mode": "spectral", "bands": 16}})
    (image,) = render_light_sweep(scene, [(0, 0)], irradiance=np.pi)
    rgb = to_linear_srgb(image, scene)
    np.testing.assert_allclose(rgb[4, 4], 0.8, atol=0.01)              # white light: grey


@pytest.mark.parametrize("material", [
    {"model": "ward", "reflectance": 0.3, "specular": 0.2, "alpha_x": 0.1, "alpha_y": 0.4},
    {"model": "cook-torrance", "reflectance": 0.3, "alpha": 0.2}], ids=["ward", "ggx"])
@pytest.mark.parametrize("samples", [1, 2])
@pytest.mark.parametrize("perspective", [False, True])
def test_fused_pass_equals_the_numpy_reference(material, samples, perspective, monkeypatch):
    # the numba pass (rays, hits, frames, lights in kernels.sphere; the BRDF kernel per light)
    # against the numpy backend (camera_rays, intersect_numpy, ShadingPlan.shade): two
    # overlapping spheres, every light type and spot falloff, ambient, rows in chunks
    import brdfviz.sphere
    monkeypatch.setattr(brdfviz.sphere, "CHUNK_RAYS", 1000)
    camera = ({"fov_deg": 32.5, "width": 48, "height": 40} if perspective else
              {"type": "orthographic", "view_width": 3.2, "width": 48, "height": 40})
    scene = scene_from_dict({
        "camera": camera, "materials": {"m": material, "w": {"model": "lambert"}},
        "objects": [{"type": "sphere", "material": "m"},
                    {"type": "sphere", "center": [1.0, 0.3, 0.5], "radius": 0.4,
                     "material": "w"}],
        "lights": EVERY_LIGHT, "ambient": {"color": 0.05}, "render": {"samples": samples}})
    fused = render_sphere(scene, backend="numba")
    ref = render_sphere(scene, backend="numpy")
    assert (fused > 0).mean() > 0.3 and np.isfinite(fused).all()
    np.testing.assert_allclose(fused, ref, rtol=1e-6, atol=1e-7)


def test_fused_light_sweep_equals_the_numpy_reference():
    scene = ortho_scene([{"type": "sphere", "material": "m"}],
                        {"m": {"model": "blinn-phong", "kd": 0.4, "ks": 0.5, "s": 60,
                               "ka": 0.1}}, ambient=0.2)
    dirs = [(0, 0), (60, 45), (89, 180)]
    fused = render_light_sweep(scene, dirs, backend="numba")
    ref = render_light_sweep(scene, dirs, backend="numpy")
    for a, b in zip(fused, ref):
        assert a.max() > 0.2
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-7)


def test_fused_pass_lights_only_ambient():
    scene = ortho_scene([{"type": "sphere", "material": "m"}],
                        {"m": {"model": "lambert", "reflectance": 0.5}}, ambient=0.4)
    image = render_sphere(scene, backend="numba")
    assert set(np.unique(image).tolist()) == {0.0, np.float32(0.2)}


def test_scratch_kept_between_frames_changes_no_image():
    """The numba passes reuse each thread's scratch arrays from frame to frame: a frame after
    a larger one (more lights, more pixels) and frames rendered on two threads at once are the
    same as each rendered first in a fresh thread."""
    import threading

    import brdfviz.sphere

    def scene(width, lights):
        return scene_from_dict({
            "camera": {"fov_deg": 32.5, "width": width, "height": width * 3 // 4},
            "materials": {"m": {"model": "cook-torrance", "alpha": 0.25, "reflectance": 0.2}},
            "objects": [{"type": "sphere", "material": "m"}],
            "lights": lights, "ambient": {"color": 0.05}})

    big, small = scene(64, EVERY_LIGHT), scene(40, EVERY_LIGHT[:1])

    def fresh(s):           # in a new thread: its scratch starts empty
        out = []
        t = threading.Thread(target=lambda: out.append(render_sphere(s, backend="numba")))
        t.start()
        t.join()
        return out[0]

    want_big, want_small = fresh(big), fresh(small)
    assert (want_small > 0).mean() > 0.3
    render_sphere(big, backend="numba")
    assert np.array_equal(render_sphere(small, backend="numba"), want_small)
    assert any(name == "wi" for name, _ in brdfviz.sphere._SCRATCH.__dict__)   # it was kept
    results = {}

    def run(name, s):
        for _ in range(3):
            results[name] = render_sphere(s, backend="numba")

    threads = [threading.Thread(target=run, args=(n, s)) for n, s in (("big", big),
                                                                      ("small", small))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert np.array_equal(results["big"], want_big)
    assert np.array_equal(results["small"], want_small)
    np.testing.assert_allclose(want_big, render_sphere(big, backend="numpy"), rtol=1e-6,
                               atol=1e-7)
