"""``maglev-sym identify DATA.csv``: a plant's parameters fitted to a rig record, with
95 % intervals -> a parameter set and an uncertainty set (docs/IDENTIFY.md); the fit is
:mod:`maglev_sym.analysis.identify`.

DATA.csv has a header with the columns ``t`` (s, uniform), ``u`` (V, held over each
sample period) and the measured ``x1`` and ``x3`` (other columns are ignored).  Exit
status: 0 fitted; 2 a bad argument, record or output path (one line on stderr, checked
before the fit) or a record the model cannot fit.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..files.atomic_io import OutputPathError, check_output_path
from .common import EXIT_OK, add_command, fail, positive_float

__all__ = ["NAME", "HELP", "add_parser", "run"]

NAME = "identify"
HELP = "fit a plant's parameters to a rig record (t, u, x1, x3) -> parameter and uncertainty sets"

#: a misfit (residuals over the data's noise) above this is reported on stderr
MISFIT_WARNING = 1.5


def add_parser(sub):
    """Add ``identify`` to the subcommands ``sub``."""
    from ..plants import DEFAULT_PLANT, plants

    p = add_command(sub, NAME, HELP, description=__doc__.split("\n\n", 1)[1].strip())
    p.add_argument("data", nargs="?", default=None, metavar="DATA.csv",
                   help="the record: columns t, u, x1, x3")
    p.add_argument("--plant", choices=list(plants()), default=DEFAULT_PLANT, help="the plant")
    p.add_argument("--fit", holds="names", nargs="+", default=None, metavar="NAME",
                   help="parameters to fit (default: the coil's and the magnet's, and the "
                        "mass where the dynamics see it apart from them: docs/IDENTIFY.md)")
    p.add_argument("--segment", type=positive_float, default=None,
                   help="segment length, s (default: from the model's growth rate)")
    p.add_argument("--params", holds="output file", default=None, metavar="FILE",
                   help="the parameter set, .json (default: DATA_params.json here)")
    p.add_argument("--uncertainty", holds="output file", default=None, metavar="FILE",
                   help="the uncertainty set, .json (default: DATA_uncertainty.json here)")
    p.add_argument("--sweep-spec", holds="output file", default=None, metavar="FILE",
                   help="also a sweep definition drawing the fitted parameters in their "
                        "simultaneous 95 %% box (maglev-sym sweep --spec FILE); beam balance "
                        "only (default: none)")
    p.set_defaults(run=run)
    return p


def _outputs(args) -> list:
    """The output paths, checked (OutputPathError naming the option)."""
    stem = Path(args.data).stem if args.data else "identified"
    paths = [("--params", f"{stem}_params.json" if args.params is None else args.params),
             ("--uncertainty", f"{stem}_uncertainty.json" if args.uncertainty is None
              else args.uncertainty)]
    if args.sweep_spec is not None:
        paths.append(("--sweep-spec", args.sweep_spec))
    for what, path in paths:
        check_output_path(path, what=what, suffixes=(".json",))
    for i, (what, path) in enumerate(paths):
        for other, path2 in paths[:i]:
            if Path(path).resolve() == Path(path2).resolve():
                raise OutputPathError(f"{other} and {what} name the same file {path!r}")
    return [path for _, path in paths]


def _checked(args):
    """The plant and the fitted names (ValueError naming the option)."""
    from ..analysis.identify_model import checked_fit
    from ..plants import get_plant
    from ..sweeps import PLANT_NAMES

    plant = get_plant(args.plant)
    try:
        fit = checked_fit(plant, args.fit)
    except ValueError as exc:
        raise ValueError(f"--fit: {exc}") from None
    if args.sweep_spec is not None and set(plant.params.names) != set(PLANT_NAMES):
        raise ValueError(f"--sweep-spec: the sweeps simulate the default plant, not "
                         f"{plant.name}")
    return plant, fit


def _print(res, paths) -> None:
    units = {f.name: f.unit for f in res.plant.state}
    print(f"{res.plant.name}: {res.samples} samples, {res.segments} segments of "
          f"{res.segment_s:g} s; noise " + ", ".join(
              f"{k} {v:.3g} {units[k]} (misfit {res.misfit[k]:.3f})"
              for k, v in res.noise.items()))
    for n in res.fit:
        lo, hi = res.marginal[n]
        slo, shi = res.simultaneous[n]
        print(f"  {n:>4} = {res.values[n]:.6g}  95 % [{lo:.6g}, {hi:.6g}]  "
              f"all at once [{slo:.6g}, {shi:.6g}]")
    print("  held: " + ", ".join(f"{n} = {v:g}" for n, v in res.held.items()))
    print("wrote " + ", ".join(map(str, paths)))
    bad = {k: v for k, v in res.misfit.items() if v > MISFIT_WARNING}
    if bad:
        print(f"warning: residuals {', '.join(f'{k} {v:.2g}' for k, v in bad.items())} times "
              "the data's noise: the model does not fit this record; the intervals do not "
              "hold", file=sys.stderr)


def run(args) -> int:
    """Check the outputs and the names, read the record, fit, write the sets."""
    try:
        paths = _outputs(args)
        plant, fit = _checked(args)
    except (OutputPathError, ValueError) as exc:
        return fail(NAME, exc)
    if args.data is None:
        return fail(NAME, "the record DATA.csv is required")
    from ..analysis.identify import identify
    from ..analysis.identify_data import read_record, write_sets

    try:
        t, u, y = read_record(args.data, plant)
        res = identify(t, u, y, plant, fit=fit, segment=args.segment)
    except ValueError as exc:
        return fail(NAME, f"{args.data}: {exc}" if str(args.data) not in str(exc) else exc)
    written = write_sets(res, *paths)
    _print(res, written)
    return EXIT_OK
