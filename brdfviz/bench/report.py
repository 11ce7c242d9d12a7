"""The bench report: ``report.md``, ``report.json`` and one PNG per study.

Each plot (matplotlib, Agg) shows time against error on log axes, one panel per case of the
study: every setting as a point (joined in the order of its knob, one colour and marker per
series, labelled with its knob's value), the Pareto front as a dashed grey staircase through
the settings no other one beats in both, and the library's default as a large red ring,
named. An error of exactly 0 (a setting identical to its reference) is drawn at the bottom
of the axis as a downward triangle. The scene-plan study, whose errors are all 0 by design,
is a bar chart of time per frame instead.

Examples
--------
>>> time_unit([2e-6, 5e-5])
('µs', 1000000.0)
>>> short_label({"knob": 65536}), short_label({"knob": 16}), short_label({"knob": "RGB"})
('2^16', '16', 'RGB')
"""

import math
import os

from ..files import write_json_atomic, write_text_atomic
from ..images import save_figure

__all__ = ["write_report", "markdown", "plot_study", "time_unit",
           "short_label", "default_summary"]

POSITION_TEXT = {"on": "on the front", "near": "near the front", "off": "OFF the front"}
_UNITS = (("s", 1.0), ("ms", 1e3), ("µs", 1e6), ("ns", 1e9))


def time_unit(times):
    """(name, factor) of the unit in which the median of ``times`` (seconds) is >= 1."""
    import numpy as np
    t = float(np.median([x for x in times if x > 0] or [1.0]))
    for name, factor in _UNITS:
        if t * factor >= 1:
            return name, factor
    return _UNITS[-1]


def short_label(row):
    """The knob of a row as a short plot label (large powers of two as 2^k)."""
    if "label" in row:
        return str(row["label"])
    k = row.get("knob", row.get("setting"))
    if isinstance(k, bool) or not isinstance(k, int):
        return str(k)
    if k >= 1024 and k & (k - 1) == 0:
        return f"2^{k.bit_length() - 1}"
    return str(k)


# -- plots -----------------------------------------------------------------------------------

_STYLE = [("#1f77b4", "o"), ("#2ca02c", "s"), ("#9467bd", "D"), ("#ff7f0e", "^"),
          ("#8c564b", "v"), ("#17becf", "P")]


def _panel_axes(ax, panel, unit, factor, error_label):
    import numpy as np
    rows = panel["rows"]
    errors = np.array([r["error"] if math.isfinite(r["error"]) else np.nan for r in rows])
    positive = errors[np.isfinite(errors) & (errors > 0)]
    low = max(panel.get("floor", 0.0), 0.0)
    # an error of exactly 0 is drawn a factor 4 below the smallest error or floor
    levels = ([positive.min()] if positive.size else []) + ([low] if low > 0 else [])
    bottom = min(levels or [1.0]) / 4
    t = np.array([r[panel.get("x_key", "time_s")] for r in rows]) * panel.get("x_scale", factor)
    y = np.where(np.isfinite(errors) & (errors > 0), errors, bottom)
    series = list(dict.fromkeys(r.get("series", "") for r in rows))
    for k, s in enumerate(series):
        color, marker = _STYLE[k % len(_STYLE)]
        idx = [i for i, r in enumerate(rows) if r.get("series", "") == s]
        ax.plot(t[idx], y[idx], "-", color=color, lw=1, alpha=0.6, zorder=2)
        ax.plot([], [], "-", marker=marker, color=color, lw=1, label=s)     # legend entry
        for i in idx:
            zero = errors[i] == 0
            ax.scatter(t[i], y[i], color=color, marker="v" if zero else marker, s=30, zorder=3)
            ax.annotate(short_label(rows[i]) + (" (error 0)" if zero else ""), (t[i], y[i]),
                        xytext=(4, 3), textcoords="offset points", fontsize=6.5,
                        color="#333333")
    front = [i for i, r in enumerate(rows) if r.get("position") == "on"]
    front.sort(key=lambda i: (t[i], y[i]))
    if front:
        xs, ys = [], []
        for i in front:
            if xs:
                xs.append(t[i])
                ys.append(ys[-1])
            xs.append(t[i])
            ys.append(y[i])
        ax.plot(xs, ys, "--", color="#777777", lw=1.2, zorder=1, label="Pareto front")
    for k, v in enumerate(panel.get("verdicts", ())):
        i = next(k for k, r in enumerate(rows) if r["setting"] == v["default"])
        ax.scatter(t[i], y[i], s=220, facecolors="none", edgecolors="#d62728", lw=2, zorder=4)
        where = POSITION_TEXT[v["position"]] + (f" of {v['within']}" if v.get("within") else "")
        # the lower left corner (faster and more accurate than everything) is always empty
        ax.annotate(f"default: {v['default']} ({where})", (t[i], y[i]),
                    xytext=(0.03, 0.04 + 0.09 * k), textcoords="axes fraction", fontsize=7,
                    color="#d62728", zorder=5,
                    arrowprops={"arrowstyle": "->", "color": "#d62728", "lw": 0.8,
                                "shrinkB": 9})
    if low > 0 and positive.size and positive.min() < 4 * low:
        ax.axhline(low, color="#aaaaaa", lw=0.8, ls=":", zorder=0,
                   label="error floor (reference)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    # leave room for the labels: a quarter decade beyond the points on each side
    ax.set_xlim(t.min() / 1.6, t.max() * 3.5)
    # room below the points for the default's label, above them for the legend
    lo, hi = np.log10(np.nanmin(y)), np.log10(np.nanmax(y))
    d = max(hi - lo, 1.0)
    ax.set_ylim(10 ** (lo - 0.35 * d - 0.3), 10 ** (hi + 0.3 * d + 0.3))
    ax.set_title(panel["name"], fontsize=9)
    ax.set_xlabel(panel.get("x_label", f"time ({unit})"), fontsize=8)
    ax.set_ylabel(error_label, fontsize=8)
    ax.tick_params(labelsize=7)
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    for axis in (ax.xaxis, ax.yaxis):           # label the decades only ...
        axis.set_major_locator(LogLocator(base=10, numticks=8))
        axis.set_minor_formatter(NullFormatter())
    lo_x, hi_x = ax.get_xlim()
    if hi_x / lo_x < 300:                        # ... but 1, 2, 5 x 10^k on a short time axis
        ax.xaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0), numticks=12))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
    ax.grid(True, which="major", color="#e5e5e5", lw=0.6)


def _bars(fig, study, unit, factor):
    import numpy as np
    ax = fig.subplots(1, 1)
    panels = study["panels"]
    names = [r["setting"] for r in panels[0]["rows"]]
    width = 0.8 / len(names)
    x = np.arange(len(panels))
    for k, name in enumerate(names):
        color = _STYLE[k % len(_STYLE)][0]
        vals = [next(r for r in p["rows"] if r["setting"] == name)["time_s"] * factor
                for p in panels]
        bars = ax.bar(x + (k - (len(names) - 1) / 2) * width, vals, width, color=color,
                      label=name)
        for b, p in zip(bars, panels):
            r = next(r for r in p["rows"] if r["setting"] == name)
            same = "identical image" if r.get("identical") else \
                f"max diff {r['error']:.2g}"
            ax.annotate(f"{b.get_height():.1f} {unit}\n{same}",
                        (b.get_x() + b.get_width() / 2, b.get_height()), xytext=(0, 2),
                        textcoords="offset points", ha="center", fontsize=7)
    ax.set_xticks(x, [p["name"] for p in panels], fontsize=8)
    ax.set_ylabel(f"time per frame ({unit})", fontsize=8)
    ax.set_ylim(0, ax.get_ylim()[1] * 1.2)
    ax.legend(fontsize=7, loc="upper left")
    ax.tick_params(labelsize=7)


def plot_study(study, path):
    """Write the PNG of a study (see the module docstring) to ``path`` atomically."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    panels = [p for p in study["panels"] if p["rows"]]
    times = [r["time_s"] for p in panels for r in p["rows"]]
    unit, factor = time_unit(times)
    if study.get("plot") == "bars":
        fig = Figure(figsize=(7.5, 4.2), dpi=120, layout="constrained")
        FigureCanvasAgg(fig)
        _bars(fig, {**study, "panels": panels}, unit, factor)
    else:
        n = len(panels)
        cols = min(n, 4 if n > 6 else 3)
        rows = math.ceil(n / cols)
        fig = Figure(figsize=(4.3 * cols, 3.5 * rows + 0.5), dpi=110, layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(rows, cols, squeeze=False)
        for ax, panel in zip(axes.flat, panels):
            _panel_axes(ax, panel, f"{unit} {study.get('time_per', '')}".strip(), factor,
                        panel.get("error_label", study.get("error_label", "error")))
        for ax in list(axes.flat)[n:]:
            ax.set_visible(False)
        # one legend for all panels (the series are the same), under them
        handles = {}
        for ax in axes.flat:
            for h, label in zip(*ax.get_legend_handles_labels()):
                handles.setdefault(label, h)
        fig.legend(handles.values(), handles.keys(), loc="outside lower center",
                   ncol=len(handles), fontsize=8, frameon=False)
    title = f"{study['title']} ({study['name']})"
    for v in study.get("joint_verdicts", ()):
        title += (f"\nwith every error at once, the default {v['default']} is "
                  f"{POSITION_TEXT[v['position']]}"
                  + (f" (beaten by {', '.join(v['dominated_by'][:3])})" if v["dominated_by"]
                     else ""))
    fig.suptitle(title, fontsize=11 if "\n" not in title else 10)
    save_figure(fig, path)
    return path


# -- markdown --------------------------------------------------------------------------------

def _fmt(value, fmt):
    if value is None:
        return "-"
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else "nan"
    try:
        return fmt.format(value)
    except (ValueError, TypeError):
        return str(value)


def _error_text(e):
    if not math.isfinite(e):
        return "inf (non-finite)"
    return "0" if e == 0 else f"{e:.3g}"


def _md(text):
    """numpydoc / reST inline markup as Markdown: ``x`` and :role:`x` become `x`."""
    import re
    return re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text).replace("``", "`")


def _status_text(study):
    if study["status"] == "failed":
        return (f"**Failed:** {study['reason']} (no figures; the traceback is in "
                f"report.json).")
    return f"**Not available yet:** {study['reason']}"


def _verdict_lines(study):
    out = []
    for v in study.get("joint_verdicts", ()):
        text = (f"- every error at once ({', '.join(v['objectives'])} all objectives): "
                f"default **{v['default']}** is {POSITION_TEXT[v['position']]}")
        if v["dominated_by"]:
            text += (f" (beaten by a margin in all of them, at most 10 % slower, by: "
                     f"{', '.join(v['dominated_by'])})")
        out.append(text + "; this is the verdict for the study. Per error alone:")
    for p in study.get("panels", ()):
        for v in p.get("verdicts", ()):
            text = f"- {p['name']}: default **{v['default']}** is {POSITION_TEXT[v['position']]}"
            if v.get("within"):
                text += f" of the {v['within']} settings"
            if v["dominated_by"]:
                text += (f" (beaten by a margin, at most 10 % slower, by: "
                         f"{', '.join(v['dominated_by'])})")
            out.append(text)
    return out


def _study_md(study, plot_name):
    lines = [f"## {study['title']} (`{study['name']}`)", ""]
    if study["status"] != "ok":
        return lines + [_status_text(study), ""]
    lines += [_md(study["description"]), ""]
    if plot_name:
        lines += [f"![{study['name']}]({plot_name})", ""]
    times = [r["time_s"] for p in study["panels"] for r in p["rows"]]
    unit, factor = time_unit(times)
    extra = study.get("columns", [])
    for p in study["panels"]:
        lines += [f"### {p['name']}", "",
                  f"Reference: {p['reference']}."
                  + (f" Error floor {p['floor']:.1e}." if p.get("floor") else "")
                  + (f" {p['note']}." if p.get("note") else ""), ""]
        head = ["setting", f"time ({unit} {study.get('time_per', '')})".replace(" )", ")"),
                p.get("error_label", study.get("error_label", "error"))] + \
            [h for _, h, _ in extra] + ["front"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        defaults = {d["setting"] if isinstance(d, dict) else d for d in p.get("defaults", ())}
        for r in p["rows"]:
            name = f"**{r['setting']}** (default)" if r["setting"] in defaults else r["setting"]
            cells = [name, f"{r['time_s'] * factor:.4g}", _error_text(r["error"])]
            cells += [_fmt(r.get(k), f) for k, _, f in extra]
            cells.append({"on": "on", "near": "near", "off": "-"}.get(r.get("position"), ""))
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    v = _verdict_lines(study)
    if v:
        lines += ["Defaults:", ""] + v + [""]
    for note in study.get("notes", ()):
        lines += [_md(note), ""]
    return lines


def _stability_md(study):
    lines = [f"## {study['title']} (`{study['name']}`)", ""]
    if study["status"] != "ok":
        return lines + [_status_text(study), ""]
    c = study["counts"]
    lines += [_md(study["description"]), "",
              f"Cells: {c['ok']} finite ≥ 0, {c['error']} clear errors, {c['fail']} FAIL, "
              f"{c['n/a']} n/a.", ""]
    head = ["model", "backend"] + study["cases"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in study["rows"]:
        cells = [r["model"], r["backend"]] + [r["cells"][k]["text"].replace("|", "/")
                                              for k in study["cases"]]
        lines.append("| " + " | ".join(cells) + " |")
    return lines + [""]


def _threads_md(study):
    """The thread study's two tables: rates per layer, condition and setting; the crossover."""
    lines = [f"## {study['title']} (`{study['name']}`)", ""]
    if study["status"] != "ok":
        return lines + [_status_text(study), ""]
    layer = (f"The library runs numba's `{study['layer']}` threading layer (chosen by "
             f"{study['chosen_by']}), one parallel launch at a time in a process where the "
             f"layer needs it ({'yes' if study['layer'] == 'workqueue' else 'no'} here)."
             if study.get("layer") else "")
    lines += [_md(study["description"]), "", layer, "", f"**{study['verdict']}**", "",
              "| layer | machine | setting | evaluations/s | × one thread | load |",
              "|---|---|---|---|---|---|"]
    for r in study["threads"]:
        if r["rate"] is None:
            lines.append(f"| {r['layer']} | {r['condition']} | - | {r['note']} | | |")
            continue
        name = r["setting"]
        if r.get("library"):
            lib = r["library"]
            name += f" ({lib['threads']} threads, chunk {lib['chunk']})"
        lines.append(f"| {r['layer']} | {r['condition']} | {name} | {r['rate']:.3g} | "
                     f"{r['vs_one_thread']:.2f} | {r['load']:.2f} |")
    cross = study["crossover"]
    if cross:
        ns = cross[0]["n"]
        lines += ["", "Seconds per call, numpy / numba (float64, warm), and the first N from "
                  "which numba is no slower:", "",
                  "| model | " + " | ".join(f"N = {n:,}" for n in ns) + " | crossover |",
                  "|---|" + "---|" * (len(ns) + 1)]
        for r in cross:
            cells = [f"{a:.2g} / {b:.2g}"
                     for a, b in zip(r["numpy_s"], r["numba_s"])]
            x = r["warm_crossover"]
            lines.append(f"| {r['model']} | " + " | ".join(cells)
                         + f" | {'never' if x is None else f'{x:,}'} |")
    return lines + [""]


def default_summary(study):
    """One line on a study's defaults: each one on, near or OFF the front (and where); the
    thread study's verdict."""
    if study.get("kind") == "threads":
        return study["verdict"]
    verdicts = ([("every error at once", v) for v in study["joint_verdicts"]]
                if study.get("joint_verdicts") else
                [(p["name"], v) for p in study["panels"] for v in p["verdicts"]])
    parts = []
    for d in dict.fromkeys(v["default"] for _, v in verdicts):
        mine = [(n, v) for n, v in verdicts if v["default"] == d]
        off = [n for n, v in mine if v["position"] == "off"]
        within = mine[0][1].get("within")
        text = (f"OFF the front in {', '.join(off)}" if off else
                "on the front" if all(v["position"] == "on" for _, v in mine) else
                "on or near the front")
        parts.append(f"{d}: {text}" + (f" (among {within})" if within else ""))
    return "; ".join(parts) or "-"


def markdown(report, plots):
    """The text of report.md; ``plots`` maps study names to their PNG file names."""
    meta = report["meta"]
    m = meta["machine"]
    lines = [f"# brdfviz bench report ({meta['mode']} run)", "",
             f"Written by `brdfviz bench{' --quick' if meta['mode'] == 'quick' else ''}` on "
             f"{meta['started']}: {m['cpu']}, {m['cpus']} CPUs, numba {m.get('numba', '?')} "
             f"with {m.get('numba_threads', '?')} threads, numpy {m['numpy']}, Python "
             f"{m['python']}. {meta['seconds']:.1f} s in all. Load average "
             f"{m['load_average'][0]:.2f} before and {meta['load_average_after'][0]:.2f} "
             f"after (the machine may be shared: timings are medians of repeated runs, "
             f"errors do not depend on load).", "",
             "Every figure comes from this run: each setting is timed (median of repeats "
             "after a warm-up call, so numba compilation is not timed) and its error measured "
             "against a reference computed in the same run. A setting is *OFF* the Pareto "
             "front when another one is no worse in any error, at most 10 % slower (timing "
             "noise), and 1.25x faster or 2x more accurate in some error; otherwise it is "
             "*on* the front when no other setting is at least as fast and as accurate, and "
             "*near* it when one is but gains too little to matter. Errors below a study's "
             "floor (its reference's accuracy) count as equal.", "",
             "## Summary", "", "| study | what | status | defaults | time |",
             "|---|---|---|---|---|"]
    for name, s in report["studies"].items():
        if s["status"] != "ok":
            status, defaults = ("FAILED" if s["status"] == "failed" else
                                "not available yet"), "-"
        elif s.get("kind") == "table":
            status = "no FAIL" if s["counts"]["fail"] == 0 else f"{s['counts']['fail']} FAIL"
            defaults = "-"
        elif s.get("kind") == "threads":
            status, defaults = "ok", s["verdict"]
        else:
            status, defaults = "ok", default_summary(s)
        lines.append(f"| [{name}](#{_anchor(s['title'], name)}) | {s['summary']} | {status} | "
                     f"{defaults} | {s['seconds']:.1f} s |")
    lines.append("")
    for name, s in report["studies"].items():
        lines += (_stability_md(s) if s.get("kind") == "table" or name == "stability"
                  else _threads_md(s) if s.get("kind") == "threads"
                  else _study_md(s, plots.get(name)))
    return "\n".join(lines) + "\n"


def _anchor(title, name):
    import re
    text = f"{title} ({name})".lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def write_report(report, outdir):
    """Write report.json, the plots and report.md into ``outdir``; the paths written."""
    files, plots = [], {}
    for name, s in report["studies"].items():
        if s["status"] == "ok" and s.get("panels") and any(p["rows"] for p in s["panels"]):
            path = os.path.join(outdir, f"{name}.png")
            plot_study(s, path)
            plots[name] = os.path.basename(path)
            files.append(path)
    md = os.path.join(outdir, "report.md")
    write_text_atomic(md, markdown(report, plots))
    js = os.path.join(outdir, "report.json")
    files = [md, js] + files
    write_json_atomic(js, {**report, "files": files})
    return files
