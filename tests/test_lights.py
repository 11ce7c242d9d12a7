import numpy as np
import pytest

from brdfviz import InputError, ParameterError
from brdfviz.lights import LIGHTS, make_light, smoothstep


def test_directional_is_uniform():
    light = make_light("directional", direction=[0, -3, -4], irradiance=[1, 2, 3])
    wi, e = light.illuminate(np.random.default_rng(0).normal(size=(2, 5, 3)))
    assert wi.shape == (2, 5, 3) and e.shape == (2, 5, 3)
    np.testing.assert_allclose(wi, np.broadcast_to([0, 0.6, 0.8], (2, 5, 3)))
    np.testing.assert_allclose(e[1, 4], [1, 2, 3])


def test_point_inverse_square():
    light = make_light("point", position=[1, 2, 3], intensity=[8.0, 4.0, 2.0])
    p = np.array([[1, 2, 1.0], [1, 2, -1.0], [4, 6, 3.0]])
    wi, e = light.illuminate(p)
    np.testing.assert_allclose(wi, [[0, 0, 1], [0, 0, 1], [-0.6, -0.8, 0]])
    np.testing.assert_allclose(e[:, 0], [8 / 4, 8 / 16, 8 / 25])


def test_point_light_at_the_shaded_point():
    wi, e = make_light("point", position=[0, 0, 0]).illuminate([[0, 0, 0.0], [0, 0, 1e-3]])
    assert np.all(wi[0] == 0) and np.all(e[0] == 0)      # decided: it lights nothing it sits on
    assert e[1, 0] == pytest.approx(1e6) and np.all(np.isfinite(e))


def spot(**kw):
    return make_light("spot", position=[0, 0, 1], direction=[0, 0, -1], **kw)


def test_spot_power_closed_form():
    # point at angle θ from the axis on the plane z = 0: d = 1/cos θ, E = I cos^f θ cos² θ
    light = spot(intensity=2.0, cone_deg=60, exponent=3)
    theta = np.radians([0, 20, 45, 59])
    p = np.stack([np.tan(theta), 0 * theta, 0 * theta], axis=-1)
    _, e = light.illuminate(p)
    np.testing.assert_allclose(e[:, 0], 2.0 * np.cos(theta) ** 3 * np.cos(theta) ** 2, rtol=1e-12)


def test_spot_cone_edge_is_dark():
    # 45 degrees: the point (1, 0, 0) seen from (0, 0, 1) lies exactly on the cone
    light = make_light("spot", position=[0, 0, 1], direction=[0, 0, -1], cone_deg=45, exponent=0)
    _, e = light.illuminate([[1, 0, 0.0], [0.999, 0, 0], [1.001, 0, 0]])
    assert e[1, 0] > 0 and e[2, 0] == 0
    cos_edge = np.cos(np.radians(45))
    assert light.profile(np.array([cos_edge]))[0] == 0          # the lecture's "<=" cut-off
    assert light.profile(np.array([np.nextafter(cos_edge, 1)]))[0] == 1


def test_spot_behind_is_dark():
    _, e = spot(cone_deg=170).illuminate([[0, 0, 2.0]])   # behind the light, outside any cone < 180
    assert e[0, 0] == 0


def test_spot_smoothstep_matches_pbrt():
    light = spot(cone_deg=40, beam_deg=20, falloff="smoothstep")
    c = np.cos(np.radians([0, 20, 30, 40, 50]))
    expected = smoothstep(np.cos(np.radians(40)), np.cos(np.radians(20)), c)
    np.testing.assert_allclose(light.profile(c), expected)
    assert light.profile(c)[1] == 1 and light.profile(c)[3] == 0
    t = (c[2] - np.cos(np.radians(40))) / (np.cos(np.radians(20)) - np.cos(np.radians(40)))
    assert light.profile(c)[2] == pytest.approx(3 * t * t - 2 * t ** 3)


def test_spot_linear_matches_mitsuba():
    light = spot(cone_deg=40, falloff="linear")              # beam defaults to 30 degrees
    assert light.beam == 30
    c = np.cos(np.radians([10, 30, 35, 40, 45]))
    np.testing.assert_allclose(light.profile(c), [1, 1, 0.5, 0, 0], atol=1e-12)


@pytest.mark.parametrize("kind, params, match", [
    ("directional", {"direction": [0, 0, 0]}, "zero vector"),
    ("directional", {"direction": [0, 1]}, "3 finite numbers"),
    ("point", {"position": [0, np.nan, 1]}, "3 finite numbers"),
    ("point", {"intensity": -1}, "out of range"),
    ("spot", {"cone_deg": 0}, "out of range"),
    ("spot", {"cone_deg": 30, "beam_deg": 35}, "below cone_deg"),
    ("spot", {"falloff": "cubic"}, "power | smoothstep | linear"),
    ("sun", {}, "unknown light type"),
    ("point", {"power": 3}, "unknown parameter"),
])
def test_bad_lights(kind, params, match):
    with pytest.raises(ParameterError, match=match):
        make_light(kind, **params)


def test_non_finite_points():
    with pytest.raises(InputError):
        make_light("point").illuminate([[0, 0, np.inf]])


def test_registry():
    assert set(LIGHTS) == {"directional", "point", "spot", "ambient"}
    _, e = make_light("ambient", color=0.1).illuminate(np.zeros((4, 3)))
    np.testing.assert_allclose(e, 0.1)


@pytest.mark.parametrize("name, message", [
    ("pont", "unknown light type 'pont'; did you mean 'point'? types are: "),
    ("sun", "unknown light type 'sun'; types are: "),
])
def test_unknown_light_type_names_the_nearest_and_every_type(name, message):
    with pytest.raises(ParameterError) as error:
        make_light(name)
    assert str(error.value) == message + "directional, point, spot, ambient"


def test_ambient_keeps_the_leading_axes():
    """Points of shape (2, 5, 3): the direction has their shape, the irradiance (2, 5, C)."""
    wi, e = make_light("ambient", color=[0.1, 0.2, 0.3]).illuminate(np.ones((2, 5, 3)))
    assert wi.shape == (2, 5, 3) and not wi.any()
    assert e.shape == (2, 5, 3)
    np.testing.assert_array_equal(e[1, 4], [0.1, 0.2, 0.3])


@pytest.mark.parametrize("kind", ["point", "spot"])
@pytest.mark.parametrize("height", [1e-3, 1e-9, 1e-13, 1e-160])
def test_a_light_almost_at_the_point_stays_finite(kind, height):
    """I / d² until it reaches MAX_POWER (1e15 W/m²), then that: finite in float32 too."""
    light = make_light(kind, position=[0, 0, height], intensity=2.0,
                       **({"direction": [0, 0, -1]} if kind == "spot" else {}))
    wi, e = light.illuminate([[0.0, 0.0, 0.0]])
    np.testing.assert_allclose(wi, [[0, 0, 1]])
    np.testing.assert_allclose(e, min(2.0 / height ** 2, 1e15), rtol=1e-12)
    assert np.isfinite(e.astype(np.float32) * np.float32(1e20)).all()
