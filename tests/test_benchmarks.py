"""The benchmark scripts run (nothing else calls them, and one stayed broken unseen), and
bench_raster's peer check holds: VTK/llvmpipe and our rasterizer light the same pixels of the
benchmark sphere under each light type. No timing is asserted."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


def run(script, *args, tmp_path):
    out = tmp_path / "out.json"
    env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
    p = subprocess.run([sys.executable, str(BENCHMARKS / script), *args, "--json", str(out)],
                       capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(out.read_text())


@pytest.mark.parametrize("light", ["directional", "point", "spot", "spot:5"])
def test_bench_raster_draws_what_vtk_draws(light, tmp_path):
    result = run("bench_raster.py", "--size", "128", "--frames", "1", "--triangles", "2000",
                 "--lights", light, tmp_path=tmp_path)
    (row,) = result["rows"]
    assert row["light"] == light and row["pixels"] > 0.2 * 128 * 128
    # the pixels only one renderer lights: a few along the silhouette and the terminator
    # (8.5 % for the point and spot lights when VTK's 8-bit screenshot rounded them to black)
    assert row["coverage_mismatch"] < 0.02
    assert row["ours"]["phong"] > 0 and row["vtk"]["phong"] > 0


@pytest.mark.parametrize("light", ["sun", "spot:x", "point:2", "spot:-1"])
def test_bench_raster_refuses_a_bad_light(light, tmp_path):
    p = subprocess.run([sys.executable, str(BENCHMARKS / "bench_raster.py"), "--lights",
                        f"point,{light}", "--json", str(tmp_path / "out.json")],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and f"--lights: {light!r} is not" in p.stderr.splitlines()[-1]
    assert "Traceback" not in p.stderr and not (tmp_path / "out.json").exists()


def test_bench_startup_peer_rows_run(tmp_path):
    result = run("bench_startup.py", "--quick", "--only", "peers", "--repeat", "1",
                 tmp_path=tmp_path)
    rows = result["peers"]["raster"]["rows"]
    assert rows and all(r[f"{k}_ms"] > 0 and r[f"{k}_vtk_ms"] > 0
                        for r in rows for k in ("directional", "point", "spot"))


def test_bench_pause_runs(tmp_path):
    result = run("bench_pause.py", "--size", "128", "--triangles", "2000", "--n", "20000",
                 "--calls", "2", "--pauses", "0,0.01", "--conditions", "quiet", tmp_path=tmp_path)
    cases = {(r["pause_s"], r["case"]) for r in result["rows"]}
    assert cases == {(p, c) for p in (0.0, 0.01)
                     for c in ("raster 2k", "ggx f32, 2 threads", "ggx f32, 1 thread")}
    assert all(0 < r["median_ms"] <= r["p90_ms"] for r in result["rows"])


@pytest.mark.parametrize("args, message", [
    (["--conditions", "quiet,bsy"], "--conditions: 'bsy' is not quiet or busy"),
    (["--pauses", "0,-1"], "--pauses: '-1' is not a number of seconds >= 0"),
    (["--pauses", "nan"], "--pauses: 'nan' is not a number of seconds >= 0"),
    (["--triangles", "2k"], "--triangles: '2k' is not an integer >= 1"),
    (["--calls", "0"], "--calls: 0 is below 1")])
def test_bench_pause_refuses_bad_input(args, message, tmp_path):
    p = subprocess.run([sys.executable, str(BENCHMARKS / "bench_pause.py"), *args, "--json",
                        str(tmp_path / "out.json")], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stderr.splitlines()[-1].endswith(message)
    assert "Traceback" not in p.stderr and not (tmp_path / "out.json").exists()
