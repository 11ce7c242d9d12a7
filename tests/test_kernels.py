"""The numba kernels (brdfviz/kernels/) against the numpy references they mirror.

float64: equal to rtol 1e-12 for every model and option, on random directions (half below the
horizon), pairs near each lobe's peak, and hard cases (cos θ = 0, -1e-17 and 1e-300; wi = -wo
at grazing; wi = wo = n). float32: finite, and within a per-model bound of float64.
"""

from functools import lru_cache, partial

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import brdfviz
from brdfviz import InputError, make_brdf
from brdfviz.kernels.brdf import PARALLEL_ROWS

GOLD = dict(fresnel="conductor", eta=(0.18, 0.42, 1.37), k=(3.42, 2.35, 1.77))
GLASS = dict(fresnel="dielectric", eta=(1.5, 1.33, 0.7))   # 0.7: total internal reflection
SCHLICK = dict(fresnel="schlick", f0=(0.9, 0.5, 0.04))

# id: (model, parameters, bound on float32's relative error against float64). The bounds follow
# the conditioning: x^n and exp(-x) turn float32's relative rounding ε ≈ 6e-8 into n ε and x ε;
# the dielectric Fresnel term near its critical angle into ~sqrt(ε). None: x^1e6 (error ~0.1),
# where float32 can only be checked for finite results.
CASES = {
    "lambert": ("lambert", dict(reflectance=(0.8, 0.5, 0.2)), 1e-6),
    "phong": ("phong", dict(kd=(0.3, 0.2, 0.1), ks=(0.5, 0.4, 0.3), p=20), 2e-5),
    "phong-p0": ("phong", dict(p=0), 1e-6),
    "phong-p1e6": ("phong", dict(p=1e6), None),
    "blinn-phong": ("blinn-phong", dict(kd=(0.3, 0.2, 0.1), ks=0.5, s=40), 3e-5),
    "blinn-phong-s0": ("blinn-phong", dict(s=0), 1e-6),
    "blinn-phong-s1e6": ("blinn-phong", dict(s=1e6), None),
    "phong-normalized": ("phong-normalized", dict(reflectance=0.2, specular=(0.7, 0.5, 0.3),
                                                  n=20), 2e-5),
    "phong-normalized-n0": ("phong-normalized", dict(n=0), 1e-6),
    "phong-normalized-n1e6": ("phong-normalized", dict(n=1e6), None),
    "blinn-approximate": ("blinn-phong-normalized", dict(reflectance=0.2, specular=0.6, n=50,
                                                         normalization="approximate"),
                          3e-5),
    "blinn-exact": ("blinn-phong-normalized", dict(n=50, normalization="exact"), 3e-5),
    "blinn-exact-n0": ("blinn-phong-normalized", dict(n=0, normalization="exact"), 1e-6),
    "blinn-exact-n1e6": ("blinn-phong-normalized", dict(n=1e6, normalization="exact"), None),
    "ggx": ("cook-torrance", dict(alpha=0.3), 1e-5),
    "ggx-schlick-diffuse": ("cook-torrance", dict(alpha=0.2, reflectance=0.3, **SCHLICK), 1e-5),
    "ggx-dielectric": ("cook-torrance", dict(alpha=0.2, **GLASS), 1e-3),
    "ggx-conductor": ("cook-torrance", dict(alpha_x=0.4, alpha_y=0.1, **GOLD), 1e-5),
    "ggx-aniso-schlick": ("cook-torrance", dict(alpha_x=0.05, alpha_y=0.5, **SCHLICK), 1e-5),
    "ggx-alpha1e-5": ("cook-torrance", dict(alpha=1e-5, **SCHLICK), 1e-5),
    "beckmann": ("cook-torrance", dict(distribution="beckmann", alpha=0.3), 1e-4),
    "beckmann-schlick-diffuse": ("cook-torrance", dict(distribution="beckmann", alpha=0.2,
                                                       reflectance=0.3, **SCHLICK), 1e-4),
    "beckmann-dielectric": ("cook-torrance", dict(distribution="beckmann", alpha=0.4, **GLASS),
                            1e-3),
    "beckmann-aniso-conductor": ("cook-torrance", dict(distribution="beckmann", alpha_x=0.5,
                                                       alpha_y=0.08, **GOLD), 1e-4),
    "beckmann-alpha1e-5": ("cook-torrance", dict(distribution="beckmann", alpha=1e-5), 1e-4),
    "oren-nayar": ("oren-nayar", dict(reflectance=(0.8, 0.5, 0.2), sigma=20), 1e-6),
    "oren-nayar-0": ("oren-nayar", dict(sigma=0), 1e-6),
    "oren-nayar-90": ("oren-nayar", dict(sigma=90), 1e-6),
    "ward": ("ward", dict(reflectance=0.3, specular=0.4, alpha=0.2), 1e-5),
    "ward-aniso": ("ward", dict(reflectance=0.1, specular=0.6, alpha_x=0.3, alpha_y=0.05), 1e-5),
    "ward-alpha1e-5": ("ward", dict(specular=0.5, alpha=1e-5), 1e-4),
    "principled": ("principled", dict(), 1e-5),
    "principled-all": ("principled", dict(metallic=0.4, subsurface=0.7, roughness=0.3,
                                          specular_tint=0.6, anisotropic=0.8, sheen=1.0,
                                          sheen_tint=0.3, clearcoat=0.5, clearcoat_gloss=0.2,
                                          base_color=(0.9, 0.2, 0.05)), 1e-5),
    "principled-smooth": ("principled", dict(roughness=0.0, specular=1.0, clearcoat=1.0,
                                             metallic=1.0), 1e-4),
}


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def hard_directions(g):
    """Directions at and around the horizon; g is the tiny cos θ (1e-300, or 1e-30 in float32)."""
    d = [(0, 0, 1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (1, 0, g), (-1, 0, g), (0, -1, g),
         (1, 0, -1e-17), (-1, 0, -1e-17), (0.6, 0, 0.8), (-0.6, 0, 0.8), (0.36, -0.48, 0.8),
         (0, 0.6, -0.8), (0, 0, -1)]
    return np.array(d, dtype=np.float64)


def direction_pairs(g=1e-300, n=600, seed=0, hard=True):
    """Hard cases (every pair of hard_directions), random pairs over the whole sphere, and pairs
    within 1e-6 to 0.1 rad of the mirror direction (where sharp lobes are non-zero)."""
    rng = np.random.default_rng(seed)
    h = hard_directions(g)
    wi, wo = ([np.repeat(h, len(h), axis=0)], [np.tile(h, (len(h), 1))]) if hard else ([], [])
    wi.append(unit(rng.normal(size=(n, 3))))
    wo.append(unit(rng.normal(size=(n, 3))))
    w = unit(rng.normal(size=(n, 3)) * [1, 1, 0.3] + [0, 0, 0.5])
    w[:, 2] = np.abs(w[:, 2])
    mirror = w * [-1, -1, 1]
    wi.append(w)
    wo.append(unit(mirror + rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-6, -1, (n, 1))))
    return np.concatenate(wi), np.concatenate(wo)


def model_of(case):
    name, params, _ = CASES[case]
    return make_brdf(name, **params)


def kernels_of(model):
    """f and f_cos of ``model`` with the numba kernel, named (the default, "auto", picks it too
    in this process, which has imported numba); ``backend="numpy"`` still selects the
    reference."""
    return (partial(model.f, backend="numba"), partial(model.f_cos, backend="numba"))


def relative_error(x, ref):
    """Max |x - ref| / |ref| over the outputs at least 1e-30 of the largest (below, float32
    underflow, not rounding, decides the error)."""
    big = np.abs(ref) >= 1e-30 * np.abs(ref).max()
    return float(np.max(np.abs(x - ref)[big] / np.abs(ref[big]))) if big.any() else 0.0


@pytest.mark.parametrize("case", CASES)
def test_float64_equals_numpy(case):
    model = model_of(case)
    wi, wo = direction_pairs()
    for f in kernels_of(model):
        got, want = f(wi, wo), f(wi, wo, backend="numpy")
        assert got.dtype == np.float64 and got.shape == want.shape
        assert np.isfinite(got).all()
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=np.finfo(np.float64).tiny)
        assert np.array_equal(got == 0, want == 0)


@pytest.mark.parametrize("case", CASES)
def test_float32(case):
    """float32 in, float32 out, finite. Away from the hard cases (where float32's own clamps,
    e.g. max(cos θi cos θo, tiny), decide the value) within the case's bound of float64 on the
    same rounded directions."""
    model, bound = model_of(case), CASES[case][2]
    wi, wo = (w.astype(np.float32) for w in direction_pairs(g=1e-30))
    ri, ro = (w.astype(np.float32) for w in direction_pairs(hard=False, seed=2))
    for f in kernels_of(model):
        got = f(wi, wo)
        assert got.dtype == np.float32 and np.isfinite(got).all()
        if bound is not None:
            want = f(ri.astype(np.float64), ro.astype(np.float64), backend="numpy")
            assert relative_error(f(ri, ro).astype(np.float64), want) <= bound


@pytest.mark.parametrize("case", ["lambert", "ggx-dielectric",
                                  "phong-normalized-n0", "oren-nayar-0"])
def test_float32_arithmetic_is_float32(case):
    """Where numpy's float32 pipeline stays in float32 and uses only correctly rounded
    operations, the kernel gives the same bits: it computes in float32 and in the same order
    (a float64 computation rounded at the end would differ in many places)."""
    model = model_of(case)
    wi, wo = (w.astype(np.float32) for w in direction_pairs(g=1e-30))
    for f in kernels_of(model):
        assert np.array_equal(f(wi, wo), f(wi, wo, backend="numpy"))


def ggx_schlick_float32(model, wi, wo, cosine):
    """GGX with Schlick's term in float32 as kernels.brdf.ggx_schlick_row_float32 reformulates
    it (D G1 G1 / 4 = |s|^4 / (π αx αy q² gi go) of the scaled sum s), written in numpy."""
    f32 = np.float32
    ax, ay = (f32(a) for a in model.alphas)
    f0 = model._color("f0", np.dtype(f32))
    f0 = np.ones_like(f0) if model._params["fresnel"] == "none" else f0   # F = 1 + 0 (1 - c)^5
    diffuse = model._color_over_pi("reflectance", np.dtype(f32))
    up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    normal = np.array([0, 0, 1], f32)
    i, o = np.where(up[:, None], wi, normal), np.where(up[:, None], wo, normal)
    s = i + o
    m = np.maximum(np.maximum(np.abs(s[:, 0]), np.abs(s[:, 1])), s[:, 2])
    k = np.where(m < f32(2.0 ** -64), f32(2.0 ** 64), f32(1))
    s = s * k[:, None] * (f32(1) / (m * k))[:, None]
    n2 = s[:, 0] * s[:, 0] + s[:, 1] * s[:, 1] + s[:, 2] * s[:, 2]
    q = (s[:, 0] * (f32(1) / ax)) ** 2 + (s[:, 1] * (f32(1) / ay)) ** 2 + s[:, 2] * s[:, 2]
    g = [w[:, 2] + np.sqrt(w[:, 2] * w[:, 2] + ((ax * w[:, 0]) ** 2 + (ay * w[:, 1]) ** 2))
         for w in (i, o)]
    spec = n2 * n2 / (f32(np.pi) * ax * ay * q * q * g[0] * g[1])
    cos_d = np.clip((i[:, 0] * s[:, 0] + i[:, 1] * s[:, 1] + i[:, 2] * s[:, 2]) / np.sqrt(n2),
                    f32(0), f32(1))
    m = f32(1) - cos_d
    fresnel = f0 + (f32(1) - f0) * (m * m * (m * m) * m)[:, None]
    weight = np.where(up, np.maximum(wi[:, 2], f32(0)) if cosine else f32(1), f32(0))
    return (fresnel * spec[:, None] + diffuse) * weight[:, None]


@pytest.mark.parametrize("case", ["ggx", "ggx-schlick-diffuse", "ggx-aniso-schlick",
                                  "ggx-alpha1e-5"])
def test_float32_ggx_schlick_reformulated(case):
    """float32 GGX with Schlick's term runs a reformulation with fewer divisions and square
    roots (issue #13): the kernel gives the bits of that formula computed in numpy's float32
    (so it computes in float32, in that order), and both stay within the case's bound of the
    float64 reference, which runs the paper's form."""
    model, bound = model_of(case), CASES[case][2]
    # g = 1e-40 is subnormal in float32: wi = (1, 0, g), wo = (-1, 0, g) sum to a subnormal s
    pairs = [direction_pairs(g=g, seed=3) for g in (1e-30, 1e-40)]
    wi, wo = (np.concatenate(w).astype(np.float32) for w in zip(*pairs))
    for cosine, f in zip((False, True), kernels_of(model)):
        with np.errstate(all="ignore"):
            want = ggx_schlick_float32(model, wi, wo, cosine)
        got = f(wi, wo)
        assert got.dtype == np.float32 and np.isfinite(got).all()
        assert np.array_equal(got, want)
    ri, ro = (w.astype(np.float32) for w in direction_pairs(hard=False, seed=2))
    ref = model.f(ri.astype(np.float64), ro.astype(np.float64), backend="numpy")
    assert relative_error(model.f(ri, ro, backend="numba").astype(np.float64), ref) <= bound


@pytest.mark.parametrize("case", ["lambert", "ggx-schlick-diffuse", "ward-aniso"])
def test_parallel_path(case):
    """Enough rows for the parallel launch: the same numbers as a launch on the calling thread,
    row by row, and an InputError for one NaN among them. (A few models only: a launch on
    several threads is the same compiled kernel as one on the calling thread.)"""
    model = model_of(case)
    wi, wo = direction_pairs()
    reps = -(-PARALLEL_ROWS // len(wi)) + 1
    big_wi, big_wo = np.tile(wi, (reps, 1)), np.tile(wo, (reps, 1))
    for f in kernels_of(model):
        assert np.array_equal(f(big_wi, big_wo), np.tile(f(wi, wo), (reps, 1)))
    # the kernel itself, on numba's thread count
    from brdfviz.kernels import brdf as kb
    _, (m, choice, form, colours, scalars) = model._kernel(np.dtype(np.float64))
    out = np.empty((len(big_wi), model.channels))
    kernel = kb.kernel_of(m, True, choice, form)
    assert kernel(big_wi, big_wo, False, out, colours, scalars) == 0
    assert np.array_equal(out, model.f(big_wi, big_wo, backend="numba"))
    big_wo[PARALLEL_ROWS + 1, 1] = np.nan
    assert kernel(big_wi, big_wo, False, out, colours, scalars) == 1
    with pytest.raises(InputError):
        model.f(big_wi, big_wo, backend="numba")


FIVE = np.linspace(0.2, 0.8, 5)   # five channels (e.g. wavelengths)
SPECTRAL = [
    ("lambert", dict(reflectance=FIVE)),
    ("phong", dict(kd=FIVE / 2, ks=FIVE, p=20)),
    ("blinn-phong", dict(kd=FIVE / 2, ks=FIVE, s=40)),
    ("phong-normalized", dict(reflectance=FIVE / 2, specular=FIVE / 2, n=20)),
    ("blinn-phong-normalized", dict(reflectance=FIVE / 2, specular=FIVE / 2, n=20)),
    ("cook-torrance", dict(alpha=0.2, fresnel="schlick", f0=FIVE, reflectance=FIVE / 4)),
    ("cook-torrance", dict(alpha=0.2, fresnel="dielectric", eta=1 + FIVE)),
    ("cook-torrance", dict(distribution="beckmann", alpha_x=0.2, alpha_y=0.4, fresnel="conductor",
                           eta=FIVE, k=4 * FIVE)),
    ("oren-nayar", dict(reflectance=FIVE, sigma=30)),
    ("ward", dict(reflectance=FIVE / 2, specular=FIVE / 2, alpha_x=0.2, alpha_y=0.1)),
]


@pytest.mark.parametrize("name, params", SPECTRAL, ids=[s[0] for s in SPECTRAL])
def test_spectral_channels(name, params):
    """Other channel counts than 3 run the three-channel kernel three channels at a time
    (kernels.brdf.in_threes): equal to the numpy reference, and each channel bit-equal to the
    same colour evaluated among three channels."""
    model = make_brdf(name, **params)
    assert model.channels == 5
    wi, wo = direction_pairs(n=200)
    for f in kernels_of(model):
        np.testing.assert_allclose(f(wi, wo), f(wi, wo, backend="numpy"), rtol=1e-12,
                                   atol=np.finfo(np.float64).tiny)
    # channels 2 to 4, across both groups (the second padded), against an RGB model of theirs
    rgb = make_brdf(name, **{k: v[2:] if np.ndim(v) else v for k, v in params.items()})
    for f, g in zip(kernels_of(model), kernels_of(rgb)):
        assert np.array_equal(f(wi, wo)[..., 2:], g(wi, wo))


@pytest.mark.parametrize("channels", [2, 4, 7])
def test_any_channel_count(channels):
    """Two, four and seven channels (a single value is broadcast to three) through in_threes, float64 and float32, on the
    calling thread and on numba's threads: the numpy reference's values, and a NaN is counted
    once however many groups of three there are."""
    from brdfviz.kernels import brdf as kb
    colour = np.linspace(0.1, 0.7, channels)
    model = make_brdf("cook-torrance", alpha=0.3, fresnel="schlick", f0=colour,
                      reflectance=colour / 3)
    assert model.channels == channels
    wi, wo = direction_pairs()
    np.testing.assert_allclose(model.f(wi, wo, backend="numba"),
                               model.f(wi, wo, backend="numpy"), rtol=1e-12,
                               atol=np.finfo(np.float64).tiny)
    for dtype in (np.float64, np.float32):       # channel j: the grey model of colour j, bits
        a, b = wi.astype(dtype), wo.astype(dtype)
        got = model.f_cos(a, b, backend="numba")
        for j, x in enumerate(colour):
            grey = make_brdf("cook-torrance", alpha=0.3, fresnel="schlick", f0=(x,) * 3,
                             reflectance=(x / 3,) * 3)
            assert np.array_equal(got[:, j], grey.f_cos(a, b, backend="numba")[:, 0])
    reps = -(-PARALLEL_ROWS // len(wi)) + 1
    big_wi, big_wo = np.tile(wi, (reps, 1)), np.tile(wo, (reps, 1))
    assert np.array_equal(model.f(big_wi, big_wo, backend="numba"),
                          np.tile(model.f(wi, wo, backend="numba"), (reps, 1)))
    kernel, (m, choice, form, colours, scalars) = model._kernel(np.dtype(np.float64))
    big_wo[5, 0] = np.nan
    out = np.empty((len(big_wi), channels))
    assert kernel(big_wi, big_wo, False, out, m, choice, form, colours, scalars) == 1
    assert kb.kernel_of(m, False, choice, form)(big_wi, big_wo, False, out, colours,
                                                scalars) == 1
    # the groups of three are the C-contiguous arrays of an RGB call: no signature of their own
    # (the kernel's arguments: lo, hi, wi, wo, cosine, out, colours, ...)
    variant = kb.KERNELS[(m, choice, form, False)]
    assert {sig[6].layout for sig in variant.signatures} == {"C"}


def test_the_kernel_refuses_other_channel_counts():
    """The compiled kernel writes three channels per row: called directly with another out
    or colour shape it raises instead of writing past its rows."""
    from brdfviz.kernels import brdf as kb
    wi, wo = direction_pairs(n=10)
    colours = np.full((1, 3), 0.2)
    kernel = kb.kernel_of(kb.LAMBERT)
    with pytest.raises(ValueError, match="3 channels"):
        kernel(wi, wo, False, np.empty((len(wi), 5)), colours, (0.0, 0.0))
    with pytest.raises(ValueError, match="3 channels"):
        kernel(wi, wo, False, np.empty((len(wi), 3)), np.full((1, 2), 0.2), (0.0, 0.0))


COS = st.one_of(st.floats(-1, 1), st.sampled_from([0.0, -0.0, 5e-324, 1e-300, -1e-17, 1.0, -1.0]))
PAIRS = st.lists(st.tuples(COS, st.floats(0, 2 * np.pi), COS, st.floats(0, 2 * np.pi)),
                 min_size=1, max_size=12)


@settings(max_examples=100, deadline=None, database=None, derandomize=True)
@given(pairs=PAIRS, case=st.sampled_from(["phong", "blinn-exact", "ggx-conductor",
                                          "beckmann-aniso-conductor", "oren-nayar", "ward-aniso"]))
def test_float64_equals_numpy_anywhere(pairs, case):
    """Directions (cos θ, φ) from hypothesis, subnormal and signed-zero cosines included."""
    c = np.array(pairs)
    def direction(cos, phi):
        sin = np.sqrt(1 - cos * cos)
        return np.stack([sin * np.cos(phi), sin * np.sin(phi), cos], axis=-1)
    wi, wo = direction(c[:, 0], c[:, 1]), direction(c[:, 2], c[:, 3])
    model = model_of(case)
    for f in kernels_of(model):
        got = f(wi, wo)
        assert np.isfinite(got).all()
        np.testing.assert_allclose(got, f(wi, wo, backend="numpy"), rtol=1e-12,
                                   atol=np.finfo(np.float64).tiny)


def test_sum():
    model = make_brdf("sum", components=[
        {"model": "lambert", "reflectance": 0.2},
        {"model": "cook-torrance", "alpha": 0.2, **SCHLICK},
        {"model": "phong", "kd": 0.0, "ks": 0.1, "p": 30},
    ])
    wi, wo = direction_pairs()
    for f in kernels_of(model):
        np.testing.assert_allclose(f(wi, wo), f(wi, wo, backend="numpy"), rtol=1e-12,
                                   atol=np.finfo(np.float64).tiny)


@pytest.mark.parametrize("shape_i, shape_o", [((6, 3), (6, 3)), ((2, 3, 3), (2, 3, 3)),
                                              ((3,), (3,)), ((3,), (2, 3, 3)), ((6, 3), (3,))])
@pytest.mark.parametrize("case", ["ggx-schlick-diffuse", "phong", "ward-aniso"])
def test_broadcasting(case, shape_i, shape_o):
    model = model_of(case)
    rng = np.random.default_rng(1)
    wi, wo = unit(rng.normal(size=shape_i)), unit(rng.normal(size=shape_o))
    wi[..., 2], wo[..., 2] = np.abs(wi[..., 2]), np.abs(wo[..., 2])
    shape = np.broadcast_shapes(shape_i, shape_o)[:-1] + (3,)
    for f in kernels_of(model):
        got, want = f(wi, wo), f(wi, wo, backend="numpy")
        assert got.shape == want.shape == shape
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=np.finfo(np.float64).tiny)


@pytest.mark.parametrize("case", ["lambert", "phong", "blinn-phong", "phong-normalized",
                                  "blinn-exact", "ggx-conductor", "beckmann", "oren-nayar", "ward"])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_non_finite_input_raises(case, dtype):
    """A NaN or an infinity anywhere in wi or wo is an InputError, also in a row below the
    horizon (whose result is 0 whatever it holds)."""
    model = model_of(case)
    wi, wo = (w.astype(dtype) for w in direction_pairs(n=50))
    assert np.isfinite(model.f(wi, wo, backend="numba")).all()
    below = np.flatnonzero(wi[:, 2] < 0)[0]
    for bad in (np.nan, np.inf, -np.inf):
        for w in ("wi", "wo"):
            for row, col in ((0, 0), (below, 1), (len(wi) - 1, 2)):
                args = {"wi": wi.copy(), "wo": wo.copy()}
                args[w][row, col] = bad
                with pytest.raises(InputError):
                    model.f(args["wi"], args["wo"], backend="numba")


def test_input_error_is_a_brdfviz_error():
    with pytest.raises(brdfviz.BrdfvizError):
        make_brdf("lambert").f([np.nan, 0, 1], [0, 0, 1])


def test_half_vector_twin_is_geometry_half_vector():
    # the kernels' scalar helper and geometry.half_vector are the same arithmetic, bit for bit,
    # also for pairs whose sum points below the horizon and for wi = -wo (the normal)
    from brdfviz.geometry import half_vector
    from brdfviz.kernels.brdf import half_vector as twin
    wi, wo = direction_pairs(n=200)
    wi = np.concatenate([wi, [[1.0, 1e-200, 0.0], [0.6, 0, 0.8]]])
    wo = np.concatenate([wo, [[-1.0, 0.0, 1e-200], [-0.6, 0, -0.8]]])
    want = half_vector(wi, wo)
    got = np.array([twin(*a, *b, np.float64) for a, b in zip(wi, wo)])
    assert got.tobytes() == want.tobytes()
    assert np.array_equal(want[-1], [0, 0, 1])
    np.testing.assert_allclose(want[-2], [0, np.sqrt(0.5), np.sqrt(0.5)], rtol=1e-15)


# -- backend="auto" ----------------------------------------------------------------------------

_AUTO = r"""
import json, sys
import numpy as np
from brdfviz import make_brdf
from brdfviz.brdf import base
m = make_brdf("cook-torrance", alpha=0.3, fresnel="schlick", f0=0.9)
wi, wo = np.array([0.0, 0.6, 0.8]), np.array([0.0, -0.6, 0.8])
steps = []
for rows in [1, 1, base.NUMPY_BELOW // 2, base.NUMPY_BELOW // 2, 1, 1]:
    f = m.f(np.tile(wi, (rows, 1)), np.tile(wo, (rows, 1)))
    steps.append([f[0].tolist(), "numba" in sys.modules])
print(json.dumps({"steps": steps, "numpy": m.f(wi, wo, backend="numpy").tolist()}))
"""


def test_auto_takes_numpy_until_the_budget_then_numba():
    """In a fresh process "auto" leaves numba unimported for small calls, moves to the kernel
    once the rows given to numpy would reach NUMPY_BELOW, and stays there; every call's value
    is the reference's to 1e-12."""
    out = json.loads(subprocess.run([sys.executable, "-c", _AUTO], capture_output=True,
                                    text=True, check=True).stdout)
    loaded = [s[1] for s in out["steps"]]
    assert loaded == [False, False, False, True, True, True]
    for value, _ in out["steps"]:
        np.testing.assert_allclose(value, out["numpy"], rtol=1e-12)
    assert out["steps"][0][0] == out["numpy"]          # the numpy path is the reference


def test_auto_takes_numba_once_it_is_imported():
    """This process has imported numba (the kernels above): "auto" is the kernel bit for bit,
    at one row as at many; an unknown backend is refused."""
    model = model_of("ggx-schlick-diffuse")
    wi, wo = direction_pairs(n=64)
    for f in ("f", "f_cos"):
        auto, numba = getattr(model, f)(wi, wo), getattr(model, f)(wi, wo, backend="numba")
        assert np.array_equal(auto, numba)
        assert np.array_equal(getattr(model, f)(wi[:1], wo[:1]), numba[:1])
    with pytest.raises(brdfviz.ParameterError, match="backend"):
        model.f(wi, wo, backend="gpu")


_SPHERE = r"""
import sys
import numpy as np
from brdfviz.scene import default_scene_path
from brdfviz.scene_file import load_scene
from brdfviz.sphere import render_sphere
np.save(sys.argv[1], render_sphere(load_scene(default_scene_path())))
print("numba" in sys.modules)
"""


def test_default_sphere_renders_without_numba_and_as_the_kernels_do(tmp_path):
    """The default scene (256², "auto") is rendered by the numpy references in a fresh process,
    and the image is the kernels' bit for bit."""
    from brdfviz.scene import default_scene_path
    from brdfviz.scene_file import load_scene
    from brdfviz.sphere import render_sphere
    path = tmp_path / "image.npy"
    out = subprocess.run([sys.executable, "-c", _SPHERE, str(path)], capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == "False"
    image = np.load(path)
    assert image.shape == (256, 256, 3) and image.max() > 0.1
    np.testing.assert_array_equal(image, render_sphere(load_scene(default_scene_path()),
                                                       backend="numba"))


def test_one_variant_for_every_launch():
    """One compiled kernel serves both launches of a model (the calling thread alone, or bands
    on several), and a call on the calling thread leaves numba's thread count and chunk size
    as they were."""
    import numba
    from brdfviz.kernels import brdf as kb
    model = model_of("ggx-schlick-diffuse")
    _, (m, choice, form, colours, scalars) = model._kernel(np.dtype(np.float64))
    assert all(len(key) == 4 for key in kb.KERNELS)   # (model, choice, form, fast): C is 3
    wi, wo = direction_pairs()
    threads, chunk = numba.get_num_threads(), numba.get_parallel_chunksize()
    out = np.empty((len(wi), 3))
    assert kb.evaluate(wi, wo, False, out, m, choice, form, colours, scalars) == 0
    assert (numba.get_num_threads(), numba.get_parallel_chunksize()) == (threads, chunk)
    np.testing.assert_allclose(out, model.f(wi, wo, backend="numpy"), rtol=1e-12, atol=0)


def test_one_compiled_variant_serves_the_phong_family():
    """The Phong family's lobe and form are run-time arguments: the four models (each
    checked against its numpy reference) add one compiled variant per dtype, not four."""
    from brdfviz.kernels import brdf as kb
    wi, wo = direction_pairs()
    for dtype in (np.float64, np.float32):
        before = {k: len(d.signatures) for k, d in kb.KERNELS.items()}
        for name in ("phong", "blinn-phong", "phong-normalized", "blinn-phong-normalized"):
            model = make_brdf(name, n=20) if "normalized" in name else make_brdf(name)
            a, b = wi.astype(dtype), wo.astype(dtype)
            np.testing.assert_allclose(model.f(a, b, backend="numba"),
                                       model.f(a, b, backend="numpy"),
                                       rtol=1e-12 if dtype is np.float64 else 3e-5, atol=0)
        after = {k: len(d.signatures) for k, d in kb.KERNELS.items()}
        assert [k for k in after if k[0] == kb.PHONG] == [(kb.PHONG, 0, 0, False)]
        assert sum(after.values()) - sum(before.values()) <= 1


def test_no_fresnel_term_is_schlick_with_f0_one():
    """Cook-Torrance without a Fresnel term runs the Schlick variant with f0 = 1, whose term
    is exactly 1: bit-equal to a Schlick model built with f0 = 1, and to the numpy reference
    of the model without the term to 1e-12."""
    from brdfviz.kernels import brdf as kb
    none = make_brdf("cook-torrance", alpha_x=0.3, alpha_y=0.1, reflectance=(0.2, 0.3, 0.4))
    one = make_brdf("cook-torrance", alpha_x=0.3, alpha_y=0.1, reflectance=(0.2, 0.3, 0.4),
                    fresnel="schlick", f0=1.0)
    _, (_, _, form, _, _) = none._kernel(np.dtype(np.float64))
    assert form == kb.SCHLICK
    wi, wo = direction_pairs()
    for dtype in (np.float64, np.float32):
        a, b = wi.astype(dtype), wo.astype(dtype)
        assert np.array_equal(none.f(a, b, backend="numba"), one.f(a, b, backend="numba"))
        with np.errstate(all="ignore"):     # float32: the reformulation the kernel runs
            want = (one.f(a, b, backend="numpy") if dtype is np.float64
                    else ggx_schlick_float32(one, a, b, False))
        assert np.array_equal(none.f(a, b, backend="numba"), want)
    np.testing.assert_allclose(none.f(wi, wo, backend="numba"), none.f(wi, wo, backend="numpy"),
                               rtol=1e-12, atol=0)


def test_conductor_fresnel_real_form_agrees_with_the_complex_form():
    """The kernels' conductor term (real arithmetic, no complex numbers) against
    facets.fresnel_conductor's complex form, from grazing (c = 1e-300) to normal incidence, for
    η in [1e-3, 10] and k in [0, 20] (k = 0 included): float64 to 2e-12 (the worst pairs have
    η near 1 and k near 0, where F ~ 1e-9 is a difference of nearly equal numbers in either
    form), 4e-15 for k >= 1; float32 within 1e-6 for k >= 1; finite everywhere."""
    from numba import njit
    from brdfviz.brdf.facets import fresnel_conductor
    from brdfviz.kernels.brdf import fresnel_conductor as twin

    @njit
    def rows(c, eta, k, T):
        out = np.empty(len(c), c.dtype)
        for i in range(len(c)):
            out[i] = twin(c[i], eta[i], k[i], T)
        return out

    rng = np.random.default_rng(3)
    c = np.concatenate([rng.uniform(0, 1, 20000), np.geomspace(1e-300, 1, 500),
                        1 - np.geomspace(1e-17, 0.5, 500), [1.0]])
    eta = np.exp(rng.uniform(np.log(1e-3), np.log(10), len(c)))
    k = np.where(rng.uniform(size=len(c)) < 0.1, 0, rng.uniform(0, 20, len(c)))
    k[:2000] = np.exp(rng.uniform(-10, 0, 2000))
    for dtype, rtol, rtol_k1 in ((np.float64, 2e-12, 4e-15), (np.float32, None, 1e-6)):
        a, b, d = (x.astype(dtype) for x in (c, eta, k))
        got = rows(a, b, d, dtype)
        ref = fresnel_conductor(*(x.astype(np.float64) for x in (a, b, d)))
        assert np.isfinite(got).all()
        rel = np.abs(got - ref) / ref
        if rtol is not None:
            assert rel.max() <= rtol
        assert rel[d >= 1].max() <= rtol_k1


def test_in_bands_covers_every_row_once():
    """kernels.brdf.in_bands: the bands cover range(n) exactly once on one and on several
    threads, their counts add up, and a band's exception reaches the caller."""
    from brdfviz.kernels import brdf as kb
    for n, threads, tasks in ((0, 2, None), (1, 2, None), (10, 1, None), (1001, 2, None),
                              (1001, 3, 7), (5, 4, 100)):
        seen = np.zeros(n, dtype=int)

        def band(lo, hi):
            seen[lo:hi] += 1
            return hi - lo
        assert kb.in_bands(band, n, threads=threads, tasks=tasks) == n
        assert (seen == 1).all()
    assert kb.in_bands(lambda lo, hi: None, 100, threads=2) is None

    def failing(lo, hi):
        if lo > 0:
            raise ValueError("band")
        return 0
    with pytest.raises(ValueError, match="band"):
        kb.in_bands(failing, 100, threads=2)
    calls = []
    kb.in_bands(lambda lo, hi: calls.append((lo, hi)) or 0, kb.PARALLEL_ROWS - 1)
    assert calls == [(0, kb.PARALLEL_ROWS - 1)]      # below parallel_rows: one call, this thread


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="no CPU affinity here")
def test_band_threads_are_bound_to_one_cpu_each():
    """The threads of kernels.brdf.in_bands are each bound to one CPU this process may use,
    distinct CPUs for as many threads as there are CPUs (a forked child's threads too: its
    executor is made again)."""
    import threading
    from brdfviz.kernels import brdf as kb
    allowed = os.sched_getaffinity(0)
    seen = {}
    barrier = threading.Barrier(2, timeout=10)

    def band(lo, hi):
        barrier.wait()              # both threads hold a band at once: two distinct threads
        seen[threading.get_ident()] = os.sched_getaffinity(0)
        return 0
    kb.in_bands(band, 2, threads=2, tasks=2)
    assert len(seen) == 2
    cpus = [next(iter(a)) for a in seen.values()]
    assert all(len(a) == 1 for a in seen.values()) and set(cpus) <= allowed
    assert len(set(cpus)) == min(2, len(allowed))
    assert os.sched_getaffinity(0) == allowed        # the calling thread is left free
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:                                     # the child: bound threads of its own
        try:
            signal.alarm(20)                         # a hung child ends, and the test fails
            seen.clear()
            barrier.reset()
            kb.in_bands(band, 2, threads=2, tasks=2)
            ok = len(seen) == 2 and all(len(a) == 1 for a in seen.values())
            os.write(write, b"1" if ok else b"0")
        finally:
            os._exit(0)
    os.waitpid(pid, 0)
    assert os.read(read, 1) == b"1"


def test_table_and_sampling_drivers_compile_one_signature():
    """Read-only and writeable directions, on the calling thread and over bands on two
    threads, run one compiled signature of the table lookup and of the mixture sampling
    driver, with the same values."""
    from brdfviz.kernels import brdf as kb, sampling as ks, tabulated as kt
    wi, wo = direction_pairs(n=300)
    frozen = [w.copy() for w in (wi, wo)]
    for w in frozen:
        w.flags.writeable = False
    rng = np.random.default_rng(3)
    values, valid = rng.random((2 * 3 * 4, 3)), np.ones(2 * 3 * 4, dtype=bool)
    values.flags.writeable = valid.flags.writeable = False      # as a Tabulated model keeps them
    outs = []
    for a, b in ((wi, wo), frozen):
        out = np.empty((len(a), 3))
        assert kt.lookup_kernel(a, b, True, out, values, valid, 2, 3, 4, True) == 0
        outs.append(out)
    assert np.array_equal(*outs) and outs[0].any()
    kinds, params = np.array([ks.COSINE, ks.GGX_VISIBLE]), np.array([[0.0, 0.0], [0.3, 0.2]])
    probs = np.tile([0.3, 0.7], (len(wi), 1))
    pdfs = []
    for a, b in ((wi, wo), frozen):
        pdf = np.empty(len(a))
        ks.mixture_pdf(a, b, kinds, params, probs, pdf)
        pdfs.append(pdf)
    big = np.tile(wi, (-(-ks.PARALLEL_ROWS // len(wi)) + 1, 1))
    pdf = np.empty(len(big))
    ks.mixture_pdf(big, np.tile(wo, (len(big) // len(wo), 1)), kinds, params,
                   np.tile([0.3, 0.7], (len(big), 1)), pdf)
    assert np.array_equal(pdfs[0], pdfs[1])
    assert np.array_equal(pdf, np.tile(pdfs[0], len(big) // len(wi)))
    assert len([sig for sig in kt._band.signatures if str(sig[2].dtype) == "float64"]) == 1
    assert len(ks._MIXTURE.signatures) == 1


@pytest.mark.parametrize("trilinear", [False, True])
@pytest.mark.parametrize("cosine", [False, True])
def test_table_lookup_of_float32_directions_is_the_float64_lookup_rounded(trilinear, cosine):
    """float32 directions are widened and the float64 lookup rounded to float32 once, bit for
    bit what the loop's own store into a float32 output gave: no float32 signature, with
    values spread over many binades (so the rounding is seen), hard pairs and a NaN row."""
    from brdfviz.kernels import tabulated as kt
    wi, wo = (w.astype(np.float32) for w in direction_pairs(g=1e-30, n=500))   # hard ones too
    wi[7, 1] = np.nan
    rng = np.random.default_rng(5)
    nh, nd, nf = 4, 5, 6
    values = np.exp(rng.uniform(-30, 30, (nh * nd * nf, 3)))
    valid = rng.random(nh * nd * nf) > 0.2
    values.flags.writeable = valid.flags.writeable = False
    out32, out64 = np.empty((len(wi), 3), np.float32), np.empty((len(wi), 3))
    bad = kt.lookup_kernel(wi, wo, cosine, out32, values, valid, nh, nd, nf, trilinear)
    assert bad == kt.lookup_kernel(wi.astype(np.float64), wo.astype(np.float64), cosine, out64,
                                   values, valid, nh, nd, nf, trilinear) == 1
    assert np.array_equal(out32.view(np.uint32), out64.astype(np.float32).view(np.uint32))
    assert (out32 > 0).sum() > 100 and np.isfinite(out32).all()
    assert {str(sig[2].dtype) for sig in kt._band.signatures} == {"float64"}


class TestClampedPow:
    """kernels.brdf.clamped_pow: max(0, min(x, 1))^p without libm's pow (pow01: 2^(p log2 x)
    in double-double where it matters), within POW_ERROR of np.power in float64, exact where
    the docstring says so, rounded once from float64 in float32."""

    @staticmethod
    @lru_cache(maxsize=None)
    def loop():
        """clamped_pow over arrays, compiled once for the class."""
        from numba import njit
        from brdfviz.kernels.brdf import clamped_pow

        @njit
        def run(x, p, T):
            out = np.empty(len(x), x.dtype)
            for i in range(len(x)):
                out[i] = clamped_pow(x[i], p[i], T)
            return out
        return run

    def rows(self, x, p, dtype=np.float64):
        x, p = np.asarray(x, dtype), np.broadcast_to(np.asarray(p, dtype), np.shape(x))
        return self.loop()(x, np.ascontiguousarray(p), np.dtype(dtype).type)

    @staticmethod
    def bases(rng, n=20000):
        """(0, 1]: every binade down to the smallest subnormal, 1 - 1e-16..1, around sqrt(1/2)
        (the edge of log2's reduction, where its error peaks) and uniform."""
        tiny = np.finfo(np.float64).tiny
        return np.concatenate([10.0 ** rng.uniform(-323.5, 0, n),
                               1 - 10.0 ** rng.uniform(-16, 0, n),
                               rng.uniform(0.69, 0.72, n), rng.uniform(0, 1, n),
                               np.nextafter(1.0, 0) ** np.arange(1, 40),
                               [1.0, 5e-324, tiny, np.nextafter(tiny, 0), 0.5, np.sqrt(0.5)]])

    @pytest.mark.parametrize("p", [0, 1e-3, 0.5, 1, 2, 40, 40.5, 1e3, 1e6, "random", "edge"])
    def test_error_against_numpy(self, p):
        """|got - x^p| <= (a + b |p log2 x|) x^p, (a, b) = POW_ERROR, and one unit of 2^-1074
        more where x^p is subnormal (its rounding and np.power's); "edge" spreads |p log2 x|
        over [0, 1100], the whole range of normal and subnormal results."""
        from brdfviz.kernels.brdf import POW_ERROR
        rng = np.random.default_rng(7)
        x = self.bases(rng)
        edge = p == "edge"
        if p == "random":
            p = rng.uniform(0, 1, len(x)) * 10.0 ** rng.uniform(-3, 6, len(x))
        elif p == "edge":
            p = rng.uniform(0, 1100, len(x)) / np.maximum(-np.log2(x), 1e-300)
        p = np.broadcast_to(np.asarray(p, np.float64), x.shape)
        got, want = self.rows(x, p), np.power(x, p)
        a, b = POW_ERROR
        assert np.isfinite(got).all()
        t = np.abs(p * np.log2(x))
        subnormal = want < np.finfo(np.float64).tiny
        bound = (a + b * t) * want + np.where(subnormal, 5e-324, 0)
        assert (np.abs(got - want) <= bound).all()
        if edge:    # the bound is not loose: the worst case uses a third of it at least
            assert np.max(np.abs(got - want)[~subnormal] / bound[~subnormal]) > 0.3

    def test_exact_cases(self):
        """x = 1 gives 1, p = 0 gives 1 for x > 0 and 0 at x = 0, p = 1 gives x bit for bit;
        x <= 0 gives 0 and x >= 1 gives 1 (the clamp)."""
        x = self.bases(np.random.default_rng(8), 2000)
        for p in (0.0, 1e-3, 0.5, 1.0, 40.5, 1e6, 1e300):
            assert self.rows([1.0], p)[0] == 1.0
        assert (self.rows(x, 0.0) == 1.0).all()
        assert np.array_equal(self.rows(x, 1.0), x)
        assert np.array_equal(self.rows([0.0, -0.0, -1e-300, -5.0, 1.0 + 1e-15, 7.0], 0.0),
                              [0, 0, 0, 0, 1, 1])
        assert np.array_equal(self.rows([-1e-300, 3.0], 40.0), [0, 1])

    def test_huge_and_tiny_exponents_are_finite(self):
        x = self.bases(np.random.default_rng(9), 2000)
        for p in (1e-300, 5e-324, 1e20, 1e300, np.finfo(np.float64).max):
            got = self.rows(x, p)
            assert np.isfinite(got).all() and ((got >= 0) & (got <= 1)).all()
        assert (self.rows(np.nextafter(1.0, 0) ** np.arange(1, 40), 1e300) == 0).all()

    def test_float32_is_the_float64_value_rounded_once(self):
        """float32 in and out: the float64 computation rounded once, so within one rounding of
        np.power in float64 (also for subnormal float32 bases)."""
        rng = np.random.default_rng(10)
        x = np.concatenate([np.float32(10.0) ** rng.uniform(-45, 0, 20000).astype(np.float32),
                            rng.uniform(0, 1, 5000).astype(np.float32), [np.float32(1e-45)]])
        for p in (0.5, 2, 40.5, 1e3, 1e6):
            p32 = np.float32(p)
            got = self.rows(x, p32, np.float32)
            want = np.power(x.astype(np.float64), np.float64(p32))
            assert got.dtype == np.float32 and np.isfinite(got).all()
            with np.errstate(under="ignore"):
                ulp = np.spacing(want.astype(np.float32))
            assert (np.abs(got - want) <= ulp).all()
            assert np.mean(got == want.astype(np.float32)) > 0.999

    def test_cached_with_its_intrinsics(self, tmp_path):
        """A cache=True function inlining clamped_pow (its bit casts and fma are numba
        intrinsics) is written to numba's cache and loaded from it by the next process."""
        (tmp_path / "powmod.py").write_text(
            "import numpy as np\nfrom numba import njit\n"
            "from brdfviz.kernels.brdf import clamped_pow\n"
            "@njit(cache=True)\ndef f(x, p):\n    return clamped_pow(x, p, np.float64)\n")
        run = ("import sys; sys.path.insert(0, sys.argv[1]); import powmod; "
               "v = powmod.f(0.3, 40.5); print(v.hex(), sum(powmod.f.stats.cache_hits.values()))")
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
        outs = [subprocess.run([sys.executable, "-c", run, str(tmp_path)], env=env, text=True,
                               capture_output=True, check=True).stdout.split() for _ in range(2)]
        assert [hits for _, hits in outs] == ["0", "1"]
        assert outs[0][0] == outs[1][0] == self.rows([0.3], 40.5)[0].hex()

    def test_nan(self):
        """A NaN base comes out finite (the clamp's max(nan, 0) is 0; the kernels count the
        NaN input and raise): no NaN leaves clamped_pow for a finite exponent."""
        got = self.rows([np.nan, 0.5], 40.0)
        assert np.isfinite(got).all() and got[1] == np.float64(0.5) ** 40
        with pytest.raises(InputError):
            make_brdf("phong", p=40.5).f(np.array([[np.nan, 0, 1.0]]), np.array([[0, 0, 1.0]]),
                                         backend="numba")
