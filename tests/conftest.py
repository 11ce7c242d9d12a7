import numpy as np
import pytest
from click.testing import CliRunner

from brdfviz_cli.main import cli

from brdfviz.geometry import spherical_to_cartesian


def directions(rng, n, lower=False):
    """n random unit vectors, uniform on the upper hemisphere (or the whole sphere)."""
    z = rng.uniform(-1 if lower else 0, 1, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    return spherical_to_cartesian(np.arccos(z), phi)


def hard_pairs(dtype=np.float64):
    """Direction pairs that break naive formulas: grazing, below, opposite, normal, tiny cos."""
    tiny = 1e-300 if dtype == np.float64 else 1e-30
    g = np.sqrt(1 - tiny * tiny)
    rows = [
        ([1, 0, 0], [-1, 0, 0]),            # both exactly grazing and opposite: no half vector
        ([1, 0, 0], [0, 0, 1]),             # wi grazing
        ([0, 0, 1], [0, 1, 0]),             # wo grazing
        ([0, 0, 1], [0, 0, 1]),             # both along the normal
        ([0.6, 0, -1e-17], [0, 0, 1]),      # slightly below
        ([0, 0, 1], [0.8, 0, -1e-17]),
        ([g, 0, tiny], [-g, 0, tiny]),      # nearly opposite grazing: |wi + wo| ~ 2 tiny
        ([g, 0, tiny], [g, 0, tiny]),       # identical grazing
        ([g, 0, tiny], [0, 0, 1]),
        ([0.6, 0, 0.8], [-0.6, 0, 0.8]),    # exact mirror pair
        ([0, 0, -1], [0, 0, 1]),            # below
        ([0, 0, -1], [0, 0, -1]),
    ]
    wi = np.array([r[0] for r in rows], dtype=dtype)
    wo = np.array([r[1] for r in rows], dtype=dtype)
    return wi, wo


#: the order in which pytest-xdist's workers start the test files (--dist loadfile: a file at a
#: time, in the order of the collection, with --no-loadscope-reorder): the longest first, as
#: measured on a first run with an empty numba cache, so that no long file starts last and keeps
#: one worker busy while the other has nothing left to do. The demo's test leads: it is the
#: longest, and its processes compile the kernels the demo needs into the shared cache while the
#: other worker runs the files that compile kernels only tests use (the spectral, float32 and
#: fused variants). The explorer's tests come after those: started second, they compiled the
#: sphere's and the rasterizer's kernels at the moment the demo's processes compiled the same
#: ones (a cold suite took 323-328 s; with this order 308 s, the demo's test 96 s instead of 135 s)
LONGEST_FILES_FIRST = ("test_demo.py", "test_kernels.py", "test_raster_fused.py",
                       "test_sampling.py", "test_explore.py", "test_readme.py",
                       "test_check.py", "test_tables.py", "test_bench.py", "test_campaign.py",
                       "test_fit.py", "test_fuzz.py", "test_raster.py", "test_benchmarks.py",
                       "test_tabulated.py", "test_radiometry.py")


def pytest_collection_modifyitems(items):
    """The items of :data:`LONGEST_FILES_FIRST` first, in that order; the rest as collected."""
    rank = {name: k for k, name in enumerate(LONGEST_FILES_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


def run(*args):
    """The command line through click's runner, exceptions caught."""
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=True)


def ok(*args):
    result = run(*args)
    assert result.exit_code == 0, (result.output, result.exception)
    return result


def assert_one_line_error(result, *fragments):
    """Exit status 2, exactly one line on stderr, no traceback, the fragments in it."""
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        f"uncaught {result.exception!r}"
    assert result.exit_code == 2, (result.exit_code, result.output)
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("brdfviz: error: "), lines[0]
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment.lower() in lines[0].lower(), (fragment, lines[0])
    return lines[0]
