"""Print a CasADi SX function as one self-contained, static C function.

CasADi's own CodeGenerator emits external helpers, unused parameters and,
with ``casadi_real=float``, double literals and double libm calls.  Printing
the SX algorithm ourselves gives C99 that compiles under ``-pedantic -Wall
-Wextra -Werror``, has no global state and can be printed in single precision
(``f`` literals, ``sinf``...).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

__all__ = ["Precision", "DOUBLE", "FLOAT", "print_kernel", "Guard", "print_guarded_kernel",
           "finite_expr"]


@dataclass(frozen=True)
class Precision:
    """How to spell the scalar type, literals and libm calls."""

    ctype: str
    suffix: str  # literal suffix
    fsuffix: str  # libm function suffix

    def lit(self, value: float) -> str:
        if value != value or value in (float("inf"), float("-inf")):
            raise ValueError(f"non-finite constant {value!r} in generated code")
        text = repr(float(value))
        if "e" not in text and "." not in text:
            text += ".0"
        return f"{text}{self.suffix}" if not text.startswith("-") else f"({text}{self.suffix})"

    def fn(self, name: str) -> str:
        return name + self.fsuffix


DOUBLE = Precision("double", "", "")
FLOAT = Precision("float", "f", "f")


def _op_names():
    return {getattr(ca, n): n[3:] for n in dir(ca) if n.startswith("OP_")}


def print_kernel(f: ca.Function, name: str, arg_names: list[str], prec: Precision = DOUBLE,
                 storage: str = "static") -> str:
    """C source of ``static void name(const T *arg0, ..., T *out)`` evaluating ``f``.

    ``f`` must be an SX function with vector inputs and a single vector output;
    ``storage`` is what precedes ``void`` (e.g. ``static inline`` or a macro of it, for
    a kernel called from a hot loop).
    """
    if f.n_out() != 1:
        raise ValueError("kernel functions must have exactly one (vector) output")
    ops = _op_names()
    T = prec.ctype
    lines = []
    nw = f.sz_w()
    params = ", ".join(f"const {T} *{a}" for a in arg_names) + f", {T} *out"
    lines.append(f"{storage} void {name}({params})")
    lines.append("{")
    for i in range(nw):  # one declaration per line (MISRA C:2012 rule 12.3 as cppcheck reads it)
        lines.append(f"  {T} w{i};")
    used = {f.instruction_input(k)[0] for k in range(f.n_instructions())
            if ops[f.instruction_id(k)] == "INPUT"}
    for i, arg in enumerate(arg_names):
        if i not in used:
            lines.append(f"  (void){arg};")
    flags: set[int] = set()
    for k in range(f.n_instructions()):
        lines.append("  " + _instruction(f, k, ops, arg_names, prec, flags))
    lines.append("}")
    return "\n".join(lines) + "\n"


def _instruction(f: ca.Function, k: int, ops: dict, arg_names: list[str], prec: Precision,
                 flags: set[int]) -> str:
    """C statement of instruction ``k`` of ``f`` (no indentation).

    ``flags`` holds the work variables that hold a flag (exactly 0 or 1, the result of a
    comparison or of a logical operation): conditions are tested as flag > 0.5, never
    with ==/!=; it is updated.
    """
    z = prec.lit(0.0)
    one = prec.lit(1.0)
    half = prec.lit(0.5)

    def flag(j: int) -> str:
        if j not in flags:
            raise NotImplementedError("condition is not a comparison result; cannot print it "
                                      "without a floating-point equality test")
        return f"(w{j} > {half})"

    op = ops[f.instruction_id(k)]
    i_in = f.instruction_input(k)
    i_out = f.instruction_output(k)
    a = [f"w{j}" for j in i_in]
    o = f"w{i_out[0]}" if op != "OUTPUT" else None
    if op == "INPUT":
        return f"{o} = {arg_names[i_in[0]]}[{i_in[1]}];"
    if op == "OUTPUT":
        return f"out[{i_out[1]}] = w{i_in[0]};"
    if op == "CONST":
        rhs = prec.lit(f.instruction_constant(k))
    elif op == "ASSIGN":
        rhs = a[0]
    elif op in ("ADD", "SUB", "MUL", "DIV"):
        sym = {"ADD": "+", "SUB": "-", "MUL": "*", "DIV": "/"}[op]
        rhs = f"{a[0]} {sym} {a[1]}"
    elif op == "NEG":
        rhs = f"-{a[0]}"
    elif op == "SQ":
        rhs = f"{a[0]} * {a[0]}"
    elif op == "TWICE":
        rhs = f"{a[0]} + {a[0]}"
    elif op == "INV":
        rhs = f"{one} / {a[0]}"
    elif op in ("SQRT", "SIN", "COS", "TAN", "EXP", "LOG", "FABS"):
        rhs = f"{prec.fn(op.lower())}({a[0]})"
    elif op in ("POW", "CONSTPOW"):
        rhs = f"{prec.fn('pow')}({a[0]}, {a[1]})"
    elif op in ("FMIN", "FMAX"):
        # a compare-select instead of a libm call (inputs are checked finite; NaN
        # results are caught by the output check); a*_min / a*_max in one instruction
        cmp = "<" if op == "FMIN" else ">"
        rhs = f"({a[0]} {cmp} {a[1]}) ? {a[0]} : {a[1]}"
    elif op == "SIGN":
        rhs = f"({a[0]} < {z}) ? -{one} : (({a[0]} > {z}) ? {one} : {z})"
    elif op in ("LT", "LE"):
        sym = {"LT": "<", "LE": "<="}[op]
        rhs = f"({a[0]} {sym} {a[1]}) ? {one} : {z}"
    elif op == "NOT":
        rhs = f"{flag(i_in[0])} ? {z} : {one}"
    elif op == "AND":
        rhs = f"({flag(i_in[0])} && {flag(i_in[1])}) ? {one} : {z}"
    elif op == "OR":
        rhs = f"({flag(i_in[0])} || {flag(i_in[1])}) ? {one} : {z}"
    elif op == "IF_ELSE_ZERO":
        rhs = f"{flag(i_in[0])} ? {a[1]} : {z}"
    else:
        raise NotImplementedError(f"CasADi operation OP_{op} is not supported by the printer")
    if op in ("LT", "LE", "NOT", "AND", "OR"):
        flags.add(i_out[0])
    else:
        flags.discard(i_out[0])
    return f"{o} = {rhs};"


@dataclass(frozen=True)
class Guard:
    """A domain check made inside a guarded kernel, before anything that depends on it.

    ``index``: the kernel output (an aux value) it tests; ``fails``: C condition on that
    value's variable, ``{w}`` standing for it, true when the check fails (None: no check,
    the value is only computed and, with ``write_guards``, written first); ``status``: the
    C macro the kernel then returns.
    """

    index: int
    fails: str | None
    status: str


def print_guarded_kernel(f: ca.Function, name: str, arg_names: list[str], guards: list[Guard],
                         ok: str, prec: Precision = DOUBLE, storage: str = "static",
                         write_guards: bool = False) -> str:
    """C source of ``static int name(const T *arg0, ..., T *out)``: ``f`` with its checks.

    The instructions each guard's value depends on are evaluated first, then the check;
    only if it passes are the instructions of the next guard, and finally the rest,
    evaluated.  So no division by ~0 and no square root of a negative number that a check
    exists for is ever executed (no FE_DIVBYZERO / FE_INVALID flag, no errno, no libm
    call on the target) on the inputs that check rejects.  The kernel returns the status
    of the first failing guard (nothing written to ``out``) or ``ok``, with every output
    of ``f`` written.  The work variables are single-assignment (CasADi
    ``live_variables`` off), so that instructions can be regrouped.  A later guard whose
    value is an input element itself (no instruction but its load: the current bound of
    the ``*_limited`` functions) is chained to the previous check as ``else if``, its
    load made before that check (not with ``write_guards``).

    Parameters
    ----------
    f : casadi.Function
        SX function with vector inputs and one vector output.
    name : str
        C name of the kernel.
    arg_names : list of str
        C names of the inputs.
    guards : list of Guard
        The checks, in the order they are made.
    ok : str
        The C macro of success.
    prec : Precision, optional
        Scalar type of the kernel.
    storage : str, optional
        What precedes ``int`` (the simulator's ``static inline`` macro).
    write_guards : bool, optional
        Write each guard's value to its output as soon as it is computed (before its
        check): a caller that tests those outputs itself (the simulator's loop, whose
        stop-reason order puts other checks first) then sees them on failure too.  The
        other outputs are written only if every check passes.

    Returns
    -------
    str
        The C function.
    """
    if f.n_out() != 1:
        raise ValueError("kernel functions must have exactly one (vector) output")
    ins = f.sx_in()
    g = ca.Function(f.name(), ins, f.call(ins), {"live_variables": False})
    ops = _op_names()
    segments, chained, source = _guard_segments(g, ops, guards, write_guards)
    T = prec.ctype
    params = ", ".join(f"const {T} *{a}" for a in arg_names) + f", {T} *out"

    def decls(seg, ind):  # each variable in the block that assigns it (cppcheck variableScope)
        return [f"{ind}{T} w{g.instruction_output(k)[0]};" for k in seg
                if ops[g.instruction_id(k)] != "OUTPUT"]

    def instructions(seg, ind):
        return [ind + _instruction(g, k, ops, arg_names, prec, flags) for k in seg]

    early = {gd.index for gd in guards} if write_guards else set()
    if early:  # the guards' OUTPUT instructions: replaced by the early writes
        segments[-1] = [k for k in segments[-1] if ops[g.instruction_id(k)] != "OUTPUT"
                        or g.instruction_output(k)[1] not in early]
    lines = [f"{storage} int {name}({params})", "{", *decls(segments[0], "  "), "  int status;"]
    used = {g.instruction_input(k)[0] for k in range(g.n_instructions())
            if ops[g.instruction_id(k)] == "INPUT"}
    lines += [f"  (void){arg};" for i, arg in enumerate(arg_names) if i not in used]
    flags: set[int] = set()
    ind = "  "
    opened = 0
    for i, (seg, gd) in enumerate(zip(segments, guards)):
        lines += instructions(seg, ind)
        if write_guards:
            lines.append(f"{ind}out[{gd.index}] = w{source[gd.index]};")
        if gd.fails is None:  # written early only (for a caller that reads it on failure)
            lines += decls(segments[i + 1], ind)
            continue
        cond = gd.fails.format(w=f"w{source[gd.index]}")
        lines.append(f"{ind}}} else if ({cond}) {{" if chained[i] else f"{ind}if ({cond}) {{")
        lines.append(f"{ind}  status = {gd.status};")
        if i + 1 < len(guards) and chained[i + 1]:
            continue
        lines.append(f"{ind}}} else {{")
        ind += "  "
        opened += 1
        lines += decls(segments[i + 1], ind)
    lines += instructions(segments[-1], ind)
    lines.append(f"{ind}status = {ok};")
    for _ in range(opened):
        ind = ind[:-2]
        lines.append(f"{ind}}}")
    lines += ["  return status;", "}"]
    return "\n".join(lines) + "\n"


def _guard_segments(g: ca.Function, ops, guards: list[Guard], write_guards: bool
                    ) -> tuple[list[list[int]], list[bool], dict]:
    """The instructions of ``g`` grouped by the guard that first needs them.

    Returns ``(segments, chained, source)``: one list of instruction indices per guard
    (those its value depends on that no earlier guard needed) and a last one (the rest,
    and the outputs); for each guard whether it is chained to the previous check as
    ``else if`` (its value needs only input loads, which then join the previous
    segment; never with ``write_guards``); and output index -> the work variable
    written to it.
    """
    n = g.n_instructions()
    producer, source = {}, {}
    for k in range(n):
        if ops[g.instruction_id(k)] == "OUTPUT":
            source[g.instruction_output(k)[1]] = g.instruction_input(k)[0]
        else:
            producer[g.instruction_output(k)[0]] = k

    def closure(w: int, into: set) -> None:
        stack = [w]
        while stack:
            k = producer[stack.pop()]
            if k not in into:
                into.add(k)
                if ops[g.instruction_id(k)] != "INPUT":
                    stack.extend(g.instruction_input(k))

    done: set[int] = set()
    segments = []
    for gd in guards:
        need: set[int] = set()
        closure(source[gd.index], need)
        segments.append(sorted(need - done))
        done |= need
    segments.append([k for k in range(n) if k not in done])  # the rest, and the outputs
    # a later guard whose value needs only input loads (a state element itself, as the
    # current bound of the *_limited functions) joins the previous check as `else if`,
    # its loads made before that check: one more branch, not one more nesting level of
    # the whole kernel (clang-tidy's cognitive complexity); not with write_guards
    chained = [i > 0 and not write_guards and all(
        ops[g.instruction_id(k)] == "INPUT" for k in segments[i]) for i in range(len(guards))]
    for i in range(len(guards) - 1, 0, -1):
        if chained[i]:
            segments[i - 1] += segments[i]
            segments[i] = []
    return segments, chained, source


def finite_expr(v: str, n, always: str = "1") -> str:
    """C condition: ``v[i]`` finite for every index i, as one NaN test.

    v - v is +0 for a finite v, NaN for an infinite or NaN one; a sum of +0 and NaN terms
    cannot overflow.

    Parameters
    ----------
    v : str
        The C array.
    n : int or iterable of int
        The indices (an int: ``range(n)``).
    always : str, optional
        The condition when there is nothing to test.

    Returns
    -------
    str
        The C condition.
    """
    idx = range(n) if isinstance(n, int) else list(n)
    if not idx:
        return always
    terms = " + ".join(f"({v}[{i}] - {v}[{i}])" for i in idx)
    return f"(isnan({terms}) == 0)"
