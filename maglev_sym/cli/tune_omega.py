"""``maglev-sym tune-omega``: the smallest bandwidth of the scaled nested controller that
tracks a scenario."""

from __future__ import annotations

import sys

from .common import (
    EXIT_OK,
    EXIT_STOPPED,
    add_command,
    fail,
    finite_float,
    positive_float,
    reference_names,
)

__all__ = ["NAME", "HELP", "add_parser", "run"]

NAME = "tune-omega"
HELP = "smallest bandwidth omega of the scaled nested controller that tracks a scenario"


def add_parser(sub):
    """Add ``tune-omega`` to the subcommands ``sub``."""
    w = add_command(sub, NAME, HELP)
    w.add_argument("--reference", choices=reference_names(), default="bezier",
                   help="reference trajectory of x1")
    w.add_argument("--x0", nargs=3, type=finite_float, metavar=("X1", "X2", "X3"),
                   default=[-0.1, 0.0, 0.5], help="initial state: rad, rad/s, A")
    w.add_argument("--t-final", type=positive_float, default=10.0, help="horizon, s")
    w.add_argument("--u-max", type=positive_float, default=None,
                   help="voltage limit, V (default: none)")
    w.add_argument("--tol", type=positive_float, default=1e-3, help="final |e| required, rad")
    w.add_argument("--omega-max", type=positive_float, default=20.0,
                   help="largest bandwidth tried (dimensionless)")
    w.set_defaults(run=run)
    return w


def run(args) -> int:
    """Bisect omega; print every try and the result (exit 3 if none tracks)."""
    from ..analysis.tuning import smallest_omega  # the simulator

    try:
        ch = smallest_omega(args.reference, tuple(args.x0), t_final=args.t_final,
                            u_max=args.u_max, tol=args.tol, omega_max=args.omega_max)
    except ValueError as exc:
        return fail("tune-omega", exc)
    for w, status, err in ch.tried:
        print(f"  omega = {w:7.4f}: {status:14s} final |e| = {err:.3g} rad")
    if ch.omega is None:
        print(f"no omega <= {args.omega_max} tracks this scenario", file=sys.stderr)
        return EXIT_STOPPED
    m = ch.result.metrics
    print(f"smallest omega = {ch.omega:.4f}: max |u| = {m['max_abs_u']:.4g} V, "
          f"int u^2 = {m['energy']:.5g} V^2 s, final |e| = {m['final_error']:.3g} rad")
    return EXIT_OK
