"""``maglev-sym demo`` (``make demo``): the paper check, every experiment of Section 4 with
its figures and docs/REPRODUCTION.md, the second plant, and the controller comparison."""

from __future__ import annotations

from pathlib import Path

from ..files.atomic_io import OutputPathError, atomic_write_text
from . import compare as compare_cli
from .common import EXIT_OK, add_command, fail, output_folders

__all__ = ["NAME", "HELP", "add_parser", "run", "run_demo"]

NAME, HELP = "demo", "paper check, all experiments, figures and reports"


def run_demo(figures: Path, docs: Path, compare: bool | str = True) -> dict:
    """Run every scenario, write all figures and ``docs/REPRODUCTION.md``; with
    ``compare`` also the controller comparison (``docs/CONTROLLERS.md``,
    :mod:`maglev_sym.cli.compare`; ``"full"``: its finer region-of-attraction grid).

    Returns
    -------
    dict
        The named runs (:attr:`maglev_sym.studies.experiments.Experiments.runs`), with
        ``"ball"`` and, with ``compare``, ``"compare"`` (the written paths).
    """
    from ..paper.check import run_checks
    from ..paper.check_report import report_markdown, report_table
    from ..reports import reproduction
    from ..reports.ball import run_ball_demo
    from ..studies import readings
    from ..studies.experiments import run_experiments

    figures, docs = output_folders((figures, "--figures"), (docs, "--docs"))
    if compare:  # its outputs checked before the first run
        compare_cli.check_outputs(docs / "CONTROLLERS.md", figures)
    print("== paper check ==")
    checks = run_checks()
    print(report_table(checks))
    atomic_write_text(docs / "paper-check.md", report_markdown(checks))

    print("== experiments ==")
    exp = run_experiments()
    reproduction.draw_figures(exp, figures)
    text = reproduction.report_text(exp, checks)
    print("== omega thresholds and a recommendation ==")
    text += "\n" + reproduction.omega_section()
    print("== every reading of the ambiguous data ==")
    text += "\n" + readings.markdown(readings.assess_all())
    print("== second plant: the levitated ball ==")
    runs = exp.runs
    runs["ball"] = run_ball_demo(figures, docs).runs
    atomic_write_text(docs / "REPRODUCTION.md", text)
    print(f"wrote {docs / 'REPRODUCTION.md'} and figures in {figures}/")
    if compare:
        print("== the controllers compared (docs/CONTROLLERS.md) ==")
        runs["compare"] = compare_cli.write(docs / "CONTROLLERS.md", figures,
                                            full=compare == "full")
    return runs


def add_parser(sub):
    """Add ``demo`` to the subcommands ``sub``."""
    d = add_command(sub, NAME, HELP)
    d.add_argument("--figures", holds="output folder", default="figures",
                   help="folder of the figures (created if the folder it is in exists)")
    d.add_argument("--docs", holds="output folder", default="docs",
                   help="folder of the Markdown reports (created if the folder it is in exists)")
    d.add_argument("--compare", choices=["quick", "full", "none"], default="quick",
                   help="the controller comparison (docs/CONTROLLERS.md): full = its "
                        "region of attraction on the make-sweeps grid, none = skip it")
    d.set_defaults(run=run)
    return d


def run(args) -> int:
    """Run the demo into ``args.figures`` and ``args.docs``."""
    try:
        run_demo(args.figures, args.docs,  # str: an empty name is refused, not "."
                 compare={"quick": True, "full": "full", "none": False}[args.compare])
    except OutputPathError as exc:
        return fail(NAME, exc)
    return EXIT_OK
