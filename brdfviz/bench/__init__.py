"""Speed against error: one report over every approximation knob of the toolkit.

Each study (one module each, registered in :data:`STUDIES`) runs every setting of one knob,
times it and measures its error against an exact reference computed in the same run, and
names the library's default. :func:`run_bench` runs the studies, marks each setting's place
relative to the Pareto front of (time, error) (:mod:`.pareto`), says whether each default is
on or near the front, and writes ``report.md``, ``report.json`` and one PNG per study
(:mod:`.report`).

A study module has ``TITLE``, ``SETTINGS = {"quick": {...}, "full": {...}}``,
``steps(settings)`` (its number of progress steps) and ``run(settings, tick)`` returning a
dict with ``panels``: each a list of ``rows`` ``{setting, series, knob, time_s, error, ...}``
with its ``reference``, error ``floor`` and ``defaults``; or, for the stability table,
``kind = "table"``. A study whose code under test is not in the library yet raises
:class:`NotAvailable`, and the report says so instead of showing a figure.

Examples
--------
>>> list(STUDIES)
['shading', 'tabulated', 'albedo', 'sampling', 'spectral', 'precision', 'threads', 'plan', 'stability']
>>> select_studies("albedo,plan")
['albedo', 'plan']
>>> select_studies("speed")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
brdfviz.errors.ParameterError: --only: unknown study 'speed'; studies are: shading, ...
"""

import importlib
import os
import time

from ..errors import ParameterError
from ..files import output_directory
from .pareto import dominated_by, position
from .report import write_report
from .timing import machine

__all__ = ["STUDIES", "NotAvailable", "run_bench", "select_studies", "study_settings",
           "annotate"]

#: study name -> (module, one-line summary), in the order of the report
STUDIES = {
    "shading": (".shading", "flat / Gouraud / per-pixel shading × tessellation against the "
                            "analytic sphere"),
    "tabulated": (".tabulated", "table resolution and nearest / trilinear lookup against the "
                                "analytic model"),
    "albedo": (".albedo", "quadrature order and Monte Carlo samples of the directional albedo"),
    "sampling": (".sampling", "uniform, cosine, mixture and the model's own sampling of the "
                              "Monte Carlo albedo, broad and sharp lobes"),
    "spectral": (".spectral", "RGB and 4 ... 401 wavelength bands against 1 nm, ColorChecker "
                              "under A, D65, F11"),
    "precision": (".precision", "float32 against float64 BRDF kernels, hard cases included"),
    "threads": (".threads", "numba's threading layers, thread counts and chunk sizes on a quiet "
                            "and a busy machine; numpy against numba per call"),
    "plan": (".plan", "the scene's shading plan against evaluating every term"),
    "stability": (".stability", "every model against the hard cases, both backends"),
}


class NotAvailable(Exception):
    """Raised by a study whose subject is not in the library yet (the message says why)."""


def select_studies(only=None):
    """The study names of ``only`` (a comma-separated string or a list; None: all), in the
    report's order. An unknown name is a :class:`ParameterError` naming the known ones."""
    if only is None:
        return list(STUDIES)
    names = only.split(",") if isinstance(only, str) else list(only)
    names = [n.strip() for n in names if n.strip()]
    if not names:
        raise ParameterError(f"--only: no study named; studies are: {', '.join(STUDIES)}")
    for n in names:
        if n not in STUDIES:
            raise ParameterError(f"--only: unknown study {n!r}; studies are: "
                                 f"{', '.join(STUDIES)}")
    return [n for n in STUDIES if n in names]


def _module(name):
    return importlib.import_module(STUDIES[name][0], __name__)


def _interrupt_behind(e):
    """The KeyboardInterrupt (a stop signal: :class:`brdfviz_cli.main.Interrupted`) that
    exception ``e`` was raised from, if any. A signal taken while an extension module
    initialises reaches us as that module's ImportError (pybind11 raises it from the
    interrupt): seen when SIGTERM landed in matplotlib's ``_image``, after which the bench ran
    on with the stop signals ignored, and failed to import the module again."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__cause__ if e.__cause__ is not None else e.__context__
    return None


def study_settings(name, quick=False, overrides=None):
    """The settings of study ``name`` for a quick or full run, with ``overrides`` applied."""
    base = _module(name).SETTINGS["quick" if quick else "full"]
    extra = dict(overrides or {})
    unknown = set(extra) - set(base)
    if unknown:
        raise ParameterError(f"study {name}: unknown setting(s) {', '.join(sorted(unknown))}; "
                             f"settings are {', '.join(base)}")
    return {**base, **extra}


def annotate(study):
    """Mark each row's place relative to its panel's Pareto front (``position``: "on",
    "near" or "off") and add ``verdicts`` (one per default found among the rows) to each
    panel, in place. Infinite errors count as the largest possible."""
    import math
    for panel in study.get("panels", ()):
        rows = panel["rows"]
        if not rows:
            panel["verdicts"] = []
            continue
        times = [r[panel.get("x_key", "time_s")] for r in rows]
        errors = [r["error"] if math.isfinite(r["error"]) else 1e300 for r in rows]
        floor = panel.get("floor", 0.0)
        for i, r in enumerate(rows):
            r["position"] = position(i, times, errors, floor)
        verdicts = []
        for d in panel.get("defaults", ()):
            d = d if isinstance(d, dict) else {"setting": d}
            within = d.get("within")
            idx = [k for k, r in enumerate(rows) if within is None or r.get("series") == within]
            i = next((k for k in idx if rows[k]["setting"] == d["setting"]), None)
            if i is None:
                continue
            sub = idx.index(i)
            t_sub, e_sub = [times[k] for k in idx], [errors[k] for k in idx]
            better = [rows[idx[j]]["setting"] for j in dominated_by(sub, t_sub, e_sub, floor)]
            verdicts.append({"default": d["setting"], "within": within,
                             "position": position(sub, t_sub, e_sub, floor),
                             "dominated_by": better})
        panel["verdicts"] = verdicts
    _joint(study)
    return study


def _joint(study):
    """For a study whose panels are several errors of the same settings (``joint = True``),
    ``joint_verdicts``: each default's place with every error an objective at once."""
    import math
    if not study.get("joint"):
        return
    panels = study["panels"]
    settings = [r["setting"] for r in panels[0]["rows"]]
    times = [r["time_s"] for r in panels[0]["rows"]]
    errors = [[next(r["error"] for r in p["rows"] if r["setting"] == name) for p in panels]
              for name in settings]
    errors = [[e if math.isfinite(e) else 1e300 for e in row] for row in errors]
    floors = [p.get("floor", 0.0) for p in panels]
    out = []
    for d in panels[0].get("defaults", ()):
        d = d["setting"] if isinstance(d, dict) else d
        if d in settings:
            i = settings.index(d)
            out.append({"default": d, "position": position(i, times, errors, floors),
                        "dominated_by": [settings[j] for j in
                                         dominated_by(i, times, errors, floors)],
                        "objectives": ["time"] + [p["name"] for p in panels]})
    study["joint_verdicts"] = out


def run_bench(outdir, quick=False, only=None, progress=None, settings=None):
    """Run the studies and write the report into ``outdir``.

    Parameters
    ----------
    outdir : str or os.PathLike
        Created if needed; ``report.md``, ``report.json`` and ``<study>.png`` are written into
        it atomically.
    quick : bool, optional
        The quick settings (under a minute on two cores) instead of the full ones.
    only : str or sequence of str, optional
        Study names (comma-separated in a string); default all of :data:`STUDIES`.
    progress : callable, optional
        ``progress(done, total, label)`` after each step.
    settings : dict, optional
        ``{study: {setting: value}}`` overriding the quick or full settings (tests use tiny
        ones).

    Returns
    -------
    dict
        ``{"meta": {...}, "studies": {name: study}, "files": [paths]}``. A study's
        ``status`` is ``"ok"``, ``"not available"`` (what it measures is not in the library
        yet) or ``"failed"`` (it raised; ``reason`` and ``traceback`` say what).

    Raises
    ------
    ParameterError
        An unknown study or setting.
    InputError
        ``outdir`` cannot be created or written.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as out:
    ...     rep = run_bench(out, only="plan", settings={"plan": {"size": 16, "repeat": 1}})
    ...     names = sorted(os.listdir(out))
    >>> names
    ['plan.png', 'report.json', 'report.md']
    >>> [(r["setting"], r["identical"]) for r in rep["studies"]["plan"]["panels"][0]["rows"]]
    [('plan (model only what the scene needs)', True), ('every term', True)]
    """
    names = select_studies(only)
    settings = settings or {}
    unknown = set(settings) - set(STUDIES)
    if unknown:
        raise ParameterError(f"settings for unknown studies: {', '.join(sorted(unknown))}")
    outdir = output_directory(outdir)
    configs = {n: study_settings(n, quick, settings.get(n)) for n in names}
    counts = {n: _module(n).steps(configs[n]) for n in names}
    total = sum(counts.values())
    done = 0
    start = time.perf_counter()
    meta = {"mode": "quick" if quick else "full", "studies": names,
            "started": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "machine": machine()}
    studies = {}
    for name in names:
        mod = _module(name)
        first = done

        def tick(label, name=name):
            nonlocal done
            done = min(done + 1, first + counts[name])
            if progress is not None:
                progress(done, total, f"{name}: {label}")

        t0 = time.perf_counter()
        try:
            result = mod.run(configs[name], tick)
            result["status"] = "ok"
        except NotAvailable as e:
            result = {"title": mod.TITLE, "status": "not available", "reason": str(e)}
        except Exception as e:                           # noqa: BLE001 - reported, not hidden
            # one study's failure must not lose the others' figures: the report says what
            # failed (with the traceback in report.json) and the CLI exits with status 1
            stop = _interrupt_behind(e)
            if stop is not None:
                raise stop from None
            import traceback
            result = {"title": mod.TITLE, "status": "failed",
                      "reason": f"{type(e).__name__}: {e}", "traceback": traceback.format_exc()}
        result.update(name=name, summary=STUDIES[name][1], settings=configs[name],
                      seconds=round(time.perf_counter() - t0, 3))
        studies[name] = annotate(result)
        done = first + counts[name]
        if progress is not None:
            progress(done, total, f"{name}: done")
    meta["seconds"] = round(time.perf_counter() - start, 3)
    meta["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    report = {"meta": meta, "studies": studies}
    report["files"] = write_report(report, outdir)
    return report

