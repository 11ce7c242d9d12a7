"""The ``brdfviz`` command group and its one policy for errors and warnings.

Bad input of any kind (a click usage error, a malformed flag value, or a
:class:`brdfviz.errors.BrdfvizError` from the library) ends the program with exactly one line
on stderr, ``brdfviz: error: <message>``, and exit status 2; a
:class:`brdfviz.errors.BrdfvizWarning` prints as one ``brdfviz: warning: <message>`` line.

Importing this module imports click and the command modules only: numpy, numba, scipy and
matplotlib are imported inside the commands, so ``brdfviz --help`` answers at once.
"""

import importlib
import sys
import warnings

import click

PROG = "brdfviz"


def one_line(message):
    """``message`` with its lines joined by '; ' (an error is printed on one line)."""
    parts = [part.strip() for part in str(message).splitlines() if part.strip()]
    return "; ".join(parts) or "unknown error"


def _library_class(name):
    """A class of ``brdfviz.errors`` if the library has been imported (else None), so that
    this module need not import the library (and numpy with it) to recognise its errors."""
    module = sys.modules.get("brdfviz.errors")
    return getattr(module, name, None) if module is not None else None


def _is_brdfviz_error(exc):
    cls = _library_class("BrdfvizError")
    return cls is not None and isinstance(exc, cls)


def _show_warning(message, category, filename, lineno, file=None, line=None, *, _next):
    cls = _library_class("BrdfvizWarning")
    if cls is not None and issubclass(category, cls):
        click.echo(f"{PROG}: warning: {one_line(message)}", err=True)
    else:
        _next(message, category, filename, lineno, file, line)


def fail(message):
    """Print ``brdfviz: error: <message>`` as one line on stderr and exit with status 2."""
    click.echo(f"{PROG}: error: {one_line(message)}", err=True)
    sys.exit(2)


class BrdfvizGroup(click.Group):
    """A click group that runs its commands with ``standalone_mode=False`` and turns every
    bad-input exception into one line on stderr and exit status 2 (see the module doc)."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        with warnings.catch_warnings():
            previous = warnings.showwarning
            warnings.showwarning = lambda *a, **k: _show_warning(*a, **k, _next=previous)
            try:
                rv = super().main(args, prog_name or PROG, complete_var, standalone_mode=False,
                                  **extra)
            except click.exceptions.NoArgsIsHelpError as e:
                click.echo(e.ctx.get_help())  # `brdfviz` alone: the help, as for --help
                sys.exit(0)
            except click.Abort:
                click.echo(f"{PROG}: aborted", err=True)
                sys.exit(1)
            except click.ClickException as e:
                fail(e.format_message())
            except Exception as e:            # noqa: BLE001 - only the library's own errors
                if _is_brdfviz_error(e):
                    fail(str(e))
                raise
        sys.exit(rv if isinstance(rv, int) else 0)


@click.group(cls=BrdfvizGroup, name=PROG, context_settings={"help_option_names": ["-h", "--help"],
                                                             "max_content_width": 100})
@click.version_option(package_name="brdfviz", prog_name=PROG)
def cli():
    """brdfviz: BRDF and light models, their pictures, tables, fits and renderings.

    Model parameters are given as repeated -p NAME=VALUE (a colour may be r,g,b; a choice is
    a word such as ggx) or read from --material FILE.toml. Angles on the command line are in
    degrees. Every command has --help with an example, and --json for machine-readable
    output. Bad input ends with one line 'brdfviz: error: ...' and exit status 2.

    \b
    Examples:
      brdfviz models
      brdfviz eval cook-torrance -p alpha=0.3 -p fresnel=schlick -p f0=0.9 --wi 30,0 --wo 30,180
      brdfviz albedo --material data/materials/gold.toml --theta 0,45,80
      brdfviz sample principled -p roughness=0.3 --theta-i 60 --out sampling.png
      brdfviz check phong -p p=50 --strict
      brdfviz sphere lambert -p reflectance=0.8 --sweep 16 --out sheet.png
      brdfviz lobe --material data/materials/plastic.toml --theta-i 45 --out lobe.png
      brdfviz gonio cook-torrance -p alpha=0.15 --noise 0.02 --seed 1 --out t.binary
      brdfviz fit t.binary --model cook-torrance --plot fit.png
      brdfviz raster --compare cmp.png --tessellation 12,48
      brdfviz bench --quick --out bench/
      brdfviz demo out/
      brdfviz explore data/materials/gold.toml --tables out/
    """


#: the commands, in the order the help lists them; each is ``brdfviz_cli.<name>.command``
COMMANDS = ("models", "eval", "albedo", "check", "lobe", "slice", "sphere", "gonio", "fit",
            "convert", "export", "raster", "bench", "campaign", "demo", "explore", "sample")

for _name in COMMANDS:
    cli.add_command(importlib.import_module(f"{__package__}.{_name}").command)
