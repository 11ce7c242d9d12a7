"""``brdfviz lobe``: 3D lobes (pyvista, off screen or in a window) and polar plane slices."""

import click

from .options import (ANGLE, Channel, Size, build_materials, json_option, material_options,
                      output_check)


@click.command("lobe", short_help="BRDF lobes: 3D (pyvista) or a polar slice, for one light "
                                  "direction.")
@material_options(many=True)
@click.option("--theta-i", "theta_i", type=float, default=45.0, show_default=True,
              metavar="DEG", help="Light direction: angle from the normal, in [0, 90].")
@click.option("--phi-i", "phi_i", type=ANGLE, default=0.0, show_default=True, metavar="DEG",
              help="Light direction: azimuth.")
@click.option("--3d", "view", flag_value="3d", default=True,
              help="A 3D lobe: radius f_r(wi, wo) in each direction wo (the default).")
@click.option("--polar", "view", flag_value="polar",
              help="A polar plot of f_r in one plane through the normal (see --phi-o).")
@click.option("--phi-o", "phi_o", type=ANGLE, metavar="DEG",
              help="--polar: the azimuth of the plane (default --phi-i: the plane of "
                   "incidence).")
@click.option("--cos", "cos", is_flag=True,
              help="Plot f_r cos θo (reflected radiance per unit irradiance) instead of f_r.")
@click.option("--log", "log", is_flag=True,
              help="Plot log10(1 + value) (as the BRDF Explorer does) for peaky lobes.")
@click.option("--channel", type=Channel(), default="mean", show_default=True,
              help="Which value of a coloured f_r is plotted: mean of the channels, "
                   "luminance (Y of linear sRGB), R, G, B or a channel index.")
@click.option("--resolution", type=int, default=90, show_default=True, metavar="R",
              help="--3d: rings from the pole to the horizon (4R azimuths each, 4R²+1 "
                   "vertices); at least 8. --polar always samples every 0.1°.")
@click.option("--out", metavar="FILE.png", help="Write the picture (PNG).")
@click.option("--size", type=Size(), default="1000x800", show_default=True,
              metavar="WxH", help="Picture size in pixels.")
@click.option("--mesh-out", "mesh_out", metavar="FILE.vtp",
              help="--3d: write the lobe geometry with its f_r values per vertex (VTK "
                   "PolyData; opens in ParaView).")
@click.option("--interactive", is_flag=True,
              help="--3d: open a window with sliders for θi and each model parameter "
                   "(needs a display).")
@json_option
def command(model, params, materials, theta_i, phi_i, view, phi_o, cos, log,
            channel, resolution, out, size, mesh_out, interactive, as_json):
    """Plot the BRDF of one or more models for a light from (θi, φi).

    --3d (the default): a mesh whose radius in each direction wo is f_r(wi, wo), coloured by
    value with a colour bar in 1/sr (several models: distinct colours and a legend), with
    arrows for the normal, the light and the mirror direction and a ground disc, seen so that
    the light is on the right and the mirror direction on the left. --polar: f_r in the
    plane of incidence (or --phi-o) as a polar plot. A 'sum' shows its combined lobe.
    Several materials: MODEL (with -p) is the first, then each --material (a material file,
    a table, or 'MODEL NAME=VALUE ...'). MODEL may be a table (.binary, .csv, .npz). No
    display is needed except for --interactive.

    \b
    Examples:
      brdfviz lobe phong-normalized -p n=40 --theta-i 45 --out lobe.png
      brdfviz lobe phong -p p=20 --polar --material "phong-normalized n=20" \\
          --material "blinn-phong s=80" --out polar.png
      brdfviz lobe plastic.binary --theta-i 30 --out measured.png
      brdfviz lobe --material data/materials/plastic.toml --log --out plastic.png \\
          --mesh-out plastic.vtp
      brdfviz lobe cook-torrance -p alpha=0.2 --interactive
    """
    import time
    t0 = time.perf_counter()
    if not 0 <= theta_i <= 90:
        raise click.BadParameter(f"{theta_i:g} is not an incidence angle; give degrees in "
                                 f"[0, 90] (the light is above the surface)",
                                 param_hint="'--theta-i'")
    three_d = view == "3d"
    if not three_d and (mesh_out or interactive):
        flag = "--mesh-out" if mesh_out else "--interactive"
        raise click.UsageError(f"{flag} applies to the 3D lobe; drop --polar")
    if phi_o is not None and three_d:
        raise click.UsageError("--phi-o applies to --polar (the 3D lobe covers every azimuth)")
    if not (out or mesh_out or interactive):
        raise click.UsageError("nothing to do: give --out FILE.png, --mesh-out FILE.vtp "
                               "(--3d) or --interactive")
    output_check(out, (".png",), "--out")
    output_check(mesh_out, (".vtp",), "--mesh-out")
    from brdfviz.errors import BrdfvizError
    from brdfviz.plots.lobe import check_lobe_resolution
    try:
        check_lobe_resolution(resolution)
    except BrdfvizError as e:
        raise click.BadParameter(str(e), param_hint="'--resolution'") from None
    if interactive:
        from brdfviz.plots.vtk import import_pyvista
        import_pyvista(interactive=True)        # no display: one clear line, before any work
    elif three_d and out:
        from brdfviz.plots.vtk import start_probe
        start_probe()                           # find the OpenGL window while we compute
    models = build_materials(model, params, materials)
    labels = [m[0] for m in models]
    brdfs = [m[1] for m in models]
    summary = {"view": view, "theta_i_deg": theta_i, "phi_i_deg": phi_i,
               "models": [{"label": lab, "model": b} for lab, b in models],
               "quantity": None, "outputs": []}
    if three_d:
        _three_d(brdfs, labels, theta_i, phi_i, cos, log, channel, resolution, out, size,
                 mesh_out, interactive, summary)
    else:
        _polar(brdfs, labels, theta_i, phi_i, phi_o, cos, log, channel, out, size, summary)
    summary["time_s"] = time.perf_counter() - t0
    _report(summary, as_json)


def _three_d(brdfs, labels, theta_i, phi_i, cos, log, channel, resolution, out, size,
             mesh_out, interactive, summary):
    import numpy as np
    from brdfviz.geometry import cartesian_to_spherical
    from brdfviz.plots.lobe import lobe_mesh, value_title
    meshes = [lobe_mesh(b, theta_i, phi_i, resolution=resolution, cos=cos, log=log,
                        channel=channel) for b in brdfs]
    summary["quantity"] = value_title(cos, log, channel, brdfs[0].channels)
    summary["resolution"] = resolution
    summary["vertices"] = int(meshes[0].points.shape[0])
    summary["peaks"] = []
    for lab, m in zip(labels, meshes):
        k = int(np.argmax(m.value))
        theta, phi = (float(x) for x in np.degrees(cartesian_to_spherical(m.wo[k])))
        summary["peaks"].append({"label": lab, "value": float(m.value[k]),
                                 "theta_o_deg": theta, "phi_o_deg": phi % 360})
    if mesh_out:
        from brdfviz.plots.lobe import write_lobes_vtp
        write_lobes_vtp(meshes, labels, mesh_out)
        summary["outputs"].append({"path": mesh_out, "kind": "mesh", "format": "vtp",
                                   "vertices": int(sum(len(m.points) for m in meshes))})
    if out:
        from brdfviz.images import write_png_atomic
        from brdfviz.plots.lobe import render_lobes
        image = render_lobes(meshes, labels, phi_i=phi_i, size=size)
        write_png_atomic(out, image)
        summary["outputs"].append({"path": out, "kind": "3d lobe", "format": "png",
                                   "size": list(size)})
    if interactive:
        from brdfviz.plots.lobe import LobeWindow
        window = LobeWindow(brdfs, labels, theta_i=theta_i, phi_i=phi_i,
                            resolution=resolution, cos=cos, log=log, channel=channel,
                            size=size)
        window.show()


def _polar(brdfs, labels, theta_i, phi_i, phi_o, cos, log, channel, out, size, summary):
    import numpy as np
    from brdfviz.images import save_figure
    from brdfviz.plots.lobe import value_title
    from brdfviz.plots.polar import polar_curve, polar_figure
    summary["quantity"] = value_title(cos, log, channel, brdfs[0].channels)
    summary["phi_o_deg"] = phi_i if phi_o is None else phi_o
    summary["peaks"] = []
    for lab, b in zip(labels, brdfs):
        psi, r = polar_curve(b, theta_i, phi_i, phi_o, cos=cos, log=log, channel=channel)
        k = int(np.argmax(r))
        summary["peaks"].append({"label": lab, "value": float(r[k]),
                                 "psi_deg": float(np.degrees(psi[k]))})
    fig = polar_figure(brdfs, labels, theta_i, phi_i, phi_o, cos=cos, log=log,
                       channel=channel, size=size)
    save_figure(fig, out)
    summary["outputs"].append({"path": out, "kind": "polar plot", "format": "png",
                               "size": list(size)})


def _report(summary, as_json):
    from brdfviz_cli.output import echo_json, number
    if as_json:
        echo_json(summary)
        return
    for o in summary["outputs"]:
        extra = (f"{o['size'][0]}x{o['size'][1]} {o['kind']}" if "size" in o else
                 f"lobe mesh, {o['vertices']} vertices with f_r per vertex")
        click.echo(f"wrote {o['path']}: {extra}")
    click.echo(f"light at θi = {summary['theta_i_deg']:g}°, φi = {summary['phi_i_deg']:g}°; "
               f"plotted: {summary['quantity']}")
    for p in summary["peaks"]:
        where = (f"θo = {p['theta_o_deg']:.4g}°, φo = {p['phi_o_deg']:.4g}°" if "theta_o_deg" in p
                 else f"{p['psi_deg']:.4g}° from the normal in the plane")
        click.echo(f"  {p['label']}: peak {number(p['value'], 5)} at {where}")
