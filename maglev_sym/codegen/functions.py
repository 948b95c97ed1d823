"""What to generate: the list of C functions of a plant (the *specify* stage).

It turns a plant's derivation, the registered controllers and the references into a list
of :class:`~maglev_sym.codegen.function_spec.FunctionSpec`; each function lists its
argument kinds (:mod:`.kinds`), its outputs and the domain checks its wrapper makes
before any output is written.
"""

from __future__ import annotations

from functools import cache

from ..controllers import controllers
from ..plants import default_plant
from ..references import DERIVATIVE_NAMES, REFERENCES
from ..symbolic.flatness import derive
from .function_spec import FunctionSpec, clip, stage_outputs, state_outputs
from .kinds import ctrl_plant_symbols, state_key
from .limits import limited_specs

__all__ = ["function_specs"]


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
                        [(DERIVATIVE_NAMES[k], ders[k]) for k in range(len(ders))]))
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
    return out + limited_specs(plant, controllers().values(), laws, zdots)

