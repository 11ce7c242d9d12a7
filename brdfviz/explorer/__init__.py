"""The BRDF Explorer in a browser: ``brdfviz explore`` and :func:`explore` (in Jupyter).

A local web application (trame: a Python server and a Vue page) that shows, for one material
or two side by side, the 3D lobe, the polar plot in the plane of incidence, the lit sphere
(directional, point or spot light, moved with sliders or by dragging on the sphere) beside
the tessellated sphere of the rasterizer (flat, Gouraud or per-pixel shading), the θh/θd
slice and the albedo curve with the white-furnace line, all redrawn from the library's own
functions as the controls move. The controls are built from each model's declared parameters
(:mod:`brdfviz.explorer.controls`); tables are loaded by name from one directory fixed at
start-up (:mod:`brdfviz.explorer.tables`); a material is saved as a TOML material file and
each view as PNG, through the browser.

The server listens on the loopback address (127.0.0.1) unless told otherwise, and the page's
URL carries a random secret without which the page cannot connect.

Modules: :mod:`.controls` (the material editor, pure), :mod:`.tables` (the table
directory), :mod:`.views` (the 2D views as PNG), :mod:`.lobe3d` (the 3D lobe, updated in
place), :mod:`.page` (the page), :mod:`.app` (the server, its state and its redraws).
"""

import threading

__all__ = ["explore", "ExplorerHandle", "materials_from_args"]


def materials_from_args(items):
    """Material dicts from start-up arguments: a TOML material file, a table file (MERL
    ``.binary``, ``.csv``, ``.npz``: a ``tabulated`` material) or a model name (its
    defaults). Raises the library's errors for bad files and unknown models."""
    import os
    from . import controls
    from .tables import TABLE_SUFFIXES
    out = []
    for item in items:
        if isinstance(item, dict):
            spec = dict(item)
        elif str(item).lower().endswith(TABLE_SUFFIXES):
            from ..errors import InputError
            if not os.path.isfile(item):
                raise InputError(f"table file {item} does not exist")
            spec = {"model": "tabulated", "path": os.path.abspath(item), "lookup": "trilinear"}
        elif str(item).lower().endswith(".toml") or os.path.isfile(str(item)):
            from ..materials import read_material
            spec = read_material(item)
            if spec.get("model") == "tabulated" and spec.get("path"):
                spec = {**spec, "path": os.path.abspath(spec["path"])}
        else:
            spec = controls.default_spec(str(item))
        controls.build(spec)                # a bad material fails now, with its file's name
        out.append(spec)
    return out


class ExplorerHandle:
    """A running explorer (from :func:`explore`): its :attr:`url`; shown in Jupyter as the
    page in an iframe; :meth:`stop` ends it."""

    def __init__(self, explorer, thread, height):
        self.explorer, self.thread, self.height = explorer, thread, height

    @property
    def url(self):
        return self.explorer.url()

    def _repr_html_(self):
        import html
        return (f'<iframe src="{html.escape(self.url)}" style="width: 100%; height: '
                f'{int(self.height)}px; border: 1px solid #ddd"></iframe>')

    def __repr__(self):
        return f"brdfviz explorer at {self.url}"

    def stop(self, timeout=10):
        """Stop the server and wait for its thread to end."""
        import asyncio
        loop = self.explorer.loop
        if loop.is_running():
            asyncio.run_coroutine_threadsafe(self.explorer.stop(), loop).result(timeout)
        self.thread.join(timeout)


def explore(*materials, tables=None, host="127.0.0.1", port=0, height=900, timeout=120):
    """Start the explorer in a background thread and return its handle; in Jupyter the handle
    displays as the page (an iframe), elsewhere ``handle.url`` is the address to open.

    Parameters
    ----------
    *materials : str or dict
        Up to two materials: TOML material files, table files, model names or material
        dicts. The first is material A, the second material B (compared with A).
    tables : path, optional
        The directory whose tables the page may load (default: none).
    host, port : str, int
        Where to listen (default the loopback address, a free port).
    height : int
        Of the iframe in a notebook, pixels.
    timeout : float
        Seconds to wait for the server to start.

    Returns
    -------
    ExplorerHandle

    Examples
    --------
    In a notebook cell (the browser and the kernel on the same machine, or the port
    forwarded)::

        import brdfviz
        brdfviz.explore("data/materials/gold.toml", "cook-torrance", tables="out")
    """
    import asyncio
    from ..errors import InputError
    from .app import Explorer
    specs = materials_from_args(materials[:2])
    explorer = Explorer(specs, tables=tables, name=f"brdfviz-explore-{id(specs)}")
    started, failure = threading.Event(), []

    def run():
        asyncio.set_event_loop(asyncio.new_event_loop())
        try:
            explorer.start(host, port, ready=lambda _: started.set(), thread=True)
        except BaseException as e:          # noqa: BLE001 - reported by the caller
            failure.append(e)
            started.set()

    thread = threading.Thread(target=run, name="brdfviz-explore-server", daemon=True)
    thread.start()
    if not started.wait(timeout) or failure:
        reason = f": {failure[0]}" if failure else f" within {timeout:g} s"
        raise InputError(f"the explorer did not start on {host}:{port}{reason}")
    return ExplorerHandle(explorer, thread, height)
