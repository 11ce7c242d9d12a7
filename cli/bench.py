"""``brdfviz bench``: speed against error over every approximation knob, and a stability table."""

import sys
import time

import click

from .options import json_option

#: the study names for --help (which must not import the library); the library checks --only
STUDY_NAMES = ("shading", "tabulated", "albedo", "sampling", "spectral", "precision", "threads",
               "plan", "stability")


class _Progress:
    """A progress bar on stderr when it is a terminal, else one line per step."""

    def __init__(self, enabled):
        self.enabled, self.bar, self.start = enabled, None, time.perf_counter()
        self.tty = sys.stderr.isatty()

    def __call__(self, done, total, label):
        if not self.enabled:
            return
        if self.tty:
            if self.bar is None:
                self.bar = click.progressbar(length=total, label="brdfviz bench", file=sys.stderr,
                                             show_pos=True, item_show_func=lambda x: x)
                self.bar.__enter__()
            self.bar.current_item = label
            self.bar.update(done - self.bar.pos)
        else:
            click.echo(f"[{done:3d}/{total}  {time.perf_counter() - self.start:6.1f} s] {label}",
                       err=True)

    def close(self):
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None


@click.command("bench", short_help="Time against error for every approximation knob.")
@click.option("--out", "outdir", required=True, metavar="DIR",
              help="Directory for report.md, report.json and the PNG plots (created).")
@click.option("--quick", is_flag=True,
              help="Fewer settings and repeats: under a minute on two cores.")
@click.option("--only", metavar="STUDY[,STUDY]",
              help=f"Run only these studies: {', '.join(STUDY_NAMES)}.")
@click.option("--quiet", is_flag=True, help="No progress on stderr.")
@json_option
def command(outdir, quick, only, quiet, as_json):
    """Run the speed-against-error studies and write a report into DIR.

    Each study times every setting of one approximation knob (shading strategy and
    tessellation, table resolution and lookup, albedo quadrature order and Monte Carlo
    samples, spectral bands, float32 against float64 kernels, the scene plan) and measures
    its error against an exact reference computed in the same run; the report marks the
    Pareto front and says whether each library default is on it. The stability table runs
    every model through the hard cases. Progress goes to stderr; the summary (or, with
    --json, the whole report) to stdout. Exit status 1 when a study failed (the report
    says which and why; the other studies' figures are kept).

    \b
    Examples:
      brdfviz bench --quick --out out/bench
      brdfviz bench --only albedo,spectral --out out/bench
      brdfviz bench --only stability --out out/stability --json
    """
    from brdfviz.bench import run_bench
    from brdfviz_cli.output import echo_json

    progress = _Progress(not quiet)
    try:
        report = run_bench(outdir, quick=quick, only=only, progress=progress)
    finally:
        progress.close()
    failed = [n for n, s in report["studies"].items() if s["status"] == "failed"]
    if as_json:
        echo_json(report)
    else:
        _summary(report)
    for name in failed:
        click.echo(f"brdfviz: bench: study {name} failed: "
                   f"{report['studies'][name]['reason'].splitlines()[0]}", err=True)
    if failed:
        click.get_current_context().exit(1)


def _summary(report):
    """One line per study and the files written, on stdout."""
    from brdfviz.bench.report import default_summary
    for name, s in report["studies"].items():
        if s["status"] == "failed":
            click.echo(f"{name}: FAILED (see report.md)")
        elif s["status"] != "ok":
            click.echo(f"{name}: not available yet: {s['reason']}")
        elif s.get("kind") == "table":
            c = s["counts"]
            click.echo(f"{name}: {c['ok']} finite ≥ 0, {c['error']} clear errors, "
                       f"{c['fail']} FAIL, {c['n/a']} n/a ({s['seconds']:.1f} s)")
        else:
            click.echo(f"{name}: defaults {default_summary(s)} ({s['seconds']:.1f} s)")
    for path in report["files"]:
        click.echo(f"wrote {path}")
