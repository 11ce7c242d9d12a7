"""``brdfviz fit``: fit analytic models to a table (MERL .binary, CSV or NPZ)."""

import difflib
import math
import os

import click

from .options import NameValue, json_option, output_check, parse_value, renamed

METRICS = ("cbrt-cos", "log-cos", "linear-cos")    # brdfviz.gonio.fit.METRICS (not imported:
DEFAULT_SAMPLES = 50_000                            # --help stays instant)


@click.command("fit", short_help="Fit analytic models to a table (MERL, CSV or NPZ).")
@click.argument("table_path", metavar="TABLE")
@click.argument("models", nargs=-1, metavar="[MODEL]...")
@click.option("-p", "--param", "params", multiple=True, type=NameValue(),
              help="Hold a parameter fixed, repeatable, e.g. -p fresnel=schlick -p "
                   "distribution=beckmann -p f0=0.04. Choices are always fixed (default: the "
                   "model's default, or the --material's). With several models, each takes "
                   "the -p it has.")
@click.option("--material", "materials", multiple=True, metavar="FILE.toml",
              help="A material to fit, repeatable: its model is fitted starting from its "
                   "values, its choices (distribution, fresnel, ...) held fixed.")
@click.option("--bound", "bounds", multiple=True, type=NameValue(), metavar="NAME=LO,HI",
              help="Narrow a fitted parameter's range, e.g. --bound alpha=0.01,0.5.")
@click.option("--metric", type=click.Choice(METRICS), default="cbrt-cos", show_default=True,
              help="Residual: cube root (cbrt-cos), log(1 + x) (log-cos) or plain (linear-cos) "
                   "of f_r cos θi, table against model.")
@click.option("--starts", type=click.IntRange(1, 100), default=3, show_default=True,
              metavar="N", help="Starts of the optimizer, log-spaced in α, n, σ, η and "
                                "roughness; the best wins (a --material is fitted from its "
                                "own values).")
@click.option("--subsample", "samples", type=click.IntRange(min=0), default=DEFAULT_SAMPLES,
              show_default=True, metavar="N",
              help="Fit on at most N valid samples drawn at random (0: all; the optimizer "
                   "needs about 1.5 kB per sample). The errors are reported on all valid "
                   "samples.")
@click.option("--seed", type=int, default=0, show_default=True, metavar="S",
              help="Seed of the subsample.")
@click.option("--delta-e/--no-delta-e", "delta_e", default=True, show_default=True,
              help="Render a lit sphere with the table (trilinear lookup) and with each fit and "
                   "report their CIEDE2000 difference (3-channel tables).")
@click.option("--out", "out", metavar="FILE.toml",
              help="Write the fitted material (a material file every command takes, with the "
                   "table, the errors and the settings of the fit in comments). Several "
                   "models: FILE-MODEL.toml each.")
@click.option("--plot-out", "plot", metavar="OUT.png",
              help="Write a figure of the table samples against the fitted lobes in the plane "
                   "of incidence.")
@click.option("--theta-i", "theta_i", default="15,45,70", show_default=True,
              metavar="DEG,DEG,...", help="Incidence angles of the --plot-out panels, degrees.")
@renamed("--model", "MODEL", "give the models to fit after the table: brdfviz fit TABLE MODEL "
         "[MODEL ...]")
@renamed("--samples", "--subsample", "the valid samples the optimizer uses (--samples is the "
         "K x K pixel samples of sphere and raster)")
@renamed("--plot", "--plot-out", "the figure of the samples against the fits (--out writes "
         "the fitted material FILE.toml)")
@json_option
def command(table_path, models, params, materials, bounds, metric, starts, samples, seed,
            delta_e, out, plot, theta_i, as_json):
    """Fit analytic BRDF models to a measured or emulated table.

    Minimizes the RMS of T(f_model cos θi) − T(f_table cos θi) over the table's valid samples
    and channels (T the --metric) with bounded trust-region least squares
    (scipy.optimize.least_squares), from several starts. Colour parameters are fitted per
    channel, scalars shared. Prints the fitted parameters, the errors (the metric, RMS of
    f_r in 1/sr, relative L2, and the ΔE2000 of spheres rendered with table and fit), the
    evaluations and the time. --out writes the fit as a material file: render it with
    'brdfviz sphere --material FILE.toml'.

    \b
    Examples:
      brdfviz fit plastic.binary cook-torrance -p fresnel=schlick --out fitted.toml
      brdfviz fit t.csv cook-torrance lambert -p fresnel=schlick --plot-out fit.png
      brdfviz fit t.npz ward --subsample 0 --starts 5 --json
      brdfviz fit t.npz cook-torrance -p fresnel=dielectric --bound alpha=0.01,0.5
      brdfviz fit t.binary --material data/materials/gold.toml --out gold-fitted.toml
      brdfviz fit gold.binary principled -p anisotropic=0 --plot-out fit.png
    """
    # one BLAS thread: the optimizer's SVDs of tall, thin Jacobians gain nothing from more,
    # and OpenBLAS threads that spin on a busy machine made them ~15x slower (measured)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    jobs = _jobs(models, materials)
    classes = [cls for _, cls, _, _ in jobs]
    fixed = [{**file_fixed, **given}
             for (_, _, file_fixed, _), given in zip(jobs, _fixed(classes, params))]
    limits = _bounds(classes, bounds, fixed)
    thetas = _thetas(theta_i) if plot else None
    output_check(plot, (".png",), "--plot-out")
    paths = _material_paths(out, jobs)

    import time
    from brdfviz.tables import read_table
    from brdfviz.gonio.fit import fit_table, fit_provenance, sphere_delta_e

    t0 = time.perf_counter()
    table = read_table(table_path)
    t_read = time.perf_counter() - t0
    reference, why_not = None, None
    if delta_e:
        reference, why_not = _reference(table)
    fits, entries = [], []
    for k, (name, cls, _, start) in enumerate(jobs):
        fit = fit_table(table, cls.name, metric=metric,
                        starts=[start] if start is not None else starts,
                        samples=samples or None, seed=seed, fixed=fixed[k],
                        bounds=limits[k])
        entry = fit.summary()
        entry["label"] = name
        entry["default_choices"] = _default_choices(cls, fixed[k], entry["params"])
        if reference is not None:
            t1 = time.perf_counter()
            entry["delta_e"] = sphere_delta_e(reference, fit.brdf)
            entry["delta_e"]["time_s"] = time.perf_counter() - t1
        else:
            entry["delta_e"] = None
        fits.append(fit)
        entries.append(entry)
    if plot is not None:
        from brdfviz.images import save_figure
        from brdfviz.plots.fit import plot_fit
        save_figure(plot_fit(table, fits, theta_i_deg=thetas,
                             title=f"{table_path}: table samples against fitted lobes"), plot)
    if paths:
        from brdfviz.materials import write_material
        for fit, entry, path in zip(fits, entries, paths):
            write_material(path, fit.brdf, fit_provenance(fit, table_path, table,
                                                           entry["delta_e"], seed=seed))
            entry["out"] = path
    summary = {"table": _table_summary(table, table_path, t_read), "metric": metric,
               "delta_e_note": why_not, "fits": entries, "plot": plot}
    if as_json:
        from brdfviz_cli.output import echo_json
        echo_json(summary)
    else:
        _print(summary)


def _jobs(models, materials):
    """[(label, model class, fixed values of a material file, start values or None), ...]:
    each MODEL, then each --material (its choices fixed, its numbers the start)."""
    from brdfviz.brdf import model_class
    from brdfviz.materials import is_table_path, read_material
    jobs = []
    for name in models:
        if is_table_path(name):
            raise click.UsageError(f"{name} is a table: give one TABLE (first), then the "
                                   f"models to fit to it")
        jobs.append((name, model_class(name), {}, None))
    for path in materials:
        spec = read_material(path)
        cls = model_class(spec["model"])
        known = {p.name: p for p in cls.PARAMS}
        values = {k: v for k, v in spec.items() if k != "model"}
        fixed = {k: v for k, v in values.items() if known[k].kind not in ("scalar", "color")}
        start = {k: v for k, v in values.items() if k not in fixed}
        jobs.append((os.path.basename(path), cls, fixed, start))
    if not jobs:
        raise click.UsageError("no model to fit: give them after the table, brdfviz fit TABLE "
                               "MODEL [MODEL ...] (e.g. cook-torrance), or --material FILE.toml")
    return jobs


def _material_paths(out, jobs):
    """The material file of each fit: ``out`` for one, FILE-NAME.toml for several."""
    if out is None:
        return None
    from brdfviz.files import check_writable
    if not out.lower().endswith(".toml"):
        raise click.BadParameter(f"{out}: the fitted material is a TOML file; give "
                                 f"FILE.toml", param_hint="'--out'")
    if len(jobs) == 1:
        paths = [out]
    else:
        stem = out[:-len(".toml")]
        names = [os.path.splitext(label)[0] for label, *_ in jobs]
        paths = [f"{stem}-{n}{'' if names.count(n) == 1 else f'-{k + 1}'}.toml"
                 for k, n in enumerate(names)]
    for path in paths:
        check_writable(path)
    return paths


def _fixed(classes, params):
    """[{param: value}, ...] per model from -p; a name no model has is an error. The values
    are checked here, before the table is read and before any model is fitted (fit_table
    checks them again, after reading the table, one model at a time)."""
    out = [{} for _ in classes]
    from brdfviz.errors import ParameterError
    for name, text in params:
        used = False
        for k, cls in enumerate(classes):
            known = {p.name: p for p in cls.PARAMS}
            if name not in known:
                continue
            used = True
            try:
                out[k][name] = known[name].validate(parse_value(known[name], text), cls.name)
            except ParameterError as e:
                raise click.BadParameter(str(e), param_hint="'-p'") from None
        if not used:
            names = sorted({p.name for cls in classes for p in cls.PARAMS})
            near = difflib.get_close_matches(name, names, n=1)
            hint = f"did you mean {near[0]!r}? " if near else ""
            raise click.BadParameter(f"no model being fitted ({', '.join(c.name for c in classes)})"
                                     f" has a parameter {name!r}; {hint}see 'brdfviz models'",
                                     param_hint="'-p'")
    return out


def _bounds(classes, bounds, fixed):
    """[{param: (low, high)}, ...] per model from --bound."""
    out = [{} for _ in classes]
    for name, text in bounds:
        try:
            lo, hi = (float(v) for v in text.split(","))
        except ValueError:
            raise click.BadParameter(f"{name}={text} is not NAME=LO,HI (two numbers)",
                                     param_hint="'--bound'") from None
        if math.isnan(lo) or math.isnan(hi) or lo > hi:
            raise click.BadParameter(f"{name}={text}: give LO <= HI", param_hint="'--bound'")
        used = False
        for k, cls in enumerate(classes):
            known = {p.name: p for p in cls.PARAMS if p.kind in ("scalar", "color")}
            if name in known and name not in fixed[k]:
                out[k][name] = (lo, hi)
                used = True
        if not used:
            raise click.BadParameter(f"{name!r} is not a fitted (scalar or colour, not -p fixed) "
                                     f"parameter of {', '.join(c.name for c in classes)}",
                                     param_hint="'--bound'")
    return out


def _default_choices(cls, fixed, params):
    """{name: [the other choices]} of the model's choice parameters that neither -p nor a
    --material set: the fit held them at their defaults, which may not suit the table
    (cook-torrance's default fresnel=none fits a plastic badly), so the output names them."""
    return {p.name: [c for c in p.choices if c != params.get(p.name)]
            for p in cls.PARAMS if p.kind == "choice" and p.name not in fixed}


def _thetas(text):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise click.BadParameter(f"{text!r} is not a list of angles, e.g. 15,45,70",
                                 param_hint="'--theta-i'") from None
    if not values or len(values) > 6 or any(not 0 <= v < 90 for v in values):
        raise click.BadParameter(f"{text!r}: give 1 to 6 incidence angles in [0, 90) degrees",
                                 param_hint="'--theta-i'")
    return values


def _reference(table):
    """The table as a renderable model (trilinear lookup), or (None, the reason)."""
    if table.channels != 3:
        return None, f"ΔE2000 needs 3 channels (RGB); the table has {table.channels}"
    from brdfviz.brdf.tabulated import Tabulated
    return Tabulated.from_table(table, lookup="trilinear"), None


def _table_summary(table, path, t_read):
    import numpy as np
    return {"path": path, "grid": table.grid, "dims": getattr(table, "dims", None),
            "samples": len(table), "valid": int(np.count_nonzero(table.valid)),
            "channels": table.channels, "read_s": t_read}


def _value(v):
    if isinstance(v, list):
        if v and all(x == v[0] for x in v):
            return f"{v[0]:.6g}"
        return ", ".join(f"{x:.6g}" for x in v)
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _print(summary):
    t = summary["table"]
    dims = f" {'x'.join(map(str, t['dims']))}" if t["grid"] == "merl" and t["dims"] else ""
    click.echo(f"table {t['path']}: {t['grid']} grid{dims}, {t['valid']:,} valid of "
               f"{t['samples']:,} samples, {t['channels']} channels (read in "
               f"{t['read_s']:.2f} s)")
    for entry in summary["fits"]:
        e = entry["errors"]
        click.echo("")
        origin = "" if entry["label"] == entry["model"] else f" (from {entry['label']})"
        click.echo(f"{entry['model']}{origin}: metric {entry['metric']}, "
                   f"{entry['samples']:,} samples, "
                   f"{len(entry['starts'])} start(s), {entry['evaluations']} evaluations, "
                   f"{entry['time_s']:.2f} s")
        params = entry["params"]
        for name in entry["free"]:
            lo, hi = entry["bounds"][name]
            click.echo(f"  {name:<12} {_value(params[name])}    (fitted in [{lo:g}, {hi:g}])")
        others = [f"{k}={_value(v)}" for k, v in params.items()
                  if k not in entry["free"] and k != "model" and v is not None]
        if others:
            click.echo(f"  fixed: {' '.join(others)}")
        held = [f"{k}={params[k]} (or {', '.join(v)})"
                for k, v in entry.get("default_choices", {}).items() if v]
        if held:
            click.echo(f"  defaults, not chosen: {'; '.join(held)}; choose with -p NAME=VALUE")
        line = (f"  error: metric {e['metric']:.4g}, RMS {e['rms']:.4g} 1/sr, relative "
                f"{100 * e['relative']:.3g} % (on {e['samples']:,} valid samples)")
        click.echo(line)
        if "rms_truth" in e:
            click.echo(f"  against the table's noise-free values: RMS {e['rms_truth']:.4g} 1/sr, "
                       f"relative {100 * e['relative_truth']:.3g} %")
        de = entry["delta_e"]
        if de is not None:
            click.echo(f"  ΔE2000 of lit spheres, table vs fit: mean {de['mean']:.3g}, 95th "
                       f"percentile {de['p95']:.3g}, max {de['max']:.3g} ({de['pixels']} px)")
        if len(entry["starts"]) > 1:
            parts = []
            for k, s in enumerate(entry["starts"]):
                start = ", ".join(f"{n}={_value(v)}" for n, v in s["start"].items()
                                  if n in ("alpha", "n", "p", "s", "sigma", "eta", "roughness"))
                mark = " *" if k == entry["best_start"] else ""
                parts.append(f"{start or 'defaults'} -> {s['metric']:.4g}{mark}")
            click.echo("  starts: " + "; ".join(parts))
    if summary["delta_e_note"]:
        click.echo(f"(no ΔE2000: {summary['delta_e_note']})")
    for entry in summary["fits"]:
        if entry.get("out"):
            click.echo(f"wrote {entry['out']}: the fitted {entry['model']} as a material file")
    if summary["plot"]:
        click.echo(f"wrote {summary['plot']}")
