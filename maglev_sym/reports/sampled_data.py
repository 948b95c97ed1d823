"""Markdown of the sampled-data limits (``docs/SWEEPS.md``), from
:mod:`maglev_sym.analysis.sampled_data`.
"""

from __future__ import annotations

from ..analysis.sampled_data import SampledData
from ..analysis.sweeps import T_BEZIER, T_SINE, TAIL, TOL_LOOSE, TOL_STRICT

__all__ = ["sampled_data_markdown"]


def sampled_data_markdown(s: SampledData) -> list[str]:
    """The sampled-data section."""
    md = []
    say = md.append
    Ts, U, rows, limits = s.Ts, s.U, s.rows, s.limits
    omega_sine, omega_bezier = s.omega_sine, s.omega_bezier
    say("## Sampled-data limits: sample period and voltage limit")
    say("")
    say(f"Grid: Ts in {{continuous, {', '.join(f'{1e3 * v:g}' for v in Ts[1:])}}} ms "
             f"(zero-order hold, a multiple of the RK4 step dt = 1 ms) x u_max in "
             f"{{none, {', '.join(f'{v:g}' for v in U[1:])}}} V; references: rest-to-rest "
             f"Bezier ({T_BEZIER:g} s) and sinusoid ({T_SINE:g} s). Starts: the paper's "
             f"angle with the equilibrium current (-0.1, 0, {s.i_eq:.4f} A), the "
             f"time-scaled nested controller from the paper's x0 with its smallest working "
             f"omega (continuous time, tail RMS e < {TOL_STRICT:g} rad: sine "
             f"{omega_sine:.2f}, Bezier {omega_bezier:.2f}; the paper's nested "
             f"controller (omega = 1) from x0 = (-0.1, 0, 0.5) stops even in continuous "
             f"time), and, for the sinusoid, at rest on the reference (0.4, 0, "
             f"{s.i_eq04:.4f} A). Figure: `figures/sweep_sampled_data.png`.")
    say("")
    say("Because tracking is not monotonic in Ts (some periods fail between working "
             "ones), a limit is the end of the *contiguous* range: the largest Ts such that "
             "every grid Ts up to it tracks (no voltage limit), and the smallest u_max such "
             "that every grid u_max above it tracks (continuous-time control). Tracks: "
             f"completed and RMS e over the last {TAIL['bezier']:g} s (Bezier: the rest "
             f"phase after the transition) or {TAIL['sine']:g} s (sinusoid) below "
             f"{TOL_LOOSE:g} rad ({TOL_STRICT:g} rad in parentheses). The last column re-runs "
             f"the {TOL_LOOSE:g}-rad Ts limit as a full trajectory (simulate()) and gives "
             "max abs(e) over the same window.")
    say("")
    say(f"| start / controller | reference | largest Ts, {TOL_LOOSE:g} ({TOL_STRICT:g}) | "
             f"smallest u_max, {TOL_LOOSE:g} ({TOL_STRICT:g}) | peak abs(u) unlimited | "
             "max abs(e) over the window at the Ts limit |")
    say("|---|---|---|---|---|---|")
    for (name, ref), lim in limits.items():
        om = next(o for n, _, _, o in rows if n == name)
        conf = s.confirm.get((name, ref), "-")
        if isinstance(conf, float):
            conf = f"{conf:.2e} rad"
        elif conf != "-":
            conf = f"stopped ({conf})"
        om_txt = f" (w = {om[ref]:.2f})" if om else ""

        def f_ts(v):
            if v is None:
                return "none"
            end = " (grid end)" if v == Ts[-1] else ""
            return "continuous only" if v == 0 else f"{1e3 * v:g} ms{end}"

        def f_u(v):
            if v is False:
                return "none"
            end = " (grid end)" if v == U[-1] else ""
            return "no limit only" if v is None else f"{v:g} V{end}"

        say(f"| {name}{om_txt} | {ref} | {f_ts(lim['Ts'][TOL_LOOSE])} "
                 f"({f_ts(lim['Ts'][TOL_STRICT])}) | {f_u(lim['U'][TOL_LOOSE])} "
                 f"({f_u(lim['U'][TOL_STRICT])}) | {lim['peak']:.3g} V | {conf} |")
    say("")
    say("Reading the table: a voltage limit below the unlimited run's peak abs(u) "
             "clips the linearizing input, and the limit at which tracking is lost sits near "
             "that peak; the rest-to-rest reference and the starts at x1(0) = -0.1 cross "
             "x1 = 0, a crossing that is removable in continuous time but not under a "
             "zero-order hold (the held voltage cannot bring the current to zero exactly "
             "with the gap, see tests/test_simulation.py); the start on the reference "
             "separates that effect from the sample period itself.")
    say("")
    return md
