"""Milliseconds from a slider step in the browser to the redrawn lit sphere and 3D lobe of
``brdfviz explore``, against the same work done by the library directly.

    python benchmarks/bench_explore.py [--repeat 15] [--material FILE.toml] [--cold]
                                       [--trace] [--overlap auto|1|0|both] [--json out.json]
    NUMBA_NUM_THREADS=2 python benchmarks/bench_explore.py ...   # the kernels on two threads

1. Starts the real command (``brdfviz explore --no-browser``, listening on 127.0.0.1, a free
   port) and opens its page in headless Chromium (Debian's ``chromium``, driven by
   Playwright), as a user's browser would.
2. For each light type (directional, point, spot) it moves a slider of the material (the
   ``alpha`` of its glossy lobe, one keyboard step, the browser's own keydown) ``repeat``
   times, waiting for every view to be drawn between steps (each step is a warm redraw, not
   one of a burst). In the page it times, from the keydown, the moment the new sphere image
   (256², a PNG) has loaded and the moment the new lobe image (the remote view's JPEG of the
   off-screen VTK window) has loaded. The server's own time for each view (from its job's
   start to its image sent) is read from the page's state. The lobe's mesh comes first, then
   the sphere is computed while the lobe renders; "both" is the later of the two images, the
   time a step takes to redraw the pair.
3. The peer, in this process: :func:`brdfviz.explorer.views.sphere_png` (``render_sphere``,
   sRGB encoding, PNG) and :func:`~brdfviz.explorer.lobe3d.live_lobe_mesh` +
   :class:`~brdfviz.explorer.lobe3d.LiveLobe` update, render and read-back + JPEG, for the
   same material, light and sizes: what the page adds is the ratio (for "both", against the
   sphere's and the lobe's work one after the other).
   ``--trace``: the server writes its trace (``BRDFVIZ_EXPLORE_TRACE``) and each step of the
   two redraws is timed, from the keydown through the server's receipt of the message, the
   job's queue and computation, the send, to the image in the page and decoded.
``BRDFVIZ_EXPLORE_OVERLAP=1`` (or 0) makes the server draw the sphere beside the lobe's
render always (or never), whatever the load (:func:`brdfviz.explorer.app.core_free`);
``--overlap both`` measures the two, one after the other in the same run.
The server runs numba's kernels on one thread unless ``NUMBA_NUM_THREADS`` is set
(:func:`brdfviz.explorer.app.kernel_threads`); the variable reaches the server and the peer
alike, so running the script with and without it compares the two.

4. ``--cold``: the command's start-up with an empty ``NUMBA_CACHE_DIR`` (every kernel
   compiled) and with the cache warm: seconds to the printed URL and to a page with every
   view drawn.

Medians (and the 90th percentile) over the steps; the load average is printed before and
after (the machine is shared: a busy core slows the parallel kernels most).
"""

import argparse
import json
import os
import queue
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--disable-extensions"]

# in the page: time from the next keydown to the load of the next sphere and lobe images
WATCH = """() => {
  const out = window.__bench = {t0: null, sphere: null, lobe: null, origin: performance.timeOrigin};
  const watch = (img, key) => {
    const obs = new MutationObserver(() => {
      obs.disconnect();
      out[key + '_src'] = performance.now();
      img.addEventListener('load', () => { out[key] = performance.now(); }, {once: true});
    });
    obs.observe(img, {attributes: true, attributeFilter: ['src']});
  };
  watch(document.querySelector('#view-sphere_a'), 'sphere');
  watch(document.querySelector('#view-lobe img'), 'lobe');
  document.addEventListener('keydown', () => { if (out.t0 === null) out.t0 = performance.now(); },
                            {capture: true, once: true});
}"""
DONE = "() => window.__bench.sphere !== null && window.__bench.lobe !== null"
IDLE = "() => window.trame && window.trame.state && window.trame.state.get('busy') === false"


def brdfviz_command():
    exe = Path(sys.executable).with_name("brdfviz")
    return [str(exe)] if exe.exists() else [sys.executable, "-c",
                                             "from brdfviz_cli.main import cli; cli()"]


def start_server(args, env=None):
    """(process, url, seconds to the URL) of ``brdfviz explore ARGS``."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(brdfviz_command() + ["explore", "--no-browser", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env=env)
    lines = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
    deadline = time.monotonic() + 900
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            m = re.match(r"open (http://\S+)", lines.get(timeout=0.5))
        except queue.Empty:
            continue
        if m:
            return proc, m.group(1), time.perf_counter() - t0
    proc.kill()
    raise SystemExit("brdfviz explore did not start")


def open_page(p, url, profile):
    context = p.chromium.launch_persistent_context(
        profile, executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True,
        viewport={"width": 1680, "height": 1400})
    page = context.new_page()
    page.set_default_timeout(600000)
    page.goto(url)
    page.wait_for_selector("#view-lobe img", state="attached")
    wait_idle(page)
    return context, page


def wait_idle(page):
    page.wait_for_timeout(300)
    page.wait_for_function(IDLE)


def slider_thumb(page, ident):
    return page.locator(f"[id='{ident}']").locator(
        "xpath=ancestor::div[contains(@class,'v-slider')][1]//div[@role='slider']")


def alpha_path(spec):
    if spec["model"] == "sum":
        for i, c in enumerate(spec["components"]):
            if "alpha" in c or c["model"] in ("cook-torrance", "ward"):
                return f"c{i + 1}.alpha"
    return "alpha"


#: the steps of a redraw in the server's trace (--trace), each timed from the one before:
#: (name in the table, event that ends it); the first from the keydown
SPHERE_STEPS = (("to the server", "receive trame.trigger"), ("job queued", "submit sphere_a"),
                ("job started", "start sphere_a"), ("computed", "end sphere_a"),
                ("result taken", "job done sphere_a"), ("state sent", "sent sphere_a"),
                ("to the img", "@sphere_src"), ("decoded", "@sphere"))
LOBE_STEPS = (("to the server", "receive trame.trigger"), ("job queued", "submit lobe"),
              ("job started", "start lobe"), ("geometry", "end lobe"),
              ("result taken", "job done lobe"), ("normals", "lobe normals"),
              ("VTK scene", "lobe updated"),
              ("rendered", "lobe rendered"), ("JPEG", "lobe encoded"),
              ("to the img", "@lobe_src"), ("decoded", "@lobe"))


def trace_steps(trace, r, steps):
    """Milliseconds of each of ``steps`` in one slider step (``r``: the page's times), from
    the server's trace file; None where an event is missing."""
    t0 = r["origin"] + r["t0"]
    events = []
    for line in Path(trace).read_text().splitlines():
        t, _, event = line.split(" ", 2)
        if t0 - 5 <= 1e3 * float(t) <= t0 + 5000:
            events.append((1e3 * float(t), event))
    out, last = [], t0
    for _, marker in steps:
        if marker.startswith("@"):
            t = r["origin"] + r[marker[1:]]
        else:
            t = next((t for t, e in events if t >= last - 0.05 and e.startswith(marker)), None)
        if t is None:
            out.append(None)
            continue
        out.append(t - last)
        last = t
    return out


def browser_steps(page, ident, repeat, direction, trace=None):
    """[(sphere ms, lobe ms, server sphere ms, server lobe ms, sphere steps, lobe steps)] of
    ``repeat`` slider steps (the steps from ``trace``, the server's trace file, if given)."""
    thumb = slider_thumb(page, ident)
    out = []
    for k in range(repeat):
        page.evaluate(WATCH)
        thumb.focus()
        page.keyboard.press(direction if k % 2 == 0 else
                            {"ArrowRight": "ArrowLeft", "ArrowLeft": "ArrowRight"}[direction])
        page.wait_for_function(DONE)
        r = page.evaluate("window.__bench")
        wait_idle(page)
        server = page.evaluate("window.trame.state.get('timings')")
        out.append((r["sphere"] - r["t0"], r["lobe"] - r["t0"], server["sphere_a"],
                    server["lobe"],
                    trace and trace_steps(trace, r, SPHERE_STEPS),
                    trace and trace_steps(trace, r, LOBE_STEPS)))
    return out


def peer_times(spec, kind, repeat):
    """(sphere ms, lobe ms) medians of the library doing a view's work directly: the sphere's
    render, sRGB encoding and PNG; the lobe's mesh (:func:`live_lobe_mesh`), the update of the
    VTK scene, its render and read-back and the JPEG."""
    from brdfviz.explorer import controls, views
    from brdfviz.explorer.app import (LOBE_JPEG_QUALITY, LOBE_RESOLUTION, LOBE_SIZE,
                                      SPHERE_SIZE, kernel_threads)
    from brdfviz.explorer.lobe3d import LiveLobe, live_lobe_mesh
    kernel_threads()                        # numba's threads as the server's fast lane has them
    brdf = controls.build(spec)
    scene = views.sphere_scene(SPHERE_SIZE)
    light = views.SphereLight(kind=kind)
    live = LiveLobe(LOBE_SIZE)
    times = []
    for k in range(repeat + 1):
        b = brdf.replace() if k % 2 else brdf
        t0 = time.perf_counter()
        views.sphere_png(scene, b, light)
        t1 = time.perf_counter()
        live.update([live_lobe_mesh(b, 45.0 + (k % 2), resolution=LOBE_RESOLUTION)], ["m"])
        views.encode_jpeg(live.frame(), LOBE_JPEG_QUALITY)
        t2 = time.perf_counter()
        if k:
            times.append((1e3 * (t1 - t0), 1e3 * (t2 - t1)))
    live.close()
    return np.median(np.array(times), axis=0)


def print_breakdown(breakdown):
    """Print (and return) the median of each step of the sphere's and the lobe's redraw,
    per light."""
    out = {}
    for k, (view, steps) in enumerate((("sphere 256²", SPHERE_STEPS),
                                      ("lobe", LOBE_STEPS))):
        print(f"{view}, each step from the one before (median ms; the first from the keydown):")
        print(f"  {'light':<12}" + "".join(f"{name:>14}" for name, _ in steps))
        for kind, rows in breakdown.items():
            med = []
            for j in range(len(steps)):
                vals = [r[k][j] for r in rows if r[k] and r[k][j] is not None]
                med.append(float(np.median(vals)) if vals else None)
            out.setdefault(view, {})[kind] = dict(zip((n for n, _ in steps), med))
            print(f"  {kind:<12}" + "".join(f"{'-' if m is None else f'{m:.1f}':>14}"
                                            for m in med))
    return out


def cold_start(tables, material):
    out = {}
    for label, cache in (("empty NUMBA_CACHE_DIR", tempfile.mkdtemp()), ("warm cache", None)):
        env = dict(os.environ)
        if cache:
            env["NUMBA_CACHE_DIR"] = cache
        t0 = time.perf_counter()
        proc, url, to_url = start_server(["--tables", tables, material], env)
        with sync_playwright() as p, tempfile.TemporaryDirectory() as profile:
            context, page = open_page(p, url, profile)
            page.wait_for_function("() => (window.trame.state.get('ver') || {}).albedo >= 1")
            wait_idle(page)
            out[label] = {"url_s": to_url, "page_s": time.perf_counter() - t0}
            context.close()
        proc.terminate()
        proc.wait(timeout=30)
    return out


def browser_run(a, ident, tables, env):
    """({light: medians}, {light: trace steps} or {}) of one server started with ``env``."""
    trace = None
    if a.trace:
        trace = os.path.join(tempfile.mkdtemp(), "trace.txt")
        env = dict(env, BRDFVIZ_EXPLORE_TRACE=trace)
    proc, url, _ = start_server(["--tables", tables, a.material], env)
    lights, breakdown = {}, {}
    try:
        with sync_playwright() as p, tempfile.TemporaryDirectory() as profile:
            context, page = open_page(p, url, profile)
            page.click("#tab-a")
            for kind in ("directional", "point", "spot"):
                page.evaluate("(k) => window.trame.state.set('light_kind', k)", kind)
                wait_idle(page)
                raw = browser_steps(page, ident, a.repeat, "ArrowRight", trace)
                steps = np.array([x[:4] for x in raw])
                both = steps[:, :2].max(axis=1)
                if trace:
                    breakdown[kind] = [x[4:] for x in raw]
                lights[kind] = {
                    "browser_sphere_ms": float(np.median(steps[:, 0])),
                    "browser_sphere_p90_ms": float(np.percentile(steps[:, 0], 90)),
                    "browser_lobe_ms": float(np.median(steps[:, 1])),
                    "browser_lobe_p90_ms": float(np.percentile(steps[:, 1], 90)),
                    "browser_both_ms": float(np.median(both)),
                    "browser_both_p90_ms": float(np.percentile(both, 90)),
                    "server_sphere_ms": float(np.median(steps[:, 2])),
                    "server_lobe_ms": float(np.median(steps[:, 3]))}
            context.close()
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    return lights, breakdown


def print_table(lights, peers):
    print(f"{'light':<12} {'sphere (browser)':>17} {'p90':>6} {'server':>7} {'library':>8} "
          f"{'ratio':>6} | {'lobe (browser)':>15} {'p90':>6} {'server':>7} {'library':>8} "
          f"{'ratio':>6} | {'both':>6} {'p90':>6} {'ratio':>6}")
    for kind, r in lights.items():
        sphere, lobe = peers[kind]
        print(f"{kind:<12} {r['browser_sphere_ms']:>14.1f} ms {r['browser_sphere_p90_ms']:>6.1f} "
              f"{r['server_sphere_ms']:>7.1f} {sphere:>8.1f} "
              f"{r['browser_sphere_ms'] / sphere:>6.2f} | "
              f"{r['browser_lobe_ms']:>12.1f} ms {r['browser_lobe_p90_ms']:>6.1f} "
              f"{r['server_lobe_ms']:>7.1f} {lobe:>8.1f} {r['browser_lobe_ms'] / lobe:>6.2f} | "
              f"{r['browser_both_ms']:>6.1f} {r['browser_both_p90_ms']:>6.1f} "
              f"{r['browser_both_ms'] / (sphere + lobe):>6.2f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--material", default=str(ROOT / "data" / "materials" / "plastic.toml"))
    ap.add_argument("--cold", action="store_true")
    ap.add_argument("--json")
    ap.add_argument("--trace", action="store_true",
                    help="also time each step of a redraw, from the server's trace "
                         "(BRDFVIZ_EXPLORE_TRACE) and the page")
    ap.add_argument("--overlap", choices=("auto", "1", "0", "both"), default="auto",
                    help="BRDFVIZ_EXPLORE_OVERLAP of the server (auto: as the load says; "
                         "both: a server with 1, then one with 0)")
    a = ap.parse_args()
    from brdfviz.materials import read_material
    spec = read_material(a.material)
    ident = f"a-{alpha_path(spec)}"
    load = [os.getloadavg()]
    tables = tempfile.mkdtemp()
    print(f"brdfviz explore {os.path.relpath(a.material, ROOT)}: {a.repeat} slider steps "
          f"({ident}) per light; load average {load[0][0]:.2f} {load[0][1]:.2f}")
    result = {"material": os.path.basename(a.material), "repeat": a.repeat, "modes": {}}
    modes = ("1", "0") if a.overlap == "both" else (a.overlap,)
    for mode in modes:
        env = dict(os.environ)
        if mode != "auto":
            env["BRDFVIZ_EXPLORE_OVERLAP"] = mode
        result["modes"][mode] = browser_run(a, ident, tables, env)
    peers = {kind: [float(v) for v in peer_times(spec, kind, a.repeat)]
             for kind in ("directional", "point", "spot")}
    load.append(os.getloadavg())
    for mode, (lights, breakdown) in result["modes"].items():
        print({"auto": "overlap as the load says (core_free)", "1": "sphere beside the lobe",
               "0": "sphere after the lobe"}[mode] + ":")
        print_table(lights, peers)
        if breakdown:
            print_breakdown(breakdown)
    print("browser: keydown to the new image loaded in the page (both redrawn for one step); "
          "server: the view's own time on the server, from its job's start to the image sent; "
          "library: the same work called directly (median ms); ratio: browser / library; "
          "both: keydown to the later of the two images, its ratio to the library's sphere "
          "and lobe one after the other")
    result["modes"] = {m: {"lights": v[0], "steps": v[1]} for m, v in result["modes"].items()}
    result["library"] = peers
    if a.cold:
        result["start"] = cold_start(tables, a.material)
        for label, r in result["start"].items():
            print(f"start-up, {label}: URL after {r['url_s']:.1f} s, every view drawn after "
                  f"{r['page_s']:.1f} s")
    load.append(os.getloadavg())
    result["load_average"] = [list(x) for x in load]
    print(f"load average after: {load[-1][0]:.2f} {load[-1][1]:.2f}")
    if a.json:
        Path(a.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
