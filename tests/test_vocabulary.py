"""The SymPy vocabulary of the generated code (maglev_sym/spec/vocabulary.py): every word is
translated to CasADi faithfully, printed in C and compiled, and evaluated by the parity
tests' rounding-scale evaluator; anything else is refused before code generation, naming
the construct and the controller (docs/EXTENDING.md, 'What a law may use')."""

from __future__ import annotations

import subprocess

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from tolerances import rounding_scale

from maglev_sym.codegen.c_printer import print_kernel
from maglev_sym.codegen.function_spec import FunctionSpec
from maglev_sym.codegen.sympy_to_casadi import build_casadi_function, to_casadi
from maglev_sym.controllers import ControlLaw, controllers, tracking_errors
from maglev_sym.controllers.base import Controller
from maglev_sym.plants import get_plant
from maglev_sym.spec.vocabulary import VOCABULARY, UnsupportedExpressionError, unsupported
from maglev_sym.symbolic.flatness import derive

a, b = sp.symbols("a b", real=True)
#: one expression using every word of the vocabulary (and pi, a Rational, a Float)
EVERY_WORD = (sp.Min(sp.Max(a, -1), 1) + sp.sign(b) * sp.Abs(a) ** 3 / b**2 + sp.sqrt(b**2 + 1)
              - sp.sin(a) * sp.cos(b) ** -2 + (b**2 + 1) ** sp.Rational(3, 2) / sp.pi
              + sp.Piecewise((a, a < b), (b, a <= 2 * b), (-a, b > 1), (2.5, b >= -1), (0, True))
              + sp.Rational(1, 3) * a)
POINTS = ((0.3, -2.0), (-1.7, 0.5), (2.5, 3.0), (1.5, 0.9), (-0.4, -0.3))


def test_the_example_uses_every_word():
    used = {type(n) for n in sp.preorder_traversal(EVERY_WORD)}
    used |= {type(c) for n in sp.preorder_traversal(EVERY_WORD) if isinstance(n, sp.Piecewise)
             for _, c in n.args}
    assert {w.cls for w in VOCABULARY} <= used
    assert unsupported([EVERY_WORD]) == []
    assert unsupported([sp.diff(sp.Abs(a), a)]) == []  # Abs differentiates to sign: fine


def test_every_word_translates_prints_and_evaluates(tmp_path):
    """CasADi and the rounding-scale evaluator equal lambdify; the C printer prints the
    kernel and it compiles warning-free (kills a word the pipeline cannot carry)."""
    A, B = ca.SX.sym("a"), ca.SX.sym("b")
    f = ca.Function("f", [ca.vertcat(A, B)], [to_casadi(EVERY_WORD, {a: A, b: B})])
    g = sp.lambdify([a, b], EVERY_WORD, modules="numpy")
    for va, vb in POINTS:
        want = g(va, vb)
        assert float(f([va, vb])) == pytest.approx(want, rel=1e-14)
        value, _ = rounding_scale(EVERY_WORD, {a: np.array([va]), b: np.array([vb])})
        assert value[0] == pytest.approx(want, rel=1e-14)
    src = tmp_path / "k.c"
    src.write_text("#include <math.h>\n" + print_kernel(f, "k", ["ab"]) +
                   "void use(const double *ab, double *out);\n"
                   "void use(const double *ab, double *out) { k(ab, out); }\n")
    res = subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-c", str(src), "-o",
                          str(tmp_path / "k.o")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def _probe(law):
    """A controller declared with ``law`` (the nested gains), not registered."""
    nested = controllers()["nested"]
    return Controller(name="probe", order=99, title="probe", gains=nested.gains,
                      gains_class="ProbeGains", law=law, certificate=nested.certificate,
                      certificate_suffix="lyapunov", certificate_doc=".", doc=".")


@pytest.mark.parametrize("make,named", [
    # SymPy's derivative of Max is a Heaviside step, of sign a DiracDelta
    (lambda e, x: sp.diff(sp.Max(0, e[0]), x), "Heaviside"),
    (lambda e, x: sp.diff(sp.sign(e[0]), x), "DiracDelta"),
    (lambda e, x: sp.exp(e[0]), "exp"),
    (lambda e, x: sp.Abs(e[0]) ** sp.Rational(1, 3), "Pow with exponent 1/3"),
    (lambda e, x: sp.Piecewise((e[0], e[1] > 0)), "unconditional last branch"),
])
def test_an_unsupported_law_is_refused_when_derived_naming_the_controller(make, named):
    def law(d, h, p):
        x1 = d.plant.state_symbols[0]
        return ControlLaw(u=(make(tracking_errors(d), x1) - h) / p, p=p, parts={})

    with pytest.raises(UnsupportedExpressionError) as info:
        _probe(law).derive(derive(get_plant()))
    msg = str(info.value)
    assert msg.startswith("controller 'probe': ") and named in msg, msg
    assert "supported: Add, Mul, Pow" in msg and "Piecewise" in msg
    assert isinstance(info.value, ValueError)
    if named == "Heaviside":
        assert "(1 + sign(x))/2" in msg  # the hint: write the step out


def test_a_spec_is_refused_before_translation_naming_its_controller():
    """A certificate or stage output (not the law) outside the vocabulary: refused by the
    generator's first step, naming the controller that owns the function."""
    x1 = get_plant().state_symbols[0]
    bad = FunctionSpec("stage_nested", "bad", ["x", "plant"], [("o", sp.Heaviside(x1))])
    with pytest.raises(UnsupportedExpressionError,
                       match=r"^controller 'nested' \(function 'stage_nested'\): Heaviside"):
        build_casadi_function(bad)
    bad = FunctionSpec("h_p", "bad", ["x", "plant"], [("o", sp.tan(x1))])
    with pytest.raises(UnsupportedExpressionError, match=r"^function 'h_p': tan is not"):
        build_casadi_function(bad)
    with pytest.raises(UnsupportedExpressionError, match="log is not supported"):
        to_casadi(sp.log(x1), {x1: ca.SX.sym("x")})
