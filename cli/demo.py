"""``brdfviz demo``: write a tour of the toolkit into a directory."""

import click

from .options import json_option, legacy_argument


@click.command("demo", short_help="Write a tour of everything the toolkit does into a directory.")
@click.option("--out", "outdir", required=True, metavar="DIR",
              help="Directory for the tour (created; files in it are replaced atomically).")
@legacy_argument(lambda d, _: f"the output directory is --out DIR now, as for bench and "
                          f"campaign: brdfviz demo --out {d}")
@json_option
def command(outdir, as_json):
    """Write the models table, an albedo table (CSV) and plot, light-sweep contact sheets of a
    Lambertian and a glossy sphere, a directional/point/spot comparison and an RGB vs spectral
    comparison (PNG), lobes, slices, a measurement and its fits, the rasterizer against
    the exact sphere and the quick bench into DIR, with a README.md saying what each file is.

    DIR is created if needed; files in it are replaced atomically.

    \b
    Example:
      brdfviz demo --out out/
    """
    from brdfviz.demo import run_demo
    from brdfviz_cli.output import echo_json

    written = run_demo(outdir)
    if as_json:
        echo_json({"outdir": outdir, "written": written})
    else:
        for path in written:
            click.echo(f"wrote {path}")
