"""The explorer as a trame application: the page (Vue 3 and Vuetify 3, through trame-vuetify),
its state, and the work that redraws the views when the state changes.

Threads: trame runs an asyncio event loop; the page's messages, the VTK window of the 3D
lobe (:class:`~brdfviz.explorer.lobe3d.LiveLobe`, shown by trame-vtk's remote view: the
server renders, the page shows the image and sends the mouse back) and the state all live on
that loop's thread, which therefore computes little else. The views are computed in two
lanes (:data:`LANES`), each on a worker thread of its own: the fast lane (the lit spheres,
the lobe's geometry, the rasterizer) runs every numba kernel of the explorer, so numba's
parallel kernels are never entered from two threads at once (the workqueue layer that
:mod:`brdfviz.kernels.cores` chooses does not allow it, and its lock would make the lanes
wait); the slow lane (the polar plot, the slices and the albedo curve, drawn by
matplotlib, and the numbers, all with the models' numpy references) waits while the fast lane
has work, so that a slow plot does not hold back the next sphere (a matplotlib figure with
its constrained layout takes 0.1-0.5 s here; the albedo curve is computed three angles at a
time).

Redraws: a change marks the views that depend on it; each lane draws its marked views in the
order of :data:`ORDER` (the lobe and the lit sphere first, the albedo curve last), each from
the values of the moment it starts, reading the page's messages between views, so a slider
dragged faster than the views can follow costs one redraw per view, with the latest values,
not one per message. The first view of the idle fast lane starts on its worker at once,
while the page's message is still being answered. The lobe's mesh (a few ms) is computed
first; the lobe is then rendered on the loop's thread, encoded as JPEG and handed straight
to the remote view (:meth:`Explorer._send_lobe`). While a core is free (:func:`core_free`)
the sphere's job starts on the worker as soon as the mesh is done and runs beside the lobe's
normals and render (VTK releases the GIL while it renders and the numba kernels release it
while they run); its image follows as soon as the loop is free. On a busy machine the
sphere starts once the lobe is sent. Each image is sent before the lane's next job starts (a
job holding the GIL would hold the message back by a switch interval at every step of the
send).

Files: the page can read nothing but the tables of the start-up directory
(:class:`~brdfviz.explorer.tables.TableDirectory`), chosen by name; a material and the views
are saved through the browser (a download), not on the server.
"""

import asyncio
import base64
import contextlib
from concurrent.futures import ThreadPoolExecutor
import math
import sys
import time
import traceback
import warnings

from ..errors import BrdfvizError, ParameterError
from . import controls as ctl
from .tables import TableDirectory
from .views import ALBEDO_THETA_DEG, LIGHT_TYPES, SHADINGS, SphereLight

__all__ = ["Explorer", "ORDER", "LOBE_RESOLUTION", "SPHERE_SIZE"]

#: the views, in the order they are redrawn
ORDER = ("lobe", "sphere_a", "raster", "sphere_b", "polar", "read_a", "read_b", "slice_a",
         "slice_b", "albedo")
#: the views of each lane (a worker thread each): the views a change is judged by and every
#: numba kernel in "fast", the plots and numbers (matplotlib, numpy) in "slow"
LANES = {"fast": ("lobe", "sphere_a", "raster", "sphere_b"),
         "slow": ("polar", "read_a", "read_b", "slice_a", "slice_b", "albedo")}
LOBE_JPEG_QUALITY = 95      #: the lobe image after a change (no chroma subsampling)
#: seconds the next views wait after the lobe and the sphere are sent, left to the browser to
#: decode and show them (on two cores the next view's job took the core the page needed)
PAGE_TIME_S = 0.03
#: the least time between two lobe images: a newer one reaching the page while it still
#: loads the one before cancels that load (a failed request in the page's log); a slider
#: dragged fast shows the lobe at 10 frames a second, as fast as it is drawn here when busy
LOBE_GAP_S = 0.1
LOBE_RESOLUTION = 64        #: rings of the 3D lobe (as the lobe window's sliders use)
SPHERE_SIZE = 256           #: pixels per side of the lit spheres
LOBE_SIZE = (560, 440)
ALBEDO_CHUNK = 3            #: incidence angles of the albedo curve computed at a time

#: which views a change of each state variable redraws
DEPENDS = {
    "theta_i": ("lobe", "polar", "read_a", "read_b", "albedo"),
    "phi_i": ("lobe", "polar", "read_a", "read_b"),
    "lobe_log": ("lobe", "polar"), "lobe_cos": ("lobe", "polar"), "lobe_res": ("lobe",),
    "light_kind": ("sphere_a", "sphere_b", "raster"),
    "light_theta": ("sphere_a", "sphere_b", "raster"),
    "light_phi": ("sphere_a", "sphere_b", "raster"),
    "light_distance": ("sphere_a", "sphere_b", "raster"),
    "light_cone": ("sphere_a", "sphere_b", "raster"),
    "light_exponent": ("sphere_a", "sphere_b", "raster"),
    "exposure": ("sphere_a", "sphere_b", "raster"),
    "shading": ("raster",), "tessellation": ("raster",),
    "phi_d": ("slice_a", "slice_b"),
}
MATERIAL_VIEWS = {"a": ("sphere_a", "lobe", "raster", "polar", "read_a", "slice_a", "albedo"),
                  "b": ("sphere_b", "lobe", "polar", "read_b", "slice_b", "albedo")}

#: (state variable, default, low, high) of the numeric controls that are not a model's
NUMBERS = (("theta_i", 45.0, 0.0, 90.0), ("phi_i", 0.0, 0.0, 360.0),
           ("lobe_res", LOBE_RESOLUTION, 8, 128),
           ("light_theta", 40.0, 0.0, 180.0), ("light_phi", 135.0, 0.0, 360.0),
           ("light_distance", 4.0, 1.1, 20.0), ("light_cone", 10.0, 1.0, 90.0),
           ("light_exponent", 2.0, 0.0, 1000.0), ("exposure", 0.0, -8.0, 8.0),
           ("tessellation", 16, 3, 256), ("phi_d", 90.0, 0.0, 180.0))


_trace_file = None


def _t(event):
    """Note ``event`` in the trace file, with the time (s since the epoch, as the page's
    ``performance.timeOrigin + performance.now()``) and the thread."""
    if _trace_file is not None:
        import threading
        _trace_file.write(f"{time.time():.6f} {threading.current_thread().name} {event}\n")


def start_trace(path):
    """Write the redraws' steps and every WebSocket message received and sent to ``path``
    (lines of: time, thread, event), for benchmarks/bench_explore.py ``--trace``; the command
    starts it when ``BRDFVIZ_EXPLORE_TRACE`` names a file."""
    global _trace_file
    if _trace_file is not None:
        return
    import wslink.protocol as wp
    _trace_file = open(path, "a", buffering=1, encoding="utf-8")
    send, receive = wp.WslinkHandler.sendWrappedMessage, wp.WslinkHandler.onCompleteMessage

    async def traced_send(self, rpcid, content, *args, **kwargs):
        keys = sorted(content) if isinstance(content, dict) else type(content).__name__
        _t(f"send {rpcid} {keys}")
        await send(self, rpcid, content, *args, **kwargs)
        _t(f"sent {rpcid}")

    async def traced_receive(self, rpc, client_id):
        _t(f"receive {rpc.get('method')} {str(rpc.get('args'))[:80]}")
        return await receive(self, rpc, client_id)
    wp.WslinkHandler.sendWrappedMessage = traced_send
    wp.WslinkHandler.onCompleteMessage = traced_receive


def kernel_threads():
    """Run numba's parallel kernels on one thread (in the calling thread only) unless
    ``NUMBA_NUM_THREADS`` says otherwise. The explorer shares the machine with the browser
    and VTK's software OpenGL, and a parallel loop waits for its slowest thread: on this
    two-core machine, busy, a 256² sphere took 36-42 ms on one thread against 141-155 ms on
    two (benchmarks/bench_explore.py)."""
    import os
    if "NUMBA_NUM_THREADS" not in os.environ:
        import numba

        from ..kernels import cores  # noqa: F401 (it chooses numba's layer before its threads start)
        numba.set_num_threads(1)


def core_free():
    """Whether a core is free for the sphere beside the lobe's render: the load average of
    the last minute below the number of cores less a half, unless ``BRDFVIZ_EXPLORE_OVERLAP``
    says 1 (always side by side) or 0 (never). Side by side on a free core the
    pair is drawn in the time of the longer one; on a busy machine they only share the
    cores the others leave, the render's threads (Mesa's llvmpipe) wait for one another, and
    the pair took a quarter longer than one after the other (``benchmarks/bench_explore.py
    --overlap both``, load 5.5-6.2: the later image after 196-218 ms against 159-176 ms)."""
    import os
    forced = os.environ.get("BRDFVIZ_EXPLORE_OVERLAP")
    if forced in ("0", "1"):
        return forced == "1"
    return os.getloadavg()[0] < (os.cpu_count() or 1) - 0.5


def data_url(png):
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _label(spec):
    """A short label of a material dict: the model and a few of its values."""
    if spec["model"] == "sum":
        return " + ".join(_label(c) for c in spec["components"])
    if spec["model"] == "tabulated":
        import os
        return f"table {os.path.basename(str(spec.get('path')))}"
    keys = [k for k in ("distribution", "alpha", "n", "p", "s", "sigma", "fresnel")
            if spec.get(k) is not None]
    return " ".join([spec["model"]] + [f"{k}={_fmt(spec[k])}" for k in keys[:3]])


def _fmt(v):
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _numbers(values, unit=""):
    return ", ".join(f"{v:.6g}" for v in values) + (f" {unit}" if unit else "")


class Explorer:
    """The explorer's server and page.

    Parameters
    ----------
    materials : sequence of dict
        Material dicts (:func:`brdfviz.materials.read_material`): the first is material A, a second
        one material B (shown for comparison). Default: the default scene's plastic.
    tables : path or None
        The directory whose tables the page may load (None: no tables).
    name : str, optional
        The trame server's name (one explorer per name).
    """

    def __init__(self, materials=(), tables=None, name="brdfviz-explore"):
        from trame.app import get_server
        import os
        if os.environ.get("BRDFVIZ_EXPLORE_TRACE"):
            start_trace(os.environ["BRDFVIZ_EXPLORE_TRACE"])
        self.tables = TableDirectory(tables)
        specs = [dict(m) for m in materials] or [self._default_material()]
        self.specs = {"a": specs[0], "b": specs[1] if len(specs) > 1 else
                      ctl.default_spec("cook-torrance")}
        self.brdfs = {k: self._build(v) for k, v in self.specs.items()}
        self.server = get_server(name, client_type="vue3")
        self.state = self.server.state
        self.pools = {lane: ThreadPoolExecutor(max_workers=1,
                                               thread_name_prefix=f"brdfviz-explore-{lane}",
                                               initializer=kernel_threads if lane == "fast"
                                               else None)
                      for lane in LANES}
        # the lobe's normals (numpy only), beside the fast lane's next job
        self.pools["lobe"] = ThreadPoolExecutor(max_workers=1,
                                                thread_name_prefix="brdfviz-explore-lobe")
        self._dirty = {lane: set() for lane in LANES}
        self._tasks = {}
        self._idle = {lane: asyncio.Event() for lane in LANES}
        for event in self._idle.values():
            event.set()
        self._pngs = {}                 # view -> the PNG bytes shown
        self._albedo = {}               # material key -> Albedo curve (cached per material)
        self._scene = None
        self._lobe = None
        self._lobe_sent = -math.inf        # time.perf_counter() of the last lobe image sent
        self.timings = {}
        self.address = None             # (host, port) the server listens on, once started
        self._init_state(compare=len(specs) > 1)
        self._init_lobe()
        self._build_ui()
        self.server.controller.on_server_bind.add(self._on_bind)
        self.server.controller.on_server_ready.add(lambda **_: self.invalidate(*ORDER))

    # -- materials ----------------------------------------------------------------------------
    @staticmethod
    def _default_material():
        from ..files import read_toml
        from ..scene import default_scene_path
        return read_toml(default_scene_path(), "scene file")["materials"]["plastic"]

    @staticmethod
    def _build(spec):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return ctl.build(spec)

    def _set_material(self, key, spec):
        """Build ``spec`` as material ``key`` (a refused value keeps the previous one and says
        why under the material's controls)."""
        notes = []
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                brdf = ctl.build(spec)
            notes = [str(w.message) for w in caught]
        except BrdfvizError as e:
            self._refused(key, e)
            return False
        self.specs[key], self.brdfs[key] = spec, brdf
        self.state[f"msg_{key}"] = "; ".join(notes)
        self.state.notice = ""
        self._controls(key)
        views = MATERIAL_VIEWS[key]
        if key == "b" and not self.state.compare:
            views = ()
        self.invalidate(*views)
        return True

    def _refused(self, key, error):
        """Say why a value was not applied, and put the page's controls back (a slider the
        user moved returns to the value in force)."""
        self.state[f"msg_{key}"] = f"not applied: {error}"
        self._controls(key, force=True)

    def _controls(self, key, force=False):
        """The controls of material ``key`` for the page. While only values change (a slider
        moves), just the values shown are replaced: the page's sliders keep the positions
        the user gives them (replacing them under a dragged slider would make it jump back to
        the last position the server had seen)."""
        listing = self.tables.listing()
        new = ctl.controls(self.specs[key], tables=listing)
        old = self.state[f"ctl_{key}"] or []
        shape = [(c["path"], c["type"], c.get("items"), c.get("enabled")) for c in new]
        if force or shape != [(c["path"], c["type"], c.get("items"), c.get("enabled"))
                              for c in old] or any(c["type"] in ("select", "table") and
                                                   c["value"] != o.get("value")
                                                   for c, o in zip(new, old)):
            self.state[f"ctl_{key}"] = new
            self.state[f"pos_{key}"] = {c["path"]: c["pos"] for c in new if "pos" in c}
            self.state.dirty(f"ctl_{key}", f"pos_{key}")
        self.state[f"vals_{key}"] = {c["path"]: c["text"] for c in new if "text" in c}
        self.state[f"label_{key}"] = _label(self.specs[key])

    # -- page events --------------------------------------------------------------------------
    async def on_control(self, key, path, value):
        """A control of material ``key`` moved to ``value`` (see :func:`controls.apply_edit`).
        A table not read yet is read on the worker first, while the page shows it is busy."""
        if key not in self.specs:
            return
        table = None
        if isinstance(value, str) and value in self.tables.listing() and (
                str(path).endswith("path") or value == "tabulated"):
            table = value
        elif value == "tabulated" and str(path).endswith("model"):
            table = next(iter(self.tables.listing()), None)
        if table is not None and not await self._read_table(key, table):
            return
        try:
            spec = ctl.apply_edit(self.specs[key], str(path), value,
                                  tables=self.tables.listing(), resolve=self.tables.resolve)
        except BrdfvizError as e:
            self._refused(key, e)
            return
        self._set_material(key, spec)

    async def _read_table(self, key, name):
        """Read the table ``name`` on the worker (once: :func:`controls.table_model` keeps it);
        False, with the reason on the page, if it is refused or unreadable."""
        try:
            path = self.tables.resolve(name)
        except BrdfvizError as e:
            self.state.notice = f"refused: {e}"
            return False
        with self.state:
            self.state.busy = True              # sent now: the page waits for the table
        try:
            await asyncio.get_running_loop().run_in_executor(self.pools["fast"], ctl.table_model,
                                                             path)
        except BrdfvizError as e:
            with self.state:
                self.state.notice = f"table {name}: {e}"
                self.state.busy = self._busy()
            return False
        return True

    def on_component(self, key, action, path):
        """Add a component to a sum, or remove one (``path`` c1, c2...)."""
        if key not in self.specs:
            return
        try:
            spec = (ctl.add_component(self.specs[key]) if action == "add" else
                    ctl.remove_component(self.specs[key], str(path)))
        except BrdfvizError as e:
            self.state[f"msg_{key}"] = f"not applied: {e}"
            return
        self._set_material(key, spec)

    async def load_table(self, key, name):
        """Material ``key`` becomes the table ``name`` of the start-up directory; any other
        name is refused (and said so on the page)."""
        if key not in self.specs or not await self._read_table(key, name):
            return False
        self.state.notice = ""
        return self._set_material(key, {"model": "tabulated", "path": self.tables.resolve(name),
                                        "lookup": "trilinear"})

    def material_toml(self, key):
        """The text of the material file of material ``key``."""
        spec = self.specs.get(key)
        if spec is None:
            return ""
        return ctl.material_toml(spec, header=f"material {key.upper()} saved by brdfviz "
                                              f"explore: {_label(spec)}")

    def view_png(self, name):
        """The PNG bytes of view ``name`` as shown (the lobe rendered now)."""
        if name == "lobe":
            from .views import encode_png
            return self.server.protocol.addAttachment(encode_png(self._lobe.screenshot()))
        png = self._pngs.get(name)
        return self.server.protocol.addAttachment(png) if png is not None else None

    # -- state --------------------------------------------------------------------------------
    def _init_state(self, compare):
        s = self.state
        for name, default, _, _ in NUMBERS:
            s[name] = default
        s.update({"compare": compare, "lobe_log": False, "lobe_cos": False,
                  "light_kind": "directional", "light_kinds": list(LIGHT_TYPES),
                  "shading": "phong", "shadings": [{"title": v, "value": k}
                                                   for k, v in SHADINGS.items()],
                  "notice": "", "msg_a": "", "msg_b": "", "light_drag": None,
                  "table_names": self.tables.names(), "table_pick": None,
                  "table_root": self.tables.root or "", "timings": {}, "ver": {},
                  "read_a": {}, "read_b": {}, "tab": "a", "busy": False,
                  "max_sphere_a": "", "max_sphere_b": "", "max_raster": "", "lobe_info": [],
                  "lobe_scale": 1.0, "ctl_a": None, "ctl_b": None, "pos_a": {}, "pos_b": {},
                  "vals_a": {}, "vals_b": {}, "label_a": "", "label_b": ""})
        for v in ORDER:
            if v != "lobe":
                s[f"img_{v}"] = ""
        for key in self.specs:
            self._controls(key)
        for name in DEPENDS:
            s.change(name)(self._changed(name))
        s.change("compare")(self._on_compare)
        s.change("light_drag")(self._on_drag)

    def _changed(self, name):
        def changed(**_):
            self._check_number(name)
            self.invalidate(*DEPENDS[name])
        return changed

    def _check_number(self, name):
        """Numbers from the page are clamped to their range (the page could send anything)."""
        for n, default, low, high in NUMBERS:
            if n == name:
                v = self.state[name]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    v = default
                v = min(max(v, low), high)
                if v != self.state[name]:
                    self.state[name] = v
        if name == "light_kind" and self.state.light_kind not in LIGHT_TYPES:
            self.state.light_kind = "directional"
        if name == "shading" and self.state.shading not in SHADINGS:
            self.state.shading = "phong"

    def _on_compare(self, compare, **_):
        self.invalidate("lobe", "polar", "albedo", "sphere_b", "slice_b", "read_b")

    def _on_drag(self, light_drag, **_):
        from .views import drag_direction
        try:
            x, y = (float(v) for v in light_drag)
        except (TypeError, ValueError):
            return
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        self.state.light_theta, self.state.light_phi = drag_direction(x, y)

    def _light(self):
        s = self.state
        return SphereLight(kind=s.light_kind, theta=float(s.light_theta), phi=float(s.light_phi),
                           distance=float(s.light_distance), cone_deg=float(s.light_cone),
                           exponent=float(s.light_exponent), exposure=float(s.exposure))

    # -- redraws ------------------------------------------------------------------------------
    def invalidate(self, *views):
        """Mark ``views`` for redrawing and make sure their drawing tasks run. The first view
        of an idle lane starts on its worker now, while the page's message is still being
        answered."""
        from trame.app import asynchronous
        self.state.busy = True
        for lane, names in LANES.items():
            marked = [v for v in views if v in names]
            if not marked:
                continue
            self._dirty[lane].update(marked)
            self._idle[lane].clear()
            task = self._tasks.get(lane)
            if task is None or task.done():
                first = None
                if lane == "fast":
                    name = self._next(lane)
                    if name is not None:
                        first = (name, time.perf_counter(), self._submit(lane, name))
                self._tasks[lane] = asynchronous.create_task(self._work(lane, first))

    def _next(self, lane):
        """The next marked view of ``lane`` to draw (None: none), taken off the marks."""
        dirty = self._dirty[lane]
        while dirty:
            name = min(dirty, key=ORDER.index)
            dirty.discard(name)
            if not (name.endswith("_b") and not self.state.compare):
                return name
        return None

    def _submit(self, lane, name):
        _t(f"submit {name}")
        job = self._job(name)

        def traced():
            _t(f"start {name}")
            try:
                return job()
            finally:
                _t(f"end {name}")
        return asyncio.get_running_loop().run_in_executor(self.pools[lane], traced)

    def _busy(self):
        return any(self._dirty.values()) or any(
            t is not None and not t.done() and t is not asyncio.current_task()
            for t in self._tasks.values())

    async def _work(self, lane, first=None):
        """Draw the marked views of ``lane`` on the lane's own worker thread (see the module
        docstring); the slow lane waits while the fast one has work."""
        try:
            ahead = first               # (name, t0, future): a job already on the worker
            while ahead is not None or self._dirty[lane]:
                if ahead is not None:
                    (name, t0, future), ahead = ahead, None
                else:
                    name = self._next(lane)
                    if name is None:
                        break
                    if lane == "slow":
                        await self._idle["fast"].wait()
                    t0 = time.perf_counter()
                    future = None if name == "albedo" else self._submit(lane, name)
                if name == "lobe":
                    ahead = await self._draw_lobe(t0, future)
                else:
                    await self._draw(name, t0, future)
                # new messages first (they may mark views again); after the views a change
                # is judged by, the page's time to decode and show them (see PAGE_TIME_S)
                await asyncio.sleep(PAGE_TIME_S if name in ("lobe", "sphere_a") and
                                    ahead is None else 0)
        finally:
            self._idle[lane].set()
            with self.state:
                self.state.busy = self._busy()

    async def _draw(self, name, t0, future):
        """Finish view ``name`` (its job ``future`` running on a worker) and send it."""
        with self._failures(name, t0):
            result = await (self._albedo_png() if future is None else future)
            _t(f"job done {name}")
            with self.state:
                self._show(name, result)
                self._timed(name, t0)
            _t(f"shown {name}")
            if name in LANES["fast"]:
                await self.server.network_completion      # on its way before the next job
            _t(f"sent {name}")

    async def _draw_lobe(self, t0, future):
        """Finish the lobe (its mesh ``future`` on the fast worker), render it and send it.
        While a core is free (:func:`core_free`) the fast lane's next job starts on the
        worker first, so that it runs while the lobe's normals are computed (numpy, on a
        thread of their own) and VTK renders on this thread (VTK releases the GIL while it
        renders, and the numba kernels do while they run); otherwise it starts once the lobe
        is sent. Returns that job, ``(name, t0, future)``, or None."""
        from .lobe3d import vertex_normals
        ahead = None
        with self._failures("lobe", t0):
            meshes, phi_i = await future
            _t("job done lobe")
            overlap = core_free()
            if overlap:
                ahead = self._ahead()
            normals = await asyncio.get_running_loop().run_in_executor(
                self.pools["lobe"], lambda: [vertex_normals(m.points, m.faces) for m in meshes])
            _t("lobe normals")
            await asyncio.sleep(self._lobe_sent + LOBE_GAP_S - time.perf_counter())
            self._show_lobe(meshes, normals, phi_i)     # its numbers go with the timings below
            self._send_lobe(t0)
            self._lobe_sent = time.perf_counter()
            if not overlap:
                ahead = self._ahead()
            with self.state:
                self._timed("lobe", t0)
            _t("shown lobe")
            await self.server.network_completion
            _t("sent lobe")
        return ahead

    def _ahead(self):
        """Start the fast lane's next marked view on its worker: ``(name, t0, future)``, or
        None if none is marked."""
        name = self._next("fast")
        return None if name is None else (name, time.perf_counter(), self._submit("fast", name))

    @contextlib.contextmanager
    def _failures(self, name, t0):
        """Say on the page why view ``name`` could not be drawn, and keep serving."""
        try:
            yield
        except BrdfvizError as e:
            with self.state:
                self.state.notice = f"{name}: {e}"
                self._timed(name, t0)
        except Exception as e:               # noqa: BLE001 - keep serving; say what broke
            traceback.print_exc(file=sys.stderr)
            with self.state:
                self.state.notice = f"{name}: internal error {type(e).__name__}: {e}"
                self._timed(name, t0)

    def _timed(self, name, t0):
        """Record the server's time for view ``name``, from its job's start (shown to the
        page, for benchmarks/bench_explore.py)."""
        ms = 1e3 * (time.perf_counter() - t0)
        self.timings.setdefault(name, []).append(ms)
        self.state.timings = {**self.state.timings, name: round(ms, 2)}
        self.state.ver = {**self.state.ver, name: self.state.ver.get(name, 0) + 1}

    async def _albedo_png(self):
        """The albedo curves, computed a few angles at a time on the worker (between them the
        fast lane goes first), each material's curve once (kept by its TOML text)."""
        from . import views
        loop = asyncio.get_running_loop()
        keys = ["a", "b"] if self.state.compare else ["a"]
        pairs = [(ctl.material_toml(self.specs[k]), self.brdfs[k], _label(self.specs[k]))
                 for k in keys]
        theta_i = float(self.state.theta_i)
        curves = []
        for text, brdf, label in pairs:
            if text not in self._albedo:
                parts = []
                for k in range(0, len(ALBEDO_THETA_DEG), ALBEDO_CHUNK):
                    await self._idle["fast"].wait()
                    parts.append(await loop.run_in_executor(
                        self.pools["slow"], views.albedo_curve, brdf,
                        ALBEDO_THETA_DEG[k:k + ALBEDO_CHUNK]))
                if len(self._albedo) > 16:
                    self._albedo.clear()
                self._albedo[text] = views.join_albedo(parts)
            curves.append((label, self._albedo[text]))
        await self._idle["fast"].wait()
        return await loop.run_in_executor(self.pools["slow"], views.albedo_png, curves, theta_i)

    def _materials(self):
        keys = ["a", "b"] if self.state.compare else ["a"]
        return [self.brdfs[k] for k in keys], [_label(self.specs[k]) for k in keys]

    def _job(self, name):
        """A function computing view ``name`` from the values of now (run on the worker)."""
        from . import views
        s = self.state
        if self._scene is None:
            self._scene = views.sphere_scene(SPHERE_SIZE)
        scene, light = self._scene, self._light()
        theta_i, phi_i = float(s.theta_i), float(s.phi_i)
        brdfs, labels = self._materials()
        if name in ("sphere_a", "sphere_b"):
            brdf = self.brdfs[name[-1]]
            return lambda: views.sphere_png(scene, brdf, light)
        if name == "raster":
            brdf, shading, n = self.brdfs["a"], s.shading, int(s.tessellation)
            return lambda: views.raster_png(scene, brdf, light, shading, n)
        if name == "lobe":
            from .lobe3d import live_lobe_mesh
            res, cos, log = int(s.lobe_res), bool(s.lobe_cos), bool(s.lobe_log)

            def lobe():
                return [live_lobe_mesh(b, theta_i, phi_i, resolution=res, cos=cos, log=log)
                        for b in brdfs], phi_i
            return lobe
        if name == "polar":
            cos, log = bool(s.lobe_cos), bool(s.lobe_log)
            return lambda: views.polar_png(brdfs, labels, theta_i, phi_i, cos=cos, log=log)
        if name in ("slice_a", "slice_b"):
            key, phi_d = name[-1], float(s.phi_d)
            brdf, label = self.brdfs[key], _label(self.specs[key])
            return lambda: views.slice_png(brdf, label, phi_d)
        if name in ("read_a", "read_b"):
            brdf = self.brdfs[name[-1]]
            return lambda: views.readout(brdf, theta_i, phi_i)
        raise ParameterError(f"no view {name!r}")

    def _show_lobe(self, meshes, normals, phi_i):
        """Put the new lobe into the VTK scene (on the event loop's thread, which owns the
        window) and its readout into the state."""
        import numpy as np
        s = self.state
        labels = self._materials()[1]
        s.lobe_scale = self._lobe.update(meshes, labels, phi_i, normals=normals)
        _t("lobe updated")
        info = []
        for lab, m in zip(labels, meshes):
            k = int(np.argmax(m.value))
            w = m.wo[k]
            theta = math.degrees(math.atan2(math.hypot(w[0], w[1]), w[2]))
            phi = math.degrees(math.atan2(w[1], w[0])) % 360
            info.append(f"{lab}: peak {m.value[k]:.6g} at θo = {theta:.4g}°, φo = {phi:.4g}°")
        s.lobe_info = info

    def _send_lobe(self, t0):
        """Render the lobe, encode it (JPEG) and hand it to the page's remote view as
        trame-vtk's image delivery does. trame-vtk's own path (render, a JPEG encoded on a
        VTK thread, handed over once the next request finds it done) took 60-90 ms more per
        change here, and it renders the window twice."""
        from .views import encode_jpeg
        frame = self._lobe.frame()
        _t("lobe rendered")
        jpeg = encode_jpeg(frame, LOBE_JPEG_QUALITY)
        _t("lobe encoded")
        protocol = self.server.protocol
        delivery = protocol and next((p for p in protocol.getLinkProtocols()
                                      if hasattr(p, "push_render")), None)
        if delivery is None:
            return
        window = self._lobe.render_window
        view_id = str(delivery.get_global_id(window))
        if view_id not in delivery.tracking_views:
            return                              # no page shows it yet
        h, w = frame.shape[:2]
        delivery.publish("viewport.image.push.subscription", {
            "image": jpeg, "format": "jpeg", "id": view_id, "global_id": view_id,
            "stale": False, "mtime": window.GetMTime(), "size": [w, h], "memsize": len(jpeg),
            "workTime": round(1e3 * (time.perf_counter() - t0)), "localTime": 0})

    def _show(self, name, result):
        s = self.state
        if name in ("read_a", "read_b"):
            s[name] = {"f_mirror": _numbers(result["f_mirror"], "1/sr"),
                       "albedo": _numbers(result["albedo"])}
            return
        png, stats = result if isinstance(result, tuple) else (result, None)
        self._pngs[name] = png
        s[f"img_{name}"] = data_url(png)
        if stats is not None:
            s[f"max_{name}"] = _numbers(stats["max"], "W/(m² sr)")

    # -- the 3D lobe --------------------------------------------------------------------------
    def _init_lobe(self):
        from vtkmodules.vtkInteractionStyle import vtkInteractorStyleTrackballCamera
        from vtkmodules.vtkRenderingCore import vtkRenderWindowInteractor
        from .lobe3d import LiveLobe
        self._lobe = LiveLobe(LOBE_SIZE)
        window = self._lobe.render_window
        if window.GetInteractor() is None:
            iren = vtkRenderWindowInteractor()
            iren.SetRenderWindow(window)
            iren.SetInteractorStyle(vtkInteractorStyleTrackballCamera())
            iren.EnableRenderOff()
            self._iren = iren
        from ..plots.lobe import lobe_mesh
        labels = [_label(self.specs["a"])]
        self._lobe.update([lobe_mesh(self.brdfs["a"], 45.0, resolution=LOBE_RESOLUTION)],
                          labels)

    def reset_lobe_camera(self):
        self._lobe.reset_camera()
        self.invalidate("lobe")

    # -- the page -----------------------------------------------------------------------------
    def _build_ui(self):
        from . import page
        self.layout, self.lobe_view = page.build(self)

    # -- the server ---------------------------------------------------------------------------
    def _on_bind(self, wslink_server):
        from aiohttp import web

        async def launcher(request):
            # trame's page first asks a session launcher (POST /paraview/) where to connect;
            # there is none: answer with this server's own WebSocket, so the page connects at
            # once (and logs no failed request)
            return web.json_response({"sessionURL": "ws://USE_HOST/ws"})
        wslink_server.app.router.add_post("/paraview/", launcher)
        self._wslink = wslink_server

    def url(self):
        """The page's URL, with the WebSocket secret (once the server is started)."""
        from urllib.parse import urlencode
        host, port = self.address
        query = urlencode(self.server.url_query_params)
        shown = f"[{host}]" if ":" in host else host
        return f"http://{shown}:{port}/" + (f"?{query}" if query else "")

    def bound_addresses(self):
        """The (host, port) pairs the server's listening sockets are bound to."""
        return [tuple(a[:2]) for a in self._wslink.runner.addresses]

    def start(self, host="127.0.0.1", port=0, *, ready=None, thread=False):
        """Serve the page on ``host``:``port`` (0: a free port) until the server stops.
        ``ready(explorer)`` is called once the socket listens (:attr:`address` is set then).
        ``thread``: running in a thread other than the main one (no signal handlers; give the
        thread its own event loop first)."""
        parser = self.server.cli
        original = parser.parse_known_args
        # trame reads its options from sys.argv; the explorer's options are its own, and the
        # WebSocket gets a new random secret on every start (the URL carries it)
        parser.parse_known_args = lambda args=None, namespace=None: original(
            ["--authKey", "auto"] if args is None else args, namespace)

        def on_ready(**_):
            self.loop = asyncio.get_running_loop()
            self.address = self.bound_addresses()[0]
            if ready is not None:
                ready(self)
        self.server.controller.on_server_ready.add(on_ready)
        return self.server.start(host=host, port=port, open_browser=False,
                                 show_connection_info=False, disable_logging=True,
                                 exec_mode="main", timeout=0, thread=thread)

    async def stop(self):
        for task in self._tasks.values():
            task.cancel()
        await self.server.stop()
        for pool in self.pools.values():
            pool.shutdown(wait=False, cancel_futures=True)
