"""The emulated gonioreflectometer: sampling patterns, instrument effects and their statistics,
seeds, chunk independence, instrument files, and the ``brdfviz gonio`` command."""

import json

import numpy as np
import pytest

from brdfviz import InputError, ParameterError, make_brdf
from brdfviz.geometry import cartesian_to_spherical
from brdfviz.gonio import Instrument, load_instrument, measure, write_measurement
from brdfviz.tables import read_table
from brdfviz.gonio.instrument import pattern_size
from brdfviz.gonio.measure import RNG_BLOCK
from conftest import assert_one_line_error, ok, run

LAMBERT = make_brdf("lambert", reflectance=[0.2, 0.5, 0.8])
GLOSSY = make_brdf("cook-torrance", alpha=0.15, fresnel="schlick", f0=0.9, reflectance=0.05)
REGULAR = dict(grid="regular", step_deg=10)


def test_regular_and_anisotropic_patterns():
    t = measure(LAMBERT, Instrument(grid="regular", step_theta_deg=15, step_phi_deg=30), seed=0)
    assert len(t) == 6 * 6 * 12 and t.grid == "regular"
    th_i, ph_i = cartesian_to_spherical(t.wi)
    th_o, ph_o = cartesian_to_spherical(t.wo)
    np.testing.assert_allclose(np.unique(np.degrees(th_i).round(9)), np.arange(7.5, 90, 15))
    np.testing.assert_allclose(ph_i, 0, atol=1e-15)
    assert sorted(set(np.degrees(ph_o).round(9) % 360)) == list(range(0, 360, 30))
    a = measure(LAMBERT, Instrument(grid="anisotropic", step_theta_deg=15, step_phi_deg=30), seed=0)
    assert len(a) == 6 * 12 * 6 * 12
    assert len(set(np.degrees(cartesian_to_spherical(a.wi)[1]).round(6) % 360)) == 12
    np.testing.assert_allclose(t.value, np.broadcast_to(LAMBERT.reflectance / np.pi, t.value.shape))


def test_merl_grid_values_are_the_model_at_the_centres():
    t = measure(GLOSSY, Instrument(dims=(10, 12, 14)), seed=0, truth=True)
    assert len(t) == 10 * 12 * 14 and t.dims == (10, 12, 14)
    f = GLOSSY.f(t.wi, t.wo)
    above = (t.wi[:, 2] > 0) & (t.wo[:, 2] > 0)
    assert np.array_equal(t.valid, above)
    assert np.array_equal(t.value[t.valid], f[t.valid]) and np.array_equal(t.truth, f)
    assert (t.value[~t.valid] == 0).all()


def test_directions_file_pattern(tmp_path, rng):
    from conftest import directions
    pairs = np.hstack([directions(rng, 50), directions(rng, 50)])
    np.save(tmp_path / "pairs.npy", pairs)
    t = measure(GLOSSY, Instrument(grid="directions", directions=str(tmp_path / "pairs.npy")), seed=0)
    assert t.grid == "directions"
    np.testing.assert_allclose(t.wi, pairs[:, :3], atol=1e-15)
    np.testing.assert_allclose(t.value, GLOSSY.f(pairs[:, :3], pairs[:, 3:]), rtol=1e-12)


def test_seeds():
    inst = Instrument(**REGULAR, noise=0.05, dark=1e-3, jitter_deg=0.5)
    a, b = measure(GLOSSY, inst, seed=11), measure(GLOSSY, inst, seed=11)
    c = measure(GLOSSY, inst, seed=12)
    assert np.array_equal(a.value, b.value) and a.meta["seed"] == 11
    assert not np.array_equal(a.value, c.value)
    assert np.mean(a.value != c.value) > 0.9
    d = measure(GLOSSY, inst)                    # no seed: a fresh one, recorded
    assert np.array_equal(measure(GLOSSY, inst, seed=d.meta["seed"]).value, d.value)


def test_streaming_equals_in_memory_whatever_the_chunk(tmp_path):
    inst = Instrument(grid="regular", step_deg=2.5, noise=0.02, jitter_deg=0.3)
    assert pattern_size(inst) > 2 * RNG_BLOCK
    mem = measure(GLOSSY, inst, seed=5, truth=True)
    write_measurement(GLOSSY, inst, tmp_path / "t.npz", seed=5, truth=True, chunk=RNG_BLOCK)
    back = read_table(tmp_path / "t.npz")
    assert np.array_equal(back.value, mem.value) and np.array_equal(back.truth, mem.truth)
    assert np.array_equal(back.wi, mem.wi) and back.meta["seed"] == 5
    assert back.meta["instrument"]["noise"] == 0.02


def test_multiplicative_noise_statistics():
    rel = 0.05
    t = measure(LAMBERT, Instrument(**REGULAR, noise=rel), seed=1, truth=True)
    ratio = (t.value / t.truth)[t.valid].ravel()
    n = ratio.size
    assert abs(ratio.mean() - 1) < 5 * rel / np.sqrt(n)
    assert abs(ratio.std() / rel - 1) < 5 / np.sqrt(2 * n)


def test_dark_noise_statistics():
    dark = 1e-3
    t = measure(LAMBERT, Instrument(**REGULAR, dark=dark), seed=2, truth=True)
    diff = (t.value - t.truth)[t.valid].ravel()
    assert abs(diff.mean()) < 5 * dark / np.sqrt(diff.size)
    assert abs(diff.std() / dark - 1) < 5 / np.sqrt(2 * diff.size)


def test_grazing_limit_marks_samples_invalid():
    t = measure(LAMBERT, Instrument(**REGULAR, max_theta_deg=60), seed=0)
    th_i, th_o = (np.degrees(cartesian_to_spherical(w)[0]) for w in (t.wi, t.wo))
    assert np.array_equal(t.valid, (th_i <= 60) & (th_o <= 60))
    assert 0 < t.valid.mean() < 1 and (t.value[~t.valid] == 0).all()


def test_saturation_clips_and_invalidates():
    t = measure(GLOSSY, Instrument(**REGULAR, saturation=2.0), seed=0, truth=True)
    over = (t.truth > 2.0).any(axis=1)
    assert over.any() and not over.all()
    assert np.array_equal(t.valid, ~over & (t.truth >= 0).all(axis=1))
    assert t.value.max() <= 2.0
    assert np.array_equal(t.value[t.valid], t.truth[t.valid])


def test_quantization_step_and_bits():
    t = measure(GLOSSY, Instrument(**REGULAR, quantization=0.01), seed=0, truth=True)
    q = t.value / 0.01
    np.testing.assert_allclose(q, np.round(q), atol=1e-9)
    assert np.abs(t.value - t.truth).max() <= 0.005 + 1e-12
    b = measure(GLOSSY, Instrument(**REGULAR, bits=8, saturation=5.0), seed=0)
    levels = np.unique(np.round(b.value / (5.0 / 255), 6))
    assert len(levels) <= 256 and np.allclose(levels, np.round(levels))


def test_jitter_is_an_error_that_grows_with_the_angle():
    errors = []
    for jitter in (0.0, 0.2, 1.0):
        t = measure(GLOSSY, Instrument(**REGULAR, jitter_deg=jitter), seed=3, truth=True)
        errors.append(np.abs(t.value - t.truth)[t.valid].mean())
    assert errors[0] == 0 and 0 < errors[1] < errors[2]


def test_aperture_averages_the_lobe():
    # a constant BRDF stays the same under any averaging; a sharp peak is lowered
    t = measure(LAMBERT, Instrument(**REGULAR, aperture_deg=3), seed=0, truth=True)
    np.testing.assert_allclose(t.value, t.truth, rtol=1e-14)
    sharp = make_brdf("cook-torrance", alpha=0.05)
    wi = np.array([[np.sin(0.5), 0, np.cos(0.5)]])
    wo = wi * [-1, -1, 1]
    from brdfviz.gonio.measure import measure_block
    peaks = []
    for aperture in (1, 2, 4):
        value, _, truth = measure_block(sharp, Instrument(aperture_deg=aperture,
                                                          aperture_samples=1024),
                                        wi, wo, np.random.default_rng(0), truth=True)
        peaks.append(value[0, 0] / truth[0, 0])
    assert 1 > peaks[0] > peaks[1] > peaks[2] > 0


def test_instrument_file_and_errors(tmp_path):
    p = tmp_path / "lab.toml"
    p.write_text('grid = "regular"\nstep_deg = 15\nnoise = 0.01\naperture_deg = 1.5\n'
                 'dims = [10, 10, 20]\n')
    inst = load_instrument(p)
    assert inst.grid == "regular" and inst.steps == (15, 15) and inst.aperture_deg == 1.5
    p.write_text('grid = "regular"\nnoize = 0.01\n')
    with pytest.raises(InputError, match=r"lab.toml: noize is not a known key \(did you mean 'noise'"):
        load_instrument(p)
    p.write_text('noise = -0.1\n')
    with pytest.raises(ParameterError, match=r"lab.toml: noise=-0.1 is out of range"):
        load_instrument(p)
    p.write_text('grid = "hex"\n')
    with pytest.raises(ParameterError, match=r"lab.toml: grid='hex' is not one of"):
        load_instrument(p)
    p.write_text('dims = [90, 90]\n')
    with pytest.raises(ParameterError, match=r"dims=\[90, 90\] is not three integers"):
        load_instrument(p)
    with pytest.raises(ParameterError, match="needs a saturation"):
        Instrument(bits=12)
    with pytest.raises(ParameterError, match="step_deg=0 is out of range"):
        Instrument(step_deg=0)


# -- the command ----------------------------------------------------------------------------------
def test_gonio_cli_writes_tables(tmp_path):
    out = tmp_path / "g.csv"
    r = ok("gonio", "cook-torrance", "-p", "alpha=0.3", "--grid", "regular", "--step-theta-deg",
           "15", "--step-phi-deg", "30", "--noise", "0.01", "--seed", "9", "--truth", "--out",
           out, "--json")
    summary = json.loads(r.stdout)
    assert summary["samples"] == 6 * 6 * 12 and summary["seed"] == 9
    assert summary["estimate"]["samples"] == summary["samples"]
    t = read_table(out)
    assert t.meta["seed"] == 9 and t.meta["model"] == "cook-torrance"
    assert t.meta["params"]["alpha"] == 0.3 and t.truth is not None
    assert t.meta["instrument"]["noise"] == 0.01
    # the same again from an instrument file; flags override it
    lab = tmp_path / "lab.toml"
    lab.write_text('grid = "regular"\nstep_theta_deg = 15\nstep_phi_deg = 30\nnoise = 0.5\n')
    ok("gonio", "cook-torrance", "-p", "alpha=0.3", "--instrument", lab, "--noise", "0.01",
       "--seed", "9", "--truth", "--out", tmp_path / "h.csv")
    assert np.array_equal(read_table(tmp_path / "h.csv").value, t.value)


def test_gonio_cli_merl_and_estimate(tmp_path):
    r = ok("gonio", "lambert", "-p", "reflectance=0.5", "--out", tmp_path / "l.binary")
    assert "about 34.99 MB" in r.stderr and "wrote" in r.stdout
    assert (tmp_path / "l.binary").stat().st_size == 34_992_012


@pytest.mark.parametrize("args, fragments", [
    (["--grid", "regular", "--out", "x.binary"], ["90,90,180"]),
    (["--truth", "--out", "x.binary"], ["--truth"]),
    (["--grid", "anisotropic", "--step-deg", "0.05", "--out", "x.npz"],
     ["would not fit", "MB are free", "--force"]),
    (["--grid", "regular", "--step-deg", "0.5", "--aperture-deg", "1", "--aperture-samples",
      "4096", "--out", "x.npz"], ["absurdly long", "--force"]),
    (["--noise", "-1", "--out", "x.csv"], ["noise=-1.0 is out of range"]),
    (["--quantization", "fine", "--out", "x.csv"], ["--quantization", "fine"]),
    (["--bits", "12", "--out", "x.csv"], ["needs a saturation"]),
    (["--quantization", "0.1", "--bits", "12", "--saturation", "5", "--out", "x.csv"],
     ["quantization", "bits", "not both"]),
    (["--quantize", "12bit", "--out", "x.csv"], ["--quantize was renamed", "--bits"]),
    (["--saturate", "5", "--out", "x.csv"], ["--saturate was renamed --saturation"]),
    (["--step-deg", "5,10", "--out", "x.csv"], ["--step-theta-deg", "--step-phi-deg"]),
    (["--instrument", "missing.toml", "--out", "x.csv"], ["missing.toml", "does not exist"]),
    (["--out", "x.txt"], ["unknown table type"]),
    (["--grid", "directions", "--out", "x.csv"], ["needs directions"]),
])
def test_gonio_cli_bad_input(tmp_path, monkeypatch, args, fragments):
    monkeypatch.chdir(tmp_path)
    result = run("gonio", "lambert", *args)
    assert_one_line_error(result, *fragments)
    assert not any(tmp_path.iterdir())


def test_json_summary_records_the_steps_in_effect(tmp_path):
    """--json's instrument is the table's record: per-axis steps, no unused step_deg or dims."""
    out = tmp_path / "g.npz"
    result = ok("gonio", "lambert", "--grid", "regular", "--step-theta-deg", "15",
                "--step-phi-deg", "10", "--out", out, "--json")
    inst = json.loads(result.output)["instrument"]
    assert (inst["step_theta_deg"], inst["step_phi_deg"]) == (15.0, 10.0)
    assert "step_deg" not in inst and "dims" not in inst
    assert inst == read_table(out).meta["instrument"]
