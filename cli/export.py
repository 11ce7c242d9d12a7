"""``brdfviz export``: a material as a Mitsuba 3 BSDF or a pbrt-v4 Material statement."""

import click

from .options import build_model, json_option, model_options


@click.command("export", short_help="Write a material as a Mitsuba 3 BSDF or a pbrt-v4 "
                                    "Material.")
@model_options
@click.option("--to", "to", type=click.Choice(["mitsuba", "pbrt"]), required=True,
              help="The renderer: mitsuba (Mitsuba 3 BSDF, XML or Python dict) or pbrt "
                   "(a pbrt-v4 Material statement).")
@click.option("--out", "out", metavar="FILE.{xml,py,json,pbrt}",
              help="Where to write: .xml (a <bsdf> fragment), .py (bsdf = {...} for "
                   "mitsuba.load_dict), .json (the dict) or .pbrt; the notes go in as comments. "
                   "Without --out the export is printed.")
@click.option("--approximate", is_flag=True,
              help="Also write a near equivalent (Schlick's F, pbrt-v4's masking and layered "
                   "coat); the notes say what differs and by how much.")
@json_option
def command(model, params, material, to, out, approximate, as_json):
    """Write a model as the renderer's material, or say in one line why it has none.

    Exact where the renderer has the same f_r: Lambert -> diffuse, Cook-Torrance (GGX or
    Beckmann, F none, dielectric or conductor) -> roughconductor, a Lambertian base plus
    microfacet lobes -> a blendbsdf of them (Mitsuba 3). pbrt-v4's conductor and
    coateddiffuse differ in masking (height-correlated) and coat, so they need
    --approximate. alpha is the raw microfacet α in both (pbrt with remaproughness false).
    The lecture's Phong and Blinn, the normalized lobes, Ward and tables have no equivalent.

    \b
    Examples:
      brdfviz export --material data/materials/gold.toml --to mitsuba --out gold.xml
      brdfviz export --material data/materials/plastic.toml --to mitsuba --out plastic.py
      brdfviz export cook-torrance -p alpha=0.2 -p fresnel=conductor -p eta=0.2 -p k=3 --to pbrt
      brdfviz export --material data/materials/gold.toml --to pbrt --approximate --out gold.pbrt
    """
    from brdfviz.export import RENDERERS, export_format, export_material
    from brdfviz.files import check_writable, write_text_atomic
    from brdfviz_cli.output import echo_json

    fmt = export_format(out, to) if out is not None else None
    if out is not None:
        check_writable(out)
    result = export_material(build_model(model, params, material), to, approximate=approximate)
    if out is not None:
        write_text_atomic(out, result.text(fmt))
    if as_json:
        echo_json({"to": to, "renderer": RENDERERS[to], "exact": result.exact,
                   "notes": list(result.notes), "out": out, "model": result.source,
                   "mitsuba": result.mitsuba, "xml": result.xml if result.mitsuba else None,
                   "pbrt": result.pbrt})
        return
    if out is None:
        click.echo(result.text("xml") + "\n" + result.python if to == "mitsuba"
                   else result.text("pbrt"), nl=False)
        return
    kind = result.mitsuba["type"] if result.mitsuba else result.pbrt.split('"')[1]
    click.echo(f"wrote {out}: {RENDERERS[to]} {kind} "
               f"({'exact' if result.exact else 'approximate'})")
    for note in result.notes:
        click.echo(f"  {note}")
