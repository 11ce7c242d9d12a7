"""Table files: the MERL .binary layout against an independent reader written from the layout in
docs/architecture.md,
bit-exact round trips MERL <-> NPZ <-> CSV, exact CSV numbers, bad files (exit 2, one line),
and atomic writes."""

import os
import struct

import numpy as np
import pytest

import brdfviz
from brdfviz import InputError, make_brdf
from brdfviz.geometry import from_half_diff
from brdfviz.gonio import Instrument, measure, write_measurement
from brdfviz.tables.table import Table
from brdfviz.tables import read_table, write_table
from brdfviz.gonio.measure import RNG_BLOCK
from conftest import assert_one_line_error, ok, run

MERL_SIZE = 34_992_012
SCALE = (1 / 1500, 1.15 / 1500, 1.66 / 1500)
GLOSSY = dict(distribution="ggx", alpha=0.2, fresnel="schlick", f0=[0.9, 0.6, 0.3],
              reflectance=[0.1, 0.2, 0.05])


@pytest.fixture(scope="module")
def model():
    return make_brdf("cook-torrance", **GLOSSY)


@pytest.fixture(scope="module")
def merl_file(model, tmp_path_factory):
    path = tmp_path_factory.mktemp("merl") / "glossy.binary"
    write_table(measure(model, seed=0), path)
    return path


@pytest.fixture(scope="module")
def foreign_merl(tmp_path_factory):
    """A MERL file written here with struct and numpy, holding numbers our writer would not
    produce (arbitrary float64, -1 in some bins), as a real measured file does."""
    rng = np.random.default_rng(3)
    data = rng.uniform(0, 5000, (3, 1_458_000)) ** rng.uniform(0.5, 1, (3, 1_458_000))
    data[:, rng.random(1_458_000) < 0.2] = -1.0
    path = tmp_path_factory.mktemp("foreign") / "measured.binary"
    path.write_bytes(struct.pack("<3i", 90, 90, 180) + data.astype("<f8").tobytes())
    return path


def independent_read(path):
    """The MERL layout of docs/architecture.md, read with struct and numpy only."""
    raw = path.read_bytes()
    dims = struct.unpack("<3i", raw[:12])
    assert dims == (90, 90, 180) and dims[0] * dims[1] * dims[2] == 1_458_000
    planes = np.frombuffer(raw[12:], dtype="<f8").reshape(3, 1_458_000)
    return dims, planes


def test_merl_layout_matches_the_model_at_bin_centres(model, merl_file):
    assert os.path.getsize(merl_file) == MERL_SIZE
    dims, planes = independent_read(merl_file)
    rng = np.random.default_rng(1)
    index = rng.integers(0, 1_458_000, 20000)
    t_h, rest = np.divmod(index, 180 * 90)               # index = φd + 180 (θd + 90 θh)
    t_d, p_d = np.divmod(rest, 180)
    theta_h = ((t_h + 0.5) / 90) ** 2 * np.pi / 2
    theta_d = (t_d + 0.5) / 90 * np.pi / 2
    phi_d = (p_d + 0.5) / 180 * np.pi
    wi, wo = from_half_diff(theta_h, np.zeros_like(theta_h), theta_d, phi_d)
    above = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    f = model.f(wi, wo, backend="numpy")
    stored = planes[:, index].T
    assert (stored[~above] < 0).all()                     # empty bins are negative
    assert (stored[above] >= 0).all()
    np.testing.assert_allclose(stored[above] * np.array(SCALE), f[above], rtol=1e-12)
    assert 0.2 < above.mean() < 0.9


def test_merl_read_write_is_bit_exact(model, merl_file, tmp_path):
    table = read_table(merl_file)
    assert table.grid == "merl" and table.dims == (90, 90, 180) and table.channels == 3
    again = tmp_path / "again.binary"
    write_table(table, again)
    assert again.read_bytes() == merl_file.read_bytes()
    back = read_table(again)
    assert np.array_equal(back.value, table.value) and np.array_equal(back.valid, table.valid)
    # and close to the model's numbers: stored × scale is f_r to within an ulp or two
    direct = measure(model, seed=0)
    np.testing.assert_allclose(table.value, direct.value, rtol=5e-16, atol=0)
    # the library reader agrees with the independent one
    _, planes = independent_read(merl_file)
    ok_ = planes.T[table.valid]
    assert np.array_equal(table.value[table.valid], ok_ * np.array(SCALE))


def test_foreign_merl_through_npz_and_csv_is_the_same_bytes(foreign_merl, tmp_path):
    original = foreign_merl.read_bytes()
    table = brdfviz.read_table(foreign_merl)
    # multiplying by the scale and dividing again is not exact: the file's numbers are kept
    x = np.frombuffer(original[12:], dtype="<f8").reshape(3, -1).T
    assert (((x * SCALE) / SCALE) != x).any()
    for middle in ("t.npz", "t.csv"):
        brdfviz.write_table(table, tmp_path / middle)
        mid = brdfviz.read_table(tmp_path / middle)
        assert np.array_equal(mid.value, table.value) and np.array_equal(mid.valid, table.valid)
        assert np.array_equal(mid.wi, table.wi) and np.array_equal(mid.wo, table.wo)
        out = tmp_path / f"{middle}.binary"
        brdfviz.write_table(mid, out)
        assert out.read_bytes() == original, middle


def test_cli_convert_merl_npz_merl(merl_file, tmp_path):
    ok("convert", merl_file, "--out", tmp_path / "a.npz")
    r = ok("convert", tmp_path / "a.npz", "--out", tmp_path / "b.binary", "--json")
    assert '"resampled": false' in r.output
    assert (tmp_path / "b.binary").read_bytes() == merl_file.read_bytes()


def small_table(rng, n=500, channels=3, truth=True, grid="directions"):
    from conftest import directions
    wi, wo = directions(rng, n), directions(rng, n)
    value = rng.random((n, channels)) * 10.0 ** rng.uniform(-8, 3, (n, 1))
    valid = rng.random(n) > 0.1
    value[~valid] = 0
    tr = value * (1 + 1e-3 * rng.standard_normal(value.shape)) if truth else None
    return Table(wi, wo, value, valid, grid, tr,
                 {"model": "x", "params": {"alpha": 0.1}, "seed": 5, "instrument": {"noise": 0.1}})


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
@pytest.mark.parametrize("channels", [3, 5])
def test_csv_and_npz_values_read_back_exactly(rng, tmp_path, suffix, channels):
    table = small_table(rng, channels=channels)
    path = tmp_path / f"t{suffix}"
    write_table(table, path)
    back = read_table(path)
    assert np.array_equal(back.value, table.value)
    assert np.array_equal(back.truth, table.truth)
    assert np.array_equal(back.valid, table.valid)
    assert back.meta["seed"] == 5 and back.meta["params"] == {"alpha": 0.1}
    assert back.meta["instrument"] == {"noise": 0.1}
    tol = 0 if suffix == ".npz" else 1e-15
    np.testing.assert_allclose(back.wi, table.wi, atol=tol, rtol=0)
    if suffix == ".csv":
        text = path.read_text()
        assert "# seed: 5" in text and "# model: \"x\"" in text and "degrees" in text


def test_csv_of_a_small_merl_grid_keeps_dims_and_directions(tmp_path):
    table = measure(make_brdf("lambert", reflectance=0.3), Instrument(dims=(4, 5, 6)), seed=1)
    write_table(table, tmp_path / "s.csv")
    back = read_table(tmp_path / "s.csv")
    assert back.grid == "merl" and back.dims == (4, 5, 6)
    assert np.array_equal(back.wi, table.wi) and np.array_equal(back.value, table.value)
    with pytest.raises(InputError, match="90 x 90 x 180"):
        write_table(back, tmp_path / "s.binary")


def test_convert_regular_grid_to_merl_resamples(tmp_path):
    m = make_brdf("lambert", reflectance=[0.2, 0.4, 0.6])
    write_table(measure(m, Instrument(grid="regular", step_deg=10), seed=0), tmp_path / "r.npz")
    r = ok("convert", tmp_path / "r.npz", "--out", tmp_path / "r.binary", "--json")
    assert '"resampled": true' in r.output
    t = read_table(tmp_path / "r.binary")
    np.testing.assert_allclose(t.value[t.valid], np.broadcast_to(m.reflectance / np.pi,
                                                                  (t.valid.sum(), 3)), rtol=1e-12)


# -- bad input ------------------------------------------------------------------------------------
def _merl_bytes(dims=(90, 90, 180), n=1_458_000, fill=1.0):
    return struct.pack("<3i", *dims) + np.full(3 * n, fill, "<f8").tobytes()


@pytest.mark.parametrize("name, data, fragments", [
    ("short.binary", _merl_bytes()[:1000], ["truncated", "34992012"]),
    ("tiny.binary", b"\x01\x02", ["truncated", "header"]),
    ("long.binary", _merl_bytes() + b"\0" * 8, ["oversized"]),
    ("dims.binary", _merl_bytes(dims=(90, 90, 360)), ["header dimensions 90, 90, 360"]),
    ("garbled.binary", b"GIF89a" + bytes(range(256)) * 50, ["header dimensions"]),
    ("nan.binary", _merl_bytes(fill=np.nan), ["garbled", "nan"]),
])
def test_bad_merl_files_exit_2(tmp_path, name, data, fragments):
    path = tmp_path / name
    path.write_bytes(data)
    result = run("convert", path, "--out", tmp_path / "out.npz")
    assert_one_line_error(result, name, *fragments)
    assert not (tmp_path / "out.npz").exists()
    with pytest.raises(InputError):
        read_table(path)


GOOD_CSV = ("# brdfviz table 1\n# grid: \"directions\"\n"
            "theta_i,phi_i,theta_o,phi_o,R,G,B,valid\n"
            "10,0,20,180,0.1,0.2,0.3,1\n30,0,40,90,0.4,0.5,0.6,1\n")


@pytest.mark.parametrize("text, fragments", [
    (GOOD_CSV.replace("0.5,0.6", "nan,0.6"), ["row 2", "'G'", "finite"]),
    (GOOD_CSV.replace("theta_o,phi_o", "theta_o"), ["missing column", "phi_o"]),
    (GOOD_CSV.replace(",valid", "").replace(",1\n", "\n"), ["missing column 'valid'"]),
    (GOOD_CSV.replace("0.4,0.5,0.6,1", "0.4,0.5,1"), ["every row needs 8 numbers"]),
    (GOOD_CSV.replace("0.4,0.5", "0.4,abc"), ["every row needs"]),
    (GOOD_CSV.replace('"directions"', '"hexagonal"'), ["grid 'hexagonal'"]),
    (GOOD_CSV.replace("0.4,0.5", "-0.4,0.5"), ["sample 2 is marked valid", "negative"]),
    ("# brdfviz table 1\n", ["no column line"]),
])
def test_bad_csv_exit_2(tmp_path, text, fragments):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    assert_one_line_error(run("convert", path, "--out", tmp_path / "o.npz"), "bad.csv",
                          *fragments)


def test_good_csv_reads(tmp_path):
    (tmp_path / "g.csv").write_text(GOOD_CSV)
    t = read_table(tmp_path / "g.csv")
    np.testing.assert_allclose(t.wi[0], [np.sin(np.radians(10)), 0, np.cos(np.radians(10))])
    assert t.value.tolist() == [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]
    # another tool's CSV: no header lines, no valid column, -1 for an empty sample
    (tmp_path / "other.csv").write_text("theta_i,phi_i,theta_o,phi_o,R,G,B\n"
                                        "10,0,20,180,0.1,0.2,0.3\n30,0,40,90,-1,-1,-1\n")
    t = read_table(tmp_path / "other.csv")
    assert t.valid.tolist() == [True, False] and t.grid == "directions"


def test_bad_npz_exit_2(tmp_path, rng):
    table = small_table(rng, truth=False)
    write_table(table, tmp_path / "t.npz")
    with np.load(tmp_path / "t.npz") as z:
        arrays = {k: z[k] for k in z.files if k != "value"}
    np.savez(tmp_path / "novalue.npz", **arrays)
    assert_one_line_error(run("convert", tmp_path / "novalue.npz", "--out", tmp_path / "o.csv"),
                          "novalue.npz", "lacks the array(s) value")
    arrays["value"] = np.full((len(table), 3), np.nan)
    np.savez(tmp_path / "nan.npz", **arrays)
    assert_one_line_error(run("convert", tmp_path / "nan.npz", "--out", tmp_path / "o.csv"),
                          "'value' has nan")
    (tmp_path / "junk.npz").write_bytes(b"not a zip at all")
    assert_one_line_error(run("convert", tmp_path / "junk.npz", "--out", tmp_path / "o.csv"),
                          "junk.npz", "not an .npz archive")
    assert_one_line_error(run("convert", tmp_path / "t.npz", "--out", tmp_path / "o.txt"),
                          "unknown table type '.txt'")
    assert_one_line_error(run("convert", tmp_path / "nothere.npz", "--out", tmp_path / "o.csv"),
                          "does not exist")
    assert not (tmp_path / "o.csv").exists()


# -- atomic writes --------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".binary", ".csv", ".npz"])
def test_interrupted_measurement_leaves_no_file(tmp_path, suffix):
    calls = []

    def interrupt(done):
        calls.append(done)
        raise KeyboardInterrupt

    path = tmp_path / f"t{suffix}"
    with pytest.raises(KeyboardInterrupt):
        write_measurement(make_brdf("lambert"), Instrument(), path, seed=0, chunk=RNG_BLOCK,
                          progress=interrupt)
    assert calls == [RNG_BLOCK]
    assert os.listdir(tmp_path) == []


def test_failed_write_keeps_the_old_file(tmp_path, rng):
    path = tmp_path / "t.binary"
    path.write_bytes(b"old")
    with pytest.raises(InputError, match="directions grid"):
        write_table(small_table(rng), path)
    assert path.read_bytes() == b"old" and os.listdir(tmp_path) == ["t.binary"]


# -- the compact NPZ layout ---------------------------------------------------------------------

def _members(path):
    import zipfile
    with zipfile.ZipFile(path) as z:
        return [i.filename for i in z.infolist()], {i.date_time for i in z.infolist()}


def test_npz_of_a_merl_file_is_smaller_than_it_and_the_same_table(merl_file, tmp_path):
    """The NPZ of a MERL file keeps MERL's numbers only (deflated float64): no larger than 1.2
    times the .binary (issue 15), and it reads back as the very same table."""
    ok("convert", merl_file, "--out", tmp_path / "a.npz")
    names, times = _members(tmp_path / "a.npz")
    assert names == ["header.npy", "stored.npy"] and times == {(1980, 1, 1, 0, 0, 0)}
    assert os.path.getsize(tmp_path / "a.npz") <= 1.2 * MERL_SIZE
    a, b = read_table(merl_file), read_table(tmp_path / "a.npz")
    for k in ("wi", "wo", "value", "valid", "stored"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k


def test_npz_of_an_angular_grid_stores_no_directions(tmp_path):
    inst = Instrument(grid="anisotropic", step_theta_deg=30, step_phi_deg=90, noise=0.01)
    table = measure(make_brdf("lambert", reflectance=0.3), inst, seed=2)
    write_table(table, tmp_path / "a.npz")
    names, _ = _members(tmp_path / "a.npz")
    assert "wi.npy" not in names and "wo.npy" not in names
    back = read_table(tmp_path / "a.npz")
    assert back.steps == (30.0, 90.0) and back.grid == "anisotropic"
    for k in ("wi", "wo", "value", "valid"):
        assert np.array_equal(getattr(back, k), getattr(table, k)), k
    # the instrument record says the steps in effect, not the defaults (issue 14, 9)
    rec = back.meta["instrument"]
    assert (rec["step_theta_deg"], rec["step_phi_deg"]) == (30, 90)
    assert "step_deg" not in rec and "dims" not in rec
    # and the header says the frame and the convention of the directions
    assert "normal +z" in back.meta["frame"] and "toward the light" in back.meta["convention"]


def test_old_uncompressed_npz_still_reads(rng, tmp_path):
    """An NPZ in the layout written before (numpy.savez, float64 wi/wo/value, the old units
    text) reads as it did."""
    import json
    table = small_table(rng, truth=False)
    old_units = ("angles in degrees: theta from the normal, phi from +x toward +y; f_r in 1/sr, "
                 "no cosine")
    header = {"units": old_units, "grid": "directions", "channels": ["R", "G", "B"], "seed": 5}
    np.savez(tmp_path / "old.npz", wi=table.wi, wo=table.wo, value=table.value,
             valid=table.valid, header=np.array(json.dumps(header)))
    back = read_table(tmp_path / "old.npz")
    for k in ("wi", "wo", "value", "valid"):
        assert np.array_equal(getattr(back, k), getattr(table, k)), k
    assert back.meta["seed"] == 5


def test_npz_sizes_are_checked_before_decompressing(tmp_path):
    """A member whose .npy header claims 2^40 rows is refused from its header: no memory is
    asked for it (a MemoryError or a long wait would show here)."""
    import io
    import zipfile
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False,
                                               "shape": (2 ** 40, 3)})
    with zipfile.ZipFile(tmp_path / "big.npz", "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("header.npy", b"")
        z.writestr("value.npy", buf.getvalue())
    with zipfile.ZipFile(tmp_path / "big2.npz", "w", zipfile.ZIP_DEFLATED) as z:
        h = io.BytesIO()
        np.save(h, np.array('{"grid": "directions"}'))
        z.writestr("header.npy", h.getvalue())
        z.writestr("value.npy", buf.getvalue())
    with pytest.raises(InputError, match="header"):
        read_table(tmp_path / "big.npz")
    with pytest.raises(InputError, match="1099511627776 samples"):
        read_table(tmp_path / "big2.npz")
