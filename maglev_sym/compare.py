"""Comparison of the paper's controllers with the matched-bandwidth baselines.

Runs every controller of :data:`ROWS` on the paper's sine reference from the
equilibrium current (x0 = (0.4, 0, 5.4655)), 2 periods (16 s), dt = 1 ms, and writes
``docs/CONTROLLERS.md`` (the tables, with the command) and ``figures/compare_*.png``.

Metrics (a run that stops early gets no metrics, only its stop reason and time):

* tail RMS error: sqrt(mean((x1 - x1*)^2)) over the logged steps of the last period,
  t in [8, 16] s;
* peak |u|: the maximum over the logged inputs (one per step, at the step start);
* energy: the integral of u^2 as the simulator accumulates it, ``res.metrics["energy"]``,
  i.e. per RK4 step dt (u1^2 + 2 u2^2 + 2 u3^2 + u4^2) / 6 over the four stage inputs.

Robustness: the controller's model wrong by +-5 % on one of Ce, m, R, L
(``controller_params=PlantParams().perturbed(name=+-0.05)``), and on all four at once
in :data:`N_RANDOM` seeded random combinations (each relative error uniform in
[-5 %, 5 %]), in continuous time and under a zero-order hold Ts = 1, 2, 5 ms, always
with |u| <= 30 V; the target is a tail RMS error under 1e-3 rad.

Run with ``python -m maglev_sym.compare`` (options: ``--docs``, ``--figures``,
``--random N``).
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic_io import atomic_savefig, atomic_write_text, check_output_path
from .parameters import PlantParams
from .plots import new_figure
from .simulation import simulate

__all__ = ["ROWS", "Row", "run_row", "robustness", "random_errors", "random_robustness",
           "main", "TARGET", "X0", "PERTURBATIONS", "SAMPLE_PERIODS", "N_RANDOM"]

X0 = (0.4, 0.0, 5.4655)
T_FINAL, DT, TAIL_START = 16.0, 1e-3, 8.0
TARGET = 1e-3
U_MAX = 30.0
PERTURBATIONS = [(name, sign * 0.05) for name in ("Ce", "m", "R", "L") for sign in (1, -1)]
SAMPLE_PERIODS = (None, 1e-3, 2e-3, 5e-3)
#: the random model errors: N_RANDOM combinations of (Ce, m, R, L), each U(-5 %, 5 %)
N_RANDOM, RANDOM_SEED, RANDOM_NAMES, RANDOM_SPAN = 200, 20261216, ("Ce", "m", "R", "L"), 0.05
COMMAND = "python -m maglev_sym.compare"
#: the status of a run whose beam went through the zero air gap (sin x1 <= 0)
CROSSED = "crossed sin x1 = 0"


@dataclass(frozen=True)
class Row:
    """One compared controller: label, registered name, extra ``simulate`` keywords."""

    label: str
    controller: str
    kwargs: tuple = ()
    note: str = ""

    def simulate(self, **kw):
        return simulate(self.controller, "sine", x0=X0, t_final=T_FINAL, dt=DT,
                        **dict(self.kwargs), **kw)


ROWS = (
    Row("nested (paper, omega = 1)", "nested", (), "(16), triple pole at -1"),
    Row("nested, omega = 2", "nested", (("omega", 2.0),), "(16) time-scaled, triple pole at -2"),
    Row("sliding (paper)", "sliding", (), "(33), W = 20, surface poles -1.61, -22.4"),
    Row("linearizing", "linearizing", (), "k = (1, 3, 3): (s + 1)^3"),
    Row("lqr", "lqr", (), "Q = diag(606.68, 0, 0), R = 1: poles -1 +- 4.71j, -16.66"),
    Row("sliding_bl", "sliding_bl", (), "W = phi = 1.5, lambda = (1, 2): (s + 1)^3 in the layer"),
)


def tail_rms(res) -> float:
    """RMS of x1 - x1* over the last period (t >= 8 s); nan unless the run completed."""
    if not res.completed:
        return math.nan
    tail = res.t >= TAIL_START - 1e-12
    return float(np.sqrt(np.mean((res.x[tail, 0] - res.x1_ref[tail]) ** 2)))


def first_gap_crossing(x1) -> int | None:
    """Index of the first logged angle with sin x1 <= 0 (the beam went through the zero
    air gap, at x1 = 0 or, swinging over, at x1 = pi), or None."""
    off = np.flatnonzero(np.sin(np.asarray(x1, dtype=float)) <= 0.0)
    return int(off[0]) if off.size else None


def run_row(row: Row, **kw) -> dict:
    """Metrics of one run: status, t_stop, tail RMS, peak |u|, energy (None if it stopped)."""
    res = row.simulate(**kw)
    # a run whose beam angle leaves (0, pi) went through the zero air gap:
    # the fixed-step simulator can step over that singularity (issue 13, item 6), so such a
    # "completed" run is reported as a failure, without metrics
    k = first_gap_crossing(res.x[:, 0])
    crossed = k is not None
    ok = res.completed and not crossed
    return {"result": res, "status": res.status if not crossed else CROSSED,
            "t_stop": res.t_stop if not crossed else float(res.t[k]),
            "tail_rms": tail_rms(res) if ok else None,
            "peak_u": res.metrics["max_abs_u"] if ok else None,
            "energy": res.metrics["energy"] if ok else None}


def _summary(r: dict) -> dict:
    """A run's metrics without its logged trajectory (kept only for the figures)."""
    return {k: v for k, v in r.items() if k != "result"}


def robustness(row: Row) -> dict:
    """Tail RMS of every (perturbation, Ts) case, with |u| <= 30 V."""
    out = {}
    for ts in SAMPLE_PERIODS:
        for name, rel in [("none", 0.0)] + PERTURBATIONS:
            cp = PlantParams().perturbed(**({} if name == "none" else {name: rel}))
            r = run_row(row, controller_params=cp, sample_period=ts, u_max=U_MAX)
            out[(name, rel, ts)] = _summary(r)
    return out


def random_errors(n: int = N_RANDOM, seed: int = RANDOM_SEED) -> np.ndarray:
    """(n, 4) relative model errors of (Ce, m, R, L), each uniform in [-5 %, 5 %] (seeded).

    Raises
    ------
    ValueError
        If ``n`` is negative.
    """
    if not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"the number of random combinations must be an integer >= 0, got {n!r}")
    return np.random.default_rng(seed).uniform(-RANDOM_SPAN, RANDOM_SPAN, (int(n), 4))


def random_robustness(row: Row, errors: np.ndarray) -> dict:
    """``{Ts: [metrics of each combination]}``: all four model errors at once, |u| <= 30 V."""
    out = {}
    for ts in SAMPLE_PERIODS:
        out[ts] = [_summary(run_row(row, controller_params=PlantParams().perturbed(
            **dict(zip(RANDOM_NAMES, map(float, e)))), sample_period=ts, u_max=U_MAX))
            for e in errors]
    return out


# ---------------------------------------------------------------- formatting
def _fmt(v, spec=".3g"):
    return "--" if v is None else format(v, spec)


def _case(r) -> str:
    """Tail RMS, or the stop reason and time of a run that did not complete."""
    if r["tail_rms"] is None:
        if r["status"] == CROSSED:
            return f"sin x1 <= 0 @ {r['t_stop']:.3g} s"
        return f"stop {r['status']} @ {r['t_stop']:.3g} s"
    flag = "" if r["tail_rms"] < TARGET else " ✗"
    return f"{r['tail_rms']:.2e}{flag}"


def _worst(cases: list) -> tuple[str, str]:
    """The worst tail RMS of a set of runs and its ratio to the target."""
    stopped = [c for c in cases if c["tail_rms"] is None]
    if stopped:
        return f"{len(stopped)} failed", "fails"
    w = max(c["tail_rms"] for c in cases)
    return f"{w:.2e}", ("meets" if w < TARGET else f"misses x{w / TARGET:.3g}")


def _ts_label(ts):
    return "continuous" if ts is None else f"ZOH {ts * 1e3:g} ms"


# ---------------------------------------------------------------- figures
def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    return atomic_savefig(fig, path, dpi=110)


def _worst_bars(ax, worst_of, colors, title, medians=False):
    """Grouped log bars: per controller and Ts the worst tail RMS (1 and hatched: a failure);
    ``medians``: a black dot at the median tail RMS of the completed runs."""
    width = 0.8 / len(SAMPLE_PERIODS)
    x = np.arange(len(ROWS))
    for j, ts in enumerate(SAMPLE_PERIODS):
        cases = [worst_of(row, ts) for row in ROWS]
        stopped = [any(c["tail_rms"] is None for c in cs) for cs in cases]
        worst = [1.0 if s else max(c["tail_rms"] for c in cs) for cs, s in zip(cases, stopped)]
        bars = ax.bar(x + (j - 1.5) * width, worst, width, label=_ts_label(ts),
                      color=colors[j], log=True)
        for b, s in zip(bars, stopped):
            if s:
                b.set_hatch("xx")
                b.set_edgecolor("k")
        if medians:
            med = [np.median([c["tail_rms"] for c in cs if c["tail_rms"] is not None] or [np.nan])
                   for cs in cases]
            ax.plot(x + (j - 1.5) * width, med, "o", color="k", ms=4,
                    label="median (completed runs)" if j == 0 else None)
    ax.axhline(TARGET, color="k", ls=":", lw=1, label="target 1e-3 rad")
    ax.set_xticks(x)
    ax.set_xticklabels([r.label for r in ROWS], fontsize=8, rotation=10)
    ax.set_ylabel("worst tail RMS error [rad]")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def _figures(nominal: dict, robust: dict, rand: dict, fig_dir: Path) -> list[Path]:
    import matplotlib

    paths = []
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = {row.label: (colors[i % len(colors)], "-" if i % 2 == 0 else "--")
              for i, row in enumerate(ROWS)}

    fig, axes = new_figure(2, 1, figsize=(9, 7), sharex=True)
    for row in ROWS:
        res = nominal[row.label]["result"]
        c, ls = styles[row.label]
        e = res.x[:, 0] - res.x1_ref
        axes[0].plot(res.t, e, color=c, ls=ls, lw=1.2, label=row.label)
        axes[1].semilogy(res.t, np.maximum(np.abs(e), 1e-12), color=c, ls=ls, lw=1.0)
    axes[0].set_ylabel("x1 - x1* [rad]")
    axes[0].legend(fontsize=8, ncol=2, loc="upper right")
    axes[0].set_title("Tracking error, sine reference from the equilibrium current "
                      "(exact model, continuous time)")
    axes[1].axhline(TARGET, color="k", lw=0.8, ls=":")
    axes[1].set_ylabel("|x1 - x1*| [rad]")
    axes[1].set_xlabel("t [s]")
    axes[1].set_ylim(1e-10, 1)
    paths.append(_save(fig, fig_dir / "compare_tracking.png"))

    fig, axes = new_figure(2, 1, figsize=(9, 7))
    for row in ROWS:
        res = nominal[row.label]["result"]
        c, ls = styles[row.label]
        axes[0].plot(res.t, res.u, color=c, ls=ls, lw=1.0, label=row.label)
        early = res.t <= 0.5
        axes[1].plot(res.t[early], res.u[early], color=c, ls=ls, lw=1.0)
    axes[0].set_ylabel("u [V]")
    axes[0].legend(fontsize=8, ncol=2, loc="upper right")
    axes[0].set_title("Input voltage (exact model, continuous time, no limit)")
    axes[1].set_ylabel("u [V], first 0.5 s")
    axes[1].set_xlabel("t [s]")
    paths.append(_save(fig, fig_dir / "compare_input.png"))

    n_rand = len(next(iter(rand.values()))[SAMPLE_PERIODS[0]]) if rand else 0
    fig, axes = new_figure(2 if n_rand else 1, 1, figsize=(10, 9 if n_rand else 5),
                           squeeze=False)
    _worst_bars(axes[0, 0], lambda row, ts: [v for (n, r, t), v in robust[row.label].items()
                                             if t == ts], colors,
                "Worst tail RMS over the model errors +-5 % on Ce, m, R, L (one at a time),"
                " |u| <= 30 V\n(hatched at 1: some run stopped or crossed sin x1 = 0)")
    if n_rand:
        _worst_bars(axes[1, 0], lambda row, ts: rand[row.label][ts], colors,
                    f"Worst tail RMS over {n_rand} random combinations (all four errors in "
                    "+-5 %), |u| <= 30 V\n(hatched at 1: some run stopped or crossed sin x1 = 0)",
                    medians=True)
    paths.append(_save(fig, fig_dir / "compare_robustness.png"))
    return paths


# ---------------------------------------------------------------- the document
def _bandwidth_facts() -> dict:
    from .controllers import lqr

    poles = np.sort_complex(lqr.closed_loop_poles(lqr.GAINS.defaults))
    A, _ = lqr.jacobian()
    return {"lqr_poles": ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" if abs(p.imag) > 1e-9
                                   else f"{p.real:.4g}" for p in poles),
            "open_poles": ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" if abs(p.imag) > 1e-9
                                    else f"{p.real:.4g}"
                                    for p in np.sort_complex(np.linalg.eigvals(A))),
            "q1": lqr.Q1_MATCHED, "K": tuple(lqr.GAINS.defaults)}


def _document(nominal, robust, rand, errors, elapsed) -> str:
    bw = _bandwidth_facts()
    L = []
    L.append("# Controllers compared: the paper's and fair baselines at matched bandwidth\n")
    L.append(f"Every number below is produced by `{COMMAND}` (module `maglev_sym/compare.py`), "
             "which wrote this file and `figures/compare_*.png` (run time "
             f"{elapsed['total']:.0f} s on the project's shared 2-core machine, of which "
             f"{elapsed['random']:.0f} s for the random combinations). "
             "Setting: the paper's sine reference 0.4 + 0.1 sin(pi t / 4), start at the "
             "equilibrium current x0 = (0.4, 0, 5.4655), 2 periods (16 s), RK4 with "
             "dt = 1 ms, generated C simulator.\n")
    L.append("## The controllers\n")
    L.append("| controller | law | gains (defaults) |\n|---|---|---|")
    L.append("| `nested` | (8), (10), (13), (16): nested saturations on the flat error chain "
             "| K = 1, alpha = 3, beta = 1.5, omega = 1 (and omega = 2) |")
    L.append("| `sliding` | (33): v = y*''' - lambda2 e3 - lambda1 e2 - W sign(sigma) "
             "| W = 20, lambda1 = 36, lambda2 = 24 |")
    L.append("| `linearizing` | v = y*''' - k1 e1 - k2 e2 - k3 e3, u = (v - h)/p, no saturation "
             "| k = (1, 3, 3) |")
    L.append("| `lqr` | u = u*(t) - K (x - x*(t)), x* = F^-1(y*, y*', y*''), "
             "u* = (y*''' - h(x*))/p(x*) "
             f"| K = ({bw['K'][0]:.6g}, {bw['K'][1]:.6g}, {bw['K'][2]:.6g}) |")
    L.append("| `sliding_bl` | v = y*''' - lambda2 e3 - lambda1 e2 - W sat(sigma/phi) "
             "| W = 1.5, phi = 1.5, lambda1 = 1, lambda2 = 2 |\n")
    L.append("**Super-twisting is not included**: it needs an integral state "
             "(z' = -k2 sign(sigma)) and the generated simulator has no controller states. "
             "`sliding_bl` is the stateless chattering-free alternative: a boundary layer "
             "of half width phi around sigma = 0.\n")
    L.append("## Matched bandwidth: the rule\n")
    L.append("The nested controller (16), unsaturated, with q = T diag(1, 1/omega, "
             "1/omega^2) e, is v = omega^3 (-q1 - q2 - q3) = -omega^3 e1 - 3 omega^2 e2 - "
             "3 omega e3, so the error chain e''' = v has the characteristic polynomial "
             "s^3 + 3 omega s^2 + 3 omega^2 s + omega^3 = **(s + omega)^3**: a triple pole "
             "at -omega (-1 rad/s for the paper's controller; the 'something' is 1).\n")
    L.append("Rule: each baseline's linearised closed loop has the same dominant pole "
             "magnitude (here equal to its decay rate) omega = 1 rad/s.\n")
    L.append("* `linearizing`: k = (omega^3, 3 omega^2, 3 omega) gives exactly (s + omega)^3. "
             "With the exact model it is the nested controller without its saturations; "
             "the two runs below coincide because the saturations never engage on this "
             "reference from this start.")
    L.append("* `sliding_bl`: inside the layer the closed loop is (s + W/phi)(s^2 + lambda2 s + "
             "lambda1); lambda = (omega^2, 2 omega) and W/phi = omega give (s + omega)^3. With "
             "these lambdas sigma = omega^2 q1, so phi = beta omega^2 = 1.5 puts the layer edge "
             "where the nested inner saturation |q1| = beta engages; W = omega phi = 1.5 "
             "rad/s^3 is the reaching rate outside it.")
    L.append(f"* `lqr`: the Jacobian of (1) at rest at 0.4 rad has the poles {bw['open_poles']} "
             "(the beam oscillates about the magnetic equilibrium). Every LQR closed loop has "
             "poles of magnitude > 4.5 rad/s (tested for Q = diag(q, 0, 0) and q I, "
             "q = 1e-6 .. 1e8), so the magnitude 1 cannot be matched; we match the "
             "decay rate of the slowest pole instead: Q = diag(q1, 0, 0), R = 1 with "
             f"q1 = {bw['q1']:.8g} (by Brent's method, `lqr.matched_weight`) gives the poles "
             f"{bw['lqr_poles']}.")
    L.append("* The paper's `sliding` is not matched (its surface poles are -1.61 and -22.4 "
             "and its reaching law is discontinuous); it is compared as published.\n")
    L.append("The laws are generic (flat map, h, p and the flat inverse of any declared "
             "plant), so the baselines are generated for the levitated ball too, with "
             "defaults at its bandwidth omega = 20 rad/s (`plants/levitated_ball.py`, "
             "`gain_defaults`): linearizing (8000, 1200, 60) = (s + 20)^3, sliding_bl "
             "(8, 0.4, 400, 40). No LQR with Q = diag(q1, 0, 0) decays as slowly as 20 rad/s "
             "there: at the 6 mm gap the Jacobian's poles are +-57.18 and -R/L = -26.67, and "
             "the cheapest LQR keeps -26.67 (mirroring +57.18); the ball's LQR defaults "
             "(q1 = 1 /m^2, R = 1: poles -57.19, -57.17, -26.67) are that limit, 1.33 times "
             "the matched rate (`tests/test_baselines.py`).\n")
    L.append("Checked symbolically in `tests/test_baselines.py` (characteristic polynomials "
             "of the linearised laws, derived from the controller modules' `law`), and "
             "numerically for the LQR (Riccati gains recomputed from a hand-written "
             "Jacobian).\n")
    L.append("## Nominal run (exact model, continuous time, no voltage limit)\n")
    L.append("Quadrature of the energy: the simulator's RK4-weighted stage average, "
             "per step dt (u1^2 + 2 u2^2 + 2 u3^2 + u4^2)/6 (`res.metrics[\"energy\"]`). "
             "Peak |u| over the logged inputs (one per step). Tail: t in [8, 16] s.\n")
    L.append("| controller | status | tail RMS error [rad] | peak abs(u) [V] | "
             "integral u^2 dt [V^2 s] |\n|---|---|---|---|---|")
    for row in ROWS:
        r = nominal[row.label]
        L.append(f"| {row.label} | {r['status']} | {_fmt(r['tail_rms'], '.3e')} | "
                 f"{_fmt(r['peak_u'], '.4g')} | {_fmt(r['energy'], '.5g')} |")
    L.append("")
    sl = nominal["sliding (paper)"]["result"]
    jumps = int(np.sum(np.abs(np.diff(sl.u)) > 1.0))
    L.append(f"The paper's sliding mode switches: its logged input jumps by more than 1 V in "
             f"{jumps} of the {len(sl.u) - 1} steps (the sign(sigma) term, 2 W / p ~ 5-10 V; "
             "figures/compare_input.png); its peak |u| and energy include these jumps. The "
             "boundary-layer and the other baselines have continuous inputs.\n")
    L.append("![tracking](../figures/compare_tracking.png)\n")
    L.append("![input](../figures/compare_input.png)\n")
    L.append("## Robustness: model errors, sampled data, |u| <= 30 V\n")
    L.append("Tail RMS error [rad] with the controller's model wrong by the given relative "
             "error on one parameter (the plant keeps the paper's values), and |u| <= 30 V. "
             f"Target: < {TARGET:g} rad; ✗ marks a miss.\n")
    for ts in SAMPLE_PERIODS:
        L.append(f"### {_ts_label(ts)}\n")
        heads = ["exact"] + [f"{n} {r * 100:+.0f}%" for n, r in PERTURBATIONS]
        L.append("| controller | " + " | ".join(heads) + " | worst | vs 1e-3 |")
        L.append("|---" * (len(heads) + 3) + "|")
        for row in ROWS:
            rb = robust[row.label]
            cells = [_case(rb[("none", 0.0, ts)])] + [_case(rb[(n, r, ts)])
                                                      for n, r in PERTURBATIONS]
            worst, verdict = _worst([rb[(n, r, ts)] for n, r in PERTURBATIONS]
                                    + [rb[("none", 0.0, ts)]])
            L.append(f"| {row.label} | " + " | ".join(cells) + f" | {worst} | {verdict} |")
        L.append("")
    L.append("### Summary: worst case over the +-5 % set (and the exact model)\n")
    L.append("| controller | " + " | ".join(_ts_label(t) for t in SAMPLE_PERIODS)
             + " |\n|---" + "|---" * len(SAMPLE_PERIODS) + "|")
    for row in ROWS:
        cells = []
        for ts in SAMPLE_PERIODS:
            cases = [v for (n, r, t), v in robust[row.label].items() if t == ts]
            w, verdict = _worst(cases)
            cells.append(f"{w} ({verdict})")
        L.append(f"| {row.label} | " + " | ".join(cells) + " |")
    L.append("")
    L += _random_section(rand, errors)
    L.append("![robustness](../figures/compare_robustness.png)\n")
    L += _why(robust)
    return "\n".join(L) + "\n"


def _random_section(rand, errors) -> list[str]:
    """The table of the random combinations: worst, median, how many meet the target."""
    if not len(errors):
        return []
    n = len(errors)
    L = [f"### {n} random combinations: all four model errors at once\n",
         f"Each combination draws the relative errors of Ce, m, R and L independently and "
         f"uniformly in [-5 %, +5 %] (seed {RANDOM_SEED}, `compare.random_errors`); |u| <= 30 V. "
         "Each cell: worst tail RMS [rad] over the combinations that completed, the median, "
         f"how many of the {n} meet the target, and how many stopped or crossed sin x1 = 0.\n",
         "| controller | " + " | ".join(_ts_label(t) for t in SAMPLE_PERIODS)
         + " |\n|---" + "|---" * len(SAMPLE_PERIODS) + "|"]
    for row in ROWS:
        cells = []
        for ts in SAMPLE_PERIODS:
            cases = rand[row.label][ts]
            tails = np.array([c["tail_rms"] for c in cases if c["tail_rms"] is not None])
            failed = n - len(tails)
            meets = int(np.sum(tails < TARGET))
            worst = f"{tails.max():.2e}" if len(tails) else "--"
            med = f"{np.median(tails):.2e}" if len(tails) else "--"
            verdict = "" if not len(tails) else (
                "" if failed == 0 and tails.max() < TARGET else
                f", worst x{tails.max() / TARGET:.3g} the target")
            cells.append(f"{worst} (median {med}; {meets}/{n} meet, {failed} failed{verdict})")
        L.append(f"| {row.label} | " + " | ".join(cells) + " |")
    L.append("")
    return L


def _why(robust) -> list[str]:
    """Why the controllers miss: the bias of the flat coordinate F3 (numbers from the run)."""
    pp = PlantParams()
    delta = 0.05 * pp.alpha2 * math.cos(0.4)
    cont = {row.label: robust[row.label] for row in ROWS}

    def meas(label, name, rel):
        r = cont[label][(name, rel, None)]
        return "failed" if r["tail_rms"] is None else f"{r['tail_rms']:.3g}"

    L = ["## Why they miss\n"]
    L.append("None of these controllers has integral action, and all of them compute the flat "
             "coordinate F3 = alpha1 x3^2 / sin^2 x1 - alpha2 cos x1 from the model: an error "
             "eps in m (in alpha2) or in Ce (in alpha1; at the equilibrium the two terms are "
             "equal) biases the measured e3 by about delta = eps alpha2 cos x1 = "
             f"{delta:.3g} rad/s^2 at 0.4 rad and eps = 5 %.\n")
    L.append(f"* `sliding` (paper): sigma = e3 + 24 e2 + 36 e1 is driven to 0 with the biased "
             f"e3, so e1 settles at delta / lambda1 = {delta / 36:.3g} rad: measured "
             f"{meas('sliding (paper)', 'm', 0.05)} (m +5 %), "
             f"{meas('sliding (paper)', 'Ce', 0.05)} (Ce +5 %): it misses the target by this "
             "bias alone (its discontinuous W = 20 rejects the jerk-channel mismatch, so R "
             "and L errors stay under 1e-3 in continuous time).")
    L.append(f"* The (s + omega)^3 loops (`nested`, `linearizing`, `sliding_bl`): the bias enters "
             f"through k3 e3, giving e1 of order k3 delta / k1 = 3 delta / omega^2 = "
             f"{3 * delta:.3g} rad at omega = 1 (measured, `linearizing`: m -5 % "
             f"{meas('linearizing', 'm', -0.05)}, m +5 % {meas('linearizing', 'm', 0.05)}; "
             "'failed': the beam crossed sin x1 = 0; far outside the linear range, hence the "
             f"asymmetry) and {3 * delta / 4:.3g} rad at omega = 2 (measured "
             f"{meas('nested, omega = 2', 'm', -0.05)} / {meas('nested, omega = 2', 'm', 0.05)}). "
             "The jerk-channel mismatch adds to it with unit DC gain over k1 = omega^3; with "
             "R -5 % these loops swing the beam through x1 = 0 (the zero air gap).")
    from .controllers import lqr

    lq = "lqr"
    L.append("* `lqr`: x*(t) and u*(t) are computed with the wrong model, so the loop regulates "
             "about a shifted operating point; the angle feedback is weak (k_x1 = "
             f"{lqr.GAINS.defaults[0]:.3g} V/rad: the optimal gain leaves the angular stiffness "
             "to the magnet) and there is no integral of e1, so the offset stays (continuous "
             f"time: Ce +5 % {meas(lq, 'Ce', 0.05)}, m +5 % {meas(lq, 'm', 0.05)}, R -5 % "
             f"{meas(lq, 'R', -0.05)}, L +5 % {meas(lq, 'L', 0.05)} rad); the voltage limit "
             "and the zero-order hold up to 5 ms hardly change it (tables above).")
    L.append("* Sampling: a zero-order hold of 1 ms already makes the omega = 1 loops miss with "
             "the exact model; the higher-gain `lqr` and `sliding` degrade least.\n")
    L.append("What would meet the target: integral action on e1 (issue 13, `nested_integral`), "
             "or an estimate of the F3 bias / jerk disturbance (an extended-state observer); "
             "both need controller states, which the simulator does not have yet.\n")
    return L


def main(argv=None) -> int:
    """Run the comparison; write the document and the figures."""
    ap = argparse.ArgumentParser(prog="python -m maglev_sym.compare", description=__doc__.split(
        "\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--docs", default="docs/CONTROLLERS.md", help="output document")
    ap.add_argument("--figures", default="figures", help="output directory of the figures")
    ap.add_argument("--random", type=int, default=N_RANDOM,
                    help="number of random model-error combinations (0: none)")
    args = ap.parse_args(argv)
    if args.random < 0:
        ap.error(f"--random must be >= 0, got {args.random}")
    docs = check_output_path(args.docs, what="--docs", suffixes=(".md",), create_parent=True)
    fig_dir = Path(args.figures)
    fig_dir.mkdir(parents=True, exist_ok=True)
    for name in ("tracking", "input", "robustness"):
        check_output_path(fig_dir / f"compare_{name}.png", what="--figures")
    t0 = time.perf_counter()
    nominal = {row.label: run_row(row) for row in ROWS}
    robust = {row.label: robustness(row) for row in ROWS}
    t1 = time.perf_counter()
    errors = random_errors(args.random)
    rand = {row.label: random_robustness(row, errors) for row in ROWS}
    t2 = time.perf_counter()
    figs = _figures(nominal, robust, rand, fig_dir)
    elapsed = {"one_at_a_time": t1 - t0, "random": t2 - t1,
               "total": time.perf_counter() - t0}
    atomic_write_text(docs, _document(nominal, robust, rand, errors, elapsed))
    print(f"wrote {docs} and {', '.join(map(str, figs))} (nominal and one at a time "
          f"{elapsed['one_at_a_time']:.1f} s, {len(errors)} random combinations "
          f"{elapsed['random']:.1f} s, total {elapsed['total']:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
