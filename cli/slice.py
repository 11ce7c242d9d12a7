"""``brdfviz slice``: the θh/θd image of a BRDF at one φd (log colour scale)."""

import click

from .options import (ANGLE, Channel, Size, build_material, json_option, material_options,
                      output_check)


@click.command("slice", short_help="The θh/θd image of a BRDF at one φd (log colour scale).")
@material_options(many=False)
@click.option("--phi-d", "phi_d", type=ANGLE, default=90.0, show_default=True, metavar="DEG",
              help="The difference azimuth φd of the slice (90: the light and the view on "
                   "either side of the half vector, across the plane; 0: in it).")
@click.option("--phi-h", "phi_h", type=ANGLE, default=0.0, show_default=True, metavar="DEG",
              help="The half-vector azimuth φh (matters only for anisotropic models).")
@click.option("--resolution", type=click.IntRange(2, 4096), default=256, show_default=True,
              metavar="N", help="N x N pixels over θh, θd in [0, 90°).")
@click.option("--floor", type=click.FloatRange(1e-12, 1, min_open=False), default=1e-4,
              show_default=True, help="Bottom of the log scale, as a fraction of the maximum.")
@click.option("--channel", type=Channel(), default="mean", show_default=True,
              help="mean of the channels, luminance, R, G, B or a channel index.")
@click.option("--out", required=True, metavar="FILE.png", help="Write the picture (PNG).")
@click.option("--size", type=Size(), default="900x760", show_default=True, metavar="WxH",
              help="Picture size in pixels.")
@json_option
def command(model, params, materials, phi_d, phi_h, resolution, floor, channel, out, size,
            as_json):
    """The BRDF over θh (x) and θd (y) at a fixed φd: Rusinkiewicz's half/difference view.

    Each pixel is f_r(wi, wo) for the pair with half-vector angle θh and difference angle θd
    (at φd, and φh for anisotropic models), on a logarithmic colour scale in 1/sr; pairs
    with a direction below the horizon are grey and hatched. Works for any model, tabulated
    ones included.

    \b
    Examples:
      brdfviz slice cook-torrance -p alpha=0.2 -p fresnel=schlick --phi-d 90 --out ct.png
      brdfviz slice --material data/materials/plastic.toml --out plastic_slice.png
    """
    import math
    output_check(out, (".png",), "--out")
    brdf = build_material(model, params, materials, "slice")
    from brdfviz.images import save_figure
    from brdfviz.plots.slice import half_diff_slice, slice_figure
    from brdfviz_cli.output import describe, echo_json
    s = half_diff_slice(brdf, phi_d, resolution=resolution, phi_h=phi_h)
    from brdfviz.plots.lobe import reduce_channels
    value = reduce_channels(s.f, channel)
    fig = slice_figure(s, label=describe(brdf), channel=channel, size=size, floor=floor)
    save_figure(fig, out)
    import numpy as np
    k = np.unravel_index(np.argmax(np.where(s.valid, value, -1)), value.shape)
    summary = {"path": out, "size": list(size), "model": brdf, "phi_d_deg": phi_d,
               "phi_h_deg": phi_h, "resolution": resolution,
               "max": float(value[k]), "max_at_deg": {"theta_h": math.degrees(s.theta_h[k[1]]),
                                                      "theta_d": math.degrees(s.theta_d[k[0]])},
               "valid_fraction": float(s.valid.mean())}
    if as_json:
        echo_json(summary)
        return
    click.echo(f"wrote {out}: {size[0]}x{size[1]} θh/θd slice at φd = {phi_d:g}° of "
               f"{describe(brdf)}")
    at = summary["max_at_deg"]
    click.echo(f"max f_r {summary['max']:.5g} 1/sr at θh = {at['theta_h']:.3g}°, "
               f"θd = {at['theta_d']:.3g}°; "
               f"{100 * summary['valid_fraction']:.1f}% of the pixels above the horizon")
