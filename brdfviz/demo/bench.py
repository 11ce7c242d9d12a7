"""Demo section: the quick ``brdfviz bench`` report."""

import os

from ..bench import STUDIES, run_bench
from ..bench.report import write_report


#: the studies of the demo's report: all but ``threads``, which measures the machine (it starts
#: a busy loop on one core and a process per threading layer) rather than the library's knobs,
#: and would slow the demo's other parts that run beside it
DEMO_STUDIES = tuple(name for name in STUDIES if name != "threads")


def demo_bench(outdir):
    """The demo section: the quick report (:func:`run_bench` with ``quick=True``) of
    :data:`DEMO_STUDIES` written into ``<outdir>/bench/``; README rows ``[(path,
    description), ...]`` for its files."""
    sub = os.path.join(os.fspath(outdir), "bench")
    return _rows(run_bench(sub, quick=True, only=DEMO_STUDIES))


def bench_study(name):
    """One study of the quick report, run on its own (as a process of the parallel demo does):
    :func:`run_bench`'s report of that study alone, its files written to a scratch directory
    and dropped. :func:`write_bench` puts such reports together."""
    import tempfile
    with tempfile.TemporaryDirectory(prefix="brdfviz-demo-bench-") as tmp:
        report = run_bench(tmp, quick=True, only=name)
    del report["files"]
    return report


def write_bench(outdir, reports):
    """The quick report of the studies of ``reports`` (from :func:`bench_study`, one per study
    of :data:`DEMO_STUDIES`) written into ``<outdir>/bench/`` as :func:`demo_bench`
    writes it; its README rows. Each study is the one its own run measured; the report's
    ``meta`` says when the first started, their seconds summed, and the load at the end."""
    from ..files import output_directory
    studies = {}
    for r in reports:
        studies.update(r["studies"])
    first = reports[0]["meta"]
    meta = {**first, "studies": [n for n in STUDIES if n in studies],
            "started": min(r["meta"]["started"] for r in reports),
            "seconds": round(sum(r["meta"]["seconds"] for r in reports), 3),
            "load_average_after": [round(x, 2) for x in os.getloadavg()]}
    report = {"meta": meta, "studies": {n: studies[n] for n in meta["studies"]}}
    sub = output_directory(os.path.join(os.fspath(outdir), "bench"))
    report["files"] = write_report(report, sub)
    return _rows(report)


def _rows(report):
    rows = []
    for path in report["files"]:
        base = os.path.basename(path)
        if base == "report.md":
            text = ("in bench/: the quick `brdfviz bench` report — every approximation knob, "
                    "time against error, each default against the Pareto front, the "
                    "stability table")
        elif base == "report.json":
            text = "in bench/: the same report as JSON (every row of every study)"
        else:
            study = report["studies"][os.path.splitext(base)[0]]
            text = (f"in bench/: {study['title']}: time per frame, the images identical"
                    if study.get("plot") == "bars" else
                    f"in bench/: {study['title']}: time against error, Pareto front dashed, "
                    f"default ringed")
        rows.append((path, text))
    return rows
