"""``brdfviz albedo``: directional albedo ρ(θi) by quadrature or Monte Carlo."""

import click

from .options import NumberList, build_models, json_option, models_options, output_check

THETAS = NumberList(what="angles in degrees", example="0,30,60,80")


PLOT_THETAS = tuple(range(90))          # degrees: the curve of --plot when --theta is not given


@click.command("albedo", short_help="Directional albedo ρ(θi) by quadrature or Monte Carlo.")
@models_options
@click.option("--theta", "theta", type=THETAS, default="0,30,60,80", show_default=True,
              metavar="DEG,DEG,...", help="Incidence angles θi in degrees, each in [0, 90].")
@click.option("--method", type=click.Choice(["quadrature", "mc"]), default="quadrature",
              show_default=True, help="Numerical quadrature, or Monte Carlo with a standard error.")
@click.option("--samples", type=click.IntRange(min=1), metavar="N",
              help="Monte Carlo samples per angle (--method mc; default: the library's).")
@click.option("--order", type=click.IntRange(min=1), metavar="N",
              help="Quadrature order (--method quadrature; default: the library's).")
@click.option("--seed", type=int, default=0, show_default=True, metavar="S",
              help="Random seed (--method mc).")
@click.option("--sampling", type=click.Choice(["model", "mixture", "cosine", "uniform"]),
              help="Density of the Monte Carlo directions (--method mc): the model's own "
                   "sampling (default), the cosine / log-radial mixture, cosine or uniform.")
@click.option("--plot", "plot", metavar="FILE.png",
              help="Also draw ρ(θi) of every model (MODEL/--material, further --material "
                   "files, --compare) with the white-furnace line ρ = 1; at θi = 0, 1, ..., "
                   "89° unless --theta is given.")
@json_option
@click.pass_context
def command(ctx, model, params, materials, compares, theta, method, samples, order, seed,
            sampling, plot, as_json):
    """Directional albedo ρ(θi) = ∫ f_r cos θo dωo per incidence angle and channel.

    ρ is the fraction of the light arriving from θi that is reflected: at most 1 for a model
    that conserves energy (the white-furnace test). Monte Carlo prints ± one standard error.

    \b
    Examples:
      brdfviz albedo lambert -p reflectance=0.8
      brdfviz albedo cook-torrance -p alpha=0.3 --theta 0,30,60,80,89
      brdfviz albedo phong --theta 0,45,85 --method mc --samples 100000 --seed 1
      brdfviz albedo cook-torrance -p alpha=0.01 --method mc --sampling mixture
      brdfviz albedo --material data/materials/gold.toml --json
      brdfviz albedo phong --compare phong-normalized --compare "cook-torrance alpha=0.3" \\
          --plot albedo.png
    """
    bad = [t for t in theta if not 0 <= t <= 90]
    if bad:
        raise click.BadParameter(f"{bad[0]:g} is not an incidence angle; give degrees in [0, 90]",
                                 param_hint="'--theta'")
    if method == "quadrature" and samples is not None:
        raise click.BadParameter("--samples applies to --method mc; use --order for quadrature",
                                 param_hint="'--samples'")
    if method == "mc" and order is not None:
        raise click.BadParameter("--order applies to --method quadrature; use --samples for mc",
                                 param_hint="'--order'")
    if method == "quadrature" and sampling is not None:
        raise click.BadParameter("--sampling applies to --method mc", param_hint="'--sampling'")
    output_check(plot, (".png",), "--plot")
    models = build_models(model, params, materials, compares)

    import numpy as np
    from brdfviz.radiometry import albedo

    def compute(brdf, degrees):
        return albedo(brdf, np.radians(np.asarray(degrees, dtype=float)), method=method,
                      order=order, samples=samples, seed=seed, sampling=sampling)

    results = [compute(brdf, theta) for _, brdf in models]
    if plot:
        from brdfviz.plots.albedo import plot_albedo
        from brdfviz.images import save_figure
        explicit = ctx.get_parameter_source("theta") != click.core.ParameterSource.DEFAULT
        curves = results if explicit else [compute(brdf, PLOT_THETAS) for _, brdf in models]
        fig = plot_albedo([(label, c) for (label, _), c in zip(models, curves)],
                          title=f"Directional albedo ρ(θi) ({method})")
        save_figure(fig, plot)
    if as_json:
        from brdfviz_cli.output import echo_json
        rows = [_json(brdf, r, theta, seed, method, sampling)
                for (_, brdf), r in zip(models, results)]
        if len(rows) == 1:
            echo_json({**rows[0], **({"plot": plot} if plot else {})})
        else:
            echo_json({"models": [{"label": label, **row}
                                  for (label, _), row in zip(models, rows)], "plot": plot})
        return
    for k, ((_, brdf), result) in enumerate(zip(models, results)):
        if k:
            click.echo("")
        _table(brdf, result, theta, method, seed, sampling)
    if plot:
        click.echo(f"wrote {plot}: ρ(θi) of {len(models)} model(s) with the white-furnace "
                   f"line")


def _json(brdf, result, theta, seed, method, sampling):
    import numpy as np
    from brdfviz_cli.output import channel_names
    value = np.asarray(result.value)
    mc = method == "mc"
    return {"model": brdf, "method": result.method, "evaluations": result.evaluations,
            "seed": seed if mc else None, "sampling": (sampling or "model") if mc else None,
            "theta_i_deg": list(theta),
            "channels": channel_names(value.shape[1]), "albedo": value,
            "stderr": np.asarray(result.stderr)}


def _table(brdf, result, theta, method, seed, sampling):
    import numpy as np
    from brdfviz_cli.output import channel_names, describe, number, table
    value = np.asarray(result.value)
    stderr = np.asarray(result.stderr)
    names = channel_names(value.shape[1])
    mc = method == "mc"
    click.echo(describe(brdf))
    if mc:
        click.echo(f"method mc ({sampling or 'model'} sampling), {result.evaluations} samples "
                   f"per angle, seed {seed}; ± is one standard error")
    else:
        click.echo(f"method quadrature, up to {result.evaluations} BRDF evaluations per angle")
    rows = []
    for t, v, e in zip(theta, value, stderr):
        rows.append([f"{t:g}"] + [number(x, 6) + (f" ± {number(s, 2)}" if mc else "")
                                  for x, s in zip(v, e)])
    click.echo(table(["θi [deg]"] + [f"ρ {n}" for n in names], rows))
