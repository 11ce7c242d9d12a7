"""The interactive lobe window under a virtual X display (Xvfb): sliders for θi and the
model parameters, moved from code, change the picture.

The window runs in a subprocess with DISPLAY set, so the off-screen window class that other
tests select in this process does not interfere."""

import os
import shutil
import subprocess
import sys
import textwrap
import time

import pytest

SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    from brdfviz import make_brdf
    from brdfviz.plots.lobe import LobeWindow
    w = LobeWindow([make_brdf("phong-normalized", reflectance=0.2, specular=0.6, n=40),
                    make_brdf("cook-torrance", alpha=0.3)], ["a", "b"], theta_i=30,
                   resolution=16, size=(400, 360))
    w.open()
    before = w.screenshot()
    w.set_value("theta_i", 70)
    after = w.screenshot()
    w.set_value("m1.n", 400)
    sharper = w.screenshot()
    w.set_value("m1.specular", 0.95)        # refused: reflectance + specular > 1
    cls = w.plotter.render_window.GetClassName()
    print(json.dumps({"sliders": list(w.sliders), "class": cls, "shape": list(before.shape),
                      "theta": float(w.theta_i), "n": float(w.brdfs[0].n),
                      "changed": float(np.abs(before.astype(int) - after).mean()),
                      "changed_n": float(np.abs(after.astype(int) - sharper).mean()),
                      "message": w.message}))
    w.close()
""")


@pytest.fixture(scope="module")
def xvfb():
    if shutil.which("Xvfb") is None:
        pytest.skip("the Xvfb binary is missing (apt-get install xvfb)")
    for number in range(87, 120):
        if not os.path.exists(f"/tmp/.X11-unix/X{number}") and \
                not os.path.exists(f"/tmp/.X{number}-lock"):
            break
    proc = subprocess.Popen(["Xvfb", f":{number}", "-screen", "0", "800x600x24", "-nolisten",
                             "tcp"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 10
    while not os.path.exists(f"/tmp/.X11-unix/X{number}"):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"Xvfb :{number} did not start")
        time.sleep(0.05)
    yield f":{number}"
    proc.terminate()
    proc.wait(timeout=10)


def test_slider_moved_from_code_changes_the_window(xvfb):
    import json
    env = {**os.environ, "DISPLAY": xvfb}
    env.pop("VTK_DEFAULT_OPENGL_WINDOW", None)
    res = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout.strip().splitlines()[-1])
    assert data["class"] == "vtkXOpenGLRenderWindow"
    assert data["shape"] == [360, 400, 3]
    assert data["sliders"][:2] == ["theta_i", "m1.reflectance"]
    assert {"m1.n", "m2.alpha"} <= set(data["sliders"])
    assert data["theta"] == 70 and data["n"] == pytest.approx(400)
    assert data["changed"] > 0.5 and data["changed_n"] > 0.1
    assert "not applied" in data["message"] and "> 1" in data["message"]
