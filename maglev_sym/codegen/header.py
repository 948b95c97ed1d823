"""Render the C header of a plant's API: prototypes, the X-macro of the functions, sizes,
defaults, statuses."""

from __future__ import annotations

from ..controllers import controllers, default_gains
from ..plants import default_plant
from ..references import REFERENCES
from ..symbolic.flatness import derive
from .banner import BANNER, GENERATOR
from .c_printer import DOUBLE, Precision
from .cmake import version_macros
from .limits import c_literal
from .source import check_errors
from .target import MAX_ARGS, Target, batch_prototype, prototype, status_codes, used_kinds
from .ticks import TICK, tick_functions, tick_prototype


def render_x_macro(specs, tg: Target) -> list[str]:
    """The function list as an X-macro, and the length of every argument kind.

    ``X(name, n_args, n_out, kind0, ..., kind5)``: kinds past ``n_args`` are ``none``;
    ``<PREFIX>LEN_<kind>`` is the length of a kind and ``<PREFIX>DEFAULT_<kind>`` a
    nominal admissible value (its declared defaults) as an initializer.
    """
    mp = tg.mp
    L = ["/* Every public function, in the manifest's order:",
         f" *   X(name, n_args, n_out, kind0, ..., kind{MAX_ARGS - 1})",
         f" * kinds past n_args are `none`; {mp}LEN_<kind> is a kind's length and",
         f" * {mp}DEFAULT_<kind> a nominal admissible value of it (an initializer). */",
         f"#define {mp}NFUNCTIONS {len(specs)}",
         f"#define {mp}MAX_ARGS {MAX_ARGS}",
         f"#define {mp}MAX_OUT {max(s.n_out for s in specs)}",
         f"#define {mp}FOR_EACH_FUNCTION(X) \\"]
    for s in specs:
        if len(s.args) > MAX_ARGS:
            raise ValueError(f"{s.name} has more than {MAX_ARGS} arguments")
        ks = ", ".join(list(s.args) + ["none"] * (MAX_ARGS - len(s.args)))
        L.append(f"  X({s.name}, {len(s.args)}, {s.n_out}, {ks}) \\")
    L[-1] = L[-1][:-2]
    L.append("")
    for a, k in used_kinds(specs):
        L.append(f"#define {mp}LEN_{a} {k.size_macro}")
    L.append(f"#define {mp}LEN_none 0")
    return L


def _nominal(plant, key, kind) -> list[float]:
    """A nominal admissible value of an argument kind (declared defaults, or derived)."""
    import sympy as sp


    if key in REFERENCES:  # this plant's default reference and gains, not another plant's
        return list(plant.default_reference(REFERENCES[key]))
    if key in controllers():
        return list(default_gains(key, plant).as_array())
    if kind.vector is not None:
        return list(kind.vector.defaults)
    x = {f.symbol: f.default for f in plant.state}
    p = {f.symbol: f.default for f in plant.params.fields}
    d = derive(plant)
    F = [float(sp.N(e.subs(x).subs(p))) for e in d.flat_map]
    if key == "F":
        return F
    if key == "ref":
        return F + [0.0]
    if key == "u":
        return [plant.input.default]
    if key == "t":
        return [0.5]
    if key == "umax":
        return [20.0]
    raise KeyError(key)


def render_header(specs, dhash, prec: Precision = DOUBLE, plant=None) -> str:
    plant = plant or default_plant()
    tg = Target(plant, prec)
    T = tg.T
    guard = f"{tg.prefix.upper()}H"
    L = [BANNER.format(gen=GENERATOR, h=dhash), f"#ifndef {guard}", f"#define {guard}", ""]
    L += version_macros(tg.mp, dhash) + [""]
    L += [
        f"/* C API of the {plant.title}:",
        " * derived flatness maps, controllers and their certificates (C99, no heap, no",
        " * global mutable state, no stdio; every function is reentrant).",
        " *",
        f" * Every function has the form  int {tg.prefix}NAME(const {T} *in1, ..., {T} *out):",
        " * plain arrays in the documented order, runtime parameter and gain vectors,",
        " * status return. On a nonzero status NOTHING is written to out.",
        f" * {tg.prefix}NAME_batch(n, ...) evaluates n points (row-major, each argument has",
        " * n rows) and stores one status per point; it returns the number of failures.",
        " *",
        " * Vectors:",
    ]
    for a, k in used_kinds(specs):
        L.append(f" *   {a:8s} [{len(k)}] {k.doc}")
    L += [" */", ""]
    done = set()
    for _, k in used_kinds(specs):
        if k.size_macro not in done:
            done.add(k.size_macro)
            L.append(f"#define {k.size_macro} {len(k)}")
    L.append("")
    L.append("/* Status codes (the simulator's stop reasons use the same table) */")
    for name, val, doc in status_codes(plant):
        L.append(f"#define {name} {val} /* {doc} */")
    L.append("")
    L.append("/* Thresholds of the singular set */")
    for th in plant.thresholds():
        L.append(f"#define {tg.tp}{th.name} {prec.lit(th.value)} /* {th.doc} */")
    L.append("")
    L += ["/* umax of the fused stages: no voltage limit (umax NaN, <= 0 or subnormal is",
          f" * {tg.st('ERR_PARAM')}) */", "#include <math.h>",
          f"#define {tg.mp}NO_LIMIT INFINITY", ""]
    L += render_x_macro(specs, tg)
    for a, k in used_kinds(specs):
        vals = ", ".join(c_literal(prec, v, tg.mp) for v in _nominal(plant, a, k))
        L.append(f"#define {tg.tp}DEFAULT_{a} {{{vals}}}")
    L.append("")
    L += render_tick_x_macro(specs, tg)
    L.append("#ifdef __cplusplus\nextern \"C\" {\n#endif\n")
    for s in specs:
        outs = ", ".join(n for n, _ in s.outputs)
        L.append(f"/* {s.doc}\n * out[{s.n_out}] = ({outs})\n * Errors: "
                 + ", ".join(check_errors(s, tg)) + ". */")
        L.append(prototype(s, tg) + ";")
        L.append(batch_prototype(s, tg) + ";")
        L.append("")
    for r in tick_functions(specs):
        L.append(f"/* {tg.prefix}ref_{r.name} at the time t = ticks[0] * tick[0] s (uint32 ticks: "
                 "49.7 days at 1 ms),\n * the time never rounded to a single "
                 f"{T}; see docs/C_CONTRACT.md.\n * out[{len(_ref_outputs(specs, r))}] = "
                 f"({', '.join(_ref_outputs(specs, r))})\n * Errors: {tg.st('ERR_NULL')}, "
                 f"{tg.st('ERR_NONFINITE')}, {tg.st('ERR_PARAM')}, {tg.st('ERR_OVERFLOW')} "
                 "(the time is not representable). */")
        L.append(tick_prototype(r, tg) + ";")
        L.append("")
    L.append("#ifdef __cplusplus\n}\n#endif\n")
    L.append(f"#endif /* {guard} */")
    return "\n".join(L) + "\n"


def _ref_outputs(specs, ref) -> list[str]:
    (spec,) = [s for s in specs if s.name == f"ref_{ref.name}"]
    return [n for n, _ in spec.outputs]


def render_tick_x_macro(specs, tg: Target) -> list[str]:
    """The tick-count time entry points as an X-macro ``X(name, base, kind)``.

    ``name`` is ``<prefix>name(const uint32_t *ticks, const T *tick, const T *<kind>, T *out)``,
    ``base`` the function it evaluates (of FOR_EACH_FUNCTION), ``kind`` its parameter vector.
    """
    refs = tick_functions(specs)
    mp = tg.mp
    L = ["/* The tick-count time entry points:  X(name, base, kind): name(ticks, tick, kind,",
         " * out) is base(t, kind, out) at t = ticks[0] * tick[0] s (uint32 ticks). */",
         "#include <stdint.h>",
         f"#define {mp}NTICK {len(TICK)}",
         f"#define {mp}LEN_tick {mp}NTICK",
         f"#define {tg.tp}DEFAULT_tick {TICK.c_initializer(tg.prec)}",
         f"#define {mp}NTICK_FUNCTIONS {len(refs)}",
         f"#define {mp}FOR_EACH_TICK_FUNCTION(X) \\"]
    L += [f"  X(ref_{r.name}_ticks, ref_{r.name}, {r.name}) \\" for r in refs]
    L[-1] = L[-1][:-2]
    return L + [""]
