"""What to generate: the C functions, their arguments, outputs and input checks.

This is the *specify* stage: it turns a plant's derivation, the registered controllers
and the references into a list of :class:`FunctionSpec`.  Each argument has a *kind*
(:class:`ArgKind`, made from a declared :class:`~maglev_sym.spec.vectors.Vector`) that
fixes its length, its C size macro and its validator; each function lists the domain
checks its wrapper makes before any output is written.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import sympy as sp

from ..controllers import REF, controllers
from ..plants import default_plant
from ..references import REFERENCES, t
from ..spec.vectors import Field, Vector
from ..symbolic.flatness import derive
from .sympy_fast import rename

__all__ = ["ArgKind", "arg_kinds", "FunctionSpec", "function_specs", "ctrl_plant_symbols",
           "U_MAX", "stage_outputs", "state_key", "state_vector"]

U_MAX = sp.Symbol("u_max", real=True)
#: the voltage limit of the fused stages: a positive normal number, or +inf for none
#: (``<PREFIX>NO_LIMIT``); NaN, 0, negative and subnormal limits are invalid (ERR_PARAM)
UMAX = Vector("umax", "umax", "voltage limit |u| <= umax [V]; +inf (NO_LIMIT): no limit", [
    Field("u_max", 20.0, "V", "voltage limit |u| <= u_max; +inf: no limit", positive=True,
          symbol=U_MAX, infinite=True)])


def ctrl_plant_symbols(plant) -> tuple[sp.Symbol, ...]:
    """The controller's own copy of the plant parameters (a model that may differ)."""
    return tuple(sp.Symbol(f"{s.name}_c", positive=True) for s in plant.params.symbols)


def state_key(controller) -> str:
    """The argument kind of a controller's state: ``x``, or ``xa_<name>`` (the augmented
    state (x, z)) for a controller with internal states."""
    return f"xa_{controller.name}" if controller.states else "x"


def state_vector(plant, controller) -> Vector:
    """The augmented state (x, z) of a controller with internal states (z0 = 0)."""
    fields = list(plant.state) + [Field(z.name, 0.0, z.unit, z.doc, symbol=z.symbol)
                                  for z in controller.states]
    return Vector(state_key(controller), "xa", "augmented state (" + ", ".join(
        f"{f.name} [{f.unit}]" for f in fields) + f"): plant state and {controller.name}'s "
        "internal states", fields, validated=False)


@dataclass(frozen=True, eq=False)
class ArgKind:
    """A runtime input vector of the C API: its C name, symbols, doc, size macro, validator."""

    key: str
    name: str
    symbols: tuple
    doc: str
    size_macro: str
    vector: Vector | None = None
    check: str | None = None  # C validator suffix (``valid_<check>``), or None

    def __len__(self) -> int:
        return len(self.symbols)


@cache
def arg_kinds(plant=None) -> dict[str, ArgKind]:
    """Every argument kind of ``plant``'s API, by key (``x``, ``plant``, ``nested``...)."""
    plant = plant or default_plant()
    d = derive(plant)
    mp = plant.macro_prefix
    xv = plant.state_vector()

    def kind(key, vec, name=None, macro=None, doc=None, symbols=None):
        return ArgKind(key, name or vec.c_arg, tuple(symbols or vec.symbols), doc or vec.doc,
                       macro or f"{mp}N{vec.name.upper()}", vec,
                       vec.name if vec.validated else None)

    flat_doc = "flat coordinates (" + ", ".join(
        f"F{i + 1} [{u}]" for i, u in enumerate(plant.flat_units)) + ")"
    kinds = {
        "x": ArgKind("x", "x", plant.state_symbols, xv.doc, f"{mp}NX", xv),
        "u": ArgKind("u", "u", (plant.u,), f"{plant.input.doc} {plant.input.symbol} "
                     f"[{plant.input.unit}]", f"{mp}NU"),
        "F": ArgKind("F", "F", tuple(d.FLAT), flat_doc, f"{mp}NX"),
        "t": ArgKind("t", "t", (t,), "time t [s]", f"{mp}NT"),
        "ref": ArgKind("ref", "ref", tuple(REF[:plant.n + 1]),
                       "reference derivatives (y*, y*', y*'', y*''')", f"{mp}NREF"),
        "plant": kind("plant", plant.params),
        "plant_ctrl": kind("plant_ctrl", plant.params, name="plant_ctrl",
                           symbols=ctrl_plant_symbols(plant),
                           doc=plant.params.doc.replace("plant parameters",
                                                        "plant parameters the controller uses")),
        "umax": kind("umax", UMAX, macro=f"{mp}NU"),
    }
    from .limits import LIMITS_KEY, limits_vector  # the runtime limits (codegen/limits.py)

    kinds[LIMITS_KEY] = kind(LIMITS_KEY, limits_vector(plant))
    for ref in REFERENCES.values():
        kinds[ref.name] = kind(ref.name, ref.vector)
    for c in controllers().values():
        kinds[c.name] = kind(c.name, c.gains)
        if c.states:
            key = state_key(c)
            kinds[key] = kind(key, state_vector(plant, c), macro=f"{mp}NXA_{c.name.upper()}")
    return kinds


@dataclass
class FunctionSpec:
    """One public C function ``int <prefix><name>(inputs..., T *out)``.

    ``outputs`` are written to ``out`` on success; ``aux`` are computed by the same
    kernel and used only by the wrapper's checks (``low_gain`` needs ``p``,
    ``domain`` needs ``Wm``).  ``checks`` lists wrapper checks in order:
    ``gap:<arg>`` (|gap(arg)| >= <PREFIX>SIN_MIN), ``low_gain`` (|p| >= <PREFIX>P_MIN),
    ``domain`` (Wm >= 0: a real current exists).
    """

    name: str
    doc: str
    args: list[str]
    outputs: list[tuple[str, sp.Expr]]
    aux: list[tuple[str, sp.Expr]] = field(default_factory=list)
    checks: list[str] = field(default_factory=list)
    kinds: dict = field(default_factory=dict, repr=False)
    plant: object = field(default=None, repr=False)

    def __post_init__(self):
        plant = self.plant or default_plant()
        self.plant = plant
        if not self.kinds:
            self.kinds = arg_kinds(plant)
        # the gap check uses the kernel's own gap value (an aux output), so sin is evaluated
        # once per call; the checked API's kernel makes the check before anything that
        # depends on it (c_printer.print_guarded_kernel): no division by ~0 on rejection
        for c in self.checks:
            if c.startswith("gap:") and not any(n == "gap" for n, _ in self.aux):
                arg = self.kinds[c.split(":")[1]]
                gap = plant.gap.subs(dict(zip(plant.state_symbols[:-1], arg.symbols[:-1])))
                self.aux.insert(0, ("gap", gap))

    @property
    def n_out(self) -> int:
        return len(self.outputs)

    def arg_kinds(self) -> list[ArgKind]:
        return [self.kinds[a] for a in self.args]

    def all_exprs(self) -> list[sp.Expr]:
        return [e for _, e in self.outputs] + [e for _, e in self.aux]


def clip(u: sp.Expr) -> sp.Expr:
    """The voltage limit: u clipped to [-u_max, u_max] (u_max = +inf: no limit).

    Built unevaluated: the arguments are stored in SymPy's canonical order, as the
    evaluated ``Min``/``Max`` store them, but without the comparisons of ``u`` against
    ``-u_max`` and ``u_max`` (``factor_terms`` of the whole law: seconds per controller)
    that could only drop an argument; the expression is the clip either way.  A number
    ``u``, or a ``u`` that is itself a ``Min``/``Max`` (which evaluation would flatten), is
    evaluated.
    """
    u = sp.sympify(u)
    if u.is_number or isinstance(u, (sp.Min, sp.Max)):
        return sp.Min(sp.Max(u, -U_MAX), U_MAX)
    return sp.Min(sp.Max(u, -U_MAX, evaluate=False), U_MAX, evaluate=False)


def state_outputs(controller, derivation, law) -> list[tuple[str, sp.Expr]]:
    """A stateful controller's z' (``zdot<i>``), on the parameters of ``law``."""
    zdot = controller.dynamics(derivation, law, clip(law.u), U_MAX)
    return [(f"{z.name}dot", e) for z, e in zip(controller.states, zdot)]


def stage_outputs(plant, u_ctrl: sp.Expr, zdot=()) -> list[tuple[str, sp.Expr]]:
    """Fused RK4 stage: controller on its model parameters, voltage limit, plant on the true ones.

    The outputs are x', then the controller states' z' (``zdot``: (name, expr) on the
    plant's symbols, evaluated on the controller's model parameters), then u.
    """
    f = plant.vector_field()
    cp = dict(zip(plant.params.symbols, ctrl_plant_symbols(plant)))
    u_model = rename(u_ctrl, cp)
    u_applied = clip(u_model)  # U_MAX = +inf: no limit
    xdot = f.subs(plant.u, u_applied)
    # symbols for symbols, unevaluated: re-evaluating the Min/Max and Abs of a z' (its
    # anti-windup condition) after the substitution costs minutes and changes nothing
    with sp.evaluate(False):
        zdot_model = [(n, e.xreplace(cp)) for n, e in zdot]
    return ([(f"xdot{i + 1}", xdot[i]) for i in range(plant.n)]
            + zdot_model + [("u", u_applied)])


@cache
def function_specs(plant=None) -> list[FunctionSpec]:
    """The derivation, as the list of functions to generate (the *specify* stage).

    Cached per plant: callers must not mutate the returned specs.
    """
    plant = plant or default_plant()
    d = derive(plant)
    n = plant.n
    f = plant.vector_field()
    inv = d.flat_inverse(1)

    def spec(*a, **k):
        return FunctionSpec(*a, plant=plant, **k)

    out = [
        spec("plant_rhs", "Plant vector field: xdot = f(x, u).", ["x", "u", "plant"],
             [(f"xdot{i + 1}", f[i]) for i in range(n)], checks=["gap:x"]),
        spec("flat_map", "Flat coordinates F = (y, y', y'') (Lie derivatives of the flat output).",
             ["x", "plant"], [(f"F{i + 1}", d.flat_map[i]) for i in range(n)], checks=["gap:x"]),
        # domain check on the very radicand the output takes the root of, so that
        # rounding cannot pass the check and then give NaN
        spec("flat_inverse", "Inverse of the flat map, branch x3 >= 0.", ["F", "plant"],
             [(f"x{i + 1}", inv[i]) for i in range(n)], aux=[("Wm", d.radicand())],
             checks=["gap:F", "domain"]),
        spec("h_p", "Drift h(x) and input gain p(x) of F3' = h + p u (state form).",
             ["x", "plant"], [("h", d.h_state), ("p", d.p_state)], checks=["gap:x"]),
    ]
    for ref in REFERENCES.values():
        ders = ref.derivatives()
        out.append(spec(f"ref_{ref.name}", f"{ref.class_name.replace('Reference', '')} "
                        "reference and derivatives up to the third.", ["t", ref.name],
                        [(f"d{k}", ders[k]) for k in range(len(ders))]))
    laws = {c.name: c.derive(d) for c in controllers().values()}
    zdots = {c.name: state_outputs(c, d, laws[c.name]) for c in controllers().values()
             if c.states}
    for c in controllers().values():
        xk = state_key(c)
        if c.states:
            # a stateful controller: z', for firmware that integrates z itself, and the
            # clipped voltage last (it needs the limit for its anti-windup; u is the last
            # output of every function with a limit, as in the stages)
            out.append(spec(c.name, c.doc, [xk, "ref", "plant", c.name, "umax"],
                            zdots[c.name] + [("u", clip(laws[c.name].u))],
                            aux=[("p", laws[c.name].p)], checks=[f"gap:{xk}", "low_gain"]))
        else:
            out.append(spec(c.name, c.doc, ["x", "ref", "plant", c.name],
                            [("u", laws[c.name].u)],
                            aux=[("p", laws[c.name].p)], checks=["gap:x", "low_gain"]))
    for c in controllers().values():
        xk = state_key(c)
        cert = c.certificate(d, laws[c.name])
        out.append(spec(c.certificate_name, c.certificate_doc, [xk, "ref", "plant", c.name],
                        list(cert.items()), aux=[("p", laws[c.name].p)],
                        checks=[f"gap:{xk}", "low_gain"]))
    cp = dict(zip(plant.params.symbols, ctrl_plant_symbols(plant)))
    for c in controllers().values():
        xk = state_key(c)
        # fused closed-loop stages for simulators: sin/cos and common terms computed once
        out.append(spec(f"stage_{c.name}", f"One closed-loop RK4 stage, {c.title}: "
                        "xdot = f(x, clip(u)) with u from the controller's model parameters"
                        + (" (and its states' z')." if c.states else "."),
                        [xk, "ref", "plant", "plant_ctrl", c.name, "umax"],
                        stage_outputs(plant, laws[c.name].u, zdots.get(c.name, ())),
                        aux=[("p", laws[c.name].p.subs(cp))], checks=[f"gap:{xk}", "low_gain"]))
    from .limits import limited_specs  # <ctrl>_limited: the runtime limits (codegen/limits.py)

    return out + limited_specs(plant, controllers().values(), laws, zdots)

