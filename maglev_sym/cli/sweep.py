"""``python -m maglev_sym sweep``: many closed-loop runs, as a table (CSV + JSON sidecar).

Hooked into :mod:`maglev_sym.cli` by ``sweep_cli.add_parser(sub)`` and the handler
``sweep_cli.run``.  Exit status: 0 the sweep finished (stopped runs are data, not
errors); 1 some chunks failed (the finished runs are written, the failed ones are
``not_run``, the JSON lists each failed chunk with its worker and error; ``--resume``
runs them); 2 a bad sweep definition, bad arguments or an output that cannot be
written (one line on stderr, checked before anything is simulated); 3 the results
could not be written to --out/--json after the run: they are in the temporary folder,
at the path printed; 130 interrupted by Ctrl-C, 143 by SIGTERM (handled alike: the
workers are ended, the finished runs are written, the rest are marked ``not_run``;
``--resume`` continues).

Axis specifications on the command line (``--vary NAME=SPEC``, repeatable):

  NUMBER            fixed value                 e.g. x2_0=0
  V1,V2,...         these values (grid)         e.g. Ts=0,0.002,0.005
  lin:LO,HI,N       N evenly spaced values      e.g. x1_0=lin:-0.6,1.0,41
  geom:LO,HI,N      N geometrically spaced      e.g. u_max=geom:5,80,9
  uniform:LO,HI     random, uniform             e.g. plant.m=uniform:-0.1,0.1
  normal:MEAN,STD   random, normal              e.g. plant.Ce=normal:0,0.05
  equilibrium       x3_0 only: current holding the beam at x1_0
  none              u_max only: no voltage limit

Names: x1_0 x2_0 x3_0, plant.NAME (relative perturbation of the simulated plant; the
controller keeps the nominal values), gain.NAME (of the controller), ref.NAME (of the
reference), Ts (zero-order-hold period, 0 = continuous), u_max (V); the names of the
registered plant, controllers and references are listed below.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..files.signals import exit_status, signal_name, signal_of
from .common import controller_names, message_of, positive_int, reference_names

__all__ = ["NAME", "HELP", "add_parser", "run", "parse_axis"]

NAME, HELP = "sweep", "many closed-loop runs (grids, random samples) -> CSV + JSON"

EXIT_OK, EXIT_FAILED, EXIT_BAD, EXIT_FALLBACK = 0, 1, 2, 3


def _floats(name, text, n=None):
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if n is not None and len(parts) != n:
        raise ValueError(f"axis {name!r}: expected {n} comma-separated numbers, got {text!r}")
    out = []
    for p in parts:
        if name == "u_max" and p.lower() in ("none", "inf"):
            out.append(None)
            continue
        try:
            out.append(float(p))
        except ValueError:
            raise ValueError(f"axis {name!r}: not a number: {p!r}") from None
    return out


def parse_axis(text: str) -> tuple[str, object]:
    """``"NAME=SPEC"`` -> ``(name, specification)`` (see the module docstring); a
    ValueError names the option and the text it was given."""
    try:
        return _parse_axis(text)
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith("--vary") else f"--vary {text}: {msg}") from None


def _parse_axis(text: str) -> tuple[str, object]:
    name, eq, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    if not eq or not name or not spec:
        raise ValueError(f"--vary expects NAME=SPEC, got {text!r}")
    kind, colon, args = spec.partition(":")
    kind = kind.lower()
    if not colon:
        if spec in ("equilibrium", "none", "inf"):
            return name, spec
        vals = _floats(name, spec)
        if not vals:
            raise ValueError(f"axis {name!r}: empty list of values")
        return name, vals[0] if len(vals) == 1 and "," not in spec else {"values": vals}
    if kind in ("lin", "linspace", "geom", "geomspace"):
        lo, hi, n = _floats(name, args, 3)
        if n is None or not math.isfinite(n) or n != int(n):
            raise ValueError(f"axis {name!r}: the number of points must be an integer, got {n!r}")
        return name, {("linspace" if kind.startswith("lin") else "geomspace"): [lo, hi, int(n)]}
    if kind in ("list", "values"):
        return name, {"values": _floats(name, args)}
    if kind in ("uniform", "normal"):
        return name, {kind: _floats(name, args, 2)}
    raise ValueError(f"axis {name!r}: unknown kind {kind!r} in {spec!r}; use lin, geom, list, "
                     "uniform or normal")


def _epilog() -> str:
    """The axis syntax of the module docstring, then the names from the registries."""
    from ..sweeps import GAIN_NAMES, PLANT_NAMES, REF_NAMES

    lines = [__doc__.split("\n\n", 2)[2].rstrip(), "",
             f"  plant.{{{','.join(PLANT_NAMES)}}}"]
    lines += [f"  gain.{{{','.join(g)}}}  ({c})" for c, g in GAIN_NAMES.items()]
    lines += [f"  ref.{{{','.join(r)}}}  ({n})" for n, r in REF_NAMES.items()]
    return "\n".join(lines) + "\n"


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand to ``subparsers`` (of :func:`maglev_sym.cli.build_parser`)."""
    s = subparsers.add_parser(NAME, help=HELP, description=__doc__.split("\n\n")[0],
                              epilog=_epilog())
    s.add_argument("--spec", holds="input file", default=None,
                   help="JSON sweep definition (or a sweep's JSON sidecar, to re-run it); "
                        "the options below override it (default: none, the options define the sweep)")
    s.add_argument("--controller", holds="names", nargs="+", default=None, metavar="NAME",
                   help="registered controller(s): " + ", ".join(controller_names())
                        + " (default: nested)")
    s.add_argument("--reference", holds="names", nargs="+", default=None, metavar="NAME",
                   help="registered reference(s): " + ", ".join(reference_names())
                        + " (default: sine)")
    s.add_argument("--t-final", type=float, default=None, help="horizon, s (default 16)")
    s.add_argument("--dt", type=float, default=None, help="RK4 step, s (default 0.001)")
    s.add_argument("--vary", holds="assignment", action="append", default=[], metavar="NAME=SPEC",
                   help="an axis (repeatable), see below")
    s.add_argument("--samples", type=int, default=None,
                   help="random draws per grid point (default 1)")
    s.add_argument("--seed", type=int, default=None, help="seed of the random axes (default 0)")
    s.add_argument("--tol", type=float, default=None,
                   help="final |e| below which a completed run is 'tracked', rad (default 1e-3)")
    s.add_argument("--tail", type=float, default=None,
                   help="also the RMS error over the last TAIL seconds (column tail_rms_error; "
                        "'tracked' then uses it; default: none, no tail column)")
    s.add_argument("--backend", choices=["local", "dask"], default=None,
                   help="local (default) or dask (default with --scheduler)")
    s.add_argument("--workers", type=positive_int, default=None,
                   help="local workers or LocalCluster processes (default: all cores)")
    s.add_argument("--mode", choices=["threads", "processes"], default="threads",
                   help="local backend: thread pool (default) or process pool")
    s.add_argument("--scheduler", holds="address", default=None, metavar="ADDRESS",
                   help="dask: address of an existing scheduler (default: start a LocalCluster)")
    s.add_argument("--chunk-size", type=positive_int, default=None,
                   help="runs per task (default: about 16 tasks per worker; no effect on results)")
    s.add_argument("--out", holds="output file", required=True,
                   help="run table, one row per run: .csv, or .parquet (needs pyarrow)")
    s.add_argument("--json", holds="output file", default=None,
                   help="JSON sidecar (default: --out with .json)")
    s.add_argument("--resume", action="store_true",
                   help="continue an earlier run of the same sweep: read --out and its sidecar "
                        "(the definition must be the same), run only the rows not run "
                        "(interrupted or failed), rewrite both")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.add_argument("--dry-run", action="store_true",
                   help="check and expand the definition, print the number of runs, simulate nothing")
    s.set_defaults(run=run)
    return s


def _definition(args) -> dict:
    d = {}
    if args.spec is not None:
        try:
            d = json.loads(Path(args.spec).read_text())
        except OSError as exc:
            raise ValueError(f"cannot read --spec {args.spec}: {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise ValueError(f"--spec {args.spec} is not UTF-8 text: {exc.reason} at byte "
                             f"{exc.start}") from None
        except json.JSONDecodeError as exc:
            raise ValueError(f"--spec {args.spec} is not valid JSON: {exc}") from None
        if isinstance(d, dict) and "sweep" in d:  # a sidecar written by a previous sweep
            if not isinstance(d["sweep"], dict):
                raise ValueError(f"--spec {args.spec}: its 'sweep' must be a sweep definition "
                                 f"(a JSON object), got {type(d['sweep']).__name__}")
            d = d["sweep"]
        if not isinstance(d, dict):
            raise ValueError(f"--spec {args.spec} must hold a JSON object, got "
                             f"{type(d).__name__}")
        d = dict(d)
    for key, val in (("controller", args.controller), ("reference", args.reference),
                     ("t_final", args.t_final), ("dt", args.dt), ("samples", args.samples),
                     ("seed", args.seed), ("tol", args.tol), ("tail", args.tail)):
        if val is not None:
            d[key] = val
    axes = d.get("axes", {})
    if not isinstance(axes, dict):
        raise ValueError(f"axes must be a JSON object {{name: specification}}, got "
                         f"{type(axes).__name__}")
    axes = dict(axes)
    from ..sweeps import AXIS_NAMES

    for text in args.vary:
        name, spec = parse_axis(text)
        if name not in AXIS_NAMES:  # named here, with the option (the definition would not)
            raise ValueError(f"--vary {text}: unknown axis name {name!r}; known: "
                             f"{', '.join(AXIS_NAMES)}")
        axes[name] = spec
    d["axes"] = axes
    return d


def _first_line(exc) -> str:
    return (message_of(exc).strip().splitlines() or [type(exc).__name__])[0]


def run(args) -> int:
    """Run the ``sweep`` subcommand; return the exit status."""
    from ..sweeps import NOT_RUN, run_sweep
    from ..sweeps.sizing import table_bytes
    from .common import prog_name

    prog = f"{prog_name()} sweep"
    backend = args.backend or ("dask" if args.scheduler else "local")
    try:
        out, json_path, sweep, previous = _prepare(args, backend)
    except ValueError as exc:
        return _error(prog, exc)
    n_todo = sweep.n_runs if previous is None else int(
        (previous["status"] == NOT_RUN).sum())
    desc = (f"{sweep.n_runs} runs ({', '.join(sweep.controller)} / {', '.join(sweep.reference)}, "
            f"t_final = {sweep.t_final:g} s, dt = {sweep.dt:g} s)")
    if args.dry_run:
        todo = f"; {n_todo} to run (resume)" if previous is not None else ""
        print(f"dry run: {desc}; grid {' x '.join(map(str, sweep.grid_shape))}"
              f"{f' x {sweep.samples} samples' if sweep.samples > 1 else ''}; run table about "
              f"{table_bytes(sweep) / 1e6:.3g} MB{todo}")
        return EXIT_OK
    try:
        res = run_sweep(sweep, backend=backend, workers=args.workers, mode=args.mode,
                        scheduler=args.scheduler, chunk_size=args.chunk_size,
                        progress=not args.no_progress, previous=previous)
    except ValueError as exc:
        return _error(prog, exc)
    except KeyboardInterrupt as exc:  # before the first chunk (e.g. while a cluster starts)
        print(f"{prog}: interrupted ({signal_name(signal_of(exc))}) before any run finished; "
              "nothing written", file=sys.stderr)
        return exit_status(exc)
    except (OSError, RuntimeError) as exc:  # cannot reach --scheduler, cannot build the C
        return _error(prog, _first_line(exc))
    return _write_and_report(prog, res, desc, out, json_path)


def _error(prog: str, msg) -> int:
    """One line on stderr (a message's own line breaks are joined); exit status 2."""
    text = " ".join(str(msg).split("\n")).strip() or type(msg).__name__
    print(f"{prog}: error: {text}", file=sys.stderr)
    return EXIT_BAD


def _prepare(args, backend: str) -> tuple:
    """``(out, json_path, sweep, previous)``: the checked options, output paths and
    definition, the definition expanded (every check, before any work and before a
    cluster starts) and, with ``--resume``, the earlier run's table (ValueError if any
    is wrong)."""
    from ..sweeps import Sweep, expand
    from ..sweeps.outputs import output_paths
    from ..sweeps.resume import check_previous, load_previous

    if args.scheduler and backend != "dask":
        raise ValueError("--scheduler needs --backend dask")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise ValueError(f"--chunk-size must be >= 1, got {args.chunk_size}")
    # the paths are checked first, their folder's existence after the sweep's own checks
    # (a bad input is named first); nothing is created: a bad input leaves no file
    out, json_path = output_paths(args.out, args.json, create=False)
    sweep = Sweep.from_dict(_definition(args))
    table = expand(sweep)  # every check, before any work (and before a cluster starts)
    previous = None
    if args.resume:
        previous = load_previous(out, json_path, sweep)
        try:
            check_previous(previous, table, sweep)
        except ValueError as exc:
            raise ValueError(f"--resume {str(out)!r}: {exc}") from None
    if not args.dry_run:
        for path, name in ((out, "--out"), (json_path, "--json")):
            if not path.parent.is_dir():  # never created silently (a typo in a path)
                raise ValueError(f"{name}: folder {str(path.parent)!r} does not exist")
        output_paths(out, json_path, create=False)
    return out, json_path, sweep, previous


def _write_and_report(prog: str, res, desc: str, out, json_path) -> int:
    """Write the results (or to the fallback folder), print the summary; the exit status."""
    from ..sweeps.outputs import write_or_fallback

    try:
        table_path, json_written, write_error = write_or_fallback(res, out, json_path)
    except OSError as exc:
        print(f"{prog}: error: results lost: {exc}", file=sys.stderr)
        return EXIT_FALLBACK
    b = res.backend
    where = f"{b['name']} ({b.get('mode') or b.get('scheduler')}, {b['workers']} workers)"
    kept = f", {res.resumed} kept from {table_path.name}" if res.resumed else ""
    print(f"{desc} on {where}: {res.n_done - res.resumed} done in {res.elapsed:.2f} s "
          f"({res.runs_per_second:.0f} runs/s){kept}")
    print("outcomes: " + ", ".join(f"{k} {v}" for k, v in res.outcomes().items()))
    if write_error is not None:
        print(f"{prog}: error: {_first_line(write_error)}; the results are saved in "
              f"{table_path} and {json_written}", file=sys.stderr)
        return EXIT_FALLBACK
    print(f"wrote {table_path} and {json_written}")
    if res.interrupted:
        print(f"{prog}: interrupted ({signal_name(res.stop_signal)}): "
              f"{len(res) - res.n_done} of {len(res)} runs not run "
              "(status -1, outcome not_run); continue with --resume", file=sys.stderr)
        return exit_status(res.stop_signal)
    if res.failures:
        f = res.failures[0]
        runs = (f"runs {f['first_run']}-{f['last_run']}" if f["first_run"] is not None
                else f"{f['n_runs']} runs")
        print(f"{prog}: {len(res.failures)} chunk(s) failed, {len(res) - res.n_done} runs not "
              f"run (listed in {json_written}); first: {runs} on {f['worker']}: "
              f"{_first_line(f['error'])}; run them with --resume", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
