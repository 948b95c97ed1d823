"""``maglev-sym simulate``: one closed-loop run -> CSV (a file or stdout), plot, summary.

Hooked into :mod:`maglev_sym.cli` by :func:`add_parser` (its handler: :func:`run`). Exit
status: 0 the run completed; 3 it stopped early because the trajectory left the
admissible set (reason and time on stderr); 2 bad arguments or an output that cannot be
written (one line on stderr, no traceback; the output paths are checked before the run,
and written atomically: a failure leaves the old files).

See :data:`SET_HELP` for ``--set NAME=VALUE``.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys

from .common import (
    EXIT_BAD_ARGS,
    EXIT_OK,
    EXIT_STOPPED,
    finite_float,
    nonnegative_int,
    positive_float,
    positive_int,
    prog_name,
)

__all__ = ["NAME", "HELP", "add_parser", "run", "positive_float", "finite_float",
           "set_arguments"]

NAME, HELP = "simulate", "simulate one closed-loop run on the generated C"

#: ``--set``: the help text (also the epilog of ``simulate --help``)
SET_HELP = """\
--set NAME=VALUE (repeatable) takes the names and the value grammar of
'maglev-sym sweep --vary', one value only: x1_0 x2_0 x3_0 (x3_0=equilibrium: the
current holding the beam at x1_0), plant.NAME (relative perturbation of the simulated
plant: plant.m=0.1 is 10 % heavier; the controller keeps the nominal values),
gain.NAME (of the controller), ref.NAME (of the reference), Ts (zero-order-hold
period, s; 0 = continuous), u_max (V; none = no limit)."""
#: the columns of the CSV (the contract of ``simulate --csv``)
CSV_HEADER = "t,x1,x2,x3,u,x1_ref"


def _names_epilog() -> str:
    from ..sweeps import GAIN_NAMES, PLANT_NAMES, REF_NAMES

    lines = [SET_HELP, "", "Names:", "  x1_0 x2_0 x3_0 Ts u_max",
             f"  plant.{{{','.join(PLANT_NAMES)}}}"]
    lines += [f"  gain.{{{','.join(g)}}}  ({c})" for c, g in GAIN_NAMES.items()]
    lines += [f"  ref.{{{','.join(r)}}}  ({n})" for n, r in REF_NAMES.items()]
    return "\n".join(lines) + "\n"


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``simulate`` subcommand to ``sub`` (of :func:`maglev_sym.cli.build_parser`)."""
    from ..controllers import controllers
    from ..plants import default_plant
    from ..references import REFERENCES

    plant = default_plant()
    start = " ".join(f"{v:g}" for v in plant.initial_state)  # the declared one: the paper's
    paper = (f"; the paper's printed start is --x0 {start}, which stops early: "
             "docs/FINDINGS.md") if start else ""
    units = ", ".join(f.unit for f in plant.state)
    s = sub.add_parser(NAME, help=HELP, epilog=_names_epilog(),
                       description=f"{HELP}: CSV (a file or stdout), plot, one-line summary")
    s.add_argument("--controller", choices=list(controllers()), default="nested",
                   help="registered controller")
    s.add_argument("--reference", choices=list(REFERENCES), default="sine",
                   help="reference trajectory of x1")
    s.add_argument("--x0", nargs=plant.n, type=finite_float,
                   metavar=tuple(f.name.upper() for f in plant.state), default=None,
                   help=f"initial state: {units} (default: at rest at the reference's start "
                        f"x1_ref(0), with the current that holds it there{paper})")
    s.add_argument("--t-final", type=positive_float, default=10.0, help="horizon, s")
    s.add_argument("--dt", type=positive_float, default=1e-3, help="RK4 step, s")
    s.add_argument("--omega", type=positive_float, default=None,
                   help="bandwidth of the time-scaled nested controller, dimensionless "
                        "(controllers with an omega gain only; default: 1 = the paper)")
    s.add_argument("--sample-period", type=positive_float, default=None,
                   help="zero-order-hold period, s (a multiple of dt, at most t-final; "
                        "default: continuous)")
    s.add_argument("--u-max", type=positive_float, default=None,
                   help="voltage limit, V (default: none)")
    s.add_argument("--backend", choices=["c", "python", "firmware", "firmware_f32"], default="c",
                   help="c: the generated simulator; python: the twin; firmware(_f32): the "
                        "generated firmware step (double / float) on the measurements "
                        f"({', '.join(plant.measured)}) with its observer (default: c)")
    meas = [plant.state[i] for i in plant.measured_indices]
    s.add_argument("--noise", nargs=len(meas), type=finite_float, default=None,
                   metavar=tuple(f.name.upper() for f in meas),
                   help="firmware: standard deviation of the measurement noise, "
                        f"{', '.join(f.unit for f in meas)} (default: none)")
    s.add_argument("--adc-bits", type=positive_int, default=None,
                   help="firmware: ADC resolution over each measured state's declared range "
                        "(default: none)")
    s.add_argument("--delay", type=nonnegative_int, default=None,
                   help="firmware: measurement delay, samples (default: 0)")
    s.add_argument("--seed", type=nonnegative_int, default=None,
                   help="firmware: seed of the noise (default: 0)")
    s.add_argument("--observer-bandwidth", type=positive_float, default=None,
                   help=f"firmware: observer bandwidth, rad/s (default: "
                        f"{plant.observer_bandwidth:g})")
    s.add_argument("--set", holds="assignment", action="append", default=[], metavar="NAME=VALUE",
                   help="set one input by its sweep name (repeatable; see below; "
                        "default: none)")
    s.add_argument("--csv", holds="output file", default=None, metavar="FILE",
                   help=f"CSV output {CSV_HEADER}, one row per step; '-' = stdout "
                        "(default: none)")
    s.add_argument("--plot", holds="output file", default=None, metavar="FILE",
                   help="plot; the format from the extension: .png, .pdf, .svg... "
                        "(default: none)")
    s.set_defaults(run=run)
    return s


# ------------------------------------------------------------------------ --set
def _one_value(name, spec):
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return float(spec)
    if name == "x3_0" and spec == "equilibrium":
        return spec
    if name == "u_max" and spec in ("none", "inf"):
        return None
    raise ValueError(f"--set {name}: one value only, got {spec!r} (use "
                     "'maglev-sym sweep --vary' for several)")


def set_arguments(args) -> dict:
    """The :func:`maglev_sym.simulate` keyword arguments of parsed ``simulate`` arguments,
    ``--set`` applied (names, grammar and checks of the sweep definition).

    Raises
    ------
    ValueError
        An unknown name (the message lists the valid ones), a malformed value, a name
        given twice or also by its own option (``--x0``, ``--sample-period``, ``--u-max``,
        ``--omega``).
    """
    from ..runtime.simulation import resolve_inputs

    x0, params, _, gains, refp = resolve_inputs(args.controller, args.reference, args.x0,
                                                None, None, None, None, None)
    kw = dict(controller=args.controller, reference=args.reference, x0=tuple(map(float, x0)),
              t_final=args.t_final, dt=args.dt, sample_period=args.sample_period,
              u_max=args.u_max, gains=gains,
              omega=args.omega if "omega" in type(gains).field_names() else None)
    if args.omega is not None and kw["omega"] is None:
        raise ValueError(f"--omega applies to controllers with an omega gain, not "
                         f"{args.controller!r}")
    kw.update(_firmware_arguments(args))
    if not args.set:
        return kw
    from ..sweeps import AXIS_NAMES, STATE_NAMES, Sweep
    from ..sweeps.expand import expand
    from .sweep import parse_axis

    given = {}
    for text in args.set:
        try:
            name, spec = parse_axis(text)
        except ValueError as exc:  # the sweep's grammar, under this option's name
            raise ValueError(str(exc).replace("--vary", "--set")) from None
        if name not in AXIS_NAMES:
            raise ValueError(f"--set: unknown name {name!r}; valid names: "
                             f"{', '.join(AXIS_NAMES)}")
        if name in given:
            raise ValueError(f"--set {name} given twice")
        given[name] = _one_value(name, spec)
    own = {"--x0": [n for n in given if n.endswith("_0")] if args.x0 is not None else [],
           "--sample-period": ["Ts"] if args.sample_period is not None and "Ts" in given else [],
           "--u-max": ["u_max"] if args.u_max is not None and "u_max" in given else [],
           "--omega": (["gain.omega"] if args.omega is not None and "gain.omega" in given
                       else [])}
    for opt, names in own.items():
        if names:
            raise ValueError(f"{opt} and --set {', '.join(names)} both give the same input")
    axes = dict(zip(STATE_NAMES, kw["x0"]))
    axes.update({n: ("none" if v is None else v) for n, v in given.items()})
    row = {k: v[0] for k, v in expand(Sweep(args.controller, args.reference, axes,
                                            t_final=args.t_final, dt=args.dt)).items()}
    kw["x0"] = tuple(float(row[n]) for n in STATE_NAMES)
    rel = {n[6:]: float(row[n]) for n in given if n.startswith("plant.")}
    if rel:
        kw["params"], kw["controller_params"] = params.perturbed(**rel), params
    g = {n[5:]: float(row[n]) for n in given if n.startswith("gain.")}
    if g:
        kw["gains"], kw["omega"] = gains.replace(**g), None if "omega" in g else kw["omega"]
    r = {n[4:]: float(row[n]) for n in given if n.startswith("ref.")}
    if r:
        kw["reference_params"] = refp.replace(**r)
    if "Ts" in given:
        kw["sample_period"] = float(row["Ts"]) or None
    if "u_max" in given:
        kw["u_max"] = None if math.isinf(row["u_max"]) else float(row["u_max"])
    if args.x0 is None and not any(n in given for n in STATE_NAMES):
        kw["x0"] = None  # simulate's default: at rest for the simulated plant (plant.NAME)
    return kw


def _firmware_arguments(args) -> dict:
    """``backend``, and the sensor model and observer options (firmware backends only:
    :func:`maglev_sym.simulate` refuses them with another backend)."""
    kw = {"backend": getattr(args, "backend", "c")}
    given = {n: getattr(args, n, None) for n in ("noise", "adc_bits", "delay", "seed")}
    if any(v is not None for v in given.values()):
        from ..runtime.sensor import SensorModel

        kw["sensor"] = SensorModel(noise=tuple(given["noise"] or ()), adc_bits=given["adc_bits"],
                                   delay=given["delay"] or 0, seed=given["seed"] or 0)
    if getattr(args, "observer_bandwidth", None) is not None:
        kw["observer_bandwidth"] = args.observer_bandwidth
    return kw


# ------------------------------------------------------------------------ the command
def _check_outputs(args) -> None:
    from ..files.atomic_io import OutputPathError, check_output_path

    if args.csv is not None and args.csv != "-":
        check_output_path(args.csv, what="--csv")
    if args.plot is not None:
        from ..reports.plots import figure_suffixes

        check_output_path(args.plot, what="--plot", suffixes=figure_suffixes())
        if args.csv not in (None, "-") and _same_path(args.csv, args.plot):
            raise OutputPathError(f"--csv {args.csv!r} and --plot {args.plot!r} name the same "
                                  "file")


def _same_path(a, b) -> bool:
    """Whether two paths name one file (``x.png`` and ``./x.png``, or through a link)."""
    import os

    if os.path.exists(a) and os.path.exists(b):
        return os.path.samefile(a, b)
    return os.path.realpath(a) == os.path.realpath(b)


def _write_outputs(args, res) -> None:
    import numpy as np

    from ..files.atomic_io import atomic_writer

    table = np.column_stack([res.t, res.x, res.u, res.x1_ref])

    def plot():
        if args.plot:
            from ..reports.plots import plot_run

            plot_run(res, args.plot, title=f"{args.controller} / {args.reference}, "
                     f"x0 = {[float(v) for v in res.x[0]] if len(res.t) else '-'}")

    with contextlib.ExitStack() as stack:
        if args.csv not in (None, "-"):  # renamed into place after the plot succeeded
            fh = stack.enter_context(atomic_writer(args.csv))
            np.savetxt(fh, table, delimiter=",", header=CSV_HEADER, comments="", fmt="%.12g")
        plot()
        if args.csv == "-":
            np.savetxt(sys.stdout, table, delimiter=",", header=CSV_HEADER, comments="",
                       fmt="%.12g")
            sys.stdout.flush()


def run(args) -> int:
    """Run the ``simulate`` subcommand; return the exit status."""
    prog = prog_name()
    from ..runtime.simulation import simulate

    def fail(msg) -> int:
        print(f"{prog} simulate: error: {msg}", file=sys.stderr)
        return EXIT_BAD_ARGS

    try:
        kw = set_arguments(args)
        _check_outputs(args)
        res = simulate(**kw)
    except ValueError as exc:  # includes atomic_io.OutputPathError
        return fail(exc)
    except MemoryError:
        return fail(f"not enough memory for {args.t_final / args.dt:.4g} steps")
    try:
        _write_outputs(args, res)
    except ValueError as exc:
        return fail(exc)
    except BrokenPipeError:  # --csv -: the reader left (maglev_sym.cli.main: quietly, 141)
        raise
    except OSError as exc:
        return fail(f"cannot write the output: {exc.strerror or exc}")
    m = res.metrics
    dest = [p for p in ((args.csv if args.csv != "-" else "stdout"), args.plot) if p]
    print(f"{res.status}: t_stop = {res.t_stop:.4f} s, final |e| = {m['final_error']:.3g} rad, "
          f"RMS e = {m['rms_error']:.3g} rad, max |u| = {m['max_abs_u']:.3g} V, "
          f"int u^2 = {m['energy']:.4g} V^2 s; {len(res.t)} rows"
          + (f" -> {', '.join(dest)}" if dest else " (not written: no --csv, --plot)"),
          file=sys.stderr if args.csv == "-" else sys.stdout)
    if not res.completed:
        print(f"stopped at t = {res.t_stop:.6g} s: {res.status} ({res.reason})", file=sys.stderr)
        return EXIT_STOPPED
    return EXIT_OK
