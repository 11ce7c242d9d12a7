"""The tabulated model: lookups (numba held equal to numpy), values at bin centres, error
falling with resolution, empty bins that do not poison their neighbours, resampled scattered
tables, and the model in the commands (eval, check, albedo, sphere) from MERL/CSV/NPZ files."""

import json

import numpy as np
import pytest

from brdfviz import ParameterError, make_brdf
from brdfviz.brdf.tabulated import Tabulated
from brdfviz.gonio import Instrument, measure
from brdfviz.tables.table import Table
from brdfviz.tables import write_table
from conftest import assert_one_line_error, directions, hard_pairs, ok, run

GLOSSY = make_brdf("cook-torrance", alpha=0.3, fresnel="schlick", f0=[0.9, 0.6, 0.3],
                   reflectance=0.1)
LAMBERT = make_brdf("lambert", reflectance=[0.2, 0.5, 0.8])


@pytest.fixture(scope="module")
def merl_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("tab") / "lambert.binary"
    write_table(measure(LAMBERT, seed=0), path)
    return path


@pytest.mark.parametrize("lookup", ["nearest", "trilinear"])
@pytest.mark.parametrize("dims, model", [((9, 7, 16), GLOSSY), ((45, 45, 90), GLOSSY),
                                         ((1, 1, 1), LAMBERT), ((2, 3, 4), GLOSSY)])
def test_numba_equals_numpy(rng, lookup, dims, model):
    m = Tabulated.from_table(measure(model, Instrument(dims=dims), seed=0), lookup=lookup)
    wi, wo = directions(rng, 20000, lower=True), directions(rng, 20000, lower=True)
    hi, ho = hard_pairs()
    wi, wo = np.vstack([wi, hi]), np.vstack([wo, ho])
    for f in ("f", "f_cos"):
        a = getattr(m, f)(wi, wo)
        b = getattr(m, f)(wi, wo, backend="numpy")
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300)
        assert np.isfinite(a).all() and (a >= 0).all()
    below = (wi[:, 2] <= 0) | (wo[:, 2] <= 0)
    assert (m.f(wi, wo)[below] == 0).all()


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_non_finite_directions_are_an_error(backend):
    from brdfviz import InputError
    m = Tabulated.from_table(measure(LAMBERT, Instrument(dims=(4, 4, 8)), seed=0))
    with pytest.raises(InputError, match="NaN or infinite"):
        m.f([[0, 0, 1.0], [np.nan, 0, 1]], [[0, 0, 1.0], [0, 0, 1]], backend=backend)


@pytest.mark.parametrize("lookup", ["nearest", "trilinear"])
@pytest.mark.parametrize("component", range(6))
def test_a_non_finite_component_anywhere_is_an_error_not_a_crash(lookup, component):
    # a NaN that reached the bin index arithmetic would read outside the table (it once did)
    from brdfviz import InputError
    m = Tabulated.from_table(measure(LAMBERT, Instrument(dims=(4, 4, 8)), seed=0), lookup=lookup)
    pairs = np.tile([0.3, 0.1, 0.9, -0.2, 0.1, 0.95], (40_000, 1))   # the parallel kernel too
    pairs[::7, component] = [np.nan, np.inf, -np.inf][component % 3]
    for backend in ("numba", "numpy"):
        with pytest.raises(InputError, match="NaN or infinite"):
            m.f(pairs[:, :3], pairs[:, 3:], backend=backend)


def test_many_channels_and_float32(rng):
    t = measure(make_brdf("lambert", reflectance=[0.1, 0.2, 0.3, 0.4, 0.5]),
                Instrument(dims=(6, 6, 12)), seed=0)
    m = Tabulated.from_table(t)
    assert m.channels == 5
    wi, wo = directions(rng, 100), directions(rng, 100)
    np.testing.assert_allclose(m.f(wi, wo), np.broadcast_to(np.arange(1, 6) / 10 / np.pi, (100, 5)),
                               rtol=1e-13)
    assert m.f(wi.astype(np.float32), wo.astype(np.float32)).dtype == np.float32


@pytest.mark.parametrize("dims", [(45, 45, 90), (90, 90, 180)])
def test_values_at_bin_centres(dims):
    t = measure(GLOSSY, Instrument(dims=dims), seed=0)
    near = Tabulated.from_table(t, lookup="nearest").f(t.wi, t.wo)
    assert np.array_equal(near[t.valid], t.value[t.valid])
    tri = Tabulated.from_table(t, lookup="trilinear").f(t.wi, t.wo)
    np.testing.assert_allclose(tri[t.valid], t.value[t.valid], rtol=1e-9)


def test_trilinear_error_falls_with_resolution(rng):
    wi, wo = directions(rng, 50000), directions(rng, 50000)
    exact = GLOSSY.f(wi, wo)
    errors = {}
    for lookup in ("nearest", "trilinear"):
        errors[lookup] = []
        for dims in [(12, 12, 24), (23, 23, 45), (45, 45, 90), (90, 90, 180)]:
            m = Tabulated.from_table(measure(GLOSSY, Instrument(dims=dims), seed=0), lookup=lookup)
            e = np.sqrt(np.mean((m.f(wi, wo) - exact) ** 2) / np.mean(exact ** 2))
            errors[lookup].append(e)
    tri = errors["trilinear"]
    assert all(a > b for a, b in zip(tri, tri[1:])), tri
    assert tri[-1] < 0.02 and tri[-1] < errors["nearest"][-1] / 5


def test_reciprocity(rng):
    m = Tabulated.from_table(measure(GLOSSY, Instrument(dims=(30, 30, 60)), seed=0))
    wi, wo = directions(rng, 5000), directions(rng, 5000)
    np.testing.assert_allclose(m.f(wi, wo), m.f(wo, wi), rtol=1e-9)


def test_empty_bins_do_not_poison_neighbours(rng):
    t = measure(LAMBERT, Instrument(dims=(20, 20, 40)), seed=0)
    holes = rng.random(len(t)) < 0.3
    valid = t.valid & ~holes
    value = np.where(valid[:, None], t.value, -1.0)   # what a MERL file holds there
    m = Tabulated.from_table(Table(t.wi, t.wo, value, valid, "merl", dims=t.dims))
    wi, wo = directions(rng, 20000), directions(rng, 20000)
    f = m.f(wi, wo)
    got = f[(f > 0).all(axis=1)]
    np.testing.assert_allclose(got, np.broadcast_to(LAMBERT.reflectance / np.pi, got.shape),
                               rtol=1e-13)
    assert len(got) > 0.95 * len(f)
    empty = Table(t.wi, t.wo, t.value, np.zeros(len(t), bool), "merl", dims=t.dims)
    assert (Tabulated.from_table(empty).f(wi, wo) == 0).all()


def test_tables_of_other_patterns_are_resampled(rng):
    for grid, step in (("regular", 10), ("anisotropic", 30)):
        t = measure(LAMBERT, Instrument(grid=grid, step_deg=step), seed=0)
        values, valid = Tabulated.from_table(t, dims=(20, 20, 40)).grid
        assert valid.mean() > 0.5
        np.testing.assert_allclose(values[valid], np.broadcast_to(LAMBERT.reflectance / np.pi,
                                                                  values[valid].shape), rtol=1e-13)
    pairs = Table(directions(rng, 3000), directions(rng, 3000), np.tile(LAMBERT.reflectance / np.pi,
                  (3000, 1)), np.ones(3000, bool), "directions")
    m = Tabulated.from_table(pairs, dims=(20, 20, 40))
    values, valid = m.grid
    np.testing.assert_allclose(values[valid], np.broadcast_to(LAMBERT.reflectance / np.pi,
                                                              values[valid].shape), rtol=1e-13)
    # a glossy lobe from a 3-degree regular grid: interpolated in the angular grid
    g = measure(GLOSSY, Instrument(grid="regular", step_deg=3), seed=0)
    mg = Tabulated.from_table(g, dims=(45, 45, 90))
    assert mg.dims == (45, 45, 90)
    wi, wo = directions(rng, 20000), directions(rng, 20000)
    keep = (wi[:, 2] > 0.2) & (wo[:, 2] > 0.2)
    exact, got = GLOSSY.f(wi, wo)[keep], mg.f(wi, wo)[keep]
    assert np.sqrt(np.mean((got - exact) ** 2) / np.mean(exact ** 2)) < 0.03


def test_model_from_files(tmp_path, merl_path):
    t = measure(GLOSSY, Instrument(dims=(30, 30, 60)), seed=0)
    for suffix in (".npz", ".csv"):
        write_table(t, tmp_path / f"g{suffix}")
        m = make_brdf("tabulated", path=str(tmp_path / f"g{suffix}"), lookup="nearest")
        assert m.dims == (30, 30, 60)
        assert np.array_equal(m.f(t.wi, t.wo)[t.valid], t.value[t.valid])
    m = make_brdf("tabulated", path=merl_path)
    assert m.dims == (90, 90, 180) and m.lookup == "trilinear"
    assert m.replace(lookup="nearest").lookup == "nearest"
    with pytest.raises(ParameterError, match="give path=FILE"):
        make_brdf("tabulated")
    with pytest.raises(ParameterError, match="lookup='cubic' is not one of"):
        make_brdf("tabulated", path=merl_path, lookup="cubic")


def test_tabulated_in_the_commands(merl_path, tmp_path):
    r = ok("eval", "tabulated", "-p", f"path={merl_path}", "--wi", "30,0", "--wo", "50,120",
           "--json")
    out = json.loads(r.stdout)
    assert "tabulated" in r.stdout
    flat = np.array(_numbers(out, "f_r"))
    np.testing.assert_allclose(flat, np.array([0.2, 0.5, 0.8]) / np.pi, rtol=1e-12)
    r = ok("albedo", "tabulated", "-p", f"path={merl_path}", "--theta-i", "0,40,70", "--json")
    alb = np.array(_numbers(json.loads(r.stdout), "albedo"))
    np.testing.assert_allclose(alb, np.tile([0.2, 0.5, 0.8], len(alb) // 3), rtol=0.02)
    ok("check", "tabulated", "-p", f"path={merl_path}")
    png = tmp_path / "s.png"
    ok("sphere", "tabulated", "-p", f"path={merl_path}", "--size", "64x64", "--out", png)
    from PIL import Image
    img = np.asarray(Image.open(png))
    assert img.std() > 5 and img.max() > 50


def _numbers(obj, key):
    """The numbers under the first key named ``key`` (at any depth), flattened."""
    if isinstance(obj, dict):
        if key in obj:
            return list(np.ravel(obj[key]).astype(float))
        for v in obj.values():
            got = _numbers(v, key)
            if got:
                return got
    if isinstance(obj, list):
        for v in obj:
            got = _numbers(v, key)
            if got:
                return got
    return []


def test_bad_table_as_a_model_exits_2(tmp_path):
    import struct
    (tmp_path / "bad.binary").write_bytes(struct.pack("<3i", 90, 90, 180) + b"\x00" * 100)
    assert_one_line_error(run("eval", "tabulated", "-p", f"path={tmp_path / 'bad.binary'}",
                              "--wi", "0,0", "--wo", "0,0"), "bad.binary", "truncated")
    assert_one_line_error(run("eval", "tabulated", "--wi", "0,0", "--wo", "0,0"), "path=FILE")
