"""The generator's fast paths build what SymPy builds, and the parallel render equals the serial.

The generated files carry the ``srepr`` hash of every expression (so a different tree is a
different file, caught by test_codegen's comparison with generated/); these tests pin the
fast constructions on small cases where the evaluated SymPy result is cheap to compare:
``clip`` and ``sat`` (Min/Max built unevaluated), ``rename`` (``subs`` without the Min/Max
re-evaluation), ``MemoReprPrinter`` (``srepr`` that prints each subtree once), and
``render_all_parallel`` (plants in worker processes: same files, worker errors re-raised).
"""

from __future__ import annotations

import pytest
import sympy as sp

import maglev_sym.codegen.pipeline as cg
from maglev_sym.codegen import api as render_mod
from maglev_sym.codegen.function_spec import clip
from maglev_sym.codegen.kinds import U_MAX
from maglev_sym.codegen.sympy_fast import MemoReprPrinter, rename
from maglev_sym.controllers.base import sat

x, y = sp.symbols("x y", real=True)
a, b = sp.symbols("a b", positive=True)
# renamed so that the canonical order changes (a -> zc sorts after b -> b_c)
zc, b_c = sp.symbols("zc b_c", positive=True)


def _tree(e):
    """The tree in argument order (what the CasADi translation walks; ``srepr`` sorts the
    terms of sums and products, so it would not see a different order)."""
    if not e.args:
        return sp.srepr(e)
    return (type(e).__name__, tuple(_tree(a) for a in e.args))


def _cases():
    s = sat(x * a / b + y, b)  # nested: a clip inside sums and products
    return [
        a * sp.sin(x) ** 2 / b + sp.cos(y) * b ** 3 - a,
        sp.Min(sp.Max(x * a + y / b, -a), a) * sp.sqrt(a * b) + s,
        sp.Abs(x - a) + sp.Piecewise((x * a, sp.Abs(y) <= b), (0, True)),
        sat(y + sat(x / a, b), a) * sp.exp(-a * x) + 2 * a * b,
        (a + b) ** sp.Rational(3, 2) / (1 + a * x ** 2),
        a + b + a * x * y,
    ]


def test_rename_is_subs():
    cp = {a: zc, b: b_c}
    for e in _cases():
        got = rename(e, cp)
        assert _tree(got) == _tree(e.subs(cp)), e
        assert not got.has(a, b)
    e = x + y
    assert rename(e, cp) is e  # nothing to rename: the same object


def test_clip_and_sat_are_the_evaluated_min_max():
    u = a * x ** 2 / sp.sin(y) + b * y - 3
    assert _tree(clip(u)) == _tree(sp.Min(sp.Max(u, -U_MAX), U_MAX))
    for s, lev in ((x / a + y, b), (y + sat(x, b), a), (a * x, 1)):
        assert _tree(sat(s, lev)) == _tree(sp.Min(sp.Max(s, -lev), lev))
    # numbers (and Min/Max arguments, which evaluation flattens) are evaluated
    assert sat(3, 1) == 1 and sat(-3, 1) == -1 and sat(sp.Rational(1, 2), 1) == sp.Rational(1, 2)
    inner = sp.Max(x, y)
    assert _tree(sat(inner, a)) == _tree(sp.Min(sp.Max(inner, -a), a))


def test_memo_srepr_is_srepr():
    shared = sp.sin(x * a) / (b + x ** 2)
    exprs = _cases() + [shared * y + shared ** 2 - sp.cos(shared),
                        x * sp.Float("1.5", 15) + y * sp.Float("1.5", 30),
                        sp.Symbol("x") + x + 1]
    pr = MemoReprPrinter()
    for e in exprs:
        assert pr.doprint(e) == sp.srepr(e), e
    # the same printer again (memo warm): still the same text
    assert [pr.doprint(e) for e in exprs] == [sp.srepr(e) for e in exprs]


def _fake_render(plant, specs=None):
    # every plant writes its own file and the same shared one (the later plant wins)
    return {f"{plant.name}.txt": plant.name, "shared.txt": plant.name}


def test_parallel_render_equals_serial(monkeypatch):
    monkeypatch.setattr(cg, "render_plant", _fake_render)
    monkeypatch.setattr(render_mod, "render_plant", _fake_render)
    serial = cg.render_all_parallel(jobs=1)
    parallel = cg.render_all_parallel(jobs=2)
    assert parallel == serial
    names = list(cg.plants())
    assert len(names) >= 2  # else the parallel path is not exercised
    assert serial["shared.txt"] == names[-1]
    assert {f"{n}.txt" for n in names} <= set(parallel)
    assert "CMakeLists.txt" in parallel


def _failing_render(plant, specs=None):
    if plant.name != next(iter(cg.plants())):
        raise ValueError(f"boom in {plant.name}")
    return {}


def test_parallel_render_reraises_a_worker_error(monkeypatch):
    monkeypatch.setattr(cg, "render_plant", _failing_render)
    other = list(cg.plants())[1]
    with pytest.raises(ValueError, match=f"boom in {other}"):
        cg.render_all_parallel(jobs=2)
