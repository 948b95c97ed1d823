"""Why each surviving mutant of ``make mutation`` survives (ident -> reason).

Filled in by hand after a run: a survivor is either equivalent (no observable behaviour
changes, with the argument) or a test hole (then a test is added, the survivors are
re-run with ``--rerun-survivors`` and the entry is removed).  Entries of mutants that
did not survive are not shown.
"""

from __future__ import annotations

WHY: dict[str, str] = {
    "maglev_sym/controllers/base.py:sat line 28: sp.Max(...): first two arguments swapped":
        "equivalent: max(s, -level) = max(-level, s), and SymPy orders the arguments of "
        "Max canonically, so the derivation and the regenerated C are byte-identical "
        "(checked).",
    "maglev_sym/symbolic/flatness.py:derive line 144: -1 -> drop the minus":
        "equivalent for both registered plants: lower = {x1: F1} instead of {x1: F1, x2: "
        "F2}; it is substituted into the current branches, the gap and F_n at zero current, "
        "which depend on x1 and the current only (the force does not depend on the "
        "velocity), so the derivation and the regenerated C are unchanged (checked: "
        "byte-identical).  It would matter for a plant whose F_n depends on x2 .. x_{n-1}.",
    "generated/maglev_sim.c:maglev_simulate line 2915: plant_sim and plant_ctrl swapped in "
    "a call":
        "equivalent: maglev_sim_same(a, b, n) is symmetric in a and b (every value equal).",
    "generated/maglev_sim.c:maglev_sim_run_nested_bezier line 1271: comparison > -> >=":
        "equivalent: i_pos = x3 >= 0 instead of x3 > 0 differs only at x3 = 0 exactly, where "
        "p = 0 and the stage has already stopped the run with status 4 (zero current).",
    "generated/maglev_sim.c:maglev_sim_run_sliding_sine line 2372: comparison > -> >=":
        "equivalent: i_pos = x3 >= 0 instead of x3 > 0 differs only at x3 = 0 exactly, where "
        "p = 0 and the stage has already stopped the run with status 4 (zero current).",
}
