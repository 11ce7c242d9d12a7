"""``brdfviz eval``: f_r for one direction pair, or for an (N, 6) .npy of pairs."""

import math
import os
import sys

import click

from .options import NumberList, build_material, json_option, material_options, renamed


class Angles(NumberList):
    """THETA,PHI in degrees, within the ranges a table's angle columns take
    (brdfviz.tables.table.THETA_RANGE_DEG, PHI_RANGE_DEG)."""

    def __init__(self):
        super().__init__(count=2, what="THETA,PHI", example="30,0 (degrees)")

    def convert(self, value, param, ctx):
        # here, not at the top: --help imports no numpy
        from brdfviz.tables.table import PHI_RANGE_DEG, THETA_RANGE_DEG
        theta, phi = super().convert(value, param, ctx)
        (t0, t1), (p0, p1) = THETA_RANGE_DEG, PHI_RANGE_DEG
        if not (t0 <= theta <= t1 and p0 <= phi <= p1):
            self.fail(f"{value!r} is out of range: θ in [{t0:g}, {t1:g}] and φ in "
                      f"[{p0:g}, {p1:g}] degrees", param, ctx)
        return theta, phi


ANGLES = Angles()


class EvalCommand(click.Command):
    """The ``eval`` command, whose process starts numpy's OpenBLAS with one thread.

    eval does no linear algebra (f_r is elementwise; numba, for many pairs, has threads of its
    own), and OpenBLAS, loaded with numpy, sets up a thread pool and its buffers for every core
    before the first line of brdfviz runs: 40-45 ms of CPU on this 2-core machine, a quarter of
    numpy's import (``python -c "import numpy"`` with and without ``OPENBLAS_NUM_THREADS=1``,
    medians of 21 runs in turns). The variable is read when numpy is first imported, so it is
    set before the arguments are parsed (``--wi`` imports numpy); a value the user set is kept,
    and a process that has numpy already (a test runner) is left alone.
    """

    def parse_args(self, ctx, args):
        if "numpy" not in sys.modules:
            os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        return super().parse_args(ctx, args)


@click.command("eval", cls=EvalCommand,
               short_help="f_r of a model for one direction pair or an .npy of pairs.")
@material_options(many=False)
@click.option("--wi", type=ANGLES, metavar="THETA,PHI",
              help="Direction toward the light: polar angle from the normal and azimuth, degrees.")
@click.option("--wo", type=ANGLES, metavar="THETA,PHI",
              help="Direction toward the viewer, degrees.")
@click.option("--directions", "dirs", metavar="PAIRS.npy",
              help="(N, 6) float array: wi x y z then wo x y z per row, local frame (n = +z); "
                   "normalized on reading.")
@click.option("--out", "out", metavar="OUT.npy",
              help="Where --directions writes its (N, C) array of f_r [1/sr] (no cosine).")
@renamed("--dirs", "--directions", "the (N, 6) .npy of direction pairs, as in brdfviz gonio")
@json_option
def command(model, params, materials, wi, wo, dirs, out, as_json):
    """Evaluate f_r [1/sr] of a model for directions given in degrees or in a .npy file.

    With --wi and --wo: print f_r and f_r cos θi per channel. With --directions and --out:
    write f_r for every row of PAIRS.npy to OUT.npy. Directions below the horizon give 0.
    MODEL is a model name or a table file (.binary, .csv, .npz).

    \b
    Examples:
      brdfviz eval lambert -p reflectance=0.8 --wi 0,0 --wo 45,90
      brdfviz eval cook-torrance -p alpha=0.3 -p fresnel=schlick -p f0=0.9 --wi 30,0 --wo 30,180
      brdfviz eval --material data/materials/gold.toml --directions pairs.npy --out f.npy
      brdfviz eval plastic.binary --wi 30,0 --wo 30,180
    """
    single = wi is not None or wo is not None
    table_mode = dirs is not None or out is not None
    if single and table_mode:
        raise click.UsageError("give either --wi and --wo, or --directions and --out, not both")
    if single and (wi is None or wo is None):
        raise click.UsageError(f"--wi and --wo go together; {'--wo' if wo is None else '--wi'} "
                               f"is missing")
    if table_mode and (dirs is None or out is None):
        raise click.UsageError(f"--directions and --out go together; "
                               f"{'--out' if out is None else '--directions'} is missing")
    if not single and not table_mode:
        raise click.UsageError("give the directions: --wi THETA,PHI --wo THETA,PHI (degrees), "
                               "or --directions PAIRS.npy --out OUT.npy")

    brdf = build_material(model, params, materials, "eval")
    if table_mode:
        _eval_table(brdf, dirs, out, as_json)
    else:
        _eval_pair(brdf, wi, wo, as_json)


def _eval_table(brdf, dirs, out, as_json):
    from brdfviz.files import check_writable, read_directions_npy, write_npy_atomic
    from brdfviz_cli.output import echo_json

    check_writable(out)
    wi, wo = read_directions_npy(dirs)
    f = brdf.f(wi, wo)
    write_npy_atomic(out, f)
    if as_json:
        echo_json({"model": brdf, "directions": dirs, "out": out, "quantity": "f_r", "unit": "1/sr",
                   "shape": list(f.shape), "dtype": str(f.dtype)})
    else:
        click.echo(f"wrote {out}: f_r [1/sr, no cosine] of {f.shape[0]} direction pairs x "
                   f"{f.shape[1]} channels ({f.dtype})")


def _eval_pair(brdf, wi_deg, wo_deg, as_json):
    import numpy as np
    from brdfviz.geometry import spherical_to_cartesian
    from brdfviz_cli.output import channel_names, describe, echo_json, number, table

    wi = spherical_to_cartesian(math.radians(wi_deg[0]), math.radians(wi_deg[1]))
    wo = spherical_to_cartesian(math.radians(wo_deg[0]), math.radians(wo_deg[1]))
    f = np.asarray(brdf.f(wi, wo))
    fc = np.asarray(brdf.f_cos(wi, wo))
    names = channel_names(brdf.channels)
    if as_json:
        echo_json({
            "model": brdf,
            "wi": {"theta_deg": wi_deg[0], "phi_deg": wi_deg[1], "xyz": wi},
            "wo": {"theta_deg": wo_deg[0], "phi_deg": wo_deg[1], "xyz": wo},
            "channels": names, "f_r": f, "f_r_cos_theta_i": fc, "unit": "1/sr"})
        return
    click.echo(describe(brdf))
    for name, deg, w in (("wi", wi_deg, wi), ("wo", wo_deg, wo)):
        xyz = ", ".join(number(round(float(x), 12) + 0.0, 5) for x in w)
        click.echo(f"{name}  theta={deg[0]:g}° phi={deg[1]:g}°  xyz=({xyz})")
    click.echo(table(["channel", "f_r [1/sr]", "f_r cos θi [1/sr]"],
                     [[n, number(a), number(b)] for n, a, b in zip(names, f, fc)]))
