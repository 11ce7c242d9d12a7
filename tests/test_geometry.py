"""The vector helpers of brdfviz.geometry: values against closed forms, leading axes, float32,
non-finite input and the hard cases (zero, tiny and huge vectors, wi = -wo, grazing pairs)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from brdfviz import InputError
from brdfviz import geometry as g
from brdfviz.tables.grid import bin_centres, centre_angles
from conftest import directions


def bits(a):
    """The bytes of an array, to compare results bit for bit (signed zeros included)."""
    return np.ascontiguousarray(a).tobytes()


class TestCosTheta:
    def test_value(self):
        assert g.cos_theta([0.6, 0.0, 0.8]) == 0.8

    def test_ndim(self, rng):
        w = rng.normal(size=(2, 4, 3))
        np.testing.assert_array_equal(g.cos_theta(w), w[..., 2])

    def test_nan(self):
        assert np.isnan(g.cos_theta([0.0, 0.0, np.nan]))


class TestBothAbove:
    def test_value(self):
        up, grazing, below = [0, 0, 1.0], [1.0, 0, 0], [0.6, 0, -0.8]
        assert g.both_above(up, up) and g.both_above(up, [1.0, 0, 1e-300])
        assert not g.both_above(up, grazing) and not g.both_above(below, up)
        assert not g.both_above(below, below)            # same side, but not above

    def test_tiny_cosines_do_not_underflow(self):
        # cos θi cos θo = 1e-400 underflows; the test on each cosine does not
        assert g.both_above([1.0, 0, 1e-200], [1.0, 0, 1e-200])
        assert not g.same_hemisphere([1.0, 0, 1e-200], [1.0, 0, 1e-200])

    def test_ndim(self, rng):
        wi, wo = rng.normal(size=(3, 5, 3)), rng.normal(size=(5, 3))
        assert g.both_above(wi, wo).shape == (3, 5)
        np.testing.assert_array_equal(g.both_above(wi, wo), (wi[..., 2] > 0) & (wo[..., 2] > 0))

    def test_nan(self):
        assert not g.both_above([0, 0, np.nan], [0, 0, 1.0])


class TestSameHemisphere:
    def test_value(self):
        assert g.same_hemisphere([0, 0, 1], [1, 0, 0.1])
        assert g.same_hemisphere([0, 0, -1], [1, 0, -0.1])
        assert not g.same_hemisphere([0, 0, 1], [1, 0, 0])

    def test_ndim(self, rng):
        w = rng.normal(size=(4, 2, 3))
        assert g.same_hemisphere(w, -w).shape == (4, 2) and not g.same_hemisphere(w, -w).any()

    def test_nan(self):
        assert not g.same_hemisphere([0, 0, np.nan], [0, 0, 1.0])


class TestDot:
    def test_value(self):
        assert g.dot([1.0, 2.0, 3.0], [4.0, -5.0, 6.0]) == 12.0

    def test_summed_x_then_y_then_z(self, rng):
        # the kernels' order, to the bit (also for the sign of a zero sum)
        a, b = rng.normal(size=(1000, 3)), rng.normal(size=(1000, 3))
        a[0], b[0] = [-0.0, -0.0, -0.0], [1.0, 1.0, 1.0]
        want = (a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]) + a[:, 2] * b[:, 2]
        assert bits(g.dot(a, b)) == bits(want) and np.signbit(g.dot(a, b)[0])

    def test_ndim_and_broadcasting(self, rng):
        a, b = rng.normal(size=(2, 3, 3)), rng.normal(size=(3,))
        np.testing.assert_allclose(g.dot(a, b), a @ b, rtol=1e-14)
        assert g.dot(a, b).shape == (2, 3)

    def test_float32(self):
        a = np.float32([[1, 2, 3]])
        assert g.dot(a, a).dtype == np.float32

    def test_nan(self):
        assert np.isnan(g.dot([np.nan, 0, 0], [1.0, 0, 0]))


class TestCross:
    def test_value(self):
        np.testing.assert_array_equal(g.cross([1.0, 0, 0], [0, 1.0, 0]), [0, 0, 1])
        np.testing.assert_array_equal(g.cross([0, 0, 1.0], [1.0, 0, 0]), [0, 1, 0])

    def test_ndim_against_numpy(self, rng):
        a, b = rng.normal(size=(3,)), rng.normal(size=(4, 5, 3))
        np.testing.assert_allclose(g.cross(a, b), np.cross(a, b), rtol=1e-13, atol=1e-15)
        assert g.cross(a, b).shape == (4, 5, 3)

    def test_nan(self):
        assert np.isnan(g.cross([np.nan, 0, 0], [0, 1.0, 0])).any()


class TestNormalize:
    def test_value(self):
        np.testing.assert_allclose(g.normalize([[0, 3, 4], [2, 0, 0]]), [[0, 0.6, 0.8], [1, 0, 0]])

    def test_tiny_and_huge_vectors(self):
        # |v|² underflows (1e-400) or overflows (1e400): scaled by the largest component first
        v = np.array([[3e-200, 0, 4e-200], [3e200, 0, -4e200], [1e-310, 0, 0], [0.3, 0.4, 0]])
        np.testing.assert_allclose(g.normalize(v), [[0.6, 0, 0.8], [0.6, 0, -0.8], [1, 0, 0],
                                                    [0.6, 0.8, 0]], rtol=1e-15)

    def test_ndim_and_float32(self, rng):
        v = rng.normal(size=(2, 3, 3))
        u = g.normalize(v)
        np.testing.assert_allclose(np.linalg.norm(u, axis=-1), 1, rtol=1e-15)
        assert g.normalize(np.float32([[1e-20, 0, 0]])).dtype == np.float32   # 1e-40: scaled
        np.testing.assert_array_equal(g.normalize(np.float32([[1e-20, 0, 0]])), [[1, 0, 0]])

    def test_zero_length(self):
        with pytest.raises(InputError, match="normals: 1 vector.*zero length"):
            g.normalize([[1, 0, 0], [0, 0, 0]], "normals")

    def test_nan(self):
        with pytest.raises(InputError, match="finite"):
            g.normalize([np.nan, 0, 1])
        with pytest.raises(InputError, match="wo has a NaN or infinite"):
            g.normalize([[np.inf, 0, 1]], "wo")


class TestSpherical:
    def test_values(self):
        np.testing.assert_allclose(g.spherical_to_cartesian(np.pi / 2, np.pi / 2), [0, 1, 0], atol=1e-15)
        theta, phi = g.cartesian_to_spherical([0.0, -1.0, 0.0])
        assert theta == pytest.approx(np.pi / 2) and phi == pytest.approx(-np.pi / 2)

    def test_ndim(self, rng):
        theta = rng.uniform(0, np.pi, (2, 3))
        phi = rng.uniform(-np.pi, np.pi, (2, 3))
        w = g.spherical_to_cartesian(theta, phi)
        assert w.shape == (2, 3, 3)
        t2, p2 = g.cartesian_to_spherical(w)
        np.testing.assert_allclose(t2, theta, atol=1e-13)
        np.testing.assert_allclose(p2, phi, atol=1e-13)

    def test_float32_stays_float32(self):
        w = g.spherical_to_cartesian(np.float32([0.3]), np.float32([0.1]))
        assert w.dtype == np.float32

    def test_nan_propagates_in_geometry(self):
        # geometry helpers are plain maths; only the BRDF entry points reject NaN
        assert np.isnan(g.spherical_to_cartesian(np.nan, 0.0)).all()


class TestReflect:
    def test_value(self):
        np.testing.assert_allclose(g.reflect([0.6, 0, 0.8]), [-0.6, 0, 0.8])
        n = g.normalize([1, 1, 1])
        w = g.normalize([0.2, -0.5, 0.7])
        r = g.reflect(w, n)
        np.testing.assert_allclose(g.dot(r, n), g.dot(w, n))           # same angle to n
        np.testing.assert_allclose(np.cross(np.cross(w, n), n) @ r, np.cross(np.cross(w, n), n) @ -w, atol=1e-15)

    def test_ndim(self, rng):
        w = directions(rng, 12).reshape(3, 4, 3)
        r = g.reflect(w)
        np.testing.assert_array_equal(r, w * [-1, -1, 1])

    def test_nan(self):
        assert np.isnan(g.reflect([np.nan, 0, 1.0])).any()


class TestHalfVector:
    def test_value(self):
        h = g.half_vector([0.6, 0, 0.8], [-0.6, 0, 0.8])
        np.testing.assert_allclose(h, [0, 0, 1])
        s = np.sqrt(0.5)
        np.testing.assert_allclose(g.half_vector([1.0, 0, 0], [0, 0, 1.0]), [s, 0, s], rtol=1e-15)

    def test_no_half_vector_gives_the_normal(self):
        # by the documented convention, also below the horizon
        np.testing.assert_array_equal(g.half_vector([1.0, 0, 0], [-1.0, 0, 0]), [0, 0, 1])
        np.testing.assert_array_equal(g.half_vector([0, 0.6, -0.8], [0, -0.6, 0.8]), [0, 0, 1])

    def test_nearly_opposite_grazing_directions(self):
        # |wi + wo|² = 2e-400 underflows: the sum is scaled by its largest component first
        h = g.half_vector([1.0, 1e-200, 0.0], [-1.0, 0.0, 1e-200])
        np.testing.assert_allclose(h, [0, np.sqrt(0.5), np.sqrt(0.5)], rtol=1e-15)

    def test_ndim_and_float32(self, rng):
        wi, wo = directions(rng, 20).reshape(4, 5, 3), directions(rng, 20).reshape(4, 5, 3)
        h = g.half_vector(wi, wo)
        s = wi + wo
        np.testing.assert_allclose(h, s / np.linalg.norm(s, axis=-1, keepdims=True), rtol=1e-14)
        assert g.half_vector(wi.astype(np.float32), wo.astype(np.float32)).dtype == np.float32

    def test_nan(self):
        # NaN has no largest component: the normal, as for wi = -wo (the BRDFs reject NaN first)
        np.testing.assert_array_equal(g.half_vector([np.nan, 0, 1.0], [0, 0, 1.0]), [0, 0, 1])


class TestFrame:
    @pytest.mark.parametrize("n", [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0.3, -0.4, 0.866], [0, 1e-9, -1]])
    def test_orthonormal(self, n):
        n = g.normalize(n)
        s, t = g.frame(n)
        m = np.stack([s, t, n])
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(np.cross(s, t), n, atol=1e-12)

    def test_along_a_tangent(self, rng):
        n = directions(rng, 50, lower=True)
        tangent = rng.normal(size=(50, 3)) * 3
        s, t = g.frame(n, tangent)
        np.testing.assert_allclose(g.dot(s, n), 0, atol=1e-14)
        np.testing.assert_allclose(np.cross(s, t), n, atol=1e-14)
        # s points along the tangent's part in the tangent plane
        along = tangent - g.dot(tangent, n)[:, None] * n
        np.testing.assert_allclose(s, along / np.linalg.norm(along, axis=1, keepdims=True), rtol=1e-12)

    def test_tangent_along_the_normal_falls_back(self):
        n = np.array([[0, 0, 1.0], [0, 1.0, 0]])
        s, t = g.frame(n, [[0, 0, 2.0], [1e-13, 1.0, 0]])      # |projection| <= 1e-12 |tangent|
        s0, t0 = g.frame(n)
        assert bits(s) == bits(s0) and bits(t) == bits(t0)

    def test_ndim(self, rng):
        n = directions(rng, 12, lower=True).reshape(3, 4, 3)
        s, t = g.frame(n)
        assert s.shape == t.shape == (3, 4, 3)
        s2, t2 = g.frame(n, np.array([1.0, 0.3, 0.2]))
        np.testing.assert_allclose(g.dot(s2, t2), 0, atol=1e-14)
        assert s2.shape == (3, 4, 3)

    def test_nan(self):
        assert np.isnan(g.frame([np.nan, 0, 1.0])[0]).any()

    def test_round_trip(self, rng):
        n = directions(rng, 20, lower=True)
        v = rng.normal(size=(20, 3))
        s, t = g.frame(n)
        np.testing.assert_allclose(g.from_local(g.to_local(v, s, t, n), s, t, n), v, atol=1e-12)
        np.testing.assert_allclose(g.to_local(n, s, t, n), np.tile([0, 0, 1.0], (20, 1)), atol=1e-12)


class TestToLocal:
    def test_value(self):
        n = np.array([[0.0, 0.0, 1.0]])
        s, t = g.frame(n, [[1.0, 1.0, 0.0]])
        r = np.sqrt(0.5)
        np.testing.assert_allclose(g.to_local([[1.0, 0, 0]], s, t, n), [[r, -r, 0]], atol=1e-15)

    def test_one_direction_for_all_rows(self, rng):
        # a (3,) vector or one broadcast along the rows: the same numbers as a full array
        n = directions(rng, 30, lower=True)
        s, t = g.frame(n)
        w = np.array([0.36, -0.48, 0.8])
        full = g.to_local(w * np.ones((30, 1)), s, t, n)
        np.testing.assert_allclose(g.to_local(w, s, t, n), full, rtol=1e-14, atol=1e-16)
        np.testing.assert_allclose(g.to_local(np.broadcast_to(w, (30, 3)), s, t, n), full,
                                   rtol=1e-14, atol=1e-16)

    def test_ndim(self, rng):
        n = directions(rng, 12, lower=True).reshape(4, 3, 3)
        s, t = g.frame(n)
        v = rng.normal(size=(4, 3, 3))
        local = g.to_local(v, s, t, n)
        assert local.shape == (4, 3, 3)
        np.testing.assert_allclose(np.linalg.norm(local, axis=-1), np.linalg.norm(v, axis=-1))

    def test_nan(self, rng):
        n = directions(rng, 2)
        s, t = g.frame(n)
        assert np.isnan(g.to_local([[np.nan, 0, 1.0], [0, 0, 1.0]], s, t, n)[0]).all()


class TestHalfDiff:
    def test_known(self):
        # mirror pair in the plane phi = 0: h = n, d = wi
        wi = g.spherical_to_cartesian(0.5, 0.0)
        th, ph, td, pd = g.to_half_diff(wi, g.reflect(wi))
        assert th == pytest.approx(0, abs=1e-15)
        assert td == pytest.approx(0.5)
        # wi = h: θd = 0 and θh the angle of h
        h = g.spherical_to_cartesian(0.7, 1.2)
        th, ph, td, _ = g.to_half_diff(h, h)
        assert (th, ph, td) == pytest.approx((0.7, 1.2, 0.0), abs=1e-15)

    def test_round_trip(self, rng):
        wi = directions(rng, 1000)
        wo = directions(rng, 1000)
        back_i, back_o = g.from_half_diff(*g.to_half_diff(wi, wo))
        np.testing.assert_allclose(back_i, wi, atol=1e-12)
        np.testing.assert_allclose(back_o, wo, atol=1e-12)

    def test_round_trip_from_angles(self, rng):
        th = rng.uniform(0, np.pi / 2, (2, 3))
        ph = rng.uniform(-np.pi, np.pi, (2, 3))
        td = rng.uniform(0, np.pi / 2, (2, 3))
        pd = rng.uniform(-np.pi, np.pi, (2, 3))
        back = g.to_half_diff(*g.from_half_diff(th, ph, td, pd))
        for a, b in zip(back, (th, ph, td, pd)):
            np.testing.assert_allclose(a, b, atol=1e-11)

    def test_difference_angle_is_angle_to_half(self, rng):
        wi, wo = directions(rng, 50), directions(rng, 50)
        _, _, td, _ = g.to_half_diff(wi, wo)
        np.testing.assert_allclose(np.cos(td), g.dot(wi, g.half_vector(wi, wo)), atol=1e-12)

    def test_no_half_vector_and_nan(self):
        # wi = -wo: h is the normal (φh = 0), d = wi
        th, ph, td, pd = g.to_half_diff([1.0, 0, 0], [-1.0, 0, 0])
        assert (th, ph, td, pd) == pytest.approx((0, 0, np.pi / 2, 0), abs=1e-15)
        assert np.isnan(g.to_half_diff([np.nan, 0, 1.0], [0, 0, 1.0])[2])

    def test_float32(self, rng):
        wi, wo = directions(rng, 10).astype(np.float32), directions(rng, 10).astype(np.float32)
        assert all(a.dtype == np.float32 for a in g.to_half_diff(wi, wo))

    def test_bin_centres_are_the_inverse_at_the_grid(self):
        # the fast per-axis construction of the MERL grid agrees with the general inverse
        dims = (6, 5, 8)
        theta_h, theta_d, phi_d = centre_angles(dims)
        wi, wo = g.from_half_diff(theta_h, 0.0, theta_d, phi_d)
        fast_i, fast_o = bin_centres(dims)
        np.testing.assert_allclose(fast_i, wi, atol=1e-15)
        np.testing.assert_allclose(fast_o, wo, atol=1e-15)

    def test_round_trip_with_a_half_vector_whose_tangent_part_underflows(self):
        # hypothesis found it: h_y ~ 1e-277, so |h_xy|² is 0 and the rotation takes h as the
        # pole, while atan2(h_y, h_x) gave φh = π/2 and the way back turned wi by 90°
        wi = g.spherical_to_cartesian(1.0, np.pi)
        wo = g.spherical_to_cartesian(1.0, 3.851812357581089e-277)
        theta_h, phi_h, _, _ = g.to_half_diff(wi, wo)
        assert theta_h == 0.0 and phi_h == 0.0
        back_i, back_o = g.from_half_diff(*g.to_half_diff(wi, wo))
        np.testing.assert_allclose(back_i, wi, atol=1e-12)
        np.testing.assert_allclose(back_o, wo, atol=1e-12)

    @settings(max_examples=200, deadline=None)
    @given(st.floats(0, np.pi / 2), st.floats(-np.pi, np.pi), st.floats(0, np.pi / 2), st.floats(-np.pi, np.pi))
    def test_round_trip_property(self, ti, pi_, to, po):
        wi = g.spherical_to_cartesian(ti, pi_)
        wo = g.spherical_to_cartesian(to, po)
        if np.linalg.norm(wi + wo) < 1e-6:
            return  # no half vector
        back_i, back_o = g.from_half_diff(*g.to_half_diff(wi, wo))
        np.testing.assert_allclose(back_i, wi, atol=1e-12)
        np.testing.assert_allclose(back_o, wo, atol=1e-12)
