"""The checks the continuous-time loop makes at every stage.

One job: print the C helpers that make the checked stage wrapper's tests on the values of
a stage kernel (its outputs' finiteness, the blow-up bound, a voltage clipped at the gap,
the zero-current and singular crossings) in the checked loop's stop-reason order.  The
helpers that depend on the stage's output layout (``check``, ``gap_crossed``,
``stage_status``) exist once per layout: once for the static controllers, and once for
each layout of the controllers with internal states (their z' follow x'; named
``_z<number of states>``).
"""

from __future__ import annotations

from typing import NamedTuple

from ..c_printer import finite_expr
from .kernels import finite_by_construction

__all__ = ["StageLayout", "layout_of", "stage_layout", "is_stateful", "Checks", "render_checks"]


class StageLayout(NamedTuple):
    """Output layout of the fused stage kernels: ``n_all`` outputs (xdot, u, then the aux
    outputs), u at ``iu``, the gap at ``igap``, p at ``ip``."""

    n_all: int
    iu: int
    igap: int
    ip: int


def layout_of(s) -> StageLayout:
    """The output layout of one fused stage (ValueError unless its last output is u)."""
    if [n for n, _ in s.outputs][-1] != "u":
        raise ValueError(f"{s.name}: unexpected output layout")
    aux = {n: s.n_out + i for i, (n, _) in enumerate(s.aux)}
    return StageLayout(s.n_out + len(s.aux), s.n_out - 1, aux["gap"], aux["p"])


def is_stateful(s) -> bool:
    """True for the stage of a controller with internal states (its state is (x, z))."""
    return s.args[0] != "x"


def stage_layout(stage_specs) -> StageLayout:
    """The output layout shared by the fused stages of the static controllers (the loop
    relies on it); a controller with internal states has its own, shifted by its number
    of states (its z' come after x').

    Parameters
    ----------
    stage_specs : list of FunctionSpec
        The fused ``stage_<controller>`` specs, in registry order.

    Returns
    -------
    StageLayout
        The layout of the first static stage.

    Raises
    ------
    ValueError
        If a stage does not end its outputs with u or a static one has another layout.
    """
    base = [s for s in stage_specs if not is_stateful(s)]
    lay = layout_of(base[0])
    for s in stage_specs:
        own = layout_of(s)
        if not is_stateful(s) and own != lay:
            raise ValueError(f"{s.name}: unexpected output layout")
    return lay


class Checks(NamedTuple):
    """The printed checks: ``lines`` (C) and, for each controller, the C names of its
    ``(check, stage_status, gap_crossed)``."""

    lines: list
    names: dict


def render_checks(plant, ctrls, stage_specs, h: str) -> Checks:
    """The checks of every controller's stage (one set per distinct layout).

    Parameters
    ----------
    plant : Plant
        The plant (prefixes, thresholds, state size, current index).
    ctrls : list
        The registered controllers, in registry order.
    stage_specs : list of FunctionSpec
        Their fused (general) stages, in the same order.
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    Checks
        C lines: ``crossed``, ``state_ok``, ``state_finite`` (shared), then ``check``,
        ``gap_crossed`` and ``stage_status`` of each layout; and each controller's names.
    """
    base = [s for s in stage_specs if not is_stateful(s)]
    C = _shared(plant, h)
    C += _layout_checks(plant, base, stage_layout(stage_specs), h, "")
    names, seen = {}, {}
    for c, s in zip(ctrls, stage_specs):
        sfx = ""
        if is_stateful(s):
            # its own output layout: its own check, gap_crossed and stage_status, unless
            # an earlier controller's are the same text
            text = "\n".join(_layout_checks(plant, [s], layout_of(s), h, "@"))
            sfx = seen.get(text)
            if sfx is None:  # named by the layout: _z<number of states>[_<k>]
                sfx = f"_z{len(c.states)}"
                k = sum(1 for v in seen.values() if v == sfx or v.startswith(sfx + "_"))
                sfx = seen[text] = sfx + (f"_{k + 1}" if k else "")
                C += text.replace("@(", f"{sfx}(").split("\n")
        names[c.name] = tuple(f"{h}{n}{sfx}" for n in ("check", "stage_status", "gap_crossed"))
    return Checks(C, names)


def _shared(plant, h: str) -> list[str]:
    """``crossed``, ``state_ok`` and ``state_finite``: the same for every layout."""
    mp = plant.macro_prefix
    return [
        "/* Continuous-time control only: the loop integrates k = x_n / G for the current",
        " * (finite through the removable crossing of the zero gap, where current and gap",
        " * vanish together), and p G is k times a nonzero function of the parameters",
        " * (2 a1 k / L on the beam). If k changes sign, the exact trajectory passed through",
        " * p = 0, where the linearizing input is unbounded; RK4 just stepped over it. */",
        f"static inline int {h}crossed(int k_from_pos, double k_to)",
        "{", "  return (k_to > 0.0) != (k_from_pos != 0);", "}", "",
        f"static inline int {h}state_ok(const double *x)", "{",
        "  return (isfinite(x[0]) != 0)" + "".join(
            f" && (fabs(x[{i}]) <= {mp}BLOWUP)" for i in range(1, plant.n)) + ";", "}", "",
        f"static inline int {h}state_finite(const double *x)", "{",
        f"  return {finite_expr('x', plant.n)};", "}", ""]


def _layout_checks(plant, stage_specs, lay: StageLayout, h: str, sfx: str) -> list[str]:
    """``check``, ``gap_crossed`` and ``stage_status`` (names ending in ``sfx``) of the
    stages ``stage_specs``, which share the layout ``lay``."""
    mp = plant.macro_prefix
    n_all, iu, _, _ = lay
    ic = plant.current_index
    # the regular stage's excess = clip(u) - u (stages.py): nonzero iff the voltage is
    # clipped; clipped at |G| < G_MIN, the crossing is singular
    aux = {n: stage_specs[0].n_out + i for i, (n, _) in enumerate(stage_specs[0].aux)}
    tp = plant.prefix.upper() + plant.gap_threshold.name
    ie, ig, il = aux.get("excess"), aux.get("gap"), aux.get("gap_l")
    # a singular crossing (gap_l = 1; a nominal linearizing stage leaves o[il] at 0) stops
    # on the gap (|G| < G_MIN, as the x-form stage's check) or over it (its sign changed)
    gl_test = (f"(o[{il}] > 0.5) && (((o[{ig}] > 0.0) != (g_from_pos != 0)) || "
               f"!(fabs(o[{ig}]) >= {tp}))" if il is not None else "0")
    sat = ([f"  }} else if (!(fabs(o[{ig}]) >= {tp}) && ((o[{ie}] < 0.0) || (o[{ie}] > 0.0))) {{",
            f"    s = {mp}ERR_SINGULAR;"] if ie is not None else [])
    # outputs the finiteness test skips: finite by construction at a finite state (checked
    # before), or u, whose NaN / infinity the blow-up test catches (and reports as overflow)
    sure = set.intersection(*[finite_by_construction(s) for s in stage_specs]) | {iu}
    # the regular stages' gap_l is a flag (0 or 1); excess (clip(u) - u) is finite iff u
    # is, which the blow-up test checks
    sure |= {s.n_out + i for s in stage_specs[:1] for i, (n, _) in enumerate(s.aux)
             if n in ("gap_l", "excess")}
    tested = [i for i in range(n_all) if i not in sure]
    return [
        "/* the checks of the fused stage's wrapper that depend on the stage's values (outputs",
        f" * {', '.join(map(str, sorted(sure - {iu})))}: finite at a finite state, not tested;"
        f" u = o[{iu}]: non-finite fails the blow-up test);",
        " * ks: the stage kernel's status (its guard: the regularised gain p, tested before",
        " * the divisions by k); then a voltage clipped at the gap (zero_air_gap) */",
        f"static inline int {h}check{sfx}(const double *o, int ks)", "{", "  int s;",
        f"  if (ks != {mp}OK) {{", "    s = ks;", *sat,
        f"  }} else if (!({finite_expr('o', tested)})) {{", f"    s = {mp}ERR_OVERFLOW;",
        f"  }} else if (!(fabs(o[{iu}]) <= {mp}BLOWUP)) {{",
        f"    s = isnan(o[{iu}] - o[{iu}]) != 0 ? {mp}ERR_OVERFLOW : {mp}SIM_BLOWUP;",
        "  } else {", f"    s = {mp}OK;", "  }", "  return s;", "}", "",
        "/* Continuous-time control only: a singular crossing (gap_l = 1: a mismatched",
        " * inductance, a law that is not linearizing, a plant that cannot cross G = 0)",
        " * at the gap (|G| < G_MIN) or whose gap changed sign since the step's start:",
        " * the trajectory reached the singular set (zero_air_gap); a removable one",
        " * (gap_l = 0) passes. */",
        f"static inline int {h}gap_crossed{sfx}(int g_from_pos, const double *o)", "{",
        f"  return {gl_test};", "}", "",
        "/* status of stage 2, 3 or 4 at xs (i_pos: the sign of k at the step's start), in",
        " * the order of the checked loop: zero-current crossing, reference, state, kernel",
        " * outputs */",
        f"static inline int {h}stage_status{sfx}(int i_pos, int g_pos, const double *xs,",
        "                                     const double *o, int ks, int st_ref)", "{",
        "  int s;",
        f"  if ({h}gap_crossed{sfx}(g_pos, o) != 0) {{", f"    s = {mp}ERR_SINGULAR;",
        f"  }} else if ({h}crossed(i_pos, xs[{ic}]) != 0) {{",
        f"    s = {mp}ERR_LOW_GAIN;", f"  }} else if (st_ref != {mp}OK) {{", "    s = st_ref;",
        f"  }} else if ({h}state_finite(xs) == 0) {{", f"    s = {mp}ERR_NONFINITE;",
        "  } else {", f"    s = {h}check{sfx}(o, ks);", "  }", "  return s;", "}", ""]
