"""``brdfviz check``: physical properties of a model (reciprocity, energy, positivity, ...)."""

import click

from .options import build_material, json_option, material_options


@click.command("check", short_help="Check physical properties (with --strict, exit 1 if one fails).")
@material_options(many=False)
@click.option("--strict", is_flag=True, help="Exit with status 1 if a property fails.")
@click.option("--seed", type=int, default=0, show_default=True, metavar="S",
              help="Random seed of the sampled directions.")
@json_option
def command(model, params, materials, strict, seed, as_json):
    """Check a model's physical properties and print a table of them.

    Exit status 0 whatever the verdict, unless --strict: then 1 when a property fails.

    \b
    Examples:
      brdfviz check phong-normalized -p reflectance=0.3 -p specular=0.6
      brdfviz check phong -p p=50 --strict
      brdfviz check --material data/materials/plastic.toml --json
    """
    brdf = build_material(model, params, materials, "check")

    from brdfviz.check import check_brdf
    from brdfviz_cli.output import echo_json

    report = check_brdf(brdf, seed=seed)
    if as_json:
        echo_json({"model": brdf, "report": report.as_dict()})
    else:
        click.echo(report.table().rstrip("\n"))
    if strict and not report.passed:
        click.get_current_context().exit(1)
