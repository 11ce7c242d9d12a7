"""``brdfviz fit``: fit analytic models to a table (MERL .binary, CSV or NPZ)."""

import difflib
import math

import click

from .options import NameValue, json_option, output_check, parse_value

METRICS = ("cbrt-cos", "log-cos", "linear-cos")    # brdfviz.gonio.fit.METRICS (not imported:
DEFAULT_SAMPLES = 50_000                            # --help stays instant)


@click.command("fit", short_help="Fit analytic models to a table (MERL, CSV or NPZ).")
@click.argument("table_path", metavar="TABLE")
@click.option("--model", "models", multiple=True, required=True, metavar="NAME",
              help="The model to fit (repeat to fit several), e.g. cook-torrance, "
                   "blinn-phong-normalized, ward, oren-nayar, lambert (see 'brdfviz models').")
@click.option("-p", "--param", "params", multiple=True, type=NameValue(),
              help="Hold a parameter fixed, repeatable, e.g. -p fresnel=schlick -p "
                   "distribution=beckmann -p f0=0.04. Choices are always fixed (default: the "
                   "model's default). With several --model, each takes the -p it has.")
@click.option("--bound", "bounds", multiple=True, type=NameValue(), metavar="NAME=LO,HI",
              help="Narrow a fitted parameter's range, e.g. --bound alpha=0.01,0.5.")
@click.option("--metric", type=click.Choice(METRICS), default="cbrt-cos", show_default=True,
              help="Residual: cube root (cbrt-cos), log(1 + x) (log-cos) or plain (linear-cos) "
                   "of f_r cos θi, table against model.")
@click.option("--starts", type=click.IntRange(1, 100), default=3, show_default=True,
              metavar="N", help="Starts of the optimizer, log-spaced in α, n, σ, η and "
                                "roughness; the best wins.")
@click.option("--samples", type=click.IntRange(min=0), default=DEFAULT_SAMPLES,
              show_default=True, metavar="N",
              help="Fit on at most N valid samples drawn at random (0: all; the optimizer "
                   "needs about 1.5 kB per sample). The errors are reported on all valid "
                   "samples.")
@click.option("--seed", type=int, default=0, show_default=True, metavar="S",
              help="Seed of the subsample.")
@click.option("--delta-e/--no-delta-e", "delta_e", default=True, show_default=True,
              help="Render a lit sphere with the table (trilinear lookup) and with each fit and "
                   "report their CIEDE2000 difference (3-channel tables).")
@click.option("--plot", "plot", metavar="OUT.png",
              help="Write a figure of the table samples against the fitted lobes in the plane "
                   "of incidence.")
@click.option("--theta-i", "theta_i", default="15,45,70", show_default=True,
              metavar="DEG,DEG,...", help="Incidence angles of the --plot panels, degrees.")
@json_option
def command(table_path, models, params, bounds, metric, starts, samples, seed, delta_e, plot,
            theta_i, as_json):
    """Fit analytic BRDF models to a measured or emulated table.

    Minimizes the RMS of T(f_model cos θi) − T(f_table cos θi) over the table's valid samples
    and channels (T the --metric) with bounded trust-region least squares
    (scipy.optimize.least_squares), from several starts. Colour parameters are fitted per
    channel, scalars shared. Prints the fitted parameters, the errors (the metric, RMS of
    f_r in 1/sr, relative L2, and the ΔE2000 of spheres rendered with table and fit), the
    evaluations and the time.

    \b
    Examples:
      brdfviz fit plastic.binary --model cook-torrance -p fresnel=schlick
      brdfviz fit t.csv --model cook-torrance -p fresnel=schlick --model lambert --plot fit.png
      brdfviz fit t.npz --model ward --samples 0 --starts 5 --json
      brdfviz fit t.npz --model cook-torrance -p fresnel=dielectric --bound alpha=0.01,0.5
      brdfviz fit gold.binary --model principled -p anisotropic=0 --plot fit.png
    """
    import os
    # one BLAS thread: the optimizer's SVDs of tall, thin Jacobians gain nothing from more,
    # and OpenBLAS threads that spin on a busy machine made them ~15x slower (measured)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from brdfviz.brdf import model_class

    classes = [model_class(m) for m in models]
    fixed = _fixed(classes, params)
    limits = _bounds(classes, bounds, fixed)
    thetas = _thetas(theta_i) if plot else None
    output_check(plot, (".png",), "--plot")

    import time
    from brdfviz.tables import read_table
    from brdfviz.gonio.fit import fit_table, sphere_delta_e

    t0 = time.perf_counter()
    table = read_table(table_path)
    t_read = time.perf_counter() - t0
    reference, why_not = None, None
    if delta_e:
        reference, why_not = _reference(table)
    fits, out = [], []
    for cls in classes:
        fit = fit_table(table, cls.name, metric=metric, starts=starts,
                        samples=samples or None, seed=seed, fixed=fixed[cls.name],
                        bounds=limits[cls.name])
        entry = fit.summary()
        if reference is not None:
            t1 = time.perf_counter()
            entry["delta_e"] = sphere_delta_e(reference, fit.brdf)
            entry["delta_e"]["time_s"] = time.perf_counter() - t1
        else:
            entry["delta_e"] = None
        fits.append(fit)
        out.append(entry)
    if plot is not None:
        from brdfviz.images import save_figure
        from brdfviz.plots.fit import plot_fit
        save_figure(plot_fit(table, fits, theta_i_deg=thetas,
                             title=f"{table_path}: table samples against fitted lobes"), plot)
    summary = {"table": _table_summary(table, table_path, t_read), "metric": metric,
               "delta_e_note": why_not, "fits": out, "plot": plot}
    if as_json:
        from brdfviz_cli.output import echo_json
        echo_json(summary)
    else:
        _print(summary)


def _fixed(classes, params):
    """{model name: {param: value}} from -p; a name no model has is an error. The values are
    checked here, before the table is read and before any model is fitted (fit_table checks
    them again, after reading the table, one model at a time)."""
    out = {cls.name: {} for cls in classes}
    from brdfviz.errors import ParameterError
    for name, text in params:
        used = False
        for cls in classes:
            known = {p.name: p for p in cls.PARAMS}
            if name not in known:
                continue
            used = True
            try:
                out[cls.name][name] = known[name].validate(parse_value(known[name], text),
                                                           cls.name)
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
    out = {cls.name: {} for cls in classes}
    for name, text in bounds:
        try:
            lo, hi = (float(v) for v in text.split(","))
        except ValueError:
            raise click.BadParameter(f"{name}={text} is not NAME=LO,HI (two numbers)",
                                     param_hint="'--bound'") from None
        if math.isnan(lo) or math.isnan(hi) or lo > hi:
            raise click.BadParameter(f"{name}={text}: give LO <= HI", param_hint="'--bound'")
        used = False
        for cls in classes:
            known = {p.name: p for p in cls.PARAMS if p.kind in ("scalar", "color")}
            if name in known and name not in fixed[cls.name]:
                out[cls.name][name] = (lo, hi)
                used = True
        if not used:
            raise click.BadParameter(f"{name!r} is not a fitted (scalar or colour, not -p fixed) "
                                     f"parameter of {', '.join(c.name for c in classes)}",
                                     param_hint="'--bound'")
    return out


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
        click.echo(f"{entry['model']}: metric {entry['metric']}, {entry['samples']:,} samples, "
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
    if summary["plot"]:
        click.echo(f"wrote {summary['plot']}")
