"""The simulator's entry points and its sampled-data loop.

One job: print ``<p>simulate`` (``templates/sim_entry.c.in``: it validates the arguments,
computes the parameter-only parts and the parameters' status once, chooses the model and
dispatches to the sampled-data loop or to a continuous-time loop of :mod:`.loop`),
``<p>simulate_batch`` (``templates/sim_batch.c.in``) and the sampled-data (zero-order
hold) loop on the checked API (``templates/sim_held.c.in``) with its dispatch.
"""

from __future__ import annotations

from .kernels import Kernels, param_status
from .stages import MODELS, exact_l_pairs
from .template import fill

__all__ = ["render_sampled", "render_entry"]


def _cases(items, fmt, default, var="which", indent="  "):
    out = [f"{indent}switch ({var}) {{"]
    for i, it in enumerate(items):
        out += [f"{indent}case {i}:", *[f"{indent}  {line}" for line in fmt(it)],
                f"{indent}  break;"]
    out += [f"{indent}default:", f"{indent}  {default}", f"{indent}  break;", f"{indent}}}"]
    return out


def _ctrl_call(plant, c) -> list[str]:
    """``ctrl_eval``'s call of controller ``c`` of the checked API (u, and z')."""
    p, mp = plant.prefix, plant.macro_prefix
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
    C += _cases(ctrls, lambda c: _ctrl_call(plant, c), f"s = {mp}SIM_BADARG;")
    C += [f"  if ((s == {mp}OK) && ({h}valid_umax(&u_max) == 0)) {{",
          f"    s = {mp}ERR_PARAM; /* the limit of the stage functions: NaN, <= 0 invalid */",
          f"  }} else if (s == {mp}OK) {{",
          "    if (*u > u_max) {", "      *u = u_max;", "    } else if (*u < -u_max) {",
          "      *u = -u_max;", "    }", "  } else {", "    /* the controller's status */",
          "  }",
          f"  if (s == {mp}OK && !(fabs(*u) <= {mp}BLOWUP)) {{", f"    s = {mp}SIM_BLOWUP;", "  }",
          "  return s;", "}", ""]
    nz = max([1] + [len(c.states) for c in ctrls])
    C += fill("sim_held.c.in", {"H": h, "P": p, "MP": mp, "NZH": nz}) + [""]
    return C


def _ref_case(plant, r, by_name, kern: Kernels, h: str) -> list[str]:
    """The entry point's case of reference ``r``: its parameters' status and the
    parameter-only part of its kernels (sin, cos of k dt/2 and k dt of a harmonic one)."""
    mp = plant.macro_prefix
    L = param_status(by_name[f"ref_{r.name}"], {r.name: "refp"}, h, mp)
    L.append(f"{h}pre_ref_{r.name}(refp, qr);")
    if r.name in kern.harm:
        o, nb = kern.qoff[r.name], kern.harm[r.name].values.nq
        L += [f"{h}pre_th_{r.name}(refp, qr + {nb});", "{",
              "  double th;", "  double dth = 0.5 * dt;",
              f"  {h}k_th_{r.name}(&dth, qr + {nb}, &th);", f"  qr[{o}] = sin(th);",
              f"  qr[{o + 1}] = cos(th);", f"  {h}k_th_{r.name}(&dt, qr + {nb}, &th);",
              f"  qr[{o + 2}] = sin(th);", f"  qr[{o + 3}] = cos(th);", "}"]
    return L + kern.pre.get(r.name, [])


def _ctrl_case(plant, c, by_name, h: str) -> list[str]:
    """The entry point's case of controller ``c``: its parameters' status, the model the
    loop runs (an index of :data:`.stages.MODELS`) and that model's parameter-only part."""
    mp = plant.macro_prefix
    syms = list(plant.params.symbols)
    general, nom, exl = (MODELS.index(m) for m in ("general", "nominal", "exact_l"))
    names = {"plant": "plant_sim", "plant_ctrl": "plant_ctrl", "umax": "(&umax)",
             c.name: "gains"}
    L = param_status(by_name[f"stage_{c.name}"], names, h, mp) + [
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


def render_entry(plant, ctrls, refs, by_name, kern: Kernels, h: str) -> list[str]:
    """The public entry points: ``<p>simulate`` and ``<p>simulate_batch``.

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
    h : str
        Prefix of the translation unit's helpers.

    Returns
    -------
    list of str
        C lines: the id-to-length helpers, ``same`` and the two entry points.
    """
    p, mp = plant.prefix, plant.macro_prefix
    C = ["static long gains_length(int which)", "{", "  long n = -1;"]
    C += _cases(ctrls, lambda c: [f"n = {mp}N{c.name.upper()};"], "n = -1;")
    C += ["  return n;", "}", "", "static long ref_length(int which)", "{", "  long n = -1;"]
    C += _cases(refs, lambda r: [f"n = {mp}N{r.name.upper()};"], "n = -1;")
    C += ["  return n;", "}", ""]
    bad = f"s = {mp}SIM_BADARG;"
    subs = {"H": h, "P": p, "MP": mp, "NQ": kern.nq_ctrl, "NQR": kern.nq_ref,
            "GENERAL": MODELS.index("general"),
            "REF_CASES": "\n".join(_cases(refs, lambda r: _ref_case(plant, r, by_name, kern, h),
                                          bad, var="reference")),
            "CTRL_CASES": "\n".join(_cases(ctrls, lambda c: _ctrl_case(plant, c, by_name, h),
                                           bad, var="controller"))}
    C += fill("sim_entry.c.in", subs) + [""]
    C += fill("sim_batch.c.in", {"P": p, "MP": mp})
    return C
