"""The simulator's loops: per-stage checks, specialised loops, dispatch and entry points.

One job: print the C that runs the simulation from the kernels of :mod:`.sim_kernels` --
the checks the loop makes at every stage, one continuous-time RK4 loop per controller,
reference and model (general, nominal, exact_l), the sampled-data loop on the checked API, and
the ``simulate`` / ``simulate_batch`` entry points that validate the parameters once and
dispatch to a loop.  The fixed C text comes from :mod:`.sim_templates`.
"""

from __future__ import annotations

import re
from typing import NamedTuple

from .sim_kernels import (
    HARMONIC_ANCHOR,
    MODEL_TAG,
    Kernels,
    finite_by_construction,
    finite_expr,
    param_status,
    stage_models,
)
from .sim_kform import MODELS, exact_l_pairs
from .sim_templates import BATCH, CARRY, HELD, LOOP

__all__ = ["StageLayout", "stage_layout", "render_checks", "render_loops", "render_sampled",
           "render_entry"]


class StageLayout(NamedTuple):
    """Output layout of the fused stage kernels: ``n_all`` outputs (xdot, u, then the aux
    outputs), u at ``iu``, the gap at ``igap``, p at ``ip``."""

    n_all: int
    iu: int
    igap: int
    ip: int


def _layout_of(s) -> StageLayout:
    """The output layout of one fused stage (ValueError unless its last output is u)."""
    if [n for n, _ in s.outputs][-1] != "u":
        raise ValueError(f"{s.name}: unexpected output layout")
    aux = {n: s.n_out + i for i, (n, _) in enumerate(s.aux)}
    return StageLayout(s.n_out + len(s.aux), s.n_out - 1, aux["gap"], aux["p"])


def _stateful(s) -> bool:
    """True for the stage of a controller with internal states (its state is (x, z))."""
    return s.args[0] != "x"


def stage_layout(stage_specs) -> StageLayout:
    """The output layout shared by the fused stages of the static controllers (the loop
    relies on it); a controller with internal states has its own (:func:`_layout_of`).

    Parameters
    ----------
    stage_specs : list of FunctionSpec
        The fused ``stage_<controller>`` specs, in registry order.

    Returns
    -------
    StageLayout
        The layout of the first stage.

    Raises
    ------
    ValueError
        If a stage does not end its outputs with u or has another layout.
    """
    base = [s for s in stage_specs if not _stateful(s)]
    lay = _layout_of(base[0])
    for s in stage_specs:
        own = _layout_of(s)
        if not _stateful(s) and own != lay:
            raise ValueError(f"{s.name}: unexpected output layout")
    return lay


#: the carry of a harmonic reference: its value and its (sin, cos) at t + dt (advanced by
#: angle addition, in sc0) are the next step's, except every HARMONIC_ANCHOR steps
HARMONIC_CARRY = CARRY.replace(
    "      carry = !(t_next < t4) && !(t_next > t4);\n",
    f"      carry = !(t_next < t4) && !(t_next > t4) && ((step + 1) % {HARMONIC_ANCHOR} != 0);\n"
    f"      /* sin, cos evaluated afresh every {HARMONIC_ANCHOR} steps */\n")
assert HARMONIC_CARRY != CARRY


def _cases(items, fmt, default, var="which", indent="  "):
    out = [f"{indent}switch ({var}) {{"]
    for i, it in enumerate(items):
        out += [f"{indent}case {i}:", *[f"{indent}  {line}" for line in fmt(it)],
                f"{indent}  break;"]
    out += [f"{indent}default:", f"{indent}  {default}", f"{indent}  break;", f"{indent}}}"]
    return out


def render_checks(plant, stage_specs, lay: StageLayout, h: str) -> list[str]:
    """The checks of the fused stage's wrapper the loop makes at every stage.

    Parameters
    ----------
    plant : Plant
        The plant (prefixes, thresholds, state size, current index).
    stage_specs : list of FunctionSpec
        The fused stages.
    lay : StageLayout
        Their output layout.
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    list of str
        C lines: ``check``, ``crossed``, ``state_ok``, ``state_finite``, ``stage_status``.
    """
    base = [s for s in stage_specs if not _stateful(s)]
    C = _check_lines(plant, base, lay, h)
    for s in stage_specs:
        if _stateful(s):
            # a controller with states: its own output layout, so its own check and
            # stage_status (named with its name); the other helpers are shared
            sfx = "_" + s.name[len("stage_"):]
            sub = [line.replace(f"{h}check(", f"{h}check{sfx}(")
                   .replace(f"{h}stage_status(", f"{h}stage_status{sfx}(")
                   .replace(f"{h}gap_crossed(", f"{h}gap_crossed{sfx}(")
                   for line in _check_lines(plant, [s], _layout_of(s), h)]
            C += _only(sub, h, ("check", "gap_crossed", "stage_status"), sfx)
    return C


def _only(lines: list[str], h: str, names, suffix: str) -> list[str]:
    """The C functions ``names`` (with ``suffix``) of ``lines`` (blank-line separated blocks
    that start with a comment or the definition)."""
    blocks, cur = [], []
    for line in lines:
        cur.append(line)
        if line == "":
            blocks.append(cur)
            cur = []
    keep = [f"{h}{n}{suffix}(" for n in names]
    return [line for b in blocks if any(k in "".join(b) and f"int {k}" in "".join(b)
                                        for k in keep) for line in b]


def _check_lines(plant, stage_specs, lay: StageLayout, h: str) -> list[str]:
    """The text of :func:`render_checks` for stages of one layout."""
    mp = plant.macro_prefix
    n_all, iu, _, _ = lay
    ic = plant.current_index
    # the regular stage's excess = clip(u) - u (sim_kform): nonzero iff the voltage is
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
    C = ["/* the checks of the fused stage's wrapper that depend on the stage's values (outputs",
          f" * {', '.join(map(str, sorted(sure - {iu})))}: finite at a finite state, not tested;"
          f" u = o[{iu}]: non-finite fails the blow-up test);",
          " * ks: the stage kernel's status (its guard: the regularised gain p, tested before",
          " * the divisions by k); then a voltage clipped at the gap (zero_air_gap) */",
          f"static inline int {h}check(const double *o, int ks)", "{", "  int s;",
          f"  if (ks != {mp}OK) {{", "    s = ks;", *sat,
          f"  }} else if (!({finite_expr('o', tested)})) {{", f"    s = {mp}ERR_OVERFLOW;",
          f"  }} else if (!(fabs(o[{iu}]) <= {mp}BLOWUP)) {{",
          f"    s = isnan(o[{iu}] - o[{iu}]) != 0 ? {mp}ERR_OVERFLOW : {mp}SIM_BLOWUP;",
          "  } else {", f"    s = {mp}OK;", "  }", "  return s;", "}", "",
          "/* Continuous-time control only: the loop integrates k = x_n / G for the current",
          " * (finite through the removable crossing of the zero gap, where current and gap",
          " * vanish together), and p G is k times a nonzero function of the parameters",
          " * (2 a1 k / L on the beam). If k changes sign, the exact trajectory passed through",
          " * p = 0, where the linearizing input is unbounded; RK4 just stepped over it. */",
          f"static inline int {h}crossed(int k_from_pos, double k_to)",
          "{", "  return (k_to > 0.0) != (k_from_pos != 0);", "}", "",
          "/* Continuous-time control only: a singular crossing (gap_l = 1: a mismatched",
          " * inductance, a law that is not linearizing, a plant that cannot cross G = 0)",
          " * at the gap (|G| < G_MIN) or whose gap changed sign since the step's start:",
          " * the trajectory reached the singular set (zero_air_gap); a removable one",
          " * (gap_l = 0) passes. */",
          f"static inline int {h}gap_crossed(int g_from_pos, const double *o)", "{",
          f"  return {gl_test};", "}", "",
          f"static inline int {h}state_ok(const double *x)", "{",
          "  return (isfinite(x[0]) != 0)" + "".join(
              f" && (fabs(x[{i}]) <= {mp}BLOWUP)" for i in range(1, plant.n)) + ";", "}", "",
          f"static inline int {h}state_finite(const double *x)", "{",
          f"  return {finite_expr('x', plant.n)};", "}", "",
          "/* status of stage 2, 3 or 4 at xs (i_pos: the sign of k at the step's start), in",
          " * the order",
          " * of the checked loop: zero-current crossing, reference, state, kernel outputs */",
          f"static inline int {h}stage_status(int i_pos, int g_pos, const double *xs,",
          "                                     const double *o, int ks, int st_ref)", "{",
          "  int s;",
          f"  if ({h}gap_crossed(g_pos, o) != 0) {{", f"    s = {mp}ERR_SINGULAR;",
          f"  }} else if ({h}crossed(i_pos, xs[{ic}]) != 0) {{",
          f"    s = {mp}ERR_LOW_GAIN;", f"  }} else if (st_ref != {mp}OK) {{", "    s = st_ref;",
          f"  }} else if ({h}state_finite(xs) == 0) {{", f"    s = {mp}ERR_NONFINITE;",
          "  } else {", f"    s = {h}check(o, ks);", "  }", "  return s;", "}", ""]
    return C


def render_loops(plant, ctrls, refs, harm: dict, lay: StageLayout, h: str):
    """One continuous-time loop per controller, reference and model (general, nominal and
    exact_l where it exists: :func:`.sim_kernels.stage_models`).

    Parameters
    ----------
    plant : Plant
        The plant (prefixes, current index).
    ctrls, refs : list
        The registered controllers and references, in registry order.
    harm : dict
        The :class:`~.sim_kernels.Harmonic` form of each harmonic reference, by name.
    lay : StageLayout
        The fused stages' output layout.
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    lines : list of str
        The C text of the loops.
    runs : list of tuple
        ``(controller id, reference id, model id, C name)`` of each loop, in order (the
        model id: the index in :data:`.sim_kform.MODELS`).
    """
    mp, ic = plant.macro_prefix, plant.current_index
    iu, igap = lay.iu, lay.igap
    gap_min = f"{plant.prefix.upper()}{plant.gap_threshold.name}"
    C = []
    runs = []
    for ci, c in enumerate(ctrls):
        for ri, r in enumerate(refs):
            for model in stage_models(plant, c.name):
                tag = c.name + MODEL_TAG[model]
                name = f"{h}run_{tag}_{r.name}"
                runs.append((ci, ri, MODELS.index(model), name))
                loop = LOOP
                if r.name in harm:
                    rn = f"{h}ref_{r.name}"
                    loop = (loop.replace("  double r1[MPX_NREF];\n", "  double r1[MPX_NREF];\n"
                                         "  double sc0[2] = {0.0, 0.0};\n  double sch[2];\n")
                            .replace("REF_(t, st_ref, qr, r0)", f"{rn}_at(t, st_ref, qr, sc0, r0)")
                            .replace("REF_(ts, st_ref, qr, rh)",
                                     f"{rn}_adv(ts, st_ref, qr, sc0, 0, sch, rh)")
                            .replace("REF_(t4, st_ref, qr, r1)",
                                     f"{rn}_adv(t4, st_ref, qr, sc0, 2, sc0, r1)")
                            .replace(CARRY, HARMONIC_CARRY))
                nz = len(c.states)
                sizes = {f"{mp}NX": plant.n, f"{mp}NREF": plant.n + 1}
                if nz:
                    loop = stateful_loop(loop, c)
                    sizes[f"{mp}NXA_{c.name.upper()}"] = plant.n + nz
                C += unroll((loop.replace("RUN_", name).replace("STAGE_", f"{h}stage_{tag}")
                             .replace("REF_", f"{h}ref_{r.name}").replace("H_", h)
                             .replace("MPX_", mp).replace("IU_", str(iu + nz))
                             .replace("IGAP_", str(igap + nz)).replace("IC_", str(ic))
                             .replace("GAPMIN_", gap_min).replace("GAPFN_", f"{h}gap")),
                            sizes).splitlines()
                C.append("")
    return C, runs


_FOR = re.compile(r"^(?P<ind>    +)for \(i = 0; i < (?P<n>\w+); \+\+i\) \{\n"
                  r"(?P<body>(?:(?P=ind)  [^\n]*\n)+?)(?P=ind)\}\n", re.M)


_INDEX = re.compile(r"\bi\b")


def unroll(text: str, sizes: dict) -> str:
    """``text`` with the loops ``for (i = 0; i < N; ++i) { ... }`` over a size macro N of
    ``sizes`` (its value) written out, inside the step loop (indented by 4 or more);
    GCC at -O2 keeps such short loops, with their counter and branch, as loops."""
    def one(m):
        if m.group("n") not in sizes or "{" in m.group("body"):
            return m.group(0)
        ind = m.group("ind")
        body = [line[len(ind) + 2:] for line in m.group("body").splitlines()]
        return "".join(ind + _INDEX.sub(str(k), line) + "\n"
                       for k in range(sizes[m.group("n")]) for line in body)
    return _FOR.sub(one, text)


def _sub(text: str, old: str, new: str) -> str:
    """``text`` with ``old`` replaced; ValueError if ``old`` is absent (a changed template
    must not silently lose the controller state)."""
    if old not in text:
        raise ValueError(f"template text not found: {old!r}")
    return text.replace(old, new)


def stateful_loop(loop: str, controller) -> str:
    """The continuous-time loop ``loop`` for a controller with internal states z.

    RK4 integrates the augmented state (x, z) (``MPX_NXA_<NAME>`` components, the stage
    kernel's first outputs are x' then z'); z(0) = 0; the logs keep the plant's columns
    and the state checks look at x only (z' is a tested kernel output); the controller's
    own ``check`` and ``stage_status`` (its output layout) are called.

    Parameters
    ----------
    loop : str
        The loop template (:data:`.sim_templates.LOOP`, after the reference's changes).
    controller : Controller
        The controller (its name and states).

    Returns
    -------
    str
        The template with the augmented state.
    """
    name = controller.name
    nxa = f"MPX_NXA_{name.upper()}"
    log = "        x_log[MPX_NX * rows + i] = xl[i];\n"
    log_loop = "      for (i = 0; i < MPX_NX; ++i) {\n" + log
    loop = _sub(loop, log_loop, "@LOG@")
    loop = _sub(loop, "  for (i = 0; i < MPX_NX; ++i) {\n    x[i] = x0[i];\n  }\n",
                f"  for (i = 0; i < {nxa}; ++i) {{ /* z(0) = 0 */\n"
                "    x[i] = i < MPX_NX ? x0[i] : 0.0;\n  }\n")
    loop = _sub(loop, "double o[MPX_SIM_NO];", f"double o[MPX_SIM_NO + {len(controller.states)}];")
    loop = _sub(loop, "MPX_NX]", f"{nxa}]")
    loop = _sub(loop, "i < MPX_NX;", f"i < {nxa};")
    loop = _sub(loop, "H_check(", f"H_check_{name}(")
    loop = _sub(loop, "H_stage_status(", f"H_stage_status_{name}(")
    loop = _sub(loop, "H_gap_crossed(", f"H_gap_crossed_{name}(")
    return loop.replace("@LOG@", log_loop)


def render_sampled(plant, ctrls, refs, h: str) -> list[str]:
    """The sampled-data (zero-order hold) loop and its dispatch, on the checked API.

    Parameters
    ----------
    plant : Plant
        The plant (prefixes).
    ctrls, refs : list
        The registered controllers and references, in registry order.
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    list of str
        C lines: ``ref_eval``, ``ctrl_eval`` (with the voltage limit) and the held loop.
    """
    p, mp = plant.prefix, plant.macro_prefix
    C = ["/* ---- sampled-data control: the checked API ---- */",
          "static int ref_eval(int which, const double *refp, double t, double *r)", "{",
          f"  int s = {mp}SIM_BADARG;"]
    C += _cases(refs, lambda r: [f"s = {p}ref_{r.name}(&t, refp, r);"], f"s = {mp}SIM_BADARG;")
    C += ["  return s;", "}", "",
          "/* the controller at (x, z): u (clipped below) and, for a controller with",
          " * internal states, z' (else zdot is left alone) */",
          "static int ctrl_eval(int which, const double *x, const double *z, const double *r,",
          "                     const double *plant, const double *gains, double u_max,",
          "                     double *u, double *zdot)", "{", f"  int s = {mp}SIM_BADARG;"]

    def call(c):
        if not c.states:
            return [f"s = {p}{c.name}(x, r, plant, gains, u);"]
        nxa, nz = f"{mp}NXA_{c.name.upper()}", len(c.states)
        return ["{", f"  double xa[{nxa}];", f"  double o[{1 + nz}];", "  int k;",
                f"  for (k = 0; k < {mp}NX; ++k) {{", "    xa[k] = x[k];", "  }",
                f"  for (k = 0; k < {nz}; ++k) {{", f"    xa[{mp}NX + k] = z[k];", "  }",
                f"  s = {p}{c.name}(xa, r, plant, gains, &u_max, o);",
                f"  if (s == {mp}OK) {{", f"    *u = o[{nz}];",
                f"    for (k = 0; k < {nz}; ++k) {{", "      zdot[k] = o[k];", "    }",
                "  }", "}"]
    C += _cases(ctrls, call, f"s = {mp}SIM_BADARG;")
    C += [f"  if ((s == {mp}OK) && ({h}valid_umax(&u_max) == 0)) {{",
          f"    s = {mp}ERR_PARAM; /* the limit of the stage functions: NaN, <= 0 invalid */",
          f"  }} else if (s == {mp}OK) {{",
          "    if (*u > u_max) {", "      *u = u_max;", "    } else if (*u < -u_max) {",
          "      *u = -u_max;", "    }", "  } else {", "    /* the controller's status */",
          "  }",
          f"  if (s == {mp}OK && !(fabs(*u) <= {mp}BLOWUP)) {{", f"    s = {mp}SIM_BLOWUP;", "  }",
          "  return s;", "}", ""]
    nz = max([1] + [len(c.states) for c in ctrls])
    C += (HELD.replace("H_", h).replace("PFX_", p).replace("MPX_", mp)
          .replace("NZ_", str(nz))).splitlines()
    C.append("")
    return C


def render_entry(plant, ctrls, refs, by_name, kern: Kernels, runs, h: str) -> list[str]:
    """The public entry points: ``<p>simulate`` and ``<p>simulate_batch``.

    ``simulate`` validates its arguments, computes the parameter-only parts and the
    parameters' status once, then dispatches to the sampled-data loop or to the
    specialised continuous-time loop of the controller, reference and model.

    Parameters
    ----------
    plant : Plant
        The plant (prefixes).
    ctrls, refs : list
        The registered controllers and references, in registry order.
    by_name : dict
        The plant's FunctionSpecs by name.
    kern : Kernels
        The printed kernels (sizes of ``q`` and ``qr``, harmonic references).
    runs : list of tuple
        The specialised loops, as returned by :func:`render_loops`.
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    list of str
        C lines: the id-to-length helpers, ``same`` and the two entry points.
    """
    p, mp = plant.prefix, plant.macro_prefix
    harm, qoff, nq_ctrl, nq_ref = kern.harm, kern.qoff, kern.nq_ctrl, kern.nq_ref
    C = ["static long gains_length(int which)", "{", "  long n = -1;"]
    C += _cases(ctrls, lambda c: [f"n = {mp}N{c.name.upper()};"], "n = -1;")
    C += ["  return n;", "}", "", "static long ref_length(int which)", "{", "  long n = -1;"]
    C += _cases(refs, lambda r: [f"n = {mp}N{r.name.upper()};"], "n = -1;")
    C += ["  return n;", "}", "",
          "/* 1 if the controller's model is the simulated plant (every value equal) */",
          f"static int {h}same(const double *a, const double *b, int n)", "{", "  int i;",
          "  int same = 1;", "  for (i = 0; i < n; ++i) {",
          "    if ((a[i] < b[i]) || (a[i] > b[i])) {", "      same = 0;", "    }", "  }",
          "  return same;", "}", ""]
    C += [f"int {p}simulate(int controller, int reference, const double *x0,",
          "                    const double *plant_sim, const double *plant_ctrl,",
          "                    const double *gains, const double *refp, double dt,",
          "                    long n_steps, long hold, double u_max, double *t_log,",
          "                    double *x_log, double *u_log, double *xref_log,",
          "                    double *energy_log, long *n_rows, double *metrics)", "{",
          f"  double q[{nq_ctrl}];", f"  double qr[{nq_ref}];",
          f"  const double umax = u_max; /* {mp}NO_LIMIT (+inf): none; NaN, <= 0: ERR_PARAM */",
          "  int st_par = " + mp + "OK;", f"  int st_ref = {mp}OK;", "  int s = " + mp + "OK;",
          "  int nominal;", f"  int model = {MODELS.index('general')};", "  int status;",
          "  if (!x0 || !plant_sim || !plant_ctrl || !gains || !refp || !n_rows || !metrics) {",
          f"    return {mp}ERR_NULL;", "  }", "  *n_rows = 0;",
          "  if (!(dt > 0.0) || !isfinite(dt) || n_steps < 0 || hold < 0 ||",
          "      gains_length(controller) < 0 || ref_length(reference) < 0) {",
          f"    return {mp}SIM_BADARG;", "  }", "  if (hold > 0) {",
          f"    return {h}held(controller, reference, x0, plant_sim, plant_ctrl, gains, refp, dt,",
          "                   n_steps, hold, u_max, t_log, x_log, u_log, xref_log, energy_log,",
          "                   n_rows, metrics);", "  }",
          "  /* the parameters' status, as the checked reference and stage functions give it */"]
    names_r = {r.name: "refp" for r in refs}

    def harm_pre(r):
        if r.name not in harm:
            return []
        o, nb = qoff[r.name], harm[r.name].values.nq
        return [f"{h}pre_th_{r.name}(refp, qr + {nb});", "{",
                "  double th;", "  double dth = 0.5 * dt;",
                f"  {h}k_th_{r.name}(&dth, qr + {nb}, &th);", f"  qr[{o}] = sin(th);",
                f"  qr[{o + 1}] = cos(th);", f"  {h}k_th_{r.name}(&dt, qr + {nb}, &th);",
                f"  qr[{o + 2}] = sin(th);", f"  qr[{o + 3}] = cos(th);", "}"]
    C += _cases(refs, lambda r: param_status(by_name[f"ref_{r.name}"], names_r, h, mp)
                + [f"{h}pre_ref_{r.name}(refp, qr);"] + harm_pre(r) + kern.pre.get(r.name, []),
                "s = " + mp + "SIM_BADARG;",
                var="reference")
    C += ["  st_ref = s;", f"  nominal = {h}same(plant_sim, plant_ctrl, {mp}NPLANT);"]
    names_c = {"plant": "plant_sim", "plant_ctrl": "plant_ctrl", "umax": "(&umax)"}
    syms = list(plant.params.symbols)
    general, nom, exl = (MODELS.index(m) for m in ("general", "nominal", "exact_l"))

    def ctrl_case(c):
        # the model (MODELS' index) the loop runs: checked once per run, here
        nm = dict(names_c, **{c.name: "gains"})
        L = param_status(by_name[f"stage_{c.name}"], nm, h, mp) + [
            "if (nominal != 0) {", f"  model = {nom};",
            f"  {h}pre_{c.name}_nom(plant_sim, gains, q);"]
        pairs = exact_l_pairs(plant, c.name)
        if pairs:
            same = " && ".join(f"({h}same(plant_sim + {i}, plant_ctrl + {i}, 1) != 0)"
                               for i in sorted(syms.index(s) for _, s in pairs))
            L += [f"}} else if ({same}) {{ /* {', '.join(f'{s} = {cs}' for cs, s in pairs)} */",
                  f"  model = {exl};", f"  {h}pre_{c.name}_exl(plant_sim, plant_ctrl, gains, q);"]
        return L + ["} else {", f"  model = {general};",
                    f"  {h}pre_{c.name}(plant_sim, plant_ctrl, gains, q);", "}"]
    C += _cases(ctrls, ctrl_case, "s = " + mp + "SIM_BADARG;", var="controller")
    C += ["  st_par = s;", f"  status = {mp}SIM_BADARG;"]
    for ci, ri, model, name in runs:
        kw = "if" if (ci, ri, model) == runs[0][:3] else "} else if"
        C += [f"  {kw} (controller == {ci} && reference == {ri} && model == {model}) {{",
              f"    status = {name}(x0, q, qr, st_par, st_ref, umax, dt, n_steps, t_log, x_log,",
              "                    u_log, xref_log, energy_log, n_rows, metrics);"]
    C += ["  } else {", f"    status = {mp}SIM_BADARG;", "  }", "  return status;", "}", ""]
    C += BATCH.replace("PFX_", p).replace("MPX_", mp).splitlines()
    return C
