"""The numba twins of the lights (brdfviz.kernels.lights) against brdfviz.lights, bit for bit."""

import hashlib
import importlib
from pathlib import Path

import numpy as np
import pytest

from brdfviz import make_brdf
from brdfviz.lights import make_light
from brdfviz.shading import ShadingPlan

#: a scene's lights of every type and spot falloff (the fused raster and sphere tests)
EVERY_LIGHT = [{"type": "point", "position": [-3, 3, 4], "intensity": 60},
               {"type": "directional", "direction": [1, 0.2, -1], "irradiance": 1.5},
               {"type": "spot", "position": [2, -2, 4], "direction": [-0.4, 0.4, -1],
                "intensity": 40, "cone_deg": 25, "exponent": 5},
               {"type": "spot", "position": [-2, -2, 4], "direction": [0.4, 0.4, -1],
                "intensity": 40, "cone_deg": 35, "falloff": "smoothstep"},
               {"type": "spot", "position": [0, 3, 4], "direction": [0, -0.5, -1],
                "intensity": 40, "cone_deg": 30, "falloff": "linear", "beam_deg": 10}]


def twin(lights, points):
    """(wi (K, N, 3), E (K, N, C)) of the kernels for ``lights`` at ``points``."""
    from brdfviz.kernels.lights import lights_kernel
    plan = ShadingPlan.full(make_brdf("lambert"), lights)
    plan.lights = tuple(lights)                    # exactly these, zero power or not
    table, intensity = plan.light_table()
    p = np.ascontiguousarray(points, dtype=np.float64)
    wi = np.empty((len(lights), len(p), 3))
    e = np.empty((len(lights), len(p), intensity.shape[1]))
    lights_kernel(table, intensity, p, wi, e)
    return wi, e


def check(lights, points):
    wi, e = twin(lights, points)
    for k, light in enumerate(lights):
        ref_wi, ref_e = light.illuminate(points)
        np.testing.assert_array_equal(wi[k], ref_wi, err_msg=light.name)
        np.testing.assert_array_equal(e[k], ref_e, err_msg=light.name)
    assert np.isfinite(wi).all() and np.isfinite(e).all()
    return wi, e


def random_points(n=300, seed=3):
    return np.random.default_rng(seed).normal(size=(n, 3)) * 2


class TestLightTwins:
    def test_directional(self):
        check([make_light("directional", direction=[1, -2, -3], irradiance=[1, 2, 3])],
              random_points())

    def test_point(self):
        check([make_light("point", position=[0.5, 1, 4], intensity=[10, 20, 30])],
              random_points())

    @pytest.mark.parametrize("falloff", ["power", "smoothstep", "linear"])
    @pytest.mark.parametrize("exponent", [0.0, 1.0, 7.5, 1e6])
    def test_spot(self, falloff, exponent):
        spot = make_light("spot", position=[0, 0, 3], direction=[0.1, 0, -1], cone_deg=40,
                          exponent=exponent, falloff=falloff, intensity=[5, 6, 7])
        pts = np.random.default_rng(1).uniform(-2, 2, size=(400, 3)) * [1, 1, 0.3]
        wi, e = check([spot], pts)
        assert (e == 0).any() and (e > 0).any()           # both sides of the cone

    @pytest.mark.parametrize("falloff", ["power", "smoothstep", "linear"])
    def test_cone_edge(self, falloff):
        # points on the cone's edge (cos θ = cos θ_max up to rounding) and on the axis
        spot = make_light("spot", position=[0, 0, 0], direction=[0, 0, -1], cone_deg=30,
                          falloff=falloff, beam_deg=10)
        t = np.radians(np.array([0.0, 10.0, 29.999999, 30.0, 30.000001, 90, 180]))
        pts = np.stack([np.sin(t), 0 * t, -np.cos(t)], axis=-1)
        wi, e = check([spot], pts)
        assert e[0, 0, 0] == 1.0 and e[0, -1, 0] == 0.0 and e[0, -2, 0] == 0.0

    def test_light_at_the_point(self):
        lights = [make_light("point", position=[1, 2, 3]),
                  make_light("spot", position=[1, 2, 3], direction=[0, 0, -1])]
        wi, e = check(lights, [[1.0, 2, 3], [1, 2, 2]])
        assert (wi[:, 0] == 0).all() and (e[:, 0] == 0).all() and e[0, 1, 0] == 1.0

    @pytest.mark.parametrize("distance", [1e-160, 1e-170, 1e-300, 1e-10, 1e150, 1e200, 1e300])
    def test_far_and_near(self, distance):
        lights = [make_light("point", position=[0, 0, 0], intensity=2.0),
                  make_light("spot", position=[0, 0, 0], direction=[1, 1, 0], cone_deg=60,
                             falloff="linear")]
        pts = np.array([[distance, distance, 0], [distance, 0, 0], [-distance, 0, 3 * distance]])
        wi, e = check(lights, pts)
        np.testing.assert_allclose(np.linalg.norm(wi, axis=-1), 1, rtol=1e-15)

    def test_unknown_light_type(self):
        from brdfviz.errors import ParameterError
        plan = ShadingPlan(make_brdf("lambert"), [make_light("point")])
        plan.lights = (make_light("ambient", color=1.0),)
        with pytest.raises(ParameterError, match="no twin"):
            plan.light_table()


@pytest.mark.parametrize("module", ["brdfviz.raster.kernels", "brdfviz.kernels.sphere"])
def test_callers_carry_the_digest(module):
    """numba's cache checks only a cached function's own file: the modules that inline the
    light twins carry their file's digest, so an edit there must touch them too."""
    from brdfviz.kernels import lights
    digest = hashlib.sha256(Path(lights.__file__).read_bytes()).hexdigest()[:16]
    assert importlib.import_module(module).LIGHTS_DIGEST == digest
