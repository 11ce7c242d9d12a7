"""The ``brdfviz`` command group and its one policy for errors and warnings.

Bad input of any kind (a click usage error, a malformed flag value, or a
:class:`brdfviz.errors.BrdfvizError` from the library) ends the program with exactly one line
on stderr, ``brdfviz: error: <message>``, and exit status 2; a
:class:`brdfviz.errors.BrdfvizWarning` prints as one ``brdfviz: warning: <message>`` line.
SIGINT, SIGTERM and SIGHUP unwind the command as an error does (every file being written is
removed, as nothing half-written is ever left) and end it with one line, ``brdfviz: error:
interrupted by SIGTERM``, and exit status 2.

A command that succeeded ends the process without the interpreter's teardown of its modules
(:func:`_exit_now`; output flushed and atexit handlers run first), unless a thread is still
alive.

Importing this module imports click only; a command's module is imported when the command
runs (all of them for ``--help``), and numpy, numba, scipy and matplotlib inside the commands,
so ``brdfviz --help`` answers at once.
"""

import contextlib
import importlib
import os
import signal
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


#: the signals that stop a command cleanly: the stack unwinds (every atomic write removes its
#: temporary file, every temporary directory goes) and one line says which signal came
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupted(KeyboardInterrupt):
    """Raised in the main thread by a stop signal (a KeyboardInterrupt, so that no
    ``except Exception`` of the library or of a dependency swallows it)."""

    def __init__(self, signum):
        super().__init__(signum)
        self.name = signal.Signals(signum).name


class _Stopped(BaseException):
    """An :class:`Interrupted` carried past click, which would print a blank line for it."""


def _on_signal(signum, frame):
    for s in STOP_SIGNALS:                 # a second signal must not cut the clean-up short
        signal.signal(s, signal.SIG_IGN)
    raise Interrupted(signum)


def _on_unraisable(unraisable, *, _next):
    """``sys.unraisablehook`` while stop signals are caught. Python drops an exception raised
    in a finaliser (a ``__del__`` or weakref callback; llvmlite runs one for every LLVM object
    numba lets go while it compiles), so an :class:`Interrupted` raised there would be lost
    and the command would run on with the stop signals ignored: send the signal again, to be
    taken in the code the finaliser interrupted. Sent from a timer thread a moment later: a
    signal raised here would be taken at once, in this hook, where it would be lost too."""
    import threading
    if not isinstance(unraisable.exc_value, Interrupted):
        return _next(unraisable)
    signum = unraisable.exc_value.args[0]
    signal.signal(signum, _on_signal)
    later = threading.Timer(0.01, os.kill, (os.getpid(), signum))
    later.daemon = True
    later.start()


@contextlib.contextmanager
def _signals_caught():
    """Within: stop signals raise :class:`Interrupted` (in the main thread, the only one that
    can take them), also when they land in a finaliser (:func:`_on_unraisable`); the handlers
    before are restored after (the command may run in-process, under a test runner)."""
    import threading
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    hook = sys.unraisablehook
    for s, handler in before.items():
        if handler is not signal.SIG_IGN:          # nohup's SIG_IGN stays
            signal.signal(s, _on_signal)
    sys.unraisablehook = lambda unraisable: _on_unraisable(unraisable, _next=hook)
    try:
        yield
    finally:
        sys.unraisablehook = hook
        for s, handler in before.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)


def fail(message):
    """Print ``brdfviz: error: <message>`` as one line on stderr and exit with status 2."""
    click.echo(f"{PROG}: error: {one_line(message)}", err=True)
    sys.exit(2)


def _quiet_after(message):
    """:func:`fail`, and nothing more on stderr: what a dependency says while it is torn down
    at exit after a signal (a half-started dask cluster's atexit traceback) is not for the
    user, who asked for the stop."""
    try:
        fail(message)
    finally:
        sys.stderr.flush()
        sys.stderr = open(os.devnull, "w")


class BrdfvizGroup(click.Group):
    """A click group that runs its commands with ``standalone_mode=False`` and turns every
    bad-input exception into one line on stderr and exit status 2 (see the module doc). Its
    commands are the modules of :data:`COMMANDS`, each imported when it is asked for: a
    command imports no other command's module (7-10 ms of a one-pair ``eval``; measured),
    ``--help`` imports them all to list them."""

    def list_commands(self, ctx):
        return sorted(COMMANDS)

    def get_command(self, ctx, name):
        if name not in COMMANDS:
            return None
        return importlib.import_module(f"{__package__}.{name}").command

    def resolve_command(self, ctx, args):
        if args and args[0] not in COMMANDS:       # click's "did you mean" reads self.commands
            for name in COMMANDS:
                self.add_command(self.get_command(ctx, name))
        return super().resolve_command(ctx, args)

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as e:
            raise _Stopped(getattr(e, "name", "SIGINT")) from None

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        with _signals_caught(), warnings.catch_warnings():
            previous = warnings.showwarning
            warnings.showwarning = lambda *a, **k: _show_warning(*a, **k, _next=previous)
            try:
                rv = super().main(args, prog_name or PROG, complete_var, standalone_mode=False,
                                  **extra)
            except click.exceptions.NoArgsIsHelpError as e:
                click.echo(e.ctx.get_help())  # `brdfviz` alone: the help, as for --help
                sys.exit(0)
            except _Stopped as e:
                _quiet_after(f"interrupted by {e.args[0]}")
            except click.Abort:
                fail("aborted")
            except click.ClickException as e:
                fail(e.format_message())
            except Exception as e:            # noqa: BLE001 - only the library's own errors
                if _is_brdfviz_error(e):
                    fail(str(e))
                raise
        status = rv if isinstance(rv, int) else 0
        if args is None:                # the command line itself, not a caller in-process
            _exit_now(status)
        sys.exit(status)


def _exit_now(status):
    """End the process as soon as a command has succeeded, without the interpreter's teardown
    of every module (0.2 s after a 3D lobe, which has imported VTK, pyvista and matplotlib;
    measured), when nothing can be waiting for that: the output is flushed and the atexit
    handlers run, as at any exit, and no other thread is alive. Otherwise it returns, and the
    process ends as usual."""
    import atexit
    import threading
    if threading.active_count() > 1:
        return
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        atexit._run_exitfuncs()
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):         # a closed or broken pipe: let Python deal with it
        return
    os._exit(status)


@click.group(cls=BrdfvizGroup, name=PROG, context_settings={"help_option_names": ["-h", "--help"],
                                                             "max_content_width": 100})
@click.version_option(package_name="brdfviz", prog_name=PROG)
def cli():
    """brdfviz: BRDF and light models, their pictures, tables, fits and renderings.

    A material is MODEL (a model name, or a table FILE.binary/.csv/.npz) with repeated
    -p NAME=VALUE (a colour may be r,g,b; a choice is a word such as ggx), or --material
    FILE (a material file, a table, or 'MODEL NAME=VALUE ...'; repeat it to draw several
    side by side). Every file a command writes is --out (a second one --NAME-out). Angles on
    the command line are in degrees. Every command has --help with an example, and --json
    for machine-readable output. Bad input ends with one line 'brdfviz: error: ...' and exit
    status 2; an option that was renamed says what replaced it.

    \b
    Examples:
      brdfviz models
      brdfviz eval cook-torrance -p alpha=0.3 -p fresnel=schlick -p f0=0.9 --wi 30,0 --wo 30,180
      brdfviz albedo --material data/materials/gold.toml --theta-i 0,45,80
      brdfviz sample principled -p roughness=0.3 --theta-i 60 --out sampling.png
      brdfviz check phong -p p=50 --strict
      brdfviz sphere lambert -p reflectance=0.8 --sweep 16 --out sheet.png
      brdfviz lobe --material data/materials/plastic.toml --theta-i 45 --out lobe.png
      brdfviz gonio cook-torrance -p alpha=0.15 --noise 0.02 --seed 1 --out t.binary
      brdfviz lobe t.binary --material data/materials/gold.toml --polar --out cmp.png
      brdfviz fit t.binary cook-torrance --out fitted.toml --plot-out fit.png
      brdfviz sphere --material fitted.toml --material t.binary --out pair.png
      brdfviz raster --compare-out cmp.png --tessellation 12,48
      brdfviz bench --quick --out bench/
      brdfviz demo --out out/
      brdfviz explore data/materials/gold.toml --tables out/
    """


#: the commands; each is ``brdfviz_cli.<name>.command``, imported when it is run or listed
COMMANDS = ("models", "eval", "albedo", "check", "lobe", "slice", "sphere", "gonio", "fit",
            "convert", "export", "raster", "bench", "campaign", "demo", "explore", "sample")
