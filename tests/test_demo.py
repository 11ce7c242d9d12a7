"""`brdfviz demo --out DIR`: the whole tour, every file written and described.

In a file of its own: it is the suite's longest test (minutes), so pytest-xdist can run it on
one worker while the other takes the rest.
"""

import json
import os

import numpy as np

from conftest import ok


def test_demo_writes_its_files(tmp_path):
    out = tmp_path / "out"
    result = ok("demo", "--out", out)
    core = {"README.md", "albedo.csv", "albedo.png", "lights.png", "models.json", "models.md",
            "rgb_vs_spectral.png", "sweep_glossy.png", "sweep_lambert.png"}
    wrote = [line.split("wrote ", 1)[1].strip() for line in result.output.splitlines()
             if line.startswith("wrote ")]
    assert core <= {os.path.basename(p) for p in wrote}
    readme = (out / "README.md").read_text()
    for path in wrote:                  # every file the sections wrote exists and is described
        assert os.path.getsize(path) > 0, path
        rel = os.path.relpath(path, out)
        assert rel == "README.md" or os.path.basename(rel) in readme, rel
    for png in [p for p in wrote if p.endswith(".png")]:
        assert open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n", png
    assert (out / "albedo.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = (out / "albedo.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[0] == "theta_i_deg" and "phong_R" in header and "lambert_B" in header
    assert len(lines) == 91
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    np.testing.assert_allclose(rows[:, header.index("lambert_R")], 0.8, rtol=1e-9)
    assert rows[-1, header.index("phong_R")] > 1 > rows[:, header.index("phong_normalized_R")].max()
    assert json.loads((out / "models.json").read_text())["models"][0]["name"] == "lambert"


def test_parallel_order_names_every_part_once():
    from brdfviz import demo
    from brdfviz.demo.bench import DEMO_STUDIES as STUDIES
    names = [p if isinstance(p, str) else p[0] for p in demo.PARTS if p != (".bench", "demo_bench")]
    names += [f"bench:{s}" for s in STUDIES]
    assert sorted(demo.LONGEST_FIRST) == sorted(names)
    assert len(set(names)) == len(names)
    assert demo.default_jobs() >= 1


def test_run_part_returns_what_it_wrote(tmp_path):
    """One part alone, as a process of the parallel demo runs it: the files it wrote and no
    README rows for a part of this module."""
    from brdfviz import demo
    written, rows, curves = demo.run_part("demo_lights", tmp_path)
    assert [os.path.basename(p) for p in written] == ["lights.png"]
    assert (tmp_path / "lights.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert rows == [] and curves == []


def test_curve_rows_name_each_model_and_its_method():
    from brdfviz import demo
    results = demo.demo_albedo(theta_deg=(0, 60))
    rows = demo._curve_rows(results)
    assert len(rows) == len(demo.DEMO_MODELS)
    for row, (key, label, name, _), (_, _, brdf, alb) in zip(rows, demo.DEMO_MODELS, results):
        assert row.startswith(f"| `{key}` | {label} | `{brdf.name}`: ")
        assert row.endswith(f"| {alb.method} | {alb.evaluations} |")


def test_the_longest_test_files_are_started_first():
    """The suite's order for pytest-xdist (tests/conftest.py): each named file exists, and the
    hook moves their items to the front in that order, keeping the others as collected."""
    from pathlib import Path
    from types import SimpleNamespace

    import conftest
    here = Path(conftest.__file__).parent
    names = conftest.LONGEST_FILES_FIRST
    assert len(set(names)) == len(names)
    for name in names:
        assert (here / name).is_file(), name
    items = [SimpleNamespace(path=here / n, n=k) for k, n in
             enumerate(["test_a.py", names[1], "test_b.py", names[0], names[1], "test_c.py"])]
    conftest.pytest_collection_modifyitems(items)
    assert [(i.path.name, i.n) for i in items] == [
        (names[0], 3), (names[1], 1), (names[1], 4), ("test_a.py", 0), ("test_b.py", 2),
        ("test_c.py", 5)]
