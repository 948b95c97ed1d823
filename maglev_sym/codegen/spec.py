"""What to generate: the C functions, their arguments, outputs and input checks.

This is the *specify* stage: it turns the symbolic derivation into a list of
:class:`FunctionSpec`.  Each argument has a *kind* that fixes its length and its
validity check in C; each function lists the domain checks its wrapper makes
before any output is written.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from .. import controllers, flatness, references
from ..model import PLANT_SYMBOLS, STATE, t, u

__all__ = ["ArgKind", "ARG_KINDS", "FunctionSpec", "function_specs", "CTRL_PLANT_SYMBOLS"]

#: the controller's own copy of the plant parameters (a model that may differ from the plant)
CTRL_PLANT_SYMBOLS = tuple(sp.Symbol(f"{s.name}_c", positive=True) for s in PLANT_SYMBOLS)
U_MAX = sp.Symbol("u_max", real=True)


def _stage(u_ctrl: sp.Expr, f: sp.Matrix) -> list[tuple[str, sp.Expr]]:
    """Fused RK4 stage: controller on its model parameters, limit, plant on the true ones."""
    u_model = u_ctrl.subs(dict(zip(PLANT_SYMBOLS, CTRL_PLANT_SYMBOLS)))
    u_applied = sp.Piecewise((sp.Min(sp.Max(u_model, -U_MAX), U_MAX), U_MAX > 0), (u_model, True))
    xdot = f.subs(u, u_applied)
    return [(f"xdot{i + 1}", xdot[i]) for i in range(3)] + [("u", u_applied)]


@dataclass(frozen=True)
class ArgKind:
    """A runtime input vector: its symbols, C doc and validity check."""

    name: str
    symbols: tuple
    doc: str
    check: str | None = None  # name of the C validity function, or None


ARG_KINDS = {
    "x": ArgKind("x", tuple(STATE), "state (x1 [rad], x2 [rad/s], x3 [A])"),
    "u": ArgKind("u", (u,), "coil voltage u [V]"),
    "F": ArgKind("F", tuple(flatness.FLAT), "flat coordinates (F1 [rad], F2 [rad/s], F3 [rad/s^2])"),
    "t": ArgKind("t", (t,), "time t [s]"),
    "ref": ArgKind("ref", tuple(controllers.REF),
                   "reference derivatives (x1*, x1*', x1*'', x1*''')"),
    "plant": ArgKind("plant", PLANT_SYMBOLS, "plant parameters (Ce, J, l, m, g, r, L, R), SI",
                     "maglev_valid_plant"),
    "nested": ArgKind("gains", controllers.NESTED_GAIN_SYMBOLS,
                      "nested-saturation gains (K, alpha, beta, omega)", "maglev_valid_nested"),
    "sliding": ArgKind("gains", controllers.SLIDING_GAIN_SYMBOLS,
                       "sliding-mode gains (W, lambda1, lambda2)", "maglev_valid_sliding"),
    "bezier": ArgKind("refp", references.BEZIER_SYMBOLS,
                      "Bezier reference parameters (x_i, x_f, t_i, t_f)", "maglev_valid_bezier"),
    "sine": ArgKind("refp", references.SINE_SYMBOLS,
                    "sine reference parameters (c, a, w)", None),
    "plant_ctrl": ArgKind("plant_ctrl", CTRL_PLANT_SYMBOLS,
                          "plant parameters the controller uses (Ce, J, l, m, g, r, L, R), SI",
                          "maglev_valid_plant"),
    "umax": ArgKind("umax", (U_MAX,), "voltage limit |u| <= umax [V]; umax <= 0: no limit"),
}


@dataclass
class FunctionSpec:
    """One public C function ``int maglev_<name>(inputs..., double *out)``.

    ``outputs`` are written to ``out`` on success; ``aux`` are computed by the same
    kernel and used only by the wrapper's checks (``low_gain`` needs ``p``,
    ``domain`` needs ``Wm``).  ``checks`` lists wrapper checks in order:
    ``gap:<arg>`` (|sin(arg[0])| >= MAGLEV_SIN_MIN), ``low_gain`` (|p| >= MAGLEV_P_MIN),
    ``domain`` (Wm >= 0: a real current exists).
    """

    name: str
    doc: str
    args: list[str]
    outputs: list[tuple[str, sp.Expr]]
    aux: list[tuple[str, sp.Expr]] = field(default_factory=list)
    checks: list[str] = field(default_factory=list)

    def __post_init__(self):
        # the gap check uses the kernel's own sin(x1) (an aux output), so sin is evaluated
        # once per call; the kernel may then divide by ~0 under IEC 60559 arithmetic
        # (C99 Annex F) before the wrapper discards the result with MAGLEV_ERR_SINGULAR
        for c in self.checks:
            if c.startswith("gap:") and not any(n == "sin_gap" for n, _ in self.aux):
                angle = ARG_KINDS[c.split(":")[1]].symbols[0]
                self.aux.insert(0, ("sin_gap", sp.sin(angle)))

    @property
    def n_out(self) -> int:
        return len(self.outputs)

    def arg_kinds(self) -> list[ArgKind]:
        return [ARG_KINDS[a] for a in self.args]

    def all_exprs(self) -> list[sp.Expr]:
        return [e for _, e in self.outputs] + [e for _, e in self.aux]


def function_specs() -> list[FunctionSpec]:
    """The derivation, as the list of functions to generate (the *specify* stage)."""
    from ..model import vector_field

    f = vector_field()
    F = flatness.flat_map()
    inv = flatness.flat_inverse(1)
    h, p = flatness.h_state(), flatness.p_state()
    nested = controllers.nested_saturation()
    sliding = controllers.sliding_mode()
    lyap = controllers.lyapunov_nested()
    surf = controllers.sliding_surface()
    bez = references.bezier()
    sin_ = references.sine()
    lyap_names = ["q1", "q2", "q3", "V1", "V2", "V3", "V", "V1dot", "V2dot", "V3dot", "Vdot"]
    # domain check of the inverse on the very radicand the output takes the root of
    # (J (F3 + alpha2 cos F1)), so that rounding cannot pass the check and then give NaN
    radicands = [a.base for a in inv[2].atoms(sp.Pow)
                 if a.exp == sp.Rational(1, 2) and a.base.has(flatness.F3s)]
    assert len(radicands) == 1, inv[2]
    Wm_flat = radicands[0]
    return [
        FunctionSpec("plant_rhs", "Plant vector field (1): xdot = f(x, u).",
                     ["x", "u", "plant"], [(f"xdot{i + 1}", f[i]) for i in range(3)],
                     checks=["gap:x"]),
        FunctionSpec("flat_map", "Flat coordinates (2): F = (x1, x2, x2').",
                     ["x", "plant"], [(f"F{i + 1}", F[i]) for i in range(3)], checks=["gap:x"]),
        FunctionSpec("flat_inverse", "Inverse (3) of the flat map, branch x3 >= 0.",
                     ["F", "plant"], [(f"x{i + 1}", inv[i]) for i in range(3)],
                     aux=[("Wm", Wm_flat)], checks=["gap:F", "domain"]),
        FunctionSpec("h_p", "Drift h(x) and input gain p(x) of F3' = h + p u (state form).",
                     ["x", "plant"], [("h", h), ("p", p)], checks=["gap:x"]),
        FunctionSpec("ref_bezier", "Rest-to-rest reference and derivatives up to the third.",
                     ["t", "bezier"], [(f"d{k}", bez[k]) for k in range(4)]),
        FunctionSpec("ref_sine", "Sinusoidal reference and derivatives up to the third.",
                     ["t", "sine"], [(f"d{k}", sin_[k]) for k in range(4)]),
        FunctionSpec("nested", "Nested-saturation controller (8), (10), (13), (16): voltage u.",
                     ["x", "ref", "plant", "nested"], [("u", nested["u"])],
                     aux=[("p", nested["p"])], checks=["gap:x", "low_gain"]),
        FunctionSpec("sliding", "Sliding-mode controller (33): voltage u.",
                     ["x", "ref", "plant", "sliding"], [("u", sliding["u"])],
                     aux=[("p", sliding["p"])], checks=["gap:x", "low_gain"]),
        FunctionSpec("nested_lyapunov",
                     "q, V1, V2, V3, V and their derivatives along the closed loop.",
                     ["x", "ref", "plant", "nested"], [(n, lyap[n]) for n in lyap_names],
                     aux=[("p", nested["p"])], checks=["gap:x", "low_gain"]),
        FunctionSpec("sliding_surface", "Sliding variable sigma and sigma' along the closed loop.",
                     ["x", "ref", "plant", "sliding"],
                     [("sigma", surf["sigma"]), ("sigma_dot", surf["sigma_dot"])],
                     aux=[("p", sliding["p"])], checks=["gap:x", "low_gain"]),
        # fused closed-loop stages for simulators: sin/cos and common terms computed once
        FunctionSpec("stage_nested", "One closed-loop RK4 stage, nested saturation: "
                     "xdot = f(x, clip(u)) with u from the controller's model parameters.",
                     ["x", "ref", "plant", "plant_ctrl", "nested", "umax"],
                     _stage(nested["u"], f),
                     aux=[("p", nested["p"].subs(dict(zip(PLANT_SYMBOLS, CTRL_PLANT_SYMBOLS))))],
                     checks=["gap:x", "low_gain"]),
        FunctionSpec("stage_sliding", "One closed-loop RK4 stage, sliding mode (see stage_nested).",
                     ["x", "ref", "plant", "plant_ctrl", "sliding", "umax"],
                     _stage(sliding["u"], f),
                     aux=[("p", sliding["p"].subs(dict(zip(PLANT_SYMBOLS, CTRL_PLANT_SYMBOLS))))],
                     checks=["gap:x", "low_gain"]),
    ]
