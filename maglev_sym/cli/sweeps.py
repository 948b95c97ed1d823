"""``maglev-sym sweeps`` (``make sweeps``; ``--full``: ``make sweeps-full``): the sweeps
report -- region of attraction, robustness, sampled-data limits, throughput ->
``figures/sweep_*.png`` and ``docs/SWEEPS.md``."""

from __future__ import annotations

import argparse
import sys
import time

from ..files.atomic_io import OutputPathError, atomic_write_text, check_output_path
from ..files.signals import exit_status
from .common import add_argument, add_command, output_folders, positive_int, prog_name

__all__ = ["NAME", "HELP", "add_parser", "add_arguments", "run"]

NAME = "sweeps"
HELP = ("the sweeps report: region of attraction, robustness, sampled-data limits, throughput "
        "-> figures/sweep_*.png and docs/SWEEPS.md (make sweeps; --full: make sweeps-full)")


def add_parser(sub):
    """Add ``sweeps`` to the subcommands ``sub``."""
    p = add_arguments(add_command(sub, NAME, HELP))
    p.set_defaults(run=run)
    return p


def add_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The options of the sweeps report (``maglev-sym sweeps``, ``make sweeps``)."""
    ap.add_argument("--full", action="store_true", help="full size (make sweeps-full)")
    add_argument(ap, "--figures", holds="output folder", default="figures",
                    help="folder of the sweep_*.png figures")
    add_argument(ap, "--docs", holds="output folder", default="docs", help="folder of SWEEPS.md")
    add_argument(ap, "--tables", holds="output folder", default=None,
                    help="also write every run table (CSV + JSON) here (default: none, not written)")
    ap.add_argument("--backend", choices=["local", "dask"], default="local",
                    help="where the runs execute")
    ap.add_argument("--workers", type=positive_int, default=None,
                    help="workers (default: all cores)")
    add_argument(ap, "--scheduler", holds="address", default=None,
                    help="dask scheduler address (default: a LocalCluster)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--skip-throughput", action="store_true", help="(for quick checks)")
    return ap


def run(args: argparse.Namespace) -> int:
    """Run every analysis, write the figures and SWEEPS.md; return the exit status."""
    from ..analysis import sweeps as A
    from ..analysis.attraction import critical_current, region_of_attraction
    from ..analysis.robustness import robustness
    from ..analysis.sampled_data import sampled_data
    from ..analysis.throughput import throughput
    from ..analysis.voltage_region import voltage_region
    from ..reports import sweep_figures as F
    from ..reports.attraction import critical_current_markdown, roa_markdown
    from ..reports.robustness import robustness_markdown
    from ..reports.sampled_data import sampled_data_markdown
    from ..reports.sweeps import HOWTO, header
    from ..reports.throughput import throughput_markdown
    from ..reports.voltage import voltage_markdown
    from ..sweeps import versions

    size = "full" if args.full else getattr(args, "size", None) or "quick"
    tables = None
    try:  # every output folder writable before the first run (created if its parent exists)
        wanted = [(args.docs, "--docs"), (args.figures, "--figures")]
        docs, figures, *rest = output_folders(*wanted, *[(args.tables, "--tables")] * (
            args.tables is not None))
        check_output_path(docs / "SWEEPS.md", what="--docs")
        check_output_path(figures / "sweep_roa.png", what="--figures")
        if rest:
            tables = rest[0]
            check_output_path(tables / "roa.csv", what="--tables")
    except OutputPathError as exc:
        print(f"{prog_name()} {NAME}: error: {exc}", file=sys.stderr)
        return 2
    run_kw = dict(backend=args.backend, workers=args.workers, scheduler=args.scheduler,
                  progress=not args.no_progress)
    runner = A.SweepRunner(size, tables, run_kw)
    md: list[str] = []
    t0 = time.perf_counter()
    try:
        print(f"== sweeps ({size}) ==", flush=True)
        print("smallest working omega of the time-scaled nested controller ...", flush=True)
        om_s, om_b = A.smallest_omegas()
        print("voltage limit in the design ...", flush=True)
        vr = voltage_region(workers=args.workers)
        print("region of attraction ...", flush=True)
        roa = region_of_attraction(runner)
        F.roa_figure(roa, figures / "sweep_roa.png", overlays=F.voltage_overlays(vr))
        md += roa_markdown(roa)
        md += critical_current_markdown(critical_current(runner))
        print("robustness ...", flush=True)
        rob = robustness(runner, om_s)
        F.robustness_figures(rob, figures)
        md += robustness_markdown(rob)
        print("sampled-data limits ...", flush=True)
        sd = sampled_data(runner, om_s, om_b)
        F.sampled_data_figure(sd, figures / "sweep_sampled_data.png")
        md += sampled_data_markdown(sd)
        md += voltage_markdown(vr)
        if not args.skip_throughput:
            print("throughput ...", flush=True)
            md += throughput_markdown(throughput(runner))
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM (130 or 143)
        print("interrupted: docs/SWEEPS.md not written", file=sys.stderr)
        return exit_status(exc)
    wall = time.perf_counter() - t0
    v = versions()
    md.append(HOWTO)
    text = header(size, args, runner.n_runs, runner.t_sim, wall) + "\n".join(md) + (
        f"\nVersions: maglev_sym {v['maglev_sym']}, numpy {v['numpy']}, Python {v['python']}, "
        f"derivation {str(v.get('derivation_sha256'))[:12]}.\n")
    out = atomic_write_text(docs / "SWEEPS.md", text)
    print(text)
    print(f"wrote {out} and {figures}/sweep_*.png ({runner.n_runs} runs, {wall:.0f} s)")
    return 0
