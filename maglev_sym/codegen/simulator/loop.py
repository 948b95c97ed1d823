"""The continuous-time loop: one RK4 loop body, instantiated per controller and model.

One job: print the C that runs a continuous-time simulation from the kernels of
:mod:`.kernels` and the checks of :mod:`.checks`: the reference dispatch (the reference
is chosen at run time, twice per step), the loop body
(``templates/sim_loop.c.in``, an always-inline function of the controller's stage kernel,
its checks and its number of states), one ``<h>run_<controller><model tag>`` per
controller and model (one line each), and the table the entry point dispatches with.
"""

from __future__ import annotations

from .checks import StageLayout, layout_of
from .kernels import MODEL_TAG, stage_models
from .refs import HARMONIC_ANCHOR
from .stages import MODELS
from .template import fill

__all__ = ["render_ref_dispatch", "render_loop", "render_runs"]


def _chain(refs, calls) -> list[str]:
    """``if (which == 0) {...} else if ... else {...}`` over the references (the last one
    is the ``else``: the entry point checked the id); ``calls(r)``: C lines of ``r``."""
    out = []
    for i, r in enumerate(refs):
        head = "if" if i == 0 else "} else if"
        out += ([f"  {head} (which == {i}) {{"] if i < len(refs) - 1 else
                (["  } else {"] if i else ["  {"]))
        out += [f"    {line}" for line in calls(r)]
    return out + ["  }"]


def render_ref_dispatch(plant, refs, harm: dict, h: str) -> list[str]:
    """``<h>ref_at`` (the reference ``which`` at t), ``<h>ref_next`` (at t + dt/2 and
    t + dt) and ``<h>harmonic``: the loop is not specialised per reference.

    Parameters
    ----------
    plant : Plant
        The plant (prefixes).
    refs : list
        The registered references, in registry order (ids).
    harm : dict
        The :class:`~.refs.Harmonic` form of each harmonic reference, by name: its sin and
        cos are evaluated at t, advanced by angle addition from sc0 to t + dt/2 (into sch)
        and t + dt (into sc0).
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    list of str
        C lines.
    """
    inl = f"{plant.macro_prefix}SIM_INLINE"

    def at(r):
        return [f"s = {h}ref_{r.name}_at(t, st_p, q, sc0, r0);" if r.name in harm
                else f"s = {h}ref_{r.name}(t, st_p, q, r0);"]

    def nxt(r):
        if r.name in harm:
            return [f"st[1] = {h}ref_{r.name}_adv(ts, st_p, q, sc0, 0, sch, rh);",
                    f"st[2] = {h}ref_{r.name}_adv(t4, st_p, q, sc0, 2, sc0, r1);"]
        return [f"st[1] = {h}ref_{r.name}(ts, st_p, q, rh);",
                f"st[2] = {h}ref_{r.name}(t4, st_p, q, r1);"]

    harmonic = " || ".join(f"(which == {i})" for i, r in enumerate(refs) if r.name in harm)
    return [
        "/* the reference `which` at t into r0 (a harmonic one: sc0 receives its sin and cos) */",
        f"{inl} int {h}ref_at(int which, double t, int st_p, const double *q, double *sc0,",
        "                          double *r0)", "{", "  int s;",
        *([] if harm else ["  (void)sc0;"]), *_chain(refs, at), "  return s;", "}", "",
        "/* ... at ts = t + dt/2 into rh and at t4 = t + dt into r1, their status into st[1] and",
        " * st[2] (a harmonic one: sin and cos advanced from sc0 at t into sch, then sc0) */",
        f"{inl} void {h}ref_next(int which, double ts, double t4, int st_p, const double *q,",
        "                            double *sc0, double *sch, double *rh, double *r1, int *st)",
        "{", *([] if harm else ["  (void)sc0;", "  (void)sch;"]), *_chain(refs, nxt), "}", "",
        "/* 1 for a harmonic reference: its sin and cos are carried from step to step */",
        f"static inline int {h}harmonic(int which)", "{",
        *(["  (void)which;", "  return 0;"] if not harm else [f"  return {harmonic};"]), "}", ""]


def render_loop(plant, lay: StageLayout, nz_max: int, h: str) -> list[str]:
    """The loop body ``<h>ct_loop`` (``templates/sim_loop.c.in``) and the macro and type
    of its instantiations.

    Parameters
    ----------
    plant : Plant
        The plant (prefixes, state size, current index, gap threshold).
    lay : StageLayout
        The static stages' output layout (a controller's states shift u and the gap).
    nz_max : int
        The most states of a registered controller.
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    list of str
        C lines.
    """
    subs = {"H": h, "MP": plant.macro_prefix, "IU": lay.iu, "IGAP": lay.igap,
            "IC": plant.current_index, "ANCHOR": HARMONIC_ANCHOR,
            "GAPMIN": f"{plant.prefix.upper()}{plant.gap_threshold.name}"}
    return fill("sim_loop.c.in", subs, (plant.n, plant.n + 1, nz_max)) + [""]


def render_runs(plant, ctrls, stage_specs, lay: StageLayout, names: dict, h: str) -> list[str]:
    """One ``<h>run_<controller><tag>`` per controller and model (general, nominal and
    exact_l where it exists: :func:`.kernels.stage_models`), and ``<h>runs``, the table of
    them by controller id and model (the index in :data:`.stages.MODELS`).

    Parameters
    ----------
    plant : Plant
        The plant (prefixes).
    ctrls : list
        The registered controllers, in registry order.
    stage_specs : list of FunctionSpec
        Their fused (general) stages, in the same order.
    lay : StageLayout
        The static stages' output layout.
    names : dict
        Each controller's ``(check, stage_status, gap_crossed)`` (:func:`.checks.render_checks`).
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    list of str
        C lines.

    Raises
    ------
    ValueError
        If a controller's states do not shift the layout as the loop assumes (its o[]
        holds SIM_NO + SIM_NZ outputs).
    """
    mp = plant.macro_prefix
    C = ["/* the loops: one per controller and model (its stage kernel, checks and states) */"]
    rows = []
    for c, s in zip(ctrls, stage_specs):
        nz = len(c.states)
        own = layout_of(s)
        if (own.iu, own.igap) != (lay.iu + nz, lay.igap + nz) or own.n_all > lay.n_all + nz:
            raise ValueError(f"{s.name}: its outputs are not x', z', u and the static "
                             "stages' aux outputs")
        row = ["NULL"] * len(MODELS)
        for model in stage_models(plant, c.name):
            tag = c.name + MODEL_TAG[model]
            C.append(f"{mp}SIM_RUN({h}run_{tag}, {h}stage_{tag}, {', '.join(names[c.name])}, "
                     f"{nz})")
            row[MODELS.index(model)] = f"{h}run_{tag}"
        rows.append(row)
    C += ["", f"/* the loop of each controller (id) and model ({', '.join(MODELS)}) */",
          f"static const {h}run_fn {h}runs[{mp}NCTRL][{len(MODELS)}] = {{",
          *[f"  {{{', '.join(r)}}}," for r in rows], "};", ""]
    return C
