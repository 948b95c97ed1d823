"""Demo of the second plant: both registered controllers on the levitated ball.

:func:`run_ball_demo` simulates the nested-saturation and the sliding-mode controller
on the generated ``ball_simulate`` (C), tracking the ball's two gap references (a
rest-to-rest transition 8 mm -> 5 mm and a 6 +- 1 mm sine), each from an initial gap
off the reference, draws ``figures/ball_tracking.png`` and writes the measured numbers
into the marked results section of ``docs/LEVITATED_BALL.md``.  The lead's ``make demo`` calls it; alone::

    .venv/bin/python -m maglev_sym.reports.ball
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..controllers import default_gains
from ..files.atomic_io import atomic_write_text
from ..plants import get_plant
from ..runtime.simulation import SimulationResult, simulate
from ..symbolic.flatness import derive
from .plots import plt, save

__all__ = ["BallRun", "BallDemo", "SCENARIOS", "CONTROLLERS", "run_ball_scenarios",
           "plot_ball_tracking", "ball_report", "report_section", "run_ball_demo"]

PLANT_NAME = "levitated_ball"
CONTROLLERS = ("nested", "sliding")
#: (reference, initial gap in m, title); the ball starts at rest with the current that
#: holds it there, 1 mm (rest-to-rest) and 1.5 mm (sine) below the reference
SCENARIOS = (("bezier", 0.009, "rest to rest 8 mm -> 5 mm in 1 s, from 9 mm"),
             ("sine", 0.0075, "sine 6 +- 1 mm at 0.5 Hz, from 7.5 mm"))
T_FINAL, DT = 4.0, 1e-4
#: the tracking error is reported after this time (the transients are over)
SETTLED_AFTER = 1.0


@dataclass(frozen=True)
class BallRun:
    """One closed-loop run and its measured numbers (SI units)."""

    controller: str
    reference: str
    result: SimulationResult
    max_error_after: float  # max |x1 - x1*| for t >= SETTLED_AFTER, m
    rms_error: float  # over the whole run, m
    max_abs_u: float  # V
    current_range: tuple[float, float]  # A
    min_gap: float  # m


@dataclass(frozen=True)
class BallDemo:
    """All runs of the demo, in (scenario, controller) order."""

    runs: tuple[BallRun, ...]
    figure: Path | None = None
    report: Path | None = None
    section: str = ""


def _equilibrium_state(plant, gap: float) -> tuple[float, float, float]:
    """At rest at ``gap`` with the current of the derived equilibrium."""
    d = derive(plant)
    current, _ = d.equilibrium(gap)
    value = float(current.subs({f.symbol: f.default for f in plant.params.fields}))
    return (gap, 0.0, value)


def run_ball_scenarios(t_final: float = T_FINAL, dt: float = DT) -> tuple[BallRun, ...]:
    """Simulate every (scenario, controller) pair through the generated C."""
    plant = get_plant(PLANT_NAME)
    runs = []
    for ref, gap0, _ in SCENARIOS:
        x0 = _equilibrium_state(plant, gap0)
        for ctrl in CONTROLLERS:
            res = simulate(ctrl, ref, x0, t_final=t_final, dt=dt, plant=plant,
                           gains=default_gains(ctrl, plant))
            e = np.abs(res.x[:, 0] - res.x1_ref)
            after = res.t >= SETTLED_AFTER
            runs.append(BallRun(
                ctrl, ref, res,
                float(e[after].max()) if after.any() else math.nan,
                res.metrics["rms_error"], res.metrics["max_abs_u"],
                (float(res.x[:, 2].min()), float(res.x[:, 2].max())),
                float(np.abs(res.x[:, 0]).min())))
    return tuple(runs)


def plot_ball_tracking(runs, path) -> Path:
    """Gap and reference, |tracking error| (log) and voltage; one column per scenario."""
    fig, axes = plt.subplots(3, len(SCENARIOS), figsize=(11, 8), sharex="col", squeeze=False)
    style = {"nested": dict(color="C0", lw=1.6), "sliding": dict(color="C3", lw=1.0, ls="--")}
    for col, (ref, _, title) in enumerate(SCENARIOS):
        mine = [r for r in runs if r.reference == ref]
        ax = axes[0, col]
        res0 = mine[0].result
        ax.plot(res0.t, 1e3 * res0.x1_ref, color="k", lw=0.9, ls=":", label="reference")
        for r in mine:
            ax.plot(r.result.t, 1e3 * r.result.x[:, 0], label=r.controller, **style[r.controller])
        ax.set_title(title, fontsize=10)
        ax.set_ylabel("air gap $x_1$ [mm]")
        ax.invert_yaxis()  # the magnet is above: a smaller gap is higher
        ax.legend(fontsize=8)
        ax = axes[1, col]
        for r in mine:
            e = np.abs(r.result.x[:, 0] - r.result.x1_ref)
            ax.semilogy(r.result.t, np.maximum(e, 1e-18), **style[r.controller])
        ax.set_ylabel("$|x_1 - x_1^*|$ [m]")
        ax.set_ylim(1e-18, 1e-2)
        ax = axes[2, col]
        for r in mine:
            ax.plot(r.result.t, r.result.u, **style[r.controller])
        ax.set_ylabel("coil voltage $u$ [V]")
        ax.set_xlabel("time t [s]")
        for a in axes[:, col]:
            a.grid(True, alpha=0.3)
    fig.suptitle("Levitated ball (generated C, RK4 dt = 0.1 ms): nested saturation (solid) "
                 "and sliding mode (dashed)", fontsize=11)
    save(fig, path)
    return Path(path)


def ball_report(runs) -> str:
    """The demo's numbers as a Markdown table."""
    lines = ["| reference | controller | max abs error after 1 s [m] | RMS error [m] | "
             "max abs u [V] | current [A] | min gap [mm] |", "|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r.reference} | {r.controller} | {r.max_error_after:.2e} | "
                     f"{r.rms_error:.2e} | {r.max_abs_u:.2f} | {r.current_range[0]:.3f} .. "
                     f"{r.current_range[1]:.3f} | {1e3 * r.min_gap:.2f} |")
    return "\n".join(lines) + "\n"


BEGIN, END = "<!-- ball-demo:begin -->", "<!-- ball-demo:end -->"
DOC = "LEVITATED_BALL.md"


def report_section(runs) -> str:
    """The generated results section (between the markers of docs/LEVITATED_BALL.md)."""
    return (f"{BEGIN}\n*Generated by `python -m maglev_sym.reports.ball` (also run by `make demo`);"
            f" do not edit by hand.*\n\nRK4, dt = {DT:g} s, t = 0..{T_FINAL:g} s, "
            "continuous-time control, controller model = plant; gains "
            "`default_gains(controller, get_plant(\"levitated_ball\"))`.\n\n"
            + ball_report(runs) + f"\n![ball tracking](../figures/ball_tracking.png)\n{END}")


def _update_doc(path: Path, section: str) -> bool:
    """Replace the marked section of ``path``; False if the file or markers are missing."""
    if not path.exists():
        return False
    text = path.read_text(encoding="utf-8")
    a, b = text.find(BEGIN), text.find(END)
    if a < 0 or b < a:
        return False
    atomic_write_text(path, text[:a] + section + text[b + len(END):])
    return True


def run_ball_demo(figures_dir="figures", docs_dir="docs") -> BallDemo:
    """Run the ball scenarios, write ``ball_tracking.png``, update the results section.

    Parameters
    ----------
    figures_dir : path-like
        Where ``ball_tracking.png`` goes (created if needed).
    docs_dir : path-like
        Folder of ``LEVITATED_BALL.md``, whose section between the ``ball-demo`` markers
        is replaced by the measured table (left alone if the file has no markers).

    Returns
    -------
    BallDemo
        The runs with their measured numbers, the figure, the doc (None if not
        updated) and the section's Markdown.
    """
    runs = run_ball_scenarios()
    fig = plot_ball_tracking(runs, Path(figures_dir) / "ball_tracking.png")
    section = report_section(runs)
    doc = Path(docs_dir) / DOC
    return BallDemo(runs, fig, doc if _update_doc(doc, section) else None, section)


if __name__ == "__main__":  # pragma: no cover
    demo = run_ball_demo()
    print(ball_report(demo.runs))
    print(f"wrote {demo.figure}" + (f" and {demo.report}" if demo.report else ""))
