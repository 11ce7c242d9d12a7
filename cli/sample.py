"""``brdfviz sample``: a model's own sampling for one light direction, tested and drawn."""

import click

from .options import (Size, build_model, incidence_options, json_option, model_options,
                      output_check)


@click.command("sample", short_help="A model's importance sampling: chi² test, efficiency, "
                                    "picture.")
@model_options
@incidence_options(horizon=False)
@click.option("--samples", type=click.IntRange(1000, 10 ** 7), default=100_000,
              show_default=True, metavar="N", help="Directions drawn by the model's sample().")
@click.option("--seed", type=int, default=0, show_default=True, metavar="S",
              help="Random seed (the pilot run that picks the lobe's grid uses S + 1).")
@click.option("--out", metavar="FILE.png",
              help="Write the picture: the sampled directions, the model's pdf and "
                   "f_r cos θo / albedo, side by side in an equal-area projection.")
@click.option("--size", type=Size(), default="1500x600", show_default=True, metavar="WxH",
              help="Size of one row of the picture (a second row zooms into the lobe).")
@json_option
def command(model, params, material, theta_i, phi_i, samples, seed, out, size, as_json):
    """Test a model's importance sampling (sample and pdf) for the light at θi, φi.

    Draws N directions wo, then: Pearson's chi² test of their histogram against the pdf on
    the (cos θo, φo) grid of the hemisphere, and on a cap about the lobe when the samples
    crowd into one; the weights f_r cos θo / pdf, whose mean estimates the directional
    albedo, their variance and the efficiency E[w]²/E[w²] (1: a perfect match); the fraction
    of samples above the horizon against ∫ pdf.

    \b
    Examples:
      brdfviz sample cook-torrance -p alpha=0.05 --theta-i 70 --out s.png
      brdfviz sample principled -p roughness=0.3 -p clearcoat=1 --theta-i 45 --json
      brdfviz sample --material data/materials/plastic.toml --samples 400000 --out p.png
    """
    output_check(out, (".png",), "--out")
    brdf = build_model(model, params, material)

    import math
    from brdfviz.sampling import study_sampling
    from brdfviz_cli.output import describe, echo_json, number

    study = study_sampling(brdf, math.radians(theta_i), math.radians(phi_i), samples, seed)
    label = describe(brdf)
    if out:
        from brdfviz.images import save_figure
        from brdfviz.plots.sampling import sampling_figure
        save_figure(sampling_figure(study, label=label, size=size), out)
    stats = study.as_dict()
    if as_json:
        echo_json({"model": brdf, **stats, "out": out})
        return
    click.echo(label)
    click.echo(f"light at θi = {theta_i:g}°, φi = {phi_i:g}°; {samples:,} samples, seed {seed}")
    for key, name in (("chi2_hemisphere", "hemisphere (cos θo, φo) grid"),
                      ("chi2_lobe", "lobe cap")):
        t = stats[key]
        if t is None:
            if key == "chi2_hemisphere":
                click.echo(f"chi² {name}: not made, the lobe is narrower than its cells")
            continue
        where = (f" of {t['cap_deg']:.3g}° in {'wo' if t['space'] == 'wo' else 'h'} space"
                 if key == "chi2_lobe" else "")
        click.echo(f"chi² {name}{where}: {t['statistic']:.5g} on {t['dof']} degrees of "
                   f"freedom, p = {t['p_value']:.3g}")
    est = ", ".join(f"{number(v, 6)} ± {number(e, 2)}"
                    for v, e in zip(stats["albedo_estimate"], stats["stderr"]))
    click.echo(f"albedo: mean weight {est} (quadrature "
               f"{', '.join(number(v, 6) for v in stats['albedo_quadrature'])})")
    click.echo(f"weights: variance {number(stats['weight_variance'], 4)}, efficiency "
               f"E[w]²/E[w²] = {number(stats['efficiency'], 5)}")
    click.echo(f"sampled mass {stats['sampled_mass']:.6f}, ∫ pdf {stats['pdf_mass']:.6f}")
    if out:
        click.echo(f"wrote {out}")
