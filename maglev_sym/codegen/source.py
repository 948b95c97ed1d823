"""Render the C source of a plant's API: the kernels and their checked wrappers, the validators."""

from __future__ import annotations

from ..plants import default_plant
from ..spec.vectors import c_range_helpers
from .banner import BANNER, GENERATOR, ieee_guard
from .c_printer import DOUBLE, Guard, Precision, print_guarded_kernel, print_kernel
from .function_spec import FunctionSpec
from .limits import CURRENT_AUX, MIN_CURRENT, guard_thresholds
from .sympy_to_casadi import build_casadi_function
from .target import Target, arg_names, batch_prototype, prototype, used_kinds
from .ticks import TICK, render_tick_wrapper, tick_functions, tick_helpers


def check_errors(spec, tg):
    errs = [tg.st("ERR_NULL"), tg.st("ERR_NONFINITE")]
    if any(k.check for k in spec.arg_kinds()):
        errs.append(tg.st("ERR_PARAM"))
    for c in spec.checks:
        if c.startswith("gap"):
            errs.append(tg.st("ERR_SINGULAR"))
        elif c in ("low_gain", MIN_CURRENT):
            errs.append(tg.st("ERR_LOW_GAIN"))
        elif c == "domain":
            errs.append(tg.st("ERR_DOMAIN"))
    errs.append(tg.st("ERR_OVERFLOW"))
    return list(dict.fromkeys(errs))  # the current and gain checks share ERR_LOW_GAIN


def _validators(specs, tg: Target) -> str:
    h = tg.prefix  # helpers named per variant (MISRA C:2012 rule 5.9)
    out = [c_range_helpers(tg.prec, h)]
    done = set()
    for _, k in used_kinds(specs):
        if k.check and k.check not in done:
            done.add(k.check)
            out.append(k.vector.c_validator(tg.prec, h, k.size_macro))
    if tick_functions(specs):
        out.append(TICK.c_validator(tg.prec, h, f"{tg.mp}NTICK"))
    return "\n".join(out) + "\n"


def _guards(spec: FunctionSpec, tg: Target) -> list[Guard]:
    """The wrapper's domain checks of ``spec``, in order, as guards of its kernel.

    The gap checks first, then, in ``spec.checks`` order, the current (``limits.i_min``,
    the ``*_limited`` functions), the input gain and the flat inverse's domain, each on
    the kernel's own aux value (the very radicand the output takes the root of, so that
    rounding cannot pass the check and then give NaN).
    """
    prec = tg.prec
    aux_index = {n: spec.n_out + i for i, (n, _) in enumerate(spec.aux)}
    th = guard_thresholds(spec, tg)  # macros, or the runtime limits
    out = [Guard(aux_index["gap"], f"!({prec.fn('fabs')}({{w}}) >= {th['gap']})",
                 tg.st("ERR_SINGULAR")) for c in spec.checks if c.startswith("gap:")]
    for c in spec.checks:
        if c in ("low_gain", MIN_CURRENT):
            aux = "p" if c == "low_gain" else CURRENT_AUX
            out.append(Guard(aux_index[aux], f"!({prec.fn('fabs')}({{w}}) >= {th[c]})",
                             tg.st("ERR_LOW_GAIN")))
        elif c == "domain":
            out.append(Guard(aux_index["Wm"], f"!({{w}} >= {prec.lit(0.0)})",
                             tg.st("ERR_DOMAIN")))
    return out


def _row(name: str, size: str, n: int) -> str:
    """Argument of the batch call: row i of ``name``; no ``* 1`` (MISRA C:2012 rule 2.2)."""
    idx = "i" if n == 1 else f"i * {size}"
    return f"&{name}[{idx}]"


def render_wrapper(spec: FunctionSpec, tg: Target) -> str:
    T, h = tg.T, tg.prefix
    names = arg_names(spec)
    kinds = spec.arg_kinds()
    n_all = spec.n_out + len(spec.aux)
    L = [prototype(spec, tg), "{", f"  {T} buf[{n_all}];", "  int status;"]
    null = " || ".join(f"({n} == NULL)" for n in names) + " || (out == NULL)"
    L += [f"  if ({null}) {{", f"    status = {tg.st('ERR_NULL')};"]
    # a vector that admits +inf (the voltage limit) is checked for NaN by its validator
    fin = " ||\n             ".join(
        f"({h}all_finite({n}, {k.size_macro}) == 0)" for n, k in zip(names, kinds)
        if k.vector is None or k.vector.finite_required)
    L += [f"  }} else if ({fin}) {{", f"    status = {tg.st('ERR_NONFINITE')};"]
    par = [f"({h}valid_{k.check}({n}) == 0)" for n, k in zip(names, kinds) if k.check]
    if par:
        L += [f"  }} else if ({' || '.join(par)}) {{", f"    status = {tg.st('ERR_PARAM')};"]
    call = f"{h}k_{spec.name}({', '.join(names)}, buf)"
    if spec.checks:  # the domain checks are made inside the kernel (see _guards)
        L += ["  } else {", f"    status = {call};",
              f"    if ((status == {tg.st('OK')}) && ({h}all_finite(buf, {n_all}) == 0)) {{",
              f"      status = {tg.st('ERR_OVERFLOW')};",
              f"    }} else if (status == {tg.st('OK')}) {{"]
    else:
        L += ["  } else {", f"    {call};", f"    if ({h}all_finite(buf, {n_all}) == 0) {{",
              f"      status = {tg.st('ERR_OVERFLOW')};", "    } else {"]
    L += ["      int i;", f"      for (i = 0; i < {spec.n_out}; ++i) {{",
          "        out[i] = buf[i];",
          "      }", f"      status = {tg.st('OK')};"]
    if spec.checks:
        L += ["    } else {", "      /* a domain check failed: nothing written */"]
    L += ["    }", "  }", "  return status;", "}", ""]
    # batch entry point: NULL arguments are checked once, not per row
    L.append(batch_prototype(spec, tg))
    nulls = " || ".join(f"({n} == NULL)" for n in names) + " || (out == NULL)"
    call = ", ".join(_row(n, k.size_macro, len(k)) for n, k in zip(names, kinds))
    L += ["{", "  long nbad = 0;", "  long i;", "  if (status == NULL) {", "    nbad = -1;",
          f"  }} else if ({nulls}) {{", "    for (i = 0; i < n; ++i) {",
          f"      status[i] = {tg.st('ERR_NULL')};", "    }", "    nbad = n;",
          "  } else {", "    for (i = 0; i < n; ++i) {",
          f"      const int s = {h}{spec.name}({call},",
          f"                          {_row('out', str(spec.n_out), spec.n_out)});",
          "      status[i] = s;", f"      if (s != {tg.st('OK')}) {{", "        ++nbad;", "      }",
          "    }", "  }", "  return nbad;", "}", ""]
    return "\n".join(L)


def render_source(specs, dhash, prec: Precision = DOUBLE, header: str | None = None,
                  plant=None, functions: dict | None = None) -> str:
    """The C source of ``specs`` in ``prec``; ``functions`` (spec name -> CasADi function,
    filled as built) shares the CasADi functions between the two precisions."""
    functions = {} if functions is None else functions
    plant = plant or default_plant()
    tg = Target(plant, prec)
    header = header or (f"{plant.file_stem}.h" if prec is DOUBLE else f"{plant.file_stem}_f32.h")
    src = f"{plant.file_stem}.c" if prec is DOUBLE else f"{plant.file_stem}_f32.c"
    L = [BANNER.format(gen=GENERATOR, h=dhash), "#include <float.h>", "#include <math.h>",
         "#include <stddef.h>", "#include <string.h>", f'#include "{header}"', "", *ieee_guard(src)]
    L.append("/* ---- input validation (printed from the declared constraints) ---- */")
    L.append(_validators(specs, tg))
    L.append("/* ---- kernels printed from the CasADi SX algorithm of each derived function ---- */")
    for s in specs:
        f = functions.get(s.name)
        if f is None:
            f = functions[s.name] = build_casadi_function(s)
        L.append(f"/* {s.name}: {s.doc} */")
        if s.checks:
            L.append(print_guarded_kernel(f, f"{tg.prefix}k_{s.name}", arg_names(s),
                                          _guards(s, tg), tg.st("OK"), prec))
        else:
            L.append(print_kernel(f, f"{tg.prefix}k_{s.name}", arg_names(s), prec))
    L.append("/* ---- checked public API ---- */")
    for s in specs:
        L.append(render_wrapper(s, tg))
    refs = tick_functions(specs)
    if refs:
        L.append(tick_helpers(tg))
        L += [render_tick_wrapper(r, tg) for r in refs]
    return "\n".join(L)
