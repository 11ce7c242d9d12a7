"""What a command imports: a one-pair analytic ``brdfviz eval`` loads numpy, the one model
asked for and what evaluating it needs, nothing heavier (numba, colour-science, scipy, the table
formats, tempfile, the other commands' modules), and starts numpy's OpenBLAS with one thread; the lazy registry still lists
exactly the models the sources define, in their order. Each check runs in a fresh process, as a
user's command does."""

import ast
import json
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
BRDF_DIR = ROOT / "brdfviz" / "brdf"

#: modules a one-pair analytic eval must not import (tempfile, zipfile and the table formats
#: were imported by `brdfviz.tables` and `brdfviz.files` at their top before)
HEAVY = ("numba", "colour", "scipy", "matplotlib", "pyvista", "tempfile", "zipfile", "shutil",
         "brdfviz.tables.csv", "brdfviz.tables.merl", "brdfviz.tables.npz",
         "brdfviz.brdf.tabulated", "brdfviz.brdf.principled")

_EVAL = r"""
import contextlib, io, json, sys
from brdfviz_cli.main import cli
out = io.StringIO()
with contextlib.redirect_stdout(out):
    cli.main(["eval", *sys.argv[2:], "--json"], prog_name="brdfviz", standalone_mode=False)
heavy = json.loads(sys.argv[1])
import os
print(json.dumps({"loaded": [m for m in heavy if m in sys.modules],
                  "models": sorted(m for m in sys.modules if m.startswith("brdfviz.brdf.")),
                  "cli": sorted(m for m in sys.modules if m.startswith("brdfviz_cli.")),
                  "blas": os.environ.get("OPENBLAS_NUM_THREADS"),
                  "tasks": len(os.listdir("/proc/self/task")) if os.path.isdir("/proc/self/task")
                           else None,
                  "result": json.loads(out.getvalue())}))
"""


def fresh(code, *args, env=None):
    """The last line of stdout of ``python -c code args`` in a fresh process, as JSON."""
    environ = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    environ.update(env or {})
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         check=True, cwd=ROOT, env=environ).stdout
    return json.loads(out.strip().splitlines()[-1])


def eval_pair(*args, env=None):
    return fresh(_EVAL, json.dumps(HEAVY), *args, env=env)


class TestOnePairEval:
    @pytest.mark.parametrize("model, params, module", [
        ("cook-torrance", ["-p", "alpha=0.3", "-p", "fresnel=schlick", "-p", "f0=0.9"],
         "microfacet"),
        ("lambert", ["-p", "reflectance=0.8"], "lambert"),
    ])
    def test_imports_only_the_model_and_numpy(self, model, params, module):
        got = eval_pair(model, *params, "--wi", "30,0", "--wo", "30,180")
        assert got["loaded"] == []
        # no other command's module (brdfviz_cli.main imports a command when it runs)
        assert got["cli"] == ["brdfviz_cli.eval", "brdfviz_cli.main", "brdfviz_cli.options",
                              "brdfviz_cli.output"]
        assert f"brdfviz.brdf.{module}" in got["models"]
        # the registry imports the model modules in order up to the one asked for
        from brdfviz.brdf.registry import MODULES
        later = MODULES[MODULES.index(module) + 1:]
        assert not [m for m in later if f"brdfviz.brdf.{m}" in got["models"]]

    def test_values_are_the_library_s(self):
        import numpy as np

        from brdfviz import make_brdf
        from brdfviz.geometry import spherical_to_cartesian
        got = eval_pair("cook-torrance", "-p", "alpha=0.3", "-p", "fresnel=schlick", "-p",
                        "f0=0.9", "--wi", "30,0", "--wo", "30,180")["result"]
        m = make_brdf("cook-torrance", alpha=0.3, fresnel="schlick", f0=0.9)
        wi = spherical_to_cartesian(np.radians(30), 0.0)
        wo = spherical_to_cartesian(np.radians(30), np.radians(180))
        assert got["f_r"] == m.f(wi, wo, backend="numpy").tolist()
        assert got["f_r_cos_theta_i"] == m.f_cos(wi, wo, backend="numpy").tolist()

    def test_openblas_starts_with_one_thread_unless_the_user_chose(self):
        got = eval_pair("lambert", "--wi", "0,0", "--wo", "45,90")
        assert got["blas"] == "1"
        if got["tasks"] is not None:
            assert got["tasks"] == 1            # no OpenBLAS thread pool in the process
        assert eval_pair("lambert", "--wi", "0,0", "--wo", "45,90",
                         env={"OPENBLAS_NUM_THREADS": "2"})["blas"] == "2"

    def test_a_table_model_still_reads_its_table(self, tmp_path):
        import numpy as np

        from brdfviz import write_table
        from brdfviz.tables import Table
        w = np.array([[0.0, 0.0, 1.0]])
        write_table(Table(w, w, np.array([[0.1, 0.2, 0.3]]), np.array([True])),
                    tmp_path / "t.csv")
        got = eval_pair(str(tmp_path / "t.csv"), "--wi", "0,0", "--wo", "0,0")
        assert got["result"]["f_r"] == pytest.approx([0.1, 0.2, 0.3], rel=1e-12)
        assert "brdfviz.tables.csv" in got["loaded"]


def defined_models():
    """[(module, name), ...] of the classes decorated with ``@register`` in brdfviz/brdf/, read
    from the sources with :mod:`ast` (nothing is imported), each module's in source order."""
    out = []
    for path in sorted(BRDF_DIR.glob("*.py")):
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.ClassDef) and any(
                    isinstance(d, ast.Name) and d.id == "register" for d in node.decorator_list):
                names = [s.value.value for s in node.body if isinstance(s, ast.Assign)
                         and [getattr(t, "id", None) for t in s.targets] == ["name"]]
                assert len(names) == 1, f"{path.name}: {node.name} sets no name"
                out.append((path.stem, names[0]))
    return out


class TestRegistry:
    def test_names_are_the_models_the_sources_define_in_module_order(self):
        from brdfviz.brdf import BRDF_MODELS
        from brdfviz.brdf.registry import MODULES
        defined = defined_models()
        assert {m for m, _ in defined} == set(MODULES), "a model module missing from MODULES"
        expected = [n for m in MODULES for mod, n in defined if mod == m]
        assert list(BRDF_MODELS) == expected
        assert len(BRDF_MODELS) == len(expected)
        assert [BRDF_MODELS[n].name for n in expected] == expected

    def test_order_holds_when_a_later_module_is_imported_first(self):
        code = ("import json, brdfviz.brdf.principled, brdfviz.brdf.ward\n"
                "from brdfviz.brdf import BRDF_MODELS\n"
                "print(json.dumps(list(BRDF_MODELS)))")
        from brdfviz.brdf.registry import MODULES
        defined = defined_models()
        assert fresh(code) == [n for m in MODULES for mod, n in defined if mod == m]

    def test_a_lookup_imports_no_model_past_the_one_it_finds(self):
        code = ("import json, sys\n"
                "from brdfviz.brdf import BRDF_MODELS, make_brdf\n"
                "before = sorted(m for m in sys.modules if m.startswith('brdfviz.brdf.'))\n"
                "make_brdf('phong', p=3)\n"
                "print(json.dumps([before, 'blinn-phong' in BRDF_MODELS, sorted(m for m in "
                "sys.modules if m.startswith('brdfviz.brdf.'))]))")
        before, found, after = fresh(code)
        from brdfviz.brdf.registry import MODULES
        assert not {f"brdfviz.brdf.{m}" for m in MODULES} & set(before)
        assert found
        assert set(after) - set(before) == {"brdfviz.brdf.lambert", "brdfviz.brdf.phong"}

    def test_unknown_and_unhashable_names(self):
        from brdfviz import ParameterError
        from brdfviz.brdf import BRDF_MODELS, model_class
        assert "cook-torance" not in BRDF_MODELS
        assert ["x"] not in BRDF_MODELS
        with pytest.raises(KeyError):
            BRDF_MODELS["cook-torance"]
        assert BRDF_MODELS.get("cook-torance") is None
        with pytest.raises(ParameterError, match="did you mean 'cook-torrance'.*principled"):
            model_class("cook-torance")


def test_the_tables_package_imports_no_format_until_one_is_used():
    code = ("import json, sys, brdfviz.tables\n"
            "print(json.dumps([m for m in ('brdfviz.tables.csv', 'brdfviz.tables.merl', "
            "'brdfviz.tables.npz', 'brdfviz.files', 'tempfile', 'zipfile') "
            "if m in sys.modules]))")
    assert fresh(code) == []
