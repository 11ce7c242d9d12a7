"""The launch choice of the parallel kernels: the free cores read from the machine's idle time
less this process's CPU time (brdfviz.kernels.cores)."""

import json
import os
import subprocess
import sys
import time

import numba
import pytest

from brdfviz.kernels import brdf as kb
from brdfviz.kernels import cores


def window(seconds, others, own, cpus, idle_offset=0.0):
    """Two snapshots ``seconds`` apart in which other processes took ``others`` cores and
    this one ``own`` cores of ``cpus``; the idle time is the rest (plus ``idle_offset``)."""
    idle = (cpus - others - own) * seconds + idle_offset
    return (10.0, 500.0, 3.0), (10.0 + seconds, 500.0 + idle, 3.0 + own * seconds)


class TestCoresFreeBetween:
    @pytest.mark.parametrize("cpus", [1, 2, 8])
    def test_quiet_machine_gives_every_core(self, cpus):
        assert cores.cores_free_between(*window(0.1, 0, 0, cpus), cpus) == cpus

    @pytest.mark.parametrize("cpus", [2, 8])
    def test_this_process_never_counts(self, cpus):
        """numba's and Dr.Jit's workers spin after a launch: this process's own CPU time,
        however many cores it took, is not another process's."""
        for own in (0.5, 1.0, cpus - 0.2, cpus):
            assert cores.cores_free_between(*window(0.1, 0, own, cpus), cpus) == cpus

    @pytest.mark.parametrize("cpus", [2, 8])
    def test_a_busy_core_is_not_free(self, cpus):
        for own in (0.0, 0.9):
            assert cores.cores_free_between(*window(0.1, 1.0, own, cpus), cpus) == cpus - 1

    @pytest.mark.parametrize("cpus", [1, 2, 8])
    def test_a_full_machine_leaves_one_thread(self, cpus):
        for others, own in ((cpus, 0), (cpus - 0.3, 0.3), (3 * cpus, 0)):
            before, after = window(0.1, others, own, cpus)
            after = (after[0], max(after[1], before[1]), after[2])   # idle never falls
            assert cores.cores_free_between(before, after, cpus) == 1

    def test_rounds_to_the_nearest_core(self):
        assert cores.cores_free_between(*window(0.2, 0.4, 0.5, 2), 2) == 2
        assert cores.cores_free_between(*window(0.2, 0.6, 0.5, 2), 2) == 1
        assert cores.cores_free_between(*window(0.2, 2.6, 0, 8), 8) == 5

    def test_idle_rounding_above_the_window_is_every_core(self):
        """/proc/uptime prints hundredths: over a short window the idle time can exceed
        cpus times the window."""
        assert cores.cores_free_between(*window(0.1, 0, 0, 2, idle_offset=0.01), 2) == 2

    def test_no_idle_time_or_no_window_counts_every_core(self):
        before, after = window(0.1, 2, 0, 2)
        assert cores.cores_free_between((before[0], None, before[2]), after, 2) == 2
        assert cores.cores_free_between(before, (after[0], None, after[2]), 2) == 2
        assert cores.cores_free_between(after, after, 2) == 2
        assert cores.cores_free_between(after, before, 2) == 2


def test_snapshot_reads_the_machine_and_this_process():
    """The idle time agrees with /proc/stat's idle field (an independent file, in clock
    ticks), and the machine's busy time holds this process's own CPU time."""
    if not os.path.exists("/proc/uptime"):
        pytest.skip("no /proc/uptime")
    t0, idle0, own0 = cores.snapshot()
    with open("/proc/stat") as fh:
        ticks = int(fh.readline().split()[4]) / os.sysconf("SC_CLK_TCK")
    t1, idle1, own1 = cores.snapshot()
    cpus = os.cpu_count()
    assert idle0 - 0.01 <= ticks <= idle1 + 0.01 + cpus * (t1 - t0)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:       # this thread busy for the window
        pass
    t2, idle2, own2 = cores.snapshot()
    assert own2 - own1 > 0
    assert cpus * (t2 - t1) - (idle2 - idle1) >= (own2 - own1) - 0.02


def test_a_busy_loop_takes_a_core():
    """With another process spinning, the reading finds at most every core but one free
    (other load on a shared machine only takes more)."""
    if not os.path.exists("/proc/uptime"):
        pytest.skip("no /proc/uptime")
    cpus = os.cpu_count()
    busy = subprocess.Popen([sys.executable, "-c", "while 1: pass"])
    try:
        time.sleep(0.3)                 # the loop is running
        before = cores.snapshot()
        time.sleep(0.3)
        assert cores.cores_free_between(before, cores.snapshot(), cpus) <= max(1, cpus - 1)
    finally:
        busy.kill()
        busy.wait()


class FakeMachine:
    """snapshot() of a machine on which other processes take ``others`` cores; ``advance``
    moves its clock; ``reads`` counts the readings."""

    def __init__(self, cpus, others):
        self.cpus, self.others, self.now, self.idle, self.reads = cpus, others, 100.0, 0.0, 0

    def advance(self, seconds):
        self.now += seconds
        self.idle += max(self.cpus - self.others, 0.0) * seconds

    def snapshot(self):
        self.reads += 1
        return self.now, self.idle, 0.0


@pytest.fixture
def machine(monkeypatch):
    def make(cpus, others):
        fake = FakeMachine(cpus, others)
        monkeypatch.setattr(cores, "snapshot", fake.snapshot)
        monkeypatch.setattr(cores, "monotonic", lambda: fake.now)
        monkeypatch.setattr(cores.os, "cpu_count", lambda: cpus)
        monkeypatch.setattr(cores, "_last", [fake.snapshot(), cpus])
        fake.reads = 0
        return fake
    return make


def test_one_thread_until_the_first_window():
    """Right after the import there is no window to read: a launch takes one thread, the
    choice that never runs below the one-thread rate."""
    code = ("from brdfviz.kernels import cores; "
            "print(cores._last[1], cores._last[0][0] <= cores.monotonic())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.split() == ["1", "True"]


def test_free_cores_reads_again_after_a_window(machine):
    """Launches within WINDOW of the last reading take its verdict; the first after it
    averages the others' use over the whole time since."""
    fake = machine(2, 1.0)
    fake.advance(cores.WINDOW * 0.5)
    assert cores.free_cores() == 2            # the verdict of the last reading (every core)
    fake.advance(cores.WINDOW * 0.6)
    assert cores.free_cores() == 1            # 1.1 windows of a busy core
    fake.advance(cores.WINDOW * 0.9)
    assert cores.free_cores() == 1
    fake.others = 0.0
    fake.advance(cores.WINDOW * 3)            # 3.9 windows since, 0.9 of them busy
    assert cores.free_cores() == 2
    assert fake.reads == 2


def test_launch_choice(machine):
    """The calling thread alone below PARALLEL_ROWS, without a reading; above, all of
    numba's threads on a quiet machine in dynamic chunks, and one thread (static) when
    other processes hold every core but one."""
    threads = numba.get_num_threads()
    fake = machine(threads, 0.0)
    fake.advance(cores.WINDOW * 1.5)
    assert cores.launch_choice(cores.PARALLEL_ROWS - 1) == {"parallel": False, "threads": 1,
                                                            "chunk": 0}
    assert fake.reads == 0
    assert cores.launch_choice(cores.PARALLEL_ROWS) == {
        "parallel": True, "threads": threads, "chunk": cores.CHUNK if threads > 1 else 0}
    fake.others = threads - 1.0
    fake.advance(cores.WINDOW * 1.5)
    assert cores.launch_choice(10 ** 6) == {"parallel": True, "threads": 1, "chunk": 0}
    fake.others = 3.0 * threads
    fake.advance(cores.WINDOW * 1.5)
    assert cores.launch_choice(10 ** 6)["threads"] == 1


def test_launch_choice_is_capped_by_numba_threads(machine):
    fake = machine(64, 0.0)
    fake.advance(cores.WINDOW * 1.5)
    assert cores.launch_choice(cores.PARALLEL_ROWS)["threads"] == numba.get_num_threads()


def test_launched_sets_and_restores_numba():
    threads, chunk = numba.get_num_threads(), numba.get_parallel_chunksize()
    with cores.launched({"parallel": True, "threads": 1, "chunk": 3}):
        assert (numba.get_num_threads(), numba.get_parallel_chunksize()) == (1, 3)
    assert (numba.get_num_threads(), numba.get_parallel_chunksize()) == (threads, chunk)
    with pytest.raises(RuntimeError):
        with cores.launched({"parallel": True, "threads": 1, "chunk": 0}):
            raise RuntimeError
    assert (numba.get_num_threads(), numba.get_parallel_chunksize()) == (threads, chunk)


def test_the_kernels_keep_the_names_callers_use():
    for name in ("launch_choice", "launched", "PARALLEL_ROWS", "CHUNK"):
        assert getattr(kb, name) is getattr(cores, name)


def test_bench_busy_runs(tmp_path):
    """benchmarks/bench_busy.py's rows, on a few pairs without the peer: every row has a
    rate, and the library's launches are counted (the warm-up and each turn)."""
    script = os.path.join(os.path.dirname(__file__), os.pardir, "benchmarks", "bench_busy.py")
    out = tmp_path / "busy.json"
    subprocess.run([sys.executable, script, "--n", "20000", "--repeat", "2", "--no-peer",
                    "--conditions", "quiet", "--json", str(out)], check=True,
                   capture_output=True, timeout=300)
    (res,) = json.loads(out.read_text())
    assert res["condition"] == "quiet"
    assert set(res["rates"]) == {"library", "1 thread", "1 thread, again", "all threads"}
    assert all(r > 0 for r in res["rates"].values())
    assert sum(res["picks"].values()) >= 3
    assert all(1 <= int(t) <= (os.cpu_count() or 1) for t in res["picks"])


# ---- numba's threading layer and the one-launch-at-a-time lock ------------------------------

def _python(code, **env):
    """Run ``code`` in a fresh interpreter with ``env`` added to the environment and without
    the user's layer variables unless ``env`` gives them: (return code, stdout, stderr). An
    abort of the process (SIGABRT) fails the caller's test, not pytest."""
    base = {k: v for k, v in os.environ.items() if k not in cores.USER_LAYER}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300, env={**base, **env})
    return p.returncode, p.stdout, p.stderr


#: two Python threads, started together, each evaluate a model large enough for a parallel
#: launch (and the ray-sphere intersection) several times; prints the layer and the largest
#: difference from the numpy references. argv[1] == "unguarded" drops the lock.
_TWO_THREADS = r"""
import sys, threading
from contextlib import nullcontext
import numpy as np
from brdfviz import make_brdf
from brdfviz.kernels import cores
from brdfviz.kernels.sphere import intersect_kernel
from brdfviz.sphere import intersect_numpy
if sys.argv[1:] == ["unguarded"]:
    cores._GUARD[:] = [nullcontext()]
n = 2 * cores.PARALLEL_ROWS + 7
rng = np.random.default_rng(3)
def unit(a):
    return a / np.linalg.norm(a, axis=-1, keepdims=True)
wi, wo = (unit(np.abs(rng.normal(size=(n, 3)))) for _ in range(2))
m = make_brdf("cook-torrance", distribution="ggx", alpha=0.3, fresnel="schlick", f0=0.9)
want = m.f(wi, wo, backend="numpy")
origins = rng.normal(size=(n, 3)) * 0.1 + [0.0, 0.0, -5.0]
dirs = unit(rng.normal(size=(n, 3)) * 0.2 + [0.0, 0.0, 1.0])
centers, radii = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 1.0]]), np.array([1.0, 0.5])
t_want, i_want = intersect_numpy(origins, dirs, centers, radii)
m.f(wi, wo, backend="numba")                     # compiled or loaded before the race
intersect_kernel(origins, dirs, centers, radii)
start, errors = threading.Barrier(2), []
def work():
    start.wait()
    for _ in range(25):
        errors.append(float(np.max(np.abs(m.f(wi, wo, backend="numba") - want))))
        t, i = intersect_kernel(origins, dirs, centers, radii)
        hit = np.isfinite(t_want)
        errors.append(float(np.max(np.abs(t - t_want)[hit])) + float(np.any(i != i_want)))
threads = [threading.Thread(target=work) for _ in range(2)]
for t in threads:
    t.start()
for t in threads:
    t.join()
print(cores.layer()[0], len(errors), max(errors))
"""


def test_two_threads_launch_at_once_with_right_values():
    """Two Python threads launching parallel kernels at once (the explorer's render pools,
    a user's thread pool) finish with the numpy references' values, with the launch lock and
    without it: the kernels run in bands on threads of ours, no parallel region of numba's
    (whose workqueue layer aborts the process when two launches meet, as it did here while
    the ray-sphere intersection was a ``prange`` loop)."""
    for script in (_TWO_THREADS, _TWO_THREADS.replace("sys.argv[1:]", "['unguarded']")):
        code, out, err = _python(script)
        assert code == 0, err[-2000:]
        layer, count, worst = out.split()
        assert (layer, int(count)) == ("workqueue", 100)
        assert float(worst) < 1e-9


#: as _TWO_THREADS for the rasterizer's frames (512², its band and fused kernels)
_TWO_RASTERS = r"""
import dataclasses, sys, threading
from contextlib import nullcontext
import numpy as np
from brdfviz.kernels import cores
from brdfviz.raster import RasterScene
from brdfviz.scene import default_scene_path
from brdfviz.scene_file import load_scene
if sys.argv[1:] == ["unguarded"]:
    cores._GUARD[:] = [nullcontext()]
s = load_scene(default_scene_path())
s = dataclasses.replace(s, camera=dataclasses.replace(s.camera, width=512, height=512))
scene = RasterScene(s)
want = {k: scene.render(k) for k in ("phong", "gouraud")}
start, same = threading.Barrier(2), []
def work():
    start.wait()
    for _ in range(6):
        for k, image in want.items():
            same.append(bool(np.array_equal(scene.render(k), image)))
threads = [threading.Thread(target=work) for _ in range(2)]
for t in threads:
    t.start()
for t in threads:
    t.join()
print(cores.layer()[0], len(same), all(same), float((want["phong"] > 0).mean()))
"""


def test_two_threads_render_rasters_at_once():
    """Two threads rendering one RasterScene get the frames of one, with the launch lock and
    without it: the scene's own lock keeps one frame at a time (a frame writes the arrays the
    scene keeps, and the BRDF kernel's launches of the staged path, the default scene's
    material being a sum, write its scratch)."""
    for code in (_TWO_RASTERS, _TWO_RASTERS.replace("sys.argv[1:]", "['unguarded']")):
        code, out, err = _python(code)
        assert code == 0, err[-2000:]
        layer, count, same, covered = out.split()
        assert (layer, int(count), same) == ("workqueue", 24, "True")
        assert float(covered) > 0.1                    # not a blank frame


_LAYER = "from brdfviz.kernels import cores; print(*cores.layer(), type(cores.guard()).__name__)"


def test_the_layer_is_the_documented_one():
    """brdfviz's processes run numba's LAYER, named in the module docstring, with the lock."""
    assert cores.LAYER == "workqueue" and "``workqueue``" in cores.__doc__
    code, out, err = _python(_LAYER)
    assert code == 0, err
    assert out.split() == ["workqueue", "brdfviz", "RLock"]


@pytest.mark.parametrize("start", [
    "from brdfviz.explorer.app import kernel_threads; kernel_threads()",
    "from brdfviz.bench.timing import machine; machine()",
])
def test_code_that_starts_numba_takes_the_layer(start):
    """The library's code that starts numba's threads itself (not through a kernel) chooses
    the layer first."""
    code, out, err = _python(f"{start}; {_LAYER}")
    assert code == 0, err
    assert out.split() == ["workqueue", "brdfviz", "RLock"]


@pytest.mark.parametrize("env, code, want", [
    ({"NUMBA_THREADING_LAYER": "omp"}, _LAYER, ["omp", "user", "nullcontext"]),
    ({"NUMBA_THREADING_LAYER": "workqueue"}, _LAYER, ["workqueue", "user", "RLock"]),
    ({"NUMBA_THREADING_LAYER_PRIORITY": "omp workqueue tbb"}, _LAYER,
     ["omp", "user", "nullcontext"]),
    ({}, "import numba; numba.config.THREADING_LAYER = 'omp'; " + _LAYER,
     ["omp", "user", "nullcontext"]),
    ({}, "import numba; numba.get_num_threads(); " + _LAYER,      # threads already running
     [None, "started", "nullcontext"]),
])
def test_a_users_layer_wins(env, code, want):
    """A layer the user chose (environment or numba.config) or that numba already started
    is kept; the lock is taken only under workqueue."""
    rc, out, err = _python(code, **env)
    assert rc == 0, err
    got = out.split()
    if want[0] is None:             # numba's own default: whichever it started, not ours
        want = [got[0], *want[1:]] if got[0] != "workqueue" else want
    assert got == want


class TestChooseLayer:
    def test_sets_the_layer_on_a_default_config(self, monkeypatch):
        from types import SimpleNamespace

        from numba.np.ufunc import parallel
        monkeypatch.setattr(parallel, "_is_initialized", False)
        config = SimpleNamespace(THREADING_LAYER="default")
        assert cores.choose_layer({}, config) == "brdfviz"
        assert config.THREADING_LAYER == cores.LAYER

    @pytest.mark.parametrize("environ, layer", [({"NUMBA_THREADING_LAYER": "tbb"}, "default"),
                                                ({}, "omp"), ({}, "threadsafe")])
    def test_never_overwrites_the_users(self, environ, layer):
        from types import SimpleNamespace
        config = SimpleNamespace(THREADING_LAYER=layer)
        assert cores.choose_layer(environ, config) == "user"
        assert config.THREADING_LAYER == layer
