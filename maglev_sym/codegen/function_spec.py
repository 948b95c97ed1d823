"""One function to generate (:class:`FunctionSpec`), and the pieces of the laws every
function list shares: the voltage clip, a stateful controller's z', the fused RK4 stage.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from ..plants import default_plant
from .kinds import U_MAX, ArgKind, arg_kinds, ctrl_plant_symbols
from .sympy_fast import rename

__all__ = ["FunctionSpec", "clip", "state_outputs", "stage_outputs"]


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


