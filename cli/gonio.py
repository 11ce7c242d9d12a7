"""``brdfviz gonio``: measure a model with the emulated gonioreflectometer into a table file."""

import click

from .options import build_material, json_option, material_options, renamed

PROGRESS_SECONDS = 2.0          # show a progress bar when the estimate is longer than this

class Step(click.ParamType):
    """One angular step in degrees (the old ``--step-deg DTHETA,DPHI`` names its successors)."""

    name = "float"

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        if "," in str(value):
            self.fail(f"{value!r}: --step-deg takes one step (both axes); for two give "
                      f"--step-theta-deg and --step-phi-deg, the instrument file's keys",
                      param, ctx)
        try:
            return float(value)
        except ValueError:
            self.fail(f"{value!r} is not a number of degrees", param, ctx)


#: the instrument settings that are flags: (key of an instrument file, type, metavar, help);
#: each flag is its key with '-' for '_' (brdfviz.gonio.instrument has every key)
SETTINGS = (
    ("step_deg", Step(), "DEG",
     "Angular step of the regular / anisotropic grid in θ and φ (default 5)."),
    ("step_theta_deg", float, "DEG", "The θ step alone (default --step-deg)."),
    ("step_phi_deg", float, "DEG", "The φ step alone (default --step-deg)."),
    ("noise", float, "REL", "Multiplicative sensor noise: relative standard deviation."),
    ("dark", float, "ABS", "Additive dark noise, 1/sr (std)."),
    ("jitter_deg", float, "DEG",
     "Angular misalignment/jitter of each arm (std of each tangent component)."),
    ("aperture_deg", float, "DEG",
     "Half-angle of the source and detector cones f_r is averaged over."),
    ("aperture_samples", int, "K",
     "Direction pairs per sample for the aperture average (default 16)."),
    ("max_theta_deg", float, "DEG",
     "Grazing limit: samples with θi or θo beyond it are invalid."),
    ("quantization", float, "STEP",
     "Sensor quantization step in 1/sr (or give --bits)."),
    ("bits", int, "N",
     "An ADC of 2**N levels over [0, --saturation] (instead of --quantization)."),
    ("saturation", float, "MAX",
     "Saturation level in 1/sr: readings above are clipped and marked invalid."),
)


def flag_of(key):
    """The flag of an instrument file's key: ``max_theta_deg`` -> ``--max-theta-deg``."""
    return "--" + key.replace("_", "-")


def settings_options(f):
    """One option per entry of :data:`SETTINGS`, each passed as ``setting_<key>``."""
    for key, kind, metavar, text in reversed(SETTINGS):
        f = click.option(flag_of(key), f"setting_{key}", type=kind, metavar=metavar,
                         help=text)(f)
    return f


@click.command("gonio", short_help="Measure a model with the emulated gonioreflectometer "
                                   "into a table (MERL .binary, CSV, NPZ).")
@material_options(many=False)
@click.option("--instrument", "instrument_file", metavar="FILE.toml",
              help="Instrument settings: a TOML file whose keys are the names of these flags "
                   "with _ for - (grid, step_deg, dims, directions, noise, ..., quantization, "
                   "bits, saturation; angles in degrees). Flags given override the file.")
@click.option("--grid", type=click.Choice(["merl", "regular", "anisotropic", "directions"]),
              help="Sampling pattern: MERL half/difference grid (3D; default), regular "
                   "angular grid with φi = 0 (isotropic), anisotropic 4D angular grid, or the "
                   "pairs of --directions.")
@click.option("--dims", metavar="NH,ND,NF",
              help="Resolution of the half/difference grid (default 90,90,180; a .binary "
                   "file needs that).")
@click.option("--directions", metavar="PAIRS.npy",
              help="(N, 6) .npy of direction pairs (wi xyz, wo xyz) for --grid directions.")
@settings_options
@click.option("--seed", type=click.IntRange(0, 2 ** 63 - 1), metavar="N",
              help="Seed of every random effect (default: a fresh one, recorded in the file).")
@click.option("--truth", is_flag=True, help="Also record the noise-free f_r (CSV/NPZ).")
@click.option("--out", "out", required=True, metavar="TABLE.{binary,csv,npz}",
              help="The table file; the suffix picks the format.")
@click.option("--force", is_flag=True,
              help="Write even if the estimate says it will not fit on disk or takes > 1 h.")
@renamed("--quantize", "--quantization STEP or --bits N",
         "the names of the instrument file's keys quantization and bits")
@renamed("--saturate", "--saturation", "the name of the instrument file's key")
@json_option
def command(model, params, materials, instrument_file, grid, dims, directions, seed, truth,
            out, force, as_json, **settings):
    """Measure a model (MODEL -p NAME=VALUE or --material FILE.toml) with an emulated
    gonioreflectometer and write the table to --out.

    The size and time are estimated first and printed (stderr); the command refuses when
    the file would not fit on the disk or would take more than an hour, unless --force.
    Generation is streamed in chunks (memory stays bounded) and the file is written
    atomically. With --json a summary goes to stdout.

    \b
    Examples:
      brdfviz gonio cook-torrance -p alpha=0.2 -p fresnel=schlick -p f0=0.9 --out ggx.binary
      brdfviz gonio --material data/materials/gold.toml --grid regular --step-deg 5 \\
          --noise 0.02 --seed 1 --truth --out gold.csv
      brdfviz gonio lambert --instrument lab.toml --jitter-deg 0.5 --out l.npz --json
      brdfviz gonio ward --noise 0.01 --bits 12 --saturation 50 --seed 3 --out w.binary
    """
    import sys
    from brdfviz.gonio import Instrument, load_instrument
    from brdfviz.gonio.instrument import instrument_from_dict
    from brdfviz.tables import table_format
    from brdfviz.gonio.measure import (check_feasible, check_output, estimate, new_seed,
                                       write_measurement)
    from brdfviz.files import check_writable
    from brdfviz_cli.output import echo_json

    fmt = table_format(out, "--out")
    check_writable(out)
    brdf = build_material(model, params, materials, "gonio")
    base = load_instrument(instrument_file) if instrument_file else Instrument()
    flags = {}
    if grid is not None:
        flags["grid"] = grid
    if dims is not None:
        try:
            flags["dims"] = [int(x) for x in dims.split(",")]
        except ValueError:
            raise click.BadParameter(f"{dims!r} is not three integers NH,ND,NF",
                                     param_hint="'--dims'") from None
    if directions is not None:
        flags["directions"] = directions
        flags.setdefault("grid", "directions")
    given = {key[len("setting_"):]: v for key, v in settings.items() if v is not None}
    if "step_deg" in given:             # one step for both axes, over a file's per-axis ones
        flags["step_theta_deg"] = flags["step_phi_deg"] = None
    if "quantization" in given:         # a flag's quantization replaces a file's, either kind
        flags["bits"] = 0
    if "bits" in given:
        flags["quantization"] = 0.0
    flags.update(given)
    inst = instrument_from_dict({**base.as_dict(), **flags}, "command line" if not instrument_file
                                else f"{instrument_file} with flags")
    check_output(brdf, inst, out, truth=truth)
    est = estimate(brdf, inst, fmt, truth=truth)
    if not force:
        check_feasible(est, out)          # a refusal is one error line with the estimate
    if not as_json:
        click.echo(f"brdfviz gonio: {est['samples']} samples ({inst.grid} grid) -> {out}: about "
                   f"{est['bytes'] / 1e6:.4g} MB, {est['seconds']:.2g} s", err=True)
    seed = new_seed() if seed is None else seed

    if est["seconds"] > PROGRESS_SECONDS and not as_json:
        with click.progressbar(length=est["samples"], label="measuring", file=sys.stderr) as bar:
            done = [0]

            def progress(n):
                bar.update(n - done[0])
                done[0] = n
            summary = write_measurement(brdf, inst, out, seed=seed, truth=truth,
                                        progress=progress)
    else:
        summary = write_measurement(brdf, inst, out, seed=seed, truth=truth)
    summary.update({"model": brdf.name, "instrument": inst.record(), "estimate": est})
    if as_json:
        echo_json(summary)
    else:
        click.echo(f"wrote {out}: {summary['samples']} samples ({summary['valid']} valid), "
                   f"{summary['bytes']} bytes, seed {summary['seed']}, "
                   f"{summary['seconds']:.3g} s")
