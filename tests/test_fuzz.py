"""Hostile input, as a user could hand it to us: every file kind the command line reads,
broken, huge or strange, must end with exit status 2 and one line naming the file, or exit 0
with finite output; never a traceback, a crash, a hang, inf from finite values, or a file left
behind. Signals during long writes leave nothing either.

Three parts: a table of hand-made hostile files through the command line (in-process); seeded
hypothesis mutations (bytes flipped, truncated, inserted) of small valid files through the
library readers; and subprocesses for what must be seen from outside (signals). Set
BRDFVIZ_FUZZ_EXAMPLES to run more mutations (development runs used 10^4 and more)."""

import io
import json
import os
import signal
import struct
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfviz.errors import BrdfvizError
from brdfviz.files import DATA_DIR, read_directions_npy
from brdfviz.gonio import load_instrument
from brdfviz.gonio.campaign import load_campaign
from brdfviz.materials import load_material
from brdfviz.raster.mesh import read_mesh
from brdfviz.scene_file import load_scene
from brdfviz.tables import read_table, write_table
from brdfviz.tables.merl import MERL_BYTES
from brdfviz.tables.table import Table
from brdfviz.textures import read_texture

from conftest import assert_one_line_error, ok, run

EXAMPLES = int(os.environ.get("BRDFVIZ_FUZZ_EXAMPLES", "60"))

TRIANGLE_PLY_HEAD = ("ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\n"
                     "property float y\nproperty float z\nelement face {nf}\n"
                     "property list uchar int vertex_indices\nend_header\n")
TRIANGLE_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"
LAMBERT = '[materials.m]\nmodel = "lambert"\n'
LIGHT = '[[lights]]\ntype = "directional"\ndirection = [0, 0, -1]\n'


def _npy(array):
    buf = io.BytesIO()
    np.lib.format.write_array(buf, array, allow_pickle=False)
    return buf.getvalue()


def _npy_header(shape, descr="<f8"):
    """A .npy header declaring ``shape``, without the data."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False,
                                               "shape": shape})
    return buf.getvalue()


def _zip(path, members, compression=zipfile.ZIP_STORED):
    with zipfile.ZipFile(path, "w", compression) as z:
        for name, data in members.items():
            z.writestr(name, data)


def _zip_bytes(members):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    return buf.getvalue()


def _table_arrays(n=4, c=3):
    w = np.tile([[0.0, 0.0, 1.0]], (n, 1))
    return {"header.npy": _npy(np.array(json.dumps({"grid": "directions"}))),
            "wi.npy": _npy(w), "wo.npy": _npy(w), "value.npy": _npy(np.full((n, c), 0.1)),
            "valid.npy": _npy(np.ones(n, bool))}


def _scene(tmp, body):
    p = tmp / "s.toml"
    p.write_text(body + LAMBERT + LIGHT)
    return p


def _mesh_scene(tmp, mesh_name, data):
    (tmp / mesh_name).write_bytes(data)
    return _scene(tmp, f'[[objects]]\ntype = "mesh"\npath = "{mesh_name}"\nmaterial = "m"\n')


def _texture_scene(tmp, png):
    (tmp / "t.png").write_bytes(png)
    return _scene(tmp, '[[objects]]\ntype = "sphere"\ntexture = "t.png"\nmaterial = "m"\n')


def _png(width, height):
    """A valid PNG of ``width`` x ``height`` grey pixels, zlib-compressed: a few KB however
    large it claims to be (a decompression bomb)."""
    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", __import__("zlib").crc32(kind + data)))
    row = b"\0" + b"\0" * width
    comp = __import__("zlib").compressobj(9)
    body = b"".join(comp.compress(row) for _ in range(height)) + comp.flush()
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", body) + chunk(b"IEND", b""))


# -- the table: (id, make(tmp) -> argv, fragments of the one error line) -----------------------

def _convert(name, data):
    def make(tmp):
        p = tmp / name
        if isinstance(data, dict):
            _zip(p, data)
        elif callable(data):
            data(p)
        else:
            p.write_bytes(data)
        return ["convert", p, "--out", tmp / "o.csv"]
    return make


def _npz_with(**changes):
    arrays = _table_arrays()
    for k, v in changes.items():
        if v is None:
            arrays.pop(k + ".npy")
        else:
            arrays[k + ".npy"] = v
    return arrays


def _render(make_scene, command="raster"):
    def make(tmp):
        return [command, make_scene(tmp), "--out", tmp / "r.png", "--size", "16x16"] + (
            ["--tessellation", "8"] if command == "raster" else [])
    return make


CASES = [
    # meshes: the parsers that segfaulted (issue 14, 1)
    ("ply-face-index-1e8", _render(lambda t: _mesh_scene(
        t, "m.ply", TRIANGLE_PLY_HEAD.format(fmt="ascii", nv=3, nf=1).encode()
        + b"0 0 0\n1 0 0\n0 1 0\n3 0 1 100000000\n")), ["m.ply", "vertex 100000000"]),
    ("ply-binary-claims-1e9", _render(lambda t: _mesh_scene(
        t, "m.ply", TRIANGLE_PLY_HEAD.format(fmt="binary_little_endian", nv=10**9, nf=1).encode()
        + b"\0" * 64)), ["m.ply", "1000000000"]),
    ("ply-truncated", _render(lambda t: _mesh_scene(
        t, "m.ply", TRIANGLE_PLY_HEAD.format(fmt="binary_little_endian", nv=3, nf=1).encode()
        + b"\0" * 20)), ["m.ply"]),
    ("ply-no-end-header", _render(lambda t: _mesh_scene(t, "m.ply", b"ply\nformat ascii 1.0\n")),
     ["m.ply", "end_header"]),
    ("obj-index-out-of-range", _render(lambda t: _mesh_scene(
        t, "m.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")), ["m.obj", "vertex 9"]),
    ("obj-vertex-1e300", _render(lambda t: _mesh_scene(
        t, "m.obj", b"v 0 0 0\nv 1e300 0 0\nv 0 1 0\nf 1 2 3\n")), ["m.obj", "1e+300"]),
    ("obj-binary-junk", _render(lambda t: _mesh_scene(t, "m.obj", bytes(range(256)) * 4)),
     ["m.obj"]),
    ("obj-no-faces", _render(lambda t: _mesh_scene(t, "m.obj", b"v 0 0 0\n")), ["m.obj"]),
    # textures (issue 14, 2)
    ("png-decompression-bomb", _render(lambda t: _texture_scene(t, _png(15000, 15000)),
                                       "sphere"), ["t.png", "pixels"]),
    ("png-truncated", _render(lambda t: _texture_scene(t, _png(64, 64)[:60]), "sphere"),
     ["t.png"]),
    ("png-not-an-image", _render(lambda t: _texture_scene(t, b"GIF89a" + b"\0" * 50), "sphere"),
     ["t.png"]),
    # NPZ tables (issue 14, 2, 3, 6)
    ("npz-huge-declared-shape", _convert("t.npz", _npz_with(
        value=_npy_header((2 ** 40, 3)) + b"\0" * 64)), ["t.npz"]),
    ("npz-npy-renamed", _convert("t.npz", _npy(np.zeros((10, 6)))), ["t.npz", ".npy array"]),
    ("npz-random-bytes", _convert("t.npz", np.random.default_rng(1).bytes(5000)),
     ["t.npz", "not an .npz"]),
    ("npz-zip-bomb", _convert("t.npz", lambda p: _zip(p, _npz_with(
        wi=_npy(np.zeros((4_000_000, 3)))), zipfile.ZIP_DEFLATED)), ["t.npz", "'wi'"]),
    ("npz-zero-channels", _convert("t.npz", _npz_with(value=_npy(np.zeros((4, 0))))),
     ["t.npz", "0 channels"]),
    ("npz-transposed-value", _convert("t.npz", _npz_with(value=_npy(np.zeros((3, 4))))),
     ["t.npz", "'value'", "transposed"]),
    ("npz-directions-1e300", _convert("t.npz", _npz_with(
        wi=_npy(np.tile([[0.0, 0.0, 1e300]], (4, 1))))), ["t.npz", "wi", "unit vectors"]),
    ("npz-value-1.7e308", _convert("t.npz", _npz_with(value=_npy(np.full((4, 3), 1.7e308)))),
     ["t.npz", "1.7e+308"]),
    ("npz-pickled-object", _convert("t.npz", _npz_with(
        value=_npy_header((4, 3), "|O") + b"\0" * 32)), ["t.npz", "'value'"]),
    ("npz-many-members", _convert("t.npz", {f"m{i}.npy": b"" for i in range(100)}), ["t.npz"]),
    ("npz-header-not-json", _convert("t.npz", _npz_with(header=_npy(np.array("{oops")))),
     ["t.npz", "header"]),
    ("npz-missing-valid", _convert("t.npz", _npz_with(valid=None)), ["t.npz", "valid"]),
    # CSV tables (issue 14, 4, 5, 6)
    ("csv-header-only", _convert("t.csv", b"theta_i,phi_i,theta_o,phi_o,R,G,B,valid\n"),
     ["t.csv", "no rows"]),
    ("csv-radians", _convert("t.csv", b'# brdfviz table 1\n# units: {"f_r": "1/sr", '
                             b'"angles": "radians"}\ntheta_i,phi_i,theta_o,phi_o,R,G,B\n'
                             b'0.5,0,0.5,3.1,0.1,0.1,0.1\n'), ["t.csv", "radians"]),
    ("csv-1e306", _convert("t.csv", b"theta_i,phi_i,theta_o,phi_o,R,G,B\n"
                           b"30,0,30,180,1e306,1e306,1e306\n"), ["t.csv", "1e+306"]),
    ("csv-theta-200", _convert("t.csv", b"theta_i,phi_i,theta_o,phi_o,R,G,B\n"
                               b"200,0,30,180,0.1,0.1,0.1\n"), ["t.csv", "theta_i=200"]),
    ("csv-ragged", _convert("t.csv", b"theta_i,phi_i,theta_o,phi_o,R,G,B\n30,0,30\n"),
     ["t.csv"]),
    ("csv-latin1", _convert("t.csv", b"# caf\xe9\ntheta_i,phi_i,theta_o,phi_o,R\n"),
     ["t.csv", "UTF-8"]),
    ("csv-one-huge-line", _convert("t.csv", b"#" + b"x" * (1 << 21)), ["t.csv", "longer"]),
    # MERL tables
    ("merl-truncated", _convert("t.binary", struct.pack("<3i", 90, 90, 180) + b"\0" * 100),
     ["t.binary"]),
    ("merl-dims-huge", _convert("t.binary", struct.pack("<3i", 2**30, 2**30, 2**30)), ["t.binary"]),
    ("merl-nan", _convert("t.binary", struct.pack("<3i", 90, 90, 180)
                          + np.full((MERL_BYTES - 12) // 8, np.nan).tobytes()), ["t.binary", "NaN"]),
    # a directions file for gonio --grid directions
    ("directions-npy-huge-shape", lambda t: (t / "d.npy").write_bytes(
        _npy_header((2 ** 40, 6)) + b"\0" * 64) and
     ["gonio", "lambert", "--grid", "directions", "--directions", t / "d.npy", "--out",
      t / "o.csv"], ["d.npy", "1099511627776"]),
    ("directions-npz-renamed", lambda t: (t / "d.npy").write_bytes(
        _zip_bytes({"a.npy": _npy(np.zeros(3))})) and
     ["gonio", "lambert", "--grid", "directions", "--directions", t / "d.npy", "--out",
      t / "o.csv"], ["d.npy", ".npz"]),
    # TOML files
    ("scene-light-1e300", _render(lambda t: _scene(
        t, '[[objects]]\ntype = "sphere"\nmaterial = "m"\n[[lights]]\ntype = "point"\n'
           'intensity = 1e300\n'), "sphere"), ["s.toml", "intensity"]),
    ("scene-exposure-1e300", _render(lambda t: _scene(
        t, '[render]\nexposure = 1e300\n[[objects]]\ntype = "sphere"\nmaterial = "m"\n'),
        "sphere"), ["s.toml", "exposure"]),
    ("scene-radius-1e300", _render(lambda t: _scene(
        t, '[[objects]]\ntype = "sphere"\nradius = 1e300\nmaterial = "m"\n'), "sphere"),
     ["s.toml", "radius"]),
    ("scene-centre-1e200", _render(lambda t: _scene(
        t, '[[objects]]\ntype = "sphere"\ncenter = [1e200, 0, 0]\nmaterial = "m"\n'), "sphere"),
     ["s.toml", "center"]),
    ("scene-not-toml", _render(lambda t: (t / "s.toml").write_bytes(b"\xff\xfe[[") and t / "s.toml",
                               "sphere"), ["s.toml"]),
    ("material-not-utf8", lambda t: (t / "m.toml").write_bytes(b"model = \"\xff\"") and
     ["eval", "--material", t / "m.toml", "--wi", "30,0", "--wo", "30,180"], ["m.toml"]),
    ("instrument-noise-nan", lambda t: (t / "i.toml").write_text("noise = nan\n") and
     ["gonio", "lambert", "--instrument", t / "i.toml", "--out", t / "o.csv"], ["i.toml", "noise"]),
    ("campaign-empty", lambda t: (t / "c.toml").write_text("") is not None and
     ["campaign", t / "c.toml", "--out", t / "run"], ["c.toml"]),
]


@pytest.mark.parametrize("make, fragments", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_hostile_input_is_one_line_and_leaves_nothing(tmp_path, make, fragments):
    argv = make(tmp_path)
    before = set(os.listdir(tmp_path))
    result = run(*argv)
    assert_one_line_error(result, *fragments)
    assert set(os.listdir(tmp_path)) == before, set(os.listdir(tmp_path)) ^ before


# -- finite input, finite output ----------------------------------------------------------------

def test_exact_horizon_is_the_horizon():
    """θ = 90° is on the horizon (cos exactly 0), so a grazing light gives f_r 0, not 1.5e19."""
    out = ok("eval", "ward", "-p", "alpha=1e-5", "--wi", "90,0", "--wo", "89.9999,180",
             "--json").stdout
    assert all(v == 0 for v in json.loads(out)["f_r"])


def test_mirror_pair_lands_in_one_bin(rng):
    """At the mirror pair φd is 0 or π by the sign of a rounding error (sin 180° = 1.2e-16):
    wo a hair to either side of the plane of incidence, or exactly in it, must pick the same
    bin in both backends; and the command line's 30,180 is exactly in the plane."""
    from brdfviz import make_brdf
    from brdfviz.brdf.tabulated import Tabulated
    from brdfviz.gonio import Instrument
    from brdfviz.gonio.measure import measure
    t = measure(make_brdf("cook-torrance", alpha=0.3), Instrument(dims=(16, 16, 32)), seed=1)
    t = Table(t.wi, t.wo, t.value * rng.uniform(0.5, 1.5, t.value.shape), t.valid, "merl",
              meta=t.meta, dims=t.dims)                  # bins that differ from their neighbours
    s, c = np.sin(np.radians(30.0)), np.cos(np.radians(30.0))
    wi = np.tile([s, 0.0, c], (3, 1))
    wo = np.array([[-s, y, c] for y in (-1.2e-16, 0.0, 1.2e-16)])
    for lookup in ("nearest", "trilinear"):
        m = Tabulated.from_table(t, lookup=lookup)
        for backend in ("numpy", "numba"):
            f = m.f(wi, wo, backend=backend)
            assert np.array_equal(f[0], f[1]) and np.array_equal(f[1], f[2]), (lookup, backend, f)
    from brdfviz.geometry import spherical_to_cartesian
    assert spherical_to_cartesian(np.radians(30.0), np.radians(180.0))[1] == 0


# -- mutations through the library readers ------------------------------------------------------

def _valid_files(tmp):
    """Small valid files of every kind the readers take: name -> (bytes, reader)."""
    from brdfviz import make_brdf
    from brdfviz.gonio import Instrument
    from brdfviz.gonio.measure import measure
    t = measure(make_brdf("lambert"), Instrument(grid="regular", step_deg=45), seed=1)
    files = {}
    for name in ("t.csv", "t.npz"):
        write_table(t, tmp / name)
        files[name] = ((tmp / name).read_bytes(), read_table)
    files["m.obj"] = (TRIANGLE_OBJ.encode(), read_mesh)
    files["m.ply"] = (TRIANGLE_PLY_HEAD.format(fmt="binary_little_endian", nv=3, nf=1).encode()
                      + np.array([0, 0, 0, 1, 0, 0, 0, 1, 0], "<f4").tobytes()
                      + b"\x03" + np.array([0, 1, 2], "<i4").tobytes(), read_mesh)
    files["a.ply"] = (TRIANGLE_PLY_HEAD.format(fmt="ascii", nv=3, nf=1).encode()
                      + b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", read_mesh)
    files["s.toml"] = ((DATA_DIR / "scenes" / "default.toml").read_bytes(), load_scene)
    files["m.toml"] = ((DATA_DIR / "materials" / "plastic.toml").read_bytes(), load_material)
    files["i.toml"] = (b'grid = "regular"\nstep_deg = 10\nnoise = 0.02\nbits = 12\n'
                       b'saturation = 2.0\n', load_instrument)
    files["c.toml"] = ((DATA_DIR / "campaigns" / "tiny.toml").read_bytes(), load_campaign)
    files["t.png"] = (_png(8, 8), read_texture)
    files["d.npy"] = (_npy(np.array([[0.3, 0.1, 0.9, -0.2, 0.1, 0.95]] * 4)), read_directions_npy)
    return files


def _finite(x):
    """Every array reachable from the reader's result is finite (no inf from finite input)."""
    for v in (vars(x).values() if hasattr(x, "__dict__") else [x]):
        if isinstance(v, np.ndarray) and v.dtype.kind == "f":
            assert np.isfinite(v).all()


@pytest.fixture(scope="module")
def valid_files(tmp_path_factory):
    return _valid_files(tmp_path_factory.mktemp("valid"))


MUTATION = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1)),
    st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)),
                                        min_size=1, max_size=8)),
    st.tuples(st.just("insert"), st.tuples(st.floats(0, 1), st.binary(min_size=1, max_size=16))),
    st.tuples(st.just("digits"), st.tuples(st.floats(0, 1), st.sampled_from(
        [b"1e308", b"-1", b"nan", b"99999999999", b"0", b"-0", b"inf", b"\xef\xbb\xbf"]))),
)


def _mutate(data, mutation):
    kind, arg = mutation
    if kind == "truncate":
        return data[:int(arg * len(data))]
    out = bytearray(data)
    if kind == "flip":
        for at, byte in arg:
            out[min(int(at * len(out)), len(out) - 1)] = byte
        return bytes(out)
    at, chunk = arg
    at = int(at * len(out))
    return bytes(out[:at] + chunk + out[at:])


@pytest.mark.parametrize("name", ["t.csv", "t.npz", "m.obj", "m.ply", "a.ply", "s.toml",
                                  "m.toml", "i.toml", "c.toml", "t.png", "d.npy"])
def test_mutated_files_are_an_error_or_finite(valid_files, tmp_path_factory, name):
    data, reader = valid_files[name]
    work = tmp_path_factory.mktemp("mutated")

    @settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(MUTATION)
    def check(mutation):
        path = work / name
        path.write_bytes(_mutate(data, mutation))
        try:
            result = reader(path)
        except BrdfvizError as e:
            assert "\n" not in str(e)
        else:
            _finite(result)
        assert os.listdir(work) == [name]

    check()


# -- from outside: signals ----------------------------------------------------------------------

CLI = "from brdfviz_cli.main import cli; cli()"
#: the command line as started from an interactive shell: SIGINT taken, even when this test
#: runs under a parent that ignores it (a job started with & from a script), whose SIG_IGN
#: the child would inherit and the command line keeps on purpose (as under nohup)
CLI_SIGINT = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); " + CLI


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_during_a_table_write_leaves_nothing(tmp_path, signum):
    """A long NPZ write (chunks spilled to temporary files, then zipped) stopped by a signal:
    one line, exit 2, no traceback, no file of any kind left in the directory."""
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-c", CLI_SIGINT, "gonio", "lambert", "--grid",
                             "anisotropic", "--step-deg", "3", "--noise", "0.01", "--seed", "1",
                             "--truth", "--force", "--out", str(tmp_path / "t.npz")],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60        # until the chunks are being spilled
        while not any(n.startswith(".") for n in os.listdir(tmp_path)) and \
                time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.02)
        time.sleep(0.3)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    lines = [line for line in err.splitlines() if line.startswith("brdfviz: error")]
    assert proc.returncode == 2, err
    assert lines == [f"brdfviz: error: interrupted by {signal.Signals(signum).name}"], err
    assert "Traceback" not in err
    assert os.listdir(tmp_path) == [], os.listdir(tmp_path)


@pytest.mark.parametrize("fmt", ["npz", "csv", "binary"])
def test_seeded_tables_are_byte_identical(tmp_path, fmt):
    args = ("gonio", "cook-torrance", "-p", "alpha=0.3", "--noise", "0.02", "--seed", "7")
    if fmt != "binary":                 # the MERL grid is the only one a .binary holds
        args += ("--grid", "regular", "--step-deg", "15")
    for k in (1, 2):
        ok(*args, "--out", tmp_path / f"{k}.{fmt}")
    assert (tmp_path / f"1.{fmt}").read_bytes() == (tmp_path / f"2.{fmt}").read_bytes()


LONG_COMMANDS = {
    "gif": ["sphere", "phong", "-p", "ks=0.3", "--out", "spin.gif", "--size", "1024x1024",
            "--samples", "4"],
    "campaign": ["campaign", str(DATA_DIR / "campaigns" / "gloss-study.toml"), "--out", "run"],
    "bench": ["bench", "--quick", "--out", "bench"],
}


@pytest.mark.parametrize("name", sorted(LONG_COMMANDS))
def test_sigterm_during_a_long_command_is_one_line(tmp_path, name):
    """SIGTERM a few seconds into a long command: one line, exit 2, no traceback, and no
    temporary file (a campaign keeps its finished tasks to resume: its store may stay)."""
    proc = subprocess.Popen([sys.executable, "-c", CLI, *LONG_COMMANDS[name]], cwd=tmp_path,
                            env={**os.environ, "NUMBA_NUM_THREADS": "1"},
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(4)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 2, err
    assert err.splitlines()[-1] == "brdfviz: error: interrupted by SIGTERM", err
    assert "Traceback" not in err
    left = [os.path.join(d, f) for d, _, fs in os.walk(tmp_path) for f in fs
            if f.endswith(".part") or f.startswith(".")]
    left = [f for f in left if "campaign.zarr" not in f]
    assert left == [], left


#: a command whose first act lets go of an object whose finaliser takes the SIGTERM (as when
#: the signal lands while numba compiles: llvmlite finalises every LLVM object it frees), and
#: that then waits, as a long command would
FINALISER_SPIN = """
import os, signal, sys, time, types
import click
from brdfviz_cli import main

class Finaliser:
    def __del__(self):
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(1000):       # the handler runs here, inside the finaliser
            pass

@click.command("spin")
def spin():
    Finaliser()
    time.sleep(60)
    click.echo("not stopped")

# a command of the group as its own are: a module brdfviz_cli.<name> with a `command`
sys.modules["brdfviz_cli.spin"] = types.SimpleNamespace(command=spin)
main.COMMANDS += ("spin",)
main.cli.add_command(spin)
main.cli()
"""


def test_a_signal_taken_inside_a_finaliser_still_stops_the_command():
    """Python drops an exception raised in a ``__del__``; the stop must not be dropped with it
    (the long commands above, on a first run, sometimes ran on to the end after SIGTERM)."""
    proc = subprocess.run([sys.executable, "-c", FINALISER_SPIN, "spin"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert proc.stderr.splitlines() == ["brdfviz: error: interrupted by SIGTERM"], proc.stderr
    assert "not stopped" not in proc.stdout


def test_a_command_in_process_leaves_the_unraisable_hook_as_it_found_it():
    before = sys.unraisablehook
    ok("models")
    assert sys.unraisablehook is before


def test_strange_but_valid_files_read_right(tmp_path):
    """What is odd but well formed reads as meant: a UTF-8 byte-order mark before a CSV's
    columns, Windows line ends, an OBJ with negative (relative) indices and quads."""
    (tmp_path / "bom.csv").write_bytes("\ufefftheta_i,phi_i,theta_o,phi_o,R,G,B\r\n"
                                       "30,0,30,180,0.1,0.2,0.3\r\n".encode("utf-8"))
    t = read_table(tmp_path / "bom.csv")
    assert t.value.tolist() == [[0.1, 0.2, 0.3]] and t.valid.all()
    np.testing.assert_array_equal(t.wo[0], [-np.sin(np.radians(30.0)), 0.0, np.cos(np.radians(30.0))])
    (tmp_path / "q.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n")
    m = read_mesh(tmp_path / "q.obj")
    assert m.faces.tolist() == [[0, 1, 2], [0, 2, 3]]
