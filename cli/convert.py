"""``brdfviz convert``: a table from one format to another (MERL .binary, CSV, NPZ)."""

import click

from .options import json_option, legacy_argument


@click.command("convert", short_help="Convert a table between MERL .binary, CSV and NPZ.")
@click.argument("src", metavar="IN.{binary,csv,npz}")
@legacy_argument(lambda d, given: f"the table to write is --out OUT now, as for every "
                                 f"command: brdfviz convert {given.get('src', 'IN')} --out {d}")
@click.option("--out", "dst", required=True, metavar="OUT.{binary,csv,npz}",
              help="The table to write; its suffix picks the format.")
@click.option("--lookup", type=click.Choice(["nearest", "trilinear"]), default="trilinear",
              show_default=True,
              help="How a table on another grid is resampled onto MERL's for a .binary OUT.")
@json_option
def command(src, dst, lookup, as_json):
    """Read the table IN and write it as --out OUT; the suffixes pick the formats.

    Every value, flag and metadata item is kept (CSV numbers are written exactly, and a MERL
    file read and written again is the same bytes). A .binary OUT holds the 90 x 90 x 180
    MERL grid: a table on another grid (a regular angular grid, other dims) is first made a
    tabulated model (resampled onto a half/difference grid, see 'brdfviz models') and
    evaluated at the MERL bin centres with --lookup.

    \b
    Examples:
      brdfviz convert gold.binary --out gold.npz
      brdfviz convert measured.csv --out measured.binary
    """
    import os
    import time
    from brdfviz.files import check_writable
    from brdfviz.gonio.measure import on_merl_grid
    from brdfviz.tables import read_table, table_format, write_table
    from brdfviz_cli.output import echo_json

    t0 = time.perf_counter()
    table_format(src, "IN")
    out_fmt = table_format(dst, "--out")
    check_writable(dst)
    if os.path.abspath(src) == os.path.abspath(dst):
        raise click.UsageError(f"IN and --out are the same file {src}")
    read = read_table(src)
    table = on_merl_grid(read, lookup) if out_fmt == "merl" else read
    resampled = table is not read
    write_table(table, dst)
    summary = {"in": src, "out": dst, "samples": len(table), "valid": int(table.valid.sum()),
               "grid": table.grid, "channels": table.channels, "resampled": resampled,
               "bytes": os.path.getsize(dst), "seconds": time.perf_counter() - t0}
    if as_json:
        echo_json(summary)
    else:
        click.echo(f"wrote {dst}: {summary['samples']} samples ({summary['valid']} valid) on "
                   f"the {summary['grid']} grid{' (resampled)' if resampled else ''}, "
                   f"{summary['bytes']} bytes")
