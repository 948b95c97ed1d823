"""Markdown of the robustness numbers (:mod:`maglev_sym.analysis.margins`): the section of
docs/CONTROLLERS.md on the comparison's rows and docs/MARGINS.md on every registered
controller and plant.  Every number comes from the runs and linearisations passed in;
the sentences that state a conclusion are computed from them.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis import margins as M
from ..analysis.tracking import HORIZON, TAIL
from ..plants import get_plant

__all__ = ["COMMAND", "definitions", "loop_table", "summary_cells", "compare_section",
           "document", "delay_cell"]

#: the command that writes docs/MARGINS.md (named in it)
COMMAND = "maglev-sym margins"
#: one sample of delay plus the hold's half sample, s: the first-order delay equivalent
_EQUIVALENT = 1.5 * M.DELAY_SETTING["sample_period"]


def _gain(v: float, low: bool) -> str:
    if v == 0.0 and low:
        return "none (down to 0)"
    if math.isinf(v):
        return "inf"
    return f"x{v:.4g} ({20 * math.log10(v):+.3g} dB)"


def _w(w: float) -> str:
    return "0" if w == 0.0 else ("w -> inf" if math.isinf(w) else f"{w:.3g}")


def _poles(ps) -> str:
    """The closed-loop poles, a repeated pole once with its multiplicity (the poles are
    computed at 50 digits: a repeated one splits by ~1e-12, grouped at 1e-6)."""
    groups: list = []
    for p in ps:
        if abs(p.imag) <= 1e-9 * max(1.0, abs(p)):
            p = complex(p.real, 0.0)
        elif p.imag < 0:
            continue  # shown with its conjugate
        for g in groups:
            if abs(g[0] - p) <= 1e-6 * max(1.0, abs(p)):
                g[1] += 1
                break
        else:
            groups.append([p, 1])
    return ", ".join((f"{p.real:.4g}±{p.imag:.4g}j" if p.imag else f"{p.real:.4g}")
                     + (f" (x{n})" if n > 1 else "") for p, n in groups)


def definitions(units: str = "V/rad") -> str:
    """The paragraph that defines the numbers (shared by both documents)."""
    return (
        "Each loop is the closed loop of the controller's own symbolic law on the plant "
        "(`maglev_sym/analysis/loop.py`: SymPy Jacobians at 50 digits, no finite "
        "differences), linearised at rest at the operating point y (reference held at y, "
        "the equilibrium current, the controller state that holds it, the exact model, "
        "the full state measured) and **cut at the plant input u**: L(s) is the return "
        "ratio (inject w at u, L = -u_c/w), so the closed loop is 1 + L and a law u = -K dx "
        "has L = K (sI - A)^-1 B. Saturations and the integral laws' anti-windup are "
        "linearised in the branch active at the point (unsaturated, integrating). *GM*: "
        "the factors on L at which the closed loop loses stability, below and above 1 (from "
        "the crossings of the negative real axis, each interval between them classified "
        "by the closed-loop eigenvalues). *PM*: the smallest rotation of L(jw_c) that "
        "reaches -1 at a gain crossover abs(L) = 1. *DM*: the smallest delay that "
        "destabilises, min over the crossovers of ((arg L + 180 deg) mod 360 deg) / w_c "
        "(PM / w_c where the crossover's phase is negative). *Ms*: max abs(1 / (1 + L(jw))). "
        f"*Noise to u*: the peak of abs(u / n) [{units}], n a noise added to the measured "
        "flat output x1, and its high-frequency limit du/dx1: every law feeds x1 through "
        "(du/dx1 is not 0), so the H2 norm of u / n is infinite (white noise on x1 reaches "
        "u unfiltered); the peak is reported. A log grid of "
        f"{M.PER_DECADE} points per decade over 1e-3 to 1e3 times the poles' magnitudes, "
        "with w = 0; crossovers refined by bisection, peaks by golden section. Checked in "
        "`tests/test_margins.py` against the closed form of the feedback-linearising loop, "
        "1 + L = (s + omega)^3 / det(sI - A), Kalman's guarantees of the LQR loops "
        "(abs(1 + L) >= 1: Ms = 1, PM >= 60 deg, GM down <= 1/2) and python-control's "
        "`stability_margins`.\n")


_HEAD = ["| {first} | y | closed-loop poles | GM down | GM up | PM [deg] | DM [ms] (w_c "
         "[rad/s]) | Ms (at w [rad/s]) | noise to u: peak (at w) | du/dx1 |",
         "|---|---|---|---|---|---|---|---|---|---|"]


def loop_table(entries: dict, first: str = "controller") -> list[str]:
    """One line per (label, operating point): ``entries`` maps a label to its
    :class:`~maglev_sym.analysis.margins.Entry` list."""
    L = [h.format(first=first) for h in _HEAD]
    for label, es in entries.items():
        for e in es:
            m = e.margins
            if m is None:
                L.append(f"| {label} | {e.point.y:g} | -- | {e.reason} |||||||")
                continue
            L.append(f"| {label} | {e.point.y:g} | {_poles(m.poles)} | {_gain(m.gain_down, True)}"
                     f" | {_gain(m.gain_up, False)} | {m.phase:.3g} | "
                     + ("inf" if math.isinf(m.delay) else f"{m.delay * 1e3:.3g} ({_w(m.crossover)})")
                     + f" | {m.ms:.4g} ({_w(m.ms_w)}) | {m.noise_peak:.4g} ({_w(m.noise_w)}) | "
                     f"{m.noise_hf:.4g} |")
    L.append("")
    return L


def delay_cell(run: dict) -> str:
    """A run's tail RMS, or its stop."""
    if run["tail_rms"] is None:
        return f"{run['status']} @ {run['t_stop']:.3g} s"
    return f"{run['tail_rms']:.2e}"


def _ratio(runs: dict) -> str:
    a, b = runs[0]["tail_rms"], runs[1]["tail_rms"]
    return "--" if a is None or b is None or a == 0 else f"x{b / a:.3g}"


def summary_cells(entries: list, runs: dict) -> tuple[str, str]:
    """The comparison table's two cells: "PM / Ms" at the first (centre) point, and the
    tail RMS without and with one sample of delay."""
    m = entries[0].margins
    pm = "--" if m is None else f"{m.phase:.3g} deg / {m.ms:.3g}"
    return pm, f"{delay_cell(runs[0])} -> {delay_cell(runs[1])}"


def _det_text(centre: dict) -> str:
    e = next((e for e in centre.values() if e.loop is not None), None)
    if e is None:
        return "--"
    return f"det(-A) = {np.linalg.det(-e.loop.A):.4g} at this point"


def _findings(entries: dict, at: str) -> list[str]:
    """Computed conclusions on the centre points of ``entries`` (label -> Entry list)."""
    centre = {k: v[0] for k, v in entries.items() if v[0].margins is not None}
    out = []
    fragile = {k: e.margins for k, e in centre.items()
               if e.margins.gain_up < 1.1 or e.margins.gain_down > 0.9}
    if fragile:
        out.append("* Within 10 % of losing stability under a change of the loop gain at "
                   f"{at}: " + "; ".join(
                       f"{k} (GM {_gain(m.gain_down, True)} .. {_gain(m.gain_up, False)}, "
                       f"Ms {m.ms:.3g})"
                       for k, m in fragile.items())
                   + ". A law that cancels the plant's dynamics with a static closed loop "
                   "(s + omega)^3 has 1 + L(s) = (s + omega)^3 / det(sI - A) (the closed form "
                   "tests/test_margins.py checks), so S(0) = det(-A) / omega^3 ("
                   + _det_text(centre) + "): a design slower than the plant's own poles "
                   "leaves 1 + L small at low frequency, a large Ms and a loop that a small "
                   "error in the input gain destabilises.")
    flat = {k: m.margins for k, m in centre.items() if m.margins.ms <= 1.0 + 1e-6}
    if flat:
        out.append(f"* abs(1 + L) >= 1 at every frequency (Ms = 1) at {at}: " + "; ".join(
            f"{k} (PM {m.phase:.3g} deg, GM down {_gain(m.gain_down, True)})"
            for k, m in flat.items())
                   + ". Kalman's inequality guarantees it for an LQR at its design point, "
                   "and with it PM >= 60 deg and GM down <= 1/2.")
    short = [f"{k} ({e.margins.delay * 1e3:.3g} ms)" for k, e in centre.items()
             if e.margins.delay < _EQUIVALENT]
    out.append(f"* Delay margin below {_EQUIVALENT * 1e3:g} ms (one 5 ms sample of delay "
               "plus the hold's half sample, the usual first-order equivalent) at "
               f"{at}: {', '.join(short) if short else 'none'}.")
    none = {k: v[0].reason for k, v in entries.items() if v[0].margins is None}
    if none:
        out.append("* No margins: " + "; ".join(f"{k} ({r})" for k, r in none.items())
                   + ". A switch or a square root at sigma = 0 has no linearisation (its gain "
                   "there is unbounded); the delay's effect on them is in the simulations.")
    return out + [""]


def _delay_lines(rows: list, runs: dict, full_state: dict | None, entries: dict,
                 first: str = "controller") -> list[str]:
    head = f"| {first} | " + ("full state, ZOH 5 ms | " if full_state else "") + \
        "firmware, no delay | firmware, 1 sample of delay | ratio | DM at the centre [ms] |"
    L = [head, "|---" * (head.count("|") - 1) + "|"]
    for label in rows:
        e = entries[label][0]
        dm = "--" if e.margins is None else f"{e.margins.delay * 1e3:.3g}"
        cells = [label] + ([delay_cell(full_state[label])] if full_state else [])
        cells += [delay_cell(runs[label][0]), delay_cell(runs[label][1]), _ratio(runs[label]),
                  dm]
        L.append("| " + " | ".join(cells) + " |")
    short = [k for k in rows if entries[k][0].margins is not None
             and entries[k][0].margins.delay < _EQUIVALENT]
    failed = [k for k in rows if runs[k][1]["tail_rms"] is None]
    L += ["", f"Delay margin at the centre below {_EQUIVALENT * 1e3:g} ms: "
          f"{', '.join(short) or 'none'}; stopped with one sample of delay: "
          f"{', '.join(failed) or 'none'}.", ""]
    return L


def _delay_text(unit: str) -> str:
    s = M.DELAY_SETTING
    return (f"Tail RMS error [{unit}] over the last {TAIL['sine']:g} s of "
            f"{HORIZON['sine']:g} s on the plant's default sine, from the equilibrium at its "
            f"start, zero-order hold {s['sample_period'] * 1e3:g} ms, abs(u) <= "
            f"{s['u_max']:g} V, the controller's exact model. *Firmware*: `simulate(..., "
            "backend=\"firmware\", sensor=SensorModel(delay=k))`, the generated firmware step "
            "reading only x1 and x3, the derived observer estimating the rate "
            "(docs/FIRMWARE_STEP.md); k = 0 and k = 1 sample of measurement delay.")


def compare_section(c) -> list[str]:
    """The section of docs/CONTROLLERS.md: the comparison's rows on the beam balance."""
    labels = [r.label for r in c.rows]
    full = {r.label: c.robust[r.label][("none", 0.0, M.DELAY_SETTING["sample_period"])]
            for r in c.rows}
    return (["## Robustness as numbers: margins and one sample of delay\n",
             "Each row's loop (its gains as in the table above) at the equilibria 0.4 rad "
             "(the sine's centre) and 0.3, 0.5 rad (its extremes). " + definitions(),
             "Every registered controller on every registered plant: docs/MARGINS.md "
             f"(`{COMMAND}`).\n"]
            + loop_table(c.margins, "row") + _findings(c.margins, "0.4 rad")
            + ["### One sample of delay\n", _delay_text("rad") + " *Full state*: the "
               "comparison's zero-order-hold run of the same setting (every state measured, "
               "no observer).\n"]
            + _delay_lines(labels, c.delay, full, c.margins, "row"))


def document(study) -> str:
    """The Markdown of docs/MARGINS.md (a :class:`~maglev_sym.analysis.margins.Study`)."""
    el = study.elapsed
    L = ["# Margins of the linearised loops, and one sample of delay\n",
         f"Every number below is produced by `{COMMAND}` (module "
         "`maglev_sym/analysis/margins.py`, text `maglev_sym/reports/margins.py`), which "
         f"wrote this file in {el['total']:.0f} s on the project's shared 2-core machine "
         f"(1-min load average {el['load'][0]:.1f} before, {el['load'][1]:.1f} after; "
         f"linearisations {el['loops']:.0f} s, firmware runs {el['delay']:.0f} s). The "
         "comparison's rows on the beam, with its scaled rows, are in docs/CONTROLLERS.md, "
         "\"Robustness as numbers\".\n", "## The margins\n", definitions("V per unit of x1")]
    plants_ = list(dict.fromkeys(e.plant for e in study.entries))
    for pn in plants_:
        pl = get_plant(pn)
        by = {}
        for e in study.entries:
            if e.plant == pn:
                by.setdefault(e.controller, []).append(e)
        ys = ", ".join(f"{e.point.y:g}" for e in next(iter(by.values())))
        L += [f"### {pl.title}\n", f"Operating points y = {ys} {pl.state[0].unit} (the "
              "centre of the default sine and its extremes).\n"]
        L += loop_table(by) + _findings(by, f"y = {next(iter(by.values()))[0].point.y:g} "
                                            f"{pl.state[0].unit}")
    L += ["## One sample of delay\n", _delay_text("rad or m") + "\n"]
    for pn in plants_:
        by = {}
        for e in study.entries:
            if e.plant == pn:
                by.setdefault(e.controller, []).append(e)
        runs = {cn: study.delay[(pn, cn)] for cn in by}
        L += [f"### {get_plant(pn).title}\n"] + _delay_lines(list(by), runs, None, by)
    return "\n".join(L) + "\n"
