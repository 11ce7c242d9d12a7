"""``brdfviz explore``: the BRDF Explorer in a browser (a local trame web application)."""

import click

DEFAULT_HOST = "127.0.0.1"


def _check_port_free(host, port):
    """Bind ``host``:``port`` once (as the server will, with SO_REUSEADDR) so that a port in
    use or an address that is not this machine's is one error line, before anything starts."""
    import socket
    if port == 0:
        return
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as e:
        raise click.BadParameter(f"{host!r} is not an address or host name here ({e})",
                                 param_hint="'--host'") from None
    family, _, _, _, address = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(address)
        except OSError as e:
            raise click.BadParameter(f"cannot listen on {host}:{port}: {e.strerror or e}; give "
                                     f"another --port (0: a free one)",
                                     param_hint="'--port'") from None


@click.command("explore", short_help="The BRDF Explorer in a browser: lobes, lit spheres, "
                                     "slices and albedo under live controls.")
@click.argument("materials", nargs=-1, metavar="[MATERIAL ...]")
@click.option("--tables", "tables", metavar="DIR", default=".", show_default=True,
              help="The directory whose tables (MERL .binary, .csv, .npz, up to 3 folders "
                   "down) the page may load; no other file can be read through the page.")
@click.option("--host", default=DEFAULT_HOST, show_default=True,
              help="The address to listen on (the loopback address: only this machine can "
                   "connect; to reach it from elsewhere forward the port, e.g. ssh -L).")
@click.option("--port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="The port (0: a free port chosen by the system).")
@click.option("--no-browser", "no_browser", is_flag=True,
              help="Do not open a web browser; only print the URL.")
def command(materials, tables, host, port, no_browser):
    """Start the BRDF Explorer, a local web application, and print its URL; it runs until
    interrupted (Ctrl-C).

    Each MATERIAL is a TOML material file, a table (MERL .binary, .csv, .npz) or a model
    name: the first is material A (default: the default scene's red plastic), a second one
    material B, shown beside A. The page shows the 3D lobe, the polar plot, the lit sphere
    (directional, point or spot light; drag on it to move the light) beside the tessellated
    sphere (flat, Gouraud or per-pixel shading), the θh/θd slice and the albedo curve, all
    redrawn as the controls move; it saves the material as TOML and each view as PNG
    (downloads in the browser). The URL carries a random secret: give it only to whoever
    may use the explorer.

    \b
    Examples:
      brdfviz explore
      brdfviz explore data/materials/gold.toml cook-torrance --tables out/
      brdfviz explore --port 8080 --no-browser
    """
    import os
    if len(materials) > 2:
        raise click.UsageError(f"{len(materials)} materials given; the explorer shows one, "
                               f"or two side by side")
    if not os.path.isdir(tables):
        what = "does not exist" if not os.path.exists(tables) else "is not a directory"
        raise click.BadParameter(f"{tables} {what}; give a directory of tables",
                                 param_hint="'--tables'")
    _check_port_free(host, port)
    from brdfviz.plots.vtk import window_class
    window_class()                      # no OpenGL: one clear error line, before the server
    from brdfviz.explorer import materials_from_args
    from brdfviz.explorer.app import Explorer
    explorer = Explorer(materials_from_args(materials), tables=tables)

    def ready(ex):
        url = ex.url()
        bound = ", ".join(f"{h}:{p}" for h, p in ex.bound_addresses())
        click.echo(f"brdfviz explore: listening on {bound}; tables from {ex.tables.root}")
        click.echo(f"open {url}")
        click.echo("(Ctrl-C stops it)", err=True)
        if not no_browser:
            import webbrowser
            webbrowser.open(url)
    try:
        explorer.start(host, port, ready=ready)
    except OSError as e:
        raise click.BadParameter(f"cannot listen on {host}:{port}: {e.strerror or e}",
                                 param_hint="'--port'") from None
